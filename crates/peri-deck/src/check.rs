//! Checking a parsed deck and lowering it to a peri-core [`Scenario`].
//!
//! Names resolve (materials, bodies), each key is known and given once, values have the
//! right dimension and are physical; every error keeps the span of the text it is about.
//! Block kinds and their keys:
//!
//! | block | keys |
//! | --- | --- |
//! | `material NAME` | `model = pmb`, `density`, `bulk_modulus` or `micromodulus`, `critical_stretch` or `fracture_energy` or `unbreakable = true`, `compression` |
//! | `body NAME` | `material`, `horizon`, `lattice = cubic(spacing = …, origin = (…))` with `shape = …`, or `nodes = file("…", unit = mm)`; `velocity` |
//! | `interface A B` | `micromodulus`, `critical_stretch` or `fracture_energy`, `compression` |
//! | `join A B` | (no keys) bonds bodies A and B to each other |
//! | `support NAME` | `shape` = `half_space(point, normal)`, `box(min, max)`, `sphere(centre, radius)` or `cylinder(base, axis, radius, height)`; `stiffness` (N/m); fixed, pushes nodes out |
//! | `impactor NAME` | `shape` = `sphere(radius)`, `cylinder(radius, height, axis)` or `box(size)`, centred on `position`; `mass`, `velocity`, `stiffness` (N/m, default from the material), `impacts` (repeat N times), `rest_time` and `rest_decay` (between impacts the impactor waits that long while the target's velocities decay with that time constant; a rest time of 0 is none) |
//! | `indenter NAME` | `shape` as for an impactor, or `plane(normal)`; `path = ((t, (x, y, z)), …)`, moving at constant velocity between waypoints; `stiffness` (N/m² of F = K p², default from the material) |
//! | `fixed`, `velocity`, `body_force`, `initial_velocity` | `region = SHAPE`, and `value` (not for `fixed`) |
//! | `pre_crack` | `origin`, `edge_a`, `edge_b` |
//! | `periodic` | `x`, `y`, `z` = `(lo, hi)` |
//! | `run` | `duration` or `steps`, `timestep = auto(safety = …)` or a time, `surface_correction`, `contact` (short-range contact between nodes, off by default), `until = impacts_done` (end early once every impactor's impacts are over) |
//! | `output` | nested `vtk { every, to, fields, compression }` (frames and `.pvd` in directory `to`; `compression = lz4`, `zlib` or `none`), `history { every, to }` (CSV, with an energy plot `.svg` beside it), `impacts { to }` (per-impact CSV and plot), `summary { to }` (JSON) |
//!
//! Shapes: `box(min, max)`, `sphere(centre, radius)`, `cylinder(base, axis, radius,
//! height)`, `half_space(point, normal)`, `wedge(apex, opening, axis, angle, depth,
//! length)`, `union(…)`, `intersection(…)`, `difference(a, b)`, `translate(shape, by)`.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use peri_core::{
    Body, BondLaw, BoundaryCondition, Failure, Interface, Law, NodeSource, PmbMaterial, PreCrack,
    RigidShape, Scenario, Shape, Stiffness, Timestep, Vec3, Waypoint,
};

use crate::ast::{Block, Deck, Entry, Item, Name, Span};
use crate::diagnostic::Diagnostic;
use crate::eval::{CallArgs, Env, Val, Value};
use crate::nodes_file;
use crate::plugins::{self, Made};
use crate::suggest::did_you_mean;
use crate::units::{self, Dim};
use peri_plugin::host::Kind;

/// The dimension of a plugin parameter's unit (`1`, or an expression such as `J/m^2`).
fn unit_dim(unit: &str) -> Option<Dim> {
    if unit.trim() == "1" {
        return Some(Dim::NONE);
    }
    let e = crate::parse::parse_expr(&format!("1 {unit}")).ok()?;
    let mut diags = Vec::new();
    match Env::default().eval(&e, &mut diags).v {
        Value::Num { dim, .. } if diags.is_empty() => Some(dim),
        _ => None,
    }
}

/// How long to run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum RunLength {
    /// Simulated time [s].
    Duration(f64),
    /// A number of steps.
    Steps(u64),
}

/// When an output is written.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Every {
    /// Every so much simulated time [s].
    Time(f64),
    /// Every so many steps.
    Steps(u64),
}

/// Fields a VTK frame can hold.
pub const VTK_FIELDS: [&str; 9] = [
    "displacement",
    "velocity",
    "damage",
    "material",
    "body",
    "broken_bonds",
    "stress",
    "von_mises",
    "node_id",
];

/// Compressors a VTK output can use.
pub const VTK_COMPRESSION: [&str; 3] = ["lz4", "zlib", "none"];

/// The output kinds, as nested blocks of `output`.
const OUTPUTS: [&str; 4] = ["vtk", "history", "impacts", "summary"];

/// One output of the deck.
#[derive(Debug, Clone, PartialEq)]
pub enum Output {
    /// VTK frames and a `.pvd` series in a directory.
    Vtk {
        /// Interval.
        every: Every,
        /// Directory (relative paths from where peri runs).
        to: PathBuf,
        /// Point fields to write.
        fields: Vec<String>,
        /// One of [`VTK_COMPRESSION`].
        compression: String,
    },
    /// A CSV history of global observables (and an SVG plot of the energies beside it).
    History {
        /// Interval.
        every: Every,
        /// File (relative paths from where peri runs).
        to: PathBuf,
    },
    /// The per-impact table as CSV (and an SVG plot beside it).
    Impacts {
        /// File.
        to: PathBuf,
    },
    /// The run summary as JSON.
    Summary {
        /// File.
        to: PathBuf,
    },
}

/// A checked deck: the scenario and what to do with it.
#[derive(Debug, Clone, PartialEq)]
pub struct CheckedDeck {
    /// The physics, for peri-core.
    pub scenario: Scenario,
    /// How long to run.
    pub run: RunLength,
    /// Outputs, in deck order.
    pub outputs: Vec<Output>,
    /// The span of each body's block, by index, to point core errors at.
    pub body_spans: Vec<Span>,
    /// The span of each impactor's block, by index.
    pub impactor_spans: Vec<Span>,
}

/// A `--set NAME=VALUE` override of a `let`.
#[derive(Debug, Clone, PartialEq)]
pub struct Override {
    /// The variable.
    pub name: String,
    /// The value's text (parsed as an expression with units).
    pub value: String,
}

impl std::str::FromStr for Override {
    type Err = String;

    /// Reads `NAME=VALUE` (spaces around either trimmed), as `--set` takes it.
    fn from_str(s: &str) -> Result<Self, String> {
        match s.split_once('=') {
            Some((n, v)) if !n.trim().is_empty() => Ok(Override {
                name: n.trim().to_owned(),
                value: v.trim().to_owned(),
            }),
            _ => Err(format!("`{s}`: expected NAME=VALUE, e.g. dx=1mm")),
        }
    }
}

/// The block kinds peri knows.
const BLOCKS: [&str; 15] = [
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
    "initial_velocity",
    "pre_crack",
    "periodic",
    "run",
    "output",
];

/// The checker's state: diagnostics so far and the names defined.
struct Checker<'a> {
    env: Env,
    diags: Vec<Diagnostic>,
    base_dir: &'a Path,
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
}

/// Checks `deck` (read from a file in `base_dir`, against which relative paths resolve)
/// with `overrides` applied; returns every diagnostic found, or the lowered deck.
pub fn check(
    deck: &Deck,
    overrides: &[Override],
    base_dir: &Path,
) -> Result<CheckedDeck, Vec<Diagnostic>> {
    let mut c = Checker {
        env: Env::default(),
        diags: Vec::new(),
        base_dir,
        materials: Vec::new(),
        bodies: Vec::new(),
        groups: Vec::new(),
        part_joins: Vec::new(),
    };
    c.lets(deck, overrides);
    let mut blocks: HashMap<&str, Vec<&Block>> = HashMap::new();
    for item in &deck.items {
        if let Item::Block(b) = item {
            if !BLOCKS.contains(&b.kind.text.as_str()) {
                let mut d = Diagnostic::new(
                    b.kind.span,
                    format!("unknown block `{}`", b.kind.text),
                    "not a block peri knows",
                );
                d = match did_you_mean(&b.kind.text, BLOCKS.iter().copied()) {
                    Some(s) => d.help(format!("did you mean `{s}`?")),
                    None => d.help(format!("blocks are: {}", BLOCKS.join(", "))),
                };
                c.diags.push(d);
                continue;
            }
            blocks.entry(b.kind.text.as_str()).or_default().push(b);
        }
    }
    let get = |k: &str| blocks.get(k).cloned().unwrap_or_default();
    for b in get("material") {
        c.material(b);
    }
    for b in get("body") {
        c.body(b);
    }
    let mut sc = Scenario::default();
    for b in get("interface") {
        if let Some(i) = c.interface(b) {
            sc.interfaces.push(i);
        }
    }
    for b in get("join") {
        if let Some(j) = c.join(b) {
            sc.joins.extend(j);
        }
    }
    sc.joins.extend(c.part_joins.iter().copied());
    // Boundary conditions keep deck order: a later kinematic one wins on overlap.
    for item in &deck.items {
        if let Item::Block(b) = item {
            if let Some(bc) = match b.kind.text.as_str() {
                "fixed" | "velocity" | "body_force" | "initial_velocity" => c.boundary(b),
                _ => None,
            } {
                sc.boundary_conditions.push(bc);
            }
        }
    }
    let (mut impactor_spans, mut impactor_names) = (Vec::new(), Vec::new());
    for b in get("impactor") {
        if let Some((name, i)) = c.impactor(b, impactor_names.clone()) {
            sc.impactors.push(i);
            impactor_spans.push(b.span);
            impactor_names.push(name);
        }
    }
    for b in get("support") {
        if let Some(s) = c.support(b) {
            sc.supports.push(s);
        }
    }
    for b in get("indenter") {
        if let Some(i) = c.indenter(b) {
            sc.indenters.push(i);
        }
    }
    for b in get("pre_crack") {
        if let Some(p) = c.pre_crack(b) {
            sc.pre_cracks.push(p);
        }
    }
    for b in get("periodic") {
        c.periodic(b, &mut sc.periodic);
    }
    let runs = get("run");
    let run = match runs.as_slice() {
        [] => {
            c.diags.push(
                Diagnostic::new(
                    Span::default(),
                    "the deck has no `run` block",
                    "a deck needs one",
                )
                .help("add e.g. `run { duration = 30 us  timestep = auto(safety = 0.8) }`"),
            );
            None
        }
        [r, rest @ ..] => {
            for extra in rest {
                c.diags.push(
                    Diagnostic::new(
                        extra.kind.span,
                        "a second `run` block",
                        "only one is allowed",
                    )
                    .also(r.kind.span, "the first is here")
                    .help("merge the two blocks"),
                );
            }
            c.run(r, &mut sc)
        }
    };
    let mut outputs = Vec::new();
    for b in get("output") {
        c.output(b, &mut outputs);
    }
    if c.bodies.is_empty() && c.diags.is_empty() {
        c.diags.push(
            Diagnostic::new(Span::default(), "the deck has no `body`", "nothing to simulate")
                .help("add e.g. `body plate { material = glass  lattice = cubic(spacing = 1 mm)  horizon = 3 mm  shape = box(min = (0, 0, 0), max = (10 mm, 10 mm, 2 mm)) }`"),
        );
    }
    if !c.diags.is_empty() {
        return Err(c.diags);
    }
    sc.materials = c
        .materials
        .into_iter()
        .map(|(_, m)| m.expect("no diagnostics: every material was read"))
        .collect();
    let body_spans = c.bodies.iter().map(|(_, _, s)| *s).collect();
    sc.bodies = c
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
    })
}

/// The entries of one block, taken key by key; what is left over is an unknown key.
struct Fields<'b> {
    block: &'b Block,
    vals: Vec<(Name, Val, bool)>,
}

impl Checker<'_> {
    fn lets(&mut self, deck: &Deck, overrides: &[Override]) {
        let mut seen: HashMap<&str, Span> = HashMap::new();
        let mut used = vec![false; overrides.len()];
        for item in &deck.items {
            let Item::Let { name, value } = item else {
                continue;
            };
            if units::is_unit_name(&name.text) {
                self.diags.push(
                    Diagnostic::new(
                        name.span,
                        format!("`{}` is a unit and cannot be a variable", name.text),
                        "reserved",
                    )
                    .help("pick another name, e.g. `let dx = 0.5 mm`"),
                );
                continue;
            }
            if let Some(first) = seen.insert(&name.text, name.span) {
                self.diags.push(
                    Diagnostic::new(
                        name.span,
                        format!("`{}` is defined twice", name.text),
                        "defined again here",
                    )
                    .also(first, "first defined here")
                    .help("remove one, or use `--set` to change a value from the command line"),
                );
                continue;
            }
            let v = match overrides.iter().position(|o| o.name == name.text) {
                Some(k) => {
                    used[k] = true;
                    self.override_value(&overrides[k], name)
                }
                None => self.env.eval(value, &mut self.diags),
            };
            self.env.bind(&name.text, v);
        }
        for (o, u) in overrides.iter().zip(used) {
            if !u {
                let known: Vec<&str> = seen.keys().copied().collect();
                let mut d = Diagnostic::new(
                    Span::default(),
                    format!("--set {}: the deck defines no `let {}`", o.name, o.name),
                    "the deck starts here",
                );
                d = match did_you_mean(&o.name, known.iter().copied()) {
                    Some(s) => d.help(format!("did you mean `--set {s}=…`?")),
                    None if known.is_empty() => d.help("the deck has no `let` variables to set"),
                    None => d.help(format!("variables you can set: {}", sorted(known))),
                };
                self.diags.push(d);
            }
        }
    }

    fn override_value(&mut self, o: &Override, at: &Name) -> Val {
        let bad = |msg: String| {
            Diagnostic::new(
                at.span,
                format!("--set {}={}: {msg}", o.name, o.value),
                "the variable set from the command line",
            )
            .help("give a value with its unit, e.g. `--set dx=0.5mm`")
        };
        match crate::parse::parse_expr(&o.value) {
            Ok(e) => {
                let mut inner = Vec::new();
                let v = self.env.eval(&e, &mut inner);
                if let Some(d) = inner.first() {
                    self.diags.push(bad(d.message.clone()));
                    return Val {
                        v: Value::Poison,
                        span: at.span,
                    };
                }
                Val {
                    v: v.v,
                    span: at.span,
                }
            }
            Err(d) => {
                self.diags.push(bad(d.message));
                Val {
                    v: Value::Poison,
                    span: at.span,
                }
            }
        }
    }

    fn fields<'b>(&mut self, b: &'b Block, allow_blocks: bool) -> Fields<'b> {
        let mut vals: Vec<(Name, Val, bool)> = Vec::new();
        for e in &b.entries {
            match e {
                Entry::Assign { key, value } => {
                    if let Some((first, _, _)) = vals.iter().find(|(k, _, _)| k.text == key.text) {
                        self.diags.push(
                            Diagnostic::new(
                                key.span,
                                format!(
                                    "`{}` is given twice in this `{}` block",
                                    key.text, b.kind.text
                                ),
                                "given again here",
                            )
                            .also(first.span, "first given here")
                            .help("keep one of them"),
                        );
                        continue;
                    }
                    let v = self.env.eval(value, &mut self.diags);
                    vals.push((key.clone(), v, false));
                }
                Entry::Block(inner) if !allow_blocks => self.diags.push(
                    Diagnostic::new(
                        inner.kind.span,
                        format!("a `{}` block cannot hold blocks", b.kind.text),
                        "nested block",
                    )
                    .help("write `key = value` entries here"),
                ),
                Entry::Block(_) => {}
            }
        }
        Fields { block: b, vals }
    }

    /// Reports unused keys of `f` as unknown, suggesting the nearest of `allowed`.
    fn finish(&mut self, f: Fields<'_>, allowed: &[&str]) {
        for (k, _, used) in &f.vals {
            if *used {
                continue;
            }
            let mut d = Diagnostic::new(
                k.span,
                format!(
                    "unknown key `{}` in a `{}` block",
                    k.text, f.block.kind.text
                ),
                "not a key of this block",
            );
            d = match did_you_mean(&k.text, allowed.iter().copied()) {
                Some(s) => d.help(format!("did you mean `{s}`?")),
                None => d.help(format!(
                    "keys of `{}`: {}",
                    f.block.kind.text,
                    allowed.join(", ")
                )),
            };
            self.diags.push(d);
        }
    }

    fn labels(&mut self, b: &Block, n: usize, what: &str) -> Option<Vec<Name>> {
        if b.labels.len() == n {
            return Some(b.labels.clone());
        }
        let span = b.labels.first().map_or(b.kind.span, |l| {
            l.span.join(b.labels.last().expect("non-empty").span)
        });
        self.diags.push(
            Diagnostic::new(
                span,
                format!("`{}` takes {what}", b.kind.text),
                format!("{} name(s) given", b.labels.len()),
            )
            .help(format!(
                "write `{} {} {{ … }}`",
                b.kind.text,
                example_labels(n)
            )),
        );
        None
    }

    /// The one name of block `b` (`KIND NAME { … }`), unless it is missing or repeats one
    /// of `taken`.
    fn unique_name(&mut self, b: &Block, taken: Vec<Name>) -> Option<Name> {
        let kind = b.kind.text.clone();
        let l = self.labels(b, 1, &format!("one name: `{kind} NAME {{ … }}`"))?;
        let name = l[0].clone();
        if let Some(first) = taken.iter().find(|n| n.text == name.text) {
            self.diags.push(dup_name(&name, first.span, &kind));
            return None;
        }
        Some(name)
    }

    fn material(&mut self, b: &Block) {
        let taken = self.materials.iter().map(|(n, _)| n.clone()).collect();
        let Some(name) = self.unique_name(b, taken) else {
            return;
        };
        let mut f = self.fields(b, false);
        // `None`: PMB; `Some(None)`: a plugin that failed (reported).
        let mut law: Option<Option<Law<dyn BondLaw>>> = None;
        if let Some(m) = f.take("model") {
            match call(&m) {
                Some((n, _)) if n.text == "plugin" => {
                    law = Some(match self.plugin(&m, Kind::Material) {
                        Some(Made::Material(l)) => Some(l),
                        _ => None,
                    });
                }
                _ if word(&m).as_deref() == Some("pmb") => {}
                _ => self.diags.push(
                    Diagnostic::new(m.span, "unknown material model", "not `pmb` or a plugin")
                        .help("write `model = pmb` (built in) or `model = plugin(\"microplastic\", yield_stretch = 0.00164, break_stretch = 0.25)`; `peri plugins` lists the plugins found"),
                ),
            }
        }
        let fatigue = match f.take("fatigue") {
            Some(v) => match self.plugin(&v, Kind::Fatigue) {
                Some(Made::Fatigue(l)) => Some(Some(l)),
                _ => Some(None),
            },
            None => None,
        };
        let cycles = match f.take("cycles_per_impact") {
            Some(v) if fatigue.is_some() => self.positive(&v, Dim::NONE, "cycles_per_impact"),
            Some(v) => {
                self.diags.push(
                    Diagnostic::new(
                        v.span,
                        "`cycles_per_impact` needs a `fatigue` model",
                        "no fatigue here",
                    )
                    .help("add `fatigue = plugin(\"fatigue\", A = …, m = …)` or drop this key"),
                );
                None
            }
            None => Some(1.0),
        };
        let density = match f.take("density") {
            Some(v) => self.positive(&v, Dim::DENSITY, "density"),
            None => {
                self.missing(b, "density", "e.g. `density = 2200 kg/m^3`");
                None
            }
        };
        let stiffness = match (f.take("bulk_modulus"), f.take("micromodulus")) {
            (Some(k), None) => self
                .positive(&k, Dim::PRESSURE, "bulk_modulus")
                .map(Stiffness::BulkModulus),
            (None, Some(c)) => self
                .positive(&c, Dim::MICROMODULUS, "micromodulus")
                .map(Stiffness::Micromodulus),
            (Some(k), Some(c)) => {
                self.diags.push(
                    Diagnostic::new(
                        c.span,
                        "give `bulk_modulus` or `micromodulus`, not both",
                        "second stiffness",
                    )
                    .also(k.span, "first stiffness")
                    .help("the micromodulus follows from the bulk modulus: c = 18k/(πδ⁴)"),
                );
                None
            }
            (None, None) => {
                self.missing(
                    b,
                    "bulk_modulus",
                    "e.g. `bulk_modulus = 14.9 GPa` (or `micromodulus = … N/m^6`)",
                );
                None
            }
        };
        let (failure, compression) = if law.is_some() {
            // A plugin breaks its bonds by its own law.
            for key in [
                "critical_stretch",
                "fracture_energy",
                "unbreakable",
                "compression",
            ] {
                if let Some(v) = f.take(key) {
                    self.diags.push(
                        Diagnostic::new(v.span, format!("`{key}` is for PMB materials"), "not for a plugin model")
                            .help("a plugin model breaks its bonds by its own parameters: give them inside `plugin(…)`"),
                    );
                }
            }
            (Some(Failure::Unbreakable), Some(0.0))
        } else {
            let failure = self.failure(&mut f, b, true);
            let compression = match f.take("compression") {
                Some(a) => self.non_negative(&a, "compression"),
                None => Some(0.0),
            };
            (failure, compression)
        };
        self.finish(
            f,
            &[
                "model",
                "density",
                "bulk_modulus",
                "micromodulus",
                "critical_stretch",
                "fracture_energy",
                "unbreakable",
                "compression",
                "fatigue",
                "cycles_per_impact",
            ],
        );
        let m = match (density, stiffness, failure, compression, cycles) {
            (Some(density), Some(stiffness), Some(failure), Some(compression), Some(cycles)) => {
                let law = match law {
                    Some(Some(l)) => Some(l),
                    Some(None) => return self.materials.push((name, None)),
                    None => None,
                };
                let fatigue = match fatigue {
                    Some(Some(l)) => Some(peri_core::Fatigue {
                        law: l,
                        cycles_per_impact: cycles,
                    }),
                    Some(None) => return self.materials.push((name, None)),
                    None => None,
                };
                Some(PmbMaterial {
                    name: name.text.clone(),
                    density,
                    stiffness,
                    failure,
                    compression,
                    law,
                    fatigue,
                })
            }
            _ => None,
        };
        self.materials.push((name, m));
    }

    /// `plugin("NAME" or "PATH", param = value, …)`: found, opened, checked and made.
    fn plugin(&mut self, v: &Val, want: Kind) -> Option<Made> {
        let what = match want {
            Kind::Material => "material",
            Kind::Fatigue => "fatigue",
        };
        let eg = match want {
            Kind::Material => {
                "`plugin(\"microplastic\", yield_stretch = 0.00164, break_stretch = 0.25)`"
            }
            Kind::Fatigue => "`plugin(\"fatigue\", A = 1e3, m = 2)`",
        };
        let Some((call_name, args)) = call(v) else {
            self.diags.push(
                Diagnostic::new(
                    v.span,
                    format!("a {what} plugin is `plugin(\"NAME\", …)`"),
                    "not a plugin",
                )
                .help(format!("write e.g. {eg}")),
            );
            return None;
        };
        let (call_name, args) = (call_name.clone(), args.to_vec());
        let Some((
            None,
            Val {
                v: Value::Str(name),
                span,
            },
        )) = args.first().cloned()
        else {
            self.diags.push(
                Diagnostic::new(
                    call_name.span,
                    "`plugin` needs the plugin's name first, in quotes",
                    "no name",
                )
                .help(format!("write e.g. {eg}")),
            );
            return None;
        };
        let plugin = match plugins::open(&name, self.base_dir) {
            Ok(p) => p,
            Err(e) => {
                self.diags.push(
                    Diagnostic::new(span, e, "this plugin")
                        .help("`peri plugins` lists the plugins found and where it looks"),
                );
                return None;
            }
        };
        if plugin.kind != want {
            self.diags.push(
                Diagnostic::new(
                    span,
                    format!("`{}` is not a {what} plugin", plugin.name),
                    "wrong kind",
                )
                .help(format!("a {what} model goes here, e.g. {eg}")),
            );
            return None;
        }
        let mut values: Vec<Option<f64>> = plugin.params.iter().map(|p| p.default).collect();
        let mut ok = true;
        let names: Vec<&str> = plugin.params.iter().map(|p| p.name.as_str()).collect();
        let listing = plugin
            .params
            .iter()
            .map(|p| match p.default {
                Some(d) => format!("{} [{}] = {d}", p.name, p.unit),
                None => format!("{} [{}] (required)", p.name, p.unit),
            })
            .collect::<Vec<_>>()
            .join(", ");
        for (key, val) in &args[1..] {
            let Some(key) = key else {
                self.diags.push(
                    Diagnostic::new(val.span, "plugin parameters are named", "which parameter?")
                        .help(format!("`{}` takes {listing}", plugin.name)),
                );
                ok = false;
                continue;
            };
            let Some(k) = names.iter().position(|n| *n == key.text) else {
                let d = Diagnostic::new(
                    key.span,
                    format!("`{}` has no parameter `{}`", plugin.name, key.text),
                    "unknown parameter",
                );
                self.diags
                    .push(match did_you_mean(&key.text, names.iter().copied()) {
                        Some(s) => d.help(format!(
                            "did you mean `{s}`? `{}` takes {listing}",
                            plugin.name
                        )),
                        None => d.help(format!("`{}` takes {listing}", plugin.name)),
                    });
                ok = false;
                continue;
            };
            let unit = plugin.params[k].unit.clone();
            let Some(dim) = unit_dim(&unit) else {
                self.diags.push(
                    Diagnostic::new(key.span, format!("the plugin gives `{}` the unit `{unit}`, which peri does not know", key.text), "unknown unit")
                        .help("ask the plugin's author for an SI unit peri reads (`1`, `m`, `Pa`, `J/m^2`, …)"),
                );
                ok = false;
                continue;
            };
            match self.quantity(val, dim, &key.text) {
                Some(x) => values[k] = Some(x),
                None => ok = false,
            }
        }
        let missing: Vec<&str> = plugin
            .params
            .iter()
            .zip(&values)
            .filter(|(_, v)| v.is_none())
            .map(|(p, _)| p.name.as_str())
            .collect();
        if !missing.is_empty() {
            self.diags.push(
                Diagnostic::new(
                    v.span,
                    format!("`{}` needs {}", plugin.name, missing.join(", ")),
                    "missing parameters",
                )
                .help(format!("`{}` takes {listing}", plugin.name)),
            );
            return None;
        }
        if !ok {
            return None;
        }
        let values: Vec<f64> = values.into_iter().map(|v| v.unwrap_or(f64::NAN)).collect();
        match plugin.create(&values) {
            Ok(i) => Some(plugins::wrap(i)),
            Err(e) => {
                self.diags.push(
                    Diagnostic::new(
                        v.span,
                        format!("the plugin refused its parameters: {e}"),
                        "here",
                    )
                    .help(format!("`{}` takes {listing}", plugin.name)),
                );
                None
            }
        }
    }

    fn failure(&mut self, f: &mut Fields<'_>, b: &Block, required: bool) -> Option<Failure> {
        let s = f.take("critical_stretch");
        let g = f.take("fracture_energy");
        let u = if required {
            f.take("unbreakable")
        } else {
            None
        };
        let given: Vec<&Val> = [&s, &g, &u].into_iter().flatten().collect();
        if given.len() > 1 {
            self.diags.push(
                Diagnostic::new(
                    given[1].span,
                    "give one of `critical_stretch`, `fracture_energy`, `unbreakable`",
                    "second failure law",
                )
                .also(given[0].span, "first failure law")
                .help(
                    "the critical stretch follows from the fracture energy: s00 = sqrt(5G/(9kδ))",
                ),
            );
            return None;
        }
        if let Some(s) = s {
            return self
                .positive(&s, Dim::NONE, "critical_stretch")
                .map(Failure::CriticalStretch);
        }
        if let Some(g) = g {
            return self
                .positive(&g, Dim::ENERGY_PER_AREA, "fracture_energy")
                .map(Failure::FractureEnergy);
        }
        if let Some(u) = u {
            return match word(&u).as_deref() {
                Some("true") => Some(Failure::Unbreakable),
                _ => {
                    self.diags.push(
                        Diagnostic::new(u.span, "`unbreakable` takes `true`", "not `true`").help(
                            "leave it out and give `critical_stretch` or `fracture_energy` instead",
                        ),
                    );
                    None
                }
            };
        }
        if required {
            self.missing(b, "critical_stretch", "e.g. `critical_stretch = 5e-4`, `fracture_energy = 10 J/m^2` or `unbreakable = true`");
        }
        None
    }

    fn body(&mut self, b: &Block) {
        let taken = self.groups.iter().map(|(n, _)| n.clone()).collect();
        let Some(name) = self.unique_name(b, taken) else {
            return;
        };
        let mut f = self.fields(b, false);
        let material_val = f.take("material");
        let horizon_val = f.take("horizon");
        let horizon = match &horizon_val {
            Some(h) => self.positive(h, Dim::LENGTH, "horizon"),
            None => {
                self.missing(b, "horizon", "e.g. `horizon = 3 * dx`");
                None
            }
        };
        let velocity = match f.take("velocity") {
            Some(v) => self.vector(&v, Dim::VELOCITY, "velocity"),
            None => Some([0.0; 3]),
        };
        let lattice = f.take("lattice");
        let shape = f.take("shape");
        let file = f.take("nodes");
        let nodes = match (lattice, shape, file) {
            (Some(lat), Some(sh), None) => {
                let spacing = self.lattice(&lat);
                let shape = self.shape(&sh);
                if let (Some((spacing, anchor, sp)), Some(h)) = (spacing, horizon) {
                    if h < spacing {
                        self.diags.push(
                            Diagnostic::new(
                                horizon_val.as_ref().expect("horizon was read").span,
                                "the horizon is smaller than the lattice spacing",
                                format!("{h:e} m < spacing {spacing:e} m"),
                            )
                            .also(sp, "the spacing")
                            .help("no bonds would form; the usual horizon is 3 × spacing"),
                        );
                    }
                    shape.map(|shape| NodeSource::Lattice {
                        shape,
                        spacing,
                        anchor,
                    })
                } else {
                    None
                }
            }
            (None, None, Some(file)) => {
                return self.body_from_file(b, f, name, material_val, horizon, velocity, &file)
            }
            (None, None, None) => {
                self.missing(b, "lattice", "give `lattice = cubic(spacing = …)` with `shape = …`, or `nodes = file(\"nodes.csv\")`");
                None
            }
            (lat, sh, file) => {
                if let (Some(x), Some(_)) = (&file, lat.as_ref().or(sh.as_ref())) {
                    self.diags.push(
                        Diagnostic::new(
                            x.span,
                            "`nodes = file(…)` replaces `lattice` and `shape`",
                            "nodes from a file",
                        )
                        .help("give either a lattice with a shape, or a node file"),
                    );
                } else if lat.is_none() {
                    self.missing(b, "lattice", "e.g. `lattice = cubic(spacing = dx)`");
                } else {
                    self.missing(
                        b,
                        "shape",
                        "e.g. `shape = box(min = (0, 0, 0), max = (10 mm, 10 mm, 2 mm))`",
                    );
                }
                None
            }
        };
        self.finish(
            f,
            &[
                "material", "horizon", "lattice", "shape", "nodes", "velocity",
            ],
        );
        let material = match material_val {
            Some(m) => self.material_ref(&m),
            None => {
                self.missing(b, "material", "e.g. `material = glass`");
                None
            }
        };
        let body = match (material, horizon, velocity, nodes) {
            (Some(material), Some(horizon), Some(velocity), Some(nodes)) => Some(Body {
                name: name.text.clone(),
                material,
                horizon,
                nodes,
                initial_velocity: velocity,
            }),
            _ => None,
        };
        self.groups.push((name.clone(), vec![self.bodies.len()]));
        self.bodies.push((name, body, b.span));
    }

    /// A body whose nodes come from a file: one body, or with a material column one body
    /// per material (`NAME/MATERIAL`), joined to each other.
    #[allow(clippy::too_many_arguments)]
    fn body_from_file(
        &mut self,
        b: &Block,
        f: Fields<'_>,
        name: Name,
        material_val: Option<Val>,
        horizon: Option<f64>,
        velocity: Option<[f64; 3]>,
        file: &Val,
    ) {
        self.finish(
            f,
            &[
                "material", "horizon", "lattice", "shape", "nodes", "velocity",
            ],
        );
        let parts = self.nodes_file(file);
        let mut made = Vec::new();
        match parts {
            Some((positions, volumes, None)) => {
                let material = match &material_val {
                    Some(m) => self.material_ref(m),
                    None => {
                        self.missing(
                            b,
                            "material",
                            "e.g. `material = glass` (or a fifth column in the node file)",
                        );
                        None
                    }
                };
                made.push((
                    name.text.clone(),
                    material,
                    NodeSource::Explicit { positions, volumes },
                ));
            }
            Some((positions, volumes, Some(mats))) => {
                if let Some(m) = &material_val {
                    self.diags.push(
                        Diagnostic::new(
                            m.span,
                            "the node file names each node's material",
                            "not needed",
                        )
                        .help("leave `material` out, or drop the file's fifth column"),
                    );
                }
                let mut order: Vec<&str> = Vec::new();
                for m in &mats {
                    if !order.contains(&m.as_str()) {
                        order.push(m);
                    }
                }
                for m in order {
                    let material = self.material_index(&Name {
                        text: m.to_owned(),
                        span: file.span,
                    });
                    let (p, v): (Vec<[f64; 3]>, Vec<f64>) = positions
                        .iter()
                        .zip(&volumes)
                        .zip(&mats)
                        .filter(|(_, k)| k.as_str() == m)
                        .map(|((p, v), _)| (*p, *v))
                        .unzip();
                    made.push((
                        format!("{}/{m}", name.text),
                        material,
                        NodeSource::Explicit {
                            positions: p,
                            volumes: v,
                        },
                    ));
                }
            }
            None => {}
        }
        let first = self.bodies.len();
        for (n, material, nodes) in made {
            let body = match (material, horizon, velocity) {
                (Some(material), Some(horizon), Some(velocity)) => Some(Body {
                    name: n,
                    material,
                    horizon,
                    nodes,
                    initial_velocity: velocity,
                }),
                _ => None,
            };
            self.bodies.push((name.clone(), body, b.span));
        }
        let ids: Vec<usize> = (first..self.bodies.len()).collect();
        for (k, &a) in ids.iter().enumerate() {
            for &c in &ids[k + 1..] {
                self.part_joins.push([a, c]);
            }
        }
        self.groups.push((name, ids));
    }

    fn lattice(&mut self, v: &Val) -> Option<(f64, Option<Vec3>, Span)> {
        let Some((name, args)) = call(v) else {
            self.diags.push(
                Diagnostic::new(
                    v.span,
                    "`lattice` takes `cubic(spacing = …)`",
                    "not a lattice",
                )
                .help("write `lattice = cubic(spacing = 0.5 mm)`"),
            );
            return None;
        };
        if name.text != "cubic" {
            self.diags.push(
                Diagnostic::new(
                    name.span,
                    format!("unknown lattice `{}`", name.text),
                    "peri fills simple cubic lattices",
                )
                .help("write `lattice = cubic(spacing = 0.5 mm)`"),
            );
            return None;
        }
        let mut a = self.args(name, args, &["spacing", "origin"]);
        let spacing = self.required_arg(&mut a, name, "spacing").and_then(|s| {
            self.positive(&s, Dim::LENGTH, "spacing")
                .map(|x| (x, s.span))
        });
        let origin = match a.remove("origin") {
            Some(o) => self
                .vector(&o, Dim::LENGTH, "origin")
                .map(|o| Some(Vec3::from(o))),
            None => Some(None),
        };
        let (spacing, sp) = spacing?;
        Some((spacing, origin?, sp))
    }

    fn nodes_file(&mut self, v: &Val) -> Option<nodes_file::NodeList> {
        let Some((name, args)) = call(v).filter(|(n, _)| n.text == "file") else {
            self.diags.push(
                Diagnostic::new(v.span, "`nodes` takes `file(\"PATH\")`", "not a file").help(
                    "write `nodes = file(\"nodes.csv\", unit = mm)`; columns x, y, z, volume",
                ),
            );
            return None;
        };
        let (name, args) = (name.clone(), args.to_vec());
        let mut a = self.args(&name, &args, &["path", "unit"]);
        let path = self.required_arg(&mut a, &name, "path")?;
        let Value::Str(p) = &path.v else {
            self.diags.push(
                Diagnostic::new(path.span, "a file path is a string", "not a string")
                    .help("write `file(\"nodes.csv\")`"),
            );
            return None;
        };
        let scale = match a.remove("unit") {
            Some(u) => match &u.v {
                Value::Num { si, dim } if *dim == Dim::LENGTH => *si,
                _ => {
                    self.diags.push(
                        Diagnostic::new(
                            u.span,
                            "`unit` is the length unit of the file's coordinates",
                            "not a length",
                        )
                        .help("write e.g. `unit = 1 mm`"),
                    );
                    return None;
                }
            },
            None => 1.0,
        };
        let full = self.base_dir.join(p);
        match nodes_file::read(&full, scale) {
            Ok(list) => Some(list),
            Err(e) => {
                self.diags.push(Diagnostic::new(path.span, format!("cannot read nodes from `{p}` (relative to the deck's directory): {e}"), "this file").help(
                    "a node file has one node per line: `x, y, z, volume` (CSV, or whitespace-separated .xyz), in metres unless `unit` says otherwise",
                ));
                None
            }
        }
    }

    fn interface(&mut self, b: &Block) -> Option<Interface> {
        let l = self.labels(b, 2, "two material names: `interface A B { … }`")?;
        let a = self.material_index(&l[0]);
        let bb = self.material_index(&l[1]);
        let mut f = self.fields(b, false);
        let micromodulus = match f.take("micromodulus") {
            Some(c) => Some(self.positive(&c, Dim::MICROMODULUS, "micromodulus")?),
            None => None,
        };
        let failure = self.failure(&mut f, b, false);
        let compression = match f.take("compression") {
            Some(c) => Some(self.non_negative(&c, "compression")?),
            None => None,
        };
        self.finish(
            f,
            &[
                "micromodulus",
                "critical_stretch",
                "fracture_energy",
                "compression",
            ],
        );
        Some(Interface {
            a: a?,
            b: bb?,
            micromodulus,
            failure,
            compression,
        })
    }

    fn join(&mut self, b: &Block) -> Option<Vec<[usize; 2]>> {
        let l = self.labels(b, 2, "two body names: `join A B {}`")?;
        let f = self.fields(b, false);
        self.finish(f, &[]);
        let group = |c: &mut Self, n: &Name| match c.groups.iter().find(|(g, _)| g.text == n.text) {
            Some((_, ids)) => Some(ids.clone()),
            None => {
                let known: Vec<&str> = c.groups.iter().map(|(g, _)| g.text.as_str()).collect();
                let d = unknown_name(n, "body", &known);
                c.diags.push(d);
                None
            }
        };
        let (x, y) = (group(self, &l[0]), group(self, &l[1]));
        let (x, y) = (x?, y?);
        Some(
            x.iter()
                .flat_map(|&a| y.iter().map(move |&c| [a, c]))
                .collect(),
        )
    }

    fn boundary(&mut self, b: &Block) -> Option<BoundaryCondition> {
        let mut f = self.fields(b, false);
        let region = match f.take("region") {
            Some(r) => self.shape(&r),
            None => {
                self.missing(
                    b,
                    "region",
                    "e.g. `region = box(min = (0, 0, 0), max = (1 mm, 10 mm, 10 mm))`",
                );
                None
            }
        };
        let kind = b.kind.text.as_str();
        let value = if kind == "fixed" {
            None
        } else {
            f.take("value")
        };
        if kind != "fixed" && value.is_none() {
            let eg = match kind {
                "velocity" => "e.g. `value = (free, 1 m/s, free)`",
                "body_force" => "e.g. `value = (0, 0, -2e10 N/m^3)`",
                _ => "e.g. `value = (0, 0, -35 m/s)`",
            };
            self.missing(b, "value", eg);
        }
        let allowed: &[&str] = if kind == "fixed" {
            &["region"]
        } else {
            &["region", "value"]
        };
        self.finish(f, allowed);
        let region = region?;
        match kind {
            "fixed" => Some(BoundaryCondition::Fixed { region }),
            "velocity" => {
                let v = value?;
                let (velocity, components) = self.free_vector(&v)?;
                Some(BoundaryCondition::Velocity {
                    region,
                    velocity,
                    components,
                })
            }
            "body_force" => Some(BoundaryCondition::BodyForce {
                region,
                force_density: self.vector(&value?, Dim::FORCE_DENSITY, "value")?,
            }),
            _ => Some(BoundaryCondition::InitialVelocity {
                region,
                velocity: self.vector(&value?, Dim::VELOCITY, "value")?,
            }),
        }
    }

    /// A velocity with `free` components: `(free, 1 m/s, free)`.
    fn free_vector(&mut self, v: &Val) -> Option<([f64; 3], [bool; 3])> {
        let Value::Tuple(items) = &v.v else {
            return self
                .vector(v, Dim::VELOCITY, "value")
                .map(|x| (x, [true; 3]));
        };
        if items.len() != 3 {
            return self
                .vector(v, Dim::VELOCITY, "value")
                .map(|x| (x, [true; 3]));
        }
        let (mut out, mut mask) = ([0.0; 3], [true; 3]);
        for (k, it) in items.iter().enumerate() {
            if word(it).as_deref() == Some("free") {
                mask[k] = false;
            } else {
                out[k] = self.component(it, Dim::VELOCITY, "value")?;
            }
        }
        Some((out, mask))
    }

    fn impactor(&mut self, b: &Block, taken: Vec<Name>) -> Option<(Name, peri_core::Impactor)> {
        let name = self.unique_name(b, taken)?;
        let mut f = self.fields(b, false);
        let shape = match f.take("shape") {
            Some(v) => self.rigid_shape(&v, false),
            None => {
                self.missing(b, "shape", "e.g. `shape = sphere(radius = 5 mm)`");
                None
            }
        };
        let mut req = |c: &mut Self, key: &str, eg: &str| {
            let v = f.take(key);
            if v.is_none() {
                c.missing(b, key, eg);
            }
            v
        };
        let mass = req(self, "mass", "e.g. `mass = 4.16 g`")
            .and_then(|v| self.positive(&v, Dim::MASS, "mass"));
        let position = req(self, "position", "e.g. `position = (0, 0, 5.05 mm)`")
            .and_then(|v| self.vector(&v, Dim::LENGTH, "position"));
        let velocity = match f.take("velocity") {
            Some(v) => self.vector(&v, Dim::VELOCITY, "velocity"),
            None => Some([0.0; 3]),
        };
        let stiffness = match f.take("stiffness") {
            Some(v) => Some(self.positive(&v, Dim::STIFFNESS, "stiffness")?),
            None => None,
        };
        let mut schedule = match f.take("impacts") {
            Some(v) => Some(peri_core::Schedule::new(
                self.count(&v, "impacts")?.min(u32::MAX as u64) as u32,
            )),
            None => None,
        };
        let eg = "give both, e.g. `rest_time = 5 ms  rest_decay = 0.5 ms`";
        match (f.take("rest_time"), f.take("rest_decay")) {
            (None, None) => {}
            (Some(t), Some(d)) => {
                // A rest time of 0 is no rest (so that `--set` can switch one off).
                let time = match self.quantity(&t, Dim::TIME, "rest_time") {
                    Some(x) if x >= 0.0 => Some(x),
                    Some(x) => {
                        self.diags.push(
                            Diagnostic::new(t.span, "`rest_time` must be zero or positive", format!("{x} s < 0"))
                                .help("0 strikes again at once; e.g. `rest_time = 5 ms` lets the target settle"),
                        );
                        None
                    }
                    None => None,
                };
                let decay = self.positive(&d, Dim::TIME, "rest_decay");
                match (&mut schedule, time, decay) {
                    (Some(_), Some(0.0), Some(_)) => {}
                    (Some(s), Some(time), Some(decay)) => {
                        s.rest = Some(peri_core::Rest { time, decay })
                    }
                    (None, _, _) => self.diags.push(
                        Diagnostic::new(t.span, "a rest between impacts needs impacts", "no `impacts` on this impactor")
                            .help("add `impacts = N` (N ≥ 2 for a rest to happen), or drop `rest_time` and `rest_decay`"),
                    ),
                    _ => {}
                }
            }
            (Some(v), None) | (None, Some(v)) => self.diags.push(
                Diagnostic::new(
                    v.span,
                    "`rest_time` and `rest_decay` go together",
                    "only one of them",
                )
                .help(eg),
            ),
        }
        self.finish(
            f,
            &[
                "shape",
                "mass",
                "position",
                "velocity",
                "stiffness",
                "impacts",
                "rest_time",
                "rest_decay",
            ],
        );
        let imp = peri_core::Impactor {
            name: name.text.clone(),
            shape: shape?,
            mass: mass?,
            position: position?,
            velocity: velocity?,
            stiffness,
            schedule,
        };
        Some((name, imp))
    }

    fn support(&mut self, b: &Block) -> Option<peri_core::Support> {
        let l = self.labels(b, 1, "one name: `support NAME { … }`")?;
        let mut f = self.fields(b, false);
        let placed = match f.take("shape") {
            Some(v) => match self.shape(&v)? {
                Shape::HalfSpace { point, normal } => Some((
                    RigidShape::Plane {
                        normal: normal.into(),
                    },
                    point,
                )),
                Shape::Box { min, max } => Some((
                    RigidShape::Box {
                        size: (max - min).into(),
                    },
                    0.5 * (min + max),
                )),
                Shape::Sphere { centre, radius } => Some((RigidShape::Sphere { radius }, centre)),
                Shape::Cylinder {
                    base,
                    axis,
                    radius,
                    height,
                } => Some((
                    RigidShape::Cylinder {
                        radius,
                        length: height,
                        axis: axis.into(),
                    },
                    base + 0.5 * height * axis.normalize(),
                )),
                _ => {
                    self.diags.push(
                        Diagnostic::new(
                            v.span,
                            "a support is a `half_space`, `box`, `sphere` or `cylinder`",
                            "not a support shape",
                        )
                        .help("write e.g. `shape = half_space(point = (0, 0, 0), normal = z)`"),
                    );
                    None
                }
            },
            None => {
                self.missing(
                    b,
                    "shape",
                    "e.g. `shape = half_space(point = (0, 0, 0), normal = z)`",
                );
                None
            }
        };
        let stiffness = match f.take("stiffness") {
            Some(v) => Some(self.positive(&v, Dim::STIFFNESS, "stiffness")?),
            None => None,
        };
        self.finish(f, &["shape", "stiffness"]);
        let (shape, position) = placed?;
        Some(peri_core::Support {
            name: l[0].text.clone(),
            shape,
            position: position.into(),
            stiffness,
        })
    }

    /// A rigid body's shape, centred on its position: `sphere(radius)`, `cylinder(radius,
    /// height, axis)`, `box(size)`, and with `plane`, `plane(normal)`.
    fn rigid_shape(&mut self, v: &Val, plane: bool) -> Option<RigidShape> {
        let choices = if plane {
            "`sphere(radius)`, `cylinder(radius, height, axis)`, `box(size)` or `plane(normal)`"
        } else {
            "`sphere(radius)`, `cylinder(radius, height, axis)` or `box(size)`"
        };
        let Some((n, args)) = call(v) else {
            if v.v != Value::Poison {
                self.diags.push(
                    Diagnostic::new(v.span, format!("a rigid shape is {choices}"), "not a shape")
                        .help(
                        "write e.g. `shape = sphere(radius = 5 mm)`; it is centred on `position`",
                    ),
                );
            }
            return None;
        };
        let (n, args) = (n.clone(), args.to_vec());
        match n.text.as_str() {
            "sphere" => {
                let mut a = self.args(&n, &args, &["radius"]);
                let radius = self.len_arg(&mut a, &n, "radius")?;
                Some(RigidShape::Sphere { radius })
            }
            "cylinder" => {
                let mut a = self.args(&n, &args, &["radius", "height", "axis"]);
                let radius = self.len_arg(&mut a, &n, "radius");
                let height = self.len_arg(&mut a, &n, "height");
                let axis = self
                    .required_arg(&mut a, &n, "axis")
                    .and_then(|x| self.direction(&x));
                Some(RigidShape::Cylinder {
                    radius: radius?,
                    length: height?,
                    axis: axis?.into(),
                })
            }
            "box" => {
                let mut a = self.args(&n, &args, &["size"]);
                let size = self.required_arg(&mut a, &n, "size")?;
                let size = self.vector(&size, Dim::LENGTH, "size")?;
                if size.iter().any(|&x| x <= 0.0) {
                    self.diags.push(
                        Diagnostic::new(
                            args[0].1.span,
                            "every edge of a box must be positive",
                            "not a box",
                        )
                        .help("write e.g. `box(size = (10 mm, 10 mm, 5 mm))`"),
                    );
                    return None;
                }
                Some(RigidShape::Box { size })
            }
            "plane" if plane => {
                let mut a = self.args(&n, &args, &["normal"]);
                let normal = self
                    .required_arg(&mut a, &n, "normal")
                    .and_then(|x| self.direction(&x))?;
                Some(RigidShape::Plane {
                    normal: normal.into(),
                })
            }
            other => {
                let d = Diagnostic::new(
                    n.span,
                    format!("`{other}` is not a rigid shape"),
                    "unknown shape",
                );
                let known: &[&str] = if plane {
                    &["sphere", "cylinder", "box", "plane"]
                } else {
                    &["sphere", "cylinder", "box"]
                };
                self.diags
                    .push(match did_you_mean(other, known.iter().copied()) {
                        Some(s) if s != other => {
                            d.help(format!("did you mean `{s}`? shapes are {choices}"))
                        }
                        _ if other == "plane" => {
                            d.help(format!("an impactor must be bounded: {choices}"))
                        }
                        _ => d.help(format!("shapes are {choices}")),
                    });
                None
            }
        }
    }

    fn indenter(&mut self, b: &Block) -> Option<peri_core::Indenter> {
        let l = self.labels(b, 1, "one name: `indenter NAME { … }`")?;
        let mut f = self.fields(b, false);
        let shape = match f.take("shape") {
            Some(v) => self.rigid_shape(&v, true),
            None => {
                self.missing(b, "shape", "e.g. `shape = sphere(radius = 2 mm)`");
                None
            }
        };
        let path = match f.take("path") {
            Some(v) => self.path(&v),
            None => {
                self.missing(
                    b,
                    "path",
                    "e.g. `path = ((0 s, (0, 0, 2 mm)), (1 ms, (0, 0, 1 mm)))`",
                );
                None
            }
        };
        let stiffness = match f.take("stiffness") {
            Some(v) => match v.v {
                Value::Num { dim, .. } if dim != Dim::QUADRATIC_STIFFNESS && dim != Dim::NONE => {
                    self.diags.push(
                        Diagnostic::new(
                            v.span,
                            "an indenter's `stiffness` is K of F = K p², in N/m^2",
                            format!("this is {}", dim.name().unwrap_or("another quantity")),
                        )
                        .help("write e.g. `stiffness = 1e12 N/m^2`, or leave it out for the default from the material"),
                    );
                    None
                }
                _ => Some(self.positive(&v, Dim::QUADRATIC_STIFFNESS, "stiffness")?),
            },
            None => None,
        };
        self.finish(f, &["shape", "path", "stiffness"]);
        Some(peri_core::Indenter {
            name: l[0].text.clone(),
            shape: shape?,
            path: path?,
            stiffness,
        })
    }

    /// `((t, (x, y, z)), …)`: waypoints with strictly increasing times.
    fn path(&mut self, v: &Val) -> Option<Vec<Waypoint>> {
        let eg = "write e.g. `path = ((0 s, (0, 0, 2 mm)), (1 ms, (0, 0, 1 mm)))`: (time, position) pairs";
        let items = match &v.v {
            Value::Tuple(items) => items.clone(),
            Value::Poison => return None,
            _ => {
                self.diags.push(
                    Diagnostic::new(
                        v.span,
                        "a path is a list of (time, position) waypoints",
                        "not a path",
                    )
                    .help(eg),
                );
                return None;
            }
        };
        // One waypoint alone reads as the pair itself: `((0 s, (0, 0, 0)))` is `(0 s, (…))`.
        let points: Vec<Val> = match items.as_slice() {
            [t, p]
                if matches!(p.v, Value::Tuple(ref c) if c.len() == 3)
                    && !matches!(t.v, Value::Tuple(_)) =>
            {
                vec![v.clone()]
            }
            _ => items,
        };
        let mut out: Vec<Waypoint> = Vec::new();
        let mut ok = true;
        for w in &points {
            let Value::Tuple(pair) = &w.v else {
                self.diags.push(
                    Diagnostic::new(w.span, "a waypoint is (time, position)", "not a waypoint")
                        .help(eg),
                );
                ok = false;
                continue;
            };
            let [t, p] = pair.as_slice() else {
                self.diags.push(
                    Diagnostic::new(w.span, "a waypoint is (time, position)", "not two items")
                        .help(eg),
                );
                ok = false;
                continue;
            };
            let (Some(time), Some(position)) = (
                self.quantity(t, Dim::TIME, "time"),
                self.vector(p, Dim::LENGTH, "position"),
            ) else {
                ok = false;
                continue;
            };
            if let Some(last) = out.last() {
                if time <= last.time {
                    self.diags.push(
                        Diagnostic::new(
                            t.span,
                            "waypoint times must increase",
                            "not after the one before",
                        )
                        .help("list the waypoints in time order, each later than the last"),
                    );
                    ok = false;
                }
            }
            out.push(Waypoint { time, position });
        }
        (ok && !out.is_empty()).then_some(out)
    }

    fn pre_crack(&mut self, b: &Block) -> Option<PreCrack> {
        let mut f = self.fields(b, false);
        let mut get = |c: &mut Self, k: &str| match f.take(k) {
            Some(v) => c.vector(&v, Dim::LENGTH, k).map(Vec3::from),
            None => {
                c.missing(
                    b,
                    k,
                    "a pre-crack is a parallelogram: `origin`, `edge_a`, `edge_b` (lengths)",
                );
                None
            }
        };
        let (o, a, e) = (
            get(self, "origin"),
            get(self, "edge_a"),
            get(self, "edge_b"),
        );
        self.finish(f, &["origin", "edge_a", "edge_b"]);
        let (origin, edge_a, edge_b) = (o?, a?, e?);
        if edge_a.cross(&edge_b).norm() == 0.0 {
            self.diags.push(
                Diagnostic::new(
                    b.kind.span,
                    "the pre-crack has no area",
                    "edge_a and edge_b are parallel or zero",
                )
                .help("give two edges that span a plane"),
            );
            return None;
        }
        Some(PreCrack {
            origin,
            edge_a,
            edge_b,
        })
    }

    fn periodic(&mut self, b: &Block, out: &mut [Option<[f64; 2]>; 3]) {
        let mut f = self.fields(b, false);
        for (k, axis) in ["x", "y", "z"].into_iter().enumerate() {
            if let Some(v) = f.take(axis) {
                let bounds = match &v.v {
                    Value::Tuple(items) if items.len() == 2 => {
                        let lo = self.component(&items[0], Dim::LENGTH, axis);
                        let hi = self.component(&items[1], Dim::LENGTH, axis);
                        lo.zip(hi)
                    }
                    _ => {
                        self.diags.push(
                            Diagnostic::new(
                                v.span,
                                format!("`{axis}` takes the period's bounds `(lo, hi)`"),
                                "not two lengths",
                            )
                            .help(format!("write e.g. `{axis} = (0, 8 mm)`")),
                        );
                        None
                    }
                };
                if let Some((lo, hi)) = bounds {
                    if hi <= lo {
                        self.diags.push(
                            Diagnostic::new(v.span, "the period is empty", "hi must exceed lo")
                                .help(format!("write e.g. `{axis} = (0, 8 mm)`")),
                        );
                    } else {
                        out[k] = Some([lo, hi]);
                    }
                }
            }
        }
        self.finish(f, &["x", "y", "z"]);
    }

    fn run(&mut self, b: &Block, sc: &mut Scenario) -> Option<RunLength> {
        let mut f = self.fields(b, false);
        let length = match (f.take("duration"), f.take("steps")) {
            (Some(d), None) => self
                .positive(&d, Dim::TIME, "duration")
                .map(RunLength::Duration),
            (None, Some(s)) => self.count(&s, "steps").map(RunLength::Steps),
            (Some(d), Some(s)) => {
                self.diags.push(
                    Diagnostic::new(
                        s.span,
                        "give `duration` or `steps`, not both",
                        "second length",
                    )
                    .also(d.span, "first length")
                    .help("keep one of them"),
                );
                None
            }
            (None, None) => {
                self.missing(b, "duration", "e.g. `duration = 30 us` or `steps = 1000`");
                None
            }
        };
        if let Some(t) = f.take("timestep") {
            if let Some(ts) = self.timestep(&t) {
                sc.timestep = ts;
            }
        }
        if let Some(s) = f.take("surface_correction") {
            match word(&s).as_deref() {
                Some("true") => sc.surface_correction = true,
                Some("false") => sc.surface_correction = false,
                _ => self.diags.push(
                    Diagnostic::new(
                        s.span,
                        "`surface_correction` is `true` or `false`",
                        "not a truth value",
                    )
                    .help("write `surface_correction = true` or leave it out"),
                ),
            }
        }
        if let Some(s) = f.take("contact") {
            match word(&s).as_deref() {
                Some("true") => sc.contact = Some(peri_core::ContactSettings::default()),
                Some("false") => sc.contact = None,
                _ => self.diags.push(
                    Diagnostic::new(s.span, "`contact` is `true` or `false`", "not a truth value")
                        .help("write `contact = true` to keep fragments and bodies from passing through each other"),
                ),
            }
        }
        if let Some(u) = f.take("until") {
            match word(&u).as_deref() {
                Some("impacts_done") => {
                    if sc.impactors.iter().any(|i| i.schedule.is_some()) {
                        sc.stop_after_impacts = true;
                    } else {
                        self.diags.push(
                            Diagnostic::new(u.span, "no impactor has impacts to wait for", "nothing to wait for")
                                .help("give an impactor `impacts = N`, or drop `until` and let `duration` end the run"),
                        );
                    }
                }
                _ => self.diags.push(
                    Diagnostic::new(u.span, "`until` takes `impacts_done`", "not a stopping condition")
                        .help("write `until = impacts_done` to end the run once every impactor's impacts are over (`duration` stays the limit)"),
                ),
            }
        }
        self.finish(
            f,
            &[
                "duration",
                "steps",
                "timestep",
                "surface_correction",
                "contact",
                "until",
            ],
        );
        length
    }

    fn timestep(&mut self, v: &Val) -> Option<Timestep> {
        if let Value::Num { .. } = v.v {
            return self.positive(v, Dim::TIME, "timestep").map(Timestep::Fixed);
        }
        let Some((name, args)) = call(v).filter(|(n, _)| n.text == "auto") else {
            self.diags.push(
                Diagnostic::new(
                    v.span,
                    "`timestep` is `auto(safety = …)` or a time",
                    "neither",
                )
                .help("write `timestep = auto(safety = 0.8)` or `timestep = 10 ns`"),
            );
            return None;
        };
        let (name, args) = (name.clone(), args.to_vec());
        let mut a = self.args(&name, &args, &["safety"]);
        let safety = match a.remove("safety") {
            Some(s) => {
                let x = self.positive(&s, Dim::NONE, "safety")?;
                if x > 1.0 {
                    self.diags.push(
                        Diagnostic::new(
                            s.span,
                            "the safety factor must be at most 1",
                            format!("{x} > 1"),
                        )
                        .help("0.8 is usual; above 1 the step exceeds the stable estimate"),
                    );
                    return None;
                }
                x
            }
            None => 0.8,
        };
        Some(Timestep::Auto { safety })
    }

    fn output(&mut self, b: &Block, out: &mut Vec<Output>) {
        let f = self.fields(b, true);
        self.finish(f, &[]);
        for e in &b.entries {
            let Entry::Block(inner) = e else { continue };
            let kind = inner.kind.text.as_str();
            if !OUTPUTS.contains(&kind) {
                let mut d = Diagnostic::new(
                    inner.kind.span,
                    format!("unknown output `{kind}`"),
                    "not an output peri writes",
                );
                d = match did_you_mean(kind, OUTPUTS) {
                    Some(s) => d.help(format!("did you mean `{s}`?")),
                    None => d.help("outputs are `vtk`, `history`, `impacts` and `summary`"),
                };
                self.diags.push(d);
                continue;
            }
            let mut f = self.fields(inner, false);
            let periodic = kind == "vtk" || kind == "history";
            // (`impacts` and `summary` are written when due: `every` there is unknown.)
            let every = match periodic.then(|| f.take("every")) {
                Some(Some(v)) => self.every(&v),
                Some(None) => {
                    self.missing(inner, "every", "e.g. `every = 1 us` or `every = 10 steps`");
                    None
                }
                None => None,
            };
            let to = match f.take("to") {
                Some(Val {
                    v: Value::Str(s), ..
                }) => Some(PathBuf::from(s)),
                Some(v) => {
                    self.diags.push(
                        Diagnostic::new(v.span, "`to` is a path in double quotes", "not a string")
                            .help("write e.g. `to = \"out/run\"`"),
                    );
                    None
                }
                None => {
                    self.missing(inner, "to", "e.g. `to = \"out/run\"`");
                    None
                }
            };
            match kind {
                "vtk" => {
                    let fields = match f.take("fields") {
                        Some(v) => self.field_list(&v),
                        None => Some(VTK_FIELDS.iter().map(|s| s.to_string()).collect()),
                    };
                    let compression = match f.take("compression") {
                        Some(v) => match word(&v) {
                            Some(w) if VTK_COMPRESSION.contains(&w.as_str()) => Some(w),
                            _ => {
                                self.diags.push(
                                    Diagnostic::new(v.span, "unknown compression", "not a compressor")
                                        .help("write `compression = lz4` (fast, the default), `zlib` (smaller) or `none`"),
                                );
                                None
                            }
                        },
                        None => Some("lz4".to_owned()),
                    };
                    self.finish(f, &["every", "to", "fields", "compression"]);
                    if let (Some(every), Some(to), Some(fields), Some(compression)) =
                        (every, to, fields, compression)
                    {
                        out.push(Output::Vtk {
                            every,
                            to,
                            fields,
                            compression,
                        });
                    }
                }
                "history" => {
                    self.finish(f, &["every", "to"]);
                    if let (Some(every), Some(to)) = (every, to) {
                        out.push(Output::History { every, to });
                    }
                }
                _ => {
                    self.finish(f, &["to"]);
                    if let Some(to) = to {
                        out.push(if kind == "impacts" {
                            Output::Impacts { to }
                        } else {
                            Output::Summary { to }
                        });
                    }
                }
            }
        }
    }

    fn field_list(&mut self, v: &Val) -> Option<Vec<String>> {
        let items: Vec<Val> = match &v.v {
            Value::Tuple(items) => items.clone(),
            _ => vec![v.clone()],
        };
        let mut out = Vec::new();
        for it in items {
            match word(&it) {
                Some(w) if VTK_FIELDS.contains(&w.as_str()) => out.push(w),
                Some(w) => {
                    let mut d = Diagnostic::new(
                        it.span,
                        format!("unknown field `{w}`"),
                        "not a field peri writes",
                    );
                    d = match did_you_mean(&w, VTK_FIELDS) {
                        Some(s) => d.help(format!("did you mean `{s}`?")),
                        None => d.help(format!("fields: {}", VTK_FIELDS.join(", "))),
                    };
                    self.diags.push(d);
                    return None;
                }
                None => {
                    self.diags.push(
                        Diagnostic::new(it.span, "a field is a name", "not a name")
                            .help(format!("fields: {}", VTK_FIELDS.join(", "))),
                    );
                    return None;
                }
            }
        }
        Some(out)
    }

    fn every(&mut self, v: &Val) -> Option<Every> {
        match &v.v {
            Value::Num { dim, .. } if *dim == Dim::STEPS => {
                self.count(v, "every").map(Every::Steps)
            }
            Value::Num { .. } => self.positive(v, Dim::TIME, "every").map(Every::Time),
            Value::Poison => None,
            _ => {
                self.diags.push(
                    Diagnostic::new(v.span, "`every` is a time or a number of steps", "neither")
                        .help("write `every = 1 us` or `every = 10 steps`"),
                );
                None
            }
        }
    }

    // ----- shapes -----

    fn shape(&mut self, v: &Val) -> Option<Shape> {
        if let Value::Poison = v.v {
            return None;
        }
        let Some((name, args)) = call(v) else {
            self.diags.push(
                Diagnostic::new(v.span, "expected a shape", "not a shape")
                    .help("shapes: box(min, max), sphere(centre, radius), cylinder(base, axis, radius, height), half_space(point, normal), wedge(…), union(…), intersection(…), difference(a, b), translate(shape, by)"),
            );
            return None;
        };
        let (name, args) = (name.clone(), args.to_vec());
        let shape = match name.text.as_str() {
            "box" => {
                let mut a = self.args(&name, &args, &["min", "max"]);
                let min = self.vec_arg(&mut a, &name, "min");
                let max = self.vec_arg(&mut a, &name, "max");
                let (min, max) = (min?, max?);
                if (0..3).any(|k| max[k] <= min[k]) {
                    self.diags.push(
                        Diagnostic::new(
                            v.span,
                            "the box is empty",
                            "max must exceed min in x, y and z",
                        )
                        .help("check the order of the corners"),
                    );
                    return None;
                }
                Shape::Box { min, max }
            }
            "sphere" => {
                let mut a = self.args(&name, &args, &["centre", "radius"]);
                let centre = self.vec_arg(&mut a, &name, "centre");
                let radius = self.len_arg(&mut a, &name, "radius");
                Shape::Sphere {
                    centre: centre?,
                    radius: radius?,
                }
            }
            "cylinder" => {
                let mut a = self.args(&name, &args, &["base", "axis", "radius", "height"]);
                let base = self.vec_arg(&mut a, &name, "base");
                let axis = self
                    .required_arg(&mut a, &name, "axis")
                    .and_then(|x| self.direction(&x));
                let radius = self.len_arg(&mut a, &name, "radius");
                let height = self.len_arg(&mut a, &name, "height");
                Shape::Cylinder {
                    base: base?,
                    axis: axis?,
                    radius: radius?,
                    height: height?,
                }
            }
            "half_space" => {
                let mut a = self.args(&name, &args, &["point", "normal"]);
                let point = self.vec_arg(&mut a, &name, "point");
                let normal = self
                    .required_arg(&mut a, &name, "normal")
                    .and_then(|x| self.direction(&x));
                Shape::HalfSpace {
                    point: point?,
                    normal: normal?,
                }
            }
            "wedge" => {
                let mut a = self.args(
                    &name,
                    &args,
                    &["apex", "opening", "axis", "angle", "depth", "length"],
                );
                let apex = self.vec_arg(&mut a, &name, "apex");
                let opening = self
                    .required_arg(&mut a, &name, "opening")
                    .and_then(|x| self.direction(&x));
                let axis = self
                    .required_arg(&mut a, &name, "axis")
                    .and_then(|x| self.direction(&x));
                let angle = self
                    .required_arg(&mut a, &name, "angle")
                    .and_then(|x| self.positive(&x, Dim::NONE, "angle"));
                let depth = self.len_arg(&mut a, &name, "depth");
                let length = self.len_arg(&mut a, &name, "length");
                Shape::Wedge {
                    apex: apex?,
                    opening: opening?,
                    axis: axis?,
                    angle: angle?,
                    depth: depth?,
                    length: length?,
                }
            }
            "union" | "intersection" => {
                if args.is_empty() || args.iter().any(|(n, _)| n.is_some()) {
                    self.diags.push(
                        Diagnostic::new(
                            v.span,
                            format!("`{}` takes shapes, unnamed", name.text),
                            "shapes expected",
                        )
                        .help(format!("write `{}(box(…), sphere(…))`", name.text)),
                    );
                    return None;
                }
                let parts: Vec<Option<Shape>> = args.iter().map(|(_, s)| self.shape(s)).collect();
                let parts: Option<Vec<Shape>> = parts.into_iter().collect();
                if name.text == "union" {
                    Shape::Union(parts?)
                } else {
                    Shape::Intersection(parts?)
                }
            }
            "difference" => {
                if args.len() != 2 || args.iter().any(|(n, _)| n.is_some()) {
                    self.diags.push(
                        Diagnostic::new(
                            v.span,
                            "`difference` takes two shapes: what remains, and what is cut away",
                            "two shapes expected",
                        )
                        .help("write `difference(box(…), wedge(…))`"),
                    );
                    return None;
                }
                let (a, b) = (self.shape(&args[0].1), self.shape(&args[1].1));
                Shape::Difference(Box::new(a?), Box::new(b?))
            }
            "translate" => {
                let Some((first, rest)) = args.split_first().filter(|(f, _)| f.0.is_none()) else {
                    self.diags.push(
                        Diagnostic::new(
                            v.span,
                            "`translate` takes a shape then `by = (…)`",
                            "shape expected first",
                        )
                        .help("write `translate(sphere(…), by = (0, 0, 5 mm))`"),
                    );
                    return None;
                };
                let s = self.shape(&first.1);
                let mut a = self.args(&name, rest, &["by"]);
                let by = self.vec_arg(&mut a, &name, "by");
                Shape::Translate(Box::new(s?), by?)
            }
            other => {
                let shapes = [
                    "box",
                    "sphere",
                    "cylinder",
                    "half_space",
                    "wedge",
                    "union",
                    "intersection",
                    "difference",
                    "translate",
                ];
                let mut d =
                    Diagnostic::new(name.span, format!("unknown shape `{other}`"), "not a shape");
                d = match did_you_mean(other, shapes) {
                    Some(s) => d.help(format!("did you mean `{s}`?")),
                    None => d.help(format!("shapes: {}", shapes.join(", "))),
                };
                self.diags.push(d);
                return None;
            }
        };
        Some(shape)
    }

    /// Named arguments of a call, checked against `allowed`.
    fn args(
        &mut self,
        call: &Name,
        args: &[(Option<Name>, Val)],
        allowed: &[&str],
    ) -> HashMap<String, Val> {
        let mut out: HashMap<String, Val> = HashMap::new();
        for (k, (n, v)) in args.iter().enumerate() {
            let key = match n {
                Some(n) => n.clone(),
                // Positional arguments fill the allowed names in order.
                None => match allowed.get(k) {
                    Some(a) => Name {
                        text: a.to_string(),
                        span: v.span,
                    },
                    None => {
                        self.diags.push(
                            Diagnostic::new(
                                v.span,
                                format!("too many arguments to `{}`", call.text),
                                "extra",
                            )
                            .help(format!(
                                "`{}` takes {}",
                                call.text,
                                allowed.join(", ")
                            )),
                        );
                        continue;
                    }
                },
            };
            if !allowed.contains(&key.text.as_str()) {
                let mut d = Diagnostic::new(
                    key.span,
                    format!("`{}` has no argument `{}`", call.text, key.text),
                    "unknown argument",
                );
                d = match did_you_mean(&key.text, allowed.iter().copied()) {
                    Some(s) => d.help(format!("did you mean `{s}`?")),
                    None => d.help(format!("`{}` takes {}", call.text, allowed.join(", "))),
                };
                self.diags.push(d);
                continue;
            }
            if out.insert(key.text.clone(), v.clone()).is_some() {
                self.diags.push(
                    Diagnostic::new(key.span, format!("`{}` is given twice", key.text), "again")
                        .help("keep one"),
                );
            }
        }
        out
    }

    fn required_arg(
        &mut self,
        a: &mut HashMap<String, Val>,
        call: &Name,
        key: &str,
    ) -> Option<Val> {
        let v = a.remove(key);
        if v.is_none() {
            self.diags.push(
                Diagnostic::new(
                    call.span,
                    format!("`{}` needs `{key}`", call.text),
                    format!("no `{key}` given"),
                )
                .help(format!("add `{key} = …` inside the parentheses")),
            );
        }
        v
    }

    fn vec_arg(&mut self, a: &mut HashMap<String, Val>, call: &Name, key: &str) -> Option<Vec3> {
        let v = self.required_arg(a, call, key)?;
        self.vector(&v, Dim::LENGTH, key).map(Vec3::from)
    }

    fn len_arg(&mut self, a: &mut HashMap<String, Val>, call: &Name, key: &str) -> Option<f64> {
        let v = self.required_arg(a, call, key)?;
        self.positive(&v, Dim::LENGTH, key)
    }

    /// `x`, `y`, `z` or a tuple of plain numbers.
    fn direction(&mut self, v: &Val) -> Option<Vec3> {
        match word(v).as_deref() {
            Some("x") => return Some(Vec3::x()),
            Some("y") => return Some(Vec3::y()),
            Some("z") => return Some(Vec3::z()),
            _ => {}
        }
        let d = Vec3::from(self.vector(v, Dim::NONE, "direction")?);
        if d.norm() == 0.0 {
            self.diags.push(
                Diagnostic::new(v.span, "a direction cannot be zero", "zero vector")
                    .help("write `x`, `y`, `z` or e.g. `(1, 1, 0)`"),
            );
            return None;
        }
        Some(d)
    }

    // ----- scalar conversions -----

    fn quantity(&mut self, v: &Val, dim: Dim, key: &str) -> Option<f64> {
        match &v.v {
            Value::Num { si, dim: d } if *d == dim => Some(*si),
            Value::Num { dim: d, .. } if *d == Dim::NONE => {
                self.diags.push(
                    Diagnostic::new(
                        v.span,
                        format!("`{key}` needs a unit: it is {dim}"),
                        "no unit",
                    )
                    .help(format!(
                        "write the unit after the number, e.g. `{} {}`",
                        v_text(v),
                        dim.example()
                    )),
                );
                None
            }
            Value::Num { dim: d, .. } => {
                self.diags.push(
                    Diagnostic::new(
                        v.span,
                        format!("`{key}` expects {dim}, found {d}"),
                        format!("this is {d}"),
                    )
                    .help(format!("give `{key}` in {}", dim.example())),
                );
                None
            }
            Value::Poison => None,
            Value::Word(w) => {
                let d = Diagnostic::new(
                    v.span,
                    format!("`{key}` expects {dim}, found the name `{w}`"),
                    "not a number",
                );
                let d = match did_you_mean(w, self.env.names()) {
                    Some(s) => d.help(format!("did you mean the variable `{s}`?")),
                    None => d.help(format!("give a number, e.g. `{key} = 1 {}`", dim.example())),
                };
                self.diags.push(d);
                None
            }
            _ => {
                self.diags.push(
                    Diagnostic::new(v.span, format!("`{key}` expects {dim}"), "not a number")
                        .help(format!("give a number with its unit ({})", dim.example())),
                );
                None
            }
        }
    }

    fn positive(&mut self, v: &Val, dim: Dim, key: &str) -> Option<f64> {
        let x = self.quantity(v, dim, key)?;
        if x > 0.0 {
            Some(x)
        } else {
            self.diags.push(
                Diagnostic::new(
                    v.span,
                    format!("`{key}` must be positive"),
                    format!("{x:e} is not > 0"),
                )
                .help("a size, modulus or density cannot be zero or negative"),
            );
            None
        }
    }

    fn non_negative(&mut self, v: &Val, key: &str) -> Option<f64> {
        let x = self.quantity(v, Dim::NONE, key)?;
        if x >= 0.0 {
            Some(x)
        } else {
            self.diags.push(
                Diagnostic::new(
                    v.span,
                    format!("`{key}` must be zero or positive"),
                    format!("{x} < 0"),
                )
                .help("0 switches the compression effect off; the seed paper uses 0.25 for glass"),
            );
            None
        }
    }

    fn count(&mut self, v: &Val, key: &str) -> Option<u64> {
        let x = match &v.v {
            Value::Num { si, dim } if *dim == Dim::STEPS || *dim == Dim::NONE => *si,
            _ => {
                self.quantity(v, Dim::STEPS, key);
                return None;
            }
        };
        if x >= 1.0 && x.fract() == 0.0 && x <= 1e15 {
            Some(x as u64)
        } else {
            self.diags.push(
                Diagnostic::new(
                    v.span,
                    format!("`{key}` must be a whole number of steps, at least 1"),
                    format!("{x} steps"),
                )
                .help("write e.g. `10 steps`"),
            );
            None
        }
    }

    fn component(&mut self, v: &Val, dim: Dim, key: &str) -> Option<f64> {
        // A bare 0 stands for zero in any unit: `(0, 0, -25 mm)`.
        if let Value::Num { si, dim: d } = v.v {
            if si == 0.0 && d == Dim::NONE {
                return Some(0.0);
            }
        }
        self.quantity(v, dim, key)
    }

    fn vector(&mut self, v: &Val, dim: Dim, key: &str) -> Option<[f64; 3]> {
        match &v.v {
            Value::Tuple(items) if items.len() == 3 => {
                let c: Vec<Option<f64>> =
                    items.iter().map(|i| self.component(i, dim, key)).collect();
                Some([c[0]?, c[1]?, c[2]?])
            }
            Value::Poison => None,
            _ => {
                self.diags.push(
                    Diagnostic::new(
                        v.span,
                        format!("`{key}` is a vector of three components, each {dim}"),
                        "not (x, y, z)",
                    )
                    .help(format!(
                        "write e.g. `({0}, 0, 0)` — a bare 0 needs no unit",
                        format_args!("1 {}", dim.example())
                    )),
                );
                None
            }
        }
    }

    fn material_ref(&mut self, v: &Val) -> Option<usize> {
        match word(v) {
            Some(w) => self.material_index(&Name {
                text: w,
                span: v.span,
            }),
            None => {
                if v.v != Value::Poison {
                    self.diags.push(
                        Diagnostic::new(v.span, "`material` names a material block", "not a name")
                            .help("write e.g. `material = glass`"),
                    );
                }
                None
            }
        }
    }

    fn material_index(&mut self, n: &Name) -> Option<usize> {
        match self.materials.iter().position(|(m, _)| m.text == n.text) {
            Some(i) => Some(i),
            None => {
                let known: Vec<&str> = self
                    .materials
                    .iter()
                    .map(|(m, _)| m.text.as_str())
                    .collect();
                let d = unknown_name(n, "material", &known);
                self.diags.push(d);
                None
            }
        }
    }

    fn missing(&mut self, b: &Block, key: &str, eg: &str) {
        let what = match b.labels.first() {
            Some(l) => format!("`{} {}`", b.kind.text, l.text),
            None => format!("this `{}` block", b.kind.text),
        };
        self.diags.push(
            Diagnostic::new(
                b.kind.span,
                format!("{what} needs `{key}`"),
                format!("no `{key}` in this block"),
            )
            .help(eg.to_owned()),
        );
    }
}

impl Fields<'_> {
    fn take(&mut self, key: &str) -> Option<Val> {
        self.vals
            .iter_mut()
            .find(|(k, _, _)| k.text == key)
            .map(|(_, v, used)| {
                *used = true;
                v.clone()
            })
    }
}

fn word(v: &Val) -> Option<String> {
    match &v.v {
        Value::Word(w) => Some(w.clone()),
        _ => None,
    }
}

fn call(v: &Val) -> Option<(&Name, &CallArgs)> {
    match &v.v {
        Value::Call { name, args } => Some((name, args)),
        _ => None,
    }
}

fn v_text(v: &Val) -> String {
    match v.v {
        Value::Num { si, .. } => format!("{si}"),
        _ => "1".into(),
    }
}

fn sorted(mut v: Vec<&str>) -> String {
    v.sort_unstable();
    v.join(", ")
}

fn example_labels(n: usize) -> &'static str {
    match n {
        1 => "NAME",
        _ => "A B",
    }
}

fn dup_name(name: &Name, first: Span, kind: &str) -> Diagnostic {
    Diagnostic::new(
        name.span,
        format!("{kind} `{}` is defined twice", name.text),
        "defined again here",
    )
    .also(first, "first defined here")
    .help(format!("give each {kind} its own name"))
}

fn unknown_name(n: &Name, kind: &str, known: &[&str]) -> Diagnostic {
    let d = Diagnostic::new(
        n.span,
        format!("unknown {kind} `{}`", n.text),
        format!("no {kind} of this name"),
    );
    match did_you_mean(&n.text, known.iter().copied()) {
        Some(s) => d.help(format!("did you mean `{s}`?")),
        None if known.is_empty() => d.help(format!("define it first: `{kind} {} {{ … }}`", n.text)),
        None => d.help(format!("defined: {}", sorted(known.to_vec()))),
    }
}
