//! `peri check` and `peri run` on a checked deck.

use std::io::Write;
use std::path::Path;
use std::time::Instant;

use peri_core::{Observables, Simulation, Timestep};
use peri_deck::{CheckedDeck, Every, Output, RunLength};

/// Why a command failed.
#[derive(Debug)]
pub enum Failure {
    /// The deck builds no valid model: rendered diagnostics.
    Deck(String),
    /// Output could not be written.
    Io(String),
}

fn build(deck: &CheckedDeck, path: &Path, threads: usize) -> Result<Simulation, Failure> {
    Simulation::new(&deck.scenario, threads).map_err(|e| {
        let source = std::fs::read_to_string(path).unwrap_or_default();
        Failure::Deck(peri_deck::core_error(&e, deck).render(&path.display().to_string(), &source))
    })
}

/// Steps to run for `len` with step `dt` [s].
pub fn steps(len: RunLength, dt: f64) -> u64 {
    match len {
        RunLength::Steps(n) => n,
        RunLength::Duration(t) => (t / dt).ceil() as u64,
    }
}

/// Builds the model and prints what it is: bodies, nodes, bonds, memory, time step.
pub fn check(deck: &CheckedDeck, path: &Path) -> Result<(), Failure> {
    let sim = build(deck, path, 0)?;
    let sc = &deck.scenario;
    println!("{}: ok", path.display());
    for (b, body) in sc.bodies.iter().enumerate() {
        let n = sim.nodes().body[..sim.nodes().n_owned]
            .iter()
            .filter(|&&x| x as usize == b)
            .count();
        println!(
            "  body {:<12} {:>9} nodes   material {}, horizon {:.4e} m",
            body.name, n, sc.materials[body.material].name, body.horizon
        );
    }
    println!("  nodes      {:>12}", sim.nodes().n_owned);
    println!("  bond ends  {:>12}", sim.bonds().len());
    println!("  memory     {:>12.1} MB", sim.memory_bytes() as f64 / 1e6);
    let rule = match sc.timestep {
        Timestep::Auto { safety } => format!("auto, safety {safety}"),
        Timestep::Fixed(_) => "fixed".to_owned(),
    };
    println!("  stable Δt  {:>12.4e} s", sim.stable_dt());
    println!("  Δt         {:>12.4e} s ({rule})", sim.dt());
    let n = steps(deck.run, sim.dt());
    println!("  steps      {:>12} ({:.4e} s)", n, n as f64 * sim.dt());
    for w in sim.warnings() {
        println!("  warning: {w}");
    }
    for o in &deck.outputs {
        match o {
            Output::Vtk { every, to, fields } => println!(
                "  output     vtk every {} → {} ({})",
                every_text(*every),
                to.display(),
                fields.join(", ")
            ),
            Output::History { every, to } => println!(
                "  output     history every {} → {}",
                every_text(*every),
                to.display()
            ),
        }
    }
    Ok(())
}

fn every_text(e: Every) -> String {
    match e {
        Every::Time(t) => format!("{t:e} s"),
        Every::Steps(n) => format!("{n} steps"),
    }
}

/// Whether an output is due after `step` steps at time `t` [s], given the time it was
/// last written.
struct Schedule {
    every: Every,
    next_time: f64,
}

impl Schedule {
    fn due(&mut self, step: u64, t: f64, dt: f64) -> bool {
        match self.every {
            Every::Steps(n) => step % n == 0,
            Every::Time(p) => {
                // Half a step of slack so that round-off never skips a frame.
                if t + 0.5 * dt >= self.next_time {
                    self.next_time += p;
                    true
                } else {
                    false
                }
            }
        }
    }
}

const HISTORY_HEADER: &str = "time_s,step,kinetic_energy_J,strain_energy_J,momentum_x,momentum_y,momentum_z,broken_bond_ends,mean_damage,max_damage";

fn history_row(o: &Observables) -> String {
    format!(
        "{:.9e},{},{:.9e},{:.9e},{:.9e},{:.9e},{:.9e},{},{:.9e},{:.9e}",
        o.time,
        o.step,
        o.kinetic_energy,
        o.strain_energy,
        o.momentum[0],
        o.momentum[1],
        o.momentum[2],
        o.broken_bond_ends,
        o.mean_damage,
        o.max_damage
    )
}

/// Runs the deck, writing its outputs.
pub fn run(deck: &CheckedDeck, path: &Path, threads: usize, quiet: bool) -> Result<(), Failure> {
    let clock = Instant::now();
    let mut sim = build(deck, path, threads)?;
    for w in sim.warnings() {
        eprintln!("warning: {w}");
    }
    let io = |e: String| Failure::Io(e);
    let mut series = Vec::new();
    let mut histories = Vec::new();
    for o in &deck.outputs {
        match o {
            Output::Vtk { every, to, .. } => {
                let name = to
                    .file_name()
                    .map(|n| n.to_string_lossy().into_owned())
                    .unwrap_or_else(|| "frame".into());
                let s = peri_vtk::Series::create(to, &name).map_err(|e| io(e.to_string()))?;
                series.push((
                    Schedule {
                        every: *every,
                        next_time: 0.0,
                    },
                    s,
                ));
            }
            Output::History { every, to } => {
                if let Some(dir) = to.parent() {
                    std::fs::create_dir_all(dir)
                        .map_err(|e| io(format!("cannot create {}: {e}", dir.display())))?;
                }
                let mut f = std::io::BufWriter::new(
                    std::fs::File::create(to)
                        .map_err(|e| io(format!("cannot create {}: {e}", to.display())))?,
                );
                writeln!(f, "{HISTORY_HEADER}").map_err(|e| io(e.to_string()))?;
                histories.push((
                    Schedule {
                        every: *every,
                        next_time: 0.0,
                    },
                    f,
                    to.clone(),
                ));
            }
        }
    }
    let total = steps(deck.run, sim.dt());
    if !quiet {
        println!(
            "{}: {} nodes, {} bond ends, Δt {:.3e} s, {} steps, {} threads (set up in {:.2} s)",
            path.display(),
            sim.nodes().n_owned,
            sim.bonds().len(),
            sim.dt(),
            total,
            sim.threads(),
            clock.elapsed().as_secs_f64()
        );
    }
    let clock = Instant::now();
    let dt = sim.dt();
    loop {
        let (step, t) = (sim.step_count(), sim.time());
        let mut wrote_frame = false;
        for (sched, s) in &mut series {
            if sched.due(step, t, dt) {
                s.write(&sim).map_err(|e| io(e.to_string()))?;
                wrote_frame = true;
            }
        }
        for (sched, f, to) in &mut histories {
            if sched.due(step, t, dt) {
                writeln!(f, "{}", history_row(&sim.observables()))
                    .map_err(|e| io(format!("{}: {e}", to.display())))?;
            }
        }
        if wrote_frame && !quiet {
            let o = sim.observables();
            println!(
                "  t {:10.4e} s  step {:7}/{total}  KE {:.3e} J  W {:.3e} J  broken {:9}  max damage {:.2}",
                o.time, o.step, o.kinetic_energy, o.strain_energy, o.broken_bond_ends, o.max_damage
            );
        }
        if step >= total {
            break;
        }
        // Step up to the next output in one call to keep the pool busy.
        let mut chunk = total - step;
        for (sched, _) in &series {
            chunk = chunk.min(steps_to_next(sched, step, t, dt));
        }
        for (sched, _, _) in &histories {
            chunk = chunk.min(steps_to_next(sched, step, t, dt));
        }
        sim.run(chunk.max(1));
    }
    for (_, f, to) in &mut histories {
        f.flush()
            .map_err(|e| io(format!("{}: {e}", to.display())))?;
    }
    let wall = clock.elapsed().as_secs_f64();
    if !quiet && !sim.impact_records().is_empty() {
        println!("  impact  start [s]    peak force [N]  peak accel [m/s²]  rebound [m/s]  lost [J]    broken  max damage");
        for r in sim.impact_records() {
            println!(
                "  {:>6}  {:.4e}  {:.4e}      {:.4e}         {:>9.3}      {:.3e}  {:>8}  {:.3}",
                r.index,
                r.start_time,
                r.peak_force,
                r.peak_acceleration,
                r.rebound_speed,
                r.energy_lost,
                r.broken_bond_ends,
                r.max_damage
            );
        }
    }
    if !quiet {
        println!(
            "done: {} steps in {:.1} s ({:.3e} bond ends/s)",
            sim.step_count(),
            wall,
            sim.bonds().len() as f64 * sim.step_count() as f64 / wall.max(1e-9)
        );
        for (_, s) in &series {
            println!("  open {} in ParaView", s.pvd_path().display());
        }
    }
    Ok(())
}

fn steps_to_next(s: &Schedule, step: u64, t: f64, dt: f64) -> u64 {
    match s.every {
        Every::Steps(n) => n - step % n,
        Every::Time(_) => (((s.next_time - t) / dt - 0.5).ceil().max(1.0)) as u64,
    }
}
