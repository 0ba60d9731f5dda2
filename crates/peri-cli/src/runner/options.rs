//! How to run a deck: the command line's choices, and where they put the outputs and
//! checkpoints.

use std::path::{Path, PathBuf};

use peri_deck::Output;

/// How to run a deck.
#[derive(Debug, Clone, Default)]
pub struct RunOptions {
    /// Worker threads (0 = one per core).
    pub threads: usize,
    /// Print nothing but errors.
    pub quiet: bool,
    /// Also write the summary here.
    pub summary: Option<PathBuf>,
    /// Resolve the deck's relative output paths against this directory instead of the
    /// working directory.
    pub out_dir: Option<PathBuf>,
    /// Where checkpoints go; default `DECK.checkpoint` in `out_dir` (or here).
    pub checkpoint: Option<PathBuf>,
    /// Write a checkpoint every so many steps.
    pub checkpoint_every: Option<u64>,
    /// How many checkpoints to keep: the newest and the ones before it (`FILE.1`, …);
    /// 0 or 1 keeps the newest alone.
    pub keep_checkpoints: usize,
    /// Continue from this checkpoint.
    pub resume: Option<PathBuf>,
    /// Build the model even when its estimated memory exceeds what the machine has free.
    pub force: bool,
    /// Run the bond loop on this instruction set instead of the fastest found.
    pub isa: Option<peri_core::Isa>,
    /// The `--set NAME=VALUE` overrides as given, for the command that resumes the run.
    pub sets: Vec<String>,
}

/// `arg` as a POSIX shell reads it back: as it is when plain, else in single quotes.
fn quoted(arg: &str) -> String {
    let plain = !arg.is_empty()
        && arg
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || "-_./=,:+@%^".contains(c));
    if plain {
        arg.to_owned()
    } else {
        format!("'{}'", arg.replace('\'', "'\\''"))
    }
}

impl RunOptions {
    /// The command that continues the run of `deck` from `checkpoint` with the same
    /// `--set`s, outputs and options (under `mpirun -np RANKS` on several ranks).
    pub fn resume_command(&self, deck: &Path, checkpoint: &Path, ranks: usize) -> String {
        let mut a: Vec<String> = Vec::new();
        if ranks > 1 {
            a.extend(["mpirun".into(), "-np".into(), ranks.to_string()]);
        }
        a.extend(["peri".into(), "run".into(), deck.display().to_string()]);
        for s in &self.sets {
            a.extend(["--set".into(), s.clone()]);
        }
        let path = |p: &Path| p.display().to_string();
        let mut opt = |name: &str, value: Option<String>| {
            if let Some(v) = value {
                a.extend([name.to_owned(), v]);
            }
        };
        opt("--out", self.out_dir.as_deref().map(path));
        opt(
            "--threads",
            (self.threads != 0).then(|| self.threads.to_string()),
        );
        opt("--summary", self.summary.as_deref().map(path));
        opt(
            "--checkpoint-every",
            self.checkpoint_every.map(|n| n.to_string()),
        );
        opt("--checkpoint", self.checkpoint.as_deref().map(path));
        opt(
            "--keep-checkpoints",
            (self.keep_checkpoints > 1).then(|| self.keep_checkpoints.to_string()),
        );
        opt("--isa", self.isa.map(|i| i.to_string()));
        if self.quiet {
            a.push("--quiet".into());
        }
        if self.force {
            a.push("--force".into());
        }
        a.extend(["--resume".into(), checkpoint.display().to_string()]);
        a.iter().map(|x| quoted(x)).collect::<Vec<_>>().join(" ")
    }
}

/// The deck's outputs with relative paths moved under `dir`.
pub(crate) fn relocate(outputs: &[Output], dir: &Path) -> Vec<Output> {
    let at = |p: &PathBuf| dir.join(p);
    outputs
        .iter()
        .map(|o| match o {
            Output::Vtk {
                every,
                to,
                fields,
                compression,
            } => Output::Vtk {
                every: *every,
                to: at(to),
                fields: fields.clone(),
                compression: *compression,
            },
            Output::History { every, to } => Output::History {
                every: *every,
                to: at(to),
            },
            Output::Impacts { to } => Output::Impacts { to: at(to) },
            Output::Summary { to } => Output::Summary { to: at(to) },
        })
        .collect()
}
/// `DECK_STEM.checkpoint` in the output directory (or beside the deck's outputs' root).
pub(crate) fn default_checkpoint(deck: &Path, opt: &RunOptions) -> PathBuf {
    let stem = deck
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "run".into());
    let dir = opt.out_dir.clone().unwrap_or_default();
    dir.join(format!("{stem}.checkpoint"))
}
