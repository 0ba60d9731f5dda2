//! Prescribed-path indenters: the reaction they report is the force they put on the
//! nodes, and pressed slowly into a slab it is the slab's stress.

mod common;

use common::*;
use peri_core::{BoundaryCondition, Failure, Indenter, RigidShape, Scenario, Simulation, Waypoint};

fn waypoint(time: f64, z: f64, xy: f64) -> Waypoint {
    Waypoint {
        time,
        position: [xy, xy, z],
    }
}

#[test]
fn the_reaction_is_the_impulse_the_nodes_receive() {
    // A sphere indenter driven at 20 m/s into a free block. Bond forces cancel in pairs,
    // so Σ m v must equal minus the sum of the impulses the indenter reports, step by
    // step; tolerance 1e-10 relative to the final momentum. Where no node takes contact
    // substeps, a step's impulse is the trapezoid Δt·(F_n + F_{n+1})/2 of the reported
    // force, which the first steps check.
    let (n, dx) = (10usize, 1e-3);
    let mut sc = block(n, n, n, dx, Failure::Unbreakable);
    let top = n as f64 * dx;
    let (r, c) = (3e-3, 5e-3);
    sc.indenters.push(Indenter {
        name: "tip".into(),
        shape: RigidShape::Sphere { radius: r },
        path: vec![
            waypoint(0.0, top + r - 0.3 * dx, c),
            waypoint(1e-3, top + r - 0.3 * dx - 0.02, c),
        ],
        stiffness: None,
    });
    let mut sim = Simulation::new(&sc, 2).unwrap();
    let dt = sim.dt();
    let mut impulse = [0.0; 3];
    let mut f_prev = sim.indenters()[0].force;
    let mut trapezoids = 0;
    for _ in 0..150 {
        sim.step();
        let ind = &sim.indenters()[0];
        let trapezoid = [0, 1, 2].map(|k| 0.5 * dt * (f_prev[k] + ind.force[k]));
        if f_prev == [0.0; 3] && ind.force != [0.0; 3] {
            // The first step of contact: the nodes it reaches are barely inside, where
            // the tangent 2Kp of the indenter's law is still too soft for substeps.
            assert_eq!(ind.impulse, trapezoid);
            trapezoids += 1;
        }
        for k in 0..3 {
            impulse[k] += ind.impulse[k];
        }
        f_prev = ind.force;
    }
    assert_eq!(trapezoids, 1, "one first step of contact");
    let p = sim.observables().momentum;
    assert!(p[2] < 0.0, "the indenter pushed the block down");
    let scale = p.iter().map(|x| x.abs()).fold(0.0, f64::max);
    for k in 0..3 {
        let err = (p[k] + impulse[k]).abs() / scale;
        eprintln!(
            "indenter impulse {k}: momentum {:e}, −impulse {:e}, rel. error {err:e}",
            p[k], -impulse[k]
        );
        assert!(err < 1e-10, "component {k}: {err:e}");
    }
}

/// A laterally periodic slab (8 × 8 nodes across, `nz` high, Δx = 1 mm) standing on
/// fixed bottom layers, with a plane indenter above its top face.
fn slab(nz: usize, path: Vec<Waypoint>) -> Scenario {
    let (n, dx) = (8usize, 1e-3);
    let mut sc = block(n, n, nz, dx, Failure::Unbreakable);
    sc.periodic = [Some([0.0, n as f64 * dx]), Some([0.0, n as f64 * dx]), None];
    sc.boundary_conditions.push(BoundaryCondition::Fixed {
        region: cuboid([-1.0, -1.0, -1.0], [1.0, 1.0, 1.0 * dx]),
    });
    sc.indenters.push(Indenter {
        name: "platen".into(),
        shape: RigidShape::Plane {
            normal: [0.0, 0.0, -1.0],
        },
        path,
        stiffness: None,
    });
    sc
}

#[test]
fn a_plane_pressed_slowly_into_a_slab_reports_its_stress() {
    // Uniaxial strain (laterally periodic): σ_zz = M ε_zz with M = k + 4μ/3 = 1.8 k for
    // the PMB's ν = 1/4. The platen moves down 12 μm over 40 μs (about 14 P-wave
    // transits of the 12 mm slab) and holds. Over the hold, the mean reaction per area is
    // compared with M times the mean strain measured from node displacements between
    // two interior layers; tolerance 6 % (the cubic lattice is not isotropic in
    // uniaxial strain, and the ramp leaves a small ringing that the mean mostly removes).
    let (nz, dx, k) = (12usize, 1e-3, 14.9e9);
    let top = nz as f64 * dx - 0.5 * dx;
    let path = vec![waypoint(0.0, top, 0.0), waypoint(40e-6, top - 12e-6, 0.0)];
    let mut sim = Simulation::new(&slab(nz, path), 2).unwrap();
    let steps_ramp = (40e-6 / sim.dt()).ceil() as u64;
    sim.run(steps_ramp);
    let area = (8.0 * dx) * (8.0 * dx);
    let reference = sim.nodes().reference.clone();
    let layer = |z: f64| -> Vec<usize> {
        (0..sim.nodes().n_owned)
            .filter(|&i| (reference[i][2] - z).abs() < 0.1 * dx)
            .collect()
    };
    let (z1, z2) = (3.5 * dx, 8.5 * dx);
    let (l1, l2) = (layer(z1), layer(z2));
    let mean_uz = |sim: &Simulation, l: &[usize]| {
        l.iter()
            .map(|&i| sim.nodes().state[i][2] - reference[i][2])
            .sum::<f64>()
            / l.len() as f64
    };
    let (mut stress, mut strain, mut samples) = (0.0, 0.0, 0.0);
    for _ in 0..200 {
        sim.run(2);
        stress += sim.indenters()[0].force[2] / area;
        strain += -(mean_uz(&sim, &l2) - mean_uz(&sim, &l1)) / (z2 - z1);
        samples += 1.0;
    }
    let (stress, strain) = (stress / samples, strain / samples);
    let modulus = stress / strain;
    eprintln!(
        "platen: σ = {:.4} MPa, ε = {strain:.4e}, σ/ε = {:.3} GPa = {:.4} × 1.8 k",
        stress * 1e-6,
        modulus * 1e-9,
        modulus / (1.8 * k)
    );
    assert!(strain > 2e-4, "the slab is compressed");
    assert!(
        (modulus / (1.8 * k) - 1.0).abs() < 0.06,
        "σ/ε = {modulus:e} Pa, 1.8 k = {:e} Pa",
        1.8 * k
    );
}

#[test]
fn bad_indenter_paths_are_refused() {
    let w = |t| waypoint(t, 0.02, 0.0);
    let sc = slab(6, vec![]);
    assert!(Simulation::new(&sc, 1)
        .err()
        .unwrap()
        .to_string()
        .contains("indenter `platen`: its path has no waypoint"));
    let sc = slab(6, vec![w(1e-6), w(1e-6)]);
    assert!(Simulation::new(&sc, 1)
        .err()
        .unwrap()
        .to_string()
        .contains("time of waypoint 2 of indenter `platen`"));
}
