//! The shapes of rigid bodies (impactors, supports, indenters), placed at a position, and
//! how deep a point lies inside one: a node inside, at penetration depth p below the
//! nearest surface, is pushed out along that surface's outward normal (see
//! [`crate::bodies::rigid`] for the penalty laws).

use crate::error::{finite3, positive, Result};
use crate::geometry::{dot, norm};

/// The shape of a rigid body, relative to its position.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum RigidShape {
    /// A ball centred on the position.
    Sphere {
        /// Radius [m], > 0.
        radius: f64,
    },
    /// A solid circular cylinder centred on the position.
    Cylinder {
        /// Radius [m], > 0.
        radius: f64,
        /// Length along the axis [m], > 0.
        length: f64,
        /// Direction of the axis (any length, not zero).
        axis: [f64; 3],
    },
    /// An axis-aligned box centred on the position.
    Box {
        /// Edge lengths along x, y, z [m], each > 0.
        size: [f64; 3],
    },
    /// The solid side `(x − position)·normal ≤ 0` of a plane through the position; not for
    /// impactors, which must be bounded.
    Plane {
        /// Outward normal (any length, not zero).
        normal: [f64; 3],
    },
}

impl RigidShape {
    pub(crate) fn validate(&self, what: &str) -> Result<()> {
        match *self {
            RigidShape::Sphere { radius } => {
                positive(|| format!("radius of {what} [m]"), radius).map(drop)
            }
            RigidShape::Cylinder {
                radius,
                length,
                axis,
            } => {
                positive(|| format!("radius of {what} [m]"), radius)?;
                positive(|| format!("length of {what} [m]"), length)?;
                finite3(|| format!("axis of {what}"), axis)?;
                positive(|| format!("length of the axis of {what}"), norm(axis)).map(drop)
            }
            RigidShape::Box { size } => {
                for (k, s) in size.into_iter().enumerate() {
                    positive(|| format!("edge {k} of {what} [m]"), s)?;
                }
                Ok(())
            }
            RigidShape::Plane { normal } => {
                finite3(|| format!("normal of {what}"), normal)?;
                positive(|| format!("length of the normal of {what}"), norm(normal)).map(drop)
            }
        }
    }

    /// The shape with its directions made unit vectors.
    pub(crate) fn normalised(self) -> Self {
        match self {
            RigidShape::Cylinder {
                radius,
                length,
                axis,
            } => RigidShape::Cylinder {
                radius,
                length,
                axis: axis.map(|c| c / norm(axis)),
            },
            RigidShape::Plane { normal } => RigidShape::Plane {
                normal: normal.map(|c| c / norm(normal)),
            },
            s => s,
        }
    }

    /// [`Self::penetration`] of the node state `y` for the shape placed at `position` [m].
    #[inline]
    pub fn penetration_at(&self, position: [f64; 3], y: [f64; 4]) -> Option<(f64, [f64; 3])> {
        let p = position;
        self.penetration([y[0] - p[0], y[1] - p[1], y[2] - p[2]])
    }

    /// Penetration depth [m] and outward unit normal of the point at offset `d` from the
    /// position, if it is inside. Directions must be unit vectors ([`Self::normalised`]).
    #[inline]
    pub fn penetration(&self, d: [f64; 3]) -> Option<(f64, [f64; 3])> {
        match *self {
            RigidShape::Sphere { radius } => {
                let r2 = dot(d, d);
                if r2 >= radius * radius || r2 == 0.0 {
                    return None;
                }
                let r = r2.sqrt();
                Some((radius - r, d.map(|c| c / r)))
            }
            RigidShape::Cylinder {
                radius,
                length,
                axis,
            } => {
                let (a, radial) = split(d, axis);
                let half = 0.5 * length;
                if a.abs() >= half {
                    return None;
                }
                let rho = norm(radial);
                if rho >= radius {
                    return None;
                }
                let (side, end) = (radius - rho, half - a.abs());
                if side < end && rho > 0.0 {
                    Some((side, radial.map(|c| c / rho)))
                } else {
                    let s = if a < 0.0 { -1.0 } else { 1.0 };
                    Some((end, axis.map(|c| s * c)))
                }
            }
            RigidShape::Box { size } => {
                // Out through the nearest face.
                let mut best = (f64::INFINITY, [0.0; 3]);
                for k in 0..3 {
                    let depth = 0.5 * size[k] - d[k].abs();
                    if depth <= 0.0 {
                        return None;
                    }
                    if depth < best.0 {
                        let mut n = [0.0; 3];
                        n[k] = if d[k] < 0.0 { -1.0 } else { 1.0 };
                        best = (depth, n);
                    }
                }
                Some(best)
            }
            RigidShape::Plane { normal } => {
                let h = dot(d, normal);
                (h < 0.0).then_some((-h, normal))
            }
        }
    }
}

impl RigidShape {
    /// How far [m] the point at offset `d` from the position lies outside the shape: the
    /// distance to its nearest point, 0 inside. Directions must be unit vectors
    /// ([`Self::normalised`]).
    pub(crate) fn clearance(&self, d: [f64; 3]) -> f64 {
        let out = |x: f64| x.max(0.0);
        match *self {
            RigidShape::Sphere { radius } => out(norm(d) - radius),
            RigidShape::Cylinder {
                radius,
                length,
                axis,
            } => {
                let (a, radial) = split(d, axis);
                out(a.abs() - 0.5 * length).hypot(out(norm(radial) - radius))
            }
            RigidShape::Box { size } => norm([0, 1, 2].map(|k| out(d[k].abs() - 0.5 * size[k]))),
            RigidShape::Plane { normal } => out(dot(d, normal)),
        }
    }

    /// The point of the shape placed at `position` [m] farthest along the unit vector
    /// `dir` (its support point); for a plane, `position`.
    pub(crate) fn extreme(&self, position: [f64; 3], dir: [f64; 3]) -> [f64; 3] {
        let c = position;
        match *self {
            RigidShape::Sphere { radius } => [0, 1, 2].map(|k| c[k] + radius * dir[k]),
            RigidShape::Cylinder {
                radius,
                length,
                axis,
            } => {
                let (a, radial) = split(dir, axis);
                let end = 0.5 * length * if a < 0.0 { -1.0 } else { 1.0 };
                let r = norm(radial);
                let rim = if r > 0.0 { radius / r } else { 0.0 };
                [0, 1, 2].map(|k| c[k] + end * axis[k] + rim * radial[k])
            }
            RigidShape::Box { size } => {
                [0, 1, 2].map(|k| c[k] + 0.5 * size[k] * if dir[k] < 0.0 { -1.0 } else { 1.0 })
            }
            RigidShape::Plane { .. } => c,
        }
    }

    /// The outward unit normal of the shape placed at `position` [m] where it faces the
    /// point `q`: from the nearest point of the shape towards `q`, or, for `q` inside,
    /// that of the nearest face. `None` where `q` is the shape's centre.
    pub(crate) fn facing(&self, position: [f64; 3], q: [f64; 3]) -> Option<[f64; 3]> {
        let d = [0, 1, 2].map(|k| q[k] - position[k]);
        if let Some((_, n)) = self.penetration(d) {
            return Some(n);
        }
        let nearest = match *self {
            RigidShape::Plane { normal } => return Some(normal),
            RigidShape::Sphere { .. } => [0.0; 3],
            RigidShape::Cylinder {
                radius,
                length,
                axis,
            } => {
                let (a, radial) = split(d, axis);
                let r = norm(radial);
                let rim = if r > radius { radius / r } else { 1.0 };
                let a = a.clamp(-0.5 * length, 0.5 * length);
                [0, 1, 2].map(|k| a * axis[k] + rim * radial[k])
            }
            RigidShape::Box { size } => {
                [0, 1, 2].map(|k| d[k].clamp(-0.5 * size[k], 0.5 * size[k]))
            }
        };
        let out = [0, 1, 2].map(|k| d[k] - nearest[k]);
        let len = norm(out);
        (len > 0.0).then(|| out.map(|c| c / len))
    }

    /// How deep the shape placed at `position` [m] reaches into `other` placed at
    /// `other_at` [m], and the outward normal of `other` there, if it does: the depth of
    /// its point farthest towards `other` (exact against a plane; for two bounded shapes,
    /// along the line from the nearest point of `other` to the centre).
    pub(crate) fn reach_into(
        &self,
        position: [f64; 3],
        other: &RigidShape,
        other_at: [f64; 3],
    ) -> Option<(f64, [f64; 3])> {
        let n = other.facing(other_at, position)?;
        let tip = self.extreme(position, n.map(|c| -c));
        other.penetration_at(other_at, [tip[0], tip[1], tip[2], 0.0])
    }
}

/// The component of `d` along the unit vector `axis`, and the rest of `d`, across it.
#[inline]
fn split(d: [f64; 3], axis: [f64; 3]) -> (f64, [f64; 3]) {
    let a = dot(d, axis);
    (
        a,
        [d[0] - a * axis[0], d[1] - a * axis[1], d[2] - a * axis[2]],
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A cylinder (radius 1, length 4, along z), a 2 × 4 × 6 box and a plane facing −z,
    /// each about the origin, their directions normalised.
    fn three_shapes() -> (RigidShape, RigidShape, RigidShape) {
        let cyl = RigidShape::Cylinder {
            radius: 1.0,
            length: 4.0,
            axis: [0.0, 0.0, 2.0],
        };
        let bx = RigidShape::Box {
            size: [2.0, 4.0, 6.0],
        };
        let plane = RigidShape::Plane {
            normal: [0.0, 0.0, -3.0],
        };
        (cyl.normalised(), bx, plane.normalised())
    }

    #[test]
    fn shapes_push_out_through_the_nearest_surface() {
        let (cyl, bx, plane) = three_shapes();
        // Near the side: radial normal.
        let (p, n) = cyl.penetration([0.9, 0.0, 0.5]).unwrap();
        assert!((p - 0.1).abs() < 1e-12 && n == [1.0, 0.0, 0.0]);
        // Near the top end: axial normal.
        let (p, n) = cyl.penetration([0.0, 0.2, 1.95]).unwrap();
        assert!((p - 0.05).abs() < 1e-12 && n == [0.0, 0.0, 1.0]);
        assert!(cyl.penetration([0.0, 0.0, 2.01]).is_none());
        assert!(cyl.penetration([1.01, 0.0, 0.0]).is_none());
        let (p, n) = bx.penetration([0.1, -1.8, 0.0]).unwrap();
        assert!((p - 0.2).abs() < 1e-12 && n == [0.0, -1.0, 0.0]);
        assert!(bx.penetration([1.1, 0.0, 0.0]).is_none());
        let (p, n) = plane.penetration([5.0, 5.0, 0.25]).unwrap();
        assert!((p - 0.25).abs() < 1e-12 && n == [0.0, 0.0, -1.0]);
    }

    #[test]
    fn clearance_is_the_distance_to_the_nearest_point_outside_and_zero_inside() {
        let (cyl, bx, plane) = three_shapes();
        let close = |a: f64, b: f64| (a - b).abs() < 1e-12;
        assert!(close(cyl.clearance([1.5, 0.0, 0.0]), 0.5));
        assert!(close(cyl.clearance([0.0, 0.3, 2.25]), 0.25));
        // Beyond the rim: the diagonal to it.
        assert!(close(cyl.clearance([0.0, 4.0, 6.0]), 5.0));
        assert_eq!(cyl.clearance([0.5, 0.0, 1.0]), 0.0);
        assert!(close(bx.clearance([4.0, 6.0, 0.0]), 5.0));
        assert!(close(bx.clearance([0.0, -2.5, 1.0]), 0.5));
        assert_eq!(bx.clearance([0.9, 1.9, 2.9]), 0.0);
        let ball = RigidShape::Sphere { radius: 2.0 };
        assert!(close(ball.clearance([0.0, 3.0, 4.0]), 3.0));
        assert_eq!(ball.clearance([1.0, 1.0, 1.0]), 0.0);
        assert!(close(plane.clearance([7.0, 1.0, -0.75]), 0.75));
        assert_eq!(plane.clearance([7.0, 1.0, 0.75]), 0.0);
    }

    #[test]
    fn a_shape_reaches_into_another_by_its_farthest_point() {
        let floor = RigidShape::Plane {
            normal: [0.0, 0.0, 1.0],
        };
        let ball = RigidShape::Sphere { radius: 1.0 };
        let (p, n) = ball.reach_into([0.0, 0.0, 0.75], &floor, [0.0; 3]).unwrap();
        assert!((p - 0.25).abs() < 1e-12 && n == [0.0, 0.0, 1.0]);
        assert!(ball
            .reach_into([0.0, 0.0, 1.01], &floor, [0.0; 3])
            .is_none());
        // A cylinder lying along x, its rim lowest; a tilted one by its lowest rim point.
        let cyl = RigidShape::Cylinder {
            radius: 0.5,
            length: 4.0,
            axis: [1.0, 0.0, 0.0],
        };
        let (p, _) = cyl.reach_into([0.0, 0.0, 0.4], &floor, [0.0; 3]).unwrap();
        assert!((p - 0.1).abs() < 1e-12);
        let s = 0.5f64.sqrt();
        let tilted = RigidShape::Cylinder {
            radius: 0.5,
            length: 2.0,
            axis: [s, 0.0, s],
        };
        // Lowest point: centre − 1·axis − 0.5·(−s, 0, s) → z = c − s − 0.5 s.
        let (p, _) = tilted
            .reach_into([0.0, 0.0, 1.0], &floor, [0.0; 3])
            .unwrap();
        assert!((p - (1.5 * s - 1.0)).abs() < 1e-12, "{p}");
        // A box corner into a box support from above.
        let cube = RigidShape::Box { size: [1.0; 3] };
        let slab = RigidShape::Box {
            size: [10.0, 10.0, 2.0],
        };
        let (p, n) = cube.reach_into([0.0, 0.0, 1.4], &slab, [0.0; 3]).unwrap();
        assert!((p - 0.1).abs() < 1e-12 && n == [0.0, 0.0, 1.0]);
        assert!(cube.reach_into([0.0, 0.0, 1.6], &slab, [0.0; 3]).is_none());
        // Two balls: along the line of centres.
        let (p, n) = ball.reach_into([0.0, 1.5, 0.0], &ball, [0.0; 3]).unwrap();
        assert!((p - 0.5).abs() < 1e-12 && n == [0.0, 1.0, 0.0]);
    }
}
