//! Boundary conditions and pre-cracks.
//!
//! Regions are [`Shape`]s tested against reference positions. Kinematic conditions
//! (fixed, prescribed velocity per component) replace the integrator's update of the
//! components they hold; a body-force density layer is the peridynamic stand-in for a
//! surface traction (seed §8): a traction t over a layer of thickness h is b = t/h, which
//! is what a [`BoundaryCondition::Traction`] applies to a face's outer layer of nodes.
//! Velocities, body forces and tractions may follow an [`Amplitude`] in time.

use crate::error::{finite, finite3, positive, CoreError, Result};
use crate::geometry::{Shape, Vec3};

/// How a load or prescribed velocity goes in time: the value given times a factor a(t)
/// [1], piecewise linear through points (t [s], a), a jump where two points share a time,
/// the first factor before the first point and the last after the last. No points: a = 1
/// always ([`Amplitude::constant`], the default).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Amplitude {
    points: Vec<[f64; 2]>,
}

impl Amplitude {
    /// a = 1 at every time.
    pub fn constant() -> Self {
        Self::default()
    }

    /// From 0 at t = 0 up to 1 at `rise` [s]; then 1 for `hold` [s] (for ever if `None`),
    /// then down to 0 over `fall` [s] (at once if 0) and 0 after.
    pub fn ramp(rise: f64, hold: Option<f64>, fall: f64) -> Self {
        let mut points = vec![[0.0, 0.0], [rise, 1.0]];
        if let Some(hold) = hold {
            points.push([rise + hold, 1.0]);
            points.push([rise + hold + fall, 0.0]);
        } else if fall > 0.0 {
            points.push([rise + fall, 0.0]);
        }
        Self { points }
    }

    /// Through `points` (t [s], a [1]), times in order (equal times make a jump).
    pub fn table(points: Vec<[f64; 2]>) -> Self {
        Self { points }
    }

    /// The points (t [s], a [1]); none for a constant amplitude.
    pub fn points(&self) -> &[[f64; 2]] {
        &self.points
    }

    /// Whether a = 1 at every time.
    pub fn is_constant(&self) -> bool {
        self.points.is_empty()
    }

    /// The largest |a| at any time (1 for a constant amplitude).
    pub fn largest(&self) -> f64 {
        match self.points.is_empty() {
            true => 1.0,
            false => self.points.iter().map(|p| p[1].abs()).fold(0.0, f64::max),
        }
    }

    /// The factor at time `t` [s] (at a jump, the value after it).
    pub fn at(&self, t: f64) -> f64 {
        let p = &self.points;
        let (Some(first), Some(last)) = (p.first(), p.last()) else {
            return 1.0;
        };
        if t < first[0] {
            return first[1];
        }
        if t >= last[0] {
            return last[1];
        }
        // The last segment that starts at or before t (t < last[0], so one follows).
        let k = p.partition_point(|q| q[0] <= t) - 1;
        let ([t0, a0], [t1, a1]) = (p[k], p[k + 1]);
        a0 + (a1 - a0) * ((t - t0) / (t1 - t0))
    }

    /// The mean factor over [t0, t1] [s], t1 > t0: what a velocity of this amplitude moves
    /// a node by over the step, exactly, is Δt times the velocity times this.
    pub fn mean(&self, t0: f64, t1: f64) -> f64 {
        match self.points.is_empty() {
            true => 1.0,
            false => self.integral(t0, t1) / (t1 - t0),
        }
    }

    /// ∫ a dt over [t0, t1] [s·1]: what a velocity of this amplitude moves a node by,
    /// divided by the velocity.
    pub fn integral(&self, t0: f64, t1: f64) -> f64 {
        let p = &self.points;
        if p.is_empty() {
            return t1 - t0;
        }
        // ∫ over [t0, t1] of the piecewise-linear factor, piece by piece: the constant
        // before the first point, each segment, the constant after the last.
        let mut area = 0.0;
        let mut piece = |a: f64, b: f64, f: &dyn Fn(f64) -> f64| {
            let (lo, hi) = (a.max(t0), b.min(t1));
            if hi > lo {
                area += 0.5 * (f(lo) + f(hi)) * (hi - lo);
            }
        };
        let (first, last) = (p[0], p[p.len() - 1]);
        piece(f64::NEG_INFINITY, first[0], &|_| first[1]);
        for w in p.windows(2) {
            let ([ta, aa], [tb, ab]) = (w[0], w[1]);
            if tb > ta {
                piece(ta, tb, &|t| aa + (ab - aa) * ((t - ta) / (tb - ta)));
            }
        }
        piece(last[0], f64::INFINITY, &|_| last[1]);
        area
    }

    pub(crate) fn validate(&self, owner: &str) -> Result<()> {
        for (k, &[t, a]) in self.points.iter().enumerate() {
            finite(
                || format!("time of point {} of the amplitude of {owner} [s]", k + 1),
                t,
            )?;
            finite(
                || format!("factor of point {} of the amplitude of {owner}", k + 1),
                a,
            )?;
            if k > 0 && t < self.points[k - 1][0] {
                return Err(CoreError::OutOfRange {
                    what: format!("time of point {} of the amplitude of {owner} [s]", k + 1),
                    range: "at or after the time of the point before",
                    value: t,
                });
            }
        }
        Ok(())
    }
}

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
        /// The velocity at time t is `velocity` × a(t).
        amplitude: Amplitude,
    },
    /// An external body-force density b [N/m³] added to the equation of motion.
    BodyForce {
        /// Where.
        region: Shape,
        /// Force density [N/m³].
        force_density: [f64; 3],
        /// The density at time t is `force_density` × a(t).
        amplitude: Amplitude,
    },
    /// A traction t [Pa] (force per area) on a face, as a body force in the layer of the
    /// region's nodes `depth` deep from the face along `normal` (the face half a node
    /// spacing h = V^(1/3) beyond the outermost node): each carries t·V/d with d the
    /// layer's volume over the face's area (the outer layer's Σ V/h), so the face carries
    /// t·A in all. A suddenly applied traction on one layer of nodes can tear that layer
    /// off; a depth of about a horizon spreads it.
    Traction {
        /// Where: a region around the face (its outer layer is found in it).
        region: Shape,
        /// The face's outward normal (any length but zero).
        normal: Vec3,
        /// How deep the loaded layer reaches from the face [m]; `None`: one node layer.
        depth: Option<f64>,
        /// Force per area [Pa].
        traction: [f64; 3],
        /// The traction at time t is `traction` × a(t).
        amplitude: Amplitude,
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
            | BoundaryCondition::Traction { region, .. }
            | BoundaryCondition::InitialVelocity { region, .. } => region,
        }
    }

    /// How the condition goes in time (constant for `Fixed` and `InitialVelocity`).
    pub fn amplitude(&self) -> Option<&Amplitude> {
        match self {
            BoundaryCondition::Velocity { amplitude, .. }
            | BoundaryCondition::BodyForce { amplitude, .. }
            | BoundaryCondition::Traction { amplitude, .. } => Some(amplitude),
            _ => None,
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
            BoundaryCondition::Traction {
                traction,
                normal,
                depth,
                ..
            } => {
                if let Some(d) = depth {
                    positive(|| format!("depth of {owner} [m]"), *d)?;
                }
                let n = finite3(
                    || format!("normal of {owner}"),
                    [normal.x, normal.y, normal.z],
                )?;
                positive(
                    || format!("length of the normal of {owner}"),
                    Vec3::from(n).norm(),
                )?;
                *traction
            }
        };
        if let Some(a) = self.amplitude() {
            a.validate(&owner)?;
        }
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

    #[test]
    fn an_amplitude_interpolates_jumps_and_averages_exactly() {
        let r = Amplitude::ramp(2.0, Some(3.0), 0.0);
        assert_eq!(
            r.points(),
            &[[0.0, 0.0], [2.0, 1.0], [5.0, 1.0], [5.0, 0.0]]
        );
        assert_eq!(
            (r.at(-1.0), r.at(1.0), r.at(4.0), r.at(5.0), r.at(9.0)),
            (0.0, 0.5, 1.0, 0.0, 0.0)
        );
        // ∫ over [1, 6]: 0.75 (rising half) + 3 (held) + 0 = 3.75 over 5 s.
        assert_eq!(r.mean(1.0, 6.0), 0.75);
        assert_eq!(Amplitude::constant().mean(0.0, 1.0), 1.0);
        let t = Amplitude::table(vec![[1.0, 2.0], [3.0, 4.0]]);
        assert_eq!((t.at(0.0), t.at(2.0), t.at(7.0)), (2.0, 3.0, 4.0));
        // Before, within and after the points: 2·1 + 3·2 + 4·1 = 12 over 4 s.
        assert_eq!(t.mean(0.0, 4.0), 3.0);
        let triangle = Amplitude::ramp(1.0, None, 1.0);
        assert_eq!((triangle.at(1.5), triangle.mean(0.0, 2.0)), (0.5, 0.5));
        assert!(Amplitude::table(vec![[1.0, 0.0], [0.5, 1.0]])
            .validate("x")
            .is_err());
    }
}
