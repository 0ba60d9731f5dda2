//! peri-plugin: the versioned C ABI between peri and material / fatigue plugins.
//!
//! Depends on nothing of ours so that plugins build against it alone. Will hold the
//! `#[repr(C)]` descriptor, the batch calls, the author trait and export macro, and the
//! host-side loader behind a `host` feature (issue "Material and fatigue plugins").

/// ABI major version; it is part of the entry symbol name.
pub const ABI_VERSION: u32 = 1;
