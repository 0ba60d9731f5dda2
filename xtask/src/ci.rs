//! `cargo xtask ci`: the checks a change must pass to land.

use crate::{cargo, run_in_root};

/// Formatting, clippy with warnings denied, then every test (the test profile is optimised).
pub fn run() -> Result<(), String> {
    run_in_root(cargo().args(["fmt", "--all", "--", "--check"]))?;
    run_in_root(cargo().args([
        "clippy",
        "--workspace",
        "--all-targets",
        "--",
        "-D",
        "warnings",
    ]))?;
    run_in_root(cargo().args(["test", "--workspace"]))
}
