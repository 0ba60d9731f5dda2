//! When a broken bond stops acting: EMU's and LAMMPS' order (the bond pulls in the step
//! in which it is found past its threshold, and is gone from the next) by default, and
//! the same-step order as a run option.

mod common;

use common::*;
use peri_core::{
    Amplitude, BoundaryCondition, BreakOrder, Failure, Scenario, Simulation, Timestep,
};

/// Two nodes 1 mm apart, one bond (δ = 1.5 Δx): the left pulled at 5 m/s, the right free.
fn pair(order: BreakOrder) -> Scenario {
    let dx = 1e-3;
    let mut sc = block(2, 1, 1, dx, Failure::CriticalStretch(1e-3));
    sc.bodies[0].horizon = 1.5 * dx;
    sc.boundary_conditions.push(BoundaryCondition::Velocity {
        region: cuboid([-1.0; 3], [dx, 1.0, 1.0]),
        velocity: [-5.0, 0.0, 0.0],
        components: [true; 3],
        amplitude: Amplitude::constant(),
    });
    sc.break_order = order;
    // 5e-5 of stretch a step: the bond breaks at about the twentieth.
    sc.timestep = Timestep::Fixed(1e-8);
    sc
}

/// The step at which the bond broke, the free node's acceleration along x [m/s²] in
/// that step and in the one before, and its velocity after the run [m/s].
fn pull(order: BreakOrder) -> (u64, f64, f64, f64) {
    let mut sim = Simulation::new(&pair(order), 1).unwrap();
    let free = (0..2)
        .find(|&i| sim.nodes().state[i][0] > 1e-3)
        .expect("the right node");
    let mut before = 0.0;
    for _ in 0..10_000 {
        sim.step();
        let a = sim.nodes().acceleration[free][0];
        if sim.observables().broken_bond_ends > 0 {
            for _ in 0..20 {
                sim.step();
            }
            return (sim.step_count(), a, before, sim.nodes().velocity[free][0]);
        }
        before = a;
    }
    panic!("the bond never broke");
}

#[test]
fn a_bond_found_broken_still_pulls_in_that_step_by_default() {
    let (_, a_next, before_next, v_next) = pull(BreakOrder::NextStep);
    let (_, a_same, before_same, v_same) = pull(BreakOrder::SameStep);
    eprintln!("next step: a = {a_next:e} (before {before_next:e}), then v = {v_next:e}");
    eprintln!("same step: a = {a_same:e} (before {before_same:e}), then v = {v_same:e}");
    // Next step: in the step of the break the bond pulls the free node towards the pulled
    // one, harder than the step before (its stretch grew); same step: no force at all.
    assert!(a_next < before_next && before_next < 0.0);
    assert_eq!(a_same, 0.0);
    // The one more step of pull leaves the free node moving left faster.
    assert!(v_next < v_same && v_same < 0.0);
    // The same step history up to the break: the threshold is last step's in both.
    assert_eq!(before_next, before_same);
}

#[test]
fn the_same_step_order_is_a_run_option_that_changes_fracture() {
    // A block pulled apart: the orders differ in what breaks, and both keep momentum.
    let run = |order| {
        let mut sc = block(12, 6, 4, 1e-3, Failure::CriticalStretch(2e-3));
        for (x0, x1, v) in [(-1.0, 2e-3, -20.0), (10e-3, 1.0, 20.0)] {
            sc.boundary_conditions
                .push(BoundaryCondition::InitialVelocity {
                    region: cuboid([x0, -1.0, -1.0], [x1, 1.0, 1.0]),
                    velocity: [v, 0.0, 0.0],
                });
        }
        sc.break_order = order;
        let mut sim = Simulation::new(&sc, 2).unwrap();
        let p0 = sim.observables().momentum;
        sim.run(300);
        let o = sim.observables();
        for k in 0..3 {
            assert!(
                (o.momentum[k] - p0[k]).abs() < 1e-12 * 0.01,
                "{:?}",
                o.momentum
            );
        }
        o.broken_bond_ends
    };
    let (next, same) = (run(BreakOrder::NextStep), run(BreakOrder::SameStep));
    eprintln!("broken bond ends: next step {next}, same step {same}");
    assert!(next > 0 && same > 0);
    assert_ne!(next, same);
}
