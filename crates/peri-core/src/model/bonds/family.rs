//! Bond families in CSR form, stored from both ends.
//!
//! Node i's bonds are `offsets[i]..offsets[i+1]` in the per-bond arrays. Every bond is
//! stored twice, once from each end, so a loop over nodes only gathers: no atomics, and a
//! fixed summation order whatever the thread count. Both ends compute the same stretch bit
//! for bit (the bond vector of one end is the exact negation of the other's), so breakage
//! stays symmetric without communication.
//!
//! Whether a bond exists is decided on the unordered pair alone: both ends evaluate the
//! same expressions on the same operands (the ends taken in the order of the nodes they
//! copy, a periodic image by its source and shift), and the neighbour search returns a
//! superset of each horizon, so a bond is found from both ends or from neither — for any
//! geometry, lattice offset, join, node file or periodic image. [`Search::build`] checks
//! it once more on what it built.
//!
//! Storage per bond end is 12 bytes: neighbour `u32`, inverse reference length `f32`
//! with a one-byte refinement (`i8`, see [`refined`]), weight `u16` and pair `u8`. The weight holds the partial-volume factor β (times the
//! surface correction, when on) in fixed point, and **0 marks a broken bond** — breaking
//! is the irreversible μ of the seed paper folded into the factor the force is scaled by.

use rayon::prelude::*;

use crate::error::{CoreError, Result};
use crate::model::bonds::neighbour_grid::NeighbourGrid;
use crate::model::bonds::partial_volume;

/// Fixed-point scale of [`BondFamilies::weight`]: weight = round(β · WEIGHT_ONE), so
/// weights up to 4 are representable with a resolution of 6·10⁻⁵.
pub const WEIGHT_ONE: f64 = 16384.0;

/// Scale of [`BondFamilies::inv_length_fix`]: 2⁻³¹.
pub const FIX_SCALE: f64 = 1.0 / 2147483648.0;

/// 1/|ξ| [1/m] from its single-precision value `f` and refinement `fix`:
/// `f + f·(fix·2⁻³¹)`, within 2.4·10⁻¹⁰ of the exact inverse. Every path of the bond loop
/// does these three operations in this order.
#[inline(always)]
pub fn refined(f: f32, fix: i8) -> f64 {
    let f = f as f64;
    f + f * (fix as f64 * FIX_SCALE)
}

/// `1/r` as a single-precision value and the refinement that [`refined`] adds back: the
/// f32 alone would leave a bond at rest a stretch of up to 6·10⁻⁸ (a prestress at free
/// surfaces); with the refinement it is at most 2.4·10⁻¹⁰.
pub fn split_inverse(r: f64) -> (f32, i8) {
    let exact = 1.0 / r;
    let f = exact as f32;
    if !f.is_finite() || f == 0.0 {
        return (f, 0);
    }
    let rel = exact / f as f64 - 1.0;
    let fix = (rel / FIX_SCALE).round().clamp(-128.0, 127.0) as i8;
    (f, fix)
}

/// The bond families of the owned nodes.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct BondFamilies {
    /// CSR offsets, one per owned node plus one.
    pub offsets: Vec<u32>,
    /// Local index of the other end.
    pub neighbour: Vec<u32>,
    /// 1/|ξ| [1/m], reference length inverted, in single precision; see
    /// [`BondFamilies::inverse_length`].
    pub inv_length: Vec<f32>,
    /// The refinement of `inv_length` in units of 2⁻³¹ of it ([`refined`]).
    pub inv_length_fix: Vec<i8>,
    /// β (× surface correction) in fixed point [`WEIGHT_ONE`]; 0 = broken.
    pub weight: Vec<u16>,
    /// Index into the pair-property table.
    pub pair: Vec<u8>,
}

impl BondFamilies {
    /// Number of bond ends stored (each bond counts twice).
    pub fn len(&self) -> usize {
        self.neighbour.len()
    }

    /// Whether there are no bonds at all.
    pub fn is_empty(&self) -> bool {
        self.neighbour.is_empty()
    }

    /// The bond-end range of node `i`.
    #[inline]
    pub fn range(&self, i: usize) -> std::ops::Range<usize> {
        self.offsets[i] as usize..self.offsets[i + 1] as usize
    }

    /// Bytes of bond storage (per-bond arrays and offsets).
    pub fn bytes(&self) -> usize {
        self.offsets.len() * 4 + self.len() * (4 + 4 + 1 + 2 + 1)
    }

    /// 1/|ξ| [1/m] of bond end `k`, as the bond loop uses it.
    #[inline]
    pub fn inverse_length(&self, k: usize) -> f64 {
        refined(self.inv_length[k], self.inv_length_fix[k])
    }
}

/// What the family builder needs to know about the nodes.
pub(crate) struct FamilyInput<'a> {
    /// Reference positions [m]: the nodes, then their periodic images.
    pub positions: &'a [[f64; 3]],
    /// Number of nodes before the periodic images.
    pub n_nodes: usize,
    /// For each periodic image (entry `n_nodes + g`), the node it copies.
    pub ghost_source: &'a [u32],
    /// For each periodic image, its offset from the source [m].
    pub ghost_shift: &'a [[f64; 3]],
    pub volumes: &'a [f64],
    pub class: &'a [u8],
    pub body: &'a [u16],
    pub n_classes: usize,
    /// Horizon δ [m] of each pair of classes.
    pub pair_horizon: &'a [f64],
    /// Whether bodies a and b bond to each other (always true for a == b).
    pub joined: &'a (dyn Fn(u16, u16) -> bool + Sync),
    /// Which cut (a pre-crack, a notch's line of sight), if any, removes the bond between
    /// the two reference positions; `None` when nothing is cut.
    pub cut: Option<&'a CutTest<'a>>,
}

/// The cut, by number, that removes the bond between two reference positions [m].
pub(crate) type CutTest<'a> = dyn Fn(&[f64; 3], &[f64; 3]) -> Option<usize> + Sync + 'a;

impl FamilyInput<'_> {
    /// The node entry `k` copies (itself unless it is a periodic image) and its shift [m].
    #[inline]
    fn origin(&self, k: usize) -> (usize, [f64; 3]) {
        if k < self.n_nodes {
            (k, [0.0; 3])
        } else {
            let g = k - self.n_nodes;
            (self.ghost_source[g] as usize, self.ghost_shift[g])
        }
    }

    /// The bond between entries `i` and `j` as the same two points from either end: the
    /// end copying the lower-numbered node at its own position, the other at its source
    /// shifted by the difference of the two shifts [m]; `None` for a node and its own image.
    #[inline]
    fn canonical(&self, i: usize, j: usize) -> Option<([f64; 3], [f64; 3])> {
        let (mut a, mut b) = (self.origin(i), self.origin(j));
        if a.0 == b.0 {
            return None;
        }
        if a.0 > b.0 {
            std::mem::swap(&mut a, &mut b);
        }
        let (xa, xb) = (self.positions[a.0], self.positions[b.0]);
        let pb = [
            xb[0] + (b.1[0] - a.1[0]),
            xb[1] + (b.1[1] - a.1[1]),
            xb[2] + (b.1[2] - a.1[2]),
        ];
        Some((xa, pb))
    }
}

/// Nodes per parallel task when building families.
const BUILD_CHUNK: usize = 2048;

/// One bond found by the search: neighbour, 1/|ξ|, weight, pair.
type Found = (u32, (f32, i8), u16, u8);

/// Calls `f` for each bond of node `i` in a fixed order (grid cells in order, points in
/// ascending index within a cell).
#[inline]
fn for_each_bond(
    input: &FamilyInput<'_>,
    grid: &NeighbourGrid,
    cbrt: &[f64],
    max_horizon: f64,
    i: usize,
    mut f: impl FnMut(Found),
    mut on_cut: impl FnMut(usize),
) {
    let xi = input.positions[i];
    let (bi, ci) = (input.body[i], input.class[i] as usize);
    let reach2 = max_horizon * max_horizon;
    grid.for_each_in_ball(xi, max_horizon, |j| {
        let ju = j as usize;
        // Every test below reads only the unordered pair, so both ends agree bit for bit.
        let Some((a, b)) = input.canonical(i, ju) else {
            return;
        };
        let d = [b[0] - a[0], b[1] - a[1], b[2] - a[2]];
        let r2 = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
        if r2 > reach2 {
            return;
        }
        let bj = input.body[ju];
        if bi != bj && !(input.joined)(bi, bj) {
            return;
        }
        let p = crate::model::pairs::pair_index(ci, input.class[ju] as usize, input.n_classes);
        let delta = input.pair_horizon[p];
        if r2 > delta * delta {
            return;
        }
        let r = r2.sqrt();
        let beta = partial_volume::ramp(r, delta, 0.5 * (cbrt[i] + cbrt[ju]));
        if beta <= 0.0 {
            return;
        }
        if let Some(k) = input.cut.and_then(|cut| cut(&a, &b)) {
            on_cut(k);
            return;
        }
        let w = (beta * WEIGHT_ONE).round().clamp(1.0, u16::MAX as f64) as u16;
        f((j, split_inverse(r), w, p as u8));
    });
}

/// The bond search over every node of an input: its grid and spacings, built once for
/// counting and for any number of [`Search::build`] calls.
pub(crate) struct Search<'a> {
    input: &'a FamilyInput<'a>,
    grid: NeighbourGrid,
    cbrt: Vec<f64>,
    /// The widest spacing [m].
    widest: f64,
    max_horizon: f64,
}

impl<'a> Search<'a> {
    /// Prepares the search over all of `input`'s nodes.
    pub fn new(input: &'a FamilyInput<'a>) -> Self {
        let max_horizon = input.pair_horizon.iter().cloned().fold(0.0, f64::max);
        let cbrt: Vec<f64> = input.volumes.iter().map(|v| v.cbrt()).collect();
        Self {
            input,
            // Cells of half a horizon: the ball touches fewer candidates than 27 cells of δ.
            grid: NeighbourGrid::new(input.positions, 0.5 * max_horizon),
            widest: cbrt.iter().cloned().fold(0.0, f64::max),
            cbrt,
            max_horizon,
        }
    }

    /// Bond ends of each node of `holders`, without storing them.
    pub fn count(&self, holders: &[u32]) -> Vec<u32> {
        holders
            .par_iter()
            .with_min_len(BUILD_CHUNK)
            .map(|&i| {
                let mut c = 0u32;
                let (inp, g, cb, h) = (self.input, &self.grid, &self.cbrt, self.max_horizon);
                for_each_bond(inp, g, cb, h, i as usize, |_| c += 1, |_| {});
                c
            })
            .collect()
    }

    /// The families of `holders` (node numbers of the input), in that order, neighbours
    /// numbered as in the input: each in the same order whichever nodes are built with it.
    pub fn build(&self, holders: &[u32]) -> Result<BondFamilies> {
        build_from(self, holders)
    }

    /// Bond ends of `holders` that each of `cuts` cuts removed.
    pub fn cut_ends(&self, holders: &[u32], cuts: usize) -> Vec<u64> {
        let (inp, g, cb, h) = (self.input, &self.grid, &self.cbrt, self.max_horizon);
        holders
            .par_iter()
            .with_min_len(BUILD_CHUNK)
            .fold(
                || vec![0u64; cuts],
                |mut n, &i| {
                    for_each_bond(inp, g, cb, h, i as usize, |_| {}, |k| n[k] += 1);
                    n
                },
            )
            .reduce(
                || vec![0u64; cuts],
                |mut a, b| {
                    a.iter_mut().zip(b).for_each(|(x, y)| *x += y);
                    a
                },
            )
    }

    /// ∛V [m] of every node of the input: its spacing.
    pub fn spacings(&self) -> &[f64] {
        &self.cbrt
    }

    /// The nearest node of another body than node `i`'s (the lowest-numbered of equals)
    /// closer than `share` of their mean spacing ½(h_i + h_j), with its distance [m]:
    /// two bodies there fill the same place, whether or not they are joined.
    pub fn nearest_foreign(&self, i: usize, share: f64) -> Option<(u32, f64)> {
        let input = self.input;
        let radius = share * 0.5 * (self.cbrt[i] + self.widest);
        let mut nearest: Option<(u32, f64)> = None;
        self.grid.for_each_in_ball(input.positions[i], radius, |j| {
            let ju = j as usize;
            if input.body[ju] == input.body[i] {
                return;
            }
            let Some((a, b)) = input.canonical(i, ju) else {
                return;
            };
            let r = (0..3).map(|c| (b[c] - a[c]).powi(2)).sum::<f64>().sqrt();
            let closer = nearest.is_none_or(|(k, d)| (r, j) < (d, k));
            if r < share * 0.5 * (self.cbrt[i] + self.cbrt[ju]) && closer {
                nearest = Some((j, r));
            }
        });
        nearest
    }

    /// A signature of the bonds in `f` (the families of `holders`): Σ ±H(bond) over the
    /// bond ends, + from the end that copies the lower-numbered node, − from the other, H a
    /// 31-bit hash of the unordered pair and the shift between its ends. Summed over every
    /// holder of the model (over all ranks), it is 0 when each bond is stored from both
    /// ends, and an unpaired end leaves it nonzero but for a 2⁻³¹ chance.
    pub fn imbalance(&self, f: &BondFamilies, holders: &[u32]) -> i64 {
        let input = self.input;
        (0..holders.len())
            .into_par_iter()
            .with_min_len(BUILD_CHUNK)
            .map(|h| {
                let i = holders[h] as usize;
                let (si, shi) = input.origin(i);
                f.range(h)
                    .map(|k| {
                        let (sj, shj) = input.origin(f.neighbour[k] as usize);
                        let (lo, hi, sign) = if si < sj {
                            ((si, shi), (sj, shj), 1)
                        } else {
                            ((sj, shj), (si, shi), -1)
                        };
                        let mut key = mix((lo.0 as u64) << 32 | hi.0 as u64);
                        if lo.1 != hi.1 {
                            // Across a periodic face: the shift tells the images apart.
                            for a in 0..3 {
                                key = mix(key ^ (hi.1[a] - lo.1[a]).to_bits());
                            }
                        }
                        sign * (key >> 33) as i64
                    })
                    .sum::<i64>()
            })
            .sum()
    }
}

/// splitmix64's finaliser: a well-spread 64-bit hash of `x`.
fn mix(mut x: u64) -> u64 {
    x = x.wrapping_add(0x9e37_79b9_7f4a_7c15);
    x = (x ^ (x >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    x = (x ^ (x >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    x ^ (x >> 31)
}

/// The families of `holders`: every j ≠ i within the pair's horizon, bodies joined, bond
/// not cut, β > 0. Two passes over the neighbour grid — count, then fill the final arrays
/// in place — so the 12 bytes per bond end are written once.
fn build_from(search: &Search<'_>, holders: &[u32]) -> Result<BondFamilies> {
    let n = holders.len();
    let (input, grid, cbrt, max_horizon) =
        (search.input, &search.grid, &search.cbrt, search.max_horizon);
    let counts = search.count(holders);
    let mut offsets = Vec::with_capacity(n + 1);
    let mut total = 0usize;
    offsets.push(0u32);
    for &c in &counts {
        total += c as usize;
        if total > u32::MAX as usize {
            return Err(CoreError::TooMany {
                what: "bond ends on one process",
                count: total,
                limit: u32::MAX as usize,
                fix: "coarsen the lattice, shrink the horizon, or split the run over MPI ranks",
                place: None,
            });
        }
        offsets.push(total as u32);
    }
    let mut f = BondFamilies {
        offsets,
        neighbour: vec![0; total],
        inv_length: vec![0.0; total],
        inv_length_fix: vec![0; total],
        weight: vec![0; total],
        pair: vec![0; total],
    };
    // Hand each task its nodes' slices of the five arrays.
    let mut tasks = Vec::with_capacity(n.div_ceil(BUILD_CHUNK));
    {
        let (mut nb, mut il, mut fx, mut wt, mut pr) = (
            &mut f.neighbour[..],
            &mut f.inv_length[..],
            &mut f.inv_length_fix[..],
            &mut f.weight[..],
            &mut f.pair[..],
        );
        for start in (0..n).step_by(BUILD_CHUNK) {
            let end = (start + BUILD_CHUNK).min(n);
            let len = (f.offsets[end] - f.offsets[start]) as usize;
            let (a, rest) = std::mem::take(&mut nb).split_at_mut(len);
            nb = rest;
            let (b, rest) = std::mem::take(&mut il).split_at_mut(len);
            il = rest;
            let (e, rest) = std::mem::take(&mut fx).split_at_mut(len);
            fx = rest;
            let (c, rest) = std::mem::take(&mut wt).split_at_mut(len);
            wt = rest;
            let (d, rest) = std::mem::take(&mut pr).split_at_mut(len);
            pr = rest;
            tasks.push((start..end, a, b, e, c, d));
        }
    }
    tasks
        .into_par_iter()
        .for_each(|(nodes, nb, il, fx, wt, pr)| {
            let mut k = 0;
            for h in nodes {
                let i = holders[h] as usize;
                let fill = |(j, (inv, fix), w, p)| {
                    nb[k] = j;
                    il[k] = inv;
                    fx[k] = fix;
                    wt[k] = w;
                    pr[k] = p;
                    k += 1;
                };
                for_each_bond(input, grid, cbrt, max_horizon, i, fill, |_| {});
            }
            debug_assert_eq!(k, nb.len());
        });
    Ok(f)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_imbalance_sees_a_bond_stored_from_one_end() {
        // A 4 × 4 × 4 lattice of unit spacing, horizon 2.
        let positions: Vec<[f64; 3]> = (0..64)
            .map(|k| [(k % 4) as f64, ((k / 4) % 4) as f64, (k / 16) as f64])
            .collect();
        let input = FamilyInput {
            positions: &positions,
            n_nodes: 64,
            ghost_source: &[],
            ghost_shift: &[],
            volumes: &[1.0; 64],
            class: &[0; 64],
            body: &[0; 64],
            n_classes: 1,
            pair_horizon: &[2.0],
            joined: &|_, _| true,
            cut: None,
        };
        let search = Search::new(&input);
        let all: Vec<u32> = (0..64).collect();
        let f = search.build(&all).unwrap();
        assert_eq!(search.imbalance(&f, &all), 0);
        // Node 0 forgets its last bond.
        let mut g = f.clone();
        let k = g.offsets[1] as usize - 1;
        g.neighbour.remove(k);
        g.inv_length.remove(k);
        g.inv_length_fix.remove(k);
        g.weight.remove(k);
        g.pair.remove(k);
        for o in &mut g.offsets[1..] {
            *o -= 1;
        }
        assert_ne!(search.imbalance(&g, &all), 0);
    }
}
