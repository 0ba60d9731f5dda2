//! Quasi-static loading by adaptive dynamic relaxation (Kilic & Madenci 2010), over the
//! same force pass as explicit dynamics.
//!
//! Each step of the run is a load step of the load history: the kinematic conditions move
//! their nodes by what their velocities integrate to over the step, the indenters go to
//! where their paths are at its end, and the loads take their amplitudes' values there.
//! Then the model is relaxed to equilibrium: a central-difference iteration in a
//! pseudo-time step h (the bonds' stable step) with a fictitious diagonal density λ_i
//! from each node's bond stiffness and a damping c that follows the lowest mode still
//! moving, from the local Rayleigh quotient of the iteration's own motion,
//!
//! ```text
//! ω² = Σ v·(−ΔF/h) / Σ λ v²        (v the last velocity, ΔF the force density's change
//!                                   over the step h v it made: ΔF ≈ −K h v)
//! c  = 2 ω                          (kept from the last iteration where ω² ≤ 0)
//! v ← ((2 − c h) v + 2 h F/λ) / (2 + c h),  y ← y + h v
//! ```
//!
//! F the force density. Kilic & Madenci weight each component's secant stiffness
//! −ΔF_i/(λ_i h v_i) by the squared displacement u_i² instead. That divides by velocities
//! that vanish, and the loaded nodes' weight made it overdamp a three-point bend
//! (`decks/three-point-bend.peri`): 27 500 iterations into its fifth load step the
//! residual was still 1.1e-5 of the load, where the quotient of the motion reaches 1e-5
//! in about 4 000. On an end-loaded bar the two take as many iterations (164 and 873
//! against 168 and 889); once only the slowest mode moves, both give its frequency.
//!
//! A relaxation has converged when the residual force's norm over the free components,
//! ‖r‖ = (Σ (F V)²)^½, is at most the tolerance times the applied load's: the larger of its
//! norm now (body forces and the rigid bodies' pushes on the free components, the
//! reactions on the held ones, which are large while the model is far from equilibrium)
//! and the largest at an equilibrium so far; or once ‖r‖ is below the floor of what the
//! stored bond lengths resolve at rest ([`RelaxationReport::floor`]). No bond breaks while
//! it relaxes; after convergence one force pass breaks every bond past its threshold, and
//! while any did the model is relaxed again at the same load, so a crack grows
//! quasi-statically. Every sum is exact ([`ExactSum`]), so the iterations, and the state
//! they end in, are the same bits for any thread or rank count.
//!
//! The energy ledger counts the loads' work over a load step as the mean of its two
//! equilibria's forces times the step's displacements (exact for a linear response), and
//! what relaxing after breaks takes out (the fall of the strain and contact energy less
//! the body forces' work meanwhile) as damped. A law with memory (plasticity, damage)
//! sees the iterations as a loading path.
//!
//! The same relaxation serves a schedule's rest between impacts (`rest = relax`): the
//! target's motion is stopped (its kinetic energy counted as damped) and it is relaxed at
//! the loads of that moment, in no simulated time.

use rayon::prelude::*;

use super::force_pass::body_force_at;
use super::guard::{Fault, FaultKind};
use super::{ledger, Simulation};
use crate::checkpoint::{Persist, Reader, Writer};
use crate::forces::laws::Laws;
use crate::input::Relaxation;
use crate::integrate::chunks::Disjoint;
use crate::model::constraints::held_of;
use crate::model::nodes::Nodes;
use crate::parallel::exact_sum::ExactSum;

/// How much stiffer than its bonds a node is taken to be where contact or rigid bodies
/// may push on it (their springs are at most about three times its bonds' stiffness).
const CONTACT_MARGIN: f64 = 4.0;

/// The margin of the fictitious density over the bonds' own stability bound elsewhere.
const BOND_MARGIN: f64 = 1.25;

/// The residual a relaxation need not go below, over the bond forces' norm at rest.
const FLOOR: f64 = 1e-3;

/// Sums per chunk of a relaxation pass.
const SUMS: usize = 4;

/// Iterations between looks for a part come loose: a node farther from where the
/// relaxation started than the model is wide.
const LOOSE_EVERY: u64 = 500;

/// The relaxation's state in a simulation.
pub(crate) struct Relax {
    pub settings: Relaxation,
    /// Whether it is the run's solver (each step a load step), not only its rests.
    pub load_steps: bool,
    /// The pseudo-time step h [s].
    pub h: f64,
    /// The reference configuration's extent over every rank, the diagonal of its
    /// bounding box [m]: no node of a relaxation that converges moves farther.
    extent: f64,
    /// Per owned node: the fictitious density λ_i [kg/m³].
    lambda: Vec<f64>,
    /// Per owned node: F/λ of the last iteration [m/s²].
    last: Vec<[f64; 3]>,
    /// Per owned node: its position and acceleration where the work of the loads was last
    /// counted (the load step's start, then each equilibrium) [m], [m/s²].
    start: Vec<([f64; 3], [f64; 3])>,
    /// Per indenter: the force of the nodes on it where its work was last counted [N].
    indenter_force: Vec<[f64; 3]>,
    /// Per chunk: the exact sums of a pass.
    sums: Vec<[ExactSum; SUMS]>,
    /// The sums' parts, exchanged over the ranks.
    parts: Vec<i64>,
    /// What the relaxations have done so far.
    pub report: RelaxationReport,
    /// With fatigue cycles: per owned node, its position at the peak of the cycle [m],
    /// and the bond laws' state there (per bond end, per node), while the model goes to
    /// the trough and back.
    peak: Vec<[f64; 3]>,
    peak_laws: (Vec<f64>, Vec<f64>),
}

/// What the relaxation solver has done: the figures of a static run.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct RelaxationReport {
    /// Iterations over all load steps.
    pub iterations: u64,
    /// Iterations of the last load step, its relaxations after breaks included.
    pub last_iterations: u64,
    /// The most iterations of any load step.
    pub most_iterations: u64,
    /// Relaxations of the last load step: 1, and one more each time bonds broke.
    pub last_relaxations: u64,
    /// The residual at the last convergence over the applied load it was measured against.
    pub last_residual: f64,
    /// The largest norm of the applied loads at an equilibrium so far [N]: with the norm
    /// now, the reference of the convergence test.
    pub peak_load: f64,
    /// Energy taken out by relaxing again after bonds broke, and by relaxed rests [J].
    pub dissipated: f64,
    /// A thousandth of the norm of the bond forces at the reference state [N]: of what
    /// the stored bond lengths (single precision) leave unbalanced at rest. Round-off in
    /// the bond sums stays below it, so a relaxation has converged once its residual is
    /// below it too (a load step that loads nothing).
    pub floor: f64,
}

impl Relax {
    /// The state of a relaxation with `settings` over `n` owned nodes in `chunks` chunks
    /// and `indenters`, pseudo-time step `h` [s]; with `load_steps` the run's solver, else
    /// only its rests'.
    pub fn new(
        settings: Relaxation,
        h: f64,
        (n, chunks, indenters): (usize, usize, usize),
        load_steps: bool,
    ) -> Self {
        Self {
            load_steps,
            indenter_force: vec![[0.0; 3]; indenters],
            settings,
            h,
            extent: f64::INFINITY,
            lambda: vec![0.0; n],
            last: vec![[0.0; 3]; n],
            start: vec![([0.0; 3], [0.0; 3]); n],
            sums: (0..chunks).map(|_| Default::default()).collect(),
            parts: vec![0; SUMS * ExactSum::PARTS],
            report: RelaxationReport::default(),
            peak: Vec::new(),
            peak_laws: Default::default(),
        }
    }

    /// Room for the peak of fatigue cycles (with `settings.cycles`): `slots` bond-law
    /// state slots and `node_slots` node-state slots.
    pub fn with_room_for_peak(mut self, slots: usize, node_slots: usize) -> Self {
        if self.settings.cycles.is_some() {
            self.peak = vec![[0.0; 3]; self.lambda.len()];
            self.peak_laws = (vec![0.0; slots], vec![0.0; node_slots]);
        }
        self
    }

    /// Keeps the owned nodes' positions and the bond laws' state as the cycle's peak.
    pub fn keep_peak(&mut self, nodes: &Nodes, laws: &Laws) {
        for (p, y) in self.peak.iter_mut().zip(&nodes.state) {
            *p = [y[0], y[1], y[2]];
        }
        self.peak_laws.0.copy_from_slice(&laws.state);
        self.peak_laws.1.copy_from_slice(&laws.node);
    }

    /// Puts the kept peak back: positions and bond-law state.
    pub fn restore_peak(&self, nodes: &mut Nodes, laws: &mut Laws) {
        for (y, p) in nodes.state.iter_mut().zip(&self.peak) {
            y[..3].copy_from_slice(p);
        }
        laws.state.copy_from_slice(&self.peak_laws.0);
        laws.node.copy_from_slice(&self.peak_laws.1);
    }

    /// The owned nodes' positions at the kept peak [m].
    pub fn peak(&self) -> &[[f64; 3]] {
        &self.peak
    }
}

impl Persist for Relax {
    const WHAT: &'static str = "relaxation";
    type Saved = RelaxationReport;

    fn save(&self, w: &mut Writer) {
        let r = &self.report;
        for x in [
            r.iterations,
            r.last_iterations,
            r.most_iterations,
            r.last_relaxations,
        ] {
            w.u64(x);
        }
        w.f64s([r.last_residual, r.peak_load, r.dissipated].into_iter());
    }

    fn read(&self, r: &mut Reader<'_>) -> std::result::Result<RelaxationReport, String> {
        let mut counts = [0; 4];
        let names = [
            "iterations",
            "last iterations",
            "most iterations",
            "relaxations",
        ];
        for (c, what) in counts.iter_mut().zip(names) {
            *c = r.u64(what)?;
        }
        let figures = r.f64s("relaxation figures", Some(3))?;
        if !figures.iter().all(|x| x.is_finite() && *x >= 0.0) {
            return Err("the checkpoint's relaxation figures are not finite: it is damaged".into());
        }
        Ok(RelaxationReport {
            iterations: counts[0],
            last_iterations: counts[1],
            most_iterations: counts[2],
            last_relaxations: counts[3],
            last_residual: figures[0],
            peak_load: figures[1],
            dissipated: figures[2],
            floor: self.report.floor,
        })
    }

    fn install(&mut self, saved: RelaxationReport) {
        self.report = saved;
    }
}

impl Simulation {
    /// The relaxation solver's figures, with a relaxation (`None` in explicit dynamics).
    pub fn relaxation_report(&self) -> Option<RelaxationReport> {
        self.relax.as_ref().map(|r| r.report)
    }

    /// Whether the model is advanced by relaxation (each step a load step).
    pub fn relaxes(&self) -> bool {
        self.relax.as_ref().is_some_and(|r| r.load_steps)
    }

    /// A rest between impacts that relaxes the target ([`crate::RelaxedRest`]): the
    /// nodes' motion stops (its kinetic energy counted as damped, on the free
    /// components; held ones keep their prescribed velocity), then the target is relaxed
    /// to equilibrium, bonds broken and relaxed again as in a load step. No time passes.
    /// Collective.
    pub(super) fn rest_by_relaxing(&mut self, rest: crate::input::RelaxedRest) {
        let Some(mut rx) = self.relax.take() else {
            return;
        };
        rx.settings.tolerance = rest.tolerance;
        rx.settings.max_iterations = rest.max_iterations;
        rx.report.last_iterations = 0;
        rx.report.last_relaxations = 0;
        for i in 0..self.nodes.n_owned {
            let nd = &self.nodes;
            let (v, held) = (nd.velocity[i], held_of(&self.held, nd.constraint[i]));
            let m = nd.density[i] * nd.state[i][3];
            let free = |d: usize| held.is_none_or(|h| !h.mask[d]);
            let ke: f64 = (0..3)
                .filter(|&d| free(d))
                .map(|d| 0.5 * m * v[d] * v[d])
                .sum();
            self.ledger[i][ledger::DAMPED] += ke;
        }
        self.mark_start(&mut rx);
        let [u0] = self.stored_energy_now(&mut rx);
        self.kernel.hold_bonds(true);
        // Fatigue counts the stretches of the impacts, not of the iterations.
        self.laws.record_extremes = false;
        if self.relax(&mut rx) {
            self.count_relaxed_work(&mut rx, u0);
            self.break_and_relax(&mut rx);
        }
        self.laws.record_extremes = true;
        self.kernel.hold_bonds(false);
        rx.report.most_iterations = rx.report.most_iterations.max(rx.report.last_iterations);
        self.relax = Some(rx);
        let nd = &mut self.nodes;
        for i in 0..nd.n_owned {
            let held = held_of(&self.held, nd.constraint[i]);
            nd.velocity[i] = [0, 1, 2].map(|d| match held {
                Some(h) if h.mask[d] => h.velocity[d],
                _ => 0.0,
            });
        }
    }

    /// The relaxation's floor ([`RelaxationReport::floor`]) from the forces now, at the
    /// reference state: all but the loads (collective).
    pub(super) fn set_relaxation_floor(&mut self) {
        let Some(mut rx) = self.relax.take() else {
            return;
        };
        let [f2] = self.sums_over(&mut rx.sums, &mut rx.parts, |s, _, _, i| {
            let nd = &s.nodes;
            let (b, a) = (s.load_density_at(i, false), nd.acceleration[i]);
            let f = [0, 1, 2].map(|d| (nd.density[i] * a[d] - b[d]) * nd.state[i][3]);
            [f[0] * f[0] + f[1] * f[1] + f[2] * f[2]]
        });
        rx.report.floor = FLOOR * f2.sqrt();
        let nd = &self.nodes;
        let mut far = [f64::NEG_INFINITY; 6];
        for x in &nd.reference[..nd.n_owned] {
            for d in 0..3 {
                far[d] = far[d].max(x[d]);
                far[d + 3] = far[d + 3].max(-x[d]);
            }
        }
        self.ranks.comm.max_f64(&mut far);
        let side = |d: usize| (far[d] + far[d + 3]).max(0.0);
        rx.extent = (side(0).powi(2) + side(1).powi(2) + side(2).powi(2)).sqrt();
        self.relax = Some(rx);
    }

    /// Whether some owned node, on any rank, is farther from where the work was last
    /// counted (the relaxation's start) than the model is wide: a part come loose under
    /// a load (collective).
    fn part_came_loose(&self, rx: &Relax) -> bool {
        let nd = &self.nodes;
        let mut most = [0.0f64];
        for (y, (y0, _)) in nd.state.iter().zip(&rx.start) {
            let d2: f64 = (0..3).map(|d| (y[d] - y0[d]).powi(2)).sum();
            most[0] = most[0].max(d2);
        }
        self.ranks.comm.max_f64(&mut most);
        most[0].sqrt() > rx.extent
    }

    /// The step the integration takes [s]: Δt, or in a relaxation its pseudo-time step.
    pub(super) fn integration_step(&self) -> f64 {
        match &self.relax {
            Some(r) if r.load_steps => r.h,
            _ => self.clock.dt,
        }
    }

    /// One load step: the loads moved on to the step's end, relaxed to equilibrium, bonds
    /// broken and relaxed again until none breaks. Stops with a fault if a relaxation does
    /// not converge. Collective.
    pub(super) fn load_step(&mut self) {
        let Some(mut rx) = self.relax.take() else {
            return;
        };
        let (t, dt) = (self.clock.time, self.clock.dt);
        self.prescribe(t, dt);
        for m in &mut self.timed.motions {
            // A load step has no acceleration: the reactions balance the other forces.
            m.acceleration = [0.0; 3];
        }
        self.mark_start(&mut rx);
        for (f, ind) in rx.indenter_force.iter_mut().zip(&mut self.rigid.indenters) {
            *f = ind.force;
            ind.start = ind.position;
            ind.move_to(t + dt);
        }
        self.move_held(dt);
        // The state relaxed is the step's end.
        self.clock.took(dt);
        rx.report.last_iterations = 0;
        rx.report.last_relaxations = 0;
        if self.relax(&mut rx) {
            self.count_load_work(&mut rx);
            self.break_and_relax(&mut rx);
        }
        self.end_relaxed_step(rx);
        if self.guard.fault.is_none() {
            self.follow_schedules();
        }
    }

    /// The end of a step that relaxed (a load step, a block of fatigue cycles): its
    /// iterations into the report's most, `rx` back in place, the owned nodes at rest.
    pub(super) fn end_relaxed_step(&mut self, mut rx: Relax) {
        rx.report.most_iterations = rx.report.most_iterations.max(rx.report.last_iterations);
        self.relax = Some(rx);
        let n = self.nodes.n_owned;
        self.nodes.velocity[..n]
            .iter_mut()
            .for_each(|v| *v = [0.0; 3]);
    }

    /// Moves the held components of the owned nodes by what their prescribed velocities
    /// integrate to over the load step `dt` [s].
    fn move_held(&mut self, dt: f64) {
        let nd = &mut self.nodes;
        for i in 0..nd.n_owned {
            if let Some(h) = held_of(&self.held, nd.constraint[i]) {
                for k in (0..3).filter(|&k| h.mask[k]) {
                    nd.state[i][k] += dt * h.velocity[k];
                }
            }
        }
    }

    /// Keeps each owned node's position and acceleration: where the loads' work is
    /// counted from.
    pub(super) fn mark_start(&self, rx: &mut Relax) {
        let nd = &self.nodes;
        for (i, s) in rx.start.iter_mut().enumerate() {
            let y = nd.state[i];
            *s = ([y[0], y[1], y[2]], nd.acceleration[i]);
        }
    }

    /// Node `i`'s body-force density [N/m³] at the load step's start (`end` false) or
    /// end: the constant loads and the varying ones times their factors.
    fn load_density_at(&self, i: usize, end: bool) -> [f64; 3] {
        let nd = &self.nodes;
        let load = (nd.load_amplitude[i], nd.load_density[i]);
        let (at_end, at_start) = body_force_at(
            nd.body_force[i],
            load,
            &self.timed.factors,
            self.timed.level,
        );
        if end {
            at_end
        } else {
            at_start
        }
    }

    /// The loads' work from the marked start to the equilibrium reached, into the ledger:
    /// on each component the mean of the two ends' forces times the displacement (the
    /// reactions on held components, the body forces on all, the indenters' pushes). The
    /// first load step starts from the unloaded reference: its loads rise from nothing
    /// over it, as quasi-static loading means, so a load there from the start does half
    /// the work it would at once.
    fn count_load_work(&mut self, rx: &mut Relax) {
        let first = self.clock.step == 1;
        for i in 0..self.nodes.n_owned {
            let b0 = match first {
                true => [0.0; 3],
                false => self.load_density_at(i, false),
            };
            let b1 = self.load_density_at(i, true);
            let nd = &self.nodes;
            let ((y0, a0), y1, a1) = (rx.start[i], nd.state[i], nd.acceleration[i]);
            let (vol, held) = (y1[3], held_of(&self.held, nd.constraint[i]));
            let m = nd.density[i] * vol;
            let l = &mut self.ledger[i];
            for d in 0..3 {
                let moved = y1[d] - y0[d];
                if held.is_some_and(|h| h.mask[d]) {
                    l[ledger::HELD] -= 0.5 * m * (a0[d] + a1[d]) * moved;
                }
                l[ledger::BODY] += vol * 0.5 * (b0[d] + b1[d]) * moved;
            }
        }
        for (f, ind) in rx.indenter_force.iter_mut().zip(&self.rigid.indenters) {
            let moved = [0, 1, 2].map(|c| ind.position[c] - ind.start[c]);
            self.rigid_work -= (0..3)
                .map(|c| 0.5 * (f[c] + ind.force[c]) * moved[c])
                .sum::<f64>();
            *f = ind.force;
        }
        self.mark_start(rx);
    }

    /// Breaks the bonds past their thresholds at the equilibrium reached, and relaxes
    /// again at the same load while any did. What relaxing takes out (the fall of the
    /// strain and contact energy less the body forces' work meanwhile) is counted as
    /// dissipated.
    pub(super) fn break_and_relax(&mut self, rx: &mut Relax) {
        let pool = std::sync::Arc::clone(&self.pool);
        loop {
            let before = self.broken_ends();
            self.kernel.hold_bonds(false);
            pool.install(|| self.force_pass(false));
            self.kernel.hold_bonds(true);
            if self.guard.fault.is_some() || self.broken_ends() == before {
                return;
            }
            let [u0] = self.stored_energy_now(rx);
            if !self.relax(rx) {
                return;
            }
            self.count_relaxed_work(rx, u0);
        }
    }

    /// After a relaxation at a fixed load from a state that stored `u0` [J]: the body
    /// forces' work meanwhile into the ledger, and what relaxing took out (the fall of
    /// the stored energy less that work) counted as dissipated; the work is counted from
    /// here on (collective).
    pub(super) fn count_relaxed_work(&mut self, rx: &mut Relax, u0: f64) {
        let start = &rx.start;
        let [u1, work] = self.sums_over(&mut rx.sums, &mut rx.parts, |s, c, li, i| {
            [s.stored_energy(c, li, i), s.body_work(i, start[i].0)]
        });
        for i in 0..self.nodes.n_owned {
            self.ledger[i][ledger::BODY] += self.body_work(i, rx.start[i].0);
        }
        rx.report.dissipated += u0 - u1 + work;
        self.mark_start(rx);
    }

    /// The work [J] of node `i`'s body force at the load step's end since it was at `y0` [m].
    fn body_work(&self, i: usize, y0: [f64; 3]) -> f64 {
        let (b, y) = (self.load_density_at(i, true), self.nodes.state[i]);
        (0..3).map(|d| b[d] * (y[d] - y0[d])).sum::<f64>() * y[3]
    }

    /// The energy [J] the model stores now, strain and contact, over every rank, summed
    /// exactly in `rx`'s accumulators (collective).
    pub(super) fn stored_energy_now(&self, rx: &mut Relax) -> [f64; 1] {
        self.sums_over(&mut rx.sums, &mut rx.parts, |s, c, li, i| {
            [s.stored_energy(c, li, i)]
        })
    }

    /// The energy [J] node `i` (the `li`-th of chunk `c`) stores: strain and contact.
    fn stored_energy(&self, c: usize, li: usize, i: usize) -> f64 {
        self.strain_energy_density(i) * self.nodes.state[i][3] + self.contact_energy_of(c, li, i)
    }

    /// Broken bond ends over every rank (collective).
    fn broken_ends(&self) -> u64 {
        let n = self.nodes.n_owned;
        let ends = &self.bonds.weight[..self.bonds.offsets[n] as usize];
        let mine = self
            .pool
            .install(|| ends.par_iter().filter(|&&w| w == 0).count());
        crate::parallel::comm::sum_u64(&*self.ranks.comm, mine as u64)
    }

    /// Exact sums over the owned nodes and every rank of `f(sim, chunk, index in the
    /// chunk, node)`, in the chunks'
    /// accumulators `sums` with `parts` to exchange them (collective; allocates nothing).
    fn sums_over<const K: usize>(
        &self,
        sums: &mut [[ExactSum; SUMS]],
        parts: &mut [i64],
        f: impl Fn(&Simulation, usize, usize, usize) -> [f64; K] + Sync,
    ) -> [f64; K] {
        const { assert!(K <= SUMS) };
        let chunks = &self.chunks;
        self.pool.install(|| {
            sums.par_iter_mut()
                .zip(chunks)
                .enumerate()
                .for_each(|(c, (acc, r))| {
                    acc.iter_mut().for_each(ExactSum::clear);
                    for (li, i) in r.clone().enumerate() {
                        let v = f(self, c, li, i);
                        for k in 0..K {
                            acc[k].add(v[k]);
                        }
                    }
                });
        });
        let n = ExactSum::PARTS;
        for k in 0..K {
            let mut total = ExactSum::new();
            for s in sums.iter().filter(|s| s[k].touched()) {
                total.merge(&s[k]);
            }
            total.export(&mut parts[k * n..(k + 1) * n]);
        }
        self.ranks.comm.sum_i64(&mut parts[..K * n]);
        std::array::from_fn(|k| ExactSum::import(&parts[k * n..(k + 1) * n]).value())
    }

    /// Relaxes the model to equilibrium at the loads now, bonds held. False, with a
    /// fault, when it does not converge in the iterations allowed or the state stops
    /// being finite. Collective.
    pub(super) fn relax(&mut self, rx: &mut Relax) -> bool {
        rx.report.last_relaxations += 1;
        self.weigh_nodes(rx);
        let n = self.nodes.n_owned;
        self.nodes.velocity[..n]
            .iter_mut()
            .for_each(|v| *v = [0.0; 3]);
        let pool = std::sync::Arc::clone(&self.pool);
        let (tol, most, h) = (rx.settings.tolerance, rx.settings.max_iterations, rx.h);
        let (mut ratio, mut c) = (f64::NAN, 0.0);
        for it in 0..most {
            pool.install(|| self.force_pass(false));
            if self.guard.fault.is_some() {
                return false;
            }
            let [r2, f2, num, den] = self.iteration_sums(rx);
            rx.report.iterations += 1;
            rx.report.last_iterations += 1;
            let (r, f) = (r2.sqrt(), f2.sqrt());
            if !(r.is_finite() && f.is_finite()) {
                self.stop_relaxation(FaultKind::NonFinite);
                return false;
            }
            // Against the applied load now (large while the model is far from
            // equilibrium, as its reactions are) or the largest at an equilibrium so far.
            let reference = f.max(rx.report.peak_load);
            ratio = if reference > 0.0 { r / reference } else { 0.0 };
            if ratio <= tol || r <= rx.report.floor {
                rx.report.last_residual = ratio;
                rx.report.peak_load = reference;
                return true;
            }
            if (it + 1) % LOOSE_EVERY == 0 && self.part_came_loose(rx) {
                self.stop_relaxation(FaultKind::CameLoose { iterations: it + 1 });
                return false;
            }
            // Where the quotient is not positive (a contact opening, a mode turning) the
            // damping stays what it was.
            if it > 0 && den > 0.0 && num > 0.0 {
                c = (2.0 * (num / den).sqrt()).min(1.9 / h);
            }
            self.relax_update(rx, c, it == 0);
        }
        self.stop_relaxation(FaultKind::NotConverged {
            iterations: most,
            residual: ratio,
            tolerance: tol,
        });
        false
    }

    /// Each owned node's fictitious density from its live bonds' stiffness K_i:
    /// λ_i = ½ h² K_i × margin, which keeps the iteration stable at h with the margin to
    /// spare (more where contact or rigid bodies may push); ρ_i for a node without bonds.
    fn weigh_nodes(&self, rx: &mut Relax) {
        let touchy = self.contact.is_some() || self.rigid.any();
        let margin = if touchy { CONTACT_MARGIN } else { BOND_MARGIN };
        let h = rx.h;
        let lambda = Disjoint::new(&mut rx.lambda);
        self.pool.install(|| {
            self.chunks.par_iter().for_each(|r| {
                // SAFETY: chunks are disjoint node ranges, one task each.
                let l = unsafe { lambda.slice(r.clone()) };
                for (li, i) in r.clone().enumerate() {
                    let k = self.node_stiffness(i);
                    l[li] = if k > 0.0 {
                        0.5 * h * h * k * margin
                    } else {
                        self.nodes.density[i]
                    };
                }
            });
        });
    }

    /// An iteration's sums over the free components: the residual's square norm (Σ (F V)²
    /// [N²]), the applied loads' (body forces and rigid pushes on free components,
    /// reactions on held ones), and the Rayleigh quotient's v·K v = −v·ΔF/h and v·Λ v,
    /// v the last velocity and ΔF the force density's change over the step it made.
    fn iteration_sums(&self, rx: &mut Relax) -> [f64; SUMS] {
        let (h, lambda, last) = (rx.h, &rx.lambda, &rx.last);
        let any_rigid = self.rigid.any();
        let rigid = &self.rigid;
        self.sums_over(&mut rx.sums, &mut rx.parts, |s, _, _, i| {
            let nd = &s.nodes;
            let (y, a, v) = (nd.state[i], nd.acceleration[i], nd.velocity[i]);
            let (rho, vol) = (nd.density[i], y[3]);
            let held = held_of(&s.held, nd.constraint[i]);
            let b = s.load_density_at(i, true);
            let mut push = [0.0; 3];
            if any_rigid {
                let all = (rigid.impactors.iter().map(|r| r.push(y)))
                    .chain(rigid.supports.iter().map(|r| r.push(y)))
                    .chain(rigid.indenters.iter().map(|r| r.push(y)));
                for p in all {
                    (0..3).for_each(|d| push[d] += p[d]);
                }
            }
            let [mut r2, mut f2, mut num, mut den] = [0.0; 4];
            for d in 0..3 {
                let force = rho * a[d];
                if held.is_some_and(|h| h.mask[d]) {
                    f2 += (force * vol) * (force * vol);
                    continue;
                }
                r2 += (force * vol) * (force * vol);
                let applied = b[d] * vol + push[d];
                f2 += applied * applied;
                num -= v[d] * (force - lambda[i] * last[i][d]) / h;
                den += lambda[i] * v[d] * v[d];
            }
            [r2, f2, num, den]
        })
    }

    /// The iteration's update of the owned nodes' free components with damping `c`
    /// [1/s]: velocity (from rest on the `first` iteration, a half step) and position;
    /// held components keep still.
    fn relax_update(&mut self, rx: &mut Relax, c: f64, first: bool) {
        let (h, lambda) = (rx.h, &rx.lambda);
        let (held, chunks) = (&self.held, &self.chunks);
        let nd = &mut self.nodes;
        let (st, ve, last) = (
            Disjoint::new(&mut nd.state),
            Disjoint::new(&mut nd.velocity),
            Disjoint::new(&mut rx.last),
        );
        let (acc, con, rho) = (&nd.acceleration, &nd.constraint, &nd.density);
        let (keep, gain) = ((2.0 - c * h) / (2.0 + c * h), 2.0 * h / (2.0 + c * h));
        self.pool.install(|| {
            chunks.par_iter().for_each(|r| {
                // SAFETY: chunks are disjoint node ranges, one task each.
                let (st, ve, last) = unsafe {
                    (
                        st.slice(r.clone()),
                        ve.slice(r.clone()),
                        last.slice(r.clone()),
                    )
                };
                for (li, i) in r.clone().enumerate() {
                    let h_of = held_of(held, con[i]);
                    for d in 0..3 {
                        if h_of.is_some_and(|hd| hd.mask[d]) {
                            ve[li][d] = 0.0;
                            continue;
                        }
                        let fl = rho[i] * acc[i][d] / lambda[i];
                        ve[li][d] = if first {
                            0.5 * h * fl
                        } else {
                            keep * ve[li][d] + gain * fl
                        };
                        last[li][d] = fl;
                        st[li][d] += h * ve[li][d];
                    }
                }
            });
        });
    }

    /// Stops the run at this load step with the fault `kind` (collective: every rank has
    /// the same sums).
    fn stop_relaxation(&mut self, kind: FaultKind) {
        if self.guard.fault.is_some() {
            return;
        }
        self.guard.fault = Some(Fault {
            step: self.clock.step,
            time: self.clock.time,
            kind,
            node: None,
            dt_ratio: 0.0,
        });
    }
}
