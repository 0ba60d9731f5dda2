//! Boundary conditions and pre-cracks.
//!
//! Regions are [`Shape`]s tested against reference positions. Kinematic conditions
//! (fixed, prescribed velocity per component) replace the integrator's update of the
//! components they hold; a body-force density layer is the peridynamic stand-in for a
//! surface traction (seed §8): a traction t over a layer of thickness h is b = t/h.

use crate::error::{finite3, positive, Result};
use crate::geometry::{Shape, Vec3};

/// A condition applied to the nodes whose reference position lies in `region`.
#[derive(Debug, Clone, PartialEq)]
pub enum BoundaryCondition {
    /// Displacement held at zero: velocity 0 in all components.
    Fixed {
        /// Where.
        region: Shape,
    },
    /// Velocity prescribed [m/s] in the components marked `true` (the others stay free,
    /// e.g. a roller or symmetry plane with `[false, false, true]` and velocity 0).
    Velocity {
        /// Where.
        region: Shape,
        /// Prescribed velocity [m/s].
        velocity: [f64; 3],
        /// Which components are prescribed.
        components: [bool; 3],
    },
    /// An external body-force density b [N/m³] added to the equation of motion.
    BodyForce {
        /// Where.
        region: Shape,
        /// Force density [N/m³].
        force_density: [f64; 3],
    },
    /// An initial velocity [m/s] (after the bodies' own initial velocities).
    InitialVelocity {
        /// Where.
        region: Shape,
        /// Velocity at t = 0 [m/s].
        velocity: [f64; 3],
    },
}

impl BoundaryCondition {
    /// The region the condition applies to.
    pub fn region(&self) -> &Shape {
        match self {
            BoundaryCondition::Fixed { region }
            | BoundaryCondition::Velocity { region, .. }
            | BoundaryCondition::BodyForce { region, .. }
            | BoundaryCondition::InitialVelocity { region, .. } => region,
        }
    }

    pub(crate) fn validate(&self, index: usize) -> Result<()> {
        let owner = format!("boundary condition #{index}");
        self.region().validate(&owner)?;
        let v = match self {
            BoundaryCondition::Fixed { .. } => [0.0; 3],
            BoundaryCondition::Velocity { velocity, .. } => *velocity,
            BoundaryCondition::BodyForce { force_density, .. } => *force_density,
            BoundaryCondition::InitialVelocity { velocity, .. } => *velocity,
        };
        finite3(|| format!("value of {owner}"), v).map(|_| ())
    }
}

/// A planar crack present from the start: every bond whose reference segment crosses the
/// parallelogram `origin + a·edge_a + b·edge_b`, a, b ∈ [0, 1], is never created.
#[derive(Debug, Clone, PartialEq)]
pub struct PreCrack {
    /// A corner of the patch [m].
    pub origin: Vec3,
    /// First edge from the corner [m].
    pub edge_a: Vec3,
    /// Second edge from the corner [m], not parallel to the first.
    pub edge_b: Vec3,
}

impl PreCrack {
    pub(crate) fn validate(&self, index: usize) -> Result<()> {
        let what = || format!("pre-crack #{index}");
        for v in [self.origin, self.edge_a, self.edge_b] {
            finite3(|| format!("corner or edge of {}", what()), [v.x, v.y, v.z])?;
        }
        positive(
            || {
                format!(
                    "area of {} (edges must be non-zero and not parallel) [m^2]",
                    what()
                )
            },
            self.edge_a.cross(&self.edge_b).norm(),
        )
        .map(|_| ())
    }

    /// Whether the segment from `p` to `q` passes through the patch.
    pub fn cuts(&self, p: &[f64; 3], q: &[f64; 3]) -> bool {
        let p = Vec3::from(*p);
        let q = Vec3::from(*q);
        let n = self.edge_a.cross(&self.edge_b);
        let dp = (p - self.origin).dot(&n);
        let dq = (q - self.origin).dot(&n);
        if (dp < 0.0) == (dq < 0.0) {
            return false;
        }
        let x = p + (q - p) * (dp / (dp - dq)) - self.origin;
        // Coordinates of x in the (edge_a, edge_b) basis, by the 2×2 normal equations.
        let (aa, ab, bb) = (
            self.edge_a.dot(&self.edge_a),
            self.edge_a.dot(&self.edge_b),
            self.edge_b.dot(&self.edge_b),
        );
        let (xa, xb) = (x.dot(&self.edge_a), x.dot(&self.edge_b));
        let det = aa * bb - ab * ab;
        let u = (xa * bb - xb * ab) / det;
        let v = (xb * aa - xa * ab) / det;
        (0.0..=1.0).contains(&u) && (0.0..=1.0).contains(&v)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_patch_cuts_only_segments_through_it() {
        let c = PreCrack {
            origin: Vec3::new(0.0, 0.0, 0.0),
            edge_a: Vec3::new(0.0, 1.0, 0.0),
            edge_b: Vec3::new(0.0, 0.0, 1.0),
        };
        assert!(c.cuts(&[-0.1, 0.5, 0.5], &[0.1, 0.5, 0.5]));
        assert!(!c.cuts(&[-0.1, 1.5, 0.5], &[0.1, 1.5, 0.5]));
        assert!(!c.cuts(&[0.1, 0.5, 0.5], &[0.2, 0.5, 0.5]));
    }
}
