//! Nothing allocates in the time step: a counting global allocator watches `run`.

mod common;

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

use common::*;
use peri_core::{Amplitude, BoundaryCondition, Failure, Simulation};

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

/// The counter is global: the tests take turns.
static ONE_AT_A_TIME: std::sync::Mutex<()> = std::sync::Mutex::new(());

#[test]
fn stepping_allocates_nothing() {
    stepping_allocates_nothing_with(false);
}

#[test]
fn lps_stepping_allocates_nothing() {
    // The node pass, the ghosts' θ and the LPS family force.
    stepping_allocates_nothing_with(true);
}

fn stepping_allocates_nothing_with(lps: bool) {
    let _turn = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    // Breakage, constraints, body forces, periodic ghosts and contact all on.
    let mut sc = block(12, 10, 8, 1e-3, Failure::CriticalStretch(5e-4));
    sc.contact = Some(peri_core::ContactSettings::default());
    if lps {
        let failure = Failure::CriticalStretch(5e-4);
        let unit = peri_core::Influence::Unit;
        sc.materials[0] = peri_core::PmbMaterial::lps("lps", 2200.0, (14.9e9, 9e9), unit, failure);
    }
    sc.materials[0].compression = 0.25;
    sc.periodic[2] = Some([0.0, 8e-3]);
    sc.boundary_conditions = vec![
        BoundaryCondition::InitialVelocity {
            region: cuboid([-1.0; 3], [3e-3, 1.0, 1.0]),
            velocity: [30.0, 0.0, 0.0],
        },
        BoundaryCondition::Fixed {
            region: cuboid([11e-3, -1.0, -1.0], [1.0; 3]),
        },
        BoundaryCondition::BodyForce {
            region: cuboid([-1.0; 3], [1.0; 3]),
            force_density: [0.0, 0.0, -1e6],
            amplitude: Amplitude::constant(),
        },
    ];
    let mut sim = Simulation::new(&sc, 2).unwrap();
    sim.run(10); // warm up the pool's queues
    let before = ALLOCATIONS.load(Ordering::SeqCst);
    sim.run(500);
    let during = ALLOCATIONS.load(Ordering::SeqCst) - before;
    assert!(sim.observables().broken_bond_ends > 0);
    assert!(
        sim.contact_rebuilds() > 1,
        "contact lists were rebuilt while stepping"
    );
    // One `run` may allocate a constant few in the thread pool's injector; none per step.
    eprintln!("allocations: {during} in 500 steps");
    assert!(during <= 2, "{during} allocations in 500 steps");
    let before = ALLOCATIONS.load(Ordering::SeqCst);
    sim.run(2000);
    let during_long = ALLOCATIONS.load(Ordering::SeqCst) - before;
    assert!(during_long <= 2, "{during_long} allocations in 2000 steps");
}

/// A bond law written against the core's trait: linear bonds with a permanent set past
/// a yield stretch (one state slot), breaking at 1e-3, with a node pass (the node's
/// mean stretch, one node slot) that adds a little to the force, and an energy call:
/// every stage of a state-based law in the step.
struct Yielding;

impl peri_core::BondLaw for Yielding {
    fn name(&self) -> &str {
        "yielding"
    }
    fn state_slots(&self) -> usize {
        1
    }
    fn node_slots(&self) -> usize {
        1
    }
    fn forces(&self, b: &mut peri_core::BondBatch<'_>) -> Result<(), String> {
        for k in 0..b.stretch.len() {
            let s = b.stretch[k];
            let sp = &mut b.state[k];
            if s - *sp > 2e-4 {
                *sp = s - 2e-4;
            }
            let mean = 0.5 * (b.node[0] + b.far[k]);
            b.force[k] = b.micromodulus * (s - *sp + 0.01 * mean);
            b.broken[k] = (s > 1e-3) as u8;
        }
        Ok(())
    }
    fn node(&self, f: &peri_core::NodeBatch<'_>, node: &mut [f64]) -> Result<(), String> {
        let (mut sv, mut v) = (0.0, 0.0);
        for (s, w) in f.stretch.iter().zip(f.volume) {
            sv += s * w;
            v += w;
        }
        node[0] = if v > 0.0 { sv / v } else { 0.0 };
        Ok(())
    }
    fn knows_energy(&self) -> bool {
        true
    }
    fn energy(
        &self,
        f: &peri_core::NodeBatch<'_>,
        _: &[f64],
    ) -> Result<Option<peri_core::LawEnergy>, String> {
        let mut w = 0.0;
        for k in 0..f.stretch.len() {
            let e = f.stretch[k] - f.state[k];
            w += 0.25 * f.micromodulus * e * e * f.length[k] * f.volume[k];
        }
        Ok(Some(peri_core::LawEnergy {
            stored: w,
            dissipated: 0.0,
        }))
    }
}

#[test]
fn the_general_bond_law_path_allocates_nothing_either() {
    let _turn = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    // Two bodies, one of the law above and one PMB, joined: batched families, mixed
    // families across the join, breakage by both laws.
    let mut sc = block(12, 10, 8, 1e-3, Failure::CriticalStretch(5e-4));
    let mut soft = sc.materials[0].clone();
    soft.name = "soft".into();
    soft.law = Some(peri_core::Law(std::sync::Arc::new(Yielding)));
    sc.materials.push(soft);
    let mut other = sc.bodies[0].clone();
    other.name = "other".into();
    other.material = 1;
    other.nodes = peri_core::NodeSource::Lattice {
        shape: cuboid([12e-3, 0.0, 0.0], [20e-3, 10e-3, 8e-3]),
        spacing: 1e-3,
        anchor: None,
    };
    sc.bodies.push(other);
    sc.joins.push([0, 1]);
    sc.boundary_conditions = vec![
        BoundaryCondition::InitialVelocity {
            region: cuboid([-1.0; 3], [3e-3, 1.0, 1.0]),
            velocity: [-30.0, 0.0, 0.0],
        },
        BoundaryCondition::InitialVelocity {
            region: cuboid([17e-3, -1.0, -1.0], [1.0; 3]),
            velocity: [30.0, 0.0, 0.0],
        },
    ];
    let mut sim = Simulation::new(&sc, 2).unwrap();
    sim.run(10);
    let before = ALLOCATIONS.load(Ordering::SeqCst);
    sim.run(500);
    let during = ALLOCATIONS.load(Ordering::SeqCst) - before;
    assert!(sim.law_error().is_none());
    assert!(sim.observables().broken_bond_ends > 0);
    eprintln!("allocations with a bond law: {during} in 500 steps");
    assert!(during <= 2, "{during} allocations in 500 steps");
}

#[test]
fn relaxing_allocates_nothing() {
    // The relaxation's iterations (force passes, exact sums, updates), its breaking
    // passes and its relaxations after breaks: load steps of a pulled, notched bar.
    let _turn = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    let sc = notched_bar_pulled(16);
    let mut sim = Simulation::new(&sc, 2).unwrap();
    sim.run(1); // warm up the pool's queues
    let before = ALLOCATIONS.load(Ordering::SeqCst);
    sim.run(9);
    let during = ALLOCATIONS.load(Ordering::SeqCst) - before;
    let report = sim.relaxation_report().unwrap();
    assert!(sim.fault().is_none(), "{:?}", sim.fault());
    assert!(sim.observables().broken_bond_ends > 0, "no bond broke");
    eprintln!(
        "allocations: {during} in 9 load steps, {} iterations",
        report.iterations
    );
    assert!(during <= 2, "{during} allocations in 9 load steps");
}
