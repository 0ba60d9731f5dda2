//! The guard on every step: a state that is no longer physics stops the run.
//!
//! Each chunk of the force pass keeps the worst of its nodes, `|v|²` after the kick, or
//! +∞ where a velocity or acceleration is not finite (one multiply-add and a comparison a
//! node, against the hundred-odd bonds it sums). The worst over chunks travels in the
//! step's one reduction across ranks with the least stretch, so every rank stops at the same
//! step. Past the bound — not finite, or faster than [`SPEED_FACTOR`] times the fastest of
//! what drives the model and a lattice spacing a step — the run has a [`Fault`] naming
//! the step, the node, its body and the plugin bond laws of its family, and advances no
//! further. The energy bound, which needs the strain energy, is checked by whoever drives
//! the run between calls of [`Simulation::run`] ([`Simulation::energy_supplied`]).

use std::fmt;

use super::Simulation;
use crate::geometry::norm;
use crate::model::bonds::family::WEIGHT_ONE;
use crate::model::constraints::{Held, Motion};
use crate::parallel::comm;

/// A node is a runaway when it moves faster than this times the larger of a lattice
/// spacing per step and the fastest speed the scenario gives (initial velocities,
/// prescribed velocities, impactors, indenters).
pub const SPEED_FACTOR: f64 = 10.0;

/// Why a run stopped on a state that is no longer physics.
#[derive(Debug, Clone, PartialEq)]
pub struct Fault {
    /// The step at whose end it was found.
    pub step: u64,
    /// Simulated time then [s].
    pub time: f64,
    /// What was found.
    pub kind: FaultKind,
    /// The worst node, on whichever rank it is.
    pub node: Option<FaultNode>,
    /// The time step over the stable estimate (above 1 with a fixed step too large).
    pub dt_ratio: f64,
}

/// What a [`Fault`] found.
#[derive(Debug, Clone, PartialEq)]
pub enum FaultKind {
    /// A velocity, acceleration or position that is NaN or infinite.
    NonFinite,
    /// A node faster than the guard's bound.
    Runaway {
        /// Its speed [m/s].
        speed: f64,
        /// The bound [m/s].
        limit: f64,
    },
    /// A relaxation that did not reach equilibrium in the iterations allowed.
    NotConverged {
        /// Iterations taken.
        iterations: u64,
        /// The residual at the end over the applied load.
        residual: f64,
        /// The tolerance asked for.
        tolerance: f64,
    },
    /// A relaxation in which a node went farther from where it started than the model
    /// is wide: a part is loose under a load, and no equilibrium exists.
    CameLoose {
        /// Iterations taken when it was seen.
        iterations: u64,
    },
    /// After the bonds a block of fatigue cycles broke, no equilibrium at the peak load
    /// in the iterations allowed: as a rule the specimen has failed (a part came loose
    /// under its load).
    FatigueFailure {
        /// The cycles run, the block's included.
        cycles: u64,
        /// Iterations taken.
        iterations: u64,
        /// The residual at the end over the applied load (`None` where a part was seen
        /// to come loose first).
        residual: Option<f64>,
    },
    /// The energy above what the model was given (reported by the driver).
    EnergyRise {
        /// Energy now [J]: the total, or the kinetic alone (never more than the total).
        energy: f64,
        /// The most it may be: initial plus supplied, with the tolerance [J].
        bound: f64,
    },
}

/// The node a [`Fault`] names.
#[derive(Debug, Clone, PartialEq)]
pub struct FaultNode {
    /// Its global number (as in node files and output frames).
    pub id: u64,
    /// The name of its body.
    pub body: String,
    /// Its reference position [m].
    pub position: [f64; 3],
    /// Its speed [m/s] (NaN or ∞ when not finite).
    pub speed: f64,
    /// The bond laws of plugins among its bonds.
    pub laws: Vec<String>,
    /// For a value that is not finite: the first of its bonds whose plugin law gives a
    /// force that is not finite (or an error) at the bond's stretch then.
    pub bond: Option<FaultBond>,
}

/// The bond a [`Fault`] names: the one whose law misbehaves.
#[derive(Debug, Clone, PartialEq)]
pub struct FaultBond {
    /// The global number of the node at its other end.
    pub neighbour: u64,
    /// Its stretch then.
    pub stretch: f64,
    /// The plugin bond law that gave the force.
    pub law: String,
}

impl fmt::Display for Fault {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let (what, cause) = match self.kind {
            FaultKind::NonFinite => (
                "a velocity or acceleration is not finite (NaN or infinite)".to_owned(),
                match self.node.as_ref().map_or(&[][..], |n| &n.laws[..]) {
                    [] => "a time step too large for the bonds or contact (use `timestep = auto`, or a smaller safety factor), or a contact penalty too stiff".to_owned(),
                    laws => format!(
                        "the bond law{} `{}` of a plugin returning NaN or infinity (check the plugin with `peri plugins curve`), or a time step too large",
                        if laws.len() > 1 { "s" } else { "" },
                        laws.join("`, `")
                    ),
                },
            ),
            FaultKind::Runaway { speed, limit } => (
                format!("a node moves at {speed:.3e} m/s, beyond the guard's {limit:.3e} m/s"),
                "a time step too large (use `timestep = auto`, or a smaller safety factor), a contact penalty too stiff, or a rigid body placed in or squeezing material".to_owned(),
            ),
            FaultKind::NotConverged { iterations, residual, tolerance } => (
                format!("the relaxation did not converge in {iterations} iterations: the residual is {residual:.3e} of the applied load, the tolerance {tolerance:.3e}"),
                "a load step too large for the model to follow (more `load_steps`), too few iterations (`max_iterations`), a tolerance below round-off, or a body free to move as a whole (hold it somewhere in every direction)".to_owned(),
            ),
            FaultKind::CameLoose { iterations } => (
                format!("after {iterations} iterations of the relaxation a node had moved farther than the model is wide: a part is loose under a load, with no equilibrium to find"),
                "a part that no boundary condition holds (in some direction) carries a load, or a crack has cut one off; hold it, or take the load off it".to_owned(),
            ),
            FaultKind::FatigueFailure { cycles, iterations, residual } => match residual {
                None => (
                    format!("the specimen failed at {cycles} cycles: after the bonds of that block of cycles broke, a part came loose under the peak load ({iterations} iterations in)"),
                    "the crack ran through, as a fatigue test ends (fewer `cycles` stop before it): a loaded part that no boundary condition holds comes loose once the crack cuts it off".to_owned(),
                ),
                Some(r) => (
                    format!("the specimen failed at {cycles} cycles: after the bonds of that block of cycles broke, {iterations} iterations found no equilibrium at the peak load (the residual is {r:.3e} of it)"),
                    "the crack ran through, as a fatigue test ends (fewer `cycles` stop before it); or, if the model had not come apart, too few `max_iterations`".to_owned(),
                ),
            },
            FaultKind::EnergyRise { energy, bound } => (
                format!("the energy rose to {energy:.4e} J, above the {bound:.4e} J the model was given"),
                "a contact penalty too stiff, a rigid body squeezing nodes, a time step too large, or a bond law that makes energy".to_owned(),
            ),
        };
        write!(f, "step {} (t = {:.4e} s): {what}", self.step, self.time)?;
        if let Some(n) = &self.node {
            write!(
                f,
                "; worst at node {} of body `{}` (reference position ({:.4e}, {:.4e}, {:.4e}) m, speed {:.3e} m/s)",
                n.id, n.body, n.position[0], n.position[1], n.position[2], n.speed
            )?;
            if let Some(b) = &n.bond {
                write!(
                    f,
                    "; its bond to node {} (stretch {:.4e}) gets a force that is not finite from the bond law `{}`",
                    b.neighbour, b.stretch, b.law
                )?;
            }
            if !n.laws.is_empty() && self.kind != FaultKind::NonFinite {
                write!(
                    f,
                    "; its bonds follow the bond law{} `{}` of a plugin",
                    if n.laws.len() > 1 { "s" } else { "" },
                    n.laws.join("`, `")
                )?;
            }
        }
        if self.dt_ratio > 1.0 {
            write!(
                f,
                "; likely cause: the fixed time step is {:.2} × the stable estimate (use `timestep = auto`, or a step below the estimate `peri check` prints)",
                self.dt_ratio
            )
        } else {
            write!(f, "; likely cause: {cause}")
        }
    }
}

/// The guard's state in a simulation.
#[derive(Debug, Default)]
pub(crate) struct Guard {
    /// Per chunk: the worst `|v|²` of its nodes this pass [m²/s²] (+∞ if not finite).
    pub chunk_worst: Vec<f64>,
    /// The bound on `|v|²` [m²/s²].
    pub limit2: f64,
    /// What stopped the run, once found.
    pub fault: Option<Fault>,
    /// Whether a prescribed non-zero velocity or a body force can do work on a node.
    pub does_work: bool,
    /// Body names, for messages.
    pub bodies: Vec<String>,
}

/// The guard's measure of a node: `|v|²`, or +∞ when `v` or `a` is not finite.
#[inline(always)]
pub(crate) fn worst_of(v: [f64; 3], a: [f64; 3]) -> f64 {
    let q = v[0] * v[0] + v[1] * v[1] + v[2] * v[2];
    if (q + (a[0] + a[1] + a[2])).is_finite() {
        q
    } else {
        f64::INFINITY
    }
}

impl Simulation {
    /// Why the run stopped on a state that is no longer physics, if it did.
    pub fn fault(&self) -> Option<&Fault> {
        self.guard.fault.as_ref()
    }

    /// The guard's speed bound [m/s].
    pub fn speed_limit(&self) -> f64 {
        self.guard.limit2.sqrt()
    }

    /// Stops the run with an energy fault (the driver's check): `energy` [J] above
    /// `bound` [J]. Collective.
    pub fn stop_on_energy(&mut self, energy: f64, bound: f64) {
        let node = self.worst_node(f64::NEG_INFINITY);
        self.guard.fault = Some(Fault {
            step: self.clock.step,
            time: self.clock.time,
            kind: FaultKind::EnergyRise { energy, bound },
            node,
            dt_ratio: self.clock.dt / self.clock.stable_dt,
        });
    }

    /// The speed bound: [`SPEED_FACTOR`] × the larger of the largest spacing per step and
    /// the fastest speed the scenario gives [m/s]; and whether anything does work on the
    /// nodes. Collective.
    pub(super) fn set_guard(&mut self, h_max: f64) {
        let n = self.nodes.n_owned;
        let nodes = self.nodes.velocity[..n].iter().map(|&v| norm(v));
        let motions = &self.timed.motions;
        let held = motions
            .iter()
            .map(|m| norm(m.velocity) * m.amplitude.largest());
        let rigid = self.rigid.impactors.iter().map(|r| norm(r.velocity));
        let paths = self.rigid.indenters.iter().map(|i| i.fastest_speed());
        let given = nodes
            .chain(held)
            .chain(rigid)
            .chain(paths)
            .fold(0.0, f64::max);
        let given = comm::max_f64(&*self.ranks.comm, given);
        let v = SPEED_FACTOR * given.max(h_max / self.integration_step());
        self.guard.limit2 = v * v;
        let moving = |(h, m): (&Held, &Motion)| {
            (0..3).any(|k| h.mask[k] && m.velocity[k] * m.amplitude.largest() != 0.0)
        };
        self.guard.does_work = self.held.iter().zip(motions).any(moving)
            || !self.timed.amplitudes.is_empty()
            || self.nodes.body_force[..n]
                .iter()
                .any(|b| b.iter().any(|&x| x != 0.0));
    }

    /// After a force pass: the worst node of every chunk and rank, `worst` [m²/s²],
    /// against the bound; past it, the fault, with the node found (collective: every rank
    /// has the same `worst`).
    pub(super) fn judge(&mut self, worst: f64) {
        if worst <= self.guard.limit2 || self.guard.fault.is_some() {
            return;
        }
        let node = self.worst_node(worst);
        let kind = if worst.is_finite() {
            FaultKind::Runaway {
                speed: worst.sqrt(),
                limit: self.guard.limit2.sqrt(),
            }
        } else {
            FaultKind::NonFinite
        };
        self.guard.fault = Some(Fault {
            step: self.clock.step,
            time: self.clock.time,
            kind,
            node,
            dt_ratio: self.clock.dt / self.clock.stable_dt,
        });
    }

    /// The owned node of the largest guard measure, of the lowest global number among
    /// equals, on the lowest rank that has one reaching `worst` (any, when `worst` is
    /// −∞). Collective; a slow scan, made once.
    fn worst_node(&self, worst: f64) -> Option<FaultNode> {
        let nd = &self.nodes;
        let best = (0..nd.n_owned)
            .map(|i| (worst_of(nd.velocity[i], nd.acceleration[i]), i))
            .fold(None, |b: Option<(f64, usize)>, (q, i)| match b {
                Some((bq, bi)) if bq > q || (bq == q && nd.global_id[bi] < nd.global_id[i]) => b,
                _ => Some((q, i)),
            });
        let local = best.map_or(f64::NEG_INFINITY, |b| b.0);
        let top = comm::max_f64(&*self.ranks.comm, local);
        // Its number, body, reference position, speed and plugin laws, as numbers.
        let mine = best.filter(|&(q, _)| q >= top.min(worst)).map(|(_, i)| {
            let (v, x) = (nd.velocity[i], nd.reference[i]);
            let speed = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
            let bond = self.bad_bond(i);
            let head = [
                nd.global_id[i] as f64,
                nd.body[i] as f64,
                x[0],
                x[1],
                x[2],
                speed,
                bond.map_or(0.0, |_| 1.0),
                bond.map_or(0.0, |b| b.0 as f64),
                bond.map_or(0.0, |b| b.1),
                bond.map_or(0.0, |b| b.2 as f64),
            ];
            let laws = self.plugin_laws_of(i).into_iter().map(|l| l as f64);
            head.into_iter().chain(laws).collect::<Vec<f64>>()
        });
        let f = comm::first_numbers(&*self.ranks.comm, mine.as_deref())?;
        let laws = &self.laws.table.bond;
        Some(FaultNode {
            id: f[0] as u64,
            body: self.guard.bodies[f[1] as usize].clone(),
            position: [f[2], f[3], f[4]],
            speed: f[5],
            bond: (f[6] == 1.0).then(|| FaultBond {
                neighbour: f[7] as u64,
                stretch: f[8],
                law: laws[f[9] as usize].0.name().to_owned(),
            }),
            laws: f[10..]
                .iter()
                .map(|&l| laws[l as usize].0.name().to_owned())
                .collect(),
        })
    }

    /// The first bond of owned node `i` whose plugin law gives a force that is not finite
    /// (or fails) at its stretch now: its neighbour's global number, the stretch and the
    /// law's number in the law table. Each bond is evaluated alone, on a copy of its law
    /// state, so the run's state is untouched; `None` unless `i`'s own values are not
    /// finite. A slow scan, made once.
    fn bad_bond(&self, i: usize) -> Option<(u64, f64, usize)> {
        let nd = &self.nodes;
        if worst_of(nd.velocity[i], nd.acceleration[i]).is_finite() {
            return None;
        }
        let (yi, stride) = (nd.state[i], self.laws.stride);
        self.bonds.range(i).find_map(|k| {
            let p = &self.pairs[self.bonds.pair[k] as usize];
            if p.law == 0 || self.bonds.weight[k] == 0 {
                return None;
            }
            let j = self.bonds.neighbour[k] as usize;
            let (yj, id) = (nd.state[j], *nd.global_id.get(j)?);
            let d = [yj[0] - yi[0], yj[1] - yi[1], yj[2] - yi[2]];
            let inv = self.bonds.inverse_length(k);
            let stretch = [(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt() * inv - 1.0];
            let law = &self.laws.table.bond[p.law as usize - 1].0;
            let slots = law.state_slots();
            let mut state = self
                .laws
                .state
                .get(k * stride..k * stride + slots)?
                .to_vec();
            let (mut force, mut broken) = ([0.0], [0u8]);
            let ns = law.node_slots();
            let at = self.laws.node_stride;
            let node_of = |n: usize| self.laws.node.get(n * at..n * at + ns);
            let volume = [yj[3] * (self.bonds.weight[k] as f64 / WEIGHT_ONE)];
            let given = law.forces(&mut crate::BondBatch {
                micromodulus: p.micromodulus,
                horizon: p.horizon,
                stretch: &stretch,
                length: &[1.0 / inv],
                volume: &volume,
                state: &mut state,
                node: node_of(i)?,
                far: node_of(j)?,
                force: &mut force,
                broken: &mut broken,
            });
            (given.is_err() || !force[0].is_finite()).then(|| (id, stretch[0], p.law as usize - 1))
        })
    }

    /// The plugin bond laws among node `i`'s bonds, by number in the law table, in order.
    fn plugin_laws_of(&self, i: usize) -> Vec<usize> {
        let mut used = vec![false; self.laws.table.bond.len()];
        for k in self.bonds.range(i) {
            let law = self.pairs[self.bonds.pair[k] as usize].law as usize;
            if law > 0 {
                used[law - 1] = true;
            }
        }
        (0..used.len()).filter(|&l| used[l]).collect()
    }
}
