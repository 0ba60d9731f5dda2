//! The LAMMPS cross-check suite's reference files: what `cargo xtask lammps` writes from a
//! LAMMPS run and what `tests/tests/lammps.rs` compares peri with.
//!
//! Each case is a directory of `tests/lammps/` holding a peri deck (`CASE.peri`), the same
//! problem as a LAMMPS input (`in.lammps`) and `reference.txt`, made from LAMMPS' output:
//!
//! ```text
//! lammps  LAMMPS (…version…)
//! onset   STEP                     first step with a broken bond
//! sum     STEP  DAMAGE             summed damage of all nodes, every step
//! displacement STEP                a frame before the first break, then per node:
//! ID  X0 Y0 Z0  UX UY UZ           reference position and displacement [m]
//! damage STEP                      a frame after it, then per damaged node:
//! ID  D                            damage: the share of the node's bonds broken
//! ```
//!
//! LAMMPS' damage counts a broken bond's full volume; on one lattice (all volumes equal)
//! it is the share of the node's bonds that are broken, which is what peri is compared on.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// A frame of displacements: node id, reference position [m], displacement [m].
#[derive(Debug, Clone, PartialEq)]
pub struct Displacements {
    /// The step.
    pub step: u64,
    /// One row per node.
    pub rows: Vec<(u64, [f64; 3], [f64; 3])>,
}

/// A frame of damage: node id and the share of its bonds broken, damaged nodes only.
#[derive(Debug, Clone, PartialEq)]
pub struct Damage {
    /// The step.
    pub step: u64,
    /// One row per damaged node.
    pub rows: Vec<(u64, f64)>,
}

/// What LAMMPS produced for one case.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Reference {
    /// LAMMPS' version line.
    pub lammps: String,
    /// The first step at which a bond is broken.
    pub onset: u64,
    /// Summed damage over all nodes, by step.
    pub sums: Vec<(u64, f64)>,
    /// Displacement frames before the onset.
    pub displacements: Vec<Displacements>,
    /// Damage frames from the onset on.
    pub damage: Vec<Damage>,
}

/// The cases: every directory of `tests/lammps/` with an `in.lammps`, sorted.
pub fn cases() -> Vec<PathBuf> {
    let root = crate::workspace().join("tests/lammps");
    let mut out: Vec<PathBuf> = std::fs::read_dir(&root)
        .map(|d| {
            d.filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|p| p.join("in.lammps").is_file())
                .collect()
        })
        .unwrap_or_default();
    out.sort();
    out
}

/// The peri deck of a case: `DIR/NAME.peri`, NAME the directory's name.
pub fn deck(case: &Path) -> PathBuf {
    let name = case
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    case.join(format!("{name}.peri"))
}

impl Reference {
    /// Reads `reference.txt` of a case.
    pub fn read(path: &Path) -> Result<Self, String> {
        let text = std::fs::read_to_string(path).map_err(|e| {
            format!(
                "cannot read {}: {e}; run `cargo xtask lammps`",
                path.display()
            )
        })?;
        let mut r = Reference::default();
        // The frame that rows belong to: 1 displacement, 2 damage.
        let mut frame = 0;
        let bad = |n: usize, what: &str| format!("{}:{}: {what}", path.display(), n + 1);
        for (n, line) in text.lines().enumerate() {
            let line = line.trim();
            if line.is_empty() || line.starts_with('#') {
                continue;
            }
            let mut w = line.split_whitespace();
            let key = w.next().unwrap_or_default();
            let nums = || -> Result<Vec<f64>, String> {
                line.split_whitespace()
                    .skip(1)
                    .map(|x| {
                        x.parse::<f64>()
                            .map_err(|_| bad(n, &format!("`{x}` is not a number")))
                    })
                    .collect()
            };
            match key {
                "lammps" => r.lammps = line["lammps".len()..].trim().to_owned(),
                "onset" => r.onset = nums()?.first().copied().unwrap_or(0.0) as u64,
                "sum" => match nums()?[..] {
                    [s, d] => r.sums.push((s as u64, d)),
                    _ => return Err(bad(n, "expected `sum STEP DAMAGE`")),
                },
                "displacement" => {
                    frame = 1;
                    r.displacements.push(Displacements {
                        step: nums()?.first().copied().unwrap_or(0.0) as u64,
                        rows: Vec::new(),
                    })
                }
                "damage" => {
                    frame = 2;
                    r.damage.push(Damage {
                        step: nums()?.first().copied().unwrap_or(0.0) as u64,
                        rows: Vec::new(),
                    })
                }
                _ => {
                    let v: Vec<f64> = line
                        .split_whitespace()
                        .map(|x| {
                            x.parse::<f64>()
                                .map_err(|_| bad(n, &format!("`{x}` is not a number")))
                        })
                        .collect::<Result<_, _>>()?;
                    match (frame, &v[..]) {
                        (1, &[id, x, y, z, ux, uy, uz]) => {
                            if let Some(f) = r.displacements.last_mut() {
                                f.rows.push((id as u64, [x, y, z], [ux, uy, uz]));
                            }
                        }
                        (2, &[id, d]) => {
                            if let Some(f) = r.damage.last_mut() {
                                f.rows.push((id as u64, d));
                            }
                        }
                        _ => return Err(bad(n, "a row outside its frame, or of the wrong length")),
                    }
                }
            }
        }
        if r.sums.is_empty() || r.displacements.is_empty() || r.damage.is_empty() {
            return Err(format!(
                "{}: no sums, displacement or damage frames",
                path.display()
            ));
        }
        Ok(r)
    }

    /// The file's text.
    pub fn to_text(&self, case: &str) -> String {
        let mut s = format!(
            "# LAMMPS reference for the cross-check case `{case}`: written by `cargo xtask lammps`\n\
             # from in.lammps; the format is described in tests/src/lammps.rs.\n"
        );
        let _ = writeln!(s, "lammps {}", self.lammps);
        let _ = writeln!(s, "onset {}", self.onset);
        for (step, d) in &self.sums {
            let _ = writeln!(s, "sum {step} {d:.12e}");
        }
        for f in &self.displacements {
            let _ = writeln!(s, "displacement {}", f.step);
            for (id, x, u) in &f.rows {
                let _ = writeln!(
                    s,
                    "{id} {:.7e} {:.7e} {:.7e} {:.10e} {:.10e} {:.10e}",
                    x[0], x[1], x[2], u[0], u[1], u[2]
                );
            }
        }
        for f in &self.damage {
            let _ = writeln!(s, "damage {}", f.step);
            for (id, d) in &f.rows {
                let _ = writeln!(s, "{id} {d:.12e}");
            }
        }
        s
    }
}

/// One frame of a LAMMPS `dump custom … id x y z c_dmg` file: step and, per atom, id,
/// position [m] and damage.
pub type DumpFrame = (u64, Vec<(u64, [f64; 3], f64)>);

/// The frames of a LAMMPS custom dump with columns `id x y z c_dmg`.
pub fn parse_dump(text: &str) -> Result<Vec<DumpFrame>, String> {
    let mut frames = Vec::new();
    let mut lines = text.lines();
    while let Some(line) = lines.next() {
        if line.starts_with("ITEM: TIMESTEP") {
            let step = lines
                .next()
                .and_then(|l| l.trim().parse().ok())
                .ok_or("dump: a TIMESTEP without its step")?;
            frames.push((step, Vec::new()));
        } else if line.starts_with("ITEM: ATOMS") {
            if line.split_whitespace().skip(2).collect::<Vec<_>>() != ["id", "x", "y", "z", "c_dmg"]
            {
                return Err(format!(
                    "dump: expected columns `id x y z c_dmg`, found `{line}`"
                ));
            }
        } else if line.starts_with("ITEM:") {
            // NUMBER OF ATOMS, BOX BOUNDS: the next line(s) are their values.
        } else if let Some((_, rows)) = frames.last_mut() {
            let v: Vec<f64> = line
                .split_whitespace()
                .filter_map(|x| x.parse().ok())
                .collect();
            if let [id, x, y, z, d] = v[..] {
                rows.push((id as u64, [x, y, z], d));
            }
        }
    }
    Ok(frames)
}
