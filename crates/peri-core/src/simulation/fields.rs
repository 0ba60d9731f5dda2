//! Per-node output fields: damage (seed eq. 13), broken bond ends, strain energy density
//! and bond-based stress (seed eq. 6). For output, not the time step; a plugin law's
//! forces go through its batch call on a copy of its state, so nothing changes.

use super::Simulation;
use crate::forces::batch::Batch;
use crate::forces::lps::{sums, t_over_length};
use crate::input::bond_law::LawEnergy;
use crate::model::bonds::stiffness::{family_sum, weighted_volume, FamilySlices};
use crate::model::bonds::WEIGHT_ONE;

/// A per-node field the simulation provides for output, named as decks and files name it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Field {
    /// Displacement u = y − X [m].
    Displacement,
    /// Velocity [m/s].
    Velocity,
    /// Damage φ (seed eq. 13; dimensionless, 0..1).
    Damage,
    /// Material index.
    Material,
    /// Body index.
    Body,
    /// Broken bond ends.
    BrokenBonds,
    /// Bond-based stress tensor [Pa] ([`Simulation::stress`]).
    Stress,
    /// Von Mises equivalent of the stress [Pa].
    VonMises,
    /// Global node number.
    NodeId,
}

impl Field {
    /// Every field, in the order frames hold them.
    pub const ALL: [Field; 9] = [
        Field::Displacement,
        Field::Velocity,
        Field::Damage,
        Field::Material,
        Field::Body,
        Field::BrokenBonds,
        Field::Stress,
        Field::VonMises,
        Field::NodeId,
    ];

    /// The field's name in decks and in the files.
    pub fn name(self) -> &'static str {
        match self {
            Field::Displacement => "displacement",
            Field::Velocity => "velocity",
            Field::Damage => "damage",
            Field::Material => "material",
            Field::Body => "body",
            Field::BrokenBonds => "broken_bonds",
            Field::Stress => "stress",
            Field::VonMises => "von_mises",
            Field::NodeId => "node_id",
        }
    }

    /// The field called `name`, if there is one.
    pub fn from_name(name: &str) -> Option<Field> {
        Field::ALL.into_iter().find(|f| f.name() == name)
    }
}

impl Simulation {
    /// Damage φ_i = 1 − Σ_j μ_ij β_ij V_j / Σ_j β_ij V_j of node `i` (seed eq. 13); 0 for a
    /// node that never had bonds.
    pub fn damage(&self, i: usize) -> f64 {
        let total = self.nodes.family_weight[i];
        if total <= 0.0 {
            return 0.0;
        }
        if self.known_dead(i) {
            // (Σ β V over bonds all broken is +0.)
            return 1.0;
        }
        let live = family_sum(
            &self.bonds,
            i,
            &self.pairs,
            &self.nodes.state,
            weighted_volume,
        );
        (1.0 - live / total).max(0.0)
    }

    /// Whether node `i` is an owned node known to hold no live bond
    /// ([`Simulation::dead`]).
    fn known_dead(&self, i: usize) -> bool {
        self.dead.get(i).copied().unwrap_or(false)
    }

    /// Broken bond ends of node `i`.
    pub fn broken_bond_ends(&self, i: usize) -> u32 {
        self.bonds
            .range(i)
            .filter(|&k| self.bonds.weight[k] == 0)
            .count() as u32
    }

    /// Strain energy density of node `i` [J/m³]: over its PMB bonds W_i = Σ_j ¼ c s² |ξ| β V_j
    /// (half of each bond's energy is node i's, half the other end's); over its LPS bonds
    /// W_i = K θ²/2 + (15μ/2m) Σ ω (e^d)² β V_j ([`crate::input::Lps`]); over the bonds of
    /// a plugin law, what its energy call reports (nothing for a law without one).
    pub fn strain_energy_density(&self, i: usize) -> f64 {
        self.law_energy(i).stored + self.built_in_energy_density(i)
    }

    /// [`Self::strain_energy_density`] of the built-in bonds alone [J/m³].
    pub(super) fn built_in_energy_density(&self, i: usize) -> f64 {
        let b = &self.bonds;
        let lps = self.lps.as_ref().and_then(|l| {
            let lc = l.class(self.nodes.class[i])?;
            let fam = FamilySlices::of(b, i);
            let s = sums(self.nodes.state[i], lc, &fam, &self.nodes.state, &l.pair);
            Some(lc.energy(s.map(|x| x / WEIGHT_ONE), l.m[i]))
        });
        let lps_pair = |p: u8| self.lps.as_ref().is_some_and(|l| l.pair[p as usize]);
        // (A broken bond holds nothing: its term would be +0, which leaves the sum's bits
        // as they are.)
        let live_pmb = |k: usize| {
            b.weight[k] != 0 && self.pairs[b.pair[k] as usize].law == 0 && !lps_pair(b.pair[k])
        };
        lps.unwrap_or(0.0)
            + b.range(i)
                .filter(|&k| live_pmb(k))
                .map(|k| {
                    let (_, _, s) = self.bond_now(i, k);
                    let vj = self.nodes.state[b.neighbour[k] as usize][3];
                    0.25 * self.pairs[b.pair[k] as usize].micromodulus
                        * s
                        * s
                        * (b.weight[k] as f64 / WEIGHT_ONE)
                        * vj
                        / b.inverse_length(k)
                })
                .sum::<f64>()
    }

    /// Bond-based stress of node `i` [Pa], row-major 3 × 3: σ_i = ½ Σ_j f_ij ⊗ ξ_ij V_j,
    /// with f_ij the bond force density [N/m⁶·m³] and ξ_ij = x_j − x_i. For a homogeneous
    /// deformation this equals the force flux through a plane of seed eq. 6 (the integral
    /// over bonds crossing a small area, per area); near surfaces and cracks it is the
    /// usual nodal (virial) estimate. Tension is positive; symmetric up to the rotation
    /// of the bonds.
    pub fn stress(&self, i: usize) -> [f64; 9] {
        let (b, nd) = (&self.bonds, &self.nodes);
        let r = b.range(i);
        let xi = nd.reference[i];
        let c = &self.kernel.c_scaled;
        let law_forces = self.law_forces(i);
        let mut sigma = [0.0; 9];
        for (local, k) in r.enumerate() {
            let (wt, pr) = (b.weight[k], b.pair[k] as usize);
            if wt == 0 {
                continue;
            }
            let j = b.neighbour[k] as usize;
            let xj = nd.reference[j];
            let x = [xj[0] - xi[0], xj[1] - xi[1], xj[2] - xi[2]];
            let (d, len, s) = self.bond_now(i, k);
            // c/WEIGHT_ONE · weight: the fixed-point β folded in, as in the force; a
            // plugin law's scalar force where the bond has one; an LPS bond's t_ij + t_ji.
            let cs = match (&law_forces, &self.lps) {
                (Some(f), _) if self.pairs[pr].law != 0 => f[local] / WEIGHT_ONE,
                (_, Some(l)) if l.pair[pr] => {
                    let inv = b.inverse_length(k);
                    t_over_length(l.layout, l.coef[i], l.coef[j], inv, s) / inv
                }
                _ => c[pr] * s,
            };
            let f = cs * wt as f64 * nd.state[j][3] / len;
            for p in 0..3 {
                let fd = f * d[p];
                sigma[3 * p] += fd * x[0];
                sigma[3 * p + 1] += fd * x[1];
                sigma[3 * p + 2] += fd * x[2];
            }
        }
        sigma.map(|v| 0.5 * v)
    }

    /// Bond end `k` of node `i` now: the deformed bond y_j − y_i [m], its length [m] and
    /// its stretch, as the step computes them (for output; the step has its own loops).
    fn bond_now(&self, i: usize, k: usize) -> ([f64; 3], f64, f64) {
        let (yi, yj) = (
            self.nodes.state[i],
            self.nodes.state[self.bonds.neighbour[k] as usize],
        );
        let d = [yj[0] - yi[0], yj[1] - yi[1], yj[2] - yi[2]];
        let len = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
        (d, len, len * self.bonds.inverse_length(k) - 1.0)
    }

    /// Gathers node `i`'s live bonds of pair `pi` into `batch`, with their state and the
    /// node states of both ends; whether there are any.
    fn gather_law_bonds(&self, i: usize, pi: usize, batch: &mut Batch) -> bool {
        let b = &self.bonds;
        let p = &self.pairs[pi];
        let law = &self.laws.table.bond[p.law as usize - 1].0;
        let picked = batch.gather(
            b.range(i),
            |k| b.pair[k] as usize == pi && b.weight[k] != 0,
            |k| {
                let vj = self.nodes.state[b.neighbour[k] as usize][3];
                let v = vj * (b.weight[k] as f64 / WEIGHT_ONE);
                (self.bond_now(i, k).2, 1.0 / b.inverse_length(k), v)
            },
            &self.laws.state,
            self.laws.stride,
            law.state_slots(),
        );
        let (at, ns) = (self.laws.node_stride, law.node_slots());
        let own = &self.laws.node[i * at..i * at + ns];
        batch.gather_nodes(own, |k| b.neighbour[k] as usize, &self.laws.node, (at, ns));
        picked
    }

    /// The energy plugin laws report for node `i`'s bonds: stored and dissipated [J/m³]
    /// (0 for laws that know none). For output, not the time step: it allocates.
    pub(crate) fn law_energy(&self, i: usize) -> LawEnergy {
        let b = &self.bonds;
        let mut sum = LawEnergy::default();
        let laws = &self.laws.table.bond;
        if !laws.iter().any(|l| l.0.knows_energy()) {
            return sum;
        }
        let mut batch = Batch::default();
        for (pi, p) in self.pairs.iter().enumerate() {
            if p.law == 0
                || !laws[p.law as usize - 1].0.knows_energy()
                || !b.pair[b.range(i)].iter().any(|&q| q as usize == pi)
            {
                continue;
            }
            let law = &laws[p.law as usize - 1].0;
            if self.gather_law_bonds(i, pi, &mut batch) {
                // A law that fails here has failed in the step already.
                if let Ok(Some(e)) = law.energy(&batch.node_batch(p, true), &batch.node) {
                    sum.stored += e.stored;
                    sum.dissipated += e.dissipated;
                }
            }
        }
        sum
    }

    /// The scalar bond force densities [N/m⁶] of node `i`'s bonds that follow a plugin law
    /// (other entries 0), evaluated on a copy of their state so that nothing changes;
    /// `None` when none of its bonds has one. For output, not the time step: it allocates.
    fn law_forces(&self, i: usize) -> Option<Vec<f64>> {
        let b = &self.bonds;
        let r = b.range(i);
        if !b.pair[r.clone()]
            .iter()
            .any(|&p| self.pairs[p as usize].law != 0)
        {
            return None;
        }
        let mut out = vec![0.0; r.len()];
        let mut batch = Batch::default();
        for (pi, p) in self.pairs.iter().enumerate() {
            if p.law == 0 {
                continue;
            }
            let law = &self.laws.table.bond[p.law as usize - 1];
            let slots = law.0.state_slots();
            let picked = self.gather_law_bonds(i, pi, &mut batch);
            // A law that fails here has failed in the step already; its bonds count 0.
            if picked && law.0.forces(&mut batch.bond_batch(p)).is_ok() {
                for (k, _, force, _) in batch.results(slots) {
                    out[k - r.start] = force;
                }
            }
        }
        Some(out)
    }
}
