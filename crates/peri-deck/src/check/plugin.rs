//! `plugin("NAME", param = value, …)` in a material's `model` or `fatigue`: described by
//! the [`crate::PluginHost`] the caller hands in, its parameters checked by name and
//! unit, then instantiated. Without a host, a deck naming a plugin is refused.

use super::context::*;
use super::Checker;
use crate::diagnostic::Diagnostic;
use crate::eval::{CallArgs, Env, Val, Value};
use crate::plugin_host::{PluginInfo, PluginKind, PluginModel};
use crate::suggest::did_you_mean;
use crate::units::Dim;

/// The dimension of a plugin parameter's unit (`1`, or an expression such as `J/m^2`).
fn unit_dim(unit: &str) -> Option<Dim> {
    if unit.trim() == "1" {
        return Some(Dim::NONE);
    }
    let e = crate::parse::parse_expr(&format!("1 {unit}")).ok()?;
    let mut diags = Vec::new();
    match Env::default().eval(&e, &mut diags).v {
        Value::Num { dim, .. } if diags.is_empty() => Some(dim),
        _ => None,
    }
}

/// What a plugin of kind `k` is called, and an example of one.
fn words(k: PluginKind) -> (&'static str, &'static str) {
    match k {
        PluginKind::Material => (
            "material",
            "`plugin(\"microplastic\", yield_stretch = 0.00164, break_stretch = 0.25)`",
        ),
        PluginKind::Fatigue => ("fatigue", "`plugin(\"fatigue\", A = 1e3, m = 2)`"),
    }
}

/// The kind of model `m` is.
fn plugin_kind(m: &PluginModel) -> PluginKind {
    match m {
        PluginModel::Material(_) => PluginKind::Material,
        PluginModel::Fatigue(_) => PluginKind::Fatigue,
    }
}

impl Checker<'_> {
    /// `plugin("NAME" or "PATH", param = value, …)`: found, opened, checked and made.
    pub(super) fn plugin(&mut self, v: &Val, want: PluginKind) -> Option<PluginModel> {
        let (what, eg) = words(want);
        let Some((call_name, args)) = call(v) else {
            self.diags.push(
                Diagnostic::new(
                    v.span,
                    format!("a {what} plugin is `plugin(\"NAME\", …)`"),
                    "not a plugin",
                )
                .help(format!("write e.g. {eg}")),
            );
            return None;
        };
        let (call_name, args) = (call_name.clone(), args.to_vec());
        let Some((
            None,
            Val {
                v: Value::Str(name),
                span,
            },
        )) = args.first().cloned()
        else {
            self.diags.push(
                Diagnostic::new(
                    call_name.span,
                    "`plugin` needs the plugin's name first, in quotes",
                    "no name",
                )
                .help(format!("write e.g. {eg}")),
            );
            return None;
        };
        let Some(host) = self.host else {
            self.diags.push(
                Diagnostic::new(span, format!("the {what} plugin `{name}` cannot be loaded here"), "a plugin")
                    .help("this program checks decks without loading plugins; `peri check` and `peri run` load them"),
            );
            return None;
        };
        let plugin = match host.describe(&name, self.base_dir) {
            Ok(p) => p,
            Err(e) => {
                self.diags.push(
                    Diagnostic::new(span, e, "this plugin")
                        .help("`peri plugins` lists the plugins found and where it looks"),
                );
                return None;
            }
        };
        if plugin.kind != want {
            self.diags.push(
                Diagnostic::new(
                    span,
                    format!("`{}` is not a {what} plugin", plugin.name),
                    "wrong kind",
                )
                .help(format!("a {what} model goes here, e.g. {eg}")),
            );
            return None;
        }
        let values = self.plugin_values(v, &plugin, &args[1..])?;
        match host.instantiate(&plugin, &values) {
            Ok(m) if plugin_kind(&m) == want => Some(m),
            Ok(_) => {
                self.diags.push(
                    Diagnostic::new(
                        span,
                        format!(
                            "`{}` made a model of another kind than it said",
                            plugin.name
                        ),
                        "this plugin",
                    )
                    .help("the plugin is broken: ask its author"),
                );
                None
            }
            Err(e) => {
                self.diags.push(
                    Diagnostic::new(
                        v.span,
                        format!("the plugin refused its parameters: {e}"),
                        "here",
                    )
                    .help(format!(
                        "`{}` takes {}",
                        plugin.name,
                        listing(&plugin)
                    )),
                );
                None
            }
        }
    }

    /// The values of `plugin`'s parameters from the call's named arguments `args` (the
    /// defaults where none is given), each checked by name and unit; `None` after a
    /// diagnostic.
    fn plugin_values(&mut self, v: &Val, plugin: &PluginInfo, args: &CallArgs) -> Option<Vec<f64>> {
        let mut values: Vec<Option<f64>> = plugin.params.iter().map(|p| p.default).collect();
        let mut ok = true;
        let names: Vec<&str> = plugin.params.iter().map(|p| p.name.as_str()).collect();
        let listing = listing(plugin);
        for (key, val) in args {
            let Some(key) = key else {
                self.diags.push(
                    Diagnostic::new(val.span, "plugin parameters are named", "which parameter?")
                        .help(format!("`{}` takes {listing}", plugin.name)),
                );
                ok = false;
                continue;
            };
            let Some(k) = names.iter().position(|n| *n == key.text) else {
                let d = Diagnostic::new(
                    key.span,
                    format!("`{}` has no parameter `{}`", plugin.name, key.text),
                    "unknown parameter",
                );
                self.diags
                    .push(match did_you_mean(&key.text, names.iter().copied()) {
                        Some(s) => d.help(format!(
                            "did you mean `{s}`? `{}` takes {listing}",
                            plugin.name
                        )),
                        None => d.help(format!("`{}` takes {listing}", plugin.name)),
                    });
                ok = false;
                continue;
            };
            let unit = plugin.params[k].unit.clone();
            let Some(dim) = unit_dim(&unit) else {
                self.diags.push(
                    Diagnostic::new(key.span, format!("the plugin gives `{}` the unit `{unit}`, which peri does not know", key.text), "unknown unit")
                        .help("ask the plugin's author for an SI unit peri reads (`1`, `m`, `Pa`, `J/m^2`, …)"),
                );
                ok = false;
                continue;
            };
            match self.quantity(val, dim, &key.text) {
                Some(x) => values[k] = Some(x),
                None => ok = false,
            }
        }
        let missing: Vec<&str> = plugin
            .params
            .iter()
            .zip(&values)
            .filter(|(_, v)| v.is_none())
            .map(|(p, _)| p.name.as_str())
            .collect();
        if !missing.is_empty() {
            self.diags.push(
                Diagnostic::new(
                    v.span,
                    format!("`{}` needs {}", plugin.name, missing.join(", ")),
                    "missing parameters",
                )
                .help(format!("`{}` takes {listing}", plugin.name)),
            );
            return None;
        }
        if !ok {
            return None;
        }
        Some(values.into_iter().map(|v| v.unwrap_or(f64::NAN)).collect())
    }
}

/// What `plugin` takes, for messages: each parameter with its unit and default.
fn listing(plugin: &PluginInfo) -> String {
    plugin
        .params
        .iter()
        .map(|p| match p.default {
            Some(d) => format!("{} [{}] = {d}", p.name, p.unit),
            None => format!("{} [{}] (required)", p.name, p.unit),
        })
        .collect::<Vec<_>>()
        .join(", ")
}
