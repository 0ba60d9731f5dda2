//! A run's outputs: VTK series, CSV histories, impact tables and summaries, opened before
//! the first step (so a run that cannot write refuses at once), written when due by their
//! cadence, and closed with their plots at the end. Rank 0 writes the collections,
//! histories, impacts and summaries; every rank writes its piece of each frame.

use std::path::{Path, PathBuf};

use peri_core::{ImpactRecord, RegionLoad, Simulation};
use peri_deck::{CheckedDeck, Compression, Every, Output};
use peri_vtk::history::{self, History};
use peri_vtk::summary::Timing;
use peri_vtk::{Field, Frame, Summary};

use super::checkpoint::CheckpointHeader;
use super::error::{io, RunError};

/// Whether an output is due after `step` steps at time `t` [s], given the time it was
/// last written.
pub(crate) struct Cadence {
    every: Every,
    /// When a time-scheduled output is next due [s].
    pub next_time: f64,
}

impl Cadence {
    fn new(every: Every) -> Self {
        Self {
            every,
            next_time: 0.0,
        }
    }

    fn due(&mut self, step: u64, t: f64, dt: f64) -> bool {
        match self.every {
            Every::Steps(n) => step.is_multiple_of(n),
            Every::Time(p) => {
                // Half a step of slack so that round-off never skips a frame.
                if t + 0.5 * dt >= self.next_time {
                    self.next_time += p;
                    true
                } else {
                    false
                }
            }
        }
    }

    /// Steps from `step` at `t` [s] with step `dt` [s] until this output is due (≥ 1).
    fn steps_to_next(&self, step: u64, t: f64, dt: f64) -> u64 {
        match self.every {
            Every::Steps(n) => n - step % n,
            Every::Time(_) => (((self.next_time - t) / dt - 0.5).ceil().max(1.0)) as u64,
        }
    }
}

/// The writer's compressor for a deck's.
fn compressor(c: Compression) -> peri_vtk::Compression {
    match c {
        Compression::Lz4 => peri_vtk::Compression::Lz4,
        Compression::Zlib => peri_vtk::Compression::Zlib,
        Compression::None => peri_vtk::Compression::None,
    }
}

/// The open outputs of a run.
pub(crate) struct Outputs {
    series: Vec<(Cadence, peri_vtk::Series, Vec<Field>)>,
    /// Every rank keeps the schedules (the observables are collective); rank 0 writes.
    histories: Vec<(Cadence, Option<History>)>,
    /// Whether this rank writes the collections, histories, impacts and summaries.
    root: bool,
    impacts: Vec<PathBuf>,
    summaries: Vec<PathBuf>,
    /// Plane size [m] and model centre for drawing rigid bodies.
    view: (f64, [f64; 3]),
    /// The impactors', indenters' and kinematic boundary conditions' names.
    names: history::Names,
    /// Each impactor's impacts and rest between them [s] (none without).
    schedules: Vec<(u32, Option<f64>)>,
    written_impacts: usize,
}

impl Outputs {
    /// Opens every output of the deck (creating and checking their directories), so a run
    /// that cannot write refuses before its first step.
    pub fn open(
        deck: &CheckedDeck,
        outputs: &[Output],
        sim: &Simulation,
        summary: Option<&Path>,
        resume: Option<&CheckpointHeader>,
    ) -> Result<Self, RunError> {
        let sc = &deck.scenario;
        let (rank, ranks) = (sim.comm().rank(), sim.comm().size());
        let root = rank == 0;
        let names = history::Names {
            impactors: sc.impactors.iter().map(|i| i.name.clone()).collect(),
            indenters: sc.indenters.iter().map(|i| i.name.clone()).collect(),
            regions: deck.region_names.clone(),
            cycles: sim.cycling_settings().is_some(),
        };
        let mut out = Outputs {
            series: Vec::new(),
            histories: Vec::new(),
            root,
            impacts: Vec::new(),
            summaries: summary
                .map(Path::to_owned)
                .into_iter()
                .filter(|_| root)
                .collect(),
            view: view(sim),
            names: names.clone(),
            schedules: (sc.impactors.iter())
                .map(|i| {
                    let s = i.schedule.unwrap_or(peri_core::Schedule::new(1));
                    (s.impacts, s.rest.map(|r| r.time))
                })
                .collect(),
            written_impacts: 0,
        };
        for o in outputs {
            match o {
                Output::Vtk {
                    every,
                    to,
                    fields,
                    compression,
                } => {
                    let name = to
                        .file_name()
                        .map(|n| n.to_string_lossy().into_owned())
                        .unwrap_or_else(|| "frame".into());
                    let fields = fields.clone();
                    let entries = resume
                        .and_then(|r| r.series.get(out.series.len()).cloned())
                        .unwrap_or_default();
                    let s = peri_vtk::Series::piece(
                        to,
                        &name,
                        compressor(*compression),
                        entries,
                        rank,
                        ranks,
                    )
                    .map_err(io)?;
                    out.series.push((Cadence::new(*every), s, fields));
                }
                Output::History { every, to } => {
                    let h = match (root, resume) {
                        (false, _) => None,
                        (true, Some(r)) => Some(History::resume(to, &names, r.step).map_err(io)?),
                        (true, None) => Some(History::create(to, &names).map_err(io)?),
                    };
                    out.histories.push((Cadence::new(*every), h));
                }
                Output::Impacts { to } if root => {
                    peri_vtk::prepare_dir(parent(to)).map_err(io)?;
                    out.impacts.push(to.clone());
                }
                Output::Summary { to } if root => out.summaries.push(to.clone()),
                Output::Impacts { .. } | Output::Summary { .. } => {}
            }
        }
        for s in &out.summaries {
            peri_vtk::prepare_dir(parent(s)).map_err(io)?;
        }
        if let Some(r) = resume {
            let scheds = out
                .series
                .iter_mut()
                .map(|(s, _, _)| s)
                .chain(out.histories.iter_mut().map(|(s, _)| s));
            for (s, &t) in scheds.zip(&r.next_times) {
                s.next_time = t;
            }
            out.written_impacts = sim.impact_records().len();
        }
        Ok(out)
    }

    /// Each vtk output's collection so far, for a checkpoint.
    pub fn collections(&self) -> Vec<Vec<peri_vtk::series::Entry>> {
        self.series
            .iter()
            .map(|(_, s, _)| s.entries().to_vec())
            .collect()
    }

    /// The next due time of each output's cadence, series then histories.
    pub fn next_times(&self) -> Vec<f64> {
        self.series
            .iter()
            .map(|(s, _, _)| s.next_time)
            .chain(self.histories.iter().map(|(s, _)| s.next_time))
            .collect()
    }

    /// Submits a frame of `sim` to every vtk output for which `due` says so; returns
    /// whether any was. The rigid surfaces are made once for all of them.
    fn write_frames(
        &mut self,
        sim: &Simulation,
        mut due: impl FnMut(&mut Cadence, &peri_vtk::Series) -> bool,
    ) -> Result<bool, RunError> {
        let mut rigid = None;
        let mut wrote = false;
        for (sched, s, fields) in &mut self.series {
            if !due(sched, s) {
                continue;
            }
            let surfaces = rigid.get_or_insert_with(|| {
                let bodies = sim.rigid_bodies();
                (self.root && !bodies.is_empty())
                    .then(|| peri_vtk::rigid::surfaces(&bodies, self.view.0, self.view.1))
            });
            s.submit(Frame::capture(sim, fields), surfaces.clone())
                .map_err(io)?;
            wrote = true;
        }
        Ok(wrote)
    }

    /// Waits until every frame submitted so far is on disk (before a checkpoint, which
    /// lists them: a run killed after it must not find a frame missing that the checkpoint
    /// says was written).
    pub fn flush_frames(&mut self) -> Result<(), RunError> {
        self.series
            .iter_mut()
            .try_for_each(|(_, s, _)| s.flush().map_err(io))
    }

    /// A frame of every vtk output now, due or not (before stopping early).
    pub fn write_frame_now(&mut self, sim: &Simulation) -> Result<(), RunError> {
        self.write_frames(sim, |_, _| true).map(drop)
    }

    /// A frame of every vtk output and a row of every history whose last is not of the
    /// state now: a run that ends between two output times leaves its last state too.
    /// Collective.
    pub fn write_last(&mut self, sim: &Simulation) -> Result<(), RunError> {
        let t = sim.time();
        let is_now = |last: Option<f64>| last.is_some_and(|l| l.to_bits() == t.to_bits());
        self.write_frames(sim, |_, s| !is_now(s.entries().last().map(|e| e.0)))?;
        if self.histories.is_empty() {
            return Ok(());
        }
        // Every rank sums the observables; the writing rank knows its last row.
        let (o, loads) = (sim.observables(), sim.region_loads());
        for h in self.histories.iter_mut().filter_map(|(_, h)| h.as_mut()) {
            if !is_now(h.samples.last().map(|s| s.time)) {
                h.record(sim, &o, &loads).map_err(io)?;
            }
        }
        Ok(())
    }

    /// Writes whatever is due at the current step.
    pub fn write_due(&mut self, sim: &Simulation) -> Result<bool, RunError> {
        let (step, t, dt) = (sim.step_count(), sim.time(), sim.dt());
        let wrote_frame = self.write_frames(sim, |sched, _| sched.due(step, t, dt))?;
        let mut observed = None;
        for (sched, h) in &mut self.histories {
            if sched.due(step, t, dt) {
                let (o, loads) =
                    observed.get_or_insert_with(|| (sim.observables(), sim.region_loads()));
                if let Some(h) = h {
                    h.record(sim, o, loads).map_err(io)?;
                }
            }
        }
        let records = sim.impact_records();
        if records.len() > self.written_impacts {
            for to in &self.impacts {
                history::write_impacts(to, records, &self.names.impactors).map_err(io)?;
            }
            self.written_impacts = records.len();
        }
        Ok(wrote_frame)
    }

    /// The cadences of the periodic outputs: the frame series', then the histories'.
    fn cadences(&self) -> impl Iterator<Item = &Cadence> {
        let series = self.series.iter().map(|(s, _, _)| s);
        series.chain(self.histories.iter().map(|(s, _)| s))
    }

    /// When the next output by time is due [s]: when time + Δt/2 reaches it (∞ with none).
    pub fn next_time(&self) -> f64 {
        self.cadences()
            .filter(|s| matches!(s.every, Every::Time(_)))
            .map(|s| s.next_time)
            .fold(f64::INFINITY, f64::min)
    }

    /// Steps until the next periodic output is due (at least 1).
    pub fn steps_to_next(&self, sim: &Simulation) -> u64 {
        let (step, t, dt) = (sim.step_count(), sim.time(), sim.dt());
        self.cadences()
            .map(|s| s.steps_to_next(step, t, dt))
            .min()
            .unwrap_or(u64::MAX)
    }

    /// Waits for the frames, closes the histories, draws the plots and writes the
    /// summaries (saying why, when the run `stopped` early).
    pub fn finish(
        self,
        sim: &Simulation,
        deck: &Path,
        stopped: Option<&str>,
        timing: Timing,
    ) -> Result<Vec<PathBuf>, RunError> {
        let mut pvds = Vec::new();
        for (_, s, _) in self.series {
            pvds.push(s.pvd_path());
            s.finish().map_err(io)?;
        }
        let records = sim.impact_records();
        let rests = rest_phases(records, &self.schedules);
        // The first history's rows give each impact's force over time.
        let mut traces = None;
        for (_, h) in self
            .histories
            .into_iter()
            .filter_map(|(_, h)| h.map(|h| ((), h)))
        {
            let (samples, loads, indenters) =
                (h.samples.clone(), h.loads.clone(), h.indenters.clone());
            if traces.is_none() {
                traces = Some(impact_traces(records, &samples, &h.impactor_forces));
            }
            let path = h.finish().map_err(io)?;
            peri_vtk::plot::energy(&path.with_extension("svg"), &samples, &rests).map_err(io)?;
            let mut curves = force_displacement(&self.names.regions, &loads);
            curves.extend(indenter_curves(&self.names.indenters, &indenters));
            if !curves.is_empty() {
                let stem = path.file_stem().unwrap_or_default().to_string_lossy();
                let to = path.with_file_name(format!("{stem}-force-displacement.svg"));
                peri_vtk::plot::force_displacement(&to, &curves).map_err(io)?;
            }
        }
        for to in &self.impacts {
            history::write_impacts(to, sim.impact_records(), &self.names.impactors).map_err(io)?;
            if !records.is_empty() {
                let traces = traces.as_deref().unwrap_or_default();
                peri_vtk::plot::impacts(&to.with_extension("svg"), records, traces).map_err(io)?;
            }
        }
        let summary = Summary::new(
            sim,
            &deck.display().to_string(),
            &self.names,
            stopped,
            timing,
        );
        for to in &self.summaries {
            summary.write(to).map_err(io)?;
        }
        Ok(pvds)
    }
}

/// For each kinematic boundary condition (named `names`) that moves: its name and its
/// (displacement [m], force [N]) along its motion at each history row (`loads`).
fn force_displacement(
    names: &[String],
    loads: &[Vec<RegionLoad>],
) -> Vec<(String, Vec<(f64, f64)>)> {
    along_motion(names, loads, |row, k| {
        row.get(k).map(|l| (l.displacement, l.force))
    })
}

/// For each indenter (named `names`) that moves: its name and its (travel [m], force on
/// the body along its travel [N]) at each history row (`rows`: position, the nodes'
/// force on it), the travel measured from the first row.
fn indenter_curves(
    names: &[String],
    rows: &[Vec<([f64; 3], [f64; 3])>],
) -> Vec<(String, Vec<(f64, f64)>)> {
    let first: Vec<Option<[f64; 3]>> = (0..names.len())
        .map(|k| rows.iter().find_map(|r| r.get(k)).map(|x| x.0))
        .collect();
    along_motion(names, rows, |row, k| {
        let (p, f) = *row.get(k)?;
        let first = first[k]?;
        Some(([0, 1, 2].map(|c| p[c] - first[c]), f.map(|c| -c)))
    })
}

/// For each of `names` that moves: its name and, at each of `rows` where `sample(row,
/// k)` gives its displacement and force [m], [N], the two along its motion, whose
/// direction is that of its largest displacement.
fn along_motion<R>(
    names: &[String],
    rows: &[R],
    sample: impl Fn(&R, usize) -> Option<([f64; 3], [f64; 3])>,
) -> Vec<(String, Vec<(f64, f64)>)> {
    let dot = |a: [f64; 3], b: [f64; 3]| a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
    names
        .iter()
        .enumerate()
        .filter_map(|(k, name)| {
            let far = (rows.iter().filter_map(|r| sample(r, k)))
                .map(|(u, _)| u)
                .max_by(|a, b| dot(*a, *a).total_cmp(&dot(*b, *b)))?;
            let reach = dot(far, far).sqrt();
            (reach > 0.0).then(|| {
                let e = far.map(|c| c / reach);
                let points = (rows.iter().filter_map(|r| sample(r, k)))
                    .map(|(u, f)| (dot(u, e), dot(f, e)))
                    .collect();
                (name.clone(), points)
            })
        })
        .collect()
}

/// The rests between impacts (start, end [s]): after each impact that another of its
/// impactor's `schedules` (impacts, rest time) follows, for the rest time.
fn rest_phases(records: &[ImpactRecord], schedules: &[(u32, Option<f64>)]) -> Vec<(f64, f64)> {
    records
        .iter()
        .filter_map(|r| {
            let (impacts, rest) = *schedules.get(r.impactor)?;
            rest.filter(|_| r.index < impacts)
                .map(|t| (r.end_time, r.end_time + t))
        })
        .collect()
}

/// Each impact's contact force against the time since it began, from the history rows
/// (`samples`, with each impactor's force in `forces`) within it.
fn impact_traces(
    records: &[ImpactRecord],
    samples: &[history::EnergySample],
    forces: &[Vec<[f64; 3]>],
) -> Vec<peri_vtk::plot::ImpactTrace> {
    let norm = |f: [f64; 3]| (f[0] * f[0] + f[1] * f[1] + f[2] * f[2]).sqrt();
    records
        .iter()
        .map(|r| {
            let rows = samples.iter().zip(forces);
            let within = rows.filter(|(s, _)| (r.start_time..=r.end_time).contains(&s.time));
            let points = within
                .filter_map(|(s, f)| Some((s.time - r.start_time, norm(*f.get(r.impactor)?))))
                .collect();
            (r.index, points)
        })
        .collect()
}

/// The directory of `p` (`.` for a bare name).
pub(crate) fn parent(p: &Path) -> &Path {
    p.parent().unwrap_or(Path::new("."))
}

/// Plane size (twice the model's diagonal) [m] and the model's centre [m], to draw planes.
fn view(sim: &Simulation) -> (f64, [f64; 3]) {
    let nodes = sim.nodes();
    let (mut lo, mut hi) = ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]);
    for x in &nodes.reference[..nodes.n_owned] {
        for k in 0..3 {
            lo[k] = lo[k].min(x[k]);
            hi[k] = hi[k].max(x[k]);
        }
    }
    let mut ends = [hi[0], hi[1], hi[2], -lo[0], -lo[1], -lo[2]];
    sim.comm().max_f64(&mut ends);
    let (lo, hi) = ([-ends[3], -ends[4], -ends[5]], [ends[0], ends[1], ends[2]]);
    let diag = (0..3).map(|k| (hi[k] - lo[k]).powi(2)).sum::<f64>().sqrt();
    (
        2.0 * diag.max(1e-9),
        [0, 1, 2].map(|k| 0.5 * (lo[k] + hi[k])),
    )
}
