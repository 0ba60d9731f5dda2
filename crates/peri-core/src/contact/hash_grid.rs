//! A cell grid for the contact lists: cells of side the search radius however far the
//! points spread, dense while the points' box of cells is small, hashed once it is not.
//!
//! The dense [`NeighbourGrid`](crate::model::bonds::neighbour_grid::NeighbourGrid) spans
//! the points' bounding box and grows its cells when that box holds too many; once debris
//! flies off, its cells grow eight-fold at a time and every query scans eight times the
//! points. Hashed, a cell (i, j, k) goes to bucket `hash(i, j, k) mod 2^m` with about two
//! buckets a point: a query visits the buckets of the 27 cells around its point, each once,
//! and the caller's own distance test drops what other cells share a bucket with. Within a
//! bucket points keep ascending index order, and the contact lists sort their candidates by
//! global id, so nothing depends on the hashing.
//!
//! While the box around the points holds no more than [`DENSE_CELLS_PER_POINT`] cells a
//! point (a body, and its debris until it flies far), a cell's bucket is its place in the
//! box, x fastest: the three cells of a row along x are then one run of points, so a query
//! scans nine runs, with no hash and no bucket to be told from another. This took a fifth
//! off the fracture bench's list builds.
//!
//! Each bucket keeps its points' coordinates beside their indices, so a query streams
//! through memory instead of gathering the nodes, and it skips the cells around its point
//! that lie wholly beyond the radius (a quarter of the 27 on average). With AVX-512 a
//! bucket's points (six on average at the contact lists' cells) are tested sixteen at a
//! time, in one pass that does not branch on their number (the fracture bench's builds
//! take 4 % less).

use crate::forces::isa::Isa;
use crate::model::bonds::neighbour_grid::bucket_sort;

/// Room past the points' arrays, so that the vector scan's sixteen-point loads stay in
/// them.
const PAD: usize = 16;

/// How many cells a point the box of the points may hold for the grid to be dense.
const DENSE_CELLS_PER_POINT: usize = 16;

/// Points bucketed by cell: by the cell's place in the points' box where that box is small
/// enough, else by the hash of the cell.
#[derive(Debug, Clone, Default)]
pub(crate) struct HashGrid {
    inv_cell: f64,
    mask: usize,
    /// Where dense: the box's lowest cell and its extent [cells] along each axis.
    dense: Option<([i64; 3], [i64; 3])>,
    bucket_start: Vec<u32>,
    /// The points, bucket after bucket, and [`PAD`] zeros.
    items: Vec<u32>,
    /// The coordinates x, y, z of `items` [m], in the same order (and [`PAD`] zeros).
    at: [Vec<f64>; 3],
    bucket_of: Vec<u32>,
    /// The scan the queries run.
    isa: Isa,
}

/// The integer cell of `p` at `inv_cell` [1/m].
#[inline]
fn cell(p: [f64; 3], inv_cell: f64) -> [i64; 3] {
    // Clamped to ±2⁵² cells (past which f64 tells no cells apart), so that a neighbour's
    // coordinate c ± 1 never overflows, however far a node has flown.
    const LIMIT: f64 = 4_503_599_627_370_496.0;
    p.map(|x| (x * inv_cell).floor().clamp(-LIMIT, LIMIT) as i64)
}

#[inline]
fn hash(c: [i64; 3], mask: usize) -> usize {
    let h = (c[0] as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15)
        ^ (c[1] as u64).wrapping_mul(0xC2B2_AE3D_27D4_EB4F)
        ^ (c[2] as u64).wrapping_mul(0x1656_67B1_9E37_79F9);
    (h ^ (h >> 29)) as usize & mask
}

impl HashGrid {
    /// A grid with room for `n` points, so that rebuilds of up to as many allocate nothing
    /// (the buckets' starts take room for [`DENSE_CELLS_PER_POINT`] cells a point, 64 bytes,
    /// of which a build touches only what its box needs).
    pub fn with_capacity(n: usize) -> Self {
        let buckets = (2 * n.max(1))
            .next_power_of_two()
            .max(DENSE_CELLS_PER_POINT * n);
        Self {
            bucket_start: Vec::with_capacity(buckets + 1),
            items: Vec::with_capacity(n + PAD),
            at: [0; 3].map(|_| Vec::with_capacity(n + PAD)),
            bucket_of: Vec::with_capacity(n),
            ..Self::default()
        }
    }

    /// The bucket of cell `c`: its place in the box where the grid is dense (`c` in the
    /// box), else its hash.
    #[inline]
    fn bucket(&self, c: [i64; 3]) -> usize {
        match self.dense {
            Some((lo, n)) => {
                ((c[0] - lo[0]) + n[0] * ((c[1] - lo[1]) + n[1] * (c[2] - lo[2]))) as usize
            }
            None => hash(c, self.mask),
        }
    }

    /// Buckets `n` points in cells a hair wider than `radius` [m], the usual query radius;
    /// the queries will scan with `isa` (any gives the same points in the same order).
    pub fn rebuild(&mut self, n: usize, point: impl Fn(usize) -> [f64; 3], radius: f64, isa: Isa) {
        self.isa = isa;
        // A cell a hair wider than the radius: a point within the radius is then in one of
        // the 27 cells around, whatever the round-off of the cell coordinates.
        self.inv_cell = 1.0 / (radius.max(f64::MIN_POSITIVE) * (1.0 + 1e-6));
        let (mut lo, mut hi) = ([i64::MAX; 3], [i64::MIN; 3]);
        for i in 0..n {
            let c = cell(point(i), self.inv_cell);
            for a in 0..3 {
                (lo[a], hi[a]) = (lo[a].min(c[a]), hi[a].max(c[a]));
            }
        }
        // The box's cells, if not too many (saturating: debris may have flown far apart).
        let extent = [0, 1, 2].map(|a| hi[a].saturating_sub(lo[a]).saturating_add(1).max(1));
        let cells = extent
            .iter()
            .try_fold(1i64, |p, &e| p.checked_mul(e))
            .filter(|&c| c as u64 <= (DENSE_CELLS_PER_POINT * n) as u64 && n > 0);
        let buckets = match cells {
            Some(c) => {
                self.dense = Some((lo, extent));
                c as usize
            }
            None => {
                self.dense = None;
                (2 * n.max(1)).next_power_of_two()
            }
        };
        self.mask = buckets - 1;
        self.bucket_of.clear();
        for i in 0..n {
            let b = self.bucket(cell(point(i), self.inv_cell));
            self.bucket_of.push(b as u32);
        }
        self.items.clear();
        self.items.resize(n + PAD, 0);
        for a in &mut self.at {
            a.clear();
            a.resize(n + PAD, 0.0);
        }
        let (items, at) = (&mut self.items, &mut self.at);
        let entries = self.bucket_of.iter().enumerate();
        let entries = entries.map(|(i, &b)| (b as usize, i));
        bucket_sort(&mut self.bucket_start, buckets, entries, |k, i| {
            let q = point(i);
            items[k] = i as u32;
            for c in 0..3 {
                at[c][k] = q[c];
            }
        });
    }

    /// Puts every point j within `radius` [m] of `p` at the start of `found`, bucket by
    /// bucket (so in no useful order), and returns how many; `found` grows as needed and
    /// keeps its length for the next query, and `spans` is the query's scratch (the runs of
    /// points it scans, as ranges of places). A radius up to the rebuild's visits the 27
    /// cells around `p`; a wider one, as many layers of cells as it takes.
    #[inline]
    pub fn near(
        &self,
        p: [f64; 3],
        radius: f64,
        found: &mut Vec<u32>,
        spans: &mut Vec<[usize; 2]>,
    ) -> usize {
        let c = cell(p, self.inv_cell);
        let side = 1.0 / self.inv_cell;
        let layers = ((radius * self.inv_cell).ceil() as i64).max(1);
        let radius2 = radius * radius;
        // How far p is from the cell `d` cells over along axis `a`, less a margin for the
        // round-off of the cell coordinates: a cell whose box is farther than the radius
        // holds no point within it.
        let slack = 1e-9 * side;
        let gap = |a: usize, d: i64| -> f64 {
            let g = match d.signum() {
                -1 => p[a] - (c[a] + d + 1) as f64 * side,
                1 => (c[a] + d) as f64 * side - p[a],
                _ => return 0.0,
            };
            (g - slack).max(0.0).powi(2)
        };
        spans.clear();
        match self.dense {
            Some((lo, n)) => {
                // The rows of cells along x, each one run of points: no hash, no bucket
                // seen twice.
                let within = |a: usize, k: i64| k >= lo[a] && k < lo[a] + n[a];
                for dz in -layers..=layers {
                    let gz = gap(2, dz);
                    if gz > radius2 || !within(2, c[2] + dz) {
                        continue;
                    }
                    for dy in -layers..=layers {
                        let gyz = gz + gap(1, dy);
                        if gyz > radius2 || !within(1, c[1] + dy) {
                            continue;
                        }
                        let (mut x0, mut x1) = (-layers, layers);
                        while x0 <= x1 && (gyz + gap(0, x0) > radius2 || !within(0, c[0] + x0)) {
                            x0 += 1;
                        }
                        while x1 >= x0 && (gyz + gap(0, x1) > radius2 || !within(0, c[0] + x1)) {
                            x1 -= 1;
                        }
                        if x0 <= x1 {
                            let row = self.bucket([c[0] + x0, c[1] + dy, c[2] + dz]);
                            let (a, e) = (
                                self.bucket_start[row] as usize,
                                self.bucket_start[row + (x1 - x0) as usize + 1] as usize,
                            );
                            if a < e {
                                spans.push([a, e]);
                            }
                        }
                    }
                }
            }
            None => {
                for dz in -layers..=layers {
                    let gz = gap(2, dz);
                    if gz > radius2 {
                        continue;
                    }
                    for dy in -layers..=layers {
                        let gyz = gz + gap(1, dy);
                        if gyz > radius2 {
                            continue;
                        }
                        for dx in -layers..=layers {
                            if gyz + gap(0, dx) > radius2 {
                                continue;
                            }
                            let b = self.bucket([c[0] + dx, c[1] + dy, c[2] + dz]);
                            let span = [
                                self.bucket_start[b] as usize,
                                self.bucket_start[b + 1] as usize,
                            ];
                            // Cells that share a bucket: the bucket is visited once (its
                            // points' run tells it, if it has any).
                            if span[0] < span[1] && (layers > 1 || !spans.contains(&span)) {
                                spans.push(span);
                            }
                        }
                    }
                }
                if layers > 1 {
                    spans.sort_unstable();
                    spans.dedup();
                }
            }
        }
        // Room for every point of the runs, and a vector store past them.
        let most: usize = spans.iter().map(|s| s[1] - s[0]).sum();
        if found.len() < most + PAD {
            found.resize(2 * most + PAD, 0);
        }
        match self.isa {
            // SAFETY: the grid is given the path only where the CPU was found to have it.
            #[cfg(target_arch = "x86_64")]
            Isa::Avx512 => unsafe { self.scan_avx512(spans, p, radius2, found) },
            _ => self.scan(spans, p, radius2, found),
        }
    }

    /// Writes the points of the runs `spans` within `√radius2` of `p` to the start of `found`
    /// (long enough for all of them) and returns how many.
    fn scan(&self, spans: &[[usize; 2]], p: [f64; 3], radius2: f64, found: &mut [u32]) -> usize {
        let mut n = 0;
        let [x, y, z] = &self.at;
        for &[a, e] in spans {
            // Branch-free: every point is written, and the count moves on for those
            // within the radius (a test that fails five times in six would defeat the
            // branch predictor).
            for k in a..e {
                let d = [x[k] - p[0], y[k] - p[1], z[k] - p[2]];
                found[n] = self.items[k];
                n += usize::from(d[0] * d[0] + d[1] * d[1] + d[2] * d[2] <= radius2);
            }
        }
        n
    }

    /// [`Self::scan`] sixteen points at a time: the same IEEE operations on each, the
    /// points within the radius packed in order.
    ///
    /// # Safety
    /// The CPU must have AVX-512F; `found` must hold every point of `spans` and [`PAD`]
    /// more.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx512f")]
    unsafe fn scan_avx512(
        &self,
        spans: &[[usize; 2]],
        p: [f64; 3],
        radius2: f64,
        found: &mut [u32],
    ) -> usize {
        use std::arch::x86_64::*;
        let q = p.map(|c| _mm512_set1_pd(c));
        let r2 = _mm512_set1_pd(radius2);
        let mut n = 0;
        for &[mut a, e] in spans {
            while a < e {
                let lanes = (e - a).min(16);
                // SAFETY: the arrays hold PAD past their last point, so sixteen loads
                // from a < e stay inside; `found` holds n + PAD where n counts the points
                // found so far, at most those scanned.
                unsafe {
                    let within = |h: usize| {
                        let d = [0, 1, 2].map(|c| {
                            let v = _mm512_loadu_pd(self.at[c].as_ptr().add(a + 8 * h));
                            _mm512_sub_pd(v, q[c])
                        });
                        let rr = _mm512_add_pd(
                            _mm512_add_pd(_mm512_mul_pd(d[0], d[0]), _mm512_mul_pd(d[1], d[1])),
                            _mm512_mul_pd(d[2], d[2]),
                        );
                        _mm512_cmp_pd_mask::<_CMP_LE_OQ>(rr, r2) as u16
                    };
                    let keep = (within(0) | (within(1) << 8)) & ((1u32 << lanes) - 1) as u16;
                    let items = _mm512_loadu_si512(self.items.as_ptr().add(a) as *const _);
                    let packed = _mm512_maskz_compress_epi32(keep, items);
                    _mm512_storeu_si512(found.as_mut_ptr().add(n) as *mut _, packed);
                    n += keep.count_ones() as usize;
                }
                a += 16;
            }
        }
        n
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn finds_every_neighbour_once_in_a_spread_cloud_and_a_compact_one() {
        // Most points in a small block, some flung far away: debris, whose box of cells
        // is too large for a dense grid. Then the block alone (and its clump), dense.
        let mut rnd = super::super::uniform(777);
        let mut block: Vec<[f64; 3]> = (0..1500).map(|_| [rnd(), rnd(), 0.3 * rnd()]).collect();
        // A crushed clump: runs of more than sixteen points.
        block.extend((0..50).map(|_| [0.5 + 0.01 * rnd(), 0.5 + 0.01 * rnd(), 0.01 * rnd()]));
        let mut spread = block.clone();
        spread.extend((0..60).map(|_| [50.0 * rnd() - 25.0, 40.0 * rnd(), -30.0 * rnd()]));
        let cell = 0.07;
        let mut g = HashGrid::default();
        let (mut near, mut spans) = (Vec::new(), Vec::new());
        for (pts, dense) in [(&spread, false), (&block, true)] {
            let mut first_path: Vec<Vec<u32>> = Vec::new();
            for isa in Isa::available() {
                g.rebuild(pts.len(), |i| pts[i], cell, isa);
                assert_eq!(g.dense.is_some(), dense);
                // Within a cell, the usual radius, and wider queries that reach two and
                // three layers of cells; and points off the grid's box.
                for (i, p) in pts.iter().enumerate() {
                    let radius = [0.03, cell, 0.16, 0.2][i % 4];
                    let p = match i % 7 {
                        0 => [p[0] - 0.1, p[1] + 0.05, p[2] - 0.2],
                        _ => *p,
                    };
                    let n = g.near(p, radius, &mut near, &mut spans);
                    // Every path finds the same points in the same order.
                    match first_path.get(i) {
                        Some(f) => assert_eq!(&near[..n], &f[..], "{isa}, point {i}"),
                        None => first_path.push(near[..n].to_vec()),
                    }
                    let found: Vec<usize> = near[..n].iter().map(|&j| j as usize).collect();
                    let mut sorted = found.clone();
                    sorted.sort_unstable();
                    sorted.dedup();
                    assert_eq!(sorted.len(), found.len(), "point {i}: a candidate twice");
                    let within: Vec<usize> = (0..pts.len())
                        .filter(|&j| {
                            let d2 = (0..3).map(|k| (pts[j][k] - p[k]).powi(2)).sum::<f64>();
                            d2 <= radius * radius
                        })
                        .collect();
                    assert_eq!(sorted, within, "{isa}: point {i}, radius {radius}");
                }
            }
        }
    }
}
