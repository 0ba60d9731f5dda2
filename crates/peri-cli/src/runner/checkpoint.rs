//! Checkpoint files: a header line of JSON (peri version, deck fingerprint, ranks, step,
//! the outputs' schedules and collections) and a line with its CRC-32 before the
//! simulation's state (whose sections carry their own), one file per rank in a
//! distributed run; refused, with the reason and nothing overwritten, when damaged or
//! written for another deck, version or rank count. Written atomically (a temporary
//! name, fsync, rename); with `--keep-checkpoints N` the N − 1 before it stay beside it
//! as `FILE.1` (the last but one), `FILE.2`, ….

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

/// Writes this rank's next checkpoint for `path` complete to disk as `PATH.new` (see
/// the module); [`commit_checkpoint`] puts it in place once every rank has done so.
pub(crate) fn stage_checkpoint(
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
    // Strings, numbers and lists of them, no maps: serialising cannot fail.
    let json = serde_json::to_string(&header).expect("plain data");
    let crc = crc32fast::hash(json.as_bytes());
    let mut bytes = format!("{CHECKPOINT_MAGIC}\n{json}\n{crc:08x}\n").into_bytes();
    bytes.extend_from_slice(&state);
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        peri_vtk::prepare_dir(dir).map_err(io)?;
    }
    peri_vtk::write_atomic(&numbered(path, "new"), &bytes).map_err(io)
}

/// Puts the staged `PATH.new` in place as `path`, the `keep − 1` before it moved down to
/// `PATH.1`, `PATH.2`, … (the oldest dropped). A run killed between the two steps leaves
/// a complete `PATH.new`, which a resume finds.
pub(crate) fn commit_checkpoint(path: &Path, keep: usize) -> Result<(), RunError> {
    let moved = |from: &Path, to: &Path| match std::fs::rename(from, to) {
        Err(e) if e.kind() != std::io::ErrorKind::NotFound => Err(RunError::Io(format!(
            "cannot move checkpoint {} to {}: {e}",
            from.display(),
            to.display()
        ))),
        _ => Ok(()),
    };
    if keep > 1 {
        for k in (1..keep - 1).rev() {
            moved(
                &numbered(path, &k.to_string()),
                &numbered(path, &(k + 1).to_string()),
            )?;
        }
        moved(path, &numbered(path, "1"))?;
    }
    moved(&numbered(path, "new"), path)
}

/// `path` with `.suffix` added to its name.
fn numbered(path: &Path, suffix: &str) -> PathBuf {
    let mut name = path.as_os_str().to_owned();
    name.push(format!(".{suffix}"));
    PathBuf::from(name)
}

/// A checkpoint file taken apart: its header, checked against its CRC-32, and its
/// state's bytes (not yet checked: [`Simulation::inspect_state`] and
/// [`Simulation::restore_state`] do that).
fn split(bytes: &[u8]) -> Result<(CheckpointHeader, &[u8]), String> {
    let mut parts = bytes.splitn(4, |&b| b == b'\n');
    let (magic, header, crc) = (parts.next(), parts.next(), parts.next());
    if magic != Some(CHECKPOINT_MAGIC.as_bytes()) {
        return Err("not a peri checkpoint".into());
    }
    let (header, crc) = header.zip(crc).ok_or("it ends in its header: truncated")?;
    let stored = std::str::from_utf8(crc)
        .ok()
        .and_then(|c| u32::from_str_radix(c, 16).ok());
    if stored != Some(crc32fast::hash(header)) {
        return Err("its header is damaged (its CRC-32 does not match)".into());
    }
    let header = serde_json::from_slice(header)
        .map_err(|e| format!("its header is not one this peri reads ({e})"))?;
    Ok((header, parts.next().unwrap_or_default()))
}

/// `peri inspect`: what the checkpoint `path` holds, after checking every checksum in it.
pub fn inspect(path: &Path) -> Result<String, RunError> {
    let bad = |why: String| RunError::Usage(format!("{}: {why}", path.display()));
    let bytes = std::fs::read(path).map_err(|e| bad(format!("cannot read it ({e})")))?;
    describe_checkpoint(&bytes)
        .map(|text| format!("{}: {text}", path.display()))
        .map_err(bad)
}

/// What the bytes of a checkpoint file hold, after checking every checksum in them (as
/// `peri inspect` prints it, without the file's name); the error says what is wrong.
pub fn describe_checkpoint(bytes: &[u8]) -> Result<String, String> {
    let (h, state) = split(bytes)?;
    let info = Simulation::inspect_state(state)?;
    let mut text = format!(
        "a checkpoint of peri {}, every checksum good\n  deck fingerprint {}\n  rank {} of {}\n  step {}, time {:.6e} s, next time step {:.6e} s\n  {} bytes of state in {} sections:\n",
        h.peri_version,
        h.deck_fingerprint,
        h.rank,
        h.ranks,
        info.step,
        info.time,
        info.dt,
        state.len(),
        info.sections.len()
    );
    for s in &info.sections {
        text += &format!("    {:<16} {:>12} bytes\n", s.name, s.bytes);
    }
    if info.step != h.step {
        return Err(format!(
            "its header says step {} and its state step {}: it was put together from two files",
            h.step, info.step
        ));
    }
    if h.peri_version != env!("CARGO_PKG_VERSION") {
        text += &format!(
            "  (this is peri {}: resume it with peri {})\n",
            env!("CARGO_PKG_VERSION"),
            h.peri_version
        );
    }
    Ok(text)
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

/// A checkpoint file of this rank that passed every check, for the step it holds.
pub(crate) struct Candidate {
    path: PathBuf,
    header: CheckpointHeader,
    state: Vec<u8>,
}

/// This rank's checkpoints for `--resume base`: the file itself, checked through and
/// refused with the reason when damaged or foreign (nothing overwritten), then any
/// complete `FILE.new` a run killed while committing one left (newer), and the older
/// ones kept beside it (`FILE.1`, …), each used only if it passes every check. A missing
/// file is no error when a `FILE.new` stands in for it.
pub(crate) fn find_checkpoints(
    base: &Path,
    deck: &CheckedDeck,
    rank: usize,
    ranks: usize,
) -> Result<Vec<Candidate>, RunError> {
    let path = rank_path(base, rank, ranks);
    let one = |p: &Path| -> Option<Candidate> {
        let bytes = std::fs::read(p).ok()?;
        let (header, state) = check_file(&bytes, deck, rank, ranks).ok()?;
        Some(Candidate {
            path: p.to_owned(),
            header,
            state: state.to_vec(),
        })
    };
    let fresh = one(&numbered(&path, "new"));
    let mut found: Vec<Candidate> = Vec::new();
    match (read_checkpoint(base, deck, rank, ranks), fresh) {
        (Ok((header, state)), fresh) => {
            found.extend(fresh);
            found.push(Candidate {
                path: path.clone(),
                header,
                state,
            });
        }
        (Err(_), Some(fresh)) if !path.exists() => found.push(fresh),
        (Err(e), _) => return Err(e),
    }
    found.extend(
        (1..)
            .map(|k| numbered(&path, &k.to_string()))
            .take_while(|p| p.exists())
            .filter_map(|p| one(&p)),
    );
    Ok(found)
}

/// The checkpoint every rank resumes from: the latest step all ranks have one of (a rank
/// killed while they were written leaves them at different steps), with a note when that
/// is not the file named. Collective; every rank gets the same answer.
pub(crate) fn choose_checkpoint(
    found: Vec<Candidate>,
    comm: &dyn peri_core::comm::Comm,
) -> Result<(CheckpointHeader, Vec<u8>, Option<String>), RunError> {
    let steps: Vec<u8> = found
        .iter()
        .flat_map(|c| c.header.step.to_le_bytes())
        .collect();
    let all: Vec<Vec<u64>> = comm
        .all_to_all(vec![steps; comm.size()])
        .iter()
        .map(|b| {
            b.chunks_exact(8)
                .map(|w| u64::from_le_bytes(w.try_into().expect("8 bytes")))
                .collect()
        })
        .collect();
    let common = all[0]
        .iter()
        .copied()
        .filter(|s| all.iter().all(|r| r.contains(s)))
        .max();
    let Some(step) = common else {
        let listed: Vec<String> = all
            .iter()
            .enumerate()
            .map(|(r, s)| {
                format!(
                    "rank {r} has step{} {s:?}",
                    if s.len() == 1 { "" } else { "s" }
                )
            })
            .collect();
        return Err(RunError::Usage(format!(
            "--resume: the ranks' checkpoints hold no step in common ({}): a rank stopped while they were written; with --keep-checkpoints 2 or more an older common one is kept. Nothing was overwritten",
            listed.join(", ")
        )));
    };
    let latest = all
        .iter()
        .map(|s| s.iter().copied().max().unwrap_or(0))
        .max()
        .unwrap_or(0);
    let c = found
        .into_iter()
        .find(|c| c.header.step == step)
        .expect("the common step is one of this rank's");
    let note = (c.path.extension().is_some_and(|e| e == "new") || step < latest).then(|| {
        format!(
            "note: resuming from step {step} ({} on this rank): {}",
            c.path.display(),
            if step < latest {
                "the newest checkpoint is not complete on every rank (one was stopped while they were written)"
            } else {
                "a run stopped while putting its newest checkpoint in place left it complete"
            }
        )
    });
    Ok((c.header, c.state, note))
}

/// A checkpoint file's bytes checked through: header, every checksum, version, rank and
/// deck; its header and state, or why not.
fn check_file<'b>(
    bytes: &'b [u8],
    deck: &CheckedDeck,
    rank: usize,
    ranks: usize,
) -> Result<(CheckpointHeader, &'b [u8]), String> {
    let (header, state) = split(bytes)?;
    Simulation::inspect_state(state)?;
    check_origin(&header, deck, rank, ranks)?;
    Ok((header, state))
}

/// Whether a checkpoint's header says it is this peri's, this rank's and this deck's.
fn check_origin(
    header: &CheckpointHeader,
    deck: &CheckedDeck,
    rank: usize,
    ranks: usize,
) -> Result<(), String> {
    if header.peri_version != env!("CARGO_PKG_VERSION") {
        return Err(format!(
            "written by peri {}, this is peri {}: resume it with that version",
            header.peri_version,
            env!("CARGO_PKG_VERSION")
        ));
    }
    if header.ranks != ranks || header.rank != rank {
        return Err(format!(
            "written by rank {} of a run on {} ranks, this is rank {rank} of {ranks}: resume on {} ranks (mpirun -np {})",
            header.rank, header.ranks, header.ranks, header.ranks
        ));
    }
    if header.deck_fingerprint != fingerprint(deck) {
        return Err(
            "written for another deck (or other --set values): resume with the deck and settings that wrote it".into(),
        );
    }
    Ok(())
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
    // Every checksum before the model is built (which may take long).
    let older = numbered(path, "1");
    let damaged = |why: String| match older.exists() {
        true => bad(format!(
            "{why}; the one before it is {}: resume from that",
            older.display()
        )),
        false => bad(why),
    };
    let (header, state) = split(&bytes).map_err(damaged)?;
    Simulation::inspect_state(state).map_err(damaged)?;
    check_origin(&header, deck, rank, ranks).map_err(bad)?;
    Ok((header, state.to_vec()))
}
