//! Verification of the time integration: energy and momentum conservation, wave speed,
//! the stable step, and bitwise determinism across thread counts and instruction sets.

mod common;

use common::*;
use peri_core::{
    BoundaryCondition, BreakOrder, Failure, Interface, Isa, Scenario, Simulation, Stiffness,
    Timestep,
};

#[test]
fn total_energy_does_not_drift_without_breakage() {
    // Law: velocity Verlet is symplectic: with no breakage the energy does not drift.
    // Initial state: the lowest modes of a free block, from a smooth velocity field.
    // Checked every 10 steps over 10⁴ steps, as the leapfrog invariant (`shadow_energy`);
    // tolerance 1e-4 relative (the issue's), which leaves room for the O(s) geometric
    // nonlinearity of the bond law at these small stretches.
    let n = 10;
    let dx = 1e-3;
    let mut sim = Simulation::new(&block(n, n, n, dx, Failure::Unbreakable), 2).unwrap();
    let l = n as f64 * dx;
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
    let (mut worst, mut swing): (f64, f64) = (0.0, 0.0);
    for _ in 0..1000 {
        sim.run(10);
        worst = worst.max((shadow_energy(&sim) / e0 - 1.0).abs());
        swing = swing.max((total_energy(&sim) / e0 - 1.0).abs());
    }
    assert_eq!(sim.step_count(), 10_000);
    eprintln!(
        "energy: largest change {worst:e} over 10^4 steps (plain KE + W swings by {swing:e})"
    );
    assert!(worst < 1e-4, "relative energy change {worst:e}");
}

#[test]
fn linear_momentum_of_a_free_body_is_conserved_to_round_off() {
    // Law: pair forces are equal and opposite (β_ij = β_ji, symmetric stretch), so
    // Σ m v is constant; in floating point, to round-off of the total. Random velocities
    // large enough to break bonds, so breakage is exercised too.
    let mut sim =
        Simulation::new(&block(12, 10, 8, 1e-3, Failure::CriticalStretch(5e-4)), 2).unwrap();
    let mut seed = 7;
    let nodes = sim.nodes_mut();
    for v in nodes.velocity.iter_mut() {
        *v = [
            noise(&mut seed) + 3.0,
            noise(&mut seed),
            noise(&mut seed) - 1.0,
        ];
        for c in v.iter_mut() {
            *c *= 10.0;
        }
    }
    sim.refresh();
    let p0 = sim.observables().momentum;
    // Scale: Σ m |v|, the sum the round-off is relative to.
    let nd = sim.nodes();
    let scale: f64 = (0..nd.len())
        .map(|i| {
            let v = nd.velocity[i];
            nd.density[i] * nd.volume(i) * (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt()
        })
        .sum();
    sim.run(1000);
    let o = sim.observables();
    assert!(o.broken_bond_ends > 0, "the test should break bonds");
    for k in 0..3 {
        let err = (o.momentum[k] - p0[k]).abs() / scale;
        eprintln!("momentum component {k}: relative change {err:e}");
        assert!(err < 1e-12, "component {k}: {err:e}");
    }
}

#[test]
fn longitudinal_wave_speed_matches_theory() {
    // Law: a plane longitudinal wave travels at c = sqrt(M/ρ), with the constrained
    // modulus M = 3k(1−ν)/(1+ν) = 1.8k for bond-based PD's ν = 1/4. The bar is periodic
    // across its section, so there are no lateral surfaces and the wave is exactly plane
    // (uniaxial strain by symmetry). A smooth velocity pulse 8δ wide splits in two; we
    // time the momentum centroid of the right-going half over 100Δx.
    // Tolerance 3 % (the issue's). Expected: −2.0 % from the cubic lattice, whose fourth
    // moment Σ e_x⁴ |ξ| β / Σ |ξ| β is 0.1922 instead of the continuum's 1/5 at δ = 3Δx
    // (the calibration fixes the second moment only), and a little dispersion.
    let (nx, np, dx) = (400, 8, 1e-3);
    let mut sc = block(nx, np, np, dx, Failure::Unbreakable);
    let period = np as f64 * dx;
    sc.periodic = [None, Some([0.0, period]), Some([0.0, period])];
    let mut sim = Simulation::new(&sc, 2).unwrap();
    assert!(
        sim.nodes().len() > sim.nodes().n_owned,
        "periodic images exist"
    );
    let x0 = 100.0 * dx;
    let width = 8.0 * 3.0 * dx;
    let nodes = sim.nodes_mut();
    for (v, x) in nodes.velocity.iter_mut().zip(&nodes.reference) {
        v[0] = 0.01 * (-((x[0] - x0) / width).powi(2)).exp();
    }
    sim.refresh();
    let k: f64 = 14.9e9;
    let c_theory = (1.8 * k / 2200.0).sqrt();
    // Momentum-weighted mean position of the owned nodes within ±3 widths of where theory
    // puts the pulse: all of it (the clipped tails are e⁻⁹), and none of the left-going
    // half, which is more than 3.7 widths away at both times, also after its reflection.
    let centroid = |sim: &Simulation| -> f64 {
        let nd = sim.nodes();
        let travel = c_theory * sim.time();
        let (mut sx, mut sm) = (0.0, 0.0);
        for i in 0..nd.n_owned {
            let x = nd.reference[i][0];
            if (x - x0 - travel).abs() < 3.0 * width {
                let p = nd.density[i] * nd.volume(i) * nd.velocity[i][0];
                sx += p * x;
                sm += p;
            }
        }
        sx / sm
    };
    sim.run((80.0 * dx / c_theory / sim.dt()).ceil() as u64);
    let (t1, p1) = (sim.time(), centroid(&sim));
    eprintln!("centroid at {p1} m after {t1} s");
    sim.run((100.0 * dx / c_theory / sim.dt()).ceil() as u64);
    let (t2, p2) = (sim.time(), centroid(&sim));
    let c = (p2 - p1) / (t2 - t1);
    eprintln!(
        "wave speed {c:.1} m/s, theory {c_theory:.1} m/s ({:+.2} %)",
        100.0 * (c / c_theory - 1.0)
    );
    assert!(
        (c / c_theory - 1.0).abs() < 0.03,
        "c = {c} m/s, theory {c_theory} m/s"
    );
    // Against the lattice's own long-wave speed, sqrt(M·m4/(⅕)/ρ), within 1 % (dispersion).
    let (mut m2, mut m4) = (0.0, 0.0);
    for a in -3i32..=3 {
        for b in -3i32..=3 {
            for d in -3i32..=3 {
                let r = ((a * a + b * b + d * d) as f64).sqrt();
                if r > 0.0 {
                    let w = r * peri_core::partial_volume::ramp(r, 3.0001, 1.0);
                    m2 += w;
                    m4 += w * (a as f64 / r).powi(4);
                }
            }
        }
    }
    let c_lattice = c_theory * (5.0 * m4 / m2).sqrt();
    assert!(
        (c / c_lattice - 1.0).abs() < 0.01,
        "c = {c} m/s, lattice {c_lattice} m/s"
    );
    // Symmetry: no lateral motion anywhere.
    let lateral = sim
        .nodes()
        .velocity
        .iter()
        .map(|v| v[1].abs().max(v[2].abs()))
        .fold(0.0, f64::max);
    assert!(
        lateral < 1e-9,
        "lateral speed {lateral} m/s in a plane wave"
    );
}

fn max_speed_after(safety: f64, steps: u64) -> (f64, Simulation) {
    let mut sc = block(12, 12, 12, 1e-3, Failure::Unbreakable);
    sc.timestep = Timestep::Auto { safety };
    let mut sim = Simulation::new(&sc, 1).unwrap();
    let mut seed = 99;
    for v in sim.nodes_mut().velocity.iter_mut() {
        *v = [noise(&mut seed), noise(&mut seed), noise(&mut seed)].map(|c| 1e-3 * c);
    }
    sim.refresh();
    sim.run(steps);
    let vmax = sim
        .nodes()
        .velocity
        .iter()
        .map(|v| v.iter().map(|c| c.abs()).fold(0.0, f64::max))
        .fold(0.0, f64::max);
    (vmax, sim)
}

#[test]
fn the_stable_step_is_honoured() {
    // Law: Δt_crit = sqrt(2ρ / Σ_j V_j c β_j/|ξ_j|) (Silling & Askari 2005). Every mode is
    // seeded with random velocities of 1e-3 m/s. At 0.9 Δt_crit nothing may grow (energy
    // is conserved, so speeds stay within a few times the initial); at 2 Δt_crit the
    // highest lattice mode is unstable (its limit is 1.98 Δt_crit for the infinite lattice
    // of this family; a 16³ block still survives 2.0, a 24³ block does not) and grows
    // without bound.
    let (v_ok, sim) = max_speed_after(0.9, 10_000);
    assert!(v_ok < 0.05, "0.9 Δt_crit: max speed {v_ok} m/s");
    let (v_bad, _) = max_speed_after(1.0, 0); // build only, to read Δt_crit
    assert!(v_bad <= 5e-4);
    let dt_crit = sim.stable_dt();
    // Independent evaluation at an interior node of the ideal lattice.
    let (dx, m): (f64, f64) = (1e-3, 3.0001);
    let c = sim.pairs()[0].micromodulus;
    let mut sum = 0.0;
    for a in -3i32..=3 {
        for b in -3i32..=3 {
            for d in -3i32..=3 {
                let r = ((a * a + b * b + d * d) as f64).sqrt();
                if r > 0.0 {
                    sum += peri_core::partial_volume::ramp(r, m, 1.0) / (r * dx);
                }
            }
        }
    }
    let expect = (2.0 * 2200.0 / (c * dx.powi(3) * sum)).sqrt();
    assert!(
        (dt_crit / expect - 1.0).abs() < 1e-3,
        "Δt_crit {dt_crit:e} s vs {expect:e} s"
    );

    let mut sc = block(24, 24, 24, 1e-3, Failure::Unbreakable);
    sc.timestep = Timestep::Fixed(2.0 * dt_crit);
    let mut sim = Simulation::new(&sc, 1).unwrap();
    assert_eq!(sim.warnings().len(), 1, "a step above the estimate warns");
    let mut seed = 99;
    for v in sim.nodes_mut().velocity.iter_mut() {
        *v = [noise(&mut seed), noise(&mut seed), noise(&mut seed)].map(|c| 1e-3 * c);
    }
    sim.refresh();
    sim.run(1000);
    let v_blow = sim
        .nodes()
        .velocity
        .iter()
        .map(|v| v[0].abs())
        .fold(
            0.0,
            |a: f64, b| if b.is_nan() { f64::INFINITY } else { a.max(b) },
        );
    eprintln!("stable step: max speed {v_ok:e} m/s at 0.9 Δt_crit (10^4 steps), {v_blow:e} m/s at 2 Δt_crit (1000 steps)");
    assert!(
        v_blow > 1e3,
        "2 Δt_crit should blow up: max speed {v_blow} m/s"
    );
}

/// A fracture problem: a fast slab of the block hits the rest of it.
fn fracture_run(threads: usize) -> Simulation {
    let mut sc = block(16, 12, 10, 1e-3, Failure::CriticalStretch(5e-4));
    sc.materials[0].compression = 0.25;
    sc.boundary_conditions
        .push(BoundaryCondition::InitialVelocity {
            region: cuboid([-1.0, -1.0, -1.0], [4e-3, 1.0, 1.0]),
            velocity: [40.0, 0.0, 3.0],
        });
    let mut sim = Simulation::new(&sc, threads).unwrap();
    sim.run(100);
    sim
}

#[test]
fn one_and_two_threads_give_identical_bits() {
    let a = fracture_run(1);
    let b = fracture_run(2);
    assert_eq!(b.threads(), 2);
    let broken = a.observables().broken_bond_ends;
    assert!(
        broken > 100,
        "the run should fracture: {broken} broken bond ends"
    );
    assert!(
        state_bits(&a) == state_bits(&b),
        "state differs between 1 and 2 threads"
    );
    assert_eq!(a.bonds().weight, b.bonds().weight);
    let (oa, ob) = (a.observables(), b.observables());
    assert_eq!(oa.kinetic_energy.to_bits(), ob.kinetic_energy.to_bits());
    assert_eq!(oa.strain_energy.to_bits(), ob.strain_energy.to_bits());
    assert_eq!(oa.mean_damage.to_bits(), ob.mean_damage.to_bits());
}

/// Two joined blocks of different materials, at an odd offset, with α > 0 and a weak
/// interface: a fast slab hits one end, so bonds of every pair break in the run.
fn bimaterial_impact(order: BreakOrder) -> Scenario {
    let dx = 1e-3;
    let mut stiff = glass(Failure::CriticalStretch(8e-4));
    stiff.name = "stiff".into();
    stiff.density = 2500.0;
    stiff.stiffness = Stiffness::BulkModulus(30e9);
    let mut soft = glass(Failure::CriticalStretch(5e-4));
    soft.compression = 0.25;
    let o = [0.37e-3, -0.21e-3, 0.13e-3];
    let at = |x0: f64, x1: f64| {
        cuboid(
            [o[0] + x0 * dx, o[1], o[2]],
            [o[0] + x1 * dx, o[1] + 9.0 * dx, o[2] + 7.0 * dx],
        )
    };
    Scenario {
        materials: vec![soft, stiff],
        bodies: vec![
            body("soft", 0, at(0.0, 11.0), dx, 3.0001),
            body("stiff", 1, at(11.0, 19.0), dx, 3.0001),
        ],
        joins: vec![[0, 1]],
        interfaces: vec![Interface {
            a: 0,
            b: 1,
            micromodulus: None,
            failure: Some(Failure::CriticalStretch(3e-4)),
            compression: None,
        }],
        boundary_conditions: vec![BoundaryCondition::InitialVelocity {
            region: cuboid([-1.0, -1.0, -1.0], [o[0] + 3.0 * dx, 1.0, 1.0]),
            velocity: [60.0, -5.0, 3.0],
        }],
        break_order: order,
        ..Default::default()
    }
}

/// The same impact on one block of one material: every pair has the same s00 and α, so
/// the vector paths test the exact thresholds themselves.
fn one_material_impact(order: BreakOrder) -> Scenario {
    let mut sc = bimaterial_impact(order);
    sc.materials.truncate(1);
    sc.bodies[1].material = 0;
    sc.interfaces.clear();
    sc
}

/// The bimaterial impact with the soft side LPS (ν = 0.3): LPS, PMB and LPS–PMB bonds; with
/// `both`, the stiff side LPS too (ν = 0.2, ω = δ/|ξ|).
fn lps_impact(order: BreakOrder, both: bool) -> Scenario {
    let mut sc = bimaterial_impact(order);
    let lps = |m: &peri_core::PmbMaterial, nu: f64, influence| {
        let Stiffness::BulkModulus(k) = m.stiffness else {
            unreachable!("a bulk modulus")
        };
        let mu = 3.0 * k * (1.0 - 2.0 * nu) / (2.0 * (1.0 + nu));
        peri_core::PmbMaterial {
            compression: m.compression,
            ..peri_core::PmbMaterial::lps(&m.name, m.density, (k, mu), influence, m.failure)
        }
    };
    sc.materials[0] = lps(&sc.materials[0], 0.3, peri_core::Influence::Unit);
    if both {
        sc.materials[1] = lps(&sc.materials[1], 0.2, peri_core::Influence::Inverse);
    }
    sc
}

fn with_contact(mut sc: Scenario) -> Scenario {
    sc.contact = Some(peri_core::ContactSettings::default());
    sc
}

#[test]
fn every_instruction_set_gives_identical_bits() {
    let paths = Isa::available();
    eprintln!("instruction sets run here: {paths:?}");
    let cases = [BreakOrder::NextStep, BreakOrder::SameStep]
        .into_iter()
        .flat_map(|o| {
            [
                bimaterial_impact(o),
                one_material_impact(o),
                // Node–node contact too: its AVX-512 screen of the candidates.
                with_contact(one_material_impact(o)),
                lps_impact(o, false),
                lps_impact(o, true),
            ]
            .map(|sc| (o, sc))
        });
    for (order, sc) in cases {
        let runs: Vec<Simulation> = paths
            .iter()
            .map(|&isa| {
                let mut sim = Simulation::new(&sc, 1).unwrap();
                sim.set_isa(isa).unwrap();
                assert_eq!(sim.isa(), isa);
                sim.run(150);
                sim
            })
            .collect();
        let a = &runs[0];
        assert_eq!(a.isa(), Isa::Portable);
        let broken = a.observables().broken_bond_ends;
        let total = a.bonds().len() as u64;
        assert!(
            broken * 50 > total,
            "{order:?}: the run should fracture: {broken} of {total} bond ends broken"
        );
        for b in &runs[1..] {
            assert!(
                state_bits(a) == state_bits(b),
                "{order:?}: state on {} differs from the portable path",
                b.isa()
            );
            assert_eq!(
                a.bonds().weight,
                b.bonds().weight,
                "{order:?}: broken bonds on {}",
                b.isa()
            );
        }
    }
    let missing: Vec<Isa> = Isa::ALL.into_iter().filter(|i| !i.supported()).collect();
    for isa in missing {
        let mut sim = Simulation::new(&bimaterial_impact(BreakOrder::NextStep), 1).unwrap();
        let err = sim.set_isa(isa).unwrap_err().to_string();
        assert!(err.contains("portable"), "{err}");
    }
}

fn state_bits(s: &Simulation) -> Vec<u64> {
    let n = s.nodes();
    n.state
        .iter()
        .flatten()
        .chain(n.velocity.iter().flatten())
        .chain(n.acceleration.iter().flatten())
        .chain(n.s_min.iter())
        .map(|x| x.to_bits())
        .collect()
}
