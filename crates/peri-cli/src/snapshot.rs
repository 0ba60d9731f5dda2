//! Snapshot tests of a deck's outputs: run it, and keep a canonical, readable and
//! deterministic record of what came out, to compare later runs with.
//!
//! The record ([`Snapshot`]) holds the run's summary (its wall-clock timing, thread count,
//! the deck's path and peri's version left out), the per-impact table, a few history rows (the first,
//! the last and evenly spaced ones between) and, for every frame written, its time, node
//! count and per-field statistics (least, largest and mean value) with a CRC-32 of the
//! field's values. Everything in it is the same for any thread count, rank count and
//! machine, so it can be kept in a repository and compared:
//!
//! ```text
//! peri snapshot decks/glass-plate.peri --set dx=2mm > glass-plate.snap.json
//! peri snapshot decks/glass-plate.peri --set dx=2mm --check glass-plate.snap.json
//! ```
//!
//! or, from Rust, with insta (any serde format works; YAML reads best):
//!
//! ```no_run
//! let snap = peri_cli::snapshot::take(
//!     std::path::Path::new("decks/glass-plate.peri"),
//!     &["dx=2mm".parse().unwrap()],
//! )
//! .unwrap();
//! // insta::assert_yaml_snapshot!(snap);
//! assert!(snap.frames.iter().all(|f| f.nodes > 0));
//! ```
//!
//! [`compare`] is what `--check` does: numbers within a relative tolerance (and an
//! absolute one for values near zero), every other value exactly; the checksums only
//! when the tolerance is zero, since a value that moves within it changes them.

use std::collections::BTreeMap;
use std::path::Path;

use serde::{Deserialize, Serialize};
use serde_json::Value;

use crate::plugin_host::Host;
use crate::runner::{self, RunError, RunOptions};
use peri_deck::{Output, Override};

/// How many history rows a snapshot keeps at most (the first and the last among them).
pub const HISTORY_ROWS: usize = 11;

/// The canonical record of a run.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct Snapshot {
    /// The deck's file name (not its path, which differs between machines).
    pub deck: String,
    /// The `--set` overrides it ran with, as given.
    pub sets: Vec<String>,
    /// The summary, less `timing`, `threads`, `deck` and `peri_version`.
    pub summary: Value,
    /// The per-impact table, a map of column to value a row (empty without impacts).
    pub impacts: Vec<BTreeMap<String, Value>>,
    /// History rows, column to value: the first, the last and evenly spaced ones between,
    /// [`HISTORY_ROWS`] at most (empty without a history).
    pub history: Vec<BTreeMap<String, f64>>,
    /// Every node frame written, in time order.
    pub frames: Vec<FrameRecord>,
}

/// One frame of a snapshot.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct FrameRecord {
    /// The series it belongs to (the `vtk` output's folder name).
    pub series: String,
    /// Simulated time [s].
    pub time_s: f64,
    /// Nodes in it.
    pub nodes: usize,
    /// Per field (and `points`, the current positions [m]): its statistics.
    pub fields: BTreeMap<String, FieldStats>,
}

/// What a snapshot keeps of one field of a frame, over every component of every node.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct FieldStats {
    /// Components a node.
    pub components: usize,
    /// Least value.
    pub min: f64,
    /// Largest value.
    pub max: f64,
    /// Mean value.
    pub mean: f64,
    /// CRC-32 of the values as little-endian f64, node after node, in hexadecimal.
    pub crc32: String,
}

impl FieldStats {
    fn of(components: usize, values: &[f64]) -> Self {
        let mut crc = crc32fast::Hasher::new();
        for v in values {
            crc.update(&v.to_le_bytes());
        }
        let n = values.len().max(1) as f64;
        Self {
            components,
            min: values.iter().cloned().fold(f64::INFINITY, f64::min),
            max: values.iter().cloned().fold(f64::NEG_INFINITY, f64::max),
            mean: values.iter().sum::<f64>() / n,
            crc32: format!("{:08x}", crc.finalize()),
        }
    }
}

impl Snapshot {
    /// The snapshot as pretty JSON, keys in order: what `peri snapshot` prints.
    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self).expect("a snapshot is plain data") + "\n"
    }

    /// Reads a snapshot written by [`Self::to_json`].
    pub fn from_json(text: &str) -> Result<Self, String> {
        serde_json::from_str(text).map_err(|e| format!("not a peri snapshot: {e}"))
    }
}

/// Runs the deck at `deck` with `sets` (on two threads, quietly, into a scratch folder
/// removed afterwards) and takes its snapshot.
pub fn take(deck: &Path, sets: &[Override]) -> Result<Snapshot, RunError> {
    let checked =
        peri_deck::load_with(deck, sets, &Host::new()).map_err(|e| RunError::Deck(e.render()))?;
    let scratch = std::env::temp_dir().join(format!(
        "peri-snapshot-{}-{}",
        std::process::id(),
        SCRATCH.fetch_add(1, std::sync::atomic::Ordering::Relaxed)
    ));
    let _ = std::fs::remove_dir_all(&scratch);
    let opt = RunOptions {
        threads: 2,
        quiet: true,
        summary: Some(scratch.join("snapshot-summary.json")),
        out_dir: Some(scratch.clone()),
        ..Default::default()
    };
    // Where the run puts the deck's outputs (relative paths under the scratch folder).
    let outputs = runner::relocate(&checked.outputs, &scratch);
    let result = runner::run(&checked, deck, &opt)
        .and_then(|()| record(deck, sets, &outputs, &scratch).map_err(RunError::Io));
    let _ = std::fs::remove_dir_all(&scratch);
    result
}

/// Scratch folders of one process, numbered.
static SCRATCH: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);

/// The snapshot of the `outputs` a run of the deck at `deck` left, its summary in `dir`.
fn record(
    deck: &Path,
    sets: &[Override],
    outputs: &[Output],
    dir: &Path,
) -> Result<Snapshot, String> {
    let read = |p: &Path| {
        std::fs::read_to_string(p).map_err(|e| format!("cannot read {}: {e}", p.display()))
    };
    let mut summary: Value = serde_json::from_str(&read(&dir.join("snapshot-summary.json"))?)
        .map_err(|e| format!("the run's summary: {e}"))?;
    if let Some(m) = summary.as_object_mut() {
        for key in ["timing", "threads", "deck", "peri_version"] {
            m.remove(key);
        }
    }
    let mut snap = Snapshot {
        deck: deck
            .file_name()
            .map_or_else(String::new, |n| n.to_string_lossy().into_owned()),
        sets: sets
            .iter()
            .map(|o| format!("{}={}", o.name, o.value))
            .collect(),
        summary,
        impacts: Vec::new(),
        history: Vec::new(),
        frames: Vec::new(),
    };
    for o in outputs {
        match o {
            Output::Impacts { to } if snap.impacts.is_empty() => {
                let t = peri_vtk::read::read_csv(to)?;
                snap.impacts = t
                    .rows
                    .iter()
                    .map(|r| {
                        t.header
                            .iter()
                            .zip(r)
                            .map(|(h, c)| (h.clone(), cell(c)))
                            .collect()
                    })
                    .collect();
            }
            Output::History { to, .. } if snap.history.is_empty() => {
                let t = peri_vtk::read::read_csv(to)?;
                snap.history = spread(t.rows.len())
                    .map(|k| {
                        t.header
                            .iter()
                            .zip(&t.rows[k])
                            .map(|(h, c)| (h.clone(), c.parse().unwrap_or(f64::NAN)))
                            .collect()
                    })
                    .collect();
            }
            Output::Vtk { to, .. } => snap.frames.extend(frames(to)?),
            _ => {}
        }
    }
    snap.frames
        .sort_by(|a, b| a.time_s.total_cmp(&b.time_s).then(a.series.cmp(&b.series)));
    Ok(snap)
}

/// A table cell as a number where it is one, else as text.
fn cell(c: &str) -> Value {
    c.parse::<f64>()
        .ok()
        .and_then(serde_json::Number::from_f64)
        .map_or_else(|| Value::String(c.to_owned()), Value::Number)
}

/// The rows a snapshot keeps of `n`: all of them up to [`HISTORY_ROWS`], else the first,
/// the last and evenly spaced ones between.
fn spread(n: usize) -> impl Iterator<Item = usize> {
    let keep = n.min(HISTORY_ROWS);
    (0..keep).map(move |k| {
        if keep < 2 {
            0
        } else {
            k * (n - 1) / (keep - 1)
        }
    })
}

/// The node frames of the series in folder `dir` (its `NAME.pvd`), with their statistics.
fn frames(dir: &Path) -> Result<Vec<FrameRecord>, String> {
    let name = dir
        .file_name()
        .map_or_else(String::new, |n| n.to_string_lossy().into_owned());
    let pvd = dir.join(format!("{name}.pvd"));
    let text =
        std::fs::read_to_string(&pvd).map_err(|e| format!("cannot read {}: {e}", pvd.display()))?;
    let attr = |line: &str, key: &str| -> Option<String> {
        let rest = line.split(&format!("{key}=\"")).nth(1)?;
        Some(rest.split('"').next()?.to_owned())
    };
    let mut out = Vec::new();
    for line in text.lines().filter(|l| l.contains("<DataSet")) {
        let (Some(t), Some(file)) = (attr(line, "timestep"), attr(line, "file")) else {
            return Err(format!(
                "{}: a DataSet without its time or file",
                pvd.display()
            ));
        };
        // The rigid bodies' surfaces are frames of their own, with cells, not nodes.
        if file.contains("_rigid_") {
            continue;
        }
        let path = dir.join(&file);
        let data = if file.ends_with(".pvtu") {
            peri_vtk::read::read_pvtu(&path)?
        } else {
            peri_vtk::read::read_frame(&path)?
        };
        let mut fields: BTreeMap<String, FieldStats> = data
            .fields
            .iter()
            .map(|(k, (c, v))| (k.clone(), FieldStats::of(*c, v)))
            .collect();
        let points: Vec<f64> = data.points.iter().flatten().copied().collect();
        fields.insert("points".into(), FieldStats::of(3, &points));
        out.push(FrameRecord {
            series: name.clone(),
            time_s: t
                .parse()
                .map_err(|e| format!("{}: time {t}: {e}", pvd.display()))?,
            nodes: data.points.len(),
            fields,
        });
    }
    Ok(out)
}

/// How [`compare`] judges two numbers equal: |a − b| ≤ `relative` · max(|a|, |b|) +
/// `absolute`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Tolerance {
    /// Relative tolerance (0: the same bits but for the checksums' rule).
    pub relative: f64,
    /// Absolute tolerance, for values near zero.
    pub absolute: f64,
}

impl Default for Tolerance {
    /// 1e-9 relative, 1e-12 absolute: a run that is the same to round-off.
    fn default() -> Self {
        Self {
            relative: 1e-9,
            absolute: 1e-12,
        }
    }
}

/// Where `now` differs from `then` (both [`Snapshot::to_json`] values), one line each,
/// `path: then → now`; empty when they agree within `tol`.
pub fn compare(then: &Snapshot, now: &Snapshot, tol: Tolerance) -> Vec<String> {
    let to_value = |s: &Snapshot| serde_json::to_value(s).expect("a snapshot is plain data");
    let mut out = Vec::new();
    walk("", &to_value(then), &to_value(now), tol, &mut out);
    out
}

fn walk(path: &str, a: &Value, b: &Value, tol: Tolerance, out: &mut Vec<String>) {
    let short = |v: &Value| {
        let s = v.to_string();
        if s.chars().count() > 80 {
            format!("{}…", s.chars().take(77).collect::<String>())
        } else {
            s
        }
    };
    match (a, b) {
        (Value::Object(x), Value::Object(y)) => {
            for (k, va) in x {
                let p = format!("{path}.{k}");
                match y.get(k) {
                    Some(vb) => walk(&p, va, vb, tol, out),
                    None => out.push(format!("{p}: {} → (missing)", short(va))),
                }
            }
            for (k, vb) in y.iter().filter(|(k, _)| !x.contains_key(*k)) {
                out.push(format!("{path}.{k}: (missing) → {}", short(vb)));
            }
        }
        (Value::Array(x), Value::Array(y)) => {
            if x.len() != y.len() {
                out.push(format!("{path}: {} entries → {}", x.len(), y.len()));
            }
            for (k, (va, vb)) in x.iter().zip(y).enumerate() {
                walk(&format!("{path}[{k}]"), va, vb, tol, out);
            }
        }
        (Value::Number(x), Value::Number(y)) => {
            let (x, y) = (
                x.as_f64().unwrap_or(f64::NAN),
                y.as_f64().unwrap_or(f64::NAN),
            );
            let close = (x - y).abs() <= tol.relative * x.abs().max(y.abs()) + tol.absolute;
            if !(close || x == y) {
                out.push(format!(
                    "{path}: {x:e} → {y:e} (relative {:.2e})",
                    (y - x) / x.abs().max(y.abs())
                ));
            }
        }
        // A checksum follows every bit: it is the judge only when no tolerance is.
        _ if path.ends_with(".crc32") && tol.relative > 0.0 => {}
        _ if a != b => out.push(format!("{path}: {} → {}", short(a), short(b))),
        _ => {}
    }
}
