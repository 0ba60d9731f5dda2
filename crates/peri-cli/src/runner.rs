//! `peri check` and `peri run` on a checked deck.
//!
//! A distributed run ([`run_on`] with an MPI [`Comm`]) runs the same loop on every rank:
//! each writes its piece of every frame and its own checkpoint, rank 0 the collections,
//! histories, impacts and summary and everything printed. Whatever decides the control
//! flow (an output due, a stop request, an error) is made the same on every rank first,
//! so no rank waits for another that has left.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Instant;

use peri_core::comm::{self, Comm, Solo};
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

impl Failure {
    /// The kind as a letter and the text, to send to the other ranks.
    fn encode(&self) -> String {
        let (k, t) = match self {
            Failure::Deck(t) => ('d', t),
            Failure::Io(t) => ('i', t),
            Failure::Plugin(t) => ('p', t),
            Failure::Usage(t) => ('u', t),
            Failure::Interrupted(t) => ('s', t),
        };
        format!("{k}{t}")
    }

    /// What [`Failure::encode`] wrote on `rank` (named when there are several ranks).
    fn decode(rank: usize, ranks: usize, s: &str) -> Failure {
        let mut c = s.chars();
        let kind = c.next().unwrap_or('i');
        let text = c.as_str().to_owned();
        // A deck is the same on every rank: its diagnostics need no rank.
        let named = if ranks > 1 && kind != 'd' {
            format!("rank {rank}: {text}")
        } else {
            text
        };
        match kind {
            'd' => Failure::Deck(named),
            'p' => Failure::Plugin(named),
            'u' => Failure::Usage(named),
            's' => Failure::Interrupted(named),
            _ => Failure::Io(named),
        }
    }
}

/// Makes `r` the same on every rank: the lowest failing rank's failure, or `Ok`.
fn agree<T>(comm: &dyn Comm, r: Result<T, Failure>) -> Result<T, Failure> {
    let (ok, mine) = match r {
        Ok(v) => (Some(v), None),
        Err(f) => (None, Some(f.encode())),
    };
    match (comm::first_error(comm, mine), ok) {
        (None, Some(v)) => Ok(v),
        (Some((rank, s)), _) => Err(Failure::decode(rank, comm.size(), &s)),
        (None, None) => Err(Failure::Io("an unexplained error".into())),
    }
}

fn build(
    deck: &CheckedDeck,
    path: &Path,
    threads: usize,
    comm: Arc<dyn Comm>,
) -> Result<Simulation, Failure> {
    Simulation::new_distributed(&deck.scenario, threads, comm).map_err(|e| {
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

/// Builds the model and prints what it is: bodies, nodes, bonds, memory, time step; with
/// `ranks`, how a run on that many MPI ranks would split it.
pub fn check(deck: &CheckedDeck, path: &Path, ranks: Option<usize>) -> Result<(), Failure> {
    let sim = build(deck, path, 0, Arc::new(Solo))?;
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
    if let Some(ranks) = ranks {
        print_plan(&sim, ranks)?;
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

/// The split over `ranks` MPI ranks, a line per rank.
fn print_plan(sim: &Simulation, ranks: usize) -> Result<(), Failure> {
    let n = sim.nodes().n_owned;
    if ranks > n {
        return Err(Failure::Usage(format!(
            "--ranks {ranks}: the model has {n} nodes, so some rank would own none; use at most {n}"
        )));
    }
    let parts = peri_core::decomposition::plan(sim.nodes(), sim.bonds(), ranks)
        .map_err(|e| Failure::Usage(format!("--ranks {ranks}: {e}")))?;
    println!(
        "  on {ranks} MPI ranks (recursive bisection by bond ends; each rank builds the whole model, {:.1} MB, before it keeps its part):",
        sim.memory_bytes() as f64 / 1e6
    );
    println!("    rank        nodes     bond ends     ghosts    memory");
    for (r, p) in parts.iter().enumerate() {
        let bytes = (p.nodes + 1) * 4
            + p.bond_ends * 11
            + (p.nodes + p.ghosts) * Simulation::BYTES_PER_NODE;
        println!(
            "    {r:>4}  {:>11}  {:>12}  {:>9}  {:>8.1} MB",
            p.nodes,
            p.bond_ends,
            p.ghosts,
            bytes as f64 / 1e6
        );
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
    /// Every rank keeps the schedules (the observables are collective); rank 0 writes.
    histories: Vec<(Schedule, Option<History>)>,
    /// Whether this rank writes the collections, histories, impacts and summaries.
    root: bool,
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
        let (rank, ranks) = (sim.comm().rank(), sim.comm().size());
        let root = rank == 0;
        let impactor_names: Vec<String> = sc.impactors.iter().map(|i| i.name.clone()).collect();
        let indenter_names: Vec<String> = sc.indenters.iter().map(|i| i.name.clone()).collect();
        let mut out = Outputs {
            series: Vec::new(),
            histories: Vec::new(),
            root,
            impacts: Vec::new(),
            summaries: summary
                .map(Path::to_owned)
                .into_iter()
                .filter(|_| root)
                .collect(),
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
                    let s = peri_vtk::Series::piece(to, &name, compression, entries, rank, ranks)
                        .map_err(io)?;
                    out.series.push((Schedule::new(*every), s, fields));
                }
                Output::History { every, to } => {
                    let h = match (root, resume) {
                        (false, _) => None,
                        (true, Some(r)) => Some(
                            History::resume(to, &out.impactor_names, &indenter_names, r.step)
                                .map_err(io)?,
                        ),
                        (true, None) => Some(
                            History::create(to, &out.impactor_names, &indenter_names)
                                .map_err(io)?,
                        ),
                    };
                    out.histories.push((Schedule::new(*every), h));
                }
                Output::Impacts { to } if root => {
                    peri_vtk::prepare_dir(parent(to)).map_err(io)?;
                    out.impacts.push(to.clone());
                }
                Output::Summary { to } if root => out.summaries.push(to.clone()),
                Output::Impacts { .. } | Output::Summary { .. } => {}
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
                (self.root && !bodies.is_empty())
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
                if let Some(h) = h {
                    h.record(sim, &o).map_err(io)?;
                }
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
        for (_, h) in self
            .histories
            .into_iter()
            .filter_map(|(_, h)| h.map(|h| ((), h)))
        {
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
    let mut ends = [hi[0], hi[1], hi[2], -lo[0], -lo[1], -lo[2]];
    sim.comm().max_f64(&mut ends);
    let (lo, hi) = ([-ends[3], -ends[4], -ends[5]], [ends[0], ends[1], ends[2]]);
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
    /// Ranks of the run that wrote it, and which of them this file is.
    ranks: usize,
    rank: usize,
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
        ranks: sim.comm().size(),
        rank: sim.comm().rank(),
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

/// The checkpoint file of rank `rank` of `ranks` for the checkpoint `path`: `path` itself
/// on one process, `PATH.rRofP` in a distributed run.
pub fn rank_path(path: &Path, rank: usize, ranks: usize) -> PathBuf {
    if ranks == 1 {
        return path.to_owned();
    }
    let mut name = path.as_os_str().to_owned();
    name.push(format!(".r{rank}of{ranks}"));
    PathBuf::from(name)
}

/// The rank count of a distributed run's checkpoint files beside `base`, if there are any.
fn written_by_ranks(base: &Path) -> Option<usize> {
    let name = base.file_name()?.to_string_lossy().into_owned() + ".r0of";
    std::fs::read_dir(parent(base))
        .ok()?
        .filter_map(|e| e.ok()?.file_name().into_string().ok())
        .find_map(|f| f.strip_prefix(&name)?.parse().ok())
}

/// Reads rank `rank`'s checkpoint of `ranks` (see [`rank_path`]) for `deck`: refuses one of
/// another deck, peri version or rank count.
fn read_checkpoint(
    base: &Path,
    deck: &CheckedDeck,
    rank: usize,
    ranks: usize,
) -> Result<(CheckpointHeader, Vec<u8>), Failure> {
    let path = &rank_path(base, rank, ranks);
    let bad = |why: String| {
        Failure::Usage(format!(
            "--resume {}: {why}; nothing was overwritten",
            path.display()
        ))
    };
    let bytes = std::fs::read(path).map_err(|e| {
        let hint = match written_by_ranks(base) {
            Some(n) if n != ranks => format!(
                "; a run on {n} ranks wrote {}…: resume it on {n} ranks (mpirun -np {n})",
                rank_path(base, 0, n).display()
            ),
            _ if ranks > 1 && base.exists() => format!(
                "; {} is a checkpoint of a run on one process: resume it without mpirun",
                base.display()
            ),
            _ if ranks > 1 => format!(
                "; a run on {ranks} ranks writes {} to {}",
                rank_path(base, 0, ranks).display(),
                rank_path(base, ranks - 1, ranks).display()
            ),
            _ => String::new(),
        };
        bad(format!("cannot read it ({e}){hint}"))
    })?;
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
    if header.ranks != ranks || header.rank != rank {
        return Err(bad(format!(
            "written by rank {} of a run on {} ranks, this is rank {rank} of {ranks}: resume on {} ranks (mpirun -np {})",
            header.rank, header.ranks, header.ranks, header.ranks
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
///
/// In a distributed run there is no bar: the lines come at fixed steps, since counting
/// broken bonds is collective, and only rank 0 prints them.
struct Progress {
    bar: Option<indicatif::ProgressBar>,
    total: u64,
    next_line: u64,
    last_detail: Instant,
    quiet: bool,
    print: bool,
}

impl Progress {
    fn new(total: u64, start: u64, quiet: bool, comm: &dyn Comm) -> Self {
        use std::io::IsTerminal;
        let alone = comm.size() == 1;
        let bar = (!quiet && alone && std::io::stderr().is_terminal()).then(|| {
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
            print: comm.rank() == 0,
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
            let broken = sim.observables().broken_bond_ends;
            if self.print {
                eprintln!(
                    "  step {step}/{}  {}  {:.0} steps/s  ETA {:.0} s",
                    self.total,
                    line(broken),
                    rate,
                    remaining
                );
            }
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
    run_on(deck, path, opt, Arc::new(Solo))
}

/// Runs the deck as this rank's part of a job over `comm` (collective: every rank calls
/// it with the same deck and options). Every rank returns the same result.
pub fn run_on(
    deck: &CheckedDeck,
    path: &Path,
    opt: &RunOptions,
    comm: Arc<dyn Comm>,
) -> Result<(), Failure> {
    let c = &*comm;
    let (rank, ranks) = (c.rank(), c.size());
    // Everything printed comes from rank 0.
    let quiet = opt.quiet || rank != 0;
    let clock = Instant::now();
    let resume = agree(
        c,
        opt.resume
            .as_ref()
            .map(|p| read_checkpoint(p, deck, rank, ranks))
            .transpose(),
    )?;
    // The same deck gives the same errors on every rank.
    let mut sim = build(deck, path, opt.threads, comm.clone())?;
    if !quiet {
        for w in sim.warnings() {
            eprintln!("warning: {w}");
        }
    }
    if let Some((_, state)) = &resume {
        let restored = sim
            .restore_state(state)
            .map_err(|e| Failure::Usage(format!("--resume: {e}; nothing was overwritten")));
        agree(c, restored)?;
    }
    let outputs = match &opt.out_dir {
        Some(d) => relocate(&deck.outputs, d),
        None => deck.outputs.clone(),
    };
    let opened = Outputs::open(
        deck,
        &outputs,
        &sim,
        opt.summary.as_deref(),
        resume.as_ref().map(|r| &r.0),
    );
    let mut out = agree(c, opened)?;
    let total = steps(deck.run, sim.dt());
    let setup_s = clock.elapsed().as_secs_f64();
    let checkpoint = rank_path(
        &opt.checkpoint
            .clone()
            .unwrap_or_else(|| default_checkpoint(path, opt)),
        rank,
        ranks,
    );
    if !quiet {
        println!(
            "{}: {} nodes, {} bond ends, Δt {:.3e} s, {} steps, {} threads{} (set up in {:.2} s){}",
            path.display(),
            sim.global_nodes(),
            sim.global_bond_ends(),
            sim.dt(),
            total,
            sim.threads(),
            if ranks > 1 {
                format!(" on each of {ranks} ranks")
            } else {
                String::new()
            },
            setup_s,
            if resume.is_some() {
                format!(", resuming at step {}", sim.step_count())
            } else {
                String::new()
            }
        );
    }
    if ranks > 1 && !opt.quiet {
        // Collective: every rank adds its counts, rank 0 prints the spread.
        let nd = sim.nodes();
        let mine = [nd.n_owned, sim.bonds().len(), nd.len() - nd.n_owned].map(|x| x as f64);
        let mut spread = [mine[0], mine[1], mine[2], -mine[0], -mine[1], -mine[2]];
        c.max_f64(&mut spread);
        if !quiet {
            println!(
                "  per rank: {}–{} nodes, {}–{} bond ends, {}–{} ghosts",
                -spread[3], spread[0], -spread[4], spread[1], -spread[5], spread[2]
            );
        }
    }
    let clock = Instant::now();
    // The timing of a run that stops early (its rate is not reported).
    let stopped_timing = || Timing {
        setup_s,
        wall_s: clock.elapsed().as_secs_f64(),
        bond_ends_per_s: 0.0,
        comm_s: 0.0,
    };
    let start_step = sim.step_count();
    let comm_at_start = sim.comm_seconds();
    let mut progress = Progress::new(total, start_step, opt.quiet, c);
    // A resumed run has written what was due at its first step already.
    let mut skip_due = resume.is_some();
    loop {
        let wrote_frame = if skip_due {
            false
        } else {
            agree(c, out.write_due(&sim))?
        };
        skip_due = false;
        let step = sim.step_count();
        if sim.stopped_after_impacts() {
            // The last impact is over: a last frame unless one was just written.
            if !wrote_frame {
                agree(c, out.write_frame_now(&sim))?;
            }
            break;
        }
        if let Some(every) = opt.checkpoint_every {
            if step > start_step && step % every == 0 && step < total {
                agree(c, write_checkpoint(&checkpoint, deck, &sim, &out))?;
            }
        }
        if step >= total {
            break;
        }
        if comm::any(c, STOP.load(Ordering::SeqCst)) {
            progress.done();
            agree(c, out.write_frame_now(&sim))?;
            agree(c, write_checkpoint(&checkpoint, deck, &sim, &out))?;
            let _ = out.finish(&sim, path, stopped_timing());
            let resume_with = if ranks > 1 {
                opt.checkpoint
                    .clone()
                    .unwrap_or_else(|| default_checkpoint(path, opt))
            } else {
                checkpoint.clone()
            };
            return Err(Failure::Interrupted(format!(
                "interrupted at step {step} (t = {:.4e} s); checkpoint written to {}: continue with `peri run {} --resume {}`",
                sim.time(),
                checkpoint.display(),
                path.display(),
                resume_with.display()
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
        bond_ends_per_s: sim.global_bond_ends() as f64 * (sim.step_count() - start_step) as f64
            / wall_s.max(1e-9),
        comm_s: comm::max_f64(c, sim.comm_seconds() - comm_at_start),
    };
    let rate = timing.bond_ends_per_s;
    let pvds = agree(c, out.finish(&sim, path, timing))?;
    if !opt.quiet {
        // Collective: every rank sums, rank 0 prints.
        let o = sim.observables();
        if quiet {
            return Ok(());
        }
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
