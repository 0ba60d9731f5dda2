//! peri-cli: the `peri` program, and the pieces of it other crates may reuse.

#[cfg(feature = "mpi")]
pub mod mpi_comm;
pub mod new;
pub mod plugin_host;
pub mod plugins;
pub mod runner;
