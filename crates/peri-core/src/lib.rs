//! peri-core: the model and the physics of peri, a peridynamics code for impact damage
//! and fracture after Silling & Askari, "Peridynamic modeling of impact damage" (2004).
//!
//! Nodes interact through bonds within a horizon δ; a bond's force follows the prototype
//! microelastic brittle (PMB) law and breaks, irreversibly, past a critical stretch. This
//! crate holds the state and the step and nothing else: no parsing, no files, no plugins.
//!
//! - [`scenario`]: the input, plain data ([`Scenario`]).
//! - [`geometry`], [`lattice`]: shapes and filling them with nodes.
//! - [`neighbour_grid`], [`bond_family`], [`partial_volume`]: finding and storing bonds.
//! - [`material`], `pmb`: bond properties per material pair and the PMB force;
//!   [`bond_law`]: other bond laws and fatigue (how plugins reach the step).
//! - `velocity_verlet`, [`boundary`]: time integration and boundary conditions.
//! - [`short_range_contact`]: repulsion between nodes without a live bond.
//! - [`rigid_body`]: rigid impactors, supports and indenters pushing nodes by penalty
//!   contact; [`impact_schedule`]: repeated impacts.
//! - [`simulation`]: building and stepping ([`Simulation`]), and observables.
//! - [`decomposition`]: regions and ghosts for distributed runs (bisection by bond ends).
//! - [`exact_sum`]: an order-independent exact sum, for reductions across processes.
//! - [`comm`]: what a distributed run needs of MPI (the backend lives in the CLI);
//!   `halo`: one rank's part of the model, its ghosts and their exchange.
//!
//! Units are SI throughout ([`units`]).

pub mod bond_family;
pub mod bond_law;
pub mod boundary;
mod checkpoint;
pub mod comm;
pub mod decomposition;
pub mod error;
pub mod exact_sum;
pub mod geometry;
mod halo;
pub mod impact_schedule;
pub mod lattice;
pub mod material;
mod mixed;
pub mod neighbour_grid;
pub mod nodes;
pub mod partial_volume;
mod pmb;
pub mod rigid_body;
pub mod scenario;
pub mod short_range_contact;
pub mod simulation;
pub mod units;
mod velocity_verlet;

pub use bond_law::{BondBatch, BondLaw, CycleBatch, Fatigue, FatigueLaw, Law};
pub use boundary::{BoundaryCondition, PreCrack};
pub use error::{CoreError, Result};
pub use geometry::{Shape, Vec3};
pub use impact_schedule::{ImpactRecord, Rest, Schedule};
pub use material::{Failure, Interface, PairProperties, PmbMaterial, Stiffness};
pub use nodes::Nodes;
pub use rigid_body::{
    Impactor, Indenter, IndenterState, RigidShape, RigidState, Support, Waypoint,
};
pub use scenario::{Body, NodeSource, Scenario, Timestep};
pub use short_range_contact::ContactSettings;
pub use simulation::{Held, Observables, Simulation};
