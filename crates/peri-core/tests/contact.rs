//! Short-range contact: separate bodies and fragments do not pass through each other,
//! and contact forces conserve momentum.

mod common;

use common::*;
use peri_core::{BoundaryCondition, ContactSettings, Failure, Scenario, Simulation};

/// Two 8 × 8 × 8 blocks 1 mm apart closing at 2 × 60 m/s, breakable.
fn collision(contact: bool) -> Scenario {
    let dx = 1e-3;
    let mut sc = block(8, 8, 8, dx, Failure::CriticalStretch(2e-3));
    let mut other = sc.bodies[0].clone();
    other.name = "other".into();
    other.nodes = peri_core::NodeSource::Lattice {
        shape: cuboid([9e-3, 0.0, 0.0], [17e-3, 8e-3, 8e-3]),
        spacing: dx,
        anchor: None,
    };
    sc.bodies.push(other);
    sc.boundary_conditions = vec![
        BoundaryCondition::InitialVelocity {
            region: cuboid([-1.0; 3], [8.5e-3, 1.0, 1.0]),
            velocity: [60.0, 0.0, 0.0],
        },
        BoundaryCondition::InitialVelocity {
            region: cuboid([8.5e-3, -1.0, -1.0], [1.0; 3]),
            velocity: [-60.0, 0.0, 0.0],
        },
    ];
    sc.contact = contact.then(ContactSettings::default);
    sc
}

/// The least distance between a node of body 0 and one of body 1 [m].
fn closest_approach(sim: &Simulation) -> f64 {
    let nd = sim.nodes();
    let (a, b): (Vec<usize>, Vec<usize>) = (0..nd.n_owned).partition(|&i| nd.body[i] == 0);
    let mut best = f64::INFINITY;
    for &i in &a {
        for &j in &b {
            let d: f64 = (0..3)
                .map(|k| (nd.state[i][k] - nd.state[j][k]).powi(2))
                .sum();
            best = best.min(d);
        }
    }
    best.sqrt()
}

#[test]
fn colliding_blocks_never_interpenetrate() {
    // Law: contact keeps unbonded nodes at least about the contact distance 1.35Δx apart
    // under load; the bound is 0.5Δx. Without contact the blocks pass through.
    let dx = 1e-3;
    for contact in [true, false] {
        let mut sim = Simulation::new(&collision(contact), 2).unwrap();
        let mut least = f64::INFINITY;
        // 1 mm gap closes in 8 µs; follow the collision for 40 µs more.
        while sim.time() < 50e-6 {
            sim.run(5);
            least = least.min(closest_approach(&sim));
        }
        eprintln!(
            "contact {contact}: closest approach {:.3} Δx, {} list rebuilds",
            least / dx,
            sim.contact_rebuilds()
        );
        if contact {
            assert!(least > 0.5 * dx, "nodes came within {:.3} Δx", least / dx);
            assert!(
                sim.contact_rebuilds() > 1,
                "the pair list should follow the motion"
            );
        } else {
            assert!(
                least < 0.5 * dx,
                "without contact the blocks should interpenetrate"
            );
        }
    }
}

#[test]
fn contact_conserves_momentum_and_is_thread_independent() {
    let run = |threads| {
        let mut sim = Simulation::new(&collision(true), threads).unwrap();
        let p0 = sim.observables().momentum;
        sim.run(300);
        (p0, sim)
    };
    let (p0, a) = run(1);
    let (_, b) = run(2);
    let o = a.observables();
    // Σ m|v| initially: 2 blocks × 512 nodes × ρ V × 60 m/s.
    let scale = 2.0 * 512.0 * 2200.0 * 1e-9 * 60.0;
    for k in 0..3 {
        let err = (o.momentum[k] - p0[k]).abs() / scale;
        eprintln!("momentum {k}: relative change {err:e}");
        assert!(err < 1e-12, "component {k}: {err:e}");
    }
    assert!(o.broken_bond_ends > 0, "the collision should break bonds");
    let bits = |s: &Simulation| {
        s.nodes()
            .state
            .iter()
            .flatten()
            .map(|x| x.to_bits())
            .collect::<Vec<_>>()
    };
    assert!(
        bits(&a) == bits(&b),
        "contact results differ between 1 and 2 threads"
    );
}
