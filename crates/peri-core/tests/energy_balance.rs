//! The energy balance: kinetic + strain + contact + what broken bonds and damping took
//! equals the initial energy plus the work of the boundary conditions, body forces and
//! indenters, on runs that break bonds, pull, push and rest.

mod common;

use common::*;
use peri_core::{
    Amplitude, BoundaryCondition, BreakOrder, Failure, Impactor, RigidShape, Simulation, Timestep,
};

/// Runs `steps` steps in chunks of `every`, returning the largest |residual| [J] of the
/// balance seen and the simulation.
fn worst_residual(mut sim: Simulation, steps: u64, every: u64) -> (f64, Simulation) {
    let mut worst = 0.0f64;
    for _ in 0..steps / every {
        sim.run(every);
        worst = worst.max(sim.observables().energy_residual().abs());
    }
    (worst, sim)
}

/// The common pulled bar, breaking at stretch `s0` (none with `None`), at the step
/// safety factor `safety`.
fn pulled_bar(s0: Option<f64>, safety: f64, order: BreakOrder) -> Simulation {
    let mut sc = common::pulled_bar(s0.map_or(Failure::Unbreakable, Failure::CriticalStretch));
    sc.timestep = Timestep::Auto { safety };
    sc.break_order = order;
    Simulation::new(&sc, 2).unwrap()
}

#[test]
fn a_bar_pulled_elastically_takes_the_work_and_the_impulse_of_its_grips() {
    // Unbreakable: the balance closes to the step's error, and the grips' reactions are
    // what changes the bar's momentum (trapezoid over every step).
    let mut sim = pulled_bar(None, 0.8, BreakOrder::NextStep);
    let (e0, p0) = (sim.observables().total_energy(), sim.observables().momentum);
    let reaction = |sim: &Simulation| sim.region_loads().iter().map(|r| r.force[0]).sum::<f64>();
    let (mut impulse, mut before) = (0.0, reaction(&sim));
    let mut worst = 0.0f64;
    let steps = (40e-6 / sim.dt()) as u64;
    for k in 0..steps {
        sim.step();
        let now = reaction(&sim);
        impulse += 0.5 * sim.dt() * (before + now);
        before = now;
        if k % 20 == 0 {
            worst = worst.max(sim.observables().energy_residual().abs());
        }
    }
    let o = sim.observables();
    let loads = sim.region_loads();
    let dp = o.momentum[0] - p0[0];
    eprintln!(
        "elastic pull: work {:.4e} J (fixed {:e}), energy {:.4e} J, worst residual {worst:.3e} J; momentum change {dp:.4e} vs reactions' impulse {impulse:.4e} kg·m/s; reactions now {:.3} N, {:.3} N",
        o.ledger.work(),
        loads[0].work,
        o.total_energy() - e0,
        loads[0].force[0],
        loads[1].force[0]
    );
    assert_eq!(loads[0].work, 0.0, "a fixed grip does no work");
    assert!(
        loads[1].work > 0.0 && loads[1].force[0] > 0.0,
        "the grip pulls"
    );
    assert_eq!(o.ledger.constraint_work, loads[0].work + loads[1].work);
    assert!(worst < 1e-3 * o.ledger.work(), "residual {worst:e} J");
    assert!((dp / impulse - 1.0).abs() < 2e-3, "{dp:e} vs {impulse:e}");
}

#[test]
fn a_bar_pulled_apart_dissipates_what_its_broken_bonds_held() {
    // The bonds that break take the energy they held at the break, and the work their
    // force does in the step they break in (½ F·Δy: on into the next drift when a bond
    // still acts in that step, next_step; in the drift just made when it is gone at once,
    // same_step). Counted with the step's own drift for the next one, the balance misses
    // by a second-order term: a quarter as much at half the step. (Without the work term
    // it missed by 12 % of the broken bonds' energy at safety 0.8, halving with the step.)
    let residual = |safety: f64, order: BreakOrder| {
        let mut sim = pulled_bar(Some(1e-3), safety, order);
        sim.run((40e-6 / sim.dt()) as u64);
        let o = sim.observables();
        assert!(o.broken_bond_ends > 1000 && o.ledger.broken > 0.0);
        (o.energy_residual(), o.ledger.broken)
    };
    for order in [BreakOrder::NextStep, BreakOrder::SameStep] {
        let (coarse, broken) = residual(0.8, order);
        let (fine, _) = residual(0.4, order);
        eprintln!(
            "{order:?}: broken {broken:.4e} J, residual {coarse:.3e} J at safety 0.8, {fine:.3e} J at 0.4"
        );
        assert!(coarse.abs() < 0.03 * broken, "{coarse:e} J of {broken:e} J");
        let ratio = (fine / coarse).abs();
        assert!(ratio < 0.4, "halving the step: {ratio}");
    }
}

#[test]
fn a_ball_striking_twice_with_a_damped_rest_between_balances_its_energy() {
    // A 2 g ball at 15 m/s on a 14 × 14 × 8 mm block fixed at its base, twice, with a
    // 40 µs rest at τ = 8 µs between; it breaks bonds each time, and each time it is put
    // back the energy it takes away and is given counts as work.
    let top = 8e-3;
    let mut sc = block(14, 14, 8, 1e-3, Failure::CriticalStretch(1.5e-3));
    sc.impactors.push(Impactor {
        name: "ball".into(),
        shape: RigidShape::Sphere { radius: 3e-3 },
        mass: 0.002,
        position: [7e-3, 7e-3, top + 3.3e-3],
        velocity: [0.0, 0.0, -15.0],
        stiffness: None,
        schedule: Some(peri_core::Schedule {
            rest: Some(peri_core::Rest {
                time: 40e-6,
                decay: 8e-6,
            }),
            ..peri_core::Schedule::new(2)
        }),
    });
    sc.boundary_conditions.push(BoundaryCondition::Fixed {
        region: cuboid([-1.0; 3], [1.0, 1.0, 1e-3]),
    });
    sc.stop_after_impacts = true;
    // At safety 0.4 the contact is resolved: at the default 0.8 the balance misses by up to
    // 2.2 % of the ball's energy during the second impact, and the bonds broken hold 2.9
    // times what they do at 0.2 (0.6: 0.4 %, 1.5 times); at 0.4, 0.5 % and 1.08 times.
    sc.timestep = Timestep::Auto { safety: 0.4 };
    let sim = Simulation::new(&sc, 2).unwrap();
    let e0 = sim.observables().total_energy();
    let (worst, sim) = worst_residual(sim, 40_000, 20);
    let l = sim.observables().ledger;
    eprintln!(
        "two impacts: initial {e0:.4e} J, broken {:.4e} J, damped {:.4e} J, put back {:.4e} J, worst residual {worst:.3e} J ({} impacts)",
        l.broken,
        l.damped,
        l.rigid_work,
        sim.impact_records().len()
    );
    assert_eq!(sim.impact_records().len(), 2);
    assert!(l.broken > 0.0 && l.damped > 0.0);
    assert_eq!(l.constraint_work, 0.0, "the fixed base does no work");
    assert!(worst < 0.01 * e0, "residual {worst:e} J of {e0:e} J");
}

#[test]
fn a_body_force_layer_does_the_work_its_nodes_move_through() {
    // A free 10 × 10 × 6 mm block pushed by a body force on its top layer: its momentum
    // grows as the force's impulse, and its energy as the force's work.
    let mut sc = block(10, 10, 6, 1e-3, Failure::Unbreakable);
    let b = -2e10;
    sc.boundary_conditions.push(BoundaryCondition::BodyForce {
        region: cuboid([-1.0, -1.0, 5e-3], [1.0; 3]),
        force_density: [0.0, 0.0, b],
        amplitude: Amplitude::constant(),
    });
    let sim = Simulation::new(&sc, 2).unwrap();
    let steps = 400;
    let dt = sim.dt();
    let (worst, sim) = worst_residual(sim, steps, 20);
    let o = sim.observables();
    // The layer: 10 × 10 nodes of 1 mm³.
    let impulse = b * 100.0 * 1e-9 * dt * steps as f64;
    eprintln!(
        "body force: work {:.4e} J, energy {:.4e} J, worst residual {worst:.3e} J, momentum {:.4e} vs impulse {impulse:.4e}",
        o.ledger.body_force_work,
        o.total_energy(),
        o.momentum[2]
    );
    assert!((o.momentum[2] / impulse - 1.0).abs() < 1e-9);
    assert!(o.ledger.body_force_work > 0.0);
    assert!(worst < 1e-3 * o.ledger.body_force_work);
}
