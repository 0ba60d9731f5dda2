//! Bonds: found on a neighbour grid ([`neighbour_grid`]), stored from both ends in CSR
//! families ([`family`]), weighted by the partial volume of the far node's cell
//! ([`partial_volume`]), optionally rescaled near free surfaces ([`surface_correction`]);
//! [`stiffness`] sums a family's Σ c·β/|ξ|·V, which the stable step, the default penalty
//! and the surface correction all need.

pub mod family;
pub mod neighbour_grid;
pub mod partial_volume;
pub(crate) mod stiffness;
pub(crate) mod surface_correction;

pub use family::{BondFamilies, WEIGHT_ONE};
pub use neighbour_grid::NeighbourGrid;
