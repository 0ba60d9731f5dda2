//! Energy-based surface correction: each bond scaled by ½(g_i + g_j), with
//! g_i = W_bulk / W_i the ratio of a bulk node's strain energy under uniform expansion to
//! node i's, restoring the bulk modulus of nodes near a free surface. Off by default, as
//! in EMU.

use rayon::prelude::*;

use crate::error::Result;
use crate::model::bonds::family::{BondFamilies, Search};
use crate::model::bonds::stiffness::family_sum;
use crate::model::nodes::Nodes;
use crate::model::pairs::{pair_index, BondClass, PairProperties};

/// Scales each bond by ½(g_i + g_j), g_i = W_bulk / W_i under uniform expansion.
pub(crate) fn apply_surface_correction(
    nodes: &Nodes,
    search: &Search<'_>,
    holders: &[u32],
    bonds: &mut BondFamilies,
    pairs: &[PairProperties],
    classes: &[BondClass],
) -> Result<()> {
    let nc = classes.len();
    let n = nodes.n_owned;
    // g = W_bulk / W of node i, whose family is `h` of `fam`.
    let g_of = |i: usize, fam: &BondFamilies, h: usize| {
        let ci = nodes.class[i] as usize;
        let own = &pairs[pair_index(ci, ci, nc)];
        let bulk =
            own.micromodulus / classes[ci].kappa * std::f64::consts::PI * own.horizon.powi(4);
        // W_i ∝ Σ_j c β V_j |ξ| under uniform expansion.
        let here = family_sum(fam, h, pairs, &nodes.state, |b| {
            b.pair.micromodulus * b.beta * b.volume / b.inv_length
        });
        if here > 0.0 {
            bulk / here
        } else {
            1.0
        }
    };
    let mut g = vec![f64::NAN; nodes.len()];
    let set = |g: &mut Vec<f64>, ids: &[u32], fam: &BondFamilies| {
        let v: Vec<f64> = (0..ids.len())
            .into_par_iter()
            .map(|h| g_of(ids[h] as usize, fam, h))
            .collect();
        for (&i, x) in ids.iter().zip(v) {
            g[i as usize] = x;
        }
    };
    set(&mut g, holders, bonds);
    // The nodes the holders' bonds reach whose families are elsewhere (another rank's):
    // built here for their g alone, then dropped.
    let mut missing: Vec<u32> = bonds
        .neighbour
        .iter()
        .map(|&j| nodes.source(j as usize))
        .filter(|&j| g[j].is_nan())
        .map(|j| j as u32)
        .collect();
    missing.sort_unstable();
    missing.dedup();
    if !missing.is_empty() {
        let theirs = search.build(&missing)?;
        set(&mut g, &missing, &theirs);
    }
    for k in 0..nodes.ghost_source.len() {
        g[n + k] = g[nodes.ghost_source[k] as usize];
    }
    let offsets = &bonds.offsets;
    let neighbour = &bonds.neighbour;
    let mut weights = std::mem::take(&mut bonds.weight);
    weights
        .par_chunks_mut(1 << 16)
        .enumerate()
        .for_each(|(c, ws)| {
            let base = c << 16;
            // Owner node of the first bond in this slice, then walk forward.
            let mut i = offsets.partition_point(|&o| o as usize <= base) - 1;
            for (k, w) in ws.iter_mut().enumerate() {
                let b = base + k;
                while offsets[i + 1] as usize <= b {
                    i += 1;
                }
                let j = neighbour[b] as usize;
                let scaled = *w as f64 * 0.5 * (g[holders[i] as usize] + g[j]);
                *w = scaled.round().clamp(1.0, u16::MAX as f64) as u16;
            }
        });
    bonds.weight = weights;
    Ok(())
}
