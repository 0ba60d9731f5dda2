//! Rigid impactors: momentum, energy, and the Hertz contact force.

mod common;

use common::*;
use peri_core::{
    Amplitude, BoundaryCondition, CoreError, Failure, Impactor, RigidShape, Scenario, Simulation,
};

fn ball(mass: f64, radius: f64, position: [f64; 3], velocity: [f64; 3]) -> Impactor {
    Impactor {
        name: "ball".into(),
        shape: RigidShape::Sphere { radius },
        mass,
        position,
        velocity,
        stiffness: None,
        schedule: None,
    }
}

/// A block of n × n × h nodes (Δx = 1 mm) with a ball of radius R dropping on its top.
fn target(n: usize, h: usize, failure: Failure, imp: Impactor) -> Scenario {
    let mut sc = block(n, n, h, 1e-3, failure);
    sc.impactors.push(imp);
    sc
}

fn total_energy(sim: &Simulation) -> f64 {
    let o = sim.observables();
    o.kinetic_energy + o.strain_energy + o.rigid_kinetic_energy + o.contact_energy
}

#[test]
fn impactors_of_every_shape_hitting_a_free_block_conserve_momentum() {
    // Law: the impactor takes minus the sum of the forces it puts on nodes, so total
    // momentum is constant; tolerance 1e-10 relative (the issue's), round-off in fact.
    // A ball, a cylinder lying along x (so it strikes with its side) and a box tilted by
    // nothing but striking with a face, each at 40 m/s, oblique so all components move.
    let (n, h) = (12, 8);
    let top = h as f64 * 1e-3;
    let shapes = [
        (RigidShape::Sphere { radius: 4e-3 }, 4e-3),
        (
            RigidShape::Cylinder {
                radius: 3e-3,
                length: 8e-3,
                axis: [1.0, 0.0, 0.0],
            },
            3e-3,
        ),
        (
            RigidShape::Box {
                size: [5e-3, 5e-3, 4e-3],
            },
            2e-3,
        ),
    ];
    for (shape, half_height) in shapes {
        let mut imp = ball(
            0.02,
            1.0,
            [6e-3, 6e-3, top + half_height + 0.2e-3],
            [3.0, -2.0, -40.0],
        );
        imp.shape = shape;
        let sc = target(n, h, Failure::CriticalStretch(1e-3), imp);
        let mut sim = Simulation::new(&sc, 2).unwrap();
        let p0 = sim.observables().momentum;
        let scale = 0.02 * 40.0;
        let mut touched = false;
        for _ in 0..60 {
            sim.run(5);
            touched |= sim.impactors()[0].force[2] != 0.0;
        }
        assert!(touched, "{shape:?} never touched the block");
        let o = sim.observables();
        assert!(
            o.broken_bond_ends > 0,
            "{shape:?}: the impact should break bonds"
        );
        for k in 0..3 {
            let err = (o.momentum[k] - p0[k]).abs() / scale;
            eprintln!("{shape:?} momentum {k}: relative change {err:e}");
            assert!(err < 1e-10, "{shape:?} component {k}: {err:e}");
        }
        assert!(
            sim.impactors()[0].velocity[2] > -40.0,
            "{shape:?}: the block slowed the impactor"
        );
    }
}

#[test]
fn an_elastic_impact_keeps_its_energy_and_matches_hertz() {
    // Breakage off. Energy: KE (ball + nodes) + bond energy + penalty energy is conserved
    // by the symplectic step; tolerance 2 % (the issue asks that ≥ 90 % be accounted for).
    // Hertz: a rigid sphere of radius R pressed to depth d into an elastic half-space
    // carries F = (4/3) E* √R d^{3/2}, with E* = E/(1 − ν²) = 1.6 k for ν = 1/4
    // (E = 3k(1 − 2ν) = 1.5 k). d is the approach since first touch: the depth of the
    // sphere's lowest point, at the moment of peak force, below the top layer of nodes,
    // which is where a rigid body first touches (its pushes act on node centres; the
    // block's face is half a spacing above them). Tolerance 25 %. (The peak was within it
    // before contact took substeps only by the error of a step at 1.5 rad on the contact
    // spring, which stiffened it: +47 % on this d.)
    let (n, h) = (40, 20);
    let dx = 1e-3;
    let top = (h as f64 - 0.5) * dx;
    let radius = 10e-3;
    let mut sc = target(
        n,
        h,
        Failure::Unbreakable,
        ball(
            0.01,
            radius,
            [20e-3, 20e-3, top + radius + 0.2e-3],
            [0.0, 0.0, -150.0],
        ),
    );
    sc.boundary_conditions.push(BoundaryCondition::Fixed {
        region: cuboid([-1.0; 3], [1.0, 1.0, 1e-3]),
    });
    let mut sim = Simulation::new(&sc, 2).unwrap();
    let e0 = total_energy(&sim);
    let (mut peak, mut depth_at_peak) = (0.0f64, 0.0);
    while sim.time() < 60e-6 {
        sim.run(2);
        let rb = sim.impactors()[0];
        if rb.force[2] > peak {
            peak = rb.force[2];
            depth_at_peak = top - (rb.position[2] - radius);
        }
        if rb.velocity[2] > 0.0 && rb.force[2] == 0.0 {
            break;
        }
    }
    let o = sim.observables();
    let e1 = total_energy(&sim);
    eprintln!(
        "energy split after the impact: ball {:.1} %, block kinetic {:.1} %, block strain {:.1} %, contact {:.1} % (total {:+.3} %)",
        100.0 * o.rigid_kinetic_energy / e0,
        100.0 * o.kinetic_energy / e0,
        100.0 * o.strain_energy / e0,
        100.0 * o.contact_energy / e0,
        100.0 * (e1 / e0 - 1.0)
    );
    assert!(
        (e1 / e0 - 1.0).abs() < 0.02,
        "energy changed by {:+.3} %",
        100.0 * (e1 / e0 - 1.0)
    );
    let e_star = 1.6 * 14.9e9;
    let hertz = 4.0 / 3.0 * e_star * radius.sqrt() * depth_at_peak.powf(1.5);
    eprintln!(
        "peak force {peak:.4e} N at depth {:.3} mm; Hertz {hertz:.4e} N ({:+.1} %)",
        depth_at_peak * 1e3,
        100.0 * (peak / hertz - 1.0)
    );
    assert!(
        (peak / hertz - 1.0).abs() < 0.25,
        "peak {peak} N vs Hertz {hertz} N"
    );
}

#[test]
fn bad_impactors_are_refused() {
    let ok = || {
        target(
            6,
            6,
            Failure::Unbreakable,
            ball(0.01, 2e-3, [3e-3, 3e-3, 9e-3], [0.0, 0.0, -1.0]),
        )
    };
    let mut sc = ok();
    sc.impactors[0].mass = 0.0;
    assert!(Simulation::new(&sc, 1)
        .err()
        .unwrap()
        .to_string()
        .contains("mass of impactor `ball`"));
    let mut sc = ok();
    sc.impactors[0].shape = RigidShape::Sphere { radius: -1e-3 };
    assert!(Simulation::new(&sc, 1)
        .err()
        .unwrap()
        .to_string()
        .contains("radius of impactor `ball`"));
    let mut sc = ok();
    sc.impactors[0].shape = RigidShape::Plane {
        normal: [0.0, 0.0, 1.0],
    };
    assert!(Simulation::new(&sc, 1)
        .err()
        .unwrap()
        .to_string()
        .contains("impactor `ball`: a plane is unbounded"));
    let mut sc = ok();
    sc.impactors[0].shape = RigidShape::Cylinder {
        radius: 1e-3,
        length: 2e-3,
        axis: [0.0; 3],
    };
    assert!(Simulation::new(&sc, 1)
        .err()
        .unwrap()
        .to_string()
        .contains("axis of impactor `ball`"));
    let mut sc = ok();
    sc.impactors[0].position = [3e-3, 3e-3, 3e-3];
    assert!(matches!(
        Simulation::new(&sc, 1),
        Err(CoreError::ImpactorInsideBody { .. })
    ));
}

/// Five impacts of a 2 g ball at 15 m/s on a weak block fixed at its base.
fn five_impacts() -> Scenario {
    five_impacts_on(2.5e-3)
}

/// The same on a block of critical stretch `s0`.
fn five_impacts_on(s0: f64) -> Scenario {
    let (n, h) = (14, 8);
    let top = h as f64 * 1e-3;
    let mut imp = ball(0.002, 3e-3, [7e-3, 7e-3, top + 3.3e-3], [0.0, 0.0, -15.0]);
    imp.schedule = Some(peri_core::Schedule::new(5));
    let mut sc = target(n, h, Failure::CriticalStretch(s0), imp);
    sc.boundary_conditions.push(BoundaryCondition::Fixed {
        region: cuboid([-1.0; 3], [1.0, 1.0, 1e-3]),
    });
    sc.contact = Some(peri_core::ContactSettings::default());
    sc
}

fn run_schedule(threads: usize) -> Simulation {
    run_scenario(&five_impacts(), threads)
}

fn run_scenario(sc: &Scenario, threads: usize) -> Simulation {
    let mut sim = Simulation::new(sc, threads).unwrap();
    let mut steps = 0;
    while !sim.schedules_finished() && steps < 40_000 {
        sim.run(50);
        steps += 50;
    }
    sim
}

#[test]
fn impact_records_are_identical_for_one_and_two_threads() {
    let (a, b) = (run_schedule(1), run_schedule(2));
    assert_eq!(a.impact_records().len(), 5);
    assert_eq!(a.impact_records(), b.impact_records());
}

#[test]
fn a_five_impact_schedule_records_a_softening_target() {
    // Seed example 2 in small: a ball strikes a weak block again and again. Each impact is
    // recorded; as damage accumulates the target softens, so the peak acceleration of the
    // ball falls (the seed reports about half after 125 impacts). The block is weak
    // (s0 = 1.5e-3) so that five impacts break it up and the softening is plain: at
    // 2.5e-3 the damage stays near 2 % and the peak acceleration moves by a few per cent
    // either way with the break order. Softening is judged by the mean force of each
    // impact, its impulse m (v0 + v_rebound) over its duration: once the block is rubble
    // the 2 g ball meets loose fragments of 2.4 mg, whose strikes make the peak
    // acceleration of a single impact a matter of chance (between 0.2 and 4 times the
    // first's for critical stretches 1.5e-3 to 2.25e-3 and time steps 0.63 to 1 times
    // the bond-only one), while the mean force falls in every such case.
    let sim = run_scenario(&five_impacts_on(1.5e-3), 2);
    let r = sim.impact_records();
    for x in r {
        eprintln!(
            "impact {}: {:.1}–{:.1} µs, peak force {:.3e} N, peak acceleration {:.3e} m/s², rebound {:.2} m/s, lost {:.3e} J, broken {}, mean damage {:.4}",
            x.index, x.start_time * 1e6, x.end_time * 1e6, x.peak_force, x.peak_acceleration, x.rebound_speed, x.energy_lost, x.broken_bond_ends, x.mean_damage
        );
    }
    assert_eq!(r.len(), 5, "five impacts, five records");
    assert!(
        r.windows(2)
            .all(|w| w[1].start_time > w[0].end_time
                && w[1].broken_bond_ends >= w[0].broken_bond_ends)
    );
    assert!(
        r[0].broken_bond_ends > 0,
        "the first impact damages the block"
    );
    let mean_force = |x: &peri_core::ImpactRecord| {
        0.002 * (15.0 + x.rebound_speed) / (x.end_time - x.start_time)
    };
    for x in &r[1..] {
        assert!(
            mean_force(x) < mean_force(&r[0]),
            "impact {}: mean force {:.3e} N, the first's {:.3e} N: the damaged block is no softer",
            x.index,
            mean_force(x),
            mean_force(&r[0])
        );
    }
    for x in r {
        assert!((x.peak_acceleration - x.peak_force / 0.002).abs() <= 1e-9 * x.peak_acceleration);
        assert!(x.energy_lost > 0.0 && x.rebound_speed < 15.0);
    }
}

#[test]
fn a_block_resting_on_a_support_stays_put() {
    // The same floor as a half-space, a box under the block and a cylinder standing on
    // its axis (the block on its flat end face).
    let dx = 1e-3;
    let floors = [
        (
            RigidShape::Plane {
                normal: [0.0, 0.0, 1.0],
            },
            [0.0, 0.0, 0.5 * dx],
        ),
        (
            RigidShape::Box {
                size: [20e-3, 20e-3, 4e-3],
            },
            [4e-3, 4e-3, 0.5 * dx - 2e-3],
        ),
        (
            RigidShape::Cylinder {
                radius: 8e-3,
                length: 4e-3,
                axis: [0.0, 0.0, 1.0],
            },
            [4e-3, 4e-3, 0.5 * dx - 2e-3],
        ),
    ];
    for (k, (shape, position)) in floors.into_iter().enumerate() {
        rests_on(shape, position, k == 0);
    }
}

fn rests_on(shape: RigidShape, position: [f64; 3], check_fall: bool) {
    // A free block whose lowest layer sits exactly on a half-space support, under a body
    // force b = ρ·1000 g. The penalty carries the weight W over the bottom layer's nodes
    // with p = W/(N K), here about 1e-6 Δx; undamped, the block oscillates about that
    // depth. Tolerances: no node deeper than 0.05 Δx, and the centre of mass's mean height
    // over the second half of 2000 steps within 0.02 Δx of the first half's. Without the
    // support the block falls ½ b/ρ t² = 0.78 Δx in that time (checked too).
    let (n, dx) = (8usize, 1e-3);
    let mut sc = block(n, n, n, dx, Failure::Unbreakable);
    let b = 2200.0 * 9.81e3;
    sc.boundary_conditions.push(BoundaryCondition::BodyForce {
        region: cuboid([-1.0; 3], [1.0; 3]),
        force_density: [0.0, 0.0, -b],
        amplitude: Amplitude::constant(),
    });
    // The bottom layer is at z = Δx/2; the support's surface there.
    sc.supports.push(peri_core::Support {
        name: "floor".into(),
        shape,
        position,
        stiffness: None,
    });
    let mut sim = Simulation::new(&sc, 2).unwrap();
    let nodes = n * n * n;
    let z_cm =
        |sim: &Simulation| (0..nodes).map(|i| sim.nodes().state[i][2]).sum::<f64>() / nodes as f64;
    let lowest = |sim: &Simulation| {
        (0..nodes)
            .map(|i| sim.nodes().state[i][2])
            .fold(f64::INFINITY, f64::min)
    };
    let z0 = z_cm(&sim);
    let mut heights = Vec::new();
    let mut deepest: f64 = 0.0;
    for _ in 0..400 {
        sim.run(5);
        heights.push(z_cm(&sim));
        deepest = deepest.max(0.5 * dx - lowest(&sim));
    }
    let w = b * dx.powi(3) * nodes as f64;
    assert!(
        sim.observables().contact_energy > 0.0,
        "the support carries the block"
    );
    let half = heights.len() / 2;
    let mean = |s: &[f64]| s.iter().sum::<f64>() / s.len() as f64;
    let drift = (mean(&heights[half..]) - mean(&heights[..half])).abs();
    eprintln!(
        "resting block on {shape:?}: weight {w:.3} N, deepest node {:.4} Δx below the support surface, centre of mass drift {:.3e} Δx (start {:.4} mm)",
        deepest / dx,
        drift / dx,
        z0 * 1e3
    );
    assert!(deepest < 0.05 * dx, "penetration {:.4} Δx", deepest / dx);
    assert!(
        drift < 0.02 * dx,
        "centre of mass drifted {:.4} Δx",
        drift / dx
    );
    if !check_fall {
        return;
    }
    sc.supports.clear();
    let mut falling = Simulation::new(&sc, 2).unwrap();
    falling.run(2000);
    assert!(
        z0 - z_cm(&falling) > 0.5 * dx,
        "without the support the block falls"
    );
}

#[test]
fn a_scenario_that_stops_after_its_impacts_ends_at_the_last_one() {
    let mut sc = five_impacts();
    sc.stop_after_impacts = true;
    let mut sim = Simulation::new(&sc, 2).unwrap();
    sim.run(40_000);
    let r = sim.impact_records().to_vec();
    assert_eq!(r.len(), 5);
    assert!(sim.stopped_after_impacts());
    // It stopped on the step that ended the fifth impact, and steps no more.
    assert_eq!(r[4].end_time, sim.time());
    let steps = sim.step_count();
    assert!(steps < 40_000);
    sim.run(10);
    assert_eq!(sim.step_count(), steps);
    // And it is the same run as one that keeps going: the records agree.
    assert_eq!(r, run_schedule(2).impact_records());
}

#[test]
fn a_rest_between_impacts_damps_the_target_and_holds_the_impactor() {
    // Without a rest the block is still ringing when the ball comes back; with a rest of
    // 60 µs at τ = 6 µs its kinetic energy falls by e^(−2·10) from the end of one impact.
    let mut sc = five_impacts();
    let rest = peri_core::Rest {
        time: 60e-6,
        decay: 6e-6,
    };
    sc.impactors[0].schedule.as_mut().unwrap().rest = Some(rest);
    sc.impactors[0].schedule.as_mut().unwrap().impacts = 2;
    let start = sc.impactors[0].position;
    let mut sim = Simulation::new(&sc, 2).unwrap();
    while sim.impact_records().is_empty() {
        sim.step();
    }
    let t_end = sim.time();
    let ke_end = sim.observables().kinetic_energy;
    assert!(ke_end > 0.0);
    let dt = sim.dt();
    let mut ke = ke_end;
    while sim.time() + dt < t_end + rest.time {
        sim.step();
        let rb = &sim.impactors()[0];
        assert_eq!(rb.position, start, "held at its start while resting");
        assert_eq!(rb.velocity, [0.0; 3]);
        // Damping only takes energy out (bond energy turning into motion aside, the sum
        // of the two falls).
        ke = sim.observables().kinetic_energy;
    }
    let o = sim.observables();
    assert!(
        ke + o.strain_energy < 1e-3 * ke_end,
        "the target still holds {:e} J of {ke_end:e} J",
        ke + o.strain_energy
    );
    // Released with its first velocity, it strikes a second time.
    sim.run(20_000);
    let r = sim.impact_records();
    assert_eq!(r.len(), 2);
    assert!(r[1].start_time > t_end + rest.time);
}

#[test]
fn an_impactor_put_back_onto_material_is_moved_clear_of_it() {
    // A node that has come to where the impactor is held between impacts (debris, a
    // bulge) must not sit inside it: at the end of the step the impactor is moved back
    // against its approach until it is clear, so the next force pass finds no overlap.
    // (The node here is put there by hand, after this step's clearing, so it is pushed
    // for one step; in a run, material arrives during a step and is cleared at its end.)
    let mut sc = five_impacts();
    sc.impactors[0].schedule.as_mut().unwrap().rest = Some(peri_core::Rest {
        time: 1e-3,
        decay: 6e-6,
    });
    let start = sc.impactors[0].position;
    let mut sim = Simulation::new(&sc, 1).unwrap();
    while sim.impact_records().is_empty() {
        sim.step();
    }
    // Put the top-centre node 0.5 mm inside the held ball, at rest.
    let n = sim.nodes().n_owned;
    let top = (0..n)
        .max_by(|&a, &b| {
            let (ya, yb) = (sim.nodes().state[a], sim.nodes().state[b]);
            let da = (ya[0] - start[0]).hypot(ya[1] - start[1]) - ya[2] * 1e-6;
            let db = (yb[0] - start[0]).hypot(yb[1] - start[1]) - yb[2] * 1e-6;
            db.partial_cmp(&da).unwrap()
        })
        .unwrap();
    let radius = 3e-3;
    {
        let nodes = sim.nodes_mut();
        nodes.state[top][0] = start[0];
        nodes.state[top][1] = start[1];
        nodes.state[top][2] = start[2] - radius + 0.5e-3;
        nodes.velocity[top] = [0.0; 3];
        // Heavy, so that one step's push (in substeps, at any time step) cannot take it
        // out of the ball: the clearing must.
        nodes.density[top] *= 1e4;
    }
    sim.refresh();
    sim.step();
    let rb = &sim.impactors()[0];
    let y = sim.nodes().state[top];
    let gap = ((y[0] - rb.position[0]).powi(2)
        + (y[1] - rb.position[1]).powi(2)
        + (y[2] - rb.position[2]).powi(2))
    .sqrt()
        - radius;
    assert!(gap >= 0.0, "the node is {:.3e} m inside the ball", -gap);
    assert!(
        rb.position[2] > start[2],
        "moved back up, against its approach"
    );
    assert_eq!(rb.position[0], start[0]);
    assert_eq!(rb.velocity, [0.0; 3]);
}

#[test]
fn a_ball_that_perforates_a_plate_leaves_a_record_of_its_residual_velocity() {
    // A 4 g ball of radius 2 mm at 150 m/s down onto a brittle plate 16 × 16 × 3 mm: it
    // punches through and flies on. It has no schedule, yet its impact is recorded, and a
    // run that stops after the impacts ends once it is through.
    let (v0, m) = (150.0, 4e-3);
    let imp = ball(m, 2e-3, [8e-3, 8e-3, 5.2e-3], [0.0, 0.0, -v0]);
    let mut sc = target(16, 3, Failure::CriticalStretch(1e-3), imp);
    sc.stop_after_impacts = true;
    let mut sim = Simulation::new(&sc, 2).unwrap();
    let p0 = sim.observables().momentum;
    sim.run(20_000);
    assert!(
        sim.stopped_after_impacts(),
        "the run should end after the perforation"
    );
    let r = sim.impact_records().to_vec();
    assert_eq!(r.len(), 1);
    let r = r[0];
    assert_eq!(r.outcome, peri_core::Outcome::Perforated);
    let v = r.residual_velocity;
    let rb = &sim.impactors()[0];
    assert_eq!(v, rb.velocity, "the record holds the velocity at the end");
    // On downwards, slower, and with its energy lost as recorded.
    assert!(v[2] < 0.0 && -v[2] < v0, "{v:?}");
    let speed = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
    assert_eq!(r.rebound_speed, speed);
    let lost = 0.5 * m * (v0 * v0 - speed * speed);
    assert!((r.energy_lost / lost - 1.0).abs() < 1e-12);
    // Its rear is below the plate's underside, and it left the plate before the end.
    assert!(rb.position[2] - 2e-3 < 0.0, "{:?}", rb.position);
    assert!(
        r.start_time < r.exit_time && r.exit_time < r.end_time,
        "{r:?}"
    );
    // The plate took the momentum the ball lost.
    let p = sim.observables().momentum;
    assert!((p[2] - p0[2]).abs() < 1e-10 * m * v0, "{p:?} vs {p0:?}");
    eprintln!(
        "perforation: residual {:.1} m/s of {v0} m/s, {:.3} J lost, contact {:.2} µs, judged through {:.2} µs later",
        -v[2],
        r.energy_lost,
        (r.exit_time - r.start_time) * 1e6,
        (r.end_time - r.exit_time) * 1e6
    );
}

#[test]
fn a_relaxed_rest_leaves_the_target_where_a_long_damped_rest_does() {
    // Law: both rests bring the ringing target to its one equilibrium after the first
    // impact: its held base and its weight (a body force of 10⁴ g, so that it sags
    // measurably). No bond breaks and there is no node–node contact, where loose parts
    // would have no one equilibrium. The damped rest runs 400 µs at τ = 10 µs (the
    // slowest mode's amplitude falls by e^(−20)); the relaxed one takes no time.
    // Tolerance 1e-4 of the largest displacement. The relaxed run's balance closes as the
    // damped run's (kinetic energy and what relaxing took out counted as damped), and it
    // gives the same bits on 1 and 2 threads.
    let mut sc = five_impacts_on(1.0);
    sc.contact = None;
    sc.boundary_conditions.push(BoundaryCondition::BodyForce {
        region: cuboid([-1.0; 3], [1.0; 3]),
        force_density: [0.0, 0.0, -2200.0 * 9.81e4],
        amplitude: peri_core::Amplitude::constant(),
    });
    let schedule = sc.impactors[0].schedule.as_mut().unwrap();
    schedule.impacts = 2;
    schedule.relax = Some(peri_core::RelaxedRest {
        tolerance: 1e-7,
        max_iterations: 200_000,
    });
    let after_first = |sc: &Scenario, threads: usize| {
        let mut sim = Simulation::new(sc, threads).unwrap();
        while sim.impact_records().is_empty() {
            sim.step();
        }
        sim
    };
    let relaxed = after_first(&sc, 2);
    let other = after_first(&sc, 1);
    assert_eq!(
        relaxed.nodes().state,
        other.nodes().state,
        "1 and 2 threads differ"
    );
    let report = relaxed.relaxation_report().unwrap();
    let n = relaxed.nodes().n_owned;
    assert!(relaxed.nodes().velocity[..n].iter().all(|v| *v == [0.0; 3]));
    let rest = peri_core::Rest {
        time: 400e-6,
        decay: 10e-6,
    };
    let schedule = sc.impactors[0].schedule.as_mut().unwrap();
    schedule.relax = None;
    schedule.rest = Some(rest);
    let mut damped = after_first(&sc, 2);
    // The two runs are the same until the rest: the relaxed one's balance is the other's
    // then, with the target's kinetic energy and what relaxing took out counted as damped.
    let (o, od) = (relaxed.observables(), damped.observables());
    let taken = od.kinetic_energy;
    let t_end = damped.time();
    let dt = damped.dt();
    damped.run_until(1_000_000, |t, _| t + dt >= t_end + rest.time);
    let u = |sim: &Simulation| -> Vec<f64> {
        let nd = sim.nodes();
        (0..nd.n_owned)
            .flat_map(|i| (0..3).map(move |d| nd.state[i][d] - nd.reference[i][d]))
            .collect()
    };
    let (a, b) = (u(&relaxed), u(&damped));
    let top = b.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    let worst = a
        .iter()
        .zip(&b)
        .fold(0.0f64, |m, (x, y)| m.max((x - y).abs()))
        / top;
    eprintln!(
        "relaxed rest: {} iterations, worst difference from the damped rest {worst:.2e}; balance residual {:.6e} J against {:.6e} J without the rest ({taken:.3e} J of motion taken)",
        report.iterations,
        o.energy_residual(),
        od.energy_residual()
    );
    assert!(worst < 1e-4, "relaxed against damped rest: {worst:e}");
    let off = o.energy_residual() - od.energy_residual();
    assert!(
        off.abs() < 1e-6 * taken,
        "the relaxed rest moves the balance by {off:e} J"
    );
}
