//! Frames read back with vtkio's own reader hold what was written.

use peri_core::{Body, Failure, NodeSource, PmbMaterial, Scenario, Shape, Simulation, Vec3};
use peri_vtk::Series;
use vtkio::model::{Attribute, DataSet, Piece, Vtk};

#[test]
fn a_frame_reads_back_with_the_values_written() {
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
        ..Default::default()
    };
    let mut sim = Simulation::new(&sc, 1).unwrap();
    for (k, v) in sim.nodes_mut().velocity.iter_mut().enumerate() {
        *v = [if k < 48 { 50.0 } else { 0.0 }, 1e-3 * k as f64, 0.0];
    }
    sim.run(40);
    let dir = std::env::temp_dir().join(format!("peri-vtk-roundtrip-{}", std::process::id()));
    let mut series = Series::create(&dir, "frame").unwrap();
    let path = series.write(&sim).unwrap();
    series.write(&sim).unwrap();
    assert!(series.pvd_path().exists());

    let vtk = Vtk::import(&path).expect("vtkio reads our frame");
    let DataSet::UnstructuredGrid { pieces, .. } = vtk.data else {
        panic!("not an unstructured grid")
    };
    let Piece::Inline(piece) = &pieces[0] else {
        panic!("piece not inline")
    };
    let n = sim.nodes().n_owned;
    assert_eq!(piece.num_points(), n);
    let points: Vec<f64> = piece.points.clone().cast_into().unwrap();
    let field = |name: &str| -> Vec<f64> {
        piece
            .data
            .point
            .iter()
            .find_map(|a| match a {
                Attribute::DataArray(d) if d.name == name => {
                    Some(d.data.clone().cast_into::<f64>().unwrap())
                }
                _ => None,
            })
            .unwrap_or_else(|| panic!("no field {name}"))
    };
    let (damage, velocity) = (field("damage"), field("velocity"));
    let broken = field("broken_bonds");
    assert!(
        damage.iter().any(|&d| d > 0.0),
        "the frame should show damage"
    );
    for i in 0..n {
        for k in 0..3 {
            assert_eq!(points[3 * i + k], sim.nodes().state[i][k]);
            assert_eq!(velocity[3 * i + k], sim.nodes().velocity[i][k]);
        }
        assert_eq!(damage[i], sim.damage(i));
        assert_eq!(broken[i], sim.broken_bond_ends(i) as f64);
    }
    let pvd = std::fs::read_to_string(series.pvd_path()).unwrap();
    assert_eq!(pvd.matches("<DataSet ").count(), 2);
    assert!(!std::fs::read_dir(&dir).unwrap().any(|e| e
        .unwrap()
        .file_name()
        .to_string_lossy()
        .contains("partial")));
    std::fs::remove_dir_all(&dir).unwrap();
}
