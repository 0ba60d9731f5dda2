//! From scenario to nodes: every number the fill does not check itself is checked
//! ([`validate`]), then every body is filled with nodes and each node given its bond class
//! ([`fill_bodies`]): a lattice over the body's shape with the lattice calibration κ of
//! its horizon, or the nodes the scenario lists one by one.

use crate::error::{finite3, positive, CoreError, Place, Result};
use crate::geometry::lattice::{count_cubic, fill_cubic};
use crate::geometry::Vec3;
use crate::input::{
    Body, NodeSource, PmbMaterial, Relaxation, Scenario, Solver, Stiffness, Timestep,
};
use crate::model::bonds::partial_volume::{lattice_calibration, measured_calibration};
use crate::model::nodes::Nodes;
use crate::model::pairs::BondClass;

/// Most bond classes: their pairs must fit the `u8` pair index.
const MAX_CLASSES: usize = 22;

/// Checks every number of the scenario that filling the bodies does not check itself.
/// A relaxation's settings, and what it cannot run: impactors (whose flight is
/// dynamics, not a load history).
fn validate_relaxation(sc: &Scenario, r: &Relaxation) -> Result<()> {
    if !(r.tolerance > 0.0 && r.tolerance < 1.0) {
        return Err(CoreError::OutOfRange {
            what: "relaxation tolerance (residual over applied load)".into(),
            range: "in (0, 1)",
            value: r.tolerance,
        });
    }
    positive(|| "relaxation load step [s]".into(), r.load_step)?;
    if r.max_iterations == 0 {
        return Err(CoreError::BadSolver {
            why: "max_iterations is 0: give the iterations one relaxation may take, e.g. 100000"
                .into(),
        });
    }
    if let Some(c) = r.cycles {
        if !(0.0..1.0).contains(&c.ratio) {
            return Err(CoreError::OutOfRange {
                what: "load ratio of the fatigue cycles (trough over peak)".into(),
                range: "in [0, 1)",
                value: c.ratio,
            });
        }
        let times = c.start >= 0.0 && c.start.is_finite() && c.period > 0.0 && c.period.is_finite();
        if c.count == 0 || c.max_jump == 0 || !times {
            return Err(CoreError::BadSolver {
                why: format!(
                    "fatigue cycles need a count and a largest jump of at least 1, a start time ≥ 0 and a period > 0 (got {} cycles, jumps of at most {}, from {} s, {} s each)",
                    c.count, c.max_jump, c.start, c.period
                ),
            });
        }
        if sc.materials.iter().all(|m| m.fatigue.is_none()) {
            return Err(CoreError::BadSolver {
                why: "fatigue cycles need a material with a `fatigue` model: no bond would count them; give one, e.g. `fatigue = plugin(\"fatigue\", A = 200, m = 2)`".into(),
            });
        }
    }
    if let Some(imp) = sc.impactors.first() {
        return Err(CoreError::BadSolver {
            why: format!(
                "impactor `{}` flies, which is dynamics: relaxation loads through prescribed velocities, indenters and loads; drop the impactor or use the explicit solver",
                imp.name
            ),
        });
    }
    Ok(())
}

pub(crate) fn validate(sc: &Scenario) -> Result<()> {
    for m in &sc.materials {
        m.validate()?;
    }
    for i in &sc.interfaces {
        i.validate(sc.materials.len())?;
        let lps = |m: usize| sc.materials[m].lps.is_some();
        if i.micromodulus.is_some() && lps(i.a) && lps(i.b) {
            return Err(CoreError::BadMaterial {
                what: format!(
                    "the interface `{}`–`{}`",
                    sc.materials[i.a].name, sc.materials[i.b].name
                ),
                why: "bonds between two LPS materials take their forces from both ends' \
                      moduli, so a micromodulus has nothing to set: drop it"
                    .into(),
            });
        }
    }
    let lps = sc.materials.iter().any(|m| m.lps.is_some());
    if lps
        && sc
            .materials
            .iter()
            .any(|m| m.law.is_some() || m.fatigue.is_some())
    {
        return Err(CoreError::BadMaterial {
            what: "the scenario's materials".into(),
            why: "LPS materials do not yet run beside plugin laws or fatigue in one scenario: \
                  use PMB for the others, or split the run"
                .into(),
        });
    }
    for (k, bc) in sc.boundary_conditions.iter().enumerate() {
        bc.validate(k)?;
    }
    for (k, c) in sc.pre_cracks.iter().enumerate() {
        c.validate(k)?;
    }
    for (k, z) in sc.no_fail.iter().enumerate() {
        z.validate(&format!("no-fail zone #{k}"))?;
    }
    match sc.timestep {
        Timestep::Auto { safety } => {
            if !(safety > 0.0 && safety <= 1.0) {
                return Err(CoreError::OutOfRange {
                    what: "timestep safety factor".into(),
                    range: "in (0, 1]",
                    value: safety,
                });
            }
        }
        Timestep::Fixed(dt) => {
            positive(|| "fixed timestep [s]".into(), dt)?;
        }
    }
    if let Solver::Relaxation(r) = sc.solver {
        validate_relaxation(sc, &r)?;
    }
    if sc.bodies.len() > u16::MAX as usize {
        return Err(CoreError::TooMany {
            what: "bodies",
            count: sc.bodies.len(),
            limit: u16::MAX as usize,
            fix: "merge bodies of the same material",
            place: Some(Place::Body(sc.bodies[u16::MAX as usize].name.clone())),
        });
    }
    for j in &sc.joins {
        for &b in j {
            if b >= sc.bodies.len() {
                return Err(CoreError::BadIndex {
                    what: "a join".into(),
                    kind: "body",
                    index: b,
                    count: sc.bodies.len(),
                    place: None,
                });
            }
        }
    }

    Ok(())
}

/// What a scenario's model will take, estimated from counts before anything is made.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Footprint {
    /// Nodes.
    pub nodes: f64,
    /// Bond ends: every node with the full family of its horizon (an overestimate at
    /// surfaces).
    pub bond_ends: f64,
    /// Bytes the build needs at its peak (node and bond arrays, the search's and the
    /// contact lists' buffers).
    pub bytes: f64,
}

/// Bytes per node beyond the node arrays while building (grid, counts, offsets, volumes,
/// spacings) and for contact lists.
const BUILD_BYTES_PER_NODE: f64 = 64.0;
/// Bytes per bond end: 12 stored, and the build's transient counts.
const BYTES_PER_BOND_END: f64 = 13.0;

/// The model's size from the scenario's counts alone: lattice points counted by
/// sampling, families as 4π/3 (δ/Δx)³ ends a node. Cheap even for a model far too large
/// to build.
pub fn estimate(sc: &Scenario) -> Footprint {
    let mut nodes = 0.0;
    let mut ends = 0.0;
    for body in &sc.bodies {
        let (n, spacing) = match &body.nodes {
            NodeSource::Lattice {
                shape,
                spacing,
                anchor,
            } => (
                count_cubic(shape, *spacing, *anchor).unwrap_or(0.0),
                *spacing,
            ),
            NodeSource::Explicit { volumes, .. } => {
                let n = volumes.len() as f64;
                (n, (volumes.iter().sum::<f64>() / n.max(1.0)).cbrt())
            }
        };
        let m = body.horizon / spacing;
        nodes += n;
        ends += n * 4.0 / 3.0 * std::f64::consts::PI * m.powi(3);
    }
    let per_node = crate::Simulation::BYTES_PER_NODE as f64 + BUILD_BYTES_PER_NODE;
    Footprint {
        nodes,
        bond_ends: ends,
        bytes: nodes * per_node + ends * BYTES_PER_BOND_END,
    }
}

/// Fills every body with nodes and assigns each its bond class.
pub(crate) fn fill_bodies(sc: &Scenario) -> Result<(Nodes, Vec<BondClass>)> {
    let mut classes: Vec<BondClass> = Vec::new();
    let mut nodes = Nodes::default();
    for (bi, body) in sc.bodies.iter().enumerate() {
        let name = &body.name;
        if body.material >= sc.materials.len() {
            return Err(CoreError::BadIndex {
                what: format!("body `{name}`"),
                kind: "material",
                index: body.material,
                count: sc.materials.len(),
                place: Some(Place::Body(name.clone())),
            });
        }
        let mat = &sc.materials[body.material];
        positive(|| format!("horizon of body `{name}` [m]"), body.horizon)?;
        finite3(
            || format!("initial velocity of body `{name}` [m/s]"),
            body.initial_velocity,
        )?;
        let (positions, volumes, kappa) = body_nodes(body, mat)?;
        if positions.is_empty() {
            return Err(CoreError::EmptyBody {
                body: name.clone(),
                why: "no lattice point falls inside its shape; make the shape larger \
                      than the spacing or the spacing smaller"
                    .into(),
            });
        }
        let class = BondClass {
            material: body.material,
            horizon: body.horizon,
            kappa,
            no_fail: false,
        };
        let mut class_of = |class: BondClass| {
            let ci = match classes.iter().position(|c| *c == class) {
                Some(ci) => ci,
                None => {
                    classes.push(class);
                    classes.len() - 1
                }
            };
            if classes.len() > MAX_CLASSES {
                return Err(CoreError::TooMany {
                    what: "distinct (material, horizon, lattice, no-fail) combinations",
                    count: classes.len(),
                    limit: MAX_CLASSES,
                    fix: "give bodies of one material the same horizon and spacing",
                    place: Some(Place::Body(name.clone())),
                });
            }
            Ok(ci)
        };
        let ci = class_of(class)?;
        // Nodes in a no-fail zone get the class's unbreakable twin.
        let in_zone = |p: &[f64; 3]| sc.no_fail.iter().any(|z| z.contains(&Vec3::from(*p)));
        let ci_zone = match positions.iter().any(in_zone) {
            true => class_of(BondClass {
                no_fail: true,
                ..class
            })?,
            false => ci,
        };
        for (p, v) in positions.into_iter().zip(volumes) {
            let ci = if in_zone(&p) { ci_zone } else { ci };
            nodes.global_id.push(nodes.reference.len() as u64);
            nodes.reference.push(p);
            nodes.state.push([p[0], p[1], p[2], v]);
            nodes.velocity.push(body.initial_velocity);
            nodes.density.push(mat.density);
            nodes.material.push(body.material as u16);
            nodes.body.push(bi as u16);
            nodes.class.push(ci as u8);
        }
    }
    Ok((nodes, classes))
}

/// One body's node positions [m], volumes [m³] and lattice calibration κ.
fn body_nodes(body: &Body, mat: &PmbMaterial) -> Result<(Vec<[f64; 3]>, Vec<f64>, f64)> {
    let name = &body.name;
    match &body.nodes {
        NodeSource::Lattice {
            shape,
            spacing,
            anchor,
        } => {
            positive(|| format!("lattice spacing of body `{name}` [m]"), *spacing)?;
            if body.horizon < *spacing {
                return Err(CoreError::HorizonBelowSpacing {
                    body: name.clone(),
                    horizon: body.horizon,
                    spacing: *spacing,
                });
            }
            shape.validate(&format!("body `{name}`"))?;
            if let Some(a) = anchor {
                finite3(
                    || format!("lattice anchor of body `{name}` [m]"),
                    [a.x, a.y, a.z],
                )?;
            }
            let pts = fill_cubic(shape, *spacing, *anchor)
                .ok_or_else(|| CoreError::UnboundedShape { body: name.clone() })?;
            let v = spacing.powi(3);
            let kappa = match mat.stiffness {
                Stiffness::BulkModulus(_) => lattice_calibration(body.horizon / spacing),
                Stiffness::Micromodulus(_) => 1.0,
            };
            let n = pts.len();
            Ok((pts, vec![v; n], kappa))
        }
        NodeSource::Explicit { positions, volumes } => {
            if positions.len() != volumes.len() {
                return Err(CoreError::LengthMismatch {
                    what: format!("nodes of body `{name}`"),
                    left: "positions",
                    left_len: positions.len(),
                    right: "volumes",
                    right_len: volumes.len(),
                    place: Some(Place::Body(name.clone())),
                });
            }
            for (k, (p, &v)) in positions.iter().zip(volumes).enumerate() {
                finite3(|| format!("position of node {k} of `{name}` [m]"), *p)?;
                positive(|| format!("volume of node {k} of `{name}` [m^3]"), v)?;
            }
            let kappa = match mat.stiffness {
                Stiffness::BulkModulus(_) => measured_calibration(positions, volumes, body.horizon),
                Stiffness::Micromodulus(_) => 1.0,
            };
            Ok((positions.clone(), volumes.clone(), kappa))
        }
    }
}
