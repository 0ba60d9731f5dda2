//! Gmsh's `.msh`: formats 2.2 and 4.1, ASCII and binary (little-endian, 8-byte sizes).
//! Physical groups become the mesh's groups, named by `$PhysicalNames` or, unnamed, as
//! `DIM:TAG` (`3:1`).

use rustc_hash::FxHashMap;

use super::{Cursor, Element, Mesh, NodeIds};
use peri_core::ElementKind;

/// Nodes of a Gmsh element type, its dimension and, for the first-order volume
/// elements peri reads, its kind. `None`: a type this table does not know.
fn element_type(t: i64) -> Option<(usize, u8, Option<ElementKind>)> {
    use ElementKind::*;
    Some(match t {
        15 => (1, 0, None),
        1 => (2, 1, None),
        8 => (3, 1, None),
        26 => (4, 1, None),
        2 => (3, 2, None),
        3 => (4, 2, None),
        9 => (6, 2, None),
        10 => (9, 2, None),
        16 => (8, 2, None),
        20 => (9, 2, None),
        21 => (10, 2, None),
        4 => (4, 3, Some(Tetrahedron)),
        5 => (8, 3, Some(Hexahedron)),
        6 => (6, 3, Some(Wedge)),
        7 => (5, 3, Some(Pyramid)),
        11 => (10, 3, None),
        12 => (27, 3, None),
        13 => (18, 3, None),
        14 => (14, 3, None),
        17 => (20, 3, None),
        18 => (15, 3, None),
        19 => (13, 3, None),
        29 => (20, 3, None),
        _ => return None,
    })
}

/// The message for a volume element peri does not read.
fn higher_order(t: i64, n: usize) -> String {
    format!(
        "element type {t} is a second-order (or higher) volume element with {n} nodes; peri reads first-order tetrahedra, hexahedra, wedges and pyramids: mesh with `Mesh.ElementOrder = 1` (`gmsh -3 -order 1`)"
    )
}

struct Reader<'a> {
    c: Cursor<'a>,
    binary: bool,
    scale: f64,
    mesh: Mesh,
    ids: NodeIds,
    /// Physical names by (dimension, tag).
    names: FxHashMap<(u8, i64), String>,
    /// Physical tags of each entity (format 4), by (dimension, tag).
    entities: FxHashMap<(u8, i64), Vec<i64>>,
}

/// Parses a Gmsh mesh.
pub(super) fn parse(bytes: &[u8], scale: f64) -> Result<Mesh, String> {
    let mut c = Cursor::new(bytes);
    if c.try_word() != Some("$MeshFormat") {
        return Err("not a Gmsh mesh: the file does not start with `$MeshFormat`".into());
    }
    let version = c.word("the format version")?;
    let file_type = c.int("the file type (0 ASCII, 1 binary)")?;
    let size = c.int("the data size")?;
    let major = match version {
        "2" | "2.0" | "2.1" | "2.2" => 2,
        "4.1" => 4,
        other => {
            return Err(c.err(format!(
                "Gmsh format {other} is not read; peri reads 2.2 and 4.1: save with `Mesh.MshFileVersion = 4.1` (or 2.2)"
            )))
        }
    };
    let binary = match file_type {
        0 => false,
        1 => true,
        t => return Err(c.err(format!("file type {t} is neither 0 (ASCII) nor 1 (binary)"))),
    };
    if binary {
        if size != 8 {
            return Err(c.err(format!(
                "data size {size}: peri reads binary meshes with 8-byte sizes"
            )));
        }
        c.next_line();
        if c.i32("the byte-order mark")? != 1 {
            return Err(
                "the binary mesh was written on a big-endian machine; save it as ASCII".into(),
            );
        }
    }
    let mut r = Reader {
        c,
        binary,
        scale,
        mesh: Mesh::default(),
        ids: NodeIds::default(),
        names: FxHashMap::default(),
        entities: FxHashMap::default(),
    };
    r.end("$EndMeshFormat")?;
    let mut have_nodes = false;
    while let Some(section) = r.c.try_word() {
        match section {
            "$PhysicalNames" => r.physical_names()?,
            "$Entities" if major == 4 => r.entities()?,
            "$Nodes" => {
                if major == 4 {
                    r.nodes4()?
                } else {
                    r.nodes2()?
                }
                have_nodes = true;
            }
            "$Elements" => {
                if !have_nodes {
                    return Err(r.c.err("`$Elements` before `$Nodes`"));
                }
                if major == 4 {
                    r.elements4()?
                } else {
                    r.elements2()?
                }
            }
            s if s.starts_with("$") && !s.starts_with("$End") => r.skip(&s[1..])?,
            s => {
                return Err(r.c.err(format!(
                    "`{s}` where a section (`$Nodes`, `$Elements`, …) was expected"
                )))
            }
        }
    }
    Ok(r.mesh)
}

impl Reader<'_> {
    fn end(&mut self, tag: &str) -> Result<(), String> {
        match self.c.try_word() {
            Some(w) if w == tag => Ok(()),
            Some(w) => Err(self.c.err(format!("`{w}` where `{tag}` was expected"))),
            None => Err(format!("the file ends before `{tag}`: it is cut short")),
        }
    }

    /// Skips a section this reader has no use for, binary or not.
    fn skip(&mut self, name: &str) -> Result<(), String> {
        let end = format!("$End{name}");
        let rest = &self.c.bytes[self.c.at..];
        match rest.windows(end.len()).position(|w| w == end.as_bytes()) {
            Some(k) => {
                self.c.at += k + end.len();
                Ok(())
            }
            None => Err(self.c.err(format!("section `${name}` has no `{end}`"))),
        }
    }

    fn size(&mut self, what: &str) -> Result<u64, String> {
        if self.binary {
            self.c.u64(what)
        } else {
            self.c.int(what)
        }
    }

    fn int(&mut self, what: &str) -> Result<i64, String> {
        if self.binary {
            self.c.i32(what).map(i64::from)
        } else {
            self.c.signed(what)
        }
    }

    fn float(&mut self, what: &str) -> Result<f64, String> {
        if self.binary {
            self.c.f64(what)
        } else {
            self.c.float(what)
        }
    }

    /// A count that cannot be larger than the bytes left (each item takes one at least).
    fn count(&mut self, what: &str, size: bool) -> Result<usize, String> {
        let n = if size {
            self.size(what)?
        } else {
            self.int(what)? as u64
        };
        if n as usize > self.c.bytes.len() - self.c.at {
            return Err(self
                .c
                .err(format!("{what} {n} is more than the file can hold")));
        }
        Ok(n as usize)
    }

    fn physical_names(&mut self) -> Result<(), String> {
        let n = self.c.int("the number of physical names")?;
        for _ in 0..n {
            let dim = self.c.int("a physical group's dimension")?;
            let tag = self.c.signed("a physical group's tag")?;
            let start = self.c.at;
            self.c.next_line();
            let name = String::from_utf8_lossy(&self.c.bytes[start..self.c.at])
                .trim()
                .trim_matches('"')
                .to_owned();
            if dim > 3 || name.is_empty() {
                return Err(self.c.err("a physical name is `DIM TAG \"NAME\"`"));
            }
            self.names.insert((dim as u8, tag), name);
        }
        self.end("$EndPhysicalNames")
    }

    fn entities(&mut self) -> Result<(), String> {
        if self.binary {
            self.c.next_line();
        }
        let mut counts = [0usize; 4];
        for n in &mut counts {
            *n = self.count("an entity count", true)?;
        }
        for (dim, &n) in counts.iter().enumerate() {
            for _ in 0..n {
                let tag = self.int("an entity tag")?;
                for _ in 0..if dim == 0 { 3 } else { 6 } {
                    self.float("an entity's bounding box")?;
                }
                let np = self.count("the number of physical tags", true)?;
                let mut tags = Vec::with_capacity(np);
                for _ in 0..np {
                    tags.push(self.int("a physical tag")?);
                }
                if dim > 0 {
                    let nb = self.count("the number of bounding entities", true)?;
                    for _ in 0..nb {
                        self.int("a bounding entity")?;
                    }
                }
                self.entities.insert((dim as u8, tag), tags);
            }
        }
        self.end("$EndEntities")
    }

    fn add_node(&mut self, id: u64, p: [f64; 3]) -> Result<(), String> {
        let line = self.c.line();
        self.ids
            .add(&mut self.mesh, id, p, self.scale)
            .map_err(|e| {
                if self.binary {
                    e
                } else {
                    format!("line {line}: {e}")
                }
            })
    }

    fn nodes4(&mut self) -> Result<(), String> {
        if self.binary {
            self.c.next_line();
        }
        let blocks = self.count("the number of node blocks", true)?;
        let _total = self.size("the number of nodes")?;
        self.size("the smallest node tag")?;
        self.size("the largest node tag")?;
        for _ in 0..blocks {
            let dim = self.int("a node block's dimension")?;
            self.int("a node block's entity")?;
            let parametric = self.int("whether the block is parametric")?;
            let n = self.count("a node block's size", true)?;
            let extra = if parametric != 0 {
                dim.clamp(0, 3) as usize
            } else {
                0
            };
            let mut tags = Vec::with_capacity(n);
            for _ in 0..n {
                tags.push(self.size("a node tag")?);
            }
            for id in tags {
                let mut p = [0.0; 3];
                for x in &mut p {
                    *x = self.float("a node coordinate")?;
                }
                for _ in 0..extra {
                    self.float("a parametric coordinate")?;
                }
                self.add_node(id, p)?;
            }
        }
        self.end("$EndNodes")
    }

    fn nodes2(&mut self) -> Result<(), String> {
        let n = self.c.int("the number of nodes")? as usize;
        if self.binary {
            self.c.next_line();
        }
        for _ in 0..n {
            let id = if self.binary {
                self.c.i32("a node number")? as u64
            } else {
                self.c.int("a node number")?
            };
            let mut p = [0.0; 3];
            for x in &mut p {
                *x = self.float("a node coordinate")?;
            }
            self.add_node(id, p)?;
        }
        self.end("$EndNodes")
    }

    /// Records one element of `t` with node tags `nodes`, in the groups `physical`.
    fn element(
        &mut self,
        id: u64,
        t: i64,
        line: usize,
        nodes: &[u64],
        dim: u8,
        physical: &[i64],
    ) -> Result<(), String> {
        let at = |e: String| {
            if line > 0 {
                format!("line {line}: {e}")
            } else {
                format!("element {id}: {e}")
            }
        };
        let (n, _, kind) =
            element_type(t).ok_or_else(|| at(format!("unknown element type {t}")))?;
        let mut corners = Vec::with_capacity(n);
        for &tag in nodes {
            corners.push(self.ids.get(tag).ok_or_else(|| {
                at(format!(
                    "element {id} names node {tag}, which `$Nodes` does not give"
                ))
            })?);
        }
        let names: Vec<String> = physical
            .iter()
            .map(|&p| {
                self.names
                    .get(&(dim, p))
                    .cloned()
                    .unwrap_or_else(|| format!("{dim}:{p}"))
            })
            .collect();
        if dim < 3 {
            self.mesh.lower_elements += 1;
            for name in names {
                self.mesh
                    .groups
                    .entry(name)
                    .or_default()
                    .nodes
                    .extend(&corners);
            }
            return Ok(());
        }
        let Some(kind) = kind else {
            return Err(at(higher_order(t, n)));
        };
        let k = self.mesh.elements.len() as u32;
        for name in names {
            self.mesh.groups.entry(name).or_default().elements.push(k);
        }
        self.mesh.elements.push(Element {
            kind,
            corners,
            id,
            line,
        });
        Ok(())
    }

    fn elements4(&mut self) -> Result<(), String> {
        if self.binary {
            self.c.next_line();
        }
        let blocks = self.count("the number of element blocks", true)?;
        self.size("the number of elements")?;
        self.size("the smallest element tag")?;
        self.size("the largest element tag")?;
        let mut tags = Vec::new();
        for _ in 0..blocks {
            let dim = self.int("an element block's dimension")?;
            let entity = self.int("an element block's entity")?;
            let t = self.int("an element type")?;
            let n = self.count("an element block's size", true)?;
            let Some((nodes, tdim, _)) = element_type(t) else {
                return Err(self.c.err(format!("unknown element type {t}")));
            };
            if !(0..=3).contains(&dim) || tdim as i64 != dim {
                return Err(self.c.err(format!(
                    "element type {t} is {tdim}-D, in a block of dimension {dim}"
                )));
            }
            let physical = self
                .entities
                .get(&(dim as u8, entity))
                .cloned()
                .unwrap_or_default();
            for _ in 0..n {
                let line = if self.binary { 0 } else { self.c.line() + 1 };
                let id = self.size("an element tag")?;
                tags.clear();
                for _ in 0..nodes {
                    tags.push(self.size("an element's node")?);
                }
                self.element(id, t, line, &tags, dim as u8, &physical)?;
            }
        }
        self.end("$EndElements")
    }

    fn elements2(&mut self) -> Result<(), String> {
        let total = self.c.int("the number of elements")? as usize;
        let mut tags = Vec::new();
        if !self.binary {
            for _ in 0..total {
                let line = self.c.line() + 1;
                let id = self.c.int("an element number")?;
                let t = self.c.signed("an element type")?;
                let Some((nodes, dim, _)) = element_type(t) else {
                    return Err(format!("line {line}: unknown element type {t}"));
                };
                let ntags = self.c.int("the number of tags")? as usize;
                let mut physical = None;
                for k in 0..ntags {
                    let x = self.c.signed("a tag")?;
                    if k == 0 && x != 0 {
                        physical = Some(x);
                    }
                }
                tags.clear();
                for _ in 0..nodes {
                    tags.push(self.c.int("an element's node")?);
                }
                let p: Vec<i64> = physical.into_iter().collect();
                self.element(id, t, line, &tags, dim, &p)?;
            }
        } else {
            self.c.next_line();
            let mut read = 0;
            while read < total {
                let t = self.c.i32("an element type")? as i64;
                let n = self.c.i32("an element count")?.max(0) as usize;
                let ntags = self.c.i32("a tag count")?.max(0) as usize;
                let Some((nodes, dim, _)) = element_type(t) else {
                    return Err(format!("binary elements: unknown element type {t}"));
                };
                if n == 0 || n > total - read {
                    return Err(format!(
                        "binary elements: a block of {n} elements where {} remain",
                        total - read
                    ));
                }
                for _ in 0..n {
                    let id = self.c.i32("an element number")? as u64;
                    let mut physical = None;
                    for k in 0..ntags {
                        let x = self.c.i32("a tag")? as i64;
                        if k == 0 && x != 0 {
                            physical = Some(x);
                        }
                    }
                    tags.clear();
                    for _ in 0..nodes {
                        tags.push(self.c.i32("an element's node")? as u64);
                    }
                    let p: Vec<i64> = physical.into_iter().collect();
                    self.element(id, t, 0, &tags, dim, &p)?;
                }
                read += n;
            }
        }
        self.end("$EndElements")
    }
}
