//! The `peri` command-line program.
//!
//! `peri check DECK` reads a deck and reports what is wrong with it, or what it builds;
//! `peri run DECK` runs it and writes its outputs. (The full CLI — progress, checkpoints,
//! plugins, `peri new` — is the CLI issue's.)

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Parser, Subcommand};
use peri_cli::runner;
use peri_deck::Override;

#[derive(Parser)]
#[command(
    name = "peri",
    version,
    about = "Peridynamics for impact damage and fracture"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Check a deck: print its diagnostics, or the model it builds.
    ///
    /// Example: peri check decks/glass-hertz.peri --set dx=1mm
    Check {
        /// The deck file.
        deck: PathBuf,
        /// Override a `let` of the deck: NAME=VALUE, with units (e.g. dx=1mm).
        #[arg(long = "set", value_name = "NAME=VALUE")]
        set: Vec<String>,
    },
    /// Run a deck and write its outputs.
    ///
    /// Example: peri run decks/precracked-plate.peri --threads 2
    Run {
        /// The deck file.
        deck: PathBuf,
        /// Override a `let` of the deck: NAME=VALUE, with units (e.g. dx=1mm).
        #[arg(long = "set", value_name = "NAME=VALUE")]
        set: Vec<String>,
        /// Worker threads (0 = one per core).
        #[arg(long, default_value_t = 0)]
        threads: usize,
        /// Print nothing but errors.
        #[arg(long)]
        quiet: bool,
        /// Also write the run summary (JSON) to this file.
        #[arg(long, value_name = "FILE")]
        summary: Option<PathBuf>,
        /// Write the deck's outputs under this directory (its relative paths resolve
        /// against it instead of the working directory).
        #[arg(long, value_name = "DIR")]
        out: Option<PathBuf>,
    },
}

fn overrides(set: &[String]) -> Result<Vec<Override>, String> {
    set.iter()
        .map(|s| match s.split_once('=') {
            Some((n, v)) if !n.trim().is_empty() => Ok(Override {
                name: n.trim().to_owned(),
                value: v.trim().to_owned(),
            }),
            _ => Err(format!("--set {s}: expected NAME=VALUE, e.g. --set dx=1mm")),
        })
        .collect()
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let (deck, set) = match &cli.command {
        Command::Check { deck, set } | Command::Run { deck, set, .. } => (deck, set),
    };
    let ov = match overrides(set) {
        Ok(o) => o,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(2);
        }
    };
    let checked = match peri_deck::load(deck, &ov) {
        Ok(c) => c,
        Err(e) => {
            eprint!("{}", e.render());
            return ExitCode::from(2);
        }
    };
    let result = match cli.command {
        Command::Check { .. } => runner::check(&checked, deck),
        Command::Run {
            threads,
            quiet,
            ref summary,
            ref out,
            ..
        } => runner::run(
            &checked,
            deck,
            &runner::RunOptions {
                threads,
                quiet,
                summary: summary.clone(),
                out_dir: out.clone(),
            },
        ),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(runner::Failure::Deck(text)) => {
            eprint!("{text}");
            ExitCode::from(2)
        }
        Err(runner::Failure::Io(text)) => {
            eprintln!("error: {text}");
            ExitCode::from(4)
        }
    }
}
