//! peri-cli: the `peri` program, and the pieces of it other crates may reuse.

pub mod new;
pub mod plugins;
pub mod runner;
