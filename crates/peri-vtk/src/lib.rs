//! peri-vtk: what a run leaves behind.
//!
//! - [`frame`]: VTK XML UnstructuredGrid frames (`.vtu`, one vertex cell per node),
//!   binary (base64) and compressed (LZ4 or zlib) through vtkio, with the point fields of
//!   [`Field`]; [`rigid`]: the rigid bodies as triangulated surfaces in their own `.vtu`.
//! - [`series`]: a `.pvd` collection of frames with their times, written off the stepping
//!   thread, so ParaView opens a run as one animated dataset (nodes as part 0, rigid
//!   bodies as part 1).
//! - [`history`]: the CSV history of global observables and rigid-body states, and the
//!   per-impact table; [`plot`]: SVG plots of both; [`summary`]: the run summary in JSON.
//! - [`read`]: a frame read back (points and fields), for post-processing.
//!
//! Every file is written under a temporary name in its directory and renamed into place,
//! so a file that exists is complete, and a run that dies leaves every earlier file valid.

pub mod frame;
pub mod history;
pub mod plot;
pub mod read;
pub mod rigid;
pub mod series;
pub mod summary;

use std::fs;
use std::io::Write;
use std::path::{Path, PathBuf};

pub use frame::{Compression, Field, Frame};
pub use series::Series;
pub use summary::Summary;
/// The VTK library in use, so readers of our files need not pin its version twice.
pub use vtkio;

/// Why output could not be written.
#[derive(Debug, thiserror::Error)]
pub enum OutputError {
    /// A directory or file could not be created or written.
    #[error("cannot write {path}: {source}; check that the directory exists, is writable and the disk is not full")]
    Io {
        /// The path involved.
        path: PathBuf,
        /// The system's reason.
        source: std::io::Error,
    },
    /// vtkio refused the data.
    #[error("cannot encode the VTK file {path}: {message}")]
    Vtk {
        /// The file's path.
        path: PathBuf,
        /// vtkio's message.
        message: String,
    },
    /// A plot could not be drawn.
    #[error("cannot draw the plot {path}: {message}")]
    Plot {
        /// The plot's path.
        path: PathBuf,
        /// The plotting library's message.
        message: String,
    },
    /// The frame writer thread stopped without saying why.
    #[error(
        "the frame writer for {dir} stopped unexpectedly; earlier frames and the .pvd are intact"
    )]
    WriterGone {
        /// The series' directory.
        dir: PathBuf,
    },
}

pub(crate) fn io_err(path: &Path) -> impl FnOnce(std::io::Error) -> OutputError + '_ {
    move |source| OutputError::Io {
        path: path.to_owned(),
        source,
    }
}

/// A hidden temporary sibling of `path`.
pub(crate) fn temporary(path: &Path) -> PathBuf {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy())
        .unwrap_or_default();
    path.with_file_name(format!(".{name}.partial"))
}

/// Writes `bytes` to `path` atomically: a temporary file in the same directory, flushed
/// to disk, then renamed over `path`. On failure the temporary is removed and `path` is
/// left as it was.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), OutputError> {
    let tmp = temporary(path);
    let result = (|| {
        let mut f = fs::File::create(&tmp).map_err(io_err(&tmp))?;
        f.write_all(bytes).map_err(io_err(&tmp))?;
        f.sync_all().map_err(io_err(&tmp))?;
        fs::rename(&tmp, path).map_err(io_err(path))?;
        // The rename itself on disk too (best effort: not every system syncs folders).
        let dir = path.parent().filter(|d| !d.as_os_str().is_empty());
        if let Ok(d) = fs::File::open(dir.unwrap_or(Path::new("."))) {
            let _ = d.sync_all();
        }
        Ok(())
    })();
    if result.is_err() {
        let _ = fs::remove_file(&tmp);
    }
    result
}

/// Creates `dir` and checks that a file can be written in it, so that a run refuses to
/// start rather than fail at its first output.
pub fn prepare_dir(dir: &Path) -> Result<(), OutputError> {
    let dir = if dir.as_os_str().is_empty() {
        Path::new(".")
    } else {
        dir
    };
    fs::create_dir_all(dir).map_err(io_err(dir))?;
    // An unnamed file where the system has them: a process killed meanwhile leaves
    // nothing behind (a named probe would stay).
    #[cfg(target_os = "linux")]
    {
        use std::os::unix::fs::OpenOptionsExt;
        let unnamed = fs::OpenOptions::new()
            .write(true)
            .custom_flags(libc::O_TMPFILE)
            .open(dir);
        match unnamed {
            Ok(_) => return Ok(()),
            // Refused for want of rights: the directory is not writable.
            Err(e) if e.kind() == std::io::ErrorKind::PermissionDenied => {
                return Err(io_err(dir)(e))
            }
            // A file system without unnamed files: the named probe below.
            Err(_) => {}
        }
    }
    // One probe per process: the ranks of a distributed run prepare the same directory.
    let probe = dir.join(format!(".peri-write-test-{}", std::process::id()));
    fs::write(&probe, b"").map_err(io_err(dir))?;
    fs::remove_file(&probe).map_err(io_err(dir))
}
