//! One frame of the nodes: captured from the simulation (cheap, in parallel), encoded
//! and written later (see [`crate::series`]).
//!
//! Points are the current positions [m] in Float64; point fields are Float32 (ParaView
//! needs no more, and it halves the files), UInt32 for indices and counts, UInt64 for node
//! numbers:
//!
//! | field | meaning |
//! | --- | --- |
//! | `displacement` | u = y − x [m] |
//! | `velocity` | [m/s] |
//! | `damage` | φ of seed eq. 13 (0..1) |
//! | `material`, `body` | indices in the deck's order |
//! | `broken_bonds` | broken bond ends at the node |
//! | `stress` | bond-based stress σ = ½ Σ f ⊗ ξ V [Pa], 3 × 3 (seed eq. 6 for a homogeneous deformation; see `Simulation::stress`) |
//! | `von_mises` | √(3/2 s:s) of the symmetric part of `stress`, s its deviator [Pa] |
//! | `node_id` | the node's global number: the same for any rank count, to select or match nodes |
//!
//! A distributed run writes one piece per rank ([`Frame::capture`] takes the rank's own
//! nodes, in ascending `node_id`) and a `.pvtu` that gathers them ([`write_pvtu`]).

use std::path::Path;

use peri_core::Simulation;
use rayon::prelude::*;
use vtkio::model::{
    Attribute, Attributes, ByteOrder, CellType, Cells, DataSet, UnstructuredGridPiece, Version,
    VertexNumbers, Vtk,
};
use vtkio::xml::Compressor;

use crate::{write_atomic, OutputError};

/// A point field a frame may carry: the core's per-node fields, named as the files name them.
pub use peri_core::Field;

/// How frame data are compressed (all are binary, base64 in the XML).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Compression {
    /// Plain binary.
    None,
    /// LZ4: fast, about 2× smaller on typical frames. The default.
    #[default]
    Lz4,
    /// zlib (level 1): smaller, slower.
    Zlib,
}

/// The data of one field.
#[derive(Debug, Clone, PartialEq)]
pub enum Values {
    /// Float32 with this many components per point.
    F32(Vec<f32>, u32),
    /// UInt32, one per point.
    U32(Vec<u32>),
    /// UInt64, one per point.
    U64(Vec<u64>),
}

impl Values {
    fn bytes(&self) -> usize {
        match self {
            Values::F32(v, _) => 4 * v.len(),
            Values::U32(v) => 4 * v.len(),
            Values::U64(v) => 8 * v.len(),
        }
    }
}

/// A snapshot of the nodes at one instant, ready to encode on another thread.
#[derive(Debug, Clone, PartialEq)]
pub struct Frame {
    /// Simulated time [s].
    pub time: f64,
    /// Current positions, x y z per node [m].
    pub points: Vec<f64>,
    /// The fields, in the order asked for.
    pub fields: Vec<(Field, Values)>,
}

/// Von Mises stress of a 3 × 3 row-major tensor (its symmetric part) [Pa].
pub fn von_mises(s: &[f64; 9]) -> f64 {
    let (xx, yy, zz) = (s[0], s[4], s[8]);
    let xy = 0.5 * (s[1] + s[3]);
    let yz = 0.5 * (s[5] + s[7]);
    let zx = 0.5 * (s[2] + s[6]);
    (0.5 * ((xx - yy).powi(2) + (yy - zz).powi(2) + (zz - xx).powi(2))
        + 3.0 * (xy * xy + yz * yz + zx * zx))
        .sqrt()
}

impl Frame {
    /// Captures the owned nodes of `sim` with `fields` (computed per node in parallel; the
    /// values do not depend on the thread count).
    pub fn capture(sim: &Simulation, fields: &[Field]) -> Frame {
        let nodes = sim.nodes();
        let n = nodes.n_owned;
        let points: Vec<f64> = nodes.state[..n]
            .par_iter()
            .flat_map_iter(|y| [y[0], y[1], y[2]])
            .collect();
        // The stress is the costly field: computed once for `stress` and `von_mises`.
        let wants = |f| fields.contains(&f);
        let stress: Vec<[f64; 9]> = if wants(Field::Stress) || wants(Field::VonMises) {
            (0..n).into_par_iter().map(|i| sim.stress(i)).collect()
        } else {
            Vec::new()
        };
        let f32s = |k: usize, f: &(dyn Fn(usize) -> [f64; 9] + Sync)| {
            let v: Vec<f32> = (0..n)
                .into_par_iter()
                .flat_map_iter(|i| {
                    let x = f(i);
                    (0..k).map(move |c| x[c] as f32)
                })
                .collect();
            Values::F32(v, k as u32)
        };
        let pad = |x: [f64; 3]| [x[0], x[1], x[2], 0.0, 0.0, 0.0, 0.0, 0.0, 0.0];
        let fields = fields
            .iter()
            .map(|&field| {
                let values = match field {
                    Field::Displacement => f32s(3, &|i| pad(nodes.displacement(i))),
                    Field::Velocity => f32s(3, &|i| pad(nodes.velocity[i])),
                    Field::Damage => f32s(1, &|i| pad([sim.damage(i), 0.0, 0.0])),
                    Field::Stress => f32s(9, &|i| stress[i]),
                    Field::VonMises => f32s(1, &|i| pad([von_mises(&stress[i]), 0.0, 0.0])),
                    Field::Material => {
                        Values::U32(nodes.material[..n].iter().map(|&m| m as u32).collect())
                    }
                    Field::Body => Values::U32(nodes.body[..n].iter().map(|&b| b as u32).collect()),
                    Field::NodeId => Values::U64(nodes.global_id[..n].to_vec()),
                    Field::BrokenBonds => Values::U32(
                        (0..n)
                            .into_par_iter()
                            .map(|i| sim.broken_bond_ends(i))
                            .collect(),
                    ),
                };
                (field, values)
            })
            .collect();
        Frame {
            time: sim.time(),
            points,
            fields,
        }
    }

    /// Number of points.
    pub fn len(&self) -> usize {
        self.points.len() / 3
    }

    /// Whether the frame has no points.
    pub fn is_empty(&self) -> bool {
        self.points.is_empty()
    }

    /// Bytes of array data the frame holds (points, fields and vertex cells): the measure
    /// of output throughput.
    pub fn data_bytes(&self) -> usize {
        let n = self.len();
        8 * self.points.len()
            + self.fields.iter().map(|(_, v)| v.bytes()).sum::<usize>()
            + n * (8 + 8 + 1)
    }

    /// Each field's name, VTK type and components, as a `.pvtu` declares them.
    pub fn arrays(&self) -> Vec<(&'static str, &'static str, u32)> {
        self.fields
            .iter()
            .map(|(f, v)| match v {
                Values::F32(_, k) => (f.name(), "Float32", *k),
                Values::U32(_) => (f.name(), "UInt32", 1),
                Values::U64(_) => (f.name(), "UInt64", 1),
            })
            .collect()
    }

    /// The frame as a vtkio model: one vertex cell per point.
    pub fn into_vtk(self) -> Vtk {
        let n = self.len();
        let point = self
            .fields
            .into_iter()
            .map(|(f, v)| {
                let name = f.name();
                match v {
                    Values::F32(v, 3) => Attribute::vectors(name).with_data(v),
                    Values::F32(v, 9) => Attribute::tensors(name).with_data(v),
                    Values::F32(v, k) => Attribute::scalars(name, k).with_data(v),
                    Values::U32(v) => Attribute::scalars(name, 1).with_data(v),
                    Values::U64(v) => Attribute::scalars(name, 1).with_data(v),
                }
            })
            .collect();
        unstructured(
            self.points,
            VertexNumbers::XML {
                connectivity: (0..n as u64).collect(),
                offsets: (1..=n as u64).collect(),
            },
            vec![CellType::Vertex; n],
            Attributes {
                point,
                cell: vec![],
            },
        )
    }
}

/// An UnstructuredGrid model from its parts.
pub(crate) fn unstructured(
    points: Vec<f64>,
    cells: VertexNumbers,
    types: Vec<CellType>,
    data: Attributes,
) -> Vtk {
    Vtk {
        version: Version::XML { major: 1, minor: 0 },
        title: String::new(),
        byte_order: ByteOrder::LittleEndian,
        file_path: None,
        data: DataSet::inline(UnstructuredGridPiece {
            points: points.into(),
            cells: Cells {
                cell_verts: cells,
                types,
            },
            data,
        }),
    }
}

/// Encodes `vtk` as a binary XML file with `compression` and writes it to `path`
/// atomically.
pub fn write_vtk(path: &Path, vtk: Vtk, compression: Compression) -> Result<(), OutputError> {
    let (compressor, level) = match compression {
        Compression::None => (Compressor::None, 0),
        Compression::Lz4 => (Compressor::LZ4, 1),
        Compression::Zlib => (Compressor::ZLib, 1),
    };
    let fail = |e: vtkio::xml::Error| OutputError::Vtk {
        path: path.to_owned(),
        message: e.to_string(),
    };
    let file = vtk.try_into_xml_format(compressor, level).map_err(fail)?;
    let text = file.to_string();
    if text.is_empty() {
        return Err(OutputError::Vtk {
            path: path.to_owned(),
            message: "the XML serialiser produced nothing".into(),
        });
    }
    write_atomic(path, text.as_bytes())
}

/// Writes a `.pvtu` at `path` that gathers the `pieces` (file names beside it, one per
/// rank) into one dataset with point fields `arrays` (name, VTK type, components; see
/// [`Frame::arrays`]).
pub fn write_pvtu(
    path: &Path,
    pieces: &[String],
    arrays: &[(&str, &str, u32)],
) -> Result<(), OutputError> {
    let mut text = String::from(
        "<?xml version=\"1.0\"?>\n<VTKFile type=\"PUnstructuredGrid\" version=\"1.0\" byte_order=\"LittleEndian\" header_type=\"UInt64\">\n  <PUnstructuredGrid GhostLevel=\"0\">\n    <PPointData>\n",
    );
    for (name, ty, k) in arrays {
        text.push_str(&format!(
            "      <PDataArray type=\"{ty}\" Name=\"{name}\" NumberOfComponents=\"{k}\"/>\n"
        ));
    }
    text.push_str(
        "    </PPointData>\n    <PPoints>\n      <PDataArray type=\"Float64\" NumberOfComponents=\"3\"/>\n    </PPoints>\n",
    );
    for p in pieces {
        text.push_str(&format!("    <Piece Source=\"{p}\"/>\n"));
    }
    text.push_str("  </PUnstructuredGrid>\n</VTKFile>\n");
    write_atomic(path, text.as_bytes())
}
