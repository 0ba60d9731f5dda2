//! Gather → law → scatter: how every batch call to a bond or fatigue law is made. The bond
//! ends of one pair in a family are picked and their inputs gathered side by side
//! ([`Batch::gather`]), the law is called once on the batch ([`Batch::bond_batch`],
//! [`Batch::cycle_batch`]), and each result goes back to its bond end
//! ([`Batch::results`]). The step's general path, the fatigue cycle and the output
//! stress all go through here, so a law sees the same batches wherever it is called.

use std::ops::Range;

use crate::input::bond_law::{BondBatch, CycleBatch, NodeBatch};
use crate::model::pairs::PairProperties;

/// Buffers of one batch; sized once, reused for every call.
#[derive(Debug, Default)]
pub(crate) struct Batch {
    /// The bond ends picked, as given to [`Batch::gather`].
    pub index: Vec<u32>,
    /// First input column: the stretch (bond laws) or the cycle's largest stretch (fatigue).
    pub first: Vec<f64>,
    /// Second input column: |ξ| [m] (bond laws) or the cycle's least stretch (fatigue).
    pub second: Vec<f64>,
    /// Third input column: the far volume β V_j [m³] (bond laws; unused by fatigue).
    pub volume: Vec<f64>,
    /// The picked ends' state slots, one after the other.
    pub state: Vec<f64>,
    /// The node's own node-state slots (state-based laws).
    pub node: Vec<f64>,
    /// The picked ends' far node-state slots, one after the other (state-based laws).
    pub far: Vec<f64>,
    /// Scalar bond force densities [N/m⁶] the law returns.
    pub force: Vec<f64>,
    /// Break flags the law returns.
    pub broken: Vec<u8>,
}

impl Batch {
    /// Buffers for batches of up to `ends` bond ends with `slots` state slots each, each
    /// ending in 128 bytes it never writes, so that another thread's buffer never shares a
    /// written cache line with it (that sharing cost a third of the second thread's speed).
    pub fn with_capacity(ends: usize, slots: usize, node_slots: usize) -> Self {
        Self {
            index: padded(ends),
            first: padded(ends),
            second: padded(ends),
            volume: padded(ends),
            state: padded(ends * slots),
            node: padded(node_slots),
            far: padded(ends * node_slots),
            force: padded(ends),
            broken: padded(ends),
        }
    }

    /// Picks the bond ends `k` in `ends` for which `pick(k)`, gathering `inputs(k)` into
    /// the three input columns and the slots `k·stride .. k·stride + slots` of `state`;
    /// clears the outputs. Returns whether any end was picked.
    pub fn gather(
        &mut self,
        ends: Range<usize>,
        pick: impl Fn(usize) -> bool,
        inputs: impl Fn(usize) -> (f64, f64, f64),
        state: &[f64],
        stride: usize,
        slots: usize,
    ) -> bool {
        self.index.clear();
        self.index
            .extend(ends.filter(|&k| pick(k)).map(|k| k as u32));
        if self.index.is_empty() {
            return false;
        }
        self.first.clear();
        self.second.clear();
        self.volume.clear();
        self.state.clear();
        for &k in &self.index {
            let k = k as usize;
            let (a, b, v) = inputs(k);
            self.first.push(a);
            self.second.push(b);
            self.volume.push(v);
            self.state
                .extend_from_slice(&state[k * stride..k * stride + slots]);
        }
        let m = self.index.len();
        self.force.clear();
        self.force.resize(m, 0.0);
        self.broken.clear();
        self.broken.resize(m, 0);
        true
    }

    /// Sets the node's own node state and gathers the picked ends' far node state: the
    /// first `slots` of the `stride` values of node `far_of(k)` in `node_state` (node
    /// after node), and of `own`.
    pub fn gather_nodes(
        &mut self,
        own: &[f64],
        far_of: impl Fn(usize) -> usize,
        node_state: &[f64],
        (stride, slots): (usize, usize),
    ) {
        self.node.clear();
        self.node.extend_from_slice(&own[..slots]);
        self.far.clear();
        if slots == 0 {
            return;
        }
        self.far.resize(self.index.len() * slots, 0.0);
        // (Copies of a known length: a call to memcpy per bond cost 8 % of the LPS
        // plugin's step.)
        fn copy<const N: usize>(
            to: &mut [f64],
            from: &[f64],
            index: &[u32],
            far_of: impl Fn(usize) -> usize,
            stride: usize,
        ) {
            for (to, &k) in to.chunks_exact_mut(N).zip(index) {
                let j = far_of(k as usize) * stride;
                let from: &[f64; N] = from[j..j + N].try_into().expect("N slots");
                to.copy_from_slice(from);
            }
        }
        let (to, index) = (&mut self.far[..], &self.index[..]);
        match slots {
            1 => copy::<1>(to, node_state, index, far_of, stride),
            2 => copy::<2>(to, node_state, index, far_of, stride),
            3 => copy::<3>(to, node_state, index, far_of, stride),
            4 => copy::<4>(to, node_state, index, far_of, stride),
            _ => {
                for (to, &k) in to.chunks_exact_mut(slots).zip(index) {
                    let j = far_of(k as usize) * stride;
                    to.copy_from_slice(&node_state[j..j + slots]);
                }
            }
        }
    }

    /// The gathered ends as a bond law's batch for pair `p` (with the node states last
    /// given to [`Batch::gather_nodes`], or none).
    pub fn bond_batch(&mut self, p: &PairProperties) -> BondBatch<'_> {
        BondBatch {
            micromodulus: p.micromodulus,
            horizon: p.horizon,
            stretch: &self.first,
            length: &self.second,
            volume: &self.volume,
            state: &mut self.state,
            node: &self.node,
            far: &self.far,
            force: &mut self.force,
            broken: &mut self.broken,
        }
    }

    /// The gathered ends as a node batch for pair `p` (node pass: no far state; energy:
    /// the far state gathered).
    pub fn node_batch(&self, p: &PairProperties, with_far: bool) -> NodeBatch<'_> {
        NodeBatch {
            micromodulus: p.micromodulus,
            horizon: p.horizon,
            stretch: &self.first,
            length: &self.second,
            volume: &self.volume,
            state: &self.state,
            far: if with_far { &self.far } else { &[] },
        }
    }

    /// The gathered ends as a fatigue law's batch, standing for `cycles` cycles; the state
    /// is the remaining life.
    pub fn cycle_batch(&mut self, cycles: f64) -> CycleBatch<'_> {
        CycleBatch {
            cycles,
            stretch_max: &self.first,
            stretch_min: &self.second,
            life: &mut self.state,
            broken: &mut self.broken,
        }
    }

    /// Each picked end `k` with its results: its state slots after the call, its force
    /// and whether the law broke it, in the order gathered.
    pub fn results(&self, slots: usize) -> impl Iterator<Item = (usize, &[f64], f64, bool)> + '_ {
        self.index.iter().enumerate().map(move |(t, &k)| {
            (
                k as usize,
                &self.state[t * slots..(t + 1) * slots],
                self.force[t],
                self.broken[t] != 0,
            )
        })
    }
}

/// An empty vector with room for `n` values and 128 bytes more.
pub(crate) fn padded<T>(n: usize) -> Vec<T> {
    Vec::with_capacity(n + 128 / std::mem::size_of::<T>())
}
