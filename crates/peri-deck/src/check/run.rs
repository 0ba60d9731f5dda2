//! The `run` block: length (duration or steps), time step, surface correction, contact,
//! when a broken bond stops acting, and ending once the impacts are done.

use std::collections::HashMap;

use peri_core::{Scenario, Timestep};

use super::context::*;
use super::Checker;
use crate::ast::Block;
use crate::diagnostic::Diagnostic;
use crate::eval::{Val, Value};
use crate::lowered::*;
use crate::units::{show, Dim};

/// The `run` block's keys that choose the solver and its load history.
struct SolverKeys {
    solver: Option<Val>,
    load_steps: Option<Val>,
    cycles: Option<Val>,
    load_ratio: Option<Val>,
    max_jump: Option<Val>,
}

impl Checker<'_> {
    pub(super) fn run(&mut self, b: &Block, sc: &mut Scenario) -> Option<RunLength> {
        let mut f = self.fields(b, false);
        let length = match (f.take("duration"), f.take("steps")) {
            (Some(d), None) => self
                .positive(&d, Dim::TIME, "duration")
                .map(RunLength::Duration),
            (None, Some(s)) => self.count(&s, "steps").map(RunLength::Steps),
            (Some(d), Some(s)) => {
                self.diags.push(
                    Diagnostic::new(
                        s.span,
                        "give `duration` or `steps`, not both",
                        "second length",
                    )
                    .also(d.span, "first length")
                    .help("keep one of them"),
                );
                None
            }
            (None, None) => {
                self.missing(b, "duration", "e.g. `duration = 30 us` or `steps = 1000`");
                None
            }
        };
        let timestep = f.take("timestep");
        if let Some(t) = &timestep {
            if let Some(ts) = self.timestep(t) {
                sc.timestep = ts;
            }
        }
        let keys = SolverKeys {
            solver: f.take("solver"),
            load_steps: f.take("load_steps"),
            cycles: f.take("cycles"),
            load_ratio: f.take("load_ratio"),
            max_jump: f.take("max_jump"),
        };
        self.solver(b, keys, (&length, timestep.as_ref()), sc);
        if let Some(s) = f.take("surface_correction") {
            match word(&s).as_deref() {
                Some("true") => sc.surface_correction = true,
                Some("false") => sc.surface_correction = false,
                _ => self.diags.push(
                    Diagnostic::new(
                        s.span,
                        "`surface_correction` is `true` or `false`",
                        "not a truth value",
                    )
                    .help("write `surface_correction = true` or leave it out"),
                ),
            }
        }
        if let Some(s) = f.take("contact") {
            match word(&s).as_deref() {
                Some("true") => sc.contact = Some(peri_core::ContactSettings::default()),
                Some("false") => sc.contact = None,
                _ => self.diags.push(
                    Diagnostic::new(s.span, "`contact` is `true` or `false`", "not a truth value")
                        .help("write `contact = true` to keep fragments and bodies from passing through each other"),
                ),
            }
        }
        use peri_core::{BreakOrder, RigidContact};
        if let Some(o) = f.take("break_order") {
            let orders = [
                ("next_step", BreakOrder::NextStep),
                ("same_step", BreakOrder::SameStep),
            ];
            if let Some(x) = self.one_of(&o, "break_order", &orders,
                "`next_step` (the default, as EMU and LAMMPS): a bond found past its threshold still acts in that step; `same_step`: it is gone at once") {
                sc.break_order = x;
            }
        }
        if let Some(o) = f.take("rigid_contact") {
            let ways = [
                ("substeps", RigidContact::Substeps),
                ("plain_step", RigidContact::PlainStep),
            ];
            if let Some(x) = self.one_of(&o, "rigid_contact", &ways,
                "`substeps` (the default): nodes take a rigid body's push in substeps; `plain_step`: once a step, as LAMMPS' `fix indent`") {
                sc.rigid_contact = x;
            }
        }
        if let Some(u) = f.take("until") {
            match word(&u).as_deref() {
                Some("impacts_done") => {
                    if !sc.impactors.is_empty() {
                        sc.stop_after_impacts = true;
                    } else {
                        self.diags.push(
                            Diagnostic::new(u.span, "no impactor to wait for", "nothing to wait for")
                                .help("add an `impactor` block (one without `impacts` makes one impact), or drop `until` and let `duration` end the run"),
                        );
                    }
                }
                _ => self.diags.push(
                    Diagnostic::new(u.span, "`until` takes `impacts_done`", "not a stopping condition")
                        .help("write `until = impacts_done` to end the run once every impactor's impacts are over (`duration` stays the limit)"),
                ),
            }
        }
        self.finish(
            f,
            &[
                "duration",
                "steps",
                "timestep",
                "surface_correction",
                "contact",
                "break_order",
                "rigid_contact",
                "until",
                "solver",
                "load_steps",
                "cycles",
                "load_ratio",
                "max_jump",
            ],
        );
        length
    }

    /// `solver = explicit` (the default) or `relaxation(tolerance = …, max_iterations =
    /// …)`, with `load_steps` over the run's `duration` and then, with `cycles`, fatigue
    /// cycles.
    fn solver(
        &mut self,
        b: &Block,
        keys: SolverKeys,
        (length, timestep): (&Option<RunLength>, Option<&Val>),
        sc: &mut Scenario,
    ) {
        let relaxation = match &keys.solver {
            None => None,
            Some(v) if word(v).as_deref() == Some("explicit") => None,
            Some(v) => match call(v).filter(|(n, _)| n.text == "relaxation") {
                Some((name, args)) => {
                    let (name, args) = (name.clone(), args.to_vec());
                    Some((
                        v.span,
                        self.args(&name, &args, &["tolerance", "max_iterations"]),
                    ))
                }
                None => {
                    self.diags.push(
                        Diagnostic::new(v.span, "`solver` is `explicit` or `relaxation(…)`", "neither")
                            .help("write `solver = relaxation(tolerance = 1e-5, max_iterations = 100000)` for quasi-static loading, or leave `solver` out for explicit dynamics"),
                    );
                    return;
                }
            },
        };
        let Some((span, mut a)) = relaxation else {
            if let Some(n) = &keys.load_steps {
                self.diags.push(
                    Diagnostic::new(n.span, "`load_steps` needs `solver = relaxation(…)`", "no load steps in dynamics")
                        .help("explicit dynamics steps at the stable step; add `solver = relaxation(tolerance = 1e-5)` to load quasi-statically"),
                );
            }
            if keys.cycles.is_none() {
                // `load_ratio` or `max_jump` alone.
                let _ = self.cycling(&keys);
            }
            if let Some(n) = &keys.cycles {
                self.diags.push(
                    Diagnostic::new(n.span, "`cycles` needs `solver = relaxation(…)`", "no cycles in dynamics")
                        .help("fatigue cycles are relaxed at their peak and trough: add `solver = relaxation(tolerance = 1e-5)`; under impacts, `cycles_per_impact` in the material says what one impact stands for"),
                );
            }
            return;
        };
        let Ok(cycles) = self.cycling(&keys) else {
            return;
        };
        let Some(peri_core::RelaxedRest {
            tolerance,
            max_iterations,
        }) = self.relaxation_settings(&mut a)
        else {
            return;
        };
        let steps = match keys.load_steps {
            Some(n) => {
                let help = "the load history over `duration` is taken in this many equal steps";
                match self.at_least_one(&n, "load_steps", "no load step", help) {
                    Some(k) => k,
                    None => return,
                }
            }
            None => 1,
        };
        if let Some(t) = timestep {
            self.diags.push(
                Diagnostic::new(t.span, "a relaxation has no `timestep`", "not used")
                    .also(span, "relaxation chosen here")
                    .help("its iterations take the bonds' stable step; the load step is `duration` / `load_steps`: drop `timestep`"),
            );
            return;
        }
        let duration = match length {
            Some(RunLength::Duration(d)) => *d,
            Some(RunLength::Steps(_)) => {
                self.diags.push(
                    Diagnostic::new(b.span, "a relaxation's length is a `duration` with `load_steps`, not `steps`", "steps given")
                        .also(span, "relaxation chosen here")
                        .help("write e.g. `duration = 1 s, load_steps = 20`: the load history over `duration` in 20 steps"),
                );
                return;
            }
            None => return,
        };
        if let Some(imp) = sc.impactors.first() {
            self.diags.push(
                Diagnostic::new(span, "a relaxation cannot fly an impactor", format!("impactor `{}`", imp.name))
                    .help("load through `velocity` conditions, indenters or loads; an impactor's flight is dynamics (leave `solver` out)"),
            );
            return;
        }
        sc.solver = peri_core::Solver::Relaxation(peri_core::Relaxation {
            tolerance,
            max_iterations,
            load_step: duration / steps as f64,
            cycles: cycles.map(|(count, ratio, max_jump)| peri_core::Cycling {
                count,
                ratio,
                start: duration,
                period: duration,
                max_jump,
            }),
        });
    }

    /// `cycles` (at least 1), `load_ratio` (in [0, 1), 0 by default) and `max_jump` (at
    /// least 1, unbounded by default) as count, ratio and largest jump; `Ok(None)`
    /// without `cycles`, `Err` with a diagnostic.
    fn cycling(&mut self, keys: &SolverKeys) -> Result<Option<(u64, f64, u64)>, ()> {
        let Some(n) = &keys.cycles else {
            let extra = [
                ("load_ratio", &keys.load_ratio),
                ("max_jump", &keys.max_jump),
            ];
            if let Some((key, v)) = extra.iter().find_map(|(k, v)| v.as_ref().map(|v| (k, v))) {
                self.diags.push(
                    Diagnostic::new(v.span, format!("`{key}` needs `cycles`"), "no fatigue cycles")
                        .help(format!("`cycles = 100000` repeats the load history's end and `load_ratio` of it; drop `{key}` or give `cycles`")),
                );
                return Err(());
            }
            return Ok(None);
        };
        let help = "the load history's end and `load_ratio` of it, repeated this many times";
        let count = self.at_least_one(n, "cycles", "no cycle", help).ok_or(())?;
        let ratio = match &keys.load_ratio {
            Some(r) => match self.quantity(r, Dim::NONE, "load_ratio").ok_or(())? {
                x if (0.0..1.0).contains(&x) => x,
                x => {
                    self.diags.push(
                        Diagnostic::new(r.span, "`load_ratio` is the trough over the peak, from 0 up to below 1", show(x))
                            .help("`load_ratio = 0` cycles between the peak and no load, `load_ratio = 0.1` between the peak and a tenth of it"),
                    );
                    return Err(());
                }
            },
            None => 0.0,
        };
        let max_jump = match &keys.max_jump {
            Some(j) => {
                let help = "1 runs the cycles one by one; leave it out to jump as far as the bond nearest to failure lasts";
                self.at_least_one(j, "max_jump", "no cycle", help)
                    .ok_or(())?
            }
            None => u64::MAX,
        };
        Ok(Some((count, ratio, max_jump)))
    }

    /// A relaxation's `tolerance` (below 1; 1e-5 by default) and `max_iterations` (at
    /// least 1; 100 000 by default), taken from the call's arguments `a`: the solver's and
    /// a relaxed rest's.
    pub(super) fn relaxation_settings(
        &mut self,
        a: &mut HashMap<String, Val>,
    ) -> Option<peri_core::RelaxedRest> {
        let tolerance = match a.remove("tolerance") {
            Some(t) => match self.positive(&t, Dim::NONE, "tolerance")? {
                x if x < 1.0 => x,
                x => {
                    self.diags.push(
                        Diagnostic::new(
                            t.span,
                            "the tolerance is the residual over the applied load, below 1",
                            format!("{} ≥ 1", show(x)),
                        )
                        .help("1e-5 is usual; 1e-3 for a quick look"),
                    );
                    return None;
                }
            },
            None => 1e-5,
        };
        let max_iterations = match a.remove("max_iterations") {
            Some(m) => {
                let help = "100000 is usual; a relaxation stops as soon as it has converged";
                self.at_least_one(&m, "max_iterations", "no iteration", help)?
            }
            None => 100_000,
        };
        Some(peri_core::RelaxedRest {
            tolerance,
            max_iterations,
        })
    }

    /// A whole number of at least 1 for `key`, or a diagnostic: `none` labels a 0, with
    /// `help` (what is not a whole number `count` has told already).
    fn at_least_one(&mut self, v: &Val, key: &str, none: &str, help: &str) -> Option<u64> {
        match self.count(v, key)? {
            0 => {
                self.diags.push(
                    Diagnostic::new(v.span, format!("`{key}` must be at least 1"), none)
                        .help(help.to_owned()),
                );
                None
            }
            n => Some(n),
        }
    }

    /// The value that the word `v` of `key` names among `options`, or a diagnostic that
    /// lists them, with `help`.
    pub(super) fn one_of<T: Copy>(
        &mut self,
        v: &Val,
        key: &str,
        options: &[(&str, T)],
        help: &str,
    ) -> Option<T> {
        let w = word(v);
        let found = options.iter().find(|(name, _)| w.as_deref() == Some(*name));
        if found.is_none() {
            let names: Vec<String> = options.iter().map(|(n, _)| format!("`{n}`")).collect();
            self.diags.push(
                Diagnostic::new(
                    v.span,
                    format!("`{key}` is {}", names.join(" or ")),
                    "not one of them",
                )
                .help(help.to_owned()),
            );
        }
        found.map(|(_, x)| *x)
    }

    pub(super) fn timestep(&mut self, v: &Val) -> Option<Timestep> {
        if let Value::Num { .. } = v.v {
            return self.positive(v, Dim::TIME, "timestep").map(Timestep::Fixed);
        }
        let Some((name, args)) = call(v).filter(|(n, _)| n.text == "auto") else {
            self.diags.push(
                Diagnostic::new(
                    v.span,
                    "`timestep` is `auto(safety = …)` or a time",
                    "neither",
                )
                .help("write `timestep = auto(safety = 0.8)` or `timestep = 10 ns`"),
            );
            return None;
        };
        let (name, args) = (name.clone(), args.to_vec());
        let mut a = self.args(&name, &args, &["safety"]);
        let safety = match a.remove("safety") {
            Some(s) => {
                let x = self.positive(&s, Dim::NONE, "safety")?;
                if x > 1.0 {
                    self.diags.push(
                        Diagnostic::new(
                            s.span,
                            "the safety factor must be at most 1",
                            format!("{} > 1", show(x)),
                        )
                        .help("0.8 is usual; above 1 the step exceeds the stable estimate"),
                    );
                    return None;
                }
                x
            }
            None => 0.8,
        };
        Some(Timestep::Auto { safety })
    }
}
