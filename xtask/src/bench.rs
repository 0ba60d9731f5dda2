//! `cargo xtask bench`: peri's benchmarks, one `key=value` line per case.
//!
//! Runs the PMB bench of peri-core, the deck parse-and-check bench of peri-deck, its
//! surface bench (`case=surface`: a 10⁶-triangle STL read and filled with 10⁶ nodes), the
//! frame output bench of peri-vtk (`case=vtk`), the plugin-path bench of peri-cli
//! (`material=plugin-pmb` beside the built-in PMB, `material=plugin-lps` beside the built-in
//! LPS), the distributed runs (`case=mpi`: the
//! n = 100 block on 1 and 2 MPI ranks of one thread each, where Open MPI is installed),
//! then, where gcc is found, the plain C loop of the same arithmetic from
//! `../shared/bench/pmb_kernel.c` at n = 31 for comparison. The work users do follows:
//! `case=fracture` (`xtask/bench/fracture.peri`, a sphere driven through a glass block,
//! beside the same problem in LAMMPS where `lmp` is found; PMB, and LPS with
//! `fracture-lps.peri` against `peri/lps`) and `case=impacts` (the
//! concrete deck at full resolution for two impacts). `case=static` relaxes a cantilever
//! and a 10⁵-node three-point bend (`xtask/bench/static-*.peri`): iterations, seconds,
//! and an iteration's cost against an explicit step of the same model. `case=fatigue`
//! runs `decks/fatigue-crack.peri` at full resolution (30 000 cycles in blocks).

use std::path::Path;
use std::process::Command;

use crate::{cargo, run_in_root};

/// Runs the benchmarks: every case, or those `--only pmb,deck,surface,vtk,plugin,mpi,fracture,
/// impacts,static,reference` names; the other `args` go to the PMB bench (e.g. `n=31 threads=1`).
pub fn run(args: &[String]) -> Result<(), String> {
    let at = args.iter().position(|a| a == "--only");
    let only: Option<Vec<&str>> = at
        .and_then(|i| args.get(i + 1))
        .map(|v| v.split(',').collect());
    let wants = |case: &str| only.as_ref().is_none_or(|o| o.contains(&case));
    let pmb_args: Vec<&String> = args
        .iter()
        .enumerate()
        .filter(|(i, _)| at.is_none_or(|a| *i != a && *i != a + 1))
        .map(|(_, a)| a)
        .collect();
    if wants("pmb") {
        let mut cmd = cargo();
        cmd.args(["bench", "-p", "peri-core", "--bench", "pmb", "--"])
            .args(pmb_args);
        run_in_root(&mut cmd)?;
    }
    if wants("deck") {
        run_in_root(cargo().args(["bench", "-p", "peri-deck", "--bench", "check"]))?;
    }
    if wants("surface") {
        run_in_root(cargo().args(["bench", "-p", "peri-deck", "--bench", "surface"]))?;
    }
    if wants("vtk") {
        run_in_root(cargo().args(["bench", "-p", "peri-vtk", "--bench", "vtk"]))?;
    }
    if wants("plugin") {
        // The plugin path needs the PMB and LPS plugins built where the loader looks.
        run_in_root(cargo().args(["build", "--release", "-p", "peri-pmb", "-p", "peri-lps"]))?;
        run_in_root(cargo().args(["bench", "-p", "peri-cli", "--bench", "plugin"]))?;
    }
    let root = Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("workspace root");
    if wants("mpi") {
        mpi_cases(root)?;
    }
    if wants("fracture") || wants("impacts") || wants("static") || wants("fatigue") {
        // The fatigue deck's plugin goes beside `peri`, where it looks.
        run_in_root(cargo().args([
            "build",
            "--release",
            "-q",
            "-p",
            "peri-cli",
            "-p",
            "peri-fatigue",
        ]))?;
    }
    if wants("fracture") {
        fracture_case(root, "pmb")?;
        fracture_case(root, "lps")?;
    }
    if wants("impacts") {
        impacts_case(root)?;
    }
    if wants("static") {
        static_case(root)?;
    }
    if wants("fatigue") {
        fatigue_case(root)?;
    }
    if !wants("reference") {
        return Ok(());
    }
    let source = root.join("../shared/bench/pmb_kernel.c");
    if !source.exists() {
        eprintln!("(no {} here: skipping the C reference)", source.display());
        return Ok(());
    }
    let exe = root.join("target/pmb_kernel_c");
    for (flags, label) in [
        (&["-O3", "-march=native"][..], "c-O3"),
        (
            &["-O3", "-march=native", "-ffast-math"][..],
            "c-O3-ffast-math",
        ),
    ] {
        let built = Command::new("gcc")
            .args(flags)
            .arg("-o")
            .arg(&exe)
            .arg(&source)
            .arg("-lm")
            .status();
        if !matches!(built, Ok(s) if s.success()) {
            eprintln!("(gcc not available: skipping the C reference)");
            return Ok(());
        }
        let out = Command::new(&exe)
            .args(["31", "20"])
            .output()
            .map_err(|e| format!("running the C reference: {e}"))?;
        let text = String::from_utf8_lossy(&out.stdout);
        if let Some(line) = text.lines().find(|l| l.starts_with("full-list")) {
            let rate = line
                .split_whitespace()
                .zip(line.split_whitespace().skip(1))
                .find(|(_, unit)| *unit == "M")
                .and_then(|(v, _)| v.parse::<f64>().ok())
                .unwrap_or(f64::NAN);
            println!(
                "case=reference impl={label} n=31 threads=1 bond_ends_per_s={:.4e}",
                rate * 1e6
            );
        }
    }
    Ok(())
}

/// The PMB bench's block as a deck: n = 100 (10⁶ nodes, 1.2 × 10⁸ bond ends), glass,
/// Δx = 0.5 mm, δ = 3.0001 Δx, fixed Δt = 1e-7 s, a small uniform velocity, 20 steps,
/// no outputs but the summary (whose timing excludes the set-up).
const MPI_DECK: &str = "\
let dx = 0.5 mm
material glass { density = 2200 kg/m^3  bulk_modulus = 14.9 GPa  critical_stretch = 5e-4  compression = 0.25 }
body block {
  material = glass
  lattice  = cubic(spacing = dx)
  horizon  = 3.0001 * dx
  shape    = box(min = (0, 0, 0), max = (100 * dx, 100 * dx, 100 * dx))
  velocity = (1 mm/s, 0, 0)
}
run    { steps = 20  timestep = 1e-7 s }
output { summary { to = \"summary.json\" } }
";

/// `case=mpi`: the n = 100 block on 1 and 2 ranks (one thread each) through `mpirun peri
/// run`, with the speed-up over one rank. Skipped where `mpirun` is missing.
fn mpi_cases(root: &Path) -> Result<(), String> {
    if Command::new("mpirun").arg("--version").output().is_err() {
        eprintln!("(no mpirun here: skipping case=mpi; apt-get install libopenmpi-dev openmpi-bin libclang-dev)");
        return Ok(());
    }
    let target = root.join("target/mpi-bench");
    run_in_root(cargo().env("CARGO_TARGET_DIR", &target).args([
        "build",
        "--release",
        "-q",
        "-p",
        "peri-cli",
        "--features",
        "mpi",
    ]))?;
    let peri = target.join("release/peri");
    let dir = target.join("block");
    std::fs::create_dir_all(&dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    let deck = dir.join("block.peri");
    std::fs::write(&deck, MPI_DECK).map_err(|e| format!("{}: {e}", deck.display()))?;
    let mut one = f64::NAN;
    for ranks in [1, 2] {
        let out = dir.join(format!("ranks{ranks}"));
        run_in_root(
            Command::new("mpirun")
                .args([
                    "--allow-run-as-root",
                    "--oversubscribe",
                    "--bind-to",
                    "core",
                    "-np",
                ])
                .arg(ranks.to_string())
                .arg(&peri)
                .args(["run", "--quiet", "--threads", "1", "--out"])
                .arg(&out)
                .arg(&deck),
        )?;
        let summary = out.join("summary.json");
        let text =
            std::fs::read_to_string(&summary).map_err(|e| format!("{}: {e}", summary.display()))?;
        let v: serde_json::Value =
            serde_json::from_str(&text).map_err(|e| format!("{}: {e}", summary.display()))?;
        let rate = v["timing"]["bond_ends_per_s"].as_f64().unwrap_or(f64::NAN);
        let setup = v["timing"]["setup_s"].as_f64().unwrap_or(f64::NAN);
        let wall = v["timing"]["wall_s"].as_f64().unwrap_or(f64::NAN);
        let comm = v["timing"]["comm_s"].as_f64().unwrap_or(f64::NAN);
        if ranks == 1 {
            one = rate;
        }
        println!(
            "case=mpi n=100 ranks={ranks} threads=1 bond_ends_per_s={rate:.4e} speedup={:.2} setup_s={setup:.1} comm_fraction={:.4}",
            rate / one,
            comm / wall
        );
    }
    Ok(())
}

/// The summary a `peri run` wrote.
fn read_summary(path: &Path) -> Result<serde_json::Value, String> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
    serde_json::from_str(&text).map_err(|e| format!("{}: {e}", path.display()))
}

/// `peri run DECK --threads N --quiet --out OUT [ARGS…]` with the release binary.
fn peri_run(
    root: &Path,
    deck: &Path,
    threads: usize,
    out: &Path,
    args: &[&str],
) -> Result<(), String> {
    run_in_root(
        Command::new(root.join("target/release/peri"))
            .args(["run", "--quiet", "--threads"])
            .arg(threads.to_string())
            .arg("--out")
            .arg(out)
            .args(args)
            .arg(deck),
    )
}

/// `case=fracture`: a rigid sphere driven at 100 m/s through a glass block (6 912 nodes,
/// 1000 steps, contact on), on 1 and 2 threads; where `lmp` is found, the same problem in
/// LAMMPS (`xtask/bench/fracture.in`, one process) and the ratio of the wall times.
/// `material` is `pmb` (`fracture.peri`, `peri/pmb`) or `lps` (`fracture-lps.peri`,
/// `peri/lps`).
fn fracture_case(root: &Path, material: &str) -> Result<(), String> {
    let name = if material == "pmb" {
        "fracture".to_owned()
    } else {
        format!("fracture-{material}")
    };
    let deck = root.join(format!("xtask/bench/{name}.peri"));
    let dir = root.join(format!("target/bench-{name}"));
    let mut one_thread = f64::NAN;
    for threads in [1, 2] {
        let out = dir.join(format!("threads{threads}"));
        peri_run(root, &deck, threads, &out, &[])?;
        let v = read_summary(&out.join("summary.json"))?;
        let t = &v["timing"];
        let wall = t["wall_s"].as_f64().unwrap_or(f64::NAN);
        if threads == 1 {
            one_thread = wall;
        }
        let broken = v["broken_bond_ends"].as_f64().unwrap_or(f64::NAN)
            / v["bond_ends"].as_f64().unwrap_or(f64::NAN);
        let contact = t["contact_build_s"].as_f64().unwrap_or(f64::NAN) / wall;
        println!(
            "case=fracture material={material} threads={threads} isa={} nodes={} bond_ends={} steps={} wall_s={wall:.3} bond_ends_per_s={:.4e} broken_fraction={broken:.3} contact_build_share={contact:.3}",
            t["instruction_set"].as_str().unwrap_or("?"),
            v["nodes"],
            v["bond_ends"],
            v["steps"],
            t["bond_ends_per_s"].as_f64().unwrap_or(f64::NAN),
        );
    }
    if Command::new("lmp").arg("-h").output().is_err() {
        eprintln!("(no lmp here: skipping LAMMPS on case=fracture; apt-get install lammps)");
        return Ok(());
    }
    let lmp_dir = dir.join("lammps");
    std::fs::create_dir_all(&lmp_dir).map_err(|e| format!("{}: {e}", lmp_dir.display()))?;
    std::fs::copy(
        root.join(format!("xtask/bench/{name}.in")),
        lmp_dir.join("fracture.in"),
    )
    .map_err(|e| format!("{name}.in: {e}"))?;
    let status = Command::new("lmp")
        .args(["-in", "fracture.in", "-log", "log.txt", "-screen", "none"])
        .env("OMP_NUM_THREADS", "1")
        .current_dir(&lmp_dir)
        .status()
        .map_err(|e| format!("lmp: {e}"))?;
    if !status.success() {
        return Err(format!("lmp failed on {name}.in ({status})"));
    }
    let log =
        std::fs::read_to_string(lmp_dir.join("log.txt")).map_err(|e| format!("LAMMPS log: {e}"))?;
    // "Loop time of 6.15298 on 1 procs for 1000 steps with 6912 atoms"
    let lammps = log
        .lines()
        .find_map(|l| l.strip_prefix("Loop time of "))
        .and_then(|l| l.split_whitespace().next())
        .and_then(|t| t.parse::<f64>().ok())
        .ok_or("no `Loop time` in the LAMMPS log")?;
    // "Neighbor list builds = 186" and "Dangerous builds = 0": a dangerous build means
    // contacts were missed, and the comparison would flatter LAMMPS.
    let count = |what: &str| {
        log.lines()
            .find_map(|l| l.strip_prefix(what))
            .map_or("?", str::trim)
            .to_string()
    };
    println!(
        "case=fracture material={material} threads=1 lammps_wall_s={lammps:.3} ratio={:.2} lammps_builds={} lammps_dangerous_builds={}",
        lammps / one_thread,
        count("Neighbor list builds ="),
        count("Dangerous builds ="),
    );
    Ok(())
}

/// `case=impacts`: the concrete slab of the seed's example 2 at full resolution
/// (Δx = 0.02 m) for two impacts on 2 threads: seconds and steps per impact.
fn impacts_case(root: &Path) -> Result<(), String> {
    let deck = root.join("decks/concrete-multi-impact.peri");
    let out = root.join("target/bench-impacts");
    peri_run(root, &deck, 2, &out, &["--set", "impacts=2"])?;
    let v = read_summary(&out.join("out/concrete/summary.json"))?;
    let impacts = v["impacts"].as_array().map_or(0, Vec::len).max(1);
    let wall = v["timing"]["wall_s"].as_f64().unwrap_or(f64::NAN);
    let steps = v["steps"].as_f64().unwrap_or(f64::NAN);
    println!(
        "case=impacts deck=concrete-multi-impact dx=0.02m threads=2 nodes={} impacts={impacts} s_per_impact={:.1} steps_per_impact={:.0} bond_ends_per_s={:.4e}",
        v["nodes"],
        wall / impacts as f64,
        steps / impacts as f64,
        v["timing"]["bond_ends_per_s"].as_f64().unwrap_or(f64::NAN),
    );
    Ok(())
}

/// `case=fatigue`: the notched plate of `decks/fatigue-crack.peri` at full resolution,
/// 2 threads: its cycles in blocks as long as the bond nearest to failure lasts, the
/// blocks, their iterations and seconds.
fn fatigue_case(root: &Path) -> Result<(), String> {
    let deck = root.join("decks/fatigue-crack.peri");
    let out = root.join("target/bench-fatigue");
    peri_run(root, &deck, 2, &out, &[])?;
    let v = read_summary(&out.join("out/fatigue-crack/summary.json"))?;
    let r = &v["relaxation"];
    let wall = v["timing"]["wall_s"].as_f64().unwrap_or(f64::NAN);
    // The load history is one load step; every step after it is a block.
    let blocks = v["steps"].as_f64().unwrap_or(f64::NAN) - 1.0;
    let iterations = r["iterations"].as_f64().unwrap_or(f64::NAN);
    println!(
        "case=fatigue deck=fatigue-crack threads=2 nodes={} cycles={} blocks={blocks} iterations={iterations} iterations_per_block={:.0} wall_s={wall:.1} s_per_block={:.3} broken_bond_ends={}",
        v["nodes"],
        r["cycles"],
        iterations / blocks,
        wall / blocks,
        v["broken_bond_ends"],
    );
    Ok(())
}

/// Explicit steps of the bend for the cost of a step: 100 (2 s) left the ratio to the
/// machine's noise (1.05–1.35 in three runs).
const EXPLICIT_STEPS: u32 = 400;

/// `case=static`: the relaxation solver on a cantilever under a tip load and on a
/// 10⁵-node three-point bend, 2 threads: iterations to converge and seconds; for the bend
/// also the same model's explicit step (`EXPLICIT_STEPS` of them), and an iteration's cost
/// over a step's.
fn static_case(root: &Path) -> Result<(), String> {
    let dir = root.join("target/bench-static");
    let mut per_iteration = f64::NAN;
    for name in ["cantilever", "bend"] {
        let deck = root.join(format!("xtask/bench/static-{name}.peri"));
        let out = dir.join(name);
        peri_run(root, &deck, 2, &out, &[])?;
        let v = read_summary(&out.join("summary.json"))?;
        let r = &v["relaxation"];
        let iterations = r["iterations"].as_f64().unwrap_or(f64::NAN);
        let wall = v["timing"]["wall_s"].as_f64().unwrap_or(f64::NAN);
        per_iteration = wall / iterations;
        println!(
            "case=static deck={name} threads=2 nodes={} load_steps={} iterations={iterations} most_per_load_step={} residual={:.2e} wall_s={wall:.2} s_per_iteration={per_iteration:.4e}",
            v["nodes"],
            v["steps"],
            r["most_iterations_per_load_step"],
            r["last_residual"].as_f64().unwrap_or(f64::NAN),
        );
    }
    // The bend in explicit dynamics: its run block replaced by a fixed number of steps.
    let text = std::fs::read_to_string(root.join("xtask/bench/static-bend.peri"))
        .map_err(|e| format!("static-bend.peri: {e}"))?;
    let explicit: String = text
        .lines()
        .map(|l| match l.starts_with("run ") {
            true => format!("run    {{ steps = {EXPLICIT_STEPS} }}"),
            false => l.to_owned(),
        })
        .collect::<Vec<_>>()
        .join("\n");
    let deck = dir.join("bend-explicit.peri");
    std::fs::write(&deck, explicit).map_err(|e| format!("{}: {e}", deck.display()))?;
    let out = dir.join("bend-explicit");
    peri_run(root, &deck, 2, &out, &[])?;
    let v = read_summary(&out.join("summary.json"))?;
    let per_step = v["timing"]["wall_s"].as_f64().unwrap_or(f64::NAN) / EXPLICIT_STEPS as f64;
    println!(
        "case=static deck=bend threads=2 explicit_s_per_step={per_step:.4e} iteration_over_step={:.3}",
        per_iteration / per_step
    );
    Ok(())
}
