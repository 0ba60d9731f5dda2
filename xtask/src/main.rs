//! `cargo xtask …`: peri's repository automation.
//!
//! - `cargo xtask ci`: formatting, lints and the whole test suite, as CI runs them.
//! - `cargo xtask bench [--only CASE,…] [ARGS…]`: the benchmarks (PMB stepping, deck parse and check), with
//!   the plain C reference loop beside them (ARGS go to the PMB bench, e.g. `n=31 threads=1`).
//! - `cargo xtask decks [--full] [--only NAME,…] [--threads N]`: every deck in `decks/`
//!   run (coarse, or as written with `--full`) and measured against the seed paper; the
//!   report goes to `out/validation/{coarse,full}/report.md`.
//! - `cargo xtask lammps [--only NAME,…]`: the LAMMPS cross-check cases of `tests/lammps/`
//!   run in LAMMPS (`lmp`), their reference files rewritten.
//! - `cargo xtask fuzz [--minutes N | --seconds N] [--only TARGET,…] [--merge]`: the
//!   coverage-guided fuzz targets of `fuzz/` (deck, nodes, checkpoint, descriptor), each
//!   for the time given, from its corpus in `fuzz/corpus/`.
//! - `cargo xtask geometry`: the surfaces and meshes the decks and tests read, written
//!   again (the meshes by Gmsh, where it is installed).

mod bench;
mod ci;
mod decks;
mod fuzz;
mod geometry;
mod lammps;

use std::process::{Command, ExitCode};

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let result = match args.first().map(String::as_str) {
        Some("ci") => ci::run(),
        Some("bench") => bench::run(&args[1..]),
        Some("decks") => decks::run(&args[1..]),
        Some("lammps") => lammps::run(&args[1..]),
        Some("fuzz") => fuzz::run(&args[1..]),
        Some("geometry") => geometry::run(),
        _ => {
            eprintln!("usage: cargo xtask <ci | bench [n=31,100] [threads=1,2] | decks [--full] [--only NAME,…] [--threads N] | lammps [--only NAME,…] | fuzz [--minutes N] [--only TARGET,…] [--merge] | geometry>");
            return ExitCode::from(2);
        }
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("xtask: {e}");
            ExitCode::FAILURE
        }
    }
}

/// The workspace root.
pub(crate) use peri_tests::workspace as root;

/// Runs a command from the workspace root, failing with its command line.
pub(crate) fn run_in_root(cmd: &mut Command) -> Result<(), String> {
    let status = cmd
        .current_dir(root())
        .status()
        .map_err(|e| format!("could not start {cmd:?}: {e}"))?;
    if status.success() {
        Ok(())
    } else {
        Err(format!("{cmd:?} failed ({status})"))
    }
}

/// `cargo` as invoked for this xtask.
pub(crate) fn cargo() -> Command {
    Command::new(std::env::var("CARGO").unwrap_or_else(|_| "cargo".into()))
}
