//! Deck text → spanned syntax tree, with pest.

use pest::iterators::Pair;
use pest::pratt_parser::{Assoc, Op, PrattParser};
use pest::Parser;

use crate::ast::{Arg, BinOp, Block, Deck, Entry, Expr, ExprKind, Item, Name, Span, UnitFactor};
use crate::diagnostic::Diagnostic;

mod grammar {
    #![allow(missing_docs)]
    #[derive(pest_derive::Parser)]
    #[grammar = "deck.pest"]
    pub struct DeckParser;
}
use grammar::{DeckParser, Rule};

/// Deepest nesting of `(` and `{` accepted, and most tokens in one value: generous for
/// any real deck, and they keep the recursive steps after parsing within the stack.
const MAX_NESTING: usize = 64;
const MAX_TOKENS: usize = 4000;

/// Parses a whole deck.
pub fn parse(source: &str) -> Result<Deck, Diagnostic> {
    check_nesting(source)?;
    let mut pairs = DeckParser::parse(Rule::deck, source).map_err(|e| {
        let at_end = matches!(e.location, pest::error::InputLocation::Pos(p) if source[p..].trim().is_empty());
        let at = match e.location {
            pest::error::InputLocation::Pos(p) => p,
            pest::error::InputLocation::Span((a, _)) => a,
        };
        match (unclosed_brace(source).filter(|_| at_end), unknown_unit(source, at)) {
            (Some(open), _) => Diagnostic::new(open, "this block is never closed", "opened here")
                .help("add the missing `}`"),
            (None, Some(d)) => d,
            (None, None) => syntax_error(e),
        }
    })?;
    let deck = pairs
        .next()
        .expect("a successful parse yields the deck rule");
    let items = deck
        .into_inner()
        .filter(|p| p.as_rule() != Rule::EOI)
        .map(item)
        .collect::<Result<_, _>>()?;
    Ok(Deck { items })
}

/// Parses one expression (a `--set` value).
pub fn parse_expr(source: &str) -> Result<Expr, Diagnostic> {
    check_nesting(source)?;
    let mut pairs = DeckParser::parse(Rule::expr, source).map_err(syntax_error)?;
    let e = pairs
        .next()
        .expect("a successful parse yields the expression");
    if e.as_span().end() != source.len() {
        let at = e.as_span().end();
        return Err(Diagnostic::new(
            Span {
                start: at,
                end: source.len(),
            },
            "unexpected text after the value",
            "not part of the value",
        )
        .help("give one value, e.g. `1 mm` or `3 * 0.5 mm`"));
    }
    top_expr(e)
}

fn span(p: &Pair<'_, Rule>) -> Span {
    let s = p.as_span();
    Span {
        start: s.start(),
        end: s.end(),
    }
}

fn name(p: Pair<'_, Rule>) -> Name {
    Name {
        span: span(&p),
        text: p.as_str().to_owned(),
    }
}

fn item(p: Pair<'_, Rule>) -> Result<Item, Diagnostic> {
    match p.as_rule() {
        Rule::let_stmt => {
            let mut it = p.into_inner().filter(|q| !is_punctuation(q.as_rule()));
            let n = name(it.next().expect("let has a name"));
            let value = top_expr(it.next().expect("let has a value"))?;
            Ok(Item::Let { name: n, value })
        }
        Rule::block => Ok(Item::Block(block(p)?)),
        r => unreachable!("the grammar allows no {r:?} at the top level"),
    }
}

fn block(p: Pair<'_, Rule>) -> Result<Block, Diagnostic> {
    let sp = span(&p);
    let mut kind = None;
    let mut labels = Vec::new();
    let mut entries = Vec::new();
    for c in p.into_inner().filter(|q| !is_punctuation(q.as_rule())) {
        match c.as_rule() {
            Rule::ident if kind.is_none() => kind = Some(name(c)),
            Rule::ident => labels.push(name(c)),
            Rule::assign => {
                let mut it = c.into_inner().filter(|q| !is_punctuation(q.as_rule()));
                let key = name(it.next().expect("assignment has a key"));
                let value = top_expr(it.next().expect("assignment has a value"))?;
                entries.push(Entry::Assign { key, value });
            }
            Rule::block => entries.push(Entry::Block(block(c)?)),
            r => unreachable!("the grammar allows no {r:?} in a block"),
        }
    }
    Ok(Block {
        kind: kind.expect("a block starts with its kind"),
        labels,
        entries,
        span: sp,
    })
}

fn pratt() -> PrattParser<Rule> {
    PrattParser::new()
        .op(Op::infix(Rule::add, Assoc::Left) | Op::infix(Rule::sub, Assoc::Left))
        .op(Op::infix(Rule::mul, Assoc::Left) | Op::infix(Rule::div, Assoc::Left))
        .op(Op::prefix(Rule::neg))
        .op(Op::infix(Rule::pow, Assoc::Right))
}

fn expr(p: Pair<'_, Rule>) -> Result<Expr, Diagnostic> {
    thread_local! {
        static PRATT: PrattParser<Rule> = pratt();
    }
    PRATT.with(|pr| {
        pr.map_primary(primary)
            .map_prefix(|op, rhs| {
                let rhs = rhs?;
                Ok(Expr {
                    span: span(&op).join(rhs.span),
                    kind: ExprKind::Neg(Box::new(rhs)),
                })
            })
            .map_infix(|lhs, op, rhs| {
                let (lhs, rhs) = (lhs?, rhs?);
                let op = match op.as_rule() {
                    Rule::add => BinOp::Add,
                    Rule::sub => BinOp::Sub,
                    Rule::mul => BinOp::Mul,
                    Rule::div => BinOp::Div,
                    Rule::pow => BinOp::Pow,
                    r => unreachable!("{r:?} is not an infix operator"),
                };
                Ok(Expr {
                    span: lhs.span.join(rhs.span),
                    kind: ExprKind::Binary {
                        op,
                        lhs: Box::new(lhs),
                        rhs: Box::new(rhs),
                    },
                })
            })
            .parse(p.into_inner())
    })
}

fn primary(p: Pair<'_, Rule>) -> Result<Expr, Diagnostic> {
    let sp = span(&p);
    let kind = match p.as_rule() {
        Rule::quantity => return quantity(p),
        Rule::ident => ExprKind::Name(p.as_str().to_owned()),
        Rule::string => {
            let raw = p.into_inner().next().expect("a string has text").as_str();
            ExprKind::Str(unescape(raw))
        }
        Rule::group => {
            let trailing_comma = p
                .clone()
                .into_inner()
                .filter(|q| q.as_rule() == Rule::comma)
                .count();
            let mut items: Vec<Expr> = p
                .into_inner()
                .filter(|q| !is_punctuation(q.as_rule()))
                .map(expr)
                .collect::<Result<_, _>>()?;
            if items.len() == 1 && trailing_comma == 0 {
                return Ok(items.pop().expect("one item"));
            }
            ExprKind::Tuple(items)
        }
        Rule::call => {
            let mut it = p.into_inner().filter(|q| !is_punctuation(q.as_rule()));
            let n = name(it.next().expect("a call has a name"));
            let args = it
                .map(|a| {
                    let mut parts: Vec<Pair<'_, Rule>> = a
                        .into_inner()
                        .filter(|q| !is_punctuation(q.as_rule()))
                        .collect();
                    let value = expr(parts.pop().expect("an argument has a value"))?;
                    Ok(Arg {
                        name: parts.pop().map(name),
                        value,
                    })
                })
                .collect::<Result<_, Diagnostic>>()?;
            ExprKind::Call { name: n, args }
        }
        Rule::expr => return expr(p),
        r => unreachable!("{r:?} is not a primary expression"),
    };
    Ok(Expr { kind, span: sp })
}

fn quantity(p: Pair<'_, Rule>) -> Result<Expr, Diagnostic> {
    let sp = span(&p);
    let mut it = p.into_inner();
    let num = it.next().expect("a quantity starts with a number");
    let value: f64 = num.as_str().parse().map_err(|_| {
        Diagnostic::new(
            span(&num),
            format!("`{}` is not a number", num.as_str()),
            "here",
        )
        .help("write numbers like 2200, 0.5 or 4.96e-4")
    })?;
    if !value.is_finite() {
        return Err(Diagnostic::new(
            span(&num),
            "this number is too large",
            "overflows a 64-bit float",
        )
        .help("numbers must stay below 1.8e308"));
    }
    let mut unit = Vec::new();
    if let Some(u) = it.next() {
        let mut divides = false;
        for part in u.into_inner() {
            match part.as_rule() {
                Rule::unit_op => divides = part.as_str() == "/",
                Rule::unit_atom => {
                    let mut a = part.into_inner();
                    let n = name(a.next().expect("a unit has a name"));
                    let power = match a.next() {
                        Some(e) => e
                            .as_str()
                            .parse::<i32>()
                            .ok()
                            .filter(|p| p.abs() <= 12)
                            .ok_or_else(|| {
                                Diagnostic::new(span(&e), "this unit power is out of range", "here")
                                    .help("unit powers are small integers, like m^3 or m^-6")
                            })?,
                        None => 1,
                    };
                    unit.push(UnitFactor {
                        name: n,
                        power,
                        divides,
                    });
                }
                r => unreachable!("{r:?} is not part of a unit"),
            }
        }
    }
    Ok(Expr {
        kind: ExprKind::Number { value, unit },
        span: sp,
    })
}

fn is_punctuation(r: Rule) -> bool {
    matches!(
        r,
        Rule::eq | Rule::lbrace | Rule::rbrace | Rule::lparen | Rule::rparen | Rule::comma
    )
}

fn unescape(raw: &str) -> String {
    let mut out = String::with_capacity(raw.len());
    let mut chars = raw.chars();
    while let Some(c) = chars.next() {
        if c == '\\' {
            match chars.next() {
                Some('n') => out.push('\n'),
                Some('t') => out.push('\t'),
                Some(o) => out.push(o),
                None => {}
            }
        } else {
            out.push(c);
        }
    }
    out
}

/// What a user calls each grammar rule, for "expected …" messages. Exhaustive on
/// purpose: a new rule cannot ship without its phrase.
fn phrase(rule: &Rule) -> &'static str {
    match rule {
        Rule::EOI => "the end of the deck",
        Rule::WHITESPACE => "a space",
        Rule::COMMENT => "a comment",
        Rule::deck => "a deck",
        Rule::item => "`let` or a block",
        Rule::let_stmt => "`let NAME = VALUE`",
        Rule::block => "a block (`KIND NAME { … }`)",
        Rule::entry => "`key = value` or a nested block",
        Rule::assign => "`key = value`",
        Rule::eq => "`=`",
        Rule::lbrace => "`{`",
        Rule::rbrace => "`}`",
        Rule::lparen => "`(`",
        Rule::rparen => "`)`",
        Rule::comma => "`,`",
        Rule::expr => "a value",
        Rule::infix => "an operator",
        Rule::add => "`+`",
        Rule::sub => "`-`",
        Rule::mul => "`*`",
        Rule::div => "`/`",
        Rule::pow => "`^`",
        Rule::prefix => "`-`",
        Rule::neg => "`-`",
        Rule::primary => "a value",
        Rule::group => "`( value )` or a tuple `(a, b, c)`",
        Rule::call => "a call `name(…)`",
        Rule::arg => "an argument",
        Rule::quantity => "a number",
        Rule::number => "a number",
        Rule::unit => "a unit",
        Rule::unit_op => "`*` or `/` between units",
        Rule::unit_atom => "a unit",
        Rule::exponent => "an integer power",
        Rule::unit_name => "a unit (mm, GPa, kg/m^3, …)",
        Rule::string => "a string in double quotes",
        Rule::text => "text",
        Rule::ident => "a name",
    }
}

/// The brackets `(){}` of `source` with their byte offsets, outside comments and strings.
fn brackets(source: &str) -> impl Iterator<Item = (usize, char)> + '_ {
    let (mut in_comment, mut in_string) = (false, false);
    source.char_indices().filter(move |&(_, c)| {
        match c {
            '\n' => in_comment = false,
            _ if in_comment => {}
            '"' => in_string = !in_string,
            _ if in_string => {}
            '#' => in_comment = true,
            '(' | ')' | '{' | '}' => return true,
            _ => {}
        }
        false
    })
}

/// Refuses nesting deeper than [`MAX_NESTING`] before pest sees the text.
fn check_nesting(source: &str) -> Result<(), Diagnostic> {
    let mut depth = 0usize;
    for (k, c) in brackets(source) {
        if c == '(' || c == '{' {
            depth += 1;
            if depth > MAX_NESTING {
                return Err(Diagnostic::new(
                    Span {
                        start: k,
                        end: k + 1,
                    },
                    "nesting too deep",
                    format!("more than {MAX_NESTING} levels"),
                )
                .help("no deck needs this many parentheses or blocks inside each other"));
            }
        } else {
            depth = depth.saturating_sub(1);
        }
    }
    Ok(())
}

/// A value of at most [`MAX_TOKENS`] tokens, as a tree.
fn top_expr(p: Pair<'_, Rule>) -> Result<Expr, Diagnostic> {
    if p.clone().into_inner().flatten().nth(MAX_TOKENS).is_some() {
        return Err(Diagnostic::new(
            span(&p),
            "this value is too long",
            format!("more than {MAX_TOKENS} tokens"),
        )
        .help("split it into `let` variables"));
    }
    expr(p)
}

/// The last `{` without its `}`, skipping comments and strings.
fn unclosed_brace(source: &str) -> Option<Span> {
    let mut open = Vec::new();
    for (k, c) in brackets(source) {
        match c {
            '{' => open.push(k),
            '}' => {
                open.pop();
            }
            _ => {}
        }
    }
    open.pop().map(|k| Span {
        start: k,
        end: k + 1,
    })
}

/// A word that stands where a unit would, after the last number before a syntax error at
/// `at` on the same line (`14.9 psi`, `5 usec`): the grammar reads only the units it
/// knows, so anything else makes a confusing error further on. Comments and strings are
/// skipped; a word followed by `=`, `(` or `{`, or by a name, is a key, call or block.
fn unknown_unit(source: &str, at: usize) -> Option<Diagnostic> {
    // The error's line and the one before it (a unit that ends a line is found wanting
    // at the next).
    let at = at.min(source.len());
    let this_line = source[..at].rfind('\n').map_or(0, |k| k + 1);
    let line_start = source[..this_line.saturating_sub(1)]
        .rfind('\n')
        .map_or(0, |k| k + 1);
    let line_end = source[at..].find('\n').map_or(source.len(), |k| at + k);
    let line = &source[line_start..line_end];
    let b = line.as_bytes();
    let mut found = None;
    let mut k = 0;
    while k < b.len() {
        match b[k] {
            b'#' => break,
            b'"' => {
                k += 1;
                while k < b.len() && b[k] != b'"' {
                    k += 1 + usize::from(b[k] == b'\\');
                }
                k += 1;
            }
            c if c.is_ascii_digit()
                && (k == 0 || !(b[k - 1].is_ascii_alphanumeric() || b[k - 1] == b'_')) =>
            {
                // A number, its exponent included, then spaces, then a word.
                while k < b.len() && (b[k].is_ascii_digit() || b[k] == b'.') {
                    k += 1;
                }
                if k + 1 < b.len()
                    && (b[k] == b'e' || b[k] == b'E')
                    && (b[k + 1].is_ascii_digit() || b[k + 1] == b'-' || b[k + 1] == b'+')
                {
                    k += 2;
                    while k < b.len() && b[k].is_ascii_digit() {
                        k += 1;
                    }
                }
                let mut w = k;
                while w < b.len() && b[w] == b' ' {
                    w += 1;
                }
                let start = w;
                while w < b.len() && (b[w].is_ascii_alphanumeric() || b[w] == b'_') {
                    w += 1;
                }
                // (Not `5e-4e3`: a second exponent is a bad number, not a unit.)
                let exponent = w > start
                    && start == k
                    && matches!(b[start], b'e' | b'E')
                    && b.get(start + 1).is_some_and(|c| c.is_ascii_digit());
                if w > start && b[start].is_ascii_alphabetic() && !exponent {
                    let word = &line[start..w];
                    // A key (`n = 3  contact = true`), a call, or a block (`kind name {`).
                    let after = line[w..].trim_start();
                    let next_word =
                        after.trim_start_matches(|c: char| c.is_ascii_alphanumeric() || c == '_');
                    let key_like = after.starts_with(['=', '(', '{'])
                        || (next_word.len() < after.len()
                            && next_word.trim_start().starts_with('{'));
                    if !crate::units::is_unit_name(word) && !key_like {
                        found = Some((line_start + start, word.to_owned()));
                    }
                }
                k = w.max(k + 1);
            }
            _ => k += 1,
        }
    }
    let (start, word) = found?;
    Some(
        Diagnostic::new(
            Span {
                start,
                end: start + word.len(),
            },
            format!("unknown unit `{word}`"),
            "not a unit peri reads",
        )
        .help(format!(
            "{}. Units peri reads: {}",
            crate::units::instead_of(&word),
            crate::units::ACCEPTED
        )),
    )
}

fn syntax_error(e: pest::error::Error<Rule>) -> Diagnostic {
    use pest::error::{ErrorVariant, InputLocation};
    let sp = match e.location {
        InputLocation::Pos(p) => Span {
            start: p,
            end: p + 1,
        },
        InputLocation::Span((a, b)) => Span { start: a, end: b },
    };
    let list = |rules: &[Rule]| {
        // After a unit, `*` and `/` are offered both as unit and as arithmetic operators.
        let arithmetic = rules.iter().any(|r| matches!(r, Rule::mul | Rule::div));
        let mut words: Vec<&str> = rules
            .iter()
            .filter(|r| !(arithmetic && **r == Rule::unit_op))
            .map(phrase)
            .collect();
        words.sort_unstable();
        words.dedup();
        match words.len() {
            0 => String::new(),
            1 => words[0].to_owned(),
            n => format!("{} or {}", words[..n - 1].join(", "), words[n - 1]),
        }
    };
    let (message, label) = match &e.variant {
        ErrorVariant::ParsingError {
            positives,
            negatives,
        } => {
            let found = if negatives.is_empty() {
                String::new()
            } else {
                format!(" (not {})", list(negatives))
            };
            if positives.is_empty() {
                (
                    "unexpected text".to_owned(),
                    format!("unexpected here{found}"),
                )
            } else {
                (
                    format!("expected {}", list(positives)),
                    format!("expected {}{found} here", list(positives)),
                )
            }
        }
        ErrorVariant::CustomError { message } => (message.clone(), "here".to_owned()),
    };
    Diagnostic::new(sp, format!("syntax error: {message}"), label)
        .help("blocks look like `material glass { density = 2200 kg/m^3 }`; values carry units")
}
