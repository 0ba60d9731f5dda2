//! `peri plugins`: what plugins are found, and what a model does along a stretch path.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use peri_plugin::host::{self, BondInputs, Kind, Plugin};

/// The plugins found along the search path (with `extra` first), one block each, and
/// the files that failed to open with why.
pub fn list(extra: &[PathBuf]) -> String {
    let mut out = String::new();
    let found = host::discover(extra);
    if found.is_empty() {
        let _ = writeln!(
            out,
            "no plugins found in {}\n(build them with `cargo build --release -p peri-microplastic -p peri-fatigue`, or set PERI_PLUGIN_PATH)",
            host::search_path(extra)
                .iter()
                .map(|d| d.display().to_string())
                .collect::<Vec<_>>()
                .join(", ")
        );
    }
    for p in found {
        match p {
            Ok(p) => {
                let kind = match p.kind {
                    Kind::Material => "material",
                    Kind::Fatigue => "fatigue",
                };
                let _ = writeln!(out, "{} {} ({kind}) — {}", p.name, p.version, p.doc);
                let _ = writeln!(out, "  file   {}", p.path.display());
                if p.kind == Kind::Material {
                    let _ = writeln!(out, "  state  {} value(s) per bond", p.state_slots);
                    if p.node_slots > 0 {
                        let _ = writeln!(
                            out,
                            "  node   {} value(s) per node (state-based)",
                            p.node_slots
                        );
                    }
                }
                let _ = writeln!(out, "  abi    v{}", p.abi_version);
                for q in &p.params {
                    let default = q
                        .default
                        .map_or("required".to_owned(), |d| format!("default {d}"));
                    let _ = writeln!(
                        out,
                        "  param  {} [{}], {default}: {}",
                        q.name, q.unit, q.doc
                    );
                }
            }
            Err(e) => {
                let _ = writeln!(out, "(unusable) {e}");
            }
        }
    }
    out
}

/// Parses `k=v` parameters into the plugin's order, filling defaults; the message says
/// which parameter is wrong and what the plugin takes.
pub fn values(p: &Plugin, params: &[String]) -> Result<Vec<f64>, String> {
    let takes = || {
        p.params
            .iter()
            .map(|q| format!("{} [{}]", q.name, q.unit))
            .collect::<Vec<_>>()
            .join(", ")
    };
    let mut v: Vec<Option<f64>> = p.params.iter().map(|q| q.default).collect();
    for kv in params {
        let (k, x) = kv
            .split_once('=')
            .ok_or_else(|| format!("--param {kv}: expected NAME=VALUE (SI units)"))?;
        let i = p
            .params
            .iter()
            .position(|q| q.name == k.trim())
            .ok_or_else(|| format!("`{}` has no parameter `{k}`; it takes {}", p.name, takes()))?;
        v[i] = Some(x.trim().parse().map_err(|_| {
            format!("--param {kv}: `{x}` is not a number (SI units, no unit name)")
        })?);
    }
    let missing: Vec<&str> = p
        .params
        .iter()
        .zip(&v)
        .filter(|(_, x)| x.is_none())
        .map(|(q, _)| q.name.as_str())
        .collect();
    if !missing.is_empty() {
        return Err(format!(
            "`{}` needs {}; it takes {}",
            p.name,
            missing.join(", "),
            takes()
        ));
    }
    Ok(v.into_iter().map(|x| x.unwrap_or(f64::NAN)).collect())
}

/// The model along `path`, as CSV. For a material, `path` lists stretches visited in
/// turn, `steps` points on each leg: `stretch,force_over_c,state…,broken`, the force
/// divided by the micromodulus (c = 1 is passed). A state-based law sees a bond of unit
/// length and far volume between two nodes that have only it (the node pass first, the
/// far end's state the node's own). For a fatigue law, each entry of
/// `path` is one cycle's strain range: `cycle,range,life,broken`.
pub fn curve(
    p: &Arc<Plugin>,
    params: &[f64],
    path: &[f64],
    steps: usize,
) -> Result<String, String> {
    let inst = p.create(params)?;
    let mut out = String::new();
    match p.kind {
        Kind::Material => {
            let slots = p.state_slots;
            let mut state = vec![0.0; slots];
            let mut header = String::from("stretch,force_over_c");
            for k in 0..slots {
                let _ = write!(header, ",state{k}");
            }
            let _ = writeln!(out, "{header},broken");
            let mut points = vec![path.first().copied().unwrap_or(0.0)];
            for w in path.windows(2) {
                for i in 1..=steps {
                    points.push(w[0] + (w[1] - w[0]) * i as f64 / steps as f64);
                }
            }
            let mut node = vec![0.0; p.node_slots];
            for s in points {
                let (mut f, mut b) = ([0.0], [0u8]);
                let mut bond = BondInputs {
                    micromodulus: 1.0,
                    horizon: 1.0,
                    stretch: &[s],
                    length: &[1.0],
                    volume: &[1.0],
                    far: &[],
                };
                inst.node(&bond, &state, &mut node)?;
                bond.far = &node;
                inst.forces(&bond, &mut state, &node, &mut f, &mut b)?;
                let _ = write!(out, "{s:.6e},{:.6e}", f[0]);
                for x in &state {
                    let _ = write!(out, ",{x:.6e}");
                }
                let _ = writeln!(out, ",{}", b[0]);
                if b[0] != 0 {
                    break;
                }
            }
        }
        Kind::Fatigue => {
            let _ = writeln!(out, "cycle,range,life,broken");
            let mut life = [1.0];
            for (k, &range) in path.iter().enumerate() {
                let mut b = [0u8];
                inst.cycle(1.0, &[range], &[0.0], &mut life, &mut b)?;
                let _ = writeln!(out, "{},{range:.6e},{:.6e},{}", k + 1, life[0], b[0]);
                if b[0] != 0 {
                    break;
                }
            }
        }
    }
    Ok(out)
}

/// Opens plugin `name` (a name or a path) for the CLI.
pub fn open(name: &str) -> Result<Arc<Plugin>, String> {
    let path = host::find(name, Path::new("."), &[]).map_err(|e| e.to_string())?;
    host::open(&path).map(Arc::new).map_err(|e| e.to_string())
}
