//! `peri sweep DECK --set NAME=V1,V2,… [--set …] --out DIR`: the deck run once for every
//! combination of the values (the first `--set` outermost), each run in its own folder
//! under DIR, and one table of the runs' summary figures with the spread of each figure
//! across the runs: `sweep.csv`, `sweep.md` and `sweep.svg` in DIR, the Markdown also
//! printed.
//!
//! Fracture outputs can be chaotic (a break one step earlier moves the crack), so a single
//! run says little about them; the spread across a Δt or Δx study is what a user can
//! quote. See docs/validation.md for which figures converge.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Instant;

use peri_core::comm::Solo;
use peri_deck::Override;
use serde_json::Value;

use crate::runner::{self, RunError, RunOptions};

/// One `--set NAME=V1,V2,…`: a `let` of the deck and the values it takes.
#[derive(Debug, Clone, PartialEq)]
pub struct Axis {
    /// The `let`'s name.
    pub name: String,
    /// Its values, with units, as written.
    pub values: Vec<String>,
}

impl std::str::FromStr for Axis {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, String> {
        let (name, values) = s
            .split_once('=')
            .ok_or_else(|| format!("--set {s}: expected NAME=V1,V2,…, e.g. --set dx=2mm,1mm"))?;
        let values: Vec<String> = values.split(',').map(|v| v.trim().to_owned()).collect();
        if name.trim().is_empty() || values.iter().any(String::is_empty) {
            return Err(format!(
                "--set {s}: expected NAME=V1,V2,…, e.g. --set dx=2mm,1mm"
            ));
        }
        Ok(Axis {
            name: name.trim().to_owned(),
            values,
        })
    }
}

/// A figure of the table: its column, its unit, and where the summary has it.
struct Figure {
    column: &'static str,
    get: fn(&Value) -> Option<f64>,
}

fn at(v: &Value, pointer: &str) -> Option<f64> {
    v.pointer(pointer).and_then(Value::as_f64)
}

fn impacts(v: &Value) -> &[Value] {
    v["impacts"].as_array().map_or(&[], Vec::as_slice)
}

/// The figures of every run, in the table's order.
const FIGURES: [Figure; 12] = [
    Figure {
        column: "first_break_us",
        get: |v| at(v, "/first_break_s").map(|t| t * 1e6),
    },
    Figure {
        column: "broken_bond_ends",
        get: |v| at(v, "/broken_bond_ends"),
    },
    Figure {
        column: "mean_damage",
        get: |v| at(v, "/mean_damage"),
    },
    Figure {
        column: "max_damage",
        get: |v| at(v, "/max_damage"),
    },
    Figure {
        column: "strain_energy_J",
        get: |v| at(v, "/energies/strain_J"),
    },
    Figure {
        column: "total_energy_J",
        get: |v| at(v, "/energies/total_J"),
    },
    Figure {
        column: "impactor_energy_J",
        get: |v| at(v, "/energies/rigid_kinetic_J"),
    },
    Figure {
        column: "energy_absorbed_J",
        get: |v| {
            let i = impacts(v);
            (!i.is_empty()).then(|| i.iter().filter_map(|r| r["energy_lost_J"].as_f64()).sum())
        },
    },
    Figure {
        column: "first_peak_force_N",
        get: |v| impacts(v).first().and_then(|r| r["peak_force_N"].as_f64()),
    },
    Figure {
        column: "first_rebound_m_s",
        get: |v| {
            impacts(v)
                .first()
                .and_then(|r| r["rebound_speed_m_s"].as_f64())
        },
    },
    Figure {
        column: "timestep_ns",
        get: |v| at(v, "/timestep_s").map(|t| t * 1e9),
    },
    Figure {
        column: "steps",
        get: |v| at(v, "/steps"),
    },
];

/// One run of the sweep: its values, folder, figures (`None` where the summary has none)
/// and, if it failed, why.
#[derive(Debug, Clone)]
pub struct SweepRun {
    /// `NAME=VALUE` of each axis.
    pub sets: Vec<String>,
    /// Its output folder.
    pub dir: PathBuf,
    /// Each of the table's figures.
    pub figures: Vec<Option<f64>>,
    /// Wall time [s].
    pub wall_s: f64,
    /// Why it failed, if it did.
    pub error: Option<String>,
}

/// Every combination of the axes' values, the first axis outermost.
pub fn combinations(axes: &[Axis]) -> Vec<Vec<String>> {
    axes.iter().fold(vec![Vec::new()], |acc, axis| {
        acc.iter()
            .flat_map(|head| {
                axis.values.iter().map(move |v| {
                    let mut c = head.clone();
                    c.push(format!("{}={v}", axis.name));
                    c
                })
            })
            .collect()
    })
}

/// A folder name for a run: its number and its sets, with anything but letters, digits,
/// `.`, `-` and `=` made `_`.
fn folder(k: usize, sets: &[String]) -> String {
    let tail: String = sets
        .join(",")
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || ".-=,".contains(c) {
                c
            } else {
                '_'
            }
        })
        .collect();
    format!("run-{:02}-{tail}", k + 1)
}

/// Runs the sweep: `fixed` overrides hold for every run. Fails only when the deck or the
/// output folder is unusable; a run that fails is a row with its reason.
pub fn sweep(
    deck: &Path,
    axes: &[Axis],
    fixed: &[Override],
    out: &Path,
    threads: usize,
    host: &dyn peri_deck::PluginHost,
) -> Result<Vec<SweepRun>, RunError> {
    std::fs::create_dir_all(out).map_err(|e| {
        RunError::Io(format!(
            "cannot make the sweep folder {}: {e}",
            out.display()
        ))
    })?;
    let all = combinations(axes);
    let mut runs = Vec::with_capacity(all.len());
    for (k, sets) in all.iter().enumerate() {
        let dir = out.join(folder(k, sets));
        let mut ov = fixed.to_vec();
        for s in sets {
            ov.push(s.parse().map_err(|_| {
                RunError::Usage(format!("--set {s}: expected NAME=VALUE, e.g. --set dx=1mm"))
            })?);
        }
        let clock = Instant::now();
        let summary = dir.join("summary.json");
        let result = peri_deck::load_with(deck, &ov, host)
            .map_err(|e| RunError::Deck(e.render()))
            .and_then(|checked| {
                let opt = RunOptions {
                    threads,
                    quiet: true,
                    summary: Some(summary.clone()),
                    out_dir: Some(dir.clone()),
                    ..Default::default()
                };
                runner::run_on(&checked, deck, &opt, Arc::new(Solo))
            });
        // A run stopped early still leaves its summary so far; say why beside it.
        let value: Option<Value> = std::fs::read_to_string(&summary)
            .ok()
            .and_then(|t| serde_json::from_str(&t).ok());
        let figures = FIGURES
            .iter()
            .map(|f| value.as_ref().and_then(f.get))
            .collect();
        let run = SweepRun {
            sets: sets.clone(),
            dir,
            figures,
            wall_s: clock.elapsed().as_secs_f64(),
            error: result.err().map(|e| e.text().trim().to_owned()),
        };
        crate::say_err!(
            "sweep {}/{}: {} — {:.1} s{}",
            k + 1,
            all.len(),
            sets.join(" "),
            run.wall_s,
            run.error
                .as_ref()
                .map_or(String::new(), |e| format!(", failed: {e}"))
        );
        runs.push(run);
    }
    Ok(runs)
}

/// Least, largest, mean and spread ((largest − least)/|mean|) of a figure over the runs
/// that have it.
pub fn spread(values: impl Iterator<Item = Option<f64>>) -> Option<[f64; 4]> {
    let v: Vec<f64> = values.flatten().filter(|x| x.is_finite()).collect();
    if v.is_empty() {
        return None;
    }
    let lo = v.iter().cloned().fold(f64::INFINITY, f64::min);
    let hi = v.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
    let mean = v.iter().sum::<f64>() / v.len() as f64;
    let rel = if mean != 0.0 {
        (hi - lo) / mean.abs()
    } else {
        0.0
    };
    Some([lo, hi, mean, rel])
}

/// Six significant digits, in plain notation from 10⁻³ to 10⁶.
fn sig(x: f64) -> String {
    if x == 0.0 || !x.is_finite() {
        return format!("{x}");
    }
    if x.fract() == 0.0 && x.abs() < 1e15 {
        return format!("{x:.0}");
    }
    let mag = x.abs().log10().floor() as i32;
    if (-3..6).contains(&mag) {
        format!("{x:.*}", (5 - mag).max(0) as usize)
    } else {
        format!("{x:.5e}")
    }
}

fn cell(x: Option<f64>) -> String {
    x.map_or("–".into(), sig)
}

/// The table as CSV: one row per run, then the spread rows.
pub fn csv(runs: &[SweepRun], axes: &[Axis]) -> String {
    let mut s = String::new();
    let names: Vec<&str> = axes.iter().map(|a| a.name.as_str()).collect();
    let _ = writeln!(
        s,
        "run,{},{},wall_s,error",
        names.join(","),
        FIGURES
            .iter()
            .map(|f| f.column)
            .collect::<Vec<_>>()
            .join(",")
    );
    for (k, r) in runs.iter().enumerate() {
        let values: Vec<&str> = r
            .sets
            .iter()
            .map(|s| s.split_once('=').map_or("", |p| p.1))
            .collect();
        let figs: Vec<String> = r
            .figures
            .iter()
            .map(|f| f.map_or(String::new(), |x| format!("{x:e}")))
            .collect();
        let _ = writeln!(
            s,
            "{},{},{},{:.3},{}",
            k + 1,
            values.join(","),
            figs.join(","),
            r.wall_s,
            r.error.as_deref().unwrap_or("").replace([',', '\n'], ";")
        );
    }
    s
}

/// The table as Markdown: runs, then one row each for the least, largest, mean and
/// spread of every figure.
pub fn markdown(runs: &[SweepRun], axes: &[Axis], deck: &Path) -> String {
    let mut s = format!("Sweep of `{}`: {} runs.\n\n", deck.display(), runs.len());
    let names: Vec<&str> = axes.iter().map(|a| a.name.as_str()).collect();
    let header: Vec<&str> = names
        .iter()
        .copied()
        .chain(FIGURES.iter().map(|f| f.column))
        .collect();
    let _ = writeln!(s, "| run | {} | wall [s] |", header.join(" | "));
    let _ = writeln!(s, "|{}", " --- |".repeat(header.len() + 2));
    for (k, r) in runs.iter().enumerate() {
        let values: Vec<String> = r
            .sets
            .iter()
            .map(|s| s.split_once('=').map_or("", |p| p.1).to_owned())
            .collect();
        let figs: Vec<String> = r.figures.iter().map(|f| cell(*f)).collect();
        let _ = writeln!(
            s,
            "| {}{} | {} | {} | {:.1} |",
            k + 1,
            if r.error.is_some() { " (failed)" } else { "" },
            values.join(" | "),
            figs.join(" | "),
            r.wall_s
        );
    }
    for (row, which) in [("least", 0), ("largest", 1), ("mean", 2), ("spread", 3)] {
        let figs: Vec<String> = (0..FIGURES.len())
            .map(|c| match spread(runs.iter().map(|r| r.figures[c])) {
                Some(v) if which == 3 => format!("{:.1} %", 100.0 * v[3]),
                Some(v) => sig(v[which]),
                None => "–".into(),
            })
            .collect();
        let _ = writeln!(
            s,
            "| **{row}** |{} {} | |",
            " |".repeat(names.len()),
            figs.join(" | ")
        );
    }
    for r in runs.iter().filter(|r| r.error.is_some()) {
        let _ = writeln!(
            s,
            "\n{}: {}",
            r.sets.join(" "),
            r.error.as_deref().unwrap_or("")
        );
    }
    s
}

/// The columns and values the plot draws: each figure over the runs.
pub fn plot(path: &Path, runs: &[SweepRun]) -> Result<(), RunError> {
    let series: Vec<(&str, Vec<Option<f64>>)> = FIGURES
        .iter()
        .enumerate()
        .take(12)
        .map(|(c, f)| (f.column, runs.iter().map(|r| r.figures[c]).collect()))
        .collect();
    peri_vtk::plot::sweep(path, &series).map_err(|e| RunError::Io(e.to_string()))
}
