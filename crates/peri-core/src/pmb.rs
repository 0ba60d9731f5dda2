//! The PMB bond force: one node's family, gathered.
//!
//! Seed eqs. 7–14: for each bond of node i with stretch `s = |ξ+η|/|ξ| − 1`,
//! force density `c s β V_j (ξ+η)/|ξ+η|`; the bond breaks for good when
//! `s > min(s0_i, s0_j)` with `s0_i = s00 − α s_min,i`, `s_min,i` being the least stretch
//! of node i's live bonds at the previous step, and s00, α those of the bond's pair.
//!
//! Every node sums only its own bonds, in storage order, so its force does not depend on
//! how nodes are shared out among threads. The exact threshold needs `s_min,j` of the far
//! end; it is looked up only when the stretch passes a per-pair lower bound of all
//! thresholds, `s00 − α·max_k s_min,k`, which almost no bond does.

use crate::bond_family::WEIGHT_ONE;
use crate::material::PairProperties;

/// Pair properties laid out for the hot loop.
#[derive(Debug, Clone, Default)]
pub(crate) struct PairKernel {
    /// c / WEIGHT_ONE [N/m⁶]: the fixed-point weight scale folded in.
    pub c_scaled: Vec<f64>,
    pub s00: Vec<f64>,
    pub alpha: Vec<f64>,
    /// Lower bound of every threshold of the pair this step.
    pub lower: Vec<f64>,
}

impl PairKernel {
    pub fn new(pairs: &[PairProperties]) -> Self {
        Self {
            c_scaled: pairs.iter().map(|p| p.micromodulus / WEIGHT_ONE).collect(),
            s00: pairs.iter().map(|p| p.critical_stretch).collect(),
            alpha: pairs.iter().map(|p| p.compression).collect(),
            lower: pairs.iter().map(|p| p.critical_stretch).collect(),
        }
    }

    /// Sets the per-pair lower bounds from the largest s_min of any node.
    pub fn set_bounds(&mut self, max_s_min: f64) {
        for p in 0..self.s00.len() {
            self.lower[p] = if self.alpha[p] == 0.0 {
                self.s00[p]
            } else {
                self.s00[p] - self.alpha[p] * max_s_min
            };
        }
    }
}

/// The bond arrays of one node's family; `weight` is writable so bonds can break.
pub(crate) struct Family<'a> {
    pub neighbour: &'a [u32],
    pub inv_length: &'a [f32],
    pub weight: &'a mut [u16],
    pub pair: &'a [u8],
}

/// Force density [N/m³] on a node at `yi` from its family, breaking bonds past their
/// threshold; returns the force and the least stretch of the bonds still alive
/// (0 when none is).
#[inline]
pub(crate) fn family_force(
    yi: [f64; 4],
    s_min_i: f64,
    fam: Family<'_>,
    state: &[[f64; 4]],
    s_min_prev: &[f64],
    k: &PairKernel,
) -> ([f64; 3], f64) {
    let (mut fx, mut fy, mut fz) = (0.0, 0.0, 0.0);
    let mut s_min = f64::INFINITY;
    let n = fam.neighbour.len();
    let (nb, il, wt, pr) = (
        &fam.neighbour[..n],
        &fam.inv_length[..n],
        &mut fam.weight[..n],
        &fam.pair[..n],
    );
    for b in 0..n {
        let w = wt[b];
        if w == 0 {
            continue;
        }
        let j = nb[b] as usize;
        let yj = state[j];
        let (dx, dy, dz) = (yj[0] - yi[0], yj[1] - yi[1], yj[2] - yi[2]);
        let r = (dx * dx + dy * dy + dz * dz).sqrt();
        let s = r * il[b] as f64 - 1.0;
        let p = pr[b] as usize;
        if s > k.lower[p] {
            let far = s_min_prev[j];
            let thr = if k.alpha[p] == 0.0 {
                k.s00[p]
            } else {
                k.s00[p] - k.alpha[p] * s_min_i.max(far)
            };
            if s > thr {
                wt[b] = 0;
                continue;
            }
        }
        s_min = s_min.min(s);
        let f = k.c_scaled[p] * s * (w as f64) * yj[3] / r;
        fx += f * dx;
        fy += f * dy;
        fz += f * dz;
    }
    let s_min = if s_min.is_finite() { s_min } else { 0.0 };
    ([fx, fy, fz], s_min)
}
