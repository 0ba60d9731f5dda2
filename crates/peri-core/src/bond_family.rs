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
use crate::neighbour_grid::NeighbourGrid;
use crate::partial_volume;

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
    /// Nodes that get a family (the leading ones); the rest (ghosts) are only bonded to.
    pub n_owned: usize,
    pub positions: &'a [[f64; 3]],
    pub volumes: &'a [f64],
    pub class: &'a [u8],
    pub body: &'a [u16],
    pub n_classes: usize,
    /// Horizon δ [m] of each pair of classes.
    pub pair_horizon: &'a [f64],
    /// Whether bodies a and b bond to each other (always true for a == b).
    pub joined: &'a (dyn Fn(u16, u16) -> bool + Sync),
    /// Whether the bond between the two reference positions is cut (pre-crack).
    pub cut: &'a (dyn Fn(&[f64; 3], &[f64; 3]) -> bool + Sync),
}

/// Nodes per parallel task when building families.
const BUILD_CHUNK: usize = 2048;

/// Builds the families of the owned nodes: every j ≠ i within the pair's horizon, bodies
/// joined, bond not cut, β > 0; each family sorted by neighbour index.
pub(crate) fn build(input: &FamilyInput<'_>) -> Result<BondFamilies> {
    let n = input.n_owned;
    let max_horizon = input.pair_horizon.iter().cloned().fold(0.0, f64::max);
    let grid = NeighbourGrid::new(input.positions, max_horizon);
    let cbrt: Vec<f64> = input.volumes.iter().map(|v| v.cbrt()).collect();

    struct Chunk {
        counts: Vec<u32>,
        neighbour: Vec<u32>,
        inv_length: Vec<f32>,
        weight: Vec<u16>,
        pair: Vec<u8>,
    }
    let chunks: Vec<Chunk> = (0..n.div_ceil(BUILD_CHUNK))
        .into_par_iter()
        .map(|c| {
            let nodes = c * BUILD_CHUNK..((c + 1) * BUILD_CHUNK).min(n);
            let mut out = Chunk {
                counts: Vec::with_capacity(nodes.len()),
                neighbour: Vec::new(),
                inv_length: Vec::new(),
                weight: Vec::new(),
                pair: Vec::new(),
            };
            let mut family: Vec<(u32, f32, u16, u8)> = Vec::new();
            for i in nodes {
                family.clear();
                let xi = input.positions[i];
                grid.for_each_candidate(xi, |j| {
                    let ju = j as usize;
                    if ju == i || !(input.joined)(input.body[i], input.body[ju]) {
                        return;
                    }
                    let p = crate::material::pair_index(
                        input.class[i] as usize,
                        input.class[ju] as usize,
                        input.n_classes,
                    );
                    let delta = input.pair_horizon[p];
                    let xj = input.positions[ju];
                    let d = [xj[0] - xi[0], xj[1] - xi[1], xj[2] - xi[2]];
                    let r2 = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
                    if r2 > delta * delta {
                        return;
                    }
                    let r = r2.sqrt();
                    let h = 0.5 * (cbrt[i] + cbrt[ju]);
                    let beta = partial_volume::ramp(r, delta, h);
                    // Cut tests take the ends in index order, so both ends agree exactly.
                    let (a, b) = if i < ju { (&xi, &xj) } else { (&xj, &xi) };
                    if beta <= 0.0 || (input.cut)(a, b) {
                        return;
                    }
                    let w = (beta * WEIGHT_ONE).round().clamp(1.0, u16::MAX as f64) as u16;
                    family.push((j, (1.0 / r) as f32, w, p as u8));
                });
                family.sort_unstable_by_key(|b| b.0);
                out.counts.push(family.len() as u32);
                for &(j, il, w, p) in &family {
                    out.neighbour.push(j);
                    out.inv_length.push(il);
                    out.weight.push(w);
                    out.pair.push(p);
                }
            }
            out
        })
        .collect();

    let total: usize = chunks.iter().map(|c| c.neighbour.len()).sum();
    if total > u32::MAX as usize {
        return Err(CoreError::TooMany {
            what: "bond ends on one process",
            count: total,
            limit: u32::MAX as usize,
            fix: "coarsen the lattice, shrink the horizon, or split the run over MPI ranks",
        });
    }
    let mut f = BondFamilies {
        offsets: Vec::with_capacity(n + 1),
        neighbour: Vec::with_capacity(total),
        inv_length: Vec::with_capacity(total),
        weight: Vec::with_capacity(total),
        pair: Vec::with_capacity(total),
    };
    f.offsets.push(0);
    let mut acc = 0u32;
    for c in chunks {
        for k in c.counts {
            acc += k;
            f.offsets.push(acc);
        }
        f.neighbour.extend_from_slice(&c.neighbour);
        f.inv_length.extend_from_slice(&c.inv_length);
        f.weight.extend_from_slice(&c.weight);
        f.pair.extend_from_slice(&c.pair);
    }
    Ok(f)
}
