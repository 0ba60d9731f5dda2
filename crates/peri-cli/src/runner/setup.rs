//! Building the model of a checked deck, and `peri check`: what the model is (bodies,
//! nodes, bonds, memory, time step, outputs) and how a run on N MPI ranks would split it.

use std::path::Path;
use std::sync::Arc;

use peri_core::comm::{Comm, Solo};
use peri_core::{BoundaryCondition, Simulation, Timestep};
use peri_deck::{CheckedDeck, Every, Output, RunLength};

use super::error::RunError;

/// The model of `deck` (read from `path`) on `threads` threads over `comm`; a model
/// peri-core refuses is pointed back at the deck. Unless `force`, a model whose estimated
/// memory exceeds what the machine has available is refused before anything big is made.
pub(crate) fn build(
    deck: &CheckedDeck,
    path: &Path,
    threads: usize,
    comm: Arc<dyn Comm>,
    force: bool,
) -> Result<Simulation, RunError> {
    if !force {
        refuse_too_large(deck, comm.size())?;
    }
    Simulation::new_distributed(&deck.scenario, threads, comm).map_err(|e| {
        let source = std::fs::read_to_string(path).unwrap_or_default();
        RunError::Deck(peri_deck::core_error(&e, deck).render(&path.display().to_string(), &source))
    })
}

/// Refuses a model that would not fit: its footprint estimated from counts against
/// `MemAvailable` of `/proc/meminfo` (not checked where that cannot be read). Each of the
/// `ranks` builds the whole model before it keeps its part.
fn refuse_too_large(deck: &CheckedDeck, ranks: usize) -> Result<(), RunError> {
    let Some(free) = available_bytes() else {
        return Ok(());
    };
    let f = peri_core::estimate(&deck.scenario);
    if f.bytes <= free {
        return Ok(());
    }
    let per_rank = if ranks > 1 {
        " on each MPI rank (each builds the whole model before keeping its part)"
    } else {
        ""
    };
    Err(RunError::Usage(format!(
        "the model would need about {:.1} GB{per_rank} ({:.3e} nodes, {:.3e} bond ends), but {:.1} GB are available: coarsen the lattice (e.g. a larger `--set dx=…`) or shrink the bodies; `--force` builds it anyway",
        f.bytes / 1e9,
        f.nodes,
        f.bond_ends,
        free / 1e9
    )))
}

/// The memory the system can give without swapping [bytes], if it says.
fn available_bytes() -> Option<f64> {
    let info = std::fs::read_to_string("/proc/meminfo").ok()?;
    let line = info.lines().find(|l| l.starts_with("MemAvailable:"))?;
    let kb: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb * 1024.0)
}

/// The deck's warnings (values outside their plausible ranges), rendered against its
/// text; empty when there are none.
pub(crate) fn deck_warnings(deck: &CheckedDeck, path: &Path) -> String {
    if deck.warnings.is_empty() {
        return String::new();
    }
    let source = std::fs::read_to_string(path).unwrap_or_default();
    peri_deck::render_all(&deck.warnings, &path.display().to_string(), &source)
}

/// Steps to run for `len` with step `dt` [s].
pub fn steps(len: RunLength, dt: f64) -> u64 {
    match len {
        RunLength::Steps(n) => n,
        // With the slack of `time_over`: a duration of whole steps is that many.
        RunLength::Duration(t) => ((t / dt - 1e-6).ceil() as u64).max(1),
    }
}

/// Whether a run of length `len` is over at step `step`, time `t` [s], with the next
/// step `dt` [s]: a duration is met once the time has reached it (to a millionth of a
/// step, so that round-off in the sum of the steps adds none).
pub fn over(len: RunLength, step: u64, t: f64, dt: f64) -> bool {
    matches!(len, RunLength::Steps(n) if step >= n) || time_over(len, t, dt)
}

/// Whether a run of length `len` has reached its duration at time `t` [s] with the next
/// step `dt` [s] (never for a length in steps).
pub fn time_over(len: RunLength, t: f64, dt: f64) -> bool {
    matches!(len, RunLength::Duration(d) if t >= d - 1e-6 * dt)
}

/// Steps still to go at step `step`, time `t` [s], at the present step `dt` [s] (an
/// estimate when the step follows the contacts).
pub fn steps_left(len: RunLength, step: u64, t: f64, dt: f64) -> u64 {
    if over(len, step, t, dt) {
        return 0;
    }
    match len {
        RunLength::Steps(n) => n - step,
        RunLength::Duration(d) => (((d - t) / dt).ceil() as u64).max(1),
    }
}

/// Builds the model and prints what it is: bodies, nodes, bonds, memory, time step; with
/// `ranks`, how a run on that many MPI ranks would split it.
pub fn check(
    deck: &CheckedDeck,
    path: &Path,
    ranks: Option<usize>,
    force: bool,
) -> Result<(), RunError> {
    crate::say_err_raw!("{}", deck_warnings(deck, path));
    let sim = build(deck, path, 0, Arc::new(Solo), force)?;
    let sc = &deck.scenario;
    crate::say!("{}: ok", path.display());
    for g in &deck.geometry {
        crate::say!("  {} {}", g.kind, g.path);
        for line in &g.lines {
            crate::say!("             {line}");
        }
    }
    for (b, body) in sc.bodies.iter().enumerate() {
        let n = sim.nodes().body[..sim.nodes().n_owned]
            .iter()
            .filter(|&&x| x as usize == b)
            .count();
        crate::say!(
            "  body {:<12} {:>9} nodes   material {}, horizon {} m",
            body.name,
            n,
            sc.materials[body.material].name,
            peri_deck::units::show(body.horizon)
        );
    }
    for m in &sc.materials {
        if let (Some(l), peri_core::Stiffness::BulkModulus(k)) = (m.lps, m.stiffness) {
            let mu = l.shear_modulus;
            let nu = (3.0 * k - 2.0 * mu) / (2.0 * (3.0 * k + mu));
            let omega = match l.influence {
                peri_core::Influence::Unit => "ω = 1",
                peri_core::Influence::Inverse => "ω = δ/|ξ|",
            };
            crate::say!(
                "  material {:<8} LPS: K {:.4} GPa, μ {:.4} GPa (ν {nu:.4}, E {:.4} GPa), {omega}",
                m.name,
                k / 1e9,
                mu / 1e9,
                9.0 * k * mu / (3.0 * k + mu) / 1e9,
            );
        }
    }
    crate::say!("  nodes      {:>12}", sim.nodes().n_owned);
    crate::say!("  bond ends  {:>12}", sim.bonds().len());
    for (cut, ends) in sim.cut_bond_ends() {
        crate::say!("  cut        {ends:>12} bond ends by {cut}");
    }
    crate::say!("  memory     {:>12.1} MB", sim.memory_bytes() as f64 / 1e6);
    let rule = match sc.timestep {
        Timestep::Auto { safety } => format!("auto, safety {safety}"),
        Timestep::Fixed(_) => "fixed".to_owned(),
    };
    crate::say!("  stable Δt  {:>12.4e} s (bonds)", sim.stable_dt());
    if let peri_core::Solver::Relaxation(r) = sc.solver {
        crate::say!(
            "  solver     relaxation: converged at a residual of {:e} of the applied load, at most {} iterations a relaxation, each a pseudo-step of the stable Δt",
            r.tolerance,
            r.max_iterations
        );
        crate::say!("  load step  {:>12.4e} s", sim.base_dt());
        if let Some(c) = r.cycles {
            crate::say!(
                "  cycles     {:>12} between the load history's end and {} of it, in blocks as long as the bond nearest to failure lasts",
                c.count,
                c.ratio
            );
        }
    } else {
        crate::say!("  Δt         {:>12.4e} s ({rule})", sim.base_dt());
    }
    if sim.adaptive_dt() {
        crate::say!(
            "             at most; shorter where nodes touch (contact springs are stiffer than bonds), {:.4e} s now",
            sim.dt()
        );
    }
    let n = steps(deck.run, sim.base_dt());
    crate::say!(
        "  {:<10} {:>12} ({:.4e} s){}",
        if sim.relaxes() { "load steps" } else { "steps" },
        n,
        n as f64 * sim.base_dt(),
        if deck.scenario.stop_after_impacts {
            ", or fewer: the run ends when the impacts are done"
        } else if sim.adaptive_dt() {
            ", or more where nodes touch"
        } else {
            ""
        }
    );
    // How long each impactor flies before it first reaches a node, and how far.
    let length = n as f64 * sim.base_dt();
    for (k, imp) in sc.impactors.iter().enumerate() {
        let v = imp.velocity;
        let speed = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
        match sim.first_touch(k, length) {
            _ if speed == 0.0 => crate::say!("  impactor   {} at rest: it touches only what comes to it", imp.name),
            Some(t) => crate::say!(
                "  impactor   {} reaches the first node after {:.4e} s of flight ({:.4e} m at {} m/s; {:.0} % of the run)",
                imp.name,
                t,
                t * speed,
                peri_deck::units::show(speed),
                100.0 * t / length
            ),
            None => crate::say!(
                "  warning: impactor `{}` reaches no node in the run's {length:.4e} s ({:.4e} m of flight at {} m/s): move it closer, or run longer",
                imp.name,
                length * speed,
                peri_deck::units::show(speed)
            ),
        }
    }
    // What each body force and traction carries in all (a traction: over the face found).
    for l in sim.body_loads() {
        let bc = &sc.boundary_conditions[l.condition];
        let [fx, fy, fz] = l.force;
        let face = match bc {
            BoundaryCondition::Traction { .. } => format!(" over {:.4e} m² of face", l.area),
            _ => String::new(),
        };
        let amplitude = match bc.amplitude() {
            Some(a) if !a.is_constant() => " at amplitude 1 (times a(t))",
            _ => "",
        };
        crate::say!(
            "  {:<10} {} nodes carry ({fx:.4e}, {fy:.4e}, {fz:.4e}) N{face}{amplitude}",
            if face.is_empty() {
                "body force"
            } else {
                "traction"
            },
            l.nodes,
        );
    }
    for w in sim.warnings() {
        crate::say!("  warning: {w}");
    }
    if let Some(ranks) = ranks {
        print_plan(&sim, ranks)?;
    }
    for o in &deck.outputs {
        match o {
            Output::Vtk {
                every,
                to,
                fields,
                compression,
            } => crate::say!(
                "  output     vtk every {} → {} ({}; {})",
                every_text(*every),
                to.display(),
                fields
                    .iter()
                    .map(|f| f.name())
                    .collect::<Vec<_>>()
                    .join(", "),
                compression.name()
            ),
            Output::History { every, to } => crate::say!(
                "  output     history every {} → {}",
                every_text(*every),
                to.display()
            ),
            Output::Impacts { to } => crate::say!("  output     impacts → {}", to.display()),
            Output::Summary { to } => crate::say!("  output     summary → {}", to.display()),
        }
    }
    Ok(())
}

/// The split over `ranks` MPI ranks, a line per rank.
fn print_plan(sim: &Simulation, ranks: usize) -> Result<(), RunError> {
    let n = sim.nodes().n_owned;
    if ranks > n {
        return Err(RunError::Usage(format!(
            "--ranks {ranks}: the model has {n} nodes, so some rank would own none; use at most {n}"
        )));
    }
    let parts = peri_core::decomposition::plan(sim.nodes(), sim.bonds(), ranks)
        .map_err(|e| RunError::Usage(format!("--ranks {ranks}: {e}")))?;
    crate::say!(
        "  on {ranks} MPI ranks (recursive bisection by bond ends; each rank builds the whole model, {:.1} MB, before it keeps its part):",
        sim.memory_bytes() as f64 / 1e6
    );
    crate::say!("    rank        nodes     bond ends     ghosts    memory");
    for (r, p) in parts.iter().enumerate() {
        let bytes = (p.nodes + 1) * 4
            + p.bond_ends * 11
            + (p.nodes + p.ghosts) * Simulation::BYTES_PER_NODE;
        crate::say!(
            "    {r:>4}  {:>11}  {:>12}  {:>9}  {:>8.1} MB",
            p.nodes,
            p.bond_ends,
            p.ghosts,
            bytes as f64 / 1e6
        );
    }
    Ok(())
}

fn every_text(e: Every) -> String {
    match e {
        Every::Time(t) => format!("{t:e} s"),
        Every::Steps(n) => format!("{n} steps"),
    }
}
