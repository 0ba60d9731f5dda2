//! Nothing allocates in the time step: a counting global allocator watches `run`.

mod common;

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

use common::*;
use peri_core::{BoundaryCondition, Failure, Simulation};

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

#[test]
fn stepping_allocates_nothing() {
    // Breakage, constraints, body forces, periodic ghosts and contact all on.
    let mut sc = block(12, 10, 8, 1e-3, Failure::CriticalStretch(5e-4));
    sc.contact = Some(peri_core::ContactSettings::default());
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
