//! How a deck reaches plugin models without peri-deck loading foreign code: the checker
//! asks a [`PluginHost`] that the caller hands in to describe a plugin by name (its kind
//! and parameters, for checking the deck's values by name and unit) and to make an
//! instance with the checked values. The `peri` program implements it over the plugin
//! loader; `peri check` without plugins, fuzzers and snapshot tests can pass none, and a
//! deck naming a plugin is then refused with a message.
//!
//! A host need not load anything: this one serves a law written in Rust.
//!
//! ```
//! use std::path::{Path, PathBuf};
//! use std::sync::Arc;
//! use peri_core::{BondBatch, BondLaw, Law};
//! use peri_deck::{PluginHost, PluginInfo, PluginKind, PluginModel, PluginParam};
//!
//! /// f = c s, never breaking.
//! struct Linear;
//! impl BondLaw for Linear {
//!     fn name(&self) -> &str { "linear" }
//!     fn state_slots(&self) -> usize { 0 }
//!     fn forces(&self, b: &mut BondBatch<'_>) -> Result<(), String> {
//!         for k in 0..b.stretch.len() {
//!             b.force[k] = b.micromodulus * b.stretch[k];
//!         }
//!         Ok(())
//!     }
//! }
//!
//! struct Builtin;
//! impl PluginHost for Builtin {
//!     fn describe(&self, name: &str, _: &Path) -> Result<PluginInfo, String> {
//!         (name == "linear").then(|| PluginInfo {
//!             name: "linear".into(),
//!             location: PathBuf::from("(built in)"),
//!             kind: PluginKind::Material,
//!             params: vec![PluginParam { name: "scale".into(), unit: "1".into(), default: Some(1.0) }],
//!         }).ok_or_else(|| format!("no plugin `{name}` here"))
//!     }
//!     fn instantiate(&self, _: &PluginInfo, _: &[f64]) -> Result<PluginModel, String> {
//!         Ok(PluginModel::Material(Law(Arc::new(Linear))))
//!     }
//! }
//!
//! let text = r#"
//!     material m { model = plugin("linear")  density = 1000 kg/m^3  bulk_modulus = 1 GPa }
//!     body b { material = m  lattice = cubic(spacing = 1 mm)  horizon = 3 mm
//!              shape = box(min = (0, 0, 0), max = (4 mm, 4 mm, 4 mm)) }
//!     run { steps = 1 }
//! "#;
//! let here = Path::new(".");
//! let deck = peri_deck::load_str_with(text, "d.peri", here, &[], &Builtin).unwrap();
//! assert_eq!(deck.scenario.materials[0].law.as_ref().unwrap().0.name(), "linear");
//! // Without a host the same deck is refused, and nothing is loaded.
//! let e = peri_deck::load_str(text, "d.peri", here, &[]).unwrap_err();
//! assert!(e.render().contains("cannot be loaded here"));
//! ```

use std::path::{Path, PathBuf};

use peri_core::{BondLaw, FatigueLaw, Law};

/// What kind of model a plugin provides.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PluginKind {
    /// A bond law (`model = plugin(…)`).
    Material,
    /// A fatigue law (`fatigue = plugin(…)`).
    Fatigue,
}

/// One parameter a plugin takes.
#[derive(Debug, Clone, PartialEq)]
pub struct PluginParam {
    /// Its name in the deck.
    pub name: String,
    /// Its SI unit as text (`1`, `Pa`, `J/m^2`, …), checked against the deck's value.
    pub unit: String,
    /// The value when the deck gives none; `None` when it is required.
    pub default: Option<f64>,
}

/// A plugin as its host found it.
#[derive(Debug, Clone, PartialEq)]
pub struct PluginInfo {
    /// The plugin's own name.
    pub name: String,
    /// Where the host found it (for [`PluginHost::instantiate`] and messages).
    pub location: PathBuf,
    /// What it provides.
    pub kind: PluginKind,
    /// Its parameters, in the order [`PluginHost::instantiate`] takes their values.
    pub params: Vec<PluginParam>,
}

/// A plugin instance, as the core takes it.
#[derive(Debug, Clone)]
pub enum PluginModel {
    /// A bond law.
    Material(Law<dyn BondLaw>),
    /// A fatigue law.
    Fatigue(Law<dyn FatigueLaw>),
}

/// Finds, describes and instantiates plugins for the checker.
pub trait PluginHost {
    /// Finds the plugin `name` (a name or a path) for a deck in `base_dir` and describes it;
    /// the error says what was tried and why it failed.
    fn describe(&self, name: &str, base_dir: &Path) -> Result<PluginInfo, String>;

    /// An instance of the plugin `plugin` (as described) with `values`, one per parameter
    /// in order; the error is the plugin's refusal.
    fn instantiate(&self, plugin: &PluginInfo, values: &[f64]) -> Result<PluginModel, String>;
}
