//! Geometry from files, end to end through decks: closed surfaces (STL, OBJ) filled as
//! shapes, meshes (Gmsh written by Gmsh, Abaqus written by the generator) as nodes with
//! their sets as regions, and the errors a user's bad file gets.

mod support;

use std::f64::consts::PI;
use std::path::{Path, PathBuf};

use peri_core::geometry::lattice::fill_cubic;
use peri_core::{NodeSource, Simulation};
use peri_deck::{load_str, CheckedDeck};
use peri_tests::geometry::*;

/// A fresh directory for one test's files.
fn scratch(name: &str) -> PathBuf {
    support::scratch("geometry", name)
}

const MATERIAL: &str = "material glass { density = 2200 kg/m^3  bulk_modulus = 14.9 GPa  critical_stretch = 5e-4 }\nrun { steps = 1 }\n";

/// A deck of one body `part` from `nodes` (the body's node keys), plus `extra` blocks.
fn deck(dir: &Path, body: &str, extra: &str) -> Result<CheckedDeck, String> {
    let material = if body.contains("material") {
        ""
    } else {
        "material = glass\n  "
    };
    let text = format!("{MATERIAL}body part {{\n  {material}horizon = 3 mm\n  {body}\n}}\n{extra}");
    load_str(&text, "test.peri", dir, &[]).map_err(|e| e.render())
}

/// The nodes of every body (positions [m]) and their total volume [m³], as the model
/// would be built from them (lattices filled, explicit nodes as given).
fn nodes(d: &CheckedDeck) -> (Vec<[f64; 3]>, f64) {
    let (mut p, mut v) = (Vec::new(), 0.0);
    for b in &d.scenario.bodies {
        match &b.nodes {
            NodeSource::Lattice {
                shape,
                spacing,
                anchor,
            } => {
                let q = fill_cubic(shape, *spacing, *anchor).unwrap();
                v += q.len() as f64 * spacing.powi(3);
                p.extend(q);
            }
            NodeSource::Explicit { positions, volumes } => {
                p.extend(positions);
                v += volumes.iter().sum::<f64>();
            }
        }
    }
    (p, v)
}

#[test]
fn a_tessellated_sphere_and_torus_fill_to_their_volumes() {
    let dir = scratch("volumes");
    // r = 10 mm: 20 480 triangles stand 0.05 % inside the sphere.
    let ball = sphere(10.0, 5);
    assert!((volume(&ball) / (4.0 / 3.0 * PI * 1000.0) - 1.0).abs() < 1e-3);
    write_stl_binary(&dir.join("ball.stl"), &ball).unwrap();
    let d = deck(
        &dir,
        "lattice = cubic(spacing = 0.4 mm, origin = (0.13 mm, 0.07 mm, 0.21 mm))\n  shape = surface(\"ball.stl\", unit = mm)",
        "",
    )
    .unwrap();
    let (p, v) = nodes(&d);
    let exact = 4.0 / 3.0 * PI * 1e-6;
    eprintln!(
        "sphere: {} nodes, n Δx³ / (4πr³/3) − 1 = {:+.4} %",
        p.len(),
        100.0 * (v / exact - 1.0)
    );
    assert!(
        (v / exact - 1.0).abs() < 5e-3,
        "sphere: {} nodes, {v:e} m^3 of {exact:e}",
        p.len()
    );
    // The analytic sphere on the same lattice: the same nodes but where the facets cut
    // between the lattice points and the true surface.
    let a = deck(
        &dir,
        "lattice = cubic(spacing = 0.4 mm, origin = (0.13 mm, 0.07 mm, 0.21 mm))\n  shape = sphere(centre = (0, 0, 0), radius = 10 mm)",
        "",
    )
    .unwrap();
    let (q, _) = nodes(&a);
    eprintln!(
        "analytic sphere: {} nodes ({:.3} % more)",
        q.len(),
        100.0 * (q.len() as f64 / p.len() as f64 - 1.0)
    );
    assert!(
        p.len() <= q.len() && (q.len() - p.len()) as f64 / (q.len() as f64) < 1e-3,
        "{} nodes in the facets, {} in the sphere",
        p.len(),
        q.len()
    );
    // A torus R = 12 mm, r = 4 mm as ASCII STL and as OBJ.
    let ring = torus(12.0, 4.0, 256, 96);
    write_stl_ascii(&dir.join("ring.stl"), &ring).unwrap();
    write_obj(&dir.join("ring.obj"), &ring).unwrap();
    let exact = 2.0 * PI * PI * 12.0 * 16.0 * 1e-9;
    let mut counts = Vec::new();
    for file in ["ring.stl", "ring.obj"] {
        let d = deck(
            &dir,
            &format!("lattice = cubic(spacing = 0.4 mm, origin = (0.13 mm, 0.07 mm, 0.21 mm))\n  shape = surface(\"{file}\", unit = mm)"),
            "",
        )
        .unwrap();
        let (p, v) = nodes(&d);
        eprintln!(
            "{file}: {} nodes, n Δx³ / (2π²Rr²) − 1 = {:+.4} %",
            p.len(),
            100.0 * (v / exact - 1.0)
        );
        assert!(
            (v / exact - 1.0).abs() < 5e-3,
            "{file}: {v:e} m^3 of {exact:e}"
        );
        // The hole in the middle is empty.
        assert!(p
            .iter()
            .all(|x| (x[0] * x[0] + x[1] * x[1]).sqrt() > 7.9e-3));
        counts.push(p.len());
        let g = &d.geometry[0];
        assert_eq!(g.kind, "surface");
        assert!(
            g.lines[0].starts_with("49152 triangles, 24576 corners"),
            "{:?}",
            g.lines
        );
    }
    assert_eq!(counts[0], counts[1]);
}

#[test]
fn surfaces_combine_with_primitives_and_move() {
    let dir = scratch("combine");
    write_stl_binary(&dir.join("ball.stl"), &sphere(5.0, 4)).unwrap();
    let fill = |shape: &str| {
        // A lattice off the facets' corners (which lie on the axes at ±5 mm).
        let d = deck(&dir, &format!("lattice = cubic(spacing = 1 mm, origin = (0.3 mm, 0.2 mm, 0.1 mm))\n  shape = {shape}"), "").unwrap();
        nodes(&d).0
    };
    let ball = fill("surface(\"ball.stl\", unit = mm)");
    let half = fill("difference(surface(\"ball.stl\", unit = mm), half_space(point = (0, 0, 0), normal = (0, 0, 1)))");
    assert_eq!(half.len(), ball.iter().filter(|p| p[2] > 0.0).count());
    let moved = fill("translate(surface(\"ball.stl\", unit = mm), by = (20 mm, 0, 0))");
    assert_eq!(moved.len(), ball.len());
    assert!(moved.iter().all(|p| p[0] > 14e-3));
    let both = fill("union(surface(\"ball.stl\", unit = mm), box(min = (4 mm, -1 mm, -1 mm), max = (9 mm, 1 mm, 1 mm)))");
    assert!(both.len() > ball.len() && both.iter().any(|p| p[0] > 6e-3));
}

#[test]
fn a_surface_with_a_hole_is_refused_where_it_is_or_accepted_within_gap() {
    let dir = scratch("holes");
    let (v, mut f) = sphere(10.0, 3);
    // Take out the triangles around the pole (0, 0, ±r) nearest +x … one hole.
    let far = f
        .iter()
        .position(|t| t.iter().all(|&i| v[i as usize][0] > 9.0))
        .unwrap();
    f.remove(far);
    write_stl_binary(&dir.join("open.stl"), &(v.clone(), f)).unwrap();
    let e = deck(
        &dir,
        "lattice = cubic(spacing = 1 mm)\n  shape = surface(\"open.stl\", unit = mm)",
        "",
    )
    .unwrap_err();
    assert!(
        e.contains("is not closed: 1 hole") && e.contains("3 edges around (9."),
        "{e}"
    );
    assert!(e.contains("gap ="), "{e}");
    // Accepted within a gap: the inside is still found (three rays vote).
    let d = deck(&dir, "lattice = cubic(spacing = 1 mm, origin = (0.3 mm, 0.2 mm, 0.1 mm))\n  shape = surface(\"open.stl\", unit = mm, gap = 3 mm)", "").unwrap();
    let (p, _) = nodes(&d);
    let closed = {
        write_stl_binary(&dir.join("closed.stl"), &sphere(10.0, 3)).unwrap();
        let d = deck(&dir, "lattice = cubic(spacing = 1 mm, origin = (0.3 mm, 0.2 mm, 0.1 mm))\n  shape = surface(\"closed.stl\", unit = mm)", "").unwrap();
        nodes(&d).0
    };
    assert_eq!(p.len(), closed.len());
    assert!(
        p == closed,
        "the open and the closed sphere hold other nodes"
    );
    assert!(
        d.geometry[0].lines.iter().any(|l| l.contains("1 hole(s)")),
        "{:?}",
        d.geometry
    );
}

#[test]
fn files_without_units_or_triangles_are_refused_by_name() {
    let dir = scratch("units");
    write_stl_ascii(&dir.join("ball.stl"), &sphere(5.0, 1)).unwrap();
    let e = deck(
        &dir,
        "lattice = cubic(spacing = 1 mm)\n  shape = surface(\"ball.stl\")",
        "",
    )
    .unwrap_err();
    assert!(
        e.contains("needs the file's length unit") && e.contains("unit = mm"),
        "{e}"
    );
    std::fs::write(
        dir.join("bad.stl"),
        "solid x\nfacet normal 0 0 1\n outer loop\n vertex 0 0 0\n vertex 1 0\n",
    )
    .unwrap();
    let e = deck(
        &dir,
        "lattice = cubic(spacing = 1 mm)\n  shape = surface(\"bad.stl\", unit = mm)",
        "",
    )
    .unwrap_err();
    assert!(e.contains("line 5: expected three coordinates"), "{e}");
    let e = deck(
        &dir,
        "lattice = cubic(spacing = 1 mm)\n  shape = surface(\"none.stl\", unit = mm)",
        "",
    )
    .unwrap_err();
    assert!(e.contains("cannot read a surface from `none.stl`"), "{e}");
}

/// The Charpy specimen's Gmsh mesh (decks/geometry/charpy.msh, written by Gmsh).
fn charpy() -> PathBuf {
    peri_tests::workspace().join("decks")
}

#[test]
fn the_charpy_mesh_from_gmsh_has_its_exact_volume_and_sets() {
    let d = deck(
        &charpy(),
        "nodes = mesh(\"geometry/charpy.msh\", unit = mm)",
        "",
    )
    .unwrap();
    let NodeSource::Explicit { positions, volumes } = &d.scenario.bodies[0].nodes else {
        panic!("a mesh gives nodes one by one")
    };
    assert_eq!(positions.len(), 5470);
    // 55 × 10 mm less the notch's triangle (2 mm deep, 45°), 10 mm thick.
    let exact = (550.0 - 4.0 * (PI / 8.0).tan()) * 10.0 * 1e-9;
    let v: f64 = volumes.iter().sum();
    assert!((v / exact - 1.0).abs() < 1e-12, "{v:e} vs {exact:e}");
    // Within 2 % of the lattice's node count for the same specimen (5 480).
    assert!((positions.len() as f64 / 5480.0 - 1.0).abs() < 0.02);
    let sets = &d.geometry[0].lines[1];
    assert!(
        sets.contains("notch (40 elements)") && sets.contains("struck (500 elements)"),
        "{sets}"
    );
    // A set as a region: the struck face's elements lie within a layer of y = 10 mm.
    let d = deck(
        &charpy(),
        "nodes = mesh(\"geometry/charpy.msh\", unit = mm)",
        "fixed { region = set(\"struck\") }",
    )
    .unwrap();
    let sim = Simulation::new(&d.scenario, 1).unwrap();
    let held: Vec<usize> = (0..sim.nodes().n_owned)
        .filter(|&i| sim.nodes().constraint[i] != 0)
        .collect();
    assert_eq!(held.len(), 500);
    assert!(held.iter().all(|&i| sim.nodes().reference[i][1] > 8.5e-3));
    let e = deck(
        &charpy(),
        "nodes = mesh(\"geometry/charpy.msh\", unit = mm)",
        "fixed { region = set(\"struk\") }",
    )
    .unwrap_err();
    assert!(
        e.contains("no mesh has a set `struk`") && e.contains("did you mean `struck`?"),
        "{e}"
    );
}

#[test]
fn gmsh_formats_two_and_four_ascii_and_binary_read_alike() {
    let dir = peri_tests::workspace().join("tests/data/geometry");
    let mut seen = Vec::new();
    for f in [
        "bar-41.msh",
        "bar-41-bin.msh",
        "bar-22.msh",
        "bar-22-bin.msh",
    ] {
        let m =
            peri_deck::mesh_file::read(&dir.join(f), 1e-3).unwrap_or_else(|e| panic!("{f}: {e}"));
        seen.push((f, m));
    }
    let (_, first) = &seen[0];
    assert_eq!(first.positions.len(), 1000);
    let v: f64 = first.volumes.iter().sum();
    assert!((v - 20.0 * 5.0 * 10.0 * 1e-9).abs() < 1e-20, "{v:e}");
    for (f, m) in &seen[1..] {
        assert_eq!(m.volumes.len(), first.volumes.len(), "{f}");
        assert_eq!(
            m.sets.keys().collect::<Vec<_>>(),
            first.sets.keys().collect::<Vec<_>>(),
            "{f}"
        );
        let same = m
            .positions
            .iter()
            .zip(&first.positions)
            .all(|(a, b)| (0..3).all(|k| (a[k] - b[k]).abs() < 1e-15));
        assert!(same, "{f}");
    }
}

#[test]
fn an_abaqus_box_is_the_lattice_it_meshes() {
    let dir = scratch("abaqus");
    std::fs::write(dir.join("box.inp"), abaqus_box([10, 4, 4], 1.0)).unwrap();
    let d = deck(
        &dir,
        "nodes = mesh(\"box.inp\", unit = mm)\n  material = blocks(left = glass, RIGHT = glass)",
        "fixed { region = set(\"CLAMP\") }",
    )
    .unwrap();
    // Two bodies, joined; the clamp is the elements with a face on x = 0.
    assert_eq!(d.scenario.bodies.len(), 2);
    assert_eq!(d.scenario.bodies[0].name, "part/LEFT");
    let sim = Simulation::new(&d.scenario, 1).unwrap();
    let n = sim.nodes();
    assert_eq!(n.n_owned, 160);
    let held: Vec<usize> = (0..n.n_owned).filter(|&i| n.constraint[i] != 0).collect();
    assert_eq!(held.len(), 16);
    assert!(held
        .iter()
        .all(|&i| (n.reference[i][0] - 0.5e-3).abs() < 1e-15));
    // The same nodes as the lattice fill of the box.
    let l = deck(&dir, "lattice = cubic(spacing = 1 mm)\n  shape = box(min = (0, 0, 0), max = (10 mm, 4 mm, 4 mm))", "").unwrap();
    let (mut p, _) = nodes(&l);
    let mut q: Vec<[f64; 3]> = n.reference[..n.n_owned].to_vec();
    // By lattice cell (the centroids carry round-off).
    let cell = |a: &[f64; 3]| a.map(|x| (x * 1e4).round() as i64);
    let key = |a: &[f64; 3], b: &[f64; 3]| cell(a).cmp(&cell(b));
    p.sort_by(key);
    q.sort_by(key);
    assert!(p
        .iter()
        .zip(&q)
        .all(|(a, b)| (0..3).all(|k| (a[k] - b[k]).abs() < 1e-15)));
    // An element set that does not cover every element.
    let e = deck(
        &dir,
        "nodes = mesh(\"box.inp\", unit = mm)\n  material = blocks(LEFT = glass)",
        "",
    )
    .unwrap_err();
    assert!(
        e.contains("80 of the mesh's 160 volume elements are in none of the sets listed"),
        "{e}"
    );
    let e = deck(
        &dir,
        "nodes = mesh(\"box.inp\", unit = mm)\n  material = blocks(LEFTT = glass, RIGHT = glass)",
        "",
    )
    .unwrap_err();
    assert!(
        e.contains("has no set `LEFTT`") && e.contains("did you mean `LEFT`?"),
        "{e}"
    );
}

#[test]
fn bad_meshes_name_the_element_and_the_fix() {
    let dir = scratch("bad-meshes");
    let good = abaqus_box([2, 1, 1], 1.0);
    let cases = [
        // Element 1 with its corners mirrored.
        (
            good.replacen(
                "1, 1, 2, 5, 4, 7, 8, 11, 10",
                "1, 1, 4, 5, 2, 7, 10, 11, 8",
                1,
            ),
            "element 1 (a hexahedron, line 17) cannot be a node: it is inverted",
        ),
        (
            good.replacen(
                "1, 1, 2, 5, 4, 7, 8, 11, 10",
                "1, 1, 2, 2, 1, 7, 8, 8, 7",
                1,
            ),
            "it is degenerate",
        ),
        (
            good.replace("C3D8R", "C3D20R"),
            "C3D20R is a second-order element",
        ),
        (
            good.replace("C3D8R", "S4R"),
            "S4R is a shell, plane, beam or truss element",
        ),
        (
            good.replacen(
                "1, 1, 2, 5, 4, 7, 8, 11, 10",
                "1, 1, 2, 5, 4, 7, 8, 11, 99",
                1,
            ),
            "element 1 names node 99",
        ),
    ];
    for (text, want) in cases {
        std::fs::write(dir.join("bad.inp"), &text).unwrap();
        let e = deck(&dir, "nodes = mesh(\"bad.inp\", unit = mm)", "").unwrap_err();
        assert!(e.contains(want), "want `{want}` in:\n{e}\n{text}");
    }
    let e = deck(&dir, "nodes = mesh(\"bad.inp\")", "").unwrap_err();
    assert!(e.contains("needs the file's length unit"), "{e}");
    // A surface-only Gmsh mesh.
    std::fs::write(dir.join("flat.msh"), "$MeshFormat\n2.2 0 8\n$EndMeshFormat\n$Nodes\n3\n1 0 0 0\n2 1 0 0\n3 0 1 0\n$EndNodes\n$Elements\n1\n1 2 2 0 1 1 2 3\n$EndElements\n").unwrap();
    let e = deck(&dir, "nodes = mesh(\"flat.msh\", unit = mm)", "").unwrap_err();
    assert!(e.contains("no volume elements, only 1 surface"), "{e}");
    std::fs::write(dir.join("order2.msh"), "$MeshFormat\n2.2 0 8\n$EndMeshFormat\n$Nodes\n1\n1 0 0 0\n$EndNodes\n$Elements\n1\n1 11 2 0 1 1 1 1 1 1 1 1 1 1 1\n$EndElements\n").unwrap();
    let e = deck(&dir, "nodes = mesh(\"order2.msh\", unit = mm)", "").unwrap_err();
    assert!(
        e.contains("line 10: element type 11 is a second-order"),
        "{e}"
    );
}
/// k_i = 2 W_i / (9 ε²) [Pa] of each node under a uniform expansion ε = 1e-4.
fn bulk_moduli(d: &CheckedDeck) -> (Simulation, Vec<f64>) {
    let mut sim = Simulation::new(&d.scenario, 2).unwrap();
    let eps = 1e-4;
    let nodes = sim.nodes_mut();
    for (y, x) in nodes.state.iter_mut().zip(&nodes.reference) {
        for k in 0..3 {
            y[k] = x[k] * (1.0 + eps);
        }
    }
    sim.refresh();
    let k = (0..sim.nodes().n_owned)
        .map(|i| 2.0 * sim.strain_energy_density(i) / (9.0 * eps * eps))
        .collect();
    (sim, k)
}

/// The 5 %, 50 % and 95 % points of k / 14.9 GPa over the nodes `deep` holds.
fn quantiles(sim: &Simulation, k: &[f64], deep: impl Fn(&[f64; 3]) -> bool) -> (usize, [f64; 3]) {
    let mut inner: Vec<f64> = (0..k.len())
        .filter(|&i| deep(&sim.nodes().reference[i]))
        .map(|i| k[i] / 14.9e9)
        .collect();
    inner.sort_by(f64::total_cmp);
    let q = |f: f64| inner[((inner.len() - 1) as f64 * f) as usize];
    (inner.len(), [q(0.05), q(0.5), q(0.95)])
}

#[test]
fn mesh_bodies_have_the_bulk_modulus_they_are_given_inside() {
    // The deck's glass: k = 14.9 GPa, δ = 3 mm. A structured mesh of bricks is a
    // lattice, and the calibration measured on its nodes the lattice's: its nodes a
    // horizon deep have the modulus. (Bricks of 0.99 mm: at exactly 3 spacings the
    // round-off in the centroids would decide which of the 30 bonds of length δ exist.)
    let dir = scratch("modulus");
    let h = 0.99e-3;
    std::fs::write(dir.join("cube.inp"), abaqus_box([11, 11, 11], 0.99)).unwrap();
    let d = deck(&dir, "nodes = mesh(\"cube.inp\", unit = mm)", "").unwrap();
    let (sim, k) = bulk_moduli(&d);
    let (n, [lo, mid, hi]) = quantiles(&sim, &k, |x| {
        x.iter().all(|c| (3.4 * h..7.6 * h).contains(c))
    });
    eprintln!(
        "brick mesh, {n} interior nodes: k / k_deck 5 % {lo:.4}, median {mid:.4}, 95 % {hi:.4}"
    );
    assert!(
        n == 125 && (mid - 1.0).abs() < 0.02,
        "median k / k_deck = {mid}"
    );
    // The Charpy mesh is unstructured (quadrilaterals of 0.8–1.3 mm, extruded): the same
    // for its nodes deeper than a horizon under every face.
    let d = deck(
        &charpy(),
        "nodes = mesh(\"geometry/charpy.msh\", unit = mm)",
        "",
    )
    .unwrap();
    let (sim, k) = bulk_moduli(&d);
    let (n, [lo, mid, hi]) = quantiles(&sim, &k, |x| {
        (3.5e-3..51.5e-3).contains(&x[0])
            && (3.5e-3..6.5e-3).contains(&x[1])
            && (3.5e-3..6.5e-3).contains(&x[2])
            && (x[0] - 27.5e-3).abs() > 4e-3
    });
    eprintln!(
        "Charpy mesh, {n} interior nodes: k / k_deck 5 % {lo:.4}, median {mid:.4}, 95 % {hi:.4}"
    );
    assert!(
        n > 100 && (mid - 1.0).abs() < 0.02,
        "median k / k_deck = {mid}"
    );
}
