//! `cargo xtask bench`: peri's benchmarks, one `key=value` line per case.
//!
//! Runs the PMB bench of peri-core, the deck parse-and-check bench of peri-deck and the
//! frame output bench of peri-vtk (`case=vtk`), the plugin-path bench of peri-deck
//! (`material=plugin-pmb` beside the built-in PMB), then,
//! where gcc is found, the plain C loop of the same arithmetic from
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
    run_in_root(cargo().args(["bench", "-p", "peri-deck", "--bench", "plugin"]))?;
    let root = Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("workspace root");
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
