//! Boundary conditions on the nodes: kinematic constraints (fixed, prescribed velocity per
//! component), body-force layers (the peridynamic stand-in for traction, seed §8) and
//! initial velocities, applied in deck order so that a later kinematic one wins.

use crate::error::{CoreError, Result};
use crate::geometry::Vec3;
use crate::input::{BoundaryCondition, Scenario};
use crate::model::nodes::Nodes;

/// A kinematic constraint: prescribed velocity [m/s] in the components marked `true`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Held {
    /// Which components are prescribed.
    pub mask: [bool; 3],
    /// The prescribed velocity [m/s].
    pub velocity: [f64; 3],
}

/// The constraint a node's `Nodes::constraint` entry points at (0: none).
#[inline]
pub(crate) fn held_of(held: &[Held], c: u8) -> Option<&Held> {
    (c != 0).then(|| &held[c as usize - 1])
}

/// Applies the boundary conditions, in order, to the owned nodes; returns the
/// kinematic constraints that `Nodes::constraint` points into.
pub(crate) fn apply_boundary_conditions(sc: &Scenario, nodes: &mut Nodes) -> Result<Vec<Held>> {
    let n = nodes.n_owned;
    let mut held: Vec<Held> = Vec::new();
    for (k, bc) in sc.boundary_conditions.iter().enumerate() {
        let region = bc.region();
        let selected: Vec<usize> = (0..n)
            .filter(|&i| region.contains(&Vec3::from(nodes.reference[i])))
            .collect();
        if selected.is_empty() {
            return Err(CoreError::EmptyRegion { index: k });
        }
        let mut hold = |h: Held, held: &mut Vec<Held>| -> Result<()> {
            held.push(h);
            if held.len() > u8::MAX as usize {
                return Err(CoreError::TooMany {
                    what: "kinematic boundary conditions",
                    count: held.len(),
                    limit: u8::MAX as usize,
                    fix: "merge regions that prescribe the same velocity",
                });
            }
            for &i in &selected {
                nodes.constraint[i] = held.len() as u8;
            }
            Ok(())
        };
        match bc {
            BoundaryCondition::Fixed { .. } => hold(
                Held {
                    mask: [true; 3],
                    velocity: [0.0; 3],
                },
                &mut held,
            )?,
            BoundaryCondition::Velocity {
                velocity,
                components,
                ..
            } => hold(
                Held {
                    mask: *components,
                    velocity: *velocity,
                },
                &mut held,
            )?,
            BoundaryCondition::BodyForce { force_density, .. } => {
                for &i in &selected {
                    for c in 0..3 {
                        nodes.body_force[i][c] += force_density[c];
                    }
                }
            }
            BoundaryCondition::InitialVelocity { velocity, .. } => {
                for &i in &selected {
                    nodes.velocity[i] = *velocity;
                }
            }
        }
    }
    for i in 0..n {
        if let Some(h) = held_of(&held, nodes.constraint[i]) {
            for c in 0..3 {
                if h.mask[c] {
                    nodes.velocity[i][c] = h.velocity[c];
                }
            }
        }
    }

    Ok(held)
}
