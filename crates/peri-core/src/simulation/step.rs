//! One time step, stage by stage: half kick and drift of the impactors, the indenters
//! moved along their paths, half kick and drift of the nodes (velocity Verlet, seed eq.
//! 16; near a rigid body in contact substeps), the force pass at the new positions with
//! the second half kick, the impactors' second half kick, then the schedules (impacts
//! ended, recorded, impactors put back).

use std::sync::Arc;

use rayon::prelude::*;

use super::Simulation;
use crate::bodies::schedule::ImpactRecord;
use crate::bodies::substeps::Sweep;
use crate::integrate::chunks::Disjoint;
use crate::integrate::velocity_verlet;
use crate::model::nodes::Nodes;
use crate::parallel::comm;

impl Simulation {
    /// Advances `steps` steps, fewer when a bond law fails ([`Self::law_error`]), the
    /// state is no longer physics ([`Self::fault`]) or the scenario stops after its
    /// impacts and they are done ([`Self::stopped_after_impacts`]).
    pub fn run(&mut self, steps: u64) {
        self.run_until(steps, |_, _| false);
    }

    /// As [`Self::run`], and also stopping before a step when `stop(time [s], Δt [s])`
    /// holds: with a step that follows the contacts ([`Self::adaptive_dt`]) a time is
    /// met this way, not by counting steps.
    pub fn run_until(&mut self, steps: u64, stop: impl Fn(f64, f64) -> bool + Send + Sync) {
        let pool = Arc::clone(&self.pool);
        pool.install(|| {
            for _ in 0..steps {
                if self.laws.error.first.is_some()
                    || self.guard.fault.is_some()
                    || self.stopped_after_impacts()
                    || stop(self.clock.time, self.clock.dt)
                {
                    break;
                }
                self.advance();
            }
        });
    }

    /// Advances one step.
    pub fn step(&mut self) {
        self.run(1);
    }

    /// Recomputes accelerations after positions or velocities were edited from outside
    /// (through [`Simulation::nodes_mut`]); bonds past their threshold break. Before the
    /// first step the energy now is the initial energy of the balance
    /// ([`crate::Observables::energy_residual`]); an edit after it is outside the balance.
    /// Collective.
    pub fn refresh(&mut self) {
        let pool = Arc::clone(&self.pool);
        pool.install(|| self.force_pass(false));
        if self.clock.step == 0 {
            self.initial_energy = self.observables().total_energy();
        }
    }

    /// One velocity-Verlet step: kick-drift, forces, kick (nodes and impactors alike);
    /// nodes at a rigid body take its push in substeps ([`crate::bodies::substeps`]).
    fn advance(&mut self) {
        if self.cycling() {
            return self.cycle_block();
        }
        if self.relaxes() {
            return self.load_step();
        }
        let dt = self.clock.dt;
        self.prescribe(self.clock.time, dt);
        for rb in &mut self.rigid.impactors {
            rb.start = rb.position;
            for c in 0..3 {
                rb.velocity[c] += 0.5 * dt * rb.acceleration[c];
                rb.position[c] += dt * rb.velocity[c];
            }
        }
        for ind in &mut self.rigid.indenters {
            ind.start = ind.position;
            ind.move_to(self.clock.time + dt);
            ind.impulse = ind.force.map(|f| 0.5 * dt * f);
        }
        let Nodes {
            state,
            velocity,
            acceleration,
            constraint,
            density,
            ..
        } = &mut self.nodes;
        let (st, ve) = (Disjoint::new(state), Disjoint::new(velocity));
        let inner = Disjoint::new(&mut self.rigid.chunk_inner);
        let (acc, con, held, rho) = (&*acceleration, &*constraint, &self.held, &*density);
        let substeps = Disjoint::new(&mut self.substeps);
        let rigid = &self.rigid;
        let sweep = Sweep {
            impactors: &rigid.impactors,
            supports: &rigid.supports,
            indenters: &rigid.indenters,
            t0: self.clock.time,
        };
        let (nr, substepping) = (rigid.reacting(), rigid.any() && rigid.substeps);
        self.chunks.par_iter().enumerate().for_each(|(c, r)| {
            // SAFETY: chunks are disjoint node ranges, one task each; chunk c alone
            // writes its sums c·nr..(c+1)·nr.
            let (st, ve, sub, inner) = unsafe {
                (
                    st.slice(r.clone()),
                    ve.slice(r.clone()),
                    substeps.slice(r.clone()),
                    inner.slice(c * nr..(c + 1) * nr),
                )
            };
            let acc = &acc[r.clone()];
            if substepping {
                for (li, i) in r.clone().enumerate() {
                    sub[li] = match con[i] {
                        0 => sweep.substeps(dt, st[li], ve[li], acc[li], rho[i]),
                        _ => 1,
                    };
                }
            }
            velocity_verlet::kick_drift(dt, st, ve, acc, &con[r.clone()], held, sub);
            for x in inner.iter_mut().flatten() {
                if x.touched() {
                    x.clear();
                }
            }
            for (li, &n) in sub.iter().enumerate().filter(|s| *s.1 > 1) {
                let (y, v) = (&mut st[li], &mut ve[li]);
                sweep.drift(dt, n, (y, v), acc[li], rho[r.start + li], inner);
            }
        });
        self.force_pass(true);
        // The indenters' work on the nodes [J]: minus their reaction's mean over the step
        // along its move; the same on every rank (the reactions are summed over them).
        let t = self.clock.time;
        for ind in &mut self.rigid.indenters {
            (0..3).for_each(|c| ind.impulse[c] += 0.5 * dt * ind.closing[c]);
            let moved = ind.displacement(t, t + dt);
            self.rigid_work -= (0..3).map(|c| ind.impulse[c] * moved[c]).sum::<f64>() / dt;
        }
        for rb in &mut self.rigid.impactors {
            for c in 0..3 {
                rb.velocity[c] += 0.5 * dt * rb.closing[c];
            }
        }
        self.clock.took(dt);
        self.follow_schedules();
    }

    /// The prescribed velocities and load factors of the step from `t` over `dt` [s]: a
    /// held velocity moves its nodes by what its amplitude integrates to over the step,
    /// and the loads take their factors at its end. Constant ones are left as they are.
    pub(super) fn prescribe(&mut self, t: f64, dt: f64) {
        for (h, m) in self.held.iter_mut().zip(&mut self.timed.motions) {
            if m.amplitude.is_constant() {
                continue;
            }
            let f = m.amplitude.mean(t, t + dt);
            m.before = h.velocity;
            h.velocity = m.velocity.map(|v| v * f);
            m.acceleration = [0, 1, 2].map(|c| (h.velocity[c] - m.before[c]) / dt);
        }
        for (f, a) in self.timed.factors.iter_mut().zip(&self.timed.amplitudes) {
            *f = [f[1], a.at(t + dt)];
        }
    }

    /// Ends impacts that are over (each ending a fatigue cycle), records them, puts
    /// repeating impactors back, and relaxes the target where a schedule's rest does.
    /// (Recording sums the target's damage, which allocates: once per impact, not per step.)
    pub(super) fn follow_schedules(&mut self) {
        for k in 0..self.rigid.trackers.len() {
            let t = &mut self.rigid.trackers[k];
            let i = t.impactor;
            let before = self.rigid.impactors[i].kinetic_energy();
            let ended = t.update(&mut self.rigid.impactors[i], self.clock.time);
            if t.placed {
                // Put back for another impact: the energy it is given, less what it took
                // away, is work done on the model.
                let after = self.rigid.impactors[i].kinetic_energy();
                self.rigid_work += after - before;
                if let Some(dir) = t.approach() {
                    self.clear_impactor(i, dir);
                }
            }
            let Some(e) = ended else {
                continue;
            };
            // Each impact is one load cycle for fatigue; its record counts what broke.
            self.end_cycle();
            let o = self.observables();
            self.rigid.records.push(ImpactRecord {
                impactor: i,
                index: self.rigid.trackers[k].done,
                start_time: e.start_time,
                end_time: self.clock.time,
                exit_time: e.exit_time,
                outcome: e.outcome,
                residual_velocity: e.residual_velocity,
                peak_force: e.peak_force,
                peak_acceleration: e.peak_acceleration,
                rebound_speed: e.rebound_speed,
                energy_lost: e.energy_lost,
                broken_bond_ends: o.broken_bond_ends,
                mean_damage: o.mean_damage,
                max_damage: o.max_damage,
            });
            if let Some(rest) = self.rigid.trackers[k].relaxed_rest() {
                self.rest_by_relaxing(rest);
            }
        }
    }

    /// Moves impactor `i` back against its approach `dir` until no node is inside it. An
    /// impactor put back at its start must not land in material that has come there
    /// since (debris, a bulge): the penalty spring would launch both with its energy.
    /// (A sequential scan of the nodes, only on the steps an impactor is placed.)
    fn clear_impactor(&mut self, i: usize, dir: [f64; 3]) {
        let n = self.nodes.n_owned;
        for _ in 0..100 {
            let rb = &self.rigid.impactors[i];
            let deepest = self.nodes.state[..n]
                .iter()
                .filter_map(|&y| rb.penetration(y))
                .fold(0.0, |d: f64, p| d.max(p.0));
            let deepest = comm::max_f64(&*self.ranks.comm, deepest);
            if deepest <= 0.0 {
                return;
            }
            let rb = &mut self.rigid.impactors[i];
            for c in 0..3 {
                rb.position[c] -= 1.001 * deepest * dir[c];
            }
        }
    }
}
