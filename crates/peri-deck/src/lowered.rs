//! What a checked deck lowers to, beside the peri-core [`peri_core::Scenario`]: the run
//! length, the outputs with typed field and compression names, and `--set` overrides.

use std::path::PathBuf;

use peri_core::{Field, Scenario};

use crate::ast::Span;

/// How long to run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum RunLength {
    /// Simulated time [s].
    Duration(f64),
    /// A number of steps.
    Steps(u64),
}

/// When an output is written.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Every {
    /// Every so much simulated time [s].
    Time(f64),
    /// Every so many steps.
    Steps(u64),
}

/// How a `vtk` output compresses its frames (`compression = …`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Compression {
    /// LZ4: fast, about 2× smaller on typical frames. The default.
    #[default]
    Lz4,
    /// zlib: smaller, slower.
    Zlib,
    /// None: plain binary.
    None,
}

impl Compression {
    /// Every compressor.
    pub const ALL: [Compression; 3] = [Compression::Lz4, Compression::Zlib, Compression::None];

    /// The compressor's name in decks.
    pub fn name(self) -> &'static str {
        match self {
            Compression::Lz4 => "lz4",
            Compression::Zlib => "zlib",
            Compression::None => "none",
        }
    }

    /// The compressor called `name`, if there is one.
    pub fn from_name(name: &str) -> Option<Compression> {
        Compression::ALL.into_iter().find(|c| c.name() == name)
    }
}

/// One output of the deck.
#[derive(Debug, Clone, PartialEq)]
pub enum Output {
    /// VTK frames and a `.pvd` series in a directory.
    Vtk {
        /// Interval.
        every: Every,
        /// Directory (relative paths from where peri runs).
        to: PathBuf,
        /// Point fields to write.
        fields: Vec<Field>,
        /// How frames are compressed.
        compression: Compression,
    },
    /// A CSV history of global observables (and an SVG plot of the energies beside it).
    History {
        /// Interval.
        every: Every,
        /// File (relative paths from where peri runs).
        to: PathBuf,
    },
    /// The per-impact table as CSV (and an SVG plot beside it).
    Impacts {
        /// File.
        to: PathBuf,
    },
    /// The run summary as JSON.
    Summary {
        /// File.
        to: PathBuf,
    },
}

/// A checked deck: the scenario and what to do with it.
#[derive(Debug, Clone, PartialEq)]
pub struct CheckedDeck {
    /// The physics, for peri-core.
    pub scenario: Scenario,
    /// How long to run.
    pub run: RunLength,
    /// Outputs, in deck order.
    pub outputs: Vec<Output>,
    /// The span of each body's block, by index, to point core errors at.
    pub body_spans: Vec<Span>,
    /// The span of each impactor's block, by index.
    pub impactor_spans: Vec<Span>,
    /// The span of each support's block, by index.
    pub support_spans: Vec<Span>,
    /// The span of each indenter's block, by index.
    pub indenter_spans: Vec<Span>,
    /// The span of each boundary condition's block, in scenario order.
    pub boundary_spans: Vec<Span>,
    /// The name of each kinematic boundary condition (`fixed`, `velocity`), in deck
    /// order: the block's label (`fixed grip { … }`), else its kind and number among
    /// those of its kind (`fixed1`, `velocity2`). Histories and summaries report their
    /// loads under these names.
    pub region_names: Vec<String>,
    /// Values outside their plausible ranges (a modulus in Pa meant as GPa, a horizon of
    /// 40 spacings): the deck runs, but likely not as meant.
    pub warnings: Vec<crate::Diagnostic>,
    /// What each surface and mesh file the deck reads holds (counts, volume, box, sets),
    /// in deck order.
    pub geometry: Vec<GeometryFile>,
}

/// A surface or mesh file a deck reads, as `peri check` describes it.
#[derive(Debug, Clone, PartialEq)]
pub struct GeometryFile {
    /// The path as the deck gives it.
    pub path: String,
    /// `surface` or `mesh`.
    pub kind: &'static str,
    /// What it holds, one fact a line.
    pub lines: Vec<String>,
}

/// A `--set NAME=VALUE` override of a `let`.
#[derive(Debug, Clone, PartialEq)]
pub struct Override {
    /// The variable.
    pub name: String,
    /// The value's text (parsed as an expression with units).
    pub value: String,
}

impl std::str::FromStr for Override {
    type Err = String;

    /// Reads `NAME=VALUE` (spaces around either trimmed), as `--set` takes it.
    fn from_str(s: &str) -> Result<Self, String> {
        match s.split_once('=') {
            Some((n, v)) if !n.trim().is_empty() => Ok(Override {
                name: n.trim().to_owned(),
                value: v.trim().to_owned(),
            }),
            _ => Err(format!("`{s}`: expected NAME=VALUE, e.g. dx=1mm")),
        }
    }
}
