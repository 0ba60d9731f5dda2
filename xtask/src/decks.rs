//! `cargo xtask decks [--full] [--only NAME,…] [--threads N]`: runs every deck in
//! `decks/` through the release `peri` binary — at the coarse settings of
//! `decks/coarse.list`, or as written with `--full` — into `out/validation/{coarse,full}/`,
//! then measures what the validation report compares with the seed paper and writes it
//! to `report.md` there (and to the terminal).
//!
//! The measurements: the Charpy striker's energy loss (history), the concrete hammer's
//! per-impact table (summary), the Hertzian cone's half-angle and hollowness (last frame),
//! the glass plate's detached nodes and debris (last frame).

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Instant;

use peri_tests::{coarse_list, PLUGIN_CRATES};
use peri_vtk::read::{read_csv, read_frame, FrameData};
use serde_json::Value;

use crate::{cargo, root, run_in_root};

/// One deck's run: where its outputs are and what it cost.
struct Ran {
    deck: String,
    out: PathBuf,
    overrides: Vec<String>,
    wall_s: f64,
    summary: Value,
}

pub(crate) fn run(args: &[String]) -> Result<(), String> {
    let full = args.iter().any(|a| a == "--full");
    let value = |key: &str| {
        args.iter()
            .position(|a| a == key)
            .and_then(|i| args.get(i + 1))
            .cloned()
    };
    let only: Option<Vec<String>> = value("--only").map(|v| {
        v.split(',')
            .map(|s| s.trim_end_matches(".peri").to_owned())
            .collect()
    });
    let threads = value("--threads");
    let root = root();
    run_in_root(
        cargo()
            .args(["build", "--release", "-p", "peri-cli"])
            .args(PLUGIN_CRATES.iter().flat_map(|c| ["-p", c])),
    )?;
    let peri = root.join("target/release/peri");
    let mode = if full { "full" } else { "coarse" };
    let base = root.join("out/validation").join(mode);
    let mut ran = Vec::new();
    for d in coarse_list()? {
        let (deck, coarse) = (d.file, d.sets);
        let stem = deck.trim_end_matches(".peri").to_owned();
        if only.as_ref().is_some_and(|o| !o.contains(&stem)) {
            continue;
        }
        let overrides = if full { Vec::new() } else { coarse };
        let out = base.join(&stem);
        let _ = std::fs::remove_dir_all(&out);
        let mut cmd = Command::new(&peri);
        cmd.arg("run")
            .arg(root.join("decks").join(&deck))
            .arg("--out")
            .arg(&out)
            .arg("--quiet")
            .arg("--summary")
            .arg(out.join("summary.json"));
        for o in &overrides {
            cmd.arg("--set").arg(o);
        }
        if let Some(t) = &threads {
            cmd.arg("--threads").arg(t);
        }
        eprintln!("xtask: {deck} {}", overrides.join(" "));
        let clock = Instant::now();
        run_in_root(&mut cmd)?;
        let wall_s = clock.elapsed().as_secs_f64();
        let text = std::fs::read_to_string(out.join("summary.json"))
            .map_err(|e| format!("{deck}: no summary: {e}"))?;
        let summary = serde_json::from_str(&text).map_err(|e| format!("{deck}: {e}"))?;
        ran.push(Ran {
            deck: stem,
            out,
            overrides,
            wall_s,
            summary,
        });
    }
    let report = report(&ran, mode)?;
    std::fs::create_dir_all(&base).map_err(|e| e.to_string())?;
    let path = base.join("report.md");
    std::fs::write(&path, &report).map_err(|e| format!("{}: {e}", path.display()))?;
    println!("{report}");
    eprintln!("xtask: report written to {}", path.display());
    Ok(())
}

fn num(v: &Value, key: &str) -> f64 {
    v[key].as_f64().unwrap_or(f64::NAN)
}

fn report(ran: &[Ran], mode: &str) -> Result<String, String> {
    let mut s = String::new();
    let _ = writeln!(s, "# Deck runs ({mode})\n");
    let _ = writeln!(
        s,
        "| deck | settings | nodes | bond ends | steps | threads | wall [s] | result |"
    );
    let _ = writeln!(s, "| --- | --- | --- | --- | --- | --- | --- | --- |");
    for r in ran {
        let m = &r.summary;
        let result = measure(r)?;
        let _ = writeln!(
            s,
            "| {} | {} | {} | {} | {} | {} | {:.1} | {} |",
            r.deck,
            if r.overrides.is_empty() {
                "as written".to_owned()
            } else {
                r.overrides.join(" ")
            },
            num(m, "nodes"),
            num(m, "bond_ends"),
            num(m, "steps"),
            num(m, "threads"),
            r.wall_s,
            result
        );
    }
    Ok(s)
}

/// What the report says of one deck's run.
fn measure(r: &Ran) -> Result<String, String> {
    let m = &r.summary;
    let damage = format!(
        "max damage {:.3}, {} broken bond ends",
        num(m, "max_damage"),
        num(m, "broken_bond_ends")
    );
    Ok(match r.deck.as_str() {
        "charpy" => {
            let ke = read_csv(&r.out.join("out/charpy/history.csv"))?
                .column("rigid_kinetic_energy_J")
                .filter(|c| !c.is_empty())
                .ok_or("the Charpy history has no striker energy")?;
            format!(
                "striker lost {:.1} J of {:.1} J (paper: 40 J); {damage}",
                ke[0] - ke[ke.len() - 1],
                ke[0]
            )
        }
        "concrete-multi-impact" | "concrete-lps" => {
            let imp = m["impacts"].as_array().cloned().unwrap_or_default();
            let (Some(a), Some(b)) = (imp.first(), imp.last()) else {
                return Ok(format!("no impact finished; {damage}"));
            };
            let first_at = |t: f64| {
                imp.iter()
                    .find(|i| num(i, "max_damage") >= t)
                    .map_or("none".to_owned(), |i| num(i, "index").to_string())
            };
            format!(
                "{} impacts; peak acceleration {:.3e} → {:.3e} m/s², ratio {:.3} (paper ≈ 0.5); first node with damage ≥ 0.5 after impact {}, first detached node (damage 1) after impact {} (paper: visible damage ≈ 31, detached ≈ 58); {damage}",
                imp.len(),
                num(a, "peak_acceleration_m_s2"),
                num(b, "peak_acceleration_m_s2"),
                num(b, "peak_acceleration_m_s2") / num(a, "peak_acceleration_m_s2"),
                first_at(0.5),
                first_at(1.0)
            )
        }
        "glass-hertz" => {
            let f = last_frame(&r.out.join("out/hertz"), "hertz")?;
            match cone(&f, 0.0, 1.5e-3, 0.3) {
                Some(c) => format!(
                    "cone half-angle {:.1}° from the axis ({} damaged nodes, at the surface radius {:.2} mm; {:.1} % of them inside half the cone's radius, rms spread {:.2} mm); {damage}",
                    c.half_angle_deg, c.nodes, c.surface_radius * 1e3, 100.0 * c.inside, c.spread * 1e3
                ),
                None => format!("too few damaged nodes below the surface for a cone; {damage}"),
            }
        }
        "glass-plate" => {
            let f = last_frame(&r.out.join("out/glass-plate"), "glass-plate")?;
            let d = f.scalar("damage").ok_or("glass-plate frame lacks damage")?;
            let detached = d.iter().filter(|&&x| x >= 1.0).count();
            let half = d.iter().filter(|&&x| x >= 0.5).count();
            // Debris: nodes more than 1 mm behind the back face (z = −2.5 mm).
            let debris = f.points.iter().filter(|p| p[2] < -3.5e-3).count();
            format!(
                "{detached} nodes detached (damage 1), {half} with damage ≥ 0.5 ({:.1} % of {}), {debris} nodes of debris more than 1 mm behind the back face; {damage}",
                100.0 * half as f64 / d.len() as f64,
                d.len()
            )
        }
        _ => damage,
    })
}

/// The last node frame `STEM_NNNNNN.vtu` in `dir`.
fn last_frame(dir: &Path, stem: &str) -> Result<FrameData, String> {
    let mut frames: Vec<PathBuf> = std::fs::read_dir(dir)
        .map_err(|e| format!("cannot list {}: {e}", dir.display()))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| {
            p.file_name()
                .and_then(|n| n.to_str())
                .and_then(|n| n.strip_prefix(stem))
                .and_then(|n| n.strip_prefix('_'))
                .is_some_and(|n| {
                    n.ends_with(".vtu") && n[..n.len() - 4].bytes().all(|b| b.is_ascii_digit())
                })
        })
        .collect();
    frames.sort();
    let last = frames
        .last()
        .ok_or_else(|| format!("no {stem}_*.vtu in {}", dir.display()))?;
    read_frame(last)
}

/// A cone fitted to the damaged nodes under a surface.
#[derive(Debug)]
pub(crate) struct Cone {
    /// Angle between the cone's surface and its axis [deg].
    pub half_angle_deg: f64,
    /// Radius of the fitted cone at the surface [m].
    pub surface_radius: f64,
    /// Damaged nodes used.
    pub nodes: usize,
    /// Fraction of them nearer the axis than half the fitted radius at their depth: near
    /// 0 for a conical shell, large for a filled crater.
    pub inside: f64,
    /// Root-mean-square distance of the nodes from the fitted cone, radially [m].
    pub spread: f64,
}

/// Fits r = a + d·tan θ to the nodes with damage ≥ `threshold` deeper than `skip` [m]
/// below the surface z = `top` [m] (axis: the z axis, through x = y = 0), in reference
/// positions; `None` with fewer than 10 such nodes.
pub(crate) fn cone(f: &FrameData, top: f64, skip: f64, threshold: f64) -> Option<Cone> {
    let x = f.reference()?;
    let d = f.scalar("damage")?;
    let pts: Vec<(f64, f64)> = x
        .iter()
        .zip(d)
        .filter(|(_, &dmg)| dmg >= threshold)
        .map(|(p, _)| (top - p[2], p[0].hypot(p[1])))
        .filter(|&(depth, _)| depth > skip)
        .collect();
    fit_cone(&pts)
}

/// The least-squares cone through (depth, radius) pairs.
pub(crate) fn fit_cone(pts: &[(f64, f64)]) -> Option<Cone> {
    let n = pts.len();
    if n < 10 {
        return None;
    }
    let nf = n as f64;
    let (md, mr) = pts
        .iter()
        .fold((0.0, 0.0), |(a, b), &(d, r)| (a + d / nf, b + r / nf));
    let (sdd, sdr) = pts.iter().fold((0.0, 0.0), |(a, b), &(d, r)| {
        (a + (d - md) * (d - md), b + (d - md) * (r - mr))
    });
    if sdd <= 0.0 {
        return None;
    }
    let slope = sdr / sdd;
    let a = mr - slope * md;
    let at = |d: f64| a + slope * d;
    let inside = pts.iter().filter(|&&(d, r)| r < 0.5 * at(d)).count() as f64 / nf;
    let spread = (pts.iter().map(|&(d, r)| (r - at(d)).powi(2)).sum::<f64>() / nf).sqrt();
    Some(Cone {
        half_angle_deg: slope.atan().to_degrees(),
        surface_radius: a,
        nodes: n,
        inside,
        spread,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Points on a shell about a cone of half-angle 60° from radius 2 mm at the surface.
    fn shell() -> Vec<(f64, f64)> {
        let t = 60f64.to_radians().tan();
        (0..400)
            .map(|k| {
                let d = 1e-3 + 1e-5 * k as f64;
                let wobble = if k % 2 == 0 { 1e-4 } else { -1e-4 };
                (d, 2e-3 + d * t + wobble)
            })
            .collect()
    }

    #[test]
    fn a_conical_shell_gives_its_angle_and_is_hollow() {
        let c = fit_cone(&shell()).unwrap();
        assert!((c.half_angle_deg - 60.0).abs() < 0.05, "{c:?}");
        assert!((c.surface_radius - 2e-3).abs() < 1e-5, "{c:?}");
        assert_eq!(c.inside, 0.0);
        assert!((c.spread - 1e-4).abs() < 1e-9, "{c:?}");
    }

    #[test]
    fn a_filled_crater_is_not_hollow() {
        // Damage filling a cylinder of radius 3 mm, 1–5 mm deep (uniform over its
        // cross-section): no slope, a spread a third of the radius, some nodes inside.
        let pts: Vec<(f64, f64)> = (0..400)
            .map(|k| {
                (
                    1e-3 + 1e-5 * k as f64,
                    3e-3 * ((k * 37 % 101) as f64 / 100.0).sqrt(),
                )
            })
            .collect();
        let c = fit_cone(&pts).unwrap();
        assert!(c.half_angle_deg.abs() < 10.0, "{c:?}");
        assert!(c.inside > 0.08, "{c:?}");
        assert!(c.spread > 0.3 * c.surface_radius, "{c:?}");
    }

    #[test]
    fn every_deck_is_in_the_coarse_list() {
        let root = root();
        let listed: Vec<String> = coarse_list().unwrap().into_iter().map(|d| d.file).collect();
        for e in std::fs::read_dir(root.join("decks")).unwrap() {
            let name = e.unwrap().file_name().to_string_lossy().into_owned();
            if name.ends_with(".peri") {
                assert!(listed.contains(&name), "decks/coarse.list lacks {name}");
            }
        }
    }
}
