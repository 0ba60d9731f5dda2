//! A run saved half way and continued in a fresh simulation ends bit for bit where the
//! uninterrupted run ends: breakage, contact, a repeating impactor and an indenter on.

mod common;

use common::*;
use peri_core::{
    BoundaryCondition, ContactSettings, Failure, Impactor, Indenter, RigidShape, Schedule,
    Simulation, Waypoint,
};

fn scenario() -> peri_core::Scenario {
    let mut sc = block(12, 12, 6, 1e-3, Failure::CriticalStretch(2e-3));
    sc.materials[0].compression = 0.25;
    sc.contact = Some(ContactSettings::default());
    sc.boundary_conditions.push(BoundaryCondition::Fixed {
        region: cuboid([-1.0; 3], [1.0, 1.0, 1e-3]),
    });
    sc.impactors.push(Impactor {
        name: "ball".into(),
        shape: RigidShape::Sphere { radius: 2.5e-3 },
        mass: 2e-3,
        position: [6e-3, 6e-3, 8.8e-3],
        velocity: [0.0, 0.0, -20.0],
        stiffness: None,
        schedule: Some(Schedule::new(3)),
    });
    sc.indenters.push(Indenter {
        name: "side".into(),
        shape: RigidShape::Plane {
            normal: [1.0, 0.0, 0.0],
        },
        path: vec![
            Waypoint {
                time: 0.0,
                position: [-0.5e-3, 0.0, 0.0],
            },
            Waypoint {
                time: 1e-4,
                position: [1e-3, 0.0, 0.0],
            },
        ],
        stiffness: None,
    });
    sc
}

fn bits(sim: &Simulation) -> Vec<u64> {
    let nd = sim.nodes();
    let mut v: Vec<u64> = nd.state.iter().flatten().map(|x| x.to_bits()).collect();
    v.extend(nd.velocity.iter().flatten().map(|x| x.to_bits()));
    v.extend(sim.bonds().weight.iter().map(|&w| w as u64));
    for rb in sim.impactors() {
        v.extend(rb.position.iter().chain(&rb.velocity).map(|x| x.to_bits()));
    }
    // The energy ledger goes on where it was, too.
    let l = sim.energy_ledger();
    v.extend(
        [
            l.constraint_work,
            l.body_force_work,
            l.rigid_work,
            l.broken,
            l.damped,
        ]
        .map(f64::to_bits),
    );
    v
}

#[test]
fn a_resumed_run_ends_bitwise_where_the_uninterrupted_one_does() {
    resumes_bitwise(scenario());
}

#[test]
fn a_resumed_lps_run_ends_bitwise_where_the_uninterrupted_one_does() {
    // θ is found anew from the restored positions and bonds, m from the model.
    let mut sc = scenario();
    let (k, mu) = (14.9e9, 8.0e9);
    sc.materials[0] = peri_core::PmbMaterial {
        compression: 0.25,
        ..peri_core::PmbMaterial::lps(
            "lps",
            2200.0,
            (k, mu),
            peri_core::Influence::Unit,
            Failure::CriticalStretch(2e-3),
        )
    };
    resumes_bitwise(sc);
}

fn resumes_bitwise(sc: peri_core::Scenario) {
    let total = 1200;
    let mut whole = Simulation::new(&sc, 2).unwrap();
    whole.run(total);
    let mut first = Simulation::new(&sc, 2).unwrap();
    first.run(total / 2);
    let saved = first.save_state().unwrap();
    drop(first);
    // A fresh model, another thread count: the state alone carries the run on.
    let mut second = Simulation::new(&sc, 1).unwrap();
    second.restore_state(&saved).unwrap();
    second.run(total / 2);
    assert!(whole.observables().broken_bond_ends > 0);
    assert!(whole.contact_rebuilds() > 1);
    assert!(
        !whole.impact_records().is_empty(),
        "an impact should have ended"
    );
    assert_eq!(whole.step_count(), second.step_count());
    assert_eq!(whole.time().to_bits(), second.time().to_bits());
    assert!(bits(&whole) == bits(&second), "the resumed run differs");
    assert_eq!(whole.impact_records(), second.impact_records());
    assert_eq!(whole.contact_rebuilds(), second.contact_rebuilds());
    eprintln!(
        "checkpoint: {} bytes for {} nodes, {} bond ends",
        saved.len(),
        whole.nodes().n_owned,
        whole.bonds().len()
    );
}

#[test]
fn a_state_from_another_model_is_refused() {
    let sc = scenario();
    let mut sim = Simulation::new(&sc, 1).unwrap();
    sim.run(10);
    let saved = sim.save_state().unwrap();
    let other = block(10, 12, 6, 1e-3, Failure::CriticalStretch(2e-3));
    let mut wrong = Simulation::new(&other, 1).unwrap();
    let e = wrong.restore_state(&saved).unwrap_err();
    assert!(e.contains("another deck"), "{e}");
    let e = wrong.restore_state(&saved[..saved.len() / 2]).unwrap_err();
    assert!(
        e.contains("another deck") || e.contains("ends early"),
        "{e}"
    );
    let e = wrong.restore_state(b"hello").unwrap_err();
    assert!(e.contains("not a peri simulation state"), "{e}");
}

#[test]
fn a_damaged_state_is_refused_with_its_section_named_and_changes_nothing() {
    let sc = scenario();
    let mut sim = Simulation::new(&sc, 1).unwrap();
    sim.run(300);
    let saved = sim.save_state().unwrap();
    let info = Simulation::inspect_state(&saved).unwrap();
    assert_eq!(info.step, 300);
    assert_eq!(info.time.to_bits(), sim.time().to_bits());
    let names: Vec<&str> = info.sections.iter().map(|s| s.name.as_str()).collect();
    assert_eq!(
        names,
        [
            "clock",
            "contact ghosts",
            "nodes",
            "energy ledger",
            "bond laws",
            "contact lists",
            "rigid bodies"
        ]
    );
    let mut target = Simulation::new(&sc, 1).unwrap();
    target.run(7);
    let before = bits(&target);
    // One bit flipped anywhere: 97 places spread over the whole file, the tag aside.
    let (mut refused, mut named) = (0, 0);
    for k in 0..97 {
        let at = 8 + k * (saved.len() - 9) / 96;
        let mut bad = saved.clone();
        bad[at] ^= 1 << (k % 8);
        let e = target.restore_state(&bad).unwrap_err();
        refused += 1;
        if names.iter().any(|n| e.contains(&format!("`{n}`"))) {
            named += 1;
        }
        assert!(
            e.contains("damaged") || e.contains("ends early"),
            "byte {at}: {e}"
        );
        assert!(Simulation::inspect_state(&bad).is_err(), "byte {at}");
    }
    eprintln!("{refused} damaged states refused, {named} with their section named");
    assert!(named >= 90, "only {named} of 97 named the section");
    assert_eq!(bits(&target), before, "a refused state changed the model");
    assert_eq!(target.step_count(), 7);
    // The undamaged one still restores.
    target.restore_state(&saved).unwrap();
    assert_eq!(bits(&target), bits(&sim));
}
