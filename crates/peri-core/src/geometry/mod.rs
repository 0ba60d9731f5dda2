//! Geometry: solid shapes for filling bodies and selecting regions ([`shape`]), the cubic
//! lattice that fills them ([`lattice`]), and the shapes of rigid bodies with their
//! penetration depth ([`rigid_shape`]). Pure functions of positions: no run-time state.

pub mod element;
pub mod lattice;
pub mod rigid_shape;
pub mod shape;
pub mod surface;

pub use element::{volume_centroid, ElementFault, ElementKind};
pub use rigid_shape::RigidShape;
pub use shape::{Shape, Vec3};
pub use surface::{Hole, PointSet, Surface, SurfaceReport};

/// |v| of a 3-vector.
#[inline]
pub(crate) fn norm(v: [f64; 3]) -> f64 {
    dot(v, v).sqrt()
}

/// a · b of two 3-vectors.
#[inline]
pub(crate) fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}
