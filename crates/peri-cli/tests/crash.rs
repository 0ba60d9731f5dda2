//! Runs killed with SIGKILL at any moment — writing a frame, writing a checkpoint,
//! between steps — lose nothing that was complete: every output file on disk is whole
//! and readable by VTK's own reader (or absent), every checkpoint on disk verifies, and
//! resuming from the last one ends with the same bytes, frame for frame, as a run that was
//! never interrupted. `PERI_CRASH_KILLS` sets how many kills (default 12).

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::Instant;

/// A block struck by a sphere, on one thread: bonds break, debris flies, contact lists
/// are rebuilt; a frame every 20 steps, a history row every 5, a checkpoint every 25.
const DECK: &str = r#"
material glass { density = 2200 kg/m^3  bulk_modulus = 14.9 GPa  critical_stretch = 2e-3 }
body block { material = glass  lattice = cubic(spacing = 1 mm)  horizon = 3.0001 mm
             shape = box(min = (0, 0, 0), max = (12 mm, 12 mm, 6 mm)) }
impactor ball { shape = sphere(radius = 3 mm)  mass = 2 g  position = (6 mm, 6 mm, 9.01 mm)
                velocity = (0, 0, -30 m/s) }
run { steps = 1500  contact = true }
output {
  vtk     { every = 20 steps  to = "out/frames"  fields = (displacement, velocity, damage) }
  history { every = 5 steps   to = "out/history.csv" }
  summary { to = "out/summary.json" }
}
"#;

fn peri() -> Command {
    Command::new(env!("CARGO_BIN_EXE_peri"))
}

/// `peri run` of the deck in `dir` on one thread, quietly, its outputs under `dir`.
fn run_cmd(dir: &Path, extra: &[&str]) -> Command {
    let mut c = peri();
    c.args([
        "run",
        "--quiet",
        "--threads",
        "1",
        "--checkpoint-every",
        "25",
        "--out",
    ])
    .arg(dir)
    .args(extra)
    .arg(dir.join("crash.peri"))
    .stdout(Stdio::null())
    .stderr(Stdio::piped());
    c
}

fn fresh(dir: &Path) {
    let _ = std::fs::remove_dir_all(dir);
    std::fs::create_dir_all(dir).unwrap();
    std::fs::write(dir.join("crash.peri"), DECK).unwrap();
}

/// Every file under `dir`, relative to it, sorted.
fn files(dir: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    let mut todo = vec![dir.to_owned()];
    while let Some(d) = todo.pop() {
        for e in std::fs::read_dir(&d).unwrap().flatten() {
            let p = e.path();
            if p.is_dir() {
                todo.push(p);
            } else {
                out.push(p.strip_prefix(dir).unwrap().to_owned());
            }
        }
    }
    out.sort();
    out
}

/// The outputs of a finished run, by name: frames, collection, history (what must match).
fn outputs(dir: &Path) -> Vec<(PathBuf, Vec<u8>)> {
    files(&dir.join("out"))
        .into_iter()
        .filter(|p| !p.ends_with("summary.json"))
        .map(|p| {
            let bytes = std::fs::read(dir.join("out").join(&p)).unwrap();
            (p, bytes)
        })
        .collect()
}

/// The VTK files `paths` each read by VTK's XML readers (Debian's python3-vtk9):
/// `None` when that reader is not installed (and not required).
fn vtk_reads(paths: &[PathBuf]) -> Option<Result<(), String>> {
    let script = r#"
import sys, vtk
bad = []
for p in sys.argv[1:]:
    if p.endswith('.pvd'):
        import xml.etree.ElementTree as ET
        try:
            ds = ET.parse(p).getroot().find('Collection').findall('DataSet')
            assert ds, 'no data sets'
        except Exception as e:
            bad.append(p + ': ' + str(e))
        continue
    r = vtk.vtkXMLUnstructuredGridReader()
    r.SetFileName(p)
    r.Update()
    g = r.GetOutput()
    if r.GetErrorCode() != 0 or g is None or g.GetNumberOfPoints() == 0:
        bad.append(p + ': unreadable')
print('\n'.join(bad))
sys.exit(1 if bad else 0)
"#;
    let required = std::env::var_os("PERI_REQUIRE_VTK_PYTHON").is_some();
    let probe = Command::new("/usr/bin/python3")
        .args(["-c", "import vtk"])
        .output();
    if !probe.is_ok_and(|o| o.status.success()) {
        assert!(
            !required,
            "PERI_REQUIRE_VTK_PYTHON is set but /usr/bin/python3 cannot import vtk"
        );
        return None;
    }
    let mut all = Vec::new();
    for chunk in paths.chunks(200) {
        let out = Command::new("/usr/bin/python3")
            .arg("-c")
            .arg(script)
            .args(chunk)
            .stderr(Stdio::null())
            .output()
            .unwrap();
        if !out.status.success() {
            all.push(String::from_utf8_lossy(&out.stdout).into_owned());
        }
    }
    Some(if all.is_empty() {
        Ok(())
    } else {
        Err(all.join(""))
    })
}

/// What a killed run left under `dir`, judged: every file whole, or a hidden partial one.
/// Returns whether a frame or checkpoint was being written when it was killed.
fn judge_leftovers(dir: &Path, kill: usize) -> bool {
    let (mut vtk, mut mid_write) = (Vec::new(), false);
    for rel in files(dir) {
        let p = dir.join(&rel);
        let name = rel.file_name().unwrap().to_string_lossy().into_owned();
        if name == "crash.peri" {
            continue;
        }
        let hidden_partial = name.starts_with('.') && name.ends_with(".partial");
        if name.ends_with(".csv") || (hidden_partial && name.contains(".csv")) {
            // Rows whole: a history's rows are flushed one at a time, also in its partial.
            let text = std::fs::read_to_string(&p).unwrap();
            let width = text.lines().next().map_or(0, |h| h.split(',').count());
            for (k, line) in text.lines().enumerate().skip(1) {
                assert_eq!(
                    line.split(',').count(),
                    width,
                    "kill {kill}: {} line {} is cut: {line}",
                    rel.display(),
                    k + 1
                );
                assert!(
                    line.split(',').all(|c| c.parse::<f64>().is_ok()),
                    "kill {kill}: {} line {}",
                    rel.display(),
                    k + 1
                );
            }
            assert!(
                text.is_empty() || text.ends_with('\n'),
                "kill {kill}: {} ends mid-row",
                rel.display()
            );
        } else if hidden_partial {
            // A frame or checkpoint being written: never read under its real name.
            mid_write = true;
        } else if name.ends_with(".vtu") || name.ends_with(".pvd") {
            vtk.push(p);
        } else if name.ends_with(".json") {
            let text = std::fs::read_to_string(&p).unwrap();
            serde_json::from_str::<serde_json::Value>(&text)
                .unwrap_or_else(|e| panic!("kill {kill}: {}: {e}", rel.display()));
        } else if name.contains(".checkpoint") {
            let out = peri().arg("inspect").arg(&p).output().unwrap();
            assert!(
                out.status.success(),
                "kill {kill}: {} does not verify: {}",
                rel.display(),
                String::from_utf8_lossy(&out.stderr)
            );
        } else if !name.ends_with(".svg") {
            panic!("kill {kill}: an unexpected file {}", rel.display());
        }
    }
    if let Some(Err(e)) = vtk_reads(&vtk) {
        panic!("kill {kill}: VTK cannot read what a killed run left:\n{e}");
    }
    mid_write
}

#[test]
fn a_run_killed_anywhere_resumes_to_the_same_bytes_and_leaves_only_whole_files() {
    let root = std::env::temp_dir().join(format!("peri-crash-{}", std::process::id()));
    let reference = root.join("reference");
    fresh(&reference);
    let started = Instant::now();
    let out = run_cmd(&reference, &[]).output().unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let wall = started.elapsed();
    let expected = outputs(&reference);
    assert!(expected.len() > 70, "{} outputs", expected.len());
    let kills: usize = std::env::var("PERI_CRASH_KILLS")
        .ok()
        .and_then(|k| k.parse().ok())
        .unwrap_or(12);
    let (mut resumed, mut restarted, mut from_new, mut mid_write) = (0, 0, 0, 0);
    for kill in 0..kills {
        let dir = root.join(format!("kill{kill}"));
        fresh(&dir);
        // Kill times spread evenly over the run (golden-ratio steps), startup included.
        let at = wall.mul_f64((0.05 + 0.618_034 * kill as f64).fract() * 0.95);
        let mut child = run_cmd(&dir, &[]).spawn().unwrap();
        std::thread::sleep(at);
        let _ = child.kill(); // SIGKILL
        let status = child.wait().unwrap();
        mid_write += usize::from(judge_leftovers(&dir, kill));
        let ckpt = dir.join("crash.checkpoint");
        let staged = dir.join("crash.checkpoint.new");
        let resume = ckpt.exists() || staged.exists();
        let mut again = if resume {
            resumed += 1;
            from_new += usize::from(staged.exists());
            run_cmd(&dir, &["--resume", ckpt.to_str().unwrap()])
        } else {
            restarted += 1;
            run_cmd(&dir, &[])
        };
        let out = again.output().unwrap();
        assert!(
            out.status.success(),
            "kill {kill} at {at:?} ({status}): the {} failed: {}",
            if resume { "resume" } else { "rerun" },
            String::from_utf8_lossy(&out.stderr)
        );
        let got = outputs(&dir);
        let names = |v: &[(PathBuf, Vec<u8>)]| v.iter().map(|(p, _)| p.clone()).collect::<Vec<_>>();
        assert_eq!(
            names(&got),
            names(&expected),
            "kill {kill} at {at:?}: other files"
        );
        for ((p, a), (_, b)) in got.iter().zip(&expected) {
            assert!(
                a == b,
                "kill {kill} at {at:?}: {} differs from the uninterrupted run's",
                p.display()
            );
        }
        std::fs::remove_dir_all(&dir).unwrap();
    }
    eprintln!("crash test: {kills} kills over a {wall:?} run; {mid_write} while a file was being written; {resumed} resumed ({from_new} with a staged checkpoint), {restarted} rerun from the start");
    assert!(
        resumed > 0 || kills < 4,
        "no kill came late enough to leave a checkpoint"
    );
    std::fs::remove_dir_all(&root).unwrap();
}
