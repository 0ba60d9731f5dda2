//! Verification against closed-form statics: bulk modulus, fracture energy, the
//! compression-dependent critical stretch, bimaterial interfaces and pre-cracks.
//! Displacements are imposed by hand and forces evaluated with `refresh`, so each test
//! checks the bond law itself, free of dynamics.

mod common;

use common::*;
use peri_core::{
    partial_volume::lattice_calibration, Amplitude, Failure, Interface, PreCrack, Scenario,
    Simulation, Stiffness, Vec3,
};

/// Uniform expansion ε: W = 9kε²/2 at an interior node, so k = 2W/(9ε²).
fn bulk_modulus_at_centre(sc: &Scenario, n: usize, dx: f64) -> f64 {
    let mut sim = Simulation::new(sc, 1).unwrap();
    let eps = 1e-4;
    impose(&mut sim, |x| [eps * x[0], eps * x[1], eps * x[2]]);
    let c = n as f64 * dx / 2.0;
    let centre = nearest(&sim.nodes().reference, [c, c, c]);
    2.0 * sim.strain_energy_density(centre) / (9.0 * eps * eps)
}

#[test]
fn bulk_modulus_is_recovered_at_an_interior_node() {
    // Law: W = 9kε²/2 under uniform expansion ε. Tolerance 2 % (the bound): the
    // lattice calibration makes the ideal lattice sum exact, so what remains is the u16
    // quantisation of β (6e-5) and the f32 reference lengths (1e-7).
    let dx = 1e-3;
    for m in [3.0001f64, 4.0001] {
        let n = 2 * (m.ceil() as usize) + 3;
        let mut sc = block(n, n, n, dx, Failure::Unbreakable);
        sc.bodies[0].horizon = m * dx;
        let k = bulk_modulus_at_centre(&sc, n, dx);
        eprintln!(
            "bulk modulus at δ = {m}Δx: {:+.4} % (uncalibrated lattice sum: 1/κ = {:.4})",
            100.0 * (k / 14.9e9 - 1.0),
            1.0 / lattice_calibration(m)
        );
        assert!((k / 14.9e9 - 1.0).abs() < 0.02, "δ = {m}Δx: k = {k:e} Pa");

        // Without the calibration (c = 18k/(πδ⁴) as given), the lattice sum with β falls
        // short by exactly 1/κ: −10 % at δ = 3Δx. This pins the β ramp and the sum.
        let c0 = 18.0 * 14.9e9 / (std::f64::consts::PI * (m * dx).powi(4));
        sc.materials[0].stiffness = Stiffness::Micromodulus(c0);
        let k_raw = bulk_modulus_at_centre(&sc, n, dx);
        let expect = 14.9e9 / lattice_calibration(m);
        assert!(
            (k_raw / expect - 1.0).abs() < 1e-3,
            "δ = {m}Δx: uncalibrated k = {k_raw:e}"
        );
    }
}

/// Work [J] done pulling the half x > L/2 of a PMB slab rigidly away from the other half
/// until every bond across is broken, and the section's area [m²].
fn separation_work_pmb(ny: usize, dx: f64, g: f64) -> (f64, f64) {
    // Three layers each side: every bond across the mid-plane (δ = 3Δx) is present.
    let nx = 6;
    let (work, f_end) = separation_work(&block(nx, ny, ny, dx, Failure::FractureEnergy(g)), nx, dx);
    // Residual forces of the f32 reference lengths (~1e-8 strain) do not cancel exactly.
    assert!(
        f_end.abs() < 1e-12,
        "every bond across must be broken at the end: F = {f_end}"
    );
    (work, (ny as f64 * dx).powi(2))
}

#[test]
fn work_to_separate_two_halves_equals_the_fracture_energy() {
    // Law: seed eq. 12, s00 = sqrt(5G/(9kδ)), makes the energy of the bonds across a plane
    // per unit area equal G. Free lateral edges miss some bonds; for an N × N section the
    // work is exactly quadratic in N (pairs (N−|b|)(N−|c|) per bond offset), so two widths
    // extrapolate to the infinite plane. Tolerance 5 % (the bound); the lattice
    // sum itself is 3 % under at δ = 3Δx (κ·0.873 = 0.970), and the increments add < 0.5 %.
    let (dx, g) = (1e-3, 10.0);
    let (w1, a1) = separation_work_pmb(12, dx, g);
    let (w2, a2) = separation_work_pmb(24, dx, g);
    // w(N) = A N² − B N + C with C negligible: two widths give A, the energy per node column.
    let (n1, n2) = (12.0, 24.0);
    let a = (w2 / n2 - w1 / n1) / (n2 - n1);
    let g_inf = a / (dx * dx);
    eprintln!(
        "fracture energy: {g_inf:.3} J/m² for G = {g} ({:+.2} %); 12² and 24² sections: {:.3}, {:.3}",
        100.0 * (g_inf / g - 1.0),
        w1 / a1,
        w2 / a2
    );
    assert!(
        (g_inf / g - 1.0).abs() < 0.05,
        "G = {g_inf} J/m² (finite sections: {} and {})",
        w1 / a1,
        w2 / a2
    );
    // And the free edges lower the apparent G of a finite section, more for the narrower.
    assert!(w1 / a1 < w2 / a2 && w2 / a2 < g_inf);
}

#[test]
fn compression_raises_the_critical_stretch() {
    // Law: seed eq. 14, s0_i = s00 − α s_min,i with s_min from the previous evaluation.
    // A bond stretched to 1.5 s00 breaks unless its ends were compressed by ε = 4 s00 the
    // step before, which with α = 0.25 raises its threshold to 2 s00.
    let (dx, s00) = (1e-3, 1e-3);
    let run = |alpha: f64, pre_compress: bool| -> bool {
        let mut sc = block(9, 9, 9, dx, Failure::CriticalStretch(s00));
        sc.materials[0].compression = alpha;
        let mut sim = Simulation::new(&sc, 1).unwrap();
        let c = 4.5 * dx;
        let i = nearest(&sim.nodes().reference, [c, c, c]);
        let j = nearest(&sim.nodes().reference, [c + dx, c, c]);
        let eps = if pre_compress { 4.0 * s00 } else { 0.0 };
        impose(&mut sim, |x| [-eps * x[0], -eps * x[1], -eps * x[2]]);
        assert_eq!(sim.observables().broken_bond_ends, 0);
        // Now only node j moves, 1.5 s00·Δx away from i.
        let xj = sim.nodes().reference[j];
        impose(&mut sim, |x| {
            if x == xj {
                [1.5 * s00 * dx, 0.0, 0.0]
            } else {
                [0.0; 3]
            }
        });
        let b = &sim.bonds();
        let k = b.range(i).find(|&k| b.neighbour[k] as usize == j).unwrap();
        b.weight[k] != 0
    };
    assert!(run(0.25, true), "a compressed bond must survive 1.5 s00");
    assert!(!run(0.25, false), "without compression it breaks");
    assert!(!run(0.0, true), "with α = 0 compression does not help");
}

/// A bar of two joined bodies, x < 0 of material 0 and x > 0 of material 1.
fn bimaterial_bar(s00: f64, interface: Option<Failure>) -> Scenario {
    let dx = 1e-3;
    let mut other = glass(Failure::CriticalStretch(s00));
    other.name = "other".into();
    other.density = 2500.0;
    other.stiffness = Stiffness::BulkModulus(20e9);
    Scenario {
        materials: vec![glass(Failure::CriticalStretch(s00)), other],
        bodies: vec![
            body(
                "a",
                0,
                cuboid([-20.0 * dx, 0.0, 0.0], [0.0, 6.0 * dx, 6.0 * dx]),
                dx,
                3.0001,
            ),
            body(
                "b",
                1,
                cuboid([0.0, 0.0, 0.0], [20.0 * dx, 6.0 * dx, 6.0 * dx]),
                dx,
                3.0001,
            ),
        ],
        joins: vec![[0, 1]],
        interfaces: interface
            .map(|f| Interface {
                a: 0,
                b: 1,
                micromodulus: None,
                failure: Some(f),
                compression: None,
            })
            .into_iter()
            .collect(),
        ..Default::default()
    }
}

/// Broken bond ends (interface, within the materials).
fn broken_by_kind(sim: &Simulation) -> (usize, usize) {
    let (nd, b) = (sim.nodes(), sim.bonds());
    let (mut across, mut within) = (0, 0);
    for i in 0..nd.len() {
        for k in b.range(i) {
            if b.weight[k] == 0 {
                if nd.body[i] != nd.body[b.neighbour[k] as usize] {
                    across += 1
                } else {
                    within += 1
                }
            }
        }
    }
    (across, within)
}

#[test]
fn a_weak_interface_breaks_first_and_a_strong_one_not_at_all() {
    // Uniform axial strain ε: a bond at angle θ to the bar has s = ε cos²θ (+O(ε²)).
    // With ε = 0.8e-3 between s0_AB = 0.3e-3 and s00 = 1e-3, only A–B bonds may break.
    let eps = 0.8e-3;
    let mut weak = Simulation::new(
        &bimaterial_bar(1e-3, Some(Failure::CriticalStretch(0.3e-3))),
        1,
    )
    .unwrap();
    impose(&mut weak, |x| [eps * x[0], 0.0, 0.0]);
    let (across, within) = broken_by_kind(&weak);
    assert!(
        across > 0 && within == 0,
        "weak interface: {across} across, {within} within"
    );

    // Default interface: G_AB = min(G_A, G_B) gives s0_AB of the same order as s00, above ε.
    let mut strong = Simulation::new(&bimaterial_bar(1e-3, None), 1).unwrap();
    impose(&mut strong, |x| [eps * x[0], 0.0, 0.0]);
    assert_eq!(broken_by_kind(&strong), (0, 0));
    let p = strong.pairs();
    assert!(
        p[1].critical_stretch > eps,
        "default s0_AB = {}",
        p[1].critical_stretch
    );
    // Harmonic mean of the two micromoduli.
    let h = 2.0 / (1.0 / p[0].micromodulus + 1.0 / p[2].micromodulus);
    assert!((p[1].micromodulus / h - 1.0).abs() < 1e-12);
}

#[test]
fn a_weak_interface_fails_first_when_the_bar_is_pulled_apart() {
    // Dynamics: both ends gripped and pulled outwards at 1.5 m/s, the bar between them
    // starting in the matching uniform stretching motion v = 1.5 m/s · x/17Δx (a sudden
    // start would send a shock from the grips that breaks their corner bonds first). The
    // crack must run through the interface and nowhere else.
    // s00 = 2e-3 in the materials: when the interface lets go, the new faces' corner
    // nodes (a quarter of a family each) ring at several times the strain they held.
    let mut sc = bimaterial_bar(2e-3, Some(Failure::CriticalStretch(0.3e-3)));
    let dx = 1e-3;
    let end = |x0: f64, x1: f64| cuboid([x0, -1.0, -1.0], [x1, 1.0, 1.0]);
    sc.boundary_conditions = vec![
        peri_core::BoundaryCondition::Velocity {
            region: end(-1.0, -17.0 * dx),
            velocity: [-1.5, 0.0, 0.0],
            components: [true, false, false],
            amplitude: Amplitude::constant(),
        },
        peri_core::BoundaryCondition::Velocity {
            region: end(17.0 * dx, 1.0),
            velocity: [1.5, 0.0, 0.0],
            components: [true, false, false],
            amplitude: Amplitude::constant(),
        },
    ];
    let mut sim = Simulation::new(&sc, 2).unwrap();
    let nodes = sim.nodes_mut();
    for (v, x) in nodes.velocity.iter_mut().zip(&nodes.reference) {
        v[0] = 1.5 * (x[0] / (17.0 * dx)).clamp(-1.0, 1.0);
    }
    let mut steps = 0;
    while broken_by_kind(&sim).0 == 0 && steps < 20_000 {
        sim.run(10);
        steps += 10;
    }
    let (across, within) = broken_by_kind(&sim);
    assert!(across > 0, "no bond broke in {steps} steps");
    assert_eq!(within, 0, "the first bonds to break are all A–B bonds");
    sim.run(3000);
    // Every A–B bond is broken: the bar has parted at the interface.
    let (nd, b) = (sim.nodes(), sim.bonds());
    let ab: Vec<usize> = (0..nd.len())
        .flat_map(|i| {
            b.range(i)
                .filter(move |&k| nd.body[i] != nd.body[b.neighbour[k] as usize])
        })
        .collect();
    assert!(
        ab.iter().all(|&k| b.weight[k] == 0),
        "A–B bonds left intact"
    );
    // Away from the grips (whose edge corners are a stress concentration of their own) no
    // bond within a material broke.
    for i in 0..nd.len() {
        for k in b.range(i) {
            let j = b.neighbour[k] as usize;
            let inner = |x: [f64; 3]| x[0].abs() < 15.0 * dx;
            if b.weight[k] == 0 && nd.body[i] == nd.body[j] {
                assert!(
                    !(inner(nd.reference[i]) && inner(nd.reference[j])),
                    "material bond {:?}–{:?} broke between the grips",
                    nd.reference[i],
                    nd.reference[j]
                );
            }
        }
    }
}

#[test]
fn a_pre_crack_stops_force_transmission_across_its_patch() {
    // Pull the half x > mid away rigidly: with a pre-crack over the whole section the
    // other half feels nothing, exactly; over half the section, part of the force.
    let dx = 1e-3;
    let force_on_left = |crack_height: Option<f64>| -> f64 {
        let mut sc = block(8, 6, 6, dx, Failure::Unbreakable);
        if let Some(h) = crack_height {
            sc.pre_cracks.push(PreCrack {
                origin: Vec3::new(4.0 * dx, -dx, -dx),
                edge_a: Vec3::new(0.0, 8.0 * dx, 0.0),
                edge_b: Vec3::new(0.0, 0.0, h),
            });
        }
        let mut sim = Simulation::new(&sc, 1).unwrap();
        impose(&mut sim, |x| {
            [if x[0] > 4.0 * dx { 1e-7 } else { 0.0 }, 0.0, 0.0]
        });
        let nd = sim.nodes();
        (0..nd.len())
            .filter(|&i| nd.reference[i][0] < 4.0 * dx)
            .map(|i| nd.density[i] * nd.volume(i) * nd.acceleration[i][0])
            .sum()
    };
    let intact = force_on_left(None);
    let half = force_on_left(Some(4.0 * dx));
    let cut = force_on_left(Some(8.0 * dx));
    assert!(intact > 0.0);
    // Zero up to the round-off of the left half's internal forces.
    assert!(cut.abs() < 1e-12 * intact, "{cut} of {intact}");
    assert!(
        half > 0.1 * intact && half < 0.9 * intact,
        "{half} of {intact}"
    );
}

#[test]
fn the_bond_stress_is_the_continuum_stress_of_a_homogeneous_strain() {
    // Uniform expansion ε: σ = 3kε·I. Simple shear u_x = γ y: PMB's shear modulus is
    // μ = 3k(1 − 2ν)/(2(1 + ν)) = 0.6 k for ν = 1/4, so σ_xy = σ_yx = μγ and the normal
    // stresses vanish (to second order). Interior node of a 13³ block. Tolerances: 2 %
    // for dilatation (the lattice calibration makes it exact but for the u16 weights);
    // 7 % for shear along the lattice axes, where the simple-cubic lattice is stiffer
    // than the isotropic continuum (measured C44 = 1.059 μ); normal stresses under shear
    // below 2 % of μγ.
    let (n, dx, k) = (13usize, 1e-3, 14.9e9);
    let sc = block(n, n, n, dx, Failure::Unbreakable);
    let mut sim = Simulation::new(&sc, 1).unwrap();
    let c = n as f64 * dx / 2.0;
    let centre = nearest(&sim.nodes().reference, [c, c, c]);
    let eps = 1e-4;
    impose(&mut sim, |x| [eps * x[0], eps * x[1], eps * x[2]]);
    let s = sim.stress(centre);
    let p = 3.0 * k * eps;
    eprintln!("dilatation: σ = {:?} Pa, 3kε = {p:e}", s);
    for a in 0..3 {
        assert!(
            (s[4 * a] / p - 1.0).abs() < 0.02,
            "σ_{a}{a} = {:e}",
            s[4 * a]
        );
        for b in 0..3 {
            if a != b {
                assert!(s[3 * a + b].abs() < 1e-6 * p);
            }
        }
    }
    let gamma = 1e-4;
    impose(&mut sim, |x| [gamma * x[1], 0.0, 0.0]);
    let s = sim.stress(centre);
    let tau = 0.6 * k * gamma;
    eprintln!("shear: σ = {:?} Pa, μγ = {tau:e}", s);
    assert!((s[1] / tau - 1.0).abs() < 0.07, "σ_xy = {:e}", s[1]);
    assert!((s[3] / tau - 1.0).abs() < 0.07, "σ_yx = {:e}", s[3]);
    for a in 0..3 {
        assert!(s[4 * a].abs() < 0.02 * tau, "σ_{a}{a} = {:e}", s[4 * a]);
    }
}
