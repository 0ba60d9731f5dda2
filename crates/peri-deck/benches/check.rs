//! Parse and check of a generated 1000-line deck (target: < 50 ms), one `key=value` line.

use std::fmt::Write;
use std::path::Path;
use std::time::Instant;

fn deck() -> String {
    let mut s = String::new();
    for k in 0..200 {
        writeln!(s, "let x{k} = {k} * 0.1 mm + 2 * 0.05 mm   # variable {k}").unwrap();
    }
    for k in 0..100 {
        writeln!(s, "material m{k} {{\n  density = {} kg/m^3\n  bulk_modulus = {} GPa\n  fracture_energy = 10 J/m^2\n  compression = 0.25\n}}", 2000 + k, 10 + k).unwrap();
    }
    for k in 0..70 {
        writeln!(
            s,
            "body b{k} {{\n  material = m{}\n  lattice = cubic(spacing = 1 mm)\n  horizon = 3 * 1 mm\n  shape = difference(box(min = (0, 0, {k} * 10 mm), max = (10 mm, 10 mm, {k} * 10 mm + x{k} + 5 mm)),\n                    sphere(centre = (5 mm, 5 mm, {k} * 10 mm), radius = 1 mm))\n  velocity = (0, 0, -{k} m/s)\n}}",
            k % 100
        )
        .unwrap();
    }
    for k in 0..60 {
        writeln!(s, "fixed {{ region = box(min = (-1 m, -1 m, {k} * 10 mm), max = (1 m, 1 m, {k} * 10 mm + 1 mm)) }}").unwrap();
    }
    s.push_str("run { duration = 10 us  timestep = auto(safety = 0.8) }\noutput { vtk { every = 1 us  to = \"out/bench\" } }\n");
    s
}

fn main() {
    let text = deck();
    let lines = text.lines().count();
    // Warm up, then take the best of 20.
    let mut best = (f64::INFINITY, f64::INFINITY);
    for _ in 0..21 {
        let t = Instant::now();
        let ast = peri_deck::parse(&text).expect("the bench deck parses");
        let parsed = t.elapsed().as_secs_f64();
        peri_deck::check(&ast, &[], Path::new("."))
            .unwrap_or_else(|d| panic!("{}", peri_deck::render_all(&d, "bench", &text)));
        let total = t.elapsed().as_secs_f64();
        best = (best.0.min(parsed), best.1.min(total));
    }
    println!(
        "case=deck lines={lines} bytes={} parse_ms={:.3} parse_and_check_ms={:.3}",
        text.len(),
        best.0 * 1e3,
        best.1 * 1e3
    );
}
