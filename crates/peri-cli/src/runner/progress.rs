//! Progress on stderr while a run steps.

use std::time::Instant;

use peri_core::comm::Comm;
use peri_core::Simulation;

/// Progress on stderr: a bar on a terminal, a line every tenth of the run otherwise.
///
/// In a distributed run there is no bar: the lines come at fixed steps, since counting
/// broken bonds is collective, and only rank 0 prints them.
pub(crate) struct Progress {
    bar: Option<indicatif::ProgressBar>,
    total: u64,
    next_line: u64,
    last_detail: Instant,
    quiet: bool,
    print: bool,
}

impl Progress {
    pub fn new(total: u64, start: u64, quiet: bool, comm: &dyn Comm) -> Self {
        use std::io::IsTerminal;
        let alone = comm.size() == 1;
        let bar = (!quiet && alone && std::io::stderr().is_terminal()).then(|| {
            let b = indicatif::ProgressBar::new(total);
            b.set_style(
                indicatif::ProgressStyle::with_template(
                    "{bar:30} {pos}/{len} steps  {msg}  {per_sec}  ETA {eta}",
                )
                .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
            );
            b.set_position(start);
            b
        });
        Self {
            bar,
            total,
            next_line: start + total.div_ceil(10),
            last_detail: Instant::now(),
            quiet,
            print: comm.rank() == 0,
        }
    }

    /// Shows step `sim.step_count()` of `total` (an estimate that a step following the
    /// contacts revises), at `rate` [steps/s].
    pub fn update(&mut self, sim: &Simulation, rate: f64, total: u64) {
        if self.quiet {
            return;
        }
        if total != self.total {
            self.total = total;
            if let Some(b) = &self.bar {
                b.set_length(total);
            }
        }
        let step = sim.step_count();
        let line = |broken: u64| match sim.cycling_settings() {
            Some(c) => format!(
                "t {:.4e} s  broken {broken}  cycles {}/{}",
                sim.time(),
                sim.cycles(),
                c.count
            ),
            None => format!(
                "t {:.4e} s  broken {broken}  impacts {}",
                sim.time(),
                sim.impact_records().len()
            ),
        };
        if let Some(b) = &self.bar {
            b.set_position(step);
            // Counting broken bonds is a pass over every bond: once a second.
            if self.last_detail.elapsed().as_secs_f64() > 1.0 {
                b.set_message(line(sim.observables().broken_bond_ends));
                self.last_detail = Instant::now();
            }
        } else if step >= self.next_line || step >= self.total {
            self.next_line = step + self.total.div_ceil(10);
            let remaining = (self.total - step.min(self.total)) as f64 / rate.max(1e-9);
            let broken = sim.observables().broken_bond_ends;
            if self.print {
                // (A relaxation's load steps can take seconds each.)
                let digits = if rate < 10.0 { 2 } else { 0 };
                // Blocks of fatigue cycles last as long as the bonds do: no ETA.
                let (of, eta) = match sim.cycles_left() {
                    0 => (
                        format!("/{}", self.total),
                        format!("  ETA {remaining:.0} s"),
                    ),
                    _ => (String::new(), String::new()),
                };
                crate::say_err!(
                    "  step {step}{of}  {}  {rate:.digits$} steps/s{eta}",
                    line(broken),
                );
            }
        }
    }

    pub fn done(&self) {
        if let Some(b) = &self.bar {
            b.finish_and_clear();
        }
    }
}
