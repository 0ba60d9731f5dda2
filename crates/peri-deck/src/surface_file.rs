//! Triangle surfaces from files: STL (ASCII or binary) and Wavefront OBJ. The readers
//! return a triangle soup in metres; [`peri_core::Surface::new`] merges corners, orients
//! the triangles and finds holes. Errors name the line (ASCII) or the triangle (binary).

use std::path::Path;

/// Corner coordinates [m] and triangles (three corner indices each).
pub type Soup = (Vec<[f64; 3]>, Vec<[u32; 3]>);

/// Most triangles a file may hold (2³² corner indices).
const MAX_TRIANGLES: usize = (u32::MAX / 3) as usize;

/// Reads `path` (by its extension: `.stl` or `.obj`, any case), scaling coordinates by
/// `scale` (the file's length unit in metres).
pub fn read(path: &Path, scale: f64) -> Result<Soup, String> {
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase);
    let bytes = || std::fs::read(path).map_err(|e| e.to_string());
    match ext.as_deref() {
        Some("stl") => parse_stl(&bytes()?, scale),
        Some("obj") => parse_obj(&String::from_utf8_lossy(&bytes()?), scale),
        _ => Err("a surface is read from an `.stl` or `.obj` file".into()),
    }
}

/// Reads STL bytes: binary when the length matches the triangle count at byte 80,
/// otherwise ASCII (`solid … facet … vertex x y z … endsolid`).
pub fn parse_stl(bytes: &[u8], scale: f64) -> Result<Soup, String> {
    if bytes.len() >= 84 {
        let n = u32::from_le_bytes(bytes[80..84].try_into().expect("4 bytes")) as usize;
        if bytes.len() as u64 == 84 + 50 * n as u64 {
            return binary_stl(&bytes[84..], n, scale);
        }
    }
    let text = std::str::from_utf8(bytes).map_err(|_| {
        if bytes.len() >= 84 {
            let n = u32::from_le_bytes(bytes[80..84].try_into().expect("4 bytes")) as u64;
            format!(
                "not ASCII STL, and not binary either: a binary STL of {n} triangles is {} bytes, this file is {}",
                84 + 50 * n,
                bytes.len()
            )
        } else {
            "neither ASCII STL nor binary STL (too short for a binary header)".into()
        }
    })?;
    if !text.trim_start().starts_with("solid") {
        return Err("not an STL file: an ASCII STL starts with `solid`, a binary one has its triangle count at byte 80".into());
    }
    ascii_stl(text, scale)
}

fn binary_stl(data: &[u8], n: usize, scale: f64) -> Result<Soup, String> {
    if n > MAX_TRIANGLES {
        return Err(format!(
            "{n} triangles is more than peri reads ({MAX_TRIANGLES})"
        ));
    }
    let mut corners = Vec::with_capacity(3 * n);
    let mut triangles = Vec::with_capacity(n);
    for (t, rec) in data.chunks_exact(50).enumerate() {
        for c in 0..3 {
            let mut p = [0.0; 3];
            for (k, x) in p.iter_mut().enumerate() {
                let at = 12 + 12 * c + 4 * k;
                let v = f32::from_le_bytes(rec[at..at + 4].try_into().expect("4 bytes"));
                *x = v as f64 * scale;
            }
            if !p.iter().all(|x| x.is_finite()) {
                return Err(format!(
                    "triangle {} (of {n}) has a corner that is not a finite number",
                    t + 1
                ));
            }
            corners.push(p);
        }
        let i = 3 * t as u32;
        triangles.push([i, i + 1, i + 2]);
    }
    Ok((corners, triangles))
}

fn ascii_stl(text: &str, scale: f64) -> Result<Soup, String> {
    let mut corners = Vec::new();
    let mut triangles = Vec::new();
    let mut in_facet: Option<(usize, usize)> = None; // (line, corners so far)
    for (k, line) in text.lines().enumerate() {
        let mut words = line.split_whitespace();
        let Some(word) = words.next() else { continue };
        match word {
            "facet" => {
                if let Some((at, _)) = in_facet {
                    return Err(format!(
                        "line {}: a new facet before the facet of line {at} ended (`endfacet`)",
                        k + 1
                    ));
                }
                in_facet = Some((k + 1, 0));
            }
            "vertex" => {
                let Some((at, n)) = in_facet.as_mut() else {
                    return Err(format!("line {}: a vertex outside any facet", k + 1));
                };
                if *n == 3 {
                    return Err(format!(
                        "line {}: the facet of line {at} has more than three vertices; peri reads triangles",
                        k + 1
                    ));
                }
                let p = numbers(&mut words, k, scale)?;
                corners.push(p);
                *n += 1;
            }
            "endfacet" => {
                let Some((at, n)) = in_facet.take() else {
                    return Err(format!("line {}: `endfacet` without a facet", k + 1));
                };
                if n != 3 {
                    return Err(format!(
                        "line {}: the facet of line {at} has {n} vertices, not 3",
                        k + 1
                    ));
                }
                if triangles.len() == MAX_TRIANGLES {
                    return Err(format!("line {}: more triangles than peri reads", k + 1));
                }
                let i = corners.len() as u32 - 3;
                triangles.push([i, i + 1, i + 2]);
            }
            "solid" | "endsolid" | "outer" | "endloop" => {}
            other => {
                return Err(format!(
                    "line {}: `{other}` is not an STL keyword (solid, facet, outer loop, vertex, endloop, endfacet, endsolid)",
                    k + 1
                ))
            }
        }
    }
    if let Some((at, _)) = in_facet {
        return Err(format!(
            "the facet of line {at} never ends: the file is cut short?"
        ));
    }
    if triangles.is_empty() {
        return Err("the file holds no facets".into());
    }
    Ok((corners, triangles))
}

/// Three finite numbers from `words`, scaled; errors name line `k` (0-based).
fn numbers<'a>(
    words: &mut impl Iterator<Item = &'a str>,
    k: usize,
    scale: f64,
) -> Result<[f64; 3], String> {
    let mut p = [0.0; 3];
    for x in &mut p {
        let w = words
            .next()
            .ok_or_else(|| format!("line {}: expected three coordinates", k + 1))?;
        *x = w
            .parse::<f64>()
            .ok()
            .map(|v| v * scale)
            .filter(|v| v.is_finite())
            .ok_or_else(|| format!("line {}: `{w}` is not a finite number", k + 1))?;
    }
    Ok(p)
}

/// Reads a Wavefront OBJ: `v x y z` corners and `f` faces (polygons split into fans;
/// `i`, `i/t`, `i//n`, `i/t/n` and negative, relative indices). Other records (normals,
/// texture coordinates, groups, materials, lines) are skipped.
pub fn parse_obj(text: &str, scale: f64) -> Result<Soup, String> {
    let mut corners = Vec::new();
    let mut triangles = Vec::new();
    for (k, line) in text.lines().enumerate() {
        let line = line.split('#').next().unwrap_or("");
        let mut words = line.split_whitespace();
        match words.next() {
            Some("v") => corners.push(numbers(&mut words, k, scale)?),
            Some("f") => {
                let mut ids = Vec::new();
                for w in words {
                    let i = w.split('/').next().unwrap_or("");
                    let i: i64 = i
                        .parse()
                        .map_err(|_| format!("line {}: `{w}` is not a corner index", k + 1))?;
                    let n = corners.len() as i64;
                    let at = if i > 0 { i - 1 } else { n + i };
                    if i == 0 || at < 0 || at >= n {
                        return Err(format!(
                            "line {}: corner {i} does not exist ({n} corners so far; indices start at 1)",
                            k + 1
                        ));
                    }
                    ids.push(at as u32);
                }
                if ids.len() < 3 {
                    return Err(format!(
                        "line {}: a face has {} corners, at least 3 are needed",
                        k + 1,
                        ids.len()
                    ));
                }
                for w in ids.windows(2).skip(1) {
                    if triangles.len() == MAX_TRIANGLES {
                        return Err(format!("line {}: more triangles than peri reads", k + 1));
                    }
                    triangles.push([ids[0], w[0], w[1]]);
                }
            }
            _ => {}
        }
    }
    if triangles.is_empty() {
        return Err("the file holds no faces (`f` lines)".into());
    }
    Ok((corners, triangles))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ascii_and_binary_stl_and_obj_give_the_same_triangle() {
        let ascii = "solid t\nfacet normal 0 0 1\n outer loop\n  vertex 0 0 0\n  vertex 1 0 0\n  vertex 0 1 0\n endloop\nendfacet\nendsolid t\n";
        let (c, t) = parse_stl(ascii.as_bytes(), 1e-3).unwrap();
        assert_eq!(t, vec![[0, 1, 2]]);
        assert_eq!(c[1], [1e-3, 0.0, 0.0]);
        let mut bin = vec![0u8; 80];
        bin.extend(1u32.to_le_bytes());
        bin.extend([0f32; 3].iter().flat_map(|x| x.to_le_bytes()));
        for p in [[0f32, 0., 0.], [1., 0., 0.], [0., 1., 0.]] {
            bin.extend(p.iter().flat_map(|x| x.to_le_bytes()));
        }
        bin.extend([0u8; 2]);
        assert_eq!(parse_stl(&bin, 1e-3).unwrap(), (c.clone(), t.clone()));
        let obj = "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1/1 2/2 -1\n";
        assert_eq!(parse_obj(obj, 1e-3).unwrap(), (c, t));
    }

    #[test]
    fn broken_files_name_the_line() {
        let e = parse_stl(
            b"solid t\nfacet normal 0 0 1\nvertex 0 0 0\nvertex 1 0 x\n",
            1.0,
        )
        .unwrap_err();
        assert!(e.contains("line 4") && e.contains("`x`"), "{e}");
        let e = parse_stl(
            b"solid t\nfacet normal 0 0 1\nvertex 0 0 0\nendfacet\n",
            1.0,
        )
        .unwrap_err();
        assert!(e.contains("line 4") && e.contains("1 vertices"), "{e}");
        let e = parse_obj("v 0 0 0\nf 1 2 3\n", 1.0).unwrap_err();
        assert!(e.contains("line 2") && e.contains("corner 2"), "{e}");
        let mut bin = vec![0xffu8; 80];
        bin.extend(7u32.to_le_bytes());
        let e = parse_stl(&bin, 1.0).unwrap_err();
        assert!(e.contains("7 triangles is 434 bytes"), "{e}");
    }
}
