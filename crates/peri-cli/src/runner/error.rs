//! Why a command failed, as one kind the program's exit code follows, and how a failure on
//! one rank reaches every rank ([`RankError`]).

use peri_core::comm::RankError;

/// Why a command failed.
#[derive(Debug)]
pub enum RunError {
    /// The deck builds no valid model: rendered diagnostics.
    Deck(String),
    /// Output could not be written.
    Io(String),
    /// A plugin failed during the run (outputs written up to then are intact).
    Plugin(String),
    /// Bad arguments (a checkpoint of another deck, …): nothing was run or overwritten.
    Usage(String),
    /// The run was asked to stop; a checkpoint was written.
    Interrupted(String),
    /// The state stopped being physics (not finite, a runaway node, energy from
    /// nowhere); a last frame and a checkpoint were written.
    Fault(String),
}

impl RunError {
    /// What went wrong, as the program says it.
    pub fn text(&self) -> &str {
        match self {
            RunError::Deck(t)
            | RunError::Io(t)
            | RunError::Plugin(t)
            | RunError::Usage(t)
            | RunError::Interrupted(t)
            | RunError::Fault(t) => t,
        }
    }
}

/// The kind as a letter before the text.
impl RankError for RunError {
    fn encode(&self) -> String {
        let (k, t) = match self {
            RunError::Deck(t) => ('d', t),
            RunError::Io(t) => ('i', t),
            RunError::Plugin(t) => ('p', t),
            RunError::Usage(t) => ('u', t),
            RunError::Interrupted(t) => ('s', t),
            RunError::Fault(t) => ('f', t),
        };
        format!("{k}{t}")
    }

    fn decode(rank: usize, ranks: usize, s: &str) -> RunError {
        let mut c = s.chars();
        let kind = c.next().unwrap_or('i');
        let text = match c.as_str() {
            "" => "an unexplained error".to_owned(),
            t => t.to_owned(),
        };
        // A deck is the same on every rank: its diagnostics need no rank.
        let named = if ranks > 1 && kind != 'd' {
            format!("rank {rank}: {text}")
        } else {
            text
        };
        match kind {
            'd' => RunError::Deck(named),
            'p' => RunError::Plugin(named),
            'u' => RunError::Usage(named),
            's' => RunError::Interrupted(named),
            'f' => RunError::Fault(named),
            _ => RunError::Io(named),
        }
    }
}

/// An output error as a run's.
pub(crate) fn io(e: peri_vtk::OutputError) -> RunError {
    RunError::Io(e.to_string())
}
