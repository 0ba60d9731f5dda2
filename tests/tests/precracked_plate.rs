//! End to end: `decks/precracked-plate.peri` read, checked and run at a coarse 1 mm
//! spacing (`--set dx=1mm`). The
//! crack must start at the tip of the pre-crack, run along the mid-plane to the far side,
//! never faster than the Rayleigh wave speed (the limit for a mode-I crack), and branch.

use std::collections::{HashMap, HashSet};
use std::path::Path;

use peri_core::Simulation;
use peri_deck::Override;

/// Plate length and width [m], and the pre-crack's length [m], as in the deck.
const PLATE: [f64; 2] = [0.100, 0.040];
const CRACK_LENGTH: f64 = 0.050;

/// The crack front: the furthest x [m] of the cluster of damaged nodes (damage > 0.3,
/// touching within √3 Δx) that grows from the tip of the pre-crack. Damage that starts
/// elsewhere (at a free corner, say) is not the crack.
fn crack_front(sim: &Simulation, dx: f64) -> Option<f64> {
    let nd = sim.nodes();
    let cell = |x: [f64; 3]| {
        [
            (x[0] / dx).floor() as i64,
            (x[1] / dx).floor() as i64,
            (x[2] / dx).floor() as i64,
        ]
    };
    let damaged: HashMap<[i64; 3], usize> = (0..nd.n_owned)
        .filter(|&i| sim.damage(i) > 0.3)
        .map(|i| (cell(nd.reference[i]), i))
        .collect();
    let mut queue: Vec<[i64; 3]> = damaged
        .iter()
        .filter(|(_, &i)| {
            let x = nd.reference[i];
            (x[0] - CRACK_LENGTH).abs() < 2.0 * dx && (x[1] - 0.5 * PLATE[1]).abs() < 2.0 * dx
        })
        .map(|(c, _)| *c)
        .collect();
    let mut seen: HashSet<[i64; 3]> = queue.iter().copied().collect();
    let mut front: Option<f64> = None;
    while let Some(c) = queue.pop() {
        let x = nd.reference[damaged[&c]][0];
        if x > CRACK_LENGTH + 0.5 * dx {
            front = Some(front.map_or(x, |f| f.max(x)));
        }
        for d in 0..27 {
            let n = [c[0] + d % 3 - 1, c[1] + (d / 3) % 3 - 1, c[2] + d / 9 - 1];
            if damaged.contains_key(&n) && seen.insert(n) {
                queue.push(n);
            }
        }
    }
    front
}

#[test]
fn the_crack_runs_from_the_tip_below_the_rayleigh_speed_and_branches() {
    let dx = 1e-3;
    let deck = Path::new(env!("CARGO_MANIFEST_DIR")).join("../decks/precracked-plate.peri");
    let set = [Override {
        name: "dx".into(),
        value: "1 mm".into(),
    }];
    let checked = peri_deck::load(&deck, &set).unwrap_or_else(|e| panic!("{}", e.render()));
    let mut sim = Simulation::new(&checked.scenario, 2).unwrap();
    // Rayleigh speed for ν = 1/4: c_R = 0.9194 c_s, c_s = sqrt(μ/ρ), μ = 0.6 k.
    let c_r = 0.9194 * (0.6 * 48e9 / 2440.0f64).sqrt();
    let frame = (2e-6 / sim.dt()).round() as u64;
    let mut fronts: Vec<(f64, f64)> = Vec::new();
    while sim.time() < 150e-6 {
        sim.run(frame);
        if let Some(x) = crack_front(&sim, dx) {
            if fronts.is_empty() {
                // Where it starts: at the tip, within two horizons.
                let y_span: Vec<f64> = (0..sim.nodes().n_owned)
                    .filter(|&i| {
                        sim.nodes().reference[i][0] > CRACK_LENGTH + 0.5 * dx && sim.damage(i) > 0.3
                    })
                    .map(|i| sim.nodes().reference[i][1])
                    .collect();
                assert!(
                    x < CRACK_LENGTH + 6.0 * dx,
                    "first damage at x = {x} m, not at the tip"
                );
                assert!(
                    y_span.iter().all(|y| (y - 0.5 * PLATE[1]).abs() < 3.0 * dx),
                    "first damage off the crack line"
                );
            }
            fronts.push((sim.time(), x));
            if x > PLATE[0] - 5.0 * dx {
                break;
            }
        }
    }
    let (t0, x0) = *fronts.first().expect("the crack never started");
    let (t1, x1) = *fronts.last().unwrap();
    eprintln!("crack front from x = {x0:.4} m at {t0:.2e} s to {x1:.4} m at {t1:.2e} s");
    assert!(x1 > PLATE[0] - 5.0 * dx, "the crack stopped at x = {x1} m");
    // Speed of the front over 4-frame windows (smoothing the lattice steps). A front
    // that moves faster than the P wave from one frame to the next is not a tip running:
    // the crack has met damage that started ahead of it (on the coarse lattice, where the
    // waves from the pulled edges cross). Such a merge may happen once; windows holding
    // it are left out of the speed check.
    let c_p = (1.8 * 48e9 / 2440.0f64).sqrt();
    let merge = |a: &(f64, f64), b: &(f64, f64)| (b.1 - a.1) / (b.0 - a.0) > c_p;
    let merges = fronts.windows(2).filter(|w| merge(&w[0], &w[1])).count();
    eprintln!("{merges} merges with damage ahead of the tip");
    assert!(merges <= 1, "{merges} jumps of the front: {fronts:?}");
    assert!((x1 - x0) / (t1 - t0) < c_r, "mean crack speed");
    for w in fronts.windows(5) {
        if w.windows(2).any(|p| merge(&p[0], &p[1])) {
            continue;
        }
        let v = (w[4].1 - w[0].1) / (w[4].0 - w[0].0);
        eprintln!(
            "crack speed {v:.0} m/s at {:.1} µs (c_R = {c_r:.0} m/s)",
            w[4].0 * 1e6
        );
        assert!(
            v < c_r,
            "crack speed {v} m/s exceeds the Rayleigh speed {c_r} m/s"
        );
    }
    // As in Ha & Bobaru's experiment-like simulations, the fast crack branches: damage
    // reaches well off the mid-plane on both sides.
    let nd = sim.nodes();
    let off = |side: f64| {
        (0..nd.n_owned).any(|i| {
            let x = nd.reference[i];
            side * (x[1] - 0.5 * PLATE[1]) > 6.0 * dx && x[0] > CRACK_LENGTH && sim.damage(i) > 0.3
        })
    };
    assert!(
        off(1.0) && off(-1.0),
        "the crack did not branch to both sides"
    );
}
