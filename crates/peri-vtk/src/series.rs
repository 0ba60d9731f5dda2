//! A series of frames in one directory with its `.pvd` collection, written by a thread of
//! its own: the run captures a [`Frame`] (a copy of the arrays, taken in parallel) and
//! goes on stepping while the writer encodes, compresses and writes it. At most one
//! frame waits in the queue, so memory stays bounded and a slow disk slows the run
//! rather than filling memory.
//!
//! Files: `NAME_000000.vtu …` (nodes), `NAME_rigid_000000.vtu …` (rigid bodies, when
//! there are any) and `NAME.pvd`, rewritten atomically after each frame is complete, so
//! the collection only ever lists finished frames.
//!
//! In a distributed run every rank has a series of its own piece, `NAME_000000_p3.vtu`
//! for rank 3, and rank 0 also writes `NAME_000000.pvtu`, which gathers the pieces, the
//! rigid bodies and the `.pvd`, which lists the `.pvtu` files: ParaView opens the run as
//! one dataset. Rank 0 writes a frame's `.pvtu` and lists it once every piece is on disk
//! (pieces are written atomically, so one that exists is complete); this assumes the
//! ranks share the output directory, as ParaView needs anyway, and gives up waiting after
//! [`PIECE_WAIT`].

use std::path::{Path, PathBuf};
use std::sync::mpsc::{sync_channel, Receiver, SyncSender};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use vtkio::model::Vtk;

use crate::frame::{write_pvtu, write_vtk, Compression, Frame};
use crate::{prepare_dir, write_atomic, OutputError};

/// One frame to write, with the collection as it will be once the frame is on disk.
struct Job {
    index: usize,
    nodes: Frame,
    rigid: Option<Vtk>,
    entries: Vec<Entry>,
}

/// What the writer thread is sent: a frame to write, or a request to say when every
/// frame before it is on disk.
enum Message {
    Frame(Box<Job>),
    Flush(SyncSender<()>),
}

/// A dataset of the collection: time [s], part (0 nodes, 1 rigid bodies), file name.
pub type Entry = (f64, u32, String);

/// An open series; call [`Series::finish`] at the end to wait for the last frame.
#[derive(Debug)]
pub struct Series {
    dir: PathBuf,
    name: String,
    queue: Option<SyncSender<Message>>,
    writer: Option<JoinHandle<Result<(), OutputError>>>,
    submitted: usize,
    entries: Vec<Entry>,
    /// This rank and the ranks of the run (0 of 1 on one process).
    piece: (usize, usize),
}

impl Series {
    /// A series `NAME_*.vtu` plus `NAME.pvd` in `dir` (created if missing, and checked to be
    /// writable now), compressed with `compression`.
    pub fn create(dir: &Path, name: &str, compression: Compression) -> Result<Self, OutputError> {
        Self::resume(dir, name, compression, Vec::new())
    }

    /// A series that goes on from `entries` (what [`Series::entries`] said of an earlier
    /// run), numbering its frames after them.
    pub fn resume(
        dir: &Path,
        name: &str,
        compression: Compression,
        entries: Vec<Entry>,
    ) -> Result<Self, OutputError> {
        Self::piece(dir, name, compression, entries, 0, 1)
    }

    /// As [`Series::resume`], for rank `rank` of a run over `ranks` ranks, which writes
    /// its own piece of every frame (and rank 0 the `.pvtu`, rigid bodies and `.pvd`).
    pub fn piece(
        dir: &Path,
        name: &str,
        compression: Compression,
        entries: Vec<Entry>,
        rank: usize,
        ranks: usize,
    ) -> Result<Self, OutputError> {
        prepare_dir(dir)?;
        let (tx, rx) = sync_channel::<Message>(1);
        let (d, n) = (dir.to_owned(), name.to_owned());
        let piece = (rank, ranks.max(1));
        let writer = std::thread::Builder::new()
            .name(format!("peri-vtk {name}"))
            .spawn(move || write_loop(&d, &n, compression, piece, rx))
            .map_err(crate::io_err(dir))?;
        Ok(Self {
            dir: dir.to_owned(),
            name: name.to_owned(),
            queue: Some(tx),
            writer: Some(writer),
            submitted: entries.iter().filter(|e| e.1 == 0).count(),
            entries,
            piece,
        })
    }

    /// Queues a frame (and the rigid bodies' surfaces, if any) for writing; waits only if
    /// the writer is still busy with the frame before the last. An error of an earlier
    /// frame is returned here.
    pub fn submit(&mut self, nodes: Frame, rigid: Option<Vtk>) -> Result<(), OutputError> {
        let (time, index) = (nodes.time, self.submitted);
        let mut entries = self.entries.clone();
        entries.push((time, 0, dataset_file(&self.name, index, self.piece.1)));
        if rigid.is_some() {
            entries.push((time, 1, frame_file(&self.name, index, true)));
        }
        let job = Job {
            index,
            nodes,
            rigid,
            entries: entries.clone(),
        };
        let sent = match &self.queue {
            Some(q) => q.send(Message::Frame(Box::new(job))).is_ok(),
            None => false,
        };
        if !sent {
            // The writer has stopped: it failed. Say why.
            return Err(self.stop().err().unwrap_or(OutputError::WriterGone {
                dir: self.dir.clone(),
            }));
        }
        self.submitted += 1;
        self.entries = entries;
        Ok(())
    }

    /// The collection's datasets so far (written or queued).
    pub fn entries(&self) -> &[Entry] {
        &self.entries
    }

    /// Waits until every frame queued so far is on disk, the collection listing them
    /// included (before a checkpoint, which lists them); an error of the writer is
    /// returned here.
    pub fn flush(&mut self) -> Result<(), OutputError> {
        let (ack, done) = sync_channel(1);
        let sent = self
            .queue
            .as_ref()
            .is_some_and(|q| q.send(Message::Flush(ack)).is_ok());
        if sent && done.recv().is_ok() {
            return Ok(());
        }
        Err(self.stop().err().unwrap_or(OutputError::WriterGone {
            dir: self.dir.clone(),
        }))
    }

    /// Waits until every queued frame is on disk; returns the first error, if any.
    pub fn finish(mut self) -> Result<(), OutputError> {
        self.stop()
    }

    fn stop(&mut self) -> Result<(), OutputError> {
        self.queue = None;
        match self.writer.take() {
            Some(w) => w.join().unwrap_or_else(|_| {
                Err(OutputError::WriterGone {
                    dir: self.dir.clone(),
                })
            }),
            None => Ok(()),
        }
    }

    /// Frames queued so far.
    pub fn frames(&self) -> usize {
        self.submitted
    }

    /// Path of the `.pvd` collection.
    pub fn pvd_path(&self) -> PathBuf {
        pvd_path(&self.dir, &self.name)
    }
}

impl Drop for Series {
    fn drop(&mut self) {
        // Finish what was queued even when the run ends by an error elsewhere.
        let _ = self.stop();
    }
}

fn pvd_path(dir: &Path, name: &str) -> PathBuf {
    dir.join(format!("{name}.pvd"))
}

fn frame_file(name: &str, index: usize, rigid: bool) -> String {
    if rigid {
        format!("{name}_rigid_{index:06}.vtu")
    } else {
        format!("{name}_{index:06}.vtu")
    }
}

/// The file the collection lists for frame `index`'s nodes.
fn dataset_file(name: &str, index: usize, ranks: usize) -> String {
    if ranks > 1 {
        format!("{name}_{index:06}.pvtu")
    } else {
        frame_file(name, index, false)
    }
}

/// Rank `rank`'s piece of frame `index`.
fn piece_file(name: &str, index: usize, rank: usize) -> String {
    format!("{name}_{index:06}_p{rank}.vtu")
}

/// How long rank 0 waits for the other ranks' pieces of a frame before it lists the frame
/// anyway.
pub const PIECE_WAIT: Duration = Duration::from_secs(300);

/// Waits until every file of `files` in `dir` exists, or [`PIECE_WAIT`] has passed.
fn wait_for(dir: &Path, files: &[String]) {
    let t0 = Instant::now();
    while !files.iter().all(|f| dir.join(f).exists()) && t0.elapsed() < PIECE_WAIT {
        std::thread::sleep(Duration::from_millis(10));
    }
}

fn write_loop(
    dir: &Path,
    name: &str,
    compression: Compression,
    (rank, ranks): (usize, usize),
    messages: Receiver<Message>,
) -> Result<(), OutputError> {
    for m in messages {
        let job = match m {
            Message::Frame(job) => *job,
            Message::Flush(ack) => {
                let _ = ack.send(());
                continue;
            }
        };
        if ranks > 1 {
            let arrays = job.nodes.arrays();
            let file = piece_file(name, job.index, rank);
            write_vtk(&dir.join(&file), job.nodes.into_vtk(), compression)?;
            if rank != 0 {
                continue;
            }
            let pieces: Vec<String> = (0..ranks).map(|r| piece_file(name, job.index, r)).collect();
            wait_for(dir, &pieces);
            let pvtu = dataset_file(name, job.index, ranks);
            write_pvtu(&dir.join(pvtu), &pieces, &arrays)?;
        } else {
            let file = frame_file(name, job.index, false);
            write_vtk(&dir.join(&file), job.nodes.into_vtk(), compression)?;
        }
        if let Some(rigid) = job.rigid {
            let file = frame_file(name, job.index, true);
            write_vtk(&dir.join(&file), rigid, compression)?;
        }
        write_pvd(&pvd_path(dir, name), &job.entries)?;
    }
    Ok(())
}

/// The collection: each dataset with its time and part (0 nodes, 1 rigid bodies).
fn write_pvd(path: &Path, entries: &[(f64, u32, String)]) -> Result<(), OutputError> {
    let mut text = String::from(
        "<?xml version=\"1.0\"?>\n<VTKFile type=\"Collection\" version=\"0.1\" byte_order=\"LittleEndian\">\n  <Collection>\n",
    );
    for (t, part, file) in entries {
        text.push_str(&format!(
            "    <DataSet timestep=\"{t:.9e}\" group=\"\" part=\"{part}\" file=\"{file}\"/>\n"
        ));
    }
    text.push_str("  </Collection>\n</VTKFile>\n");
    write_atomic(path, text.as_bytes())
}
