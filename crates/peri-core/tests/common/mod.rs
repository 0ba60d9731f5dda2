//! Scenario builders shared by the verification tests.
#![allow(dead_code)]

use peri_core::{
    Amplitude, Body, BoundaryCondition, Failure, NodeSource, PmbMaterial, Scenario, Shape,
    Simulation, Vec3,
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

/// A notched glass bar `nx` × 6 × 4 mm (Δx = 1 mm), its notch 3 mm deep at mid-length,
/// pulled apart 1 µm a load step at each end (grips three layers long), relaxed to 1e-6
/// of the load in each.
pub fn notched_bar_pulled(nx: usize) -> Scenario {
    let dx = 1e-3;
    let l = nx as f64 * dx;
    let mut sc = block(nx, 6, 4, dx, Failure::CriticalStretch(1e-3));
    sc.pre_cracks = vec![peri_core::PreCrack {
        origin: Vec3::new(0.5 * l, -1e-3, -1e-3),
        edge_a: Vec3::new(0.0, 3e-3, 0.0),
        edge_b: Vec3::new(0.0, 0.0, 6e-3),
    }];
    let pull = |x0: f64, x1: f64, v: f64| BoundaryCondition::Velocity {
        region: cuboid([x0, -1.0, -1.0], [x1, 1.0, 1.0]),
        velocity: [v, 0.0, 0.0],
        components: [true, false, false],
        amplitude: Amplitude::constant(),
    };
    sc.boundary_conditions = vec![pull(-1.0, 3.0 * dx, -1e-6), pull(l - 3.0 * dx, 1.0, 1e-6)];
    sc.solver = peri_core::Solver::Relaxation(peri_core::Relaxation {
        tolerance: 1e-6,
        max_iterations: 200_000,
        load_step: 1.0,
        cycles: None,
    });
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

/// Sets y = X + u(X) for every node and recomputes forces (and breakage).
pub fn impose(sim: &mut Simulation, u: impl Fn([f64; 3]) -> [f64; 3]) {
    let nodes = sim.nodes_mut();
    for (y, x) in nodes.state.iter_mut().zip(&nodes.reference) {
        let d = u(*x);
        for k in 0..3 {
            y[k] = x[k] + d[k];
        }
    }
    sim.refresh();
}

/// Work [J] done pulling the half x > L/2 of `sc`, a slab `nx` layers of `dx` [m] thick
/// along x, rigidly away from the other half until every bond across is broken,
/// integrated (trapezoid) over 2000 static increments; and the force left on that half at
/// the end [N], which the caller holds to its bound.
pub fn separation_work(sc: &Scenario, nx: usize, dx: f64) -> (f64, f64) {
    let mut sim = Simulation::new(sc, 2).unwrap();
    let mid = nx as f64 * dx / 2.0;
    let right: Vec<usize> = (0..sim.nodes().len())
        .filter(|&i| sim.nodes().reference[i][0] > mid)
        .collect();
    let s00 = sim.pairs()[0].critical_stretch;
    // Stiffest bond (|ξ| = Δx along x) breaks at d = s00·Δx; the most oblique at about
    // 9 s00 Δx. Go to 12 s00 Δx.
    let steps = 2000;
    let dd = 12.0 * s00 * dx / steps as f64;
    let force = |sim: &Simulation| -> f64 {
        let nd = sim.nodes();
        right
            .iter()
            .map(|&i| nd.density[i] * nd.volume(i) * nd.acceleration[i][0])
            .sum()
    };
    let mut work = 0.0;
    let mut f_prev = 0.0;
    for k in 1..=steps {
        let d = k as f64 * dd;
        impose(&mut sim, |x| [if x[0] > mid { d } else { 0.0 }, 0.0, 0.0]);
        // The force on the right half pulls it back (negative x); work done on it is −F·dd.
        let f = -force(&sim);
        work += 0.5 * (f + f_prev) * dd;
        f_prev = f;
    }
    (work, f_prev)
}

/// Kinetic plus strain energy [J].
pub fn total_energy(sim: &Simulation) -> f64 {
    let o = sim.observables();
    o.kinetic_energy + o.strain_energy
}

/// KE + W − (Δt²/8) Σ m|a|²: with v_{n±½} = v_n ± ½Δt a_n this is ½ Σ m v_{n−½}·v_{n+½} + W,
/// the quantity leapfrog conserves exactly for a linear system; the plain KE + W of
/// velocity Verlet oscillates by (ωΔt)²/4 of the energy in each mode.
pub fn shadow_energy(sim: &Simulation) -> f64 {
    let nd = sim.nodes();
    let h2 = sim.dt() * sim.dt();
    let a2: f64 = (0..nd.n_owned)
        .map(|i| {
            let a = nd.acceleration[i];
            nd.density[i] * nd.volume(i) * (a[0] * a[0] + a[1] * a[1] + a[2] * a[2])
        })
        .sum();
    total_energy(sim) - h2 / 8.0 * a2
}
