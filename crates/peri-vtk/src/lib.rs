//! peri-vtk: output for ParaView.
//!
//! Frames are VTK XML UnstructuredGrid files (`.vtu`, one vertex cell per node), written
//! through vtkio; a [`Series`] lists them with their times in a `.pvd` collection, so
//! ParaView opens a run as one animated dataset. Every file is written under a temporary
//! name and renamed into place, so a file that exists is complete.
//!
//! Point data: `displacement` [m], `velocity` [m/s], `damage` (0..1), `material`,
//! `body`, `broken_bonds` (bond ends broken at the node). Points are the current
//! positions [m].
//!
//! (This is the first cut of the output crate; histories, the per-impact table, the run
//! summary, rigid-body surfaces and parallel encoding belong to the output issue.)

use std::fs;
use std::io::Write;
use std::path::{Path, PathBuf};

use peri_core::Simulation;
use vtkio::model::{
    Attribute, Attributes, ByteOrder, CellType, Cells, DataSet, UnstructuredGridPiece, Version,
    VertexNumbers, Vtk,
};

pub use peri_core::Observables;

/// Why output could not be written.
#[derive(Debug, thiserror::Error)]
pub enum OutputError {
    /// A directory or file could not be created or written.
    #[error("cannot write {path}: {source}; check that the directory exists and is writable")]
    Io {
        /// The path involved.
        path: PathBuf,
        /// The system's reason.
        source: std::io::Error,
    },
    /// vtkio refused the data.
    #[error("cannot write the VTK frame {path}: {message}")]
    Vtk {
        /// The frame's path.
        path: PathBuf,
        /// vtkio's message.
        message: String,
    },
}

fn io_err(path: &Path) -> impl FnOnce(std::io::Error) -> OutputError + '_ {
    move |source| OutputError::Io {
        path: path.to_owned(),
        source,
    }
}

/// A temporary sibling of `path` with the same extension (vtkio picks the format by it).
fn temporary(path: &Path) -> PathBuf {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy())
        .unwrap_or_default();
    path.with_file_name(format!(
        ".{name}.partial.{}",
        path.extension()
            .map(|e| e.to_string_lossy())
            .unwrap_or_default()
    ))
}

/// Writes the owned nodes of `sim` as one `.vtu` frame at `path`, atomically.
pub fn write_frame(path: &Path, sim: &Simulation) -> Result<(), OutputError> {
    let nodes = sim.nodes();
    let n = nodes.n_owned;
    let mut points = Vec::with_capacity(3 * n);
    let mut displacement = Vec::with_capacity(3 * n);
    let mut velocity = Vec::with_capacity(3 * n);
    for i in 0..n {
        points.extend_from_slice(&nodes.state[i][..3]);
        displacement.extend_from_slice(&nodes.displacement(i));
        velocity.extend_from_slice(&nodes.velocity[i]);
    }
    let damage: Vec<f64> = (0..n).map(|i| sim.damage(i)).collect();
    let broken: Vec<u32> = (0..n).map(|i| sim.broken_bond_ends(i)).collect();
    let material: Vec<u32> = nodes.material[..n].iter().map(|&m| m as u32).collect();
    let body: Vec<u32> = nodes.body[..n].iter().map(|&b| b as u32).collect();
    let vtk = Vtk {
        version: Version::new((1, 0)),
        title: String::new(),
        byte_order: ByteOrder::LittleEndian,
        file_path: None,
        data: DataSet::inline(UnstructuredGridPiece {
            points: points.into(),
            cells: Cells {
                cell_verts: VertexNumbers::XML {
                    connectivity: (0..n as u64).collect(),
                    offsets: (1..=n as u64).collect(),
                },
                types: vec![CellType::Vertex; n],
            },
            data: Attributes {
                point: vec![
                    Attribute::vectors("displacement").with_data(displacement),
                    Attribute::vectors("velocity").with_data(velocity),
                    Attribute::scalars("damage", 1).with_data(damage),
                    Attribute::scalars("material", 1).with_data(material),
                    Attribute::scalars("body", 1).with_data(body),
                    Attribute::scalars("broken_bonds", 1).with_data(broken),
                ],
                cell: vec![],
            },
        }),
    };
    let tmp = temporary(path);
    vtk.export(&tmp).map_err(|e| OutputError::Vtk {
        path: path.to_owned(),
        message: e.to_string(),
    })?;
    fs::rename(&tmp, path).map_err(io_err(path))
}

/// A series of frames in one directory with its `.pvd` collection.
#[derive(Debug)]
pub struct Series {
    dir: PathBuf,
    name: String,
    frames: Vec<(f64, String)>,
}

impl Series {
    /// A series `NAME_000000.vtu …` plus `NAME.pvd` in `dir`, created if missing.
    pub fn create(dir: &Path, name: &str) -> Result<Self, OutputError> {
        fs::create_dir_all(dir).map_err(io_err(dir))?;
        Ok(Self {
            dir: dir.to_owned(),
            name: name.to_owned(),
            frames: Vec::new(),
        })
    }

    /// Writes a frame of `sim` at its current time and rewrites the `.pvd` to include it.
    pub fn write(&mut self, sim: &Simulation) -> Result<PathBuf, OutputError> {
        let file = format!("{}_{:06}.vtu", self.name, self.frames.len());
        let path = self.dir.join(&file);
        write_frame(&path, sim)?;
        self.frames.push((sim.time(), file));
        self.write_pvd()?;
        Ok(path)
    }

    /// Path of the `.pvd` collection.
    pub fn pvd_path(&self) -> PathBuf {
        self.dir.join(format!("{}.pvd", self.name))
    }

    fn write_pvd(&self) -> Result<(), OutputError> {
        let path = self.pvd_path();
        let tmp = temporary(&path);
        let mut text = String::from(
            "<?xml version=\"1.0\"?>\n<VTKFile type=\"Collection\" version=\"0.1\" byte_order=\"LittleEndian\">\n  <Collection>\n",
        );
        for (t, file) in &self.frames {
            text.push_str(&format!(
                "    <DataSet timestep=\"{t:.9e}\" group=\"\" part=\"0\" file=\"{file}\"/>\n"
            ));
        }
        text.push_str("  </Collection>\n</VTKFile>\n");
        let mut f = fs::File::create(&tmp).map_err(io_err(&tmp))?;
        f.write_all(text.as_bytes()).map_err(io_err(&tmp))?;
        f.sync_all().map_err(io_err(&tmp))?;
        fs::rename(&tmp, &path).map_err(io_err(&path))
    }
}
