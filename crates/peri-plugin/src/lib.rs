//! peri-plugin: the versioned C ABI between peri and material or fatigue plugins.
//!
//! - [`abi`]: what crosses the boundary — `#[repr(C)]` types and `extern "C"` function
//!   pointers only. A plugin exports one symbol, [`ENTRY_SYMBOL`], returning a
//!   [`abi::Descriptor`] that carries its version and size, so later versions append
//!   fields (v2 appended per-node state, a node pass and an energy call) and earlier
//!   plugins keep loading.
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
//! horizon δ [m]; peri applies f β V_j along the deformed bond. A state-based law
//! (`NODE_SLOTS` > 0) first reduces each node's family into per-node state
//! ([`Material::node`]); its bond force then sees both ends' state, and is the bond's
//! whole pairwise force density (for LPS, t_ij + t_ji).

pub mod abi;
pub mod author;
#[cfg(feature = "host")]
pub mod host;

pub use author::{Bonds, Cycle, Energy, Family, Fatigue, Material, Param};

/// The ABI version this crate builds plugins for and the newest the host reads.
pub const ABI_VERSION: u32 = 2;

/// The entry symbol every plugin exports: `extern "C" fn() -> *const Descriptor`. It
/// names the first ABI version: later versions append to its layout, and a descriptor
/// says its own version and size.
pub const ENTRY_SYMBOL: &str = "peri_plugin_v1";
