//! Periodic axes: every owned node within reach of a periodic face gets a ghost image
//! shifted across it (and across edges and corners where several axes are periodic), so
//! that nodes near one face bond to the images of those near the opposite face.

use crate::error::{finite, positive, CoreError, Result};
use crate::model::nodes::Nodes;

/// Appends a ghost image of every owned node that lies within `reach` [m] of a periodic
/// face, shifted across it (and across edges and corners where several axes are periodic).
pub(crate) fn add_periodic_ghosts(
    nodes: &mut Nodes,
    periodic: &[Option<[f64; 2]>; 3],
    reach: f64,
) -> Result<()> {
    let axes: Vec<usize> = (0..3).filter(|&k| periodic[k].is_some()).collect();
    if axes.is_empty() {
        return Ok(());
    }
    let n = nodes.n_owned;
    for &k in &axes {
        let [lo, hi] = periodic[k].expect("axes holds periodic axes only");
        finite(|| format!("periodic bound on axis {k} [m]"), lo)?;
        positive(|| format!("period on axis {k} [m] (hi − lo)"), hi - lo)?;
        if hi - lo <= 2.0 * reach {
            return Err(CoreError::OutOfRange {
                what: format!("period on axis {k} [m]"),
                range: "more than twice the largest horizon",
                value: hi - lo,
            });
        }
        if let Some(i) = (0..n).find(|&i| !(lo..hi).contains(&nodes.reference[i][k])) {
            return Err(CoreError::OutOfRange {
                what: format!(
                    "coordinate {k} of node {i} of body #{} [m] (periodic axis {k} is [{lo:e}, {hi:e}))",
                    nodes.body[i]
                ),
                range: "inside the periodic interval",
                value: nodes.reference[i][k],
            });
        }
    }
    // Every combination of −1, 0, +1 periods on the periodic axes, except no shift.
    let mut shifts: Vec<[f64; 3]> = vec![[0.0; 3]];
    for &k in &axes {
        let [lo, hi] = periodic[k].expect("periodic axis");
        shifts = shifts
            .iter()
            .flat_map(|s| {
                [-1.0, 0.0, 1.0].map(|m| {
                    let mut t = *s;
                    t[k] = m * (hi - lo);
                    t
                })
            })
            .collect();
    }
    shifts.retain(|s| s.iter().any(|&c| c != 0.0));
    for i in 0..n {
        for sh in &shifts {
            let x = nodes.reference[i];
            let img = [x[0] + sh[0], x[1] + sh[1], x[2] + sh[2]];
            let near = axes.iter().all(|&k| {
                let [lo, hi] = periodic[k].expect("periodic axis");
                img[k] >= lo - reach && img[k] < hi + reach
            });
            if !near {
                continue;
            }
            let y = nodes.state[i];
            nodes.ghost_source.push(i as u32);
            nodes.ghost_shift.push(*sh);
            nodes.global_id.push(nodes.global_id[i]);
            nodes.reference.push(img);
            nodes
                .state
                .push([y[0] + sh[0], y[1] + sh[1], y[2] + sh[2], y[3]]);
            nodes.velocity.push(nodes.velocity[i]);
            nodes.density.push(nodes.density[i]);
            nodes.material.push(nodes.material[i]);
            nodes.body.push(nodes.body[i]);
            nodes.class.push(nodes.class[i]);
        }
    }
    if nodes.len() > u32::MAX as usize {
        return Err(CoreError::TooMany {
            what: "nodes and periodic images on one process",
            count: nodes.len(),
            limit: u32::MAX as usize,
            fix: "coarsen the lattice",
            place: None,
        });
    }
    Ok(())
}
