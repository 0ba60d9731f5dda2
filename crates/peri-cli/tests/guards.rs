//! No silent wrong answers: a run whose state stops being physics ends with exit code 5
//! and says where and why; what would do harm is refused before the first step with its
//! place in the deck; what is merely implausible is warned about; a closed pipe is no
//! panic.

use std::path::{Path, PathBuf};
use std::process::Stdio;

use assert_cmd::Command;

fn peri() -> Command {
    Command::cargo_bin("peri").expect("the peri binary is built for its tests")
}

fn scratch(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("peri-guard-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

/// `peri run --quiet --out DIR DECK`, ready to run.
fn run_in(dir: &Path, deck: &Path) -> Command {
    let mut c = peri();
    c.args(["run", "--quiet", "--out"]).arg(dir).arg(deck);
    c
}

/// `text` written to `dir/name`.
fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

/// A glass bar pulled at one end, with `run` as its run block and `extra` added.
fn bar(dir: &Path, run: &str, extra: &str) -> PathBuf {
    write(
        dir,
        "bar.peri",
        &format!(
            r#"
material glass {{ density = 2200 kg/m^3  bulk_modulus = 14.9 GPa  critical_stretch = 5e-2 }}
body bar {{ material = glass  lattice = cubic(spacing = 1 mm)  horizon = 3 mm  shape = box(min = (0, 0, 0), max = (20 mm, 4 mm, 4 mm)) }}
velocity {{ region = box(min = (-1 m, -1 m, -1 m), max = (1 mm, 1 m, 1 m))  value = (-1 m/s, free, free) }}
{extra}
run {{ {run} }}
output {{ vtk {{ every = 100 steps  to = "out/frames" }}  history {{ every = 10 steps  to = "out/h.csv" }} }}
"#
        ),
    )
}

#[test]
fn a_run_that_blows_up_stops_with_exit_5_a_last_frame_and_the_cause() {
    // A fixed step 3.2 × the stable estimate: before, "done", exit 0, 110 J of kinetic
    // energy from a pull at 1 m/s.
    let dir = scratch("blowup");
    let deck = bar(&dir, "steps = 400  timestep = 1e-6 s", "");
    let out = run_in(&dir, &deck).output().unwrap();
    let e = text(&out.stderr);
    assert_eq!(out.status.code(), Some(5), "{e}");
    for needle in [
        "the run stopped at step",
        "of body `bar`",
        "reference position",
        "the fixed time step is 3.16 × the stable estimate",
        "A last frame and a checkpoint",
    ] {
        assert!(e.contains(needle), "`{needle}` in: {e}");
    }
    // Stopped long before its 400 steps, with the frame of the step it stopped at listed
    // in the collection after the regular ones, and a checkpoint.
    let step: u64 = e
        .split("the run stopped at step ")
        .nth(1)
        .and_then(|s| s.split(' ').next())
        .and_then(|s| s.parse().ok())
        .unwrap();
    assert!(step < 400, "stopped at {step}");
    let pvd = std::fs::read_to_string(dir.join("out/frames/frames.pvd")).unwrap();
    let frames = pvd.matches("<DataSet").count() as u64;
    assert_eq!(frames, step.div_ceil(100) + 1, "{pvd}");
    assert!(dir.join("bar.checkpoint").exists());
    // The same bar at the automatic step runs to the end.
    let deck = bar(&dir, "steps = 400", "");
    run_in(&dir, &deck).assert().success();
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_support_inside_the_body_is_refused_at_its_block() {
    let dir = scratch("support");
    let deck = bar(
        &dir,
        "steps = 10",
        "support floor { shape = half_space(point = (0, 0, 2 mm), normal = z) }",
    );
    let out = peri().arg("check").arg(&deck).output().unwrap();
    let e = text(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{e}");
    assert!(
        e.contains("support `floor` starts inside a body (160 nodes lie within it"),
        "{e}"
    );
    // Underlined where the support is written.
    assert!(e.contains("bar.peri:5:1"), "{e}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn an_impactor_inside_a_support_is_refused_at_its_block() {
    let dir = scratch("impactor-floor");
    let deck = bar(
        &dir,
        "steps = 10",
        "support floor { shape = half_space(point = (0, 0, -1 mm), normal = z) }
impactor ball { shape = sphere(radius = 2 mm)  mass = 1 g  position = (40 mm, 2 mm, 0.5 mm)  velocity = (0, 0, -1 m/s) }",
    );
    let out = peri().arg("check").arg(&deck).output().unwrap();
    let e = text(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{e}");
    assert!(
        e.contains("impactor `ball` starts inside support `floor` (by 5e-4 m)"),
        "{e}"
    );
    assert!(e.contains("bar.peri:6:1"), "{e}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_node_listed_twice_is_refused_naming_both_lines() {
    let dir = scratch("dup");
    std::fs::write(
        dir.join("nodes.csv"),
        "x,y,z,volume\n0,0,0,1e-9\n0.001,0,0,1e-9\n# a comment\n0.002,0,0,1e-9\n0.001,0,0,1e-9\n",
    )
    .unwrap();
    let deck = write(
        &dir,
        "dup.peri",
        r#"
material glass { density = 2200 kg/m^3  bulk_modulus = 14.9 GPa  critical_stretch = 1e-3 }
body row { material = glass  horizon = 3 mm  nodes = file("nodes.csv") }
run { steps = 10 }
"#,
    );
    let out = peri().arg("check").arg(&deck).output().unwrap();
    let e = text(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{e}");
    assert!(
        e.contains("lines 3 and 6 give the") && e.contains("remove one of them"),
        "{e}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_model_too_large_for_the_machine_is_refused_before_it_is_built() {
    // The Hertz deck at 0.05 mm (about 2e10 bond ends, 300 GB): before, `peri check` ate
    // all the memory before saying anything; now it answers at once from the counts. At
    // 0.01 mm (about 37 TB) no machine this runs on has the memory.
    let deck = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../decks/glass-hertz.peri");
    let out = peri()
        .args(["check", "--set", "dx=0.01mm"])
        .arg(&deck)
        .output()
        .unwrap();
    let e = text(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{e}");
    assert!(
        e.contains("the model would need about") && e.contains("--force"),
        "{e}"
    );
}

#[test]
fn implausible_values_are_warned_about_at_their_keys() {
    let dir = scratch("warn");
    let deck = write(
        &dir,
        "warn.peri",
        r#"
material glass { density = 2200 kg/m^3  bulk_modulus = 14.9 Pa  critical_stretch = 5 }
body bar { material = glass  lattice = cubic(spacing = 1 mm)  horizon = 40 mm  shape = box(min = (0, 0, 0), max = (20 mm, 4 mm, 4 mm)) }
run { steps = 100 }
output { vtk { every = 1000 steps  to = "out/frames" } }
"#,
    );
    let out = peri().arg("check").arg(&deck).output().unwrap();
    let e = text(&out.stderr);
    assert!(out.status.success(), "{e}");
    for needle in [
        "a bulk modulus of 1.4900e1 Pa",
        "warn.peri:2:41",
        "a critical stretch of 5.0000",
        "a horizon of 40.000 spacings",
        "`vtk` is written less often than once in the run",
    ] {
        assert!(e.contains(needle), "`{needle}` in: {e}");
    }
    // A sound deck has none.
    let sound = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../decks/glass-hertz.peri");
    let out = peri().arg("check").arg(&sound).output().unwrap();
    assert!(!text(&out.stderr).contains('⚠'), "{}", text(&out.stderr));
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_closed_stdout_or_stderr_ends_quietly() {
    let deck =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../tests/decks/run/three-impacts.peri");
    let exe = assert_cmd::cargo::cargo_bin("peri");
    // `peri check DECK | head -0`: the reader has gone before the first line; and a run
    // whose stdout and stderr both close.
    let dir = scratch("pipe");
    let out = dir.display().to_string();
    let check: Vec<&str> = vec!["check"];
    let run: Vec<&str> = vec!["run", "--set", "dx=2mm", "--out", &out];
    for (args, close_stderr) in [(check, false), (run, true)] {
        let mut child = std::process::Command::new(&exe)
            .args(&args)
            .arg(&deck)
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        drop(child.stdout.take());
        let err = if close_stderr {
            drop(child.stderr.take());
            String::new()
        } else {
            let mut s = String::new();
            std::io::Read::read_to_string(child.stderr.as_mut().unwrap(), &mut s).unwrap();
            s
        };
        let status = child.wait().unwrap();
        assert!(!err.contains("panicked"), "{args:?}: {err}");
        assert_eq!(status.code(), Some(0), "{args:?}: {err}");
    }
    // The run went on to write its outputs.
    assert!(dir.join("out/summary.json").exists());
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn check_reports_the_bonds_a_notch_removed() {
    let dir = scratch("notch");
    let deck = write(
        &dir,
        "notch.peri",
        r#"
let dx = 2 mm
material steel { density = 7800 kg/m^3  bulk_modulus = 160 GPa  critical_stretch = 5e-3 }
body plate {
  material = steel  lattice = cubic(spacing = dx)  horizon = 3.0001 * dx
  shape = difference(box(min = (0, 0, 0), max = (100 mm, 60 mm, 8 mm)),
                     box(min = (0, 29.25 mm, -1 mm), max = (50 mm, 30.75 mm, 9 mm)))
}
run { steps = 10 }
"#,
    );
    let out = peri().arg("check").arg(&deck).output().unwrap();
    let o = text(&out.stdout);
    assert!(out.status.success(), "{}", text(&out.stderr));
    assert!(o.contains("bond ends by notch 1 of body `plate`"), "{o}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn nodes_squeezed_between_an_impactor_and_a_support_run_without_gaining_energy() {
    // A one-layer sheet on a floor under a heavy flat impactor at 2 m/s: the nodes caught
    // between the two penalty springs gained energy with a plain step (0.40 J → 0.51 J
    // by step 2700, nodes at 80 m/s) and the energy guard stopped the run. With contact
    // substeps the run ends, its total energy never above the start's 0.4 J.
    let dir = scratch("squeeze");
    let deck = write(
        &dir,
        "press.peri",
        r#"
material glass { density = 2200 kg/m^3  bulk_modulus = 14.9 GPa  critical_stretch = 2e-3 }
body sheet { material = glass  lattice = cubic(spacing = 1 mm)  horizon = 3.0001 mm  shape = box(min = (0, 0, 0), max = (12 mm, 12 mm, 1 mm)) }
support floor { shape = half_space(point = (0, 0, 0), normal = z) }
impactor press { shape = cylinder(radius = 4 mm, height = 2 mm, axis = z)  mass = 200 g  position = (6 mm, 6 mm, 2.1 mm)  velocity = (0, 0, -2 m/s) }
run { steps = 3000  contact = true }
output { history { every = 20 steps  to = "out/history.csv" } }
"#,
    );
    let out = run_in(&dir, &deck).output().unwrap();
    assert!(out.status.success(), "{}", text(&out.stderr));
    let h = std::fs::read_to_string(dir.join("out/history.csv")).unwrap();
    let header: Vec<&str> = h.lines().next().unwrap().split(',').collect();
    let col = |name: &str| header.iter().position(|c| *c == name).unwrap();
    let (total, vz) = (col("total_energy_J"), col("press_vz_m_s"));
    let rows: Vec<Vec<f64>> = h
        .lines()
        .skip(1)
        .map(|l| l.split(',').map(|c| c.parse().unwrap()).collect())
        .collect();
    assert_eq!(rows.last().unwrap()[col("step")], 3000.0);
    let highest = rows.iter().map(|r| r[total]).fold(0.0, f64::max);
    assert!(highest <= 0.4 * (1.0 + 1e-4), "{highest} J");
    assert!(rows.last().unwrap()[vz] > 1.8, "the press went back up");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn energy_that_appears_from_nowhere_stops_the_run() {
    // A fixed step 2 × the stable estimate: too short for a node to run away (the speed
    // limit is ten spacings a step) before the total energy passes 1.1 × what the model
    // was given, which the energy check catches at its first sample.
    let dir = scratch("energy");
    let deck = bar(&dir, "steps = 3000  timestep = 6.4e-7 s", "");
    let out = run_in(&dir, &deck).output().unwrap();
    let e = text(&out.stderr);
    assert_eq!(out.status.code(), Some(5), "{e}");
    for needle in [
        "the run stopped at step 20 ",
        "the energy rose to",
        "above the",
        "the fixed time step is 2.03 × the stable estimate",
    ] {
        assert!(e.contains(needle), "`{needle}` in: {e}");
    }
    std::fs::remove_dir_all(&dir).unwrap();
}
