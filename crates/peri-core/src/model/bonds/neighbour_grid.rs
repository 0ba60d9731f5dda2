//! A uniform cell grid for finding all points within a radius.
//!
//! Cells are cubes of side ≥ the search radius, so the neighbours of a point lie in its
//! own cell and the 26 around it. Points are bucketed by a counting sort into CSR form
//! (`cell_start`, `items`); within a cell they keep ascending index order, so every
//! query visits candidates in an order that depends only on the points, never on threads.
//! The buffers are kept between rebuilds, so rebuilding in the current configuration
//! (short-range contact) allocates nothing once they have grown.
//!
//! A query visits every cell that comes within the radius plus a small slack, so that a
//! point at exactly the radius is never pruned by the round-off of cell bounds: callers
//! filter by their own distance test, and two points then find each other from both ends.

/// Sorts entries into `buckets` buckets in CSR form: each of `entries` (bucket, value),
/// in the order given, is handed to `place(slot, value)` at its place, bucket after
/// bucket, and `start` ends with each bucket's first slot and one past the last (so
/// `buckets + 1` entries). `entries` is walked twice: once to count, once to place.
pub(crate) fn bucket_sort<V>(
    start: &mut Vec<u32>,
    buckets: usize,
    entries: impl Iterator<Item = (usize, V)> + Clone,
    mut place: impl FnMut(usize, V),
) {
    start.clear();
    start.resize(buckets + 1, 0);
    for (b, _) in entries.clone() {
        start[b + 1] += 1;
    }
    for b in 0..buckets {
        start[b + 1] += start[b];
    }
    // Each bucket's start moves on as it fills, up to the next one's; then they are moved
    // back.
    for (b, v) in entries {
        place(start[b] as usize, v);
        start[b] += 1;
    }
    for b in (1..=buckets).rev() {
        start[b] = start[b - 1];
    }
    start[0] = 0;
}

/// Points bucketed into cubic cells.
#[derive(Debug, Clone, Default)]
pub struct NeighbourGrid {
    origin: [f64; 3],
    inv_cell: f64,
    dims: [usize; 3],
    /// Added to every query radius [m]: far above the round-off of cell coordinates.
    slack: f64,
    cell_start: Vec<u32>,
    items: Vec<u32>,
    cell_of: Vec<u32>,
}

/// At most this many cells per point: a sparse cloud gets larger cells, not a huge grid.
const MAX_CELLS_PER_POINT: usize = 8;

impl NeighbourGrid {
    /// A grid over `points` with cells of side at least `radius` [m].
    pub fn new(points: &[[f64; 3]], radius: f64) -> Self {
        let mut g = Self::default();
        g.rebuild(points.len(), |i| points[i], radius);
        g
    }

    /// An empty grid whose buffers already hold `n` points and the most cells `n` points
    /// can use, so rebuilding it for up to `n` points never allocates.
    pub fn with_capacity(n: usize) -> Self {
        Self {
            cell_start: Vec::with_capacity(MAX_CELLS_PER_POINT * n.max(1) + 65),
            items: Vec::with_capacity(n),
            cell_of: Vec::with_capacity(n),
            ..Self::default()
        }
    }

    /// Re-buckets `n` points given by `point(i)`, reusing the buffers.
    pub fn rebuild(&mut self, n: usize, point: impl Fn(usize) -> [f64; 3], radius: f64) {
        let mut lo = [f64::INFINITY; 3];
        let mut hi = [f64::NEG_INFINITY; 3];
        for i in 0..n {
            let p = point(i);
            for k in 0..3 {
                lo[k] = lo[k].min(p[k]);
                hi[k] = hi[k].max(p[k]);
            }
        }
        if n == 0 {
            lo = [0.0; 3];
            hi = [0.0; 3];
        }
        let mut cell = radius.max(f64::MIN_POSITIVE);
        let dims = |cell: f64| {
            let mut d = [1usize; 3];
            for k in 0..3 {
                d[k] = (((hi[k] - lo[k]) / cell).floor() as usize).saturating_add(1);
            }
            d
        };
        let mut d = dims(cell);
        while d.iter().product::<usize>() > MAX_CELLS_PER_POINT * n.max(1) + 64 {
            cell *= 2.0;
            d = dims(cell);
        }
        self.origin = lo;
        self.inv_cell = 1.0 / cell;
        // Cell coordinates and bounds carry round-off of a few ulps of the coordinates'
        // magnitude; a million times that, and a billionth of a cell, is still far below
        // any spacing.
        let size = (0..3)
            .map(|k| lo[k].abs().max(hi[k].abs()))
            .fold(0.0, f64::max);
        self.slack = 1e-12 * size + 1e-9 * cell;
        self.dims = d;
        let ncell = d[0] * d[1] * d[2];
        self.cell_of.clear();
        for i in 0..n {
            let c = self.cell_index(self.cell_coords(point(i)));
            self.cell_of.push(c as u32);
        }
        self.items.clear();
        self.items.resize(n, 0);
        // Each cell in ascending point order.
        let (items, cells) = (&mut self.items, self.cell_of.iter());
        let entries = cells.enumerate().map(|(i, &c)| (c as usize, i as u32));
        bucket_sort(&mut self.cell_start, ncell, entries, |k, i| items[k] = i);
    }

    fn cell_coords(&self, p: [f64; 3]) -> [usize; 3] {
        let mut c = [0usize; 3];
        for k in 0..3 {
            let f = ((p[k] - self.origin[k]) * self.inv_cell).floor();
            c[k] = (f.max(0.0) as usize).min(self.dims[k] - 1);
        }
        c
    }

    fn cell_index(&self, c: [usize; 3]) -> usize {
        c[0] + self.dims[0] * (c[1] + self.dims[1] * c[2])
    }

    /// Calls `f(j)` for every bucketed point j in the cells that reach within `radius` of
    /// `p` (a superset of the points within `radius`, round-off included), cell by cell in
    /// a fixed order. With cells smaller than the radius this visits fewer candidates than
    /// the 27-cell block.
    #[inline]
    pub fn for_each_in_ball(&self, p: [f64; 3], radius: f64, mut f: impl FnMut(u32)) {
        let cell = 1.0 / self.inv_cell;
        let radius = radius + self.slack;
        let reach = (radius * self.inv_cell).ceil() as usize;
        let c = self.cell_coords(p);
        let lo = |k: usize| c[k].saturating_sub(reach);
        let hi = |k: usize| (c[k] + reach).min(self.dims[k] - 1);
        // Distance from p to the nearest point of cell index `i` along axis k.
        let gap = |k: usize, i: usize| {
            let a = self.origin[k] + i as f64 * cell;
            (a - p[k]).max(p[k] - (a + cell)).max(0.0)
        };
        let r2 = radius * radius;
        for cz in lo(2)..=hi(2) {
            let gz = gap(2, cz);
            for cy in lo(1)..=hi(1) {
                let gy = gap(1, cy);
                if gz * gz + gy * gy > r2 {
                    continue;
                }
                for cx in lo(0)..=hi(0) {
                    let gx = gap(0, cx);
                    if gx * gx + gy * gy + gz * gz > r2 {
                        continue;
                    }
                    let cell = self.cell_index([cx, cy, cz]);
                    let (a, b) = (self.cell_start[cell], self.cell_start[cell + 1]);
                    for &j in &self.items[a as usize..b as usize] {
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
    fn finds_exactly_the_brute_force_neighbours() {
        // A scrambled cloud: deterministic pseudo-random points in a 1 × 0.5 × 0.2 box.
        let mut s = 12345u64;
        let mut rnd = || {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (s >> 11) as f64 / (1u64 << 53) as f64
        };
        let pts: Vec<[f64; 3]> = (0..2000)
            .map(|_| [rnd(), 0.5 * rnd(), 0.2 * rnd()])
            .collect();
        let r = 0.07;
        let g = NeighbourGrid::new(&pts, r);
        let fine = NeighbourGrid::new(&pts, r / 2.5);
        for i in (0..pts.len()).step_by(37) {
            let d2 = |j: usize| (0..3).map(|k| (pts[j][k] - pts[i][k]).powi(2)).sum::<f64>();
            let mut found = Vec::new();
            g.for_each_in_ball(pts[i], r, |j| {
                if d2(j as usize) <= r * r {
                    found.push(j as usize)
                }
            });
            found.sort_unstable();
            let brute: Vec<usize> = (0..pts.len()).filter(|&j| d2(j) <= r * r).collect();
            assert_eq!(found, brute);
            let mut ball = Vec::new();
            fine.for_each_in_ball(pts[i], r, |j| {
                if d2(j as usize) <= r * r {
                    ball.push(j as usize)
                }
            });
            ball.sort_unstable();
            assert_eq!(ball, brute);
        }
    }
}
