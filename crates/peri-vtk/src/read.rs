//! Reading outputs back for post-processing in Rust (the validation report measures its
//! cone, debris and energies here): the points and point fields of one of our `.vtu`
//! frames, and our CSV tables (history, impacts).

use std::collections::BTreeMap;
use std::path::Path;

use vtkio::model::{Attribute, DataSet, Piece, Vtk};

/// A frame as read from disk: node positions and every point field, as f64.
#[derive(Debug, Clone, Default)]
pub struct FrameData {
    /// Current positions y [m], three per node.
    pub points: Vec<[f64; 3]>,
    /// Point fields by name: (components, values node after node).
    pub fields: BTreeMap<String, (usize, Vec<f64>)>,
}

impl FrameData {
    /// The scalar field `name` (one value a node), if the frame has it.
    pub fn scalar(&self, name: &str) -> Option<&[f64]> {
        match self.fields.get(name) {
            Some((1, v)) => Some(v),
            _ => None,
        }
    }

    /// The 3-vector field `name`, if the frame has it.
    pub fn vector(&self, name: &str) -> Option<Vec<[f64; 3]>> {
        match self.fields.get(name) {
            Some((3, v)) => Some(v.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect()),
            _ => None,
        }
    }

    /// Reference positions x = y − u [m], when the frame holds `displacement`.
    pub fn reference(&self) -> Option<Vec<[f64; 3]>> {
        let u = self.vector("displacement")?;
        Some(
            self.points
                .iter()
                .zip(u)
                .map(|(y, u)| [y[0] - u[0], y[1] - u[1], y[2] - u[2]])
                .collect(),
        )
    }
}

/// A CSV table as we write it: a header line, then rows of comma-separated cells.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Table {
    /// Column names.
    pub header: Vec<String>,
    /// Cells, row by row.
    pub rows: Vec<Vec<String>>,
}

impl Table {
    /// The column `name` as numbers (a cell that is not one reads as NaN), if present.
    pub fn column(&self, name: &str) -> Option<Vec<f64>> {
        let c = self.header.iter().position(|h| h == name)?;
        Some(
            self.rows
                .iter()
                .map(|r| r.get(c).and_then(|x| x.parse().ok()).unwrap_or(f64::NAN))
                .collect(),
        )
    }
}

/// Reads the CSV table at `path` (a history or an impacts file); blank lines are skipped.
pub fn read_csv(path: &Path) -> Result<Table, String> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| format!("cannot read {}: {e}", path.display()))?;
    let mut lines = text.lines().filter(|l| !l.is_empty());
    let cells = |l: &str| l.split(',').map(str::to_owned).collect::<Vec<_>>();
    let header = cells(
        lines
            .next()
            .ok_or_else(|| format!("{} is empty", path.display()))?,
    );
    Ok(Table {
        header,
        rows: lines.map(cells).collect(),
    })
}

/// Reads a distributed run's frame: the pieces a `.pvtu` at `path` lists, one after the
/// other (rank by rank, so in ascending `node_id` within each).
pub fn read_pvtu(path: &Path) -> Result<FrameData, String> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| format!("cannot read {}: {e}", path.display()))?;
    let dir = path.parent().unwrap_or(Path::new("."));
    let mut all = FrameData::default();
    let mut pieces = 0;
    for part in text.split("<Piece Source=\"").skip(1) {
        let file = part.split('"').next().unwrap_or_default();
        let f = read_frame(&dir.join(file))?;
        all.points.extend(f.points);
        for (name, (k, v)) in f.fields {
            all.fields
                .entry(name)
                .or_insert((k, Vec::new()))
                .1
                .extend(v);
        }
        pieces += 1;
    }
    if pieces == 0 {
        return Err(format!("{} lists no pieces", path.display()));
    }
    Ok(all)
}

/// Reads the node frame at `path` (not a rigid-surface file: those have cells, not nodes).
pub fn read_frame(path: &Path) -> Result<FrameData, String> {
    let vtk = Vtk::import(path).map_err(|e| format!("cannot read {}: {e}", path.display()))?;
    let DataSet::UnstructuredGrid { pieces, .. } = vtk.data else {
        return Err(format!("{} is not an unstructured grid", path.display()));
    };
    let Some(Piece::Inline(piece)) = pieces.into_iter().next() else {
        return Err(format!("{} has no inline piece", path.display()));
    };
    let flat: Vec<f64> = piece
        .points
        .cast_into()
        .ok_or_else(|| format!("{}: points are not numbers", path.display()))?;
    let points = flat.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect();
    let mut fields = BTreeMap::new();
    for a in piece.data.point {
        if let Attribute::DataArray(d) = a {
            let components = d.num_comp();
            if let Some(v) = d.data.cast_into::<f64>() {
                fields.insert(d.name, (components, v));
            }
        }
    }
    Ok(FrameData { points, fields })
}
