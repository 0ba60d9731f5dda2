//! High-cycle fatigue under the relaxation solver, with the real fatigue plugin loaded
//! through libloading: the cycle jump against the law's own count, blocks of cycles
//! against cycle-by-cycle relaxation, the same bits on any thread count and after a
//! resume, and no allocation in a block (a counting global allocator watches it).

mod support;

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, Mutex, MutexGuard};

use support::{plugin_dir, with_built_plugins, workspace};

use peri_cli::plugin_host::Host;
use peri_cli::runner::{self, RunOptions};

use peri_cli::plugin_host::PluginFatigue;
use peri_core::{
    Amplitude, Body, BoundaryCondition, Cycling, Failure, Fatigue, NodeSource, PmbMaterial,
    PreCrack, Relaxation, Scenario, Shape, Simulation, Solver, Vec3,
};
use peri_plugin::host;

struct Counting;

static ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);

// SAFETY: defers to the system allocator and only counts.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        // SAFETY: same contract as ours.
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: same contract as ours.
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

/// The allocation counter is global: the tests take turns.
fn one_at_a_time() -> MutexGuard<'static, ()> {
    static TURN: Mutex<()> = Mutex::new(());
    TURN.lock().unwrap_or_else(|e| e.into_inner())
}

/// Steel that breaks only by fatigue: the fatigue plugin with `A` and `m`.
fn fatiguing_steel(a: f64, m: f64) -> PmbMaterial {
    let path = plugin_dir().join(host::file_name("fatigue"));
    let plugin = Arc::new(host::open(&path).unwrap_or_else(|e| panic!("{e}")));
    let law = peri_core::Law::<dyn peri_core::FatigueLaw>(Arc::new(PluginFatigue(
        plugin.create(&[a, m, 0.0]).unwrap(),
    )));
    let mut steel = PmbMaterial::new("steel", 7800.0, 160e9, Failure::Unbreakable);
    steel.fatigue = Some(Fatigue {
        law,
        cycles_per_impact: 1.0,
    });
    steel
}

/// The region `min`..`max` [m] held, moving at `v` [m/s].
fn grip(min: [f64; 3], max: [f64; 3], v: [f64; 3]) -> BoundaryCondition {
    BoundaryCondition::Velocity {
        region: Shape::Box {
            min: Vec3::from(min),
            max: Vec3::from(max),
        },
        velocity: v,
        components: [true; 3],
        amplitude: Amplitude::constant(),
    }
}

/// Relaxation to 1e-7 of the load, the load history in one step of 1 s, then `count`
/// cycles to `ratio` of it, at most `max_jump` a block.
fn cycling(count: u64, ratio: f64, max_jump: u64) -> Solver {
    Solver::Relaxation(Relaxation {
        tolerance: 1e-7,
        max_iterations: 200_000,
        load_step: 1.0,
        cycles: Some(Cycling {
            count,
            ratio,
            start: 1.0,
            period: 1.0,
            max_jump,
        }),
    })
}

#[test]
fn one_block_jumps_to_the_cycle_that_spends_a_bond() {
    let _turn = one_at_a_time();
    // One bond between two held nodes, stretched to s = 2e-3 and cycled to half of it:
    // the range is ε = 1e-3 and A ε^m = 1e3 · 1e-6 = 1e-3 of its life a cycle, so it
    // breaks at cycle 1000. One block finds that (the law asked what one cycle costs),
    // and the next one, with nothing left to fatigue, runs the rest at once.
    let dx = 1e-3;
    let sc = Scenario {
        materials: vec![fatiguing_steel(1e3, 2.0)],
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
        boundary_conditions: vec![
            grip([-1.0; 3], [0.5 * dx, 1.0, 1.0], [0.0; 3]),
            grip([0.5 * dx, -1.0, -1.0], [1.0; 3], [2e-3 * dx, 0.0, 0.0]),
        ],
        solver: cycling(5000, 0.5, u64::MAX),
        ..Default::default()
    };
    let mut sim = Simulation::new(&sc, 1).unwrap();
    sim.run(1);
    assert_eq!(sim.cycles(), 0);
    assert_eq!(sim.cycles_left(), 5000);
    let life = sim.bond_life()[0];
    assert_eq!(life, 1.0);
    sim.run(1);
    let n = sim.cycles();
    eprintln!("one bond: broke in one block at cycle {n} (1/(A ε^m) = 1000)");
    assert!((999..=1001).contains(&n), "{n}");
    assert!(sim.bonds().weight.iter().all(|&w| w == 0), "the bond broke");
    assert!(sim.bond_life()[0] <= 1e-12);
    sim.run(1);
    assert_eq!(
        (sim.cycles(), sim.cycles_left(), sim.step_count()),
        (5000, 0, 3)
    );
}

/// A notched steel plate `nx` × `ny` × 2 (Δx = 1 mm; the notch 3 mm deep from x = 0 at
/// mid-height), gripped three layers deep at both ends and pulled to a strain of 1e-3,
/// then cycled to a tenth of it (`count` cycles, at most `max_jump` a block); A = 1e6,
/// m = 3, so that the first bond goes within tens of cycles.
fn notched_plate(nx: usize, ny: usize, count: u64, max_jump: u64) -> Scenario {
    let dx = 1e-3;
    let (w, h) = (nx as f64 * dx, ny as f64 * dx);
    Scenario {
        materials: vec![fatiguing_steel(1e6, 3.0)],
        bodies: vec![Body {
            name: "plate".into(),
            material: 0,
            horizon: 3.0001 * dx,
            nodes: NodeSource::Lattice {
                shape: Shape::Box {
                    min: Vec3::new(0.0, 0.0, 0.0),
                    max: Vec3::new(w, h, 2.0 * dx),
                },
                spacing: dx,
                anchor: None,
            },
            initial_velocity: [0.0; 3],
        }],
        pre_cracks: vec![PreCrack {
            origin: Vec3::new(-dx, 0.5 * h, -dx),
            edge_a: Vec3::new(4.0 * dx, 0.0, 0.0),
            edge_b: Vec3::new(0.0, 0.0, 4.0 * dx),
        }],
        boundary_conditions: vec![
            grip([-1.0; 3], [1.0, 3.0 * dx, 1.0], [0.0; 3]),
            grip([-1.0, h - 3.0 * dx, -1.0], [1.0; 3], [0.0, 1e-3 * h, 0.0]),
        ],
        solver: cycling(count, 0.1, max_jump),
        ..Default::default()
    }
}

/// The cycles run and the broken bond ends after each step of `sim` until its cycles
/// are done.
fn crack_history(sim: &mut Simulation) -> Vec<(u64, u64)> {
    let mut rows = Vec::new();
    sim.run(1);
    while sim.cycles_left() > 0 {
        sim.run(1);
        assert!(sim.fault().is_none(), "{:?}", sim.fault());
        rows.push((sim.cycles(), sim.observables().broken_bond_ends));
    }
    rows
}

#[test]
fn blocks_of_cycles_break_what_cycle_by_cycle_relaxation_breaks() {
    let _turn = one_at_a_time();
    // The physics of the jump: between breaks a bond's strain range is constant, so a
    // block that spends the nearest bond's life in one call of the law must break the
    // bonds that relaxing at the peak and the trough cycle after cycle breaks, at the
    // same cycles. The notch grows in both, and the bonds broken after each block are
    // those cycle by cycle had broken by then (a cycle either way for the rounding of
    // N cycles at once against N one by one).
    let count = 150;
    let mut one_by_one = Simulation::new(&notched_plate(10, 12, count, 1), 2).unwrap();
    let mut jumping = Simulation::new(&notched_plate(10, 12, count, u64::MAX), 2).unwrap();
    let slow = crack_history(&mut one_by_one);
    let fast = crack_history(&mut jumping);
    assert_eq!(slow.len() as u64, count, "one block a cycle");
    let broken_by = |n: u64| {
        slow.iter()
            .take_while(|r| r.0 <= n)
            .last()
            .map_or(0, |r| r.1)
    };
    let total = fast.last().unwrap().1;
    eprintln!(
        "{} blocks for {count} cycles, {total} bond ends broken: {:?}",
        fast.len(),
        fast
    );
    assert!(total >= 20, "the notch grew: {total} bond ends");
    assert!(fast.len() < slow.len() / 2, "blocks: {}", fast.len());
    for &(n, broken) in &fast {
        let (before, after) = (broken_by(n.saturating_sub(1)), broken_by(n + 1));
        assert!(
            (before..=after).contains(&broken),
            "cycle {n}: {broken} broken in blocks, {before}–{after} one by one"
        );
    }
    assert_eq!(
        jumping.bonds().weight,
        one_by_one.bonds().weight,
        "the same bonds broke"
    );
}

#[test]
fn blocks_of_cycles_give_the_same_bits_on_any_thread_count_and_after_a_resume() {
    let _turn = one_at_a_time();
    let sc = notched_plate(10, 12, 400, u64::MAX);
    let (mut one, mut two) = (
        Simulation::new(&sc, 1).unwrap(),
        Simulation::new(&sc, 2).unwrap(),
    );
    let mut resumed = None;
    let bits = |s: &Simulation| {
        let nd = s.nodes();
        let y: Vec<u64> = (nd.state.iter().take(nd.n_owned))
            .flat_map(|y| y.iter().map(|x| x.to_bits()))
            .collect();
        let life: Vec<u64> = s.bond_life().iter().map(|x| x.to_bits()).collect();
        (y, life, s.bonds().weight.clone(), s.cycles())
    };
    for step in 0..12 {
        one.run(1);
        two.run(1);
        assert_eq!(
            bits(&one),
            bits(&two),
            "1 and 2 threads differ at step {step}"
        );
        if step == 4 {
            let mut r = Simulation::new(&sc, 2).unwrap();
            r.restore_state(&one.save_state().unwrap()).unwrap();
            resumed = Some(r);
        }
    }
    let mut resumed = resumed.unwrap();
    resumed.run(7);
    assert_eq!(bits(&resumed), bits(&one), "the resumed run differs");
    assert_eq!(resumed.relaxation_report(), one.relaxation_report());
    assert!(one.cycles() > 0 && one.observables().broken_bond_ends > 0);
}

#[test]
fn blocks_of_cycles_allocate_nothing() {
    // The peak's and the trough's relaxations, the probe of the fatigue law, the jump
    // through the plugin and the relaxation after what broke.
    let _turn = one_at_a_time();
    let mut sim = Simulation::new(&notched_plate(10, 12, 400, u64::MAX), 2).unwrap();
    sim.run(2); // the load history, one block: warms up the pool's queues
    let (before, broken) = (
        ALLOCATIONS.load(Ordering::SeqCst),
        sim.bonds().weight.iter().filter(|&&w| w == 0).count(),
    );
    sim.run(6);
    let during = ALLOCATIONS.load(Ordering::SeqCst) - before;
    let now = sim.bonds().weight.iter().filter(|&&w| w == 0).count();
    assert!(sim.fault().is_none(), "{:?}", sim.fault());
    assert!(now > broken, "no bond broke in the blocks watched");
    eprintln!("allocations: {during} in 6 blocks, {} cycles", sim.cycles());
    assert!(during <= 2, "{during} allocations in 6 blocks");
}

#[test]
fn the_teaching_deck_grows_its_crack_with_the_cycles_until_the_plate_fails() {
    // decks/fatigue-crack.peri at Δx = 2 mm through the CLI's runner, asked for more
    // cycles than the plate lasts: a history row a block with the cycles run, the clock a
    // period (the deck's duration, 1 s) a cycle on from the load history's end, the crack
    // growing with the cycles and the plate's strain energy rising with it (the load is
    // a traction: the cracked plate is softer), frames at strictly growing times; then
    // the run stops where the crack has cut the plate through, saying so.
    let _turn = one_at_a_time();
    let path = workspace().join("decks/fatigue-crack.peri");
    let text = with_built_plugins(&std::fs::read_to_string(&path).unwrap());
    let sets = ["dx=2mm".parse().unwrap(), "cycles=100000".parse().unwrap()];
    let label = path.display().to_string();
    let deck = peri_deck::load_str_with(&text, &label, path.parent().unwrap(), &sets, &Host::new())
        .unwrap_or_else(|e| panic!("{}", e.render()));
    let out = std::env::temp_dir().join(format!("peri-fatigue-crack-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    let opt = RunOptions {
        threads: 2,
        quiet: true,
        out_dir: Some(out.clone()),
        ..Default::default()
    };
    let why = match runner::run(&deck, &path, &opt) {
        Err(runner::RunError::Fault(why)) => why,
        other => panic!("the plate should fail: {other:?}"),
    };
    let failed_at: f64 = why
        .split("the specimen failed at ")
        .nth(1)
        .and_then(|s| s.split(' ').next())
        .unwrap_or_else(|| panic!("{why}"))
        .parse()
        .unwrap();
    let dir = out.join("out/fatigue-crack");
    let table = peri_vtk::read::read_csv(&dir.join("history.csv")).unwrap();
    let col = |name: &str| table.column(name).unwrap_or_else(|| panic!("{name}"));
    let (t, cycles, broken, energy) = (
        col("time_s"),
        col("cycles"),
        col("broken_bond_ends"),
        col("strain_energy_J"),
    );
    // Rows: the start, the load history's end, then one a block, and the last state.
    assert_eq!((cycles[0], cycles[1]), (0.0, 0.0));
    let blocks = cycles.len() - 3;
    assert!(blocks >= 10, "{blocks} blocks");
    for k in 2..cycles.len() - 1 {
        assert!(cycles[k] > cycles[k - 1], "row {k}: cycles {cycles:?}");
        assert_eq!(t[k], 1.0 + cycles[k], "row {k}: the clock");
        assert!(broken[k] >= broken[k - 1], "row {k}: broken");
        assert!(
            energy[k] >= energy[k - 1],
            "row {k}: strain energy {} after {}",
            energy[k],
            energy[k - 1]
        );
    }
    let last = cycles.len() - 2;
    eprintln!(
        "fatigue-crack (Δx = 2 mm): {blocks} blocks, failed at {failed_at} cycles; {} bond ends broken before, strain energy {:.3e} J → {:.3e} J",
        broken[last], energy[1], energy[last]
    );
    assert!(failed_at > cycles[last] && failed_at < 100000.0, "{why}");
    assert!(
        broken[last] > 100.0 && energy[last] > 1.5 * energy[1],
        "the crack grew"
    );
    let pvd = std::fs::read_to_string(dir.join("frames/frames.pvd")).unwrap();
    let times: Vec<f64> = pvd
        .split("timestep=\"")
        .skip(1)
        .map(|s| s.split('"').next().unwrap().parse().unwrap())
        .collect();
    assert!(
        times.len() >= 3 && times.windows(2).all(|w| w[1] > w[0]),
        "{times:?}"
    );
    let _ = std::fs::remove_dir_all(&out);
}
