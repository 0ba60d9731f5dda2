//! Closed triangle surfaces (from STL or OBJ files) as solid shapes, and point sets (the
//! element centroids of a mesh's named set) as regions.
//!
//! A point is inside a [`Surface`] when the surface winds around it: a ray from the point
//! along an axis crosses the triangles, and each crossing counts +1 where the triangle
//! faces along the ray and −1 where it faces against it. For a closed surface that sum is
//! the winding number, the same for every ray, so one ray (along x) decides. Where the
//! surface has small holes a ray may slip through one, so three rays (x, y, z) vote and
//! two of three decide: a point is misjudged only when two rays pass through holes.
//!
//! The crossing tests are exact: orientations by Shewchuk's adaptive predicates (the
//! `robust` crate), and a ray that meets an edge or a vertex exactly is decided by a
//! symbolic perturbation of the point, the same for the two triangles that share the
//! edge, so it is counted once. A point on the surface is inside. Candidate triangles
//! come from a grid over the plane across each ray's axis, so a query reads only the
//! triangles whose shadow covers the point's cell.

use std::fmt;

use rayon::prelude::*;
use robust::{orient2d, orient3d, Coord, Coord3D};

use crate::error::{CoreError, Result};
use crate::geometry::shape::Aabb;
use crate::geometry::Vec3;

/// What the checks of a surface found while building it.
#[derive(Debug, Clone, PartialEq)]
pub struct SurfaceReport {
    /// Triangles kept.
    pub triangles: usize,
    /// Distinct vertices once equal coordinates are merged.
    pub vertices: usize,
    /// Triangles dropped because two of their corners are one point.
    pub degenerate: usize,
    /// Triangles turned round to face the way their neighbours face.
    pub flipped: usize,
    /// Edges that more than two triangles share.
    pub non_manifold_edges: usize,
    /// The holes: loops of edges that only one triangle has.
    pub holes: Vec<Hole>,
    /// Volume enclosed [m³] (divergence theorem; exact for a closed surface).
    pub volume: f64,
    /// Area [m²].
    pub area: f64,
}

/// A hole in a surface: a loop (or chain) of edges that only one triangle has.
#[derive(Debug, Clone, PartialEq)]
pub struct Hole {
    /// Edges around it.
    pub edges: usize,
    /// The mean of its vertices [m].
    pub centre: [f64; 3],
    /// Its largest extent along an axis [m].
    pub size: f64,
}

/// A triangle surface that bounds a solid.
pub struct Surface {
    label: String,
    vertices: Vec<[f64; 3]>,
    triangles: Vec<[u32; 3]>,
    bounds: Aabb,
    /// One grid (along x) for a closed surface; three (x, y, z) to vote where it has holes.
    rays: Vec<RayGrid>,
    digest: u64,
    report: SurfaceReport,
}

impl Surface {
    /// Builds a surface from corner coordinates [m] and triangles (three corner indices
    /// each). Corners with equal coordinates are merged, triangles with two equal corners
    /// dropped, and each connected piece turned to face the way most of its triangles
    /// face (all of them turned round if the enclosed volume comes out negative). `label`
    /// names it in messages (its file). Holes are reported, not refused: the caller
    /// decides what size of hole to accept.
    pub fn new(label: &str, corners: &[[f64; 3]], triangles: &[[u32; 3]]) -> Result<Surface> {
        let bad = |why: String| CoreError::BadGeometry {
            what: format!("surface `{label}`"),
            why,
        };
        if triangles.is_empty() {
            return Err(bad("it has no triangles".into()));
        }
        if let Some(k) = corners
            .iter()
            .position(|c| !c.iter().all(|x| x.is_finite()))
        {
            return Err(bad(format!("corner {k} is not finite: {:?}", corners[k])));
        }
        // Merge equal corners (0.0 and −0.0 are one).
        let mut index = rustc_hash::FxHashMap::default();
        let mut vertices: Vec<[f64; 3]> = Vec::new();
        let mut remap = Vec::with_capacity(corners.len());
        for c in corners {
            let c = c.map(|x| x + 0.0);
            let id = *index.entry(c.map(f64::to_bits)).or_insert_with(|| {
                vertices.push(c);
                vertices.len() as u32 - 1
            });
            remap.push(id);
        }
        let mut tris = Vec::with_capacity(triangles.len());
        let mut degenerate = 0;
        for (k, t) in triangles.iter().enumerate() {
            if let Some(&i) = t.iter().find(|&&i| i as usize >= corners.len()) {
                return Err(bad(format!(
                    "triangle {k} names corner {i}, but there are {}",
                    corners.len()
                )));
            }
            let t = t.map(|i| remap[i as usize]);
            if t[0] == t[1] || t[1] == t[2] || t[2] == t[0] {
                degenerate += 1;
            } else {
                tris.push(t);
            }
        }
        if tris.is_empty() {
            return Err(bad("every triangle is degenerate".into()));
        }
        let topo = topology(&vertices, &mut tris);
        let (mut volume, mut area) = (0.0, 0.0);
        for t in &tris {
            let [a, b, c] = t.map(|i| Vec3::from(vertices[i as usize]));
            volume += a.dot(&b.cross(&c)) / 6.0;
            area += 0.5 * (b - a).cross(&(c - a)).norm();
        }
        if !(volume.is_finite() && area.is_finite()) {
            return Err(bad(
                "its coordinates are out of range (its volume overflows): check the unit".into(),
            ));
        }
        if topo.holes.is_empty() && volume.abs() <= 1e-12 * area.powf(1.5) {
            return Err(bad(format!(
                "it encloses no volume ({volume:e} m^3 inside {area:e} m^2 of triangles): a sheet, not a solid's surface"
            )));
        }
        let mut flipped = topo.flipped;
        if volume < 0.0 {
            tris.iter_mut().for_each(|t| t.swap(1, 2));
            volume = -volume;
            flipped = tris.len() - flipped;
        }
        let mut bounds = Aabb {
            min: Vec3::repeat(f64::INFINITY),
            max: Vec3::repeat(f64::NEG_INFINITY),
        };
        for t in &tris {
            for &i in t {
                let p = Vec3::from(vertices[i as usize]);
                bounds.min = bounds.min.inf(&p);
                bounds.max = bounds.max.sup(&p);
            }
        }
        let axes: &[usize] = if topo.holes.is_empty() {
            &[0]
        } else {
            &[0, 1, 2]
        };
        let rays = axes
            .iter()
            .map(|&k| RayGrid::new(k, &vertices, &tris, &bounds))
            .collect();
        let mut digest = Fnv::default();
        for v in &vertices {
            v.iter().for_each(|x| digest.add(x.to_bits()));
        }
        for t in &tris {
            t.iter().for_each(|&i| digest.add(i as u64));
        }
        let report = SurfaceReport {
            triangles: tris.len(),
            vertices: vertices.len(),
            degenerate,
            flipped,
            non_manifold_edges: topo.non_manifold,
            holes: topo.holes,
            volume,
            area,
        };
        Ok(Surface {
            label: label.to_owned(),
            vertices,
            triangles: tris,
            bounds,
            rays,
            digest: digest.0,
            report,
        })
    }

    /// What the checks found: counts, holes, volume and area.
    pub fn report(&self) -> &SurfaceReport {
        &self.report
    }

    /// The name it was built with (its file).
    pub fn label(&self) -> &str {
        &self.label
    }

    /// The box around its corners [m].
    pub fn bounds(&self) -> Aabb {
        self.bounds
    }

    /// The corners [m] and triangles, as kept (merged, dropped, turned).
    pub fn mesh(&self) -> (&[[f64; 3]], &[[u32; 3]]) {
        (&self.vertices, &self.triangles)
    }

    /// Whether `p` [m] lies in the solid the surface bounds (on the surface counts).
    pub fn contains(&self, p: &Vec3) -> bool {
        if (0..3).any(|k| p[k] < self.bounds.min[k] || p[k] > self.bounds.max[k]) {
            return false;
        }
        let p = [p.x, p.y, p.z];
        let mut votes = 0;
        for g in &self.rays {
            match self.winding(g, &p) {
                None => return true,
                Some(w) if w != 0 => votes += 1,
                Some(_) => {}
            }
        }
        2 * votes > self.rays.len()
    }

    /// The signed count of crossings of the ray from `p` along `g`'s axis, or `None` when
    /// `p` lies on a triangle the ray meets.
    fn winding(&self, g: &RayGrid, p: &[f64; 3]) -> Option<i32> {
        let (k, u, v) = (g.axis, (g.axis + 1) % 3, (g.axis + 2) % 3);
        let Some(cell) = g.cell(p[u], p[v]) else {
            return Some(0);
        };
        let q = Coord { x: p[u], y: p[v] };
        let mut w = 0;
        for &t in g.triangles(cell) {
            let c = self.triangles[t as usize].map(|i| self.vertices[i as usize]);
            if c.iter().all(|x| x[k] < p[k])
                || c.iter().all(|x| x[u] < p[u])
                || c.iter().all(|x| x[u] > p[u])
                || c.iter().all(|x| x[v] < p[v])
                || c.iter().all(|x| x[v] > p[v])
            {
                continue;
            }
            let c2 = c.map(|x| Coord { x: x[u], y: x[v] });
            let s = orient2d(c2[0], c2[1], c2[2]);
            if s == 0.0 {
                // Edge-on to the ray: the perturbed ray misses it, but the point may lie on it.
                if on_edge_on_triangle(&c, p, k, u, v) {
                    return None;
                }
                continue;
            }
            let inside = (0..3).all(|e| {
                let (a, b) = (c2[e], c2[(e + 1) % 3]);
                let o = orient2d(a, b, q);
                let o = if o != 0.0 {
                    o
                } else if a.y != b.y {
                    a.y - b.y // the point nudged by (ε, ε²) in (u, v)
                } else {
                    b.x - a.x
                };
                (o > 0.0) == (s > 0.0)
            });
            if !inside {
                continue;
            }
            // Which side of the plane the point lies on: (b − a) × (c − a) · (p − a).
            let c3 = c.map(|x| Coord3D {
                x: x[u],
                y: x[v],
                z: x[k],
            });
            let side = -orient3d(
                c3[0],
                c3[1],
                c3[2],
                Coord3D {
                    x: p[u],
                    y: p[v],
                    z: p[k],
                },
            );
            if side == 0.0 {
                return None;
            }
            // In (u, v, k) the normal's k part has the sign of s: the crossing is ahead of
            // the point when the point lies on the side the normal points away from.
            if (side > 0.0) != (s > 0.0) {
                w += if s > 0.0 { 1 } else { -1 };
            }
        }
        Some(w)
    }
}

/// Whether `p` lies on triangle `c`, which is edge-on to the ray along axis `k`: in its
/// plane and within it, seen along `u` or `v` (whichever it is not edge-on to).
fn on_edge_on_triangle(c: &[[f64; 3]; 3], p: &[f64; 3], k: usize, u: usize, v: usize) -> bool {
    if c.iter().all(|x| x[k] > p[k]) {
        return false;
    }
    let c3 = c.map(|x| Coord3D {
        x: x[0],
        y: x[1],
        z: x[2],
    });
    let q3 = Coord3D {
        x: p[0],
        y: p[1],
        z: p[2],
    };
    if orient3d(c3[0], c3[1], c3[2], q3) != 0.0 {
        return false;
    }
    for (a, b) in [(k, u), (v, k)] {
        let c2 = c.map(|x| Coord { x: x[a], y: x[b] });
        let s = orient2d(c2[0], c2[1], c2[2]);
        if s != 0.0 {
            let q = Coord { x: p[a], y: p[b] };
            return (0..3).all(|e| {
                let o = orient2d(c2[e], c2[(e + 1) % 3], q);
                o == 0.0 || (o > 0.0) == (s > 0.0)
            });
        }
    }
    false
}

impl fmt::Debug for Surface {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "Surface({:?}, {} triangles, {:016x})",
            self.label,
            self.triangles.len(),
            self.digest
        )
    }
}

impl PartialEq for Surface {
    fn eq(&self, o: &Surface) -> bool {
        self.digest == o.digest && self.vertices == o.vertices && self.triangles == o.triangles
    }
}

/// A set of exact points [m]: a region that holds the nodes placed at them (a mesh set's
/// element centroids).
pub struct PointSet {
    label: String,
    keys: Vec<[u64; 3]>,
    bounds: Aabb,
}

impl PointSet {
    /// The set of `points` [m] (finite), named `label` for messages.
    pub fn new(label: &str, points: &[[f64; 3]]) -> Result<PointSet> {
        if points.is_empty() {
            return Err(CoreError::BadGeometry {
                what: format!("set `{label}`"),
                why: "it holds no elements".into(),
            });
        }
        let mut bounds = Aabb {
            min: Vec3::repeat(f64::INFINITY),
            max: Vec3::repeat(f64::NEG_INFINITY),
        };
        for p in points {
            let p = Vec3::from(*p);
            bounds.min = bounds.min.inf(&p);
            bounds.max = bounds.max.sup(&p);
        }
        let mut keys: Vec<[u64; 3]> = points.iter().map(key).collect();
        keys.sort_unstable();
        keys.dedup();
        Ok(PointSet {
            label: label.to_owned(),
            keys,
            bounds,
        })
    }

    /// Whether `p` is one of the points, bit for bit.
    pub fn contains(&self, p: &Vec3) -> bool {
        self.keys.binary_search(&key(&[p.x, p.y, p.z])).is_ok()
    }

    /// The box around the points [m].
    pub fn bounds(&self) -> Aabb {
        self.bounds
    }

    /// How many points.
    pub fn len(&self) -> usize {
        self.keys.len()
    }

    /// Whether it holds no point (never: [`PointSet::new`] refuses an empty set).
    pub fn is_empty(&self) -> bool {
        self.keys.is_empty()
    }
}

fn key(p: &[f64; 3]) -> [u64; 3] {
    p.map(|x| (x + 0.0).to_bits())
}

impl fmt::Debug for PointSet {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let mut h = Fnv::default();
        self.keys.iter().flatten().for_each(|&k| h.add(k));
        write!(
            f,
            "PointSet({:?}, {} points, {:016x})",
            self.label,
            self.keys.len(),
            h.0
        )
    }
}

impl PartialEq for PointSet {
    fn eq(&self, o: &PointSet) -> bool {
        self.keys == o.keys
    }
}

/// FNV-1a over 64-bit words.
struct Fnv(u64);

impl Default for Fnv {
    fn default() -> Self {
        Fnv(0xcbf29ce484222325)
    }
}

impl Fnv {
    fn add(&mut self, x: u64) {
        for b in x.to_le_bytes() {
            self.0 ^= b as u64;
            self.0 = self.0.wrapping_mul(0x100000001b3);
        }
    }
}

/// The triangles whose shadow on the plane across `axis` covers each cell of a grid.
struct RayGrid {
    axis: usize,
    origin: [f64; 2],
    inv_cell: [f64; 2],
    cells: [usize; 2],
    /// CSR: cell c holds `items[start[c]..start[c + 1]]`.
    start: Vec<u32>,
    items: Vec<u32>,
}

impl RayGrid {
    fn new(axis: usize, vertices: &[[f64; 3]], tris: &[[u32; 3]], b: &Aabb) -> RayGrid {
        let (u, v) = ((axis + 1) % 3, (axis + 2) % 3);
        let ext = [b.max[u] - b.min[u], b.max[v] - b.min[v]];
        // About two triangles' shadows a cell, at most 2048 cells a side.
        let target = (tris.len() as f64 / 2.0).max(1.0);
        let aspect = (ext[0].max(f64::MIN_POSITIVE) / ext[1].max(f64::MIN_POSITIVE)).sqrt();
        let n0 = ((target.sqrt() * aspect).round() as usize).clamp(1, 2048);
        let n1 = ((target / n0 as f64).round() as usize).clamp(1, 2048);
        let cells = [n0, n1];
        let inv_cell = [0, 1].map(|a| {
            if ext[a] > 0.0 {
                cells[a] as f64 / ext[a]
            } else {
                0.0
            }
        });
        let mut g = RayGrid {
            axis,
            origin: [b.min[u], b.min[v]],
            inv_cell,
            cells,
            start: vec![0; n0 * n1 + 1],
            items: Vec::new(),
        };
        let span = |t: &[u32; 3]| {
            let c = t.map(|i| vertices[i as usize]);
            let lo = [u, v].map(|a| c.iter().map(|x| x[a]).fold(f64::INFINITY, f64::min));
            let hi = [u, v].map(|a| c.iter().map(|x| x[a]).fold(f64::NEG_INFINITY, f64::max));
            (
                g.index(0, lo[0]),
                g.index(1, lo[1]),
                g.index(0, hi[0]),
                g.index(1, hi[1]),
            )
        };
        let spans: Vec<_> = tris.iter().map(span).collect();
        for &(i0, j0, i1, j1) in &spans {
            for j in j0..=j1 {
                for i in i0..=i1 {
                    g.start[j * n0 + i + 1] += 1;
                }
            }
        }
        for c in 0..n0 * n1 {
            g.start[c + 1] += g.start[c];
        }
        let mut fill: Vec<u32> = g.start[..n0 * n1].to_vec();
        g.items = vec![0; g.start[n0 * n1] as usize];
        for (t, &(i0, j0, i1, j1)) in spans.iter().enumerate() {
            for j in j0..=j1 {
                for i in i0..=i1 {
                    let c = j * n0 + i;
                    g.items[fill[c] as usize] = t as u32;
                    fill[c] += 1;
                }
            }
        }
        g
    }

    /// The cell index along grid axis `a` of coordinate `x`, clamped to the grid.
    fn index(&self, a: usize, x: f64) -> usize {
        (((x - self.origin[a]) * self.inv_cell[a]).max(0.0) as usize).min(self.cells[a] - 1)
    }

    /// The cell of a point, or `None` outside the grid.
    fn cell(&self, x: f64, y: f64) -> Option<usize> {
        let (fx, fy) = (
            (x - self.origin[0]) * self.inv_cell[0],
            (y - self.origin[1]) * self.inv_cell[1],
        );
        if fx < 0.0 || fy < 0.0 {
            return None;
        }
        Some(self.index(1, y) * self.cells[0] + self.index(0, x))
    }

    fn triangles(&self, cell: usize) -> &[u32] {
        &self.items[self.start[cell] as usize..self.start[cell + 1] as usize]
    }
}

/// What the edge analysis found, after turning triangles to agree with their neighbours.
struct Topology {
    flipped: usize,
    non_manifold: usize,
    holes: Vec<Hole>,
}

/// Pairs up the triangles' edges, turns each connected piece to the orientation most of
/// its triangles have, and collects the edges only one triangle has into holes.
fn topology(vertices: &[[f64; 3]], tris: &mut [[u32; 3]]) -> Topology {
    // Every edge as (low corner, high corner, triangle, whether it runs low → high).
    let mut edges: Vec<(u32, u32, u32, bool)> = Vec::with_capacity(3 * tris.len());
    for (t, c) in tris.iter().enumerate() {
        for e in 0..3 {
            let (a, b) = (c[e], c[(e + 1) % 3]);
            edges.push((a.min(b), a.max(b), t as u32, a < b));
        }
    }
    edges.par_sort_unstable();
    // Neighbours across manifold edges: (other triangle, whether they agree as they are).
    let mut start = vec![0u32; tris.len() + 1];
    let mut pairs = Vec::new();
    let mut boundary = Vec::new();
    let mut non_manifold = 0;
    let mut i = 0;
    while i < edges.len() {
        let mut j = i + 1;
        while j < edges.len() && edges[j].0 == edges[i].0 && edges[j].1 == edges[i].1 {
            j += 1;
        }
        match j - i {
            1 => boundary.push((edges[i].0, edges[i].1)),
            2 => {
                let (x, y) = (edges[i], edges[i + 1]);
                let agree = x.3 != y.3;
                pairs.push((x.2, y.2, agree));
                pairs.push((y.2, x.2, agree));
            }
            _ => non_manifold += 1,
        }
        i = j;
    }
    pairs.par_sort_unstable();
    for &(a, _, _) in &pairs {
        start[a as usize + 1] += 1;
    }
    for t in 0..tris.len() {
        start[t + 1] += start[t];
    }
    // Breadth-first over each piece: flip[t] says t must turn to agree with the first.
    let mut flip = vec![false; tris.len()];
    let mut seen = vec![false; tris.len()];
    let mut queue = Vec::new();
    let mut flipped = 0;
    for first in 0..tris.len() {
        if seen[first] {
            continue;
        }
        seen[first] = true;
        queue.clear();
        queue.push(first as u32);
        let mut head = 0;
        while head < queue.len() {
            let t = queue[head] as usize;
            head += 1;
            for &(_, n, agree) in &pairs[start[t] as usize..start[t + 1] as usize] {
                if !seen[n as usize] {
                    seen[n as usize] = true;
                    flip[n as usize] = flip[t] == agree;
                    queue.push(n);
                }
            }
        }
        // Keep the orientation most of the piece has.
        let turned = queue.iter().filter(|&&t| flip[t as usize]).count();
        let majority_turned = 2 * turned > queue.len();
        for &t in &queue {
            if flip[t as usize] != majority_turned {
                tris[t as usize].swap(1, 2);
                flipped += 1;
            }
        }
    }
    Topology {
        flipped,
        non_manifold,
        holes: holes(vertices, &boundary),
    }
}

/// Groups the edges only one triangle has into connected loops.
fn holes(vertices: &[[f64; 3]], boundary: &[(u32, u32)]) -> Vec<Hole> {
    let mut parent: rustc_hash::FxHashMap<u32, u32> = Default::default();
    fn find(p: &mut rustc_hash::FxHashMap<u32, u32>, x: u32) -> u32 {
        let mut r = x;
        while let Some(&q) = p.get(&r) {
            if q == r {
                break;
            }
            r = q;
        }
        p.insert(x, r);
        r
    }
    for &(a, b) in boundary {
        parent.entry(a).or_insert(a);
        parent.entry(b).or_insert(b);
        let (ra, rb) = (find(&mut parent, a), find(&mut parent, b));
        if ra != rb {
            parent.insert(ra.max(rb), ra.min(rb));
        }
    }
    let mut groups: std::collections::BTreeMap<u32, (usize, Vec<u32>)> = Default::default();
    for &(a, b) in boundary {
        let r = find(&mut parent, a);
        let g = groups.entry(r).or_default();
        g.0 += 1;
        g.1.extend([a, b]);
    }
    groups
        .into_values()
        .map(|(edges, mut vs)| {
            vs.sort_unstable();
            vs.dedup();
            let mut lo = [f64::INFINITY; 3];
            let mut hi = [f64::NEG_INFINITY; 3];
            let mut sum = [0.0; 3];
            for &v in &vs {
                for k in 0..3 {
                    let x = vertices[v as usize][k];
                    lo[k] = lo[k].min(x);
                    hi[k] = hi[k].max(x);
                    sum[k] += x;
                }
            }
            Hole {
                edges,
                centre: sum.map(|s| s / vs.len() as f64),
                size: (0..3).map(|k| hi[k] - lo[k]).fold(0.0, f64::max),
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The unit cube's twelve triangles, outward.
    fn cube() -> (Vec<[f64; 3]>, Vec<[u32; 3]>) {
        let v: Vec<[f64; 3]> = (0..8)
            .map(|i| [(i & 1) as f64, ((i >> 1) & 1) as f64, ((i >> 2) & 1) as f64])
            .collect();
        let quads = [
            [0, 2, 3, 1], // z = 0, facing −z
            [4, 5, 7, 6], // z = 1
            [0, 1, 5, 4], // y = 0
            [2, 6, 7, 3], // y = 1
            [0, 4, 6, 2], // x = 0
            [1, 3, 7, 5], // x = 1
        ];
        let t = quads
            .iter()
            .flat_map(|q| [[q[0], q[1], q[2]], [q[0], q[2], q[3]]])
            .collect();
        (v, t)
    }

    #[test]
    fn a_cube_holds_its_inside_exactly_even_on_its_diagonals() {
        let (v, t) = cube();
        let s = Surface::new("cube", &v, &t).unwrap();
        let r = s.report();
        assert!(r.holes.is_empty() && r.flipped == 0 && r.non_manifold_edges == 0);
        assert!((r.volume - 1.0).abs() < 1e-15 && (r.area - 6.0).abs() < 1e-15);
        // Rays through the faces' diagonals and through edges and corners count once.
        for p in [
            [0.5, 0.5, 0.5],
            [0.5, 0.25, 0.25],
            [0.1, 0.0, 0.5],
            [0.5, 1.0, 1.0],
        ] {
            assert!(s.contains(&Vec3::from(p)), "{p:?}");
        }
        for p in [
            [1.5, 0.5, 0.5],
            [-0.5, 0.5, 0.5],
            [0.5, 0.5, 1.0 + 1e-12],
            [2.0, 2.0, 2.0],
        ] {
            assert!(!s.contains(&Vec3::from(p)), "{p:?}");
        }
        // Every lattice point of a 10 × 10 × 10 grid on the diagonal planes.
        let n = (0..=10)
            .flat_map(|i| (0..=10).flat_map(move |j| (0..=10).map(move |k| (i, j, k))))
            .filter(|&(i, j, k)| {
                s.contains(&Vec3::new(
                    i as f64 / 10.0,
                    j as f64 / 10.0,
                    k as f64 / 10.0,
                ))
            })
            .count();
        assert_eq!(n, 11 * 11 * 11);
    }

    #[test]
    fn flipped_and_inverted_triangles_are_turned_and_holes_found() {
        let (v, mut t) = cube();
        t[3].swap(0, 1);
        let s = Surface::new("cube", &v, &t).unwrap();
        assert_eq!(s.report().flipped, 1);
        assert!((s.report().volume - 1.0).abs() < 1e-15);
        let inverted: Vec<[u32; 3]> = cube().1.iter().map(|t| [t[0], t[2], t[1]]).collect();
        let s = Surface::new("cube", &v, &inverted).unwrap();
        assert_eq!(s.report().flipped, 12);
        assert!(s.contains(&Vec3::new(0.3, 0.6, 0.2)));
        // Drop one triangle of the top face: a hole of three edges, one unit across.
        let mut open = cube().1;
        open.remove(2);
        let s = Surface::new("open", &v, &open).unwrap();
        let h = &s.report().holes;
        assert_eq!(h.len(), 1);
        assert_eq!((h[0].edges, h[0].size), (3, 1.0));
        assert_eq!(h[0].centre[2], 1.0);
        // Three rays vote: a point under the hole is still inside.
        assert!(s.contains(&Vec3::new(0.7, 0.4, 0.5)));
        assert!(!s.contains(&Vec3::new(0.7, 0.4, 1.5)));
    }

    #[test]
    fn nested_shells_make_a_hollow_solid() {
        let (v, t) = cube();
        let mut all_v = v.clone();
        let mut all_t = t.clone();
        // An inner cube, 0.25 to 0.75, facing inward (into the void).
        all_v.extend(v.iter().map(|p| p.map(|x| 0.25 + 0.5 * x)));
        all_t.extend(t.iter().map(|t| [t[0] + 8, t[2] + 8, t[1] + 8]));
        let s = Surface::new("hollow", &all_v, &all_t).unwrap();
        assert!((s.report().volume - (1.0 - 0.125)).abs() < 1e-15);
        assert!(!s.contains(&Vec3::new(0.5, 0.5, 0.5)));
        assert!(s.contains(&Vec3::new(0.1, 0.5, 0.5)));
    }

    #[test]
    fn a_point_set_holds_its_points_bit_for_bit() {
        let s = PointSet::new("clamp", &[[0.0, 1.0, 2.0], [-0.0, 3.0, 1e-3]]).unwrap();
        assert!(s.contains(&Vec3::new(0.0, 3.0, 1e-3)));
        assert!(!s.contains(&Vec3::new(0.0, 3.0, f64::from_bits(1e-3f64.to_bits() + 1))));
        assert_eq!(s.len(), 2);
    }
}
