//! Checkpoints: the evolving state as bytes (see `checkpoint`), each component through its
//! [`Persist`] implementation, the owner's own arrays here. Everything is read and checked
//! before anything is installed, so a damaged or foreign checkpoint changes nothing.

use super::Simulation;
use crate::bodies::schedule::ImpactRecord;
use crate::checkpoint::{Persist, Reader, Writer};
use crate::parallel::comm;

/// What the owner reads of its own arrays before installing them.
struct NodeState {
    state: Vec<f64>,
    velocity: Vec<f64>,
    acceleration: Vec<f64>,
    s_min: Vec<f64>,
    weight: Vec<u16>,
}

/// The clock section as saved: time [s], step, load cycles, base Δt [s], the current
/// Δt and the least and largest taken [s], and the first break's time [s] (−1 if none).
struct SavedClock {
    time: f64,
    step: u64,
    cycles: u64,
    base_dt: f64,
    steps: Vec<f64>,
    first_break: f64,
}

fn read_clock(r: &mut Reader<'_>) -> std::result::Result<SavedClock, String> {
    Ok(SavedClock {
        time: r.f64("time")?,
        step: r.u64("step")?,
        cycles: r.u64("cycles")?,
        base_dt: r.f64("time step")?,
        steps: r.f64s("time steps", Some(3))?,
        first_break: r.f64("first break time")?,
    })
}

/// What a saved state holds, checked ([`Simulation::inspect_state`]).
#[derive(Debug, Clone, PartialEq)]
pub struct StateInfo {
    /// Simulated time [s].
    pub time: f64,
    /// Steps taken.
    pub step: u64,
    /// The time step of the next step [s].
    pub dt: f64,
    /// Its sections, in order, each of which passed its checksum.
    pub sections: Vec<crate::Section>,
}

impl Simulation {
    /// Checks every section of a state written by [`Simulation::save_state`] and reads
    /// its clock, without a model to restore it into: for inspecting checkpoints.
    pub fn inspect_state(bytes: &[u8]) -> std::result::Result<StateInfo, String> {
        let mut r = Reader::new(bytes)?;
        let sections = r.sections.clone();
        let c = r.section("clock", read_clock)?;
        Ok(StateInfo {
            time: c.time,
            step: c.step,
            dt: c.steps[0],
            sections,
        })
    }

    /// The evolving state as bytes, to continue later with [`Simulation::restore_state`]
    /// on a simulation built from the same scenario (see `checkpoint`). Refused after a
    /// failure, which cannot be continued.
    pub fn save_state(&self) -> std::result::Result<Vec<u8>, String> {
        if let Some(f) = &self.laws.error.first {
            return Err(format!(
                "the run has failed ({f}); there is nothing to continue"
            ));
        }
        let mut w = Writer::new();
        let c = &self.clock;
        w.section("clock", |w| {
            w.f64(c.time);
            w.u64(c.step);
            w.u64(self.laws.cycles);
            w.f64(c.base_dt);
            // The step now (an adaptive one follows the contacts) and the range taken.
            w.f64s([c.dt, c.dt_taken.0, c.dt_taken.1].into_iter());
            w.f64(self.first_break.unwrap_or(-1.0));
        });
        // The contact ghosts this rank sends, so that a restart holds the same ones.
        w.section("contact ghosts", |w| {
            let ranks = self.ranks.comm.size();
            w.u64(ranks as u64);
            for l in self.ranks.halo.contact_lists(ranks) {
                w.u32s(&l);
            }
        });
        let nd = &self.nodes;
        w.section("nodes", |w| {
            w.f64s(nd.state.as_flattened().iter().copied());
            w.f64s(nd.velocity.as_flattened().iter().copied());
            w.f64s(nd.acceleration.as_flattened().iter().copied());
            w.f64s(nd.s_min.iter().copied());
            w.u16s(&self.bonds.weight);
            w.u8s(&self.broke.iter().map(|&b| b as u8).collect::<Vec<_>>());
        });
        w.section("energy ledger", |w| {
            w.f64s(self.ledger.as_flattened().iter().copied());
            w.f64(self.rigid_work);
        });
        w.section("bond laws", |w| self.laws.save(w));
        w.section("contact lists", |w| match &self.contact {
            Some(c) => {
                w.u64(1);
                c.save(w);
            }
            None => w.u64(0),
        });
        w.section("rigid bodies", |w| {
            self.rigid.impactors.save(w);
            self.rigid.indenters.save(w);
            self.rigid.trackers.save(w);
            w.u64(self.rigid.records.len() as u64);
            for r in &self.rigid.records {
                r.save(w);
            }
        });
        if let Some(rx) = &self.relax {
            w.section("relaxation", |w| rx.save(w));
        }
        Ok(w.bytes)
    }

    /// Continues from `bytes` written by [`Simulation::save_state`] for the same
    /// scenario: stepping on then gives the same bits as the run that wrote it.
    pub fn restore_state(&mut self, bytes: &[u8]) -> std::result::Result<(), String> {
        let mut r = Reader::new(bytes)?;
        let SavedClock {
            time,
            step,
            cycles,
            base_dt: dt,
            steps,
            first_break,
        } = r.section("clock", read_clock)?;
        if !(steps[0] > 0.0 && steps[0] <= self.clock.base_dt) {
            return Err(format!(
                "the checkpoint's time step {:e} s is not in (0, {:e}] s: it is damaged",
                steps[0], self.clock.base_dt
            ));
        }
        let lists = r.section("contact ghosts", |r| self.read_contact_ghosts(r, dt));
        // Installing ghosts is collective: every rank must get this far.
        let lists = comm::agree(&*self.ranks.comm, lists)?;
        if self.ranks.comm.size() > 1 {
            self.install_contact_ghosts(&lists);
        }
        let (nodes, broke) = r.section("nodes", |r| {
            Ok((
                self.read_nodes(r)?,
                r.u8s("break flags", Some(self.broke.len()))?,
            ))
        })?;
        let (ledger, rigid_work) = r.section("energy ledger", |r| {
            let ledger = r.f64s("energy ledger", Some(4 * self.ledger.len()))?;
            let rigid_work = r.f64("rigid bodies' work")?;
            if !(ledger.iter().all(|x| x.is_finite()) && rigid_work.is_finite()) {
                return Err("the checkpoint's energy ledger holds values that are not finite: it is damaged".to_owned());
            }
            Ok((ledger, rigid_work))
        })?;
        let laws = r.section("bond laws", |r| self.laws.read(r))?;
        let contact = r.section("contact lists", |r| {
            let has_contact = r.u64("contact")? == 1;
            if has_contact != self.contact.is_some() {
                return Err("the checkpoint and this model differ in contact: another deck".into());
            }
            let saved = self.contact.as_ref().map(|c| c.read(r)).transpose()?;
            if let (Some(c), Some(saved)) = (&self.contact, &saved) {
                c.fits(saved, self.nodes.len(), &self.chunks, |i| {
                    self.bonds.range(i).len()
                })?;
            }
            Ok(saved)
        })?;
        let (impactors, indenters, trackers, records) = r.section("rigid bodies", |r| {
            Ok((
                self.rigid.impactors.read(r)?,
                self.rigid.indenters.read(r)?,
                self.rigid.trackers.read(r)?,
                (0..r.u64(ImpactRecord::WHAT)?)
                    .map(|_| ImpactRecord::default().read(r))
                    .collect::<Result<Vec<_>, _>>()?,
            ))
        })?;
        let relaxation = match &self.relax {
            Some(rx) => Some(r.section("relaxation", |r| rx.read(r))?),
            None => None,
        };
        r.finish()?;
        self.fits(&nodes, &records)?;
        // Everything read and checked: now change the model.
        self.install_nodes(nodes);
        self.ledger.as_flattened_mut().copy_from_slice(&ledger);
        self.rigid_work = rigid_work;
        self.refresh_bond_stiffness();
        self.laws.install(laws);
        self.broke = broke.into_iter().map(|b| b != 0).collect();
        self.first_break = (first_break >= 0.0).then_some(first_break);
        if let (Some(c), Some(saved)) = (&mut self.contact, contact) {
            c.install(saved);
        }
        self.rigid.impactors.install(impactors);
        self.rigid.indenters.install(indenters);
        self.rigid.trackers.install(trackers);
        self.rigid.records = records;
        if let (Some(rx), Some(saved)) = (&mut self.relax, relaxation) {
            rx.install(saved);
        }
        self.clock.time = time;
        self.clock.step = step;
        self.clock.dt = steps[0];
        self.clock.dt_taken = (steps[1], steps[2]);
        self.laws.cycles = cycles;
        self.resume_prescribed();
        let max_s_min = self.nodes.s_min[..self.nodes.n_owned]
            .iter()
            .cloned()
            .fold(f64::NEG_INFINITY, f64::max);
        self.kernel
            .set_bounds(comm::max_f64(&*self.ranks.comm, max_s_min));
        // θ of the restored state for output before the next step, which finds it anew
        // (not collective: a rank may have refused the checkpoint above, so other ranks'
        // ghosts keep theirs until then).
        let pool = std::sync::Arc::clone(&self.pool);
        pool.install(|| self.lps_pass(false));
        Ok(())
    }

    /// The prescribed velocities and load factors at the restored time. A velocity held
    /// with an amplitude is the one its nodes have (the drift's, which follows from the
    /// steps taken, not from the time alone); a load's factor follows from the time.
    fn resume_prescribed(&mut self) {
        let t = self.load_time();
        for (f, a) in self.timed.factors.iter_mut().zip(&self.timed.amplitudes) {
            *f = [a.at(t); 2];
        }
        let nd = &self.nodes;
        for (c, (h, m)) in self
            .held
            .iter_mut()
            .zip(&mut self.timed.motions)
            .enumerate()
        {
            if m.amplitude.is_constant() {
                continue;
            }
            let tag = (c + 1) as u8;
            let node = nd.constraint[..nd.n_owned].iter().position(|&k| k == tag);
            h.velocity = match node {
                Some(i) => [0, 1, 2].map(|k| if h.mask[k] { nd.velocity[i][k] } else { 0.0 }),
                // No node of it here: nothing on this rank uses it.
                None => m.velocity.map(|v| v * m.amplitude.at(t)),
            };
            m.before = h.velocity;
            m.acceleration = [0.0; 3];
        }
    }

    /// The contact ghosts each rank sent when the checkpoint was written, after checking
    /// that it was written for this time step and rank count.
    fn read_contact_ghosts(
        &self,
        r: &mut Reader<'_>,
        dt: f64,
    ) -> std::result::Result<Vec<Vec<u32>>, String> {
        if dt.to_bits() != self.clock.base_dt.to_bits() {
            return Err(format!(
                "the checkpoint's time step {dt:e} s differs from this model's {:e} s: it was written for another deck or resolution",
                self.clock.base_dt
            ));
        }
        let ranks = self.ranks.comm.size();
        let written_by = r.u64("ranks")? as usize;
        if written_by != ranks {
            return Err(format!(
                "the checkpoint was written by a run on {written_by} ranks, this one has {ranks}: resume on {written_by} (mpirun -np {written_by})"
            ));
        }
        let lists = (0..ranks)
            .map(|_| r.u32s("contact ghosts"))
            .collect::<std::result::Result<Vec<_>, _>>()?;
        let n = self.nodes.n_owned as u32;
        if lists.iter().flatten().any(|&i| i >= n) {
            return Err("the checkpoint's contact ghosts do not fit this model".into());
        }
        Ok(lists)
    }

    /// Whether what was read can be this model's state: node values finite (a state
    /// with NaN in it was never written by a run, which stops on one), impact records of
    /// impactors that exist. The checksums catch damage; this catches a state whose
    /// checksums were made right again, or a writer's bug, before it is installed.
    fn fits(&self, nodes: &NodeState, records: &[ImpactRecord]) -> std::result::Result<(), String> {
        let finite = |v: &[f64]| v.iter().all(|x| x.is_finite());
        if !(finite(&nodes.state) && finite(&nodes.velocity) && finite(&nodes.acceleration))
            || nodes.s_min.iter().any(|s| s.is_nan())
        {
            return Err(
                "the checkpoint's node state holds values that are not finite: it is damaged"
                    .into(),
            );
        }
        let n = self.rigid.impactors.len();
        if records.iter().any(|r| r.impactor >= n) {
            return Err("the checkpoint's impact records name an impactor this model does not have: it was written for another deck".into());
        }
        Ok(())
    }

    fn read_nodes(&self, r: &mut Reader<'_>) -> std::result::Result<NodeState, String> {
        let n = self.nodes.len();
        Ok(NodeState {
            state: r.f64s("node positions", Some(4 * n))?,
            velocity: r.f64s("node velocities", Some(3 * n))?,
            acceleration: r.f64s("node accelerations", Some(3 * n))?,
            s_min: r.f64s("least stretches", Some(n))?,
            weight: r.u16s("bond weights", Some(self.bonds.weight.len()))?,
        })
    }

    fn install_nodes(&mut self, saved: NodeState) {
        let nd = &mut self.nodes;
        nd.state.as_flattened_mut().copy_from_slice(&saved.state);
        nd.velocity
            .as_flattened_mut()
            .copy_from_slice(&saved.velocity);
        nd.acceleration
            .as_flattened_mut()
            .copy_from_slice(&saved.acceleration);
        nd.s_min = saved.s_min;
        self.bonds.weight = saved.weight;
        self.find_dead();
    }
}
