//! peri-deck: the scenario language (deck files).
//!
//! Will hold the pest grammar, the spanned AST, unit-checked quantities, the validation
//! pass and the lowering to a [`peri_core::Scenario`] (issue "The scenario language").

pub use peri_core::Scenario;
