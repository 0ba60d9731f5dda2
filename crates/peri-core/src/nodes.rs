//! Node state as a structure of arrays.
//!
//! Layout for domain decomposition: the first `n_owned` entries of every array are the
//! nodes this process integrates; entries after them are ghost copies of other processes'
//! nodes within a horizon of its region, refreshed every step. Loops that integrate or sum
//! run over owned nodes only; bond families may point at ghosts. In a single-process run
//! there are no ghosts.

/// All per-node arrays. Lengths agree by construction ([`crate::Simulation::new`]).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Nodes {
    /// How many leading entries are owned (the rest are ghosts).
    pub n_owned: usize,
    /// Global node number, stable across decompositions.
    pub global_id: Vec<u64>,
    /// Reference position X [m].
    pub reference: Vec<[f64; 3]>,
    /// Current position y = X + u [m] in `[0..3]`, node volume V [m³] in `[3]`: packed so
    /// that one gather in the bond loop fetches both.
    pub state: Vec<[f64; 4]>,
    /// Velocity [m/s].
    pub velocity: Vec<[f64; 3]>,
    /// Acceleration [m/s²] at the current positions.
    pub acceleration: Vec<[f64; 3]>,
    /// Mass density ρ [kg/m³].
    pub density: Vec<f64>,
    /// External body-force density b [N/m³].
    pub body_force: Vec<[f64; 3]>,
    /// 0 = free, k = held by constraint k − 1.
    pub constraint: Vec<u8>,
    /// Material index.
    pub material: Vec<u16>,
    /// Body index.
    pub body: Vec<u16>,
    /// Bond class (material, horizon, lattice) index.
    pub class: Vec<u8>,
    /// Least stretch of the live bonds at the previous step (0 with none).
    pub s_min: Vec<f64>,
    /// Σ_j w_ij V_j over the reference family [m³]: the denominator of damage (0 for ghosts).
    pub family_weight: Vec<f64>,
    /// For each ghost (entry `n_owned + g`), the owned node it copies.
    pub ghost_source: Vec<u32>,
    /// For each ghost, its offset from the source [m] (a periodic image; zero for a plain
    /// copy of another process's node).
    pub ghost_shift: Vec<[f64; 3]>,
}

impl Nodes {
    /// Copies positions (shifted) from each ghost's source.
    pub(crate) fn update_ghost_positions(&mut self) {
        let n = self.n_owned;
        for (g, (&src, sh)) in self.ghost_source.iter().zip(&self.ghost_shift).enumerate() {
            let y = self.state[src as usize];
            self.state[n + g] = [y[0] + sh[0], y[1] + sh[1], y[2] + sh[2], y[3]];
        }
    }

    /// Copies the least stretch from each ghost's source.
    pub(crate) fn update_ghost_stretch(&mut self) {
        let n = self.n_owned;
        for (g, &src) in self.ghost_source.iter().enumerate() {
            self.s_min[n + g] = self.s_min[src as usize];
        }
    }

    /// Number of nodes, owned and ghost.
    pub fn len(&self) -> usize {
        self.reference.len()
    }

    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.reference.is_empty()
    }

    /// Displacement u = y − X of node `i` [m].
    pub fn displacement(&self, i: usize) -> [f64; 3] {
        let (y, x) = (self.state[i], self.reference[i]);
        [y[0] - x[0], y[1] - x[1], y[2] - x[2]]
    }

    /// Volume of node `i` [m³].
    pub fn volume(&self, i: usize) -> f64 {
        self.state[i][3]
    }
}
