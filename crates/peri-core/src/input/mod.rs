//! The input to a simulation: materials, bodies, interfaces, boundary conditions, rigid
//! bodies and their schedules, contact, the time step.
//!
//! A [`Scenario`] is plain data; front ends (the deck language, tests) build it, and
//! [`crate::Simulation::new`] checks every number in it and turns it into nodes and bonds.
//! Nothing here depends on run-time state: input types import only [`crate::geometry`],
//! [`crate::error`] and each other.

pub mod bond_law;
pub mod boundary;
pub mod contact;
pub mod material;
pub mod rigid;
pub mod schedule;

pub use bond_law::{
    BondBatch, BondLaw, CycleBatch, Fatigue, FatigueLaw, Law, LawEnergy, NodeBatch,
};
pub use boundary::{Amplitude, BoundaryCondition, PreCrack};
pub use contact::ContactSettings;
pub use material::{Failure, Influence, Interface, Lps, PmbMaterial, Stiffness};
pub use rigid::{Impactor, Indenter, Support, Waypoint};
pub use schedule::{ImpactEnd, RelaxedRest, Rest, Schedule};

use crate::geometry::{Shape, Vec3};

/// Where a body's nodes come from.
#[derive(Debug, Clone, PartialEq)]
pub enum NodeSource {
    /// A simple cubic lattice filling a shape; each node's volume is spacing³.
    Lattice {
        /// The region filled.
        shape: Shape,
        /// Lattice spacing Δx [m], > 0.
        spacing: f64,
        /// A lattice point [m]; default: the shape's lower bound plus Δx/2 in each axis.
        anchor: Option<Vec3>,
    },
    /// Nodes given one by one (non-uniform grids, nodes made by other tools).
    Explicit {
        /// Reference positions [m].
        positions: Vec<[f64; 3]>,
        /// Volumes [m³], > 0, one per position.
        volumes: Vec<f64>,
    },
}

/// A deformable body: one material, one horizon, a set of nodes.
#[derive(Debug, Clone, PartialEq)]
pub struct Body {
    /// Name, for messages.
    pub name: String,
    /// Index into [`Scenario::materials`].
    pub material: usize,
    /// Horizon δ [m], > 0 and ≥ the lattice spacing.
    pub horizon: f64,
    /// The nodes.
    pub nodes: NodeSource,
    /// Initial velocity of the whole body [m/s].
    pub initial_velocity: [f64; 3],
}

/// When a bond found past its threshold stops acting, and when its stretch stops counting
/// in its nodes' least stretch s_min (which sets the next step's thresholds).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum BreakOrder {
    /// As EMU and LAMMPS' PERI package do: the bond still pulls in the step in which its
    /// stretch is found past the threshold, and that stretch counts in s_min; it is gone
    /// from the next step on. (The threshold itself is last step's.)
    #[default]
    NextStep,
    /// The bond carries no force from the step in which it breaks, and leaves s_min at
    /// once (peri's rule before December 2026): the break a step earlier.
    SameStep,
}

/// How a node integrates the pushes of rigid bodies (impactors, supports, indenters).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum RigidContact {
    /// In substeps of the time step, as many as keep the penalty spring to 0.25 rad each
    /// (see `bodies::substeps`): accurate, and no energy from squeezed nodes.
    #[default]
    Substeps,
    /// Once per step, with the bonds (LAMMPS' `fix indent`): at the default penalty about
    /// 1 rad per step, which stiffens the contact and lets squeezed nodes gain energy.
    PlainStep,
}

/// How the time step is chosen.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Timestep {
    /// `safety × min_i Δt_crit,i` (Silling & Askari 2005); safety in (0, 1].
    Auto {
        /// Safety factor, in (0, 1].
        safety: f64,
    },
    /// A fixed step Δt [s], > 0. Above the stable estimate it is allowed, with a warning.
    Fixed(f64),
}

/// How the model is advanced.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum Solver {
    /// Explicit dynamics: velocity Verlet at the stable step (seed eq. 16).
    #[default]
    Explicit,
    /// Quasi-static loading by adaptive dynamic relaxation (Kilic & Madenci 2010): each
    /// step of the run is a load step, relaxed to equilibrium.
    Relaxation(Relaxation),
}

/// Adaptive dynamic relaxation: the load history goes in load steps of `load_step` [s];
/// in each, the prescribed velocities move their nodes by what they integrate to over
/// the step, the indenters go to where their paths are at its end and the loads take
/// their amplitudes' values there. The model is then relaxed to equilibrium; bonds past
/// their thresholds break, and it is relaxed again until none does.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Relaxation {
    /// A relaxation has converged when the Euclidean norm of the nodes' residual forces
    /// is at most this times that of the applied loads (body forces, the reactions of the
    /// kinematic conditions, the rigid bodies' pushes); in (0, 1).
    pub tolerance: f64,
    /// The most iterations one relaxation may take; past it the run stops with a fault.
    pub max_iterations: u64,
    /// The load step: the time of the load history one step of the run covers [s], > 0.
    pub load_step: f64,
    /// High-cycle fatigue after the load history: cycles between its end and a fraction
    /// of it, `None` for none.
    pub cycles: Option<Cycling>,
}

/// Fatigue under constant-amplitude cycles, after the load history of a relaxation has
/// brought the model to the peak of the cycle. Each step of the run is then a block of
/// cycles: the model is relaxed at the peak and at the trough (the load history's end
/// with every displacement from the reference, of held components and indenters, and
/// every load times `ratio`), each fatiguing bond's stretch range between the two goes to
/// its fatigue law, and the cycles jump ahead as far as the bond nearest to failure
/// lasts (Silling & Askari 2014): the law is asked what one cycle costs each bond, the
/// block is the least whole number of cycles that spends some bond's life (or the
/// cycles left), and then the law takes that many at once. Bonds that broke change the
/// strains, so the next block relaxes again. The loads stay at the history's end: its
/// time is [`Cycling::start`] for them however far the cycles take the clock.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Cycling {
    /// Cycles to run, ≥ 1.
    pub count: u64,
    /// The trough over the peak, R in [0, 1).
    pub ratio: f64,
    /// When the cycles start: the end of the load history [s].
    pub start: f64,
    /// How long a cycle lasts [s], > 0: the simulated time goes on by this much a cycle,
    /// so that outputs at times follow the cycles (a deck's cycle is its `duration`).
    pub period: f64,
    /// The most cycles one block may take, ≥ 1: 1 runs them cycle by cycle, and
    /// `u64::MAX` lets a block go as far as the bond nearest to failure lasts. A cap
    /// keeps the strain ranges fresh for a law whose cost per cycle is not constant.
    pub max_jump: u64,
}

impl Default for Timestep {
    fn default() -> Self {
        Timestep::Auto { safety: 0.8 }
    }
}

/// Everything a simulation is made from.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Scenario {
    /// Materials, referred to by index.
    pub materials: Vec<PmbMaterial>,
    /// Deformable bodies, referred to by index.
    pub bodies: Vec<Body>,
    /// A–B bond properties overriding the defaults (see [`crate::model::pairs`]).
    pub interfaces: Vec<Interface>,
    /// Pairs of bodies that bond to each other; bodies not listed here only touch.
    pub joins: Vec<[usize; 2]>,
    /// Boundary conditions, applied in order (a later kinematic one wins on overlap).
    pub boundary_conditions: Vec<BoundaryCondition>,
    /// Pre-cracks: bonds crossing them are never made.
    pub pre_cracks: Vec<PreCrack>,
    /// No-fail zones: a bond with an end whose reference position lies in one never
    /// breaks (by stretch or fatigue; a plugin law still decides for itself), as used
    /// where loads are applied so that they cannot tear off the layer they act on.
    pub no_fail: Vec<Shape>,
    /// The time step rule.
    pub timestep: Timestep,
    /// Periodic axes: `periodic[k] = Some([lo, hi])` makes axis k periodic with period
    /// hi − lo [m]; every node must lie in [lo, hi) on that axis and the period must
    /// exceed twice the largest horizon. Nodes near a periodic face bond to ghost images of
    /// the nodes near the opposite face.
    pub periodic: [Option<[f64; 2]>; 3],
    /// Rigid impactors.
    pub impactors: Vec<Impactor>,
    /// Fixed rigid supports.
    pub supports: Vec<Support>,
    /// Rigid bodies moved along a prescribed path.
    pub indenters: Vec<Indenter>,
    /// Short-range contact between nodes not joined by a live bond (crack faces,
    /// fragments, separate bodies); `None` switches it off.
    pub contact: Option<ContactSettings>,
    /// Energy-based surface correction: scales each bond by the mean of its ends' factors
    /// `g = W_bulk / W_i` under uniform expansion, restoring the bulk modulus of nodes near
    /// a free surface. Off by default, as in EMU.
    pub surface_correction: bool,
    /// When a broken bond stops acting ([`BreakOrder::NextStep`], as EMU and LAMMPS, by
    /// default).
    pub break_order: BreakOrder,
    /// How nodes take the rigid bodies' pushes ([`RigidContact::Substeps`] by default).
    pub rigid_contact: RigidContact,
    /// Explicit dynamics or quasi-static relaxation ([`Solver::Explicit`] by default).
    pub solver: Solver,
    /// End the run as soon as every scheduled impactor has made all its impacts, before
    /// the run's length if that comes first (see [`crate::Simulation::run`]).
    pub stop_after_impacts: bool,
}
