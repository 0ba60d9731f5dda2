//! The spanned syntax tree of a deck, as parsed: no names resolved, no units checked.

use std::fmt;

/// A byte range in the deck source.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Span {
    /// First byte.
    pub start: usize,
    /// One past the last byte.
    pub end: usize,
}

impl Span {
    /// The smallest span covering both.
    pub fn join(self, other: Span) -> Span {
        Span {
            start: self.start.min(other.start),
            end: self.end.max(other.end),
        }
    }
}

/// A name with where it was written.
#[derive(Debug, Clone, PartialEq)]
pub struct Name {
    /// The text.
    pub text: String,
    /// Where.
    pub span: Span,
}

/// A whole deck.
#[derive(Debug, Clone, PartialEq)]
pub struct Deck {
    /// `let` bindings and blocks, in order.
    pub items: Vec<Item>,
}

/// A top-level item.
#[derive(Debug, Clone, PartialEq)]
pub enum Item {
    /// `let NAME = EXPR`.
    Let {
        /// The variable.
        name: Name,
        /// Its value.
        value: Expr,
    },
    /// A block.
    Block(Block),
}

/// `KIND LABEL… { ENTRY… }`.
#[derive(Debug, Clone, PartialEq)]
pub struct Block {
    /// The block kind (`material`, `body`, …).
    pub kind: Name,
    /// Names after the kind (`material glass`, `interface glass steel`).
    pub labels: Vec<Name>,
    /// Assignments and nested blocks, in order.
    pub entries: Vec<Entry>,
    /// The whole block.
    pub span: Span,
}

/// One entry of a block.
#[derive(Debug, Clone, PartialEq)]
pub enum Entry {
    /// `KEY = EXPR`.
    Assign {
        /// The key.
        key: Name,
        /// The value.
        value: Expr,
    },
    /// A nested block.
    Block(Block),
}

/// Binary operators, loosest first.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BinOp {
    /// `+`
    Add,
    /// `-`
    Sub,
    /// `*`
    Mul,
    /// `/`
    Div,
    /// `^`
    Pow,
}

/// One factor of a unit: a unit name to a power, multiplied or divided in.
#[derive(Debug, Clone, PartialEq)]
pub struct UnitFactor {
    /// The unit (`mm`, `GPa`, …).
    pub name: Name,
    /// Its power (`m^3` → 3).
    pub power: i32,
    /// Whether it divides (`/ m^3`).
    pub divides: bool,
}

/// An expression with its span.
#[derive(Debug, Clone, PartialEq)]
pub struct Expr {
    /// What it is.
    pub kind: ExprKind,
    /// Where.
    pub span: Span,
}

/// The kinds of expression.
#[derive(Debug, Clone, PartialEq)]
pub enum ExprKind {
    /// A number with an optional unit: `14.9 GPa`, `0.25`.
    Number {
        /// The number as written.
        value: f64,
        /// Its unit, empty when dimensionless.
        unit: Vec<UnitFactor>,
    },
    /// A bare name: a variable, or a word such as `pmb`, `z`, `free`, a material.
    Name(String),
    /// A string literal.
    Str(String),
    /// `(a, b, c)`.
    Tuple(Vec<Expr>),
    /// `NAME(arg, key = arg, …)`.
    Call {
        /// The function or constructor.
        name: Name,
        /// Positional and named arguments, in order.
        args: Vec<Arg>,
    },
    /// `-x`.
    Neg(Box<Expr>),
    /// `a OP b`.
    Binary {
        /// The operator.
        op: BinOp,
        /// Left operand.
        lhs: Box<Expr>,
        /// Right operand.
        rhs: Box<Expr>,
    },
}

/// A call argument.
#[derive(Debug, Clone, PartialEq)]
pub struct Arg {
    /// `key =` for a named argument.
    pub name: Option<Name>,
    /// The value.
    pub value: Expr,
}

// The canonical text of a deck: what snapshots show, and what parses back to the same tree.

impl fmt::Display for Deck {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for item in &self.items {
            match item {
                Item::Let { name, value } => writeln!(f, "let {} = {}", name.text, value)?,
                Item::Block(b) => write_block(f, b, 0)?,
            }
        }
        Ok(())
    }
}

fn write_block(f: &mut fmt::Formatter<'_>, b: &Block, depth: usize) -> fmt::Result {
    let pad = "  ".repeat(depth);
    write!(f, "{pad}{}", b.kind.text)?;
    for l in &b.labels {
        write!(f, " {}", l.text)?;
    }
    writeln!(f, " {{")?;
    for e in &b.entries {
        match e {
            Entry::Assign { key, value } => writeln!(f, "{pad}  {} = {}", key.text, value)?,
            Entry::Block(inner) => write_block(f, inner, depth + 1)?,
        }
    }
    writeln!(f, "{pad}}}")
}

impl fmt::Display for Expr {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match &self.kind {
            ExprKind::Number { value, unit } => {
                write!(f, "{value:?}")?;
                for (k, u) in unit.iter().enumerate() {
                    let op = if u.divides {
                        "/"
                    } else if k == 0 {
                        " "
                    } else {
                        "*"
                    };
                    write!(f, "{op}{}", u.name.text)?;
                    if u.power != 1 {
                        write!(f, "^{}", u.power)?;
                    }
                }
                Ok(())
            }
            ExprKind::Name(n) => write!(f, "{n}"),
            ExprKind::Str(s) => write!(f, "{s:?}"),
            ExprKind::Tuple(items) => {
                write!(f, "(")?;
                for (k, e) in items.iter().enumerate() {
                    if k > 0 {
                        write!(f, ", ")?;
                    }
                    write!(f, "{e}")?;
                }
                write!(f, ")")
            }
            ExprKind::Call { name, args } => {
                write!(f, "{}(", name.text)?;
                for (k, a) in args.iter().enumerate() {
                    if k > 0 {
                        write!(f, ", ")?;
                    }
                    if let Some(n) = &a.name {
                        write!(f, "{} = ", n.text)?;
                    }
                    write!(f, "{}", a.value)?;
                }
                write!(f, ")")
            }
            ExprKind::Neg(e) => write!(f, "-({e})"),
            ExprKind::Binary { op, lhs, rhs } => {
                let o = match op {
                    BinOp::Add => "+",
                    BinOp::Sub => "-",
                    BinOp::Mul => "*",
                    BinOp::Div => "/",
                    BinOp::Pow => "^",
                };
                write!(f, "({lhs} {o} {rhs})")
            }
        }
    }
}
