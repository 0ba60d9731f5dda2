//! The plugin path's throughput against the built-in laws on the reference block of the
//! core's PMB bench (n³ glass nodes, Δx = 0.5 mm, δ = 3.0001 Δx, Δt = 1e-7 s), breakage
//! off so both do the same work: `material=pmb` is the built-in kernel, `material=plugin-pmb`
//! the PMB plugin (`plugins/pmb`), `material=lps` the built-in LPS (ν = 0.2, ω = 1) and
//! `material=plugin-lps` the LPS plugin on ABI v2 (`plugins/lps`: node pass, far ends'
//! state), each plugin loaded through libloading (build them first with
//! `cargo build --release -p peri-pmb -p peri-lps`, as `cargo xtask bench` does).
//!
//! `cargo bench -p peri-cli --bench plugin [-- n=31 threads=1,2 skip=pmb,…]`

use std::time::Instant;

use peri_cli::plugin_host::wrap_material;
use peri_core::{
    Body, Failure, Influence, NodeSource, PmbMaterial, Scenario, Shape, Simulation, Timestep, Vec3,
};

fn list(args: &[String], key: &str, default: &[usize]) -> Vec<usize> {
    args.iter()
        .find_map(|a| a.strip_prefix(&format!("{key}=")))
        .map(|v| v.split(',').filter_map(|x| x.parse().ok()).collect())
        .unwrap_or_else(|| default.to_vec())
}

fn block(n: usize, material: PmbMaterial) -> Scenario {
    let dx = 0.5e-3;
    Scenario {
        materials: vec![material],
        bodies: vec![Body {
            name: "block".into(),
            material: 0,
            horizon: 3.0001 * dx,
            nodes: NodeSource::Lattice {
                shape: Shape::Box {
                    min: Vec3::zeros(),
                    max: Vec3::repeat(n as f64 * dx),
                },
                spacing: dx,
                anchor: None,
            },
            initial_velocity: [0.0; 3],
        }],
        timestep: Timestep::Fixed(1e-7),
        ..Default::default()
    }
}

/// Glass: K = 14.9 GPa, and for LPS ν = 0.2.
const K: f64 = 14.9e9;
const MU: f64 = 3.0 * K * (1.0 - 2.0 * 0.2) / (2.0 * (1.0 + 0.2));

/// The material of bench `label`, `None` when its plugin is missing (said once).
fn material(label: &str) -> Option<PmbMaterial> {
    let glass = || PmbMaterial::new("glass", 2200.0, K, Failure::Unbreakable);
    let plugged = |name: &str, params: &[f64]| match wrap_material(name, params) {
        Ok(law) => Some(PmbMaterial {
            law: Some(law),
            ..glass()
        }),
        Err(e) => {
            eprintln!("skipping material={label}: {e}");
            None
        }
    };
    match label {
        "pmb" => Some(glass()),
        "lps" => Some(PmbMaterial::lps(
            "glass",
            2200.0,
            (K, MU),
            Influence::Unit,
            Failure::Unbreakable,
        )),
        "plugin-pmb" => plugged("pmb", &[f64::INFINITY]),
        _ => plugged("lps", &[K, MU, 0.0, f64::INFINITY]),
    }
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let skipped: Vec<&str> = args
        .iter()
        .filter_map(|a| a.strip_prefix("skip="))
        .flat_map(|v| v.split(','))
        .collect();
    let labels = ["pmb", "plugin-pmb", "lps", "plugin-lps"];
    let materials: Vec<(&str, PmbMaterial)> = labels
        .into_iter()
        .filter(|l| !skipped.contains(l))
        .filter_map(|l| Some((l, material(l)?)))
        .collect();
    for n in list(&args, "n", &[31]) {
        for threads in list(&args, "threads", &[1, 2]) {
            for (label, m) in &materials {
                let m = m.clone();
                let mut sim = Simulation::new(&block(n, m), threads).expect("valid block");
                let mut seed = 0x9e3779b97f4a7c15u64;
                for v in sim.nodes_mut().velocity.iter_mut() {
                    for c in v.iter_mut() {
                        seed ^= seed << 13;
                        seed ^= seed >> 7;
                        seed ^= seed << 17;
                        *c = 1e-3 * ((seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5);
                    }
                }
                sim.refresh();
                let ends = sim.bonds().len();
                sim.run(5);
                let steps = ((3.0 * 2.0e8 * threads as f64 / ends as f64) as u64).max(10);
                let t = Instant::now();
                sim.run(steps);
                let wall = t.elapsed().as_secs_f64();
                assert!(sim.law_error().is_none(), "{:?}", sim.law_error());
                println!(
                    "case=pmb material={label} n={n} threads={threads} bond_ends={ends} steps={steps} wall_s={wall:.3} bond_ends_per_s={:.4e}",
                    ends as f64 * steps as f64 / wall
                );
            }
        }
    }
}
