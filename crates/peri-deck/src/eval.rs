//! Evaluating expressions: units to SI, `let` variables, arithmetic checked by dimension.

use std::collections::HashMap;

use crate::ast::{BinOp, Expr, ExprKind, Name, Span};
use crate::diagnostic::Diagnostic;
use crate::suggest::did_you_mean;
use crate::units::{self, Dim};

/// An evaluated value with the span of the text it came from.
#[derive(Debug, Clone, PartialEq)]
pub struct Val {
    /// The value.
    pub v: Value,
    /// Where it was written.
    pub span: Span,
}

/// Evaluated call arguments, in order, named or not.
pub type CallArgs = [(Option<Name>, Val)];

/// What an expression evaluates to.
#[derive(Debug, Clone, PartialEq)]
pub enum Value {
    /// A number in SI with its dimension.
    Num {
        /// Value in SI units.
        si: f64,
        /// Dimension.
        dim: Dim,
    },
    /// A bare word that is not a variable: `pmb`, `z`, `free`, `true`, a material name.
    Word(String),
    /// A string.
    Str(String),
    /// A tuple.
    Tuple(Vec<Val>),
    /// A call, arguments evaluated: shapes, `cubic(…)`, `auto(…)`, `file(…)`.
    Call {
        /// The function.
        name: Name,
        /// Arguments in order, named or not.
        args: Vec<(Option<Name>, Val)>,
    },
    /// The value of something that already failed (its error was reported).
    Poison,
}

/// The `let` variables in scope.
#[derive(Debug, Default)]
pub struct Env {
    vars: HashMap<String, Val>,
}

impl Env {
    /// Binds a variable.
    pub fn bind(&mut self, name: &str, v: Val) {
        self.vars.insert(name.to_owned(), v);
    }

    /// Names bound so far.
    pub fn names(&self) -> impl Iterator<Item = &str> {
        self.vars.keys().map(String::as_str)
    }

    /// Evaluates `e`, pushing what goes wrong to `diags` and returning [`Value::Poison`].
    pub fn eval(&self, e: &Expr, diags: &mut Vec<Diagnostic>) -> Val {
        match self.try_eval(e) {
            Ok(v) => v,
            Err(d) => {
                diags.push(d);
                Val {
                    v: Value::Poison,
                    span: e.span,
                }
            }
        }
    }

    fn try_eval(&self, e: &Expr) -> Result<Val, Diagnostic> {
        let v = match &e.kind {
            ExprKind::Number { value, unit } => {
                let (mut si, mut dim) = (*value, Dim::NONE);
                for f in unit {
                    let (factor, d) = units::unit(&f.name.text);
                    let p = if f.divides { -f.power } else { f.power };
                    si *= factor.powi(p);
                    dim = dim * d.pow(p);
                }
                Value::Num { si, dim }
            }
            ExprKind::Name(n) => match self.vars.get(n) {
                Some(v) => v.v.clone(),
                None => Value::Word(n.clone()),
            },
            ExprKind::Str(s) => Value::Str(s.clone()),
            ExprKind::Tuple(items) => Value::Tuple(
                items
                    .iter()
                    .map(|i| self.try_eval(i))
                    .collect::<Result<_, _>>()?,
            ),
            ExprKind::Call { name, args } => Value::Call {
                name: name.clone(),
                args: args
                    .iter()
                    .map(|a| Ok((a.name.clone(), self.try_eval(&a.value)?)))
                    .collect::<Result<_, Diagnostic>>()?,
            },
            ExprKind::Neg(x) => {
                let x = self.try_eval(x)?;
                self.negate(x)?.v
            }
            ExprKind::Binary { op, lhs, rhs } => {
                let (a, b) = (self.try_eval(lhs)?, self.try_eval(rhs)?);
                self.binary(*op, a, b, e.span)?
            }
        };
        Ok(Val { v, span: e.span })
    }

    fn negate(&self, x: Val) -> Result<Val, Diagnostic> {
        let v = match x.v {
            Value::Num { si, dim } => Value::Num { si: -si, dim },
            Value::Tuple(items) => Value::Tuple(
                items
                    .into_iter()
                    .map(|i| self.negate(i))
                    .collect::<Result<_, _>>()?,
            ),
            Value::Poison => Value::Poison,
            _ => return Err(self.not_a_number(&x, "negate")),
        };
        Ok(Val { v, span: x.span })
    }

    fn not_a_number(&self, x: &Val, doing: &str) -> Diagnostic {
        match &x.v {
            Value::Word(w) => {
                let mut d = Diagnostic::new(
                    x.span,
                    format!("cannot {doing} `{w}`: it is not a variable"),
                    "not defined",
                );
                d = match did_you_mean(w, self.names()) {
                    Some(s) => d.help(format!("did you mean `{s}`?")),
                    None => d.help(format!("define it first: `let {w} = …`")),
                };
                d
            }
            _ => Diagnostic::new(x.span, format!("cannot {doing} this"), "not a number")
                .help("arithmetic works on numbers with units, and on tuples times numbers"),
        }
    }

    /// A tuple from `op` applied to each (left, right, span).
    fn componentwise(
        &self,
        op: BinOp,
        parts: impl Iterator<Item = (Val, Val, Span)>,
    ) -> Result<Value, Diagnostic> {
        let items = parts
            .map(|(p, q, span)| {
                Ok(Val {
                    v: self.binary(op, p, q, span)?,
                    span,
                })
            })
            .collect::<Result<_, Diagnostic>>()?;
        Ok(Value::Tuple(items))
    }

    fn binary(&self, op: BinOp, a: Val, b: Val, span: Span) -> Result<Value, Diagnostic> {
        let verb = match op {
            BinOp::Add => "add",
            BinOp::Sub => "subtract",
            BinOp::Mul => "multiply",
            BinOp::Div => "divide",
            BinOp::Pow => "raise",
        };
        match (&a.v, &b.v) {
            (Value::Poison, _) | (_, Value::Poison) => Ok(Value::Poison),
            (&Value::Num { si: x, dim: dx }, &Value::Num { si: y, dim: dy }) => {
                let (si, dim) = match op {
                    BinOp::Add | BinOp::Sub => {
                        if dx != dy {
                            return Err(Diagnostic::new(
                                span,
                                format!("cannot {verb} {dx} and {dy}"),
                                "the two sides have different dimensions",
                            )
                            .also(a.span, format!("{dx}"))
                            .also(b.span, format!("{dy}"))
                            .help("both sides of + and - need the same kind of unit"));
                        }
                        (if op == BinOp::Add { x + y } else { x - y }, dx)
                    }
                    BinOp::Mul => (x * y, dx * dy),
                    BinOp::Div => {
                        if y == 0.0 {
                            return Err(Diagnostic::new(
                                b.span,
                                "division by zero",
                                "this is zero",
                            )
                            .help("check the divisor"));
                        }
                        (x / y, dx * dy.inv())
                    }
                    BinOp::Pow => {
                        if dy != Dim::NONE {
                            return Err(Diagnostic::new(
                                b.span,
                                "an exponent must be a plain number",
                                format!("this is {dy}"),
                            )
                            .help("write a power without a unit, e.g. `dx^3`"));
                        }
                        if dx != Dim::NONE && (y.fract() != 0.0 || y.abs() > 12.0) {
                            return Err(Diagnostic::new(
                                b.span,
                                "a quantity with a unit takes only small whole powers",
                                "not a whole number",
                            )
                            .help("write e.g. `(2 mm)^3`"));
                        }
                        (x.powf(y), dx.pow(y as i32))
                    }
                };
                if !si.is_finite() {
                    return Err(Diagnostic::new(
                        span,
                        "this arithmetic overflows",
                        "not a finite number",
                    )
                    .help("check the magnitudes and units"));
                }
                Ok(Value::Num { si, dim })
            }
            (Value::Num { .. }, Value::Tuple(items)) if op == BinOp::Mul => {
                self.componentwise(op, items.iter().map(|i| (a.clone(), i.clone(), i.span)))
            }
            (Value::Tuple(items), Value::Num { .. }) if matches!(op, BinOp::Mul | BinOp::Div) => {
                self.componentwise(op, items.iter().map(|i| (i.clone(), b.clone(), i.span)))
            }
            (Value::Tuple(x), Value::Tuple(y))
                if matches!(op, BinOp::Add | BinOp::Sub) && x.len() == y.len() =>
            {
                self.componentwise(
                    op,
                    x.iter()
                        .zip(y)
                        .map(|(p, q)| (p.clone(), q.clone(), p.span.join(q.span))),
                )
            }
            (Value::Num { .. }, _) => Err(self.not_a_number(&b, verb)),
            _ => Err(self.not_a_number(&a, verb)),
        }
    }
}
