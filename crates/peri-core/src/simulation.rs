//! The simulation: state built from a scenario, advanced one step at a time.
//!
//! Work is shared out over a fixed list of node ranges ("chunks", balanced by bond count).
//! Each parallel task writes only the slots of its own nodes and of their bonds, and every
//! sum over nodes is exact (so independent of how it is split), so results are bitwise
//! identical for any number of threads. After construction the step allocates nothing
//! (a rebuild of the contact lists may grow them).
//!
//! A distributed run ([`Simulation::new_distributed`]) builds the whole model on every
//! rank, keeps this rank's part ([`crate::halo`]) and steps it, exchanging ghosts with the
//! neighbouring ranks. Every node's force is summed in the same order as on one process,
//! and every global sum (reactions on rigid bodies, energies, damage) goes through an
//! exact accumulator ([`ExactSum`]), so the results are the same bits for any rank count,
//! as well as any thread count.

use std::ops::Range;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};

use rayon::prelude::*;

use crate::bond_family::{self, BondFamilies, FamilyInput, WEIGHT_ONE};
use crate::bond_law::{BondBatch, CycleBatch};
use crate::boundary::BoundaryCondition;
use crate::checkpoint::{Reader, Writer};
use crate::comm::{self, Comm, Solo};
use crate::decomposition;
use crate::error::{positive, CoreError, Result};
use crate::exact_sum::ExactSum;
use crate::geometry::Vec3;
use crate::halo::{self, Halo};
use crate::impact_schedule::{ImpactRecord, Tracker};
use crate::lattice::fill_cubic;
use crate::material::{pair_index, pair_table, BondClass, PairLaws, PairProperties, Stiffness};
use crate::mixed::{mixed_family_force, Extremes, LawScratch, MixedContext};
use crate::nodes::Nodes;
use crate::partial_volume::lattice_calibration;
use crate::pmb::{family_force, Family, PairKernel};
use crate::rigid_body::{IndenterState, RigidShape, RigidState, SupportState};
use crate::scenario::{NodeSource, Scenario, Timestep};
use crate::short_range_contact::{ContactSettings, ShortRangeContact};
use crate::velocity_verlet;

/// A kinematic constraint: prescribed velocity [m/s] in the components marked `true`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Held {
    /// Which components are prescribed.
    pub mask: [bool; 3],
    /// The prescribed velocity [m/s].
    pub velocity: [f64; 3],
}

/// Bond ends per parallel task in the step.
const CHUNK_BOND_ENDS: usize = 16 * 1024;
/// Most bond classes: their pairs must fit the `u8` pair index.
const MAX_CLASSES: usize = 22;

/// Global quantities at one instant.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Observables {
    /// Simulated time [s].
    pub time: f64,
    /// Steps taken.
    pub step: u64,
    /// Kinetic energy Σ ½ ρ V |v|² [J].
    pub kinetic_energy: f64,
    /// Bond strain energy Σ_i V_i Σ_j ¼ c s² |ξ| β V_j [J].
    pub strain_energy: f64,
    /// Linear momentum of nodes and impactors, Σ ρ V v + Σ m v [kg·m/s].
    pub momentum: [f64; 3],
    /// Kinetic energy of the impactors [J].
    pub rigid_kinetic_energy: f64,
    /// Energy stored in contact: node–node (Σ over pairs ½ (c_s/δ) (d − r)² V_i V_j),
    /// impactors and supports (Σ K p²/2) and indenters (Σ K p³/3) [J].
    pub contact_energy: f64,
    /// Broken bond ends (each broken bond counts twice).
    pub broken_bond_ends: u64,
    /// Mean damage over nodes (dimensionless, 0..1).
    pub mean_damage: f64,
    /// Largest damage of any node.
    pub max_damage: f64,
}

/// A running simulation.
pub struct Simulation {
    nodes: Nodes,
    bonds: BondFamilies,
    pairs: Vec<PairProperties>,
    kernel: PairKernel,
    held: Vec<Held>,
    s_min_next: Vec<f64>,
    chunks: Vec<Range<usize>>,
    chunk_max: Vec<f64>,
    dt: f64,
    stable_dt: f64,
    time: f64,
    step: u64,
    warnings: Vec<String>,
    family_build_s: f64,
    contact: Option<ShortRangeContact>,
    /// Per owned node: whether it lost a bond since the contact list was last built.
    broke: Vec<bool>,
    rigid: Vec<RigidState>,
    indenters: Vec<IndenterState>,
    /// Reaction on each impactor, then each indenter, from each chunk [N], summed
    /// exactly (so in no particular order).
    chunk_reaction: Vec<[ExactSum; 3]>,
    /// The reactions' exact sums as integers, for the sum over ranks.
    reaction_parts: Vec<i64>,
    trackers: Vec<Tracker>,
    /// [`Scenario::stop_after_impacts`].
    stop_after_impacts: bool,
    records: Vec<ImpactRecord>,
    supports: Vec<SupportState>,
    pool: Arc<rayon::ThreadPool>,
    laws: PairLaws,
    /// Whether any pair has another law than PMB or fatigues: every family then takes
    /// the general path (`mixed`).
    general: bool,
    /// Bond-law state, `stride` slots per bond end.
    law_state: Vec<f64>,
    stride: usize,
    /// Per bond end: stretch extremes over this cycle, and remaining life (fatigue only).
    cycle_hi: Vec<f64>,
    cycle_lo: Vec<f64>,
    life: Vec<f64>,
    pair_fatigues: Vec<bool>,
    law_scratch: Vec<Mutex<LawScratch>>,
    /// The first error a bond or fatigue law reported; the run stops there.
    failure: Option<String>,
    failure_slot: Mutex<Option<String>>,
    cycles: u64,
    comm: Arc<dyn Comm>,
    halo: Halo,
    /// Nodes and bond ends of the whole model, over all ranks.
    global_nodes: u64,
    global_bond_ends: u64,
    /// Time spent in the step's exchanges and reductions (waiting for the other ranks
    /// included) [s].
    comm_s: f64,
}

/// Raw access to a slice shared among tasks that touch disjoint ranges of it.
#[derive(Clone, Copy)]
struct Disjoint<T>(*mut T, usize);

// SAFETY: a `Disjoint` only hands out ranges, and every caller hands each range to one
// task (chunks never overlap), so no element is ever reached from two threads at once.
unsafe impl<T: Send> Send for Disjoint<T> {}
// SAFETY: as above.
unsafe impl<T: Send> Sync for Disjoint<T> {}

impl<T> Disjoint<T> {
    fn new(s: &mut [T]) -> Self {
        Self(s.as_mut_ptr(), s.len())
    }

    /// # Safety
    /// No two live slices from one `Disjoint` may overlap, and the slice must not outlive
    /// the borrow it was made from.
    #[allow(clippy::mut_from_ref)]
    unsafe fn slice(&self, r: Range<usize>) -> &mut [T] {
        assert!(r.start <= r.end && r.end <= self.1);
        // SAFETY: in bounds (checked), disjoint by the caller's contract.
        unsafe { std::slice::from_raw_parts_mut(self.0.add(r.start), r.end - r.start) }
    }
}

impl Simulation {
    /// Checks the scenario and builds nodes, bond families and the initial accelerations,
    /// using `threads` worker threads (0 = one per core).
    pub fn new(scenario: &Scenario, threads: usize) -> Result<Self> {
        Self::new_distributed(scenario, threads, Arc::new(Solo))
    }

    /// As [`Simulation::new`], as this rank's part of a distributed run over `comm`
    /// (collective: every rank must call it with the same scenario). Each rank builds the
    /// whole model, keeps the part that recursive bisection by bond ends gives it, and
    /// drops the rest.
    pub fn new_distributed(
        scenario: &Scenario,
        threads: usize,
        comm: Arc<dyn Comm>,
    ) -> Result<Self> {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .map_err(|e| CoreError::ThreadPool {
                threads,
                reason: e.to_string(),
            })?;
        let pool = Arc::new(pool);
        pool.clone().install(|| Self::build(scenario, pool, comm))
    }

    fn build(sc: &Scenario, pool: Arc<rayon::ThreadPool>, comm: Arc<dyn Comm>) -> Result<Self> {
        validate(sc)?;
        let (mut nodes, classes) = fill_bodies(sc)?;
        let n = nodes.reference.len();
        if n == 0 {
            return Err(CoreError::NoNodes);
        }
        if n > u32::MAX as usize {
            return Err(CoreError::TooMany {
                what: "nodes on one process",
                count: n,
                limit: u32::MAX as usize,
                fix: "coarsen the lattice or split the run over MPI ranks",
            });
        }
        nodes.n_owned = n;
        let (pairs, laws) = pair_table(&classes, &sc.materials, &sc.interfaces);
        let pair_horizon: Vec<f64> = pairs.iter().map(|p| p.horizon).collect();
        let max_horizon = pair_horizon.iter().cloned().fold(0.0, f64::max);
        add_periodic_ghosts(&mut nodes, &sc.periodic, max_horizon)?;
        let n_total = nodes.len();
        nodes.acceleration = vec![[0.0; 3]; n_total];
        nodes.body_force = vec![[0.0; 3]; n_total];
        nodes.constraint = vec![0; n_total];
        nodes.s_min = vec![0.0; n_total];

        let nb = sc.bodies.len();
        let mut joined = vec![false; nb * nb];
        for b in 0..nb {
            joined[b * nb + b] = true;
        }
        for &[a, b] in &sc.joins {
            joined[a * nb + b] = true;
            joined[b * nb + a] = true;
        }
        let joined_fn = |a: u16, b: u16| joined[a as usize * nb + b as usize];
        let cut_fn = |p: &[f64; 3], q: &[f64; 3]| sc.pre_cracks.iter().any(|c| c.cuts(p, q));
        let volumes: Vec<f64> = nodes.state.iter().map(|s| s[3]).collect();
        let family_clock = std::time::Instant::now();
        let input = FamilyInput {
            positions: &nodes.reference,
            volumes: &volumes,
            class: &nodes.class,
            body: &nodes.body,
            n_classes: classes.len(),
            pair_horizon: &pair_horizon,
            joined: &joined_fn,
            cut: (!sc.pre_cracks.is_empty()).then_some(&cut_fn as _),
        };
        let search = bond_family::Search::new(&input);
        let all: Vec<u32> = (0..n as u32).collect();
        // The nodes this process builds families for: all of them on one process; on
        // several ranks, this rank's part of the bisection by bond ends, counted first
        // (every rank counts alike), so that no rank holds the whole model's bonds.
        let (owned, part, global_bond_ends) = if comm.size() > 1 {
            halo::check(&nodes, sc.contact.is_some(), comm.size())?;
            let counts: Vec<u64> = search.count(&all).into_iter().map(u64::from).collect();
            let part = decomposition::bisect(&nodes.reference[..n], &counts, comm.size())?;
            let me = comm.rank() as u32;
            let owned = all
                .into_iter()
                .filter(|&i| part[i as usize] == me)
                .collect();
            (owned, part, counts.iter().sum())
        } else {
            (all, Vec::new(), 0)
        };
        let mut bonds = search.build(&owned)?;
        let family_build_s = family_clock.elapsed().as_secs_f64();
        if sc.surface_correction {
            apply_surface_correction(&nodes, &search, &owned, &mut bonds, &pairs, &classes)?;
        }
        drop(search);
        let mut family_weight = vec![0.0; n_total];
        let weights: Vec<f64> = (0..owned.len())
            .into_par_iter()
            .map(|h| {
                bonds
                    .range(h)
                    .map(|b| {
                        bonds.weight[b] as f64 / WEIGHT_ONE * volumes[bonds.neighbour[b] as usize]
                    })
                    .sum()
            })
            .collect();
        for (&i, w) in owned.iter().zip(weights) {
            family_weight[i as usize] = w;
        }
        nodes.family_weight = family_weight;

        let held = apply_boundary_conditions(sc, &mut nodes)?;
        let global_nodes = n as u64;
        let (nodes, bonds, halo, global_bond_ends) = if comm.size() > 1 {
            let (nodes, bonds, halo) = halo::restrict(&nodes, bonds, &owned, &part, &*comm);
            (nodes, bonds, halo, global_bond_ends)
        } else {
            let ends = bonds.len() as u64;
            (nodes, bonds, Halo::default(), ends)
        };
        let (n, n_total) = (nodes.n_owned, nodes.len());
        let chunks = chunk_ranges(&bonds, n);
        let mut sim = Simulation {
            kernel: PairKernel::new(&pairs),
            s_min_next: vec![0.0; n_total],
            chunk_max: vec![0.0; chunks.len()],
            chunks,
            nodes,
            bonds,
            pairs,
            held,
            dt: 0.0,
            stable_dt: 0.0,
            time: 0.0,
            step: 0,
            warnings: Vec::new(),
            family_build_s,
            laws: PairLaws::default(),
            general: false,
            law_state: Vec::new(),
            stride: 0,
            cycle_hi: Vec::new(),
            cycle_lo: Vec::new(),
            life: Vec::new(),
            pair_fatigues: Vec::new(),
            law_scratch: Vec::new(),
            failure: None,
            failure_slot: Mutex::new(None),
            cycles: 0,
            comm,
            halo,
            global_nodes,
            global_bond_ends,
            comm_s: 0.0,
            contact: None,
            broke: vec![false; n],
            rigid: Vec::new(),
            indenters: Vec::new(),
            chunk_reaction: Vec::new(),
            reaction_parts: Vec::new(),
            trackers: Vec::new(),
            stop_after_impacts: sc.stop_after_impacts,
            records: Vec::new(),
            supports: Vec::new(),
            pool,
        };
        let threads = sim.pool.current_num_threads();
        sim.set_up_laws(laws, threads);
        let h_max = comm::max_f64(
            &*sim.comm,
            sim.nodes
                .state
                .iter()
                .map(|y| y[3].cbrt())
                .fold(0.0, f64::max),
        );
        sim.contact = sc.contact.map(|s| {
            ShortRangeContact::new(
                &sim.nodes,
                h_max,
                &sim.pairs,
                classes.len(),
                s,
                &sim.chunks,
                threads,
            )
        });
        sim.stable_dt = sim.estimate_stable_dt(sc.contact);
        sim.rigid = sim.rigid_states(sc)?;
        let k_default = sim.default_penalty();
        sim.supports = sc
            .supports
            .iter()
            .map(|s| s.validate().map(|_| SupportState::new(s, k_default)))
            .collect::<Result<_>>()?;
        // K p² with K = (linear default)/h: the same tangent stiffness at p = h/2.
        sim.indenters = sc
            .indenters
            .iter()
            .map(|ind| {
                ind.validate()
                    .map(|_| IndenterState::new(ind, k_default / h_max, 0.0))
            })
            .collect::<Result<_>>()?;
        let bodies = sim.rigid.len() + sim.indenters.len();
        sim.chunk_reaction = vec![Default::default(); sim.chunks.len() * bodies];
        sim.reaction_parts = vec![0; 3 * bodies * ExactSum::PARTS];
        sim.trackers = sc
            .impactors
            .iter()
            .enumerate()
            .filter_map(|(k, imp)| imp.schedule.map(|s| Tracker::new(k, s, &sim.rigid[k])))
            .collect();
        sim.dt = match sc.timestep {
            Timestep::Auto { safety } => {
                if !sim.stable_dt.is_finite() {
                    return Err(CoreError::NoStableStep);
                }
                safety * sim.stable_dt
            }
            Timestep::Fixed(dt) => {
                if dt > sim.stable_dt {
                    sim.warnings.push(format!(
                        "the fixed timestep {dt:e} s exceeds the stable estimate {:e} s: \
                         the run may blow up; use timestep = auto or a step below it",
                        sim.stable_dt
                    ));
                }
                dt
            }
        };
        sim.force_pass(false);
        Ok(sim)
    }

    /// Storage and scratch for bond laws other than PMB and for fatigue.
    fn set_up_laws(&mut self, laws: PairLaws, threads: usize) {
        self.general = self.pairs.iter().any(|p| p.law != 0 || p.fatigue != 0);
        self.stride = laws
            .bond
            .iter()
            .map(|l| l.0.state_slots())
            .max()
            .unwrap_or(0);
        let ends = self.bonds.len();
        self.law_state = vec![0.0; ends * self.stride];
        if !laws.fatigue.is_empty() {
            self.cycle_hi = vec![f64::NEG_INFINITY; ends];
            self.cycle_lo = vec![f64::INFINITY; ends];
            self.life = vec![1.0; ends];
        }
        self.pair_fatigues = self.pairs.iter().map(|p| p.fatigue != 0).collect();
        if self.general {
            let max_family = (0..self.nodes.n_owned)
                .map(|i| self.bonds.range(i).len())
                .max()
                .unwrap_or(0);
            self.law_scratch = (0..threads.max(1))
                .map(|_| Mutex::new(LawScratch::new(max_family, self.stride)))
                .collect();
        }
        if let Some(l) = laws.bond.first() {
            self.warnings.push(format!(
                "the strain and total energies leave out the bonds of bond-law plugins (`{}`): a plugin reports forces, not energies",
                l.0.name()
            ));
        }
        self.laws = laws;
    }

    /// Ends a load cycle for fatigue: each fatiguing bond's stretch range over the cycle
    /// goes to its fatigue law (with the cycles the material says one stands for), bonds
    /// whose life is spent break, and the next cycle starts. Called at the end of each
    /// impact of a schedule; call it yourself for other loadings. Nothing happens without
    /// fatigue.
    pub fn end_cycle(&mut self) {
        if self.laws.fatigue.is_empty() || self.failure.is_some() {
            return;
        }
        let pool = Arc::clone(&self.pool);
        pool.install(|| self.cycle_pass());
        self.take_failure();
        self.cycles += 1;
    }

    /// Moves a failure a bond law reported during a parallel pass into [`Self::failure`],
    /// on every rank alike (the failing rank's reason, named).
    fn take_failure(&mut self) {
        let slot = self
            .failure_slot
            .get_mut()
            .unwrap_or_else(|e| e.into_inner());
        let mine = slot.take().map_or(Ok(()), Err);
        if let Err(e) = comm::agree(&*self.comm, mine) {
            self.failure = Some(e);
        }
    }

    fn cycle_pass(&mut self) {
        let bonds = &mut self.bonds;
        let off = &bonds.offsets;
        let pair = &bonds.pair;
        let weight = Disjoint::new(&mut bonds.weight);
        let (hi, lo, life) = (
            Disjoint::new(&mut self.cycle_hi),
            Disjoint::new(&mut self.cycle_lo),
            Disjoint::new(&mut self.life),
        );
        let (pairs, laws, scratch, slot) = (
            &self.pairs,
            &self.laws.fatigue,
            &self.law_scratch,
            &self.failure_slot,
        );
        let broke = Disjoint::new(&mut self.broke);
        self.chunks.par_iter().for_each(|r| {
            let (b0, b1) = (off[r.start] as usize, off[r.end] as usize);
            // SAFETY: chunk r owns its nodes and their bond ends b0..b1, one task each.
            let (w, hi, lo, life, br) = unsafe {
                (
                    weight.slice(b0..b1),
                    hi.slice(b0..b1),
                    lo.slice(b0..b1),
                    life.slice(b0..b1),
                    broke.slice(r.clone()),
                )
            };
            let t = rayon::current_thread_index().unwrap_or(0) % scratch.len();
            let mut guard = scratch[t].lock().unwrap_or_else(|e| e.into_inner());
            let sc = &mut *guard;
            for i in r.clone() {
                let (a, b) = (off[i] as usize - b0, off[i + 1] as usize - b0);
                for (pi, p) in pairs.iter().enumerate() {
                    if p.fatigue == 0 {
                        continue;
                    }
                    let idx: &mut Vec<u32> = &mut sc.index;
                    idx.clear();
                    idx.extend(
                        (a..b)
                            .filter(|&k| w[k] != 0 && pair[b0 + k] as usize == pi && hi[k] >= lo[k])
                            .map(|k| k as u32),
                    );
                    if idx.is_empty() {
                        continue;
                    }
                    sc.stretch.clear();
                    sc.length.clear();
                    sc.state.clear();
                    for &k in idx.iter() {
                        sc.stretch.push(hi[k as usize]);
                        sc.length.push(lo[k as usize]);
                        sc.state.push(life[k as usize]);
                    }
                    sc.broken.clear();
                    sc.broken.resize(idx.len(), 0);
                    let (law, cycles) = &laws[p.fatigue as usize - 1];
                    let result = law.0.cycle(&mut CycleBatch {
                        cycles: *cycles,
                        stretch_max: &sc.stretch,
                        stretch_min: &sc.length,
                        life: &mut sc.state,
                        broken: &mut sc.broken,
                    });
                    if let Err(e) = result {
                        let mut s = slot.lock().unwrap_or_else(|e| e.into_inner());
                        s.get_or_insert(format!("fatigue law `{}`: {e}", law.0.name()));
                        return;
                    }
                    for (t, &k) in sc.index.iter().enumerate() {
                        let k = k as usize;
                        life[k] = sc.state[t];
                        if sc.broken[t] != 0 {
                            w[k] = 0;
                            // Contact must now watch this pair (see `short_range_contact`).
                            br[i - r.start] = true;
                        }
                    }
                }
            }
            hi.iter_mut().for_each(|x| *x = f64::NEG_INFINITY);
            lo.iter_mut().for_each(|x| *x = f64::INFINITY);
        });
    }

    /// The evolving state as bytes, to continue later with [`Simulation::restore_state`]
    /// on a simulation built from the same scenario (see `checkpoint`). Refused after a
    /// failure, which cannot be continued.
    pub fn save_state(&self) -> std::result::Result<Vec<u8>, String> {
        if let Some(f) = &self.failure {
            return Err(format!(
                "the run has failed ({f}); there is nothing to continue"
            ));
        }
        let mut w = Writer::new();
        w.f64(self.time);
        w.u64(self.step);
        w.u64(self.cycles);
        w.f64(self.dt);
        // The contact ghosts this rank sends, so that a restart holds the same ones.
        let ranks = self.comm.size();
        w.u64(ranks as u64);
        for l in self.halo.contact_lists(ranks) {
            w.u32s(&l);
        }
        let nd = &self.nodes;
        w.f64s(nd.state.as_flattened().iter().copied());
        w.f64s(nd.velocity.as_flattened().iter().copied());
        w.f64s(nd.acceleration.as_flattened().iter().copied());
        w.f64s(nd.s_min.iter().copied());
        w.u16s(&self.bonds.weight);
        for v in [&self.law_state, &self.cycle_hi, &self.cycle_lo, &self.life] {
            w.f64s(v.iter().copied());
        }
        w.u8s(&self.broke.iter().map(|&b| b as u8).collect::<Vec<_>>());
        match &self.contact {
            Some(c) => {
                w.u64(1);
                c.save(&mut w);
            }
            None => w.u64(0),
        }
        w.u64(self.rigid.len() as u64);
        for rb in &self.rigid {
            let all = [rb.position, rb.velocity, rb.acceleration, rb.force];
            w.f64s(all.as_flattened().iter().copied());
        }
        w.u64(self.indenters.len() as u64);
        for d in &self.indenters {
            w.f64s([d.position, d.force].as_flattened().iter().copied());
        }
        w.u64(self.trackers.len() as u64);
        for t in &self.trackers {
            t.save(&mut w);
        }
        w.u64(self.records.len() as u64);
        for r in &self.records {
            w.u64(r.impactor as u64);
            w.u64(r.index as u64);
            w.u64(r.broken_bond_ends);
            w.f64s(
                [
                    r.start_time,
                    r.end_time,
                    r.peak_force,
                    r.peak_acceleration,
                    r.rebound_speed,
                    r.energy_lost,
                    r.mean_damage,
                    r.max_damage,
                ]
                .into_iter(),
            );
        }
        Ok(w.bytes)
    }

    /// Continues from `bytes` written by [`Simulation::save_state`] for the same
    /// scenario: stepping on then gives the same bits as the run that wrote it.
    pub fn restore_state(&mut self, bytes: &[u8]) -> std::result::Result<(), String> {
        let mut r = Reader::new(bytes)?;
        let (time, step, cycles, dt) = (
            r.f64("time")?,
            r.u64("step")?,
            r.u64("cycles")?,
            r.f64("time step")?,
        );
        let ranks = self.comm.size();
        let lists = (|| {
            if dt.to_bits() != self.dt.to_bits() {
                return Err(format!(
                    "the checkpoint's time step {dt:e} s differs from this model's {:e} s: it was written for another deck or resolution",
                    self.dt
                ));
            }
            let written_by = r.u64("ranks")? as usize;
            if written_by != ranks {
                return Err(format!(
                    "the checkpoint was written by a run on {written_by} ranks, this one has {ranks}: resume on {written_by} (mpirun -np {written_by})"
                ));
            }
            let lists = (0..ranks)
                .map(|_| r.u32s("contact ghosts"))
                .collect::<std::result::Result<Vec<_>, _>>()?;
            let n = self.nodes.n_owned as u32;
            if lists.iter().flatten().any(|&i| i >= n) {
                return Err("the checkpoint's contact ghosts do not fit this model".into());
            }
            Ok(lists)
        })();
        // Installing ghosts is collective: every rank must get this far.
        let lists = comm::agree(&*self.comm, lists)?;
        if ranks > 1 {
            install_contact_ghosts(
                &mut self.halo,
                &mut self.nodes,
                &mut self.s_min_next,
                &lists,
                &*self.comm,
            );
        }
        let n = self.nodes.len();
        let flat =
            |v: Vec<f64>, k: usize| v.chunks_exact(k).map(|c| c.to_vec()).collect::<Vec<_>>();
        let state = flat(r.f64s("node positions", Some(4 * n))?, 4);
        let velocity = flat(r.f64s("node velocities", Some(3 * n))?, 3);
        let acceleration = flat(r.f64s("node accelerations", Some(3 * n))?, 3);
        let s_min = r.f64s("least stretches", Some(n))?;
        let weight = r.u16s("bond weights", Some(self.bonds.weight.len()))?;
        let law_state = r.f64s("bond-law state", Some(self.law_state.len()))?;
        let hi = r.f64s("cycle extremes", Some(self.cycle_hi.len()))?;
        let lo = r.f64s("cycle extremes", Some(self.cycle_lo.len()))?;
        let life = r.f64s("fatigue life", Some(self.life.len()))?;
        let broke = r.u8s("break flags", Some(self.broke.len()))?;
        let has_contact = r.u64("contact")? == 1;
        if has_contact != self.contact.is_some() {
            return Err("the checkpoint and this model differ in contact: another deck".into());
        }
        if let Some(c) = &mut self.contact {
            c.restore(&mut r, &self.chunks)?;
        }
        let count =
            |r: &mut Reader<'_>, what: &str, have: usize| -> std::result::Result<(), String> {
                let k = r.u64(what)? as usize;
                if k == have {
                    Ok(())
                } else {
                    Err(format!(
                        "the checkpoint has {k} {what} where this model has {have}: another deck"
                    ))
                }
            };
        count(&mut r, "impactors", self.rigid.len())?;
        let mut rigid = self.rigid.clone();
        for rb in &mut rigid {
            let v = r.f64s("impactor state", Some(12))?;
            rb.position = [v[0], v[1], v[2]];
            rb.velocity = [v[3], v[4], v[5]];
            rb.acceleration = [v[6], v[7], v[8]];
            rb.force = [v[9], v[10], v[11]];
        }
        count(&mut r, "indenters", self.indenters.len())?;
        let mut indenters = self.indenters.clone();
        for d in &mut indenters {
            let v = r.f64s("indenter state", Some(6))?;
            d.position = [v[0], v[1], v[2]];
            d.force = [v[3], v[4], v[5]];
        }
        count(&mut r, "schedules", self.trackers.len())?;
        let mut trackers = self.trackers.clone();
        for t in &mut trackers {
            t.restore(&mut r)?;
        }
        let nrec = r.u64("impact records")? as usize;
        let mut records = Vec::with_capacity(nrec);
        for _ in 0..nrec {
            let (impactor, index, broken) = (
                r.u64("impact records")? as usize,
                r.u64("impact records")? as u32,
                r.u64("impact records")?,
            );
            let v = r.f64s("impact records", Some(8))?;
            records.push(ImpactRecord {
                impactor,
                index,
                start_time: v[0],
                end_time: v[1],
                peak_force: v[2],
                peak_acceleration: v[3],
                rebound_speed: v[4],
                energy_lost: v[5],
                broken_bond_ends: broken,
                mean_damage: v[6],
                max_damage: v[7],
            });
        }
        r.finish()?;
        // Everything read and checked: now change the model.
        let nd = &mut self.nodes;
        for i in 0..n {
            nd.state[i].copy_from_slice(&state[i]);
            nd.velocity[i].copy_from_slice(&velocity[i]);
            nd.acceleration[i].copy_from_slice(&acceleration[i]);
        }
        nd.s_min = s_min;
        self.bonds.weight = weight;
        self.law_state = law_state;
        self.cycle_hi = hi;
        self.cycle_lo = lo;
        self.life = life;
        self.broke = broke.into_iter().map(|b| b != 0).collect();
        self.rigid = rigid;
        self.indenters = indenters;
        self.trackers = trackers;
        self.records = records;
        self.time = time;
        self.step = step;
        self.cycles = cycles;
        let max_s_min = self.nodes.s_min[..self.nodes.n_owned]
            .iter()
            .cloned()
            .fold(f64::NEG_INFINITY, f64::max);
        self.kernel
            .set_bounds(comm::max_f64(&*self.comm, max_s_min));
        Ok(())
    }

    /// Why the run stopped early, if a bond or fatigue law failed: `run` then does
    /// nothing more.
    pub fn failure(&self) -> Option<&str> {
        self.failure.as_deref()
    }

    /// Load cycles ended so far (see [`Simulation::end_cycle`]).
    pub fn cycles(&self) -> u64 {
        self.cycles
    }

    /// Remaining fatigue life λ of each bond end (empty without fatigue).
    pub fn bond_life(&self) -> &[f64] {
        &self.life
    }

    /// Σ_j V_j c_ij β_ij / |ξ_ij| of node `i` [N/m⁴]: its bond stiffness per unit volume.
    fn node_stiffness(&self, i: usize) -> f64 {
        let (nodes, bonds, pairs) = (&self.nodes, &self.bonds, &self.pairs);
        bonds
            .range(i)
            .map(|b| {
                let j = bonds.neighbour[b] as usize;
                pairs[bonds.pair[b] as usize].micromodulus
                    * (bonds.weight[b] as f64 / WEIGHT_ONE)
                    * bonds.inv_length[b] as f64
                    * nodes.state[j][3]
            })
            .sum()
    }

    /// The stiffness per unit volume [N/m⁴] node `i` can reach with contact on: each of
    /// its nearest neighbours (|ξ| < 1.5 h, the 18 that fit within contact reach on a
    /// cubic lattice) counted at the stiffer of its bond, c β/|ξ|, and its contact spring,
    /// c_s/δ, which replaces the bond once it is broken.
    fn node_stiffness_with_contact(&self, i: usize, factor: f64) -> f64 {
        let (nodes, bonds, pairs) = (&self.nodes, &self.bonds, &self.pairs);
        let near = 1.5 * nodes.state[i][3].cbrt();
        bonds
            .range(i)
            .map(|b| {
                let j = bonds.neighbour[b] as usize;
                let p = &pairs[bonds.pair[b] as usize];
                let inv = bonds.inv_length[b] as f64;
                let bond = p.micromodulus * (bonds.weight[b] as f64 / WEIGHT_ONE) * inv;
                let k = if 1.0 / inv < near {
                    bond.max(factor * p.micromodulus / p.horizon)
                } else {
                    bond
                };
                k * nodes.state[j][3]
            })
            .sum()
    }

    /// The default penalty stiffness K = 2κ of the stiffest node [N/m] (see `rigid_body`).
    fn default_penalty(&self) -> f64 {
        let k = (0..self.nodes.n_owned)
            .map(|i| 2.0 * self.nodes.state[i][3] * self.node_stiffness(i))
            .fold(0.0, f64::max);
        comm::max_f64(&*self.comm, k)
    }

    /// The impactors' initial states, with the default penalty where none is given.
    fn rigid_states(&self, sc: &Scenario) -> Result<Vec<RigidState>> {
        let n = self.nodes.n_owned;
        let k_default = self.default_penalty();
        sc.impactors
            .iter()
            .map(|imp| {
                imp.validate()?;
                let state = RigidState::new(imp, k_default);
                let inside = (0..n)
                    .filter(|&i| state.push(self.nodes.state[i]) != [0.0; 3])
                    .count();
                let inside = comm::sum_u64(&*self.comm, inside as u64) as usize;
                if inside > 0 {
                    return Err(CoreError::ImpactorInsideBody {
                        name: imp.name.clone(),
                        nodes: inside,
                    });
                }
                Ok(state)
            })
            .collect()
    }

    /// Δt_crit = min_i sqrt(2ρ_i / Σ_j V_j c_ij β_ij / |ξ_ij|) [s] (Silling & Askari 2005);
    /// ∞ when no node has a bond. With short-range contact on, the sum counts the contact
    /// springs a node's nearest neighbours can press on it with once their bonds are
    /// broken (see `node_stiffness_with_contact`): in compacted debris they are up to five
    /// times stiffer than the bonds they replace, and a step that ignores them blows up.
    fn estimate_stable_dt(&self, contact: Option<ContactSettings>) -> f64 {
        let nodes = &self.nodes;
        let dt = self
            .chunks
            .par_iter()
            .map(|r| {
                r.clone()
                    .map(|i| {
                        let stiff = match contact {
                            Some(c) => self.node_stiffness_with_contact(i, c.stiffness_factor),
                            None => self.node_stiffness(i),
                        };
                        if stiff > 0.0 {
                            (2.0 * nodes.density[i] / stiff).sqrt()
                        } else {
                            f64::INFINITY
                        }
                    })
                    .fold(f64::INFINITY, f64::min)
            })
            .reduce(|| f64::INFINITY, f64::min);
        comm::min_f64(&*self.comm, dt)
    }

    /// Advances `steps` steps, fewer when a bond law fails ([`Self::failure`]) or the
    /// scenario stops after its impacts and they are done ([`Self::stopped_after_impacts`]).
    pub fn run(&mut self, steps: u64) {
        let pool = Arc::clone(&self.pool);
        pool.install(|| {
            for _ in 0..steps {
                if self.failure.is_some() || self.stopped_after_impacts() {
                    break;
                }
                self.advance();
            }
        });
    }

    /// Advances one step.
    pub fn step(&mut self) {
        self.run(1);
    }

    /// One velocity-Verlet step: kick-drift, forces, kick (nodes and impactors alike).
    fn advance(&mut self) {
        let dt = self.dt;
        for rb in &mut self.rigid {
            for c in 0..3 {
                rb.velocity[c] += 0.5 * dt * rb.acceleration[c];
                rb.position[c] += dt * rb.velocity[c];
            }
        }
        let Nodes {
            state,
            velocity,
            acceleration,
            constraint,
            ..
        } = &mut self.nodes;
        let (st, ve) = (Disjoint::new(state), Disjoint::new(velocity));
        let (acc, con, held) = (&*acceleration, &*constraint, &self.held);
        self.chunks.par_iter().for_each(|r| {
            // SAFETY: chunks are disjoint node ranges, one task each.
            let (st, ve) = unsafe { (st.slice(r.clone()), ve.slice(r.clone())) };
            velocity_verlet::kick_drift(dt, st, ve, &acc[r.clone()], &con[r.clone()], held);
        });
        for ind in &mut self.indenters {
            ind.move_to(self.time + dt);
        }
        self.force_pass(true);
        for rb in &mut self.rigid {
            for c in 0..3 {
                rb.velocity[c] += 0.5 * dt * rb.acceleration[c];
            }
        }
        self.time += dt;
        self.step += 1;
        self.follow_schedules();
    }

    /// Forces at the current positions → accelerations; with `kick`, the second half kick.
    ///
    /// One pass over the nodes: each node's bond force (breaking bonds past their
    /// threshold), then its contact force — node–node with the bonds as they are after this
    /// step's breaks at its own end, which both ends of a bond see alike — and the pushes
    /// of the rigid bodies, whose reactions each chunk sums for itself.
    fn force_pass(&mut self, kick: bool) {
        let clock = std::time::Instant::now();
        self.halo.positions(&mut self.nodes, &*self.comm);
        self.comm_s += clock.elapsed().as_secs_f64();
        self.nodes.update_ghost_positions();
        if let Some(c) = &mut self.contact {
            if comm::any(&*self.comm, c.stale(&self.nodes, &self.chunks)) {
                if self.comm.size() > 1 {
                    let lists = self
                        .halo
                        .contact_selection(&self.nodes, c.radius(), &*self.comm);
                    install_contact_ghosts(
                        &mut self.halo,
                        &mut self.nodes,
                        &mut self.s_min_next,
                        &lists,
                        &*self.comm,
                    );
                }
                c.rebuild(&self.nodes, &self.bonds, &self.chunks);
                self.broke.iter_mut().for_each(|b| *b = false);
            }
        }
        let half_dt = 0.5 * self.dt;
        // (× 1 is exact: without a rest under way, velocities are what they were.)
        let damp = self
            .trackers
            .iter()
            .filter_map(Tracker::resting_decay)
            .fold(1.0, |d, tau| d * (-self.dt / tau).exp());
        let Nodes {
            state,
            velocity,
            acceleration,
            density,
            body_force,
            constraint,
            s_min,
            ..
        } = &mut self.nodes;
        let bonds = &mut self.bonds;
        let (off, nbr, il, pair) = (
            &bonds.offsets,
            &bonds.neighbour,
            &bonds.inv_length,
            &bonds.pair,
        );
        let weight = Disjoint::new(&mut bonds.weight);
        let (ve, ac) = (Disjoint::new(velocity), Disjoint::new(acceleration));
        let s_next = Disjoint::new(&mut self.s_min_next);
        let cmax = Disjoint::new(&mut self.chunk_max);
        let broke = Disjoint::new(&mut self.broke);
        let reaction = Disjoint::new(&mut self.chunk_reaction);
        let (state, density, body_force, constraint, s_prev) =
            (&*state, &*density, &*body_force, &*constraint, &*s_min);
        let (kernel, held) = (&self.kernel, &self.held);
        let (contact, rigid, supports, indenters) = (
            self.contact.as_ref(),
            &self.rigid,
            &self.supports,
            &self.indenters,
        );
        let nr = rigid.len() + indenters.len();
        let any_rigid = nr > 0 || !supports.is_empty();
        let general = self.general;
        let stride = self.stride;
        let mixed = MixedContext {
            pairs: &self.pairs,
            laws: &self.laws.bond,
            kernel,
            stride,
        };
        let law_state = Disjoint::new(&mut self.law_state);
        let (cycle_hi, cycle_lo) = (
            Disjoint::new(&mut self.cycle_hi),
            Disjoint::new(&mut self.cycle_lo),
        );
        let fatigue = !self.laws.fatigue.is_empty();
        let failed = AtomicBool::new(false);
        let (pair_fatigues, scratch, slot) =
            (&self.pair_fatigues, &self.law_scratch, &self.failure_slot);
        self.chunks.par_iter().enumerate().for_each(|(c, r)| {
            let b0 = off[r.start] as usize;
            let b1 = off[r.end] as usize;
            // SAFETY: chunk c owns nodes r and their bond ends b0..b1; no other task
            // touches them, and chunk c alone writes chunk_max[c] and its reactions
            // c·nr..(c+1)·nr.
            let (w, ve, ac, sn, cm, br, re) = unsafe {
                (
                    weight.slice(b0..b1),
                    ve.slice(r.clone()),
                    ac.slice(r.clone()),
                    s_next.slice(r.clone()),
                    cmax.slice(c..c + 1),
                    broke.slice(r.clone()),
                    reaction.slice(c * nr..(c + 1) * nr),
                )
            };
            for x in re.iter_mut().flatten() {
                if x.touched() {
                    x.clear();
                }
            }
            let list = contact.map(|ct| ct.list(c));
            // The general path: this chunk's law state and cycle extremes, and the
            // thread's scratch (one lock a chunk, never contended).
            // SAFETY: as above, bond ends b0..b1 are this chunk's alone.
            let (ls, hi, lo) = unsafe {
                if general {
                    (
                        law_state.slice(b0 * stride..b1 * stride),
                        if fatigue {
                            cycle_hi.slice(b0..b1)
                        } else {
                            &mut [][..]
                        },
                        if fatigue {
                            cycle_lo.slice(b0..b1)
                        } else {
                            &mut [][..]
                        },
                    )
                } else {
                    (&mut [][..], &mut [][..], &mut [][..])
                }
            };
            let mut guard = general.then(|| {
                let t = rayon::current_thread_index().unwrap_or(0) % scratch.len();
                scratch[t].lock().unwrap_or_else(|e| e.into_inner())
            });
            let mut m = f64::NEG_INFINITY;
            for (li, i) in r.clone().enumerate() {
                let (a, b) = (off[i] as usize, off[i + 1] as usize);
                let wi = &mut w[a - b0..b - b0];
                let fam = Family {
                    neighbour: &nbr[a..b],
                    inv_length: &il[a..b],
                    weight: wi,
                    pair: &pair[a..b],
                };
                let yi = state[i];
                let (mut f, smin, broke_now) = match guard.as_deref_mut() {
                    None => family_force(yi, s_prev[i], fam, state, s_prev, kernel),
                    Some(sc) => {
                        let (ea, eb) = (a - b0, b - b0);
                        let ext = fatigue.then(|| Extremes {
                            hi: &mut hi[ea..eb],
                            lo: &mut lo[ea..eb],
                            pair_fatigues,
                        });
                        let st = &mut ls[ea * stride..eb * stride];
                        // After a law has failed the step is lost anyway: call no more.
                        if failed.load(Ordering::Relaxed) {
                            ([0.0; 3], 0.0, false)
                        } else {
                            match mixed_family_force(
                                yi, s_prev[i], fam, state, s_prev, &mixed, st, ext, sc,
                            ) {
                                Ok(x) => x,
                                Err(e) => {
                                    failed.store(true, Ordering::Relaxed);
                                    let mut s = slot.lock().unwrap_or_else(|e| e.into_inner());
                                    s.get_or_insert(e);
                                    ([0.0; 3], 0.0, false)
                                }
                            }
                        }
                    }
                };
                sn[li] = smin;
                m = m.max(smin);
                br[li] |= broke_now;
                if let (Some(ct), Some(list)) = (contact, list) {
                    let cf = ct.force(list, li, yi, state, &w[a - b0..b - b0], br[li]);
                    for k in 0..3 {
                        f[k] += cf[k];
                    }
                }
                if any_rigid {
                    let inv_v = 1.0 / yi[3];
                    let pushes = rigid
                        .iter()
                        .map(|rb| rb.push(yi))
                        .chain(indenters.iter().map(|ind| ind.push(yi)));
                    for (k, p) in pushes.enumerate() {
                        for d in 0..3 {
                            f[d] += p[d] * inv_v;
                            re[k][d].add(-p[d]);
                        }
                    }
                    for s in supports {
                        let p = s.push(yi);
                        for d in 0..3 {
                            f[d] += p[d] * inv_v;
                        }
                    }
                }
                let inv_rho = 1.0 / density[i];
                let bf = body_force[i];
                let acc = [
                    (f[0] + bf[0]) * inv_rho,
                    (f[1] + bf[1]) * inv_rho,
                    (f[2] + bf[2]) * inv_rho,
                ];
                ac[li] = acc;
                if kick {
                    velocity_verlet::kick(
                        half_dt,
                        damp,
                        &mut ve[li],
                        acc,
                        held_of(held, constraint[i]),
                    );
                }
            }
            cm[0] = m;
        });
        std::mem::swap(&mut self.nodes.s_min, &mut self.s_min_next);
        let clock = std::time::Instant::now();
        self.halo.stretches(&mut self.nodes.s_min, &*self.comm);
        self.nodes.update_ghost_stretch();
        let max_s_min = self
            .chunk_max
            .iter()
            .cloned()
            .fold(f64::NEG_INFINITY, f64::max);
        self.kernel
            .set_bounds(comm::max_f64(&*self.comm, max_s_min));
        self.sum_reactions();
        if self.general {
            self.take_failure();
        }
        self.comm_s += clock.elapsed().as_secs_f64();
    }

    /// Adds the chunks' reactions on each impactor and indenter, exactly, over the chunks
    /// and the ranks.
    fn sum_reactions(&mut self) {
        let nr = self.rigid.len() + self.indenters.len();
        if nr == 0 {
            return;
        }
        let parts = ExactSum::PARTS;
        for k in 0..nr {
            for d in 0..3 {
                let mut sum = ExactSum::new();
                for ci in 0..self.chunks.len() {
                    let x = &self.chunk_reaction[ci * nr + k][d];
                    if x.touched() {
                        sum.merge(x);
                    }
                }
                let at = (3 * k + d) * parts;
                sum.export(&mut self.reaction_parts[at..at + parts]);
            }
        }
        self.comm.sum_i64(&mut self.reaction_parts);
        for k in 0..nr {
            let total: [f64; 3] = std::array::from_fn(|d| {
                let at = (3 * k + d) * parts;
                ExactSum::import(&self.reaction_parts[at..at + parts]).value()
            });
            if let Some(rb) = self.rigid.get_mut(k) {
                rb.force = total;
                rb.acceleration = total.map(|x| x / rb.mass);
            } else {
                self.indenters[k - self.rigid.len()].force = total;
            }
        }
    }

    /// Ends impacts that are over (each ending a fatigue cycle), records them, and puts
    /// repeating impactors back.
    /// (Recording sums the target's damage, which allocates: once per impact, not per step.)
    fn follow_schedules(&mut self) {
        for k in 0..self.trackers.len() {
            let i = self.trackers[k].impactor;
            let ended = self.trackers[k].update(&mut self.rigid[i], self.time);
            if self.trackers[k].placed {
                if let Some(dir) = self.trackers[k].approach() {
                    self.clear_impactor(i, dir);
                }
            }
            let Some(e) = ended else {
                continue;
            };
            // Each impact is one load cycle for fatigue; its record counts what broke.
            self.end_cycle();
            let o = self.observables();
            self.records.push(ImpactRecord {
                impactor: i,
                index: self.trackers[k].done,
                start_time: e.start_time,
                end_time: self.time,
                peak_force: e.peak_force,
                peak_acceleration: e.peak_acceleration,
                rebound_speed: e.rebound_speed,
                energy_lost: e.energy_lost,
                broken_bond_ends: o.broken_bond_ends,
                mean_damage: o.mean_damage,
                max_damage: o.max_damage,
            });
        }
    }

    /// Moves impactor `i` back against its approach `dir` until no node is inside it. An
    /// impactor put back at its start must not land in material that has come there
    /// since (debris, a bulge): the penalty spring would launch both with its energy.
    /// (A sequential scan of the nodes, only on the steps an impactor is placed.)
    fn clear_impactor(&mut self, i: usize, dir: [f64; 3]) {
        let n = self.nodes.n_owned;
        for _ in 0..100 {
            let rb = &self.rigid[i];
            let deepest = self.nodes.state[..n]
                .iter()
                .filter_map(|&y| rb.penetration(y))
                .fold(0.0, |d: f64, p| d.max(p.0));
            let deepest = comm::max_f64(&*self.comm, deepest);
            if deepest <= 0.0 {
                return;
            }
            let rb = &mut self.rigid[i];
            for c in 0..3 {
                rb.position[c] -= 1.001 * deepest * dir[c];
            }
        }
    }

    /// Recomputes accelerations after positions or velocities were edited from outside
    /// (through [`Simulation::nodes_mut`]); bonds past their threshold break.
    pub fn refresh(&mut self) {
        let pool = Arc::clone(&self.pool);
        pool.install(|| self.force_pass(false));
    }

    /// Sums `f(chunk, place in chunk, node)` over the owned nodes of every rank exactly,
    /// so the result depends on neither the thread count nor the ranks (collective).
    fn reduce<const K: usize>(
        &self,
        f: impl Fn(usize, usize, usize) -> [f64; K] + Sync,
    ) -> [f64; K] {
        let sums: Vec<[ExactSum; K]> = self.pool.install(|| {
            self.chunks
                .par_iter()
                .enumerate()
                .map(|(c, r)| {
                    let mut acc: [ExactSum; K] = std::array::from_fn(|_| ExactSum::new());
                    for (li, i) in r.clone().enumerate() {
                        let v = f(c, li, i);
                        for k in 0..K {
                            acc[k].add(v[k]);
                        }
                    }
                    acc
                })
                .collect()
        });
        let parts = ExactSum::PARTS;
        let mut flat = vec![0; K * parts];
        for k in 0..K {
            let mut total = ExactSum::new();
            sums.iter().for_each(|s| total.merge(&s[k]));
            total.export(&mut flat[k * parts..(k + 1) * parts]);
        }
        self.comm.sum_i64(&mut flat);
        std::array::from_fn(|k| ExactSum::import(&flat[k * parts..(k + 1) * parts]).value())
    }

    /// Bond strain energy density W_i = Σ_j ¼ c s² |ξ| β V_j of node `i` [J/m³] (half of
    /// each bond's energy is node i's, half the other end's), over its PMB bonds: the
    /// bonds of plugin laws are left out, since a plugin reports forces, not energies.
    pub fn strain_energy_density(&self, i: usize) -> f64 {
        let b = &self.bonds;
        b.range(i)
            .filter(|&k| self.pairs[b.pair[k] as usize].law == 0)
            .map(|k| {
                let (_, _, s) = self.bond_now(i, k);
                let vj = self.nodes.state[b.neighbour[k] as usize][3];
                0.25 * self.pairs[b.pair[k] as usize].micromodulus
                    * s
                    * s
                    * (b.weight[k] as f64 / WEIGHT_ONE)
                    * vj
                    / b.inv_length[k] as f64
            })
            .sum()
    }

    /// Bond end `k` of node `i` now: the deformed bond y_j − y_i [m], its length [m] and
    /// its stretch, as the step computes them (for output; the step has its own loops).
    fn bond_now(&self, i: usize, k: usize) -> ([f64; 3], f64, f64) {
        let (yi, yj) = (
            self.nodes.state[i],
            self.nodes.state[self.bonds.neighbour[k] as usize],
        );
        let d = [yj[0] - yi[0], yj[1] - yi[1], yj[2] - yi[2]];
        let len = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
        (d, len, len * self.bonds.inv_length[k] as f64 - 1.0)
    }

    /// Bond-based stress of node `i` [Pa], row-major 3 × 3: σ_i = ½ Σ_j f_ij ⊗ ξ_ij V_j,
    /// with f_ij the bond force density [N/m⁶·m³] and ξ_ij = x_j − x_i. For a homogeneous
    /// deformation this equals the force flux through a plane of seed eq. 6 (the integral
    /// over bonds crossing a small area, per area); near surfaces and cracks it is the
    /// usual nodal (virial) estimate. Tension is positive; symmetric up to the rotation
    /// of the bonds.
    pub fn stress(&self, i: usize) -> [f64; 9] {
        let (b, nd) = (&self.bonds, &self.nodes);
        let r = b.range(i);
        let xi = nd.reference[i];
        let c = &self.kernel.c_scaled;
        let law_forces = self.law_forces(i);
        let mut sigma = [0.0; 9];
        for (local, k) in r.enumerate() {
            let (wt, pr) = (b.weight[k], b.pair[k] as usize);
            if wt == 0 {
                continue;
            }
            let j = b.neighbour[k] as usize;
            let xj = nd.reference[j];
            let x = [xj[0] - xi[0], xj[1] - xi[1], xj[2] - xi[2]];
            let (d, len, s) = self.bond_now(i, k);
            // c/WEIGHT_ONE · weight: the fixed-point β folded in, as in the force; a
            // plugin law's scalar force where the bond has one.
            let cs = match &law_forces {
                Some(f) if self.pairs[pr].law != 0 => f[local] / WEIGHT_ONE,
                _ => c[pr] * s,
            };
            let f = cs * wt as f64 * nd.state[j][3] / len;
            for p in 0..3 {
                let fd = f * d[p];
                sigma[3 * p] += fd * x[0];
                sigma[3 * p + 1] += fd * x[1];
                sigma[3 * p + 2] += fd * x[2];
            }
        }
        sigma.map(|v| 0.5 * v)
    }

    /// The scalar bond force densities [N/m⁶] of node `i`'s bonds that follow a plugin law
    /// (other entries 0), evaluated on a copy of their state so that nothing changes;
    /// `None` when none of its bonds has one. For output, not the time step: it allocates.
    fn law_forces(&self, i: usize) -> Option<Vec<f64>> {
        let b = &self.bonds;
        let r = b.range(i);
        if !b.pair[r.clone()]
            .iter()
            .any(|&p| self.pairs[p as usize].law != 0)
        {
            return None;
        }
        let mut out = vec![0.0; r.len()];
        for (pi, p) in self.pairs.iter().enumerate() {
            if p.law == 0 {
                continue;
            }
            let law = &self.laws.bond[p.law as usize - 1];
            let slots = law.0.state_slots();
            let ks: Vec<usize> = r
                .clone()
                .filter(|&k| b.pair[k] as usize == pi && b.weight[k] != 0)
                .collect();
            if ks.is_empty() {
                continue;
            }
            let (mut stretch, mut length, mut state) = (Vec::new(), Vec::new(), Vec::new());
            for &k in &ks {
                stretch.push(self.bond_now(i, k).2);
                length.push(1.0 / b.inv_length[k] as f64);
                state.extend_from_slice(&self.law_state[k * self.stride..k * self.stride + slots]);
            }
            let mut force = vec![0.0; ks.len()];
            let mut broken = vec![0u8; ks.len()];
            // A law that fails here has failed in the step already; its bonds count 0.
            if law
                .0
                .forces(&mut BondBatch {
                    micromodulus: p.micromodulus,
                    horizon: p.horizon,
                    stretch: &stretch,
                    length: &length,
                    state: &mut state,
                    force: &mut force,
                    broken: &mut broken,
                })
                .is_ok()
            {
                for (t, &k) in ks.iter().enumerate() {
                    out[k - r.start] = force[t];
                }
            }
        }
        Some(out)
    }

    /// Damage φ_i = 1 − Σ_j μ_ij β_ij V_j / Σ_j β_ij V_j of node `i` (seed eq. 13); 0 for a
    /// node that never had bonds.
    pub fn damage(&self, i: usize) -> f64 {
        let total = self.nodes.family_weight[i];
        if total <= 0.0 {
            return 0.0;
        }
        let b = &self.bonds;
        let live: f64 = b
            .range(i)
            .map(|k| b.weight[k] as f64 / WEIGHT_ONE * self.nodes.state[b.neighbour[k] as usize][3])
            .sum();
        (1.0 - live / total).max(0.0)
    }

    /// Broken bond ends of node `i`.
    pub fn broken_bond_ends(&self, i: usize) -> u32 {
        self.bonds
            .range(i)
            .filter(|&k| self.bonds.weight[k] == 0)
            .count() as u32
    }

    /// Energies, momentum and damage statistics now.
    /// Collective: every rank of a distributed run must call it at the same step.
    pub fn observables(&self) -> Observables {
        let n = self.nodes.n_owned;
        let [ke, se, px, py, pz, broken, dsum] = self.reduce(|_, _, i| {
            let nd = &self.nodes;
            let v = nd.velocity[i];
            let m = nd.density[i] * nd.state[i][3];
            [
                0.5 * m * (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]),
                self.strain_energy_density(i) * nd.state[i][3],
                m * v[0],
                m * v[1],
                m * v[2],
                self.broken_bond_ends(i) as f64,
                self.damage(i),
            ]
        });
        let max_damage = self.pool.install(|| {
            (0..n)
                .into_par_iter()
                .map(|i| self.damage(i))
                .reduce(|| 0.0, f64::max)
        });
        let max_damage = comm::max_f64(&*self.comm, max_damage);
        let mut momentum = [px, py, pz];
        let mut rigid_ke = 0.0;
        for rb in &self.rigid {
            for c in 0..3 {
                momentum[c] += rb.mass * rb.velocity[c];
            }
            rigid_ke += rb.kinetic_energy();
        }
        let (st, b) = (&self.nodes.state, &self.bonds);
        let [contact_energy] = self.reduce(|c, li, i| {
            let y = st[i];
            let nodes_near = self.contact.as_ref().map_or(0.0, |ct| {
                let w = &b.weight[b.range(i)];
                0.5 * y[3] * ct.energy_density(ct.list(c), li, y, st, w)
            });
            let impactors: f64 = self
                .rigid
                .iter()
                .filter_map(|rb| rb.penetration(y).map(|(p, _)| 0.5 * rb.stiffness * p * p))
                .sum();
            let supports: f64 = self
                .supports
                .iter()
                .filter_map(|s| s.penetration(y).map(|(p, _)| 0.5 * s.stiffness * p * p))
                .sum();
            let indenters: f64 = self
                .indenters
                .iter()
                .filter_map(|d| d.penetration(y).map(|(p, _)| d.stiffness * p * p * p / 3.0))
                .sum();
            [impactors + supports + indenters + nodes_near]
        });
        Observables {
            time: self.time,
            step: self.step,
            kinetic_energy: ke,
            strain_energy: se,
            momentum,
            rigid_kinetic_energy: rigid_ke,
            contact_energy,
            broken_bond_ends: broken as u64,
            mean_damage: dsum / self.global_nodes as f64,
            max_damage,
        }
    }

    /// How this run talks to the other ranks ([`Solo`] on one process).
    pub fn comm(&self) -> &dyn Comm {
        &*self.comm
    }

    /// Seconds this rank has spent in the step's exchanges and reductions, waiting for the
    /// other ranks included (next to nothing on one process).
    pub fn comm_seconds(&self) -> f64 {
        self.comm_s
    }

    /// Nodes of the whole model, over all ranks ([`Nodes::n_owned`] counts this rank's).
    pub fn global_nodes(&self) -> u64 {
        self.global_nodes
    }

    /// Bond ends of the whole model, over all ranks.
    pub fn global_bond_ends(&self) -> u64 {
        self.global_bond_ends
    }

    /// The node arrays: this rank's nodes, then its ghosts.
    pub fn nodes(&self) -> &Nodes {
        &self.nodes
    }

    /// Mutable node arrays, for setting up a state by hand; call [`Simulation::refresh`]
    /// afterwards. Changing array lengths is not allowed and will panic in the next step.
    pub fn nodes_mut(&mut self) -> &mut Nodes {
        &mut self.nodes
    }

    /// The bond families.
    pub fn bonds(&self) -> &BondFamilies {
        &self.bonds
    }

    /// The bond properties of each pair of bond classes.
    pub fn pairs(&self) -> &[PairProperties] {
        &self.pairs
    }

    /// The kinematic constraints, indexed by `Nodes::constraint − 1`.
    pub fn held(&self) -> &[Held] {
        &self.held
    }

    /// The time step Δt [s].
    pub fn dt(&self) -> f64 {
        self.dt
    }

    /// The stable step estimate min_i Δt_crit,i [s].
    pub fn stable_dt(&self) -> f64 {
        self.stable_dt
    }

    /// Simulated time [s].
    pub fn time(&self) -> f64 {
        self.time
    }

    /// Steps taken.
    pub fn step_count(&self) -> u64 {
        self.step
    }

    /// Warnings raised while building (e.g. a fixed step above the stable estimate).
    pub fn warnings(&self) -> &[String] {
        &self.warnings
    }

    /// Bytes of node arrays per node, owned or ghost.
    pub const BYTES_PER_NODE: usize = 3 * 8 // reference
        + 4 * 8 // state
        + 3 * 8 * 3 // velocity, acceleration, body force
        + 8 * 4 // density, s_min twice, family weight
        + 8 // global id
        + 1 + 2 + 2 + 1; // constraint, material, body, class

    /// Bytes held by the node and bond arrays (an estimate of the run's memory).
    pub fn memory_bytes(&self) -> usize {
        self.bonds.bytes() + self.nodes.len() * Self::BYTES_PER_NODE
    }

    /// Wall time spent building the bond families [s].
    pub fn family_build_seconds(&self) -> f64 {
        self.family_build_s
    }

    /// The records of the impacts finished so far, in the order they ended.
    pub fn impact_records(&self) -> &[ImpactRecord] {
        &self.records
    }

    /// Whether the run is over because its scenario stops after the impacts and every
    /// scheduled impact is done: [`Self::run`] then steps no more.
    pub fn stopped_after_impacts(&self) -> bool {
        self.stop_after_impacts && self.schedules_finished()
    }

    /// Whether every scheduled impactor has made all its impacts (true with none).
    pub fn schedules_finished(&self) -> bool {
        self.trackers.iter().all(Tracker::finished)
    }

    /// The impactors now.
    pub fn impactors(&self) -> &[RigidState] {
        &self.rigid
    }

    /// Every rigid body's shape and position now [m], for drawing: the impactors, then
    /// the supports, then the indenters, each in scenario order.
    pub fn rigid_bodies(&self) -> Vec<(RigidShape, [f64; 3])> {
        let impactors = self.rigid.iter().map(|r| (r.shape, r.position));
        let supports = self.supports.iter().map(|s| (s.shape, s.position));
        let indenters = self.indenters.iter().map(|d| (d.shape, d.position));
        impactors.chain(supports).chain(indenters).collect()
    }

    /// The indenters now, with their reactions.
    pub fn indenters(&self) -> &[IndenterState] {
        &self.indenters
    }

    /// How often the contact pair list was rebuilt (0 with contact off).
    pub fn contact_rebuilds(&self) -> u64 {
        self.contact.as_ref().map_or(0, |c| c.rebuilds)
    }

    /// Worker threads in use.
    pub fn threads(&self) -> usize {
        self.pool.current_num_threads()
    }
}

/// Replaces the contact ghosts (see [`Halo::install_contact_ghosts`]) and sizes the
/// per-node scratch that follows the node count, `s_min_next`, to match.
fn install_contact_ghosts(
    halo: &mut Halo,
    nodes: &mut Nodes,
    s_min_next: &mut Vec<f64>,
    lists: &[Vec<u32>],
    comm: &dyn Comm,
) {
    halo.install_contact_ghosts(nodes, lists, comm);
    s_min_next.resize(nodes.len(), 0.0);
}

fn held_of(held: &[Held], c: u8) -> Option<&Held> {
    (c != 0).then(|| &held[c as usize - 1])
}

/// Checks every number of the scenario that filling the bodies does not check itself.
fn validate(sc: &Scenario) -> Result<()> {
    for m in &sc.materials {
        m.validate()?;
    }
    for i in &sc.interfaces {
        i.validate(sc.materials.len())?;
    }
    for (k, bc) in sc.boundary_conditions.iter().enumerate() {
        bc.validate(k)?;
    }
    for (k, c) in sc.pre_cracks.iter().enumerate() {
        c.validate(k)?;
    }
    match sc.timestep {
        Timestep::Auto { safety } => {
            if !(safety > 0.0 && safety <= 1.0) {
                return Err(CoreError::OutOfRange {
                    what: "timestep safety factor".into(),
                    range: "in (0, 1]",
                    value: safety,
                });
            }
        }
        Timestep::Fixed(dt) => {
            positive(|| "fixed timestep [s]".into(), dt)?;
        }
    }
    if sc.bodies.len() > u16::MAX as usize {
        return Err(CoreError::TooMany {
            what: "bodies",
            count: sc.bodies.len(),
            limit: u16::MAX as usize,
            fix: "merge bodies of the same material",
        });
    }
    for j in &sc.joins {
        for &b in j {
            if b >= sc.bodies.len() {
                return Err(CoreError::BadIndex {
                    what: "a join".into(),
                    kind: "body",
                    index: b,
                    count: sc.bodies.len(),
                });
            }
        }
    }

    Ok(())
}

/// Fills every body with nodes and assigns each its bond class.
fn fill_bodies(sc: &Scenario) -> Result<(Nodes, Vec<BondClass>)> {
    let mut classes: Vec<BondClass> = Vec::new();
    let mut nodes = Nodes::default();
    for (bi, body) in sc.bodies.iter().enumerate() {
        let name = &body.name;
        if body.material >= sc.materials.len() {
            return Err(CoreError::BadIndex {
                what: format!("body `{name}`"),
                kind: "material",
                index: body.material,
                count: sc.materials.len(),
            });
        }
        let mat = &sc.materials[body.material];
        positive(|| format!("horizon of body `{name}` [m]"), body.horizon)?;
        crate::error::finite3(
            || format!("initial velocity of body `{name}` [m/s]"),
            body.initial_velocity,
        )?;
        let (positions, volumes, kappa) = match &body.nodes {
            NodeSource::Lattice {
                shape,
                spacing,
                anchor,
            } => {
                positive(|| format!("lattice spacing of body `{name}` [m]"), *spacing)?;
                if body.horizon < *spacing {
                    return Err(CoreError::HorizonBelowSpacing {
                        body: name.clone(),
                        horizon: body.horizon,
                        spacing: *spacing,
                    });
                }
                shape.validate(&format!("body `{name}`"))?;
                if let Some(a) = anchor {
                    crate::error::finite3(
                        || format!("lattice anchor of body `{name}` [m]"),
                        [a.x, a.y, a.z],
                    )?;
                }
                let pts = fill_cubic(shape, *spacing, *anchor)
                    .ok_or_else(|| CoreError::UnboundedShape { body: name.clone() })?;
                let v = spacing.powi(3);
                let kappa = match mat.stiffness {
                    Stiffness::BulkModulus(_) => lattice_calibration(body.horizon / spacing),
                    Stiffness::Micromodulus(_) => 1.0,
                };
                let n = pts.len();
                (pts, vec![v; n], kappa)
            }
            NodeSource::Explicit { positions, volumes } => {
                if positions.len() != volumes.len() {
                    return Err(CoreError::LengthMismatch {
                        what: format!("nodes of body `{name}`"),
                        left: "positions",
                        left_len: positions.len(),
                        right: "volumes",
                        right_len: volumes.len(),
                    });
                }
                for (k, (p, &v)) in positions.iter().zip(volumes).enumerate() {
                    crate::error::finite3(|| format!("position of node {k} of `{name}` [m]"), *p)?;
                    positive(|| format!("volume of node {k} of `{name}` [m^3]"), v)?;
                }
                (positions.clone(), volumes.clone(), 1.0)
            }
        };
        if positions.is_empty() {
            return Err(CoreError::EmptyBody {
                body: name.clone(),
                why: "no lattice point falls inside its shape; make the shape larger \
                      than the spacing or the spacing smaller"
                    .into(),
            });
        }
        let class = BondClass {
            material: body.material,
            horizon: body.horizon,
            kappa,
        };
        let ci = match classes.iter().position(|c| *c == class) {
            Some(ci) => ci,
            None => {
                classes.push(class);
                classes.len() - 1
            }
        };
        if classes.len() > MAX_CLASSES {
            return Err(CoreError::TooMany {
                what: "distinct (material, horizon, lattice) combinations",
                count: classes.len(),
                limit: MAX_CLASSES,
                fix: "give bodies of one material the same horizon and spacing",
            });
        }
        for (p, v) in positions.into_iter().zip(volumes) {
            nodes.global_id.push(nodes.reference.len() as u64);
            nodes.reference.push(p);
            nodes.state.push([p[0], p[1], p[2], v]);
            nodes.velocity.push(body.initial_velocity);
            nodes.density.push(mat.density);
            nodes.material.push(body.material as u16);
            nodes.body.push(bi as u16);
            nodes.class.push(ci as u8);
        }
    }
    Ok((nodes, classes))
}

/// Applies the boundary conditions, in order, to the owned nodes; returns the
/// kinematic constraints that `Nodes::constraint` points into.
fn apply_boundary_conditions(sc: &Scenario, nodes: &mut Nodes) -> Result<Vec<Held>> {
    let n = nodes.n_owned;
    let mut held: Vec<Held> = Vec::new();
    for (k, bc) in sc.boundary_conditions.iter().enumerate() {
        let region = bc.region();
        let selected: Vec<usize> = (0..n)
            .filter(|&i| region.contains(&Vec3::from(nodes.reference[i])))
            .collect();
        if selected.is_empty() {
            return Err(CoreError::EmptyRegion { index: k });
        }
        let mut hold = |h: Held, held: &mut Vec<Held>| -> Result<()> {
            held.push(h);
            if held.len() > u8::MAX as usize {
                return Err(CoreError::TooMany {
                    what: "kinematic boundary conditions",
                    count: held.len(),
                    limit: u8::MAX as usize,
                    fix: "merge regions that prescribe the same velocity",
                });
            }
            for &i in &selected {
                nodes.constraint[i] = held.len() as u8;
            }
            Ok(())
        };
        match bc {
            BoundaryCondition::Fixed { .. } => hold(
                Held {
                    mask: [true; 3],
                    velocity: [0.0; 3],
                },
                &mut held,
            )?,
            BoundaryCondition::Velocity {
                velocity,
                components,
                ..
            } => hold(
                Held {
                    mask: *components,
                    velocity: *velocity,
                },
                &mut held,
            )?,
            BoundaryCondition::BodyForce { force_density, .. } => {
                for &i in &selected {
                    for c in 0..3 {
                        nodes.body_force[i][c] += force_density[c];
                    }
                }
            }
            BoundaryCondition::InitialVelocity { velocity, .. } => {
                for &i in &selected {
                    nodes.velocity[i] = *velocity;
                }
            }
        }
    }
    for i in 0..n {
        if let Some(h) = held_of(&held, nodes.constraint[i]) {
            for c in 0..3 {
                if h.mask[c] {
                    nodes.velocity[i][c] = h.velocity[c];
                }
            }
        }
    }

    Ok(held)
}

/// Appends a ghost image of every owned node that lies within `reach` [m] of a periodic
/// face, shifted across it (and across edges and corners where several axes are periodic).
fn add_periodic_ghosts(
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
        crate::error::finite(|| format!("periodic bound on axis {k} [m]"), lo)?;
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
        });
    }
    Ok(())
}

/// Node ranges of about [`CHUNK_BOND_ENDS`] bond ends each.
fn chunk_ranges(bonds: &BondFamilies, n: usize) -> Vec<Range<usize>> {
    let mut out = Vec::new();
    let mut start = 0;
    while start < n {
        let mut end = start + 1;
        while end < n
            && (bonds.offsets[end] - bonds.offsets[start]) as usize + 1 < CHUNK_BOND_ENDS
            && end - start < 4096
        {
            end += 1;
        }
        out.push(start..end);
        start = end;
    }
    out
}

/// Scales each bond by ½(g_i + g_j), g_i = W_bulk / W_i under uniform expansion.
fn apply_surface_correction(
    nodes: &Nodes,
    search: &bond_family::Search<'_>,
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
        let here: f64 = fam
            .range(h)
            .map(|b| {
                pairs[fam.pair[b] as usize].micromodulus
                    * (fam.weight[b] as f64 / WEIGHT_ONE)
                    * nodes.state[fam.neighbour[b] as usize][3]
                    / fam.inv_length[b] as f64
            })
            .sum();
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
    let source = |j: usize| {
        if j >= n {
            nodes.ghost_source[j - n] as usize
        } else {
            j
        }
    };
    let mut missing: Vec<u32> = bonds
        .neighbour
        .iter()
        .map(|&j| source(j as usize))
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
