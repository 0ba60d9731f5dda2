//! Rigid impactors: bodies of given mass that push nodes by penalty contact and move
//! under the reaction, so that total linear momentum is conserved.
//!
//! A node at distance r from the centre of a spherical impactor of radius R is pushed
//! outwards with the linear penalty force `F = K (R − r)` [N]; the impactor takes −ΣF.
//! The default K is twice the bond stiffness κ = V_i Σ_j c β V_j / |ξ| of the stiffest
//! node: a node in contact is then at most three times as stiff as alone, well inside the
//! margin between the default step (0.8 Δt_crit) and the true limit (about 1.97 Δt_crit).
//! (A quadratic law K p², as for the usual indenter, stiffens without bound as p grows and
//! made fast impacts unstable.) Impactors integrate with the same velocity Verlet as the
//! nodes.
//!
//! An impactor may repeat on a [`crate::impact_schedule::Schedule`]. Fixed [`Support`]s
//! (half-space, box) push nodes by the same penalty and do not move. (Cylinder and box
//! impactors and the prescribed-path indenter are still to come.)

use crate::error::{finite3, positive, Result};

/// The shape of a rigid body.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum RigidShape {
    /// A ball.
    Sphere {
        /// Radius [m], > 0.
        radius: f64,
    },
}

/// A rigid impactor.
#[derive(Debug, Clone, PartialEq)]
pub struct Impactor {
    /// Name, for messages.
    pub name: String,
    /// Shape.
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
        match self.shape {
            RigidShape::Sphere { radius } => {
                positive(|| format!("radius of impactor `{n}` [m]"), radius)?
            }
        };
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
    /// Radius [m].
    pub radius: f64,
    /// Penalty stiffness K [N/m].
    pub stiffness: f64,
}

impl RigidState {
    /// Penetration depth [m] and outward unit normal of a point inside the ball, if it is.
    #[inline]
    pub fn penetration(&self, y: [f64; 4]) -> Option<(f64, [f64; 3])> {
        let d = [
            y[0] - self.position[0],
            y[1] - self.position[1],
            y[2] - self.position[2],
        ];
        let r2 = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
        if r2 >= self.radius * self.radius || r2 == 0.0 {
            return None;
        }
        let r = r2.sqrt();
        Some((self.radius - r, d.map(|c| c / r)))
    }

    /// The force [N] on a node at `y` (zero outside the ball).
    #[inline]
    pub fn push(&self, y: [f64; 4]) -> [f64; 3] {
        match self.penetration(y) {
            Some((p, n)) => n.map(|c| self.stiffness * p * c),
            None => [0.0; 3],
        }
    }

    /// Kinetic energy ½ m |v|² [J].
    pub fn kinetic_energy(&self) -> f64 {
        let v = self.velocity;
        0.5 * self.mass * (v[0] * v[0] + v[1] * v[1] + v[2] * v[2])
    }
}

/// The shape of a fixed support.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum SupportShape {
    /// The solid side `(x − point)·normal ≤ 0` of a plane; `normal` points out of it.
    HalfSpace {
        /// A point on the surface [m].
        point: [f64; 3],
        /// Outward normal (any length, not zero).
        normal: [f64; 3],
    },
    /// An axis-aligned box.
    Box {
        /// Lower corner [m].
        min: [f64; 3],
        /// Upper corner [m].
        max: [f64; 3],
    },
}

/// A fixed rigid support (infinite mass): nodes inside it are pushed out.
#[derive(Debug, Clone, PartialEq)]
pub struct Support {
    /// Name, for messages.
    pub name: String,
    /// Shape.
    pub shape: SupportShape,
    /// Penalty stiffness K [N/m] of `F = K p`; `None` derives it as for impactors.
    pub stiffness: Option<f64>,
}

impl Support {
    pub(crate) fn validate(&self) -> Result<()> {
        let n = &self.name;
        match self.shape {
            SupportShape::HalfSpace { point, normal } => {
                finite3(|| format!("point of support `{n}` [m]"), point)?;
                finite3(|| format!("normal of support `{n}`"), normal)?;
                let len =
                    (normal[0] * normal[0] + normal[1] * normal[1] + normal[2] * normal[2]).sqrt();
                positive(|| format!("length of the normal of support `{n}`"), len)?;
            }
            SupportShape::Box { min, max } => {
                finite3(|| format!("corner of support `{n}` [m]"), min)?;
                finite3(|| format!("corner of support `{n}` [m]"), max)?;
                for k in 0..3 {
                    positive(
                        || format!("extent along axis {k} of support `{n}` [m]"),
                        max[k] - min[k],
                    )?;
                }
            }
        }
        if let Some(k) = self.stiffness {
            positive(|| format!("contact stiffness of support `{n}` [N/m]"), k)?;
        }
        Ok(())
    }
}

/// A support ready for the step: unit normals, the penalty resolved.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct SupportState {
    pub shape: SupportShape,
    pub stiffness: f64,
}

impl SupportState {
    pub fn new(s: &Support, default_stiffness: f64) -> Self {
        let shape = match s.shape {
            SupportShape::HalfSpace { point, normal } => {
                let len =
                    (normal[0] * normal[0] + normal[1] * normal[1] + normal[2] * normal[2]).sqrt();
                SupportShape::HalfSpace {
                    point,
                    normal: normal.map(|c| c / len),
                }
            }
            b => b,
        };
        Self {
            shape,
            stiffness: s.stiffness.unwrap_or(default_stiffness),
        }
    }

    /// Penetration depth [m] and outward unit normal of a point inside, if it is.
    #[inline]
    pub fn penetration(&self, y: [f64; 4]) -> Option<(f64, [f64; 3])> {
        match self.shape {
            SupportShape::HalfSpace { point, normal } => {
                let h = (y[0] - point[0]) * normal[0]
                    + (y[1] - point[1]) * normal[1]
                    + (y[2] - point[2]) * normal[2];
                (h < 0.0).then_some((-h, normal))
            }
            SupportShape::Box { min, max } => {
                if (0..3).any(|k| y[k] <= min[k] || y[k] >= max[k]) {
                    return None;
                }
                // Out through the nearest face.
                let mut best = (f64::INFINITY, [0.0; 3]);
                for k in 0..3 {
                    for (depth, sign) in [(y[k] - min[k], -1.0), (max[k] - y[k], 1.0)] {
                        if depth < best.0 {
                            let mut n = [0.0; 3];
                            n[k] = sign;
                            best = (depth, n);
                        }
                    }
                }
                Some(best)
            }
        }
    }

    /// The force [N] on a node at `y`.
    #[inline]
    pub fn push(&self, y: [f64; 4]) -> [f64; 3] {
        match self.penetration(y) {
            Some((p, n)) => n.map(|c| self.stiffness * p * c),
            None => [0.0; 3],
        }
    }
}
