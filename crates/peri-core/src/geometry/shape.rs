//! Solid shapes for filling bodies with nodes and for selecting regions.
//!
//! A [`Shape`] is a point-membership test plus a bounding box: that is all a lattice fill
//! or a region selection needs. Primitives (box, sphere, cylinder on any axis, half-space,
//! wedge) compose by union, intersection, difference and translation, which is enough for
//! a Charpy V-notch specimen (a box minus a wedge) or a cylinder target. All lengths [m].

use std::sync::Arc;

use nalgebra::Vector3;

use crate::error::{finite3, positive, CoreError, Result};

/// A point or vector in space [m].
pub type Vec3 = Vector3<f64>;

/// An axis-aligned bounding box [m].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Aabb {
    /// Lower corner [m].
    pub min: Vec3,
    /// Upper corner [m].
    pub max: Vec3,
}

impl Aabb {
    fn union(self, o: Aabb) -> Aabb {
        Aabb {
            min: self.min.inf(&o.min),
            max: self.max.sup(&o.max),
        }
    }
    fn intersection(self, o: Aabb) -> Aabb {
        Aabb {
            min: self.min.sup(&o.min),
            max: self.max.inf(&o.max),
        }
    }
    /// True when the box encloses no volume.
    pub fn is_empty(&self) -> bool {
        (0..3).any(|k| self.max[k] <= self.min[k])
    }
}

/// A solid region of space.
#[derive(Debug, Clone, PartialEq)]
pub enum Shape {
    /// Axis-aligned box between two corners [m].
    Box {
        /// Lower corner [m].
        min: Vec3,
        /// Upper corner [m].
        max: Vec3,
    },
    /// Ball.
    Sphere {
        /// Centre [m].
        centre: Vec3,
        /// Radius [m], > 0.
        radius: f64,
    },
    /// Right circular cylinder on any axis.
    Cylinder {
        /// Centre of the base disc [m].
        base: Vec3,
        /// Axis direction (any length, not zero): the cylinder extends from `base` along it.
        axis: Vec3,
        /// Radius [m], > 0.
        radius: f64,
        /// Height along the axis [m], > 0.
        height: f64,
    },
    /// The closed half-space `(x − point)·normal ≤ 0`: the side the normal points away from.
    HalfSpace {
        /// A point on the bounding plane [m].
        point: Vec3,
        /// Outward normal (any length, not zero).
        normal: Vec3,
    },
    /// A V-shaped triangular prism, e.g. the notch cut out of a Charpy specimen.
    ///
    /// The apex line runs through `apex` along `axis`; the wedge opens along `opening`
    /// with a full opening angle `angle` and reaches `depth` from the apex; it extends
    /// `length / 2` to either side of the apex along `axis`.
    Wedge {
        /// A point on the apex line [m].
        apex: Vec3,
        /// Direction from the apex into the opening (bisector), not parallel to `axis`.
        opening: Vec3,
        /// Direction of the apex line.
        axis: Vec3,
        /// Full opening angle [rad], in (0, π).
        angle: f64,
        /// Extent from the apex along `opening` [m], > 0.
        depth: f64,
        /// Extent along `axis` [m], > 0.
        length: f64,
    },
    /// The solid a closed triangle surface bounds (an STL or OBJ part).
    Surface(Arc<crate::geometry::Surface>),
    /// Exactly the points of a set (a mesh set's element centroids): a region.
    Points(Arc<crate::geometry::PointSet>),
    /// Points in any of the parts.
    Union(Vec<Shape>),
    /// Points in all of the parts.
    Intersection(Vec<Shape>),
    /// Points in the first shape and not in the second.
    Difference(Box<Shape>, Box<Shape>),
    /// A shape moved by an offset [m].
    Translate(Box<Shape>, Vec3),
}

impl Shape {
    /// Whether `p` lies in the closed shape.
    pub fn contains(&self, p: &Vec3) -> bool {
        match self {
            Shape::Box { min, max } => (0..3).all(|k| p[k] >= min[k] && p[k] <= max[k]),
            Shape::Sphere { centre, radius } => (p - centre).norm_squared() <= radius * radius,
            Shape::Cylinder {
                base,
                axis,
                radius,
                height,
            } => {
                let a = axis.normalize();
                let d = p - base;
                let h = d.dot(&a);
                h >= 0.0 && h <= *height && (d - a * h).norm_squared() <= radius * radius
            }
            Shape::HalfSpace { point, normal } => (p - point).dot(normal) <= 0.0,
            Shape::Wedge { .. } => {
                let (a, o, t, half_tan, depth, length) = self.wedge_frame();
                let d = p - self.wedge_apex();
                let along = d.dot(&o);
                let across = d.dot(&t).abs();
                along >= 0.0
                    && along <= depth
                    && across <= along * half_tan
                    && d.dot(&a).abs() <= 0.5 * length
            }
            Shape::Surface(s) => s.contains(p),
            Shape::Points(s) => s.contains(p),
            Shape::Union(parts) => parts.iter().any(|s| s.contains(p)),
            Shape::Intersection(parts) => parts.iter().all(|s| s.contains(p)),
            Shape::Difference(a, b) => a.contains(p) && !b.contains(p),
            Shape::Translate(s, off) => s.contains(&(p - off)),
        }
    }

    fn wedge_apex(&self) -> Vec3 {
        match self {
            Shape::Wedge { apex, .. } => *apex,
            _ => unreachable!("wedge_apex is only called on wedges"),
        }
    }

    /// Orthonormal frame of a wedge: axis, opening, transverse, tan(angle/2), depth, length.
    fn wedge_frame(&self) -> (Vec3, Vec3, Vec3, f64, f64, f64) {
        match self {
            Shape::Wedge {
                opening,
                axis,
                angle,
                depth,
                length,
                ..
            } => {
                let a = axis.normalize();
                let o = (opening - a * opening.dot(&a)).normalize();
                let t = a.cross(&o);
                (a, o, t, (0.5 * angle).tan(), *depth, *length)
            }
            _ => unreachable!("wedge_frame is only called on wedges"),
        }
    }

    /// The shapes subtracted from this one: the second operand of every `Difference` in
    /// it, moved as the enclosing translations move it, outermost first.
    pub fn removed(&self) -> Vec<Shape> {
        match self {
            Shape::Difference(a, b) => {
                let mut out = vec![(**b).clone()];
                out.extend(a.removed());
                out
            }
            Shape::Translate(s, off) => s
                .removed()
                .into_iter()
                .map(|r| Shape::Translate(Box::new(r), *off))
                .collect(),
            Shape::Union(parts) | Shape::Intersection(parts) => {
                parts.iter().flat_map(Shape::removed).collect()
            }
            _ => Vec::new(),
        }
    }

    /// A box that encloses the shape, or `None` when it is unbounded.
    pub fn bounds(&self) -> Option<Aabb> {
        match self {
            Shape::Box { min, max } => Some(Aabb {
                min: *min,
                max: *max,
            }),
            Shape::Sphere { centre, radius } => {
                let r = Vec3::repeat(*radius);
                Some(Aabb {
                    min: centre - r,
                    max: centre + r,
                })
            }
            Shape::Cylinder {
                base,
                axis,
                radius,
                height,
            } => {
                let a = axis.normalize();
                let top = base + a * *height;
                // Extent of a disc of radius r with normal a along axis k: r·sqrt(1 − a_k²).
                let e = Vec3::from_fn(|k, _| radius * (1.0 - a[k] * a[k]).max(0.0).sqrt());
                Some(Aabb {
                    min: base.inf(&top) - e,
                    max: base.sup(&top) + e,
                })
            }
            Shape::HalfSpace { .. } => None,
            Shape::Surface(s) => Some(s.bounds()),
            Shape::Points(s) => Some(s.bounds()),
            Shape::Wedge { apex, .. } => {
                let (a, o, t, half_tan, depth, length) = self.wedge_frame();
                let w = depth * half_tan;
                let mut b: Option<Aabb> = None;
                for sa in [-0.5, 0.5] {
                    for (so, st) in [(0.0, 0.0), (depth, w), (depth, -w)] {
                        let c = apex + a * (sa * length) + o * so + t * st;
                        let pb = Aabb { min: c, max: c };
                        b = Some(b.map_or(pb, |x| x.union(pb)));
                    }
                }
                b
            }
            Shape::Union(parts) => parts
                .iter()
                .map(Shape::bounds)
                .try_fold(None::<Aabb>, |acc, b| {
                    b.map(|b| Some(acc.map_or(b, |a| a.union(b))))
                })
                .flatten(),
            Shape::Intersection(parts) => parts
                .iter()
                .filter_map(Shape::bounds)
                .reduce(Aabb::intersection),
            Shape::Difference(a, _) => a.bounds(),
            Shape::Translate(s, off) => s.bounds().map(|b| Aabb {
                min: b.min + off,
                max: b.max + off,
            }),
        }
    }

    /// Checks every number in the shape: finite coordinates, positive sizes, sensible
    /// directions. `what` names the owner for the message.
    pub fn validate(&self, what: &str) -> Result<()> {
        let v3 = |name: &str, v: &Vec3| {
            finite3(
                || format!("{name} of the shape of {what} [m]"),
                [v.x, v.y, v.z],
            )
            .map(|_| ())
        };
        let dir = |name: &str, v: &Vec3| -> Result<()> {
            v3(name, v)?;
            positive(
                || format!("length of the {name} direction of {what}"),
                v.norm(),
            )
            .map(|_| ())
        };
        match self {
            Shape::Box { min, max } => {
                v3("corner", min)?;
                v3("corner", max)?;
                for k in 0..3 {
                    positive(
                        || format!("box extent along axis {k} of {what} [m] (max − min)"),
                        max[k] - min[k],
                    )?;
                }
                Ok(())
            }
            Shape::Sphere { centre, radius } => {
                v3("centre", centre)?;
                positive(|| format!("sphere radius of {what} [m]"), *radius).map(|_| ())
            }
            Shape::Cylinder {
                base,
                axis,
                radius,
                height,
            } => {
                v3("base", base)?;
                dir("axis", axis)?;
                positive(|| format!("cylinder radius of {what} [m]"), *radius)?;
                positive(|| format!("cylinder height of {what} [m]"), *height).map(|_| ())
            }
            Shape::HalfSpace { point, normal } => {
                v3("point", point)?;
                dir("normal", normal)
            }
            Shape::Wedge {
                apex,
                opening,
                axis,
                angle,
                depth,
                length,
            } => {
                v3("apex", apex)?;
                dir("opening", opening)?;
                dir("axis", axis)?;
                let a = axis.normalize();
                positive(
                    || format!("wedge opening of {what} off its axis (they must not be parallel)"),
                    (opening - a * opening.dot(&a)).norm(),
                )?;
                if !(angle.is_finite() && *angle > 0.0 && *angle < std::f64::consts::PI) {
                    return Err(CoreError::OutOfRange {
                        what: format!("wedge angle of {what} [rad]"),
                        range: "in (0, π)",
                        value: *angle,
                    });
                }
                positive(|| format!("wedge depth of {what} [m]"), *depth)?;
                positive(|| format!("wedge length of {what} [m]"), *length).map(|_| ())
            }
            // Checked when they were built.
            Shape::Surface(_) | Shape::Points(_) => Ok(()),
            Shape::Union(parts) | Shape::Intersection(parts) => {
                parts.iter().try_for_each(|s| s.validate(what))
            }
            Shape::Difference(a, b) => {
                a.validate(what)?;
                b.validate(what)
            }
            Shape::Translate(s, off) => {
                v3("translation", off)?;
                s.validate(what)
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn charpy_notch_is_a_box_minus_a_wedge() {
        // 55 × 10 × 10 mm bar, 2 mm deep 45° notch in the top face at mid-length.
        let bar = Shape::Box {
            min: Vec3::new(0.0, 0.0, 0.0),
            max: Vec3::new(0.055, 0.010, 0.010),
        };
        let notch = Shape::Wedge {
            apex: Vec3::new(0.0275, 0.005, 0.008),
            opening: Vec3::new(0.0, 0.0, 1.0),
            axis: Vec3::new(0.0, 1.0, 0.0),
            angle: std::f64::consts::FRAC_PI_4,
            depth: 0.003,
            length: 0.012,
        };
        let s = Shape::Difference(Box::new(bar), Box::new(notch));
        s.validate("charpy").unwrap();
        assert!(!s.contains(&Vec3::new(0.0275, 0.005, 0.0095)));
        assert!(s.contains(&Vec3::new(0.0275, 0.005, 0.0075)));
        // 1.5 mm above the apex the notch is 2·1.5·tan(22.5°) = 1.24 mm wide.
        assert!(!s.contains(&Vec3::new(0.0275 + 0.0006, 0.005, 0.0095)));
        assert!(s.contains(&Vec3::new(0.0275 + 0.0007, 0.005, 0.0095)));
    }

    #[test]
    fn cylinder_on_a_slanted_axis_and_its_bounds() {
        let c = Shape::Cylinder {
            base: Vec3::zeros(),
            axis: Vec3::new(1.0, 1.0, 0.0),
            radius: 0.1,
            height: 1.0,
        };
        let b = c.bounds().unwrap();
        let h = 1.0 / 2f64.sqrt();
        assert!(c.contains(&Vec3::new(0.5 * h, 0.5 * h, 0.0)));
        assert!(!c.contains(&Vec3::new(0.5 * h, 0.5 * h, 0.11)));
        assert!((b.max.x - (h + 0.1 * h)).abs() < 1e-12 && (b.max.z - 0.1).abs() < 1e-12);
    }

    #[test]
    fn bad_shapes_are_refused_by_name() {
        let s = Shape::Sphere {
            centre: Vec3::zeros(),
            radius: f64::NAN,
        };
        let e = s.validate("body `ball`").unwrap_err().to_string();
        assert!(e.contains("sphere radius of body `ball`"), "{e}");
        let b = Shape::Box {
            min: Vec3::zeros(),
            max: Vec3::new(1.0, 0.0, 1.0),
        };
        assert!(b.validate("x").is_err());
    }
}
