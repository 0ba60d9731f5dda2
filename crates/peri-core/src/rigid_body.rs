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
//! An impactor may repeat on a [`crate::impact_schedule::Schedule`]. (Cylinders, boxes,
//! fixed supports and the prescribed-path indenter are still to come.)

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
    /// The force [N] on a node at `y` (zero outside the ball).
    #[inline]
    pub fn push(&self, y: [f64; 4]) -> [f64; 3] {
        let d = [
            y[0] - self.position[0],
            y[1] - self.position[1],
            y[2] - self.position[2],
        ];
        let r2 = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
        if r2 >= self.radius * self.radius || r2 == 0.0 {
            return [0.0; 3];
        }
        let r = r2.sqrt();
        let s = self.stiffness * (self.radius - r) / r;
        [s * d[0], s * d[1], s * d[2]]
    }

    /// Kinetic energy ½ m |v|² [J].
    pub fn kinetic_energy(&self) -> f64 {
        let v = self.velocity;
        0.5 * self.mass * (v[0] * v[0] + v[1] * v[1] + v[2] * v[2])
    }
}
