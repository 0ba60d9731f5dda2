//! peri-deck: the scenario language.
//!
//! A deck is text; it becomes a simulation in three steps, each testable alone:
//!
//! 1. [`parse()`]: pest grammar (`deck.pest`) → spanned syntax tree ([`ast::Deck`]);
//! 2. [`check()`] (or [`check_with`], with a [`PluginHost`] for the plugins a deck names):
//!    names, keys, units and physical ranges checked, and the tree lowered to a peri-core
//!    [`peri_core::Scenario`] plus the run length and outputs ([`CheckedDeck`]);
//! 3. the caller builds a [`peri_core::Simulation`] from the scenario; [`core_error`]
//!    points what peri-core refuses back at the deck.
//!
//! Every error is a [`Diagnostic`] with a span, rendered by miette as a code frame.
//! Numbers carry units (`14.9 GPa`, `2200 kg/m^3`, `0.5 mm`), converted to SI and checked
//! by dimension ([`units`]); `let` variables, arithmetic, and `--set` overrides
//! ([`Override`]) work with units.

pub mod ast;
pub mod check;
pub mod diagnostic;
pub mod eval;
pub mod lowered;
pub mod mesh_file;
pub mod nodes_file;
pub mod parse;
pub mod plugin_host;
mod suggest;
pub mod surface_file;
pub mod units;

use std::path::Path;

pub use check::{check, check_with};
pub use diagnostic::{render_all, Diagnostic};
pub use lowered::{CheckedDeck, Compression, Every, Output, Override, RunLength};
pub use parse::parse;
pub use plugin_host::{PluginHost, PluginInfo, PluginKind, PluginModel, PluginParam};

use ast::Span;

/// A deck that failed, with what is needed to show why.
#[derive(Debug, Clone)]
pub struct DeckError {
    /// The file as named by the user.
    pub file: String,
    /// Its text (empty when it could not be read).
    pub source: String,
    /// What is wrong, in deck order.
    pub diagnostics: Vec<Diagnostic>,
}

impl DeckError {
    /// All diagnostics rendered as text.
    pub fn render(&self) -> String {
        render_all(&self.diagnostics, &self.file, &self.source)
    }
}

/// Reads, parses and checks the deck at `path` with `overrides`, loading no plugin: a
/// deck that names one is refused (see [`load_with`]).
pub fn load(path: &Path, overrides: &[Override]) -> Result<CheckedDeck, DeckError> {
    load_inner(path, overrides, None)
}

/// As [`load`], with the plugins the deck names found and made by `host`.
pub fn load_with(
    path: &Path,
    overrides: &[Override],
    host: &dyn PluginHost,
) -> Result<CheckedDeck, DeckError> {
    load_inner(path, overrides, Some(host))
}

fn load_inner(
    path: &Path,
    overrides: &[Override],
    host: Option<&dyn PluginHost>,
) -> Result<CheckedDeck, DeckError> {
    let file = path.display().to_string();
    let source = std::fs::read_to_string(path).map_err(|e| DeckError {
        file: file.clone(),
        source: String::new(),
        diagnostics: vec![
            Diagnostic::new(Span::default(), format!("cannot read {file}: {e}"), "")
                .help("check the path; decks usually end in .peri"),
        ],
    })?;
    load_str_inner(
        &source,
        &file,
        // A deck in the working directory has "" as its parent: its directory is ".".
        path.parent()
            .filter(|p| !p.as_os_str().is_empty())
            .unwrap_or(Path::new(".")),
        overrides,
        host,
    )
}

/// Parses and checks deck text; relative paths in it resolve against `base_dir`. Loads
/// no plugin (see [`load_str_with`]).
pub fn load_str(
    source: &str,
    file: &str,
    base_dir: &Path,
    overrides: &[Override],
) -> Result<CheckedDeck, DeckError> {
    load_str_inner(source, file, base_dir, overrides, None)
}

/// As [`load_str`], with the plugins the deck names found and made by `host`.
pub fn load_str_with(
    source: &str,
    file: &str,
    base_dir: &Path,
    overrides: &[Override],
    host: &dyn PluginHost,
) -> Result<CheckedDeck, DeckError> {
    load_str_inner(source, file, base_dir, overrides, Some(host))
}

fn load_str_inner(
    source: &str,
    file: &str,
    base_dir: &Path,
    overrides: &[Override],
    host: Option<&dyn PluginHost>,
) -> Result<CheckedDeck, DeckError> {
    // A byte-order mark (some Windows editors write one) is no part of the deck.
    let source = source.strip_prefix('\u{feff}').unwrap_or(source);
    let fail = |diagnostics| DeckError {
        file: file.to_owned(),
        source: source.to_owned(),
        diagnostics,
    };
    let deck = parse(source).map_err(|d| fail(vec![d]))?;
    check_with(&deck, overrides, base_dir, host).map_err(fail)
}

/// Points an error of peri-core (raised while building the simulation) at the deck: at
/// the block of the body, boundary condition or rigid body it is about
/// ([`peri_core::CoreError::place`]), else at the start.
pub fn core_error(e: &peri_core::CoreError, deck: &CheckedDeck) -> Diagnostic {
    use peri_core::Place;
    let sc = &deck.scenario;
    fn find<'a>(
        mut names: impl Iterator<Item = &'a String>,
        name: &str,
        spans: &[Span],
    ) -> Option<Span> {
        names
            .position(|n| n == name)
            .and_then(|i| spans.get(i).copied())
    }
    let span = e.place().and_then(|p| match p {
        // A body read from a node file with a material column is named `body/material`.
        Place::Body(b) => {
            let stem = b.split('/').next().unwrap_or(&b).to_owned();
            (sc.bodies.iter())
                .position(|x| x.name == b || x.name == stem)
                .map(|i| deck.body_spans[i])
        }
        Place::Condition(k) => deck.boundary_spans.get(k).copied(),
        Place::Impactor(n) => find(
            sc.impactors.iter().map(|x| &x.name),
            &n,
            &deck.impactor_spans,
        ),
        Place::Support(n) => find(sc.supports.iter().map(|x| &x.name), &n, &deck.support_spans),
        Place::Indenter(n) => find(
            sc.indenters.iter().map(|x| &x.name),
            &n,
            &deck.indenter_spans,
        ),
    });
    Diagnostic::new(
        span.unwrap_or_default(),
        e.to_string(),
        "while building the simulation",
    )
    .help("fix the deck where it says; `peri check` shows the model it builds")
}
