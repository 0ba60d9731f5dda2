//! Frames, rigid surfaces, histories and summaries read back with real readers (vtkio,
//! and VTK's own through Python where it is installed) hold what was written.

use std::path::{Path, PathBuf};

use peri_core::{
    Body, Failure, Impactor, NodeSource, PmbMaterial, RigidShape, Scenario, Shape, Simulation,
    Support, Vec3,
};
use peri_vtk::history::History;
use peri_vtk::{Compression, Field, Frame, Series};
use vtkio::model::{Attribute, DataSet, Piece, Vtk};

fn scratch(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("peri-vtk-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

/// A small damaged block with a ball resting above it and a floor below.
fn damaged() -> Simulation {
    let dx = 1e-3;
    let sc = Scenario {
        materials: vec![PmbMaterial::new(
            "glass",
            2200.0,
            14.9e9,
            Failure::CriticalStretch(5e-4),
        )],
        bodies: vec![Body {
            name: "block".into(),
            material: 0,
            horizon: 3.0001 * dx,
            nodes: NodeSource::Lattice {
                shape: Shape::Box {
                    min: Vec3::zeros(),
                    max: Vec3::new(8e-3, 6e-3, 4e-3),
                },
                spacing: dx,
                anchor: None,
            },
            initial_velocity: [0.0; 3],
        }],
        impactors: vec![Impactor {
            name: "ball".into(),
            shape: RigidShape::Sphere { radius: 2e-3 },
            mass: 1e-3,
            position: [4e-3, 3e-3, 8e-3],
            velocity: [0.0; 3],
            stiffness: None,
            schedule: None,
        }],
        supports: vec![Support {
            name: "floor".into(),
            shape: RigidShape::Plane {
                normal: [0.0, 0.0, 1.0],
            },
            position: [0.0, 0.0, -1e-3],
            stiffness: None,
        }],
        ..Default::default()
    };
    let mut sim = Simulation::new(&sc, 1).unwrap();
    for (k, v) in sim.nodes_mut().velocity.iter_mut().enumerate() {
        *v = [if k < 48 { 50.0 } else { 0.0 }, 1e-3 * k as f64, 0.0];
    }
    sim.run(40);
    sim
}

fn piece_of(path: &Path) -> vtkio::model::UnstructuredGridPiece {
    let vtk = Vtk::import(path).expect("vtkio reads our file");
    let DataSet::UnstructuredGrid { pieces, .. } = vtk.data else {
        panic!("not an unstructured grid")
    };
    let Piece::Inline(piece) = pieces.into_iter().next().unwrap() else {
        panic!("piece not inline")
    };
    *piece
}

fn array(attrs: &[Attribute], name: &str) -> Vec<f64> {
    attrs
        .iter()
        .find_map(|a| match a {
            Attribute::DataArray(d) if d.name == name => {
                Some(d.data.clone().cast_into::<f64>().unwrap())
            }
            _ => None,
        })
        .unwrap_or_else(|| panic!("no array {name}"))
}

#[test]
fn frames_read_back_with_the_values_written_for_every_compression() {
    let sim = damaged();
    let n = sim.nodes().n_owned;
    assert!(
        (0..n).any(|i| sim.damage(i) > 0.0),
        "the frame should show damage"
    );
    for compression in [Compression::None, Compression::Lz4, Compression::Zlib] {
        let dir = scratch(&format!("{compression:?}"));
        let mut series = Series::create(&dir, "frame", compression).unwrap();
        let bodies = sim.rigid_bodies();
        for _ in 0..2 {
            let frame = Frame::capture(&sim, &Field::ALL);
            let rigid = peri_vtk::rigid::surfaces(&bodies, 0.05, [4e-3, 3e-3, 2e-3]);
            series.submit(frame, Some(rigid)).unwrap();
        }
        let pvd_path = series.pvd_path();
        series.finish().unwrap();

        let piece = piece_of(&dir.join("frame_000001.vtu"));
        assert_eq!(piece.num_points(), n);
        let points: Vec<f64> = piece.points.clone().cast_into().unwrap();
        let p = &piece.data.point;
        let (damage, velocity) = (array(p, "damage"), array(p, "velocity"));
        let (broken, stress) = (array(p, "broken_bonds"), array(p, "stress"));
        let (vm, body) = (array(p, "von_mises"), array(p, "body"));
        let ids = array(p, "node_id");
        for i in 0..n {
            for k in 0..3 {
                assert_eq!(points[3 * i + k], sim.nodes().state[i][k]);
                assert_eq!(
                    velocity[3 * i + k],
                    sim.nodes().velocity[i][k] as f32 as f64
                );
            }
            assert_eq!(damage[i], sim.damage(i) as f32 as f64);
            assert_eq!(broken[i], sim.broken_bond_ends(i) as f64);
            let s = sim.stress(i);
            for k in 0..9 {
                assert_eq!(stress[9 * i + k], s[k] as f32 as f64);
            }
            assert_eq!(vm[i], peri_vtk::frame::von_mises(&s) as f32 as f64);
            assert_eq!(body[i], 0.0);
            assert_eq!(ids[i], sim.nodes().global_id[i] as f64);
        }
        // Our own reader gives the same, with reference positions back from y − u.
        let read = peri_vtk::read::read_frame(&dir.join("frame_000001.vtu")).unwrap();
        assert_eq!(read.scalar("damage").unwrap(), &damage[..]);
        let x = read.reference().unwrap();
        for i in 0..n {
            for k in 0..3 {
                assert_eq!(read.points[i][k], sim.nodes().state[i][k]);
                let u = sim.nodes().state[i][k] - sim.nodes().reference[i][k];
                let expect = sim.nodes().state[i][k] - (u as f32 as f64);
                assert_eq!(x[i][k], expect);
            }
        }
        // The ball (32 × 16 × 2 triangles) and the floor (2) with their ids.
        let rigid = piece_of(&dir.join("frame_rigid_000001.vtu"));
        let ids = array(&rigid.data.cell, "rigid_body");
        assert_eq!(ids.len(), 32 * 16 * 2 + 2);
        assert_eq!(ids.iter().filter(|&&k| k == 1.0).count(), 2);
        let pvd = std::fs::read_to_string(pvd_path).unwrap();
        assert_eq!(pvd.matches("part=\"0\"").count(), 2);
        assert_eq!(pvd.matches("part=\"1\"").count(), 2);
        assert!(!std::fs::read_dir(&dir).unwrap().any(|e| e
            .unwrap()
            .file_name()
            .to_string_lossy()
            .contains("partial")));
        if compression != Compression::None {
            let plain = std::fs::metadata(dir.join("frame_000000.vtu"))
                .unwrap()
                .len();
            eprintln!("{compression:?}: {plain} bytes for {n} nodes");
        }
        check_with_vtk(&dir, n);
        std::fs::remove_dir_all(&dir).unwrap();
    }
}

/// Loads every `.vtu` in `dir` with VTK's own XML reader (Debian's python3-vtk9) and
/// checks point counts and array names. Where VTK for Python is missing the check is
/// skipped, unless `PERI_REQUIRE_VTK_PYTHON=1` (as CI sets) makes that a failure.
fn check_with_vtk(dir: &Path, n: usize) {
    let script = r#"
import sys, glob, vtk
from vtk.util.numpy_support import vtk_to_numpy
n = int(sys.argv[2])
for f in sorted(glob.glob(sys.argv[1] + "/*.vtu")):
    r = vtk.vtkXMLUnstructuredGridReader()
    r.SetFileName(f)
    r.Update()
    g = r.GetOutput()
    if "_rigid_" in f:
        assert g.GetNumberOfCells() == 32 * 16 * 2 + 2, f
        assert g.GetCellData().GetArray("rigid_body") is not None, f
        continue
    assert g.GetNumberOfPoints() == n, (f, g.GetNumberOfPoints())
    pd = g.GetPointData()
    names = sorted(pd.GetArrayName(i) for i in range(pd.GetNumberOfArrays()))
    assert names == sorted(["displacement", "velocity", "damage", "material", "body",
                            "broken_bonds", "stress", "von_mises", "node_id"]), names
    d = vtk_to_numpy(pd.GetArray("damage"))
    assert 0.0 <= d.min() and d.max() <= 1.0 and d.max() > 0.0, (d.min(), d.max())
    assert vtk_to_numpy(pd.GetArray("stress")).shape == (n, 9)
print("vtk ok")
"#;
    let out = std::process::Command::new("/usr/bin/python3")
        .args(["-c", script, &dir.display().to_string(), &n.to_string()])
        .output();
    let required = std::env::var("PERI_REQUIRE_VTK_PYTHON").is_ok_and(|v| v == "1");
    match out {
        Ok(o) if o.status.success() => {
            assert!(String::from_utf8_lossy(&o.stdout).contains("vtk ok"))
        }
        Ok(o) if !required && String::from_utf8_lossy(&o.stderr).contains("No module named") => {
            eprintln!("VTK for Python not installed: reader check skipped")
        }
        Ok(o) => panic!(
            "VTK's reader refused our files:\n{}",
            String::from_utf8_lossy(&o.stderr)
        ),
        Err(e) if !required => eprintln!("no /usr/bin/python3 ({e}): reader check skipped"),
        Err(e) => panic!("cannot run /usr/bin/python3: {e}"),
    }
}

#[test]
fn a_history_is_complete_under_its_name_only_when_finished() {
    let sim = damaged();
    let dir = scratch("history");
    let path = dir.join("h.csv");
    let names = peri_vtk::history::Names {
        impactors: vec!["ball".into()],
        ..Default::default()
    };
    let mut h = History::create(&path, &names).unwrap();
    let o = sim.observables();
    h.record(&sim, &o, &[]).unwrap();
    h.record(&sim, &o, &[]).unwrap();
    assert!(!path.exists(), "not under its name before it is finished");
    let partial = dir.join(".h.csv.partial");
    assert_eq!(
        std::fs::read_to_string(&partial).unwrap().lines().count(),
        3
    );
    h.finish().unwrap();
    let text = std::fs::read_to_string(&path).unwrap();
    let header: Vec<&str> = text.lines().next().unwrap().split(',').collect();
    assert_eq!(header.len(), 17 + 9);
    assert_eq!(header[13], "work_J");
    assert_eq!(header[16], "energy_residual_J");
    assert_eq!(header[17], "ball_x_m");
    let row: Vec<f64> = text
        .lines()
        .nth(1)
        .unwrap()
        .split(',')
        .map(|x| x.parse().unwrap())
        .collect();
    let printed = |x: f64| format!("{x:.9e}").parse::<f64>().unwrap();
    assert_eq!(row[2], printed(o.kinetic_energy));
    assert_eq!(row[10], o.broken_bond_ends as f64);
    assert_eq!(row[19], 8e-3, "the ball's z");
    assert_eq!(row[16], printed(o.energy_residual()));
    assert!(!partial.exists());
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn an_unwritable_directory_is_refused_before_anything_is_written() {
    let dir = scratch("blocked");
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("a-file");
    std::fs::write(&file, b"x").unwrap();
    let e = Series::create(&file.join("frames"), "f", Compression::Lz4).unwrap_err();
    assert!(e.to_string().contains("a-file"), "{e}");
    let e = History::create(&file.join("h.csv"), &Default::default()).unwrap_err();
    assert!(e.to_string().contains("cannot write"), "{e}");
    assert_eq!(std::fs::read(&file).unwrap(), b"x", "nothing overwritten");
    std::fs::remove_dir_all(&dir).unwrap();
}
