//! `cargo xtask bench`: peri's benchmarks, one `key=value` line per case.
//!
//! Runs the PMB bench of peri-core, the deck parse-and-check bench of peri-deck and the
//! frame output bench of peri-vtk (`case=vtk`), the plugin-path bench of peri-cli
//! (`material=plugin-pmb` beside the built-in PMB), the distributed runs (`case=mpi`: the
//! n = 100 block on 1 and 2 MPI ranks of one thread each, where Open MPI is installed),
//! then, where gcc is found, the plain C loop of the same arithmetic from
//! `../shared/bench/pmb_kernel.c` at n = 31 for comparison.

use std::path::Path;
use std::process::Command;

use crate::{cargo, run_in_root};

/// Runs every benchmark; `args` go to the PMB bench (e.g. `n=31 threads=1`).
pub fn run(args: &[String]) -> Result<(), String> {
    let mut cmd = cargo();
    cmd.args(["bench", "-p", "peri-core", "--bench", "pmb", "--"])
        .args(args);
    run_in_root(&mut cmd)?;
    run_in_root(cargo().args(["bench", "-p", "peri-deck", "--bench", "check"]))?;
    run_in_root(cargo().args(["bench", "-p", "peri-vtk", "--bench", "vtk"]))?;
    // The plugin path needs the PMB plugin built where the loader looks.
    run_in_root(cargo().args(["build", "--release", "-p", "peri-pmb"]))?;
    run_in_root(cargo().args(["bench", "-p", "peri-cli", "--bench", "plugin"]))?;
    let root = Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("workspace root");
    mpi_cases(root)?;
    let source = root.join("../shared/bench/pmb_kernel.c");
    if !source.exists() {
        eprintln!("(no {} here: skipping the C reference)", source.display());
        return Ok(());
    }
    let exe = root.join("target/pmb_kernel_c");
    for (flags, label) in [
        (&["-O3", "-march=native"][..], "c-O3"),
        (
            &["-O3", "-march=native", "-ffast-math"][..],
            "c-O3-ffast-math",
        ),
    ] {
        let built = Command::new("gcc")
            .args(flags)
            .arg("-o")
            .arg(&exe)
            .arg(&source)
            .arg("-lm")
            .status();
        if !matches!(built, Ok(s) if s.success()) {
            eprintln!("(gcc not available: skipping the C reference)");
            return Ok(());
        }
        let out = Command::new(&exe)
            .args(["31", "20"])
            .output()
            .map_err(|e| format!("running the C reference: {e}"))?;
        let text = String::from_utf8_lossy(&out.stdout);
        if let Some(line) = text.lines().find(|l| l.starts_with("full-list")) {
            let rate = line
                .split_whitespace()
                .zip(line.split_whitespace().skip(1))
                .find(|(_, unit)| *unit == "M")
                .and_then(|(v, _)| v.parse::<f64>().ok())
                .unwrap_or(f64::NAN);
            println!(
                "case=reference impl={label} n=31 threads=1 bond_ends_per_s={:.4e}",
                rate * 1e6
            );
        }
    }
    Ok(())
}

/// The PMB bench's block as a deck: n = 100 (10⁶ nodes, 1.2 × 10⁸ bond ends), glass,
/// Δx = 0.5 mm, δ = 3.0001 Δx, fixed Δt = 1e-7 s, a small uniform velocity, 20 steps,
/// no outputs but the summary (whose timing excludes the set-up).
const MPI_DECK: &str = "\
let dx = 0.5 mm
material glass { density = 2200 kg/m^3  bulk_modulus = 14.9 GPa  critical_stretch = 5e-4  compression = 0.25 }
body block {
  material = glass
  lattice  = cubic(spacing = dx)
  horizon  = 3.0001 * dx
  shape    = box(min = (0, 0, 0), max = (100 * dx, 100 * dx, 100 * dx))
  velocity = (1 mm/s, 0, 0)
}
run    { steps = 20  timestep = 1e-7 s }
output { summary { to = \"summary.json\" } }
";

/// `case=mpi`: the n = 100 block on 1 and 2 ranks (one thread each) through `mpirun peri
/// run`, with the speed-up over one rank. Skipped where `mpirun` is missing.
fn mpi_cases(root: &Path) -> Result<(), String> {
    if Command::new("mpirun").arg("--version").output().is_err() {
        eprintln!("(no mpirun here: skipping case=mpi; apt-get install libopenmpi-dev openmpi-bin libclang-dev)");
        return Ok(());
    }
    let target = root.join("target/mpi-bench");
    run_in_root(cargo().env("CARGO_TARGET_DIR", &target).args([
        "build",
        "--release",
        "-q",
        "-p",
        "peri-cli",
        "--features",
        "mpi",
    ]))?;
    let peri = target.join("release/peri");
    let dir = target.join("block");
    std::fs::create_dir_all(&dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    let deck = dir.join("block.peri");
    std::fs::write(&deck, MPI_DECK).map_err(|e| format!("{}: {e}", deck.display()))?;
    let mut one = f64::NAN;
    for ranks in [1, 2] {
        let out = dir.join(format!("ranks{ranks}"));
        run_in_root(
            Command::new("mpirun")
                .args([
                    "--allow-run-as-root",
                    "--oversubscribe",
                    "--bind-to",
                    "core",
                    "-np",
                ])
                .arg(ranks.to_string())
                .arg(&peri)
                .args(["run", "--quiet", "--threads", "1", "--out"])
                .arg(&out)
                .arg(&deck),
        )?;
        let summary = out.join("summary.json");
        let text =
            std::fs::read_to_string(&summary).map_err(|e| format!("{}: {e}", summary.display()))?;
        let v: serde_json::Value =
            serde_json::from_str(&text).map_err(|e| format!("{}: {e}", summary.display()))?;
        let rate = v["timing"]["bond_ends_per_s"].as_f64().unwrap_or(f64::NAN);
        let setup = v["timing"]["setup_s"].as_f64().unwrap_or(f64::NAN);
        let wall = v["timing"]["wall_s"].as_f64().unwrap_or(f64::NAN);
        let comm = v["timing"]["comm_s"].as_f64().unwrap_or(f64::NAN);
        if ranks == 1 {
            one = rate;
        }
        println!(
            "case=mpi n=100 ranks={ranks} threads=1 bond_ends_per_s={rate:.4e} speedup={:.2} setup_s={setup:.1} comm_fraction={:.4}",
            rate / one,
            comm / wall
        );
    }
    Ok(())
}
