//! Node lists from files: one node per line, `x y z volume`, separated by commas (CSV)
//! or whitespace (.xyz). `#` starts a comment; a first line with letters is a header.

use std::path::Path;

/// Reads positions [m] and volumes [m³]; coordinates are multiplied by `scale` (the
/// file's length unit in metres) and volumes by `scale³`.
pub fn read(path: &Path, scale: f64) -> Result<(Vec<[f64; 3]>, Vec<f64>), String> {
    let text = std::fs::read_to_string(path).map_err(|e| e.to_string())?;
    let mut positions = Vec::new();
    let mut volumes = Vec::new();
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
            && cols.iter().any(|c| {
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
        positions.push([v[0] * scale, v[1] * scale, v[2] * scale]);
        volumes.push(v[3] * scale.powi(3));
    }
    if positions.is_empty() {
        return Err("the file holds no nodes".into());
    }
    Ok((positions, volumes))
}
