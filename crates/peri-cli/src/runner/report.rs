//! What a run says: what it will do before the first step, and what it did at the end
//! (with its outputs closed and the summary written).

use peri_core::comm::{self, agree};
use peri_vtk::summary::Timing;

use super::{Run, RunError};

/// What the run will do, and (collective) how the model is spread over the ranks.
pub(super) fn announce(r: &Run<'_>) {
    let (sim, ranks) = (&r.sim, r.comm().size());
    if r.prints() {
        crate::say!(
            "{}: {} nodes, {} bond ends, {} {:.3e} s, {} {}, {} threads{}, {} bond loop (set up in {:.2} s){}",
            r.path.display(),
            sim.global_nodes(),
            sim.global_bond_ends(),
            if sim.relaxes() { "relaxation, load step" } else { "Δt" },
            sim.dt(),
            r.total,
            match (sim.relaxes(), sim.cycling_settings()) {
                (true, Some(c)) => format!("load steps, then {} cycles to {} of the load", c.count, c.ratio),
                (true, None) => "load steps".to_owned(),
                _ => "steps".to_owned(),
            },
            sim.threads(),
            if ranks > 1 {
                format!(" on each of {ranks} ranks")
            } else {
                String::new()
            },
            sim.isa(),
            r.setup_s,
            if r.resumed {
                format!(", resuming at step {}", sim.step_count())
            } else {
                String::new()
            }
        );
    }
    if ranks > 1 && !r.opt.quiet {
        // Collective: every rank adds its counts, rank 0 prints the spread.
        let nd = sim.nodes();
        let mine = [nd.n_owned, sim.bonds().len(), nd.len() - nd.n_owned].map(|x| x as f64);
        let mut spread = [mine[0], mine[1], mine[2], -mine[0], -mine[1], -mine[2]];
        r.comm().max_f64(&mut spread);
        if r.prints() {
            crate::say!(
                "  per rank: {}–{} nodes, {}–{} bond ends, {}–{} ghosts",
                -spread[3],
                spread[0],
                -spread[4],
                spread[1],
                -spread[5],
                spread[2]
            );
        }
    }
}

/// The force passes of this run: its `steps` steps, or where it relaxes (as its solver
/// or in its rests) the relaxation's iterations since `iterations_at_start` too.
fn passes(sim: &peri_core::Simulation, steps: u64, iterations_at_start: u64) -> f64 {
    let iterations = sim
        .relaxation_report()
        .map_or(0, |x| x.iterations - iterations_at_start);
    match sim.relaxes() {
        true => iterations as f64,
        false => (steps + iterations) as f64,
    }
}

/// Closes the outputs of a finished run and prints what it did.
pub(super) fn report(mut r: Run<'_>) -> Result<(), RunError> {
    r.progress.done();
    let c = r.sim.comm();
    let wall_s = r.clock.elapsed().as_secs_f64();
    let steps = r.sim.step_count() - r.start_step;
    let timing = Timing {
        setup_s: r.setup_s,
        wall_s,
        bond_ends_per_s: r.sim.global_bond_ends() as f64
            * passes(&r.sim, steps, r.iterations_at_start)
            / wall_s.max(1e-9),
        comm_s: comm::max_f64(c, r.sim.comm_seconds() - r.comm_at_start),
        contact_build_s: comm::max_f64(c, r.sim.contact_build_seconds() - r.contact_at_start),
        contact_rebuilds: r.sim.contact_rebuilds(),
        instruction_set: r.sim.isa().to_string(),
    };
    let rate = timing.bond_ends_per_s;
    agree(c, r.out.write_last(&r.sim))?;
    let pvds = agree(c, r.out.finish(&r.sim, r.path, None, timing))?;
    if r.opt.quiet {
        return Ok(());
    }
    // Collective: every rank sums, rank 0 prints.
    let o = r.sim.observables();
    if c.rank() != 0 {
        return Ok(());
    }
    match r.sim.relaxation_report().filter(|_| r.sim.relaxes()) {
        Some(x) => {
            let (what, each) = match r.sim.cycling_settings() {
                Some(_) => (
                    format!(
                        "load steps and blocks of cycles ({} cycles)",
                        r.sim.cycles()
                    ),
                    "step",
                ),
                None => ("load steps".to_owned(), "load step"),
            };
            crate::say!(
                "done: {steps} {what}, {} iterations (at most {} a {each}), in {wall_s:.1} s ({rate:.3e} bond ends/s)",
                x.iterations,
                x.most_iterations,
            )
        }
        None => crate::say!("done: {steps} steps in {wall_s:.1} s ({rate:.3e} bond ends/s)"),
    }
    crate::say!("  simulated time   {:.4e} s", o.time);
    crate::say!(
        "  kinetic energy   {:.4e} J (nodes) + {:.4e} J (impactors)",
        o.kinetic_energy,
        o.rigid_kinetic_energy
    );
    crate::say!("  bond energy      {:.4e} J", o.strain_energy);
    crate::say!(
        "  broken bond ends {}   max damage {:.3}   mean damage {:.3e}",
        o.broken_bond_ends,
        o.max_damage,
        o.mean_damage
    );
    let records = r.sim.impact_records();
    if !records.is_empty() {
        crate::say!("  impact  start [s]    peak force [N]  peak accel [m/s²]  rebound [m/s]  lost [J]    broken  max damage");
        for r in records {
            crate::say!(
                "  {:>6}  {:.4e}  {:.4e}      {:.4e}         {:>9.3}      {:.3e}  {:>8}  {:.3}",
                r.index,
                r.start_time,
                r.peak_force,
                r.peak_acceleration,
                r.rebound_speed,
                r.energy_lost,
                r.broken_bond_ends,
                r.max_damage
            );
        }
    }
    for p in pvds {
        crate::say!("  open {} in ParaView", p.display());
    }
    Ok(())
}
