//! The `peri` program as a user runs it: exit codes, messages, outputs, checkpoints.

use std::path::{Path, PathBuf};
use std::process::Stdio;
use std::time::{Duration, Instant};

use assert_cmd::Command;

fn peri() -> Command {
    Command::cargo_bin("peri").expect("the peri binary is built for its tests")
}

fn deck() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../tests/decks/run/three-impacts.peri")
}

fn scratch(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("peri-cli-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// `peri run --quiet --out OUT --resume CHECKPOINT DECK`.
fn resume(out: &Path, checkpoint: &Path, deck: &Path) -> Command {
    let mut c = peri();
    c.args(["run", "--quiet", "--out"])
        .arg(out)
        .arg("--resume")
        .arg(checkpoint)
        .arg(deck);
    c
}

fn summary(dir: &Path) -> serde_json::Value {
    let mut v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("out/summary.json")).unwrap())
            .unwrap();
    v["timing"] = serde_json::Value::Null;
    v
}

fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

#[test]
fn a_run_writes_its_outputs_and_a_resumed_one_ends_identically() {
    let (whole, parts) = (scratch("whole"), scratch("parts"));
    peri()
        .args(["run", "--quiet", "--out"])
        .arg(&whole)
        .arg(deck())
        .assert()
        .success();
    // The same run writing checkpoints, then continued from the one at step 2000 as a
    // second process: the summary, every frame and the history agree byte for byte.
    peri()
        .args(["run", "--quiet", "--checkpoint-every", "1000", "--out"])
        .arg(&parts)
        .arg(deck())
        .assert()
        .success();
    let ckpt = parts.join("three-impacts.checkpoint");
    assert!(ckpt.exists());
    // The checkpointed run went to the end; make its later outputs visibly stale, so
    // that the resumed run must write them again.
    for k in 5..=6 {
        std::fs::write(
            parts.join(format!("out/frames/frames_{k:06}.vtu")),
            b"stale",
        )
        .unwrap();
    }
    std::fs::remove_file(parts.join("out/summary.json")).unwrap();
    let out = resume(&parts, &ckpt, &deck()).output().unwrap();
    assert!(out.status.success(), "{}", text(&out.stderr));
    assert_eq!(summary(&whole), summary(&parts));
    // Frames after step 2000 (2500 and 3000) were written again and are identical.
    for k in 5..=6 {
        let f = format!("out/frames/frames_{k:06}.vtu");
        assert_eq!(
            std::fs::read(whole.join(&f)).unwrap(),
            std::fs::read(parts.join(&f)).unwrap(),
            "{f}"
        );
    }
    let h = |d: &Path| std::fs::read_to_string(d.join("out/history.csv")).unwrap();
    assert_eq!(
        h(&whole),
        h(&parts),
        "the history, rows before and after the resume"
    );
    let pvd = |d: &Path| std::fs::read_to_string(d.join("out/frames/frames.pvd")).unwrap();
    assert_eq!(pvd(&whole), pvd(&parts));
    for d in [whole, parts] {
        std::fs::remove_dir_all(d).unwrap();
    }
}

#[test]
fn a_damaged_checkpoint_is_refused_and_the_one_kept_before_it_resumes() {
    let dir = scratch("damaged");
    peri()
        .args(["run", "--quiet", "--checkpoint-every", "1000"])
        .args(["--keep-checkpoints", "3", "--out"])
        .arg(&dir)
        .arg(deck())
        .assert()
        .success();
    let newest = dir.join("three-impacts.checkpoint");
    let older = dir.join("three-impacts.checkpoint.1");
    let step = |f: &Path| {
        let out = peri().arg("inspect").arg(f).output().unwrap();
        let t = text(&out.stdout);
        assert!(out.status.success(), "{}", text(&out.stderr));
        assert!(
            t.contains("every checksum good") && t.contains("contact lists"),
            "{t}"
        );
        t.split("step ")
            .nth(1)
            .unwrap()
            .split(',')
            .next()
            .unwrap()
            .parse::<u64>()
            .unwrap()
    };
    assert!(
        step(&older) < step(&newest),
        "FILE.1 is the one before FILE"
    );
    let whole = summary(&dir);
    // One bit flipped half way through the newest.
    let mut bytes = std::fs::read(&newest).unwrap();
    let k = bytes.len() / 2;
    bytes[k] ^= 0x10;
    std::fs::write(&newest, &bytes).unwrap();
    let out = peri().arg("inspect").arg(&newest).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(
        text(&out.stderr).contains("damaged"),
        "{}",
        text(&out.stderr)
    );
    let written = std::fs::read(dir.join("out/summary.json")).unwrap();
    let out = resume(&dir, &newest, &deck()).output().unwrap();
    let err = text(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(
        err.contains("section `") && err.contains("damaged") && err.contains("checkpoint.1"),
        "{err}"
    );
    assert_eq!(
        std::fs::read(dir.join("out/summary.json")).unwrap(),
        written,
        "a refused resume changed the outputs"
    );
    // The one kept before it carries the run to the same end.
    let out = resume(&dir, &older, &deck()).output().unwrap();
    assert!(out.status.success(), "{}", text(&out.stderr));
    assert_eq!(summary(&dir), whole);
    std::fs::remove_dir_all(dir).unwrap();
}

#[test]
fn sigterm_writes_a_checkpoint_and_a_frame_then_exits_non_zero_and_resumes() {
    let dir = scratch("term");
    let long = dir.join("long.peri");
    let src = std::fs::read_to_string(deck()).unwrap();
    std::fs::write(&long, src.replace("steps = 3000", "steps = 40000")).unwrap();
    let exe = assert_cmd::cargo::cargo_bin("peri");
    let child = std::process::Command::new(&exe)
        .args(["run", "--quiet", "--out"])
        .arg(&dir)
        .arg(&long)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // Wait until it is stepping (its first frame is on disk), then ask it to stop.
    let t0 = Instant::now();
    while !dir.join("out/frames/frames.pvd").exists() && t0.elapsed() < Duration::from_secs(60) {
        std::thread::sleep(Duration::from_millis(50));
    }
    std::thread::sleep(Duration::from_millis(500));
    let killed = std::process::Command::new("kill")
        .args(["-TERM", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(killed.success());
    let out = child.wait_with_output().unwrap();
    let err = text(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(
        err.contains("interrupted at step") && err.contains("--resume"),
        "{err}"
    );
    let ckpt = dir.join("long.checkpoint");
    assert!(ckpt.exists(), "{err}");
    let pvd = std::fs::read_to_string(dir.join("out/frames/frames.pvd")).unwrap();
    assert!(pvd.contains("</VTKFile>"), "the collection is complete");
    // The summary so far says the run was cut short, and why.
    let s = summary(&dir);
    assert_eq!(s["interrupted"], true, "{s}");
    assert!(
        s["stopped"]
            .as_str()
            .unwrap()
            .contains("interrupted at step"),
        "{s}"
    );
    // It carries on from there with the command it printed, as printed: the same
    // outputs folder and options (a short deck would be refused: see below).
    let command = err.split('`').nth(1).unwrap_or_else(|| panic!("{err}"));
    let words: Vec<&str> = command.split(' ').collect();
    assert_eq!(words[..2], ["peri", "run"], "{command}");
    let out_dir = format!("--out {}", dir.display());
    assert!(
        command.contains(&out_dir) && command.contains("--quiet"),
        "{command}"
    );
    let out = Command::new(&exe)
        .args(&words[1..])
        .timeout(Duration::from_secs(300))
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", text(&out.stderr));
    let s = summary(&dir);
    assert_eq!(
        (&s["interrupted"], &s["stopped"]),
        (&false.into(), &serde_json::Value::Null)
    );
    // A checkpoint of another deck: refused, exit 2, nothing overwritten.
    let before = std::fs::read(dir.join("out/summary.json")).unwrap();
    let out = resume(&dir, &ckpt, &deck()).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(text(&out.stderr).contains("written for another deck"));
    assert_eq!(std::fs::read(dir.join("out/summary.json")).unwrap(), before);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn failures_exit_with_their_code_and_name_the_fix() {
    let dir = scratch("fail");
    // A bad deck: 2, with the diagnostic.
    let bad = dir.join("bad.peri");
    std::fs::write(
        &bad,
        "material glass { density = 2200 }\nrun { steps = 1 }\n",
    )
    .unwrap();
    let out = peri().arg("check").arg(&bad).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(
        text(&out.stderr).contains("bulk_modulus"),
        "{}",
        text(&out.stderr)
    );
    // A --set for a name the deck does not define: 2.
    let out = peri()
        .args(["check", "--set", "nosuch=1mm"])
        .arg(deck())
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(
        text(&out.stderr).contains("nosuch"),
        "{}",
        text(&out.stderr)
    );
    // An unknown flag: 2.
    peri()
        .args(["run", "--frobnicate"])
        .arg(deck())
        .assert()
        .code(2);
    // A missing plugin: 2, naming it and where to get it.
    let p = dir.join("plugin.peri");
    std::fs::write(
        &p,
        std::fs::read_to_string(deck()).unwrap().replace(
            "material weak {",
            "material weak { model = plugin(\"nosuch_model\")",
        ),
    )
    .unwrap();
    let out = peri().arg("check").arg(&p).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    let e = text(&out.stderr);
    assert!(
        e.contains("libperi_nosuch_model") && e.contains("PERI_PLUGIN_PATH"),
        "{e}"
    );
    // An output directory that cannot be made: 4, before the run starts.
    std::fs::write(dir.join("blocker"), b"a file").unwrap();
    let out = peri()
        .args(["run", "--quiet", "--out"])
        .arg(dir.join("blocker"))
        .arg(deck())
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(4));
    assert!(
        text(&out.stderr).contains("blocker"),
        "{}",
        text(&out.stderr)
    );
    // A missing deck: 2, naming it.
    let out = peri()
        .args(["check", "no/such/deck.peri"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(text(&out.stderr).contains("no/such/deck.peri"));
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn new_decks_run_and_completions_print() {
    let dir = scratch("new");
    peri()
        .args(["new", "deck", "first", "--dir"])
        .arg(&dir)
        .assert()
        .success();
    let d = dir.join("first.peri");
    peri().arg("check").arg(&d).assert().success();
    let out = peri()
        .args(["run", "--quiet", "--set", "dx=2mm", "--out"])
        .arg(&dir)
        .arg(&d)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", text(&out.stderr));
    assert!(dir.join("out/first/first.pvd").exists());
    // The impact happens and breaks bonds, at the deck's own resolution too.
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("out/first/summary.json")).unwrap())
            .unwrap();
    assert!(s["broken_bond_ends"].as_u64().unwrap() > 0, "{s}");
    // Its last frame is of its last state, though the run ends between two frame times.
    let pvd = std::fs::read_to_string(dir.join("out/first/first.pvd")).unwrap();
    let last: f64 = pvd
        .rsplit("timestep=\"")
        .next()
        .and_then(|t| t.split('"').next())
        .and_then(|t| t.parse().ok())
        .unwrap_or_else(|| panic!("{pvd}"));
    let end = s["simulated_time_s"].as_f64().unwrap();
    assert!(
        (last - end).abs() <= 1e-9 * end,
        "{last} s, the run ended at {end} s: {pvd}"
    );
    // So is the history's last row, and only once.
    let history = std::fs::read_to_string(dir.join("out/first/history.csv")).unwrap();
    let times: Vec<f64> = (history.lines().skip(1))
        .map(|l| l.split(',').next().unwrap().parse().unwrap())
        .collect();
    let last = times[times.len() - 1];
    assert!((last - end).abs() <= 1e-9 * end, "{last} s against {end} s");
    assert!(times.windows(2).all(|w| w[0] < w[1]), "{times:?}");
    // Not over an existing one.
    let out = peri()
        .args(["new", "deck", "first", "--dir"])
        .arg(&dir)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(text(&out.stderr).contains("exists already"));
    let out = peri().args(["completions", "bash"]).output().unwrap();
    assert!(out.status.success() && text(&out.stdout).contains("peri"));
    let out = peri().args(["run", "--help"]).output().unwrap();
    assert!(text(&out.stdout).contains("--resume") && text(&out.stdout).contains("Example"));
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_peri_without_mpi_refuses_to_run_as_one_of_several_mpi_processes() {
    // What mpirun (Open MPI) and srun (PMI) tell each process they start.
    for var in ["OMPI_COMM_WORLD_SIZE", "PMI_SIZE"] {
        let out = peri()
            .env(var, "2")
            .args(["run", "--quiet"])
            .arg(deck())
            .output()
            .unwrap();
        let err = text(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{err}");
        assert!(
            err.contains("built without MPI") && err.contains("--features mpi"),
            "{err}"
        );
    }
}

#[test]
fn check_with_ranks_shows_a_split_that_covers_the_model_once() {
    let out = peri()
        .args(["check", "--ranks", "3"])
        .arg(deck())
        .output()
        .unwrap();
    let s = text(&out.stdout);
    assert!(out.status.success(), "{}", text(&out.stderr));
    let total = |key: &str| -> usize {
        s.lines()
            .find_map(|l| l.trim().strip_prefix(key))
            .and_then(|v| v.trim().parse().ok())
            .unwrap_or_else(|| panic!("no {key} in:\n{s}"))
    };
    let (nodes, ends) = (total("nodes "), total("bond ends "));
    let rows: Vec<Vec<usize>> = s
        .lines()
        .skip_while(|l| !l.contains("rank        nodes"))
        .skip(1)
        .take(3)
        .map(|l| {
            l.split_whitespace()
                .take(4)
                .map(|w| w.parse().unwrap())
                .collect()
        })
        .collect();
    assert_eq!(rows.len(), 3, "{s}");
    assert_eq!(rows.iter().map(|r| r[1]).sum::<usize>(), nodes);
    assert_eq!(rows.iter().map(|r| r[2]).sum::<usize>(), ends);
    // Balanced by bond ends to within a lattice layer, each rank with ghosts.
    for r in &rows {
        assert!(
            (r[2] as f64 - ends as f64 / 3.0).abs() < 0.05 * ends as f64,
            "{s}"
        );
        assert!(r[3] > 0, "{s}");
    }
    let out = peri()
        .args(["check", "--ranks", "1000000"])
        .arg(deck())
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(text(&out.stderr).contains("some rank would own none"));
}

fn slab_impact() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../tests/lammps/slab-impact/slab-impact.peri")
}

#[test]
fn a_sweep_runs_every_combination_and_tabulates_them() {
    let out = scratch("sweep");
    let done = peri()
        .args([
            "sweep",
            "--set",
            "dx=2mm,1mm",
            "--set",
            "dt=150ns,75ns",
            "--threads",
            "1",
            "--out",
        ])
        .arg(&out)
        .arg(slab_impact())
        .assert()
        .success();
    let md = text(&done.get_output().stdout);
    assert!(md.contains("| **spread** |"), "{md}");
    let mut dirs: Vec<String> = std::fs::read_dir(&out)
        .unwrap()
        .filter_map(|e| e.ok())
        .filter(|e| e.path().is_dir())
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .collect();
    dirs.sort();
    assert_eq!(
        dirs,
        [
            "run-01-dx=2mm,dt=150ns",
            "run-02-dx=2mm,dt=75ns",
            "run-03-dx=1mm,dt=150ns",
            "run-04-dx=1mm,dt=75ns"
        ]
    );
    assert!(std::fs::read_to_string(out.join("sweep.svg"))
        .unwrap()
        .contains("<svg"));
    assert_eq!(std::fs::read_to_string(out.join("sweep.md")).unwrap(), md);
    // The table's row is the run's own summary; at LAMMPS' step the first bond breaks in
    // step 18, as in LAMMPS (tests/lammps/slab-impact/reference.txt).
    let csv = std::fs::read_to_string(out.join("sweep.csv")).unwrap();
    let rows: Vec<Vec<&str>> = csv.lines().map(|l| l.split(',').collect()).collect();
    assert_eq!(rows.len(), 5, "{csv}");
    let col = |name: &str| rows[0].iter().position(|c| *c == name).unwrap();
    let s: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(out.join(&dirs[2]).join("summary.json")).unwrap(),
    )
    .unwrap();
    let row = &rows[3];
    assert_eq!(
        row[col("broken_bond_ends")].parse::<f64>().unwrap(),
        s["broken_bond_ends"].as_f64().unwrap()
    );
    let onset = row[col("first_break_us")].parse::<f64>().unwrap();
    assert!(
        (onset - 18.0 * 0.15).abs() < 1e-9,
        "first break at {onset} µs"
    );
    assert!(s["first_break_s"].as_f64().unwrap() > 0.0);
    // A combination that cannot run is a failed row; the others still run.
    let bad = scratch("sweep-bad");
    let failed = peri()
        .args([
            "sweep",
            "--set",
            "dx=2mm",
            "--set",
            "dt=150ns,-1ns",
            "--out",
        ])
        .arg(&bad)
        .arg(slab_impact())
        .assert()
        .code(1);
    let md = text(&failed.get_output().stdout);
    assert!(md.contains("| 2 (failed) |"), "{md}");
    assert!(bad.join("run-01-dx=2mm,dt=150ns/summary.json").exists());
    assert!(text(&failed.get_output().stderr).contains("1 of 2 runs failed"));
}

#[test]
fn no_plugins_names_the_file_it_would_load_and_the_working_directory_is_never_searched() {
    let dir = scratch("no-plugins");
    let work = dir.join("work");
    std::fs::create_dir_all(&work).unwrap();
    // Not a library at all: what matters is that it is found, and never opened.
    std::fs::write(dir.join("libperi_local.so"), "not a library").unwrap();
    let deck = dir.join("d.peri");
    let text = |model: &str| {
        format!(
            r#"material m {{ model = plugin("{model}")  density = 2200 kg/m^3  bulk_modulus = 14.9 GPa }}
body b {{ material = m  lattice = cubic(spacing = 1 mm)  horizon = 3 mm  shape = box(min = (0, 0, 0), max = (4 mm, 4 mm, 4 mm)) }}
run {{ steps = 2 }}
"#
        )
    };
    std::fs::write(&deck, text("./libperi_local.so")).unwrap();
    for cmd in ["check", "run"] {
        let out = peri()
            .current_dir(&work)
            .args([cmd, "--no-plugins"])
            .arg(&deck)
            .output()
            .unwrap();
        let e = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{cmd}: {e}");
        assert!(
            e.contains("--no-plugins: this plugin would be loaded from")
                && e.contains("libperi_local.so")
                && e.contains("nothing was loaded"),
            "{cmd}: {e}"
        );
        assert!(!work.join("out").exists() && !dir.join("out").exists());
    }
    // Without the flag it is opened, and refused as what it is.
    let out = peri()
        .current_dir(&work)
        .arg("check")
        .arg(&deck)
        .output()
        .unwrap();
    let e = String::from_utf8_lossy(&out.stderr);
    assert!(e.contains("cannot be loaded as a shared library"), "{e}");
    // A name is looked for beside the deck and on PERI_PLUGIN_PATH's absolute folders;
    // a relative entry (here `.`, the working directory, which holds the file) is not.
    std::fs::write(&deck, text("stray")).unwrap();
    std::fs::write(work.join("libperi_stray.so"), "not a library").unwrap();
    let out = peri()
        .current_dir(&work)
        .env("PERI_PLUGIN_PATH", ".")
        .arg("check")
        .arg(&deck)
        .output()
        .unwrap();
    let e = String::from_utf8_lossy(&out.stderr);
    assert!(
        e.contains("libperi_stray.so is not in any of")
            && e.contains("relative entries `.` are ignored"),
        "{e}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn check_says_when_each_impactor_first_reaches_a_node() {
    // The three-impacts ball: its centre 3.8 mm above the top layer of nodes (half a
    // spacing below the face) and half a spacing off the nearest column in x and y, so
    // its surface 3.8 mm − √(3² − 0.5) mm above that node, at 15 m/s.
    let out = peri().arg("check").arg(deck()).output().unwrap();
    let s = text(&out.stdout);
    assert!(out.status.success(), "{}", text(&out.stderr));
    let t: f64 = s
        .lines()
        .find_map(|l| l.split("reaches the first node after ").nth(1))
        .and_then(|r| r.split(' ').next())
        .and_then(|x| x.parse().ok())
        .unwrap_or_else(|| panic!("no first touch in:\n{s}"));
    let want = (3.8 - (9.0f64 - 0.5).sqrt()) * 1e-3 / 15.0;
    assert!((t / want - 1.0).abs() < 1e-3, "{t} s vs {want} s");
    // The same ball a metre up never gets there in the run: a warning says so.
    let dir = scratch("far-ball");
    let far = dir.join("far.peri");
    let deck_text = std::fs::read_to_string(deck()).unwrap();
    std::fs::write(&far, deck_text.replace("11.3 mm)", "1 m)")).unwrap();
    let out = peri().arg("check").arg(&far).output().unwrap();
    let s = text(&out.stdout);
    assert!(out.status.success(), "{}", text(&out.stderr));
    assert!(
        s.contains("warning: impactor `ball` reaches no node in the run's"),
        "{s}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_snapshot_matches_its_run_and_names_what_differs() {
    let dir = scratch("snapshot");
    let snap = dir.join("three-impacts.snap.json");
    let out = peri().arg("snapshot").arg(deck()).output().unwrap();
    assert!(out.status.success(), "{}", text(&out.stderr));
    std::fs::write(&snap, &out.stdout).unwrap();
    let s = peri_cli::snapshot::Snapshot::from_json(&text(&out.stdout)).unwrap();
    // What it keeps: the three impacts, 11 history rows from the first to the last, and
    // every frame (3000 steps, one every 500, and the start) with its field statistics.
    assert_eq!(s.deck, "three-impacts.peri");
    assert_eq!(s.impacts.len(), 3);
    assert_eq!(s.history.len(), peri_cli::snapshot::HISTORY_ROWS);
    assert_eq!(s.history.last().unwrap()["step"], 3000.0);
    assert_eq!(s.frames.len(), 7);
    let last = s.frames.last().unwrap();
    assert_eq!(last.nodes, 1568);
    let damage = &last.fields["damage"];
    assert!(damage.max > 0.0 && damage.max <= 1.0 && damage.min >= 0.0);
    assert!(s.summary.get("timing").is_none() && s.summary.get("threads").is_none());
    // `peri snapshot DECK --check SNAP [EXTRA…]`.
    let check = |extra: &[&str]| {
        peri()
            .arg("snapshot")
            .arg(deck())
            .arg("--check")
            .arg(&snap)
            .args(extra)
            .output()
            .unwrap()
    };
    // The same run matches, exactly too.
    for extra in [&[][..], &["--rtol", "0", "--atol", "0"][..]] {
        let out = check(extra);
        assert!(out.status.success(), "{extra:?}: {}", text(&out.stdout));
        assert!(text(&out.stdout).contains("the run matches the snapshot"));
    }
    // A snapshot whose largest damage was 1 % higher: exit 1, the figure named.
    let mut edited: serde_json::Value = serde_json::from_str(&text(&out.stdout)).unwrap();
    let d = edited["summary"]["max_damage"].as_f64().unwrap();
    edited["summary"]["max_damage"] = serde_json::json!(d * 1.01);
    std::fs::write(&snap, serde_json::to_string_pretty(&edited).unwrap()).unwrap();
    let out = check(&[]);
    assert_eq!(out.status.code(), Some(1));
    let said = text(&out.stdout);
    assert!(
        said.contains("1 difference(s)") && said.contains(".summary.max_damage:"),
        "{said}"
    );
    // Not a snapshot at all: said before anything runs.
    std::fs::write(&snap, "{}").unwrap();
    let out = check(&[]);
    assert_eq!(out.status.code(), Some(4));
    assert!(
        text(&out.stderr).contains("not a peri snapshot"),
        "{}",
        text(&out.stderr)
    );
    std::fs::remove_dir_all(&dir).unwrap();
}
