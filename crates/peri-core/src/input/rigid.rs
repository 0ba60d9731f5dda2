//! Rigid bodies as the scenario gives them: free impactors, fixed supports and
//! prescribed-path indenters, each a [`RigidShape`] placed at a position. Their states
//! during the run are [`crate::bodies::rigid`].

use crate::error::{finite, finite3, positive, CoreError, Result};
use crate::geometry::RigidShape;
use crate::input::Schedule;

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
    pub schedule: Option<Schedule>,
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
