//! Bond-loop throughput on the reference block: an n³ simple-cubic glass block, Δx = 0.5 mm,
//! δ = 3.0001 Δx (122 bonds per interior node), k = 14.9 GPa, s00 = 5e-4, α = 0.25,
//! Δt = 1e-7 s, small pseudo-random initial velocities; PMB bonds (`material=pmb`) or the
//! linear peridynamic solid at ν = 0.2, ω = 1 (`material=lps`: its node pass included).
//!
//! `cargo bench -p peri-core --bench pmb [-- n=31,100 threads=1,2 contact=off,on
//! material=pmb,lps]` prints one line per case of `key=value` pairs; by default contact runs
//! on at n = 31 only.

use std::time::Instant;

use peri_core::{
    Body, ContactSettings, Failure, Influence, NodeSource, PmbMaterial, Scenario, Shape,
    Simulation, Timestep, Vec3,
};

fn block(n: usize, lps: bool) -> Scenario {
    let dx = 0.5e-3;
    let (k, failure) = (14.9e9, Failure::CriticalStretch(5e-4));
    let mut glass = if lps {
        // μ = 3K(1 − 2ν)/(2(1 + ν)) at ν = 0.2.
        PmbMaterial::lps("glass", 2200.0, (k, 0.75 * k), Influence::Unit, failure)
    } else {
        PmbMaterial::new("glass", 2200.0, k, failure)
    };
    glass.compression = 0.25;
    Scenario {
        materials: vec![glass],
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

fn list(args: &[String], key: &str, default: &[usize]) -> Vec<usize> {
    args.iter()
        .find_map(|a| a.strip_prefix(&format!("{key}=")))
        .map(|v| v.split(',').filter_map(|x| x.parse().ok()).collect())
        .unwrap_or_else(|| default.to_vec())
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let contacts: Vec<bool> = args
        .iter()
        .find_map(|a| a.strip_prefix("contact="))
        .map(|v| v.split(',').map(|x| x == "on").collect())
        .unwrap_or_default();
    let materials: Vec<String> = args
        .iter()
        .find_map(|a| a.strip_prefix("material="))
        .unwrap_or("pmb,lps")
        .split(',')
        .map(str::to_owned)
        .collect();
    for material in &materials {
        cases(&args, &contacts, material == "lps");
    }
}

fn cases(args: &[String], contacts: &[bool], lps: bool) {
    for n in list(args, "n", &[31, 100]) {
        let cases = if contacts.is_empty() {
            if n == 31 {
                vec![false, true]
            } else {
                vec![false]
            }
        } else {
            contacts.to_vec()
        };
        for contact in cases {
            for threads in list(args, "threads", &[1, 2]) {
                let mut sc = block(n, lps);
                sc.contact = contact.then(ContactSettings::default);
                let mut sim = Simulation::new(&sc, threads).expect("the bench block is valid");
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
                // About 3 s of stepping per case.
                let steps = ((3.0e8 * threads as f64) / ends as f64).clamp(3.0, 200.0) as u64;
                sim.run(1);
                let t = Instant::now();
                sim.run(steps);
                let wall = t.elapsed().as_secs_f64();
                println!(
                "case=pmb material={} contact={} n={n} threads={threads} nodes={} bond_ends={ends} steps={steps} \
                 wall_s={wall:.3} bond_ends_per_s={:.4e} bytes_per_bond_end={:.3} family_build_s={:.3} broken={} contact_rebuilds={}",
                if lps { "lps" } else { "pmb" },
                if contact { "on" } else { "off" },
                sim.nodes().len(),
                ends as f64 * steps as f64 / wall,
                sim.bonds().bytes() as f64 / ends as f64,
                sim.family_build_seconds(),
                sim.observables().broken_bond_ends,
                sim.contact_rebuilds(),
            );
            }
        }
    }
}
