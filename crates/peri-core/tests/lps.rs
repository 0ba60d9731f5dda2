//! Verification of the linear peridynamic solid (LPS): the moduli of an interior node,
//! the patch test, P- and S-wave speeds, energy and momentum conservation, PMB recovered
//! at ν = 1/4, and the same bits on any thread count.
//!
//! The lattice's own values come from its moments: for a homogeneous strain ε of an
//! interior node, θ = tr ε exactly (the cubic family's second moment is isotropic), and
//! the deviatoric energy is (15μ/2)⟨(n·ε_d·n)²⟩ with the mean over bonds weighted by
//! ω|ξ|²β, which is the continuum's μ ε_d:ε_d where the fourth moments are those of the
//! sphere (⟨n_x⁴⟩ = 1/5, ⟨n_x²n_y²⟩ = 1/15). A cubic lattice's are not quite.

mod common;

use common::*;
use peri_core::{
    partial_volume::ramp, BreakOrder, Failure, Influence, PmbMaterial, Scenario, Simulation,
};

const K: f64 = 14.9e9;
const RHO: f64 = 2200.0;

/// μ from K and ν [Pa].
fn shear(nu: f64) -> f64 {
    3.0 * K * (1.0 - 2.0 * nu) / (2.0 * (1.0 + nu))
}

fn lps(nu: f64, influence: Influence, failure: Failure) -> PmbMaterial {
    PmbMaterial::lps("lps", RHO, (K, shear(nu)), influence, failure)
}

/// An `n³` block of LPS material, Δx = 1 mm, δ = 3.0001 Δx.
fn lps_block(n: usize, material: PmbMaterial) -> Scenario {
    let mut sc = block(n, n, n, 1e-3, Failure::Unbreakable);
    sc.materials = vec![material];
    sc
}

/// Sets y = X + H X for every node and recomputes forces.
fn deform(sim: &mut Simulation, h: [[f64; 3]; 3]) {
    impose(sim, |x| {
        [0, 1, 2].map(|r| (0..3).map(|c| h[r][c] * x[c]).sum::<f64>())
    });
}

/// ⟨n_x⁴⟩ and ⟨n_x² n_y²⟩ over an interior node's bonds, weighted by ω|ξ|²β (δ = 3.0001 Δx).
fn moments(influence: Influence) -> (f64, f64) {
    let m = 3.0001;
    let (mut w0, mut x4, mut x2y2) = (0.0, 0.0, 0.0);
    for a in -3i32..=3 {
        for b in -3i32..=3 {
            for c in -3i32..=3 {
                let r = ((a * a + b * b + c * c) as f64).sqrt();
                if r == 0.0 {
                    continue;
                }
                let omega = match influence {
                    Influence::Unit => 1.0,
                    Influence::Inverse => m / r,
                };
                let w = omega * r * r * ramp(r, m, 1.0);
                let (nx, ny) = (a as f64 / r, b as f64 / r);
                w0 += w;
                x4 += w * nx.powi(4);
                x2y2 += w * nx * nx * ny * ny;
            }
        }
    }
    (x4 / w0, x2y2 / w0)
}

fn centre(sim: &Simulation, n: usize) -> usize {
    let c = n as f64 * 1e-3 / 2.0;
    nearest(&sim.nodes().reference, [c, c, c])
}

#[test]
fn bulk_and_shear_moduli_of_an_interior_node() {
    // Law: W = K(tr ε)²/2 + μ ε_d:ε_d. Bulk: uniform expansion, exact (θ = 3ε by the
    // normalisation with m) but for the reference lengths' rounding (2.4e-10 of a stretch,
    // 2.4e-6 of ε = 1e-4), tolerance 1e-5. Shear: ε_xy = γ/2 (W = μγ²/2) and the same
    // shear turned by 45° (u = (εx, −εy, 0), W = 2με²); on the cubic lattice each is its
    // moment's share of μ (`moments`), which is matched to 1e-4 (the geometric
    // nonlinearity at ε = 1e-4). The cubic lattice is anisotropic in shear (at δ = 3Δx
    // with ω = 1, μ_xy is +8.3 % and μ_45 −12.5 %), but its orientation average
    // (2μ_45 + 3μ_xy)/5 = 3μ(⟨n_x⁴⟩ + 2⟨n_x²n_y²⟩) = 3μ⟨n_x²⟩ is μ on any cubic family:
    // that is held to 1e-4.
    let n = 11;
    for influence in [Influence::Unit, Influence::Inverse] {
        let (x4, x2y2) = moments(influence);
        for nu in [0.1, 0.25, 0.35] {
            let mut sim =
                Simulation::new(&lps_block(n, lps(nu, influence, Failure::Unbreakable)), 1)
                    .unwrap();
            let i = centre(&sim, n);
            let e = 1e-4;
            deform(&mut sim, [[e, 0.0, 0.0], [0.0, e, 0.0], [0.0, 0.0, e]]);
            let k = 2.0 * sim.strain_energy_density(i) / (9.0 * e * e);
            assert!((k / K - 1.0).abs() < 1e-5, "ν = {nu}: K = {k:e}");

            let mu = shear(nu);
            deform(
                &mut sim,
                [[0.0, e / 2.0, 0.0], [e / 2.0, 0.0, 0.0], [0.0; 3]],
            );
            let mu_xy = 2.0 * sim.strain_energy_density(i) / (e * e);
            let lattice_xy = mu * 15.0 * x2y2;
            deform(&mut sim, [[e, 0.0, 0.0], [0.0, -e, 0.0], [0.0; 3]]);
            let mu_45 = sim.strain_energy_density(i) / (2.0 * e * e);
            let lattice_45 = mu * 15.0 / 4.0 * (2.0 * x4 - 2.0 * x2y2);
            eprintln!(
                "{influence:?} ν = {nu}: K {:+.2e}, μ_xy {:+.3} % (lattice {:+.3} %), μ_45 {:+.3} % (lattice {:+.3} %)",
                k / K - 1.0,
                100.0 * (mu_xy / mu - 1.0),
                100.0 * (lattice_xy / mu - 1.0),
                100.0 * (mu_45 / mu - 1.0),
                100.0 * (lattice_45 / mu - 1.0),
            );
            for (got, lattice) in [(mu_xy, lattice_xy), (mu_45, lattice_45)] {
                assert!(
                    (got / lattice - 1.0).abs() < 1e-4,
                    "ν = {nu}: μ {got:e}, lattice {lattice:e}"
                );
            }
            let average = (2.0 * mu_45 + 3.0 * mu_xy) / 5.0;
            assert!(
                (average / mu - 1.0).abs() < 1e-4,
                "ν = {nu}: mean μ {average:e} against {mu:e}"
            );
        }
    }
}

#[test]
fn a_homogeneous_deformation_leaves_the_interior_in_equilibrium() {
    // Patch test: under y = (I + H)X every node whose horizon and whose neighbours'
    // horizons are whole (2δ from every face) feels no force: its family and the states
    // of its neighbours are those of any other such node, and ξ and −ξ cancel. Tolerance
    // 1e-9 of the force one bond family carries at that strain, Kε/Δx.
    let n = 16;
    let mut sim = Simulation::new(
        &lps_block(n, lps(0.3, Influence::Unit, Failure::Unbreakable)),
        2,
    )
    .unwrap();
    let e = 1e-4;
    let h = [
        [e, 0.3 * e, -0.2 * e],
        [0.1 * e, -0.5 * e, 0.4 * e],
        [0.7 * e, 0.2 * e, 0.25 * e],
    ];
    deform(&mut sim, h);
    let nd = sim.nodes();
    let (lo, hi) = (6.0e-3 + 1e-9, (n as f64 - 6.0) * 1e-3 - 1e-9);
    let scale = K * e / 1e-3;
    let (mut checked, mut worst) = (0, 0.0f64);
    let mut largest_at_surface = 0.0f64;
    for i in 0..nd.n_owned {
        let x = nd.reference[i];
        let f = nd.acceleration[i].map(|a| a * nd.density[i]);
        let mag = (f[0] * f[0] + f[1] * f[1] + f[2] * f[2]).sqrt() / scale;
        if x.iter().all(|&c| c > lo && c < hi) {
            checked += 1;
            worst = worst.max(mag);
        } else {
            largest_at_surface = largest_at_surface.max(mag);
        }
    }
    eprintln!("patch test: {checked} interior nodes, largest force {worst:e} (near the faces {largest_at_surface:e}) of Kε/Δx");
    assert!(checked >= 27, "{checked} interior nodes");
    assert!(worst < 1e-9, "interior force {worst:e} of Kε/Δx");
    assert!(
        largest_at_surface > 1e-3,
        "the faces are loaded: the test sees forces"
    );
}

/// The speed [m/s] of a smooth plane pulse of velocity along `component` travelling along
/// x in a bar periodic across its section: the momentum centroid of the right-going half.
fn pulse_speed(material: PmbMaterial, component: usize, c_theory: f64) -> f64 {
    let (nx, np, dx) = (300, 8, 1e-3);
    let mut sc = block(nx, np, np, dx, Failure::Unbreakable);
    sc.materials = vec![material];
    let period = np as f64 * dx;
    sc.periodic = [None, Some([0.0, period]), Some([0.0, period])];
    let mut sim = Simulation::new(&sc, 2).unwrap();
    let (x0, width) = (80.0 * dx, 24.0 * dx);
    let nodes = sim.nodes_mut();
    for (v, x) in nodes.velocity.iter_mut().zip(&nodes.reference) {
        v[component] = 0.01 * (-((x[0] - x0) / width).powi(2)).exp();
    }
    sim.refresh();
    let centroid = |sim: &Simulation| -> f64 {
        let nd = sim.nodes();
        let travel = c_theory * sim.time();
        let (mut sx, mut sm) = (0.0, 0.0);
        for i in 0..nd.n_owned {
            let x = nd.reference[i][0];
            if (x - x0 - travel).abs() < 3.0 * width {
                let p = nd.density[i] * nd.volume(i) * nd.velocity[i][component];
                sx += p * x;
                sm += p;
            }
        }
        sx / sm
    };
    sim.run((60.0 * dx / c_theory / sim.dt()).ceil() as u64);
    let (t1, p1) = (sim.time(), centroid(&sim));
    sim.run((80.0 * dx / c_theory / sim.dt()).ceil() as u64);
    let (t2, p2) = (sim.time(), centroid(&sim));
    (p2 - p1) / (t2 - t1)
}

#[test]
fn p_and_s_waves_travel_at_the_moduli_s_speeds() {
    // Law: c_P = sqrt((K + 4μ/3)/ρ), c_S = sqrt(μ/ρ). On the lattice the long waves see
    // M = K + 15μ(⟨n_x⁴⟩ − 1/9) and μ_xy = 15μ⟨n_x²n_y²⟩ (`moments`); the pulses match those
    // within 1 % (dispersion of a pulse 8δ wide) and the continuum within 5 % (the cubic
    // lattice at δ = 3Δx is 3 % softer to P waves along an axis, 4 % stiffer to S waves).
    let nu = 0.2;
    let mu = shear(nu);
    let (x4, x2y2) = moments(Influence::Unit);
    let c_p = ((K + 4.0 * mu / 3.0) / RHO).sqrt();
    let c_s = (mu / RHO).sqrt();
    let lattice_p = ((K + 15.0 * mu * (x4 - 1.0 / 9.0)) / RHO).sqrt();
    let lattice_s = (15.0 * mu * x2y2 / RHO).sqrt();
    for (component, theory, lattice, name) in [(0, c_p, lattice_p, "P"), (1, c_s, lattice_s, "S")] {
        let c = pulse_speed(
            lps(nu, Influence::Unit, Failure::Unbreakable),
            component,
            theory,
        );
        eprintln!(
            "{name} wave: {c:.1} m/s, theory {theory:.1} ({:+.2} %), lattice {lattice:.1} ({:+.2} %)",
            100.0 * (c / theory - 1.0),
            100.0 * (c / lattice - 1.0)
        );
        assert!(
            (c / lattice - 1.0).abs() < 0.01,
            "{name}: {c} against the lattice's {lattice}"
        );
        assert!(
            (c / theory - 1.0).abs() < 0.05,
            "{name}: {c} against {theory}"
        );
    }
}

#[test]
fn energy_is_conserved_without_breakage() {
    // Law: the LPS force is the gradient of W = Σ (Kθ²/2 + (15μ/2m)Σω(e^d)²βV)V, so
    // velocity Verlet keeps the leapfrog invariant; 5000 steps of a free block's low
    // modes at ν = 0.35 (the stiffest P-wave here) at the automatic step, tolerance 1e-4.
    for influence in [Influence::Unit, Influence::Inverse] {
        let n = 10;
        let mut sim =
            Simulation::new(&lps_block(n, lps(0.35, influence, Failure::Unbreakable)), 2).unwrap();
        let l = n as f64 * 1e-3;
        let nodes = sim.nodes_mut();
        for (v, x) in nodes.velocity.iter_mut().zip(&nodes.reference) {
            let (a, b) = (
                (std::f64::consts::PI * x[0] / l).cos(),
                (std::f64::consts::PI * x[1] / l).cos(),
            );
            *v = [0.5 * a, 0.3 * b, 0.2 * a * b];
        }
        sim.refresh();
        let e0 = shadow_energy(&sim);
        let mut worst: f64 = 0.0;
        for _ in 0..500 {
            sim.run(10);
            worst = worst.max((shadow_energy(&sim) / e0 - 1.0).abs());
        }
        eprintln!("{influence:?}: largest energy change {worst:e} over 5000 steps");
        assert!(
            worst < 1e-4,
            "{influence:?}: relative energy change {worst:e}"
        );
    }
}

#[test]
fn pmb_is_recovered_at_a_quarter_poisson_ratio() {
    // Law: with ω = δ/|ξ| the LPS deviatoric sum weighs bonds by |ξ|β as PMB does, so for
    // any homogeneous strain of an interior node the two energies agree when μ = 3K/5
    // (ν = 1/4) and PMB's micromodulus is calibrated to K on the lattice: they differ only
    // by the calibration's rounding, tolerance 0.5 %. With ω = 1 they differ by the
    // lattice's anisotropy, not more than 5 %.
    let n = 11;
    let h = [
        [3e-5, 1e-5, -2e-5],
        [1e-5, -1e-5, 4e-5],
        [-2e-5, 4e-5, 2e-5],
    ];
    let energy = |m: PmbMaterial| {
        let mut sim = Simulation::new(&lps_block(n, m), 1).unwrap();
        deform(&mut sim, h);
        sim.strain_energy_density(centre(&sim, n))
    };
    let pmb = energy(glass(Failure::Unbreakable));
    for (influence, tol) in [(Influence::Inverse, 0.005), (Influence::Unit, 0.05)] {
        let w = energy(lps(0.25, influence, Failure::Unbreakable));
        eprintln!(
            "{influence:?}: LPS at ν = 1/4 {:+.4} % of PMB's energy",
            100.0 * (w / pmb - 1.0)
        );
        assert!(
            (w / pmb - 1.0).abs() < tol,
            "{influence:?}: {w:e} against PMB's {pmb:e}"
        );
    }
}

/// A free LPS block beside a PMB one, joined, with random velocities large enough to
/// break bonds.
fn mixed_fracture() -> Scenario {
    let mut sc = block(10, 8, 6, 1e-3, Failure::CriticalStretch(5e-4));
    sc.materials = vec![
        lps(0.3, Influence::Unit, Failure::CriticalStretch(5e-4)),
        glass(Failure::CriticalStretch(5e-4)),
    ];
    sc.materials[0].compression = 0.25;
    let mut right = sc.bodies[0].clone();
    right.name = "right".into();
    right.material = 1;
    right.nodes = match right.nodes {
        peri_core::NodeSource::Lattice {
            spacing, anchor, ..
        } => peri_core::NodeSource::Lattice {
            shape: cuboid([10e-3, 0.0, 0.0], [16e-3, 8e-3, 6e-3]),
            spacing,
            anchor,
        },
        other => other,
    };
    sc.bodies.push(right);
    sc.joins = vec![[0, 1]];
    sc.break_order = BreakOrder::NextStep;
    sc
}

fn shake(sim: &mut Simulation, seed: u64) {
    let mut seed = seed;
    for v in sim.nodes_mut().velocity.iter_mut() {
        *v = [
            noise(&mut seed) + 2.0,
            noise(&mut seed),
            noise(&mut seed) - 1.0,
        ]
        .map(|c| 8.0 * c);
    }
    sim.refresh();
}

#[test]
fn momentum_is_kept_and_threads_change_no_bit_as_bonds_break() {
    // Law: t_ij + t_ji acts on both ends alike, so Σ m v is constant to round-off, with
    // LPS, PMB and LPS–PMB bonds breaking. Every node sums its own family in order, so one
    // and two threads give the same bits.
    let sc = mixed_fracture();
    let run = |threads: usize| {
        let mut sim = Simulation::new(&sc, threads).unwrap();
        shake(&mut sim, 11);
        let p0 = sim.observables().momentum;
        let nd = sim.nodes();
        let scale: f64 = (0..nd.n_owned)
            .map(|i| {
                let v = nd.velocity[i];
                nd.density[i] * nd.volume(i) * (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt()
            })
            .sum();
        sim.run(600);
        (sim, p0, scale)
    };
    let (one, p0, scale) = run(1);
    let (two, _, _) = run(2);
    let o = one.observables();
    assert!(
        o.broken_bond_ends > 1000,
        "{} bond ends broken",
        o.broken_bond_ends
    );
    for k in 0..3 {
        let err = (o.momentum[k] - p0[k]).abs() / scale;
        assert!(err < 1e-12, "momentum component {k}: {err:e}");
    }
    let bits = |s: &Simulation| -> Vec<u64> {
        let nd = s.nodes();
        let mut v: Vec<u64> = nd.state.iter().flatten().map(|x| x.to_bits()).collect();
        v.extend(nd.velocity.iter().flatten().map(|x| x.to_bits()));
        v.extend(s.bonds().weight.iter().map(|&w| w as u64));
        v
    };
    assert!(bits(&one) == bits(&two), "one and two threads differ");
    // Bonds are broken from both ends in the same step.
    let b = one.bonds();
    let mut ends = std::collections::HashMap::new();
    for i in 0..one.nodes().n_owned {
        for k in b.range(i) {
            let j = b.neighbour[k] as usize;
            ends.insert((i.min(j), i.max(j), i < j), b.weight[k] == 0);
        }
    }
    for (&(a, c, lower), &broken) in &ends {
        assert_eq!(
            ends.get(&(a, c, !lower)),
            Some(&broken),
            "bond {a}–{c} broken at one end only"
        );
    }
}

/// Work [J] done pulling the half x > L/2 of an LPS slab (6 layers, `ny × ny` section)
/// rigidly away from the other until no bond crosses.
fn separation_work_lps(material: PmbMaterial, ny: usize) -> f64 {
    let (nx, dx) = (6, 1e-3);
    let mut sc = block(nx, ny, ny, dx, Failure::Unbreakable);
    sc.materials = vec![material];
    let (work, f_end) = separation_work(&sc, nx, dx);
    assert!(
        f_end.abs() < 1e-9,
        "every bond across must be broken: F = {f_end}"
    );
    work
}

#[test]
fn work_to_separate_two_halves_is_the_fracture_energy() {
    // Law: s00 from G by G = s00² δ (A μ + B (K − 5μ/3)) (`Lps::fracture_factors`): the
    // work per unit area to part a slab across a plane. Two widths extrapolate away the
    // free edges (the work is quadratic in N, as in statics.rs). Measured at δ = 3Δx: +6.3 %
    // (ω = 1, ν = 0.2), +4.1 % (δ/|ξ|, 0.2), +7.8 % (1, 1/4), +11.7 % (1, 0.33): the formula
    // idealises the dilatation of the nodes at the crack, and the cubic lattice's sums are
    // not the continuum's (PMB's: −3 %). The three ω = 1 points fit A = 3.37, B = 0.475 on
    // this lattice (the formula: 25/8 and 0.316). Tolerance 15 %; give `critical_stretch`
    // to set the threshold itself.
    let g = 10.0;
    for (influence, nu) in [
        (Influence::Unit, 0.2),
        (Influence::Inverse, 0.2),
        (Influence::Unit, 0.25),
        (Influence::Unit, 0.33),
    ] {
        let m = || lps(nu, influence, Failure::FractureEnergy(g));
        let (n1, n2) = (12.0, 24.0);
        let (w1, w2) = (separation_work_lps(m(), 12), separation_work_lps(m(), 24));
        let a = (w2 / n2 - w1 / n1) / (n2 - n1);
        let measured = a / (1e-3f64 * 1e-3);
        eprintln!(
            "{influence:?} ν = {nu}: G {measured:.3} J/m² for {g} ({:+.1} %)",
            100.0 * (measured / g - 1.0)
        );
        assert!(
            (measured / g - 1.0).abs() < 0.15,
            "{influence:?} ν = {nu}: G = {measured}"
        );
    }
}

#[test]
fn a_free_surface_keeps_the_bulk_modulus() {
    // Law: under uniform expansion every bond has e = εξ, so θ = 3ε at every node, a face,
    // an edge or a corner as much as inside (m is the node's own family's), and W = 9Kε²/2:
    // LPS needs no surface correction for dilatation (PMB's face node has about half its
    // bulk energy). Under shear a truncated family is not isotropic: the shear energy of
    // a face, edge and corner node is printed, not held (ω = 1, δ = 3Δx: −9.6 %, −30 %,
    // −21 % of μ, against +8.3 % inside). Tolerance 1e-5 (the reference lengths' rounding).
    let n = 9;
    let mut sim = Simulation::new(
        &lps_block(n, lps(0.2, Influence::Unit, Failure::Unbreakable)),
        1,
    )
    .unwrap();
    let e = 1e-4;
    deform(&mut sim, [[e, 0.0, 0.0], [0.0, e, 0.0], [0.0, 0.0, e]]);
    let (h, c) = (0.5e-3, n as f64 * 1e-3 / 2.0);
    let reference = sim.nodes().reference.clone();
    let at = |p: [f64; 3]| nearest(&reference, p);
    let spots = [
        ("inside", [c, c, c]),
        ("face", [h, c, c]),
        ("edge", [h, h, c]),
        ("corner", [h, h, h]),
    ];
    for (name, p) in spots {
        let k = 2.0 * sim.strain_energy_density(at(p)) / (9.0 * e * e);
        eprintln!("{name}: K {:+.2e}", k / K - 1.0);
        assert!((k / K - 1.0).abs() < 1e-5, "{name}: K = {k:e}");
    }
    let mu = shear(0.2);
    deform(
        &mut sim,
        [[0.0, e / 2.0, 0.0], [e / 2.0, 0.0, 0.0], [0.0; 3]],
    );
    for (name, p) in spots {
        let m = 2.0 * sim.strain_energy_density(at(p)) / (e * e);
        eprintln!(
            "{name}: shear energy gives μ_xy {:+.2} % of μ",
            100.0 * (m / mu - 1.0)
        );
    }
}
