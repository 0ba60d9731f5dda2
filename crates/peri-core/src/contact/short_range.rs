//! Short-range contact between nodes (Silling & Askari 2005, §4): two nodes that are not
//! joined by a live bond repel when they come closer than
//! `d_ij = min(0.9 |X_j − X_i|, 1.35 h_ij)` (h_ij the mean of their spacings, ∛V), with
//! force density `c_s (d_ij − |y_j − y_i|)/δ · V_j` along the line between them and
//! `c_s = 15 c` of their pair. This keeps crack faces, fragments and separate bodies from
//! passing through each other.
//!
//! Candidates come from a Verlet list built on a cell grid ([`HashGrid`]: dense, hashed
//! once debris flies far) in the current configuration with a skin: each node i has a half
//! skin s_i, and the lists hold every pair closer than `max d + s_i + s_j` at the last
//! build. They stay complete until some node has moved more than its s_i; then they are
//! rebuilt, chunk by chunk in parallel, into buffers reserved at the start (48 candidates
//! a node), so rebuilds allocate only if a node gathers more than 48 close neighbours.
//!
//! Every s_i is half the deck's skin, except on one rank where the fastest nodes get
//! wider ones, in proportion to their speed (up to [`SKIN_CAP`] times the half skin): the
//! few nodes of flying debris then no longer set how often every list is rebuilt. What
//! the lists hold never changes a bit of the result (see [`ShortRangeContact::force`]),
//! so the skins are free to follow the run. The pairs with a fast node are looked for
//! once, from the fast node's side, in the grid of all nodes: only the fast nodes query
//! the grid of the fast ones, whose cells the widest skin sets.
//!
//! Each node's candidates are stored in two runs: those without a live bond at the last
//! build, then those with one (and the bond's place in the node's family), each run in
//! ascending global node number, so the sums over them do not depend on how nodes are
//! numbered on a rank or laid out in the grid (a distributed run adds them in the same
//! order as one process). Inside an
//! intact body every candidate is bonded, so the second run is read only for a node that
//! has lost a bond since the last build, and once read and found to hold no broken bond,
//! not again until the node loses another: contact costs next to nothing until things
//! break.

use std::ops::Range;
use std::sync::Mutex;

use rayon::prelude::*;

use super::hash_grid::HashGrid;
use super::small_sort::sort_keys;
use crate::checkpoint::{Persist, Reader, Writer};
use crate::forces::isa::Isa;
use crate::model::bonds::family::BondFamilies;
use crate::model::bonds::neighbour_grid::bucket_sort;
use crate::model::nodes::Nodes;
use crate::model::pairs::{pair_index, PairProperties};

use crate::input::ContactSettings;
/// The candidates of one chunk of owned nodes, CSR by node of the chunk.
#[derive(Debug, Clone, Default, PartialEq)]
pub(crate) struct ChunkList {
    /// Start of each node's candidates; one more entry than nodes.
    offsets: Vec<u32>,
    /// Start of each node's bonded candidates, between its two offsets.
    bonded: Vec<u32>,
    neighbour: Vec<u32>,
    /// d_ij [m].
    distance: Vec<f32>,
    /// For a bonded candidate, the bond's place in node i's family.
    bond: Vec<u32>,
    pair: Vec<u8>,
}

/// The bond place of a candidate with no live bond to node i at the build.
const NO_BOND: u32 = u32::MAX;

/// How near, as a multiple of its contact distance, a candidate counts in a node's contact
/// stiffness: in contact, or a tenth of the distance short of it (a node moves far less
/// than that in a step), though never beyond the largest contact distance.
const NEAR: f64 = 1.1;

/// The share of nodes whose half skins stay at the deck's: the nodes faster than this
/// quantile of the speeds get wider ones, so the lists last as long as the nodes at the
/// quantile take to move half a skin.
const FAST_QUANTILE: f64 = 0.8;

/// The widest half skin, as a multiple of the deck's: a faster node still has the lists
/// rebuilt sooner, but the candidates of a node are never looked for much farther out.
const SKIN_CAP: f64 = 8.0;

/// What a chunk's build looks up: the nodes, their bonds, the grids over them, each
/// node's spacing ∛V [m] and half skin [m].
struct Lookup<'a> {
    nodes: &'a Nodes,
    bonds: &'a BondFamilies,
    /// Every node; those with a wider half skin than `base` are skipped there.
    grid: &'a HashGrid,
    /// The nodes with a wider half skin (`fast`), by their place in `fast`.
    fast_grid: &'a HashGrid,
    fast: &'a [u32],
    h: &'a [f64],
    half_skin: &'a [f64],
    /// The deck's half skin, and the widest of any node [m].
    base: f64,
    widest: f64,
    /// The largest contact distance, and a hair [m].
    reach: f64,
    /// Whether the nodes' global ids ascend with their local numbers.
    ids_ascend: bool,
    /// The vector path the build sorts and scans with.
    isa: Isa,
    /// Whether the build sorts out its candidates on AVX-512 ([`sort_out_avx512`]).
    gather: bool,
    /// The fast candidates of each owned node of the deck's skin, CSR.
    reverse: (&'a [u32], &'a [u32]),
    /// The candidates of the deck's skin of each fast node, CSR by place in `fast`.
    fast_slow: (&'a [u32], &'a [u32]),
}

/// One candidate, as stored.
#[derive(Debug, Clone, Copy)]
struct Candidate {
    neighbour: u32,
    distance: f32,
    bond: u32,
    pair: u8,
}

impl ChunkList {
    /// Whether bonded candidate `k`'s bond has broken since the build, node i's bond
    /// weights being `weight`.
    #[inline(always)]
    fn broken_since(&self, k: usize, weight: &[u16]) -> bool {
        weight[self.bond[k] as usize] == 0
    }

    fn push(&mut self, c: Candidate) {
        self.neighbour.push(c.neighbour);
        self.distance.push(c.distance);
        self.bond.push(c.bond);
        self.pair.push(c.pair);
    }

    /// Appends the candidates of `run` (its offsets unused).
    fn append(&mut self, run: &ChunkList) {
        self.neighbour.extend_from_slice(&run.neighbour);
        self.distance.extend_from_slice(&run.distance);
        self.bond.extend_from_slice(&run.bond);
        self.pair.extend_from_slice(&run.pair);
    }

    /// Empties the candidates (a scratch run).
    fn clear_run(&mut self) {
        self.neighbour.clear();
        self.distance.clear();
        self.bond.clear();
        self.pair.clear();
    }
}

/// Rebuild scratch of one worker thread.
#[derive(Debug, Default)]
struct Scratch {
    /// `stamp[j] == [i, k]` when j is in i's family at place k and their bond held at a
    /// build of node i (one cache line a neighbour).
    stamp: Vec<[u32; 2]>,
    /// The bonded candidates of the node being built (a run: its offsets unused).
    bonded: ChunkList,
    /// The points near it.
    near: Vec<u32>,
    /// The fast nodes near it, by their place in the fast list.
    near_fast: Vec<u32>,
    /// The runs of points a grid query scans.
    spans: Vec<[usize; 2]>,
    /// What the fast nodes of this thread's run found ([`ShortRangeContact::find_reverse`]),
    /// and how many each.
    fast_found: Vec<u32>,
    fast_count: Vec<u32>,
}

/// The contact pair list and what rebuilding it needs.
#[derive(Debug, Default)]
pub(crate) struct ShortRangeContact {
    grid: HashGrid,
    /// The nodes whose half skin is wider than the deck's, gridded apart.
    fast_grid: HashGrid,
    /// Their local numbers, ascending.
    fast: Vec<u32>,
    /// The fast candidates of the owned nodes of the deck's skin, found from the fast
    /// nodes' side: where each node's start, and the candidates.
    reverse_start: Vec<u32>,
    reverse: Vec<u32>,
    /// The candidates of the deck's skin of each fast node, found by the same search:
    /// where each fast node's start, and the candidates.
    fast_slow_start: Vec<u32>,
    fast_slow: Vec<u32>,
    /// Each node's half skin at the last build [m] (ghosts included): its candidates stay
    /// complete while it moves less than this.
    half_skin: Vec<f64>,
    /// Whether the half skins follow the nodes' speeds (on one rank: other ranks' nodes
    /// come as contact ghosts chosen by one radius for all).
    adaptive: bool,
    /// The owned nodes' speeds [m/s], scratch of the quantile.
    speeds: Vec<f64>,
    lists: Vec<ChunkList>,
    scratch: Vec<Mutex<Scratch>>,
    /// c_s/δ of each pair [N/m⁷], and 0 past them up to 256 (one entry for every `u8`
    /// pair number, so the vector walk gathers from it unchecked).
    coefficient: Vec<f64>,
    /// How many pairs the model has.
    n_pairs: usize,
    /// Current positions of the owned nodes at the last build [m].
    built_at: Vec<[f64; 3]>,
    /// Each node's spacing ∛V [m] (ghosts included), for the contact distances.
    spacing: Vec<f64>,
    /// The largest contact distance [m]: the lists hold every pair closer than this.
    reach: f64,
    skin: f64,
    n_classes: usize,
    /// Rebuilds so far.
    pub rebuilds: u64,
    /// Owned nodes of each chunk, one list each.
    chunk_nodes: Vec<usize>,
}

impl ShortRangeContact {
    /// `max_h` [m] is the largest node spacing ∛V of the whole model (over all ranks);
    /// with `adaptive`, fast nodes get wider skins (one rank only).
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        nodes: &Nodes,
        max_h: f64,
        pairs: &[PairProperties],
        n_classes: usize,
        s: ContactSettings,
        chunks: &[Range<usize>],
        threads: usize,
        adaptive: bool,
    ) -> Self {
        let n = nodes.len();
        // Room for ~48 candidates a node (about 27 within 1.85 spacings on an undeformed
        // lattice), so that rebuilds under compression rarely need to grow the lists.
        let lists = chunks
            .iter()
            .map(|r| {
                let m = 48 * r.len();
                ChunkList {
                    offsets: Vec::with_capacity(r.len() + 1),
                    bonded: Vec::with_capacity(r.len()),
                    neighbour: Vec::with_capacity(m),
                    distance: Vec::with_capacity(m),
                    bond: Vec::with_capacity(m),
                    pair: Vec::with_capacity(m),
                }
            })
            .collect();
        let scratch = (0..threads.max(1))
            .map(|_| {
                Mutex::new(Scratch {
                    stamp: vec![[u32::MAX, 0]; n],
                    bonded: ChunkList {
                        neighbour: Vec::with_capacity(256),
                        distance: Vec::with_capacity(256),
                        bond: Vec::with_capacity(256),
                        pair: Vec::with_capacity(256),
                        ..ChunkList::default()
                    },
                    // About 170 points in the 27 cells around a node of an undeformed
                    // lattice: room for three times that.
                    near: vec![0; 512],
                    // 125 cells: two layers around a node, as wide as a capped skin
                    // reaches.
                    near_fast: vec![0; 512],
                    spans: Vec::with_capacity(125),
                    fast_found: Vec::with_capacity(8 * nodes.n_owned / threads.max(1)),
                    fast_count: Vec::with_capacity(nodes.len() / threads.max(1) + 1),
                })
            })
            .collect();
        Self {
            grid: HashGrid::with_capacity(n),
            fast_grid: HashGrid::with_capacity(n),
            fast: Vec::with_capacity(n),
            reverse_start: Vec::with_capacity(nodes.n_owned + 1),
            // Room for eight fast candidates a node; more, and the build allocates.
            reverse: Vec::with_capacity(8 * nodes.n_owned),
            fast_slow_start: Vec::with_capacity(n + 1),
            fast_slow: Vec::with_capacity(8 * nodes.n_owned),
            half_skin: Vec::with_capacity(n),
            adaptive,
            speeds: Vec::with_capacity(nodes.n_owned),
            lists,
            scratch,
            coefficient: (0..256)
                .map(|p| {
                    pairs
                        .get(p)
                        .map_or(0.0, |p| s.stiffness_factor * p.micromodulus / p.horizon)
                })
                .collect(),
            n_pairs: pairs.len(),
            built_at: Vec::with_capacity(nodes.n_owned),
            spacing: Vec::new(),
            reach: 1.35 * max_h,
            skin: s.skin * max_h,
            n_classes,
            rebuilds: 0,
            chunk_nodes: chunks.iter().map(|r| r.len()).collect(),
        }
    }

    /// How far [m] candidates are looked for between two nodes of the deck's skin: the
    /// listed reach plus the skin.
    pub fn radius(&self) -> f64 {
        self.listed_reach() + self.skin
    }

    /// The largest contact distance and a hair, for the f32 rounding of the distances
    /// [m]: a pair is listed when closer than this plus both half skins.
    fn listed_reach(&self) -> f64 {
        self.reach * (1.0 + 1e-6)
    }

    /// Whether some owned node moved more than its half skin since the last build (ghosts
    /// move with their owners).
    pub fn stale(&self, nodes: &Nodes, chunks: &[Range<usize>]) -> bool {
        if self.built_at.len() != nodes.n_owned || self.half_skin.len() < nodes.n_owned {
            return true;
        }
        chunks.par_iter().any(|r| {
            r.clone().any(|i| {
                let (y, b, s) = (nodes.state[i], self.built_at[i], self.half_skin[i]);
                let d = [y[0] - b[0], y[1] - b[1], y[2] - b[2]];
                d[0] * d[0] + d[1] * d[1] + d[2] * d[2] > s * s
            })
        })
    }

    /// Each node's half skin for the build to come: the deck's, or (adaptive) wider for
    /// the nodes faster than the [`FAST_QUANTILE`] of the speeds, in proportion to their
    /// speed, so that they move their half skin in about the time the nodes at the
    /// quantile move the deck's; then the fast nodes' list.
    fn choose_skins(&mut self, nodes: &Nodes) {
        let base = 0.5 * self.skin;
        self.half_skin.clear();
        self.half_skin.resize(nodes.len(), base);
        self.fast.clear();
        let n = nodes.n_owned;
        if !self.adaptive || n == 0 {
            return;
        }
        self.speeds.clear();
        self.speeds.extend(
            nodes.velocity[..n]
                .iter()
                .map(|v| (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt()),
        );
        let k = ((n - 1) as f64 * FAST_QUANTILE) as usize;
        let (_, &mut quantile, _) = self.speeds.select_nth_unstable_by(k, f64::total_cmp);
        // The time the nodes at the quantile take to move a half skin (∞ at rest).
        let lasting = base / quantile;
        for (s, v) in self.half_skin[..n].iter_mut().zip(&nodes.velocity[..n]) {
            let speed = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
            // (NaN, from 0 · ∞ or a runaway node, keeps the deck's: f64::max drops it.)
            *s = (speed * lasting).max(base).min(SKIN_CAP * base);
        }
        nodes.copy_to_images(&mut self.half_skin);
        self.fast
            .extend((0..nodes.len() as u32).filter(|&i| self.half_skin[i as usize] > base));
    }

    /// Rebuilds the candidate lists in the current configuration, the grids scanned with
    /// `isa`; bonds broken by now count as absent.
    pub fn rebuild(
        &mut self,
        nodes: &Nodes,
        bonds: &BondFamilies,
        chunks: &[Range<usize>],
        isa: Isa,
    ) {
        let radius = self.radius();
        self.choose_skins(nodes);
        // A distributed run's contact ghosts change from one build to the next.
        for s in &mut self.scratch {
            let s = s.get_mut().unwrap_or_else(|e| e.into_inner());
            if s.stamp.len() < nodes.len() {
                s.stamp.resize(nodes.len(), [u32::MAX, 0]);
            }
        }
        self.grid.rebuild(
            nodes.len(),
            |i| [nodes.state[i][0], nodes.state[i][1], nodes.state[i][2]],
            radius,
            isa,
        );
        let (base, reach) = (0.5 * self.skin, self.listed_reach());
        self.find_reverse(nodes, base, reach);
        let widest = self
            .fast
            .iter()
            .map(|&i| self.half_skin[i as usize])
            .fold(base, f64::max);
        let fast = &self.fast;
        self.fast_grid.rebuild(
            fast.len(),
            |k| {
                let y = nodes.state[fast[k] as usize];
                [y[0], y[1], y[2]]
            },
            reach + base + widest,
            isa,
        );
        // One cube root a node, not one a candidate pair.
        self.spacing.clear();
        self.spacing.extend(nodes.state.iter().map(|y| y[3].cbrt()));
        let (scratch, n_classes) = (&self.scratch, self.n_classes);
        let at = Lookup {
            nodes,
            bonds,
            grid: &self.grid,
            fast_grid: &self.fast_grid,
            fast,
            h: &self.spacing,
            half_skin: &self.half_skin,
            base,
            widest,
            reach,
            ids_ascend: nodes.global_id.windows(2).all(|w| w[0] < w[1]),
            isa,
            // (The gathers' i32 offsets 3·j into the reference positions must fit.)
            gather: cfg!(target_arch = "x86_64")
                && isa == Isa::Avx512
                && 3 * nodes.len() < i32::MAX as usize,
            reverse: (&self.reverse_start, &self.reverse),
            fast_slow: (&self.fast_slow_start, &self.fast_slow),
        };
        self.lists.par_iter_mut().zip(chunks).for_each(|(list, r)| {
            let t = rayon::current_thread_index().unwrap_or(0) % scratch.len();
            // Each thread takes its own scratch, so the lock is never contended.
            let mut guard = scratch[t].lock().unwrap_or_else(|e| e.into_inner());
            build_chunk(list, r.clone(), &at, n_classes, &mut guard);
        });
        self.built_at.clear();
        self.built_at.extend(
            nodes.state[..nodes.n_owned]
                .iter()
                .map(|y| [y[0], y[1], y[2]]),
        );
        self.rebuilds += 1;
    }

    /// The fast candidates of the owned nodes of the deck's skin (half skin `base` [m],
    /// largest contact distance and a hair `reach` [m]), found by querying the grid of all
    /// nodes around each fast node: a node of the deck's skin then never queries the fast
    /// nodes' grid, whose cells are as wide as the widest skin needs (that query cost a
    /// third of the fracture bench's builds).
    fn find_reverse(&mut self, nodes: &Nodes, base: f64, reach: f64) {
        self.reverse_start.clear();
        self.reverse.clear();
        self.fast_slow_start.clear();
        self.fast_slow.clear();
        if self.fast.is_empty() {
            return;
        }
        let n = nodes.n_owned;
        // The fast nodes in as many runs as threads, each searched by one into its scratch,
        // then joined in order.
        let (grid, skin, fast) = (&self.grid, &self.half_skin, &self.fast);
        let per = fast.len().div_ceil(self.scratch.len());
        self.scratch.par_iter().enumerate().for_each(|(t, s)| {
            let mut guard = s.lock().unwrap_or_else(|e| e.into_inner());
            let s = &mut *guard;
            s.fast_found.clear();
            s.fast_count.clear();
            for &j in fast.iter().skip(t * per).take(per) {
                let y = nodes.state[j as usize];
                // Every pair closer than the reach and both half skins.
                let radius = reach + skin[j as usize] + base;
                let m = grid.near([y[0], y[1], y[2]], radius, &mut s.near, &mut s.spans);
                let before = s.fast_found.len();
                s.fast_found
                    .extend(s.near[..m].iter().filter(|&&i| skin[i as usize] <= base));
                s.fast_count.push((s.fast_found.len() - before) as u32);
            }
        });
        self.fast_slow_start.push(0);
        for s in &mut self.scratch {
            let s = s.get_mut().unwrap_or_else(|e| e.into_inner());
            for &c in &s.fast_count {
                let at = self.fast_slow_start[self.fast_slow_start.len() - 1];
                self.fast_slow_start.push(at + c);
            }
            self.fast_slow.extend_from_slice(&s.fast_found);
        }
        // The owned nodes each fast node found take it as a candidate, by node.
        let (fast, start, found) = (&self.fast, &self.fast_slow_start, &self.fast_slow);
        let pairs = (0..fast.len()).flat_map(move |k| {
            found[start[k] as usize..start[k + 1] as usize]
                .iter()
                .filter(move |&&i| (i as usize) < n)
                .map(move |&i| (i as usize, fast[k]))
        });
        // (No more pairs than the fast nodes found.)
        self.reverse.resize(found.len(), 0);
        let reverse = &mut self.reverse;
        bucket_sort(&mut self.reverse_start, n, pairs, |k, j| reverse[k] = j);
        self.reverse.truncate(self.reverse_start[n] as usize);
    }

    /// The candidate list of chunk `c`.
    #[inline]
    pub fn list(&self, c: usize) -> &ChunkList {
        &self.lists[c]
    }

    /// Visits the contacts of node `q.li` of `q.list` (at `q.yi`) closer than `q.near` ×
    /// their contact distance, in ascending global id (`q.gid`): calls `f(j, overlap d − r
    /// [m] (negative short of contact), coefficient c_s/δ [N/m⁷], y_j − y_i [m], r [m])`.
    /// `q.weight` holds node i's bond weights; `q.broke` says whether its bonded run may
    /// hold a candidate whose bond has broken since the last build (else that run is
    /// skipped unread). The candidates are screened by r² a block of eight at a time, so
    /// only those that pass are merged.
    ///
    /// A bond that broke before the build put its pair in the unbonded run, one that broke
    /// since is in the bonded run: the two are merged by global id, so the sums are the
    /// same bits whenever the lists were built (any skin, any rank count). The portable
    /// path; [`Self::force_avx512`] does the same eight candidates at a time.
    #[inline]
    fn for_each_near(&self, q: Query<'_>, mut f: impl FnMut(usize, f64, f64, [f64; 3], f64)) {
        let Query {
            list,
            li,
            yi,
            state,
            gid,
            weight,
            broke,
            near,
        } = q;
        let (reach, coefficient) = (self.reach, &self.coefficient[..]);
        // Most candidates are well out of reach: they are told apart by r² alone, with a
        // margin far wider than the round-off of r and of the square, so the test on r in
        // `visit` decides every case it would decide alone.
        let rr_within = |k: usize| {
            let yj = state[list.neighbour[k] as usize];
            let d = [yj[0] - yi[0], yj[1] - yi[1], yj[2] - yi[2]];
            let rr = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
            // Not beyond the reach the lists are complete to, so that what is counted
            // does not depend on when they were built.
            let within = (near * list.distance[k] as f64).min(reach);
            (d, rr, within)
        };
        let out_of_reach = |rr: f64, within: f64| rr > within * within * (1.0 + 1e-12);
        let screened = |k: usize| {
            let (_, rr, within) = rr_within(k);
            !out_of_reach(rr, within)
        };
        let mut visit = |k: usize| {
            let (d, rr, within) = rr_within(k);
            if out_of_reach(rr, within) {
                return;
            }
            let r = rr.sqrt();
            if r < within && r != 0.0 {
                let j = list.neighbour[k] as usize;
                f(
                    j,
                    list.distance[k] as f64 - r,
                    coefficient[list.pair[k] as usize],
                    d,
                    r,
                );
            }
        };
        // The candidates of `k..end` that pass the screen, as a mask of the (up to) eight
        // from k.
        let block = |k: usize, end: usize| -> u32 {
            (k..end.min(k + 8))
                .filter(|&c| screened(c))
                .fold(0, |mask, c| mask | 1 << (c - k))
        };
        let (a, m) = (list.offsets[li] as usize, list.bonded[li] as usize);
        let mut free = Passing::new(a..m, block);
        if !broke {
            while let Some(p) = free.next(block) {
                visit(p);
            }
            return;
        }
        let e = list.offsets[li + 1] as usize;
        let key = |k: usize| {
            let j = list.neighbour[k];
            (gid[j as usize], j)
        };
        // Only the candidates that pass the screen are merged by global id: the others
        // add nothing wherever they would fall in the order. Of the bonded, those whose
        // bond has broken since.
        let mut bonded = Passing::new(m..e, block);
        let mut next_bonded =
            || std::iter::from_fn(|| bonded.next(block)).find(|&q| list.broken_since(q, weight));
        let (mut p, mut q) = (free.next(block), next_bonded());
        loop {
            match (p, q) {
                (Some(pk), _) if q.is_none_or(|qk| key(pk) < key(qk)) => {
                    visit(pk);
                    p = free.next(block);
                }
                (_, Some(qk)) => {
                    visit(qk);
                    q = next_bonded();
                }
                _ => break,
            }
        }
    }

    /// Contact force density [N/m³] on node `li` of `list` at `yi` (see
    /// [`Self::for_each_near`] for `weight` and `broke`), its contact stiffness per unit
    /// volume Σ_j (c_s/δ) V_j [N/m⁴] over the candidates in contact or within a tenth of
    /// their contact distance of it (those that can press on it in the next step), and
    /// whether its bonded run is clean: read (`broke`), it held no candidate whose bond has
    /// broken, so until the node loses another bond the run adds nothing and need not be
    /// read again.
    #[inline]
    #[allow(clippy::too_many_arguments)]
    pub fn force(
        &self,
        list: &ChunkList,
        li: usize,
        yi: [f64; 4],
        (state, gid): (&[[f64; 4]], &[u64]),
        weight: &[u16],
        broke: (bool, Isa),
    ) -> ([f64; 3], f64, bool) {
        let q = Query {
            list,
            li,
            yi,
            state,
            gid,
            weight,
            broke: broke.0,
            near: NEAR,
        };
        #[cfg(target_arch = "x86_64")]
        if broke.1 == Isa::Avx512 {
            // SAFETY: the CPU was found to have AVX-512 (and AVX2) before the kernel was
            // given the path; node li is in the list, and node i in the state.
            if let Some(found) = unsafe { self.force_avx512(q) } {
                return found;
            }
        }
        let (mut f, mut stiffness) = ([0.0; 3], 0.0);
        self.for_each_near(q, |j, o, c, d, r| {
            let v = state[j][3];
            stiffness += c * v;
            if o > 0.0 {
                let s = -c * o * v / r;
                for a in 0..3 {
                    f[a] += s * d[a];
                }
            }
        });
        let mut bonded = list.bonded[li] as usize..list.offsets[li + 1] as usize;
        let clean = !broke.0 || !bonded.any(|k| list.broken_since(k, weight));
        (f, stiffness, clean)
    }

    /// [`Self::force`] on AVX-512, eight candidates at a time: each block's contributions
    /// (c_s/δ V_j to the stiffness, the force density) are computed side by side by the
    /// IEEE operations of the scalar walk, a candidate out of contact giving +0, and added
    /// to the sums in the scalar walk's order: a node that lost no bond since the build
    /// adds its unbonded run's as they come (a +0 leaves a sum that starts at +0 unchanged,
    /// bit for bit); one that did keeps those in contact of each run (of the bonded run,
    /// those whose bond has broken) and adds them merged by global id. No branch on each
    /// candidate: the scalar walk's test of every candidate that passed the screen, with
    /// its square root and division, was much of the fracture bench's contact time.
    /// `None` where a run has more candidates in contact than the merge keeps room for;
    /// else also whether the bonded run is clean (as [`Self::force`]).
    ///
    /// # Safety
    /// The CPU must have AVX-512F and AVX2; node `q.li` is in `q.list` and `q.state` is
    /// not empty.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx512f,avx2")]
    unsafe fn force_avx512(&self, q: Query<'_>) -> Option<([f64; 3], f64, bool)> {
        use crate::forces::pmb_x86::offsets8;
        use std::arch::x86_64::*;
        // (Broadcast from the coordinates one by one: loaded whole, y_i waits for the
        // caller's stores of its halves.)
        let y = [0, 1, 2].map(|c| _mm512_set1_pd(q.yi[c]));
        let Query {
            list,
            li,
            state,
            gid,
            weight,
            broke,
            near,
            ..
        } = q;
        let table: &[f64; 256] = self.coefficient.as_slice().try_into().ok()?;
        let (near, reach) = (_mm512_set1_pd(near), _mm512_set1_pd(self.reach));
        let (margin, zero) = (_mm512_set1_pd(1.0 + 1e-12), _mm512_setzero_pd());
        let sign = _mm512_set1_epi64(i64::MIN);
        let len = list
            .neighbour
            .len()
            .min(list.distance.len())
            .min(list.pair.len());
        // `block!(k, lanes, parts)`: the contributions of candidates k..k + 8 of `lanes`
        // (one bit each) into `parts`, those out of contact +0 (the stiffness's and the
        // force's x, y, z); the candidates in contact. A macro, so that both runs' loops
        // have it inline.
        macro_rules! block {
            ($k:expr, $lanes:expr, $parts:expr) => {{
                let (k, lanes, parts): (usize, u8, &mut [[f64; 8]; 4]) = ($k, $lanes, $parts);
                // SAFETY: a block inside the list reads bounds-checked subslices; one at
                // its end, masked loads of the candidates left, the lanes past them from
                // node 0; the rows are read through bounds-checked indices; the
                // coefficients are gathered by pair number, a `u8`, from a table of 256.
                unsafe {
                    let mut at = [0u32; 16];
                    let (nb, dij, pair): (&[u32], __m256, __m128i) = if k + 8 <= len {
                        let dij = _mm256_loadu_ps(list.distance[k..k + 8].as_ptr());
                        let pair = list.pair[k..k + 8].as_ptr() as *const __m128i;
                        (&list.neighbour[k..k + 8], dij, _mm_loadl_epi64(pair))
                    } else {
                        let left = len - k;
                        let m = (1u16 << left) - 1;
                        let nb = list.neighbour.as_ptr().add(k) as *const i32;
                        let nb = _mm512_maskz_loadu_epi32(m, nb);
                        _mm512_storeu_si512(at.as_mut_ptr() as *mut _, nb);
                        let dij = _mm512_maskz_loadu_ps(m, list.distance.as_ptr().add(k));
                        let mut pair = [0u8; 16];
                        pair[..left].copy_from_slice(&list.pair[k..len]);
                        let pair = _mm_loadu_si128(pair.as_ptr() as *const __m128i);
                        (&at[..8], _mm512_castps512_ps256(dij), pair)
                    };
                    let (d, v, rr) = offsets8!(state, nb, 0, y);
                    let dij = _mm512_cvtps_pd(dij);
                    let within = _mm512_min_pd(_mm512_mul_pd(near, dij), reach);
                    let bound = _mm512_mul_pd(_mm512_mul_pd(within, within), margin);
                    // The scalar screen (NaN passes), then `r < within && r != 0`.
                    let passed = _mm512_cmp_pd_mask::<_CMP_NGT_UQ>(rr, bound) & lanes;
                    let mut visit = 0;
                    if passed != 0 {
                        let r = _mm512_sqrt_pd(rr);
                        visit = passed
                            & _mm512_cmp_pd_mask::<_CMP_LT_OQ>(r, within)
                            & _mm512_cmp_pd_mask::<_CMP_NEQ_UQ>(r, zero);
                        if visit != 0 {
                            let p = _mm256_cvtepu8_epi32(pair);
                            let c = _mm512_i32gather_pd::<8>(p, table.as_ptr());
                            let o = _mm512_sub_pd(dij, r);
                            let pushes = visit & _mm512_cmp_pd_mask::<_CMP_GT_OQ>(o, zero);
                            let c_bits = _mm512_xor_si512(_mm512_castpd_si512(c), sign);
                            let minus_c = _mm512_castsi512_pd(c_bits);
                            let s = _mm512_mul_pd(_mm512_mul_pd(minus_c, o), v);
                            let s = _mm512_div_pd(s, r);
                            let cv = _mm512_maskz_mul_pd(visit, c, v);
                            _mm512_storeu_pd(parts[0].as_mut_ptr(), cv);
                            for a in 0..3 {
                                let sd = _mm512_maskz_mul_pd(pushes, s, d[a]);
                                _mm512_storeu_pd(parts[a + 1].as_mut_ptr(), sd);
                            }
                        }
                    }
                    visit
                }
            }};
        }
        let lanes_of = |k: usize, end: usize| ((1u16 << (end - k).min(8)) - 1) as u8;
        let (mut f, mut stiffness) = ([0.0; 3], 0.0);
        let mut add = |p: [f64; 4]| {
            stiffness += p[0];
            for a in 0..3 {
                f[a] += p[a + 1];
            }
        };
        let (a, m, e) = (
            list.offsets[li] as usize,
            list.bonded[li] as usize,
            list.offsets[li + 1] as usize,
        );
        // The lanes of bonded block k whose bond weighs 0.
        let broken_lanes = |k: usize, lanes: u8| -> u8 {
            let lanes = u16::from(lanes);
            // SAFETY: the masked load reads the block's candidates in the list, whose bond
            // places are in node i's family.
            unsafe {
                let place =
                    _mm512_maskz_loadu_epi32(lanes, list.bond.as_ptr().add(k) as *const i32);
                (lanes & !live_at(weight, place, lanes)) as u8
            }
        };
        let mut parts = [[0.0; 8]; 4];
        if !broke {
            for k in (a..m).step_by(8) {
                // Only the lanes in contact: the others' +0 would leave the sums as they
                // are (never −0, as they start at +0).
                let mut visit = block!(k, lanes_of(k, m), &mut parts);
                while visit != 0 {
                    add(parts.map(|p| p[visit.trailing_zeros() as usize]));
                    visit &= visit - 1;
                }
            }
            return Some((f, stiffness, true));
        }
        // Each run's candidates in contact, in order: (place in the list, contributions).
        const ROOM: usize = 64;
        let mut kept = [[std::mem::MaybeUninit::<(u32, [f64; 4])>::uninit(); ROOM]; 2];
        let (mut n, mut clean) = ([0usize; 2], true);
        for (run, ks) in [(0, a..m), (1, m..e)] {
            for k in ks.clone().step_by(8) {
                let mut lanes = lanes_of(k, ks.end);
                if run == 1 {
                    // Of the bonded, those whose bond has broken since the build.
                    lanes = broken_lanes(k, lanes);
                    if lanes == 0 {
                        continue;
                    }
                    clean = false;
                }
                let mut visit = block!(k, lanes, &mut parts);
                if n[run] + visit.count_ones() as usize > ROOM {
                    return None;
                }
                while visit != 0 {
                    let l = visit.trailing_zeros() as usize;
                    visit &= visit - 1;
                    kept[run][n[run]].write(((k + l) as u32, parts.map(|p| p[l])));
                    n[run] += 1;
                }
            }
        }
        let key = |k: u32| {
            let j = list.neighbour[k as usize];
            (gid[j as usize], j)
        };
        // SAFETY: the first n[run] of each run were written.
        let kept = |run: usize, i: usize| unsafe { kept[run][i].assume_init() };
        let (mut p, mut b) = (0, 0);
        while p < n[0] || b < n[1] {
            if b == n[1] || (p < n[0] && key(kept(0, p).0) < key(kept(1, b).0)) {
                add(kept(0, p).1);
                p += 1;
            } else {
                add(kept(1, b).1);
                b += 1;
            }
        }
        Some((f, stiffness, clean))
    }

    /// Σ_j ½ (c_s/δ) (d_ij − r)² V_j [J/m³] over node `li`'s active contacts: times V_i and
    /// halved (each pair is seen from both ends), node i's share of the contact energy.
    pub fn energy_density(
        &self,
        list: &ChunkList,
        li: usize,
        yi: [f64; 4],
        (state, gid): (&[[f64; 4]], &[u64]),
        weight: &[u16],
    ) -> f64 {
        let mut e = 0.0;
        let q = Query {
            list,
            li,
            yi,
            state,
            gid,
            weight,
            broke: true,
            near: 1.0,
        };
        self.for_each_near(q, |j, o, c, _, _| {
            e += 0.5 * c * o * o * state[j][3];
        });
        e
    }
}

/// One node's visit of its contact candidates ([`ShortRangeContact::for_each_near`]):
/// node `li` of `list` at `yi`, every node's state and global id, node i's bond weights,
/// whether it lost a bond since the last build, and the reach as a multiple of the contact
/// distance.
#[derive(Clone, Copy)]
struct Query<'q> {
    list: &'q ChunkList,
    li: usize,
    yi: [f64; 4],
    state: &'q [[f64; 4]],
    gid: &'q [u64],
    weight: &'q [u16],
    broke: bool,
    near: f64,
}

/// A walk over the candidates of a range that pass the screen, in order, a block of eight
/// at a time (the block's mask from `block(k, end)`).
struct Passing {
    /// The first candidate of the block at hand, and the end of the range.
    k: usize,
    end: usize,
    /// The block's candidates not yet returned that passed, one bit each from k.
    mask: u32,
}

impl Passing {
    #[inline(always)]
    fn new(ks: Range<usize>, block: impl Fn(usize, usize) -> u32) -> Self {
        let mask = if ks.is_empty() {
            0
        } else {
            block(ks.start, ks.end)
        };
        Self {
            k: ks.start,
            end: ks.end,
            mask,
        }
    }

    /// The next candidate that passed, if any.
    #[inline(always)]
    fn next(&mut self, block: impl Fn(usize, usize) -> u32) -> Option<usize> {
        while self.mask == 0 {
            self.k += 8;
            if self.k >= self.end {
                return None;
            }
            self.mask = block(self.k, self.end);
        }
        let l = self.mask.trailing_zeros() as usize;
        self.mask &= self.mask - 1;
        Some(self.k + l)
    }
}

/// Builds one chunk's list: for each node, its unbonded candidates, then its bonded ones.
#[allow(clippy::too_many_arguments)]
fn build_chunk(
    list: &mut ChunkList,
    r: Range<usize>,
    at: &Lookup<'_>,
    n_classes: usize,
    s: &mut Scratch,
) {
    let Lookup { nodes, bonds, .. } = *at;
    list.offsets.clear();
    list.bonded.clear();
    list.neighbour.clear();
    list.distance.clear();
    list.bond.clear();
    list.pair.clear();
    list.offsets.push(0);
    for i in r {
        let family = bonds.range(i);
        let weights = &bonds.weight[family.clone()];
        // Only the live bonds are stamped (in debris, most are broken); a stamp left from
        // an earlier build of node i names one of its bonds, whose weight tells below
        // whether it still holds.
        for (k, (&j, &w)) in bonds.neighbour[family].iter().zip(weights).enumerate() {
            if w != 0 {
                s.stamp[j as usize] = [i as u32, k as u32];
            }
        }
        s.bonded.clear_run();
        let found = near(at, i, s);
        // In ascending global id; periodic images share their node's id, and their local
        // numbers tell them apart. Where the ids ascend with the local numbers (one rank,
        // no images), those alone give the order.
        let gid = &nodes.global_id;
        match at.ids_ascend {
            true => sort_keys(&mut s.near[..found], at.isa),
            false => s.near[..found].sort_unstable_by_key(|&j| (gid[j as usize], j)),
        }
        let (near, stamp, bonded) = (&s.near[..found], &s.stamp, &mut s.bonded);
        match at.gather {
            // SAFETY: the CPU has AVX-512 (the path was chosen for it), and every candidate
            // is one of the nodes, fewer than the gathers address.
            #[cfg(target_arch = "x86_64")]
            true => unsafe {
                sort_out_avx512(list, bonded, near, i, at, weights, stamp, n_classes)
            },
            _ => sort_out(list, bonded, near, i, at, weights, stamp, n_classes),
        }
        list.bonded.push(list.neighbour.len() as u32);
        list.append(bonded);
        list.offsets.push(list.neighbour.len() as u32);
    }
    // (Stamps need no reset: stamp[j][0] == i only ever for j in i's family, at the place
    // stamped (families are fixed), and the weight there says whether the bond holds.)
}

/// [`build_chunk`]'s sorting out of node i's candidates `near` (in order) into the
/// list's unbonded run and `bonded`, with their contact distances d_ij, bond places and
/// pair numbers: `stamp` tells which are i's live bonds (`weights` its family's).
#[allow(clippy::too_many_arguments)]
fn sort_out(
    list: &mut ChunkList,
    bonded: &mut ChunkList,
    near: &[u32],
    i: usize,
    at: &Lookup<'_>,
    weights: &[u16],
    stamp: &[[u32; 2]],
    n_classes: usize,
) {
    let (nodes, h) = (at.nodes, at.h);
    let (xi, hi) = (nodes.reference[i], h[i]);
    for &j in near {
        let ju = j as usize;
        let [owner, place] = stamp[ju];
        // A live bond to j (a broken one is as good as none).
        let held = owner == i as u32 && weights[place as usize] != 0;
        let xj = nodes.reference[ju];
        let xi_len =
            ((xj[0] - xi[0]).powi(2) + (xj[1] - xi[1]).powi(2) + (xj[2] - xi[2]).powi(2)).sqrt();
        let dij = (0.9 * xi_len).min(1.35 * 0.5 * (hi + h[ju]));
        let c = Candidate {
            neighbour: j,
            distance: dij as f32,
            bond: if held { place } else { NO_BOND },
            pair: pair_index(nodes.class[i] as usize, nodes.class[ju] as usize, n_classes) as u8,
        };
        // The unbonded candidates go straight to the list, the bonded after them.
        if held {
            bonded.push(c);
        } else {
            list.push(c);
        }
    }
}

/// The lanes of `lanes` whose bond place in `place` holds a live bond of the family
/// whose weights are `weight` (a weight not 0): gathered as 32 bits from each place, the
/// weight its low half, but for the family's last place, whose high half would lie past
/// the family: that one is read alone.
///
/// # Safety
/// The CPU must have AVX-512F; every place of `lanes` must be in the family (the one read
/// alone is bounds-checked, the gathered ones are not).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
#[inline]
unsafe fn live_at(weight: &[u16], place: std::arch::x86_64::__m512i, lanes: u16) -> u16 {
    use std::arch::x86_64::*;
    let last = _mm512_set1_epi32(weight.len().saturating_sub(1) as i32);
    let inside = _mm512_mask_cmplt_epu32_mask(lanes, place, last);
    // SAFETY: the gather reads 4 bytes from places below the family's last, so inside it.
    let w = unsafe {
        _mm512_mask_i32gather_epi32::<2>(
            _mm512_setzero_si512(),
            inside,
            place,
            weight.as_ptr() as *const i32,
        )
    };
    let mut live = _mm512_mask_test_epi32_mask(inside, w, _mm512_set1_epi32(0xffff));
    let mut alone = lanes & !inside;
    if alone != 0 {
        let mut at = [0u32; 16];
        // SAFETY: the store writes a local array of 16 u32.
        unsafe { _mm512_storeu_si512(at.as_mut_ptr() as *mut _, place) };
        while alone != 0 {
            let l = alone.trailing_zeros() as usize;
            alone &= alone - 1;
            live |= u16::from(weight[at[l] as usize] != 0) << l;
        }
    }
    live
}

/// [`build_chunk`]'s sorting out of node i's candidates `near` (in order) into the
/// list's unbonded run and `bonded`, sixteen at a time on AVX-512: each lane does
/// [`sort_out`]'s IEEE operations for d_ij (so the same bits), and takes the same bond
/// place and pair number. The stamps, spacings and reference positions are gathered; a
/// bond's weight is gathered as 32 bits from its place and a class as 32 bits from its
/// node, except where that would read past the family or the classes (the family's last
/// place, the last three nodes): those are read alone.
///
/// # Safety
/// The CPU must have AVX-512F and AVX2, every candidate must be a node (below
/// `at.nodes.len()`), and 3 · `at.nodes.len()` must fit an i32.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx2")]
#[allow(clippy::too_many_arguments)]
unsafe fn sort_out_avx512(
    list: &mut ChunkList,
    bonded: &mut ChunkList,
    near: &[u32],
    i: usize,
    at: &Lookup<'_>,
    weights: &[u16],
    stamp: &[[u32; 2]],
    n_classes: usize,
) {
    use std::arch::x86_64::*;
    let nodes = at.nodes;
    let (xi, hi, class) = (nodes.reference[i], at.h[i], &nodes.class);
    let reference = nodes.reference.as_ptr() as *const f64;
    let last_class = class.len().saturating_sub(3) as i32;
    let ci = _mm512_set1_epi32(i32::from(class[i]));
    for run in [&mut *list, &mut *bonded] {
        run.neighbour.reserve(near.len());
        run.distance.reserve(near.len());
        run.bond.reserve(near.len());
        run.pair.reserve(near.len());
    }
    // SAFETY: the loads read the candidates in `near` (masked past them); the gathers read
    // the nodes' reference positions, spacings and stamps at candidates, which are nodes
    // (the caller's to vouch for), weights at places inside the family and classes at
    // nodes whose four bytes lie inside the classes; each compressed store writes as many
    // elements as its vector reserved room for.
    unsafe {
        // d_ij of the eight candidates `j` (lanes `m`), as f32.
        let distance = |j: __m256i, m: u8| -> __m256 {
            let j3 = _mm256_mullo_epi32(j, _mm256_set1_epi32(3));
            let zero = _mm512_setzero_pd();
            let coordinate = |c: usize| {
                let x = _mm512_mask_i32gather_pd::<8>(zero, m, j3, reference.add(c));
                _mm512_sub_pd(x, _mm512_set1_pd(xi[c]))
            };
            let (dx, dy, dz) = (coordinate(0), coordinate(1), coordinate(2));
            let rr = _mm512_add_pd(
                _mm512_add_pd(_mm512_mul_pd(dx, dx), _mm512_mul_pd(dy, dy)),
                _mm512_mul_pd(dz, dz),
            );
            let hj = _mm512_mask_i32gather_pd::<8>(zero, m, j, at.h.as_ptr());
            let d = _mm512_min_pd(
                _mm512_mul_pd(_mm512_set1_pd(0.9), _mm512_sqrt_pd(rr)),
                _mm512_mul_pd(
                    _mm512_set1_pd(1.35 * 0.5),
                    _mm512_add_pd(_mm512_set1_pd(hi), hj),
                ),
            );
            _mm512_cvtpd_ps(d)
        };
        // The stamps [owner, place] of the eight candidates `j`, as two vectors.
        let stamps = |j: __m256i, m: u8| -> (__m256i, __m256i) {
            let both = _mm512_mask_i32gather_epi64::<8>(
                _mm512_setzero_si512(),
                m,
                j,
                stamp.as_ptr() as *const i64,
            );
            (
                _mm512_cvtepi64_epi32(both),
                _mm512_cvtepi64_epi32(_mm512_srli_epi64::<32>(both)),
            )
        };
        let join =
            |lo: __m256i, hi: __m256i| _mm512_inserti64x4::<1>(_mm512_castsi256_si512(lo), hi);
        let low_bits = |v: __m512i, bits: i32| _mm512_and_si512(v, _mm512_set1_epi32(bits));
        for k in (0..near.len()).step_by(16) {
            let m = ((1u32 << (near.len() - k).min(16)) - 1) as u16;
            let j = _mm512_maskz_loadu_epi32(m, near.as_ptr().add(k) as *const i32);
            let (jl, jh) = (_mm512_castsi512_si256(j), _mm512_extracti64x4_epi64::<1>(j));
            let (ml, mh) = (m as u8, (m >> 8) as u8);
            let dij = _mm512_castpd_ps(_mm512_insertf64x4::<1>(
                _mm512_castps_pd(_mm512_castps256_ps512(distance(jl, ml))),
                _mm256_castps_pd(distance(jh, mh)),
            ));
            let ((owner_l, place_l), (owner_h, place_h)) = (stamps(jl, ml), stamps(jh, mh));
            let (owner, place) = (join(owner_l, owner_h), join(place_l, place_h));
            // A live bond to j: stamped by node i, at a place whose weight is not 0.
            let mine = _mm512_mask_cmpeq_epi32_mask(m, owner, _mm512_set1_epi32(i as i32));
            let held = live_at(weights, place, mine);
            // The pair numbers: a · n − a (a + 1)/2 + b of a ≤ b the two classes.
            let gathered = _mm512_mask_cmplt_epu32_mask(m, j, _mm512_set1_epi32(last_class));
            let cj = _mm512_mask_i32gather_epi32::<1>(
                _mm512_setzero_si512(),
                gathered,
                j,
                class.as_ptr() as *const i32,
            );
            let mut cj = low_bits(cj, 0xff);
            let mut alone = m & !gathered;
            while alone != 0 {
                let l = alone.trailing_zeros() as usize;
                alone &= alone - 1;
                let c = _mm512_set1_epi32(i32::from(class[near[k + l] as usize]));
                cj = _mm512_mask_mov_epi32(cj, 1 << l, c);
            }
            let (a, b) = (_mm512_min_epu32(ci, cj), _mm512_max_epu32(ci, cj));
            let a1 = _mm512_add_epi32(a, _mm512_set1_epi32(1));
            let pair = _mm512_add_epi32(
                _mm512_sub_epi32(
                    _mm512_mullo_epi32(a, _mm512_set1_epi32(n_classes as i32)),
                    _mm512_srli_epi32::<1>(_mm512_mullo_epi32(a, a1)),
                ),
                b,
            );
            let bond = _mm512_mask_blend_epi32(held, _mm512_set1_epi32(NO_BOND as i32), place);
            for (run, lanes) in [(&mut *list, m & !held), (&mut *bonded, held)] {
                let (n, count) = (run.neighbour.len(), lanes.count_ones() as usize);
                _mm512_mask_compressstoreu_epi32(
                    run.neighbour.as_mut_ptr().add(n) as *mut i32,
                    lanes,
                    j,
                );
                _mm512_mask_compressstoreu_ps(run.distance.as_mut_ptr().add(n), lanes, dij);
                _mm512_mask_compressstoreu_epi32(
                    run.bond.as_mut_ptr().add(n) as *mut i32,
                    lanes,
                    bond,
                );
                let mut bytes = [0u8; 16];
                let packed = _mm512_cvtepi32_epi8(_mm512_maskz_compress_epi32(lanes, pair));
                _mm_storeu_si128(bytes.as_mut_ptr() as *mut __m128i, packed);
                run.neighbour.set_len(n + count);
                run.distance.set_len(n + count);
                run.bond.set_len(n + count);
                run.pair.extend_from_slice(&bytes[..count]);
            }
        }
    }
}

/// Puts node i's candidates at the start of `s.near` and returns how many: every node j
/// closer than the reach plus s_i + s_j. A node of the deck's skin finds those of the
/// deck's skin in the grid of all, and its fast ones were found from their side
/// ([`ShortRangeContact::find_reverse`]); a fast node's of the deck's skin were found by
/// that same search, and its fast ones come from the fast nodes' grid.
fn near(at: &Lookup<'_>, i: usize, s: &mut Scratch) -> usize {
    let (state, skin) = (&at.nodes.state, at.half_skin);
    let y = state[i];
    let p = [y[0], y[1], y[2]];
    let si = skin[i];
    // Appends `more` to the first `n` of `s.near`.
    let append = |near: &mut Vec<u32>, n: usize, more: &[u32]| {
        if near.len() < n + more.len() {
            near.resize(2 * (n + more.len()), 0);
        }
        near[n..n + more.len()].copy_from_slice(more);
        n + more.len()
    };
    let mut n = 0;
    let fast = at.fast.binary_search(&(i as u32));
    if let Ok(f) = fast {
        // Its candidates of the deck's skin, found from its side already.
        let (start, theirs) = at.fast_slow;
        let theirs = &theirs[start[f] as usize..start[f + 1] as usize];
        n = append(&mut s.near, 0, theirs);
    } else {
        let all = at
            .grid
            .near(p, at.reach + si + at.base, &mut s.near, &mut s.spans);
        for k in 0..all {
            let j = s.near[k];
            s.near[n] = j;
            // The fast nodes come from their own grid.
            n += usize::from(j as usize != i && skin[j as usize] <= at.base);
        }
    }
    if at.fast.is_empty() {
        return n;
    }
    if fast.is_err() {
        // Its fast candidates, found from their side.
        let (start, theirs) = at.reverse;
        let theirs = &theirs[start[i] as usize..start[i + 1] as usize];
        return append(&mut s.near, n, theirs);
    }
    let m = at
        .fast_grid
        .near(p, at.reach + si + at.widest, &mut s.near_fast, &mut s.spans);
    for &k in &s.near_fast[..m] {
        let j = at.fast[k as usize] as usize;
        let q = state[j];
        let d = [q[0] - p[0], q[1] - p[1], q[2] - p[2]];
        let reach = at.reach + si + skin[j];
        if j != i && d[0] * d[0] + d[1] * d[1] + d[2] * d[2] <= reach * reach {
            if s.near.len() == n {
                s.near.resize(2 * n + 1, 0);
            }
            s.near[n] = j as u32;
            n += 1;
        }
    }
    n
}

/// The lists exactly as built (a rebuild now would order them otherwise), the positions
/// they were built at, the owned nodes' half skins then, and the rebuild count.
impl Persist for ShortRangeContact {
    const WHAT: &'static str = "contact lists";
    type Saved = (Vec<ChunkList>, Vec<[f64; 3]>, Vec<f64>, u64);

    fn save(&self, w: &mut Writer) {
        w.u64(self.lists.len() as u64);
        for l in &self.lists {
            w.u32s(&l.offsets);
            w.u32s(&l.bonded);
            w.u32s(&l.neighbour);
            w.f32s(&l.distance);
            w.u32s(&l.bond);
            w.u8s(&l.pair);
        }
        w.f64s(self.built_at.as_flattened().iter().copied());
        w.f64s(self.half_skin[..self.built_at.len()].iter().copied());
        w.u64(self.rebuilds);
    }

    fn read(&self, r: &mut Reader<'_>) -> Result<Self::Saved, String> {
        let n = r.u64("contact lists")? as usize;
        if n != self.lists.len() {
            return Err(format!(
                "the checkpoint has {n} contact lists where this model has {}: it was written for another deck",
                self.lists.len()
            ));
        }
        let mut lists = Vec::with_capacity(n);
        for &nodes in &self.chunk_nodes {
            let l = ChunkList {
                offsets: r.u32s("contact offsets")?,
                bonded: r.u32s("contact offsets")?,
                neighbour: r.u32s("contact candidates")?,
                distance: r.f32s("contact distances")?,
                bond: r.u32s("contact bonds")?,
                pair: r.u8s("contact pairs", None)?,
            };
            let m = l.neighbour.len();
            let consistent = l.offsets.len() == nodes + 1
                && l.bonded.len() == nodes
                && [l.distance.len(), l.bond.len(), l.pair.len()]
                    .iter()
                    .all(|&x| x == m)
                && l.offsets.last().is_some_and(|&e| e as usize == m);
            if !consistent {
                return Err("the checkpoint's contact lists do not fit this model".into());
            }
            lists.push(l);
        }
        let b = r.f64s("contact positions", None)?;
        let built_at = b.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect();
        let half_skin = r.f64s("contact skins", None)?;
        Ok((lists, built_at, half_skin, r.u64("contact rebuilds")?))
    }

    fn install(&mut self, (lists, built_at, half_skin, rebuilds): Self::Saved) {
        debug_assert!(built_at.len() == self.chunk_nodes.iter().sum::<usize>());
        self.lists = lists;
        self.built_at = built_at;
        self.half_skin = half_skin;
        self.rebuilds = rebuilds;
    }
}

impl ShortRangeContact {
    /// Whether contact lists read from a checkpoint index only what this model has: every
    /// node's runs in order within its list, each candidate one of the `n_local` nodes
    /// (ghosts included) with a known pair, each bonded one a bond of the node's family
    /// (`family_len(i)` bonds for owned node `i`, chunks `chunks`), the build positions
    /// one per owned node and finite. A damaged or foreign checkpoint whose checksums
    /// were made right again is refused here rather than read out of bounds later.
    pub fn fits(
        &self,
        (lists, built_at, half_skin, _): &<Self as Persist>::Saved,
        n_local: usize,
        chunks: &[Range<usize>],
        family_len: impl Fn(usize) -> usize,
    ) -> Result<(), String> {
        let bad = |what: &str| {
            Err(format!("the checkpoint's contact lists hold {what}: it is damaged or was written for another deck"))
        };
        if built_at.len() != chunks.iter().map(|c| c.len()).sum::<usize>() {
            return bad("build positions for another number of nodes");
        }
        if built_at.iter().flatten().any(|x| !x.is_finite()) {
            return bad("a build position that is not finite");
        }
        // A half skin beyond the widest a build gives would let a list go stale unseen.
        let widest = SKIN_CAP * (0.5 * self.skin);
        if half_skin.len() != built_at.len()
            || half_skin.iter().any(|s| !(0.0..=widest).contains(s))
        {
            return bad("skins that do not fit this model");
        }
        for (l, chunk) in lists.iter().zip(chunks) {
            if l.offsets[0] != 0 {
                return bad("a list that does not start at its beginning");
            }
            for (li, i) in chunk.clone().enumerate() {
                let (a, m, e) = (l.offsets[li], l.bonded[li], l.offsets[li + 1]);
                if !(a <= m && m <= e && e as usize <= l.neighbour.len()) {
                    return bad("runs out of order");
                }
                let ok = |k: usize| {
                    (l.neighbour[k] as usize) < n_local
                        && (l.pair[k] as usize) < self.n_pairs
                        && l.distance[k].is_finite()
                        && l.distance[k] > 0.0
                };
                if !(a as usize..e as usize).all(ok) {
                    return bad("a candidate this model does not have");
                }
                let n_bonds = family_len(i);
                if !(m as usize..e as usize).all(|k| (l.bond[k] as usize) < n_bonds) {
                    return bad("a bond this model does not have");
                }
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Debris: a cloud of nodes, most slow, a few fast, flown for as long as no node has
    /// moved its half skin. The lists must still hold every pair within reach, and the
    /// fast nodes' wider skins must let them last longer than the deck's skin alone would.
    #[test]
    fn lists_stay_complete_while_fast_nodes_fly_their_wider_skins() {
        let mut uniform = super::super::uniform(12345);
        let mut rnd = || uniform() - 0.5;
        let (n, h) = (3000, 1e-3);
        let mut nodes = Nodes::default();
        for i in 0..n {
            // 3000 nodes at about one per h³: a lattice's density, randomly placed.
            let p = [14e-3 * rnd(), 14e-3 * rnd(), 14e-3 * rnd()];
            let fast = i % 20 == 0;
            let speed = if fast { 400.0 } else { 10.0 };
            nodes.global_id.push(i as u64);
            nodes.reference.push(p);
            nodes.state.push([p[0], p[1], p[2], h * h * h]);
            nodes
                .velocity
                .push([speed * rnd(), speed * rnd(), speed * rnd()]);
            nodes.class.push(0);
        }
        nodes.n_owned = n;
        let bonds = BondFamilies {
            offsets: vec![0; n + 1],
            ..BondFamilies::default()
        };
        let pair = PairProperties {
            micromodulus: 1e20,
            critical_stretch: 1e-3,
            compression: 0.0,
            horizon: 3e-3,
            law: 0,
            fatigue: 0,
            lps: false,
        };
        let chunks = [0..1000, 1000..n];
        let settings = ContactSettings::default();
        let mut c = ShortRangeContact::new(&nodes, h, &[pair], 1, settings, &chunks, 2, true);
        c.rebuild(&nodes, &bonds, &chunks, Isa::detect());
        let base = 0.5 * c.skin;
        assert!(c.fast.len() > n / 100, "{} fast nodes", c.fast.len());
        // Fly each node for as long as none leaves its half skin.
        let speed = |i: usize| {
            let v = nodes.velocity[i];
            (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt()
        };
        let t = 0.999
            * (0..n)
                .map(|i| c.half_skin[i] / speed(i))
                .fold(f64::INFINITY, f64::min);
        let v_max = (0..n).map(speed).fold(0.0, f64::max);
        assert!(
            t > 4.0 * base / v_max,
            "the lists last {t:e} s, the deck's skin alone {:e} s",
            base / v_max
        );
        for i in 0..n {
            let v = nodes.velocity[i];
            for k in 0..3 {
                nodes.state[i][k] += v[k] * t;
            }
        }
        assert!(!c.stale(&nodes, &chunks));
        let (mut pairs, mut listed) = (0, 0);
        for (ci, r) in chunks.iter().enumerate() {
            let list = c.list(ci);
            for (li, i) in r.clone().enumerate() {
                let mine =
                    &list.neighbour[list.offsets[li] as usize..list.offsets[li + 1] as usize];
                listed += mine.len();
                for j in 0..n {
                    let (a, b) = (nodes.state[i], nodes.state[j]);
                    let d = (0..3).map(|k| (a[k] - b[k]).powi(2)).sum::<f64>().sqrt();
                    if j != i && d < c.reach {
                        pairs += 1;
                        assert!(mine.contains(&(j as u32)), "node {i} lost {j} at {d:e} m");
                    }
                }
            }
        }
        assert!(pairs > n, "{pairs} pairs within reach: too sparse a test");
        eprintln!("{pairs} pairs within reach, {listed} listed, lasting {t:e} s");
    }

    /// Crushed debris with bonds that broke before and after the build, two bodies' pairs
    /// and a clump denser than the vector merge keeps room for: on every instruction set
    /// the contact force and stiffness of every node are the same bits as a direct sum
    /// over every node without a live bond, in ascending global id.
    #[test]
    fn contact_force_is_the_same_bits_on_every_path_and_as_a_direct_sum() {
        let mut uniform = super::super::uniform(2024);
        let mut rnd = || uniform() - 0.5;
        let h = 1e-3;
        let mut nodes = Nodes::default();
        let mut points: Vec<[f64; 3]> = (0..1500)
            .map(|_| [10e-3 * rnd(), 10e-3 * rnd(), 10e-3 * rnd()])
            .collect();
        // The clump: 120 nodes in a ball a spacing across.
        points.extend((0..120).map(|_| [0.5 * h * rnd(), 0.5 * h * rnd(), 0.5 * h * rnd()]));
        let n = points.len();
        for (i, p) in points.iter().enumerate() {
            // Come from anywhere in the block: most contact distances the widest.
            let x = [10e-3 * rnd(), 10e-3 * rnd(), 10e-3 * rnd()];
            nodes.global_id.push(i as u64);
            nodes.reference.push(x);
            nodes.state.push([p[0], p[1], p[2], h * h * h]);
            nodes.velocity.push([0.0; 3]);
            nodes.class.push((i % 3 == 0) as u8);
        }
        nodes.n_owned = n;
        // Bonds to every node within 1.5 spacings (every third one broken before the
        // build), and a share of those broken after it.
        let mut bonds = BondFamilies::default();
        bonds.offsets.push(0);
        for i in 0..n {
            for j in 0..n {
                let d = (0..3)
                    .map(|k| (points[i][k] - points[j][k]).powi(2))
                    .sum::<f64>();
                if j != i && d < (1.5 * h) * (1.5 * h) {
                    bonds.neighbour.push(j as u32);
                    bonds.inv_length.push(1.0);
                    bonds.inv_length_fix.push(0);
                    bonds.weight.push(if (i + j) % 3 == 0 { 0 } else { 1 });
                    bonds.pair.push(0);
                }
            }
            bonds.offsets.push(bonds.neighbour.len() as u32);
        }
        let pair = |c: f64| PairProperties {
            micromodulus: c,
            critical_stretch: 1e-3,
            compression: 0.0,
            horizon: 3e-3,
            law: 0,
            fatigue: 0,
            lps: false,
        };
        let pairs = [pair(1e20), pair(3e20), pair(2e20)];
        let chunks = [0..700, 700..n];
        let settings = ContactSettings::default();
        let mut c = ShortRangeContact::new(&nodes, h, &pairs, 2, settings, &chunks, 2, false);
        c.rebuild(&nodes, &bonds, &chunks, Isa::Portable);
        // The lists come out the same on every path: order, distances, bonds and pairs.
        for isa in Isa::available() {
            let mut other =
                ShortRangeContact::new(&nodes, h, &pairs, 2, settings, &chunks, 2, false);
            other.rebuild(&nodes, &bonds, &chunks, isa);
            assert!(other.lists == c.lists, "{isa}: the lists differ");
        }
        for (k, w) in bonds.weight.iter_mut().enumerate() {
            if k % 5 == 0 {
                *w = 0;
            }
        }
        let at = (&nodes.state[..], &nodes.global_id[..]);
        let (mut in_contact, mut most, mut cleans) = (0, 0, 0);
        for (ci, r) in chunks.iter().enumerate() {
            let list = c.list(ci);
            for (li, i) in r.clone().enumerate() {
                let (yi, family) = (nodes.state[i], bonds.range(i));
                let weight = &bonds.weight[family.clone()];
                // The direct sum, in ascending id, over the nodes with no live bond to i.
                let live = |j: usize| {
                    let fam = &bonds.neighbour[family.clone()];
                    fam.iter()
                        .zip(weight)
                        .any(|(&b, &w)| b as usize == j && w != 0)
                };
                let (mut f, mut stiffness, mut near) = ([0.0; 3], 0.0, 0);
                for j in (0..n).filter(|&j| j != i && !live(j)) {
                    let (xi, xj, yj) = (nodes.reference[i], nodes.reference[j], nodes.state[j]);
                    let len = (0..3).map(|k| (xj[k] - xi[k]).powi(2));
                    let len = len.fold(0.0, |a, b| a + b).sqrt();
                    let hij = 0.5 * (yi[3].cbrt() + yj[3].cbrt());
                    let dij = (0.9 * len).min(1.35 * hij) as f32 as f64;
                    let d = [yj[0] - yi[0], yj[1] - yi[1], yj[2] - yi[2]];
                    let r = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
                    if r < (NEAR * dij).min(c.reach) && r != 0.0 {
                        let p = pair_index(nodes.class[i] as usize, nodes.class[j] as usize, 2);
                        let cs = c.coefficient[p];
                        stiffness += cs * yj[3];
                        near += 1;
                        if dij - r > 0.0 {
                            let s = -cs * (dij - r) * yj[3] / r;
                            (0..3).for_each(|a| f[a] += s * d[a]);
                        }
                    }
                }
                in_contact += near;
                most = most.max(near);
                // Clean: no bonded candidate whose bond has broken since the build.
                let bonded = list.bonded[li] as usize..list.offsets[li + 1] as usize;
                let clean = bonded.clone().all(|k| weight[list.bond[k] as usize] != 0);
                cleans += usize::from(clean);
                for isa in Isa::available() {
                    let got = c.force(list, li, yi, at, weight, (true, isa));
                    assert_eq!(
                        got,
                        (f, stiffness, clean),
                        "{isa}: node {i}, {near} in contact"
                    );
                    if clean {
                        // Then the bonded run adds nothing: read or not, the same bits.
                        let unread = c.force(list, li, yi, at, weight, (false, isa));
                        assert_eq!(unread, got, "{isa}: node {i}, clean");
                    }
                    // Without the bonded run: the same bits on every path.
                    let portable = c.force(list, li, yi, at, weight, (false, Isa::Portable));
                    let free = c.force(list, li, yi, at, weight, (false, isa));
                    assert_eq!(free, portable, "{isa}: node {i}, unbonded run");
                }
            }
        }
        assert!(in_contact > n, "{in_contact} contacts: too sparse a test");
        assert!(
            cleans > 0 && cleans < n,
            "{cleans} of {n} nodes with a clean bonded run: the test should have both"
        );
        assert!(
            most > 64,
            "at most {most} contacts of a node: no run overflows the merge"
        );
        eprintln!("{in_contact} contacts, at most {most} of a node");
    }
}
