//! Loads as engineers state them: tractions on a face's outer layer, and velocities, body
//! forces and tractions that follow an amplitude in time (ramp, hold, table). Checked by
//! the impulse and displacement they must give, the reaction a prescribed acceleration
//! takes, the energy balance, overlaps refused, and the same bits for any thread count
//! and across a checkpoint.

mod common;

use common::*;
use peri_core::{
    Amplitude, BoundaryCondition, CoreError, Failure, Scenario, Simulation, Timestep, Vec3,
};

const DX: f64 = 1e-3;
const DT: f64 = 1e-7;

/// A free 24 × 4 × 4 mm glass bar (Δx = 1 mm) stepping at 0.1 µs, with `bcs`.
fn bar(bcs: Vec<BoundaryCondition>) -> Scenario {
    let mut sc = block(24, 4, 4, DX, Failure::Unbreakable);
    sc.timestep = Timestep::Fixed(DT);
    sc.boundary_conditions = bcs;
    sc
}

/// 5 MPa along x on the bar's x = 24 mm face, found in a region four layers deep.
fn end_traction(amplitude: Amplitude) -> BoundaryCondition {
    BoundaryCondition::Traction {
        region: cuboid([20e-3, -1.0, -1.0], [1.0; 3]),
        normal: Vec3::x(),
        depth: None,
        traction: [5e6, 0.0, 0.0],
        amplitude,
    }
}

#[test]
fn a_traction_loads_the_outer_layer_and_pushes_with_its_amplitudes_impulse() {
    // 4 µs up, 6 µs held, 4 µs down: the momentum the bar gains is F·∫a dt, F = t·A =
    // 5 MPa × 16 mm² = 80 N, and on the way up F·t²/(2·rise); the trapezoid of velocity
    // Verlet is exact on a linear load, so only round-off and the kinks between two
    // steps are left.
    let ramp = Amplitude::ramp(4e-6, Some(6e-6), 4e-6);
    let mut sim = Simulation::new(&bar(vec![end_traction(ramp.clone())]), 1).unwrap();
    let load = sim.body_loads()[0];
    assert_eq!(
        load.nodes, 16,
        "the outer layer only, of the four in the region"
    );
    assert!(
        (load.force[0] / 80.0 - 1.0).abs() < 1e-12,
        "{:?}",
        load.force
    );
    assert!((load.area / 16e-6 - 1.0).abs() < 1e-12);
    // Spread three layers deep: three times the nodes, the same force.
    let mut deep = end_traction(ramp.clone());
    if let BoundaryCondition::Traction { depth, .. } = &mut deep {
        *depth = Some(3e-3);
    }
    let spread = Simulation::new(&bar(vec![deep]), 1).unwrap().body_loads()[0];
    assert_eq!(spread.nodes, 48);
    assert!((spread.force[0] / 80.0 - 1.0).abs() < 1e-12, "{spread:?}");
    let mut worst = 0.0f64;
    for (steps, t) in [(30u64, 3e-6), (170, 2e-5)] {
        sim.run(steps - sim.step_count());
        let o = sim.observables();
        let want = 80.0 * ramp.integral(0.0, t);
        eprintln!(
            "traction at {t:e} s: momentum {:.9e} kg·m/s, F∫a {want:.9e}",
            o.momentum[0]
        );
        assert!((o.momentum[0] / want - 1.0).abs() < 1e-9, "{o:?}");
        assert!(o.momentum[1].abs() + o.momentum[2].abs() < 1e-12 * want);
        worst = worst.max(o.energy_residual().abs() / o.ledger.work());
    }
    assert_eq!(
        sim.observables().ledger.body_force_work,
        sim.observables().ledger.work()
    );
    assert!(worst < 1e-3, "energy residual {worst:e} of the work");
}

#[test]
fn a_velocity_ramp_moves_its_nodes_by_its_integral_and_its_reaction_is_m_a() {
    // Every node held: a rigid translation ramped to 2 m/s over 5 µs. Each node has moved
    // by 2 m/s × ∫a dt, the condition's reaction is the bar's mass times the ramp's
    // acceleration (the bonds carry nothing), its work the kinetic energy it gave.
    let ramp = Amplitude::ramp(5e-6, None, 0.0);
    let sc = bar(vec![BoundaryCondition::Velocity {
        region: cuboid([-1.0; 3], [1.0; 3]),
        velocity: [2.0, 0.0, 0.0],
        components: [true, false, false],
        amplitude: ramp.clone(),
    }]);
    let mut sim = Simulation::new(&sc, 1).unwrap();
    let mass = 2200.0 * 24.0 * 16.0 * DX.powi(3);
    sim.run(30);
    let moved = 2.0 * ramp.integral(0.0, sim.time());
    let n = sim.nodes();
    for i in 0..n.n_owned {
        let u = n.state[i][0] - n.reference[i][0];
        assert!(
            (u - moved).abs() < 1e-12 * moved.max(1e-3),
            "node {i}: {u:e} vs {moved:e}"
        );
    }
    let load = sim.region_loads()[0];
    assert!((load.displacement[0] / moved - 1.0).abs() < 1e-12);
    let want = mass * 2.0 / 5e-6;
    eprintln!(
        "velocity ramp: reaction {:.6e} N, m·a {want:.6e} N",
        load.force[0]
    );
    assert!((load.force[0] / want - 1.0).abs() < 1e-9, "{load:?}");
    let o = sim.observables();
    assert!(
        (load.work / o.kinetic_energy - 1.0).abs() < 1e-12,
        "{load:?} {o:?}"
    );
    assert!(o.energy_residual().abs() < 1e-12 * load.work);
    // Past the ramp the velocity is held constant: no more force, no more work.
    sim.run(40);
    let (after, work) = (sim.region_loads()[0], load.work);
    assert!(after.force[0].abs() < 1e-9 * want, "{after:?}");
    assert!((after.work / sim.observables().kinetic_energy - 1.0).abs() < 1e-12);
    assert!(after.work > work);
}

/// The bar with a velocity ramp at one end, a traction table at the other and a body
/// force pulse: every kind of amplitude at once.
fn every_amplitude() -> Scenario {
    let table = Amplitude::table(vec![[0.0, 0.0], [2e-6, 1.0], [2e-6, 0.5], [6e-6, -0.25]]);
    bar(vec![
        BoundaryCondition::Velocity {
            region: cuboid([-1.0; 3], [2e-3, 1.0, 1.0]),
            velocity: [-1.0, 0.5, 0.0],
            components: [true, true, false],
            amplitude: Amplitude::ramp(3e-6, Some(1e-6), 2e-6),
        },
        end_traction(table),
        BoundaryCondition::BodyForce {
            region: cuboid([8e-3, -1.0, -1.0], [12e-3, 1.0, 1.0]),
            force_density: [0.0, 0.0, 4e9],
            amplitude: Amplitude::ramp(1e-6, None, 1e-6),
        },
    ])
}

fn bits(sim: &Simulation) -> Vec<u64> {
    let n = sim.nodes();
    let l = sim.energy_ledger();
    (n.state.iter().flatten())
        .chain(n.velocity.iter().flatten())
        .chain([l.constraint_work, l.body_force_work].iter())
        .map(|x| x.to_bits())
        .collect()
}

#[test]
fn amplitudes_give_the_same_bits_on_any_thread_count_and_across_a_checkpoint() {
    let sc = every_amplitude();
    let mut one = Simulation::new(&sc, 1).unwrap();
    let mut two = Simulation::new(&sc, 2).unwrap();
    one.run(25);
    let saved = one.save_state().unwrap();
    one.run(55);
    two.run(80);
    assert_eq!(bits(&one), bits(&two), "1 and 2 threads");
    let mut resumed = Simulation::new(&sc, 2).unwrap();
    resumed.restore_state(&saved).unwrap();
    resumed.run(55);
    assert_eq!(bits(&one), bits(&resumed), "resumed at step 25");
    let o = one.observables();
    eprintln!(
        "every amplitude: work {:.4e} J, residual {:.3e} J",
        o.ledger.work(),
        o.energy_residual()
    );
    assert!(o.energy_residual().abs() < 2e-3 * o.ledger.work().abs().max(o.kinetic_energy));
}

#[test]
fn loads_of_two_amplitudes_on_one_node_are_refused_and_of_one_amplitude_add() {
    let ramp = Amplitude::ramp(4e-6, None, 0.0);
    let gravity_like = |amplitude| BoundaryCondition::BodyForce {
        region: cuboid([-1.0; 3], [1.0; 3]),
        force_density: [1e9, 0.0, 0.0],
        amplitude,
    };
    let clash = bar(vec![
        end_traction(ramp.clone()),
        gravity_like(Amplitude::ramp(2e-6, None, 0.0)),
    ]);
    match Simulation::new(&clash, 1) {
        Err(
            e @ CoreError::AmplitudesOverlap {
                first: 0,
                second: 1,
                ..
            },
        ) => {
            let msg = e.to_string();
            assert!(msg.contains("conditions 1 and 2"), "{msg}");
        }
        other => panic!("expected AmplitudesOverlap, got {:?}", other.map(|_| ())),
    }
    // One amplitude: the loads add where they meet; a constant one adds to either.
    let sc = bar(vec![
        end_traction(ramp.clone()),
        gravity_like(ramp),
        gravity_like(Amplitude::constant()),
    ]);
    let sim = Simulation::new(&sc, 1).unwrap();
    let n = sim.nodes();
    let end = (0..n.n_owned).find(|&i| n.reference[i][0] > 23e-3).unwrap();
    assert_eq!(n.load_density[end][0], 5e6 / DX + 1e9);
    assert_eq!(n.body_force[end][0], 1e9);
    assert_eq!(sim.body_loads().len(), 3);
}

#[test]
fn no_fail_zones_keep_their_bonds_while_the_rest_breaks() {
    // A bar held at one end and pulled at the other at 4 m/s breaks (s0 = 1e-3); with
    // its grips' thirds in no-fail zones, no node whose every bond has an end in a zone
    // loses one, and the bar still breaks between them; all in one zone, nothing breaks.
    let pulled = |zones: Vec<peri_core::Shape>| {
        let mut sc = pulled_bar(Failure::CriticalStretch(1e-3));
        sc.no_fail = zones;
        let mut sim = Simulation::new(&sc, 1).unwrap();
        sim.run((40e-6 / sim.dt()) as u64);
        sim
    };
    let free = pulled(vec![]).observables().broken_bond_ends;
    let ends = pulled(vec![
        cuboid([-1.0; 3], [8e-3, 1.0, 1.0]),
        cuboid([16e-3, -1.0, -1.0], [1.0; 3]),
    ]);
    let held = ends.observables().broken_bond_ends;
    let n = ends.nodes();
    // Nodes a horizon inside a zone: every bond of theirs has an end in it.
    let deep = (0..n.n_owned).filter(|&i| {
        let x = n.reference[i][0];
        !(8e-3 - 3.1e-3..=16e-3 + 3.1e-3).contains(&x)
    });
    let lost = deep.filter(|&i| ends.damage(i) > 0.0).count();
    eprintln!("no-fail: {free} broken bond ends without zones, {held} with the grips' thirds held");
    assert!(free > 1000 && held > 100, "{free} {held}");
    assert_eq!(lost, 0, "nodes deep in a zone lost bonds");
    let all = pulled(vec![cuboid([-1.0; 3], [1.0; 3])]);
    assert_eq!(all.observables().broken_bond_ends, 0);
}
