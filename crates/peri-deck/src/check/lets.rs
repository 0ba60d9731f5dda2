//! `let` variables and `--set` overrides: each bound once, in deck order, an override
//! replacing the deck's value; an override naming no variable is an error.

use std::collections::HashMap;

use super::context::*;
use super::Checker;
use crate::ast::{Deck, Expr, Item, Name, Span};
use crate::diagnostic::Diagnostic;
use crate::eval::{Val, Value};
use crate::lowered::*;
use crate::suggest::did_you_mean;
use crate::units::{self, Dim};

impl Checker<'_> {
    pub(super) fn lets(&mut self, deck: &Deck, overrides: &[Override]) {
        let mut seen: HashMap<&str, Span> = HashMap::new();
        let mut used = vec![false; overrides.len()];
        for item in &deck.items {
            let Item::Let { name, value } = item else {
                continue;
            };
            if units::is_unit_name(&name.text) {
                self.diags.push(
                    Diagnostic::new(
                        name.span,
                        format!("`{}` is a unit and cannot be a variable", name.text),
                        "reserved",
                    )
                    .help("pick another name, e.g. `let dx = 0.5 mm`"),
                );
                continue;
            }
            if let Some(first) = seen.insert(&name.text, name.span) {
                self.diags.push(
                    Diagnostic::new(
                        name.span,
                        format!("`{}` is defined twice", name.text),
                        "defined again here",
                    )
                    .also(first, "first defined here")
                    .help("remove one, or use `--set` to change a value from the command line"),
                );
                continue;
            }
            let v = match overrides.iter().position(|o| o.name == name.text) {
                Some(k) => {
                    used[k] = true;
                    self.override_value(&overrides[k], name, value)
                }
                None => self.env.eval(value, &mut self.diags),
            };
            self.env.bind(&name.text, v);
        }
        for (o, u) in overrides.iter().zip(used) {
            if !u {
                let known: Vec<&str> = seen.keys().copied().collect();
                let mut d = Diagnostic::new(
                    Span::default(),
                    format!("--set {}: the deck defines no `let {}`", o.name, o.name),
                    "the deck starts here",
                );
                d = match did_you_mean(&o.name, known.iter().copied()) {
                    Some(s) => d.help(format!("did you mean `--set {s}=…`?")),
                    None if known.is_empty() => d.help("the deck has no `let` variables to set"),
                    None => d.help(format!("variables you can set: {}", sorted(known))),
                };
                self.diags.push(d);
            }
        }
    }

    /// The value of `--set NAME=VALUE` for the `let` at `at`. Against the deck's own
    /// `value`, a value of another dimension is refused here, on the command line's
    /// account, rather than wherever the variable is used.
    pub(super) fn override_value(&mut self, o: &Override, at: &Name, value: &Expr) -> Val {
        let bad = |msg: String| {
            Diagnostic::new(
                at.span,
                format!("--set {}={}: {msg}", o.name, o.value),
                "the variable set from the command line",
            )
            .help("give a value with its unit, e.g. `--set dx=0.5mm`")
        };
        match crate::parse::parse_expr(&o.value) {
            Ok(e) => {
                let mut inner = Vec::new();
                let v = self.env.eval(&e, &mut inner);
                if let Some(d) = inner.first() {
                    self.diags.push(bad(d.message.clone()));
                    return Val {
                        v: Value::Poison,
                        span: at.span,
                    };
                }
                let own = self.env.eval(value, &mut Vec::new()).v;
                if let (Value::Num { dim: given, .. }, Value::Num { dim: wanted, .. }) =
                    (&v.v, &own)
                {
                    if given != wanted {
                        let name = |d: &Dim| {
                            d.name()
                                .map_or_else(|| format!("in {}", d.si_unit()), str::to_owned)
                        };
                        let unit = wanted.example();
                        self.diags.push(
                            Diagnostic::new(
                                at.span,
                                format!(
                                    "--set {}={} (on the command line): the deck's `{}` is {}, this value is {}",
                                    o.name, o.value, o.name, name(wanted), name(given)
                                ),
                                "the variable set from the command line",
                            )
                            .help(if *wanted == Dim::NONE {
                                format!("give a plain number: `--set {}=…`", o.name)
                            } else {
                                format!("give it with its unit: `--set {}={}{unit}`", o.name, o.value)
                            }),
                        );
                        return Val {
                            v: Value::Poison,
                            span: at.span,
                        };
                    }
                }
                Val {
                    v: v.v,
                    span: at.span,
                }
            }
            Err(d) => {
                self.diags.push(bad(d.message));
                Val {
                    v: Value::Poison,
                    span: at.span,
                }
            }
        }
    }
}
