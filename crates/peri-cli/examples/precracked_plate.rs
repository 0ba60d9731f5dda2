//! The built-in demonstration problem ([`peri_cli::demo`]): dynamic crack growth in a
//! pre-cracked glass plate pulled apart.
//!
//! Until the deck language and the CLI land this is peri's main job:
//!
//! ```text
//! cargo run --release -p peri-cli --example precracked_plate -- [OUT_DIR] [--dx MM]
//! ```
//!
//! writes `OUT_DIR/plate.pvd` (open it in ParaView) and one `.vtu` frame per 2 µs.

use std::path::PathBuf;
use std::time::Instant;

use peri_cli::demo;
use peri_core::Simulation;

fn main() {
    let mut args = std::env::args().skip(1);
    let mut out = PathBuf::from("out/plate");
    let mut dx_mm = 0.5;
    while let Some(a) = args.next() {
        match a.as_str() {
            "--dx" => {
                dx_mm = args
                    .next()
                    .and_then(|v| v.parse().ok())
                    .filter(|v: &f64| *v > 0.0)
                    .unwrap_or_else(|| fail("--dx needs a positive spacing in mm, e.g. --dx 0.5"))
            }
            "-h" | "--help" => {
                println!(
                    "usage: precracked_plate [OUT_DIR] [--dx MM]  (default out/plate, 0.5 mm)"
                );
                return;
            }
            _ => out = PathBuf::from(a),
        }
    }
    let dx = dx_mm * 1e-3;
    let scenario = demo::precracked_plate(dx);
    let clock = Instant::now();
    let mut sim = Simulation::new(&scenario, 0).unwrap_or_else(|e| fail(&e.to_string()));
    demo::start_stretching(&mut sim, dx);
    for w in sim.warnings() {
        eprintln!("warning: {w}");
    }
    println!(
        "plate: {} nodes, {} bond ends, Δt = {:.3e} s, {} threads, set up in {:.2} s",
        sim.nodes().n_owned,
        sim.bonds().len(),
        sim.dt(),
        sim.threads(),
        clock.elapsed().as_secs_f64()
    );
    let mut series =
        peri_vtk::Series::create(&out, "plate").unwrap_or_else(|e| fail(&e.to_string()));
    let (duration, frame_every) = (80e-6, 2e-6);
    let steps_per_frame = (frame_every / sim.dt()).round().max(1.0) as u64;
    let frames = (duration / (steps_per_frame as f64 * sim.dt())).ceil() as u64;
    let clock = Instant::now();
    series.write(&sim).unwrap_or_else(|e| fail(&e.to_string()));
    for _ in 0..frames {
        sim.run(steps_per_frame);
        series.write(&sim).unwrap_or_else(|e| fail(&e.to_string()));
        let o = sim.observables();
        println!(
            "t = {:5.1} µs  step {:6}  KE {:.3e} J  W {:.3e} J  broken {:8}  max damage {:.2}",
            o.time * 1e6,
            o.step,
            o.kinetic_energy,
            o.strain_energy,
            o.broken_bond_ends,
            o.max_damage
        );
    }
    let wall = clock.elapsed().as_secs_f64();
    println!(
        "done: {} steps in {:.1} s ({:.3e} bond ends/s); open {} in ParaView",
        sim.step_count(),
        wall,
        sim.bonds().len() as f64 * sim.step_count() as f64 / wall,
        series.pvd_path().display()
    );
}

fn fail(msg: &str) -> ! {
    eprintln!("error: {msg}");
    std::process::exit(2)
}
