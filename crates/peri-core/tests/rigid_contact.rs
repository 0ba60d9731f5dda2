//! Contact with rigid bodies that cannot pump energy: a node's bounce on a penalty spring
//! resolved by substeps, nodes squeezed between an impactor and a floor, repeated drops
//! on a thin block, and impactors that meet the supports themselves.

mod common;

use common::*;
use peri_core::{
    CoreError, Failure, Impactor, RigidContact, RigidShape, Scenario, Schedule, Simulation,
    Support, Timestep,
};

/// Total energy [J]: nodes' kinetic and strain energy, impactors' kinetic energy, and the
/// energy stored in every penalty.
fn total_energy(sim: &Simulation) -> f64 {
    let o = sim.observables();
    o.kinetic_energy + o.strain_energy + o.rigid_kinetic_energy + o.contact_energy
}

fn floor(stiffness: Option<f64>) -> Support {
    Support {
        name: "floor".into(),
        shape: RigidShape::Plane {
            normal: [0.0, 0.0, 1.0],
        },
        position: [0.0; 3],
        stiffness,
    }
}

fn flat(mass: f64, radius: f64, height: f64, position: [f64; 3], speed: f64) -> Impactor {
    Impactor {
        name: "press".into(),
        shape: RigidShape::Cylinder {
            radius,
            length: height,
            axis: [0.0, 0.0, 1.0],
        },
        mass,
        position,
        velocity: [0.0, 0.0, -speed],
        stiffness: None,
        schedule: None,
    }
}

/// The rebound speed's worst relative error of one node (m = ρ Δx³) falling at 10 m/s
/// onto a floor of stiffness K, at a step that turns the spring 1.4 rad (a node squeezed
/// between two default penalties), over five arrival phases within a step.
fn worst_rebound(contact: RigidContact) -> f64 {
    let dx = 1e-3;
    let m = 2200.0 * dx * dx * dx;
    let (k, v) = (1e8f64, 10.0);
    let dt = 1.4 / (k / m).sqrt();
    let mut worst = 0.0f64;
    for phase in [0.0, 0.2, 0.4, 0.6, 0.8] {
        let mut sc = block(1, 1, 1, dx, Failure::Unbreakable);
        sc.bodies[0].initial_velocity = [0.0, 0.0, -v];
        let lift = 0.1e-3 + phase * v * dt;
        sc.bodies[0].nodes = peri_core::NodeSource::Lattice {
            shape: cuboid([0.0, 0.0, lift], [dx, dx, dx + lift]),
            spacing: dx,
            anchor: None,
        };
        sc.supports.push(floor(Some(k)));
        sc.timestep = Timestep::Fixed(dt);
        sc.rigid_contact = contact;
        let mut sim = Simulation::new(&sc, 1).unwrap();
        for _ in 0..600 {
            sim.step();
        }
        let out = sim.nodes().velocity[0][2];
        eprintln!(
            "{contact:?}, arrival {phase}: rebound {:+.3} %",
            100.0 * (out / v - 1.0)
        );
        worst = worst.max((out / v - 1.0).abs());
    }
    worst
}

#[test]
fn a_free_node_bounces_off_a_support_as_off_its_spring() {
    // A spring returns the node at v. The substeps (0.25 rad each) give v to 0.6 %
    // (tolerance 1 %) wherever in a step it arrives; the plain step (the run option
    // `rigid_contact = plain_step`, and peri before substeps) returns it 3.6 % slow to
    // 2.7 % fast.
    let substeps = worst_rebound(RigidContact::Substeps);
    assert!(substeps < 1e-2, "rebound off by {substeps:e}");
    let plain = worst_rebound(RigidContact::PlainStep);
    assert!(plain > 3e-2, "plain step off by only {plain:e}");
}

/// A one-layer glass sheet (12 × 12 nodes, Δx = 1 mm) on a floor under a heavy flat
/// impactor at `speed`.
fn pressed_sheet(speed: f64) -> Scenario {
    let mut sc = block(12, 12, 1, 1e-3, Failure::CriticalStretch(2e-3));
    sc.supports.push(floor(None));
    sc.impactors
        .push(flat(0.2, 4e-3, 2e-3, [6e-3, 6e-3, 2.1e-3], speed));
    sc.contact = Some(Default::default());
    sc
}

#[test]
fn nodes_squeezed_between_an_impactor_and_a_floor_gain_no_energy() {
    // The sheet has no bond across its thickness: a node caught under the impactor is a
    // mass between two penalty springs. With a plain step it gained 27 % of the impact's
    // energy (0.40 J → 0.51 J) and flew off at 80 m/s; now the total never exceeds its
    // start (tolerance 1e-4 relative; bonds break, which costs energy) and the impactor
    // goes back up.
    let mut sim = Simulation::new(&pressed_sheet(2.0), 2).unwrap();
    let e0 = total_energy(&sim);
    let mut highest = e0;
    let mut squeezed = false;
    for _ in 0..300 {
        sim.run(10);
        highest = highest.max(total_energy(&sim));
        squeezed |= sim.impactors()[0].position[2] < 1e-3;
    }
    let rb = sim.impactors()[0];
    eprintln!(
        "highest {:+.4} %, end {:+.3} %, impactor {:.3} m/s",
        100.0 * (highest / e0 - 1.0),
        100.0 * (total_energy(&sim) / e0 - 1.0),
        rb.velocity[2]
    );
    assert!(
        squeezed,
        "the impactor's face went below the sheet's mid-plane"
    );
    assert!(highest <= e0 * (1.0 + 1e-4), "{highest} J from {e0} J");
    assert!(sim.fault().is_none());
    assert!(rb.velocity[2] > 1.8, "rebound {} m/s", rb.velocity[2]);
    assert!(total_energy(&sim) > 0.95 * e0);
}

#[test]
fn repeated_drops_on_a_thin_block_on_a_floor_stay_within_their_input() {
    // The case: a 50 g flat hammer dropped at 20 m/s three times on a two-layer
    // glass block on a floor. The block shatters and its fragments are squeezed between
    // the hammer and the floor. The total energy must stay within what was put in (the
    // first drop's and each re-drop's kinetic energy) plus 1 %, at every sample; the
    // hammer must meet the floor rather than pass through it once the fragments are
    // gone, and all three impacts must end; the step shortens while fragments are
    // squeezed. (With a plain step and no push between the
    // hammer and the floor: 1640 % above the input, the hammer 53 mm into the floor.)
    let mut sc = block(16, 16, 2, 1e-3, Failure::CriticalStretch(2e-3));
    sc.supports.push(floor(None));
    let mut hammer = flat(0.05, 4e-3, 4e-3, [8e-3, 8e-3, 4.1e-3], 20.0);
    hammer.schedule = Some(Schedule::new(3));
    sc.impactors.push(hammer);
    sc.contact = Some(Default::default());
    let mut sim = Simulation::new(&sc, 2).unwrap();
    let e0 = total_energy(&sim);
    let (mut worst, mut lowest) = (f64::NEG_INFINITY, f64::INFINITY);
    let mut steps = 0;
    while !sim.schedules_finished() && steps < 20_000 {
        sim.run(10);
        steps += 10;
        let input = e0 + sim.energy_supplied();
        worst = worst.max(total_energy(&sim) / input - 1.0);
        lowest = lowest.min(sim.impactors()[0].position[2] - 2e-3);
    }
    let shortest = sim.dt_range().unwrap().0;
    eprintln!(
        "{} impacts in {steps} steps; energy at most {:+.3} % of the input; hammer's face down to {:.1} µm; shortest step {:.3} × the bond-only one",
        sim.impact_records().len(),
        100.0 * worst,
        lowest * 1e6,
        shortest / sim.base_dt()
    );
    assert!(
        sim.schedules_finished(),
        "impacts: {:?}",
        sim.impact_records()
    );
    assert!(
        worst < 0.01,
        "energy {:+.3} % above the input",
        100.0 * worst
    );
    assert!(sim.fault().is_none());
    // Fragments squeezed by their neighbours' contact springs (each five times a nearest
    // bond's stiffness) need a shorter step, and get it.
    assert!(
        shortest < 0.9 * sim.base_dt() && shortest > 0.3 * sim.base_dt(),
        "shortest step {shortest:e} s"
    );
    assert!(
        lowest > -50e-6,
        "the hammer went {lowest:e} m into the floor"
    );
}

/// A 10 g ball of radius 2 mm beside the 4 mm block, its centre 1.5 mm up, at `velocity`.
fn ball_beside(velocity: [f64; 3]) -> Impactor {
    Impactor {
        name: "ball".into(),
        shape: RigidShape::Sphere { radius: 2e-3 },
        mass: 0.01,
        position: [20e-3, 20e-3, 1.5e-3],
        velocity,
        stiffness: None,
        schedule: None,
    }
}

#[test]
fn an_impactor_bounces_off_a_bare_floor() {
    // A ball dropped beside a block, onto the floor: the support's push on the impactor
    // (its mass over (Δt/0.25)²) returns it at its speed, from a depth of v Δt / 0.25,
    // and the energy is kept to 1 % (a spring met at 0.25 rad a step).
    let mut sc = block(4, 4, 4, 1e-3, Failure::Unbreakable);
    sc.supports.push(Support {
        position: [0.0, 0.0, -1e-3],
        ..floor(None)
    });
    sc.impactors.push(ball_beside([1.0, 0.0, -30.0]));
    let mut sim = Simulation::new(&sc, 1).unwrap();
    let e0 = total_energy(&sim);
    let dt = sim.dt();
    let mut deepest = 0.0f64;
    for _ in 0..400 {
        sim.step();
        deepest = deepest.max(-1e-3 - (sim.impactors()[0].position[2] - 2e-3));
    }
    let rb = sim.impactors()[0];
    let expected = 30.0 * dt / 0.25;
    eprintln!(
        "rebound {:.4} m/s, depth {:.3} of v Δt/φ, energy {:+.2e}",
        rb.velocity[2],
        deepest / expected,
        total_energy(&sim) / e0 - 1.0
    );
    assert!((rb.velocity[2] / 30.0 - 1.0).abs() < 5e-3);
    assert_eq!(rb.velocity[0], 1.0, "no push along the floor");
    assert!((deepest / expected - 1.0).abs() < 0.05);
    assert!((total_energy(&sim) / e0 - 1.0).abs() < 1e-2);
}

#[test]
fn an_impactor_placed_inside_a_support_is_refused() {
    let mut sc = block(4, 4, 4, 1e-3, Failure::Unbreakable);
    sc.supports.push(floor(None));
    sc.impactors.push(ball_beside([0.0, 0.0, -30.0]));
    match Simulation::new(&sc, 1) {
        Err(CoreError::ImpactorInSupport {
            impactor,
            support,
            depth,
        }) => {
            assert_eq!((impactor.as_str(), support.as_str()), ("ball", "floor"));
            assert!((depth - 0.5e-3).abs() < 1e-12);
        }
        other => panic!("{:?}", other.err()),
    }
}

#[test]
fn a_support_drawn_at_a_bodys_face_is_warned_of_the_gap_to_its_nodes() {
    // The block's box starts at z = 0, its lowest nodes at Δx/2 = 0.5 mm. A floor at the
    // box's face pushes none of them until the block has moved 0.5 mm: warned, with the
    // gap. A floor through the lowest nodes holds them from the start: no warning; nor
    // for a support a spacing or more away, which the deck put there on purpose.
    let warned = |z: f64| {
        let mut sc = block(6, 6, 4, 1e-3, Failure::Unbreakable);
        let mut f = floor(None);
        f.position = [0.0, 0.0, z];
        sc.supports.push(f);
        let sim = Simulation::new(&sc, 1).unwrap();
        sim.warnings().to_vec()
    };
    let w = warned(0.0);
    assert_eq!(w.len(), 1, "{w:?}");
    assert!(
        w[0].contains("support `floor`: its nearest nodes lie 5.0000e-4 m (0.50 of their spacing)")
            && w[0].contains("put the surface through those nodes"),
        "{}",
        w[0]
    );
    assert!(warned(0.5e-3).is_empty());
    assert!(warned(-0.5e-3).is_empty());
    // A cylinder (a Charpy anvil) across the block's underside, its top at the face.
    let mut sc = block(6, 6, 4, 1e-3, Failure::Unbreakable);
    sc.supports.push(Support {
        name: "anvil".into(),
        shape: RigidShape::Cylinder {
            radius: 1e-3,
            length: 20e-3,
            axis: [0.0, 1.0, 0.0],
        },
        position: [3.5e-3, 3e-3, -1e-3],
        stiffness: None,
    });
    let w = Simulation::new(&sc, 1).unwrap().warnings().to_vec();
    assert!(
        w.len() == 1 && w[0].contains("support `anvil`") && w[0].contains("(0.50 of"),
        "{w:?}"
    );
}
