//! `body NAME { … }`: material, horizon, and nodes from a lattice over a shape or from a
//! node file (one body per material column value, joined to each other); initial velocity.

use peri_core::{Body, NodeSource, Vec3};

use super::context::*;
use super::Checker;
use crate::ast::{Block, Name, Span};
use crate::diagnostic::Diagnostic;
use crate::eval::{Val, Value};
use crate::nodes_file;
use crate::units::{show, Dim};

/// The keys of a `body` block.
const BODY_KEYS: &[&str] = &[
    "material", "horizon", "lattice", "shape", "nodes", "velocity",
];

impl Checker<'_> {
    pub(super) fn body(&mut self, b: &Block) {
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
                                format!("{} m < spacing {} m", show(h), show(spacing)),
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
                self.finish(f, BODY_KEYS);
                return if call(&file).is_some_and(|(n, _)| n.text == "mesh") {
                    self.body_from_mesh(b, name, material_val, horizon, velocity, &file)
                } else {
                    self.body_from_file(b, name, material_val, horizon, velocity, &file)
                };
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
        self.finish(f, BODY_KEYS);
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
    pub(super) fn body_from_file(
        &mut self,
        b: &Block,
        name: Name,
        material_val: Option<Val>,
        horizon: Option<f64>,
        velocity: Option<[f64; 3]>,
        file: &Val,
    ) {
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
        self.push_parts(b, name, horizon, velocity, made);
    }

    /// Records the bodies one `body` block made (`NAME` alone, or its parts
    /// `NAME/PART`), the parts joined to each other.
    pub(super) fn push_parts(
        &mut self,
        b: &Block,
        name: Name,
        horizon: Option<f64>,
        velocity: Option<[f64; 3]>,
        made: Vec<(String, Option<usize>, NodeSource)>,
    ) {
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

    pub(super) fn lattice(&mut self, v: &Val) -> Option<(f64, Option<Vec3>, Span)> {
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

    pub(super) fn nodes_file(&mut self, v: &Val) -> Option<nodes_file::NodeList> {
        let Some((name, args)) = call(v).filter(|(n, _)| n.text == "file") else {
            self.diags.push(
                Diagnostic::new(v.span, "`nodes` takes `file(\"PATH\")` or `mesh(\"PATH\")`", "not a file").help(
                    "write `nodes = file(\"nodes.csv\", unit = mm)` (columns x, y, z, volume) or `nodes = mesh(\"part.msh\", unit = mm)` (Gmsh or Abaqus)",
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
            Some(u) => self.length_unit(&u)?,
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
}
