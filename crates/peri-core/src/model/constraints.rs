//! Boundary conditions on the nodes: kinematic constraints (fixed, prescribed velocity per
//! component), body-force layers and tractions (as body forces in a layer at a face, the
//! peridynamic stand-in for a traction, seed §8) and initial velocities, applied in deck
//! order so that a later kinematic one wins. Velocities and loads may follow an amplitude
//! in time.

use crate::error::{CoreError, Place, Result};
use crate::geometry::{norm, Vec3};
use crate::input::{Amplitude, BoundaryCondition, Scenario};
use crate::model::nodes::Nodes;

/// A kinematic constraint: prescribed velocity [m/s] in the components marked `true`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Held {
    /// Which components are prescribed.
    pub mask: [bool; 3],
    /// The prescribed velocity [m/s] of the step now (of the last step taken, between
    /// steps).
    pub velocity: [f64; 3],
}

/// How a kinematic constraint's velocity goes in time.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Motion {
    /// The velocity at amplitude 1 [m/s].
    pub velocity: [f64; 3],
    /// Its amplitude.
    pub amplitude: Amplitude,
    /// The prescribed velocity of the step before [m/s] (the same as now for a constant
    /// amplitude).
    pub before: [f64; 3],
    /// The prescribed acceleration of the step, the change of velocity over it [m/s²].
    pub acceleration: [f64; 3],
}

/// What a body force or traction condition loads, at amplitude 1.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BodyLoad {
    /// Its position among the scenario's boundary conditions.
    pub condition: usize,
    /// The nodes it acts on (a traction: those of its loaded layer).
    pub nodes: usize,
    /// The force on them all [N]: Σ V b.
    pub force: [f64; 3],
    /// A traction's face area [m²]: its force over the traction (0 for a body force).
    pub area: f64,
}

/// The constraint a node's `Nodes::constraint` entry points at (0: none).
#[inline]
pub(crate) fn held_of(held: &[Held], c: u8) -> Option<&Held> {
    (c != 0).then(|| &held[c as usize - 1])
}

/// What the boundary conditions prescribe beyond the nodes' arrays: the kinematic
/// constraints `Nodes::constraint` points into with their motions, and the amplitudes
/// `Nodes::load_amplitude` points into.
#[derive(Debug, Default)]
pub(crate) struct Prescribed {
    pub held: Vec<Held>,
    pub motions: Vec<Motion>,
    pub amplitudes: Vec<Amplitude>,
    pub loads: Vec<BodyLoad>,
}

/// Applies the boundary conditions, in order, to the owned nodes; returns what
/// [`Prescribed`] holds. Loads of constant amplitude add to `Nodes::body_force`; one that
/// varies gives its nodes its amplitude and its density at amplitude 1 (a node takes one
/// such amplitude; loads of the same amplitude add).
pub(crate) fn apply_boundary_conditions(sc: &Scenario, nodes: &mut Nodes) -> Result<Prescribed> {
    let n = nodes.n_owned;
    let mut out = Prescribed::default();
    // The condition that first gave each amplitude, for a message about overlaps.
    let mut amplitude_owner: Vec<usize> = Vec::new();
    for (k, bc) in sc.boundary_conditions.iter().enumerate() {
        let region = bc.region();
        let mut selected: Vec<usize> = (0..n)
            .filter(|&i| region.contains(&Vec3::from(nodes.reference[i])))
            .collect();
        if selected.is_empty() {
            return Err(CoreError::EmptyRegion { index: k });
        }
        let mut hold = |h: Held, amplitude: &Amplitude, out: &mut Prescribed| -> Result<()> {
            let velocity = h.velocity;
            let now = velocity.map(|v| v * amplitude.at(0.0));
            out.held.push(Held { velocity: now, ..h });
            out.motions.push(Motion {
                velocity,
                amplitude: amplitude.clone(),
                before: now,
                acceleration: [0.0; 3],
            });
            if out.held.len() > u8::MAX as usize {
                return Err(CoreError::TooMany {
                    what: "kinematic boundary conditions",
                    count: out.held.len(),
                    limit: u8::MAX as usize,
                    fix: "merge regions that prescribe the same velocity",
                    place: Some(Place::Condition(k)),
                });
            }
            for &i in &selected {
                nodes.constraint[i] = out.held.len() as u8;
            }
            Ok(())
        };
        let density: Vec<[f64; 3]> = match bc {
            BoundaryCondition::Fixed { .. } => {
                let h = Held {
                    mask: [true; 3],
                    velocity: [0.0; 3],
                };
                hold(h, &Amplitude::constant(), &mut out)?;
                continue;
            }
            BoundaryCondition::Velocity {
                velocity,
                components,
                amplitude,
                ..
            } => {
                let h = Held {
                    mask: *components,
                    velocity: *velocity,
                };
                hold(h, amplitude, &mut out)?;
                continue;
            }
            BoundaryCondition::InitialVelocity { velocity, .. } => {
                for &i in &selected {
                    nodes.velocity[i] = *velocity;
                }
                continue;
            }
            BoundaryCondition::BodyForce { force_density, .. } => {
                vec![*force_density; selected.len()]
            }
            BoundaryCondition::Traction {
                normal,
                traction,
                depth,
                ..
            } => {
                let (layer, thickness) = loaded_layer(nodes, &selected, *normal, *depth);
                selected = layer;
                vec![traction.map(|t| t / thickness); selected.len()]
            }
        };
        let volume = |i: usize| nodes.state[i][3];
        let mut load = BodyLoad {
            condition: k,
            nodes: selected.len(),
            force: [0.0; 3],
            area: 0.0,
        };
        for (&i, b) in selected.iter().zip(&density) {
            (0..3).for_each(|c| load.force[c] += volume(i) * b[c]);
        }
        if let BoundaryCondition::Traction { traction, .. } = bc {
            // The face's area is what the force comes to per traction.
            let (t, f) = (norm(*traction), norm(load.force));
            load.area = if t > 0.0 { f / t } else { 0.0 };
        }
        out.loads.push(load);
        let amplitude = bc.amplitude().expect("a load has an amplitude");
        if amplitude.is_constant() {
            for (&i, b) in selected.iter().zip(&density) {
                for c in 0..3 {
                    nodes.body_force[i][c] += b[c];
                }
            }
            continue;
        }
        let id = match out.amplitudes.iter().position(|a| a == amplitude) {
            Some(id) => id,
            None => {
                out.amplitudes.push(amplitude.clone());
                amplitude_owner.push(k);
                if out.amplitudes.len() > u8::MAX as usize {
                    return Err(CoreError::TooMany {
                        what: "distinct amplitudes of loads",
                        count: out.amplitudes.len(),
                        limit: u8::MAX as usize,
                        fix: "give loads that vary alike the same amplitude",
                        place: Some(Place::Condition(k)),
                    });
                }
                out.amplitudes.len() - 1
            }
        };
        let tag = (id + 1) as u8;
        for (&i, b) in selected.iter().zip(&density) {
            match nodes.load_amplitude[i] {
                0 => nodes.load_amplitude[i] = tag,
                t if t == tag => {}
                t => {
                    return Err(CoreError::AmplitudesOverlap {
                        first: amplitude_owner[t as usize - 1],
                        second: k,
                        node: nodes.global_id[i],
                    })
                }
            }
            for c in 0..3 {
                nodes.load_density[i][c] += b[c];
            }
        }
    }
    for i in 0..n {
        if let Some(h) = held_of(&out.held, nodes.constraint[i]) {
            for c in 0..3 {
                if h.mask[c] {
                    nodes.velocity[i][c] = h.velocity[c];
                }
            }
        }
    }
    Ok(out)
}

/// A node's spacing h = V^(1/3) [m] from its volume `v` [m³]: the lattice spacing on a
/// lattice, the side of a cube of its volume otherwise.
fn spacing_of(v: f64) -> f64 {
    v.cbrt()
}

/// The nodes of `selected` a traction on the face along `normal` loads, and the layer's
/// thickness d [m] (its volume over the face's area): those within `depth` of the face,
/// which lies half a spacing beyond the outermost node (one layer, those within half
/// their spacing of the outermost, without a depth); the face's area is the outer
/// layer's Σ V/h.
fn loaded_layer(
    nodes: &Nodes,
    selected: &[usize],
    normal: Vec3,
    depth: Option<f64>,
) -> (Vec<usize>, f64) {
    let n = normal / normal.norm();
    let along = |i: usize| Vec3::from(nodes.reference[i]).dot(&n);
    let h = |i: usize| spacing_of(nodes.state[i][3]);
    let top = selected
        .iter()
        .map(|&i| along(i))
        .fold(f64::NEG_INFINITY, f64::max);
    let within = |i: usize, d: f64| along(i) >= top + 0.5 * h(i) - d;
    let pick = |d: &dyn Fn(usize) -> f64| -> Vec<usize> {
        selected
            .iter()
            .copied()
            .filter(|&i| within(i, d(i)))
            .collect()
    };
    let outer = pick(&h);
    let area: f64 = outer.iter().map(|&i| nodes.state[i][3] / h(i)).sum();
    let layer = match depth {
        None => outer,
        Some(d) => pick(&|i| d.max(h(i))),
    };
    let volume: f64 = layer.iter().map(|&i| nodes.state[i][3]).sum();
    (layer, volume / area)
}
