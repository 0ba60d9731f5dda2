//! A real deck run through the CLI's runner: frames, rigid surfaces, history, per-impact
//! table, plots and summary, read back and checked; the summary is the same for 1 and 2
//! threads and is snapshotted with its timing redacted.

use std::path::{Path, PathBuf};

use peri_cli::runner::{self, RunOptions};
use serde_json::Value;

fn deck_path() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("decks/run/three-impacts.peri")
}

fn run(threads: usize) -> PathBuf {
    let out = std::env::temp_dir().join(format!("peri-outputs-{threads}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    let path = deck_path();
    let deck = peri_deck::load(&path, &[]).unwrap_or_else(|e| panic!("{}", e.render()));
    let opt = RunOptions {
        threads,
        quiet: true,
        summary: None,
        out_dir: Some(out.clone()),
        ..Default::default()
    };
    if let Err(e) = runner::run(&deck, &path, &opt) {
        panic!("the run failed: {e:?}");
    }
    out.join("out")
}

fn summary(dir: &Path) -> Value {
    let text = std::fs::read_to_string(dir.join("summary.json")).unwrap();
    let mut v: Value = serde_json::from_str(&text).unwrap();
    v["timing"] = Value::String("[redacted]".into());
    v["deck"] = Value::String("three-impacts.peri".into());
    v
}

fn csv(path: &Path) -> (Vec<String>, Vec<Vec<String>>) {
    let t = peri_vtk::read::read_csv(path).unwrap();
    (t.header, t.rows)
}

#[test]
fn a_multi_impact_run_leaves_complete_consistent_outputs() {
    let (one, two) = (run(1), run(2));
    let (s1, mut s2) = (summary(&one), summary(&two));
    assert_eq!(s2["threads"], 2);
    s2["threads"] = s1["threads"].clone();
    assert_eq!(s1, s2, "the summary must not depend on the thread count");
    insta::assert_snapshot!(serde_json::to_string_pretty(&s1).unwrap());

    // Per-impact table: three rows, the same numbers as the summary.
    let (header, rows) = csv(&one.join("impacts.csv"));
    assert_eq!(header.join(","), peri_vtk::history::IMPACTS_HEADER);
    assert_eq!(rows.len(), 3);
    let at = |name: &str| header.iter().position(|h| h == name).unwrap();
    let impacts = s1["impacts"].as_array().unwrap();
    for (row, imp) in rows.iter().zip(impacts) {
        for key in ["peak_force_N", "exit_time_s", "energy_lost_J"] {
            let got: f64 = row[at(key)].parse().unwrap();
            let want = imp[key].as_f64().unwrap();
            assert!((got / want - 1.0).abs() < 1e-9, "{key}: {got} vs {want}");
        }
        assert_eq!(row[at("outcome")], imp["outcome"].as_str().unwrap());
        let speed: f64 = row[at("rebound_speed_m_s")].parse().unwrap();
        let v: Vec<f64> = ["x", "y", "z"]
            .map(|c| row[at(&format!("residual_v{c}_m_s"))].parse().unwrap())
            .into();
        let norm = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
        assert!((norm / speed - 1.0).abs() < 1e-8, "{v:?} vs {speed}");
    }

    // History: one row per 50 steps plus the start; energy never grows by more than
    // 2 % of the ball's 0.225 J (penalty and contact switching on and off; a step too
    // long for the contact springs gained 60 % here before the stable step counted them).
    let (header, rows) = csv(&one.join("history.csv"));
    let col = |name: &str| header.iter().position(|h| h == name).unwrap();
    assert_eq!(rows.len(), 3000 / 50 + 1);
    let e0: f64 = rows[0][col("total_energy_J")].parse().unwrap();
    assert!((e0 - 0.225).abs() < 1e-6, "{e0}");
    let worst = rows
        .iter()
        .map(|r| r[col("total_energy_J")].parse::<f64>().unwrap())
        .fold(0.0, f64::max);
    eprintln!("energy: start {e0:.4e} J, largest {worst:.4e} J");
    assert!(worst < 1.02 * e0, "energy grew to {worst} J");
    let z: f64 = rows[0][col("ball_z_m")].parse().unwrap();
    assert_eq!(z, 11.3e-3);

    // Plots beside the CSVs.
    for svg in ["history.svg", "impacts.svg"] {
        let text = std::fs::read_to_string(one.join(svg)).unwrap();
        assert!(
            text.starts_with("<svg") && text.trim_end().ends_with("</svg>"),
            "{svg}"
        );
        assert!(text.contains("<polyline"), "{svg} has no curve");
    }
    // The impacts' forces over time, overlaid from the history's rows.
    let impacts_svg = std::fs::read_to_string(one.join("impacts.svg")).unwrap();
    for text in [
        "Contact force of each impact",
        "impact 1",
        "impact 3",
        "Rebound speed",
    ] {
        assert!(
            impacts_svg.contains(&format!("\n{text}\n")),
            "impacts.svg lacks {text}"
        );
    }

    // Frames every 500 steps (0…3000) with the ball, listed in the .pvd.
    let pvd = std::fs::read_to_string(one.join("frames/frames.pvd")).unwrap();
    assert_eq!(pvd.matches("part=\"0\"").count(), 7);
    assert_eq!(pvd.matches("part=\"1\"").count(), 7);
    for k in 0..7 {
        for name in [
            format!("frames_{k:06}.vtu"),
            format!("frames_rigid_{k:06}.vtu"),
        ] {
            let vtk = vtkio_import(&one.join("frames").join(&name));
            assert!(vtk > 0, "{name} is empty");
        }
    }
    for d in [one, two] {
        std::fs::remove_dir_all(d.parent().unwrap()).unwrap();
    }
}

/// Points in a `.vtu`, read with vtkio.
fn vtkio_import(path: &Path) -> usize {
    use peri_vtk::vtkio::model::{DataSet, Piece, Vtk};
    let vtk = Vtk::import(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let DataSet::UnstructuredGrid { pieces, .. } = vtk.data else {
        panic!("not an unstructured grid")
    };
    match &pieces[0] {
        Piece::Inline(p) => p.num_points(),
        _ => panic!("piece not inline"),
    }
}

#[test]
fn an_unwritable_output_directory_stops_the_run_before_it_starts() {
    let base = std::env::temp_dir().join(format!("peri-outputs-blocked-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&base);
    std::fs::create_dir_all(&base).unwrap();
    // `out` is a file, so no output directory can be made under it.
    std::fs::write(base.join("out"), b"keep me").unwrap();
    let path = deck_path();
    let deck = peri_deck::load(&path, &[]).unwrap();
    let opt = RunOptions {
        threads: 1,
        quiet: true,
        summary: None,
        out_dir: Some(base.clone()),
        ..Default::default()
    };
    match runner::run(&deck, &path, &opt) {
        Err(runner::RunError::Io(msg)) => {
            assert!(msg.contains("out"), "{msg}");
            assert!(
                msg.contains("writable"),
                "the message says what to check: {msg}"
            );
        }
        other => panic!("expected an I/O failure, got {other:?}"),
    }
    assert_eq!(std::fs::read(base.join("out")).unwrap(), b"keep me");
    std::fs::remove_dir_all(&base).unwrap();
}

/// `decks/FILE` at Δx = 2 mm through the runner on 2 threads, into a fresh scratch folder
/// named after `tag`: the deck, and the folder its outputs went under.
fn run_coarse(file: &str, tag: &str) -> (peri_deck::CheckedDeck, PathBuf) {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../decks")
        .join(file);
    let sets = ["dx=2mm".parse().unwrap()];
    let deck = peri_deck::load(&path, &sets).unwrap_or_else(|e| panic!("{}", e.render()));
    let out = std::env::temp_dir().join(format!("peri-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    let opt = RunOptions {
        threads: 2,
        quiet: true,
        out_dir: Some(out.clone()),
        ..Default::default()
    };
    runner::run(&deck, &path, &opt).unwrap_or_else(|e| panic!("the run failed: {e:?}"));
    (deck, out)
}

/// The history at `path`, a column at a time by name, parsed.
fn columns(path: &Path) -> impl Fn(&str) -> Vec<f64> {
    let (header, rows) = csv(path);
    move |name| {
        let k = header
            .iter()
            .position(|h| h == name)
            .unwrap_or_else(|| panic!("{name}"));
        rows.iter().map(|r| r[k].parse::<f64>().unwrap()).collect()
    }
}

#[test]
fn a_tensile_test_reports_its_grips_forces_work_and_a_closed_energy_balance() {
    // decks/tensile-bar.peri at Δx = 2 mm: grips named in the deck, their force and work
    // in the history and the summary, a force–displacement plot, the balance closed.
    let (deck, out) = run_coarse("tensile-bar.peri", "tensile");
    assert_eq!(deck.region_names, ["grip", "pull"]);
    let dir = out.join("out/tensile");
    let col = columns(&dir.join("history.csv"));
    let (t, pull, grip, work) = (
        col("time_s"),
        col("pull_fx_N"),
        col("grip_fx_N"),
        col("pull_work_J"),
    );
    // The pull carries load, then the bar breaks and it falls to (near) nothing.
    let peak = pull.iter().cloned().fold(0.0, f64::max);
    let last = *pull.last().unwrap();
    assert!(
        peak > 100.0 && last.abs() < 0.2 * peak,
        "peak {peak} N, last {last} N"
    );
    // The grip holds the other way; it never moves, so it does no work.
    assert!(grip.iter().cloned().fold(0.0, f64::min) < -0.2 * peak);
    assert!(col("grip_work_J").iter().all(|&w| w == 0.0));
    // The pull's work is the integral of its force over its displacement, 2 m/s × t
    // (trapezoid over the history's rows, which sample what the ledger sums every step).
    let integral: f64 = (1..t.len())
        .map(|k| 0.5 * (pull[k] + pull[k - 1]) * 2.0 * (t[k] - t[k - 1]))
        .sum();
    let w = *work.last().unwrap();
    assert!(
        (integral / w - 1.0).abs() < 0.05,
        "∫F dx {integral:e} J vs work {w:e} J"
    );
    // The balance in every row and in the summary.
    let residual = col("energy_residual_J");
    let worst = residual.iter().map(|r| r.abs()).fold(0.0, f64::max);
    let s: Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
    let b = &s["balance"];
    eprintln!(
        "tensile bar: peak {peak:.1} N, work {w:.4e} J, worst residual {worst:.3e} J, summary {b}"
    );
    assert!(worst < 0.01 * w);
    assert_eq!(
        b["work_J"].as_f64().unwrap(),
        b["boundary_work_J"].as_f64().unwrap()
    );
    assert!(b["broken_J"].as_f64().unwrap() > 0.0);
    assert_eq!(s["regions"][1]["name"], "pull");
    assert_eq!(
        s["regions"][1]["work_J"].as_f64().unwrap(),
        b["work_J"].as_f64().unwrap()
    );
    let svg = std::fs::read_to_string(dir.join("history-force-displacement.svg")).unwrap();
    assert!(svg.contains("<polyline") && svg.contains("pull"));
    std::fs::remove_dir_all(&out).unwrap();
}

#[test]
fn a_quasi_static_bend_reports_each_load_step_and_its_force_against_the_ram_travel() {
    // decks/three-point-bend.peri at Δx = 2 mm, relaxed in 40 load steps: a history row a
    // load step (the ram's place and force), the force linear in the travel until the
    // first break and gone at the end, the indenter's work about the trapezoid of its force
    // over its travel, a force–displacement plot with the ram in it, the summary's relaxation.
    let (_, out) = run_coarse("three-point-bend.peri", "bend");
    let dir = out.join("out/three-point-bend");
    let col = columns(&dir.join("history.csv"));
    let (step, y, f, broken) = (
        col("step"),
        col("ram_y_m"),
        col("ram_fy_N"),
        col("broken_bond_ends"),
    );
    assert_eq!(
        step,
        (0..=40).map(f64::from).collect::<Vec<_>>(),
        "a row a load step"
    );
    // Down 80 µm in 40 equal load steps.
    for k in 1..y.len() {
        assert!(
            ((y[k - 1] - y[k]) / 2e-6 - 1.0).abs() < 1e-6,
            "travel at step {k}"
        );
    }
    let peak = f.iter().cloned().fold(0.0, f64::max);
    let first_break = broken
        .iter()
        .position(|&b| b > 0.0)
        .expect("the beam breaks");
    // The punch seats (its penalty is quadratic), then the beam answers linearly: equal
    // force increments over the three load steps before the first break.
    let inc: Vec<f64> = (first_break - 3..first_break)
        .map(|k| f[k] - f[k - 1])
        .collect();
    assert!(
        inc.iter().all(|d| (d / inc[0] - 1.0).abs() < 0.05),
        "not linear: {inc:?}"
    );
    let last = *f.last().unwrap();
    assert!(
        peak > 20.0 && last < 0.1 * peak,
        "peak {peak} N, last {last} N"
    );
    let s = summary(&out.join("out/three-point-bend"));
    let b = &s["balance"];
    let work = b["rigid_work_J"].as_f64().unwrap();
    let integral: f64 = (1..y.len())
        .map(|k| 0.5 * (f[k] + f[k - 1]) * (y[k - 1] - y[k]))
        .sum();
    eprintln!("three-point bend: peak {peak:.2} N at step {first_break}; work {work:.4e} J, ∫F dy {integral:.4e} J; {}", s["relaxation"]);
    // Within 5 %: in a load step in which bonds break the ledger takes the force at the
    // equilibrium before the breaks (the ram moved then), the history the one after.
    assert!(
        integral <= work && integral > 0.95 * work,
        "∫F dy {integral:e} J vs work {work:e} J"
    );
    assert!(s["relaxation"]["iterations"].as_u64().unwrap() > 40);
    assert!(b["relative_residual"].as_f64().unwrap().abs() < 1e-2);
    let svg = std::fs::read_to_string(dir.join("history-force-displacement.svg")).unwrap();
    assert!(svg.contains("<polyline") && svg.contains("ram"));
    std::fs::remove_dir_all(&out).unwrap();
}
