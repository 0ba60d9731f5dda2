//! Checking a parsed deck and lowering it to a peri-core [`Scenario`].
//!
//! Names resolve (materials, bodies), each key is known and given once, values have the
//! right dimension and are physical; every error keeps the span of the text it is about.
//! Block kinds and their keys:
//!
//! | block | keys |
//! | --- | --- |
//! | `material NAME` | `model = pmb`, `density`, `bulk_modulus` or `micromodulus` or `youngs_modulus` with `poisson_ratio` (0.25 for PMB), `critical_stretch` or `fracture_energy` or `unbreakable = true`, `compression` |
//! | `body NAME` | `material` (or, for a mesh, `blocks(SET = MATERIAL, …)`: one body `NAME/SET` per set, joined), `horizon`, `lattice = cubic(spacing = …, origin = (…))` with `shape = …`, or `nodes = file("…", unit = mm)` (x, y, z, volume), or `nodes = mesh("part.msh" \| "part.inp", unit = mm)` (each volume element of a Gmsh or Abaqus mesh a node at its centroid with its volume); `velocity` |
//! | `interface A B` | `micromodulus`, `critical_stretch` or `fracture_energy`, `compression` |
//! | `join A B` | (no keys) bonds bodies A and B to each other |
//! | `support NAME` | `shape` = `half_space(point, normal)`, `box(min, max)`, `sphere(centre, radius)` or `cylinder(base, axis, radius, height)`; `stiffness` (N/m); fixed, pushes nodes out |
//! | `impactor NAME` | `shape` = `sphere(radius)`, `cylinder(radius, height, axis)` or `box(size)`, centred on `position`; `mass`, `velocity`, `stiffness` (N/m, default from the material), `impacts` (repeat N times; without it, one impact), `rest_time` and `rest_decay` (between impacts the impactor waits that long while the target's velocities decay with that time constant; a rest time of 0 is none), or `rest = relax` / `relax(tolerance, max_iterations)` (between impacts the target is relaxed to equilibrium at once, its motion counted as damped), `impact_end = first_stop | settled` (an impact ends when the impactor first comes to rest or has rebounded, the default, or once it has been away or slow for 20 steps running; either way an impactor 20 steps out of contact, moving on and wholly past the target's far side has perforated it); every impact is a row of `impacts.csv`: outcome (`rebound`, `stopped`, `perforated`), start, exit and end times, peak force and acceleration, speed and velocity at the end (the residual velocity of a perforation), energy lost, damage |
//! | `indenter NAME` | `shape` as for an impactor, or `plane(normal)`; `path = ((t, (x, y, z)), …)`, moving at constant velocity between waypoints; `stiffness` (N/m² of F = K p², default from the material) |
//! | `fixed`, `velocity`, `body_force`, `traction`, `initial_velocity` | `region = SHAPE`, and `value` (not for `fixed`); `traction` (Pa) also `normal` (the face's outward normal: the region's nodes within `depth` of the face, default one layer, carry the traction as a body force t/d, d the layer's volume over the face's area); `velocity`, `body_force` and `traction` may have `amplitude = ramp(rise, hold, fall)` or `table((t, a), …)` (the value times a(t), piecewise linear; a node takes loads of one amplitude) |
//! | `pre_crack` | `origin`, `edge_a`, `edge_b` |
//! | `no_fail` | `region = SHAPE`: a bond with an end in it never breaks (by stretch or fatigue), e.g. where a load is applied |
//! | `periodic` | `x`, `y`, `z` = `(lo, hi)` |
//! | `run` | `duration` or `steps`, `timestep = auto(safety = …)` or a time, `surface_correction`, `contact` (short-range contact between nodes, off by default), `break_order = next_step | same_step` (whether a bond found past its threshold still acts in that step, as EMU and LAMMPS do, the default, or is gone at once), `rigid_contact = substeps | plain_step` (a node takes a rigid body's push in substeps, the default, or once a step as LAMMPS' `fix indent`), `until = impacts_done` (end early once every impactor's impacts are over), `solver = explicit | relaxation(tolerance = …, max_iterations = …)` (quasi-static loading by adaptive dynamic relaxation, each step a load step) with `load_steps` (the `duration`'s load history in that many steps, 1 by default) and, after it, `cycles` (fatigue cycles between the history's end and `load_ratio` of it, 0 by default, in blocks of at most `max_jump` cycles, as many as the bond nearest to failure lasts by default; each cycle a `duration` on the clock) |
//! | `output` | nested `vtk { every, to, fields, compression }` (frames and `.pvd` in directory `to`; `compression = lz4`, `zlib` or `none`), `history { every, to }` (CSV, with an energy plot `.svg` beside it), `impacts { to }` (per-impact CSV and plot), `summary { to }` (JSON) |
//!
//! Shapes: `box(min, max)`, `sphere(centre, radius)`, `cylinder(base, axis, radius,
//! height)`, `half_space(point, normal)`, `wedge(apex, opening, axis, angle, depth,
//! length)`, `surface("part.stl" | "part.obj", unit = mm, gap = …)` (the solid a closed
//! triangle surface bounds; holes up to `gap` across accepted, larger ones refused with
//! their place and size), `set("NAME", body = B)` (as a region: the elements of a mesh's
//! named set), and their compositions `union(…)`, `intersection(…)`, `difference(a, b)`,
//! `translate(shape, by)`.

mod body;
mod boundary;
mod context;
mod geometry;
mod interface;
mod lets;
mod material;
mod output;
mod plausibility;
mod plugin;
mod rigid;
mod run;
mod shape;
mod values;

use std::collections::HashMap;
use std::path::Path;

use peri_core::{Body, PmbMaterial, Scenario};

use crate::ast::{Block, Deck, Item, Name, Span};
use crate::diagnostic::Diagnostic;
use crate::eval::Env;
use crate::lowered::*;
use crate::plugin_host::PluginHost;
use crate::suggest::did_you_mean;

/// The block kinds peri knows.
const BLOCKS: [&str; 17] = [
    "material",
    "impactor",
    "support",
    "indenter",
    "body",
    "interface",
    "join",
    "fixed",
    "velocity",
    "body_force",
    "traction",
    "initial_velocity",
    "pre_crack",
    "no_fail",
    "periodic",
    "run",
    "output",
];

/// The checker's state: diagnostics so far and the names defined.
struct Checker<'a> {
    env: Env,
    diags: Vec<Diagnostic>,
    base_dir: &'a Path,
    /// Where plugins come from; `None` refuses every plugin.
    host: Option<&'a dyn PluginHost>,
    /// Every material declared; `None` where its block had errors (already reported), so
    /// references to it resolve without a second, misleading error.
    materials: Vec<(Name, Option<PmbMaterial>)>,
    /// Every body made, likewise, with its block's span.
    bodies: Vec<(Name, Option<Body>, Span)>,
    /// Each `body` block's name and the bodies it made (several when a node file has a
    /// material column: one per material, joined to each other).
    groups: Vec<(Name, Vec<usize>)>,
    /// Joins between the parts of one group.
    part_joins: Vec<[usize; 2]>,
    /// The named sets of the meshes read so far, as regions.
    mesh_sets: Vec<geometry::MeshSet>,
    /// What each surface and mesh file read holds, for `peri check`.
    geometry: Vec<GeometryFile>,
}

/// Checks `deck` (read from a file in `base_dir`, against which relative paths resolve)
/// with `overrides` applied, loading no plugin; returns every diagnostic found, or the
/// lowered deck.
///
/// ```
/// let deck = peri_deck::parse(
///     "material m { density = 1000 kg/m^3  bulk_modulus = 1 GPa  critical_stretch = 1e-3 }
///      body b { material = m  lattice = cubic(spacing = 1 mm)  horizon = 3 mm
///               shape = box(min = (0, 0, 0), max = (5 mm, 5 mm, 5 mm)) }
///      run { steps = 10 }",
/// ).unwrap();
/// let checked = peri_deck::check(&deck, &[], std::path::Path::new(".")).unwrap();
/// assert_eq!(checked.run, peri_deck::RunLength::Steps(10));
/// assert_eq!(checked.scenario.bodies[0].horizon, 3e-3);
///
/// // A density given as a pressure is refused, pointing at the number.
/// let bad = peri_deck::parse("material m { density = 1 GPa }").unwrap();
/// let diags = peri_deck::check(&bad, &[], std::path::Path::new(".")).unwrap_err();
/// assert!(diags[0].message.contains("density"));
/// ```
pub fn check(
    deck: &Deck,
    overrides: &[Override],
    base_dir: &Path,
) -> Result<CheckedDeck, Vec<Diagnostic>> {
    check_with(deck, overrides, base_dir, None)
}

/// As [`check`], with the plugins the deck names found and made by `host` (`None`:
/// refused).
pub fn check_with(
    deck: &Deck,
    overrides: &[Override],
    base_dir: &Path,
    host: Option<&dyn PluginHost>,
) -> Result<CheckedDeck, Vec<Diagnostic>> {
    let mut c = Checker {
        env: Env::default(),
        diags: Vec::new(),
        base_dir,
        host,
        materials: Vec::new(),
        bodies: Vec::new(),
        groups: Vec::new(),
        part_joins: Vec::new(),
        mesh_sets: Vec::new(),
        geometry: Vec::new(),
    };
    c.lets(deck, overrides);
    let blocks = c.blocks_by_kind(deck);
    let get = |k: &str| blocks.get(k).cloned().unwrap_or_default();
    for b in get("material") {
        c.material(b);
    }
    for b in get("body") {
        c.body(b);
    }
    let mut sc = Scenario {
        interfaces: get("interface")
            .into_iter()
            .filter_map(|b| c.interface(b))
            .collect(),
        ..Default::default()
    };
    for b in get("join") {
        sc.joins.extend(c.join(b).unwrap_or_default());
    }
    sc.joins.extend(c.part_joins.iter().copied());
    // Boundary conditions keep deck order: a later kinematic one wins on overlap.
    let mut region_names: Vec<String> = Vec::new();
    let mut boundary_spans = Vec::new();
    let mut of_kind = [0usize; 2];
    for item in &deck.items {
        if let Item::Block(b) = item {
            let kind = b.kind.text.as_str();
            if let "fixed" | "velocity" | "body_force" | "traction" | "initial_velocity" = kind {
                let bc = c.boundary(b);
                if let (Some(_), Some(k)) =
                    (&bc, ["fixed", "velocity"].iter().position(|&x| x == kind))
                {
                    of_kind[k] += 1;
                    let name = match b.labels.first() {
                        Some(_) => c
                            .labels(b, 1, &format!("one name: `{kind} NAME {{ … }}`"))
                            .map(|l| l[0].text.clone()),
                        None => Some(format!("{kind}{}", of_kind[k])),
                    };
                    if let Some(name) = name {
                        if region_names.contains(&name) {
                            c.diags.push(
                                Diagnostic::new(b.labels.first().map_or(b.kind.span, |l| l.span), format!("two boundary conditions are called `{name}`"), "the second")
                                    .help("give each `fixed` or `velocity` block its own name; their loads are reported under it"),
                            );
                        }
                        region_names.push(name);
                    }
                } else if bc.is_some() && !b.labels.is_empty() {
                    c.labels(b, 0, &format!("no name: `{kind} {{ … }}`"));
                }
                if bc.is_some() {
                    boundary_spans.push(b.span);
                }
                sc.boundary_conditions.extend(bc);
            }
        }
    }
    let mut impactor_spans = Vec::new();
    let mut impactor_names: Vec<Name> = Vec::new();
    for b in get("impactor") {
        if let Some((name, i)) = c.impactor(b, impactor_names.clone()) {
            sc.impactors.push(i);
            impactor_spans.push(b.span);
            impactor_names.push(name);
        }
    }
    let spans = |kind: &str| get(kind).iter().map(|b| b.span).collect::<Vec<_>>();
    let (support_spans, indenter_spans) = (spans("support"), spans("indenter"));
    sc.supports = get("support")
        .into_iter()
        .filter_map(|b| c.support(b))
        .collect();
    sc.indenters = get("indenter")
        .into_iter()
        .filter_map(|b| c.indenter(b))
        .collect();
    sc.pre_cracks = get("pre_crack")
        .into_iter()
        .filter_map(|b| c.pre_crack(b))
        .collect();
    sc.no_fail = (get("no_fail").into_iter())
        .filter_map(|b| c.no_fail(b))
        .collect();
    for b in get("periodic") {
        c.periodic(b, &mut sc.periodic);
    }
    let run = c.the_run(&get("run"), &mut sc);
    let mut outputs = Vec::new();
    for b in get("output") {
        c.output(b, &mut outputs);
    }
    let mut deck = c.lower(sc, run, outputs, impactor_spans)?;
    deck.support_spans = support_spans;
    deck.indenter_spans = indenter_spans;
    deck.region_names = region_names;
    deck.boundary_spans = boundary_spans;
    deck.warnings = plausibility::warnings(&deck, &blocks);
    Ok(deck)
}

impl<'a> Checker<'a> {
    /// The deck's blocks by kind, in deck order; an unknown kind is reported.
    fn blocks_by_kind<'d>(&mut self, deck: &'d Deck) -> HashMap<&'d str, Vec<&'d Block>> {
        let mut blocks: HashMap<&str, Vec<&Block>> = HashMap::new();
        for item in &deck.items {
            let Item::Block(b) = item else { continue };
            if BLOCKS.contains(&b.kind.text.as_str()) {
                blocks.entry(b.kind.text.as_str()).or_default().push(b);
                continue;
            }
            let d = Diagnostic::new(
                b.kind.span,
                format!("unknown block `{}`", b.kind.text),
                "not a block peri knows",
            );
            self.diags
                .push(match did_you_mean(&b.kind.text, BLOCKS.iter().copied()) {
                    Some(s) => d.help(format!("did you mean `{s}`?")),
                    None => d.help(format!("blocks are: {}", BLOCKS.join(", "))),
                });
        }
        blocks
    }

    /// The deck's one `run` block: missing or repeated is an error.
    fn the_run(&mut self, runs: &[&Block], sc: &mut Scenario) -> Option<RunLength> {
        let Some((r, rest)) = runs.split_first() else {
            self.diags.push(
                Diagnostic::new(
                    Span::default(),
                    "the deck has no `run` block",
                    "a deck needs one",
                )
                .help("add e.g. `run { duration = 30 us  timestep = auto(safety = 0.8) }`"),
            );
            return None;
        };
        for extra in rest {
            self.diags.push(
                Diagnostic::new(
                    extra.kind.span,
                    "a second `run` block",
                    "only one is allowed",
                )
                .also(r.kind.span, "the first is here")
                .help("merge the two blocks"),
            );
        }
        self.run(r, sc)
    }

    /// The checked deck, or every diagnostic found.
    fn lower(
        mut self,
        mut sc: Scenario,
        run: Option<RunLength>,
        outputs: Vec<Output>,
        impactor_spans: Vec<Span>,
    ) -> Result<CheckedDeck, Vec<Diagnostic>> {
        if self.bodies.is_empty() && self.diags.is_empty() {
            self.diags.push(
                Diagnostic::new(Span::default(), "the deck has no `body`", "nothing to simulate")
                    .help("add e.g. `body plate { material = glass  lattice = cubic(spacing = 1 mm)  horizon = 3 mm  shape = box(min = (0, 0, 0), max = (10 mm, 10 mm, 2 mm)) }`"),
            );
        }
        if !self.diags.is_empty() {
            return Err(self.diags);
        }
        sc.materials = self
            .materials
            .into_iter()
            .map(|(_, m)| m.expect("no diagnostics: every material was read"))
            .collect();
        let body_spans = self.bodies.iter().map(|(_, _, s)| *s).collect();
        sc.bodies = self
            .bodies
            .into_iter()
            .map(|(_, b, _)| b.expect("no diagnostics: every body was read"))
            .collect();
        Ok(CheckedDeck {
            scenario: sc,
            run: run.expect("no diagnostics means the run block was read"),
            outputs,
            body_spans,
            impactor_spans,
            support_spans: Vec::new(),
            indenter_spans: Vec::new(),
            region_names: Vec::new(),
            boundary_spans: Vec::new(),
            warnings: Vec::new(),
            geometry: self.geometry,
        })
    }
}
