//! The `output` block and its nested `vtk`, `history`, `impacts` and `summary` outputs.

use std::path::PathBuf;

use super::context::*;
use super::Checker;
use crate::ast::{Block, Entry};
use crate::diagnostic::Diagnostic;
use crate::eval::{Val, Value};
use crate::lowered::*;
use crate::suggest::did_you_mean;
use crate::units::Dim;
use peri_core::Field;

/// The output kinds, as nested blocks of `output`.
const OUTPUTS: [&str; 4] = ["vtk", "history", "impacts", "summary"];

impl Checker<'_> {
    pub(super) fn output(&mut self, b: &Block, out: &mut Vec<Output>) {
        let f = self.fields(b, true);
        // `output` holds the outputs as blocks; a key here is one meant for one of them.
        for (k, _, _) in &f.vals {
            self.diags.push(
                Diagnostic::new(
                    k.span,
                    format!("`{}` is not a key of `output`", k.text),
                    "keys go inside an output's own block",
                )
                .help("`output` holds blocks: `vtk { every = 5 us  to = \"out\"  fields = (displacement, damage) }`, `history { every = 10 steps  to = \"out/history.csv\" }`, `impacts { to = … }`, `summary { to = … }`"),
            );
        }
        for e in &b.entries {
            let Entry::Block(inner) = e else { continue };
            let kind = inner.kind.text.as_str();
            if !OUTPUTS.contains(&kind) {
                let mut d = Diagnostic::new(
                    inner.kind.span,
                    format!("unknown output `{kind}`"),
                    "not an output peri writes",
                );
                d = match did_you_mean(kind, OUTPUTS) {
                    Some(s) => d.help(format!("did you mean `{s}`?")),
                    None => d.help("outputs are `vtk`, `history`, `impacts` and `summary`"),
                };
                self.diags.push(d);
                continue;
            }
            let mut f = self.fields(inner, false);
            let periodic = kind == "vtk" || kind == "history";
            // (`impacts` and `summary` are written when due: `every` there is unknown.)
            let every = match periodic.then(|| f.take("every")) {
                Some(Some(v)) => self.every(&v),
                Some(None) => {
                    self.missing(inner, "every", "e.g. `every = 1 us` or `every = 10 steps`");
                    None
                }
                None => None,
            };
            let to = match f.take("to") {
                Some(Val {
                    v: Value::Str(s), ..
                }) => Some(PathBuf::from(s)),
                Some(v) => {
                    self.diags.push(
                        Diagnostic::new(v.span, "`to` is a path in double quotes", "not a string")
                            .help("write e.g. `to = \"out/run\"`"),
                    );
                    None
                }
                None => {
                    self.missing(inner, "to", "e.g. `to = \"out/run\"`");
                    None
                }
            };
            match kind {
                "vtk" => {
                    let fields = match f.take("fields") {
                        Some(v) => self.field_list(&v),
                        None => Some(Field::ALL.to_vec()),
                    };
                    let compression = match f.take("compression") {
                        Some(v) => match word(&v).and_then(|w| Compression::from_name(&w)) {
                            Some(c) => Some(c),
                            None => {
                                self.diags.push(
                                    Diagnostic::new(v.span, "unknown compression", "not a compressor")
                                        .help("write `compression = lz4` (fast, the default), `zlib` (smaller) or `none`"),
                                );
                                None
                            }
                        },
                        None => Some(Compression::default()),
                    };
                    self.finish(f, &["every", "to", "fields", "compression"]);
                    if let (Some(every), Some(to), Some(fields), Some(compression)) =
                        (every, to, fields, compression)
                    {
                        out.push(Output::Vtk {
                            every,
                            to,
                            fields,
                            compression,
                        });
                    }
                }
                "history" => {
                    self.finish(f, &["every", "to"]);
                    if let (Some(every), Some(to)) = (every, to) {
                        out.push(Output::History { every, to });
                    }
                }
                _ => {
                    self.finish(f, &["to"]);
                    if let Some(to) = to {
                        out.push(if kind == "impacts" {
                            Output::Impacts { to }
                        } else {
                            Output::Summary { to }
                        });
                    }
                }
            }
        }
    }

    pub(super) fn field_list(&mut self, v: &Val) -> Option<Vec<Field>> {
        let items: Vec<Val> = match &v.v {
            Value::Tuple(items) => items.clone(),
            _ => vec![v.clone()],
        };
        let names = Field::ALL.map(Field::name);
        let mut out = Vec::new();
        for it in items {
            let Some(w) = word(&it) else {
                self.diags.push(
                    Diagnostic::new(it.span, "a field is a name", "not a name")
                        .help(format!("fields: {}", names.join(", "))),
                );
                return None;
            };
            let Some(field) = Field::from_name(&w) else {
                let d = Diagnostic::new(
                    it.span,
                    format!("unknown field `{w}`"),
                    "not a field peri writes",
                );
                self.diags.push(match did_you_mean(&w, names) {
                    Some(s) => d.help(format!("did you mean `{s}`?")),
                    None => d.help(format!("fields: {}", names.join(", "))),
                });
                return None;
            };
            out.push(field);
        }
        Some(out)
    }

    pub(super) fn every(&mut self, v: &Val) -> Option<Every> {
        match &v.v {
            Value::Num { dim, .. } if *dim == Dim::STEPS => {
                self.count(v, "every").map(Every::Steps)
            }
            Value::Num { .. } => self.positive(v, Dim::TIME, "every").map(Every::Time),
            Value::Poison => None,
            _ => {
                self.diags.push(
                    Diagnostic::new(v.span, "`every` is a time or a number of steps", "neither")
                        .help("write `every = 1 us` or `every = 10 steps`"),
                );
                None
            }
        }
    }
}
