//! Test geometry, made here rather than downloaded: tessellated spheres and tori as STL
//! (ASCII and binary) and OBJ, and small hexahedral meshes as Abaqus input. The Gmsh
//! meshes beside the decks and tests come from Gmsh itself (`.geo` scripts beside them,
//! rewritten by `cargo xtask geometry`).

use std::io::Write;
use std::path::Path;

/// Corners [file units] and triangles (three corner indices each, counter-clockwise seen
/// from outside).
pub type Soup = (Vec<[f64; 3]>, Vec<[u32; 3]>);

/// A sphere of `radius` about the origin: an icosahedron whose faces are split in four
/// `levels` times, corners pushed out onto the sphere (20·4^levels triangles).
pub fn sphere(radius: f64, levels: u32) -> Soup {
    let t = (1.0 + 5f64.sqrt()) / 2.0;
    let mut v: Vec<[f64; 3]> = vec![
        [-1.0, t, 0.0],
        [1.0, t, 0.0],
        [-1.0, -t, 0.0],
        [1.0, -t, 0.0],
        [0.0, -1.0, t],
        [0.0, 1.0, t],
        [0.0, -1.0, -t],
        [0.0, 1.0, -t],
        [t, 0.0, -1.0],
        [t, 0.0, 1.0],
        [-t, 0.0, -1.0],
        [-t, 0.0, 1.0],
    ];
    let mut f: Vec<[u32; 3]> = vec![
        [0, 11, 5],
        [0, 5, 1],
        [0, 1, 7],
        [0, 7, 10],
        [0, 10, 11],
        [1, 5, 9],
        [5, 11, 4],
        [11, 10, 2],
        [10, 7, 6],
        [7, 1, 8],
        [3, 9, 4],
        [3, 4, 2],
        [3, 2, 6],
        [3, 6, 8],
        [3, 8, 9],
        [4, 9, 5],
        [2, 4, 11],
        [6, 2, 10],
        [8, 6, 7],
        [9, 8, 1],
    ];
    for _ in 0..levels {
        let mut mid = std::collections::HashMap::new();
        let mut half = |a: u32, b: u32, v: &mut Vec<[f64; 3]>| {
            *mid.entry((a.min(b), a.max(b))).or_insert_with(|| {
                let (p, q) = (v[a as usize], v[b as usize]);
                v.push([0, 1, 2].map(|k| 0.5 * (p[k] + q[k])));
                v.len() as u32 - 1
            })
        };
        let mut next = Vec::with_capacity(4 * f.len());
        for [a, b, c] in f {
            let (ab, bc, ca) = (half(a, b, &mut v), half(b, c, &mut v), half(c, a, &mut v));
            next.extend([[a, ab, ca], [b, bc, ab], [c, ca, bc], [ab, bc, ca]]);
        }
        f = next;
    }
    for p in &mut v {
        let n = (p[0] * p[0] + p[1] * p[1] + p[2] * p[2]).sqrt();
        *p = p.map(|x| x * radius / n);
    }
    (v, f)
}

/// A torus about the z axis: tube radius `r` at distance `big_r` from the axis, `nu`
/// steps around the axis and `nv` around the tube (2·nu·nv triangles).
pub fn torus(big_r: f64, r: f64, nu: u32, nv: u32) -> Soup {
    use std::f64::consts::TAU;
    let mut v = Vec::new();
    for i in 0..nu {
        for j in 0..nv {
            let (u, w) = (TAU * i as f64 / nu as f64, TAU * j as f64 / nv as f64);
            let rho = big_r + r * w.cos();
            v.push([rho * u.cos(), rho * u.sin(), r * w.sin()]);
        }
    }
    let id = |i: u32, j: u32| (i % nu) * nv + (j % nv);
    let mut f = Vec::new();
    for i in 0..nu {
        for j in 0..nv {
            let (a, b, c, d) = (id(i, j), id(i + 1, j), id(i + 1, j + 1), id(i, j + 1));
            f.push([a, b, c]);
            f.push([a, c, d]);
        }
    }
    (v, f)
}

/// The volume the soup encloses (divergence theorem).
pub fn volume((v, f): &Soup) -> f64 {
    f.iter()
        .map(|t| {
            let [a, b, c] = t.map(|i| v[i as usize]);
            (a[0] * (b[1] * c[2] - b[2] * c[1]) - a[1] * (b[0] * c[2] - b[2] * c[0])
                + a[2] * (b[0] * c[1] - b[1] * c[0]))
                / 6.0
        })
        .sum()
}

fn normal(a: [f64; 3], b: [f64; 3], c: [f64; 3]) -> [f64; 3] {
    let (u, w) = (
        [0, 1, 2].map(|k| b[k] - a[k]),
        [0, 1, 2].map(|k| c[k] - a[k]),
    );
    let n = [
        u[1] * w[2] - u[2] * w[1],
        u[2] * w[0] - u[0] * w[2],
        u[0] * w[1] - u[1] * w[0],
    ];
    let l = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2])
        .sqrt()
        .max(f64::MIN_POSITIVE);
    n.map(|x| x / l)
}

/// Writes an ASCII STL (coordinates to 17 significant digits).
pub fn write_stl_ascii(path: &Path, (v, f): &Soup) -> std::io::Result<()> {
    let mut out = std::io::BufWriter::new(std::fs::File::create(path)?);
    writeln!(out, "solid peri-test")?;
    for t in f {
        let [a, b, c] = t.map(|i| v[i as usize]);
        let n = normal(a, b, c);
        writeln!(
            out,
            "facet normal {:e} {:e} {:e}\n outer loop",
            n[0], n[1], n[2]
        )?;
        for p in [a, b, c] {
            writeln!(out, "  vertex {:.17e} {:.17e} {:.17e}", p[0], p[1], p[2])?;
        }
        writeln!(out, " endloop\nendfacet")?;
    }
    writeln!(out, "endsolid peri-test")?;
    out.flush()
}

/// Writes a binary STL (corners rounded to f32, as the format has them).
pub fn write_stl_binary(path: &Path, (v, f): &Soup) -> std::io::Result<()> {
    let mut out = std::io::BufWriter::new(std::fs::File::create(path)?);
    let mut header = [b' '; 80];
    header[..15].copy_from_slice(b"peri test part ");
    out.write_all(&header)?;
    out.write_all(&(f.len() as u32).to_le_bytes())?;
    for t in f {
        let [a, b, c] = t.map(|i| v[i as usize]);
        for p in [normal(a, b, c), a, b, c] {
            for x in p {
                out.write_all(&(x as f32).to_le_bytes())?;
            }
        }
        out.write_all(&[0, 0])?;
    }
    out.flush()
}

/// Writes a Wavefront OBJ.
pub fn write_obj(path: &Path, (v, f): &Soup) -> std::io::Result<()> {
    let mut out = std::io::BufWriter::new(std::fs::File::create(path)?);
    writeln!(out, "# peri test part")?;
    for p in v {
        writeln!(out, "v {:.17e} {:.17e} {:.17e}", p[0], p[1], p[2])?;
    }
    for t in f {
        writeln!(out, "f {} {} {}", t[0] + 1, t[1] + 1, t[2] + 1)?;
    }
    out.flush()
}

/// An Abaqus input of a box of `n[0] × n[1] × n[2]` hexahedra of edge `h` from the
/// origin, in sets `LEFT` (x < half the length) and `RIGHT`, with node sets `CLAMP`
/// (x = 0) and `END` (the far x face).
pub fn abaqus_box(n: [usize; 3], h: f64) -> String {
    let id = |i: usize, j: usize, k: usize| 1 + i + (n[0] + 1) * (j + (n[1] + 1) * k);
    let mut s = String::from("*HEADING\nperi test box\n*NODE\n");
    for k in 0..=n[2] {
        for j in 0..=n[1] {
            for i in 0..=n[0] {
                s += &format!(
                    "{}, {}, {}, {}\n",
                    id(i, j, k),
                    i as f64 * h,
                    j as f64 * h,
                    k as f64 * h
                );
            }
        }
    }
    s += "*ELEMENT, TYPE=C3D8R, ELSET=ALL\n";
    let (mut left, mut right) = (Vec::new(), Vec::new());
    let mut e = 0;
    for k in 0..n[2] {
        for j in 0..n[1] {
            for i in 0..n[0] {
                e += 1;
                let c = [
                    id(i, j, k),
                    id(i + 1, j, k),
                    id(i + 1, j + 1, k),
                    id(i, j + 1, k),
                    id(i, j, k + 1),
                    id(i + 1, j, k + 1),
                    id(i + 1, j + 1, k + 1),
                    id(i, j + 1, k + 1),
                ];
                s += &format!("{e}, {}\n", c.map(|x| x.to_string()).join(", "));
                if 2 * i < n[0] {
                    left.push(e)
                } else {
                    right.push(e)
                }
            }
        }
    }
    let list = |ids: &[usize]| {
        ids.chunks(16)
            .map(|c| {
                c.iter()
                    .map(|x| x.to_string())
                    .collect::<Vec<_>>()
                    .join(", ")
            })
            .collect::<Vec<_>>()
            .join(",\n")
    };
    s += &format!(
        "*ELSET, ELSET=LEFT\n{}\n*ELSET, ELSET=RIGHT\n{}\n",
        list(&left),
        list(&right)
    );
    let face = |i: usize| -> Vec<usize> {
        (0..=n[2])
            .flat_map(|k| (0..=n[1]).map(move |j| id(i, j, k)))
            .collect()
    };
    s += &format!(
        "*NSET, NSET=CLAMP\n{}\n*NSET, NSET=END\n{}\n",
        list(&face(0)),
        list(&face(n[0]))
    );
    s += "*SOLID SECTION, ELSET=ALL, MATERIAL=STEEL\n,\n*END STEP\n";
    s
}
