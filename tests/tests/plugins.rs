//! Plugins as users get them: real cdylibs built by cargo, loaded through libloading —
//! the workspace's microplastic, fatigue and PMB plugins, deliberately broken ones, and
//! an out-of-tree plugin made by `peri new plugin`.

mod support;

use std::path::{Path, PathBuf};
use std::sync::Arc;

use support::{broken_plugins, build, cargo, plugin_dir, workspace};

use peri_cli::plugin_host::{Host, PluginFatigue, PluginMaterial};
use peri_cli::plugins::curve;
use peri_core::{
    Body, Failure, Fatigue, Influence, NodeSource, PmbMaterial, Scenario, Shape, Simulation,
    Timestep, Vec3,
};
use peri_plugin::host::{self, Plugin};

fn open(name: &str) -> Arc<Plugin> {
    let path = plugin_dir().join(host::file_name(name));
    Arc::new(host::open(&path).unwrap_or_else(|e| panic!("{e}")))
}

fn parse(csv: &str) -> Vec<Vec<f64>> {
    csv.lines()
        .skip(1)
        .map(|l| l.split(',').map(|x| x.parse().unwrap()).collect())
        .collect()
}

#[test]
fn the_microplastic_loop_yields_sets_and_breaks() {
    // Seed Fig. 3: slope c to s_y, a plateau c·s_y, unloading on the elastic slope with
    // a permanent set; compressive yield at −c·s_y; breaking at s0 = 0.25.
    let p = open("microplastic");
    let path = [0.0, 0.004, -0.004, 0.003, 0.3];
    let text = curve(&p, &[0.002, 0.25], &path, 4).unwrap();
    insta::assert_snapshot!(text);
    let rows = parse(&text);
    let at = |s: f64| {
        rows.iter()
            .find(|r| (r[0] - s).abs() < 1e-12)
            .unwrap()
            .clone()
    };
    assert_eq!(at(0.001)[1], 0.001, "elastic: f/c = s");
    assert!((at(0.004)[1] - 0.002).abs() < 1e-15, "plateau at s_y");
    assert!(
        (at(0.004)[2] - 0.002).abs() < 1e-15,
        "permanent set s − s_y"
    );
    assert!((at(-0.004)[1] + 0.002).abs() < 1e-15, "compressive plateau");
    // The plastic stretch accumulated: 0.002 on the way out, 0.004 more on the way back.
    assert!((at(0.004)[3] - 0.002).abs() < 1e-15, "flow out");
    assert!((at(-0.004)[3] - 0.006).abs() < 1e-15, "flow back");
    let last = rows.last().unwrap();
    assert_eq!(last[4], 1.0, "breaks past s0");
    assert!(last[0] > 0.25 && rows[rows.len() - 2][0] <= 0.25);
}

#[test]
fn a_yield_stretch_above_the_break_stretch_yields_only_in_compression() {
    // The seed's concrete: s_y = 0.00839, s0 = 0.001. Pulled, a fresh bond is elastic
    // to s0 and breaks there, never yielding; crushed past −s_y, it flows and keeps the
    // set, and the crushed bond holds tension from s_p on until its stretch passes s0.
    let p = open("microplastic");
    let pulled = parse(&curve(&p, &[0.00839, 0.001], &[0.0, 0.002], 8).unwrap());
    for r in &pulled {
        if r[0] <= 0.001 {
            assert_eq!(
                (r[1], r[2], r[4]),
                (r[0], 0.0, 0.0),
                "elastic at s = {}",
                r[0]
            );
        } else {
            assert_eq!(r[4], 1.0, "broken past s0 at s = {}", r[0]);
        }
    }
    let crushed = parse(&curve(&p, &[0.00839, 0.001], &[0.0, -0.012, 0.0, 0.0015], 6).unwrap());
    // (The last row at a stretch: the path passes 0 twice.)
    let at = |s: f64| {
        crushed
            .iter()
            .rev()
            .find(|r| (r[0] - s).abs() < 1e-12)
            .unwrap_or_else(|| panic!("no row at s = {s}"))
            .clone()
    };
    let deepest = at(-0.012);
    assert!(
        (deepest[1] + 0.00839).abs() < 1e-15,
        "compressive plateau −s_y"
    );
    assert!((deepest[2] + 0.00361).abs() < 1e-15, "set s + s_y");
    // Back at zero stretch the set leaves the bond in tension, and it holds to s0.
    assert!((at(0.0)[1] - 0.00361).abs() < 1e-15, "tension from the set");
    assert_eq!(at(0.0)[4], 0.0);
    let last = crushed.last().unwrap();
    assert_eq!(last[4], 1.0, "broken past s0");
}

#[test]
fn a_fatigue_curve_spends_the_life_at_the_given_rate() {
    let p = open("fatigue");
    // A = 0.1, m = 2, range 1: 0.1 per cycle, spent after 10.
    let text = curve(&p, &[0.1, 2.0, 0.0], &[1.0; 12], 1).unwrap();
    insta::assert_snapshot!(text);
    let rows = parse(&text);
    assert_eq!(rows.len(), 10);
    assert_eq!(rows[9][3], 1.0);
    assert!((rows[4][2] - 0.5).abs() < 1e-12);
}

/// A 10³ glass block with small pseudo-random velocities, on two threads.
fn block(m: PmbMaterial) -> Simulation {
    block_on(m, 2)
}

/// [`block`] on `threads` threads.
fn block_on(m: PmbMaterial, threads: usize) -> Simulation {
    let dx = 1e-3;
    let sc = Scenario {
        materials: vec![m],
        bodies: vec![Body {
            name: "block".into(),
            material: 0,
            horizon: 3.0001 * dx,
            nodes: NodeSource::Lattice {
                shape: Shape::Box {
                    min: Vec3::zeros(),
                    max: Vec3::repeat(10.0 * dx),
                },
                spacing: dx,
                anchor: None,
            },
            initial_velocity: [0.0; 3],
        }],
        timestep: Timestep::Fixed(1e-7),
        ..Default::default()
    };
    let mut sim = Simulation::new(&sc, threads).unwrap();
    let mut seed = 0x2545f4914f6cdd1du64;
    for v in sim.nodes_mut().velocity.iter_mut() {
        for c in v.iter_mut() {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            *c = 2.0 * ((seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5);
        }
    }
    sim.refresh();
    sim
}

#[test]
fn the_pmb_plugin_reproduces_the_built_in_pmb() {
    // Same law, same stretches bit for bit; only the order of the force sums differs,
    // so results agree to round-off. Bounds: the first accelerations within 1e-12 of
    // the largest (the issue's 1e-12), positions after 300 steps within 1e-12 of the
    // block's size, the displacement field within 1e-9 of its largest value (positions
    // carry round-off of ~1e-18 m, against displacements of ~1e-6 m), and the same
    // number of bonds broken.
    let p = open("pmb");
    for s0 in [f64::INFINITY, 1.2e-3] {
        let failure = if s0.is_finite() {
            Failure::CriticalStretch(s0)
        } else {
            Failure::Unbreakable
        };
        let built_in = PmbMaterial::new("glass", 2200.0, 14.9e9, failure);
        let mut plugged = built_in.clone();
        plugged.law = Some(peri_core::Law(Arc::new(PluginMaterial::new(
            p.create(&[s0]).unwrap(),
        ))));
        let (mut a, mut b) = (block(built_in), block(plugged));
        let acc = |s: &Simulation, i: usize| s.nodes().acceleration[i].to_vec();
        let (adiff, amax) = worst(&a, &b, acc);
        assert!(adiff <= 1e-12 * amax, "accelerations {adiff:e} of {amax:e}");
        a.run(300);
        b.run(300);
        assert!(b.law_error().is_none());
        let disp = |s: &Simulation, i: usize| s.nodes().displacement(i).to_vec();
        let scale = worst(&a, &b, disp).1;
        let position = |s: &Simulation, i: usize| s.nodes().state[i][..3].to_vec();
        let moved = worst(&a, &b, position).0;
        let (ba, bb) = (
            a.observables().broken_bond_ends,
            b.observables().broken_bond_ends,
        );
        eprintln!(
            "s0 {s0}: first accelerations differ by {:.2e} of the largest; positions after 300 steps by {moved:.3e} m ({:.2e} of the displacement {scale:.3e} m); broken {ba} / {bb}",
            adiff / amax,
            moved / scale
        );
        assert!(moved <= 1e-12 * 10e-3, "positions: {moved:e} m");
        assert!(
            moved <= 1e-9 * scale,
            "displacements: {moved:e} vs {scale:e}"
        );
        assert_eq!(ba, bb);
        if s0.is_finite() {
            assert!(ba > 0, "the fracture case should break bonds");
        }
        // The stress of a frame goes through the plugin's forces too (on a copy of its
        // state): the same as the built-in's, to round-off of the largest component.
        let stress = |s: &Simulation, i: usize| s.stress(i).to_vec();
        let (sdiff, smax) = worst(&a, &b, stress);
        assert!(
            smax > 0.0 && sdiff <= 1e-9 * smax,
            "stress {sdiff:e} of {smax:e}"
        );
        // Its energy call gives the built-in's strain energy and, where bonds break, what
        // they held, to round-off; the balance covers its bonds, so no warning.
        let (oa, ob) = (a.observables(), b.observables());
        let close = |x: f64, y: f64| (x - y).abs() <= 1e-9 * x.abs().max(y.abs());
        assert!(oa.strain_energy > 0.0);
        assert!(
            close(oa.strain_energy, ob.strain_energy),
            "strain energy {:e} / {:e}",
            oa.strain_energy,
            ob.strain_energy
        );
        assert!(
            close(oa.ledger.broken, ob.ledger.broken),
            "broken {:e} / {:e}",
            oa.ledger.broken,
            ob.ledger.broken
        );
        assert!(
            close(oa.energy_residual(), ob.energy_residual())
                || (oa.energy_residual() - ob.energy_residual()).abs() <= 1e-9 * oa.total_energy(),
            "residual {:e} / {:e}",
            oa.energy_residual(),
            ob.energy_residual()
        );
        assert!(b.balance_covers_every_bond());
        assert!(!b
            .warnings()
            .iter()
            .any(|w| w.contains("leave out the bonds")));
    }
}

/// The largest |x − y| over the owned nodes' `f` values of `a` and `b`, and the largest
/// |x| of `a`'s.
fn worst(a: &Simulation, b: &Simulation, f: impl Fn(&Simulation, usize) -> Vec<f64>) -> (f64, f64) {
    (0..a.nodes().n_owned).fold((0.0, 0.0), |(d, m), i| {
        let (x, y) = (f(a, i), f(b, i));
        let d = x
            .iter()
            .zip(&y)
            .map(|(p, q)| (p - q).abs())
            .fold(d, f64::max);
        (d, x.iter().map(|p| p.abs()).fold(m, f64::max))
    })
}

#[test]
fn the_lps_plugin_reproduces_the_built_in_lps() {
    // A state-based law on ABI v2: m and θ in its node pass, t_ij + t_ji in its bond
    // call, W in its energy call. The same physics as `model = lps` (without α); the
    // sums are in another order, so the results agree to round-off: first accelerations
    // within 1e-12 of the largest, the displacements after 300 steps within 1e-9 of the
    // largest, the same bonds broken, energies within 1e-9.
    let p = open("lps");
    assert_eq!((p.abi_version, p.node_slots, p.state_slots), (2, 4, 0));
    // Glass at ν = 0.2.
    let (k, nu) = (14.9e9, 0.2);
    let mu = 3.0 * k * (1.0 - 2.0 * nu) / (2.0 * (1.0 + nu));
    for (influence, s0) in [
        (Influence::Unit, f64::INFINITY),
        (Influence::Inverse, f64::INFINITY),
        (Influence::Unit, 4e-4),
    ] {
        let failure = if s0.is_finite() {
            Failure::CriticalStretch(s0)
        } else {
            Failure::Unbreakable
        };
        let mut built_in = PmbMaterial::lps("glass", 2200.0, (k, mu), influence, failure);
        built_in.compression = 0.0;
        let mut plugged = PmbMaterial::new("glass", 2200.0, k, Failure::Unbreakable);
        let inverse = f64::from(u8::from(influence == Influence::Inverse));
        let law = p.create(&[k, mu, inverse, s0]).unwrap();
        plugged.law = Some(peri_core::Law(Arc::new(PluginMaterial::new(law))));
        let (mut a, mut b) = (block(built_in), block(plugged));
        let acc = |s: &Simulation, i: usize| s.nodes().acceleration[i].to_vec();
        let (da, amax) = worst(&a, &b, acc);
        // Momentum: the plugin's bond force t_ij + t_ji is the same at both ends, so the
        // total stays to round-off of Σ m|v|, with bonds breaking too.
        let p0 = b.observables().momentum;
        let nd = b.nodes();
        let swing: f64 = (0..nd.n_owned)
            .map(|i| {
                nd.density[i] * nd.state[i][3] * nd.velocity[i].iter().map(|v| v.abs()).sum::<f64>()
            })
            .sum();
        a.run(300);
        b.run(300);
        let p1 = b.observables().momentum;
        let drift = (0..3).map(|c| (p1[c] - p0[c]).abs()).fold(0.0, f64::max);
        assert!(
            drift <= 1e-12 * swing,
            "momentum drifted by {drift:e} of Σ m|v| = {swing:e}"
        );
        assert!(b.law_error().is_none(), "{:?}", b.law_error());
        let disp = |s: &Simulation, i: usize| s.nodes().displacement(i).to_vec();
        let (du, umax) = worst(&a, &b, disp);
        let stress = |s: &Simulation, i: usize| s.stress(i).to_vec();
        let (ds, smax) = worst(&a, &b, stress);
        let (oa, ob) = (a.observables(), b.observables());
        eprintln!(
            "{influence:?}, s0 {s0}: accelerations {:.2e}, displacements {:.2e}, stress {:.2e} of the largest; strain energy {:.6e} / {:.6e} J; broken {} / {} (held {:.4e} / {:.4e} J); residual {:.3e} / {:.3e} J",
            da / amax,
            du / umax,
            ds / smax,
            oa.strain_energy,
            ob.strain_energy,
            oa.broken_bond_ends,
            ob.broken_bond_ends,
            oa.ledger.broken,
            ob.ledger.broken,
            oa.energy_residual(),
            ob.energy_residual()
        );
        assert!(da <= 1e-12 * amax, "accelerations {da:e} of {amax:e}");
        assert!(du <= 1e-9 * umax, "displacements {du:e} of {umax:e}");
        assert!(ds <= 1e-9 * smax, "stress {ds:e} of {smax:e}");
        assert_eq!(oa.broken_bond_ends, ob.broken_bond_ends);
        let close = |x: f64, y: f64, tol: f64| (x - y).abs() <= tol * x.abs().max(y.abs());
        assert!(close(oa.strain_energy, ob.strain_energy, 1e-9));
        assert!(b.balance_covers_every_bond());
        if s0.is_finite() {
            assert!(
                oa.broken_bond_ends > 0,
                "the fracture case should break bonds"
            );
            // What broken bonds held: the built-in LPS and the plugin both take the fall
            // of W_i with θ as it was.
            assert!(
                close(oa.ledger.broken, ob.ledger.broken, 1e-9),
                "broken {:e} / {:e}",
                oa.ledger.broken,
                ob.ledger.broken
            );
        }
    }
}

#[test]
fn a_state_based_plugin_gives_the_same_bits_on_any_thread_count_instruction_set_and_after_a_resume()
{
    // The node state (m, θ) is the host's: reduced in a fixed order per node, saved in
    // the checkpoint. A block of the LPS plugin shaken until bonds break, on 1 and 2
    // threads, and saved at step 100 and resumed in a fresh model.
    let p = open("lps");
    let make = |threads: usize| {
        let mut m = PmbMaterial::new("glass", 2200.0, 14.9e9, Failure::Unbreakable);
        let law = p.create(&[14.9e9, 11.175e9, 1.0, 4e-4]).unwrap();
        m.law = Some(peri_core::Law(Arc::new(PluginMaterial::new(law))));
        block_on(m, threads)
    };
    let bits = |s: &Simulation| -> Vec<u64> {
        (0..s.nodes().n_owned)
            .flat_map(|i| s.nodes().state[i][..3].to_vec())
            .chain([s.observables().strain_energy, s.observables().ledger.broken])
            .map(f64::to_bits)
            .collect()
    };
    let (mut one, mut two) = (make(1), make(2));
    one.run(100);
    let saved = one.save_state().unwrap();
    one.run(200);
    two.run(300);
    assert!(one.observables().broken_bond_ends > 0);
    assert_eq!(bits(&one), bits(&two), "1 and 2 threads");
    let mut resumed = make(2);
    resumed.restore_state(&saved).unwrap();
    resumed.run(200);
    assert_eq!(bits(&one), bits(&resumed), "resumed at step 100");
    // And on every instruction set the CPU runs: the general path's loops compiled for
    // AVX2 and AVX-512 give the portable bits.
    for isa in peri_core::Isa::available() {
        let mut on = make(2);
        on.set_isa(isa).unwrap();
        on.run(300);
        assert_eq!(bits(&one), bits(&on), "{isa}");
    }
}

#[test]
fn a_plugin_built_for_abi_v1_loads_and_runs_as_before() {
    // A v1 descriptor (smaller, without node state or energy) and v1 calls (the plugin
    // reads only their v1 prefix): PMB without breaking, as the built-in gives it.
    let lib = broken_plugins().join(host::file_name("v1"));
    let p = Arc::new(host::open(&lib).unwrap_or_else(|e| panic!("{e}")));
    assert_eq!(
        (p.name.as_str(), p.abi_version, p.node_slots),
        ("v1pmb", 1, 0)
    );
    let law = PluginMaterial::new(p.create(&[]).unwrap());
    assert!(!peri_core::BondLaw::knows_energy(&law));
    let built_in = PmbMaterial::new("glass", 2200.0, 14.9e9, Failure::Unbreakable);
    let mut plugged = built_in.clone();
    plugged.law = Some(peri_core::Law(Arc::new(law)));
    let (mut a, mut b) = (block(built_in), block(plugged));
    a.run(100);
    b.run(100);
    assert!(b.law_error().is_none());
    let disp = |s: &Simulation, i: usize| s.nodes().displacement(i).to_vec();
    let (du, umax) = worst(&a, &b, disp);
    assert!(du <= 1e-9 * umax, "displacements {du:e} of {umax:e}");
    // It reports no energy: left out, and said so.
    assert_eq!(b.observables().strain_energy, 0.0);
    assert!(!b.balance_covers_every_bond());
    assert!(b.warnings().iter().any(|w| w.contains("`v1pmb`")));
}

#[test]
fn a_bond_cycled_at_a_constant_range_breaks_after_one_over_a_eps_m_cycles() {
    // Two nodes, one bond; each cycle stretches it to +ε/2 and −ε/2 (range ε = 1e-3),
    // then ends the cycle. A = 1e3, m = 2: A ε^m = 1e-3, so N = 1000 (± 1).
    let p = open("fatigue");
    let law = peri_core::Law::<dyn peri_core::FatigueLaw>(Arc::new(PluginFatigue(
        p.create(&[1e3, 2.0, 0.0]).unwrap(),
    )));
    let mut m = PmbMaterial::new("steel", 8000.0, 160e9, Failure::Unbreakable);
    m.fatigue = Some(Fatigue {
        law,
        cycles_per_impact: 1.0,
    });
    let dx = 1e-3;
    let sc = Scenario {
        materials: vec![m],
        bodies: vec![Body {
            name: "pair".into(),
            material: 0,
            horizon: 1.5 * dx,
            nodes: NodeSource::Explicit {
                positions: vec![[0.0; 3], [dx, 0.0, 0.0]],
                volumes: vec![dx * dx * dx; 2],
            },
            initial_velocity: [0.0; 3],
        }],
        timestep: Timestep::Fixed(1e-9),
        ..Default::default()
    };
    let mut sim = Simulation::new(&sc, 1).unwrap();
    let eps = 1e-3;
    let mut broke_at = None;
    for cycle in 1..=1100u32 {
        for s in [0.5 * eps, -0.5 * eps] {
            sim.nodes_mut().state[1][0] = dx * (1.0 + s);
            sim.refresh();
        }
        sim.end_cycle();
        if sim.bonds().weight.iter().all(|&w| w == 0) {
            broke_at = Some(cycle);
            break;
        }
        // Both ends keep the same life.
        assert_eq!(sim.bond_life()[0], sim.bond_life()[1]);
    }
    let n = broke_at.expect("the bond should fail within 1100 cycles");
    eprintln!("fatigue: broke after {n} cycles (1/(A ε^m) = 1000)");
    assert!((999..=1001).contains(&n), "{n}");
}

#[test]
fn broken_plugins_are_refused_with_the_reason_and_the_file() {
    let dir = broken_plugins();
    let why = |name: &str| {
        let path = dir.join(host::file_name(name));
        let e = host::open(&path)
            .err()
            .unwrap_or_else(|| panic!("{name} opened"));
        assert!(e.to_string().contains(&path.display().to_string()), "{e}");
        e.why
    };
    let text = std::env::temp_dir().join(format!("libperi_text-{}.so", std::process::id()));
    std::fs::write(&text, "not a library").unwrap();
    let e = host::open(&text).unwrap_err();
    assert!(
        e.why.contains("cannot be loaded as a shared library"),
        "{}",
        e.why
    );
    std::fs::remove_file(&text).unwrap();
    assert!(why("nosym").contains("exports no `peri_plugin_v1`"));
    assert!(
        why("abi2").contains("built for plugin ABI v2"),
        "{}",
        why("abi2")
    );
    assert!(
        why("badver").contains("says plugin ABI v99"),
        "{}",
        why("badver")
    );
    // A create that fails, through a deck: the plugin's own reason, at the call.
    let deck = material_deck(&format!(
        "plugin(\"{}\", x = 3)",
        dir.join(host::file_name("refuses")).display()
    ));
    let e = peri_deck::load_str_with(&deck, "refuses.peri", Path::new("."), &[], &Host::new())
        .unwrap_err();
    let r = e.render();
    assert!(
        r.contains("the plugin refused its parameters") && r.contains("x = 3 will never do"),
        "{r}"
    );
}

fn material_deck(model: &str) -> String {
    format!(
        r#"
material m {{ model = {model}  density = 2200 kg/m^3  bulk_modulus = 14.9 GPa }}
body b {{ material = m  lattice = cubic(spacing = 1 mm)  horizon = 3 mm  shape = box(min = (0, 0, 0), max = (12 mm, 4 mm, 4 mm)) }}
velocity {{ region = box(min = (-1 m, -1 m, -1 m), max = (1 mm, 1 m, 1 m))  value = (-5 m/s, free, free) }}
velocity {{ region = box(min = (11 mm, -1 m, -1 m), max = (1 m, 1 m, 1 m))  value = (5 m/s, free, free) }}
run {{ duration = 20 us }}
output {{ history {{ every = 5 steps  to = "out/history.csv" }}  summary {{ to = "out/summary.json" }} }}
"#
    )
}

#[test]
fn unknown_and_missing_parameters_are_named() {
    let lib = plugin_dir().join(host::file_name("microplastic"));
    let deck = material_deck(&format!(
        "plugin(\"{}\", yield_strech = 0.002)",
        lib.display()
    ));
    let r = peri_deck::load_str_with(&deck, "mp.peri", Path::new("."), &[], &Host::new())
        .unwrap_err()
        .render();
    assert!(
        r.contains("has no parameter `yield_strech`")
            && r.contains("did you mean `yield_stretch`?"),
        "{r}"
    );
    assert!(r.contains("needs yield_stretch, break_stretch"), "{r}");
}

/// Runs `material_deck` with the broken plugin `name` on 2 threads, its outputs under a
/// fresh directory; returns that directory and how the run ended.
fn run_broken(name: &str) -> (PathBuf, Result<(), peri_cli::runner::RunError>) {
    let lib = broken_plugins().join(host::file_name(name));
    let out = std::env::temp_dir().join(format!("peri-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    let path = out.join(format!("{name}.peri"));
    std::fs::create_dir_all(&out).unwrap();
    std::fs::write(
        &path,
        material_deck(&format!("plugin(\"{}\")", lib.display())),
    )
    .unwrap();
    let deck =
        peri_deck::load_with(&path, &[], &Host::new()).unwrap_or_else(|e| panic!("{}", e.render()));
    let opt = peri_cli::runner::RunOptions {
        threads: 2,
        quiet: true,
        out_dir: Some(out.clone()),
        ..Default::default()
    };
    let result = peri_cli::runner::run(&deck, &path, &opt);
    (out, result)
}

/// Runs the broken plugin `name` as [`run_broken`] does; its output directory and the
/// message of the fault that must have stopped the run.
fn fault_of(name: &str) -> (PathBuf, String) {
    match run_broken(name) {
        (out, Err(peri_cli::runner::RunError::Fault(msg))) => (out, msg),
        (_, other) => panic!("{name}: expected a fault, got {other:?}"),
    }
}

#[test]
fn a_panic_inside_a_plugin_ends_the_run_cleanly_with_its_outputs_intact() {
    let (out, result) = run_broken("panicky");
    match result {
        Err(peri_cli::runner::RunError::Plugin(msg)) => {
            assert!(
                msg.contains("panicked at panicky/src/lib.rs:13:")
                    && msg.contains("too much for me"),
                "{msg}"
            );
            assert!(msg.contains("libperi_panicky"), "names the file: {msg}");
        }
        other => panic!("expected a plugin failure, got {other:?}"),
    }
    // The history up to the failure is complete and under its own name; so is the summary.
    let history = std::fs::read_to_string(out.join("out/history.csv")).unwrap();
    assert!(history.lines().count() >= 2, "{history}");
    let columns = history.lines().next().unwrap().split(',').count();
    assert_eq!(columns, 17 + 2 * 7, "the ledger and the two grips' loads");
    assert!(history.lines().all(|l| l.split(',').count() == columns));
    assert!(out.join("out/summary.json").exists());
    std::fs::remove_dir_all(&out).unwrap();
}

#[test]
fn a_plugin_returning_nan_stops_the_run_naming_the_law_and_the_node() {
    // Before: "done", exit 0, NaN in every frame and `null` in the summary.
    let (out, msg) = fault_of("nan");
    for needle in [
        "not finite",
        "of body `b`",
        "the bond law `nan` of a plugin returning NaN",
        "gets a force that is not finite from the bond law `nan`",
    ] {
        assert!(msg.contains(needle), "`{needle}` in {msg}");
    }
    // The history up to the fault has no NaN in it: the run stopped at the step it
    // appeared, before any row could hold it.
    let history = std::fs::read_to_string(out.join("out/history.csv")).unwrap();
    assert!(history.lines().count() >= 2, "{history}");
    assert!(!history.to_lowercase().contains("nan"), "{history}");
    std::fs::remove_dir_all(&out).unwrap();
}

/// `peri new plugin NAME [--state-based]` in a fresh temporary folder, built as a user
/// builds it (in its own target directory, whatever this test run uses) and opened: the
/// folder, the crate, its library and the plugin.
fn from_template(name: &str, state_based: bool) -> (PathBuf, PathBuf, PathBuf, Arc<Plugin>) {
    let root = std::env::temp_dir().join(format!("peri-template-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&root);
    let krate = peri_cli::new::plugin(name, &root, state_based).unwrap();
    assert!(!krate.starts_with(workspace()));
    build(
        cargo()
            .current_dir(&krate)
            .env_remove("CARGO_TARGET_DIR")
            .args(["build", "--release", "-q"]),
    );
    let lib = krate.join("target/release").join(host::file_name(name));
    let p = Arc::new(host::open(&lib).unwrap_or_else(|e| panic!("{e}")));
    (root, krate, lib, p)
}

#[test]
fn an_out_of_tree_plugin_from_the_template_builds_loads_and_runs() {
    // `peri new plugin` writes a crate that builds with plain `cargo build --release`
    // against peri-plugin alone, outside this workspace; a deck names its library.
    let (root, krate, lib, p) = from_template("softening", false);
    assert_eq!(p.name, "softening");
    // Its README's curve command names the library it built, from the crate's folder.
    let readme = std::fs::read_to_string(krate.join("README.md")).unwrap();
    let command = readme
        .lines()
        .find_map(|l| l.trim().strip_prefix("peri plugins curve "))
        .expect("the README shows a curve command");
    let named = command.split(' ').next().unwrap();
    assert_eq!(krate.join(named), lib, "{command}");
    // Its curve: linear to the peak, softening after, broken at the failure stretch.
    let rows = parse(&curve(&p, &[1e-3, 3e-3], &[0.0, 0.002, 0.0, 0.004], 2).unwrap());
    assert_eq!(rows[1][1], 1e-3);
    assert!((rows[2][1] - 5e-4).abs() < 1e-15);
    assert_eq!(rows.last().unwrap()[3], 1.0);
    // And a bar of it pulled apart at 5 m/s for 20 µs, through a deck.
    let deck = material_deck(&format!(
        "plugin(\"{}\", peak_stretch = 1e-4, failure_stretch = 1e-3)",
        lib.display()
    ));
    let checked = peri_deck::load_str_with(&deck, "soft.peri", &root, &[], &Host::new())
        .unwrap_or_else(|e| panic!("{}", e.render()));
    let mut sim = Simulation::new(&checked.scenario, 2).unwrap();
    sim.run(150);
    assert!(sim.law_error().is_none());
    assert!(
        sim.observables().broken_bond_ends > 0,
        "the bar should break"
    );
    std::fs::remove_dir_all(&root).unwrap();
}

#[test]
fn an_out_of_tree_state_based_plugin_from_the_template_is_the_built_in_lps() {
    // `peri new plugin --state-based` writes the linear peridynamic solid on ABI v2 (node
    // pass, far ends' state, energy), building outside this workspace: the same motion
    // and energy as the built-in `model = lps` with ω = 1, to round-off.
    let (root, _, _, p) = from_template("mysolid", true);
    assert_eq!(
        (p.name.as_str(), p.abi_version, p.node_slots),
        ("mysolid", 2, 2)
    );
    let (k, mu) = (14.9e9, 11.175e9);
    let mut built_in = PmbMaterial::lps(
        "glass",
        2200.0,
        (k, mu),
        Influence::Unit,
        Failure::Unbreakable,
    );
    built_in.compression = 0.0;
    let mut plugged = PmbMaterial::new("glass", 2200.0, k, Failure::Unbreakable);
    let law = PluginMaterial::new(p.create(&[k, mu, f64::INFINITY]).unwrap());
    plugged.law = Some(peri_core::Law(Arc::new(law)));
    let (mut a, mut b) = (block(built_in), block(plugged));
    a.run(200);
    b.run(200);
    assert!(b.law_error().is_none());
    let disp = |s: &Simulation, i: usize| s.nodes().displacement(i).to_vec();
    let (du, umax) = worst(&a, &b, disp);
    let (ea, eb) = (a.observables().strain_energy, b.observables().strain_energy);
    eprintln!(
        "template LPS: displacements {:.2e} of the largest, strain energy {ea:.6e} / {eb:.6e} J",
        du / umax
    );
    assert!(du <= 1e-9 * umax, "displacements {du:e} of {umax:e}");
    assert!(
        (ea - eb).abs() <= 1e-9 * ea,
        "strain energy {ea:e} / {eb:e}"
    );
    std::fs::remove_dir_all(&root).unwrap();
}

#[test]
fn fatigue_alone_damages_a_block_under_repeated_impact_the_same_on_any_thread_count() {
    // decks/fatigue-impacts.peri: bonds that never break by stretch, a fatigue law, each
    // impact one cycle standing for 1000. Damage must come, and grow, from fatigue
    // alone; the records must be identical on 1 and 2 threads.
    let path = workspace().join("decks/fatigue-impacts.peri");
    let text = support::with_built_plugins(&std::fs::read_to_string(&path).unwrap());
    let deck = peri_deck::load_str_with(
        &text,
        "fatigue-impacts.peri",
        &workspace().join("decks"),
        &[],
        &Host::new(),
    )
    .unwrap_or_else(|e| panic!("{}", e.render()));
    let run = |threads| {
        let mut sim = Simulation::new(&deck.scenario, threads).unwrap();
        while sim.impact_records().len() < 3 && sim.step_count() < 8000 {
            sim.run(100);
        }
        sim
    };
    let (a, b) = (run(1), run(2));
    let r = a.impact_records();
    assert!(r.len() >= 3, "{} impacts", r.len());
    assert_eq!(
        r,
        b.impact_records(),
        "records differ between 1 and 2 threads"
    );
    for w in r.windows(2) {
        assert!(
            w[1].broken_bond_ends > w[0].broken_bond_ends,
            "damage grows: {r:?}"
        );
    }
    assert!(
        r[0].broken_bond_ends > 0,
        "the first impact's cycle breaks bonds"
    );
    assert!(a.cycles() >= 3);
    eprintln!(
        "fatigue impacts: broken {:?}, peak acceleration {:?}",
        r.iter().map(|x| x.broken_bond_ends).collect::<Vec<_>>(),
        r.iter().map(|x| x.peak_acceleration).collect::<Vec<_>>()
    );
}

#[test]
fn a_plugin_returning_infinity_or_making_energy_stops_the_run_naming_the_law() {
    let (out, msg) = fault_of("inf");
    assert!(
        msg.contains("not finite") && msg.contains("the bond law `inf`"),
        "{msg}"
    );
    // The bond, by the node at its other end and its stretch past the law's 1e-4.
    let at = msg.find("its bond to node ").expect("the bond is named");
    let stretch: f64 = msg[at..]
        .split("(stretch ")
        .nth(1)
        .and_then(|t| t.split(')').next())
        .and_then(|t| t.parse().ok())
        .unwrap_or_else(|| panic!("{msg}"));
    assert!(stretch > 1e-4, "{msg}");
    let history = std::fs::read_to_string(out.join("out/history.csv")).unwrap();
    assert!(!history.to_lowercase().contains("inf"), "{history}");
    std::fs::remove_dir_all(&out).unwrap();
    // Negative damping: every bond gives back more than it took, a little each step, so
    // the energy grows without bound long before any node is fast enough to run away.
    let (out, msg) = fault_of("pump");
    for needle in [
        "the energy rose to",
        "above the",
        "of body `b`",
        "a bond law that makes energy",
        "the bond law `pump`",
    ] {
        assert!(msg.contains(needle), "`{needle}` in {msg}");
    }
    std::fs::remove_dir_all(&out).unwrap();
}

#[test]
fn a_deck_from_elsewhere_is_checked_without_running_its_plugins() {
    // Loading a library runs its code: the tattler's writes a file as it is loaded.
    let lib = broken_plugins().join(host::file_name("tattler"));
    let marker = std::env::temp_dir().join(format!("peri-tattler-{}", std::process::id()));
    let _ = std::fs::remove_file(&marker);
    let deck = material_deck(&format!("plugin(\"{}\")", lib.display()));
    let e = peri_deck::load_str_with(
        &deck,
        "elsewhere.peri",
        Path::new("."),
        &[],
        &Host::find_only(),
    )
    .unwrap_err()
    .render();
    for needle in [
        "--no-plugins",
        "would be loaded from",
        &lib.display().to_string(),
        "nothing was loaded",
    ] {
        assert!(e.contains(needle), "`{needle}` in {e}");
    }
    // Everything else was checked: the same deck with a mistake elsewhere says so too.
    let bad = deck.replace("density = 2200 kg/m^3", "density = 2200 kg");
    let e2 = peri_deck::load_str_with(
        &bad,
        "elsewhere.peri",
        Path::new("."),
        &[],
        &Host::find_only(),
    )
    .unwrap_err()
    .render();
    assert!(
        e2.contains("would be loaded from") && e2.contains("density"),
        "{e2}"
    );
    assert!(!marker.exists(), "--no-plugins ran the plugin's code");
    // Trusted, it loads, and its code ran.
    peri_deck::load_str_with(&deck, "trusted.peri", Path::new("."), &[], &Host::new())
        .unwrap_or_else(|e| panic!("{}", e.render()));
    assert!(
        marker.exists(),
        "the tattler did not run: the test proves nothing"
    );
    std::fs::remove_file(&marker).unwrap();
}

#[test]
fn a_plugin_that_anyone_may_change_is_refused_before_it_is_loaded() {
    use std::os::unix::fs::PermissionsExt;
    let dir = std::env::temp_dir().join(format!("peri-open-plugin-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let lib = dir.join(host::file_name("pmb"));
    std::fs::copy(plugin_dir().join(host::file_name("pmb")), &lib).unwrap();
    let mode =
        |p: &Path, m: u32| std::fs::set_permissions(p, std::fs::Permissions::from_mode(m)).unwrap();
    mode(&lib, 0o666);
    let e = host::open(&lib).unwrap_err();
    assert!(
        e.why.contains("writable by every user (mode 666)") && e.why.contains("chmod o-w"),
        "{e}"
    );
    mode(&lib, 0o644);
    mode(&dir, 0o777);
    let e = host::open(&lib).unwrap_err();
    assert!(
        e.why.contains("its folder") && e.why.contains("writable by every user"),
        "{e}"
    );
    // A shared folder with the sticky bit (as /tmp) lets no one replace another's file.
    mode(&dir, 0o1777);
    host::open(&lib).unwrap_or_else(|e| panic!("{e}"));
    mode(&dir, 0o755);
    std::fs::remove_dir_all(&dir).unwrap();
}
