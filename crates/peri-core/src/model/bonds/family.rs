//! Bond families in CSR form, stored from both ends.
//!
//! Node i's bonds are `offsets[i]..offsets[i+1]` in the per-bond arrays. Every bond is
//! stored twice, once from each end, so a loop over nodes only gathers: no atomics, and a
//! fixed summation order whatever the thread count. Both ends compute the same stretch bit
//! for bit (the bond vector of one end is the exact negation of the other's), so breakage
//! stays symmetric without communication.
//!
//! Storage per bond end is 11 bytes: neighbour `u32`, inverse reference length `f32`,
//! weight `u16` and pair `u8`. The weight holds the partial-volume factor β (times the
//! surface correction, when on) in fixed point, and **0 marks a broken bond** — breaking
//! is the irreversible μ of the seed paper folded into the factor the force is scaled by.

use rayon::prelude::*;

use crate::error::{CoreError, Result};
use crate::model::bonds::neighbour_grid::NeighbourGrid;
use crate::model::bonds::partial_volume;

/// Fixed-point scale of [`BondFamilies::weight`]: weight = round(β · WEIGHT_ONE), so
/// weights up to 4 are representable with a resolution of 6·10⁻⁵.
pub const WEIGHT_ONE: f64 = 16384.0;

/// The bond families of the owned nodes.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct BondFamilies {
    /// CSR offsets, one per owned node plus one.
    pub offsets: Vec<u32>,
    /// Local index of the other end.
    pub neighbour: Vec<u32>,
    /// 1/|ξ| [1/m], reference length inverted.
    pub inv_length: Vec<f32>,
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
        self.offsets.len() * 4 + self.len() * (4 + 4 + 2 + 1)
    }
}

/// What the family builder needs to know about the nodes.
pub(crate) struct FamilyInput<'a> {
    pub positions: &'a [[f64; 3]],
    pub volumes: &'a [f64],
    pub class: &'a [u8],
    pub body: &'a [u16],
    pub n_classes: usize,
    /// Horizon δ [m] of each pair of classes.
    pub pair_horizon: &'a [f64],
    /// Whether bodies a and b bond to each other (always true for a == b).
    pub joined: &'a (dyn Fn(u16, u16) -> bool + Sync),
    /// Whether the bond between the two reference positions is cut (pre-crack); `None`
    /// when nothing is.
    pub cut: Option<&'a CutTest<'a>>,
}

/// Whether the bond between two reference positions [m] is cut.
pub(crate) type CutTest<'a> = dyn Fn(&[f64; 3], &[f64; 3]) -> bool + Sync + 'a;

/// Nodes per parallel task when building families.
const BUILD_CHUNK: usize = 2048;

/// One bond found by the search: neighbour, 1/|ξ|, weight, pair.
type Found = (u32, f32, u16, u8);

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
) {
    let xi = input.positions[i];
    let (bi, ci) = (input.body[i], input.class[i] as usize);
    let reach2 = max_horizon * max_horizon;
    grid.for_each_in_ball(xi, max_horizon, |j| {
        let ju = j as usize;
        let xj = input.positions[ju];
        let d = [xj[0] - xi[0], xj[1] - xi[1], xj[2] - xi[2]];
        let r2 = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
        if r2 > reach2 || ju == i {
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
        if let Some(cut) = input.cut {
            // Cut tests take the ends in index order, so both ends agree exactly.
            let (a, b) = if i < ju { (&xi, &xj) } else { (&xj, &xi) };
            if cut(a, b) {
                return;
            }
        }
        let w = (beta * WEIGHT_ONE).round().clamp(1.0, u16::MAX as f64) as u16;
        f((j, (1.0 / r) as f32, w, p as u8));
    });
}

/// The bond search over every node of an input: its grid and spacings, built once for
/// counting and for any number of [`Search::build`] calls.
pub(crate) struct Search<'a> {
    input: &'a FamilyInput<'a>,
    grid: NeighbourGrid,
    cbrt: Vec<f64>,
    max_horizon: f64,
}

impl<'a> Search<'a> {
    /// Prepares the search over all of `input`'s nodes.
    pub fn new(input: &'a FamilyInput<'a>) -> Self {
        let max_horizon = input.pair_horizon.iter().cloned().fold(0.0, f64::max);
        Self {
            input,
            // Cells of half a horizon: the ball touches fewer candidates than 27 cells of δ.
            grid: NeighbourGrid::new(input.positions, 0.5 * max_horizon),
            cbrt: input.volumes.iter().map(|v| v.cbrt()).collect(),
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
                for_each_bond(inp, g, cb, h, i as usize, |_| c += 1);
                c
            })
            .collect()
    }

    /// The families of `holders` (node numbers of the input), in that order, neighbours
    /// numbered as in the input: each in the same order whichever nodes are built with it.
    pub fn build(&self, holders: &[u32]) -> Result<BondFamilies> {
        build_from(self, holders)
    }
}

/// The families of `holders`: every j ≠ i within the pair's horizon, bodies joined, bond
/// not cut, β > 0. Two passes over the neighbour grid — count, then fill the final arrays
/// in place — so the 11 bytes per bond end are written once.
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
            });
        }
        offsets.push(total as u32);
    }
    let mut f = BondFamilies {
        offsets,
        neighbour: vec![0; total],
        inv_length: vec![0.0; total],
        weight: vec![0; total],
        pair: vec![0; total],
    };
    // Hand each task its nodes' slices of the four arrays.
    let mut tasks = Vec::with_capacity(n.div_ceil(BUILD_CHUNK));
    {
        let (mut nb, mut il, mut wt, mut pr) = (
            &mut f.neighbour[..],
            &mut f.inv_length[..],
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
            let (c, rest) = std::mem::take(&mut wt).split_at_mut(len);
            wt = rest;
            let (d, rest) = std::mem::take(&mut pr).split_at_mut(len);
            pr = rest;
            tasks.push((start..end, a, b, c, d));
        }
    }
    tasks.into_par_iter().for_each(|(nodes, nb, il, wt, pr)| {
        let mut k = 0;
        for h in nodes {
            let i = holders[h] as usize;
            for_each_bond(input, grid, cbrt, max_horizon, i, |(j, inv, w, p)| {
                nb[k] = j;
                il[k] = inv;
                wt[k] = w;
                pr[k] = p;
                k += 1;
            });
        }
        debug_assert_eq!(k, nb.len());
    });
    Ok(f)
}
