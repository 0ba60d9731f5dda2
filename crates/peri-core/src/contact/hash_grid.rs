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

/// Points bucketed by the hash of their cell.
#[derive(Debug, Clone, Default)]
pub(crate) struct HashGrid {
    inv_cell: f64,
    mask: usize,
    bucket_start: Vec<u32>,
    items: Vec<u32>,
    bucket_of: Vec<u32>,
}

/// The integer cell of `p` at `inv_cell` [1/m].
#[inline]
fn cell(p: [f64; 3], inv_cell: f64) -> [i64; 3] {
    p.map(|x| (x * inv_cell).floor() as i64)
}

#[inline]
fn hash(c: [i64; 3], mask: usize) -> usize {
    let h = (c[0] as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15)
        ^ (c[1] as u64).wrapping_mul(0xC2B2_AE3D_27D4_EB4F)
        ^ (c[2] as u64).wrapping_mul(0x1656_67B1_9E37_79F9);
    (h ^ (h >> 29)) as usize & mask
}

impl HashGrid {
    /// Buckets `n` points; `radius` [m] is the largest query radius to come.
    pub fn rebuild(&mut self, n: usize, point: impl Fn(usize) -> [f64; 3], radius: f64) {
        // A cell a hair wider than the radius: a point within the radius is then in one of
        // the 27 cells around, whatever the round-off of the cell coordinates.
        self.inv_cell = 1.0 / (radius.max(f64::MIN_POSITIVE) * (1.0 + 1e-6));
        let buckets = (2 * n.max(1)).next_power_of_two();
        self.mask = buckets - 1;
        self.bucket_start.clear();
        self.bucket_start.resize(buckets + 1, 0);
        self.bucket_of.clear();
        for i in 0..n {
            let b = hash(cell(point(i), self.inv_cell), self.mask);
            self.bucket_of.push(b as u32);
            self.bucket_start[b + 1] += 1;
        }
        for b in 0..buckets {
            self.bucket_start[b + 1] += self.bucket_start[b];
        }
        self.items.clear();
        self.items.resize(n, 0);
        for (i, &b) in self.bucket_of.iter().enumerate() {
            let slot = &mut self.bucket_start[b as usize];
            self.items[*slot as usize] = i as u32;
            *slot += 1;
        }
        for b in (1..=buckets).rev() {
            self.bucket_start[b] = self.bucket_start[b - 1];
        }
        self.bucket_start[0] = 0;
    }

    /// Calls `f(j)` once for every point j in the buckets of the 27 cells around `p`: a
    /// superset of the points within the rebuild's radius of `p`.
    #[inline]
    pub fn for_each_near(&self, p: [f64; 3], mut f: impl FnMut(u32)) {
        let c = cell(p, self.inv_cell);
        let mut seen = [usize::MAX; 27];
        let mut k = 0;
        for dz in -1..=1 {
            for dy in -1..=1 {
                for dx in -1..=1 {
                    let b = hash([c[0] + dx, c[1] + dy, c[2] + dz], self.mask);
                    if seen[..k].contains(&b) {
                        continue;
                    }
                    seen[k] = b;
                    k += 1;
                    let (a, e) = (self.bucket_start[b], self.bucket_start[b + 1]);
                    for &j in &self.items[a as usize..e as usize] {
                        f(j);
                    }
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn finds_every_neighbour_once_in_a_spread_cloud() {
        // Most points in a small block, some flung far away: debris.
        let mut s = 777u64;
        let mut rnd = || {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            (s >> 11) as f64 / (1u64 << 53) as f64
        };
        let mut pts: Vec<[f64; 3]> = (0..1500).map(|_| [rnd(), rnd(), 0.3 * rnd()]).collect();
        pts.extend((0..60).map(|_| [50.0 * rnd() - 25.0, 40.0 * rnd(), -30.0 * rnd()]));
        let radius = 0.07;
        let mut g = HashGrid::default();
        g.rebuild(pts.len(), |i| pts[i], radius);
        for (i, p) in pts.iter().enumerate() {
            let mut found = Vec::new();
            g.for_each_near(*p, |j| found.push(j as usize));
            let mut sorted = found.clone();
            sorted.sort_unstable();
            sorted.dedup();
            assert_eq!(sorted.len(), found.len(), "point {i}: a candidate twice");
            let near: Vec<usize> = (0..pts.len())
                .filter(|&j| {
                    (0..3).map(|k| (pts[j][k] - p[k]).powi(2)).sum::<f64>() <= radius * radius
                })
                .collect();
            for j in near {
                assert!(sorted.binary_search(&j).is_ok(), "point {i} misses {j}");
            }
        }
    }
}
