//! Finite-element meshes as node sources: Gmsh (`.msh`, formats 2.2 and 4.1, ASCII and
//! binary) and Abaqus (`.inp`). Each volume element becomes one node at its centroid with
//! its exact volume ([`peri_core::volume_centroid`]); its spacing, for the partial-volume
//! ramp, is ∛V as for any node given with its volume. Named groups (Gmsh physical groups,
//! Abaqus element and node sets) choose materials and name regions:
//!
//! - a group of volume elements holds those elements;
//! - a group of nodes (an Abaqus node set, a Gmsh physical surface, curve or point)
//!   holds the volume elements with a face whose corners all lie in it, or where it has
//!   no such face (a point, an edge), the elements that touch one of its nodes.
//!
//! Errors name the file's line (ASCII) or the element (binary) and say what to do.

mod abaqus;
mod gmsh;

use std::collections::BTreeMap;
use std::path::Path;

use peri_core::{volume_centroid, ElementKind};

/// A volume element as read: its kind, its corners (indices into [`Mesh::nodes`]) and
/// where it came from.
#[derive(Debug, Clone, PartialEq)]
pub struct Element {
    /// Tetrahedron, hexahedron, wedge or pyramid.
    pub kind: ElementKind,
    /// Corner indices into [`Mesh::nodes`], in the kind's order.
    pub corners: Vec<u32>,
    /// The element's number in the file.
    pub id: u64,
    /// The line it is on (0 in a binary file).
    pub line: usize,
}

/// A named group of a mesh, as read.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Group {
    /// Volume elements listed in it (indices into [`Mesh::elements`]).
    pub elements: Vec<u32>,
    /// Nodes listed in it, or the nodes of the lower-dimensional elements in it.
    pub nodes: Vec<u32>,
}

/// A mesh: node coordinates [m], volume elements, named groups.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Mesh {
    /// Node coordinates [m].
    pub nodes: Vec<[f64; 3]>,
    /// The volume elements.
    pub elements: Vec<Element>,
    /// Named groups, by name.
    pub groups: BTreeMap<String, Group>,
    /// Lower-dimensional elements met (Gmsh writes a volume's boundary too).
    pub lower_elements: usize,
}

/// A mesh's elements as nodes: centroids [m], volumes [m³], and each named set's members.
#[derive(Debug, Clone, PartialEq)]
pub struct MeshNodes {
    /// Centroids [m], one per volume element.
    pub positions: Vec<[f64; 3]>,
    /// Volumes [m³].
    pub volumes: Vec<f64>,
    /// Each named set and the elements (indices into `positions`) in it.
    pub sets: BTreeMap<String, Vec<u32>>,
    /// Elements of each kind, in [`ElementKind`] order: tetrahedra, hexahedra, wedges,
    /// pyramids.
    pub kinds: [usize; 4],
}

/// Reads a mesh file by its extension (`.msh` Gmsh, `.inp` Abaqus), scaling coordinates by
/// `scale` (the file's length unit in metres).
pub fn read(path: &Path, scale: f64) -> Result<MeshNodes, String> {
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase);
    match ext.as_deref() {
        Some(ext @ ("msh" | "inp")) => {
            parse(&std::fs::read(path).map_err(|e| e.to_string())?, ext, scale)
        }
        _ => Err("a mesh is read from a Gmsh `.msh` or an Abaqus `.inp` file".into()),
    }
}

/// Parses mesh bytes as the format `ext` says: `msh` Gmsh, anything else Abaqus.
pub fn parse(bytes: &[u8], ext: &str, scale: f64) -> Result<MeshNodes, String> {
    let mesh = match ext {
        "msh" => gmsh::parse(bytes, scale)?,
        _ => abaqus::parse(&String::from_utf8_lossy(bytes), scale)?,
    };
    nodes(&mesh)
}

/// Which element, of what kind, and where, for messages.
fn place(e: &Element) -> String {
    if e.line > 0 {
        format!("element {} (a {}, line {})", e.id, e.kind.name(), e.line)
    } else {
        format!("element {} (a {})", e.id, e.kind.name())
    }
}

/// Turns the elements into nodes and the groups into sets of them.
pub fn nodes(mesh: &Mesh) -> Result<MeshNodes, String> {
    if mesh.elements.is_empty() {
        return Err(if mesh.lower_elements > 0 {
            format!(
                "the mesh has no volume elements, only {} surface, line or point elements: peri needs a volume mesh (in Gmsh: Mesh › 3D, or `gmsh -3`; in Abaqus: C3D4, C3D6, C3D8 elements)",
                mesh.lower_elements
            )
        } else {
            "the mesh has no elements".into()
        });
    }
    let mut positions = Vec::with_capacity(mesh.elements.len());
    let mut volumes = Vec::with_capacity(mesh.elements.len());
    let mut kinds = [0; 4];
    for e in &mesh.elements {
        let x: Vec<[f64; 3]> = e.corners.iter().map(|&i| mesh.nodes[i as usize]).collect();
        let (v, c) = volume_centroid(e.kind, &x).map_err(|f| {
            format!(
                "{} cannot be a node: {f}{}",
                place(e),
                match f {
                    peri_core::ElementFault::Inverted { .. } =>
                        "; renumber it (or mesh again with positive Jacobians: Gmsh's `Mesh › Reverse`)",
                    _ => "; mesh again without it",
                }
            )
        })?;
        if !c.iter().all(|x| x.is_finite()) {
            return Err(format!(
                "{} is out of range in metres (volume {v:e} m^3): check the mesh's unit",
                place(e)
            ));
        }
        positions.push(c);
        volumes.push(v);
        kinds[e.kind as usize] += 1;
    }
    // Elements by corner, for node sets.
    let mut by_node: Vec<Vec<u32>> = vec![Vec::new(); mesh.nodes.len()];
    for (k, e) in mesh.elements.iter().enumerate() {
        for &n in &e.corners {
            by_node[n as usize].push(k as u32);
        }
    }
    let mut sets = BTreeMap::new();
    for (name, g) in &mesh.groups {
        let mut members = g.elements.clone();
        if !g.nodes.is_empty() {
            let mut inside = vec![false; mesh.nodes.len()];
            g.nodes.iter().for_each(|&n| inside[n as usize] = true);
            let mut touching: Vec<u32> = g
                .nodes
                .iter()
                .flat_map(|&n| by_node[n as usize].iter().copied())
                .collect();
            touching.sort_unstable();
            touching.dedup();
            let on_face: Vec<u32> = touching
                .iter()
                .copied()
                .filter(|&k| {
                    let e = &mesh.elements[k as usize];
                    e.kind
                        .faces()
                        .iter()
                        .any(|f| f.iter().all(|&c| inside[e.corners[c] as usize]))
                })
                .collect();
            members.extend(if on_face.is_empty() {
                touching
            } else {
                on_face
            });
        }
        members.sort_unstable();
        members.dedup();
        if !members.is_empty() {
            sets.insert(name.clone(), members);
        }
    }
    Ok(MeshNodes {
        positions,
        volumes,
        sets,
        kinds,
    })
}

/// Reads through mixed text and binary data, keeping where it is for messages.
struct Cursor<'a> {
    bytes: &'a [u8],
    at: usize,
    /// A position and its line, so that counting lines goes on from there.
    counted: std::cell::Cell<(usize, usize)>,
}

impl<'a> Cursor<'a> {
    fn new(bytes: &'a [u8]) -> Self {
        Cursor {
            bytes,
            at: 0,
            counted: (0, 1).into(),
        }
    }

    /// The line the cursor is on (1-based).
    fn line(&self) -> usize {
        let (mut from, mut line) = self.counted.get();
        let to = self.at.min(self.bytes.len());
        if to < from {
            (from, line) = (0, 1);
        }
        line += self.bytes[from..to].iter().filter(|&&b| b == b'\n').count();
        self.counted.set((to, line));
        line
    }

    fn err(&self, msg: impl std::fmt::Display) -> String {
        format!("line {}: {msg}", self.line())
    }

    /// The next whitespace-separated word, or `None` at the end.
    fn try_word(&mut self) -> Option<&'a str> {
        while self.at < self.bytes.len() && self.bytes[self.at].is_ascii_whitespace() {
            self.at += 1;
        }
        let start = self.at;
        while self.at < self.bytes.len() && !self.bytes[self.at].is_ascii_whitespace() {
            self.at += 1;
        }
        (self.at > start)
            .then(|| std::str::from_utf8(&self.bytes[start..self.at]).unwrap_or("\u{fffd}"))
    }

    fn word(&mut self, what: &str) -> Result<&'a str, String> {
        self.try_word()
            .ok_or_else(|| self.err(format!("the file ends where {what} was expected")))
    }

    fn int(&mut self, what: &str) -> Result<u64, String> {
        let w = self.word(what)?;
        w.parse()
            .map_err(|_| self.err(format!("`{w}` is not {what} (a whole number)")))
    }

    fn signed(&mut self, what: &str) -> Result<i64, String> {
        let w = self.word(what)?;
        w.parse()
            .map_err(|_| self.err(format!("`{w}` is not {what} (a whole number)")))
    }

    fn float(&mut self, what: &str) -> Result<f64, String> {
        let w = self.word(what)?;
        w.parse::<f64>()
            .ok()
            .filter(|x| x.is_finite())
            .ok_or_else(|| self.err(format!("`{w}` is not {what} (a finite number)")))
    }

    /// Skips to the start of the next line.
    fn next_line(&mut self) {
        while self.at < self.bytes.len() && self.bytes[self.at] != b'\n' {
            self.at += 1;
        }
        self.at = (self.at + 1).min(self.bytes.len());
    }

    fn take(&mut self, n: usize, what: &str) -> Result<&'a [u8], String> {
        if self.bytes.len() - self.at < n {
            return Err(format!(
                "the binary data end inside {what}: the file is cut short"
            ));
        }
        let s = &self.bytes[self.at..self.at + n];
        self.at += n;
        Ok(s)
    }

    fn i32(&mut self, what: &str) -> Result<i32, String> {
        Ok(i32::from_le_bytes(
            self.take(4, what)?.try_into().expect("4"),
        ))
    }

    fn u64(&mut self, what: &str) -> Result<u64, String> {
        Ok(u64::from_le_bytes(
            self.take(8, what)?.try_into().expect("8"),
        ))
    }

    fn f64(&mut self, what: &str) -> Result<f64, String> {
        let x = f64::from_le_bytes(self.take(8, what)?.try_into().expect("8"));
        if x.is_finite() {
            Ok(x)
        } else {
            Err(format!("{what} is not a finite number ({x})"))
        }
    }
}

/// Node numbers of a file to positions in [`Mesh::nodes`].
#[derive(Default)]
struct NodeIds {
    ids: rustc_hash::FxHashMap<u64, u32>,
}

impl NodeIds {
    fn add(&mut self, mesh: &mut Mesh, id: u64, p: [f64; 3], scale: f64) -> Result<(), String> {
        let p = p.map(|x| x * scale);
        if !p.iter().all(|x| x.is_finite()) {
            return Err(format!(
                "node {id} is out of range in metres; check the mesh's unit"
            ));
        }
        if self.ids.insert(id, mesh.nodes.len() as u32).is_some() {
            return Err(format!("node {id} is given twice"));
        }
        if mesh.nodes.len() == u32::MAX as usize {
            return Err("more nodes than peri reads".into());
        }
        mesh.nodes.push(p);
        Ok(())
    }

    fn get(&self, id: u64) -> Option<u32> {
        self.ids.get(&id).copied()
    }
}
