//! A hashed cell grid for the contact lists: cells of side the search radius however far
//! the points spread, since only occupied cells cost anything.
//!
//! The dense [`NeighbourGrid`](crate::model::bonds::neighbour_grid::NeighbourGrid) spans
//! the points' bounding box and grows its cells when that box holds too many; once debris
//! flies off, its cells grow eight-fold at a time and every query scans eight times the
//! points. Here a cell (i, j, k) goes to bucket `hash(i, j, k) mod 2^m` with about two
//! buckets a point: a query visits the buckets of the 27 cells around its point, each once,
//! and the caller's own distance test drops what other cells share a bucket with. Within a
//! bucket points keep ascending index order, and the contact lists sort their candidates by
//! global id, so nothing depends on the hashing.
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

/// Points bucketed by the hash of their cell.
#[derive(Debug, Clone, Default)]
pub(crate) struct HashGrid {
    inv_cell: f64,
    mask: usize,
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
    /// A grid with room for `n` points, so that rebuilds of up to as many allocate nothing.
    pub fn with_capacity(n: usize) -> Self {
        Self {
            bucket_start: Vec::with_capacity((2 * n.max(1)).next_power_of_two() + 1),
            items: Vec::with_capacity(n + PAD),
            at: [0; 3].map(|_| Vec::with_capacity(n + PAD)),
            bucket_of: Vec::with_capacity(n),
            ..Self::default()
        }
    }

    /// Buckets `n` points in cells a hair wider than `radius` [m], the usual query radius;
    /// the queries will scan with `isa` (any gives the same points in the same order).
    pub fn rebuild(&mut self, n: usize, point: impl Fn(usize) -> [f64; 3], radius: f64, isa: Isa) {
        self.isa = isa;
        // A cell a hair wider than the radius: a point within the radius is then in one of
        // the 27 cells around, whatever the round-off of the cell coordinates.
        self.inv_cell = 1.0 / (radius.max(f64::MIN_POSITIVE) * (1.0 + 1e-6));
        let buckets = (2 * n.max(1)).next_power_of_two();
        self.mask = buckets - 1;
        self.bucket_of.clear();
        for i in 0..n {
            let b = hash(cell(point(i), self.inv_cell), self.mask);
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
    /// keeps its length for the next query, and `buckets` is the query's scratch. A radius
    /// up to the rebuild's visits the 27 cells around `p`; a wider one, as many layers of
    /// cells as it takes.
    #[inline]
    pub fn near(
        &self,
        p: [f64; 3],
        radius: f64,
        found: &mut Vec<u32>,
        buckets: &mut Vec<usize>,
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
        buckets.clear();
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
                    let b = hash([c[0] + dx, c[1] + dy, c[2] + dz], self.mask);
                    // Cells that share a bucket: the bucket is visited once.
                    if layers > 1 || !buckets.contains(&b) {
                        buckets.push(b);
                    }
                }
            }
        }
        if layers > 1 {
            buckets.sort_unstable();
            buckets.dedup();
        }
        // Room for every point of the buckets, and a vector store past them.
        let most: usize = buckets
            .iter()
            .map(|&b| (self.bucket_start[b + 1] - self.bucket_start[b]) as usize)
            .sum();
        if found.len() < most + PAD {
            found.resize(2 * most + PAD, 0);
        }
        match self.isa {
            // SAFETY: the grid is given the path only where the CPU was found to have it.
            #[cfg(target_arch = "x86_64")]
            Isa::Avx512 => unsafe { self.scan_avx512(buckets, p, radius2, found) },
            _ => self.scan(buckets, p, radius2, found),
        }
    }

    /// Writes the points of `buckets` within `√radius2` of `p` to the start of `found`
    /// (long enough for all of them) and returns how many.
    fn scan(&self, buckets: &[usize], p: [f64; 3], radius2: f64, found: &mut [u32]) -> usize {
        let mut n = 0;
        let [x, y, z] = &self.at;
        for &b in buckets {
            let (a, e) = (
                self.bucket_start[b] as usize,
                self.bucket_start[b + 1] as usize,
            );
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
    /// The CPU must have AVX-512F; `found` must hold every point of `buckets` and [`PAD`]
    /// more.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx512f")]
    unsafe fn scan_avx512(
        &self,
        buckets: &[usize],
        p: [f64; 3],
        radius2: f64,
        found: &mut [u32],
    ) -> usize {
        use std::arch::x86_64::*;
        let q = p.map(|c| _mm512_set1_pd(c));
        let r2 = _mm512_set1_pd(radius2);
        let mut n = 0;
        for &b in buckets {
            let (mut a, e) = (
                self.bucket_start[b] as usize,
                self.bucket_start[b + 1] as usize,
            );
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
    fn finds_every_neighbour_once_in_a_spread_cloud() {
        // Most points in a small block, some flung far away: debris.
        let mut rnd = super::super::uniform(777);
        let mut pts: Vec<[f64; 3]> = (0..1500).map(|_| [rnd(), rnd(), 0.3 * rnd()]).collect();
        pts.extend((0..60).map(|_| [50.0 * rnd() - 25.0, 40.0 * rnd(), -30.0 * rnd()]));
        // And a crushed clump: buckets of more than sixteen points.
        pts.extend((0..50).map(|_| [0.5 + 0.01 * rnd(), 0.5 + 0.01 * rnd(), 0.01 * rnd()]));
        let cell = 0.07;
        let mut g = HashGrid::default();
        let (mut near, mut buckets) = (Vec::new(), Vec::new());
        let mut first_path: Vec<Vec<u32>> = Vec::new();
        for isa in Isa::available() {
            g.rebuild(pts.len(), |i| pts[i], cell, isa);
            // Within a cell, the usual radius, and wider queries that reach two and three
            // layers of cells.
            for (i, p) in pts.iter().enumerate() {
                let radius = [0.03, cell, 0.16, 0.2][i % 4];
                let n = g.near(*p, radius, &mut near, &mut buckets);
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
                        (0..3).map(|k| (pts[j][k] - p[k]).powi(2)).sum::<f64>() <= radius * radius
                    })
                    .collect();
                assert_eq!(sorted, within, "{isa}: point {i}, radius {radius}");
            }
        }
    }
}
