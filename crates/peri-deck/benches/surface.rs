//! A closed surface of about 10⁶ triangles (a torus, binary STL) read and filled with
//! about 10⁶ lattice nodes on 2 threads (target: < 3 s in all), one `key=value` line.

use std::io::Write;
use std::time::Instant;

use peri_core::geometry::lattice::fill_cubic;
use peri_core::{Shape, Surface};

/// A torus about z (tube radius `r` at `big_r` from the axis) as binary STL bytes with
/// 2·nu·nv triangles.
fn torus_stl(big_r: f64, r: f64, nu: usize, nv: usize) -> Vec<u8> {
    use std::f64::consts::TAU;
    let at = |i: usize, j: usize| {
        let (u, w) = (
            TAU * (i % nu) as f64 / nu as f64,
            TAU * (j % nv) as f64 / nv as f64,
        );
        let rho = big_r + r * w.cos();
        [rho * u.cos(), rho * u.sin(), r * w.sin()]
    };
    let mut out = vec![0u8; 80];
    out.extend(((2 * nu * nv) as u32).to_le_bytes());
    for i in 0..nu {
        for j in 0..nv {
            let (a, b, c, d) = (at(i, j), at(i + 1, j), at(i + 1, j + 1), at(i, j + 1));
            for t in [[a, b, c], [a, c, d]] {
                out.extend([0f32; 3].iter().flat_map(|x| x.to_le_bytes()));
                for p in t {
                    out.extend(p.iter().flat_map(|&x| (x as f32).to_le_bytes()));
                }
                out.extend([0u8; 2]);
            }
        }
    }
    out
}

fn main() {
    let threads = 2;
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    // R = 12 mm, r = 4 mm: 3 790 mm³; 1 000 × 500 steps: 10⁶ triangles.
    let bytes = torus_stl(12e-3, 4e-3, 1000, 500);
    let path = std::env::temp_dir().join(format!("peri-bench-torus-{}.stl", std::process::id()));
    std::fs::File::create(&path)
        .unwrap()
        .write_all(&bytes)
        .unwrap();
    let spacing = (2.0 * std::f64::consts::PI.powi(2) * 12e-3 * 16e-6 / 1e6).cbrt();
    let mut best = [f64::INFINITY; 3];
    let mut nodes = 0;
    let mut triangles = 0;
    for _ in 0..3 {
        let t0 = Instant::now();
        let (corners, tris) = peri_deck::surface_file::read(&path, 1.0).unwrap();
        let t1 = Instant::now();
        let surface = pool
            .install(|| Surface::new("torus.stl", &corners, &tris))
            .unwrap();
        let t2 = Instant::now();
        let shape = Shape::Surface(std::sync::Arc::new(surface));
        let pts = pool.install(|| fill_cubic(&shape, spacing, None)).unwrap();
        let t3 = Instant::now();
        nodes = pts.len();
        triangles = tris.len();
        for (b, t) in best.iter_mut().zip([t1 - t0, t2 - t1, t3 - t2]) {
            *b = b.min(t.as_secs_f64());
        }
    }
    let _ = std::fs::remove_file(&path);
    println!(
        "case=surface triangles={triangles} nodes={nodes} threads={threads} read_s={:.3} build_s={:.3} fill_s={:.3} total_s={:.3}",
        best[0],
        best[1],
        best[2],
        best.iter().sum::<f64>()
    );
}
