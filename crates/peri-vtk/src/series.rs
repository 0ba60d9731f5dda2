//! A series of frames in one directory with its `.pvd` collection, written by a thread of
//! its own: the run captures a [`Frame`] (a copy of the arrays, taken in parallel) and
//! goes on stepping while the writer encodes, compresses and writes it. At most one
//! frame waits in the queue, so memory stays bounded and a slow disk slows the run
//! rather than filling memory.
//!
//! Files: `NAME_000000.vtu …` (nodes), `NAME_rigid_000000.vtu …` (rigid bodies, when
//! there are any) and `NAME.pvd`, rewritten atomically after each frame is complete, so
//! the collection only ever lists finished frames.

use std::path::{Path, PathBuf};
use std::sync::mpsc::{sync_channel, Receiver, SyncSender};
use std::thread::JoinHandle;

use vtkio::model::Vtk;

use crate::frame::{write_vtk, Compression, Frame};
use crate::{prepare_dir, write_atomic, OutputError};

/// One frame to write, with the collection as it will be once the frame is on disk.
struct Job {
    index: usize,
    nodes: Frame,
    rigid: Option<Vtk>,
    entries: Vec<Entry>,
}

/// A dataset of the collection: time [s], part (0 nodes, 1 rigid bodies), file name.
pub type Entry = (f64, u32, String);

/// An open series; call [`Series::finish`] at the end to wait for the last frame.
#[derive(Debug)]
pub struct Series {
    dir: PathBuf,
    name: String,
    queue: Option<SyncSender<Job>>,
    writer: Option<JoinHandle<Result<(), OutputError>>>,
    submitted: usize,
    entries: Vec<Entry>,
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
        prepare_dir(dir)?;
        let (tx, rx) = sync_channel::<Job>(1);
        let (d, n) = (dir.to_owned(), name.to_owned());
        let writer = std::thread::Builder::new()
            .name(format!("peri-vtk {name}"))
            .spawn(move || write_loop(&d, &n, compression, rx))
            .map_err(crate::io_err(dir))?;
        Ok(Self {
            dir: dir.to_owned(),
            name: name.to_owned(),
            queue: Some(tx),
            writer: Some(writer),
            submitted: entries.iter().filter(|e| e.1 == 0).count(),
            entries,
        })
    }

    /// Queues a frame (and the rigid bodies' surfaces, if any) for writing; waits only if
    /// the writer is still busy with the frame before the last. An error of an earlier
    /// frame is returned here.
    pub fn submit(&mut self, nodes: Frame, rigid: Option<Vtk>) -> Result<(), OutputError> {
        let (time, index) = (nodes.time, self.submitted);
        let mut entries = self.entries.clone();
        entries.push((time, 0, frame_file(&self.name, index, false)));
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
            Some(q) => q.send(job).is_ok(),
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

fn write_loop(
    dir: &Path,
    name: &str,
    compression: Compression,
    jobs: Receiver<Job>,
) -> Result<(), OutputError> {
    for job in jobs {
        let file = frame_file(name, job.index, false);
        write_vtk(&dir.join(&file), job.nodes.into_vtk(), compression)?;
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
