//! Rigid bodies during the run: impactors, supports and indenters pushing nodes by penalty
//! contact ([`rigid`]) and the schedules that repeat impacts ([`schedule`]). Their input
//! is [`crate::input::rigid`] and [`crate::input::schedule`].

pub mod rigid;
pub mod schedule;
pub mod substeps;

use crate::parallel::comm::Comm;
use crate::parallel::exact_sum::ExactSum;
use rigid::{IndenterState, RigidState, SupportState};
use schedule::{ImpactRecord, Tracker};

/// Every rigid body of a run, the schedules of the impactors, the impacts recorded, and
/// the reactions summed over the step's chunks.
#[derive(Debug, Default)]
pub(crate) struct RigidBodies {
    /// Free impactors.
    pub impactors: Vec<RigidState>,
    /// Fixed supports.
    pub supports: Vec<SupportState>,
    /// Prescribed-path indenters.
    pub indenters: Vec<IndenterState>,
    /// One tracker per scheduled impactor.
    pub trackers: Vec<Tracker>,
    /// Whether nodes take the pushes in substeps ([`crate::RigidContact::Substeps`]).
    pub substeps: bool,
    /// Whether the run ends once every schedule is done ([`crate::Scenario::stop_after_impacts`]).
    pub stop_after_impacts: bool,
    /// The impacts finished so far, in the order they ended.
    pub records: Vec<ImpactRecord>,
    /// Reactions on each impactor, then each indenter, from each chunk's force pass [N],
    /// summed exactly (so in no particular order), [`Reaction::ALL`] a body: chunk c's
    /// are `c·n .. (c+1)·n`, n = [`Self::reaction_slots`].
    pub chunk_reaction: Vec<[ExactSum; 3]>,
    /// What each impactor's, then each indenter's, opening half kick took beyond the
    /// nodes' share, and the impulses of the contact substeps, from each chunk's drift, as
    /// forces times Δt/2 [N] ([`substeps`]): chunk c's are `c·n .. (c+1)·n`, n =
    /// [`Self::reacting`].
    pub chunk_inner: Vec<[ExactSum; 3]>,
    /// The reactions' exact sums as integers, for the sum over ranks.
    pub reaction_parts: Vec<i64>,
}

/// Which sum of a body's reaction a slot of [`RigidBodies::chunk_reaction`] holds.
#[derive(Debug, Clone, Copy)]
pub(crate) enum Reaction {
    /// The force at the current positions [N].
    Force = 0,
    /// The step's closing half kick beyond the force: what the nodes that took N
    /// substeps get less than their push (their 1 − 1/N of it). The chunks' drifts add the
    /// substeps' impulses ([`RigidBodies::chunk_inner`]).
    Closing = 1,
}

impl Reaction {
    /// Slots per body.
    pub const ALL: usize = 2;
}

impl RigidBodies {
    /// Bodies that feel the nodes' reaction: the impactors, then the indenters.
    pub fn reacting(&self) -> usize {
        self.impactors.len() + self.indenters.len()
    }

    /// Whether any rigid body pushes nodes.
    pub fn any(&self) -> bool {
        self.reacting() > 0 || !self.supports.is_empty()
    }

    /// Slots of [`Self::chunk_reaction`] per chunk.
    pub fn reaction_slots(&self) -> usize {
        Reaction::ALL * self.reacting()
    }

    /// Sizes the reaction sums for `chunks` chunks.
    pub fn size_reactions(&mut self, chunks: usize) {
        let slots = self.reaction_slots();
        self.chunk_reaction = vec![Default::default(); chunks * slots];
        self.chunk_inner = vec![Default::default(); chunks * self.reacting()];
        self.reaction_parts = vec![0; 3 * slots * ExactSum::PARTS];
    }

    /// Adds the chunks' reactions on each impactor and indenter, exactly, over the chunks
    /// and the ranks: every body's force and the rest of the nodes' impulses through the
    /// step ([`substeps`]); impactors accelerate under them (and the supports' push), the
    /// force in the next step's opening half kick, the rest in this step's closing one.
    pub fn sum_reactions(&mut self, chunks: usize, comm: &dyn Comm) {
        let slots = self.reaction_slots();
        if slots == 0 {
            return;
        }
        let (parts, ni, nr) = (ExactSum::PARTS, self.impactors.len(), self.reacting());
        let merge = |sum: &mut ExactSum, x: &ExactSum| {
            if x.touched() {
                sum.merge(x);
            }
        };
        for j in 0..slots {
            let (body, slot) = (j / Reaction::ALL, j % Reaction::ALL);
            for d in 0..3 {
                let mut sum = ExactSum::new();
                for ci in 0..chunks {
                    merge(&mut sum, &self.chunk_reaction[ci * slots + j][d]);
                    if slot == Reaction::Closing as usize {
                        let force = ci * slots + Reaction::ALL * body + Reaction::Force as usize;
                        merge(&mut sum, &self.chunk_reaction[force][d]);
                        merge(&mut sum, &self.chunk_inner[ci * nr + body][d]);
                    }
                }
                let at = (3 * j + d) * parts;
                sum.export(&mut self.reaction_parts[at..at + parts]);
            }
        }
        comm.sum_i64(&mut self.reaction_parts);
        let sums = &self.reaction_parts;
        let total = |k: usize, slot: Reaction| -> [f64; 3] {
            std::array::from_fn(|d| {
                let at = (3 * (Reaction::ALL * k + slot as usize) + d) * parts;
                ExactSum::import(&sums[at..at + parts]).value()
            })
        };
        for k in 0..ni {
            let g = self.support_push(&self.impactors[k]);
            let (force, closing) = (total(k, Reaction::Force), total(k, Reaction::Closing));
            let rb = &mut self.impactors[k];
            rb.force = [0, 1, 2].map(|d| force[d] + g[d]);
            rb.acceleration = rb.force.map(|f| f / rb.mass);
            rb.closing = [0, 1, 2].map(|d| (closing[d] + g[d]) / rb.mass);
        }
        for (k, ind) in self.indenters.iter_mut().enumerate() {
            ind.force = total(ni + k, Reaction::Force);
            ind.closing = total(ni + k, Reaction::Closing);
        }
    }

    /// Each support that impactor `rb` reaches into: its place in [`Self::supports`], and
    /// the depth [m] and outward normal of the reach ([`crate::RigidShape::reach_into`]).
    pub fn support_reach<'a>(
        &'a self,
        rb: &'a RigidState,
    ) -> impl Iterator<Item = (usize, f64, [f64; 3])> + 'a {
        self.supports.iter().enumerate().filter_map(|(k, s)| {
            let (p, n) = rb.shape.reach_into(rb.position, &s.shape, s.position)?;
            Some((k, p, n))
        })
    }

    /// The supports' push on impactor `rb` [N] (see [`rigid`]).
    fn support_push(&self, rb: &RigidState) -> [f64; 3] {
        let mut f = [0.0; 3];
        for (_, p, n) in self.support_reach(rb) {
            (0..3).for_each(|d| f[d] += rb.support_stiffness * p * n[d]);
        }
        f
    }

    /// Energy stored in the penalty between the impactors and the supports [J].
    pub fn support_energy(&self) -> f64 {
        self.impactors
            .iter()
            .flat_map(|rb| {
                self.support_reach(rb)
                    .map(|(_, p, _)| 0.5 * rb.support_stiffness * p * p)
            })
            .sum()
    }

    /// Energy stored in the penalty contact of a node at `y` [J]: K p²/2 for impactors
    /// and supports, K p³/3 for indenters.
    pub fn contact_energy(&self, y: [f64; 4]) -> f64 {
        let impactors: f64 = self
            .impactors
            .iter()
            .filter_map(|rb| rb.penetration(y).map(|(p, _)| 0.5 * rb.stiffness * p * p))
            .sum();
        let supports: f64 = self
            .supports
            .iter()
            .filter_map(|s| s.penetration(y).map(|(p, _)| 0.5 * s.stiffness * p * p))
            .sum();
        let indenters: f64 = self
            .indenters
            .iter()
            .filter_map(|d| d.penetration(y).map(|(p, _)| d.stiffness * p * p * p / 3.0))
            .sum();
        impactors + supports + indenters
    }

    /// Every rigid body's shape and position now [m]: the impactors, then the supports,
    /// then the indenters, each in scenario order.
    pub fn shapes(&self) -> Vec<(crate::geometry::RigidShape, [f64; 3])> {
        let impactors = self.impactors.iter().map(|r| (r.shape, r.position));
        let supports = self.supports.iter().map(|s| (s.shape, s.position));
        let indenters = self.indenters.iter().map(|d| (d.shape, d.position));
        impactors.chain(supports).chain(indenters).collect()
    }

    /// Whether every scheduled impactor has made all its impacts (true with none).
    pub fn schedules_finished(&self) -> bool {
        self.trackers.iter().all(Tracker::finished)
    }
}
