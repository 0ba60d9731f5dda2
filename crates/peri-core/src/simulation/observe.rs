//! Global observables: energies, momentum and damage statistics, each an exact sum over
//! the owned nodes of every rank, so the same bits for any thread and rank count.

use rayon::prelude::*;

use super::ledger::{EnergyLedger, BODY, BROKEN, DAMPED, HELD};
use super::Simulation;
use crate::parallel::comm;
use crate::parallel::exact_sum::ExactSum;

/// Global quantities at one instant.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Observables {
    /// Simulated time [s].
    pub time: f64,
    /// Steps taken.
    pub step: u64,
    /// Kinetic energy Σ ½ ρ V |v|² [J].
    pub kinetic_energy: f64,
    /// Bond strain energy Σ_i V_i Σ_j ¼ c s² |ξ| β V_j [J].
    pub strain_energy: f64,
    /// Linear momentum of nodes and impactors, Σ ρ V v + Σ m v [kg·m/s].
    pub momentum: [f64; 3],
    /// Kinetic energy of the impactors [J].
    pub rigid_kinetic_energy: f64,
    /// Energy stored in contact: node–node (Σ over pairs ½ (c_s/δ) (d − r)² V_i V_j),
    /// impactors and supports (Σ K p²/2) and indenters (Σ K p³/3) [J].
    pub contact_energy: f64,
    /// Broken bond ends (each broken bond counts twice).
    pub broken_bond_ends: u64,
    /// Mean damage over nodes (dimensionless, 0..1).
    pub mean_damage: f64,
    /// Largest damage of any node.
    pub max_damage: f64,
    /// The work done on the model and the energy dissipated since the build.
    pub ledger: EnergyLedger,
    /// The total energy at the build [J] ([`Simulation::refresh`]).
    pub initial_energy: f64,
}

impl Observables {
    /// Kinetic (nodes and impactors), strain and contact energy [J].
    pub fn total_energy(&self) -> f64 {
        self.kinetic_energy + self.strain_energy + self.rigid_kinetic_energy + self.contact_energy
    }

    /// What the energy balance leaves over [J]: total + dissipated − initial − work, zero
    /// but for the step's error when every bond is a built-in PMB bond ([`EnergyLedger`]).
    pub fn energy_residual(&self) -> f64 {
        self.total_energy() + self.ledger.dissipated() - self.initial_energy - self.ledger.work()
    }
}

impl Simulation {
    /// Energies, momentum and damage statistics now.
    /// Collective: every rank of a distributed run must call it at the same step.
    pub fn observables(&self) -> Observables {
        let n = self.nodes.n_owned;
        let [ke, se, px, py, pz, broken, dsum, held, body, lost, damped, law] =
            self.reduce(|_, _, i| {
                let nd = &self.nodes;
                let v = nd.velocity[i];
                let m = nd.density[i] * nd.state[i][3];
                let l = self.ledger[i];
                let e = self.law_energy(i);
                [
                    0.5 * m * (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]),
                    (e.stored + self.built_in_energy_density(i)) * nd.state[i][3],
                    m * v[0],
                    m * v[1],
                    m * v[2],
                    self.broken_bond_ends(i) as f64,
                    self.damage(i),
                    l[HELD],
                    l[BODY],
                    l[BROKEN],
                    l[DAMPED],
                    e.dissipated * nd.state[i][3],
                ]
            });
        let max_damage = self.pool.install(|| {
            (0..n)
                .into_par_iter()
                .map(|i| self.damage(i))
                .reduce(|| 0.0, f64::max)
        });
        let max_damage = comm::max_f64(&*self.ranks.comm, max_damage);
        let mut momentum = [px, py, pz];
        let mut rigid_ke = 0.0;
        for rb in &self.rigid.impactors {
            for c in 0..3 {
                momentum[c] += rb.mass * rb.velocity[c];
            }
            rigid_ke += rb.kinetic_energy();
        }
        let [contact_energy] = self.reduce(|c, li, i| [self.contact_energy_of(c, li, i)]);
        Observables {
            time: self.clock.time,
            step: self.clock.step,
            kinetic_energy: ke,
            strain_energy: se,
            momentum,
            rigid_kinetic_energy: rigid_ke,
            contact_energy: contact_energy + self.rigid.support_energy(),
            broken_bond_ends: broken as u64,
            mean_damage: dsum / self.ranks.global_nodes as f64,
            max_damage,
            ledger: self.ledger_of([held, body, lost, damped], law),
            initial_energy: self.initial_energy,
        }
    }

    /// The contact energy [J] of node `i`, the `li`-th of chunk `c`: the rigid bodies'
    /// penalty springs on it and half its node–node contact springs.
    pub(super) fn contact_energy_of(&self, c: usize, li: usize, i: usize) -> f64 {
        let (st, gid, b) = (&self.nodes.state, &self.nodes.global_id, &self.bonds);
        let y = st[i];
        let nodes_near = self.contact.as_ref().map_or(0.0, |ct| {
            let w = &b.weight[b.range(i)];
            0.5 * y[3] * ct.energy_density(ct.list(c), li, y, (st, gid), w)
        });
        self.rigid.contact_energy(y) + nodes_near
    }

    /// Kinetic energy of the nodes and the impactors [J], without the rest of
    /// [`Self::observables`]: a pass over the nodes, not the bonds (collective).
    pub fn kinetic_energy(&self) -> f64 {
        let [ke] = self.reduce(|_, _, i| {
            let nd = &self.nodes;
            let v = nd.velocity[i];
            [0.5 * nd.density[i] * nd.state[i][3] * (v[0] * v[0] + v[1] * v[1] + v[2] * v[2])]
        });
        ke + self
            .rigid
            .impactors
            .iter()
            .map(|rb| rb.kinetic_energy())
            .sum::<f64>()
    }

    /// Sums `f(chunk, place in chunk, node)` over the owned nodes of every rank exactly,
    /// so the result depends on neither the thread count nor the ranks (collective).
    pub(super) fn reduce<const K: usize>(
        &self,
        f: impl Fn(usize, usize, usize) -> [f64; K] + Sync,
    ) -> [f64; K] {
        let sums: Vec<[ExactSum; K]> = self.pool.install(|| {
            self.chunks
                .par_iter()
                .enumerate()
                .map(|(c, r)| {
                    let mut acc: [ExactSum; K] = std::array::from_fn(|_| ExactSum::new());
                    for (li, i) in r.clone().enumerate() {
                        let v = f(c, li, i);
                        for k in 0..K {
                            acc[k].add(v[k]);
                        }
                    }
                    acc
                })
                .collect()
        });
        let totals: [ExactSum; K] = std::array::from_fn(|k| {
            let mut total = ExactSum::new();
            sums.iter().for_each(|s| total.merge(&s[k]));
            total
        });
        comm::sum_exact(&*self.ranks.comm, &totals)
    }
}
