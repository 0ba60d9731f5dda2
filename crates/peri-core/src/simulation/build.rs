//! Building a simulation from a scenario: check, fill, find the bonds (this rank's part
//! only, on several ranks), apply the boundary conditions, set up laws, contact and rigid
//! bodies, choose the time step, and compute the first accelerations.

use std::sync::Arc;

use rayon::prelude::*;

use super::relax::Relax;
use super::{Clock, Guard, Ranks, Simulation, Timed};
use crate::bodies::rigid::{IndenterState, RigidState, SupportState};
use crate::bodies::schedule::Tracker;
use crate::bodies::RigidBodies;
use crate::contact::short_range::ShortRangeContact;
use crate::error::{CoreError, Result};
use crate::forces::laws::Laws;
use crate::forces::lps::Lps;
use crate::forces::pmb::PairKernel;
use crate::input::{ContactSettings, Scenario, Solver, Timestep};
use crate::integrate::chunks::chunk_ranges;
use crate::model::bonds::family::{self, FamilyInput};
use crate::model::bonds::line_of_sight::Notches;
use crate::model::bonds::stiffness::{bond_stiffness, family_sum, weighted_volume};
use crate::model::bonds::surface_correction::apply_surface_correction;
use crate::model::bonds::BondFamilies;
use crate::model::constraints::apply_boundary_conditions;
use crate::model::fill::{fill_bodies, validate};
use crate::model::nodes::Nodes;
use crate::model::pairs::{pair_table, BondClass, PairProperties};
use crate::model::periodic::add_periodic_ghosts;
use crate::parallel::comm::{self, Comm, Solo};
use crate::parallel::decomposition;
use crate::parallel::halo::{self, Halo};

/// The bond families this process holds, with what was learnt while finding them.
struct Families {
    bonds: BondFamilies,
    /// The nodes whose families these are, in order.
    owned: Vec<u32>,
    /// Each node's rank (empty on one process).
    part: Vec<u32>,
    /// Bond ends of the whole model (0 on one process: counted from `bonds`).
    global_bond_ends: u64,
    /// Wall time of the search [s].
    seconds: f64,
    /// Bond ends each cut removed, over all ranks, by name.
    cuts: Vec<(String, u64)>,
    /// The warning that two bodies fill the same place, if they do.
    overlap: Option<String>,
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
                place: None,
            });
        }
        nodes.n_owned = n;
        let (pairs, laws) = pair_table(&classes, &sc.materials, &sc.interfaces);
        let max_horizon = pairs.iter().map(|p| p.horizon).fold(0.0, f64::max);
        add_periodic_ghosts(&mut nodes, &sc.periodic, max_horizon)?;
        let n_total = nodes.len();
        nodes.acceleration = vec![[0.0; 3]; n_total];
        nodes.body_force = vec![[0.0; 3]; n_total];
        nodes.load_amplitude = vec![0; n_total];
        nodes.load_density = vec![[0.0; 3]; n_total];
        nodes.constraint = vec![0; n_total];
        nodes.s_min = vec![0.0; n_total];
        let fam = find_families(sc, &mut nodes, &pairs, &classes, &*comm)?;
        let prescribed = apply_boundary_conditions(sc, &mut nodes)?;
        let global_nodes = n as u64;
        let (nodes, bonds, halo, global_bond_ends) = if comm.size() > 1 {
            let (nodes, bonds, halo) =
                halo::restrict(&nodes, fam.bonds, &fam.owned, &fam.part, &*comm);
            (nodes, bonds, halo, fam.global_bond_ends)
        } else {
            let ends = fam.bonds.len() as u64;
            (nodes, fam.bonds, Halo::default(), ends)
        };
        let (n, n_total) = (nodes.n_owned, nodes.len());
        let mut halo = halo;
        let lps = Lps::new(&classes, &sc.materials, &pairs).map(|mut l| {
            l.weigh(&bonds, &nodes.class, &nodes.state, n_total);
            // The ghosts' weighted volumes, once: they never change.
            halo.bond_values(&mut l.m, &*comm);
            nodes.copy_to_images(&mut l.m);
            l
        });
        let chunks = chunk_ranges(&bonds, n);
        let n_chunks = chunks.len();
        let threads = pool.current_num_threads();
        let mut warnings: Vec<String> = fam.overlap.iter().cloned().collect();
        let laws = Laws::new(
            laws,
            &pairs,
            (bonds.len(), n_total),
            || (0..n).map(|i| bonds.range(i).len()).max().unwrap_or(0),
            threads,
            &mut warnings,
        );
        laws.check_state_based(&pairs)
            .map_err(|why| CoreError::BadMaterial {
                what: "the scenario's materials".into(),
                why,
            })?;
        let mut sim = Simulation {
            kernel: PairKernel::new(&pairs, sc.break_order),
            s_min_next: vec![0.0; n_total],
            chunk_max: vec![[0.0; 3]; chunks.len()],
            broke: vec![false; n],
            dead: vec![false; n],
            bond_stiffness: Vec::new(),
            first_break: None,
            substeps: vec![1; n],
            ledger: vec![[0.0; 4]; n],
            rigid_work: 0.0,
            initial_energy: 0.0,
            relax: None,
            chunks,
            nodes,
            bonds,
            pairs,
            held: prescribed.held,
            timed: Timed {
                motions: prescribed.motions,
                factors: (prescribed.amplitudes.iter())
                    .map(|a| [a.at(0.0); 2])
                    .collect(),
                amplitudes: prescribed.amplitudes,
                loads: prescribed.loads,
                level: 1.0,
            },
            clock: Clock {
                dt_taken: (f64::INFINITY, 0.0),
                ..Clock::default()
            },
            laws,
            lps,
            contact: None,
            rigid: RigidBodies {
                stop_after_impacts: sc.stop_after_impacts,
                ..Default::default()
            },
            ranks: Ranks {
                comm,
                halo,
                global_nodes,
                global_bond_ends,
                comm_s: 0.0,
            },
            pool,
            warnings,
            family_build_s: fam.seconds,
            contact_build_s: 0.0,
            cuts: fam.cuts,
            guard: Guard {
                chunk_worst: vec![0.0; n_chunks],
                limit2: f64::INFINITY,
                bodies: sc.bodies.iter().map(|b| b.name.clone()).collect(),
                ..Guard::default()
            },
        };
        let h_max = sim.largest_spacing();
        sim.set_up_contact(sc.contact, h_max, classes.len(), threads);
        sim.set_up_rigid_bodies(sc, h_max)?;
        sim.clock.stable_dt = sim.estimate_stable_dt();
        sim.clock.dt = sim.choose_dt(sc.timestep)?;
        sim.clock.adaptive = match sc.timestep {
            Timestep::Auto { safety } if sc.contact.is_some() => Some(safety),
            _ => None,
        };
        if let Solver::Relaxation(r) = sc.solver {
            // The iteration's own step is the bonds' stable one (its fictitious densities
            // scale with it); the run's step is the load step.
            let h = sim.clock.stable_dt;
            if !h.is_finite() {
                return Err(CoreError::NoStableStep);
            }
            let indenters = sim.rigid.indenters.len();
            let counts = (sim.nodes.n_owned, n_chunks, indenters);
            let rx = Relax::new(r, h, counts, true);
            sim.relax = Some(rx.with_room_for_peak(sim.laws.state.len(), sim.laws.node.len()));
            sim.kernel.hold_bonds(true);
            // Fatigue counts the stretches of equilibria, not of the iterations.
            sim.laws.record_extremes = false;
            sim.clock.dt = r.load_step;
            sim.clock.adaptive = None;
        }
        let relaxed_rest = sc
            .impactors
            .iter()
            .find_map(|i| i.schedule.and_then(|s| s.relax));
        if let (None, Some(rest)) = (&sim.relax, relaxed_rest) {
            // The rests' relaxations (each takes its own schedule's settings).
            let r = crate::input::Relaxation {
                tolerance: rest.tolerance,
                max_iterations: rest.max_iterations,
                load_step: sim.clock.dt,
                cycles: None,
            };
            let counts = (sim.nodes.n_owned, n_chunks, sim.rigid.indenters.len());
            sim.relax = Some(Relax::new(r, sim.clock.stable_dt, counts, false));
        }
        sim.clock.base_dt = sim.clock.dt;
        let phase = crate::bodies::substeps::PHASE_PER_SUBSTEP / sim.clock.dt;
        for rb in &mut sim.rigid.impactors {
            rb.support_stiffness = rb.mass * phase * phase;
        }
        sim.refuse_impactors_in_supports(sc)?;
        sim.refresh_bond_stiffness();
        sim.set_guard(h_max);
        // The vector bond loops read the far ends (and gather their least stretches)
        // unchecked: every bond must end at a node the state holds, owned or a ghost of
        // the bonds (contact ghosts come after those, and go before them never).
        let held = sim.nodes.len();
        if let Some(&j) = sim.bonds.neighbour.iter().find(|&&j| j as usize >= held) {
            return Err(CoreError::BadIndex {
                what: "a bond's far end (peri's own bond search made it: please report)".into(),
                place: None,
                kind: "node",
                index: j as usize,
                count: held,
            });
        }
        sim.find_dead();
        sim.force_pass(false);
        sim.set_relaxation_floor();
        sim.initial_energy = sim.observables().total_energy();
        Ok(sim)
    }

    /// Node–node contact, sized by the largest node spacing `h_max` [m] of any rank.
    fn set_up_contact(
        &mut self,
        settings: Option<ContactSettings>,
        h_max: f64,
        classes: usize,
        threads: usize,
    ) {
        // Skins that follow the nodes' speeds on one rank; on several, the contact ghosts
        // are chosen by one radius for all.
        let adaptive = self.ranks.comm.size() == 1;
        self.contact = settings.map(|s| {
            ShortRangeContact::new(
                &self.nodes,
                h_max,
                &self.pairs,
                classes,
                s,
                &self.chunks,
                threads,
                adaptive,
            )
        });
    }

    /// The largest node spacing h = ∛V of any node on any rank [m].
    fn largest_spacing(&self) -> f64 {
        let h = self
            .nodes
            .state
            .iter()
            .map(|y| y[3].cbrt())
            .fold(0.0, f64::max);
        comm::max_f64(&*self.ranks.comm, h)
    }

    /// Impactors, supports and indenters with their default penalties (the indenters' from
    /// the largest node spacing `h_max` [m]), the schedules' trackers, and the reaction sums.
    fn set_up_rigid_bodies(&mut self, sc: &Scenario, h_max: f64) -> Result<()> {
        let k_default = self.default_penalty();
        self.rigid.impactors = self.impactor_states(sc, k_default)?;
        self.rigid.supports = sc
            .supports
            .iter()
            .map(|s| s.validate().map(|_| SupportState::new(s, k_default)))
            .collect::<Result<_>>()?;
        // K p² with K = (linear default)/h: the same tangent stiffness at p = h/2.
        self.rigid.indenters = sc
            .indenters
            .iter()
            .map(|ind| {
                ind.validate()
                    .map(|_| IndenterState::new(ind, k_default / h_max, 0.0))
            })
            .collect::<Result<_>>()?;
        for (s, st) in sc.supports.iter().zip(&self.rigid.supports) {
            self.refuse_inside("support", &s.name, |y| st.push(y))?;
        }
        let gaps: Vec<String> = (sc.supports.iter().zip(&self.rigid.supports))
            .filter_map(|(s, st)| self.gap_warning(&s.name, st))
            .collect();
        self.warnings.extend(gaps);
        for (ind, st) in sc.indenters.iter().zip(&self.rigid.indenters) {
            self.refuse_inside("indenter", &ind.name, |y| st.push(y))?;
        }
        self.rigid.substeps = sc.rigid_contact == crate::RigidContact::Substeps;
        self.rigid.size_reactions(self.chunks.len());
        // Every impactor is followed, one without a schedule through one impact; each
        // knows how far the target reaches along its approach, to tell a perforation.
        let mut trackers = Vec::with_capacity(sc.impactors.len());
        for (k, imp) in sc.impactors.iter().enumerate() {
            let schedule = imp.schedule.unwrap_or(crate::Schedule::new(1));
            let mut t = Tracker::new(k, schedule, &self.rigid.impactors[k]);
            let dir = t.approach().unwrap_or_default();
            let nd = &self.nodes;
            let far = nd.reference[..nd.n_owned]
                .iter()
                .map(|x| x[0] * dir[0] + x[1] * dir[1] + x[2] * dir[2])
                .fold(f64::NEG_INFINITY, f64::max);
            t.far = comm::max_f64(&*self.ranks.comm, far);
            trackers.push(t);
        }
        self.rigid.trackers = trackers;
        Ok(())
    }

    /// A warning for a support whose nearest nodes stand off it by a fifth to a whole of
    /// their spacing (collective). A support pushes a node only once the node itself
    /// crosses its surface, and a body's nodes sit half a spacing inside its shape, so a
    /// support drawn at the shape's face leaves the body that far to move before it holds
    /// it: a slab so placed on its floor gathered the hammer's blows as speed and fell onto
    /// the floor at 1 m/s eight impacts later. (A mesh's cell centres stand off a curved
    /// anvil by less than a fifth where the anvil is put through the lowest of them.)
    fn gap_warning(&self, name: &str, st: &SupportState) -> Option<String> {
        let nodes = &self.nodes;
        let (gap, spacing) = (0..nodes.n_owned)
            .map(|i| {
                let y = nodes.state[i];
                let d = [0, 1, 2].map(|k| y[k] - st.position[k]);
                (st.shape.clearance(d), y[3].cbrt())
            })
            .min_by(|a, b| (a.0 / a.1).total_cmp(&(b.0 / b.1)))
            .unwrap_or((f64::INFINITY, 1.0));
        let comm = &*self.ranks.comm;
        let least = comm::min_f64(comm, gap / spacing);
        // The gap itself from the rank that holds the least share of a spacing.
        let gap = comm::min_f64(
            comm,
            if gap / spacing == least {
                gap
            } else {
                f64::INFINITY
            },
        );
        (0.2..1.0).contains(&least).then(|| {
            format!(
                "support `{name}`: its nearest nodes lie {gap:.4e} m ({least:.2} of their \
                 spacing) off its surface; a support pushes a node only once the node \
                 crosses the surface, so a body resting on it moves that far before it is \
                 held: put the surface through those nodes"
            )
        })
    }

    /// Refuses an impactor that reaches into a support at the start.
    fn refuse_impactors_in_supports(&self, sc: &Scenario) -> Result<()> {
        for (imp, rb) in sc.impactors.iter().zip(&self.rigid.impactors) {
            if let Some((k, depth, _)) = self.rigid.support_reach(rb).next() {
                return Err(CoreError::ImpactorInSupport {
                    impactor: imp.name.clone(),
                    support: sc.supports[k].name.clone(),
                    depth,
                });
            }
        }
        Ok(())
    }

    /// Refuses a support or indenter (`kind`, `name`) whose `push` moves some node now: a
    /// rigid surface inside a body would launch it (collective).
    fn refuse_inside(
        &self,
        kind: &'static str,
        name: &str,
        push: impl Fn([f64; 4]) -> [f64; 3],
    ) -> Result<()> {
        let n = self.nodes.n_owned;
        let pushed = |i: &usize| push(self.nodes.state[*i]) != [0.0; 3];
        let first = (0..n).find(pushed);
        let inside = (0..n).filter(pushed).count();
        let inside = comm::sum_u64(&*self.ranks.comm, inside as u64) as usize;
        if inside == 0 {
            return Ok(());
        }
        let example = first.map(|i| [self.nodes.global_id[i] as f64, self.nodes.body[i] as f64]);
        let at = comm::first_numbers(&*self.ranks.comm, example.as_ref().map(|e| &e[..]))
            .expect("some rank has a node inside");
        Err(CoreError::RigidInsideBody {
            kind,
            name: name.to_owned(),
            nodes: inside,
            example: at[0] as u64,
            body: self.guard.bodies[at[1] as usize].clone(),
        })
    }

    /// The default penalty stiffness K = 2κ of the stiffest node [N/m] (see `bodies::rigid`).
    fn default_penalty(&self) -> f64 {
        let k = (0..self.nodes.n_owned)
            .map(|i| 2.0 * self.nodes.state[i][3] * self.node_stiffness(i))
            .fold(0.0, f64::max);
        comm::max_f64(&*self.ranks.comm, k)
    }

    /// The impactors' initial states, with the default penalty `k_default` where none is
    /// given; refused where an impactor starts inside a body.
    fn impactor_states(&self, sc: &Scenario, k_default: f64) -> Result<Vec<RigidState>> {
        let n = self.nodes.n_owned;
        sc.impactors
            .iter()
            .map(|imp| {
                imp.validate()?;
                let state = RigidState::new(imp, k_default);
                let inside = (0..n)
                    .filter(|&i| state.push(self.nodes.state[i]) != [0.0; 3])
                    .count();
                let inside = comm::sum_u64(&*self.ranks.comm, inside as u64) as usize;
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

    /// Where the step follows the contacts: every owned node's bond stiffness, as the
    /// force pass keeps it (from the bonds as they are now).
    pub(super) fn refresh_bond_stiffness(&mut self) {
        self.bond_stiffness = match self.clock.adaptive {
            Some(_) => (0..self.nodes.n_owned)
                .map(|i| self.node_stiffness(i))
                .collect(),
            None => Vec::new(),
        };
    }

    /// Σ_j V_j c_ij β_ij / |ξ_ij| of node `i` [N/m⁴]: its bond stiffness per unit volume.
    pub(super) fn node_stiffness(&self, i: usize) -> f64 {
        family_sum(
            &self.bonds,
            i,
            &self.pairs,
            &self.nodes.state,
            bond_stiffness,
        )
    }

    /// Δt_crit = min_i sqrt(2ρ_i / Σ_j V_j c_ij β_ij / |ξ_ij|) [s] (Silling & Askari 2005);
    /// ∞ when no node has a bond. Contact springs are not in it: with contact on and
    /// `timestep = auto` the step follows the contacts as they come
    /// ([`Simulation::adaptive_dt`]).
    fn estimate_stable_dt(&self) -> f64 {
        let nodes = &self.nodes;
        let dt = self
            .chunks
            .par_iter()
            .map(|r| {
                r.clone()
                    .map(|i| {
                        let stiff = self.node_stiffness(i);
                        if stiff > 0.0 {
                            (2.0 * nodes.density[i] / stiff).sqrt()
                        } else {
                            f64::INFINITY
                        }
                    })
                    .fold(f64::INFINITY, f64::min)
            })
            .reduce(|| f64::INFINITY, f64::min);
        comm::min_f64(&*self.ranks.comm, dt)
    }

    /// The time step by the scenario's rule, from the stable estimate.
    fn choose_dt(&mut self, rule: Timestep) -> Result<f64> {
        let stable = self.clock.stable_dt;
        if stable.is_nan() || stable <= 0.0 {
            return Err(CoreError::BadTimestep {
                dt: stable,
                why: "the stable estimate: some node is infinitely stiff or has no mass",
            });
        }
        match rule {
            Timestep::Auto { safety } => {
                if !stable.is_finite() {
                    return Err(CoreError::NoStableStep);
                }
                Ok(safety * stable)
            }
            Timestep::Fixed(dt) => {
                if dt > stable {
                    self.warnings.push(format!(
                        "the fixed timestep {dt:e} s exceeds the stable estimate {stable:e} s: \
                         the run may blow up; use timestep = auto or a step below it"
                    ));
                }
                Ok(dt)
            }
        }
    }
}

/// Refuses two nodes closer than a thousandth of their spacing (a node listed twice, two
/// bodies filling the same place), naming both (collective).
fn refuse_coincident(
    sc: &Scenario,
    nodes: &Nodes,
    h: &[f64],
    bonds: &BondFamilies,
    owned: &[u32],
    comm: &dyn Comm,
) -> Result<()> {
    // |ξ| < 10⁻³ · ½(h_i + h_j), as 1/|ξ| > 2000 / (h_i + h_j). The single-precision
    // value is the one that holds 1/0 = ∞ (the refined one would be NaN).
    let too_close = |i: usize, k: usize| {
        let j = bonds.neighbour[k] as usize;
        bonds.inv_length[k] as f64 * (h[i] + h[j]) > 2000.0
    };
    let found = (0..owned.len())
        .into_par_iter()
        .find_first(|&o| bonds.range(o).any(|k| too_close(owned[o] as usize, k)));
    let mine = found.map(|o| {
        let i = owned[o] as usize;
        let k = bonds
            .range(o)
            .find(|&k| too_close(i, k))
            .expect("found above");
        let j = nodes.source(bonds.neighbour[k] as usize);
        [i.min(j) as f64, i.max(j) as f64]
    });
    // Every rank holds every node while the families are found: the lowest rank's pair,
    // by number, makes the same error everywhere.
    match comm::first_numbers(comm, mine.as_ref().map(|p| &p[..])) {
        Some(p) => Err(NodePair::of(sc, nodes, p[0] as usize, p[1] as usize).coincide()),
        None => Ok(()),
    }
}

/// Two nodes as messages name them: each by its body and its number within it, how far
/// apart [m], and where the first is [m].
struct NodePair {
    body_a: String,
    a: usize,
    body_b: String,
    b: usize,
    distance: f64,
    at: [f64; 3],
}

impl NodePair {
    /// Nodes a and b of the whole model.
    fn of(sc: &Scenario, nodes: &Nodes, a: usize, b: usize) -> Self {
        // Numbered within the body: nodes are filled body by body.
        let within = |k: usize| k - nodes.body[..k].partition_point(|&x| x < nodes.body[k]);
        let name = |k: usize| sc.bodies[nodes.body[k] as usize].name.clone();
        let (pa, pb) = (nodes.reference[a], nodes.reference[b]);
        Self {
            body_a: name(a),
            a: within(a),
            body_b: name(b),
            b: within(b),
            distance: (0..3).map(|c| (pb[c] - pa[c]).powi(2)).sum::<f64>().sqrt(),
            at: pa,
        }
    }

    /// The error that they coincide.
    fn coincide(self) -> CoreError {
        CoreError::CoincidentNodes {
            body_a: self.body_a,
            a: self.a,
            body_b: self.body_b,
            b: self.b,
            distance: self.distance,
            x: self.at[0],
            y: self.at[1],
            z: self.at[2],
        }
    }
}

/// Nodes of two bodies closer than this share of their mean spacing fill the same place
/// (the nodes of lattice-filled bodies that touch keep about a spacing apart).
const OVERLAP: f64 = 0.5;

/// Two bodies filling the same place: refuses nodes of two bodies that coincide (as
/// [`refuse_coincident`] does within a body or a join, where they would share a bond), and
/// returns a warning where nodes of two bodies lie closer than [`OVERLAP`] of their
/// spacing. The mass there counts twice, and bodies that are not joined pass through each
/// other: they share no bond, and contact holds two nodes apart only to 0.9 of their
/// distance at the start (collective).
fn overlapping_bodies(
    sc: &Scenario,
    nodes: &Nodes,
    search: &family::Search<'_>,
    owned: &[u32],
    comm: &dyn Comm,
) -> Result<Option<String>> {
    if sc.bodies.len() < 2 {
        return Ok(None);
    }
    let h = search.spacings();
    let found: Vec<(usize, usize, f64)> = owned
        .par_iter()
        .filter_map(|&i| {
            let (j, r) = search.nearest_foreign(i as usize, OVERLAP)?;
            Some((i as usize, j as usize, r))
        })
        .collect();
    let count = comm::sum_u64(comm, found.len() as u64);
    if count == 0 {
        return Ok(None);
    }
    let pair = |&(i, j, _): &(usize, usize, f64)| {
        let j = nodes.source(j);
        [i.min(j) as f64, i.max(j) as f64]
    };
    let together = found
        .iter()
        .find(|&&(i, j, r)| r < 1e-3 * 0.5 * (h[i] + h[j]))
        .map(pair);
    if let Some(p) = comm::first_numbers(comm, together.as_ref().map(|p| &p[..])) {
        return Err(NodePair::of(sc, nodes, p[0] as usize, p[1] as usize).coincide());
    }
    let first = found.first().map(pair);
    let Some(p) = comm::first_numbers(comm, first.as_ref().map(|p| &p[..])) else {
        return Ok(None);
    };
    let e = NodePair::of(sc, nodes, p[0] as usize, p[1] as usize);
    let (x, y, z) = (e.at[0], e.at[1], e.at[2]);
    Ok(Some(format!(
        "bodies `{}` and `{}` fill the same place: {count} nodes lie closer than {OVERLAP} of \
         a spacing to a node of another body (e.g. node {} of `{}` and node {} of `{}`, {:e} m \
         apart at ({x:e}, {y:e}, {z:e}) m), so the mass there counts twice and bodies that are \
         not joined pass through each other: move or shrink a shape so that the bodies meet \
         without overlapping",
        e.body_a, e.body_b, e.a, e.body_a, e.b, e.body_b, e.distance
    )))
}

/// Finds the bonds of the nodes this process holds — all of them on one process; on
/// several ranks, this rank's part of the bisection by bond ends, counted first (every
/// rank counts alike), so that no rank holds the whole model's bonds — with the surface
/// correction where asked, and sets each node's family weight Σ_j β_ij V_j.
fn find_families(
    sc: &Scenario,
    nodes: &mut Nodes,
    pairs: &[PairProperties],
    classes: &[BondClass],
    comm: &dyn Comm,
) -> Result<Families> {
    let n = nodes.n_owned;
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
    // Cuts by number: the pre-cracks, then the notches.
    let notches = Notches::new(sc);
    let cracks = sc.pre_cracks.len();
    let cut_fn = |p: &[f64; 3], q: &[f64; 3]| {
        sc.pre_cracks
            .iter()
            .position(|c| c.cuts(p, q))
            .or_else(|| notches.blocking(p, q).map(|k| cracks + k))
    };
    let n_cuts = cracks + notches.len();
    let pair_horizon: Vec<f64> = pairs.iter().map(|p| p.horizon).collect();
    let volumes: Vec<f64> = nodes.state.iter().map(|s| s[3]).collect();
    let clock = std::time::Instant::now();
    let input = FamilyInput {
        positions: &nodes.reference,
        n_nodes: n,
        ghost_source: &nodes.ghost_source,
        ghost_shift: &nodes.ghost_shift,
        volumes: &volumes,
        class: &nodes.class,
        body: &nodes.body,
        n_classes: classes.len(),
        pair_horizon: &pair_horizon,
        joined: &joined_fn,
        cut: (n_cuts > 0).then_some(&cut_fn as _),
    };
    let search = family::Search::new(&input);
    let all: Vec<u32> = (0..n as u32).collect();
    let (owned, part, global_bond_ends) = if comm.size() > 1 {
        halo::check(nodes, sc.contact.is_some(), comm.size())?;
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
    refuse_coincident(sc, nodes, search.spacings(), &bonds, &owned, comm)?;
    let overlap = overlapping_bodies(sc, nodes, &search, &owned, comm)?;
    let mut imbalance = [search.imbalance(&bonds, &owned)];
    comm.sum_i64(&mut imbalance);
    if imbalance[0] != 0 {
        return Err(CoreError::AsymmetricBonds);
    }
    let seconds = clock.elapsed().as_secs_f64();
    let cut_ends = search.cut_ends(&owned, n_cuts);
    let cuts = (0..n_cuts)
        .map(|k| {
            let name = if k < cracks {
                format!("pre-crack {}", k + 1)
            } else {
                notches.name(k - cracks)
            };
            (name, comm::sum_u64(comm, cut_ends[k]))
        })
        .collect();
    if sc.surface_correction {
        apply_surface_correction(nodes, &search, &owned, &mut bonds, pairs, classes)?;
    }
    drop(search);
    let mut family_weight = vec![0.0; nodes.len()];
    let weights: Vec<f64> = (0..owned.len())
        .into_par_iter()
        .map(|h| family_sum(&bonds, h, pairs, &nodes.state, weighted_volume))
        .collect();
    for (&i, w) in owned.iter().zip(weights) {
        family_weight[i as usize] = w;
    }
    nodes.family_weight = family_weight;
    Ok(Families {
        bonds,
        owned,
        part,
        global_bond_ends,
        seconds,
        cuts,
        overlap,
    })
}
