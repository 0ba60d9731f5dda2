//! `peri new deck NAME` and `peri new plugin NAME`: starting points that work.

use std::path::{Path, PathBuf};

/// Where this peri's `peri-plugin` source lives, for templates to depend on.
pub fn plugin_crate_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .map(|p| p.join("peri-plugin"))
        .unwrap_or_default()
}

fn check_name(name: &str) -> Result<(), String> {
    let ok = name.chars().next().is_some_and(|c| c.is_ascii_lowercase())
        && name
            .chars()
            .all(|c| c.is_ascii_lowercase() || c.is_ascii_digit() || c == '_');
    if ok {
        Ok(())
    } else {
        Err(format!(
            "`{name}` is not a usable name: use lower-case letters, digits and `_`, starting with a letter (e.g. `softening`)"
        ))
    }
}

fn refuse_existing(p: &Path) -> Result<(), String> {
    if p.exists() {
        Err(format!(
            "{} exists already; nothing was written (pick another name or remove it)",
            p.display()
        ))
    } else {
        Ok(())
    }
}

/// Writes `DIR/NAME.peri`, a commented deck that runs in seconds.
pub fn deck(name: &str, dir: &Path) -> Result<PathBuf, String> {
    check_name(name)?;
    let path = dir.join(format!("{name}.peri"));
    refuse_existing(&path)?;
    let text = DECK.replace("NAME", name);
    std::fs::create_dir_all(dir)
        .and_then(|_| std::fs::write(&path, text))
        .map_err(|e| format!("cannot write {}: {e}", path.display()))?;
    Ok(path)
}

/// Writes the crate `DIR/peri-NAME/`: a material plugin that builds with
/// `cargo build --release` against `peri-plugin` alone, into `libperi_NAME.so` — a
/// softening bond, or with `state_based` a linear peridynamic solid (per-node state, a
/// node pass and an energy call).
pub fn plugin(name: &str, dir: &Path, state_based: bool) -> Result<PathBuf, String> {
    check_name(name)?;
    let root = dir.join(format!("peri-{}", name.replace('_', "-")));
    refuse_existing(&root)?;
    let dep = plugin_crate_dir();
    let cargo = format!(
        r#"[package]
name = "peri-{dash}"
version = "0.1.0"
edition = "2021"
description = "a peri material plugin"

# A crate of its own, not a member of any workspace around it.
[workspace]

[lib]
crate-type = ["cdylib"]

[dependencies]
# This peri's plugin ABI (the path was filled in by `peri new plugin`).
peri-plugin = {{ path = "{dep}" }}

[profile.release]
opt-level = 3
"#,
        dash = name.replace('_', "-"),
        dep = dep.display().to_string().replace('\\', "/"),
    );
    let (lib, readme) = if state_based {
        (STATE_BASED, STATE_BASED_README)
    } else {
        (PLUGIN, README)
    };
    let lib = lib.replace("@NAME@", name);
    let readme = readme.replace("NAME", name);
    let write = |rel: &str, text: &str| {
        let p = root.join(rel);
        // `root` joined with a non-empty name: the parent is at least `root`.
        std::fs::create_dir_all(p.parent().expect("has a parent"))
            .and_then(|_| std::fs::write(&p, text))
            .map_err(|e| format!("cannot write {}: {e}", p.display()))
    };
    write("Cargo.toml", &cargo)?;
    write("src/lib.rs", &lib)?;
    write("README.md", &readme)?;
    Ok(root)
}

const DECK: &str = r#"# NAME: a starter deck. A steel ball drops on a glass block resting on a floor.
# Run it with `peri run NAME.peri`, then open out/NAME/NAME.pvd in ParaView.
# Every quantity carries its unit; `--set dx=0.5mm` refines the lattice.
let dx = 1 mm

material glass {
  model            = pmb            # the built-in bond law; or plugin("…", …)
  density          = 2200 kg/m^3
  bulk_modulus     = 14.9 GPa
  critical_stretch = 5e-4           # bonds break past this stretch
  compression      = 0.25           # compressed bonds are tougher (α)
}

body block {
  material = glass
  lattice  = cubic(spacing = dx)
  horizon  = 3 * dx                 # δ: how far bonds reach
  shape    = box(min = (0, 0, 0), max = (20 mm, 20 mm, 8 mm))
}

support floor { shape = half_space(point = (0, 0, 0), normal = z) }

impactor ball {
  shape    = sphere(radius = 3 mm)
  mass     = 0.9 g
  # Just above the top layer of nodes (at 8 mm − dx/2), whatever dx: it strikes at once.
  position = (10 mm, 10 mm, 8 mm - dx / 2 + 3.1 mm)
  velocity = (0, 0, -20 m/s)
}

# Contact after ~5 µs, a crater and cracks by 30 µs.
run { duration = 30 us  timestep = auto(safety = 0.8)  contact = true }

output {
  vtk     { every = 1 us      to = "out/NAME" }
  history { every = 10 steps  to = "out/NAME/history.csv" }
  summary { to = "out/NAME/summary.json" }
}
"#;

const PLUGIN: &str = r#"//! @NAME@: a peri material plugin. This one is a linear bond that softens: f = c s up to
//! the peak stretch s_p, then falls linearly to zero at s_f, where the bond breaks;
//! it remembers the largest stretch reached (unloading from a softened state follows
//! a secant back to zero). Change `forces` to your model.

use peri_plugin::{Bonds, Material, Param};

/// The model with its parameters.
pub struct Law {
    peak: f64,
    fail: f64,
}

impl Material for Law {
    const NAME: &'static str = "@NAME@";
    const VERSION: &'static str = env!("CARGO_PKG_VERSION");
    const DOC: &'static str = "linear to a peak stretch, then softening to failure";
    const PARAMS: &'static [Param] = &[
        Param::required("peak_stretch", "1", "s_p: where softening starts (> 0)"),
        Param::required("failure_stretch", "1", "s_f: where the bond breaks (> s_p)"),
    ];
    /// One state value: the largest stretch the bond has seen.
    const STATE_SLOTS: usize = 1;

    fn create(p: &[f64]) -> Result<Self, String> {
        let (peak, fail) = (p[0], p[1]);
        if !(peak > 0.0 && fail > peak) {
            return Err(format!("need 0 < peak_stretch < failure_stretch, got {peak} and {fail}"));
        }
        Ok(Law { peak, fail })
    }

    fn forces(&self, b: &mut Bonds<'_>) {
        for k in 0..b.stretch.len() {
            let s = b.stretch[k];
            let most = b.state[k].max(s);
            b.state[k] = most;
            b.broken[k] = (most >= self.fail) as u8;
            // The envelope at the largest stretch seen, and a secant below it.
            let envelope = if most <= self.peak {
                most
            } else {
                (self.peak * (self.fail - most) / (self.fail - self.peak)).max(0.0)
            };
            let f = if s >= most || most <= self.peak {
                if s <= self.peak { s } else { envelope }
            } else {
                envelope * s / most
            };
            b.force[k] = b.micromodulus * f;
        }
    }
}

peri_plugin::export_material!(Law);
"#;

const README: &str = r#"# peri plugin `NAME`

Build it:

    cargo build --release

which makes `target/release/libperi_NAME.so`. Use it in a deck:

    material m {
      model = plugin("target/release/libperi_NAME.so", peak_stretch = 1e-3, failure_stretch = 5e-3)
      density = 2200 kg/m^3
      bulk_modulus = 14.9 GPa
    }

(a relative path starts at the deck's directory), or put the directory on
`PERI_PLUGIN_PATH` (absolute) and write `plugin("NAME", …)`. Print the force along a
stretch path, from this directory:

    peri plugins curve target/release/libperi_NAME.so --param peak_stretch=1e-3 --param failure_stretch=5e-3 --path 0,0.002,0,0.006

`peri plugins` lists the plugins peri finds by name.
"#;

const STATE_BASED: &str = r#"//! @NAME@: a state-based peri material plugin. This one is the linear peridynamic solid
//! (LPS, Silling et al. 2007) with ω = 1: each node keeps its weighted volume m and its
//! dilatation θ (two node slots), found in the node pass from its family; each bond's
//! force density is t_ij + t_ji, from the state of both its ends; the energy call gives
//! W = K θ²/2 + (15μ/2m) Σ (e − θξ/3)² V. Change `node`, `forces` and `energy` to your
//! model.
//!
//! In every call a bond has its stretch s, reference length ξ [m] and far volume
//! V = β V_j [m³] (0 for a broken bond in the node pass and the energy call, so weigh
//! every sum by it); the bond call also has the node's state and, per bond, the far
//! end's (`far`, `NODE_SLOTS` values a bond).

use peri_plugin::{Bonds, Energy, Family, Material, Param};

/// The model with its parameters.
pub struct Law {
    /// Bulk modulus K [Pa].
    k: f64,
    /// Shear modulus μ [Pa].
    mu: f64,
    /// Critical stretch.
    s0: f64,
}

impl Material for Law {
    const NAME: &'static str = "@NAME@";
    const VERSION: &'static str = env!("CARGO_PKG_VERSION");
    const DOC: &'static str = "the linear peridynamic solid (ω = 1), breaking past a critical stretch";
    const PARAMS: &'static [Param] = &[
        Param::required("bulk_modulus", "Pa", "K (> 0)"),
        Param::required("shear_modulus", "Pa", "μ (> 0)"),
        Param::optional("critical_stretch", "1", f64::INFINITY, "a bond breaks past it"),
    ];
    /// No state per bond.
    const STATE_SLOTS: usize = 0;
    /// Per node: the weighted volume m [m⁵] and the dilatation θ.
    const NODE_SLOTS: usize = 2;

    fn create(p: &[f64]) -> Result<Self, String> {
        let (k, mu, s0) = (p[0], p[1], p[2]);
        if !(k > 0.0 && mu > 0.0 && s0 > 0.0) {
            return Err(format!("need positive moduli and stretch, got K = {k}, μ = {mu}, s0 = {s0}"));
        }
        Ok(Law { k, mu, s0 })
    }

    /// m = Σ ξ² V once (the first pass: a broken bond leaves it as it was), and
    /// θ = (3/m) Σ ξ e V every step, e = s ξ.
    fn node(&self, f: &Family<'_>, node: &mut [f64]) {
        if node[0] == 0.0 {
            node[0] = f.length.iter().zip(f.volume).map(|(x, v)| x * x * v).sum();
        }
        let sum: f64 = (f.length.iter().zip(f.stretch).zip(f.volume))
            .map(|((x, s), v)| x * (s * x) * v)
            .sum();
        node[1] = if node[0] > 0.0 { 3.0 * sum / node[0] } else { 0.0 };
    }

    /// t_ij = (3K − 5μ) θ_i/m_i ξ + 15μ/m_i e, and the same from j's side.
    fn forces(&self, b: &mut Bonds<'_>) {
        let coef = |n: &[f64]| match n[0] > 0.0 {
            true => ((3.0 * self.k - 5.0 * self.mu) * n[1] / n[0], 15.0 * self.mu / n[0]),
            false => (0.0, 0.0),
        };
        let (ai, ci) = coef(b.node);
        for k in 0..b.stretch.len() {
            let (aj, cj) = coef(&b.far[2 * k..2 * k + 2]);
            let (x, s) = (b.length[k], b.stretch[k]);
            b.force[k] = (ai + aj) * x + (ci + cj) * s * x;
            b.broken[k] = (s > self.s0) as u8;
        }
    }

    /// W with θ found from the family as it is (m as kept).
    fn energy(&self, f: &Family<'_>, node: &[f64]) -> Option<Energy> {
        let m = node[0];
        if m <= 0.0 {
            return Some(Energy::default());
        }
        let bonds = || f.length.iter().zip(f.stretch).zip(f.volume);
        let theta = 3.0 * bonds().map(|((x, s), v)| x * (s * x) * v).sum::<f64>() / m;
        let dev: f64 = bonds().map(|((x, s), v)| (s * x - theta * x / 3.0).powi(2) * v).sum();
        Some(Energy { stored: 0.5 * self.k * theta * theta + 7.5 * self.mu / m * dev, dissipated: 0.0 })
    }
}

peri_plugin::export_material!(Law);
"#;

const STATE_BASED_README: &str = r#"# peri plugin `NAME` (state-based)

Build it:

    cargo build --release

which makes `target/release/libperi_NAME.so`. Use it in a deck:

    material m {
      model = plugin("target/release/libperi_NAME.so", bulk_modulus = 14.9 GPa, shear_modulus = 11.2 GPa, critical_stretch = 1e-3)
      density = 2200 kg/m^3
      bulk_modulus = 14.9 GPa
    }

(a relative path starts at the deck's directory). The material's own `bulk_modulus`
sets the micromodulus peri uses for the stable time step and for contact; give it the
model's P-wave stiffness or a little more (K + 4μ/3 over 1.8 for LPS) so that the
automatic time step stays stable.

The plugin keeps two values per node (`NODE_SLOTS`): peri calls `node` for every node
before the bond forces of each step, keeps the values, sends them to other MPI ranks'
ghosts and writes them into checkpoints. `energy` lets peri count the model's strain
energy and the energy its broken bonds held in the energy balance.
"#;
