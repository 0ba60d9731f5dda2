//! peri-cli: the `peri` program, and the pieces of it other crates may reuse.
//!
//! Everything the program says goes through [`say!`] and [`say_err!`], which drop what a
//! closed stdout or stderr cannot take (`peri check DECK | head -1`): the command goes on
//! and ends with its usual status, where `println!` would panic.

/// Writes a line (or, without arguments, an empty one) to stdout, ignoring a closed pipe.
#[macro_export]
macro_rules! say {
    () => { $crate::say!("") };
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        let _ = writeln!(std::io::stdout().lock(), $($arg)*);
    }};
}

/// Writes a line to stderr, ignoring a closed pipe.
#[macro_export]
macro_rules! say_err {
    () => { $crate::say_err!("") };
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        let _ = writeln!(std::io::stderr().lock(), $($arg)*);
    }};
}

/// Writes text as it is (no newline added) to stdout, ignoring a closed pipe.
#[macro_export]
macro_rules! say_raw {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        let _ = write!(std::io::stdout().lock(), $($arg)*);
    }};
}

/// Writes text as it is (no newline added) to stderr, ignoring a closed pipe.
#[macro_export]
macro_rules! say_err_raw {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        let _ = write!(std::io::stderr().lock(), $($arg)*);
    }};
}

#[cfg(feature = "mpi")]
pub mod mpi_comm;
pub mod new;
pub mod plugin_host;
pub mod plugins;
pub mod runner;
pub mod snapshot;
pub mod sweep;
