//! CSV histories and the per-impact table.
//!
//! A history is appended to a hidden `.NAME.partial` beside its final name while the run
//! goes, each row flushed whole, and renamed into place by [`History::finish`]: a file
//! under the final name is complete, and a run that dies leaves its rows so far in the
//! `.partial`.
//!
//! History columns: `time_s, step, kinetic_energy_J, strain_energy_J,
//! rigid_kinetic_energy_J, contact_energy_J, total_energy_J, momentum_{x,y,z}_kg_m_s,
//! broken_bond_ends, mean_damage, max_damage`, the energy ledger `work_J` (boundary
//! conditions, body forces, indenters, impactors put back), `broken_energy_J`,
//! `damped_energy_J` and `energy_residual_J` (total + broken + damped − initial − work),
//! then for each impactor `NAME_{x,y,z}_m, NAME_v{x,y,z}_m_s, NAME_f{x,y,z}_N` (contact
//! force on it), for each indenter `NAME_{x,y,z}_m, NAME_f{x,y,z}_N` (its reaction) and
//! for each kinematic boundary condition `NAME_f{x,y,z}_N, NAME_work_J` (the force it
//! exerts on the body and the work it has done), and last, in a run with fatigue cycles,
//! `cycles` (the load cycles run so far).

use std::fmt::Write as _;
use std::fs;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use peri_core::{ImpactRecord, Observables, RegionLoad, Simulation};

use crate::{io_err, prepare_dir, temporary, write_atomic, OutputError};

/// The energies of one history row, kept for the energy plot.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EnergySample {
    /// Time [s].
    pub time: f64,
    /// Kinetic energy of the nodes [J].
    pub kinetic: f64,
    /// Bond strain energy [J].
    pub strain: f64,
    /// Kinetic energy of the impactors [J].
    pub rigid_kinetic: f64,
    /// Contact energy [J].
    pub contact: f64,
    /// What the balance allows: initial energy + work − dissipated [J] (the total, but for
    /// the balance's residual).
    pub budget: f64,
    /// Mean damage over nodes.
    pub mean_damage: f64,
    /// Largest damage of any node.
    pub max_damage: f64,
}

impl EnergySample {
    /// Their sum [J].
    pub fn total(&self) -> f64 {
        self.kinetic + self.strain + self.rigid_kinetic + self.contact
    }
}

/// The columns every history has, in order.
const COLUMNS: &str = "time_s,step,kinetic_energy_J,strain_energy_J,rigid_kinetic_energy_J,contact_energy_J,total_energy_J,momentum_x_kg_m_s,momentum_y_kg_m_s,momentum_z_kg_m_s,broken_bond_ends,mean_damage,max_damage,work_J,broken_energy_J,damped_energy_J,energy_residual_J";
/// Each impactor's columns, after its name.
const IMPACTOR_COLUMNS: [&str; 9] = [
    "x_m", "y_m", "z_m", "vx_m_s", "vy_m_s", "vz_m_s", "fx_N", "fy_N", "fz_N",
];
/// Each indenter's columns.
const INDENTER_COLUMNS: [&str; 6] = ["x_m", "y_m", "z_m", "fx_N", "fy_N", "fz_N"];
/// Each kinematic boundary condition's columns.
const REGION_COLUMNS: [&str; 7] = ["ux_m", "uy_m", "uz_m", "fx_N", "fy_N", "fz_N", "work_J"];

/// Where the column `name` stands in a column group.
fn column(group: &[&str], name: &str) -> usize {
    group
        .iter()
        .position(|c| *c == name)
        .expect("a column of the group")
}

/// The names of a history's column groups.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Names {
    /// Impactors, in scenario order.
    pub impactors: Vec<String>,
    /// Indenters, in scenario order.
    pub indenters: Vec<String>,
    /// Kinematic boundary conditions, in scenario order.
    pub regions: Vec<String>,
    /// Whether the run has fatigue cycles: a last column `cycles` then counts them.
    pub cycles: bool,
}

/// An open CSV history.
#[derive(Debug)]
pub struct History {
    path: PathBuf,
    partial: PathBuf,
    out: Option<BufWriter<fs::File>>,
    row: String,
    /// Whether rows end in the cycles run.
    cycles: bool,
    /// The energies of every row so far.
    pub samples: Vec<EnergySample>,
    /// The load of each kinematic boundary condition in every row so far.
    pub loads: Vec<Vec<RegionLoad>>,
    /// The contact force on each impactor [N] in every row so far.
    pub impactor_forces: Vec<Vec<[f64; 3]>>,
    /// Each indenter's position [m] and the force of the nodes on it [N] in every row so
    /// far.
    pub indenters: Vec<Vec<([f64; 3], [f64; 3])>>,
}

impl History {
    /// Opens the history at `path` with a column group for each named impactor, indenter
    /// and kinematic boundary condition (`names`).
    pub fn create(path: &Path, names: &Names) -> Result<Self, OutputError> {
        prepare_dir(path.parent().unwrap_or(Path::new(".")))?;
        let partial = temporary(path);
        let f = fs::File::create(&partial).map_err(io_err(&partial))?;
        let mut h = Self {
            path: path.to_owned(),
            partial,
            out: Some(BufWriter::new(f)),
            row: String::new(),
            cycles: names.cycles,
            samples: Vec::new(),
            loads: Vec::new(),
            impactor_forces: Vec::new(),
            indenters: Vec::new(),
        };
        let mut header = String::from(COLUMNS);
        let groups = [
            (&names.impactors, &IMPACTOR_COLUMNS[..]),
            (&names.indenters, &INDENTER_COLUMNS[..]),
            (&names.regions, &REGION_COLUMNS[..]),
        ];
        for (group, columns) in groups {
            for n in group {
                for q in columns {
                    let _ = write!(header, ",{n}_{q}");
                }
            }
        }
        if names.cycles {
            header.push_str(",cycles");
        }
        header.push('\n');
        h.write(&header)?;
        Ok(h)
    }

    /// Opens the history at `path` to go on from an earlier run: its rows up to step
    /// `through` (from the finished file, or the `.partial` of a run that died) are kept,
    /// later ones dropped, and new rows follow.
    pub fn resume(path: &Path, names: &Names, through: u64) -> Result<Self, OutputError> {
        let old = fs::read_to_string(path)
            .or_else(|_| fs::read_to_string(temporary(path)))
            .unwrap_or_default();
        let mut h = Self::create(path, names)?;
        let mut kept = String::new();
        // Where the impactors' columns start, and the kinematic conditions': after the
        // impactors' and the indenters'.
        let impactors_at = COLUMNS.split(',').count();
        let regions_at = impactors_at
            + IMPACTOR_COLUMNS.len() * names.impactors.len()
            + INDENTER_COLUMNS.len() * names.indenters.len();
        for line in old.lines().skip(1) {
            let cols: Vec<&str> = line.split(',').collect();
            let step: Option<u64> = cols.get(1).and_then(|s| s.parse().ok());
            let num = |k: usize| cols.get(k).and_then(|s| s.parse::<f64>().ok());
            let sample = (|| {
                Some(EnergySample {
                    time: num(0)?,
                    kinetic: num(2)?,
                    strain: num(3)?,
                    rigid_kinetic: num(4)?,
                    contact: num(5)?,
                    budget: num(6)? - num(16)?,
                    mean_damage: num(11)?,
                    max_damage: num(12)?,
                })
            })();
            let vector = |at: usize| Some([num(at)?, num(at + 1)?, num(at + 2)?]);
            let loads: Option<Vec<RegionLoad>> = (0..names.regions.len())
                .map(|k| {
                    let at = regions_at + REGION_COLUMNS.len() * k;
                    Some(RegionLoad {
                        displacement: vector(at + column(&REGION_COLUMNS, "ux_m"))?,
                        force: vector(at + column(&REGION_COLUMNS, "fx_N"))?,
                        work: num(at + column(&REGION_COLUMNS, "work_J"))?,
                    })
                })
                .collect();
            let forces: Option<Vec<[f64; 3]>> = (0..names.impactors.len())
                .map(|k| {
                    let at = impactors_at + IMPACTOR_COLUMNS.len() * k;
                    vector(at + column(&IMPACTOR_COLUMNS, "fx_N"))
                })
                .collect();
            let indenters_at = impactors_at + IMPACTOR_COLUMNS.len() * names.impactors.len();
            let indenters: Option<Vec<([f64; 3], [f64; 3])>> = (0..names.indenters.len())
                .map(|k| {
                    let at = indenters_at + INDENTER_COLUMNS.len() * k;
                    let position = vector(at + column(&INDENTER_COLUMNS, "x_m"))?;
                    Some((position, vector(at + column(&INDENTER_COLUMNS, "fx_N"))?))
                })
                .collect();
            if let (Some(st), Some(e), Some(l), Some(f), Some(d)) =
                (step, sample, loads, forces, indenters)
            {
                if st <= through {
                    kept.push_str(line);
                    kept.push('\n');
                    h.samples.push(e);
                    h.loads.push(l);
                    h.impactor_forces.push(f);
                    h.indenters.push(d);
                }
            }
        }
        h.write(&kept)?;
        Ok(h)
    }

    fn write(&mut self, text: &str) -> Result<(), OutputError> {
        let partial = &self.partial;
        let out = self.out.as_mut().expect("open until finished");
        out.write_all(text.as_bytes())
            .and_then(|_| out.flush())
            .map_err(io_err(partial))
    }

    /// Appends the row of `sim` now, with its observables `o` and the loads of its
    /// kinematic boundary conditions ([`Simulation::region_loads`]).
    pub fn record(
        &mut self,
        sim: &Simulation,
        o: &Observables,
        loads: &[RegionLoad],
    ) -> Result<(), OutputError> {
        let e = EnergySample {
            time: o.time,
            kinetic: o.kinetic_energy,
            strain: o.strain_energy,
            rigid_kinetic: o.rigid_kinetic_energy,
            contact: o.contact_energy,
            budget: o.total_energy() - o.energy_residual(),
            mean_damage: o.mean_damage,
            max_damage: o.max_damage,
        };
        self.samples.push(e);
        self.loads.push(loads.to_vec());
        (self.impactor_forces).push(sim.impactors().iter().map(|rb| rb.force).collect());
        (self.indenters).push(
            sim.indenters()
                .iter()
                .map(|d| (d.position, d.force))
                .collect(),
        );
        let mut r = std::mem::take(&mut self.row);
        r.clear();
        let _ = write!(
            r,
            "{:.9e},{},{:.9e},{:.9e},{:.9e},{:.9e},{:.9e},{:.9e},{:.9e},{:.9e},{},{:.9e},{:.9e},{:.9e},{:.9e},{:.9e},{:.9e}",
            o.time,
            o.step,
            e.kinetic,
            e.strain,
            e.rigid_kinetic,
            e.contact,
            e.total(),
            o.momentum[0],
            o.momentum[1],
            o.momentum[2],
            o.broken_bond_ends,
            o.mean_damage,
            o.max_damage,
            o.ledger.work(),
            o.ledger.broken,
            o.ledger.damped,
            o.energy_residual()
        );
        for rb in sim.impactors() {
            for v in rb.position.iter().chain(&rb.velocity).chain(&rb.force) {
                let _ = write!(r, ",{v:.9e}");
            }
        }
        for d in sim.indenters() {
            for v in d.position.iter().chain(&d.force) {
                let _ = write!(r, ",{v:.9e}");
            }
        }
        for l in loads {
            for v in l.displacement.iter().chain(&l.force).chain([&l.work]) {
                let _ = write!(r, ",{v:.9e}");
            }
        }
        if self.cycles {
            let _ = write!(r, ",{}", sim.cycles());
        }
        r.push('\n');
        let result = self.write(&r);
        self.row = r;
        result
    }

    /// Closes the file and moves it to its final name; returns that path.
    pub fn finish(mut self) -> Result<PathBuf, OutputError> {
        if let Some(out) = self.out.take() {
            let f = out
                .into_inner()
                .map_err(|e| io_err(&self.partial)(e.into_error()))?;
            f.sync_all().map_err(io_err(&self.partial))?;
        }
        fs::rename(&self.partial, &self.path).map_err(io_err(&self.path))?;
        Ok(self.path.clone())
    }
}

/// The per-impact table's header.
pub const IMPACTS_HEADER: &str = "impactor,impact,outcome,start_time_s,exit_time_s,end_time_s,peak_force_N,peak_acceleration_m_s2,rebound_speed_m_s,residual_vx_m_s,residual_vy_m_s,residual_vz_m_s,energy_lost_J,broken_bond_ends,mean_damage,max_damage";

/// Writes the per-impact table (one row per record; `names` by impactor index) to
/// `path`, atomically: call it after each impact and the file is always whole.
pub fn write_impacts(
    path: &Path,
    records: &[ImpactRecord],
    names: &[String],
) -> Result<(), OutputError> {
    let mut t = String::from(IMPACTS_HEADER);
    t.push('\n');
    for r in records {
        let name = names.get(r.impactor).map_or("?", |s| s.as_str());
        let _ = writeln!(
            t,
            "{name},{},{},{:.9e},{:.9e},{:.9e},{:.9e},{:.9e},{:.9e},{:.9e},{:.9e},{:.9e},{:.9e},{},{:.9e},{:.9e}",
            r.index,
            r.outcome.name(),
            r.start_time,
            r.exit_time,
            r.end_time,
            r.peak_force,
            r.peak_acceleration,
            r.rebound_speed,
            r.residual_velocity[0],
            r.residual_velocity[1],
            r.residual_velocity[2],
            r.energy_lost,
            r.broken_bond_ends,
            r.mean_damage,
            r.max_damage
        );
    }
    write_atomic(path, t.as_bytes())
}
