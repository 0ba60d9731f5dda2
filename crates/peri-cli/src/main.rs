//! The `peri` command-line program.
//!
//! `peri check DECK` reads a deck and reports what is wrong with it, or what it builds;
//! `peri run DECK` runs it and writes its outputs (with progress, checkpoints and
//! `--resume`); `peri inspect CHECKPOINT` verifies a checkpoint and says what it holds;
//! `peri sweep` runs a deck over combinations of values; `peri plugins` lists plugins
//! and draws their curves; `peri new` starts a deck or a plugin; `peri completions SHELL`
//! prints a completion script.
//!
//! Built with the `mpi` feature, `mpirun -np N peri run DECK` runs the deck over N ranks.
//!
//! Exit codes: 0 success; 1 interrupted (a checkpoint was written) or anything else;
//! 2 a bad deck or arguments; 3 a plugin error; 4 an I/O error; 5 the run stopped on a
//! state that is no longer physics (NaN, a runaway node, energy from nowhere; a last
//! frame and a checkpoint were written).

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::Arc;

use clap::{CommandFactory, Parser, Subcommand};
use peri_cli::runner;
use peri_core::comm::{Comm, Solo};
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
    /// Example: peri check decks/glass-hertz.peri --set dx=1mm --ranks 4
    Check {
        /// The deck file.
        deck: PathBuf,
        /// Override a `let` of the deck: NAME=VALUE, with units (e.g. dx=1mm).
        #[arg(long = "set", value_name = "NAME=VALUE")]
        set: Vec<String>,
        /// Also show how a run on N MPI ranks would split the model: nodes, bond ends,
        /// ghosts and memory per rank.
        #[arg(long, value_name = "N", value_parser = clap::value_parser!(u32).range(1..))]
        ranks: Option<u32>,
        /// Build the model even when its estimated memory exceeds what the machine has free.
        #[arg(long)]
        force: bool,
        /// Load no plugin: check everything else, and say which file each plugin the deck
        /// names would be loaded from (loading a plugin runs its code). For decks from
        /// elsewhere, before you trust them.
        #[arg(long)]
        no_plugins: bool,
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
        /// Write a checkpoint every STEPS steps (atomically; Ctrl-C writes one too).
        #[arg(long, value_name = "STEPS", value_parser = clap::value_parser!(u64).range(1..))]
        checkpoint_every: Option<u64>,
        /// The checkpoint file [default: DECK.checkpoint in --out or here].
        #[arg(long, value_name = "FILE")]
        checkpoint: Option<PathBuf>,
        /// Keep the N newest checkpoints: FILE, then FILE.1 (the one before), FILE.2, ….
        /// A new one is complete on disk before the older ones move down.
        #[arg(long, value_name = "N", default_value_t = 1,
              value_parser = clap::value_parser!(u32).range(1..1000))]
        keep_checkpoints: u32,
        /// Continue from a checkpoint of this deck; ends bit for bit as the run that
        /// was not interrupted would have.
        #[arg(long, value_name = "FILE")]
        resume: Option<PathBuf>,
        /// Build the model even when its estimated memory exceeds what the machine has free.
        #[arg(long)]
        force: bool,
        /// The bond loop's instruction set: portable, avx2 or avx512 [default: the fastest
        /// this CPU runs, or $PERI_ISA]. Every one gives the same bits.
        #[arg(long, value_name = "NAME")]
        isa: Option<peri_core::Isa>,
        /// Load no plugin: check everything else, and say which file each plugin the deck
        /// names would be loaded from (loading a plugin runs its code). For decks from
        /// elsewhere, before you trust them.
        #[arg(long)]
        no_plugins: bool,
    },
    /// Check a checkpoint and say what it holds: version, deck fingerprint, rank, step,
    /// time and the state's sections, every checksum verified (exit 2 when damaged).
    ///
    /// Example: peri inspect out/glass-hertz.checkpoint
    Inspect {
        /// The checkpoint file.
        checkpoint: PathBuf,
    },
    /// Run a deck for every combination of values and tabulate what the runs give.
    ///
    /// Each run goes to its own folder under --out; the table of the summary figures, with
    /// each figure's spread across the runs, is printed (Markdown) and written to
    /// sweep.csv, sweep.md and sweep.svg there.
    ///
    /// Example: peri sweep decks/precracked-plate.peri --set dx=2mm,1.5mm,1mm --out sweep
    Sweep {
        /// The deck file.
        deck: PathBuf,
        /// A `let` of the deck and its values: NAME=V1,V2,… (with units). Repeat for more
        /// axes; every combination runs, the first --set outermost.
        #[arg(long = "set", value_name = "NAME=V1,V2,…", required = true)]
        set: Vec<String>,
        /// The folder for the runs and the table.
        #[arg(long, value_name = "DIR", default_value = "sweep")]
        out: PathBuf,
        /// Worker threads of each run (0 = one per core).
        #[arg(long, default_value_t = 0)]
        threads: usize,
    },
    /// Run a deck and print a snapshot of its outputs (summary without timings, impacts,
    /// history rows, each frame's field statistics and checksums) as JSON, or compare the
    /// run with a snapshot kept earlier (exit 1 on a difference, each one printed).
    ///
    /// Example: peri snapshot decks/glass-plate.peri --set dx=2mm --check glass-plate.snap.json
    Snapshot {
        /// The deck file.
        deck: PathBuf,
        /// Override a `let` of the deck: NAME=VALUE, with units (e.g. dx=2mm).
        #[arg(long = "set", value_name = "NAME=VALUE")]
        set: Vec<String>,
        /// Compare with this snapshot instead of printing one.
        #[arg(long, value_name = "FILE")]
        check: Option<PathBuf>,
        /// Relative tolerance of the comparison (0: exact, checksums included).
        #[arg(long, default_value_t = 1e-9)]
        rtol: f64,
        /// Absolute tolerance of the comparison, for values near zero.
        #[arg(long, default_value_t = 1e-12)]
        atol: f64,
    },
    /// Print a shell completion script (bash, zsh, fish, elvish, powershell).
    ///
    /// Example: peri completions bash > ~/.local/share/bash-completion/completions/peri
    Completions {
        /// The shell.
        shell: clap_complete::Shell,
    },
    /// The plugins peri finds, and what their models do.
    ///
    /// Example: peri plugins
    Plugins {
        #[command(subcommand)]
        command: Option<PluginCommand>,
    },
    /// Start something new: a deck or a plugin.
    New {
        #[command(subcommand)]
        command: NewCommand,
    },
}

#[derive(Subcommand)]
enum PluginCommand {
    /// List the plugins found, with versions and parameters (the default).
    List,
    /// Print a model's response along a path, as CSV.
    ///
    /// A material: `--path` lists stretches visited in turn; prints stretch, force/c,
    /// state, broken. A fatigue law: each `--path` entry is one cycle's strain range;
    /// prints cycle, range, life, broken.
    ///
    /// Example: peri plugins curve microplastic --param yield_stretch=0.00164 --param break_stretch=0.25 --path 0,0.01,-0.005,0.02
    Curve {
        /// The plugin's name (or the path of its library).
        name: String,
        /// A parameter, NAME=VALUE in SI units; repeat for each.
        #[arg(long = "param", value_name = "NAME=VALUE")]
        params: Vec<String>,
        /// Comma-separated stretches (material) or strain ranges (fatigue).
        #[arg(
            long,
            value_delimiter = ',',
            allow_hyphen_values = true,
            required = true
        )]
        path: Vec<f64>,
        /// Points on each leg of a material's path.
        #[arg(long, default_value_t = 20)]
        steps: usize,
    },
}

#[derive(Subcommand)]
enum NewCommand {
    /// A commented starter deck, NAME.peri, that runs in seconds.
    ///
    /// Example: peri new deck first
    Deck {
        /// The deck's name.
        name: String,
        /// Where to write it.
        #[arg(long, default_value = ".")]
        dir: PathBuf,
    },
    /// A material plugin crate, peri-NAME/, that builds with `cargo build --release`.
    ///
    /// Example: peri new plugin softening --dir ~/src
    Plugin {
        /// The model's name.
        name: String,
        /// Where to make the crate.
        #[arg(long, default_value = ".")]
        dir: PathBuf,
        /// A state-based model (per-node state, a node pass, an energy call): the
        /// linear peridynamic solid, to change into yours.
        #[arg(long)]
        state_based: bool,
    },
}

fn overrides(set: &[String]) -> Result<Vec<Override>, String> {
    set.iter()
        .map(|s| {
            s.parse::<Override>()
                .map_err(|_| format!("--set {s}: expected NAME=VALUE, e.g. --set dx=1mm"))
        })
        .collect()
}

/// `peri snapshot`: the run's snapshot printed, or compared with the one in `check`.
fn snapshot(deck: &Path, set: &[String], check: Option<&Path>, rtol: f64, atol: f64) -> ExitCode {
    use peri_cli::snapshot::{compare, take, Snapshot, Tolerance};
    let ov = match overrides(set) {
        Ok(o) => o,
        Err(e) => {
            peri_cli::say_err!("error: {e}");
            return ExitCode::from(2);
        }
    };
    if !(rtol >= 0.0 && atol >= 0.0) {
        peri_cli::say_err!("error: --rtol {rtol} --atol {atol}: tolerances are zero or positive");
        return ExitCode::from(2);
    }
    // The snapshot kept earlier is read first: a wrong path is said before the run.
    let then = match check.map(|p| {
        std::fs::read_to_string(p)
            .map_err(|e| format!("cannot read {}: {e}", p.display()))
            .and_then(|t| Snapshot::from_json(&t).map_err(|e| format!("{}: {e}", p.display())))
    }) {
        Some(Err(e)) => return exit(Err(runner::RunError::Io(e)), true),
        Some(Ok(s)) => Some(s),
        None => None,
    };
    let now = match take(deck, &ov) {
        Ok(s) => s,
        Err(e) => return exit(Err(e), true),
    };
    let Some(then) = then else {
        peri_cli::say_raw!("{}", now.to_json());
        return ExitCode::SUCCESS;
    };
    let diffs = compare(
        &then,
        &now,
        Tolerance {
            relative: rtol,
            absolute: atol,
        },
    );
    if diffs.is_empty() {
        peri_cli::say!("{}: the run matches the snapshot", deck.display());
        return ExitCode::SUCCESS;
    }
    peri_cli::say!(
        "{}: {} difference(s) from the snapshot (then → now):",
        deck.display(),
        diffs.len()
    );
    for d in &diffs {
        peri_cli::say!("  {d}");
    }
    ExitCode::from(1)
}

/// `peri sweep`: every combination run, the table printed and written beside the runs.
fn sweep(deck: &Path, set: &[String], out: &Path, threads: usize) -> ExitCode {
    use peri_cli::sweep;
    let axes: Result<Vec<sweep::Axis>, String> = set.iter().map(|s| s.parse()).collect();
    let axes = match axes {
        Ok(a) => a,
        Err(e) => {
            peri_cli::say_err!("error: {e}");
            return ExitCode::from(2);
        }
    };
    let host = peri_cli::plugin_host::Host::new();
    let runs = match sweep::sweep(deck, &axes, &[], out, threads, &host) {
        Ok(r) => r,
        Err(e) => return exit(Err(e), true),
    };
    let md = sweep::markdown(&runs, &axes, deck);
    let written = [
        ("sweep.csv", sweep::csv(&runs, &axes)),
        ("sweep.md", md.clone()),
    ]
    .iter()
    .try_for_each(|(f, text)| {
        std::fs::write(out.join(f), text).map_err(|e| {
            runner::RunError::Io(format!("cannot write {}: {e}", out.join(f).display()))
        })
    })
    .and_then(|()| sweep::plot(&out.join("sweep.svg"), &runs));
    if let Err(e) = written {
        return exit(Err(e), true);
    }
    peri_cli::say_raw!("{md}");
    let failed = runs.iter().filter(|r| r.error.is_some()).count();
    if failed > 0 {
        peri_cli::say_err!(
            "error: {failed} of {} runs failed (see the table)",
            runs.len()
        );
        return ExitCode::from(1);
    }
    ExitCode::SUCCESS
}

fn plugins(command: Option<PluginCommand>) -> ExitCode {
    match command.unwrap_or(PluginCommand::List) {
        PluginCommand::List => {
            peri_cli::say_raw!("{}", peri_cli::plugins::list(&[]));
            ExitCode::SUCCESS
        }
        PluginCommand::Curve {
            name,
            params,
            path,
            steps,
        } => {
            let result = peri_cli::plugins::open(&name).and_then(|p| {
                let v = peri_cli::plugins::values(&p, &params)?;
                peri_cli::plugins::curve(&p, &v, &path, steps.max(1))
            });
            match result {
                Ok(csv) => {
                    peri_cli::say_raw!("{csv}");
                    ExitCode::SUCCESS
                }
                Err(e) => {
                    peri_cli::say_err!("error: {e}");
                    ExitCode::from(3)
                }
            }
        }
    }
}

fn new(command: NewCommand) -> ExitCode {
    let made = match command {
        NewCommand::Deck { name, dir } => peri_cli::new::deck(&name, &dir).map(|p| {
            format!(
                "wrote {}; run it with `peri run {}`",
                p.display(),
                p.display()
            )
        }),
        NewCommand::Plugin {
            name,
            dir,
            state_based,
        } => peri_cli::new::plugin(&name, &dir, state_based).map(|p| {
            format!(
                "made {}; build it with `cd {} && cargo build --release` (see its README.md)",
                p.display(),
                p.display()
            )
        }),
    };
    match made {
        Ok(m) => {
            peri_cli::say!("{m}");
            ExitCode::SUCCESS
        }
        Err(e) => {
            peri_cli::say_err!("error: {e}");
            ExitCode::from(2)
        }
    }
}

/// The ranks an MPI launcher (mpirun, srun) started this process among, from the
/// environment it sets: more than 1 means the job is distributed.
fn launched_ranks() -> usize {
    [
        "OMPI_COMM_WORLD_SIZE",
        "PMI_SIZE",
        "PMIX_SIZE",
        "MPI_LOCALNRANKS",
    ]
    .iter()
    .filter_map(|v| std::env::var(v).ok()?.parse().ok())
    .max()
    .unwrap_or(1)
}

/// The job this process is part of: MPI's world with the `mpi` feature, else one
/// process (refusing to run as one of several copies, which would overwrite each
/// other's outputs).
fn job() -> Result<Arc<dyn Comm>, String> {
    #[cfg(feature = "mpi")]
    {
        let mpi = peri_cli::mpi_comm::Mpi::init()?;
        let launched = launched_ranks();
        if mpi.size() == 1 && launched > 1 {
            return Err(format!(
                "started as one of {launched} processes, but MPI sees a job of one: the launcher (mpirun) belongs to another MPI library than the one peri was built with; use that library's mpirun"
            ));
        }
        if mpi.size() > 1 {
            // A panic on one rank must not leave the others waiting: end the job.
            let default = std::panic::take_hook();
            std::panic::set_hook(Box::new(move |info| {
                default(info);
                peri_cli::mpi_comm::abort_job();
            }));
        }
        Ok(Arc::new(mpi))
    }
    #[cfg(not(feature = "mpi"))]
    {
        let ranks = launched_ranks();
        if ranks > 1 {
            return Err(format!(
                "this peri was built without MPI, but was started as one of {ranks} MPI processes: \
                 each would run the whole deck and overwrite the others' outputs; \
                 build it with `cargo build --release -p peri-cli --features mpi`, or run it without mpirun"
            ));
        }
        Ok(Arc::new(Solo))
    }
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let (deck, set, no_plugins) = match cli.command {
        Command::Check {
            ref deck,
            ref set,
            no_plugins,
            ..
        }
        | Command::Run {
            ref deck,
            ref set,
            no_plugins,
            ..
        } => (deck.clone(), set.clone(), no_plugins),
        Command::Plugins { command } => return plugins(command),
        Command::Inspect { ref checkpoint } => {
            return exit(
                runner::inspect(checkpoint).map(|t| {
                    peri_cli::say_raw!("{t}");
                }),
                true,
            )
        }
        Command::Sweep {
            ref deck,
            ref set,
            ref out,
            threads,
        } => return sweep(deck, set, out, threads),
        Command::Snapshot {
            ref deck,
            ref set,
            ref check,
            rtol,
            atol,
        } => return snapshot(deck, set, check.as_deref(), rtol, atol),
        Command::Completions { shell } => {
            // Into memory first: `generate` panics on a closed stdout.
            let mut script = Vec::new();
            clap_complete::generate(shell, &mut Cli::command(), "peri", &mut script);
            peri_cli::say_raw!("{}", String::from_utf8_lossy(&script));
            return ExitCode::SUCCESS;
        }
        Command::New { command } => return new(command),
    };
    let (deck, set) = (&deck, &set);
    let comm = if matches!(cli.command, Command::Run { .. }) {
        match job() {
            Ok(c) => c,
            Err(e) => {
                peri_cli::say_err!("error: {e}");
                return ExitCode::from(2);
            }
        }
    } else {
        Arc::new(Solo)
    };
    let root = comm.rank() == 0;
    let ov = match overrides(set) {
        Ok(o) => o,
        Err(e) => {
            if root {
                peri_cli::say_err!("error: {e}");
            }
            return ExitCode::from(2);
        }
    };
    let host = if no_plugins {
        peri_cli::plugin_host::Host::find_only()
    } else {
        peri_cli::plugin_host::Host::new()
    };
    let checked = match peri_deck::load_with(deck, &ov, &host) {
        Ok(c) => c,
        Err(e) => {
            if root {
                peri_cli::say_err_raw!("{}", e.render());
            }
            return ExitCode::from(2);
        }
    };
    let result = match cli.command {
        Command::Check { ranks, force, .. } => {
            runner::check(&checked, deck, ranks.map(|r| r as usize), force)
        }
        Command::Plugins { .. }
        | Command::Inspect { .. }
        | Command::New { .. }
        | Command::Completions { .. }
        | Command::Snapshot { .. }
        | Command::Sweep { .. } => {
            unreachable!("handled above")
        }
        Command::Run {
            threads,
            quiet,
            ref summary,
            ref out,
            checkpoint_every,
            ref checkpoint,
            keep_checkpoints,
            ref resume,
            force,
            isa,
            ..
        } => {
            // Ctrl-C and SIGTERM ask the run to stop cleanly (a last frame, a checkpoint).
            let _ = ctrlc::set_handler(runner::request_stop);
            runner::run_on(
                &checked,
                deck,
                &runner::RunOptions {
                    threads,
                    quiet,
                    summary: summary.clone(),
                    out_dir: out.clone(),
                    checkpoint: checkpoint.clone(),
                    checkpoint_every,
                    keep_checkpoints: keep_checkpoints as usize,
                    resume: resume.clone(),
                    force,
                    isa,
                    sets: set.clone(),
                },
                comm.clone(),
            )
        }
    };
    exit(result, root)
}

/// The exit code of `result`, with its message said by rank 0 (every rank has the same).
fn exit(result: Result<(), runner::RunError>, root: bool) -> ExitCode {
    let say = |text: &str, prefix: &str| {
        if root {
            peri_cli::say_err!("{prefix}{text}");
        }
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(runner::RunError::Deck(text)) => {
            if root {
                peri_cli::say_err_raw!("{text}");
            }
            ExitCode::from(2)
        }
        Err(runner::RunError::Io(text)) => {
            say(&text, "error: ");
            ExitCode::from(4)
        }
        Err(runner::RunError::Plugin(text)) => {
            say(&text, "error: ");
            ExitCode::from(3)
        }
        Err(runner::RunError::Usage(text)) => {
            say(&text, "error: ");
            ExitCode::from(2)
        }
        Err(runner::RunError::Interrupted(text)) => {
            say(&text, "");
            ExitCode::from(1)
        }
        Err(runner::RunError::Fault(text)) => {
            say(&text, "error: ");
            ExitCode::from(5)
        }
    }
}
