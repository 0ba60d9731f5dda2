//! peri-core: the model and the physics of peri, a peridynamics code for impact damage
//! and fracture after Silling & Askari, "Peridynamic modeling of impact damage" (2004).
//!
//! Nodes interact through bonds within a horizon δ; a bond's force follows the prototype
//! microelastic brittle (PMB) law and breaks, irreversibly, past a critical stretch. This
//! crate holds the state and the step and nothing else: no parsing, no files, no plugins.
//!
//! One folder a concept, arrows one way (`ARCHITECTURE.md` at the workspace root walks a
//! step through them):
//!
//! - [`input`]: the scenario, plain data ([`Scenario`]), and the law traits plugins reach
//!   the step through ([`BondLaw`], [`FatigueLaw`]);
//! - [`geometry`]: shapes, the lattice that fills them, rigid-body shapes;
//! - [`model`]: nodes, constraints, periodic images, pair properties, bond families;
//! - `forces`: the PMB kernel and the general path for other laws;
//! - `contact`: node–node short-range contact;
//! - [`bodies`]: impactors, supports, indenters and impact schedules at run time;
//! - `integrate`: velocity Verlet and the node chunks the step is shared out in;
//! - [`parallel`]: exact sums, the MPI interface, decomposition and halos;
//! - `checkpoint`: the state's byte codec and one `Persist` implementation per component;
//! - [`simulation`]: [`Simulation`], the owner of those parts, its stages in one file
//!   each (build, step, force pass, fatigue, observables, output fields, checkpoints).
//!
//! ```
//! use peri_core::{Body, Failure, NodeSource, PmbMaterial, Scenario, Shape, Simulation, Vec3};
//!
//! // A 6 mm glass cube on a 1 mm lattice, moving at 1 m/s: momentum stays what it was.
//! let dx = 1e-3;
//! let scenario = Scenario {
//!     materials: vec![PmbMaterial::new("glass", 2200.0, 14.9e9, Failure::CriticalStretch(5e-4))],
//!     bodies: vec![Body {
//!         name: "cube".into(),
//!         material: 0,
//!         horizon: 3.0 * dx,
//!         nodes: NodeSource::Lattice {
//!             shape: Shape::Box { min: Vec3::zeros(), max: Vec3::new(6.0 * dx, 6.0 * dx, 6.0 * dx) },
//!             spacing: dx,
//!             anchor: None,
//!         },
//!         initial_velocity: [1.0, 0.0, 0.0],
//!     }],
//!     ..Default::default()
//! };
//! let mut sim = Simulation::new(&scenario, 1)?;
//! let before = sim.observables().momentum[0];
//! sim.run(10);
//! assert_eq!(sim.step_count(), 10);
//! assert!((sim.observables().momentum[0] / before - 1.0).abs() < 1e-12);
//! # Ok::<(), peri_core::CoreError>(())
//! ```
//!
//! Units are SI throughout ([`units`]).

pub mod bodies;
mod checkpoint;
mod contact;
pub mod error;
mod forces;
pub mod geometry;
pub mod input;
mod integrate;
pub mod model;
pub mod parallel;
pub mod simulation;
pub mod units;

pub use bodies::rigid::{IndenterState, RigidState};
pub use bodies::schedule::{ImpactRecord, Outcome};
pub use checkpoint::Section;
pub use error::{CoreError, Place, Result};
pub use forces::isa::Isa;
pub use geometry::{
    volume_centroid, ElementFault, ElementKind, Hole, PointSet, RigidShape, Shape, Surface,
    SurfaceReport, Vec3,
};
pub use input::{
    Amplitude, Body, BondBatch, BondLaw, BoundaryCondition, BreakOrder, ContactSettings,
    CycleBatch, Cycling, Failure, Fatigue, FatigueLaw, ImpactEnd, Impactor, Indenter, Influence,
    Interface, Law, LawEnergy, Lps, NodeBatch, NodeSource, PmbMaterial, PreCrack, Relaxation,
    RelaxedRest, Rest, RigidContact, Scenario, Schedule, Solver, Stiffness, Support, Timestep,
    Waypoint,
};
pub use model::bonds::partial_volume;
pub use model::constraints::{BodyLoad, Held};
pub use model::fill::{estimate, Footprint};
pub use model::nodes::Nodes;
pub use model::pairs::PairProperties;
pub use parallel::{comm, decomposition, exact_sum};
pub use simulation::{
    EnergyLedger, Field, Observables, RegionLoad, RelaxationReport, Simulation, StateInfo,
};
