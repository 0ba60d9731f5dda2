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
    /// External body-force density b [N/m³] of the loads that stay constant.
    pub body_force: Vec<[f64; 3]>,
    /// 0: no load that varies in time; k: such a load of amplitude k − 1 (of the
    /// simulation's list) acts, with density `load_density`.
    pub load_amplitude: Vec<u8>,
    /// The body-force density [N/m³] at amplitude 1 of the load that varies in time.
    pub load_density: Vec<[f64; 3]>,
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
    /// For each periodic image (entry `n_owned + g`), the node it copies (owned, or in a
    /// distributed run possibly a ghost of another rank's node). Ghosts of other ranks'
    /// nodes come after the images and have none: the exchange fills them.
    pub ghost_source: Vec<u32>,
    /// For each periodic image, its offset from the source [m].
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

    /// Copies a per-node value `v` (indexed as the nodes) from each periodic image's
    /// source to the image.
    pub(crate) fn copy_to_images<T: Copy>(&self, v: &mut [T]) {
        let n = self.n_owned;
        for (g, &src) in self.ghost_source.iter().enumerate() {
            v[n + g] = v[src as usize];
        }
    }

    /// The nodes `ids` (indices into these arrays), in that order, all owned: the part of
    /// a distributed run's model that one rank keeps.
    pub(crate) fn gather(&self, ids: &[u32]) -> Nodes {
        fn pick<T: Copy>(v: &[T], ids: &[u32]) -> Vec<T> {
            ids.iter().map(|&i| v[i as usize]).collect()
        }
        Nodes {
            n_owned: ids.len(),
            global_id: pick(&self.global_id, ids),
            reference: pick(&self.reference, ids),
            state: pick(&self.state, ids),
            velocity: pick(&self.velocity, ids),
            acceleration: pick(&self.acceleration, ids),
            density: pick(&self.density, ids),
            body_force: pick(&self.body_force, ids),
            load_amplitude: pick(&self.load_amplitude, ids),
            load_density: pick(&self.load_density, ids),
            constraint: pick(&self.constraint, ids),
            material: pick(&self.material, ids),
            body: pick(&self.body, ids),
            class: pick(&self.class, ids),
            s_min: pick(&self.s_min, ids),
            family_weight: pick(&self.family_weight, ids),
            ghost_source: Vec::new(),
            ghost_shift: Vec::new(),
        }
    }

    /// Appends a ghost: a copy of another rank's node, which the exchange keeps current.
    pub(crate) fn push_ghost(&mut self, g: &GhostData) {
        self.global_id.push(g.global_id);
        self.reference.push(g.reference);
        self.state.push(g.state);
        self.velocity.push([0.0; 3]);
        self.acceleration.push([0.0; 3]);
        self.density.push(g.density);
        self.body_force.push([0.0; 3]);
        self.load_amplitude.push(0);
        self.load_density.push([0.0; 3]);
        self.constraint.push(0);
        self.material.push(g.material);
        self.body.push(g.body);
        self.class.push(g.class);
        self.s_min.push(g.s_min);
        self.family_weight.push(0.0);
    }

    /// What [`Nodes::push_ghost`] needs of node `i`.
    pub(crate) fn ghost_data(&self, i: usize) -> GhostData {
        GhostData {
            global_id: self.global_id[i],
            reference: self.reference[i],
            state: self.state[i],
            density: self.density[i],
            material: self.material[i],
            body: self.body[i],
            class: self.class[i],
            s_min: self.s_min[i],
        }
    }

    /// Drops every entry from `len` on (ghosts after the images only; capacity is kept).
    pub(crate) fn truncate(&mut self, len: usize) {
        debug_assert!(len >= self.n_owned + self.ghost_source.len());
        self.global_id.truncate(len);
        self.reference.truncate(len);
        self.state.truncate(len);
        self.velocity.truncate(len);
        self.acceleration.truncate(len);
        self.density.truncate(len);
        self.body_force.truncate(len);
        self.load_amplitude.truncate(len);
        self.load_density.truncate(len);
        self.constraint.truncate(len);
        self.material.truncate(len);
        self.body.truncate(len);
        self.class.truncate(len);
        self.s_min.truncate(len);
        self.family_weight.truncate(len);
    }

    /// Number of nodes, owned and ghost.
    pub fn len(&self) -> usize {
        self.reference.len()
    }

    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.reference.is_empty()
    }

    /// The node that entry `j` is or copies: itself when owned, else the owned node its
    /// periodic image copies ([`Self::ghost_source`]).
    pub fn source(&self, j: usize) -> usize {
        match j.checked_sub(self.n_owned) {
            Some(g) => self.ghost_source[g] as usize,
            None => j,
        }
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

/// One node as another rank holds it for a ghost.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct GhostData {
    /// Global node number.
    pub global_id: u64,
    /// Reference position X [m].
    pub reference: [f64; 3],
    /// Current position [m] and volume [m³], as [`Nodes::state`].
    pub state: [f64; 4],
    /// Mass density ρ [kg/m³].
    pub density: f64,
    /// Material index.
    pub material: u16,
    /// Body index.
    pub body: u16,
    /// Bond class index.
    pub class: u8,
    /// Least stretch of the live bonds at the previous step.
    pub s_min: f64,
}

impl GhostData {
    /// Values of one ghost in a message.
    pub const WORDS: usize = 13;

    /// Appends the node to a message (every field is exact as a double).
    pub fn pack(&self, out: &mut Vec<u8>) {
        let words = [
            self.global_id as f64,
            self.reference[0],
            self.reference[1],
            self.reference[2],
            self.state[0],
            self.state[1],
            self.state[2],
            self.state[3],
            self.density,
            self.material as f64,
            self.body as f64,
            self.class as f64,
            self.s_min,
        ];
        for w in words {
            out.extend_from_slice(&w.to_le_bytes());
        }
    }

    /// Reads the nodes of a message written by [`GhostData::pack`].
    pub fn unpack(bytes: &[u8]) -> impl Iterator<Item = GhostData> + '_ {
        bytes.chunks_exact(8 * Self::WORDS).map(|c| {
            let w = |k: usize| f64::from_le_bytes(c[8 * k..8 * k + 8].try_into().expect("8 bytes"));
            GhostData {
                global_id: w(0) as u64,
                reference: [w(1), w(2), w(3)],
                state: [w(4), w(5), w(6), w(7)],
                density: w(8),
                material: w(9) as u16,
                body: w(10) as u16,
                class: w(11) as u8,
                s_min: w(12),
            }
        })
    }
}
