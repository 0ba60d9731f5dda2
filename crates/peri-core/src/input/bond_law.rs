//! Bond laws other than the built-in PMB, and bond fatigue: the two interfaces through
//! which plugin models (or any other Rust code) reach the step.
//!
//! A [`BondLaw`] turns a batch of bond stretches into scalar bond force densities (and
//! breaks), with per-bond state it owns the meaning of; the host keeps that state, one
//! set of slots per bond *end*. Both ends of a bond see the same stretch, bit for bit,
//! and start from the same state, so a deterministic law keeps the two ends identical.
//! A state-based law also keeps per-node state, which its node pass ([`BondLaw::node`])
//! reduces from the node's family before each step's forces; the bond force then sees
//! the state of both ends, so a law symmetric in them keeps the ends identical too. A
//! law may report the energy of a node's bonds ([`BondLaw::energy`]), which the
//! strain energy and the energy ledger then count.
//! A [`FatigueLaw`] is called at the end of each load cycle with each bond's stretch
//! extremes over the cycle and its remaining life.
//!
//! The core never knows where a law comes from; the `peri` program's plugin host wraps loaded plugins in these
//! traits.

use std::fmt;
use std::sync::Arc;

/// One call's worth of bonds for a [`BondLaw`]: the live bonds of one node of one pair.
pub struct BondBatch<'a> {
    /// Micromodulus c of the bonds' pair [N/m⁶] (from the deck's bulk modulus or given).
    pub micromodulus: f64,
    /// Horizon δ of the pair [m].
    pub horizon: f64,
    /// Stretch s = |ξ+η|/|ξ| − 1 of each bond.
    pub stretch: &'a [f64],
    /// Reference length |ξ| of each bond [m].
    pub length: &'a [f64],
    /// Far volume β V_j of each bond [m³], β the partial-volume factor.
    pub volume: &'a [f64],
    /// Per-bond state, `state_slots` values a bond, bond after bond; read and updated.
    pub state: &'a mut [f64],
    /// The node's state, `node_slots` values, as its node pass left them.
    pub node: &'a [f64],
    /// The far ends' node state, `node_slots` values a bond, bond after bond.
    pub far: &'a [f64],
    /// Out: the scalar bond force density f [N/m⁶] of each bond, positive in tension
    /// (the host applies f β V_j along the deformed bond).
    pub force: &'a mut [f64],
    /// Out: 1 where the bond breaks now (for good), else 0.
    pub broken: &'a mut [u8],
}

/// A node's whole family of one law, for its node pass and its energy: every bond end of
/// the node that follows the law, broken ones with volume 0.
pub struct NodeBatch<'a> {
    /// Micromodulus c of the bonds' pair [N/m⁶].
    pub micromodulus: f64,
    /// Horizon δ of the pair [m].
    pub horizon: f64,
    /// Stretch of each bond.
    pub stretch: &'a [f64],
    /// Reference length |ξ| of each bond [m].
    pub length: &'a [f64],
    /// Far volume β V_j of each bond [m³]; 0 for a broken bond.
    pub volume: &'a [f64],
    /// Per-bond state, `state_slots` values a bond (read only).
    pub state: &'a [f64],
    /// The far ends' node state, `node_slots` a bond (energy only; empty in the node
    /// pass).
    pub far: &'a [f64],
}

/// What a law reports of a node's bonds: their strain energy density now and the work
/// they have dissipated [J/m³].
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct LawEnergy {
    /// Strain energy density held [J/m³] (the node's share of its bonds').
    pub stored: f64,
    /// Work dissipated in the bonds since they were made [J/m³] (plastic flow, damage).
    pub dissipated: f64,
}

/// A material model for bonds. Called from several threads at once on disjoint batches:
/// implementations must be immutable after construction (`Sync`), and should be
/// deterministic, or the two ends of a bond will disagree.
pub trait BondLaw: Send + Sync {
    /// The model's name, for messages.
    fn name(&self) -> &str;
    /// Per-bond state slots (0 for a stateless law); new bonds start at 0.
    fn state_slots(&self) -> usize;
    /// Per-node state slots (0 for a bond-based law); they start at 0.
    fn node_slots(&self) -> usize {
        0
    }
    /// Fills `force` and `broken` for the batch, updating `state`; an error stops the run
    /// with its message.
    fn forces(&self, batch: &mut BondBatch<'_>) -> Result<(), String>;
    /// A state-based law's node pass: the node's state `node` from its family.
    fn node(&self, family: &NodeBatch<'_>, node: &mut [f64]) -> Result<(), String> {
        let _ = (family, node);
        Ok(())
    }
    /// Whether [`BondLaw::energy`] reports energies (asked once, at the build).
    fn knows_energy(&self) -> bool {
        false
    }
    /// The energy of a node's bonds of the law, with `node` its state; `None` when the
    /// law knows none.
    fn energy(&self, family: &NodeBatch<'_>, node: &[f64]) -> Result<Option<LawEnergy>, String> {
        let _ = (family, node);
        Ok(None)
    }
}

/// One call's worth of bonds at the end of a cycle for a [`FatigueLaw`].
pub struct CycleBatch<'a> {
    /// Real load cycles this simulated cycle stands for (≥ 1).
    pub cycles: f64,
    /// Largest stretch of each bond over the cycle.
    pub stretch_max: &'a [f64],
    /// Least stretch of each bond over the cycle.
    pub stretch_min: &'a [f64],
    /// Remaining life λ of each bond (1 when new); read and updated.
    pub life: &'a mut [f64],
    /// Out: 1 where the bond breaks now, else 0.
    pub broken: &'a mut [u8],
}

/// A bond fatigue model, called once per cycle on disjoint batches from several threads.
pub trait FatigueLaw: Send + Sync {
    /// The model's name, for messages.
    fn name(&self) -> &str;
    /// Updates `life` for the cycle and marks the bonds that break.
    fn cycle(&self, batch: &mut CycleBatch<'_>) -> Result<(), String>;
}

/// A shared handle to a law, compared by identity (two handles are equal when they are
/// the same instance), so scenarios holding laws stay comparable and printable.
pub struct Law<T: ?Sized>(pub Arc<T>);

impl<T: ?Sized> Clone for Law<T> {
    fn clone(&self) -> Self {
        Law(Arc::clone(&self.0))
    }
}

impl<T: ?Sized> PartialEq for Law<T> {
    fn eq(&self, other: &Self) -> bool {
        Arc::ptr_eq(&self.0, &other.0)
    }
}

impl fmt::Debug for Law<dyn BondLaw> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "BondLaw({})", self.0.name())
    }
}

impl fmt::Debug for Law<dyn FatigueLaw> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "FatigueLaw({})", self.0.name())
    }
}

/// Fatigue of a material's bonds.
#[derive(Debug, Clone, PartialEq)]
pub struct Fatigue {
    /// The model.
    pub law: Law<dyn FatigueLaw>,
    /// Real cycles each impact of a schedule stands for, ≥ 1.
    pub cycles_per_impact: f64,
}
