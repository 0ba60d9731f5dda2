//! `peri check` and `peri run` on a checked deck.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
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
    /// Bad arguments (a checkpoint of another deck, …): nothing was run or overwritten.
    Usage(String),
    /// The run was asked to stop; a checkpoint was written.
    Interrupted(String),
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
    println!(
        "  steps      {:>12} ({:.4e} s){}",
        n,
        n as f64 * sim.dt(),
        if deck.scenario.stop_after_impacts {
            ", or fewer: the run ends when the impacts are done"
        } else {
            ""
        }
    );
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
        resume: Option<&CheckpointHeader>,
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
                    let entries = resume
                        .and_then(|r| r.series.get(out.series.len()).cloned())
                        .unwrap_or_default();
                    let s =
                        peri_vtk::Series::resume(to, &name, compression, entries).map_err(io)?;
                    out.series.push((Schedule::new(*every), s, fields));
                }
                Output::History { every, to } => {
                    let h = match resume {
                        Some(r) => {
                            History::resume(to, &out.impactor_names, &indenter_names, r.step)
                        }
                        None => History::create(to, &out.impactor_names, &indenter_names),
                    }
                    .map_err(io)?;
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
        if let Some(r) = resume {
            let scheds = out
                .series
                .iter_mut()
                .map(|(s, _, _)| s)
                .chain(out.histories.iter_mut().map(|(s, _)| s));
            for (s, &t) in scheds.zip(&r.next_times) {
                s.next_time = t;
            }
            out.written_impacts = sim.impact_records().len();
        }
        Ok(out)
    }

    /// The next due time of each output's schedule, series then histories.
    fn next_times(&self) -> Vec<f64> {
        self.series
            .iter()
            .map(|(s, _, _)| s.next_time)
            .chain(self.histories.iter().map(|(s, _)| s.next_time))
            .collect()
    }

    /// Submits a frame of `sim` to every vtk output for which `due` says so; returns
    /// whether any was. The rigid surfaces are made once for all of them.
    fn write_frames(
        &mut self,
        sim: &Simulation,
        mut due: impl FnMut(&mut Schedule) -> bool,
    ) -> Result<bool, Failure> {
        let mut rigid = None;
        let mut wrote = false;
        for (sched, s, fields) in &mut self.series {
            if !due(sched) {
                continue;
            }
            let surfaces = rigid.get_or_insert_with(|| {
                let bodies = sim.rigid_bodies();
                (!bodies.is_empty())
                    .then(|| peri_vtk::rigid::surfaces(&bodies, self.view.0, self.view.1))
            });
            s.submit(Frame::capture(sim, fields), surfaces.clone())
                .map_err(io)?;
            wrote = true;
        }
        Ok(wrote)
    }

    /// A frame of every vtk output now, due or not (before stopping early).
    fn write_frame_now(&mut self, sim: &Simulation) -> Result<(), Failure> {
        self.write_frames(sim, |_| true).map(drop)
    }

    /// Writes whatever is due at the current step.
    fn write_due(&mut self, sim: &Simulation) -> Result<bool, Failure> {
        let (step, t, dt) = (sim.step_count(), sim.time(), sim.dt());
        let wrote_frame = self.write_frames(sim, |sched| sched.due(step, t, dt))?;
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
    /// Where checkpoints go; default `DECK.checkpoint` in `out_dir` (or here).
    pub checkpoint: Option<PathBuf>,
    /// Write a checkpoint every so many steps.
    pub checkpoint_every: Option<u64>,
    /// Continue from this checkpoint.
    pub resume: Option<PathBuf>,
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

/// Set when the user asks the run to stop (Ctrl-C, SIGTERM); see [`request_stop`].
static STOP: AtomicBool = AtomicBool::new(false);

/// Asks a running [`run`] to stop at the next chance: it writes a last frame and a
/// checkpoint, closes its outputs and returns [`Failure::Interrupted`].
pub fn request_stop() {
    STOP.store(true, Ordering::SeqCst);
}

/// What a checkpoint file holds besides the simulation state: enough to refuse a wrong
/// one and to carry the outputs on.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize, PartialEq)]
struct CheckpointHeader {
    peri_version: String,
    /// FNV-1a of the checked model (deck with its overrides, outputs included).
    deck_fingerprint: String,
    step: u64,
    /// Next due time of each time-scheduled output, in deck order.
    next_times: Vec<f64>,
    /// Each vtk output's collection so far.
    series: Vec<Vec<peri_vtk::series::Entry>>,
}

const CHECKPOINT_MAGIC: &str = "PERI-CHECKPOINT";

fn fingerprint(deck: &CheckedDeck) -> String {
    let text = format!("{:?}|{:?}|{:?}", deck.scenario, deck.run, deck.outputs);
    let mut h: u64 = 0xcbf29ce484222325;
    for b in text.bytes() {
        h ^= b as u64;
        h = h.wrapping_mul(0x100000001b3);
    }
    format!("{h:016x}")
}

fn write_checkpoint(
    path: &Path,
    deck: &CheckedDeck,
    sim: &Simulation,
    out: &Outputs,
) -> Result<(), Failure> {
    let state = sim.save_state().map_err(Failure::Io)?;
    let header = CheckpointHeader {
        peri_version: env!("CARGO_PKG_VERSION").to_owned(),
        deck_fingerprint: fingerprint(deck),
        step: sim.step_count(),
        next_times: out.next_times(),
        series: out
            .series
            .iter()
            .map(|(_, s, _)| s.entries().to_vec())
            .collect(),
    };
    let mut bytes = format!(
        "{CHECKPOINT_MAGIC}\n{}\n",
        serde_json::to_string(&header).expect("plain data")
    )
    .into_bytes();
    bytes.extend_from_slice(&state);
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        peri_vtk::prepare_dir(dir).map_err(io)?;
    }
    peri_vtk::write_atomic(path, &bytes).map_err(io)
}

/// Reads a checkpoint for `deck`: refuses one of another deck or peri version.
fn read_checkpoint(
    path: &Path,
    deck: &CheckedDeck,
) -> Result<(CheckpointHeader, Vec<u8>), Failure> {
    let bad = |why: String| {
        Failure::Usage(format!(
            "--resume {}: {why}; nothing was overwritten",
            path.display()
        ))
    };
    let bytes = std::fs::read(path).map_err(|e| bad(format!("cannot read it ({e})")))?;
    let mut parts = bytes.splitn(3, |&b| b == b'\n');
    let (magic, header, state) = (parts.next(), parts.next(), parts.next());
    if magic != Some(CHECKPOINT_MAGIC.as_bytes()) {
        return Err(bad("not a peri checkpoint".into()));
    }
    let header: CheckpointHeader = header
        .and_then(|h| serde_json::from_slice(h).ok())
        .ok_or_else(|| bad("its header is damaged".into()))?;
    if header.peri_version != env!("CARGO_PKG_VERSION") {
        return Err(bad(format!(
            "written by peri {}, this is peri {}: resume it with that version",
            header.peri_version,
            env!("CARGO_PKG_VERSION")
        )));
    }
    if header.deck_fingerprint != fingerprint(deck) {
        return Err(bad(
            "written for another deck (or other --set values): resume with the deck and settings that wrote it".into(),
        ));
    }
    Ok((header, state.unwrap_or_default().to_vec()))
}

/// Progress on stderr: a bar on a terminal, a line every tenth of the run otherwise.
struct Progress {
    bar: Option<indicatif::ProgressBar>,
    total: u64,
    next_line: u64,
    last_detail: Instant,
    quiet: bool,
}

impl Progress {
    fn new(total: u64, start: u64, quiet: bool) -> Self {
        use std::io::IsTerminal;
        let bar = (!quiet && std::io::stderr().is_terminal()).then(|| {
            let b = indicatif::ProgressBar::new(total);
            b.set_style(
                indicatif::ProgressStyle::with_template(
                    "{bar:30} {pos}/{len} steps  {msg}  {per_sec}  ETA {eta}",
                )
                .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
            );
            b.set_position(start);
            b
        });
        Self {
            bar,
            total,
            next_line: start + total.div_ceil(10),
            last_detail: Instant::now(),
            quiet,
        }
    }

    fn update(&mut self, sim: &Simulation, rate: f64) {
        if self.quiet {
            return;
        }
        let step = sim.step_count();
        let line = |broken: u64| {
            format!(
                "t {:.4e} s  broken {broken}  impacts {}",
                sim.time(),
                sim.impact_records().len()
            )
        };
        if let Some(b) = &self.bar {
            b.set_position(step);
            // Counting broken bonds is a pass over every bond: once a second.
            if self.last_detail.elapsed().as_secs_f64() > 1.0 {
                b.set_message(line(sim.observables().broken_bond_ends));
                self.last_detail = Instant::now();
            }
        } else if step >= self.next_line || step >= self.total {
            self.next_line = step + self.total.div_ceil(10);
            let remaining = (self.total - step.min(self.total)) as f64 / rate.max(1e-9);
            eprintln!(
                "  step {step}/{}  {}  {:.0} steps/s  ETA {:.0} s",
                self.total,
                line(sim.observables().broken_bond_ends),
                rate,
                remaining
            );
        }
    }

    fn done(&self) {
        if let Some(b) = &self.bar {
            b.finish_and_clear();
        }
    }
}

/// Runs the deck, writing its outputs.
pub fn run(deck: &CheckedDeck, path: &Path, opt: &RunOptions) -> Result<(), Failure> {
    let quiet = opt.quiet;
    let clock = Instant::now();
    let resume = match &opt.resume {
        Some(c) => Some(read_checkpoint(c, deck)?),
        None => None,
    };
    let mut sim = build(deck, path, opt.threads)?;
    for w in sim.warnings() {
        eprintln!("warning: {w}");
    }
    if let Some((_, state)) = &resume {
        sim.restore_state(state)
            .map_err(|e| Failure::Usage(format!("--resume: {e}; nothing was overwritten")))?;
    }
    let outputs = match &opt.out_dir {
        Some(d) => relocate(&deck.outputs, d),
        None => deck.outputs.clone(),
    };
    let mut out = Outputs::open(
        deck,
        &outputs,
        &sim,
        opt.summary.as_deref(),
        resume.as_ref().map(|r| &r.0),
    )?;
    let total = steps(deck.run, sim.dt());
    let setup_s = clock.elapsed().as_secs_f64();
    let checkpoint = opt
        .checkpoint
        .clone()
        .unwrap_or_else(|| default_checkpoint(path, opt));
    if !quiet {
        println!(
            "{}: {} nodes, {} bond ends, Δt {:.3e} s, {} steps, {} threads (set up in {:.2} s){}",
            path.display(),
            sim.nodes().n_owned,
            sim.bonds().len(),
            sim.dt(),
            total,
            sim.threads(),
            setup_s,
            if resume.is_some() {
                format!(", resuming at step {}", sim.step_count())
            } else {
                String::new()
            }
        );
    }
    let clock = Instant::now();
    // The timing of a run that stops early (its rate is not reported).
    let stopped_timing = || Timing {
        setup_s,
        wall_s: clock.elapsed().as_secs_f64(),
        bond_ends_per_s: 0.0,
    };
    let start_step = sim.step_count();
    let mut progress = Progress::new(total, start_step, quiet);
    // A resumed run has written what was due at its first step already.
    let mut skip_due = resume.is_some();
    loop {
        let wrote_frame = !skip_due && out.write_due(&sim)?;
        skip_due = false;
        let step = sim.step_count();
        if sim.stopped_after_impacts() {
            // The last impact is over: a last frame unless one was just written.
            if !wrote_frame {
                out.write_frame_now(&sim)?;
            }
            break;
        }
        if let Some(every) = opt.checkpoint_every {
            if step > start_step && step % every == 0 && step < total {
                write_checkpoint(&checkpoint, deck, &sim, &out)?;
            }
        }
        if step >= total {
            break;
        }
        if STOP.load(Ordering::SeqCst) {
            progress.done();
            out.write_frame_now(&sim)?;
            write_checkpoint(&checkpoint, deck, &sim, &out)?;
            let _ = out.finish(&sim, path, stopped_timing());
            return Err(Failure::Interrupted(format!(
                "interrupted at step {step} (t = {:.4e} s); checkpoint written to {}: continue with `peri run {} --resume {}`",
                sim.time(),
                checkpoint.display(),
                path.display(),
                checkpoint.display()
            )));
        }
        // Step up to the next output (or checkpoint) in one call to keep the pool busy,
        // but come back often enough to notice a request to stop.
        let mut chunk = (total - step).min(out.steps_to_next(&sim)).min(200);
        if let Some(every) = opt.checkpoint_every {
            chunk = chunk.min(every - step % every);
        }
        sim.run(chunk.max(1));
        let elapsed = clock.elapsed().as_secs_f64();
        progress.update(
            &sim,
            (sim.step_count() - start_step) as f64 / elapsed.max(1e-9),
        );
        if let Some(why) = sim.failure() {
            progress.done();
            // Close what is open (frames, history, summary so far), then report.
            let why = why.to_owned();
            let _ = out.finish(&sim, path, stopped_timing());
            return Err(Failure::Plugin(format!(
                "the run stopped at step {} (t = {:.4e} s): {why}; the outputs written until then are complete",
                sim.step_count(),
                sim.time()
            )));
        }
    }
    progress.done();
    let wall_s = clock.elapsed().as_secs_f64();
    let timing = Timing {
        setup_s,
        wall_s,
        bond_ends_per_s: sim.bonds().len() as f64 * (sim.step_count() - start_step) as f64
            / wall_s.max(1e-9),
    };
    let rate = timing.bond_ends_per_s;
    let pvds = out.finish(&sim, path, timing)?;
    if !quiet {
        let o = sim.observables();
        println!(
            "done: {} steps in {:.1} s ({:.3e} bond ends/s)",
            sim.step_count() - start_step,
            wall_s,
            rate
        );
        println!("  simulated time   {:.4e} s", o.time);
        println!(
            "  kinetic energy   {:.4e} J (nodes) + {:.4e} J (impactors)",
            o.kinetic_energy, o.rigid_kinetic_energy
        );
        println!("  bond energy      {:.4e} J", o.strain_energy);
        println!(
            "  broken bond ends {}   max damage {:.3}   mean damage {:.3e}",
            o.broken_bond_ends, o.max_damage, o.mean_damage
        );
        if !sim.impact_records().is_empty() {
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
        for p in pvds {
            println!("  open {} in ParaView", p.display());
        }
    }
    Ok(())
}

/// `DECK_STEM.checkpoint` in the output directory (or beside the deck's outputs' root).
fn default_checkpoint(deck: &Path, opt: &RunOptions) -> PathBuf {
    let stem = deck
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "run".into());
    let dir = opt.out_dir.clone().unwrap_or_default();
    dir.join(format!("{stem}.checkpoint"))
}

fn steps_to_next(s: &Schedule, step: u64, t: f64, dt: f64) -> u64 {
    match s.every {
        Every::Steps(n) => n - step % n,
        Every::Time(_) => (((s.next_time - t) / dt - 0.5).ceil().max(1.0)) as u64,
    }
}
