//! Scenario builders shared by the verification tests.
#![allow(dead_code)]

use peri_core::{
    Amplitude, Body, BoundaryCondition, Failure, NodeSource, PmbMaterial, Scenario, Shape, Vec3,
};

/// Glass-like PMB material: ρ 2200 kg/m³, k 14.9 GPa.
pub fn glass(failure: Failure) -> PmbMaterial {
    PmbMaterial::new("glass", 2200.0, 14.9e9, failure)
}

/// Axis-aligned box from `min` to `max` [m].
pub fn cuboid(min: [f64; 3], max: [f64; 3]) -> Shape {
    Shape::Box {
        min: Vec3::from(min),
        max: Vec3::from(max),
    }
}

/// A lattice body filling `shape` with spacing `dx` and horizon `m·dx`.
pub fn body(name: &str, material: usize, shape: Shape, dx: f64, m: f64) -> Body {
    Body {
        name: name.into(),
        material,
        horizon: m * dx,
        nodes: NodeSource::Lattice {
            shape,
            spacing: dx,
            anchor: None,
        },
        initial_velocity: [0.0; 3],
    }
}

/// One block of `nx × ny × nz` nodes of spacing `dx`, horizon 3.0001·dx, from the origin.
pub fn block(nx: usize, ny: usize, nz: usize, dx: f64, failure: Failure) -> Scenario {
    let max = [nx as f64 * dx, ny as f64 * dx, nz as f64 * dx];
    Scenario {
        materials: vec![glass(failure)],
        bodies: vec![body("block", 0, cuboid([0.0; 3], max), dx, 3.0001)],
        ..Default::default()
    }
}

/// A 24 × 4 × 4 mm glass bar (Δx = 1 mm) of `failure`, held at x < 2 mm and pulled at
/// 4 m/s along x at x > 22 mm.
pub fn pulled_bar(failure: Failure) -> Scenario {
    let mut sc = block(24, 4, 4, 1e-3, failure);
    sc.boundary_conditions = vec![
        BoundaryCondition::Fixed {
            region: cuboid([-1.0; 3], [2e-3, 1.0, 1.0]),
        },
        BoundaryCondition::Velocity {
            region: cuboid([22e-3, -1.0, -1.0], [1.0; 3]),
            velocity: [4.0, 0.0, 0.0],
            components: [true, false, false],
            amplitude: Amplitude::constant(),
        },
    ];
    sc
}

/// A deterministic pseudo-random number in [−½, ½) from a counter (xorshift).
pub fn noise(seed: &mut u64) -> f64 {
    *seed ^= *seed << 13;
    *seed ^= *seed >> 7;
    *seed ^= *seed << 17;
    (*seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5
}

/// Index of the node nearest to `p`.
pub fn nearest(reference: &[[f64; 3]], p: [f64; 3]) -> usize {
    let d = |x: &[f64; 3]| (0..3).map(|k| (x[k] - p[k]).powi(2)).sum::<f64>();
    (0..reference.len())
        .min_by(|&a, &b| d(&reference[a]).total_cmp(&d(&reference[b])))
        .unwrap()
}
