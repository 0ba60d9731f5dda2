//! The simulation: state built from a scenario, advanced one step at a time.
//!
//! [`Simulation`] owns the parts of a run — nodes, bonds, pair properties, constraints,
//! the step's chunks, bond laws, contact, rigid bodies, the ranks — and each stage of its
//! life is one file of `impl Simulation`: `build` (scenario → model), `step` (velocity
//! Verlet and the schedules), `force_pass` (bond, contact and rigid-body forces),
//! `fatigue` (load cycles), `observe` (global observables), `fields` (per-node output
//! fields) and `persist` (checkpoints). The parts never import the owner.
//!
//! Work is shared out over a fixed list of node ranges ("chunks", balanced by bond count).
//! Each parallel task writes only the slots of its own nodes and of their bonds, and every
//! sum over nodes is exact (so independent of how it is split), so results are bitwise
//! identical for any number of threads. After construction the step allocates nothing
//! (a rebuild of the contact lists may grow them).
//!
//! A distributed run ([`Simulation::new_distributed`]) builds the whole model on every
//! rank, keeps this rank's part (`parallel::halo`) and steps it, exchanging ghosts with the
//! neighbouring ranks. Every node's force is summed in the same order as on one process,
//! and every global sum (reactions on rigid bodies, energies, damage) goes through an
//! exact accumulator ([`crate::parallel::exact_sum::ExactSum`]), so the results are the
//! same bits for any rank count, as well as any thread count.

mod build;
mod fatigue;
mod fields;
mod force_pass;
mod guard;
mod ledger;
mod observe;
mod persist;
mod relax;
mod step;

use std::ops::Range;
use std::sync::Arc;

use crate::bodies::rigid::{IndenterState, RigidState};
use crate::bodies::schedule::ImpactRecord;
use crate::bodies::RigidBodies;
use crate::contact::short_range::ShortRangeContact;
use crate::forces::laws::Laws;
use crate::forces::lps::Lps;
use crate::forces::pmb::PairKernel;
use crate::geometry::RigidShape;
use crate::input::Amplitude;
use crate::model::bonds::BondFamilies;
use crate::model::constraints::{BodyLoad, Held, Motion};
use crate::model::nodes::Nodes;
use crate::model::pairs::PairProperties;
use crate::parallel::comm::Comm;
use crate::parallel::halo::Halo;
use crate::{CoreError, Isa, Result};
use guard::Guard;

pub use fields::Field;
pub use guard::{Fault, FaultBond, FaultKind, FaultNode, SPEED_FACTOR};
pub use ledger::{EnergyLedger, RegionLoad};
pub use observe::Observables;
pub use persist::StateInfo;
pub use relax::RelaxationReport;

/// A running simulation.
///
/// ```
/// use peri_core::{Body, Failure, NodeSource, PmbMaterial, Scenario, Shape, Simulation, Vec3};
///
/// let dx = 1e-3;
/// let scenario = Scenario {
///     materials: vec![PmbMaterial::new("glass", 2200.0, 14.9e9, Failure::CriticalStretch(5e-4))],
///     bodies: vec![Body {
///         name: "bar".into(),
///         material: 0,
///         horizon: 3.0 * dx,
///         nodes: NodeSource::Lattice {
///             shape: Shape::Box { min: Vec3::zeros(), max: Vec3::new(20.0 * dx, 4.0 * dx, 4.0 * dx) },
///             spacing: dx,
///             anchor: None,
///         },
///         initial_velocity: [0.0; 3],
///     }],
///     ..Default::default()
/// };
/// let mut sim = Simulation::new(&scenario, 2)?;
/// // Kick one node: the bar answers, and its momentum stays what the kick gave it.
/// sim.nodes_mut().velocity[0] = [-1.0, 0.0, 0.0];
/// sim.refresh();
/// let p0 = sim.observables().momentum[0];
/// sim.run(50);
/// let o = sim.observables();
/// assert!(o.strain_energy > 0.0);
/// assert!((o.momentum[0] / p0 - 1.0).abs() < 1e-12);
/// # Ok::<(), peri_core::CoreError>(())
/// ```
pub struct Simulation {
    nodes: Nodes,
    bonds: BondFamilies,
    pairs: Vec<PairProperties>,
    kernel: PairKernel,
    /// Kinematic constraints, indexed by `Nodes::constraint − 1`.
    held: Vec<Held>,
    /// How the constraints' velocities and the loads go in time.
    timed: Timed,
    /// The step's node ranges, one parallel task each.
    chunks: Vec<Range<usize>>,
    /// Per chunk: the largest least stretch of its nodes this step, the largest
    /// (K_bonds + K_contact)/ρ of a node in contact [1/s²], and 1 if one of its nodes
    /// lost a bond this step (else 0).
    chunk_max: Vec<[f64; 3]>,
    /// The least stretches being computed, swapped with `Nodes::s_min` after each pass.
    s_min_next: Vec<f64>,
    /// Per owned node: whether its contact candidates that were bonded at the last build
    /// may hold one whose bond has broken since: it lost a bond since the build, and the
    /// contact force has not found them all still bonded after ([`ShortRangeContact::force`]).
    broke: Vec<bool>,
    /// Per owned node: whether its family holds no live bond, so that its bond force, +0,
    /// need not be computed (debris: the pass would read every weight of every family at
    /// every step). Set from the weights at the build and wherever they are put back
    /// ([`Simulation::find_dead`]), and in the pass when a node loses its last bond.
    dead: Vec<bool>,
    /// Where the step follows the contacts (else empty), per owned node: Σ_j c β V_j/|ξ|
    /// over its live bonds [N/m⁴], summed again whenever it loses one.
    bond_stiffness: Vec<f64>,
    /// When the first bond broke [s] (the end of its step), once one has.
    first_break: Option<f64>,
    clock: Clock,
    laws: Laws,
    /// The LPS part, where some material is LPS: per node m, θ and the force coefficients.
    lps: Option<Lps>,
    contact: Option<ShortRangeContact>,
    rigid: RigidBodies,
    ranks: Ranks,
    pool: Arc<rayon::ThreadPool>,
    /// Warnings raised while building.
    warnings: Vec<String>,
    /// Wall time spent building the bond families [s].
    family_build_s: f64,
    /// Wall time in contact-list upkeep: the staleness checks and the rebuilds [s].
    contact_build_s: f64,
    /// Bond ends each cut (pre-crack, notch) removed at the build, by name.
    cuts: Vec<(String, u64)>,
    /// The step's guard against states that are no longer physics.
    guard: Guard,
    /// Per owned node: the substeps in which it takes the rigid bodies' pushes in the
    /// next step ([`crate::bodies::substeps`]; 1 away from them).
    substeps: Vec<u8>,
    /// Per owned node: its energy ledger, columns [`ledger::HELD`] … [`ledger::DAMPED`] [J].
    ledger: Vec<[f64; 4]>,
    /// The ledger's part that is the same on every rank: the work of the indenters on the
    /// nodes since the build, and the kinetic energy given to (less that taken from)
    /// impactors put back for another impact [J].
    rigid_work: f64,
    /// The total energy (kinetic, strain, contact) once built [J], or once edited before
    /// the first step ([`Self::refresh`]).
    initial_energy: f64,
    /// With the relaxation solver, its state: each step is then a load step.
    relax: Option<relax::Relax>,
}

/// How prescribed velocities and loads go in time. All of it follows from the scenario
/// and the time (a checkpoint needs none of it but the velocities held, which the nodes
/// carry).
#[derive(Debug, Default)]
struct Timed {
    /// Per kinematic constraint, how its velocity goes.
    motions: Vec<Motion>,
    /// The amplitudes of the loads that vary, indexed by `Nodes::load_amplitude − 1`.
    amplitudes: Vec<Amplitude>,
    /// Per amplitude: its factor at the start of the step and at its end (where the last
    /// force pass evaluated the loads).
    factors: Vec<[f64; 2]>,
    /// What each body force and traction loads (over every rank).
    loads: Vec<BodyLoad>,
    /// The factor on every body force and traction: 1, but at the trough of a fatigue
    /// cycle its load ratio.
    level: f64,
}

/// Time and steps.
#[derive(Debug, Clone, Copy, Default)]
struct Clock {
    /// The time step Δt of the next step [s].
    dt: f64,
    /// The step the scenario's rule gives from the bond-only estimate [s]: the step of a
    /// run whose nodes touch nowhere, and the most an adaptive step can be.
    base_dt: f64,
    /// The stable step estimate of the bonds alone, min_i Δt_crit,i [s].
    stable_dt: f64,
    /// With `timestep = auto` and contact on: the safety factor, and Δt follows the
    /// contacts from step to step ([`Clock::follow_contacts`]).
    adaptive: Option<f64>,
    /// The smallest and largest step taken [s] (∞ and 0 before the first).
    dt_taken: (f64, f64),
    /// Simulated time [s].
    time: f64,
    /// Steps taken.
    step: u64,
}

impl Clock {
    /// After a force pass whose stiffest node in contact has (K_bonds + K_contact)/ρ =
    /// `stiffest` [1/s²] (0 with none): an adaptive step becomes safety × the least of
    /// the bond-only estimate and sqrt(2/stiffest). Contact springs are up to five times
    /// stiffer than the bonds they replace, so compacted debris needs a shorter step than
    /// the intact body; a body that touches nothing keeps the bond-only step.
    fn follow_contacts(&mut self, stiffest: f64) {
        let Some(safety) = self.adaptive else {
            return;
        };
        let bonds = 2.0 / (self.stable_dt * self.stable_dt);
        self.dt = safety * (2.0 / stiffest.max(bonds)).sqrt();
    }

    /// Counts a step of `dt` [s] taken.
    fn took(&mut self, dt: f64) {
        self.time += dt;
        self.step += 1;
        self.dt_taken = (self.dt_taken.0.min(dt), self.dt_taken.1.max(dt));
    }
}

/// This process's place among the ranks of a run (one rank: [`crate::comm::Solo`]).
struct Ranks {
    comm: Arc<dyn Comm>,
    halo: Halo,
    /// Nodes of the whole model, over all ranks.
    global_nodes: u64,
    /// Bond ends of the whole model, over all ranks.
    global_bond_ends: u64,
    /// Time spent in the step's exchanges and reductions (waiting for the other ranks
    /// included) [s].
    comm_s: f64,
}

impl Simulation {
    /// How this run talks to the other ranks ([`crate::comm::Solo`] on one process).
    pub fn comm(&self) -> &dyn Comm {
        &*self.ranks.comm
    }

    /// Seconds this rank has spent in the step's exchanges and reductions, waiting for the
    /// other ranks included (next to nothing on one process).
    pub fn comm_seconds(&self) -> f64 {
        self.ranks.comm_s
    }

    /// Nodes of the whole model, over all ranks ([`Nodes::n_owned`] counts this rank's).
    pub fn global_nodes(&self) -> u64 {
        self.ranks.global_nodes
    }

    /// Bond ends of the whole model, over all ranks.
    pub fn global_bond_ends(&self) -> u64 {
        self.ranks.global_bond_ends
    }

    /// The node arrays: this rank's nodes, then its ghosts.
    pub fn nodes(&self) -> &Nodes {
        &self.nodes
    }

    /// Mutable node arrays, for setting up a state by hand; call [`Simulation::refresh`]
    /// afterwards. Changing array lengths is not allowed and will panic in the next step.
    pub fn nodes_mut(&mut self) -> &mut Nodes {
        &mut self.nodes
    }

    /// The bond families.
    pub fn bonds(&self) -> &BondFamilies {
        &self.bonds
    }

    /// The bond properties of each pair of bond classes.
    pub fn pairs(&self) -> &[PairProperties] {
        &self.pairs
    }

    /// The kinematic constraints, indexed by `Nodes::constraint − 1`.
    pub fn held(&self) -> &[Held] {
        &self.held
    }

    /// What each body force and traction condition loads at amplitude 1, in deck order.
    pub fn body_loads(&self) -> &[BodyLoad] {
        &self.timed.loads
    }

    /// The time step Δt of the next step [s]. With `timestep = auto` and contact on it
    /// follows the contacts from step to step (see [`Simulation::adaptive_dt`]).
    pub fn dt(&self) -> f64 {
        self.clock.dt
    }

    /// The step the scenario's rule gives from the bond-only stable estimate [s]: the
    /// step of a run whose nodes touch nowhere, and the most an adaptive step can be.
    pub fn base_dt(&self) -> f64 {
        self.clock.base_dt
    }

    /// Whether the time step follows the contacts (`timestep = auto` with contact on):
    /// safety × the stable step of the stiffest node in contact, bonds and contact
    /// springs together, or the bond-only step where nothing touches.
    pub fn adaptive_dt(&self) -> bool {
        self.clock.adaptive.is_some()
    }

    /// The smallest and largest step taken so far [s], `None` before the first.
    pub fn dt_range(&self) -> Option<(f64, f64)> {
        (self.clock.step > 0 && self.clock.dt_taken.1 > 0.0).then_some(self.clock.dt_taken)
    }

    /// The stable step estimate of the bonds alone, min_i Δt_crit,i [s].
    pub fn stable_dt(&self) -> f64 {
        self.clock.stable_dt
    }

    /// Simulated time [s].
    pub fn time(&self) -> f64 {
        self.clock.time
    }

    /// Steps taken.
    pub fn step_count(&self) -> u64 {
        self.clock.step
    }

    /// Warnings raised while building (e.g. a fixed step above the stable estimate).
    pub fn warnings(&self) -> &[String] {
        &self.warnings
    }

    /// Bytes of node arrays per node, owned or ghost.
    pub const BYTES_PER_NODE: usize = 3 * 8 // reference
        + 4 * 8 // state
        + 3 * 8 * 3 // velocity, acceleration, body force
        + 8 * 4 // density, s_min twice, family weight
        + 8 // global id
        + 1 + 2 + 2 + 1; // constraint, material, body, class

    /// Bytes held by the node and bond arrays (an estimate of the run's memory).
    pub fn memory_bytes(&self) -> usize {
        self.bonds.bytes() + self.nodes.len() * Self::BYTES_PER_NODE
    }

    /// Wall time spent building the bond families [s].
    pub fn family_build_seconds(&self) -> f64 {
        self.family_build_s
    }

    /// Wall time spent keeping the contact lists up to date, checks and rebuilds [s]
    /// (the contact forces themselves are part of the bond pass).
    pub fn contact_build_seconds(&self) -> f64 {
        self.contact_build_s
    }

    /// Bond ends each cut removed when the families were built: the pre-cracks in deck
    /// order, then each notch (a shape subtracted from a body), by name.
    pub fn cut_bond_ends(&self) -> &[(String, u64)] {
        &self.cuts
    }

    /// The records of the impacts finished so far, in the order they ended.
    pub fn impact_records(&self) -> &[ImpactRecord] {
        &self.rigid.records
    }

    /// Whether the run is over because its scenario stops after the impacts and every
    /// scheduled impact is done: [`Self::run`] then steps no more.
    pub fn stopped_after_impacts(&self) -> bool {
        self.rigid.stop_after_impacts && self.schedules_finished()
    }

    /// Whether every impactor has made all its impacts (true with none; one without a
    /// schedule makes one).
    pub fn schedules_finished(&self) -> bool {
        self.rigid.schedules_finished()
    }

    /// The impactors now.
    pub fn impactors(&self) -> &[RigidState] {
        &self.rigid.impactors
    }

    /// When impactor `k`, flying on at its velocity now, first reaches a node [s from
    /// now], looked for up to `within` [s]: `None` if it reaches none by then (or does not
    /// move). Steps of a quarter of the least node spacing of flight, then bisection to
    /// 1e-3 of one; a scan of this rank's nodes per try, for checking a deck before it
    /// runs.
    pub fn first_touch(&self, k: usize, within: f64) -> Option<f64> {
        let rb = self.rigid.impactors.get(k)?;
        let (v, speed) = (rb.velocity, crate::geometry::norm(rb.velocity));
        if speed == 0.0 || within.is_nan() || within <= 0.0 {
            return None;
        }
        let n = self.nodes.n_owned;
        let touches = |t: f64| {
            let at = [0, 1, 2].map(|c| rb.position[c] + v[c] * t);
            self.nodes.state[..n]
                .iter()
                .any(|&y| rb.shape.penetration_at(at, y).is_some())
        };
        if touches(0.0) {
            return Some(0.0);
        }
        let h = self.nodes.state[..n]
            .iter()
            .map(|y| y[3].cbrt())
            .fold(f64::INFINITY, f64::min);
        let step = 0.25 * h / speed;
        let tries = ((within / step).ceil() as u64).min(1_000_000);
        let (mut lo, mut hi) = (0.0, None);
        for i in 1..=tries {
            let t = (i as f64 * step).min(within);
            if touches(t) {
                hi = Some(t);
                break;
            }
            lo = t;
        }
        let mut hi = hi?;
        while hi - lo > 1e-3 * step {
            let mid = 0.5 * (lo + hi);
            if touches(mid) {
                hi = mid;
            } else {
                lo = mid;
            }
        }
        Some(hi)
    }

    /// Every rigid body's shape and position now [m], for drawing: the impactors, then
    /// the supports, then the indenters, each in scenario order.
    pub fn rigid_bodies(&self) -> Vec<(RigidShape, [f64; 3])> {
        self.rigid.shapes()
    }

    /// The indenters now, with their reactions.
    pub fn indenters(&self) -> &[IndenterState] {
        &self.rigid.indenters
    }

    /// How often the contact pair list was rebuilt (0 with contact off).
    pub fn contact_rebuilds(&self) -> u64 {
        self.contact.as_ref().map_or(0, |c| c.rebuilds)
    }

    /// When the first bond broke [s]: the end of the step in which a bond of any node was
    /// first found past its threshold; `None` while none has broken.
    pub fn first_break_time(&self) -> Option<f64> {
        self.first_break
    }

    /// The instruction set the bond loop runs on.
    pub fn isa(&self) -> Isa {
        self.kernel.isa
    }

    /// Runs the bond loop on `isa` from now on; every path gives the same bits, so this
    /// changes only speed. Fails if this CPU lacks the instructions.
    pub fn set_isa(&mut self, isa: Isa) -> Result<()> {
        if !isa.supported() {
            let names: Vec<&str> = Isa::available().iter().map(|i| i.name()).collect();
            return Err(CoreError::UnsupportedIsa {
                isa,
                available: names.join(", "),
            });
        }
        self.kernel.isa = isa;
        Ok(())
    }

    /// Worker threads in use.
    pub fn threads(&self) -> usize {
        self.pool.current_num_threads()
    }

    /// Why the run stopped early, if a bond or fatigue law failed: `run` then does
    /// nothing more.
    pub fn law_error(&self) -> Option<&str> {
        self.laws.error.first.as_deref()
    }

    /// Load cycles ended so far (see [`Simulation::end_cycle`]).
    pub fn cycles(&self) -> u64 {
        self.laws.cycles
    }

    /// Remaining fatigue life λ of each bond end (empty without fatigue).
    pub fn bond_life(&self) -> &[f64] {
        &self.laws.life
    }

    /// Replaces the contact ghosts (see [`Halo::install_contact_ghosts`]) and sizes the
    /// per-node scratch that follows the node count, `s_min_next`, to match.
    fn install_contact_ghosts(&mut self, lists: &[Vec<u32>]) {
        let r = &mut self.ranks;
        r.halo
            .install_contact_ghosts(&mut self.nodes, lists, &*r.comm);
        self.s_min_next.resize(self.nodes.len(), 0.0);
    }
}
