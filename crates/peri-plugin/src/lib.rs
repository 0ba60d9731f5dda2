//! peri-plugin: the versioned C ABI between peri and material or fatigue plugins.
//!
//! - [`abi`]: what crosses the boundary — `#[repr(C)]` types and `extern "C"` function
//!   pointers only. A plugin exports one symbol, [`ENTRY_SYMBOL`] (the ABI major version
//!   is in its name), returning a [`abi::Descriptor`] that carries its own size, so later
//!   versions can append fields.
//! - [`author`]: what a plugin author writes against — the safe [`Material`] and
//!   [`Fatigue`] traits and one macro, [`export_material!`] or [`export_fatigue!`]. No
//!   unsafe code, no raw pointers; a panic inside the plugin is caught and reported.
//! - `host` (feature `host`): the loader peri uses — search path, checks of symbol,
//!   version and size with messages that say what to do, instances. Libraries are never
//!   unloaded.
//!
//! A plugin crate needs nothing but this crate (without `host`):
//!
//! ```toml
//! [lib]
//! crate-type = ["cdylib"]
//! [dependencies]
//! peri-plugin = { path = "…/crates/peri-plugin" }
//! ```
//!
//! Units are SI. A material's bond law maps the bond stretch s to the scalar bond force
//! density f [N/m⁶] (tension positive), given the pair's micromodulus c [N/m⁶] and
//! horizon δ [m]; peri applies f β V_j along the deformed bond.

pub mod abi;
pub mod author;
#[cfg(feature = "host")]
pub mod host;

pub use author::{Bonds, Cycle, Fatigue, Material, Param};

/// ABI major version; it is part of the entry symbol's name.
pub const ABI_VERSION: u32 = 1;

/// The entry symbol every plugin exports: `extern "C" fn() -> *const Descriptor`.
pub const ENTRY_SYMBOL: &str = "peri_plugin_v1";
