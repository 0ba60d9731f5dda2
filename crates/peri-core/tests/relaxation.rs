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
    }
}
