//! The energy ledger: what the boundary conditions and the indenters put into the model,
//! and what breakage and rest damping take out of it, so that the energy balance
//!
//! kinetic (nodes and impactors) + strain + contact + broken + damped = initial + work
//!
//! can be checked at any time. Each owned node keeps its own running sums (so the totals
//! are the same bits for any thread or rank count): the work of its kinematic constraint
//! and of its body force, the strain energy its ends of broken bonds held when they broke,
//! and the kinetic energy damping took from it. Work is counted as velocity Verlet moves
//! a node: force times the step's displacement, the constraint's reaction averaged over
//! the step's two ends.
//!
//! Plugin bond laws with an energy call are counted as the built-in bonds are: their
//! strain energy, what their bonds held (stored and dissipated) when they broke — the
//! fall of the node's energy as the broken bonds' volumes go to 0 — and the work their
//! live bonds have dissipated ([`EnergyLedger::law_dissipated`]). What is not counted:
//! the energy of plugin laws without an energy call and the bonds a fatigue law breaks
//! between impacts (blocks of fatigue cycles count theirs, as damped). A model with
//! either closes its balance only for its other bonds.

use super::Simulation;

/// Column of a node's ledger: work of its kinematic constraint [J].
pub(crate) const HELD: usize = 0;
/// Column: work of its body force [J].
pub(crate) const BODY: usize = 1;
/// Column: strain energy its ends of broken bonds held when they broke [J].
pub(crate) const BROKEN: usize = 2;
/// Column: kinetic energy damping took from it [J].
pub(crate) const DAMPED: usize = 3;

/// The energy put in and taken out since the model was built, over every rank.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct EnergyLedger {
    /// Work of the kinematic boundary conditions (`fixed`, `velocity`) on the nodes [J].
    pub constraint_work: f64,
    /// Work of the body forces [J].
    pub body_force_work: f64,
    /// Work of the indenters on the nodes, and the kinetic energy given to impactors put
    /// back for another impact [J].
    pub rigid_work: f64,
    /// Strain energy that broken bonds held when they broke [J] (and, of a plugin law's
    /// bonds, the work they had dissipated).
    pub broken: f64,
    /// Kinetic energy taken by damping during rests between impacts (or stopped by a
    /// relaxed rest), and what relaxations took out: relaxed rests, and relaxing again
    /// after bonds broke in a load step [J].
    pub damped: f64,
    /// Work that plugin laws have dissipated in the live bonds (plastic flow, damage) [J],
    /// as their energy calls report it.
    pub law_dissipated: f64,
}

impl EnergyLedger {
    /// All the work done on the model [J].
    pub fn work(&self) -> f64 {
        self.constraint_work + self.body_force_work + self.rigid_work
    }

    /// All the energy that left the model's accounts [J].
    pub fn dissipated(&self) -> f64 {
        self.broken + self.damped + self.law_dissipated
    }
}

/// The load a kinematic boundary condition carries.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct RegionLoad {
    /// The force the condition exerts on the body now (its reaction) [N]: on the
    /// components it holds, what the prescribed acceleration of the last step takes
    /// (m·a, nothing at a constant velocity) less the other forces on its nodes.
    pub force: [f64; 3],
    /// The work it has done on the body since the build [J].
    pub work: f64,
    /// The displacement it has prescribed since the start [m], on the components it
    /// holds (0 on the others).
    pub displacement: [f64; 3],
}

impl Simulation {
    /// The ledger now: the work done on the model and the energy dissipated. Collective.
    pub fn energy_ledger(&self) -> EnergyLedger {
        let [held, body, broken, damped, law] = self.reduce(|_, _, i| {
            let l = self.ledger[i];
            let v = self.nodes.state[i][3];
            [l[0], l[1], l[2], l[3], self.law_energy(i).dissipated * v]
        });
        self.ledger_of([held, body, broken, damped], law)
    }

    /// The ledger from the nodes' columns summed over every rank, `sums`, and the work
    /// the plugin laws dissipated in live bonds, `law` [J].
    pub(super) fn ledger_of(&self, sums: [f64; 4], law: f64) -> EnergyLedger {
        EnergyLedger {
            constraint_work: sums[HELD],
            body_force_work: sums[BODY],
            rigid_work: self.rigid_work,
            broken: sums[BROKEN],
            damped: sums[DAMPED] + self.relax.as_ref().map_or(0.0, |r| r.report.dissipated),
            law_dissipated: law,
        }
    }

    /// Each kinematic boundary condition's load, in deck order (`fixed` and `velocity`
    /// conditions; a node both cover belongs to the later). Collective.
    pub fn region_loads(&self) -> Vec<RegionLoad> {
        let nd = &self.nodes;
        (0..self.held.len())
            .map(|c| {
                let (h, motion) = (self.held[c], &self.timed.motions[c]);
                let prescribed = motion.acceleration;
                let tag = (c + 1) as u8;
                let [fx, fy, fz, work] = self.reduce(|_, _, i| {
                    if nd.constraint[i] != tag {
                        return [0.0; 4];
                    }
                    let m = nd.density[i] * nd.state[i][3];
                    let a = nd.acceleration[i];
                    let r = |d: usize| match h.mask[d] {
                        true if prescribed[d] != 0.0 => m * (prescribed[d] - a[d]),
                        true => -m * a[d],
                        false => 0.0,
                    };
                    [r(0), r(1), r(2), self.ledger[i][HELD]]
                });
                let moved = motion.amplitude.integral(0.0, self.load_time().max(0.0));
                RegionLoad {
                    force: [fx, fy, fz],
                    work,
                    displacement: [0, 1, 2].map(|d| match h.mask[d] {
                        true => motion.velocity[d] * moved,
                        false => 0.0,
                    }),
                }
            })
            .collect()
    }

    /// Whether the energy balance covers every bond: none has a plugin law without an
    /// energy call (whose energy is its own) or, but in blocks of fatigue cycles, a
    /// fatigue law (whose breaks between impacts are not counted).
    pub fn balance_covers_every_bond(&self) -> bool {
        let known = |l: u8| l == 0 || self.laws.table.bond[l as usize - 1].0.knows_energy();
        // Blocks of fatigue cycles count what the bonds they break held; impacts do not.
        let cycled = self.cycling_settings().is_some();
        self.pairs
            .iter()
            .all(|p| known(p.law) && (p.fatigue == 0 || cycled))
    }

    /// The energy put into the model since it was built [J]: the work of the boundary
    /// conditions, body forces and indenters, and the kinetic energy given to impactors
    /// put back for another impact. With the initial total energy, what the total may not
    /// exceed (less what breakage and damping dissipate). Collective.
    pub fn energy_supplied(&self) -> f64 {
        self.ledger_of(self.reduce(|_, _, i| self.ledger[i]), 0.0)
            .work()
    }
}
