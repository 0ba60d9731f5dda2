//! Bad input is refused with a typed error that names the quantity and its value.

mod common;

use common::*;
use peri_core::{
    Amplitude, BoundaryCondition, CoreError, Failure, NodeSource, Scenario, Shape, Simulation,
    Stiffness, Timestep, Vec3,
};

fn refused(sc: &Scenario) -> String {
    match Simulation::new(sc, 1) {
        Ok(_) => panic!("the scenario should be refused"),
        Err(e) => e.to_string(),
    }
}

fn ok() -> Scenario {
    block(4, 4, 4, 1e-3, Failure::CriticalStretch(1e-3))
}

#[test]
fn non_positive_or_non_finite_material_numbers() {
    for (k, expect) in [
        (0.0, "bulk modulus of `glass`"),
        (-1e9, "bulk modulus"),
        (f64::NAN, "NaN"),
    ] {
        let mut sc = ok();
        sc.materials[0].stiffness = Stiffness::BulkModulus(k);
        let e = refused(&sc);
        assert!(e.contains(expect), "{e}");
    }
    let mut sc = ok();
    sc.materials[0].density = -2200.0;
    assert!(refused(&sc).contains("density of material `glass` [kg/m^3] must be positive"));
    let mut sc = ok();
    sc.materials[0].failure = Failure::FractureEnergy(f64::INFINITY);
    assert!(refused(&sc).contains("fracture energy of material `glass`"));
    let mut sc = ok();
    sc.materials[0].compression = -0.1;
    assert!(refused(&sc).contains("compression factor α of material `glass` must be ≥ 0"));
}

#[test]
fn horizon_and_spacing() {
    let mut sc = ok();
    sc.bodies[0].horizon = 0.0;
    assert!(refused(&sc).contains("horizon of body `block` [m] must be positive"));
    let mut sc = ok();
    sc.bodies[0].horizon = 0.5e-3;
    let e = refused(&sc);
    assert!(
        e.contains("smaller than its lattice spacing") && e.contains("5e-4"),
        "{e}"
    );
    let mut sc = ok();
    if let NodeSource::Lattice { spacing, .. } = &mut sc.bodies[0].nodes {
        *spacing = f64::NAN;
    }
    assert!(refused(&sc).contains("lattice spacing of body `block`"));
}

#[test]
fn empty_unbounded_and_broken_shapes() {
    let mut sc = ok();
    sc.bodies[0].nodes = NodeSource::Lattice {
        shape: Shape::Sphere {
            centre: Vec3::zeros(),
            radius: 1e-4,
        },
        spacing: 1e-3,
        anchor: Some(Vec3::repeat(0.5e-3)),
    };
    assert!(matches!(
        Simulation::new(&sc, 1),
        Err(CoreError::EmptyBody { .. })
    ));
    sc.bodies[0].nodes = NodeSource::Lattice {
        shape: Shape::HalfSpace {
            point: Vec3::zeros(),
            normal: Vec3::z(),
        },
        spacing: 1e-3,
        anchor: None,
    };
    assert!(refused(&sc).contains("unbounded"));
    sc.bodies[0].nodes = NodeSource::Lattice {
        shape: cuboid([0.0; 3], [1e-2, f64::INFINITY, 1e-2]),
        spacing: 1e-3,
        anchor: None,
    };
    assert!(refused(&sc).contains("body `block`"));
}

#[test]
fn explicit_nodes_must_agree_and_be_physical() {
    let mut sc = ok();
    sc.bodies[0].nodes = NodeSource::Explicit {
        positions: vec![[0.0; 3], [1e-3, 0.0, 0.0]],
        volumes: vec![1e-9],
    };
    assert!(matches!(
        Simulation::new(&sc, 1),
        Err(CoreError::LengthMismatch { .. })
    ));
    sc.bodies[0].nodes = NodeSource::Explicit {
        positions: vec![[0.0; 3], [1e-3, f64::NAN, 0.0]],
        volumes: vec![1e-9, 1e-9],
    };
    assert!(refused(&sc).contains("position of node 1 of `block`"));
    sc.bodies[0].nodes = NodeSource::Explicit {
        positions: vec![[0.0; 3], [1e-3, 0.0, 0.0]],
        volumes: vec![1e-9, 0.0],
    };
    assert!(refused(&sc).contains("volume of node 1 of `block`"));
}

#[test]
fn references_timesteps_and_regions() {
    let mut sc = ok();
    sc.bodies[0].material = 3;
    assert!(refused(&sc).contains("refers to material #3, but only 1 exist"));
    let mut sc = ok();
    sc.timestep = Timestep::Auto { safety: 1.5 };
    assert!(refused(&sc).contains("safety factor must be in (0, 1]"));
    let mut sc = ok();
    sc.timestep = Timestep::Fixed(0.0);
    assert!(refused(&sc).contains("fixed timestep"));
    let mut sc = ok();
    sc.boundary_conditions.push(BoundaryCondition::Fixed {
        region: cuboid([1.0; 3], [2.0; 3]),
    });
    assert!(refused(&sc).contains("boundary condition 1 (in deck order) selects no node"));
    let mut sc = ok();
    sc.boundary_conditions.push(BoundaryCondition::BodyForce {
        region: cuboid([0.0; 3], [1.0; 3]),
        force_density: [0.0, f64::NAN, 0.0],
        amplitude: Amplitude::constant(),
    });
    assert!(refused(&sc).contains("value of boundary condition #0"));
    let mut sc = ok();
    sc.periodic[0] = Some([0.0, 4e-3]);
    assert!(refused(&sc).contains("more than twice the largest horizon"));
    let mut sc = ok();
    sc.periodic[0] = Some([1e-3, 1.0]);
    assert!(refused(&sc).contains("inside the periodic interval"));
    assert!(Simulation::new(&Scenario::default(), 1).is_err());
}

#[test]
fn a_support_inside_a_body_is_refused_with_its_name() {
    // A floor whose solid side reaches up into the block: its penalty spring would launch
    // every node below its plane (kinetic energy 0.4 J → 1e5 J, every bond broken).
    let mut sc = ok();
    sc.supports.push(peri_core::Support {
        name: "floor".into(),
        shape: peri_core::RigidShape::Plane {
            normal: [0.0, 0.0, 1.0],
        },
        position: [0.0, 0.0, 1.2e-3],
        stiffness: None,
    });
    let e = refused(&sc);
    assert!(
        e.contains("support `floor` starts inside a body") && e.contains("16 nodes"),
        "{e}"
    );
    // At the block's face it only touches: accepted.
    sc.supports[0].position = [0.0, 0.0, 0.0];
    Simulation::new(&sc, 1).unwrap();
}

#[test]
fn coincident_nodes_are_refused_naming_both() {
    // The same node twice in a list (a node file read twice, an exported mesh with
    // duplicates): a bond of zero length, infinitely stiff, Δt = 0 and a run that never ends.
    let mut sc = ok();
    let positions = vec![
        [0.0, 0.0, 0.0],
        [1e-3, 0.0, 0.0],
        [2e-3, 0.0, 0.0],
        [1e-3, 0.0, 0.0],
    ];
    sc.bodies[0].nodes = NodeSource::Explicit {
        volumes: vec![1e-9; positions.len()],
        positions,
    };
    let e = refused(&sc);
    assert!(
        e.contains("node 1 of body `block` and node 3 of body `block`")
            && e.contains("0e0 m apart"),
        "{e}"
    );
    // Two bodies filling the same place.
    let mut sc = ok();
    sc.bodies.push(sc.bodies[0].clone());
    sc.bodies[1].name = "copy".into();
    sc.joins.push([0, 1]);
    let e = refused(&sc);
    assert!(
        e.contains("of body `block` and node 0 of body `copy`"),
        "{e}"
    );
    // The same, not joined: no bond between them, so only the search across bodies sees
    // it (such bodies ran, their mass counted twice and their nodes passing through).
    sc.joins.clear();
    let e = refused(&sc);
    assert!(
        e.contains("node 0 of body `block` and node 0 of body `copy`") && e.contains("0e0 m"),
        "{e}"
    );
    // The copy moved x0 along x (anchored at its own corner, so its lattice moves too).
    let moved = |x0: f64| {
        let mut sc = ok();
        let mut copy = sc.bodies[0].clone();
        copy.name = "copy".into();
        copy.nodes = NodeSource::Lattice {
            shape: cuboid([x0, 0.0, 0.0], [x0 + 4e-3, 4e-3, 4e-3]),
            spacing: 1e-3,
            anchor: None,
        };
        sc.bodies.push(copy);
        Simulation::new(&sc, 1).unwrap().warnings().to_vec()
    };
    // 2.3 mm: two layers of each inside the other, 0.3 mm from the other's nodes. A
    // warning names both bodies and counts the 2 · 32 nodes.
    let w = moved(2.3e-3);
    let overlap = "bodies `block` and `copy` fill the same place: 64 nodes lie closer";
    assert!(w.iter().any(|w| w.contains(overlap)), "{w:?}");
    // 4 mm: face to face, a spacing apart, as bodies that meet are: no warning.
    let w = moved(4e-3);
    assert!(w.iter().all(|w| !w.contains("same place")), "{w:?}");
}

#[test]
fn a_notch_cut_by_difference_keeps_no_bond_across_it() {
    // A 1.5 mm slot (narrower than the 6 mm horizon) through a plate of spacing 2 mm, as
    // in a Kalthoff–Winkler plate: before, thousands of bond ends reached across it.
    let dx = 2e-3;
    let plate = cuboid([0.0; 3], [0.1, 0.06, 8e-3]);
    let slot = cuboid([0.0, 0.02925, -1e-3], [0.05, 0.03075, 9e-3]);
    let mut sc = ok();
    sc.bodies = vec![body(
        "plate",
        0,
        Shape::Difference(Box::new(plate.clone()), Box::new(slot)),
        dx,
        3.0001,
    )];
    let sim = Simulation::new(&sc, 2).unwrap();
    let (nodes, bonds) = (sim.nodes(), sim.bonds());
    let mut across = 0;
    for i in 0..nodes.n_owned {
        for k in bonds.range(i) {
            let (a, b) = (
                nodes.reference[i],
                nodes.reference[bonds.neighbour[k] as usize],
            );
            // Crosses the slot's mid-plane y = 30 mm within its length x < 50 mm.
            if (a[1] - 0.03) * (b[1] - 0.03) < 0.0 {
                let t = (0.03 - a[1]) / (b[1] - a[1]);
                if a[0] + t * (b[0] - a[0]) < 0.05 {
                    across += 1;
                }
            }
        }
    }
    assert_eq!(across, 0, "bond ends across the notch");
    let cuts = sim.cut_bond_ends();
    assert_eq!(cuts.len(), 1);
    assert_eq!(cuts[0].0, "notch 1 of body `plate`");
    assert!(cuts[0].1 > 1000, "{cuts:?}");
    // The slot (29.25–30.75 mm) holds no lattice point (rows at 29 and 31 mm): the plate
    // without it has the same nodes and exactly the cut bonds more.
    sc.bodies[0] = body("plate", 0, plate, dx, 3.0001);
    let whole = Simulation::new(&sc, 2).unwrap();
    assert_eq!(whole.nodes().n_owned, nodes.n_owned);
    assert_eq!(whole.bonds().len(), bonds.len() + cuts[0].1 as usize);
}
