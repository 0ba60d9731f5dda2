//! End to end: the demonstration plate (`peri_cli::demo`) at a coarse 1 mm spacing. The
//! crack must start at the tip of the pre-crack, run along the mid-plane to the far side,
//! and never faster than the Rayleigh wave speed (the limit for a mode-I crack). Damage
//! away from the mid-plane (branches towards the grips late in the run) is not judged.

use peri_cli::demo::{self, CRACK_LENGTH, PLATE};
use peri_core::Simulation;

/// The furthest x [m] reached by damage > 0.3 on the mid-plane beyond the pre-crack, if any.
fn crack_tip(sim: &Simulation, dx: f64) -> Option<f64> {
    let nd = sim.nodes();
    (0..nd.n_owned)
        .filter(|&i| {
            let x = nd.reference[i];
            x[0] > CRACK_LENGTH + 0.5 * dx
                && (x[1] - 0.5 * PLATE[1]).abs() < dx
                && sim.damage(i) > 0.3
        })
        .map(|i| nd.reference[i][0])
        .reduce(f64::max)
}

#[test]
fn the_crack_runs_from_the_tip_below_the_rayleigh_speed() {
    let dx = 1e-3;
    let mut sim = Simulation::new(&demo::precracked_plate(dx), 2).unwrap();
    demo::start_stretching(&mut sim, dx);
    // Rayleigh speed for ν = 1/4: c_R = 0.9194 c_s, c_s = sqrt(μ/ρ), μ = 0.6 k.
    let c_r = 0.9194 * (0.6 * 48e9 / 2440.0f64).sqrt();
    let frame = (2e-6 / sim.dt()).round() as u64;
    let mut tips: Vec<(f64, f64)> = Vec::new();
    while sim.time() < 120e-6 {
        sim.run(frame);
        if let Some(x) = crack_tip(&sim, dx) {
            if tips.is_empty() {
                // Where it starts: at the tip, within two horizons.
                assert!(
                    x < CRACK_LENGTH + 6.0 * dx,
                    "first damage at x = {x} m, not at the tip"
                );
            }
            tips.push((sim.time(), x));
            if x > PLATE[0] - 10.0 * dx {
                break;
            }
        }
    }
    let (t0, x0) = *tips.first().expect("the crack never started");
    let (t1, x1) = *tips.last().unwrap();
    eprintln!("crack from x = {x0:.4} m at {t0:.2e} s to {x1:.4} m at {t1:.2e} s");
    assert!(x1 > PLATE[0] - 10.0 * dx, "the crack stopped at x = {x1} m");
    // Speed between frames, over 4-frame windows to smooth the lattice steps.
    for w in tips.windows(5) {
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
}
