//! Cyclic bond fatigue: remaining life dλ/dN = −A ε^m per bond (Silling & Askari 2014).
//! Built in the plugins issue.

/// The plugin ABI this crate will export.
pub use peri_plugin::ABI_VERSION;
