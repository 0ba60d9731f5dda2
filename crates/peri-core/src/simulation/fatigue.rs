//! Load cycles for fatigue (Silling & Askari's remaining-life model): at the end of each
//! cycle every fatiguing bond's stretch range goes to its law ([`crate::forces::laws`]).
//! Impacts end a cycle each; under the relaxation solver, blocks of constant-amplitude
//! cycles jump ahead as far as the bond nearest to failure lasts ([`crate::Cycling`]).

use std::sync::Arc;

use super::guard::FaultKind;
use super::relax::Relax;
use super::Simulation;
use crate::parallel::comm;

impl Simulation {
    /// Ends a load cycle for fatigue: each fatiguing bond's stretch range over the cycle
    /// goes to its fatigue law (with the cycles the material says one stands for), bonds
    /// whose life is spent break, and the next cycle starts. Called at the end of each
    /// impact of a schedule; call it yourself for other loadings. Nothing happens without
    /// fatigue.
    pub fn end_cycle(&mut self) {
        self.end_cycles(None);
    }

    /// The fatigue cycles the relaxation solver runs after the load history, if any.
    pub fn cycling_settings(&self) -> Option<crate::Cycling> {
        self.relax.as_ref().and_then(|r| r.settings.cycles)
    }

    /// The time of the load history the loads are at [s]: the simulated time, but in
    /// blocks of fatigue cycles the history's end.
    pub(super) fn load_time(&self) -> f64 {
        let t = self.clock.time;
        self.cycling_settings().map_or(t, |c| t.min(c.start))
    }

    /// Fatigue cycles still to run: those a relaxation's [`crate::Cycling`] asks for less
    /// those run so far (0 without).
    pub fn cycles_left(&self) -> u64 {
        self.cycling_settings()
            .map_or(0, |c| c.count.saturating_sub(self.laws.cycles))
    }

    /// Whether the next step is a block of fatigue cycles: the load history is over and
    /// cycles are left.
    pub(super) fn cycling(&self) -> bool {
        let Some(rx) = self.relax.as_ref() else {
            return false;
        };
        let started = |c: crate::Cycling| self.clock.time >= c.start - 1e-6 * rx.settings.load_step;
        rx.settings.cycles.is_some_and(started) && self.cycles_left() > 0
    }

    /// Ends `cycles` load cycles at once (`None`: one, standing for what the material
    /// says an impact is); see [`Self::end_cycle`].
    fn end_cycles(&mut self, cycles: Option<f64>) {
        if !self.laws.fatigue() || self.laws.error.first.is_some() {
            return;
        }
        let pool = Arc::clone(&self.pool);
        let Simulation {
            laws,
            bonds,
            pairs,
            chunks,
            broke,
            ..
        } = self;
        pool.install(|| laws.cycle(bonds, pairs, chunks, broke, cycles));
        self.laws.error.take(&*self.ranks.comm);
        self.laws.cycles += cycles.map_or(1, |n| n as u64);
        // Spent bonds broke outside the force pass.
        self.refresh_bond_stiffness();
    }

    /// One block of fatigue cycles ([`crate::Cycling`]), from the peak's equilibrium:
    /// the stretches there, then at the trough (relaxed), the jump as far as the bond
    /// nearest to failure lasts, and back at the peak relaxed again with what broke
    /// (bonds past their thresholds breaking too, as in a load step). What the broken
    /// bonds held and what relaxing took out count as dissipated; the trough is a
    /// round trip that the ledger leaves out. The clock goes on a period a cycle. A peak
    /// that finds no equilibrium after the block's breaks is the specimen's failure
    /// ([`FaultKind::FatigueFailure`]). Collective.
    pub(super) fn cycle_block(&mut self) {
        let Some(mut rx) = self.relax.take() else {
            return;
        };
        let Some(cycling) = rx.settings.cycles else {
            self.relax = Some(rx);
            return;
        };
        rx.report.last_iterations = 0;
        rx.report.last_relaxations = 0;
        self.record_extremes();
        let [at_peak] = self.stored_energy_now(&mut rx);
        rx.keep_peak(&self.nodes, &self.laws);
        // The loads stay at the history's end.
        let t = self.clock.time.min(cycling.start);
        self.go_to_level(cycling.ratio, &rx, t);
        if self.relax(&mut rx) {
            self.record_extremes();
            let fewest = fewest_cycles_to_failure(self);
            if self.laws.error.first.is_some() {
                self.relax = Some(rx);
                return;
            }
            // (`rx` is out of `self` here: `cycles_left` and `load_time` would not see
            // the cycles.)
            let left =
                (cycling.count.saturating_sub(self.laws.cycles)).min(cycling.max_jump) as f64;
            let jump = if fewest.is_finite() {
                fewest.ceil().clamp(1.0, left)
            } else {
                left
            };
            self.end_cycles(Some(jump));
            self.clock.time = cycling.start + cycling.period * self.laws.cycles as f64;
            rx.restore_peak(&mut self.nodes, &mut self.laws);
            self.timed.level = 1.0;
            self.rigid.indenters.iter_mut().for_each(|d| d.move_to(t));
            self.mark_start(&mut rx);
            if self.relax(&mut rx) {
                self.count_relaxed_work(&mut rx, at_peak);
                self.break_and_relax(&mut rx);
            }
            if let Some(f) = self.guard.fault.as_mut() {
                let found = match f.kind {
                    FaultKind::NotConverged {
                        iterations,
                        residual,
                        ..
                    } => Some((iterations, Some(residual))),
                    FaultKind::CameLoose { iterations } => Some((iterations, None)),
                    _ => None,
                };
                if let Some((iterations, residual)) = found {
                    f.kind = FaultKind::FatigueFailure {
                        cycles: self.laws.cycles,
                        iterations,
                        residual,
                    };
                }
            }
        }
        self.end_relaxed_step(rx);
        self.clock.step += 1;
    }

    /// One force pass at the state now, bonds held, that widens the fatiguing bonds'
    /// stretch extremes (collective).
    fn record_extremes(&mut self) {
        let pool = Arc::clone(&self.pool);
        self.laws.record_extremes = true;
        pool.install(|| self.force_pass(false));
        self.laws.record_extremes = false;
    }

    /// Puts the model at load level `level` of the peak `rx` keeps: every node displaced
    /// from its reference by `level` times its displacement there (exact for the held
    /// components, a first guess for the free ones), the indenters as far along the
    /// line from where their paths start to where they are at load time `t` [s], and the
    /// loads times `level`.
    fn go_to_level(&mut self, level: f64, rx: &Relax, t: f64) {
        let nd = &mut self.nodes;
        for (i, y) in rx.peak().iter().enumerate() {
            let x = nd.reference[i];
            for d in 0..3 {
                nd.state[i][d] = x[d] + level * (y[d] - x[d]);
            }
        }
        for ind in &mut self.rigid.indenters {
            let (p0, p1) = (ind.position_at(0.0), ind.position_at(t));
            ind.position = [0, 1, 2].map(|c| p0[c] + level * (p1[c] - p0[c]));
        }
        self.timed.level = level;
    }
}

/// The fewest cycles any fatiguing bond of `sim` lasts at its stretch range now, over
/// every rank (∞ where none loses life). Collective.
fn fewest_cycles_to_failure(sim: &mut Simulation) -> f64 {
    let pool = Arc::clone(&sim.pool);
    let Simulation {
        laws,
        bonds,
        pairs,
        chunks,
        ..
    } = sim;
    let mine = pool.install(|| laws.cycles_to_failure(bonds, pairs, chunks));
    sim.laws.error.take(&*sim.ranks.comm);
    comm::min_f64(&*sim.ranks.comm, mine)
}
