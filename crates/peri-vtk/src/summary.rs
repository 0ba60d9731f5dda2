//! The run summary in JSON: what was run and what came of it. Everything but the
//! `timing` group is deterministic (the same for any thread count and machine), so a
//! snapshot test redacts `.timing` alone.

use std::path::Path;

use peri_core::{ImpactRecord, RelaxationReport, Simulation};
use serde::Serialize;

use crate::history::Names;
use crate::{prepare_dir, write_atomic, OutputError};

/// Energies at the end [J].
#[derive(Debug, Clone, Serialize, PartialEq)]
#[allow(non_snake_case)]
pub struct Energies {
    /// Kinetic energy of the nodes [J].
    pub kinetic_J: f64,
    /// Bond strain energy [J].
    pub strain_J: f64,
    /// Kinetic energy of the impactors [J].
    pub rigid_kinetic_J: f64,
    /// Contact energy [J].
    pub contact_J: f64,
    /// Their sum [J].
    pub total_J: f64,
}

/// The energy balance at the end [J]: `total_J` (of [`Energies`]) + `broken_J` +
/// `damped_J` + `law_dissipated_J` = `initial_J` + `work_J`, but for `residual_J`.
#[derive(Debug, Clone, Serialize, PartialEq)]
#[allow(non_snake_case)]
pub struct Balance {
    /// Total energy once built [J].
    pub initial_J: f64,
    /// Work of the kinematic boundary conditions [J].
    pub boundary_work_J: f64,
    /// Work of the body forces [J].
    pub body_force_work_J: f64,
    /// Work of the indenters, and energy given to (and taken from) impactors put back [J].
    pub rigid_work_J: f64,
    /// All the work [J].
    pub work_J: f64,
    /// Strain energy that broken bonds held when they broke [J].
    pub broken_J: f64,
    /// Kinetic energy taken by damping during rests [J].
    pub damped_J: f64,
    /// Work plugin bond laws dissipated in live bonds (plastic flow) [J].
    pub law_dissipated_J: f64,
    /// total + broken + damped + law_dissipated − initial − work [J]: the time step's error (first order
    /// in Δt where bonds break), unless `covers_every_bond` is false.
    pub residual_J: f64,
    /// `residual_J` over the energy that went through the model, initial + |work| [J/J].
    pub relative_residual: f64,
    /// Whether the balance covers every bond: false where plugin bond laws without an
    /// energy call (whose energy is their own) or fatigue laws take part.
    pub covers_every_bond: bool,
}

/// A kinematic boundary condition's load at the end.
#[derive(Debug, Clone, Serialize, PartialEq)]
#[allow(non_snake_case)]
pub struct Region {
    /// Its name (the block's label, or its kind and number: `fixed1`).
    pub name: String,
    /// The force it exerts on the body [N].
    pub force_N: [f64; 3],
    /// The work it has done on the body [J].
    pub work_J: f64,
}

/// One impact, as in the per-impact table.
#[derive(Debug, Clone, Serialize, PartialEq)]
#[allow(non_snake_case)]
pub struct Impact {
    /// Impactor name.
    pub impactor: String,
    /// Impact number, from 1.
    pub index: u32,
    /// First step with contact [s].
    pub start_time_s: f64,
    /// How it ended: `rebound`, `stopped` or `perforated`.
    pub outcome: &'static str,
    /// Last step with contact [s]: when the impactor left the target.
    pub exit_time_s: f64,
    /// When the impact was judged over [s].
    pub end_time_s: f64,
    /// Largest contact force [N].
    pub peak_force_N: f64,
    /// Largest acceleration of the impactor [m/s²].
    pub peak_acceleration_m_s2: f64,
    /// Speed at the end [m/s].
    pub rebound_speed_m_s: f64,
    /// Velocity at the end [m/s]: for a perforation, the residual velocity.
    pub residual_velocity_m_s: [f64; 3],
    /// Kinetic energy lost [J].
    pub energy_lost_J: f64,
    /// Broken bond ends after the impact.
    pub broken_bond_ends: u64,
    /// Mean damage after the impact.
    pub mean_damage: f64,
    /// Largest damage after the impact.
    pub max_damage: f64,
}

impl Impact {
    /// The record `r` of the impactor called `name`.
    pub fn new(r: &ImpactRecord, name: &str) -> Self {
        Self {
            impactor: name.to_owned(),
            index: r.index,
            outcome: r.outcome.name(),
            exit_time_s: r.exit_time,
            start_time_s: r.start_time,
            end_time_s: r.end_time,
            peak_force_N: r.peak_force,
            peak_acceleration_m_s2: r.peak_acceleration,
            rebound_speed_m_s: r.rebound_speed,
            residual_velocity_m_s: r.residual_velocity,
            energy_lost_J: r.energy_lost,
            broken_bond_ends: r.broken_bond_ends,
            mean_damage: r.mean_damage,
            max_damage: r.max_damage,
        }
    }
}

/// What the relaxation solver did over a run (as its solver, or in its relaxed rests
/// between impacts, where each rest counts as a load step).
#[derive(Debug, Clone, Serialize, PartialEq)]
#[allow(non_snake_case)]
pub struct Relaxed {
    /// Iterations over every load step (each one force pass).
    pub iterations: u64,
    /// The most iterations of one load step, its relaxations after breaks included.
    pub most_iterations_per_load_step: u64,
    /// Iterations of the last load step.
    pub last_load_step_iterations: u64,
    /// The last load step's relaxations: 1, and one more each time bonds broke.
    pub last_load_step_relaxations: u64,
    /// The residual at the last convergence over the applied load.
    pub last_residual: f64,
    /// The largest norm of the applied loads at an equilibrium [N].
    pub peak_load_N: f64,
    /// With fatigue cycles after the load history: the cycles run (absent without).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub cycles: Option<u64>,
}

impl From<RelaxationReport> for Relaxed {
    fn from(r: RelaxationReport) -> Self {
        Self {
            iterations: r.iterations,
            most_iterations_per_load_step: r.most_iterations,
            last_load_step_iterations: r.last_iterations,
            last_load_step_relaxations: r.last_relaxations,
            last_residual: r.last_residual,
            peak_load_N: r.peak_load,
            cycles: None,
        }
    }
}

/// Wall-clock measures: the one part that differs between runs.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct Timing {
    /// Building the model [s].
    pub setup_s: f64,
    /// Stepping and output [s].
    pub wall_s: f64,
    /// Bond ends × steps per second of `wall_s`.
    pub bond_ends_per_s: f64,
    /// Of `wall_s`, the most any rank spent in the step's exchanges and reductions,
    /// waiting for the others included [s] (next to nothing on one process).
    pub comm_s: f64,
    /// Of `wall_s`, the time spent keeping contact lists up to date [s].
    pub contact_build_s: f64,
    /// How often the contact lists were rebuilt in the run (0 with contact off).
    pub contact_rebuilds: u64,
    /// The bond loop's instruction set (`portable`, `avx2`, `avx512`): every one gives the
    /// same bits, so it tells speed only.
    pub instruction_set: String,
}

/// The summary of a run.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct Summary {
    /// The deck's path as given.
    pub deck: String,
    /// peri's version.
    pub peri_version: String,
    /// Nodes (owned).
    pub nodes: usize,
    /// Bond ends (each bond counts twice).
    pub bond_ends: usize,
    /// Steps taken.
    pub steps: u64,
    /// The step Δt the deck's rule gives from the bond-only stable estimate [s]; with
    /// `timestep = auto` and contact on the step follows the contacts, at most this.
    pub timestep_s: f64,
    /// The smallest step taken [s] (`timestep_s` before the first step).
    pub smallest_timestep_s: f64,
    /// Simulated time [s].
    pub simulated_time_s: f64,
    /// Worker threads (on each rank).
    pub threads: usize,
    /// MPI ranks (1 on one process).
    pub ranks: usize,
    /// Largest damage of any node.
    pub max_damage: f64,
    /// Mean damage.
    pub mean_damage: f64,
    /// Broken bond ends.
    pub broken_bond_ends: u64,
    /// When the first bond broke [s] (`null` if none did): the fracture onset.
    pub first_break_s: Option<f64>,
    /// Energies at the end.
    pub energies: Energies,
    /// The energy balance at the end.
    pub balance: Balance,
    /// Each kinematic boundary condition's load at the end, in deck order.
    pub regions: Vec<Region>,
    /// Every impact, in the order they ended.
    pub impacts: Vec<Impact>,
    /// With the relaxation solver, what it did (absent in explicit dynamics).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub relaxation: Option<Relaxed>,
    /// Whether the run ended before its length: stopped by a request (Ctrl-C, SIGTERM),
    /// a state that is no longer physics, or a plugin's failure. Its figures are those of
    /// the last step taken.
    pub interrupted: bool,
    /// Why it ended early (`null` when it did not).
    pub stopped: Option<String>,
    /// Wall-clock measures.
    pub timing: Timing,
}

impl Summary {
    /// The summary of `sim` now; `names` those of its impactors and kinematic boundary
    /// conditions, `stopped` why the run ended early if it did. Collective in a
    /// distributed run (it sums over the ranks).
    pub fn new(
        sim: &Simulation,
        deck: &str,
        names: &Names,
        stopped: Option<&str>,
        timing: Timing,
    ) -> Self {
        let o = sim.observables();
        let total = o.total_energy();
        let l = o.ledger;
        let through = o.initial_energy.abs() + l.work().abs();
        let balance = Balance {
            initial_J: o.initial_energy,
            boundary_work_J: l.constraint_work,
            body_force_work_J: l.body_force_work,
            rigid_work_J: l.rigid_work,
            work_J: l.work(),
            broken_J: l.broken,
            damped_J: l.damped,
            law_dissipated_J: l.law_dissipated,
            residual_J: o.energy_residual(),
            relative_residual: if through > 0.0 {
                o.energy_residual() / through
            } else {
                0.0
            },
            covers_every_bond: sim.balance_covers_every_bond(),
        };
        let regions = sim
            .region_loads()
            .iter()
            .zip(&names.regions)
            .map(|(r, name)| Region {
                name: name.clone(),
                force_N: r.force,
                work_J: r.work,
            })
            .collect();
        Self {
            deck: deck.to_owned(),
            peri_version: env!("CARGO_PKG_VERSION").to_owned(),
            nodes: sim.global_nodes() as usize,
            bond_ends: sim.global_bond_ends() as usize,
            steps: sim.step_count(),
            timestep_s: sim.base_dt(),
            smallest_timestep_s: sim.dt_range().map_or(sim.base_dt(), |r| r.0),
            simulated_time_s: sim.time(),
            threads: sim.threads(),
            ranks: sim.comm().size(),
            max_damage: o.max_damage,
            mean_damage: o.mean_damage,
            broken_bond_ends: o.broken_bond_ends,
            first_break_s: sim.first_break_time(),
            energies: Energies {
                kinetic_J: o.kinetic_energy,
                strain_J: o.strain_energy,
                rigid_kinetic_J: o.rigid_kinetic_energy,
                contact_J: o.contact_energy,
                total_J: total,
            },
            balance,
            regions,
            impacts: sim
                .impact_records()
                .iter()
                .map(|r| {
                    let name = names.impactors.get(r.impactor).map_or("?", |s| s.as_str());
                    Impact::new(r, name)
                })
                .collect(),
            relaxation: sim.relaxation_report().map(|r| Relaxed {
                cycles: sim.cycling_settings().map(|_| sim.cycles()),
                ..Relaxed::from(r)
            }),
            interrupted: stopped.is_some(),
            stopped: stopped.map(str::to_owned),
            timing,
        }
    }

    /// Pretty JSON.
    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self).expect("a summary is plain data") + "\n"
    }

    /// Writes the summary to `path` atomically.
    pub fn write(&self, path: &Path) -> Result<(), OutputError> {
        prepare_dir(path.parent().unwrap_or(Path::new(".")))?;
        write_atomic(path, self.to_json().as_bytes())
    }
}
