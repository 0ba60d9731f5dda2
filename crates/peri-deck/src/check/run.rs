//! The `run` block: length (duration or steps), time step, surface correction, contact,
//! when a broken bond stops acting, and ending once the impacts are done.

use peri_core::{Scenario, Timestep};

use super::context::*;
use super::Checker;
use crate::ast::Block;
use crate::diagnostic::Diagnostic;
use crate::eval::{Val, Value};
use crate::lowered::*;
use crate::units::{show, Dim};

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
        if let Some(t) = f.take("timestep") {
            if let Some(ts) = self.timestep(&t) {
                sc.timestep = ts;
            }
        }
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
            ],
        );
        length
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
