//! Rigid bodies that push nodes by penalty contact: free impactors, fixed supports and
//! prescribed-path indenters.
//!
//! Every rigid body has a [`RigidShape`] placed at a position (its centre, or a point of
//! its surface for a plane). A node inside it, at penetration depth p below the nearest
//! surface, is pushed out along that surface's normal:
//!
//! - impactors and supports with the linear law `F = K p` [N]. The default K is twice
//!   the bond stiffness κ = V_i Σ_j c β V_j / |ξ| of the stiffest node: a node in contact
//!   is then at most three times as stiff as alone, well inside the margin between the
//!   default step (0.8 Δt_crit) and the true limit (about 1.97 Δt_crit). (A quadratic law
//!   stiffens without bound as p grows and made fast impacts unstable.)
//! - indenters with the quadratic law `F = K p²` [N] of the usual test fixture (LAMMPS'
//!   `fix indent`). The default K [N/m²] is the linear default over the largest node
//!   spacing h, so that the tangent stiffness 2Kp equals the linear one at p = h/2.
//!
//! An impactor moves under the reaction −ΣF (so total linear momentum is conserved) with
//! the same velocity Verlet as the nodes, and may repeat on a
//! [`crate::impact_schedule::Schedule`]. A support never moves. An indenter follows its
//! path whatever the force, and reports the reaction.

use crate::error::{finite, finite3, positive, CoreError, Result};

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

fn norm(v: [f64; 3]) -> f64 {
    (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt()
}

fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

impl RigidShape {
    fn validate(&self, what: &str) -> Result<()> {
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
    fn normalised(self) -> Self {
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
                let a = dot(d, axis);
                let half = 0.5 * length;
                if a.abs() >= half {
                    return None;
                }
                let radial = [d[0] - a * axis[0], d[1] - a * axis[1], d[2] - a * axis[2]];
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

/// The linear penalty `K p` along the normal of a penetration, or nothing.
#[inline]
fn linear_push(pen: Option<(f64, [f64; 3])>, stiffness: f64) -> [f64; 3] {
    match pen {
        Some((p, n)) => n.map(|c| stiffness * p * c),
        None => [0.0; 3],
    }
}

/// A rigid impactor.
#[derive(Debug, Clone, PartialEq)]
pub struct Impactor {
    /// Name, for messages.
    pub name: String,
    /// Shape (bounded: not a plane).
    pub shape: RigidShape,
    /// Mass [kg], > 0.
    pub mass: f64,
    /// Initial position of the centre [m].
    pub position: [f64; 3],
    /// Initial velocity [m/s].
    pub velocity: [f64; 3],
    /// Penalty stiffness K [N/m] of `F = K p`; `None` derives it from the material.
    pub stiffness: Option<f64>,
    /// Repeat the impact on a schedule; `None` for a single flight.
    pub schedule: Option<crate::impact_schedule::Schedule>,
}

impl Impactor {
    pub(crate) fn validate(&self) -> Result<()> {
        let n = &self.name;
        positive(|| format!("mass of impactor `{n}` [kg]"), self.mass)?;
        if let RigidShape::Plane { .. } = self.shape {
            return Err(CoreError::BadRigidBody {
                what: format!("impactor `{n}`"),
                why: "a plane is unbounded and cannot fly; use a sphere, cylinder or box",
            });
        }
        self.shape.validate(&format!("impactor `{n}`"))?;
        finite3(|| format!("position of impactor `{n}` [m]"), self.position)?;
        finite3(
            || format!("velocity of impactor `{n}` [m/s]"),
            self.velocity,
        )?;
        if let Some(s) = &self.schedule {
            s.validate(n)?;
        }
        if let Some(k) = self.stiffness {
            positive(|| format!("contact stiffness of impactor `{n}` [N/m]"), k)?;
        }
        Ok(())
    }
}

/// An impactor's state during the run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RigidState {
    /// Centre [m].
    pub position: [f64; 3],
    /// Velocity [m/s].
    pub velocity: [f64; 3],
    /// Acceleration [m/s²] at the current positions.
    pub acceleration: [f64; 3],
    /// Contact force on the impactor [N] at the current positions.
    pub force: [f64; 3],
    /// Mass [kg].
    pub mass: f64,
    /// Shape, directions as unit vectors.
    pub shape: RigidShape,
    /// Penalty stiffness K [N/m].
    pub stiffness: f64,
}

impl RigidState {
    pub(crate) fn new(imp: &Impactor, default_stiffness: f64) -> Self {
        Self {
            position: imp.position,
            velocity: imp.velocity,
            acceleration: [0.0; 3],
            force: [0.0; 3],
            mass: imp.mass,
            shape: imp.shape.normalised(),
            stiffness: imp.stiffness.unwrap_or(default_stiffness),
        }
    }

    /// Penetration depth [m] and outward unit normal of a point inside the body, if it is.
    #[inline]
    pub fn penetration(&self, y: [f64; 4]) -> Option<(f64, [f64; 3])> {
        self.shape.penetration_at(self.position, y)
    }

    /// The force [N] on a node at `y` (zero outside the body).
    #[inline]
    pub fn push(&self, y: [f64; 4]) -> [f64; 3] {
        linear_push(self.penetration(y), self.stiffness)
    }

    /// Kinetic energy ½ m |v|² [J].
    pub fn kinetic_energy(&self) -> f64 {
        0.5 * self.mass * dot(self.velocity, self.velocity)
    }
}

/// A fixed rigid support (infinite mass): nodes inside it are pushed out.
#[derive(Debug, Clone, PartialEq)]
pub struct Support {
    /// Name, for messages.
    pub name: String,
    /// Shape.
    pub shape: RigidShape,
    /// Where the shape is placed: its centre, or a point of the plane [m].
    pub position: [f64; 3],
    /// Penalty stiffness K [N/m] of `F = K p`; `None` derives it as for impactors.
    pub stiffness: Option<f64>,
}

impl Support {
    pub(crate) fn validate(&self) -> Result<()> {
        let n = &self.name;
        self.shape.validate(&format!("support `{n}`"))?;
        finite3(|| format!("position of support `{n}` [m]"), self.position)?;
        if let Some(k) = self.stiffness {
            positive(|| format!("contact stiffness of support `{n}` [N/m]"), k)?;
        }
        Ok(())
    }
}

/// A support ready for the step: unit normals, the penalty resolved.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct SupportState {
    pub shape: RigidShape,
    pub position: [f64; 3],
    pub stiffness: f64,
}

impl SupportState {
    pub fn new(s: &Support, default_stiffness: f64) -> Self {
        Self {
            shape: s.shape.normalised(),
            position: s.position,
            stiffness: s.stiffness.unwrap_or(default_stiffness),
        }
    }

    /// Penetration depth [m] and outward unit normal of a point inside, if it is.
    #[inline]
    pub fn penetration(&self, y: [f64; 4]) -> Option<(f64, [f64; 3])> {
        self.shape.penetration_at(self.position, y)
    }

    /// The force [N] on a node at `y`.
    #[inline]
    pub fn push(&self, y: [f64; 4]) -> [f64; 3] {
        linear_push(self.penetration(y), self.stiffness)
    }
}

/// A point of an indenter's path.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Waypoint {
    /// Time [s].
    pub time: f64,
    /// Position of the indenter at that time [m].
    pub position: [f64; 3],
}

/// A rigid body moved along a prescribed path whatever the force on it: the usual fixture
/// for indentation and for driving a specimen. Between waypoints it moves at constant
/// velocity; before the first it waits at the first, after the last it stays at the last.
#[derive(Debug, Clone, PartialEq)]
pub struct Indenter {
    /// Name, for messages.
    pub name: String,
    /// Shape (a sphere, cylinder or plane is usual; a box works too).
    pub shape: RigidShape,
    /// The path: at least one waypoint, times strictly increasing.
    pub path: Vec<Waypoint>,
    /// K [N/m²] of `F = K p²`; `None` derives it from the material.
    pub stiffness: Option<f64>,
}

impl Indenter {
    pub(crate) fn validate(&self) -> Result<()> {
        let n = &self.name;
        self.shape.validate(&format!("indenter `{n}`"))?;
        if self.path.is_empty() {
            return Err(CoreError::BadRigidBody {
                what: format!("indenter `{n}`"),
                why: "its path has no waypoint; give at least one (time, position)",
            });
        }
        for (k, w) in self.path.iter().enumerate() {
            finite3(
                || format!("waypoint {} of indenter `{n}` [m]", k + 1),
                w.position,
            )?;
            finite(
                || format!("time of waypoint {} of indenter `{n}` [s]", k + 1),
                w.time,
            )?;
            if k > 0 && w.time <= self.path[k - 1].time {
                return Err(CoreError::OutOfRange {
                    what: format!("time of waypoint {} of indenter `{n}` [s]", k + 1),
                    range: "later than the waypoint before it",
                    value: w.time,
                });
            }
        }
        if let Some(k) = self.stiffness {
            positive(|| format!("contact stiffness of indenter `{n}` [N/m²]"), k)?;
        }
        Ok(())
    }
}

/// An indenter's state during the run.
#[derive(Debug, Clone, PartialEq)]
pub struct IndenterState {
    /// Position now [m].
    pub position: [f64; 3],
    /// Reaction: the force of the nodes on the indenter [N] at the current positions.
    pub force: [f64; 3],
    /// Shape, directions as unit vectors.
    pub shape: RigidShape,
    /// K [N/m²] of `F = K p²`.
    pub stiffness: f64,
    path: Vec<Waypoint>,
}

impl IndenterState {
    pub(crate) fn new(ind: &Indenter, default_stiffness: f64, time: f64) -> Self {
        let mut s = Self {
            position: [0.0; 3],
            force: [0.0; 3],
            shape: ind.shape.normalised(),
            stiffness: ind.stiffness.unwrap_or(default_stiffness),
            path: ind.path.clone(),
        };
        s.move_to(time);
        s
    }

    /// Places the indenter where its path has it at `time` [s].
    pub(crate) fn move_to(&mut self, time: f64) {
        let p = &self.path;
        let k = p.partition_point(|w| w.time <= time);
        self.position = if k == 0 {
            p[0].position
        } else if k == p.len() {
            p[k - 1].position
        } else {
            let (a, b) = (p[k - 1], p[k]);
            let f = (time - a.time) / (b.time - a.time);
            [0, 1, 2].map(|c| a.position[c] + f * (b.position[c] - a.position[c]))
        };
    }

    /// Penetration depth [m] and outward unit normal of a point inside, if it is.
    #[inline]
    pub fn penetration(&self, y: [f64; 4]) -> Option<(f64, [f64; 3])> {
        self.shape.penetration_at(self.position, y)
    }

    /// The force `K p²` [N] on a node at `y`, along the outward normal.
    #[inline]
    pub fn push(&self, y: [f64; 4]) -> [f64; 3] {
        match self.penetration(y) {
            Some((p, n)) => n.map(|c| self.stiffness * p * p * c),
            None => [0.0; 3],
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shapes_push_out_through_the_nearest_surface() {
        let cyl = RigidShape::Cylinder {
            radius: 1.0,
            length: 4.0,
            axis: [0.0, 0.0, 2.0],
        }
        .normalised();
        // Near the side: radial normal.
        let (p, n) = cyl.penetration([0.9, 0.0, 0.5]).unwrap();
        assert!((p - 0.1).abs() < 1e-12 && n == [1.0, 0.0, 0.0]);
        // Near the top end: axial normal.
        let (p, n) = cyl.penetration([0.0, 0.2, 1.95]).unwrap();
        assert!((p - 0.05).abs() < 1e-12 && n == [0.0, 0.0, 1.0]);
        assert!(cyl.penetration([0.0, 0.0, 2.01]).is_none());
        assert!(cyl.penetration([1.01, 0.0, 0.0]).is_none());
        let bx = RigidShape::Box {
            size: [2.0, 4.0, 6.0],
        };
        let (p, n) = bx.penetration([0.1, -1.8, 0.0]).unwrap();
        assert!((p - 0.2).abs() < 1e-12 && n == [0.0, -1.0, 0.0]);
        assert!(bx.penetration([1.1, 0.0, 0.0]).is_none());
        let plane = RigidShape::Plane {
            normal: [0.0, 0.0, -3.0],
        }
        .normalised();
        let (p, n) = plane.penetration([5.0, 5.0, 0.25]).unwrap();
        assert!((p - 0.25).abs() < 1e-12 && n == [0.0, 0.0, -1.0]);
    }

    #[test]
    fn an_indenter_follows_its_path() {
        let ind = Indenter {
            name: "tip".into(),
            shape: RigidShape::Sphere { radius: 1.0 },
            path: vec![
                Waypoint {
                    time: 1.0,
                    position: [0.0, 0.0, 0.0],
                },
                Waypoint {
                    time: 3.0,
                    position: [0.0, 0.0, -4.0],
                },
            ],
            stiffness: Some(2.0),
        };
        ind.validate().unwrap();
        let mut s = IndenterState::new(&ind, 1.0, 0.0);
        assert_eq!(s.position, [0.0; 3]);
        s.move_to(2.5);
        assert_eq!(s.position, [0.0, 0.0, -3.0]);
        s.move_to(10.0);
        assert_eq!(s.position, [0.0, 0.0, -4.0]);
        // F = K p² at p = 0.5 below the surface.
        s.move_to(1.0);
        assert_eq!(s.push([0.0, 0.0, 0.5, 1.0]), [0.0, 0.0, 2.0 * 0.25]);
    }
}
