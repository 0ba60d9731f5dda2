//! Short-range contact between nodes (Silling & Askari 2005, §4): two nodes that are not
//! joined by a live bond repel when they come closer than
//! `d_ij = min(0.9 |X_j − X_i|, 1.35 h_ij)` (h_ij the mean of their spacings, ∛V), with
//! force density `c_s (d_ij − |y_j − y_i|)/δ · V_j` along the line between them and
//! `c_s = 15 c` of their pair. This keeps crack faces, fragments and separate bodies from
//! passing through each other.
//!
//! Candidates come from a Verlet list built on the neighbour grid in the current
//! configuration with a skin: every pair closer than `max d + skin` at the last build.
//! The list stays valid until some node has moved half a skin, then it is rebuilt into
//! buffers reserved at the start (48 candidates a node, and every cell the grid can
//! use), so rebuilds allocate only if a node gathers more than 48 close neighbours. The
//! list is stored from both ends, like the bond families, so the force is a gather.

use crate::bond_family::BondFamilies;
use crate::material::{pair_index, PairProperties};
use crate::neighbour_grid::NeighbourGrid;
use crate::nodes::Nodes;

/// "No bond" in [`ShortRangeContact::bond`].
const NO_BOND: u32 = u32::MAX;

/// Contact settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContactSettings {
    /// c_s / c, the contact stiffness relative to the micromodulus; default 15.
    pub stiffness_factor: f64,
    /// Verlet-list skin as a fraction of the node spacing; default 0.5.
    pub skin: f64,
}

impl Default for ContactSettings {
    fn default() -> Self {
        Self {
            stiffness_factor: 15.0,
            skin: 0.5,
        }
    }
}

/// The contact pair list and what rebuilding it needs.
#[derive(Debug, Clone, Default)]
pub(crate) struct ShortRangeContact {
    grid: NeighbourGrid,
    /// CSR over owned nodes.
    offsets: Vec<u32>,
    neighbour: Vec<u32>,
    /// d_ij [m].
    distance: Vec<f32>,
    /// The bond end of i whose far end is j, or [`NO_BOND`].
    bond: Vec<u32>,
    /// c_s/δ of the pair [N/m⁷].
    coefficient: Vec<f64>,
    pair: Vec<u8>,
    /// Current positions at the last build [m].
    built_at: Vec<[f64; 3]>,
    reach: f64,
    skin: f64,
    n_classes: usize,
    stamp: Vec<u32>,
    stamp_bond: Vec<u32>,
    /// Rebuilds so far.
    pub rebuilds: u64,
}

impl ShortRangeContact {
    pub fn new(
        nodes: &Nodes,
        pairs: &[PairProperties],
        n_classes: usize,
        s: ContactSettings,
    ) -> Self {
        let max_h = nodes.state.iter().map(|y| y[3].cbrt()).fold(0.0, f64::max);
        let n = nodes.len();
        let mut c = Self {
            coefficient: pairs
                .iter()
                .map(|p| s.stiffness_factor * p.micromodulus / p.horizon)
                .collect(),
            reach: 1.35 * max_h,
            skin: s.skin * max_h,
            n_classes,
            stamp: vec![u32::MAX; n],
            stamp_bond: vec![NO_BOND; n],
            grid: NeighbourGrid::with_capacity(n),
            ..Default::default()
        };
        c.offsets.reserve(nodes.n_owned + 1);
        // Room for ~48 candidates a node (about 27 within 1.85 spacings on an undeformed
        // lattice), so that rebuilds under compression rarely need to grow the list.
        let guess = 48 * nodes.n_owned;
        c.neighbour.reserve(guess);
        c.distance.reserve(guess);
        c.bond.reserve(guess);
        c.pair.reserve(guess);
        c.built_at.reserve(n);
        c
    }

    /// Whether some node moved more than half a skin since the last build.
    pub fn stale(&self, nodes: &Nodes) -> bool {
        if self.built_at.len() != nodes.len() {
            return true;
        }
        let limit = 0.25 * self.skin * self.skin;
        nodes.state.iter().zip(&self.built_at).any(|(y, b)| {
            let d = [y[0] - b[0], y[1] - b[1], y[2] - b[2]];
            d[0] * d[0] + d[1] * d[1] + d[2] * d[2] > limit
        })
    }

    /// Rebuilds the pair list in the current configuration.
    pub fn rebuild(&mut self, nodes: &Nodes, bonds: &BondFamilies) {
        let n = nodes.len();
        let radius = self.reach + self.skin;
        self.grid.rebuild(
            n,
            |i| [nodes.state[i][0], nodes.state[i][1], nodes.state[i][2]],
            radius,
        );
        self.offsets.clear();
        self.neighbour.clear();
        self.distance.clear();
        self.bond.clear();
        self.pair.clear();
        self.offsets.push(0);
        let r2 = radius * radius;
        for i in 0..nodes.n_owned {
            for k in bonds.range(i) {
                let j = bonds.neighbour[k] as usize;
                self.stamp[j] = i as u32;
                self.stamp_bond[j] = k as u32;
            }
            let yi = nodes.state[i];
            let (xi, hi) = (nodes.reference[i], yi[3].cbrt());
            let (grid, stamp, stamp_bond) = (&self.grid, &self.stamp, &self.stamp_bond);
            let (neighbour, distance, bond, pair) = (
                &mut self.neighbour,
                &mut self.distance,
                &mut self.bond,
                &mut self.pair,
            );
            grid.for_each_in_ball([yi[0], yi[1], yi[2]], radius, |j| {
                let ju = j as usize;
                if ju == i {
                    return;
                }
                let yj = nodes.state[ju];
                let d = [yj[0] - yi[0], yj[1] - yi[1], yj[2] - yi[2]];
                if d[0] * d[0] + d[1] * d[1] + d[2] * d[2] > r2 {
                    return;
                }
                let xj = nodes.reference[ju];
                let xi_len =
                    ((xj[0] - xi[0]).powi(2) + (xj[1] - xi[1]).powi(2) + (xj[2] - xi[2]).powi(2))
                        .sqrt();
                let dij = (0.9 * xi_len).min(1.35 * 0.5 * (hi + yj[3].cbrt()));
                neighbour.push(j);
                distance.push(dij as f32);
                bond.push(if stamp[ju] == i as u32 {
                    stamp_bond[ju]
                } else {
                    NO_BOND
                });
                pair.push(pair_index(
                    nodes.class[i] as usize,
                    nodes.class[ju] as usize,
                    self.n_classes,
                ) as u8);
            });
            self.offsets.push(self.neighbour.len() as u32);
        }
        // (Stamps need no reset: stamp[j] == i only ever for j in i's family, which is fixed.)
        self.built_at.clear();
        self.built_at
            .extend(nodes.state.iter().map(|y| [y[0], y[1], y[2]]));
        self.rebuilds += 1;
    }

    /// Contact force density [N/m³] on owned node `i` at `yi`; `weight` holds node i's
    /// bond weights (a live bond suppresses contact between its ends), indexed from
    /// `weight_base`.
    #[inline]
    pub fn force(
        &self,
        i: usize,
        yi: [f64; 4],
        state: &[[f64; 4]],
        weight: &[u16],
        weight_base: usize,
    ) -> [f64; 3] {
        let mut f = [0.0; 3];
        for k in self.offsets[i] as usize..self.offsets[i + 1] as usize {
            let b = self.bond[k];
            if b != NO_BOND && weight[b as usize - weight_base] != 0 {
                continue;
            }
            let yj = state[self.neighbour[k] as usize];
            let d = [yj[0] - yi[0], yj[1] - yi[1], yj[2] - yi[2]];
            let r = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
            let dij = self.distance[k] as f64;
            if r >= dij || r == 0.0 {
                continue;
            }
            let s = -self.coefficient[self.pair[k] as usize] * (dij - r) * yj[3] / r;
            for c in 0..3 {
                f[c] += s * d[c];
            }
        }
        f
    }
}
