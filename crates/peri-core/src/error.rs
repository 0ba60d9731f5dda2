//! The one error type of peri-core: every way a scenario can be refused.

use thiserror::Error;

/// Why a scenario could not be turned into a simulation.
///
/// Every variant names the quantity (and the body or material it belongs to) and the
/// offending value, so a front end can point the user at the fix.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum CoreError {
    /// A quantity that must be strictly positive and finite was not.
    #[error("{what} must be positive and finite, got {value:e}")]
    NotPositive {
        /// The quantity, with its owner and unit, e.g. "density of material `glass` [kg/m^3]".
        what: String,
        /// The value given.
        value: f64,
    },
    /// A quantity that must be finite (NaN or infinity given).
    #[error("{what} must be finite, got {value}")]
    NotFinite {
        /// The quantity, with its owner and unit.
        what: String,
        /// The value given.
        value: f64,
    },
    /// A quantity outside its valid range.
    #[error("{what} must be {range}, got {value:e}")]
    OutOfRange {
        /// The quantity, with its owner and unit.
        what: String,
        /// The valid range in words, e.g. "in [0, 1)".
        range: &'static str,
        /// The value given.
        value: f64,
    },
    /// The horizon does not reach the nearest neighbour.
    #[error(
        "horizon {horizon:e} m of body `{body}` is smaller than its lattice spacing {spacing:e} m: \
         no bonds would form; use a horizon of about 3 × spacing"
    )]
    HorizonBelowSpacing {
        /// Body name.
        body: String,
        /// Horizon δ [m].
        horizon: f64,
        /// Lattice spacing Δx [m].
        spacing: f64,
    },
    /// A body whose shape holds no node.
    #[error("body `{body}` has no nodes: {why}")]
    EmptyBody {
        /// Body name.
        body: String,
        /// Why, with the fix.
        why: String,
    },
    /// A shape without finite bounds used where a lattice must fill it.
    #[error("the shape of body `{body}` is unbounded (a half-space?): intersect it with a box")]
    UnboundedShape {
        /// Body name.
        body: String,
    },
    /// An index referring to something that does not exist.
    #[error("{what} refers to {kind} #{index}, but only {count} exist")]
    BadIndex {
        /// Where the reference was found.
        what: String,
        /// The part of the scenario it was found in, where one can be named.
        place: Option<Place>,
        /// What kind of thing it refers to ("material", "body").
        kind: &'static str,
        /// The index given.
        index: usize,
        /// How many there are.
        count: usize,
    },
    /// Arrays that must have equal length do not.
    #[error("{what}: {left} has {left_len} entries but {right} has {right_len}")]
    LengthMismatch {
        /// Where.
        what: String,
        /// The part of the scenario it was found in, where one can be named.
        place: Option<Place>,
        /// First array.
        left: &'static str,
        /// Its length.
        left_len: usize,
        /// Second array.
        right: &'static str,
        /// Its length.
        right_len: usize,
    },
    /// A capacity limit of the storage layout was exceeded.
    #[error("{what}: {count} exceeds the limit of {limit}; {fix}")]
    TooMany {
        /// What overflowed.
        what: &'static str,
        /// How many were asked for.
        count: usize,
        /// The limit.
        limit: usize,
        /// How to get under it.
        fix: &'static str,
        /// The part of the scenario that went past it, where one can be named (none
        /// for a model too large as a whole).
        place: Option<Place>,
    },
    /// A boundary condition whose region holds no node.
    #[error("boundary condition {} (in deck order) selects no node: its region misses every body", index + 1)]
    EmptyRegion {
        /// Position of the condition in the scenario's list.
        index: usize,
    },
    /// Two loads that vary in time with different amplitudes act on one node.
    #[error("boundary conditions {} and {} (in deck order) both load node {node} but follow different amplitudes: a node takes loads of one amplitude only", first + 1, second + 1)]
    AmplitudesOverlap {
        /// Position of the first condition in the scenario's list.
        first: usize,
        /// Position of the second.
        second: usize,
        /// The node's global number (as in output frames).
        node: u64,
    },
    /// `timestep = auto` with no bond anywhere to estimate it from.
    #[error("no node has a bond, so no stable timestep can be estimated: give a fixed timestep")]
    NoStableStep,
    /// An impactor whose volume holds nodes at the start.
    #[error("impactor `{name}` starts inside a body ({nodes} nodes lie within it): move it clear of the target")]
    ImpactorInsideBody {
        /// Impactor name.
        name: String,
        /// How many nodes it holds.
        nodes: usize,
    },
    /// An impactor that starts reaching into a support.
    #[error("impactor `{impactor}` starts inside support `{support}` (by {depth:e} m): move it clear, or the support's penalty launches it")]
    ImpactorInSupport {
        /// Impactor name.
        impactor: String,
        /// Support name.
        support: String,
        /// How deep its deepest point lies [m].
        depth: f64,
    },
    /// A support or indenter whose volume holds nodes at the start.
    #[error("{kind} `{name}` starts inside a body ({nodes} nodes lie within it, e.g. node {example} of the model, in body `{body}`): move it clear of the material, or its penalty spring launches those nodes")]
    RigidInsideBody {
        /// "support" or "indenter".
        kind: &'static str,
        /// Its name.
        name: String,
        /// How many nodes it holds.
        nodes: usize,
        /// The global number of one of them (as in output frames).
        example: u64,
        /// That node's body.
        body: String,
    },
    /// Two nodes at the same place (or nearly: closer than a thousandth of a spacing).
    #[error("node {a} of body `{body_a}` and node {b} of body `{body_b}` are {distance:e} m apart, at ({x:e}, {y:e}, {z:e}) m: nodes must not coincide; remove the duplicate")]
    CoincidentNodes {
        /// Body of the first.
        body_a: String,
        /// Its number within its body (from 0, in the order of its node file).
        a: usize,
        /// Body of the second.
        body_b: String,
        /// Its number within its body.
        b: usize,
        /// Their distance [m].
        distance: f64,
        /// The first's position, x [m].
        x: f64,
        /// y [m].
        y: f64,
        /// z [m].
        z: f64,
    },
    /// A time step that is zero or not finite.
    #[error("the time step came out as {dt:e} s ({why}); check the nodes' volumes and the materials' moduli, or give a fixed `timestep`")]
    BadTimestep {
        /// The step [s].
        dt: f64,
        /// How it came about.
        why: &'static str,
    },
    /// A rigid body that cannot be used as given.
    #[error("{what}: {why}")]
    BadRigidBody {
        /// The rigid body, e.g. "impactor `hammer`".
        what: String,
        /// What is wrong, with the fix.
        why: &'static str,
    },
    /// A material whose parts do not go together.
    #[error("{what}: {why}")]
    BadMaterial {
        /// The material, e.g. "material `steel`".
        what: String,
        /// What is wrong, with the fix.
        why: String,
    },
    /// A solver that cannot run this scenario as given.
    #[error("the relaxation solver: {why}")]
    BadSolver {
        /// What is wrong, with the fix.
        why: String,
    },
    /// The worker threads could not be started.
    #[error("cannot start {threads} worker threads (0 = one per core): {reason}; ask for fewer")]
    ThreadPool {
        /// Threads asked for.
        threads: usize,
        /// The system's reason.
        reason: String,
    },
    /// An instruction set was asked for that this CPU does not have.
    #[error("this CPU cannot run the {isa} bond loop; it runs: {available}")]
    UnsupportedIsa {
        /// The path asked for.
        isa: crate::Isa,
        /// The paths this CPU runs, by name.
        available: String,
    },
    /// A bond found from one end only: a defect in peri, never the deck's fault.
    #[error(
        "some bond was found from one of its ends only, which would break momentum balance; \
         this is a defect in peri: please report it with the deck"
    )]
    AsymmetricBonds,
    /// A surface, mesh or set that cannot be used as given.
    #[error("{what}: {why}")]
    BadGeometry {
        /// The surface, mesh or set.
        what: String,
        /// What is wrong with it.
        why: String,
    },
    /// The scenario has no nodes at all.
    #[error("the scenario has no bodies with nodes: add at least one body")]
    NoNodes,
    /// The model cannot be split over the ranks of a distributed run.
    #[error("cannot split the model over {ranks} MPI ranks: {why}")]
    Ranks {
        /// Ranks in the job.
        ranks: usize,
        /// Why, with the fix.
        why: String,
    },
}

/// Result with [`CoreError`].
pub type Result<T> = std::result::Result<T, CoreError>;

/// Checks that `value` is finite and > 0.
pub(crate) fn positive(what: impl FnOnce() -> String, value: f64) -> Result<f64> {
    if value.is_finite() && value > 0.0 {
        Ok(value)
    } else {
        Err(CoreError::NotPositive {
            what: what(),
            value,
        })
    }
}

/// Checks that `value` is finite.
pub(crate) fn finite(what: impl FnOnce() -> String, value: f64) -> Result<f64> {
    if value.is_finite() {
        Ok(value)
    } else {
        Err(CoreError::NotFinite {
            what: what(),
            value,
        })
    }
}

/// Checks that every component of a vector is finite.
pub(crate) fn finite3(what: impl Fn() -> String, v: [f64; 3]) -> Result<[f64; 3]> {
    for c in v {
        finite(&what, c)?;
    }
    Ok(v)
}

/// A part of a scenario an error is about, for a front end to point at what caused it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Place {
    /// A body, by name.
    Body(String),
    /// A boundary condition, by its position in the scenario's list.
    Condition(usize),
    /// An impactor, by name.
    Impactor(String),
    /// A support, by name.
    Support(String),
    /// An indenter, by name.
    Indenter(String),
}

impl CoreError {
    /// The part of the scenario the error is about, where it names one.
    pub fn place(&self) -> Option<Place> {
        use CoreError as E;
        match self {
            E::EmptyBody { body, .. }
            | E::HorizonBelowSpacing { body, .. }
            | E::UnboundedShape { body }
            | E::CoincidentNodes { body_a: body, .. } => Some(Place::Body(body.clone())),
            E::ImpactorInsideBody { name, .. } | E::ImpactorInSupport { impactor: name, .. } => {
                Some(Place::Impactor(name.clone()))
            }
            E::RigidInsideBody {
                kind: "support",
                name,
                ..
            } => Some(Place::Support(name.clone())),
            E::RigidInsideBody { name, .. } => Some(Place::Indenter(name.clone())),
            E::EmptyRegion { index } => Some(Place::Condition(*index)),
            E::AmplitudesOverlap { second, .. } => Some(Place::Condition(*second)),
            E::TooMany { place, .. }
            | E::BadIndex { place, .. }
            | E::LengthMismatch { place, .. } => place.clone(),
            _ => None,
        }
    }
}
