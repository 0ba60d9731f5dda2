//! The deck checker's [`PluginHost`], over the plugin loader: the one place where peri
//! loads foreign code for a deck. A plugin is found beside the deck, on
//! `PERI_PLUGIN_PATH` or beside `peri` (see `peri_plugin::host`), opened once, described
//! to the checker, and instantiated with the checked values; the instance reaches the core
//! through the core's [`BondLaw`] and [`FatigueLaw`] traits.

use std::path::Path;
use std::sync::{Arc, Mutex};

use peri_core::{BondBatch, BondLaw, CycleBatch, FatigueLaw, Law, LawEnergy, NodeBatch};
use peri_deck::{PluginHost, PluginInfo, PluginKind, PluginModel, PluginParam};
use peri_plugin::host::{self, BondInputs, Instance, Kind, Plugin};

/// A material plugin instance as a core bond law, with whether it reports energies.
pub struct PluginMaterial {
    instance: Instance,
    knows_energy: bool,
}

impl PluginMaterial {
    /// The law of `instance` (asking it once whether it knows energies).
    pub fn new(instance: Instance) -> Self {
        let knows_energy = instance.knows_energy();
        Self {
            instance,
            knows_energy,
        }
    }
}

/// A node batch's inputs as the loader takes them.
fn inputs<'a>(b: &NodeBatch<'a>) -> BondInputs<'a> {
    BondInputs {
        micromodulus: b.micromodulus,
        horizon: b.horizon,
        stretch: b.stretch,
        length: b.length,
        volume: b.volume,
        far: b.far,
    }
}

impl BondLaw for PluginMaterial {
    fn name(&self) -> &str {
        &self.instance.plugin.name
    }

    fn state_slots(&self) -> usize {
        self.instance.plugin.state_slots
    }

    fn node_slots(&self) -> usize {
        self.instance.plugin.node_slots
    }

    fn forces(&self, b: &mut BondBatch<'_>) -> Result<(), String> {
        let i = BondInputs {
            micromodulus: b.micromodulus,
            horizon: b.horizon,
            stretch: b.stretch,
            length: b.length,
            volume: b.volume,
            far: b.far,
        };
        self.instance.forces(&i, b.state, b.node, b.force, b.broken)
    }

    fn node(&self, b: &NodeBatch<'_>, node: &mut [f64]) -> Result<(), String> {
        self.instance.node(&inputs(b), b.state, node)
    }

    fn knows_energy(&self) -> bool {
        self.knows_energy
    }

    fn energy(&self, b: &NodeBatch<'_>, node: &[f64]) -> Result<Option<LawEnergy>, String> {
        let e = self.instance.energy(&inputs(b), b.state, node)?;
        Ok(e.map(|e| LawEnergy {
            stored: e.stored,
            dissipated: e.dissipated,
        }))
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

/// Plugins found through the loader's search path, each library opened once.
#[derive(Default)]
pub struct Host {
    opened: Mutex<Vec<Arc<Plugin>>>,
    /// Find plugins but load none (`--no-plugins`).
    find_only: bool,
}

impl Host {
    /// A host that has opened nothing yet.
    pub fn new() -> Self {
        Self::default()
    }

    /// A host that finds the plugins a deck names but loads none of them (loading runs a
    /// library's code): each is refused with the file it would have loaded.
    pub fn find_only() -> Self {
        Self {
            find_only: true,
            ..Self::default()
        }
    }

    /// The plugin `name_or_path` for a deck in `base_dir` (the deck's directory is searched
    /// first), opened or from those opened before.
    pub fn open(&self, name_or_path: &str, base_dir: &Path) -> Result<Arc<Plugin>, String> {
        let path = Self::find(name_or_path, base_dir)?;
        if self.find_only {
            return Err(format!(
                "--no-plugins: this plugin would be loaded from {}, which runs its code; nothing was loaded (run without --no-plugins once you trust that file)",
                std::path::absolute(&path).unwrap_or(path).display()
            ));
        }
        self.open_path(&path)
    }

    /// Where the plugin `name_or_path` of a deck in `base_dir` is: a path relative to the
    /// deck, or a name searched for beside the deck and along the loader's search path
    /// (never in the working directory unless the deck is there).
    fn find(name_or_path: &str, base_dir: &Path) -> Result<std::path::PathBuf, String> {
        let (base, extra) = if base_dir.as_os_str().is_empty() {
            (Path::new("."), vec![])
        } else {
            (base_dir, vec![base_dir.to_owned()])
        };
        host::find(name_or_path, base, &extra).map_err(|e| e.to_string())
    }

    /// The plugin library at `path`, opened or from those opened before.
    fn open_path(&self, path: &Path) -> Result<Arc<Plugin>, String> {
        let mut opened = self.opened.lock().unwrap_or_else(|e| e.into_inner());
        if let Some(p) = opened.iter().find(|p| p.path == path) {
            return Ok(Arc::clone(p));
        }
        let p = Arc::new(host::open(path).map_err(|e| e.to_string())?);
        opened.push(Arc::clone(&p));
        Ok(p)
    }
}

impl PluginHost for Host {
    fn describe(&self, name: &str, base_dir: &Path) -> Result<PluginInfo, String> {
        let p = self.open(name, base_dir)?;
        Ok(PluginInfo {
            name: p.name.clone(),
            location: p.path.clone(),
            kind: match p.kind {
                Kind::Material => PluginKind::Material,
                Kind::Fatigue => PluginKind::Fatigue,
            },
            params: p
                .params
                .iter()
                .map(|q| PluginParam {
                    name: q.name.clone(),
                    unit: q.unit.clone(),
                    default: q.default,
                })
                .collect(),
        })
    }

    fn instantiate(&self, plugin: &PluginInfo, values: &[f64]) -> Result<PluginModel, String> {
        let p = self.open_path(&plugin.location)?;
        Ok(wrap(p.create(values)?))
    }
}

/// An instance as the core's law of its kind.
pub fn wrap(i: Instance) -> PluginModel {
    match i.plugin.kind {
        Kind::Material => PluginModel::Material(Law(Arc::new(PluginMaterial::new(i)))),
        Kind::Fatigue => PluginModel::Fatigue(Law(Arc::new(PluginFatigue(i)))),
    }
}

/// Opens material plugin `name` (along the search path) and makes it with `values`:
/// for programs and benches that build scenarios without a deck.
pub fn wrap_material(name: &str, values: &[f64]) -> Result<Law<dyn BondLaw>, String> {
    let p = Host::new().open(name, Path::new(""))?;
    if p.kind != Kind::Material {
        return Err(format!("`{name}` is not a material plugin"));
    }
    Ok(Law(Arc::new(PluginMaterial::new(p.create(values)?))))
}
