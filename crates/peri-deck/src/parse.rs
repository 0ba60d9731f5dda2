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

/// Parses a whole deck.
pub fn parse(source: &str) -> Result<Deck, Diagnostic> {
    let mut pairs = DeckParser::parse(Rule::deck, source).map_err(syntax_error)?;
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
    expr(e)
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
            let mut it = p.into_inner();
            let n = name(it.next().expect("let has a name"));
            let value = expr(it.next().expect("let has a value"))?;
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
    for c in p.into_inner() {
        match c.as_rule() {
            Rule::ident if kind.is_none() => kind = Some(name(c)),
            Rule::ident => labels.push(name(c)),
            Rule::assign => {
                let mut it = c.into_inner();
                let key = name(it.next().expect("assignment has a key"));
                let value = expr(it.next().expect("assignment has a value"))?;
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
        Rule::paren => {
            return expr(
                p.into_inner()
                    .next()
                    .expect("parentheses hold an expression"),
            )
        }
        Rule::tuple => ExprKind::Tuple(p.into_inner().map(expr).collect::<Result<_, _>>()?),
        Rule::call => {
            let mut it = p.into_inner();
            let n = name(it.next().expect("a call has a name"));
            let args = it
                .map(|a| {
                    let mut parts: Vec<Pair<'_, Rule>> = a.into_inner().collect();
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
                        Some(e) => e.as_str().parse().map_err(|_| {
                            Diagnostic::new(span(&e), "this exponent is out of range", "here")
                                .help("unit powers are small integers, like m^3")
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
        Rule::paren => "`( value )`",
        Rule::tuple => "a tuple `(a, b, c)`",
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
        let mut words: Vec<&str> = rules.iter().map(phrase).collect();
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
