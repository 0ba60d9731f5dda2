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
//! An impactor meets the supports too, by its point deepest in each
//! ([`RigidShape::reach_into`]), with a linear penalty of its own mass over (Δt/φ)², so
//! that it can neither pass through a floor that the nodes under it have left nor drive
//! them into it without bound.
//!
//! An impactor moves under the reaction −ΣF (so total linear momentum is conserved) with
//! the same velocity Verlet as the nodes, and may repeat on a
//! [`crate::input::Schedule`]. A support never moves. An indenter follows its
//! path whatever the force, and reports the reaction.

use crate::checkpoint::{Persist, Reader, Writer};
use crate::geometry::{dot, RigidShape};
use crate::input::{Impactor, Indenter, Support, Waypoint};

/// The linear penalty `K p` along the normal of a penetration, or nothing.
#[inline]
fn linear_push(pen: Option<(f64, [f64; 3])>, stiffness: f64) -> [f64; 3] {
    match pen {
        Some((p, n)) => n.map(|c| stiffness * p * c),
        None => [0.0; 3],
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
    /// Contact force on the impactor [N] at the current positions: the nodes' and the
    /// supports'.
    pub force: [f64; 3],
    /// Mass [kg].
    pub mass: f64,
    /// Shape, directions as unit vectors.
    pub shape: RigidShape,
    /// Penalty stiffness K [N/m].
    pub stiffness: f64,
    /// Penalty stiffness [N/m] against the supports: m (φ/Δt)² with φ =
    /// [`crate::bodies::substeps::PHASE_PER_SUBSTEP`], so that the step resolves it.
    pub(crate) support_stiffness: f64,
    /// Centre at the start of the step under way [m].
    pub(crate) start: [f64; 3],
    /// Acceleration [m/s²] of the step's closing half kick: the rest of the nodes'
    /// impulses on it through the step, as a force times Δt/2, over its mass
    /// ([`crate::bodies::substeps`]; the acceleration where no node takes substeps).
    pub(crate) closing: [f64; 3],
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
            support_stiffness: 0.0,
            start: imp.position,
            closing: [0.0; 3],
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
    /// The impulse of the nodes on the indenter over the last step [N·s]: Δt/2 times the
    /// force at its start plus the rest (the force at its end where no node takes
    /// substeps, see [`crate::bodies::substeps`]).
    pub impulse: [f64; 3],
    /// That rest [N], from the last force pass.
    pub(crate) closing: [f64; 3],
    /// Position at the start of the step under way [m].
    pub(crate) start: [f64; 3],
    path: Vec<Waypoint>,
}

impl IndenterState {
    /// The fastest speed along the path [m/s] (0 for one waypoint).
    pub(crate) fn fastest_speed(&self) -> f64 {
        self.path
            .windows(2)
            .map(|w| {
                let d = [0, 1, 2].map(|k| w[1].position[k] - w[0].position[k]);
                crate::geometry::norm(d) / (w[1].time - w[0].time)
            })
            .fold(0.0, f64::max)
    }

    pub(crate) fn new(ind: &Indenter, default_stiffness: f64, time: f64) -> Self {
        let mut s = Self {
            position: [0.0; 3],
            force: [0.0; 3],
            shape: ind.shape.normalised(),
            stiffness: ind.stiffness.unwrap_or(default_stiffness),
            impulse: [0.0; 3],
            closing: [0.0; 3],
            start: [0.0; 3],
            path: ind.path.clone(),
        };
        s.move_to(time);
        s
    }

    /// Places the indenter where its path has it at `time` [s].
    pub(crate) fn move_to(&mut self, time: f64) {
        self.position = self.position_at(time);
    }

    /// How far the path goes from time `t0` to `t1` [m].
    pub(crate) fn displacement(&self, t0: f64, t1: f64) -> [f64; 3] {
        let (a, b) = (self.position_at(t0), self.position_at(t1));
        [0, 1, 2].map(|c| b[c] - a[c])
    }

    /// The position on the path at `time` [s].
    pub(crate) fn position_at(&self, time: f64) -> [f64; 3] {
        let p = &self.path;
        let k = p.partition_point(|w| w.time <= time);
        if k == 0 {
            p[0].position
        } else if k == p.len() {
            p[k - 1].position
        } else {
            let (a, b) = (p[k - 1], p[k]);
            let f = (time - a.time) / (b.time - a.time);
            [0, 1, 2].map(|c| a.position[c] + f * (b.position[c] - a.position[c]))
        }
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

/// An impactor's motion: position, velocity, acceleration and force.
impl Persist for RigidState {
    const WHAT: &'static str = "impactors";
    type Saved = RigidState;

    fn save(&self, w: &mut Writer) {
        let all = [self.position, self.velocity, self.acceleration, self.force];
        w.f64s(all.as_flattened().iter().copied());
    }

    fn read(&self, r: &mut Reader<'_>) -> Result<RigidState, String> {
        let v = r.f64s("impactor state", Some(12))?;
        let at = |k: usize| [v[k], v[k + 1], v[k + 2]];
        Ok(RigidState {
            position: at(0),
            velocity: at(3),
            acceleration: at(6),
            force: at(9),
            ..*self
        })
    }

    fn install(&mut self, saved: RigidState) {
        *self = saved;
    }
}

/// An indenter's place on its path and its reaction.
impl Persist for IndenterState {
    const WHAT: &'static str = "indenters";
    type Saved = ([f64; 3], [f64; 3]);

    fn save(&self, w: &mut Writer) {
        w.f64s([self.position, self.force].as_flattened().iter().copied());
    }

    fn read(&self, r: &mut Reader<'_>) -> Result<Self::Saved, String> {
        let v = r.f64s("indenter state", Some(6))?;
        Ok(([v[0], v[1], v[2]], [v[3], v[4], v[5]]))
    }

    fn install(&mut self, (position, force): Self::Saved) {
        self.position = position;
        self.force = force;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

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
