//! The run-time side of bond laws other than PMB and of fatigue: the distinct laws the
//! pairs use, the per-bond-end state the host keeps for them, the stretch extremes and
//! remaining lives of fatiguing bonds, the per-thread scratch, and the first error a law
//! reported. Fatigue cycles ([`Laws::cycle`]) go through the same gather → law → scatter
//! as the step ([`crate::forces::batch`]).

use std::ops::Range;
use std::sync::Mutex;

use rayon::prelude::*;

use crate::checkpoint::{Persist, Reader, Writer};
use crate::forces::general::LawScratch;
use crate::input::bond_law::{BondLaw, Law};
use crate::integrate::chunks::Disjoint;
use crate::model::bonds::BondFamilies;
use crate::model::pairs::{PairLaws, PairProperties};
use crate::parallel::comm::{self, Comm};

/// Bond laws and fatigue at run time.
#[derive(Debug, Default)]
pub(crate) struct Laws {
    /// The laws the pairs refer to.
    pub table: PairLaws,
    /// Whether any pair has another law than PMB or fatigues: every family then takes
    /// the general path.
    pub general: bool,
    /// Bond-law state, `stride` slots per bond end.
    pub state: Vec<f64>,
    /// Slots per bond end in `state`: the most any law asks for.
    pub stride: usize,
    /// Per-node state of state-based laws, `node_stride` slots per node (owned nodes,
    /// periodic images and bond ghosts), node after node.
    pub node: Vec<f64>,
    /// Slots per node in `node`: the most any law asks for (0 without state-based laws).
    pub node_stride: usize,
    /// One node-state slot of every node, for the ghosts' exchange.
    pub column: Vec<f64>,
    /// Per bond end: the largest and least stretch over this cycle (fatigue only).
    pub cycle_hi: Vec<f64>,
    /// See `cycle_hi`.
    pub cycle_lo: Vec<f64>,
    /// Whether force passes widen `cycle_hi` and `cycle_lo`: every pass of explicit
    /// dynamics, only the equilibria of a relaxation (not its iterations).
    pub record_extremes: bool,
    /// Per bond end: the remaining fatigue life λ (fatigue only).
    pub life: Vec<f64>,
    /// Per pair: whether it fatigues.
    pub pair_fatigues: Vec<bool>,
    /// One scratch a thread.
    pub scratch: Vec<Mutex<LawScratch>>,
    /// Load cycles ended so far.
    pub cycles: u64,
    /// The first error a law reported.
    pub error: LawError,
}

/// The first error a bond or fatigue law reported; the run stops there.
#[derive(Debug, Default)]
pub(crate) struct LawError {
    /// The error, once every rank knows it.
    pub first: Option<String>,
    /// Where a parallel pass puts the first one it meets.
    pub slot: Mutex<Option<String>>,
}

impl LawError {
    /// Keeps `e` unless an error is already waiting.
    pub fn report(&self, e: String) {
        let mut s = self.slot.lock().unwrap_or_else(|e| e.into_inner());
        s.get_or_insert(e);
    }

    /// Moves an error reported during a parallel pass into [`Self::first`], on every rank
    /// alike (the failing rank's reason, named).
    pub fn take(&mut self, comm: &dyn Comm) {
        let slot = self.slot.get_mut().unwrap_or_else(|e| e.into_inner());
        let mine = slot.take().map_or(Ok(()), Err);
        if let Err(e) = comm::agree(comm, mine) {
            self.first = Some(e);
        }
    }
}

impl Laws {
    /// Storage and scratch for `table` over `pairs`, with `ends` bond ends, `nodes` nodes
    /// (ghosts too), families of at most `max_family` ends and `threads` threads; a
    /// warning for the energies when a plugin law knows none.
    pub fn new(
        table: PairLaws,
        pairs: &[PairProperties],
        (ends, nodes): (usize, usize),
        max_family: impl FnOnce() -> usize,
        threads: usize,
        warnings: &mut Vec<String>,
    ) -> Self {
        let general = pairs.iter().any(|p| p.law != 0 || p.fatigue != 0);
        let most = |f: fn(&Law<dyn BondLaw>) -> usize| table.bond.iter().map(f).max().unwrap_or(0);
        let (stride, node_stride) = (most(|l| l.0.state_slots()), most(|l| l.0.node_slots()));
        let mut laws = Laws {
            general,
            stride,
            state: vec![0.0; ends * stride],
            node: vec![0.0; nodes * node_stride],
            node_stride,
            column: if node_stride > 0 {
                vec![0.0; nodes]
            } else {
                Vec::new()
            },
            pair_fatigues: pairs.iter().map(|p| p.fatigue != 0).collect(),
            record_extremes: true,
            ..Default::default()
        };
        if !table.fatigue.is_empty() {
            laws.cycle_hi = vec![f64::NEG_INFINITY; ends];
            laws.cycle_lo = vec![f64::INFINITY; ends];
            laws.life = vec![1.0; ends];
        }
        if general {
            let max_family = max_family();
            laws.scratch = (0..threads.max(1))
                .map(|_| Mutex::new(LawScratch::new(max_family, stride, node_stride)))
                .collect();
        }
        let silent = (table.bond.iter())
            .filter(|l| !l.0.knows_energy())
            .map(|l| format!("`{}`", l.0.name()))
            .collect::<Vec<_>>();
        if !silent.is_empty() {
            warnings.push(format!(
                "the strain and total energies leave out the bonds of bond-law plugins without an energy call ({}): they report forces, not energies",
                silent.join(", ")
            ));
        }
        laws.table = table;
        laws
    }

    /// Whether any pair fatigues.
    pub fn fatigue(&self) -> bool {
        !self.table.fatigue.is_empty()
    }

    /// Whether a force pass takes the general path now: for laws other than PMB, and for
    /// fatigue while it records the stretch extremes (a relaxation's iterations between
    /// equilibria take the PMB kernel where every pair is PMB).
    pub fn general_path(&self) -> bool {
        let plugins = !self.table.bond.is_empty();
        self.general && (plugins || self.record_extremes)
    }

    /// The pair that state-based law `l` (1-based, as in a pair's `law`) serves, or why a
    /// scenario cannot have it: a law that keeps node state must serve one set of bond
    /// properties, since a node's state is one.
    pub fn check_state_based(&self, pairs: &[PairProperties]) -> Result<(), String> {
        for (l, law) in self.table.bond.iter().enumerate() {
            let served = pairs.iter().filter(|p| p.law as usize == l + 1).count();
            if law.0.node_slots() > 0 && served > 1 {
                return Err(format!(
                    "the state-based law `{}` serves {served} kinds of bond (bodies of its material with different horizons, or an interface between them): give its bodies one horizon and no interface among themselves",
                    law.0.name()
                ));
            }
        }
        Ok(())
    }

    /// Ends a load cycle: each fatiguing bond's stretch range over the cycle goes to its
    /// fatigue law, standing for `cycles` cycles (`None`: as many as its material says an
    /// impact is), bonds whose life is spent break (and mark their node in `broke`, so
    /// that contact watches the pair), and the extremes start again. Runs in the calling
    /// thread pool, chunk by chunk.
    pub fn cycle(
        &mut self,
        bonds: &mut BondFamilies,
        pairs: &[PairProperties],
        chunks: &[Range<usize>],
        broke: &mut [bool],
        cycles: Option<f64>,
    ) {
        self.call_laws(bonds, pairs, chunks, broke, Call::Take(cycles));
    }

    /// The fewest cycles at the present stretch ranges that would spend some fatiguing
    /// bond's life, on this rank: each law is asked what one cycle costs each bond, and
    /// a bond with life λ that loses Δλ a cycle lasts λ/Δλ (∞ where none loses any).
    /// Nothing changes: not the lives, nor the extremes.
    pub fn cycles_to_failure(
        &mut self,
        bonds: &mut BondFamilies,
        pairs: &[PairProperties],
        chunks: &[Range<usize>],
    ) -> f64 {
        self.call_laws(bonds, pairs, chunks, &mut [], Call::Probe)
    }

    /// Calls the fatigue laws on every fatiguing live bond with a stretch range, as
    /// `call` says; returns the fewest cycles to failure of a probe (∞ otherwise).
    fn call_laws(
        &mut self,
        bonds: &mut BondFamilies,
        pairs: &[PairProperties],
        chunks: &[Range<usize>],
        broke: &mut [bool],
        call: Call,
    ) -> f64 {
        let off = &bonds.offsets;
        let pair = &bonds.pair;
        let weight = Disjoint::new(&mut bonds.weight);
        let (hi, lo, life) = (
            Disjoint::new(&mut self.cycle_hi),
            Disjoint::new(&mut self.cycle_lo),
            Disjoint::new(&mut self.life),
        );
        let (laws, scratch, error) = (&self.table.fatigue, &self.scratch, &self.error);
        let broke = Disjoint::new(broke);
        let least = Mutex::new(f64::INFINITY);
        chunks.par_iter().for_each(|r| {
            let (b0, b1) = (off[r.start] as usize, off[r.end] as usize);
            // SAFETY: chunk r owns its nodes and their bond ends b0..b1, one task each;
            // a probe writes none of them (and has no `broke`).
            let (w, hi, lo, life) = unsafe {
                (
                    weight.slice(b0..b1),
                    hi.slice(b0..b1),
                    lo.slice(b0..b1),
                    life.slice(b0..b1),
                )
            };
            let t = rayon::current_thread_index().unwrap_or(0) % scratch.len();
            let mut guard = scratch[t].lock().unwrap_or_else(|e| e.into_inner());
            let batch = &mut guard.batch;
            let mut fewest = f64::INFINITY;
            for i in r.clone() {
                let (a, b) = (off[i] as usize - b0, off[i + 1] as usize - b0);
                for (pi, p) in pairs.iter().enumerate() {
                    if p.fatigue == 0 {
                        continue;
                    }
                    let (wr, hr, lr) = (&*w, &*hi, &*lo);
                    let picked = batch.gather(
                        a..b,
                        |k| wr[k] != 0 && pair[b0 + k] as usize == pi && hr[k] >= lr[k],
                        |k| (hr[k], lr[k], 0.0),
                        life,
                        1,
                        1,
                    );
                    if !picked {
                        continue;
                    }
                    let (law, per_impact) = &laws[p.fatigue as usize - 1];
                    let cycles = match call {
                        Call::Take(n) => n.unwrap_or(*per_impact),
                        Call::Probe => 1.0,
                    };
                    if let Err(e) = law.0.cycle(&mut batch.cycle_batch(cycles)) {
                        error.report(format!("fatigue law `{}`: {e}", law.0.name()));
                        return;
                    }
                    for (k, left, _, broken) in batch.results(1) {
                        if let Call::Probe = call {
                            let lost = life[k] - left[0];
                            if lost > 0.0 {
                                fewest = fewest.min(life[k] / lost);
                            }
                            continue;
                        }
                        life[k] = left[0];
                        if broken {
                            w[k] = 0;
                            // Contact must now watch this pair (see `contact::short_range`).
                            // SAFETY: as above; node i is chunk r's.
                            unsafe { broke.slice(i..i + 1)[0] = true };
                        }
                    }
                }
            }
            if let Call::Take(_) = call {
                hi.iter_mut().for_each(|x| *x = f64::NEG_INFINITY);
                lo.iter_mut().for_each(|x| *x = f64::INFINITY);
            }
            let mut l = least.lock().unwrap_or_else(|e| e.into_inner());
            *l = l.min(fewest);
        });
        least.into_inner().unwrap_or_else(|e| e.into_inner())
    }
}

/// What [`Laws::call_laws`] does with the laws' answers.
#[derive(Debug, Clone, Copy)]
enum Call {
    /// Takes them: the cycles each call stands for (`None`: the material's per impact).
    Take(Option<f64>),
    /// Only asks what one cycle would cost.
    Probe,
}

/// The bond-law state, the fatigue extremes and lives (empty where unused) and, with a
/// state-based law, the node state (absent without one, so that checkpoints of models
/// without one read as before).
impl Persist for Laws {
    const WHAT: &'static str = "bond laws";
    type Saved = [Vec<f64>; 5];

    fn save(&self, w: &mut Writer) {
        for v in [&self.state, &self.cycle_hi, &self.cycle_lo, &self.life] {
            w.f64s(v.iter().copied());
        }
        if self.node_stride > 0 {
            w.f64s(self.node.iter().copied());
        }
    }

    fn read(&self, r: &mut Reader<'_>) -> Result<Self::Saved, String> {
        Ok([
            r.f64s("bond-law state", Some(self.state.len()))?,
            r.f64s("cycle extremes", Some(self.cycle_hi.len()))?,
            r.f64s("cycle extremes", Some(self.cycle_lo.len()))?,
            r.f64s("fatigue life", Some(self.life.len()))?,
            match self.node_stride {
                0 => Vec::new(),
                _ => r.f64s("node state", Some(self.node.len()))?,
            },
        ])
    }

    fn install(&mut self, [state, hi, lo, life, node]: Self::Saved) {
        self.state = state;
        self.cycle_hi = hi;
        self.cycle_lo = lo;
        self.life = life;
        self.node = node;
    }
}
