//! Node lists from files: one node per line, `x y z volume [material]`, separated by
//! commas (CSV) or whitespace (.xyz); Peridigm's order (`x y z block volume`) is
//! recognised and refused with the fix. `#` starts a comment; a first line with letters in
//! its number columns is a header. The material column, if any line has it, names a
//! material of the deck for that node; then every line must have it.

use std::path::Path;

/// The nodes of a file: positions [m], volumes [m³], and material names if given.
pub type NodeList = (Vec<[f64; 3]>, Vec<f64>, Option<Vec<String>>);

/// Reads a node file; coordinates are multiplied by `scale` (the file's length unit in
/// metres) and volumes by `scale³`.
pub fn read(path: &Path, scale: f64) -> Result<NodeList, String> {
    parse(
        &std::fs::read_to_string(path).map_err(|e| e.to_string())?,
        scale,
    )
}

/// Reads the text of a node file, as [`read`] does; the errors name the line.
pub fn parse(text: &str, scale: f64) -> Result<NodeList, String> {
    let mut positions = Vec::new();
    let mut volumes = Vec::new();
    let mut materials: Vec<String> = Vec::new();
    let mut lines = Vec::new();
    for (k, line) in text.lines().enumerate() {
        let line = line.split('#').next().unwrap_or("").trim();
        if line.is_empty() {
            continue;
        }
        let cols: Vec<&str> = line
            .split(|c: char| c == ',' || c == ';' || c.is_whitespace())
            .filter(|s| !s.is_empty())
            .collect();
        if positions.is_empty()
            && cols.iter().take(4).any(|c| {
                c.chars()
                    .any(|ch| ch.is_ascii_alphabetic() && ch != 'e' && ch != 'E')
            })
        {
            continue; // header
        }
        if cols.len() < 4 {
            return Err(format!(
                "line {}: expected x, y, z, volume, found {} column(s)",
                k + 1,
                cols.len()
            ));
        }
        // Peridigm's text files put the block before the volume: `x y z block volume`.
        if let (Some(block), Some(vol)) = (cols.get(3), cols.get(4)) {
            if block.parse::<u32>().is_ok() && vol.parse::<f64>().is_ok() {
                return Err(format!(
                    "line {}: `{}` looks like Peridigm's column order (x y z block volume); peri reads x, y, z, volume and an optional material name: swap the last two columns (e.g. `awk '{{print $1, $2, $3, $5}}'`) and name materials instead of block numbers",
                    k + 1,
                    cols.join(" ")
                ));
            }
        }
        let mut v = [0.0; 4];
        for (c, slot) in cols[..4].iter().zip(v.iter_mut()) {
            *slot = c
                .parse::<f64>()
                .ok()
                .filter(|x| x.is_finite())
                .ok_or_else(|| format!("line {}: `{c}` is not a number", k + 1))?;
        }
        if v[3] <= 0.0 {
            return Err(format!(
                "line {}: the volume {} is not positive",
                k + 1,
                v[3]
            ));
        }
        match (cols.get(4), positions.len() == materials.len()) {
            (Some(m), true) => materials.push(m.to_string()),
            (None, true) if !materials.is_empty() => {
                return Err(format!(
                    "line {}: the material column is missing (earlier lines have it)",
                    k + 1
                ))
            }
            (Some(_), false) => {
                return Err(format!(
                    "line {}: a material column, but earlier lines have none",
                    k + 1
                ))
            }
            _ => {}
        }
        let (x, vol) = (
            [v[0] * scale, v[1] * scale, v[2] * scale],
            v[3] * scale.powi(3),
        );
        if !(x.iter().all(|c| c.is_finite()) && vol.is_finite() && vol > 0.0) {
            return Err(format!(
                "line {}: the node is out of range in metres (position ({:e}, {:e}, {:e}) m, volume {vol:e} m^3); check the file's length unit",
                k + 1,
                x[0],
                x[1],
                x[2]
            ));
        }
        lines.push(k + 1);
        positions.push(x);
        volumes.push(vol);
    }
    if positions.is_empty() {
        return Err("the file holds no nodes".into());
    }
    // A node listed twice makes a bond of zero length: infinitely stiff, Δt = 0.
    let mut order: Vec<usize> = (0..positions.len()).collect();
    order.sort_unstable_by(|&a, &b| {
        let (p, q) = (positions[a], positions[b]);
        (p[0], p[1], p[2], a)
            .partial_cmp(&(q[0], q[1], q[2], b))
            .expect("coordinates are finite")
    });
    if let Some(w) = order
        .windows(2)
        .find(|w| positions[w[0]] == positions[w[1]])
    {
        let p = positions[w[0]];
        return Err(format!(
            "lines {} and {} give the same node position ({:e}, {:e}, {:e}) m; remove one of them",
            lines[w[0]], lines[w[1]], p[0], p[1], p[2]
        ));
    }
    let materials = (!materials.is_empty()).then_some(materials);
    Ok((positions, volumes, materials))
}
