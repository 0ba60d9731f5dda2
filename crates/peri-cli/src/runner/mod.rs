//! `peri check` and `peri run` on a checked deck.
//!
//! A run, stage by stage: [`start`] reads a checkpoint to resume from (refused before
//! anything is built or overwritten), builds the model, restores it, opens every output and
//! says what it will do; [`steps`](run_steps) writes what is due, checkpoints, and steps
//! up to the next output until the run's length, the end of the impacts, a stop request
//! or a law's failure; `report` closes the outputs and prints the outcome.
//!
//! A distributed run ([`run_on`] with an MPI [`Comm`]) runs the same loop on every rank:
//! each writes its piece of every frame and its own checkpoint, rank 0 the collections,
//! histories, impacts and summary and everything printed. Whatever decides the control
//! flow (an output due, a stop request, an error) is made the same on every rank first
//! ([`agree`]), so no rank waits for another that has left.

mod checkpoint;
mod error;
mod options;
mod outputs;
mod progress;
mod report;
mod setup;

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Instant;

use peri_core::comm::{self, agree, Comm, Solo};
use peri_core::Simulation;
use peri_deck::CheckedDeck;
use peri_vtk::summary::Timing;

pub use checkpoint::{describe_checkpoint, inspect, rank_path};
pub use error::RunError;
pub(crate) use options::relocate;
pub use options::RunOptions;
pub use setup::{check, steps};

use checkpoint::{
    choose_checkpoint, commit_checkpoint, find_checkpoints, stage_checkpoint, CheckpointHeader,
};
use options::default_checkpoint;
use outputs::Outputs;
use progress::Progress;
use report::{announce, report};

/// Set when the user asks the run to stop (Ctrl-C, SIGTERM); see [`request_stop`].
static STOP: AtomicBool = AtomicBool::new(false);

/// Asks a running [`run`] to stop at the next chance: it writes a last frame and a
/// checkpoint, closes its outputs and returns [`RunError::Interrupted`].
pub fn request_stop() {
    STOP.store(true, Ordering::SeqCst);
}

/// Runs the deck, writing its outputs.
pub fn run(deck: &CheckedDeck, path: &Path, opt: &RunOptions) -> Result<(), RunError> {
    run_on(deck, path, opt, Arc::new(Solo))
}

/// Runs the deck as this rank's part of a job over `comm` (collective: every rank calls
/// it with the same deck and options). Every rank returns the same result.
pub fn run_on(
    deck: &CheckedDeck,
    path: &Path,
    opt: &RunOptions,
    comm: Arc<dyn Comm>,
) -> Result<(), RunError> {
    let mut r = start(deck, path, opt, comm)?;
    match run_steps(&mut r)? {
        Ending::Done => report(r),
        Ending::Early(why) => {
            // Close what is open (frames, history, summary so far), then say why.
            r.progress.done();
            let timing = r.stopped_timing();
            let _ = r.out.finish(&r.sim, r.path, Some(why.text()), timing);
            Err(why)
        }
    }
}

/// How the stepping ended.
enum Ending {
    /// At the run's length, or when the impacts were done.
    Done,
    /// Early (a stop request, a law's failure), with the reason; the outputs written until
    /// then are to be closed.
    Early(RunError),
}

/// A run under way.
struct Run<'a> {
    deck: &'a CheckedDeck,
    path: &'a Path,
    opt: &'a RunOptions,
    sim: Simulation,
    out: Outputs,
    progress: Progress,
    /// Steps the run is long, as estimated at the start (the step may follow the
    /// contacts; [`Run::over`] says when it is over).
    total: u64,
    /// This rank's checkpoint file.
    checkpoint: PathBuf,
    /// Whether it continues from a checkpoint.
    resumed: bool,
    /// Set-up time [s], and the clock of the stepping.
    setup_s: f64,
    clock: Instant,
    start_step: u64,
    /// The relaxation's iterations when the run started (0 without relaxation).
    iterations_at_start: u64,
    comm_at_start: f64,
    /// The model's contact-list time when the run started [s].
    contact_at_start: f64,
    /// The energy bound.
    energy: EnergyGuard,
}

/// Steps between checks of the kinetic energy against the bound (each a pass over the
/// nodes, about a tenth of a step's work): the total is never below it.
const KINETIC_EVERY: u64 = 20;

/// Steps between checks of the total energy (each costs about a force pass).
const ENERGY_EVERY: u64 = 100;

/// Relative excess of the total energy over what the model was given that stops a run:
/// well above the integrator's and the contact penalties' fluctuations.
const ENERGY_TOLERANCE: f64 = 0.1;

/// The total energy may not rise above the initial plus what was put in since (the work
/// of prescribed velocities, body forces and indenters; impactors put back).
struct EnergyGuard {
    /// Total energy at the start of this run [J].
    initial: f64,
    /// [`Simulation::energy_supplied`] then [J].
    supplied: f64,
    /// The step of the last check of the total energy, and of the kinetic.
    checked: u64,
    kinetic_checked: u64,
}

impl EnergyGuard {
    /// The guard of `sim`. Collective.
    fn new(sim: &Simulation) -> Self {
        Self {
            initial: total_energy(sim),
            supplied: sim.energy_supplied(),
            checked: sim.step_count(),
            kinetic_checked: sim.step_count(),
        }
    }

    /// Stops `sim` if its energy has risen past the bound: the kinetic energy every
    /// [`KINETIC_EVERY`] steps, the total every [`ENERGY_EVERY`]. Collective.
    fn check(&mut self, sim: &mut Simulation) {
        let step = sim.step_count();
        let total = step >= self.checked + ENERGY_EVERY;
        if sim.fault().is_some() || !(total || step >= self.kinetic_checked + KINETIC_EVERY) {
            return;
        }
        self.kinetic_checked = step;
        let given = self.initial + sim.energy_supplied() - self.supplied;
        let bound = (1.0 + ENERGY_TOLERANCE) * given;
        let energy = if total {
            self.checked = step;
            total_energy(sim)
        } else {
            sim.kinetic_energy()
        };
        if energy > bound && energy > 0.0 {
            sim.stop_on_energy(energy, bound);
        }
    }

    /// Steps from `step` to the next check.
    fn steps_to_next(&self, step: u64) -> u64 {
        (self.kinetic_checked + KINETIC_EVERY)
            .saturating_sub(step)
            .max(1)
    }
}

/// Kinetic, strain and contact energy of the nodes and the impactors [J]. Collective.
fn total_energy(sim: &Simulation) -> f64 {
    let o = sim.observables();
    o.kinetic_energy + o.strain_energy + o.contact_energy + o.rigid_kinetic_energy
}

impl Run<'_> {
    fn comm(&self) -> &dyn Comm {
        self.sim.comm()
    }

    /// Whether the run has reached its length (and run its fatigue cycles).
    fn over(&self) -> bool {
        let s = &self.sim;
        setup::over(self.deck.run, s.step_count(), s.time(), s.dt()) && s.cycles_left() == 0
    }

    /// Steps still to go, an estimate: a block of fatigue cycles is one, until none is
    /// left.
    fn steps_left(&self) -> u64 {
        let s = &self.sim;
        let left = setup::steps_left(self.deck.run, s.step_count(), s.time(), s.dt());
        left + u64::from(left == 0 && s.cycles_left() > 0)
    }

    /// Writes the checkpoint now, on every rank, keeping as many as asked.
    fn write_checkpoint(&mut self) -> Result<(), RunError> {
        // The frames it lists on disk first; then complete on every rank before any is
        // put in place: a rank killed in between leaves the ranks' newest checkpoints at
        // one step, or a complete FILE.new.
        let flushed = self.out.flush_frames();
        agree(self.comm(), flushed)?;
        let staged = stage_checkpoint(&self.checkpoint, self.deck, &self.sim, &self.out);
        agree(self.comm(), staged)?;
        let committed = commit_checkpoint(&self.checkpoint, self.opt.keep_checkpoints);
        agree(self.comm(), committed)
    }

    /// Whether this rank prints (rank 0 of a run not asked to be quiet).
    fn prints(&self) -> bool {
        !self.opt.quiet && self.comm().rank() == 0
    }

    /// The timing of a run that stops early (its rate is not reported).
    fn stopped_timing(&self) -> Timing {
        Timing {
            setup_s: self.setup_s,
            wall_s: self.clock.elapsed().as_secs_f64(),
            bond_ends_per_s: 0.0,
            comm_s: 0.0,
            contact_build_s: self.sim.contact_build_seconds() - self.contact_at_start,
            contact_rebuilds: self.sim.contact_rebuilds(),
            instruction_set: self.sim.isa().to_string(),
        }
    }
}

/// Reads the checkpoint to resume from, builds and restores the model, opens the outputs
/// and announces the run.
fn start<'a>(
    deck: &'a CheckedDeck,
    path: &'a Path,
    opt: &'a RunOptions,
    comm: Arc<dyn Comm>,
) -> Result<Run<'a>, RunError> {
    let c = &*comm;
    let (rank, ranks) = (c.rank(), c.size());
    let clock = Instant::now();
    let found = agree(
        c,
        opt.resume
            .as_ref()
            .map(|p| find_checkpoints(p, deck, rank, ranks))
            .transpose(),
    )?;
    let resume = match found {
        Some(found) => {
            let (header, state, note) = choose_checkpoint(found, c)?;
            if let Some(note) = note.filter(|_| !opt.quiet && rank == 0) {
                crate::say_err!("{note}");
            }
            Some((header, state))
        }
        None => None,
    };
    // The same deck gives the same errors on every rank.
    let mut sim = setup::build(deck, path, opt.threads, comm.clone(), opt.force)?;
    if let Some(isa) = opt.isa {
        let chosen = sim
            .set_isa(isa)
            .map_err(|e| RunError::Usage(format!("--isa: {e}")));
        agree(c, chosen)?;
    }
    if !opt.quiet && rank == 0 {
        crate::say_err_raw!("{}", setup::deck_warnings(deck, path));
        for w in sim.warnings() {
            crate::say_err!("warning: {w}");
        }
    }
    if let Some((_, state)) = &resume {
        let restored = sim
            .restore_state(state)
            .map_err(|e| RunError::Usage(format!("--resume: {e}; nothing was overwritten")));
        agree(c, restored)?;
    }
    let outputs = match &opt.out_dir {
        Some(d) => relocate(&deck.outputs, d),
        None => deck.outputs.clone(),
    };
    let header: Option<&CheckpointHeader> = resume.as_ref().map(|r| &r.0);
    let opened = Outputs::open(deck, &outputs, &sim, opt.summary.as_deref(), header);
    let out = agree(c, opened)?;
    let total = steps(deck.run, sim.dt());
    let base = opt
        .checkpoint
        .clone()
        .unwrap_or_else(|| default_checkpoint(path, opt));
    let start_step = sim.step_count();
    let sim_iterations = sim.relaxation_report().map_or(0, |x| x.iterations);
    let energy = EnergyGuard::new(&sim);
    let mut r = Run {
        deck,
        path,
        opt,
        progress: Progress::new(total, start_step, opt.quiet, c),
        comm_at_start: sim.comm_seconds(),
        contact_at_start: sim.contact_build_seconds(),
        sim,
        out,
        total,
        checkpoint: rank_path(&base, rank, ranks),
        resumed: resume.is_some(),
        setup_s: clock.elapsed().as_secs_f64(),
        clock: Instant::now(),
        start_step,
        iterations_at_start: sim_iterations,
        energy,
    };
    announce(&r);
    r.clock = Instant::now();
    Ok(r)
}

/// Steps to the end: what is due is written, checkpoints as asked; a stop request or a
/// law's failure ends the run early.
fn run_steps(r: &mut Run<'_>) -> Result<Ending, RunError> {
    // A resumed run has written what was due at its first step already.
    let mut skip_due = r.resumed;
    loop {
        let c = r.sim.comm();
        let wrote_frame = !skip_due && agree(c, r.out.write_due(&r.sim))?;
        skip_due = false;
        let step = r.sim.step_count();
        if r.sim.stopped_after_impacts() {
            // The last impact is over: a last frame unless one was just written.
            if !wrote_frame {
                agree(c, r.out.write_frame_now(&r.sim))?;
            }
            return Ok(Ending::Done);
        }
        if let Some(every) = r.opt.checkpoint_every {
            if step > r.start_step && step.is_multiple_of(every) && !r.over() {
                r.write_checkpoint()?;
            }
        }
        if r.over() {
            return Ok(Ending::Done);
        }
        if comm::any(r.comm(), STOP.load(Ordering::SeqCst)) {
            return interrupt(r).map(Ending::Early);
        }
        // Step up to the next output, checkpoint or energy check in one call to keep the
        // pool busy; coming back that often also notices a request to stop.
        let left = r.steps_left();
        let mut chunk = left
            .min(r.out.steps_to_next(&r.sim))
            .min(r.energy.steps_to_next(step));
        if let Some(every) = r.opt.checkpoint_every {
            chunk = chunk.min(every - step % every);
        }
        // A step that follows the contacts may grow within the chunk: stop at a time
        // output or the end rather than step past them.
        // (Blocks of fatigue cycles go on past the duration while cycles are left.)
        let (length, next) = (r.deck.run, r.out.next_time());
        let ends = r.sim.cycles_left() == 0;
        r.sim.run_until(chunk.max(1), |t, dt| {
            (ends && setup::time_over(length, t, dt)) || t + 0.5 * dt >= next
        });
        r.energy.check(&mut r.sim);
        if r.sim.fault().is_some() {
            return stop_on_fault(r).map(Ending::Early);
        }
        let elapsed = r.clock.elapsed().as_secs_f64();
        let rate = (r.sim.step_count() - r.start_step) as f64 / elapsed.max(1e-9);
        let total = r.sim.step_count() + r.steps_left();
        r.progress.update(&r.sim, rate, total);
        if let Some(why) = r.sim.law_error() {
            return Ok(Ending::Early(RunError::Plugin(format!(
                "the run stopped at step {} (t = {:.4e} s): {why}; the outputs written until then are complete",
                r.sim.step_count(),
                r.sim.time()
            ))));
        }
    }
}

/// A state that is no longer physics: a last frame and a checkpoint, to see where and why.
fn stop_on_fault(r: &mut Run<'_>) -> Result<RunError, RunError> {
    r.progress.done();
    let c = r.sim.comm();
    agree(c, r.out.write_frame_now(&r.sim))?;
    r.write_checkpoint()?;
    let fault = r.sim.fault().map(|f| f.to_string()).unwrap_or_default();
    Ok(RunError::Fault(format!(
        "the run stopped at {fault}. A last frame and a checkpoint ({}) were written; the outputs until then are complete",
        r.checkpoint.display()
    )))
}

/// A stop request: a last frame and a checkpoint, and how to go on.
fn interrupt(r: &mut Run<'_>) -> Result<RunError, RunError> {
    r.progress.done();
    let c = r.sim.comm();
    agree(c, r.out.write_frame_now(&r.sim))?;
    r.write_checkpoint()?;
    let ranks = r.comm().size();
    let resume_with = if ranks > 1 {
        r.opt
            .checkpoint
            .clone()
            .unwrap_or_else(|| default_checkpoint(r.path, r.opt))
    } else {
        r.checkpoint.clone()
    };
    Ok(RunError::Interrupted(format!(
        "interrupted at step {} (t = {:.4e} s); checkpoint written to {}: continue with `{}`",
        r.sim.step_count(),
        r.sim.time(),
        r.checkpoint.display(),
        r.opt.resume_command(r.path, &resume_with, ranks)
    )))
}
