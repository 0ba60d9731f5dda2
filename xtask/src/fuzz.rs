//! `cargo xtask fuzz [--minutes N | --seconds N] [--only TARGET,…] [--merge]`: the
//! coverage-guided fuzz targets of `fuzz/` (libFuzzer through `libfuzzer-sys`), each run
//! for the time given from its corpus in `fuzz/corpus/TARGET`.
//!
//! The stable toolchain builds them: LLVM's `sancov-module` pass gives libFuzzer its
//! coverage (`-C passes=…`, `-C llvm-args=…` are stable flags), and building for the host
//! triple explicitly keeps those flags off build scripts. No sanitizer (that needs
//! nightly): what is caught is a panic, an abort, a timeout, or memory past the limit.
//! A crash stops its target with the input written to `fuzz/artifacts/TARGET/`; keep it
//! in the corpus once fixed. `--merge` rewrites each corpus as the smallest set of its
//! inputs that covers as much (do that before committing a long run's corpus).

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Instant;

use crate::{cargo, root};

/// Every target, in the order they run.
pub const TARGETS: &[&str] = &[
    "deck",
    "nodes",
    "checkpoint",
    "descriptor",
    "mesh",
    "surface",
];

/// The coverage instrumentation libFuzzer needs, on the stable toolchain.
const RUSTFLAGS: &str = "-Cpasses=sancov-module -Cllvm-args=-sanitizer-coverage-level=4 \
-Cllvm-args=-sanitizer-coverage-inline-8bit-counters -Cllvm-args=-sanitizer-coverage-pc-table \
-Cllvm-args=-sanitizer-coverage-trace-compares --cfg fuzzing";

/// The host's target triple, which the build names so that RUSTFLAGS skip build scripts.
fn host_triple() -> Result<String, String> {
    let out = Command::new("rustc")
        .arg("-vV")
        .output()
        .map_err(|e| format!("could not run rustc -vV: {e}"))?;
    String::from_utf8_lossy(&out.stdout)
        .lines()
        .find_map(|l| l.strip_prefix("host: ").map(str::to_owned))
        .ok_or_else(|| "rustc -vV names no host".into())
}

/// Seed inputs for a target whose corpus is empty: the repository's decks for `deck`,
/// small node files for `nodes`; the others make their own structure from any input.
fn seed(target: &str, corpus: &Path) -> Result<(), String> {
    let mut seeds: Vec<(String, Vec<u8>)> = Vec::new();
    match target {
        "deck" => {
            for dir in ["decks", "tests/decks/ok", "tests/decks/err"] {
                let Ok(entries) = std::fs::read_dir(root().join(dir)) else {
                    continue;
                };
                for e in entries.flatten() {
                    let p = e.path();
                    if p.extension().is_some_and(|x| x == "peri") {
                        let name = p.file_name().unwrap().to_string_lossy().into_owned();
                        seeds.push((name, std::fs::read(&p).map_err(|e| e.to_string())?));
                    }
                }
            }
        }
        "nodes" => {
            seeds.push((
                "csv".into(),
                b"\x01x,y,z,volume\n0,0,0,1e-9\n0.001,0,0,1e-9\n".to_vec(),
            ));
            seeds.push((
                "xyz".into(),
                b"\x00# a comment\n0 0 0 1e-9 glass\n1e-3 0 0 1e-9 steel\n".to_vec(),
            ));
        }
        "mesh" => {
            // Even first bytes read Gmsh, odd ones Abaqus.
            let gmsh2 = "$MeshFormat\n2.2 0 8\n$EndMeshFormat\n$PhysicalNames\n1\n3 1 \"part\"\n$EndPhysicalNames\n$Nodes\n4\n1 0 0 0\n2 1 0 0\n3 0 1 0\n4 0 0 1\n$EndNodes\n$Elements\n2\n1 2 2 0 1 1 2 3\n2 4 2 1 1 1 2 3 4\n$EndElements\n";
            let gmsh4 = "$MeshFormat\n4.1 0 8\n$EndMeshFormat\n$Entities\n0 0 0 1\n1 0 0 0 1 1 1 1 7 0\n$EndEntities\n$Nodes\n1 4 1 4\n3 1 0 4\n1\n2\n3\n4\n0 0 0\n1 0 0\n0 1 0\n0 0 1\n$EndNodes\n$Elements\n1 1 1 1\n3 1 4 1\n1 1 2 3 4\n$EndElements\n";
            let mut two = vec![0u8];
            two.extend_from_slice(gmsh2.as_bytes());
            let mut four = vec![2u8];
            four.extend_from_slice(gmsh4.as_bytes());
            let mut inp = vec![1u8];
            inp.extend_from_slice(peri_tests::geometry::abaqus_box([2, 1, 1], 1.0).as_bytes());
            seeds.extend([
                ("gmsh22".into(), two),
                ("gmsh41".into(), four),
                ("abaqus".into(), inp),
            ]);
        }
        "surface" => {
            // The icosahedron as ASCII and binary STL (even first bytes) and OBJ (odd).
            let ico = peri_tests::geometry::sphere(1.0, 0);
            let dir = std::env::temp_dir().join(format!("peri-fuzz-seed-{}", std::process::id()));
            std::fs::create_dir_all(&dir).map_err(|e| e.to_string())?;
            for (name, first, write) in [
                (
                    "stl-ascii",
                    0u8,
                    peri_tests::geometry::write_stl_ascii
                        as fn(&Path, &peri_tests::geometry::Soup) -> std::io::Result<()>,
                ),
                ("stl-binary", 0, peri_tests::geometry::write_stl_binary),
                ("obj", 1, peri_tests::geometry::write_obj),
            ] {
                let f = dir.join(name);
                write(&f, &ico).map_err(|e| e.to_string())?;
                let mut bytes = vec![first];
                bytes.extend(std::fs::read(&f).map_err(|e| e.to_string())?);
                seeds.push((name.into(), bytes));
            }
            let _ = std::fs::remove_dir_all(&dir);
        }
        "checkpoint" => {
            seeds.push(("raw".into(), b"\x00PERISTv6".to_vec()));
            seeds.push(("flip".into(), vec![1, 0, 40, 0, 0, 0, 1]));
            seeds.push(("sealed".into(), vec![2, 0, 40, 0, 0, 0, 1]));
        }
        _ => {
            let mut d = vec![1, 1, 1, 0, 0];
            d.extend_from_slice(b"\0softening\x001.0\0a law\0k\0Pa\0stiffness\0");
            d.extend_from_slice(&2.0f64.to_le_bytes());
            d.push(0);
            seeds.push(("material".into(), d));
        }
    }
    std::fs::create_dir_all(corpus).map_err(|e| e.to_string())?;
    for (name, bytes) in seeds {
        std::fs::write(corpus.join(format!("seed-{name}")), bytes).map_err(|e| e.to_string())?;
    }
    Ok(())
}

/// Runs the fuzz targets (see the module doc for the arguments).
pub fn run(args: &[String]) -> Result<(), String> {
    let mut seconds = 60u64;
    let mut only: Option<Vec<String>> = None;
    let mut merge = false;
    let mut it = args.iter();
    while let Some(a) = it.next() {
        let mut value = |what: &str| {
            it.next()
                .and_then(|v| v.parse::<u64>().ok())
                .ok_or(format!("{a} takes a whole number of {what}"))
        };
        match a.as_str() {
            "--minutes" => seconds = 60 * value("minutes")?,
            "--seconds" => seconds = value("seconds")?,
            "--only" => {
                let list = it.next().ok_or("--only takes TARGET,…")?;
                only = Some(list.split(',').map(str::to_owned).collect());
            }
            "--merge" => merge = true,
            other => {
                return Err(format!(
                    "unknown argument `{other}`: cargo xtask fuzz [--minutes N | --seconds N] [--only {}] [--merge]",
                    TARGETS.join(",")
                ))
            }
        }
    }
    let targets: Vec<&str> = match &only {
        Some(list) => {
            if let Some(bad) = list.iter().find(|t| !TARGETS.contains(&t.as_str())) {
                return Err(format!(
                    "no fuzz target `{bad}`; they are {}",
                    TARGETS.join(", ")
                ));
            }
            TARGETS
                .iter()
                .copied()
                .filter(|t| list.iter().any(|l| l == t))
                .collect()
        }
        None => TARGETS.to_vec(),
    };
    let fuzz = root().join("fuzz");
    let triple = host_triple()?;
    println!("== building the fuzz targets (instrumented, {triple})");
    let status = cargo()
        .current_dir(&fuzz)
        .env("RUSTFLAGS", RUSTFLAGS)
        .args(["build", "--release", "--bins", "--target", &triple])
        .status()
        .map_err(|e| format!("could not start cargo: {e}"))?;
    if !status.success() {
        return Err(format!("building the fuzz targets failed ({status})"));
    }
    let bin_dir: PathBuf = fuzz.join("target").join(&triple).join("release");
    for t in targets {
        let corpus = fuzz.join("corpus").join(t);
        let artifacts = fuzz.join("artifacts").join(t);
        std::fs::create_dir_all(&artifacts).map_err(|e| e.to_string())?;
        if std::fs::read_dir(&corpus).map_or(true, |mut d| d.next().is_none()) {
            seed(t, &corpus)?;
        }
        let bin = bin_dir.join(t);
        let started = Instant::now();
        if merge {
            let fresh = fuzz.join("corpus").join(format!("{t}.merged"));
            let _ = std::fs::remove_dir_all(&fresh);
            std::fs::create_dir_all(&fresh).map_err(|e| e.to_string())?;
            let ok = Command::new(&bin)
                .arg("-merge=1")
                .arg(&fresh)
                .arg(&corpus)
                .status()
                .map_err(|e| format!("could not start {}: {e}", bin.display()))?
                .success();
            if !ok {
                return Err(format!("merging the corpus of `{t}` failed"));
            }
            std::fs::remove_dir_all(&corpus).map_err(|e| e.to_string())?;
            std::fs::rename(&fresh, &corpus).map_err(|e| e.to_string())?;
        }
        println!("== fuzzing `{t}` for {seconds} s from {}", corpus.display());
        let status = Command::new(&bin)
            .arg(&corpus)
            .arg(format!("-max_total_time={seconds}"))
            .arg(format!("-artifact_prefix={}/", artifacts.display()))
            .args([
                "-timeout=10",
                "-rss_limit_mb=4096",
                "-max_len=65536",
                "-print_final_stats=1",
            ])
            .status()
            .map_err(|e| format!("could not start {}: {e}", bin.display()))?;
        let files = std::fs::read_dir(&corpus).map_or(0, |d| d.count());
        println!(
            "fuzz target={t} wall_s={:.0} corpus_files={files} ok={}",
            started.elapsed().as_secs_f64(),
            status.success()
        );
        if !status.success() {
            return Err(format!(
                "fuzz target `{t}` found a failure; its input is in {} (reproduce with {} FILE)",
                artifacts.display(),
                bin.display()
            ));
        }
    }
    Ok(())
}
