//! Plugin models in decks: `model = plugin("microplastic", yield_stretch = 0.00164, …)`
//! and `fatigue = plugin("fatigue", A = …, m = …)`. The library is found (the deck's
//! directory first, see `peri_plugin::host`), opened, checked, and instantiated with the
//! deck's values while the deck is checked; the instance reaches the core through the
//! core's [`BondLaw`] and [`FatigueLaw`] traits.

use std::sync::Arc;

use peri_core::{BondBatch, BondLaw, CycleBatch, FatigueLaw, Law};
use peri_plugin::host::{Instance, Kind, Plugin};

/// A material plugin instance as a core bond law.
pub struct PluginMaterial(pub Instance);

impl BondLaw for PluginMaterial {
    fn name(&self) -> &str {
        &self.0.plugin.name
    }

    fn state_slots(&self) -> usize {
        self.0.plugin.state_slots
    }

    fn forces(&self, b: &mut BondBatch<'_>) -> Result<(), String> {
        self.0.forces(
            b.micromodulus,
            b.horizon,
            b.stretch,
            b.length,
            b.state,
            b.force,
            b.broken,
        )
    }
}

/// A fatigue plugin instance as a core fatigue law.
pub struct PluginFatigue(pub Instance);

impl FatigueLaw for PluginFatigue {
    fn name(&self) -> &str {
        &self.0.plugin.name
    }

    fn cycle(&self, b: &mut CycleBatch<'_>) -> Result<(), String> {
        self.0
            .cycle(b.cycles, b.stretch_max, b.stretch_min, b.life, b.broken)
    }
}

/// Wraps an instance of a plugin of `kind` for the core.
pub(crate) enum Made {
    Material(Law<dyn BondLaw>),
    Fatigue(Law<dyn FatigueLaw>),
}

pub(crate) fn wrap(i: Instance) -> Made {
    match i.plugin.kind {
        Kind::Material => Made::Material(Law(Arc::new(PluginMaterial(i)))),
        Kind::Fatigue => Made::Fatigue(Law(Arc::new(PluginFatigue(i)))),
    }
}

/// Opens the plugin `name_or_path` for a deck in `base_dir`.
pub(crate) fn open(name_or_path: &str, base_dir: &std::path::Path) -> Result<Arc<Plugin>, String> {
    let base = if base_dir.as_os_str().is_empty() {
        std::path::Path::new(".")
    } else {
        base_dir
    };
    let path = peri_plugin::host::find(name_or_path, base, &[base.to_owned()])
        .map_err(|e| e.to_string())?;
    peri_plugin::host::open(&path)
        .map(Arc::new)
        .map_err(|e| e.to_string())
}

/// Opens material plugin `name` (along the search path) and makes it with `values`:
/// for programs and benches that build scenarios without a deck.
pub fn wrap_material(name: &str, values: &[f64]) -> Result<Law<dyn BondLaw>, String> {
    let p = open(name, std::path::Path::new("."))?;
    if p.kind != Kind::Material {
        return Err(format!("`{name}` is not a material plugin"));
    }
    Ok(Law(Arc::new(PluginMaterial(p.create(values)?))))
}
