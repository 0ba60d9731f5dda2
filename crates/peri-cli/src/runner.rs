//! `peri check` and `peri run` on a checked deck.

use std::path::{Path, PathBuf};
use std::time::Instant;

use peri_core::{Simulation, Timestep};
use peri_deck::{CheckedDeck, Every, Output, RunLength};
use peri_vtk::history::{self, History};
use peri_vtk::summary::Timing;
use peri_vtk::{Compression, Field, Frame, Summary};

/// Why a command failed.
#[derive(Debug)]
pub enum Failure {
    /// The deck builds no valid model: rendered diagnostics.
    Deck(String),
    /// Output could not be written.
    Io(String),
    /// A plugin failed during the run (outputs written up to then are intact).
    Plugin(String),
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
            Output::Vtk {
                every,
                to,
                fields,
                compression,
            } => println!(
                "  output     vtk every {} → {} ({}; {compression})",
                every_text(*every),
                to.display(),
                fields.join(", ")
            ),
            Output::History { every, to } => println!(
                "  output     history every {} → {}",
                every_text(*every),
                to.display()
            ),
            Output::Impacts { to } => println!("  output     impacts → {}", to.display()),
            Output::Summary { to } => println!("  output     summary → {}", to.display()),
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
    fn new(every: Every) -> Self {
        Self {
            every,
            next_time: 0.0,
        }
    }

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

/// The open outputs of a run.
struct Outputs {
    series: Vec<(Schedule, peri_vtk::Series, Vec<Field>)>,
    histories: Vec<(Schedule, History)>,
    impacts: Vec<PathBuf>,
    summaries: Vec<PathBuf>,
    /// Plane size [m] and model centre for drawing rigid bodies.
    view: (f64, [f64; 3]),
    impactor_names: Vec<String>,
    written_impacts: usize,
}

fn io(e: peri_vtk::OutputError) -> Failure {
    Failure::Io(e.to_string())
}

impl Outputs {
    /// Opens every output of the deck (creating and checking their directories), so a run
    /// that cannot write refuses before its first step.
    fn open(
        deck: &CheckedDeck,
        outputs: &[Output],
        sim: &Simulation,
        summary: Option<&Path>,
    ) -> Result<Self, Failure> {
        let sc = &deck.scenario;
        let impactor_names: Vec<String> = sc.impactors.iter().map(|i| i.name.clone()).collect();
        let indenter_names: Vec<String> = sc.indenters.iter().map(|i| i.name.clone()).collect();
        let mut out = Outputs {
            series: Vec::new(),
            histories: Vec::new(),
            impacts: Vec::new(),
            summaries: summary.map(Path::to_owned).into_iter().collect(),
            view: view(sim),
            impactor_names,
            written_impacts: 0,
        };
        for o in outputs {
            match o {
                Output::Vtk {
                    every,
                    to,
                    fields,
                    compression,
                } => {
                    let name = to
                        .file_name()
                        .map(|n| n.to_string_lossy().into_owned())
                        .unwrap_or_else(|| "frame".into());
                    let compression = match compression.as_str() {
                        "none" => Compression::None,
                        "zlib" => Compression::Zlib,
                        _ => Compression::Lz4,
                    };
                    let fields = fields.iter().filter_map(|f| Field::from_name(f)).collect();
                    let s = peri_vtk::Series::create(to, &name, compression).map_err(io)?;
                    out.series.push((Schedule::new(*every), s, fields));
                }
                Output::History { every, to } => {
                    let h =
                        History::create(to, &out.impactor_names, &indenter_names).map_err(io)?;
                    out.histories.push((Schedule::new(*every), h));
                }
                Output::Impacts { to } => {
                    peri_vtk::prepare_dir(parent(to)).map_err(io)?;
                    out.impacts.push(to.clone());
                }
                Output::Summary { to } => out.summaries.push(to.clone()),
            }
        }
        for s in &out.summaries {
            peri_vtk::prepare_dir(parent(s)).map_err(io)?;
        }
        Ok(out)
    }

    /// Writes whatever is due at the current step.
    fn write_due(&mut self, sim: &Simulation) -> Result<bool, Failure> {
        let (step, t, dt) = (sim.step_count(), sim.time(), sim.dt());
        let mut wrote_frame = false;
        for (sched, s, fields) in &mut self.series {
            if sched.due(step, t, dt) {
                let frame = Frame::capture(sim, fields);
                let bodies = sim.rigid_bodies();
                let rigid = (!bodies.is_empty())
                    .then(|| peri_vtk::rigid::surfaces(&bodies, self.view.0, self.view.1));
                s.submit(frame, rigid).map_err(io)?;
                wrote_frame = true;
            }
        }
        let mut observed = None;
        for (sched, h) in &mut self.histories {
            if sched.due(step, t, dt) {
                let o = *observed.get_or_insert_with(|| sim.observables());
                h.record(sim, &o).map_err(io)?;
            }
        }
        let records = sim.impact_records();
        if records.len() > self.written_impacts {
            for to in &self.impacts {
                history::write_impacts(to, records, &self.impactor_names).map_err(io)?;
            }
            self.written_impacts = records.len();
        }
        Ok(wrote_frame)
    }

    /// Steps until the next periodic output is due (at least 1).
    fn steps_to_next(&self, sim: &Simulation) -> u64 {
        let (step, t, dt) = (sim.step_count(), sim.time(), sim.dt());
        let scheds = self
            .series
            .iter()
            .map(|(s, _, _)| s)
            .chain(self.histories.iter().map(|(s, _)| s));
        scheds
            .map(|s| steps_to_next(s, step, t, dt))
            .min()
            .unwrap_or(u64::MAX)
    }

    /// Waits for the frames, closes the histories, draws the plots and writes the
    /// summaries.
    fn finish(
        self,
        sim: &Simulation,
        deck: &Path,
        timing: Timing,
    ) -> Result<Vec<PathBuf>, Failure> {
        let mut pvds = Vec::new();
        for (_, s, _) in self.series {
            pvds.push(s.pvd_path());
            s.finish().map_err(io)?;
        }
        for (_, h) in self.histories {
            let samples = h.samples.clone();
            let path = h.finish().map_err(io)?;
            peri_vtk::plot::energy(&path.with_extension("svg"), &samples).map_err(io)?;
        }
        for to in &self.impacts {
            history::write_impacts(to, sim.impact_records(), &self.impactor_names).map_err(io)?;
            if !sim.impact_records().is_empty() {
                peri_vtk::plot::impacts(&to.with_extension("svg"), sim.impact_records())
                    .map_err(io)?;
            }
        }
        let summary = Summary::new(
            sim,
            &deck.display().to_string(),
            &self.impactor_names,
            timing,
        );
        for to in &self.summaries {
            summary.write(to).map_err(io)?;
        }
        Ok(pvds)
    }
}

fn parent(p: &Path) -> &Path {
    p.parent().unwrap_or(Path::new("."))
}

/// Plane size (twice the model's diagonal) [m] and the model's centre [m], to draw planes.
fn view(sim: &Simulation) -> (f64, [f64; 3]) {
    let nodes = sim.nodes();
    let (mut lo, mut hi) = ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]);
    for x in &nodes.reference[..nodes.n_owned] {
        for k in 0..3 {
            lo[k] = lo[k].min(x[k]);
            hi[k] = hi[k].max(x[k]);
        }
    }
    let diag = (0..3).map(|k| (hi[k] - lo[k]).powi(2)).sum::<f64>().sqrt();
    (
        2.0 * diag.max(1e-9),
        [0, 1, 2].map(|k| 0.5 * (lo[k] + hi[k])),
    )
}

/// How to run a deck.
#[derive(Debug, Clone, Default)]
pub struct RunOptions {
    /// Worker threads (0 = one per core).
    pub threads: usize,
    /// Print nothing but errors.
    pub quiet: bool,
    /// Also write the summary here.
    pub summary: Option<PathBuf>,
    /// Resolve the deck's relative output paths against this directory instead of the
    /// working directory.
    pub out_dir: Option<PathBuf>,
}

/// The deck's outputs with relative paths moved under `dir`.
fn relocate(outputs: &[Output], dir: &Path) -> Vec<Output> {
    let at = |p: &PathBuf| dir.join(p);
    outputs
        .iter()
        .map(|o| match o {
            Output::Vtk {
                every,
                to,
                fields,
                compression,
            } => Output::Vtk {
                every: *every,
                to: at(to),
                fields: fields.clone(),
                compression: compression.clone(),
            },
            Output::History { every, to } => Output::History {
                every: *every,
                to: at(to),
            },
            Output::Impacts { to } => Output::Impacts { to: at(to) },
            Output::Summary { to } => Output::Summary { to: at(to) },
        })
        .collect()
}

/// Runs the deck, writing its outputs.
pub fn run(deck: &CheckedDeck, path: &Path, opt: &RunOptions) -> Result<(), Failure> {
    let quiet = opt.quiet;
    let clock = Instant::now();
    let mut sim = build(deck, path, opt.threads)?;
    for w in sim.warnings() {
        eprintln!("warning: {w}");
    }
    let outputs = match &opt.out_dir {
        Some(d) => relocate(&deck.outputs, d),
        None => deck.outputs.clone(),
    };
    let mut out = Outputs::open(deck, &outputs, &sim, opt.summary.as_deref())?;
    let total = steps(deck.run, sim.dt());
    let setup_s = clock.elapsed().as_secs_f64();
    if !quiet {
        println!(
            "{}: {} nodes, {} bond ends, Δt {:.3e} s, {} steps, {} threads (set up in {:.2} s)",
            path.display(),
            sim.nodes().n_owned,
            sim.bonds().len(),
            sim.dt(),
            total,
            sim.threads(),
            setup_s
        );
    }
    let clock = Instant::now();
    loop {
        let wrote_frame = out.write_due(&sim)?;
        if wrote_frame && !quiet {
            let o = sim.observables();
            println!(
                "  t {:10.4e} s  step {:7}/{total}  KE {:.3e} J  W {:.3e} J  broken {:9}  max damage {:.2}",
                o.time, o.step, o.kinetic_energy, o.strain_energy, o.broken_bond_ends, o.max_damage
            );
        }
        let step = sim.step_count();
        if step >= total {
            break;
        }
        // Step up to the next output in one call to keep the pool busy.
        sim.run((total - step).min(out.steps_to_next(&sim)).max(1));
        if let Some(why) = sim.failure() {
            // Close what is open (frames, history, summary so far), then report.
            let why = why.to_owned();
            let timing = Timing {
                setup_s,
                wall_s: clock.elapsed().as_secs_f64(),
                bond_ends_per_s: 0.0,
            };
            let _ = out.finish(&sim, path, timing);
            return Err(Failure::Plugin(format!(
                "the run stopped at step {} (t = {:.4e} s): {why}; the outputs written until then are complete",
                sim.step_count(),
                sim.time()
            )));
        }
    }
    let wall_s = clock.elapsed().as_secs_f64();
    let timing = Timing {
        setup_s,
        wall_s,
        bond_ends_per_s: sim.bonds().len() as f64 * sim.step_count() as f64 / wall_s.max(1e-9),
    };
    let rate = timing.bond_ends_per_s;
    let pvds = out.finish(&sim, path, timing)?;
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
            wall_s,
            rate
        );
        for p in pvds {
            println!("  open {} in ParaView", p.display());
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
