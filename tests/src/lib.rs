//! End-to-end tests of peri live in `tests/`; this library holds what they share with the
//! repository's tooling (`cargo xtask decks`): the workspace's plugin crates and the coarse
//! settings at which every deck in `decks/` runs.

use std::path::{Path, PathBuf};

/// The workspace's plugin crates, as `cargo build -p` names them.
pub const PLUGIN_CRATES: [&str; 4] = ["peri-microplastic", "peri-fatigue", "peri-pmb", "peri-lps"];

/// The workspace root.
pub fn workspace() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("peri-tests lives one level below the workspace root")
        .to_owned()
}

/// One line of `decks/coarse.list`: a deck of `decks/` and its `--set NAME=VALUE` words.
#[derive(Debug, Clone, PartialEq)]
pub struct CoarseDeck {
    /// The deck's file name, e.g. `charpy.peri`.
    pub file: String,
    /// Its overrides, each `NAME=VALUE`.
    pub sets: Vec<String>,
}

/// `decks/coarse.list`: every deck's coarse settings (comments and blank lines skipped).
pub fn coarse_list() -> Result<Vec<CoarseDeck>, String> {
    let path = workspace().join("decks/coarse.list");
    let text = std::fs::read_to_string(&path)
        .map_err(|e| format!("cannot read {}: {e}", path.display()))?;
    Ok(text
        .lines()
        .map(str::trim)
        .filter(|l| !l.is_empty() && !l.starts_with('#'))
        .map(|l| {
            let mut w = l.split_whitespace().map(str::to_owned);
            CoarseDeck {
                file: w.next().unwrap_or_default(),
                sets: w.collect(),
            }
        })
        .collect())
}
pub mod geometry;
pub mod lammps;
