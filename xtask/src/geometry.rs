//! `cargo xtask geometry`: rewrites the geometry files the decks and tests read. The
//! surfaces come from the generator in `peri_tests::geometry` (a torus for the ring deck);
//! the meshes from Gmsh (`gmsh` on PATH; Debian's package) and the `.geo` scripts beside
//! them, in the formats the tests compare.

use std::process::Command;

use crate::{root, run_in_root};

/// Gmsh runs: script, output, extra arguments.
const MESHES: &[(&str, &str, &[&str])] = &[
    (
        "decks/geometry/charpy.geo",
        "decks/geometry/charpy.msh",
        &["-format", "msh41", "-bin"],
    ),
    (
        "decks/geometry/charpy.geo",
        "decks/geometry/charpy-2mm.msh",
        &[
            "-format",
            "msh41",
            "-bin",
            "-setnumber",
            "h",
            "2.3",
            "-setnumber",
            "layers",
            "5",
        ],
    ),
    (
        "tests/data/geometry/bar.geo",
        "tests/data/geometry/bar-41.msh",
        &["-format", "msh41"],
    ),
    (
        "tests/data/geometry/bar.geo",
        "tests/data/geometry/bar-41-bin.msh",
        &["-format", "msh41", "-bin"],
    ),
    (
        "tests/data/geometry/bar.geo",
        "tests/data/geometry/bar-22.msh",
        &["-format", "msh22"],
    ),
    (
        "tests/data/geometry/bar.geo",
        "tests/data/geometry/bar-22-bin.msh",
        &["-format", "msh22", "-bin"],
    ),
];

/// Writes the surfaces, then the meshes where Gmsh is found.
pub fn run() -> Result<(), String> {
    // The ring of decks/glass-ring.peri: R = 12 mm, r = 4 mm, 96 × 32 steps.
    let ring = peri_tests::geometry::torus(12.0, 4.0, 96, 32);
    let path = root().join("decks/geometry/ring.stl");
    peri_tests::geometry::write_stl_binary(&path, &ring)
        .map_err(|e| format!("{}: {e}", path.display()))?;
    println!("wrote {} ({} triangles)", path.display(), ring.1.len());
    if Command::new("gmsh").arg("--version").output().is_err() {
        eprintln!("(no gmsh here: the meshes are left as they are; apt-get install gmsh)");
        return Ok(());
    }
    for (geo, out, args) in MESHES {
        run_in_root(
            Command::new("gmsh")
                .args(["-3", geo, "-o", out, "-v", "2"])
                .args(*args),
        )?;
        println!("wrote {out}");
    }
    Ok(())
}
