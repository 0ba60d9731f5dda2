//! Rigid bodies during the run: impactors, supports and indenters pushing nodes by penalty
//! contact ([`rigid`]) and the schedules that repeat impacts ([`schedule`]). Their input
//! is [`crate::input::rigid`] and [`crate::input::schedule`].

pub mod rigid;
pub mod schedule;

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
    /// Whether the run ends once every schedule is done ([`crate::Scenario::stop_after_impacts`]).
    pub stop_after_impacts: bool,
    /// The impacts finished so far, in the order they ended.
    pub records: Vec<ImpactRecord>,
    /// Reaction on each impactor, then each indenter, from each chunk [N], summed
    /// exactly (so in no particular order): chunk c's are `c·n .. (c+1)·n`, n = [`Self::reacting`].
    pub chunk_reaction: Vec<[ExactSum; 3]>,
    /// The reactions' exact sums as integers, for the sum over ranks.
    pub reaction_parts: Vec<i64>,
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

    /// Sizes the reaction sums for `chunks` chunks.
    pub fn size_reactions(&mut self, chunks: usize) {
        let bodies = self.reacting();
        self.chunk_reaction = vec![Default::default(); chunks * bodies];
        self.reaction_parts = vec![0; 3 * bodies * ExactSum::PARTS];
    }

    /// Adds the chunks' reactions on each impactor and indenter, exactly, over the chunks
    /// and the ranks; impactors accelerate under theirs.
    pub fn sum_reactions(&mut self, chunks: usize, comm: &dyn Comm) {
        let nr = self.reacting();
        if nr == 0 {
            return;
        }
        let parts = ExactSum::PARTS;
        for k in 0..nr {
            for d in 0..3 {
                let mut sum = ExactSum::new();
                for ci in 0..chunks {
                    let x = &self.chunk_reaction[ci * nr + k][d];
                    if x.touched() {
                        sum.merge(x);
                    }
                }
                let at = (3 * k + d) * parts;
                sum.export(&mut self.reaction_parts[at..at + parts]);
            }
        }
        comm.sum_i64(&mut self.reaction_parts);
        for k in 0..nr {
            let total: [f64; 3] = std::array::from_fn(|d| {
                let at = (3 * k + d) * parts;
                ExactSum::import(&self.reaction_parts[at..at + parts]).value()
            });
            if let Some(rb) = self.impactors.get_mut(k) {
                rb.force = total;
                rb.acceleration = total.map(|x| x / rb.mass);
            } else {
                self.indenters[k - self.impactors.len()].force = total;
            }
        }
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
