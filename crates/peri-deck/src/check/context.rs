//! The checker's shared helpers: a block's entries taken key by key ([`Fields`]), unknown
//! and missing keys, block names, and the small readers of values every block uses.

use super::Checker;
use crate::ast::{Block, Entry, Name, Span};
use crate::diagnostic::Diagnostic;
use crate::eval::{CallArgs, Val, Value};
use crate::suggest::did_you_mean;

pub(super) fn word(v: &Val) -> Option<String> {
    match &v.v {
        Value::Word(w) => Some(w.clone()),
        _ => None,
    }
}

pub(super) fn call(v: &Val) -> Option<(&Name, &CallArgs)> {
    match &v.v {
        Value::Call { name, args } => Some((name, args)),
        _ => None,
    }
}

pub(super) fn v_text(v: &Val) -> String {
    match v.v {
        Value::Num { si, .. } => format!("{si}"),
        _ => "1".into(),
    }
}

pub(super) fn sorted(mut v: Vec<&str>) -> String {
    v.sort_unstable();
    v.join(", ")
}

pub(super) fn example_labels(n: usize) -> &'static str {
    match n {
        0 => "",
        1 => "NAME ",
        _ => "A B ",
    }
}

pub(super) fn dup_name(name: &Name, first: Span, kind: &str) -> Diagnostic {
    Diagnostic::new(
        name.span,
        format!("{kind} `{}` is defined twice", name.text),
        "defined again here",
    )
    .also(first, "first defined here")
    .help(format!("give each {kind} its own name"))
}

pub(super) fn unknown_name(n: &Name, kind: &str, known: &[&str]) -> Diagnostic {
    let d = Diagnostic::new(
        n.span,
        format!("unknown {kind} `{}`", n.text),
        format!("no {kind} of this name"),
    );
    match did_you_mean(&n.text, known.iter().copied()) {
        Some(s) => d.help(format!("did you mean `{s}`?")),
        None if known.is_empty() => d.help(format!("define it first: `{kind} {} {{ … }}`", n.text)),
        None => d.help(format!("defined: {}", sorted(known.to_vec()))),
    }
}

/// The entries of one block, taken key by key; what is left over is an unknown key.
pub(crate) struct Fields<'b> {
    pub block: &'b Block,
    pub vals: Vec<(Name, Val, bool)>,
}

impl Fields<'_> {
    pub(super) fn take(&mut self, key: &str) -> Option<Val> {
        self.vals
            .iter_mut()
            .find(|(k, _, _)| k.text == key)
            .map(|(_, v, used)| {
                *used = true;
                v.clone()
            })
    }
}

impl Checker<'_> {
    pub(super) fn fields<'b>(&mut self, b: &'b Block, allow_blocks: bool) -> Fields<'b> {
        let mut vals: Vec<(Name, Val, bool)> = Vec::new();
        for e in &b.entries {
            match e {
                Entry::Assign { key, value } => {
                    if let Some((first, _, _)) = vals.iter().find(|(k, _, _)| k.text == key.text) {
                        self.diags.push(
                            Diagnostic::new(
                                key.span,
                                format!(
                                    "`{}` is given twice in this `{}` block",
                                    key.text, b.kind.text
                                ),
                                "given again here",
                            )
                            .also(first.span, "first given here")
                            .help("keep one of them"),
                        );
                        continue;
                    }
                    let v = self.env.eval(value, &mut self.diags);
                    vals.push((key.clone(), v, false));
                }
                Entry::Block(inner) if !allow_blocks => self.diags.push(
                    Diagnostic::new(
                        inner.kind.span,
                        format!("a `{}` block cannot hold blocks", b.kind.text),
                        "nested block",
                    )
                    .help("write `key = value` entries here"),
                ),
                Entry::Block(_) => {}
            }
        }
        Fields { block: b, vals }
    }

    /// Reports unused keys of `f` as unknown, suggesting the nearest of `allowed`.
    pub(super) fn finish(&mut self, f: Fields<'_>, allowed: &[&str]) {
        for (k, _, used) in &f.vals {
            if *used {
                continue;
            }
            let mut d = Diagnostic::new(
                k.span,
                format!(
                    "unknown key `{}` in a `{}` block",
                    k.text, f.block.kind.text
                ),
                "not a key of this block",
            );
            d = match did_you_mean(&k.text, allowed.iter().copied()) {
                Some(s) => d.help(format!("did you mean `{s}`?")),
                None if allowed.is_empty() => {
                    d.help(format!("a `{}` block takes no keys", f.block.kind.text))
                }
                None => d.help(format!(
                    "keys of `{}`: {}",
                    f.block.kind.text,
                    allowed.join(", ")
                )),
            };
            self.diags.push(d);
        }
    }

    pub(super) fn labels(&mut self, b: &Block, n: usize, what: &str) -> Option<Vec<Name>> {
        if b.labels.len() == n {
            return Some(b.labels.clone());
        }
        let span = b.labels.first().map_or(b.kind.span, |l| {
            l.span.join(b.labels.last().expect("non-empty").span)
        });
        self.diags.push(
            Diagnostic::new(
                span,
                format!("`{}` takes {what}", b.kind.text),
                format!("{} name(s) given", b.labels.len()),
            )
            .help(format!(
                "write `{} {}{{ … }}`",
                b.kind.text,
                example_labels(n)
            )),
        );
        None
    }

    /// The one name of block `b` (`KIND NAME { … }`), unless it is missing or repeats one
    /// of `taken`.
    pub(super) fn unique_name(&mut self, b: &Block, taken: Vec<Name>) -> Option<Name> {
        let kind = b.kind.text.clone();
        let l = self.labels(b, 1, &format!("one name: `{kind} NAME {{ … }}`"))?;
        let name = l[0].clone();
        if let Some(first) = taken.iter().find(|n| n.text == name.text) {
            self.diags.push(dup_name(&name, first.span, &kind));
            return None;
        }
        Some(name)
    }

    pub(super) fn missing(&mut self, b: &Block, key: &str, eg: &str) {
        let what = match b.labels.first() {
            Some(l) => format!("`{} {}`", b.kind.text, l.text),
            None => format!("this `{}` block", b.kind.text),
        };
        self.diags.push(
            Diagnostic::new(
                b.kind.span,
                format!("{what} needs `{key}`"),
                format!("no `{key}` in this block"),
            )
            .help(eg.to_owned()),
        );
    }
}
