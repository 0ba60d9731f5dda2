//! Domain decomposition for distributed runs (seed §4): each process owns the nodes of a
//! region of the reference configuration and holds ghost copies of the nodes its bonds
//! reach in other regions. This module finds the regions and the ghosts; `halo` keeps a
//! rank's part and exchanges its ghosts over a [`crate::parallel::comm::Comm`] (see
//! `docs/scaling.md`).
//!
//! Regions come from recursive coordinate bisection: the node set is cut across its
//! longest extent where the **bond ends** (the work of a step), not the nodes, are shared
//! in proportion to the parts on each side, and each side is cut again. The order along
//! an axis is by coordinate, then by global node number, so the result depends only on the
//! model, never on threads or ranks.

use crate::error::{CoreError, Result};
use crate::model::bonds::family::BondFamilies;
use crate::model::nodes::Nodes;

/// The part [0, `parts`) of every owned node of `nodes`, balanced by `weights` (one per
/// owned node, e.g. its bond ends; a weight of 0 counts as 1 so that every node has a
/// cost). Fails when `parts` is 0 or exceeds the nodes, which would leave a part empty.
pub fn bisect(positions: &[[f64; 3]], weights: &[u64], parts: usize) -> Result<Vec<u32>> {
    let n = positions.len();
    if parts == 0 || parts > n || weights.len() != n {
        return Err(CoreError::OutOfRange {
            what: format!(
                "number of parts for {n} nodes (every part needs at least one node; weights given for {})",
                weights.len()
            ),
            range: "1 to the number of nodes",
            value: parts as f64,
        });
    }
    let mut part = vec![0u32; n];
    let mut ids: Vec<u32> = (0..n as u32).collect();
    split(positions, weights, &mut ids, 0, parts, &mut part);
    Ok(part)
}

/// Assigns parts `first..first + parts` to the nodes `ids`.
fn split(x: &[[f64; 3]], w: &[u64], ids: &mut [u32], first: usize, parts: usize, part: &mut [u32]) {
    if parts == 1 {
        for &i in ids.iter() {
            part[i as usize] = first as u32;
        }
        return;
    }
    // The axis of the largest extent.
    let mut lo = [f64::INFINITY; 3];
    let mut hi = [f64::NEG_INFINITY; 3];
    for &i in ids.iter() {
        for k in 0..3 {
            lo[k] = lo[k].min(x[i as usize][k]);
            hi[k] = hi[k].max(x[i as usize][k]);
        }
    }
    let axis = (0..3)
        .max_by(|&a, &b| (hi[a] - lo[a]).total_cmp(&(hi[b] - lo[b])).then(b.cmp(&a)))
        .unwrap_or(0);
    ids.sort_unstable_by(|&a, &b| {
        x[a as usize][axis]
            .total_cmp(&x[b as usize][axis])
            .then(a.cmp(&b))
    });
    let left = parts / 2;
    let weight = |i: u32| w[i as usize].max(1);
    let total: u64 = ids.iter().map(|&i| weight(i)).sum();
    // The cut nearest to left/parts of the weight, leaving each side a node per part.
    let target = total as f64 * left as f64 / parts as f64;
    let (mut best, mut best_err, mut acc) = (left, f64::INFINITY, 0u64);
    for (k, &i) in ids.iter().enumerate() {
        acc += weight(i);
        let cut = k + 1;
        if cut < left || ids.len() - cut < parts - left {
            continue;
        }
        let err = (acc as f64 - target).abs();
        if err < best_err {
            (best, best_err) = (cut, err);
        }
    }
    let (a, b) = ids.split_at_mut(best);
    split(x, w, a, first, left, part);
    split(x, w, b, first + left, parts - left, part);
}

/// Bond ends of every owned node: the weights [`bisect`] balances.
pub fn bond_ends(bonds: &BondFamilies, n_owned: usize) -> Vec<u64> {
    (0..n_owned).map(|i| bonds.range(i).len() as u64).collect()
}

/// The global numbers, sorted, of the nodes that the bonds of part `p`'s nodes reach in
/// other parts: the ghosts that part needs each step. A periodic image counts as the
/// node it copies.
pub fn ghosts(nodes: &Nodes, bonds: &BondFamilies, part: &[u32], p: u32) -> Vec<u64> {
    let mut g: Vec<u64> = (0..nodes.n_owned)
        .filter(|&i| part[i] == p)
        .flat_map(|i| bonds.range(i))
        .map(|k| nodes.global_id[bonds.neighbour[k] as usize])
        .filter(|&j| part[j as usize] != p)
        .collect();
    g.sort_unstable();
    g.dedup();
    g
}

/// One part of a planned decomposition ([`plan`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PartSize {
    /// Nodes the part owns.
    pub nodes: usize,
    /// Bond ends of its nodes.
    pub bond_ends: usize,
    /// Ghosts its bonds need: other parts' nodes (a periodic image counts as the node it
    /// copies, when that is another part's).
    pub ghosts: usize,
}

/// What each of `parts` ranks would hold of the model `nodes`/`bonds` (built on one
/// process): the bisection [`bisect`] makes and the ghosts [`ghosts`] finds, counted in
/// one pass over the bonds. For planning a distributed run without running it.
pub fn plan(nodes: &Nodes, bonds: &BondFamilies, parts: usize) -> Result<Vec<PartSize>> {
    let n = nodes.n_owned;
    let part = bisect(&nodes.reference[..n], &bond_ends(bonds, n), parts)?;
    let mut sizes = vec![
        PartSize {
            nodes: 0,
            bond_ends: 0,
            ghosts: 0
        };
        parts
    ];
    let mut reach: Vec<(u32, u64)> = Vec::new();
    for i in 0..n {
        let p = part[i];
        sizes[p as usize].nodes += 1;
        sizes[p as usize].bond_ends += bonds.range(i).len();
        for k in bonds.range(i) {
            let j = nodes.global_id[bonds.neighbour[k] as usize];
            if part[j as usize] != p {
                reach.push((p, j));
            }
        }
    }
    reach.sort_unstable();
    reach.dedup();
    for (p, _) in reach {
        sizes[p as usize].ghosts += 1;
    }
    Ok(sizes)
}
