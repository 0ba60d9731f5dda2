//! Bad input is refused with a typed error that names the quantity and its value.

mod common;

use common::*;
use peri_core::{
    BoundaryCondition, CoreError, Failure, NodeSource, Scenario, Shape, Simulation, Stiffness,
    Timestep, Vec3,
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
    assert!(refused(&sc).contains("boundary condition #0 selects no node"));
    let mut sc = ok();
    sc.boundary_conditions.push(BoundaryCondition::BodyForce {
        region: cuboid([0.0; 3], [1.0; 3]),
        force_density: [0.0, f64::NAN, 0.0],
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
