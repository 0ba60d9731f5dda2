//! Verification of the relaxation solver (adaptive dynamic relaxation): static end loads
//! against the lattice's own stiffness matrix, a cantilever against beam theory, the
//! relaxed state against a long damped dynamic run, load steps with breaking, and the
//! same bits for any thread count and after a resume.

mod common;

use common::*;
use nalgebra::{DMatrix, DVector};
use peri_core::{
    Amplitude, BoundaryCondition, Failure, Relaxation, Scenario, Simulation, Solver, Vec3,
};

/// Relaxation with `tolerance`, at most 200 000 iterations a relaxation, load steps of 1 s.
fn relaxation(tolerance: f64) -> Solver {
    Solver::Relaxation(Relaxation {
        tolerance,
        max_iterations: 200_000,
        load_step: 1.0,
        cycles: None,
    })
}

/// An `nx × ny × nz` glass bar (Δx = 1 mm, δ = 3Δx), held at its three layers x < 3 mm,
/// with a traction `t` [Pa] on its face x = nx·Δx, spread over one horizon.
fn end_loaded_bar(n: [usize; 3], t: [f64; 3]) -> Scenario {
    let dx = 1e-3;
    let mut sc = block(n[0], n[1], n[2], dx, Failure::Unbreakable);
    let l = n[0] as f64 * dx;
    sc.boundary_conditions = vec![
        BoundaryCondition::Fixed {
            region: cuboid([-1.0; 3], [3e-3, 1.0, 1.0]),
        },
        BoundaryCondition::Traction {
            region: cuboid([l - 3e-3, -1.0, -1.0], [1.0; 3]),
            normal: Vec3::new(1.0, 0.0, 0.0),
            depth: Some(3e-3),
            traction: t,
            amplitude: Amplitude::constant(),
        },
    ];
    sc
}

/// Whether node `i` is held by a kinematic condition.
fn is_held(sim: &Simulation, i: usize) -> bool {
    sim.nodes().constraint[i] != 0
}

/// The lattice's own static solution: its stiffness matrix at the reference state, by
/// central differences of the force pass one free component at a time (the bond force
/// is linear to 1e-8 there), solved against the body forces.
fn direct_solution(sc: &Scenario) -> Vec<[f64; 3]> {
    let mut sc = sc.clone();
    sc.solver = Solver::Explicit;
    let mut sim = Simulation::new(&sc, 2).unwrap();
    let n = sim.nodes().n_owned;
    let free: Vec<(usize, usize)> = (0..n)
        .filter(|&i| !is_held(&sim, i))
        .flat_map(|i| (0..3).map(move |d| (i, d)))
        .collect();
    let force = |sim: &Simulation, i: usize, d: usize| {
        let nd = sim.nodes();
        nd.density[i] * nd.volume(i) * nd.acceleration[i][d]
    };
    // Body forces alone: the forces at the reference state.
    sim.refresh();
    let load = DVector::from_iterator(free.len(), free.iter().map(|&(i, d)| force(&sim, i, d)));
    let h = 1e-10;
    let mut k = DMatrix::zeros(free.len(), free.len());
    for (col, &(i, d)) in free.iter().enumerate() {
        let mut column = [vec![0.0; free.len()], vec![0.0; free.len()]];
        for (s, sign) in [1.0, -1.0].into_iter().enumerate() {
            sim.nodes_mut().state[i][d] = sim.nodes().reference[i][d] + sign * h;
            sim.refresh();
            for (row, &(j, e)) in free.iter().enumerate() {
                column[s][row] = force(&sim, j, e);
            }
        }
        sim.nodes_mut().state[i][d] = sim.nodes().reference[i][d];
        for row in 0..free.len() {
            k[(row, col)] = -(column[0][row] - column[1][row]) / (2.0 * h);
        }
    }
    let u = k
        .lu()
        .solve(&load)
        .expect("a held bar's stiffness is regular");
    let mut out = vec![[0.0; 3]; n];
    for (row, &(i, d)) in free.iter().enumerate() {
        out[i][d] = u[row];
    }
    out
}

/// Displacements [m] of the owned nodes.
fn displacements(sim: &Simulation) -> Vec<[f64; 3]> {
    let nd = sim.nodes();
    (0..nd.n_owned)
        .map(|i| [0, 1, 2].map(|d| nd.state[i][d] - nd.reference[i][d]))
        .collect()
}

/// The largest difference of two displacement fields over the largest displacement.
fn worst(a: &[[f64; 3]], b: &[[f64; 3]]) -> f64 {
    let top = b.iter().flatten().fold(0.0f64, |m, x| m.max(x.abs()));
    let diff = a
        .iter()
        .flatten()
        .zip(b.iter().flatten())
        .fold(0.0f64, |m, (x, y)| m.max((x - y).abs()));
    diff / top
}

#[test]
fn a_bar_under_an_end_load_relaxes_to_the_lattice_solution() {
    // Law: K u = f, K the lattice's own stiffness matrix. Tolerance 1 % of the largest
    // displacement (the bound); the residual at 1e-6 of the load leaves ~1e-5.
    for t in [[1e5, 0.0, 0.0], [0.0, 2e4, 0.0]] {
        let mut sc = end_loaded_bar([16, 4, 4], t);
        sc.solver = relaxation(1e-6);
        let mut sim = Simulation::new(&sc, 2).unwrap();
        sim.run(1);
        assert!(sim.fault().is_none(), "{:?}", sim.fault());
        let relaxed = displacements(&sim);
        let direct = direct_solution(&sc);
        let report = sim.relaxation_report().unwrap();
        let w = worst(&relaxed, &direct);
        eprintln!(
            "traction {t:?}: {} iterations, residual {:.2e}, worst difference {w:.2e}",
            report.iterations, report.last_residual
        );
        assert!(w < 1e-2, "relaxed against direct: {w:e}");
        // The traction rises from nothing over the load step (quasi-static): its work is
        // what the bar stores, ½ f·u, not f·u.
        let o = sim.observables();
        let (work, stored) = (o.ledger.work(), o.strain_energy);
        eprintln!("  work {work:.6e} J, stored {stored:.6e} J");
        assert!(
            (work - stored).abs() < 1e-4 * stored,
            "work {work:e} J against stored {stored:e} J"
        );
    }
}

/// The tip deflection [m] of the cantilever in `sim`: the mean y-displacement of the
/// nodes at its free end (x > `x_tip`).
fn tip_deflection(sim: &Simulation, x_tip: f64) -> f64 {
    let nd = sim.nodes();
    let tip: Vec<usize> = (0..nd.n_owned)
        .filter(|&i| nd.reference[i][0] > x_tip)
        .collect();
    tip.iter()
        .map(|&i| nd.state[i][1] - nd.reference[i][1])
        .sum::<f64>()
        / tip.len() as f64
}

#[test]
fn a_cantilever_under_a_tip_load_bends_as_beam_theory_says() {
    // Law: Timoshenko's cantilever, δ = F L³/(3 E I) + F L/(κ G A), at PMB's ν = 1/4
    // (E = 3k(1 − 2ν) = 1.5 k, G = E / 2.5, κ = 5/6), L from the clamp's face to the
    // load's centroid. Tolerance 5 %: the surface correction restores the modulus at the
    // faces to about 2 %, and the clamp (three held layers, not a rigid wall) and the
    // load spread over a horizon add the rest.
    let dx = 1e-3;
    let (n, m) = ([40, 6, 6], 3.0);
    let t = 1e5; // [Pa] on the end face, along y
    let mut sc = end_loaded_bar(n, [0.0, t, 0.0]);
    sc.surface_correction = true;
    sc.solver = relaxation(1e-7);
    let mut sim = Simulation::new(&sc, 2).unwrap();
    sim.run(1);
    assert!(sim.fault().is_none(), "{:?}", sim.fault());
    let (l_bar, h) = (n[0] as f64 * dx, n[1] as f64 * dx);
    let force = t * h * h;
    let length = (l_bar - 0.5 * m * dx) - 3.0 * dx;
    let e = 1.5 * 14.9e9;
    let (inertia, area) = (h.powi(4) / 12.0, h * h);
    let theory = force * length.powi(3) / (3.0 * e * inertia)
        + force * length / (5.0 / 6.0 * e / 2.5 * area);
    let delta = tip_deflection(&sim, l_bar - 1.5 * dx);
    let report = sim.relaxation_report().unwrap();
    eprintln!(
        "cantilever: δ = {delta:.4e} m, beam theory {theory:.4e} m ({:+.2} %), {} iterations",
        100.0 * (delta / theory - 1.0),
        report.iterations
    );
    assert!(
        (delta / theory - 1.0).abs() < 0.05,
        "δ = {delta:e}, theory {theory:e}"
    );
}

#[test]
fn the_relaxed_state_is_where_a_damped_dynamic_run_comes_to_rest() {
    // Law: the static solution is the rest state of any damped dynamics. The explicit run
    // is damped by hand (v ← v e^(−Δt/τ) each step, τ about the bar's slowest period over
    // 2π) until its velocities are 1e-6 of their peak. Tolerance 1e-4 of the largest
    // displacement: the dynamic run stops within ~1e-5 of rest, the relaxation at 1e-7.
    let mut sc = end_loaded_bar([16, 4, 4], [0.0, 2e4, 0.0]);
    sc.solver = relaxation(1e-7);
    let mut relaxed = Simulation::new(&sc, 2).unwrap();
    relaxed.run(1);
    sc.solver = Solver::Explicit;
    let mut dynamic = Simulation::new(&sc, 2).unwrap();
    let damp = (-dynamic.dt() / 20e-6).exp();
    let mut steps = 0;
    let mut peak = 0.0f64;
    loop {
        dynamic.run(10);
        steps += 10;
        let nd = dynamic.nodes_mut();
        let mut fastest = 0.0f64;
        for v in nd.velocity.iter_mut() {
            for c in v.iter_mut() {
                *c *= damp.powi(10);
                fastest = fastest.max(c.abs());
            }
        }
        peak = peak.max(fastest);
        if fastest < 1e-6 * peak || steps > 100_000 {
            break;
        }
    }
    let w = worst(&displacements(&dynamic), &displacements(&relaxed));
    eprintln!(
        "damped dynamics at rest after {steps} steps; the relaxation took {} iterations: worst difference {w:.2e}",
        relaxed.relaxation_report().unwrap().iterations
    );
    assert!(w < 1e-4, "relaxed against damped dynamics: {w:e}");
}

/// Positions, velocities and bond weights as bits.
fn bits(sim: &Simulation) -> (Vec<u64>, Vec<u16>) {
    let nd = sim.nodes();
    let state = nd
        .state
        .iter()
        .flatten()
        .chain(nd.velocity.iter().flatten());
    (
        state.map(|x| x.to_bits()).collect(),
        sim.bonds().weight.clone(),
    )
}

#[test]
fn a_notch_grows_in_load_steps_with_the_same_bits_on_any_thread_count_and_after_a_resume() {
    // Determinism: every norm and quotient is an exact sum, so 1 and 2 threads give the
    // same iterations and the same state, bit for bit, and so does a run resumed from a
    // checkpoint written between load steps. Physics: the reaction grows linearly until
    // the first bond breaks, then the notch runs through and the reaction falls below 1 %
    // of its peak; the loads' work is what the bonds store, what breaking took and what
    // relaxing after breaks took, to 1e-3 of the work.
    let (sc, steps) = (notched_bar_pulled(24), 30);
    let mut one = Simulation::new(&sc, 1).unwrap();
    let mut two = Simulation::new(&sc, 2).unwrap();
    let mut forces = Vec::new();
    let mut resumed = None;
    for step in 0..steps {
        one.run(1);
        two.run(1);
        assert!(one.fault().is_none(), "{:?}", one.fault());
        assert_eq!(
            bits(&one),
            bits(&two),
            "1 and 2 threads differ at load step {step}"
        );
        forces.push(one.region_loads()[1].force[0]);
        if step == 10 {
            let mut r = Simulation::new(&sc, 2).unwrap();
            r.restore_state(&one.save_state().unwrap()).unwrap();
            resumed = Some(r);
        }
    }
    let mut resumed = resumed.unwrap();
    resumed.run(steps as u64 - 11);
    assert_eq!(bits(&resumed), bits(&one), "resumed run differs");
    assert_eq!(resumed.relaxation_report(), one.relaxation_report());
    let peak = forces.iter().cloned().fold(0.0, f64::max);
    let first = forces[0];
    let o = one.observables();
    eprintln!(
        "reaction per load step [N]: {forces:.3?}; broken bond ends {}",
        o.broken_bond_ends
    );
    for (k, f) in forces.iter().enumerate().take(3) {
        // Linear to the bonds' turning and the bar's narrowing, ~ the strain (1e-4).
        assert!(
            (f / ((k + 1) as f64 * first) - 1.0).abs() < 1e-3,
            "not linear at step {k}: {f}"
        );
    }
    let last = forces[steps - 1];
    assert!(
        one.first_break_time().is_some() && last.abs() < 0.01 * peak,
        "the notch has not run through"
    );
    let l = o.ledger;
    let balance = l.work() - (o.strain_energy + l.broken + l.damped);
    eprintln!(
        "work {:.4e} J = strain {:.4e} + broken {:.4e} + relaxed away {:.4e}, off by {balance:.2e} J",
        l.work(),
        o.strain_energy,
        l.broken,
        l.damped
    );
    assert!(
        balance.abs() < 1e-3 * l.work(),
        "energy balance off by {balance:e} J"
    );
}
