//! Distributed runs under a real `mpirun`: `peri` built with `--features mpi` (into a
//! target directory of its own), run on 2 and 3 ranks, against the same deck run by one
//! process through the CLI's runner. The summaries, impact tables, histories and frames
//! must be the same bits; a `.pvtu` must open in VTK's own reader; bad rank counts and
//! checkpoints of another rank count must be refused with a message, never hang.
//!
//! Where Open MPI is missing the tests are skipped with a note, unless
//! `PERI_REQUIRE_MPI=1` (as CI sets) makes that a failure.

mod support;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::OnceLock;

use peri_cli::runner::{self, RunOptions};
use peri_vtk::read::{read_frame, read_pvtu, FrameData};
use serde_json::Value;
use support::{broken_plugins, build, cargo, workspace};

/// `peri` built with MPI, or `None` (with a note) where MPI is missing and not required.
fn mpi_peri() -> Option<&'static Path> {
    static BIN: OnceLock<Option<PathBuf>> = OnceLock::new();
    BIN.get_or_init(|| {
        let required = std::env::var("PERI_REQUIRE_MPI").is_ok_and(|v| v == "1");
        let have = Command::new("mpirun").arg("--version").output().is_ok()
            && Path::new("/usr/include/x86_64-linux-gnu/openmpi").exists()
            || Command::new("mpicc").arg("-showme").output().is_ok();
        if !have {
            assert!(
                !required,
                "PERI_REQUIRE_MPI=1 but Open MPI is missing: apt-get install libopenmpi-dev openmpi-bin libclang-dev"
            );
            eprintln!("Open MPI not installed: MPI tests skipped");
            return None;
        }
        let target = workspace().join("target/mpi-tests");
        build(
            cargo()
                .current_dir(workspace())
                .env("CARGO_TARGET_DIR", &target)
                .args(["build", "--release", "-q", "-p", "peri-cli", "--features", "mpi"]),
        );
        Some(target.join("release/peri"))
    })
    .as_deref()
}

/// `mpirun -np RANKS PERI ARGS…`, one thread a rank, killed after 5 minutes (a hang
/// fails the test rather than the CI job).
fn mpirun(peri: &Path, ranks: usize, args: &[&str]) -> Output {
    Command::new("timeout")
        .args([
            "300",
            "mpirun",
            "--allow-run-as-root",
            "--oversubscribe",
            "-np",
        ])
        .arg(ranks.to_string())
        .arg(peri)
        .args(args)
        .env("OMPI_MCA_rmaps_base_oversubscribe", "1")
        .output()
        .expect("mpirun starts")
}

fn scratch(name: &str) -> PathBuf {
    support::scratch("mpi", name)
}

/// Runs `deck` (with `sets`) on one process through the runner, into `out`, with its
/// summary also at `out/summary.json`.
fn run_alone(deck: &Path, sets: &[&str], out: &Path) {
    let ov: Vec<peri_deck::Override> = sets.iter().map(|s| s.parse().unwrap()).collect();
    let host = peri_cli::plugin_host::Host::new();
    let checked =
        peri_deck::load_with(deck, &ov, &host).unwrap_or_else(|e| panic!("{}", e.render()));
    let opt = RunOptions {
        threads: 2,
        quiet: true,
        out_dir: Some(out.to_owned()),
        summary: Some(out.join("summary.json")),
        ..Default::default()
    };
    runner::run(&checked, deck, &opt)
        .unwrap_or_else(|e| panic!("{}: the run failed: {e:?}", deck.display()));
}

/// Runs `deck` on `ranks` ranks into `out`; panics with the output unless it succeeds.
fn run_ranks(peri: &Path, ranks: usize, deck: &Path, sets: &[&str], extra: &[&str]) -> Output {
    let mut args = vec!["run", deck.to_str().unwrap(), "--threads", "1"];
    for s in sets {
        args.extend(["--set", s]);
    }
    args.extend(extra);
    let o = mpirun(peri, ranks, &args);
    assert!(
        o.status.success(),
        "mpirun -np {ranks} failed:\n{}\n{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
    o
}

/// The summary without what may differ: wall-clock timing, ranks, threads.
fn physics(summary: &Path) -> Value {
    let text = std::fs::read_to_string(summary).unwrap();
    let mut v: Value = serde_json::from_str(&text).unwrap();
    let o = v.as_object_mut().unwrap();
    for k in ["timing", "ranks", "threads"] {
        o.remove(k);
    }
    v
}

/// A frame's nodes by global number: position bits and every field's value bits.
fn by_id(f: &FrameData) -> BTreeMap<u64, Vec<u64>> {
    let ids = f.scalar("node_id").expect("frames carry node_id");
    (0..ids.len())
        .map(|i| {
            let mut bits: Vec<u64> = f.points[i].iter().map(|x| x.to_bits()).collect();
            for (k, v) in f.fields.values() {
                bits.extend(v[k * i..k * (i + 1)].iter().map(|x| x.to_bits()));
            }
            (ids[i] as u64, bits)
        })
        .collect()
}

fn three_impacts() -> PathBuf {
    workspace().join("tests/decks/run/three-impacts.peri")
}

#[test]
fn two_and_three_ranks_give_the_bits_of_one_process() {
    let Some(peri) = mpi_peri() else { return };
    let deck = three_impacts();
    let alone = scratch("alone");
    run_alone(&deck, &[], &alone);
    let one = alone.join("out");
    let s1 = physics(&one.join("summary.json"));
    assert_eq!(s1["impacts"].as_array().unwrap().len(), 3);
    assert!(
        s1["broken_bond_ends"].as_u64().unwrap() > 100,
        "the block must fracture"
    );
    for ranks in [2, 3] {
        let dir = scratch(&format!("ranks{ranks}"));
        run_ranks(peri, ranks, &deck, &[], &["--out", dir.to_str().unwrap()]);
        let many = dir.join("out");
        let s = physics(&many.join("summary.json"));
        assert_eq!(s, s1, "{ranks} ranks: the summary must be one process's");
        let raw: Value =
            serde_json::from_str(&std::fs::read_to_string(many.join("summary.json")).unwrap())
                .unwrap();
        assert_eq!(raw["ranks"], ranks);
        for table in ["impacts.csv", "history.csv"] {
            assert_eq!(
                std::fs::read_to_string(one.join(table)).unwrap(),
                std::fs::read_to_string(many.join(table)).unwrap(),
                "{ranks} ranks: {table} differs"
            );
        }
        // Frames 0..6 (every 500 of 3000 steps): the pieces together are the serial
        // frame, node for node, bit for bit.
        for k in 0..=6 {
            let serial = read_frame(&one.join(format!("frames/frames_{k:06}.vtu"))).unwrap();
            let pvtu = many.join(format!("frames/frames_{k:06}.pvtu"));
            let pieces = read_pvtu(&pvtu).unwrap();
            assert_eq!(pieces.points.len(), serial.points.len());
            assert!(
                by_id(&pieces) == by_id(&serial),
                "{ranks} ranks: frame {k} differs from one process's"
            );
        }
        let pvd = std::fs::read_to_string(many.join("frames/frames.pvd")).unwrap();
        assert_eq!(pvd.matches(".pvtu").count(), 7);
        assert_eq!(pvd.matches("_rigid_").count(), 7);
        check_pvtu_with_vtk(&many.join("frames/frames_000006.pvtu"), ranks);
    }
}

/// Opens a `.pvtu` with VTK's own parallel reader (python3-vtk9) and checks that it is
/// one dataset of every node, each once, with damage in [0, 1]. Skipped where VTK for
/// Python is missing, unless `PERI_REQUIRE_VTK_PYTHON=1`.
fn check_pvtu_with_vtk(pvtu: &Path, ranks: usize) {
    let script = r#"
import sys, vtk
from vtk.util.numpy_support import vtk_to_numpy
r = vtk.vtkXMLPUnstructuredGridReader()
r.SetFileName(sys.argv[1])
r.Update()
assert r.GetNumberOfPieces() == int(sys.argv[2]), r.GetNumberOfPieces()
g = r.GetOutput()
n = g.GetNumberOfPoints()
ids = vtk_to_numpy(g.GetPointData().GetArray("node_id"))
assert len(ids) == n and len(set(ids.tolist())) == n and ids.min() == 0 and ids.max() == n - 1
d = vtk_to_numpy(g.GetPointData().GetArray("damage"))
assert 0.0 <= d.min() and d.max() <= 1.0 and d.max() > 0.0
assert g.GetNumberOfCells() == n
print("pvtu ok", n)
"#;
    let out = Command::new("/usr/bin/python3")
        .args(["-c", script, pvtu.to_str().unwrap(), &ranks.to_string()])
        .output();
    let required = std::env::var("PERI_REQUIRE_VTK_PYTHON").is_ok_and(|v| v == "1");
    match out {
        Ok(o) if o.status.success() => {
            assert!(String::from_utf8_lossy(&o.stdout).contains("pvtu ok"))
        }
        Ok(o) if !required && String::from_utf8_lossy(&o.stderr).contains("No module named") => {
            eprintln!("VTK for Python not installed: .pvtu reader check skipped")
        }
        Ok(o) => panic!(
            "VTK's reader refused {}:\n{}",
            pvtu.display(),
            String::from_utf8_lossy(&o.stderr)
        ),
        Err(e) if !required => eprintln!("no /usr/bin/python3 ({e}): reader check skipped"),
        Err(e) => panic!("cannot run /usr/bin/python3: {e}"),
    }
}

#[test]
fn a_relaxed_rest_between_impacts_gives_the_bits_of_one_process_on_two_ranks() {
    let Some(peri) = mpi_peri() else { return };
    // The three impacts with the block relaxed to equilibrium between them: the
    // relaxation's norms and quotients are exact sums over the ranks.
    let text = std::fs::read_to_string(three_impacts()).unwrap();
    let text = text.replace(
        "  impacts  = 3",
        "  impacts  = 3\n  rest     = relax(tolerance = 1e-6)",
    );
    assert!(text.contains("relax("));
    let root = scratch("relaxed-rest");
    let deck = root.join("relaxed-rest.peri");
    std::fs::write(&deck, text).unwrap();
    let alone = root.join("alone");
    run_alone(&deck, &[], &alone);
    let s1 = physics(&alone.join("out/summary.json"));
    assert_eq!(s1["impacts"].as_array().unwrap().len(), 3);
    assert!(s1["relaxation"]["iterations"].as_u64().unwrap() > 0);
    let many = root.join("ranks");
    run_ranks(peri, 2, &deck, &[], &["--out", many.to_str().unwrap()]);
    assert_eq!(
        physics(&many.join("out/summary.json")),
        s1,
        "two ranks differ from one process"
    );
}

#[test]
fn a_crack_runs_across_rank_boundaries_as_on_one_process() {
    let Some(peri) = mpi_peri() else { return };
    let deck = workspace().join("decks/precracked-plate.peri");
    let sets = ["dx=2mm"];
    let alone = scratch("plate-alone");
    run_alone(&deck, &sets, &alone);
    // Three ranks: bisection by bond ends cuts the 100 mm plate near x = 33 mm, through
    // the pre-crack (0..50 mm), and near x = 67 mm, where the running crack must cross.
    let dir = scratch("plate-ranks");
    run_ranks(peri, 3, &deck, &sets, &["--out", dir.to_str().unwrap()]);
    let (one, many) = (alone.join("out/plate"), dir.join("out/plate"));
    assert_eq!(
        physics(&one.join("summary.json")),
        physics(&many.join("summary.json"))
    );
    assert_eq!(
        std::fs::read_to_string(one.join("history.csv")).unwrap(),
        std::fs::read_to_string(many.join("history.csv")).unwrap()
    );
    // The last frame: the pre-crack's faces lie in rank 0 (its bonds were never made, so
    // they show no damage); the running crack is broken material in ranks 1 and 2.
    let last = std::fs::read_dir(&many)
        .unwrap()
        .filter_map(|e| e.ok()?.file_name().into_string().ok())
        .filter(|f| f.ends_with(".pvtu"))
        .max()
        .unwrap();
    let stem = last.trim_end_matches(".pvtu");
    let mut cut = Vec::new();
    for r in 0..3 {
        let piece = read_frame(&many.join(format!("{stem}_p{r}.vtu"))).unwrap();
        let damage = piece.scalar("damage").unwrap();
        let xs: Vec<f64> = piece.points.iter().map(|p| p[0]).collect();
        let on_crack = (0..xs.len())
            .filter(|&i| damage[i] > 0.5 && (piece.points[i][1] - 0.020).abs() < 0.005)
            .count();
        assert!(
            r == 0 || on_crack > 0,
            "rank {r} holds no part of the crack"
        );
        cut.push((
            xs.iter().cloned().fold(f64::INFINITY, f64::min),
            xs.iter().cloned().fold(f64::NEG_INFINITY, f64::max),
        ));
    }
    // The ranks are slabs along x, the first ending inside the pre-crack.
    assert!(
        cut[0].1 > 0.02 && cut[0].1 < 0.045,
        "rank 0 spans {:?}",
        cut[0]
    );
}

#[test]
fn periodic_images_across_ranks_give_the_bits_of_one_process() {
    let Some(peri) = mpi_peri() else { return };
    // The bar is periodic across its section: on three ranks (slabs along the bar) every
    // rank holds images of its own nodes and of its neighbours' ghosts.
    let deck = workspace().join("decks/wave-in-a-bar.peri");
    let sets = ["dx=2mm"];
    let alone = scratch("bar-alone");
    run_alone(&deck, &sets, &alone);
    let dir = scratch("bar-ranks");
    let summary = dir.join("summary.json");
    let (d, s) = (dir.to_str().unwrap(), summary.to_str().unwrap());
    run_ranks(peri, 3, &deck, &sets, &["--out", d, "--summary", s]);
    let p1 = physics(&alone.join("summary.json"));
    assert!(p1["energies"]["kinetic_J"].as_f64().unwrap() > 0.0);
    assert_eq!(p1, physics(&summary));
    assert_eq!(
        std::fs::read_to_string(alone.join("out/bar/history.csv")).unwrap(),
        std::fs::read_to_string(dir.join("out/bar/history.csv")).unwrap()
    );
}

#[test]
fn lps_across_ranks_gives_the_bits_of_one_process() {
    let Some(peri) = mpi_peri() else { return };
    // The dilatation of other ranks' nodes is exchanged every step, their weighted
    // volumes once: the periodic bar on three ranks (images of ghosts), and the three
    // impacts (breaking, contact, an impactor) on two, both in LPS, and in the LPS
    // plugin.
    let dir = scratch("lps");
    // And the LPS plugin (ABI v2), whose node state goes to the ghosts as θ does.
    let plugin = format!(
        "model = plugin(\"{}\", bulk_modulus = 14.9 GPa, shear_modulus = 11.175 GPa, critical_stretch = 2.5e-3)  bulk_modulus = 14.9 GPa ",
        support::plugin_dir()
            .join(peri_plugin::host::file_name("lps"))
            .display()
    );
    let cases = [
        (
            "decks/wave-in-a-bar.peri",
            "  bulk_modulus = 14.9 GPa\n",
            "  bulk_modulus = 14.9 GPa\n  model = lps\n  poisson_ratio = 0.3\n",
            3,
            vec!["dx=2mm"],
        ),
        (
            "tests/decks/run/three-impacts.peri",
            "bulk_modulus = 14.9 GPa ",
            "bulk_modulus = 14.9 GPa  model = lps  poisson_ratio = 0.2  influence = inverse ",
            2,
            vec![],
        ),
        (
            "tests/decks/run/three-impacts.peri",
            "bulk_modulus = 14.9 GPa  critical_stretch = 2.5e-3 ",
            &plugin[..],
            2,
            vec![],
        ),
    ];
    for (k, (file, from, to, ranks, sets)) in cases.into_iter().enumerate() {
        let text = std::fs::read_to_string(workspace().join(file)).unwrap();
        let lps = text.replacen(from, to, 1);
        assert_ne!(lps, text, "{file}");
        let deck = dir.join(format!("lps-{k}.peri"));
        std::fs::write(&deck, lps).unwrap();
        let alone = dir.join(format!("alone-{k}"));
        run_alone(&deck, &sets, &alone);
        let many = dir.join(format!("ranks-{k}"));
        let summary = many.join("summary.json");
        let (d, s) = (many.to_str().unwrap(), summary.to_str().unwrap());
        run_ranks(peri, ranks, &deck, &sets, &["--out", d, "--summary", s]);
        let p1 = physics(&alone.join("summary.json"));
        assert!(
            p1["energies"]["kinetic_J"].as_f64().unwrap() > 0.0,
            "{file}"
        );
        assert_eq!(p1, physics(&summary), "{file} on {ranks} ranks");
    }
}

#[test]
fn the_surface_correction_across_ranks_gives_the_bits_of_one_process() {
    let Some(peri) = mpi_peri() else { return };
    // Each rank builds the families of its own nodes only; the correction needs the
    // ghosts' families too, which it builds for their factor and drops.
    let dir = scratch("surface");
    let deck = dir.join("corrected.peri");
    let text = std::fs::read_to_string(three_impacts()).unwrap();
    let corrected = text.replace(
        "run { steps = 3000  contact = true }",
        "run { steps = 3000  contact = true  surface_correction = true }",
    );
    assert_ne!(corrected, text);
    std::fs::write(&deck, corrected).unwrap();
    let alone = dir.join("alone");
    run_alone(&deck, &[], &alone);
    let many = dir.join("ranks");
    run_ranks(peri, 2, &deck, &[], &["--out", many.to_str().unwrap()]);
    let (s1, s2) = (
        physics(&alone.join("out/summary.json")),
        physics(&many.join("out/summary.json")),
    );
    assert_eq!(s1, s2);
    // It did correct: the uncorrected deck breaks another number of bonds.
    let plain = scratch("surface-plain");
    run_alone(&three_impacts(), &[], &plain);
    assert_ne!(
        physics(&plain.join("out/summary.json"))["broken_bond_ends"],
        s1["broken_bond_ends"]
    );
}

#[test]
fn a_checkpoint_resumes_on_its_rank_count_and_is_refused_on_another() {
    let Some(peri) = mpi_peri() else { return };
    let deck = three_impacts();
    let d = deck.to_str().unwrap();
    let full = scratch("ckpt-full");
    run_ranks(peri, 2, &deck, &[], &["--out", full.to_str().unwrap()]);
    let part = scratch("ckpt-part");
    let ck = part.join("run.checkpoint");
    let cks = ck.to_str().unwrap();
    let out = part.to_str().unwrap();
    run_ranks(
        peri,
        2,
        &deck,
        &[],
        &[
            "--out",
            out,
            "--checkpoint-every",
            "1300",
            "--checkpoint",
            cks,
        ],
    );
    assert!(
        part.join("run.checkpoint.r0of2").exists() && part.join("run.checkpoint.r1of2").exists()
    );
    assert!(!ck.exists());
    // From step 2600 to the end, on the same two ranks: the same bits as without a stop.
    run_ranks(peri, 2, &deck, &[], &["--out", out, "--resume", cks]);
    assert_eq!(
        physics(&full.join("out/summary.json")),
        physics(&part.join("out/summary.json"))
    );
    assert_eq!(
        std::fs::read_to_string(full.join("out/impacts.csv")).unwrap(),
        std::fs::read_to_string(part.join("out/impacts.csv")).unwrap()
    );
    // On three ranks: refused, saying how it was written; nothing hangs.
    let o = mpirun(
        peri,
        3,
        &["run", d, "--out", out, "--resume", cks, "--threads", "1"],
    );
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(
        o.status.code().map(|c| c != 0 && c != 124),
        Some(true),
        "{err}"
    );
    assert!(err.contains("2 ranks"), "{err}");
    assert_eq!(
        err.matches("error:").count(),
        1,
        "one message, from rank 0: {err}"
    );
    // On one process: refused too.
    let checked = peri_deck::load(&deck, &[]).unwrap();
    let opt = RunOptions {
        quiet: true,
        out_dir: Some(part.clone()),
        resume: Some(ck.clone()),
        ..Default::default()
    };
    let e = runner::run(&checked, &deck, &opt).unwrap_err();
    assert!(format!("{e:?}").contains("mpirun -np 2"), "{e:?}");
}

#[test]
fn more_ranks_than_nodes_are_refused_with_one_message() {
    let Some(peri) = mpi_peri() else { return };
    let dir = scratch("bad");
    let deck = dir.join("two-nodes.peri");
    std::fs::write(
        &deck,
        "material m { density = 1000 kg/m^3  bulk_modulus = 1 GPa  critical_stretch = 0.01 }\n\
         body b { material = m  lattice = cubic(spacing = 1 mm)  horizon = 1.5 mm\n\
                  shape = box(min = (0, 0, 0), max = (2 mm, 1 mm, 1 mm)) }\n\
         run { steps = 10 }\n",
    )
    .unwrap();
    let d = deck.to_str().unwrap();
    let o = mpirun(peri, 3, &["run", d, "--out", dir.to_str().unwrap()]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(
        o.status.code().map(|c| c != 0 && c != 124),
        Some(true),
        "{err}"
    );
    assert!(
        err.contains("cannot split the model over 3 MPI ranks") && err.contains("at most 2 ranks"),
        "{err}"
    );
    assert_eq!(
        err.matches("cannot split").count(),
        1,
        "one message, from rank 0: {err}"
    );
    // Two ranks for two nodes is fine.
    run_ranks(peri, 2, &deck, &[], &["--out", dir.to_str().unwrap()]);
    // Periodic images and contact together are not split (yet): said, not hung.
    let bar = std::fs::read_to_string(workspace().join("decks/wave-in-a-bar.peri")).unwrap();
    let with_contact = dir.join("bar-contact.peri");
    std::fs::write(
        &with_contact,
        bar.replace(
            "run    { duration = 40 us }",
            "run { duration = 40 us  contact = true }",
        ),
    )
    .unwrap();
    let o = mpirun(
        peri,
        2,
        &[
            "run",
            with_contact.to_str().unwrap(),
            "--set",
            "dx=2mm",
            "--out",
            dir.to_str().unwrap(),
        ],
    );
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("periodic boundaries and node"), "{err}");
}

/// A bar of the broken plugin `plugin`'s material struck near its far end (so the
/// plugin first misbehaves in rank 1's half), run on 2 ranks of one thread; its directory
/// and how the job ended.
fn struck_bar_on_two_ranks(peri: &Path, plugin: &str) -> (PathBuf, Output) {
    let lib = broken_plugins().join(peri_plugin::host::file_name(plugin));
    let dir = scratch(plugin);
    let deck = dir.join("bar.peri");
    std::fs::write(
        &deck,
        format!(
            "material m {{ model = plugin(\"{}\")  density = 2200 kg/m^3  bulk_modulus = 14.9 GPa }}\n\
             body bar {{ material = m  lattice = cubic(spacing = 1 mm)  horizon = 3 mm\n\
                         shape = box(min = (0, 0, 0), max = (40 mm, 8 mm, 8 mm)) }}\n\
             impactor ball {{ shape = sphere(radius = 2 mm)  mass = 1 g  position = (36 mm, 4 mm, 9.6 mm)\n\
                              velocity = (0, 0, -20 m/s) }}\n\
             run {{ duration = 30 us }}\n\
             output {{ history {{ every = 5 steps  to = \"out/history.csv\" }}  summary {{ to = \"out/summary.json\" }} }}\n",
            lib.display()
        ),
    )
    .unwrap();
    let o = mpirun(
        peri,
        2,
        &[
            "run",
            deck.to_str().unwrap(),
            "--out",
            dir.to_str().unwrap(),
            "--threads",
            "1",
        ],
    );
    (dir, o)
}

#[test]
fn a_plugin_failing_on_one_rank_stops_every_rank_with_its_reason() {
    let Some(peri) = mpi_peri() else { return };
    // A bar struck near its far end: the plugin (which panics past a stretch of 1e-4)
    // first fails in rank 1's half, and rank 0 must stop with it and say why.
    let (dir, o) = struck_bar_on_two_ranks(peri, "panicky");
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(
        o.status.code(),
        Some(3),
        "a plugin error, not a hang or an abort: {err}"
    );
    assert!(
        err.contains("rank 1: ") && err.contains("too much for me"),
        "{err}"
    );
    assert_eq!(
        err.matches("error:").count(),
        1,
        "one message, from rank 0: {err}"
    );
    // What was written up to the failure is complete.
    let history = std::fs::read_to_string(dir.join("out/history.csv")).unwrap();
    assert!(history.lines().count() >= 2, "{history}");
    assert!(dir.join("out/summary.json").exists());
}

#[test]
fn a_state_gone_bad_on_one_rank_stops_every_rank_with_exit_5() {
    let Some(peri) = mpi_peri() else { return };
    // A bar struck near its far end: the plugin (NaN past a stretch of 1e-4) first
    // poisons rank 1's half; the guard's reduction stops both ranks at the same step.
    let (dir, o) = struck_bar_on_two_ranks(peri, "nan");
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(5), "a fault, not a hang: {err}");
    assert!(
        err.contains("not finite") && err.contains("the bond law `nan`"),
        "{err}"
    );
    assert_eq!(err.matches("error:").count(), 1, "one message: {err}");
    // Each rank wrote its piece of the checkpoint.
    for r in 0..2 {
        let ckpt = dir.join(format!("bar.checkpoint.r{r}of2"));
        assert!(ckpt.exists(), "{}", ckpt.display());
    }
}

#[test]
fn every_deck_in_decks_gives_one_process_bits_on_two_ranks() {
    let Some(peri) = mpi_peri() else { return };
    // At the coarse settings of decks/coarse.list: plugin laws (Charpy), fatigue, rests
    // between impacts, supports, pre-cracks, periodic axes and contact, each on two
    // ranks against one process.
    let root = scratch("decks");
    // The meshes and surfaces the decks read, beside the copies.
    std::os::unix::fs::symlink(workspace().join("decks/geometry"), root.join("geometry")).unwrap();
    for d in peri_tests::coarse_list().unwrap() {
        let text = support::with_built_plugins(
            &std::fs::read_to_string(workspace().join("decks").join(&d.file)).unwrap(),
        );
        let stem = d.file.trim_end_matches(".peri");
        let deck = root.join(&d.file);
        std::fs::write(&deck, text).unwrap();
        let sets: Vec<&str> = d.sets.iter().map(String::as_str).collect();
        let alone = root.join(format!("{stem}-alone"));
        run_alone(&deck, &sets, &alone);
        let many = root.join(format!("{stem}-ranks"));
        let summary = many.join("summary.json");
        let (m, s) = (many.to_str().unwrap(), summary.to_str().unwrap());
        run_ranks(peri, 2, &deck, &sets, &["--out", m, "--summary", s]);
        assert_eq!(
            physics(&alone.join("summary.json")),
            physics(&summary),
            "{}: two ranks differ from one process",
            d.file
        );
        eprintln!("{}: the same on two ranks", d.file);
    }
}

/// Every file under `dir` with its bytes, by path relative to `dir`, sorted.
fn tree(dir: &Path) -> Vec<(PathBuf, Vec<u8>)> {
    let mut out = Vec::new();
    let mut todo = vec![dir.to_owned()];
    while let Some(d) = todo.pop() {
        for e in std::fs::read_dir(&d).unwrap().flatten() {
            let p = e.path();
            if p.is_dir() {
                todo.push(p);
            } else {
                out.push((
                    p.strip_prefix(dir).unwrap().to_owned(),
                    std::fs::read(&p).unwrap(),
                ));
            }
        }
    }
    out.sort();
    out
}

/// The processes whose command line holds `needle`, but for `except` (mpirun itself).
fn processes_with(needle: &str, except: u32) -> Vec<u32> {
    std::fs::read_dir("/proc")
        .unwrap()
        .flatten()
        .filter_map(|e| e.file_name().to_str()?.parse::<u32>().ok())
        .filter(|&pid| pid != except)
        .filter(|pid| {
            std::fs::read(format!("/proc/{pid}/cmdline")).is_ok_and(|c| {
                let c = String::from_utf8_lossy(&c);
                c.contains(needle) && c.split('\0').next().is_some_and(|a| a.ends_with("/peri"))
            })
        })
        .collect()
}

#[test]
fn one_rank_killed_ends_the_job_with_a_message_and_it_resumes_to_the_same_bytes() {
    let Some(peri) = mpi_peri() else { return };
    let deck_text = r#"
material glass { density = 2200 kg/m^3  bulk_modulus = 14.9 GPa  critical_stretch = 2e-3 }
body block { material = glass  lattice = cubic(spacing = 1 mm)  horizon = 3.0001 mm
             shape = box(min = (0, 0, 0), max = (16 mm, 12 mm, 6 mm)) }
impactor ball { shape = sphere(radius = 3 mm)  mass = 2 g  position = (8 mm, 6 mm, 9.01 mm)
                velocity = (0, 0, -30 m/s) }
run { steps = 2000  contact = true }
output {
  vtk     { every = 50 steps  to = "out/frames"  fields = (displacement, damage) }
  history { every = 10 steps  to = "out/history.csv" }
}
"#;
    let root = scratch("rank-kill");
    let (reference, killed) = (root.join("reference"), root.join("killed"));
    for d in [&reference, &killed] {
        std::fs::create_dir_all(d).unwrap();
        std::fs::write(d.join("kill.peri"), deck_text).unwrap();
    }
    let args = |d: &Path| -> Vec<String> {
        [
            "run",
            d.join("kill.peri").to_str().unwrap(),
            "--threads",
            "1",
            "--quiet",
            "--checkpoint-every",
            "50",
            "--keep-checkpoints",
            "2",
            "--out",
            d.to_str().unwrap(),
        ]
        .map(String::from)
        .to_vec()
    };
    let o = mpirun(
        peri,
        2,
        &args(&reference)
            .iter()
            .map(String::as_str)
            .collect::<Vec<_>>(),
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    // The same job, one rank killed with SIGKILL once both ranks have committed a
    // checkpoint (watched for, not timed: a guess from the reference's wall time misses
    // when the machine's load changes between the two jobs).
    let mut job = Command::new("mpirun")
        .args(["--allow-run-as-root", "--oversubscribe", "-np", "2"])
        .arg(peri)
        .args(args(&killed))
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let needle = killed.join("kill.peri").display().to_string();
    let saved = |r: usize| killed.join(format!("kill.checkpoint.r{r}of2")).exists();
    let watching = std::time::Instant::now();
    let ranks = loop {
        let ranks = processes_with(&needle, job.id());
        if ranks.len() == 2 && saved(0) && saved(1) {
            break ranks;
        }
        assert!(
            job.try_wait().unwrap().is_none(),
            "the job ended before it could be killed (rank processes {ranks:?})"
        );
        assert!(
            watching.elapsed() < std::time::Duration::from_secs(120),
            "no checkpoint after 120 s"
        );
        std::thread::sleep(std::time::Duration::from_millis(5));
    };
    Command::new("kill")
        .args(["-KILL", &ranks[1].to_string()])
        .status()
        .unwrap();
    let deadline = std::time::Instant::now() + std::time::Duration::from_secs(120);
    while job.try_wait().unwrap().is_none() {
        assert!(
            std::time::Instant::now() < deadline,
            "the job hangs with one rank killed"
        );
        std::thread::sleep(std::time::Duration::from_millis(50));
    }
    let out = job.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "{err}");
    assert!(
        err.contains("signal 9") || err.contains("Killed"),
        "mpirun says why: {err}"
    );
    assert!(
        processes_with(&needle, 0).is_empty(),
        "a rank outlived the job"
    );
    // Resumed on two ranks from what is on disk: the same bytes as never stopping.
    let ck = killed.join("kill.checkpoint");
    assert!(saved(0) && saved(1), "no checkpoint on disk");
    let mut resume = args(&killed);
    resume.extend(["--resume".into(), ck.display().to_string()]);
    let o = mpirun(
        peri,
        2,
        &resume.iter().map(String::as_str).collect::<Vec<_>>(),
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let (want, got) = (tree(&reference.join("out")), tree(&killed.join("out")));
    let names = |v: &[(PathBuf, Vec<u8>)]| v.iter().map(|(p, _)| p.clone()).collect::<Vec<_>>();
    assert_eq!(names(&got), names(&want));
    for ((p, a), (_, b)) in got.iter().zip(&want) {
        assert!(
            a == b,
            "{} differs from the uninterrupted job's",
            p.display()
        );
    }
    std::fs::remove_dir_all(&root).unwrap();
}
