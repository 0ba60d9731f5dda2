//! Bonds: found on a neighbour grid ([`neighbour_grid`]), stored from both ends in CSR
//! families ([`family`]), weighted by the partial volume of the far node's cell
//! ([`partial_volume`]), optionally rescaled near free surfaces (`surface_correction`);
//! bonds across a notch are not made (`line_of_sight`);
//! `stiffness` sums a term over a family's bonds (Σ c β V_j/|ξ| and its kin), which the
//! stable step, the default penalty, the surface correction and damage all need.

pub mod family;
pub(crate) mod line_of_sight;
pub mod neighbour_grid;
pub mod partial_volume;
pub(crate) mod stiffness;
pub(crate) mod surface_correction;

pub use family::{BondFamilies, WEIGHT_ONE};
pub use neighbour_grid::NeighbourGrid;
