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

#[test]
fn contact_results_do_not_depend_on_when_the_lists_are_rebuilt() {
    // The candidate lists are a cache of who is near whom: a wider skin rebuilds them less
    // often, and the step (which follows the contacts) and every force must come out the
    // same bits, though pairs whose bond broke between two builds sit in another run.
    let run = |skin| {
        let mut sc = collision(true);
        // Contact springs stiff enough to shorten the step where faces touch.
        sc.contact = Some(ContactSettings {
            skin,
            stiffness_factor: 60.0,
        });
        let mut sim = Simulation::new(&sc, 1).unwrap();
        sim.run(400);
        sim
    };
    let (a, b) = (run(0.5), run(1.3));
    eprintln!(
        "rebuilds: {} and {}; broken bond ends {}; steps {:?}",
        a.contact_rebuilds(),
        b.contact_rebuilds(),
        a.observables().broken_bond_ends,
        a.dt_range()
    );
    assert!(a.contact_rebuilds() > b.contact_rebuilds() + 5);
    assert!(a.observables().broken_bond_ends > 1000);
    let (lo, hi) = a.dt_range().unwrap();
    assert!(lo < hi, "the step should follow the contacts");
    let bits = |s: &Simulation| {
        let n = s.nodes();
        n.state
            .iter()
            .flatten()
            .chain(n.velocity.iter().flatten())
            .map(|x| x.to_bits())
            .collect::<Vec<_>>()
    };
    assert!(bits(&a) == bits(&b), "the state depends on the skin");
    assert_eq!(a.time().to_bits(), b.time().to_bits());
    assert_eq!(a.bonds().weight, b.bonds().weight);
}

#[test]
fn an_intact_body_with_contact_on_steps_at_the_bond_only_step() {
    // Inside an intact body every node near another is bonded to it: no contact spring
    // can act, so the step is safety × the bond-only estimate throughout (it once was
    // 0.63 × that for every deck with contact on).
    let mut sc = block(10, 10, 10, 1e-3, Failure::CriticalStretch(2e-2));
    sc.boundary_conditions
        .push(BoundaryCondition::InitialVelocity {
            region: cuboid([-1.0; 3], [3e-3, 1.0, 1.0]),
            velocity: [20.0, 0.0, 0.0],
        });
    sc.contact = Some(ContactSettings::default());
    let safety = match sc.timestep {
        peri_core::Timestep::Auto { safety } => safety,
        _ => unreachable!("the test blocks step by the rule"),
    };
    let mut sim = Simulation::new(&sc, 2).unwrap();
    assert!(sim.adaptive_dt());
    assert_eq!(sim.base_dt(), safety * sim.stable_dt());
    sim.run(200);
    assert_eq!(sim.observables().broken_bond_ends, 0);
    let base = sim.base_dt();
    assert_eq!(sim.dt_range(), Some((base, base)));
    assert_eq!(sim.dt(), base);
}

#[test]
fn colliding_blocks_keep_the_bond_only_step() {
    // Where two faces meet, a face node has fewer bonds than an inner one and only the
    // facing node within contact reach (the diagonal ones are 1.6 Δx off): its bonds and
    // that spring stay below an inner node's bonds, so the bond-only step holds, for
    // intact blocks at 2 × 5 m/s and for blocks that crush each other's faces at 2 × 60
    // m/s (s0 = 2e-3). (Squeezed fragments do shorten it: see `rigid_contact`.)
    // Momentum is kept either way.
    for (speed, breaks) in [(5.0, false), (60.0, true)] {
        let mut sc = collision(true);
        if !breaks {
            sc.materials[0].failure = Failure::Unbreakable;
        }
        for bc in &mut sc.boundary_conditions {
            if let BoundaryCondition::InitialVelocity { velocity, .. } = bc {
                velocity[0] = velocity[0].signum() * speed;
            }
        }
        let mut sim = Simulation::new(&sc, 2).unwrap();
        let base = sim.base_dt();
        assert_eq!(sim.dt(), base, "1 mm apart, nothing touches");
        let mut closest = f64::INFINITY;
        while sim.time() < 2e-3 / speed + 60e-6 {
            sim.run(10);
            closest = closest.min(closest_approach(&sim));
        }
        let shortest = sim.dt_range().unwrap().0;
        eprintln!(
            "{speed} m/s: step {base:.4e} s apart, {shortest:.4e} s at the shortest ({:.3} ×), closest approach {:.3} mm, broken {}",
            shortest / base,
            closest * 1e3,
            sim.observables().broken_bond_ends
        );
        assert!(closest < 1.35e-3, "the blocks should touch");
        assert_eq!(sim.observables().broken_bond_ends > 0, breaks);
        assert_eq!(shortest, base);
        let p = sim.observables().momentum;
        let scale = 2.0 * 512.0 * 2200.0 * 1e-9 * speed;
        assert!(p.iter().all(|x| x.abs() < 1e-12 * scale), "{p:?}");
    }
}

#[test]
fn an_elastic_contact_collision_keeps_its_energy() {
    // Unbreakable blocks at 2 × 5 m/s: contact is a conservative pair potential, so
    // KE + bond energy + contact energy Σ ½ (c_s/δ)(d − r)² V_i V_j stays constant up to
    // the Verlet step's O(Δt²) oscillation; tolerance 1 % of the initial kinetic energy
    // at every sample through the collision and the rebound.
    let mut sc = collision(true);
    sc.materials[0].failure = Failure::Unbreakable;
    for bc in &mut sc.boundary_conditions {
        if let BoundaryCondition::InitialVelocity { velocity, .. } = bc {
            velocity[0] = velocity[0].signum() * 5.0;
        }
    }
    let mut sim = Simulation::new(&sc, 2).unwrap();
    let total = |s: &Simulation| {
        let o = s.observables();
        o.kinetic_energy + o.strain_energy + o.contact_energy
    };
    let e0 = total(&sim);
    let (mut worst, mut peak_contact) = (0.0f64, 0.0f64);
    // The 1 mm gap closes in 100 µs; follow the contact and the rebound.
    while sim.time() < 200e-6 {
        sim.run(10);
        worst = worst.max((total(&sim) - e0).abs() / e0);
        peak_contact = peak_contact.max(sim.observables().contact_energy / e0);
    }
    eprintln!(
        "elastic collision: worst energy error {:.3e} of KE0, peak contact energy {:.3} KE0",
        worst, peak_contact
    );
    assert!(
        peak_contact > 0.01,
        "the blocks must actually press on each other"
    );
    assert!(worst < 0.01, "energy drifted by {worst:e} of KE0");
}
