//! Checkpoint files: a header line of JSON (peri version, deck fingerprint, ranks, step,
//! the outputs' schedules and collections) before the simulation's state, one file per
//! rank in a distributed run; refused, with the reason and nothing overwritten, when
//! written for another deck, version or rank count.

use std::path::{Path, PathBuf};

use peri_core::Simulation;
use peri_deck::CheckedDeck;

use super::error::{io, RunError};
use super::outputs::{parent, Outputs};

/// one and to carry the outputs on.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize, PartialEq)]
pub(crate) struct CheckpointHeader {
    pub peri_version: String,
    /// FNV-1a of the checked model (deck with its overrides, outputs included).
    pub deck_fingerprint: String,
    /// Ranks of the run that wrote it, and which of them this file is.
    pub ranks: usize,
    pub rank: usize,
    pub step: u64,
    /// Next due time of each time-scheduled output, in deck order.
    pub next_times: Vec<f64>,
    /// Each vtk output's collection so far.
    pub series: Vec<Vec<peri_vtk::series::Entry>>,
}

const CHECKPOINT_MAGIC: &str = "PERI-CHECKPOINT";

fn fingerprint(deck: &CheckedDeck) -> String {
    let text = format!("{:?}|{:?}|{:?}", deck.scenario, deck.run, deck.outputs);
    let mut h: u64 = 0xcbf29ce484222325;
    for b in text.bytes() {
        h ^= b as u64;
        h = h.wrapping_mul(0x100000001b3);
    }
    format!("{h:016x}")
}

pub(crate) fn write_checkpoint(
    path: &Path,
    deck: &CheckedDeck,
    sim: &Simulation,
    out: &Outputs,
) -> Result<(), RunError> {
    let state = sim.save_state().map_err(RunError::Io)?;
    let header = CheckpointHeader {
        peri_version: env!("CARGO_PKG_VERSION").to_owned(),
        deck_fingerprint: fingerprint(deck),
        ranks: sim.comm().size(),
        rank: sim.comm().rank(),
        step: sim.step_count(),
        next_times: out.next_times(),
        series: out.collections(),
    };
    let mut bytes = format!(
        "{CHECKPOINT_MAGIC}\n{}\n",
        // Strings, numbers and lists of them, no maps: serialising cannot fail.
        serde_json::to_string(&header).expect("plain data")
    )
    .into_bytes();
    bytes.extend_from_slice(&state);
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        peri_vtk::prepare_dir(dir).map_err(io)?;
    }
    peri_vtk::write_atomic(path, &bytes).map_err(io)
}

/// The checkpoint file of rank `rank` of `ranks` for the checkpoint `path`: `path` itself
/// on one process, `PATH.rRofP` in a distributed run.
pub fn rank_path(path: &Path, rank: usize, ranks: usize) -> PathBuf {
    if ranks == 1 {
        return path.to_owned();
    }
    let mut name = path.as_os_str().to_owned();
    name.push(format!(".r{rank}of{ranks}"));
    PathBuf::from(name)
}

/// The rank count of a distributed run's checkpoint files beside `base`, if there are any.
fn written_by_ranks(base: &Path) -> Option<usize> {
    let name = base.file_name()?.to_string_lossy().into_owned() + ".r0of";
    std::fs::read_dir(parent(base))
        .ok()?
        .filter_map(|e| e.ok()?.file_name().into_string().ok())
        .find_map(|f| f.strip_prefix(&name)?.parse().ok())
}

/// Reads rank `rank`'s checkpoint of `ranks` (see [`rank_path`]) for `deck`: refuses one of
/// another deck, peri version or rank count.
pub(crate) fn read_checkpoint(
    base: &Path,
    deck: &CheckedDeck,
    rank: usize,
    ranks: usize,
) -> Result<(CheckpointHeader, Vec<u8>), RunError> {
    let path = &rank_path(base, rank, ranks);
    let bad = |why: String| {
        RunError::Usage(format!(
            "--resume {}: {why}; nothing was overwritten",
            path.display()
        ))
    };
    let bytes = std::fs::read(path).map_err(|e| {
        let hint = match written_by_ranks(base) {
            Some(n) if n != ranks => format!(
                "; a run on {n} ranks wrote {}…: resume it on {n} ranks (mpirun -np {n})",
                rank_path(base, 0, n).display()
            ),
            _ if ranks > 1 && base.exists() => format!(
                "; {} is a checkpoint of a run on one process: resume it without mpirun",
                base.display()
            ),
            _ if ranks > 1 => format!(
                "; a run on {ranks} ranks writes {} to {}",
                rank_path(base, 0, ranks).display(),
                rank_path(base, ranks - 1, ranks).display()
            ),
            _ => String::new(),
        };
        bad(format!("cannot read it ({e}){hint}"))
    })?;
    let mut parts = bytes.splitn(3, |&b| b == b'\n');
    let (magic, header, state) = (parts.next(), parts.next(), parts.next());
    if magic != Some(CHECKPOINT_MAGIC.as_bytes()) {
        return Err(bad("not a peri checkpoint".into()));
    }
    let header: CheckpointHeader = header
        .and_then(|h| serde_json::from_slice(h).ok())
        .ok_or_else(|| bad("its header is damaged".into()))?;
    if header.peri_version != env!("CARGO_PKG_VERSION") {
        return Err(bad(format!(
            "written by peri {}, this is peri {}: resume it with that version",
            header.peri_version,
            env!("CARGO_PKG_VERSION")
        )));
    }
    if header.ranks != ranks || header.rank != rank {
        return Err(bad(format!(
            "written by rank {} of a run on {} ranks, this is rank {rank} of {ranks}: resume on {} ranks (mpirun -np {})",
            header.rank, header.ranks, header.ranks, header.ranks
        )));
    }
    if header.deck_fingerprint != fingerprint(deck) {
        return Err(bad(
            "written for another deck (or other --set values): resume with the deck and settings that wrote it".into(),
        ));
    }
    Ok((header, state.unwrap_or_default().to_vec()))
}
