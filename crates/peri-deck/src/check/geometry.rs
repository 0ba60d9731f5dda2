//! Geometry from files: `shape = surface("part.stl", unit = mm, gap = …)` (a closed STL
//! or OBJ surface as a solid), `nodes = mesh("part.msh", unit = mm)` (each volume element
//! of a Gmsh or Abaqus mesh one node; `material = blocks(SET = MATERIAL, …)` for one
//! material per set) and `region = set("NAME")` (a mesh set's elements as a region).

use std::collections::HashMap;
use std::sync::Arc;

use peri_core::{NodeSource, PointSet, Shape, Surface};

use super::context::*;
use super::Checker;
use crate::ast::{Block, Name, Span};
use crate::diagnostic::Diagnostic;
use crate::eval::{Val, Value};
use crate::lowered::GeometryFile;
use crate::mesh_file;
use crate::suggest::did_you_mean;
use crate::surface_file;
use crate::units::{show, Dim};

/// A named set of a mesh body, as a region.
pub(super) struct MeshSet {
    /// The `body` block that read the mesh.
    pub body: String,
    /// The set's name in the file.
    pub name: String,
    /// Its elements' centroids.
    pub points: Arc<PointSet>,
}

/// `(lo, hi)` of points, for reports.
fn bounds(points: impl Iterator<Item = [f64; 3]>) -> ([f64; 3], [f64; 3]) {
    let mut lo = [f64::INFINITY; 3];
    let mut hi = [f64::NEG_INFINITY; 3];
    for p in points {
        for k in 0..3 {
            lo[k] = lo[k].min(p[k]);
            hi[k] = hi[k].max(p[k]);
        }
    }
    (lo, hi)
}

fn point(p: [f64; 3]) -> String {
    format!("({}, {}, {}) m", show(p[0]), show(p[1]), show(p[2]))
}

impl Checker<'_> {
    /// The `path` and `unit` arguments of a file call: the full path, the path as
    /// written and its span, and the unit [m].
    fn geometry_file(
        &mut self,
        call: &Name,
        a: &mut HashMap<String, Val>,
        what: &str,
    ) -> Option<(std::path::PathBuf, String, Span, f64)> {
        let path = self.required_arg(a, call, "path");
        let unit = a.remove("unit");
        let path = match path {
            Some(Val {
                v: Value::Str(p),
                span,
            }) => Some((p, span)),
            Some(v) => {
                self.diags.push(
                    Diagnostic::new(v.span, "a file path is a string", "not a string")
                        .help(format!("write `{}(\"part.{what}\", unit = mm)`", call.text)),
                );
                None
            }
            None => None,
        };
        let scale = match unit {
            Some(u) => self.length_unit(&u),
            None => {
                self.diags.push(
                    Diagnostic::new(
                        call.span,
                        format!("`{}` needs the file's length unit", call.text),
                        "no `unit` given",
                    )
                    .help(format!(
                        "{what} files carry no unit: add `unit = mm` (or m, cm, um …) for the unit its coordinates are in"
                    )),
                );
                None
            }
        };
        let (p, span) = path?;
        Some((self.base_dir.join(&p), p, span, scale?))
    }

    /// `surface("part.stl", unit = mm, gap = 0.1 mm)`: the solid a closed surface bounds.
    pub(super) fn surface_shape(
        &mut self,
        call: &Name,
        args: &[(Option<Name>, Val)],
    ) -> Option<Shape> {
        let mut a = self.args(call, args, &["path", "unit", "gap"]);
        let gap = match a.remove("gap") {
            Some(g) => Some(self.quantity(&g, Dim::LENGTH, "gap")?.max(0.0)),
            None => None,
        };
        let (full, p, span, scale) = self.geometry_file(call, &mut a, "STL or OBJ")?;
        let read = surface_file::read(&full, scale).and_then(|(corners, tris)| {
            Surface::new(&p, &corners, &tris).map_err(|e| e.to_string())
        });
        let surface = match read {
            Ok(s) => s,
            Err(e) => {
                self.diags.push(
                    Diagnostic::new(span, format!("cannot read a surface from `{p}` (relative to the deck's directory): {e}"), "this file")
                        .help("a surface is an STL (ASCII or binary) or OBJ file of triangles that close around the solid"),
                );
                return None;
            }
        };
        let r = surface.report();
        let largest = r.holes.iter().map(|h| h.size).fold(0.0, f64::max);
        let too_big: Vec<_> = r
            .holes
            .iter()
            .filter(|h| h.size > gap.unwrap_or(0.0))
            .collect();
        if !too_big.is_empty() {
            let mut list: Vec<String> = too_big
                .iter()
                .take(5)
                .map(|h| {
                    format!(
                        "{} edges around {}, {} m across",
                        h.edges,
                        point(h.centre),
                        show(h.size)
                    )
                })
                .collect();
            if too_big.len() > 5 {
                list.push(format!("and {} more", too_big.len() - 5));
            }
            self.diags.push(
                Diagnostic::new(
                    span,
                    format!(
                        "the surface in `{p}` is not closed: {} hole{} (edges that only one triangle has): {}",
                        too_big.len(),
                        if too_big.len() == 1 { "" } else { "s" },
                        list.join("; ")
                    ),
                    "this surface",
                )
                .help(format!(
                    "close it in the CAD tool or mesher (e.g. MeshLab: Filters › Remeshing › Close Holes), or, if these gaps are slivers the inside test may step over, accept holes up to that size with `gap = {} m`",
                    show(largest * 1.01)
                )),
            );
            return None;
        }
        let (lo, hi) = (surface.bounds().min, surface.bounds().max);
        let mut lines = vec![format!(
            "{} triangles, {} corners, volume {} m^3, area {} m^2, box {} to {}",
            r.triangles,
            r.vertices,
            show(r.volume),
            show(r.area),
            point([lo.x, lo.y, lo.z]),
            point([hi.x, hi.y, hi.z])
        )];
        if !r.holes.is_empty() {
            lines.push(format!(
                "{} hole(s) up to {} m across, within `gap`: inside decided by three rays' vote",
                r.holes.len(),
                show(largest)
            ));
        }
        if r.flipped > 0 {
            lines.push(format!(
                "{} triangle(s) turned to face the way their neighbours face",
                r.flipped
            ));
        }
        if r.degenerate > 0 {
            lines.push(format!(
                "{} triangle(s) with two equal corners dropped",
                r.degenerate
            ));
        }
        if r.non_manifold_edges > 0 {
            lines.push(format!(
                "{} edge(s) shared by more than two triangles",
                r.non_manifold_edges
            ));
        }
        self.geometry.push(GeometryFile {
            path: p,
            kind: "surface",
            lines,
        });
        Some(Shape::Surface(Arc::new(surface)))
    }

    /// A body whose nodes are a mesh's volume elements: one body, or with
    /// `material = blocks(SET = MATERIAL, …)` one body per set (`NAME/SET`), joined.
    pub(super) fn body_from_mesh(
        &mut self,
        b: &Block,
        name: Name,
        material_val: Option<Val>,
        horizon: Option<f64>,
        velocity: Option<[f64; 3]>,
        file: &Val,
    ) {
        let (call_name, args) = call(file).expect("a mesh(…) call");
        let (call_name, args) = (call_name.clone(), args.to_vec());
        let mut a = self.args(&call_name, &args, &["path", "unit"]);
        // A body that could not be read is still named, so that what refers to it does
        // not draw a second, misleading error.
        let Some((full, p, span, scale)) = self.geometry_file(&call_name, &mut a, "mesh") else {
            return self.push_parts(b, name, horizon, velocity, Vec::new());
        };
        let mesh = match mesh_file::read(&full, scale) {
            Ok(m) => m,
            Err(e) => {
                self.diags.push(
                    Diagnostic::new(span, format!("cannot read a mesh from `{p}` (relative to the deck's directory): {e}"), "this file")
                        .help("a mesh is a Gmsh `.msh` (format 2.2 or 4.1, ASCII or binary) or an Abaqus `.inp` of volume elements"),
                );
                return self.push_parts(b, name, horizon, velocity, Vec::new());
            }
        };
        let set_names: Vec<&str> = mesh.sets.keys().map(String::as_str).collect();
        let source = |idx: &[u32]| NodeSource::Explicit {
            positions: idx.iter().map(|&k| mesh.positions[k as usize]).collect(),
            volumes: idx.iter().map(|&k| mesh.volumes[k as usize]).collect(),
        };
        let all: Vec<u32> = (0..mesh.positions.len() as u32).collect();
        let mut made = Vec::new();
        match material_val
            .as_ref()
            .and_then(|m| call(m).filter(|(n, _)| n.text == "blocks"))
        {
            Some((bn, bargs)) => {
                let mut owner: Vec<Option<usize>> = vec![None; mesh.positions.len()];
                let mut all_found = true;
                for (k, (key, v)) in bargs.iter().enumerate() {
                    let Some(key) = key else {
                        self.diags.push(
                            Diagnostic::new(
                                v.span,
                                "`blocks` pairs a set with a material",
                                "no set named",
                            )
                            .help("write `material = blocks(core = concrete, bars = steel)`"),
                        );
                        continue;
                    };
                    let found = mesh
                        .sets
                        .get(&key.text)
                        .map(|_| key.text.clone())
                        .or_else(|| {
                            let lower = key.text.to_ascii_lowercase();
                            let same: Vec<&&str> = set_names
                                .iter()
                                .filter(|s| s.to_ascii_lowercase() == lower)
                                .collect();
                            (same.len() == 1).then(|| same[0].to_string())
                        });
                    let Some(set) = found else {
                        all_found = false;
                        let mut d = Diagnostic::new(
                            key.span,
                            format!("`{p}` has no set `{}`", key.text),
                            "no such set",
                        );
                        d = match did_you_mean(&key.text, set_names.iter().copied()) {
                            Some(s) => d.help(format!(
                                "did you mean `{s}`? Its sets: {}",
                                set_names.join(", ")
                            )),
                            None => d.help(format!(
                                "its sets: {}",
                                if set_names.is_empty() {
                                    "none (name physical groups in Gmsh, or *ELSET in Abaqus)"
                                        .into()
                                } else {
                                    set_names.join(", ")
                                }
                            )),
                        };
                        self.diags.push(d);
                        continue;
                    };
                    let material = self.material_ref(v);
                    let members = &mesh.sets[&set];
                    for &e in members {
                        if let Some(prev) = owner[e as usize] {
                            let (pk, _) = &bargs[prev];
                            self.diags.push(
                                Diagnostic::new(key.span, format!("set `{set}` shares elements with set `{}` (e.g. element {} of the mesh's volume elements)", pk.as_ref().map_or("?", |n| n.text.as_str()), e + 1), "overlaps")
                                    .help("each element takes one material: list sets that do not overlap"),
                            );
                            break;
                        }
                        owner[e as usize] = Some(k);
                    }
                    made.push((format!("{}/{set}", name.text), material, source(members)));
                }
                let left = owner.iter().filter(|o| o.is_none()).count();
                if left > 0 && all_found {
                    self.diags.push(
                        Diagnostic::new(bn.span, format!("{left} of the mesh's {} volume elements are in none of the sets listed", mesh.positions.len()), "not every element")
                            .help(format!("list a set for every element; the mesh's sets: {}", set_names.join(", "))),
                    );
                }
            }
            None => {
                let material = match &material_val {
                    Some(m) => self.material_ref(m),
                    None => {
                        self.missing(b, "material", "e.g. `material = steel`, or `material = blocks(SET = steel, …)` by the mesh's sets");
                        None
                    }
                };
                made.push((name.text.clone(), material, source(&all)));
            }
        }
        let (lo, hi) = bounds(mesh.positions.iter().copied());
        let volume: f64 = mesh.volumes.iter().sum();
        let [tet, hex, wedge, pyr] = mesh.kinds;
        let mut lines = vec![format!(
            "{} volume elements ({tet} tetrahedra, {hex} hexahedra, {wedge} wedges, {pyr} pyramids) as nodes, volume {} m^3, centroids within {} to {}",
            mesh.positions.len(),
            show(volume),
            point(lo),
            point(hi)
        )];
        lines.push(if mesh.sets.is_empty() {
            "no named sets".into()
        } else {
            format!(
                "sets: {}",
                mesh.sets
                    .iter()
                    .map(|(n, m)| format!("{n} ({} elements)", m.len()))
                    .collect::<Vec<_>>()
                    .join(", ")
            )
        });
        for (set, members) in &mesh.sets {
            let pts: Vec<[f64; 3]> = members
                .iter()
                .map(|&k| mesh.positions[k as usize])
                .collect();
            let points = Arc::new(PointSet::new(set, &pts).expect("sets are not empty"));
            self.mesh_sets.push(MeshSet {
                body: name.text.clone(),
                name: set.clone(),
                points,
            });
        }
        self.geometry.push(GeometryFile {
            path: p,
            kind: "mesh",
            lines,
        });
        self.push_parts(b, name, horizon, velocity, made);
    }

    /// `set("clamp")` or `set("clamp", body = part)`: the elements of a mesh's set.
    pub(super) fn set_region(
        &mut self,
        call_name: &Name,
        args: &[(Option<Name>, Val)],
    ) -> Option<Shape> {
        let mut a = self.args(call_name, args, &["name", "body"]);
        let set = self.required_arg(&mut a, call_name, "name")?;
        let Value::Str(set_name) = &set.v else {
            self.diags.push(
                Diagnostic::new(set.span, "a set's name is a string", "not a string")
                    .help("write `region = set(\"clamp\")`"),
            );
            return None;
        };
        let body = a.remove("body").map(|b| (word(&b), b.span));
        let candidates: Vec<&MeshSet> = self
            .mesh_sets
            .iter()
            .filter(|s| {
                body.as_ref()
                    .is_none_or(|(w, _)| w.as_deref() == Some(s.body.as_str()))
            })
            .collect();
        let hits: Vec<&MeshSet> = candidates
            .iter()
            .copied()
            .filter(|s| &s.name == set_name)
            .collect();
        match hits.as_slice() {
            [one] => Some(Shape::Points(one.points.clone())),
            [] => {
                let names: Vec<&str> = candidates.iter().map(|s| s.name.as_str()).collect();
                let mut d = Diagnostic::new(
                    set.span,
                    format!("no mesh has a set `{set_name}`"),
                    "no such set",
                );
                d = if self.mesh_sets.is_empty() {
                    d.help("`set(…)` names a set of a mesh read by a body before this block (`nodes = mesh(\"part.msh\", unit = mm)`)")
                } else {
                    match did_you_mean(set_name, names.iter().copied()) {
                        Some(s) => d.help(format!(
                            "did you mean `{s}`? The sets: {}",
                            names.join(", ")
                        )),
                        None => d.help(format!("the sets: {}", names.join(", "))),
                    }
                };
                self.diags.push(d);
                None
            }
            many => {
                self.diags.push(
                    Diagnostic::new(
                        set.span,
                        format!("several meshes have a set `{set_name}`"),
                        "which one?",
                    )
                    .help(format!(
                        "say whose: `set(\"{set_name}\", body = {})`",
                        many[0].body
                    )),
                );
                None
            }
        }
    }
}
