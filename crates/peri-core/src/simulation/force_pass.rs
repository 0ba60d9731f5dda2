//! The force pass: forces at the current positions → accelerations (and, in a step, the
//! second half kick).
//!
//! Stages: ghosts' positions brought up to date; the contact lists rebuilt if stale; then
//! one parallel pass over the chunks in which each node gets its bond force (breaking
//! bonds past their threshold), then its contact force — node–node with the bonds as they
//! are after this step's breaks at its own end, which both ends of a bond see alike — and
//! the pushes of the rigid bodies, whose reactions each chunk sums for itself; last, the
//! least stretches swapped in and exchanged, the thresholds' bounds, the reactions summed
//! over chunks and ranks, and any law error made collective.

use std::ops::Range;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Mutex;

use rayon::prelude::*;

use super::{guard, ledger, Simulation};
use crate::bodies::rigid::{IndenterState, RigidState, SupportState};
use crate::bodies::schedule::Tracker;
use crate::bodies::Reaction;
use crate::contact::short_range::ShortRangeContact;
use crate::forces::general::{
    general_family_force, node_family, Extremes, GeneralContext, LawScratch,
};
use crate::forces::laws::LawError;
use crate::forces::lps::{dilatation, lps_family_force, Lps, LpsContext};
use crate::forces::pmb::{family_force, none_live, Family, PairKernel, Released};
use crate::integrate::chunks::Disjoint;
use crate::integrate::velocity_verlet;
use crate::model::bonds::stiffness::{bond_stiffness, slices_sum, FamilySlices};
use crate::model::constraints::{held_of, Held, Motion};
use crate::model::nodes::Nodes;
use crate::model::pairs::PairProperties;
use crate::parallel::comm;
use crate::parallel::exact_sum::ExactSum;

impl Simulation {
    /// Flags the owned nodes whose families hold no live bond ([`Simulation::dead`]), from
    /// the bonds' weights.
    pub(super) fn find_dead(&mut self) {
        let b = &self.bonds;
        for (i, dead) in self.dead.iter_mut().enumerate() {
            *dead = none_live(&b.weight[b.range(i)]);
        }
    }

    /// Forces at the current positions → accelerations; with `kick`, the second half kick.
    pub(super) fn force_pass(&mut self, kick: bool) {
        self.exchange_positions();
        self.refresh_contact();
        self.lps_pass(true);
        self.law_node_pass();
        let dt = self.clock.dt;
        // (× 1 is exact: without a rest under way, velocities are what they were.)
        let damp = self
            .rigid
            .trackers
            .iter()
            .filter_map(Tracker::resting_decay)
            .fold(1.0, |d, tau| d * (-dt / tau).exp());
        let kick = kick.then_some(Kick {
            half_dt: 0.5 * dt,
            damp,
        });
        let failed = AtomicBool::new(false);
        let (pass, chunks) = Pass::new(self, kick, &failed);
        chunks
            .par_iter()
            .enumerate()
            .for_each(|(c, r)| pass.chunk(c, r.clone()));
        // The pass evaluates the step's end (the start for the first pass).
        let t = self.clock.time + if kick.is_some() { dt } else { 0.0 };
        self.finish_pass(t);
    }

    /// Brings the ghosts' positions up to date (other ranks' nodes, periodic images).
    fn exchange_positions(&mut self) {
        let clock = std::time::Instant::now();
        self.ranks
            .halo
            .positions(&mut self.nodes, &*self.ranks.comm);
        self.ranks.comm_s += clock.elapsed().as_secs_f64();
        self.nodes.update_ghost_positions();
    }

    /// The LPS node pass: each LPS node's dilatation from its live bonds and its force
    /// coefficients, then the ghosts' (with `exchange`, collectively, other ranks' from
    /// their owners; periodic images from their sources). Nothing without LPS materials.
    pub(super) fn lps_pass(&mut self, exchange: bool) {
        let Some(lps) = &mut self.lps else {
            return;
        };
        let (nodes, bonds) = (&self.nodes, &self.bonds);
        let (theta, coef) = (Disjoint::new(&mut lps.theta), Disjoint::new(&mut lps.coef));
        let (classes, m, pair) = (&lps.classes, &lps.m, &lps.pair);
        let (isa, layout) = (self.kernel.isa, lps.layout);
        self.chunks.par_iter().for_each(|r| {
            // SAFETY: each chunk writes its own nodes' entries.
            let (th, co) = unsafe { (theta.slice(r.clone()), coef.slice(r.clone())) };
            for (li, i) in r.clone().enumerate() {
                let Some(lc) = &classes[nodes.class[i] as usize] else {
                    continue;
                };
                let fam = FamilySlices::of(bonds, i);
                th[li] = dilatation(nodes.state[i], lc, m[i], &fam, &nodes.state, pair, isa);
                co[li] = lc.coefficients(th[li], m[i], layout);
            }
        });
        if exchange {
            let clock = std::time::Instant::now();
            self.ranks
                .halo
                .bond_values(&mut lps.theta, &*self.ranks.comm);
            self.ranks.comm_s += clock.elapsed().as_secs_f64();
        }
        nodes.copy_to_images(&mut lps.theta);
        for j in nodes.n_owned..lps.coef.len() {
            if let Some(lc) = lps.class(nodes.class[j]) {
                lps.coef[j] = lc.coefficients(lps.theta[j], lps.m[j], lps.layout);
            }
        }
    }

    /// The node pass of state-based plugin laws: each owned node's state from its family
    /// of the law, then the ghosts' from their owners (and the periodic images').
    pub(super) fn law_node_pass(&mut self) {
        let laws = &mut self.laws;
        let at = laws.node_stride;
        if at == 0 || laws.error.first.is_some() {
            return;
        }
        let (nodes, bonds, pairs) = (&self.nodes, &self.bonds, &self.pairs);
        let (table, scratch, error) = (&laws.table.bond, &laws.scratch, &laws.error);
        let (law_state, stride) = (&laws.state, laws.stride);
        let isa = self.kernel.isa;
        let node = Disjoint::new(&mut laws.node);
        let state_based = |p: u8| {
            let law = pairs[p as usize].law as usize;
            law != 0 && table[law - 1].0.node_slots() > 0
        };
        self.chunks.par_iter().for_each(|r| {
            // SAFETY: each chunk writes its own nodes' slots.
            let own = unsafe { node.slice(r.start * at..r.end * at) };
            let t = rayon::current_thread_index().unwrap_or(0) % scratch.len();
            let mut sc = scratch[t].lock().unwrap_or_else(|e| e.into_inner());
            for (li, i) in r.clone().enumerate() {
                let fam = FamilySlices::of(bonds, i);
                let Some(&pi) = fam.pair.iter().find(|&&p| state_based(p)) else {
                    continue;
                };
                let p = &pairs[pi as usize];
                let law = &*table[p.law as usize - 1].0;
                let ends = bonds.range(i);
                let st = &law_state[ends.start * stride..ends.end * stride];
                let slots = &mut own[li * at..li * at + law.node_slots()];
                let (yi, pi) = (nodes.state[i], (pi as usize, p));
                let args = (
                    yi,
                    &fam,
                    &nodes.state[..],
                    pi,
                    law,
                    (st, stride),
                    slots,
                    &mut *sc,
                );
                let done = node_family(isa, args);
                if let Err(e) = done {
                    error.report(format!("the node pass of node {}: {e}", nodes.global_id[i]));
                    return;
                }
            }
        });
        let clock = std::time::Instant::now();
        let column = &mut laws.column;
        for s in 0..at {
            for (c, v) in column.iter_mut().zip(laws.node.chunks_exact(at)) {
                *c = v[s];
            }
            self.ranks.halo.bond_values(column, &*self.ranks.comm);
            nodes.copy_to_images(column);
            for (j, v) in laws
                .node
                .chunks_exact_mut(at)
                .enumerate()
                .skip(nodes.n_owned)
            {
                v[s] = column[j];
            }
        }
        self.ranks.comm_s += clock.elapsed().as_secs_f64();
    }

    /// Rebuilds the contact lists (and, on several ranks, chooses the contact ghosts
    /// again) when some node has moved half a skin since the last build.
    fn refresh_contact(&mut self) {
        let Some(c) = &self.contact else {
            return;
        };
        let clock = std::time::Instant::now();
        if !comm::any(&*self.ranks.comm, c.stale(&self.nodes, &self.chunks)) {
            self.contact_build_s += clock.elapsed().as_secs_f64();
            return;
        }
        if self.ranks.comm.size() > 1 {
            let lists =
                self.ranks
                    .halo
                    .contact_selection(&self.nodes, c.radius(), &*self.ranks.comm);
            self.install_contact_ghosts(&lists);
        }
        if let Some(c) = &mut self.contact {
            c.rebuild(&self.nodes, &self.bonds, &self.chunks, self.kernel.isa);
        }
        self.broke.iter_mut().for_each(|b| *b = false);
        self.contact_build_s += clock.elapsed().as_secs_f64();
    }

    /// After the parallel pass: this step's least stretches become the nodes' (and the
    /// ghosts'), the thresholds' bounds follow, the reactions are summed, and a law's
    /// error reaches every rank; the first break's time `t` [s] is kept.
    fn finish_pass(&mut self, t: f64) {
        std::mem::swap(&mut self.nodes.s_min, &mut self.s_min_next);
        let clock = std::time::Instant::now();
        let comm = &*self.ranks.comm;
        self.ranks.halo.bond_values(&mut self.nodes.s_min, comm);
        self.nodes.update_ghost_stretch();
        let most = |k: usize, from: f64| self.chunk_max.iter().map(|c| c[k]).fold(from, f64::max);
        let (max_s_min, stiffest) = (most(0, f64::NEG_INFINITY), most(1, 0.0));
        let worst = self.guard.chunk_worst.iter().cloned().fold(0.0, f64::max);
        // One reduction for all four: the thresholds' bound, the guard's worst node,
        // until a bond has broken somewhere whether one did here, and the stiffest node
        // in contact.
        let broke_here = self.first_break.is_none() && most(2, 0.0) > 0.0;
        let mut top = [
            max_s_min,
            worst,
            if broke_here { 1.0 } else { 0.0 },
            stiffest,
        ];
        comm.max_f64(&mut top);
        if self.first_break.is_none() && top[2] > 0.0 {
            self.first_break = Some(t);
        }
        self.clock.follow_contacts(top[3]);
        self.kernel.set_bounds(top[0]);
        self.rigid.sum_reactions(self.chunks.len(), comm);
        if self.laws.general {
            self.laws.error.take(comm);
        }
        self.ranks.comm_s += clock.elapsed().as_secs_f64();
        self.judge(top[1]);
    }
}

/// The second half kick: Δt/2 [s], and the damping factor of a rest (1 without).
#[derive(Clone, Copy)]
struct Kick {
    half_dt: f64,
    damp: f64,
}

/// What the general path (plugin laws, fatigue) needs beyond the PMB kernel.
struct General<'a> {
    context: GeneralContext<'a>,
    law_state: Disjoint<f64>,
    /// The cycle's stretch extremes (fatigue only).
    extremes: Option<(Disjoint<f64>, Disjoint<f64>, &'a [bool])>,
    scratch: &'a [Mutex<LawScratch>],
    error: &'a LawError,
    /// Set once a law has failed: the step is lost anyway, so no more calls.
    failed: &'a AtomicBool,
}

/// One force pass: what every chunk reads, and the arrays each chunk writes its own part
/// of (nodes, their bond ends, its slot of the per-chunk arrays).
struct Pass<'a> {
    offsets: &'a [u32],
    neighbour: &'a [u32],
    inv_length: &'a [f32],
    inv_fix: &'a [i8],
    pair: &'a [u8],
    state: &'a [[f64; 4]],
    density: &'a [f64],
    body_force: &'a [[f64; 3]],
    load_amplitude: &'a [u8],
    load_density: &'a [[f64; 3]],
    /// Per amplitude of a load: its factors at the step's start and end.
    factors: &'a [[f64; 2]],
    /// The factor on every load ([`super::Timed::level`]).
    level: f64,
    constraint: &'a [u8],
    s_prev: &'a [f64],
    kernel: &'a PairKernel,
    held: &'a [Held],
    motions: &'a [Motion],
    contact: Option<&'a ShortRangeContact>,
    impactors: &'a [RigidState],
    supports: &'a [SupportState],
    indenters: &'a [IndenterState],
    /// Reaction sums per chunk ([`crate::bodies::Reaction`]).
    reaction_slots: usize,
    any_rigid: bool,
    general: Option<General<'a>>,
    /// The LPS part, and each node's bond class.
    lps: Option<(&'a Lps, &'a [u8])>,
    kick: Option<Kick>,
    weight: Disjoint<u16>,
    velocity: Disjoint<[f64; 3]>,
    acceleration: Disjoint<[f64; 3]>,
    s_next: Disjoint<f64>,
    /// Per chunk: its nodes' largest least stretch, the largest stiffness over density
    /// of a node in contact, (K_bonds + K_contact)/ρ [1/s²], and 1 if one of its nodes
    /// lost a bond in the pass (else 0).
    chunk_max: Disjoint<[f64; 3]>,
    /// Per chunk: the guard's worst node measure.
    chunk_worst: Disjoint<f64>,
    /// Per node: its energy ledger ([`super::ledger`]).
    ledger: Disjoint<[f64; 4]>,
    /// Whether any prescribed velocity or body force can do work.
    does_work: bool,
    broke: Disjoint<bool>,
    /// Per node: whether its family holds no live bond ([`Simulation::dead`]).
    dead: Disjoint<bool>,
    /// Per node, where the step follows the contacts: its live bond stiffness [N/m⁴].
    bond_stiffness: Option<Disjoint<f64>>,
    /// Node ids over all ranks, which order the contact sums.
    global_id: &'a [u64],
    pairs: &'a [PairProperties],
    reaction: Disjoint<[ExactSum; 3]>,
    /// Per node: the contact substeps of the step now ending.
    substeps: &'a [u8],
}

/// What the general path of one chunk writes: its bond ends' law state and cycle
/// extremes, and the thread's scratch.
struct ChunkLaws<'g> {
    general: &'g General<'g>,
    law_state: &'g mut [f64],
    hi: &'g mut [f64],
    lo: &'g mut [f64],
    scratch: std::sync::MutexGuard<'g, LawScratch>,
}

impl<'a> Pass<'a> {
    /// The pass over `sim`'s arrays, and the chunks to run it on.
    fn new(
        sim: &'a mut Simulation,
        kick: Option<Kick>,
        failed: &'a AtomicBool,
    ) -> (Self, &'a [Range<usize>]) {
        let Simulation {
            nodes,
            bonds,
            pairs,
            kernel,
            lps,
            held,
            timed,
            chunks,
            chunk_max,
            s_min_next,
            broke,
            dead,
            bond_stiffness,
            laws,
            contact,
            rigid,
            guard,
            substeps,
            ledger,
            ..
        } = sim;
        let Nodes {
            state,
            velocity,
            acceleration,
            density,
            body_force,
            load_amplitude,
            load_density,
            constraint,
            s_min,
            global_id,
            class,
            ..
        } = nodes;
        let (kernel, pairs) = (&*kernel, &*pairs);
        let general = laws.general_path().then(|| General {
            context: GeneralContext {
                pairs,
                laws: &laws.table.bond,
                kernel,
                stride: laws.stride,
                node_state: &laws.node,
                node_stride: laws.node_stride,
            },
            law_state: Disjoint::new(&mut laws.state),
            extremes: (laws.fatigue() && laws.record_extremes).then(|| {
                (
                    Disjoint::new(&mut laws.cycle_hi),
                    Disjoint::new(&mut laws.cycle_lo),
                    &laws.pair_fatigues[..],
                )
            }),
            scratch: &laws.scratch,
            error: &laws.error,
            failed,
        });
        let pass = Pass {
            offsets: &bonds.offsets,
            neighbour: &bonds.neighbour,
            inv_length: &bonds.inv_length,
            inv_fix: &bonds.inv_length_fix,
            pair: &bonds.pair,
            state,
            density,
            body_force,
            load_amplitude,
            load_density,
            factors: &timed.factors,
            level: timed.level,
            constraint,
            s_prev: s_min,
            kernel,
            held,
            motions: &timed.motions,
            contact: contact.as_ref(),
            impactors: &rigid.impactors,
            supports: &rigid.supports,
            indenters: &rigid.indenters,
            reaction_slots: rigid.reaction_slots(),
            any_rigid: rigid.any(),
            general,
            lps: lps.as_ref().map(|l| (l, &class[..])),
            kick,
            weight: Disjoint::new(&mut bonds.weight),
            velocity: Disjoint::new(velocity),
            acceleration: Disjoint::new(acceleration),
            s_next: Disjoint::new(s_min_next),
            chunk_max: Disjoint::new(chunk_max),
            chunk_worst: Disjoint::new(&mut guard.chunk_worst),
            does_work: guard.does_work,
            ledger: Disjoint::new(ledger),
            broke: Disjoint::new(broke),
            dead: Disjoint::new(dead),
            bond_stiffness: (!bond_stiffness.is_empty()).then(|| Disjoint::new(bond_stiffness)),
            global_id,
            pairs,
            reaction: Disjoint::new(&mut rigid.chunk_reaction),
            substeps,
        };
        (pass, chunks)
    }

    /// Chunk `c`, nodes `r`: every node's force, acceleration and (in a step) velocity.
    fn chunk(&self, c: usize, r: Range<usize>) {
        let (b0, b1) = (self.offsets[r.start] as usize, self.offsets[r.end] as usize);
        let nr = self.reaction_slots;
        // SAFETY: chunk c owns nodes r and their bond ends b0..b1; no other task touches
        // them, and chunk c alone writes chunk_max[c] and its reactions c·nr..(c+1)·nr.
        let (mut kb, w, ve, ac, sn, cm, cw, ld, br, re, dead) = unsafe {
            (
                self.bond_stiffness.as_ref().map(|k| k.slice(r.clone())),
                self.weight.slice(b0..b1),
                self.velocity.slice(r.clone()),
                self.acceleration.slice(r.clone()),
                self.s_next.slice(r.clone()),
                self.chunk_max.slice(c..c + 1),
                self.chunk_worst.slice(c..c + 1),
                self.ledger.slice(r.clone()),
                self.broke.slice(r.clone()),
                self.reaction.slice(c * nr..(c + 1) * nr),
                self.dead.slice(r.clone()),
            )
        };
        for x in re.iter_mut().flatten() {
            if x.touched() {
                x.clear();
            }
        }
        let list = self.contact.map(|ct| ct.list(c));
        let mut laws = self.general.as_ref().map(|g| g.chunk(b0..b1));
        let (mut m, mut stiffest, mut any_broke) = (f64::NEG_INFINITY, 0.0f64, false);
        for (li, i) in r.clone().enumerate() {
            let (a, b) = (self.offsets[i] as usize, self.offsets[i + 1] as usize);
            let fam = Family {
                neighbour: &self.neighbour[a..b],
                inv_length: &self.inv_length[a..b],
                inv_fix: &self.inv_fix[a..b],
                weight: &mut w[a - b0..b - b0],
                pair: &self.pair[a..b],
            };
            let yi = self.state[i];
            let lps = self.lps.and_then(|(l, class)| {
                l.class(class[i]).map(|lc| LpsContext {
                    coef: &l.coef,
                    layout: l.layout,
                    own: l.coef[i],
                    pair: &l.pair,
                    class: lc,
                    m: l.m[i],
                })
            });
            // A family with no live bond gives what the PMB and LPS kernels would: +0
            // force, least stretch 0, nothing broken.
            let skip = dead[li] && (laws.is_none() || lps.is_some());
            // (Checked wherever debug assertions are on, the tests included: a flag may
            // lag a family that has died, never run ahead of one that lives.)
            debug_assert!(
                !dead[li] || none_live(fam.weight),
                "node {i} is flagged as having no live bond, but has one"
            );
            let (mut f, smin, broke_now, released) = match (laws.as_mut(), lps) {
                _ if skip => ([0.0; 3], 0.0, false, Released::default()),
                (_, Some(cx)) => lps_family_force(
                    yi,
                    self.s_prev[i],
                    fam,
                    self.state,
                    self.s_prev,
                    self.kernel,
                    &cx,
                ),
                (None, None) => family_force(
                    yi,
                    self.s_prev[i],
                    fam,
                    self.state,
                    self.s_prev,
                    self.kernel,
                ),
                (Some(l), None) => self.general_force(i, yi, fam, a - b0..b - b0, l),
            };
            sn[li] = smin;
            m = m.max(smin);
            br[li] |= broke_now;
            any_broke |= broke_now;
            if broke_now {
                dead[li] = none_live(&w[a - b0..b - b0]);
                let last = self.kick.map(|k| (2.0 * k.half_dt, ve[li]));
                ld[li][ledger::BROKEN] += broken_energy(released, yi[3], last, self.kernel);
            }
            let inv_rho = 1.0 / self.density[i];
            if let (Some(ct), Some(list)) = (self.contact, list) {
                let at = (self.state, self.global_id);
                let wi = &w[a - b0..b - b0];
                let (cf, springs, clean) =
                    ct.force(list, li, yi, at, wi, (br[li], self.kernel.isa));
                // Until it loses another bond, a clean bonded run need not be read again.
                br[li] &= !clean;
                for k in 0..3 {
                    f[k] += cf[k];
                }
                if let Some(kb) = kb.as_deref_mut() {
                    if broke_now {
                        let fam = FamilySlices {
                            neighbour: &self.neighbour[a..b],
                            inv_length: &self.inv_length[a..b],
                            inv_fix: &self.inv_fix[a..b],
                            weight: &w[a - b0..b - b0],
                            pair: &self.pair[a..b],
                        };
                        kb[li] = slices_sum(&fam, self.pairs, self.state, bond_stiffness);
                    }
                    if springs > 0.0 {
                        stiffest = stiffest.max((kb[li] + springs) * inv_rho);
                    }
                }
            }
            // The rigid bodies' pushes [N/m³], and the substeps of the step ending.
            let (mut pushes, closing) = ([0.0; 3], self.substeps[i]);
            if self.any_rigid {
                pushes = self.rigid_pushes(yi, &mut f, re, closing);
            }
            let (bf, bf_before) = self.body_force_of(i);
            let acc = [
                (f[0] + bf[0]) * inv_rho,
                (f[1] + bf[1]) * inv_rho,
                (f[2] + bf[2]) * inv_rho,
            ];
            let before = std::mem::replace(&mut ac[li], acc);
            if let Some(k) = self.kick {
                let c = self.constraint[i];
                let held = held_of(self.held, c);
                if self.does_work && (held.is_some() || bf != [0.0; 3] || bf_before != [0.0; 3]) {
                    let (dt, mass) = (2.0 * k.half_dt, (self.density[i], yi[3]));
                    let held = held.map(|h| (h, self.motions[c as usize - 1].before));
                    let bf = (bf_before, bf);
                    work(&mut ld[li], dt, ve[li], (before, acc), mass, bf, held);
                }
                // A node that took substeps has had all but 1/N of its push's share.
                let a = if closing > 1 {
                    let rest = (1.0 - 1.0 / f64::from(closing)) * inv_rho;
                    [0, 1, 2].map(|d| acc[d] - rest * pushes[d])
                } else {
                    acc
                };
                let taken = velocity_verlet::kick(k.half_dt, k.damp, &mut ve[li], a, held);
                if taken != 0.0 {
                    ld[li][ledger::DAMPED] += taken * self.density[i] * yi[3];
                }
            }
        }
        cm[0] = [m, stiffest, f64::from(u8::from(any_broke))];
        // The guard's pass, apart from the force loop so as not to crowd it.
        let worst = (0..r.len())
            .map(|li| guard::worst_of(ve[li], ac[li]))
            .fold(0.0f64, f64::max);
        cw[0] = worst;
    }

    /// Node `i`'s body-force density [N/m³] at the step's end and at its start: the
    /// constant loads and, where one acts, the load that varies times its factors.
    #[inline]
    fn body_force_of(&self, i: usize) -> ([f64; 3], [f64; 3]) {
        let (b, k, d) = (
            self.body_force[i],
            self.load_amplitude[i],
            self.load_density[i],
        );
        body_force_at(b, (k, d), self.factors, self.level)
    }

    /// The general path's force on node `i` at `yi` from `fam`, whose bond ends are
    /// `ends` of the chunk's; after a law has failed, nothing (the step is lost).
    #[inline]
    fn general_force(
        &self,
        i: usize,
        yi: [f64; 4],
        fam: Family<'_>,
        ends: Range<usize>,
        l: &mut ChunkLaws<'_>,
    ) -> ([f64; 3], f64, bool, Released) {
        let g = l.general;
        if g.failed.load(Ordering::Relaxed) {
            return ([0.0; 3], 0.0, false, Released::default());
        }
        let stride = g.context.stride;
        let ext = g.extremes.as_ref().map(|&(_, _, pair_fatigues)| Extremes {
            hi: &mut l.hi[ends.clone()],
            lo: &mut l.lo[ends.clone()],
            pair_fatigues,
        });
        let st = &mut l.law_state[ends.start * stride..ends.end * stride];
        let s_i = self.s_prev[i];
        match general_family_force(
            (i, yi),
            s_i,
            fam,
            self.state,
            self.s_prev,
            &g.context,
            st,
            ext,
            &mut l.scratch,
        ) {
            Ok(x) => x,
            Err(e) => {
                g.failed.store(true, Ordering::Relaxed);
                g.error.report(e);
                ([0.0; 3], 0.0, false, Released::default())
            }
        }
    }

    /// Adds the rigid bodies' pushes on a node at `yi` to its force density `f` [N/m³],
    /// and their reactions to the chunk's sums `re` [N]: the force, and for a node that
    /// took `closing` substeps what the closing kick takes less than it ([`Reaction`]).
    /// Returns the pushes' force density [N/m³].
    #[inline]
    fn rigid_pushes(
        &self,
        yi: [f64; 4],
        f: &mut [f64; 3],
        re: &mut [[ExactSum; 3]],
        closing: u8,
    ) -> [f64; 3] {
        let inv_v = 1.0 / yi[3];
        // What the closing kick takes less than the force: nothing without substeps.
        let owed = 1.0 - 1.0 / f64::from(closing);
        let mut sum = [0.0; 3];
        let pushes = self
            .impactors
            .iter()
            .map(|rb| rb.push(yi))
            .chain(self.indenters.iter().map(|ind| ind.push(yi)));
        for (k, p) in pushes.enumerate().filter(|(_, p)| *p != [0.0; 3]) {
            let at = Reaction::ALL * k;
            for d in 0..3 {
                f[d] += p[d] * inv_v;
                sum[d] += p[d] * inv_v;
                re[at + Reaction::Force as usize][d].add(-p[d]);
                re[at + Reaction::Closing as usize][d].add(owed * p[d]);
            }
        }
        for s in self.supports {
            let p = s.push(yi);
            for d in 0..3 {
                f[d] += p[d] * inv_v;
                sum[d] += p[d] * inv_v;
            }
        }
        sum
    }
}

impl<'a> General<'a> {
    /// The part of the general path's arrays that bond ends `ends` own, and this thread's
    /// scratch (one lock a chunk, never contended).
    fn chunk<'g>(&'g self, ends: Range<usize>) -> ChunkLaws<'g>
    where
        'a: 'g,
    {
        let stride = self.context.stride;
        // SAFETY: bond ends `ends` are one chunk's, which one task handles.
        let (law_state, hi, lo) = unsafe {
            let law_state = self.law_state.slice(ends.start * stride..ends.end * stride);
            match &self.extremes {
                Some((hi, lo, _)) => (law_state, hi.slice(ends.clone()), lo.slice(ends)),
                None => (law_state, &mut [][..], &mut [][..]),
            }
        };
        let t = rayon::current_thread_index().unwrap_or(0) % self.scratch.len();
        let scratch = self.scratch[t].lock().unwrap_or_else(|e| e.into_inner());
        ChunkLaws {
            general: self,
            law_state,
            hi,
            lo,
            scratch,
        }
    }
}

/// A node's body-force density [N/m³] at the step's end and at its start: its constant
/// loads `b`, and where one varies (`load`: its amplitude's number, 0 for none, and its
/// density at factor 1) that one times its amplitude's `factors` there; all times
/// `level` (1 but at a fatigue cycle's trough, and then exact).
#[inline]
pub(super) fn body_force_at(
    b: [f64; 3],
    (k, d): (u8, [f64; 3]),
    factors: &[[f64; 2]],
    level: f64,
) -> ([f64; 3], [f64; 3]) {
    let (end, start) = match k {
        0 => (b, b),
        k => {
            let [f0, f1] = factors[k as usize - 1];
            let at = |f: f64| [0, 1, 2].map(|c| b[c] + f * d[c]);
            (at(f1), at(f0))
        }
    };
    (end.map(|x| x * level), start.map(|x| x * level))
}

/// Adds a step's work [J] on a node of density `rho` [kg/m³] and volume `volume` [m³]
/// to its ledger: its body force (the mean of `bf`, at the step's start and end [N/m³])
/// and, on the components `held` prescribes, the constraint's reaction, each times the
/// step's displacement Δt·v, `v` the velocity of the drift [m/s]. The reaction is what
/// changes the node's velocity from the one held the step before (`held.1` [m/s]) to the
/// one held now, less every other force on the node (the mean of the step's two ends:
/// accelerations `a`).
#[inline(never)]
fn work(
    ledger: &mut [f64; 4],
    dt: f64,
    v: [f64; 3],
    a: ([f64; 3], [f64; 3]),
    (rho, volume): (f64, f64),
    bf: ([f64; 3], [f64; 3]),
    held: Option<(&Held, [f64; 3])>,
) {
    let m = rho * volume;
    for d in 0..3 {
        let moved = dt * v[d];
        if let Some((_, before)) = held.filter(|h| h.0.mask[d]) {
            if v[d] != before[d] {
                ledger[ledger::HELD] += 0.5 * m * (v[d] * v[d] - before[d] * before[d]);
            }
            ledger[ledger::HELD] -= 0.5 * m * (a.0[d] + a.1[d]) * moved;
        }
        ledger[ledger::BODY] += volume * (0.5 * (bf.0[d] + bf.1[d])) * moved;
    }
}

/// The energy [J] that bonds broken at a node's end of volume `volume` [m³] take from
/// the balance: what they held (`released`), and the work their force does in the step
/// they break in, which the bond energy does not see. A bond that still acts in that step
/// pulls on for the next drift; one gone at once stopped pulling in the drift just made:
/// ½ F·Δy either way, Δy the node's drift Δt v of the step (`last`: Δt [s], v [m/s]) for
/// the next, to first order.
#[inline(never)]
fn broken_energy(
    released: Released,
    volume: f64,
    last: Option<(f64, [f64; 3])>,
    k: &PairKernel,
) -> f64 {
    let Some((dt, v)) = last else {
        return released.energy * volume;
    };
    let f = released.force;
    let work = 0.5 * dt * (f[0] * v[0] + f[1] * v[1] + f[2] * v[2]);
    let work = if k.acts_while_breaking { -work } else { work };
    (released.energy + work) * volume
}
