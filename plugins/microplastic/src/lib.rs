//! Microplastic bonds: linear to a yield stretch, then constant force, unloading
//! elastically with a permanent set (seed §3, Fig. 3). Built in the plugins issue.

/// The plugin ABI this crate will export.
pub use peri_plugin::ABI_VERSION;
