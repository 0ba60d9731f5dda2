//! `cargo xtask lammps [--only NAME,…]`: runs every cross-check case of `tests/lammps/`
//! in LAMMPS (`lmp`, Debian's `lammps`) and writes the case's `reference.txt`, which
//! `tests/tests/lammps.rs` compares peri with. CI needs no LAMMPS: the references are
//! kept in the repository.

use std::path::Path;
use std::process::Command;
use std::time::Instant;

use peri_tests::lammps::{cases, parse_dump, Damage, Displacements, Reference};

/// Displacement frames kept before the onset, and damage frames from it on.
const BEFORE: usize = 1;
const AFTER: usize = 4;

pub(crate) fn run(args: &[String]) -> Result<(), String> {
    let only: Option<Vec<String>> = args
        .iter()
        .position(|a| a == "--only")
        .and_then(|i| args.get(i + 1))
        .map(|v| v.split(',').map(str::to_owned).collect());
    let version = lammps_version()?;
    for case in cases() {
        let name = case
            .file_name()
            .unwrap_or_default()
            .to_string_lossy()
            .into_owned();
        if only.as_ref().is_some_and(|o| !o.contains(&name)) {
            continue;
        }
        let clock = Instant::now();
        let reference = run_case(&case, &name, &version)?;
        let last = reference.sums.last().map_or(0.0, |s| s.1);
        println!(
            "case={name} atoms={} onset_step={} final_damage_sum={last:.3} lammps_wall_s={:.2}",
            reference.displacements[0].rows.len(),
            reference.onset,
            clock.elapsed().as_secs_f64()
        );
        std::fs::write(case.join("reference.txt"), reference.to_text(&name))
            .map_err(|e| format!("cannot write {}/reference.txt: {e}", case.display()))?;
    }
    Ok(())
}

/// LAMMPS' version line, e.g. `29 Sep 2021 - Update 2`.
fn lammps_version() -> Result<String, String> {
    let out = Command::new("lmp").arg("-h").output().map_err(|e| {
        format!("cannot run `lmp` ({e}): install LAMMPS with its PERI package (Debian: apt-get install lammps)")
    })?;
    let text = String::from_utf8_lossy(&out.stdout);
    Ok(text
        .lines()
        .find_map(|l| {
            l.split_once("Simulator - ")
                .map(|(_, v)| v.trim().to_owned())
        })
        .unwrap_or_else(|| "unknown version".into()))
}

/// Runs one case in a scratch directory and turns its output into the reference.
fn run_case(case: &Path, name: &str, version: &str) -> Result<Reference, String> {
    let dir = std::env::temp_dir().join(format!("peri-lammps-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).map_err(|e| format!("cannot make {}: {e}", dir.display()))?;
    std::fs::copy(case.join("in.lammps"), dir.join("in.lammps"))
        .map_err(|e| format!("cannot copy {}/in.lammps: {e}", case.display()))?;
    let status = Command::new("lmp")
        .args(["-in", "in.lammps", "-log", "log.txt", "-screen", "none"])
        .current_dir(&dir)
        .status()
        .map_err(|e| format!("cannot run lmp: {e}"))?;
    if !status.success() {
        return Err(format!(
            "lmp failed on {name} ({status}): see {}/log.txt",
            dir.display()
        ));
    }
    let read = |f: &str| {
        std::fs::read_to_string(dir.join(f))
            .map_err(|e| format!("{name}: LAMMPS wrote no {f} ({e}); in.lammps must write it"))
    };
    let sums: Vec<(u64, f64)> = read("damage-sum.txt")?
        .lines()
        .filter(|l| !l.starts_with('#'))
        .filter_map(|l| {
            let mut w = l.split_whitespace();
            Some((w.next()?.parse().ok()?, w.next()?.parse().ok()?))
        })
        .collect();
    let onset = sums.iter().find(|s| s.1 > 0.0).map(|s| s.0).ok_or(format!(
        "{name}: no bond broke in the LAMMPS run; the case must fracture"
    ))?;
    let frames = parse_dump(&read("frames.txt")?)?;
    let start = frames
        .iter()
        .find(|f| f.0 == 0)
        .ok_or(format!("{name}: the dump has no frame at step 0"))?;
    let x0: std::collections::HashMap<u64, [f64; 3]> =
        start.1.iter().map(|&(id, x, _)| (id, x)).collect();
    let before: Vec<_> = frames.iter().filter(|f| f.0 > 0 && f.0 < onset).collect();
    let displacements = before[before.len().saturating_sub(BEFORE)..]
        .iter()
        .map(|(step, rows)| Displacements {
            step: *step,
            rows: rows
                .iter()
                .map(|&(id, x, _)| {
                    let r = x0[&id];
                    (id, r, [x[0] - r[0], x[1] - r[1], x[2] - r[2]])
                })
                .collect(),
        })
        .collect::<Vec<_>>();
    if displacements.is_empty() {
        return Err(format!(
            "{name}: no dump frame before the first break at step {onset}"
        ));
    }
    let damage = frames
        .iter()
        .filter(|f| f.0 >= onset)
        .take(AFTER)
        .map(|(step, rows)| Damage {
            step: *step,
            rows: rows
                .iter()
                .filter(|r| r.2 > 0.0)
                .map(|&(id, _, d)| (id, d))
                .collect(),
        })
        .collect();
    let _ = std::fs::remove_dir_all(&dir);
    Ok(Reference {
        lammps: version.to_owned(),
        onset,
        sums,
        displacements,
        damage,
    })
}
