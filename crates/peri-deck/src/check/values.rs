//! Arguments of calls and the scalar and vector values of keys: quantities checked by
//! dimension, positive and non-negative numbers, counts, directions, material names.

use std::collections::HashMap;

use peri_core::Vec3;

use super::context::*;
use super::Checker;
use crate::ast::Name;
use crate::diagnostic::Diagnostic;
use crate::eval::{Val, Value};
use crate::suggest::did_you_mean;
use crate::units::{show, Dim};

impl Checker<'_> {
    /// Named arguments of a call, checked against `allowed`.
    pub(super) fn args(
        &mut self,
        call: &Name,
        args: &[(Option<Name>, Val)],
        allowed: &[&str],
    ) -> HashMap<String, Val> {
        let mut out: HashMap<String, Val> = HashMap::new();
        for (k, (n, v)) in args.iter().enumerate() {
            let key = match n {
                Some(n) => n.clone(),
                // Positional arguments fill the allowed names in order.
                None => match allowed.get(k) {
                    Some(a) => Name {
                        text: a.to_string(),
                        span: v.span,
                    },
                    None => {
                        self.diags.push(
                            Diagnostic::new(
                                v.span,
                                format!("too many arguments to `{}`", call.text),
                                "extra",
                            )
                            .help(format!(
                                "`{}` takes {}",
                                call.text,
                                allowed.join(", ")
                            )),
                        );
                        continue;
                    }
                },
            };
            if !allowed.contains(&key.text.as_str()) {
                let mut d = Diagnostic::new(
                    key.span,
                    format!("`{}` has no argument `{}`", call.text, key.text),
                    "unknown argument",
                );
                d = match did_you_mean(&key.text, allowed.iter().copied()) {
                    Some(s) => d.help(format!("did you mean `{s}`?")),
                    None => d.help(format!("`{}` takes {}", call.text, allowed.join(", "))),
                };
                self.diags.push(d);
                continue;
            }
            if out.insert(key.text.clone(), v.clone()).is_some() {
                self.diags.push(
                    Diagnostic::new(key.span, format!("`{}` is given twice", key.text), "again")
                        .help("keep one"),
                );
            }
        }
        out
    }

    pub(super) fn required_arg(
        &mut self,
        a: &mut HashMap<String, Val>,
        call: &Name,
        key: &str,
    ) -> Option<Val> {
        let v = a.remove(key);
        if v.is_none() {
            self.diags.push(
                Diagnostic::new(
                    call.span,
                    format!("`{}` needs `{key}`", call.text),
                    format!("no `{key}` given"),
                )
                .help(format!("add `{key} = …` inside the parentheses")),
            );
        }
        v
    }

    pub(super) fn vec_arg(
        &mut self,
        a: &mut HashMap<String, Val>,
        call: &Name,
        key: &str,
    ) -> Option<Vec3> {
        let v = self.required_arg(a, call, key)?;
        self.vector(&v, Dim::LENGTH, key).map(Vec3::from)
    }

    pub(super) fn len_arg(
        &mut self,
        a: &mut HashMap<String, Val>,
        call: &Name,
        key: &str,
    ) -> Option<f64> {
        let v = self.required_arg(a, call, key)?;
        self.positive(&v, Dim::LENGTH, key)
    }

    /// `x`, `y`, `z` or a tuple of plain numbers.
    pub(super) fn direction(&mut self, v: &Val) -> Option<Vec3> {
        match word(v).as_deref() {
            Some("x") => return Some(Vec3::x()),
            Some("y") => return Some(Vec3::y()),
            Some("z") => return Some(Vec3::z()),
            _ => {}
        }
        let d = Vec3::from(self.vector(v, Dim::NONE, "direction")?);
        if d.norm() == 0.0 {
            self.diags.push(
                Diagnostic::new(v.span, "a direction cannot be zero", "zero vector")
                    .help("write `x`, `y`, `z` or e.g. `(1, 1, 0)`"),
            );
            return None;
        }
        Some(d)
    }

    pub(super) fn quantity(&mut self, v: &Val, dim: Dim, key: &str) -> Option<f64> {
        match &v.v {
            Value::Num { si, dim: d } if *d == dim => Some(*si),
            Value::Num { dim: d, .. } if *d == Dim::NONE => {
                self.diags.push(
                    Diagnostic::new(
                        v.span,
                        format!("`{key}` needs a unit: it is {dim}"),
                        "no unit",
                    )
                    .help(format!(
                        "write the unit after the number, e.g. `{} {}`",
                        v_text(v),
                        dim.example()
                    )),
                );
                None
            }
            Value::Num { dim: d, .. } => {
                self.diags.push(
                    Diagnostic::new(
                        v.span,
                        format!("`{key}` expects {dim}, found {d}"),
                        format!("this is {d}"),
                    )
                    .help(format!("give `{key}` in {}", dim.example())),
                );
                None
            }
            Value::Poison => None,
            Value::Word(w) => {
                let d = Diagnostic::new(
                    v.span,
                    format!("`{key}` expects {dim}, found the name `{w}`"),
                    "not a number",
                );
                let d = match did_you_mean(w, self.env.names()) {
                    Some(s) => d.help(format!("did you mean the variable `{s}`?")),
                    None => d.help(format!("give a number, e.g. `{key} = 1 {}`", dim.example())),
                };
                self.diags.push(d);
                None
            }
            _ => {
                self.diags.push(
                    Diagnostic::new(v.span, format!("`{key}` expects {dim}"), "not a number")
                        .help(format!("give a number with its unit ({})", dim.example())),
                );
                None
            }
        }
    }

    /// A file's `unit`: a positive length (`1 mm`) or a length unit's name (`mm`), in m.
    pub(super) fn length_unit(&mut self, u: &Val) -> Option<f64> {
        match &u.v {
            Value::Num { si, dim } if *dim == Dim::LENGTH && *si > 0.0 => Some(*si),
            Value::Word(w)
                if crate::units::is_unit_name(w) && crate::units::unit(w).1 == Dim::LENGTH =>
            {
                Some(crate::units::unit(w).0)
            }
            _ => {
                self.diags.push(
                    Diagnostic::new(
                        u.span,
                        "`unit` is the length unit of the file's coordinates",
                        "not a length",
                    )
                    .help("write e.g. `unit = mm`"),
                );
                None
            }
        }
    }

    pub(super) fn positive(&mut self, v: &Val, dim: Dim, key: &str) -> Option<f64> {
        let x = self.quantity(v, dim, key)?;
        if x > 0.0 {
            Some(x)
        } else {
            self.diags.push(
                Diagnostic::new(
                    v.span,
                    format!("`{key}` must be positive"),
                    format!("{} is not > 0", show(x)),
                )
                .help("a size, modulus or density cannot be zero or negative"),
            );
            None
        }
    }

    pub(super) fn non_negative(&mut self, v: &Val, key: &str) -> Option<f64> {
        let x = self.quantity(v, Dim::NONE, key)?;
        if x >= 0.0 {
            Some(x)
        } else {
            self.diags.push(
                Diagnostic::new(
                    v.span,
                    format!("`{key}` must be zero or positive"),
                    format!("{} < 0", show(x)),
                )
                .help("0 switches the compression effect off; the seed paper uses 0.25 for glass"),
            );
            None
        }
    }

    pub(super) fn count(&mut self, v: &Val, key: &str) -> Option<u64> {
        let x = match &v.v {
            Value::Num { si, dim } if *dim == Dim::STEPS || *dim == Dim::NONE => *si,
            _ => {
                self.quantity(v, Dim::STEPS, key);
                return None;
            }
        };
        if x >= 1.0 && x.fract() == 0.0 && x <= 1e15 {
            Some(x as u64)
        } else {
            self.diags.push(
                Diagnostic::new(
                    v.span,
                    format!("`{key}` must be a whole number of steps, at least 1"),
                    format!("{} steps", show(x)),
                )
                .help("write e.g. `10 steps`"),
            );
            None
        }
    }

    pub(super) fn component(&mut self, v: &Val, dim: Dim, key: &str) -> Option<f64> {
        // A bare 0 stands for zero in any unit: `(0, 0, -25 mm)`.
        if let Value::Num { si, dim: d } = v.v {
            if si == 0.0 && d == Dim::NONE {
                return Some(0.0);
            }
        }
        self.quantity(v, dim, key)
    }

    pub(super) fn vector(&mut self, v: &Val, dim: Dim, key: &str) -> Option<[f64; 3]> {
        match &v.v {
            Value::Tuple(items) if items.len() == 3 => {
                let c: Vec<Option<f64>> =
                    items.iter().map(|i| self.component(i, dim, key)).collect();
                Some([c[0]?, c[1]?, c[2]?])
            }
            Value::Poison => None,
            _ => {
                self.diags.push(
                    Diagnostic::new(
                        v.span,
                        format!("`{key}` is a vector of three components, each {dim}"),
                        "not (x, y, z)",
                    )
                    .help(format!(
                        "write e.g. `({0}, 0, 0)` — a bare 0 needs no unit",
                        format_args!("1 {}", dim.example())
                    )),
                );
                None
            }
        }
    }

    pub(super) fn material_ref(&mut self, v: &Val) -> Option<usize> {
        match word(v) {
            Some(w) => self.material_index(&Name {
                text: w,
                span: v.span,
            }),
            None => {
                if v.v != Value::Poison {
                    self.diags.push(
                        Diagnostic::new(v.span, "`material` names a material block", "not a name")
                            .help("write e.g. `material = glass`"),
                    );
                }
                None
            }
        }
    }

    pub(super) fn material_index(&mut self, n: &Name) -> Option<usize> {
        match self.materials.iter().position(|(m, _)| m.text == n.text) {
            Some(i) => Some(i),
            None => {
                let known: Vec<&str> = self
                    .materials
                    .iter()
                    .map(|(m, _)| m.text.as_str())
                    .collect();
                let d = unknown_name(n, "material", &known);
                self.diags.push(d);
                None
            }
        }
    }
}
