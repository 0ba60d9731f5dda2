//! `material NAME { … }`: density, stiffness (bulk modulus or micromodulus), failure
//! (critical stretch, fracture energy or unbreakable), compression factor, and the bond
//! law and fatigue models (built-in PMB, built-in LPS with its two moduli and influence
//! function, or plugins).

use peri_core::{BondLaw, Failure, FatigueLaw, Influence, Law, Lps, PmbMaterial, Stiffness};

use super::context::*;
use super::Checker;
use crate::ast::Block;
use crate::diagnostic::Diagnostic;
use crate::eval::Val;
use crate::plugin_host::{PluginKind, PluginModel};
use crate::units::Dim;

impl Checker<'_> {
    pub(super) fn material(&mut self, b: &Block) {
        let taken = self.materials.iter().map(|(n, _)| n.clone()).collect();
        let Some(name) = self.unique_name(b, taken) else {
            return;
        };
        let mut f = self.fields(b, false);
        let (law, fatigue, cycles, lps) = self.laws(&mut f);
        let density = match f.take("density") {
            Some(v) => self.positive(&v, Dim::DENSITY, "density"),
            None => {
                self.missing(b, "density", "e.g. `density = 2200 kg/m^3`");
                None
            }
        };
        let (stiffness, lps) = if lps {
            match self.lps_moduli(&mut f, b) {
                Some((k, l)) => (Some(Stiffness::BulkModulus(k)), Some(Some(l))),
                None => (None, Some(None)),
            }
        } else {
            (self.stiffness(&mut f, b), None)
        };
        let (failure, compression) = if law.is_some() {
            // A plugin breaks its bonds by its own law.
            for key in [
                "critical_stretch",
                "fracture_energy",
                "unbreakable",
                "compression",
            ] {
                if let Some(v) = f.take(key) {
                    self.diags.push(
                        Diagnostic::new(v.span, format!("`{key}` is for PMB materials"), "not for a plugin model")
                            .help("a plugin model breaks its bonds by its own parameters: give them inside `plugin(…)`"),
                    );
                }
            }
            (Some(Failure::Unbreakable), Some(0.0))
        } else {
            let failure = self.failure(&mut f, b, true);
            let compression = match f.take("compression") {
                Some(a) => self.non_negative(&a, "compression"),
                None => Some(0.0),
            };
            (failure, compression)
        };
        self.finish(
            f,
            &[
                "model",
                "density",
                "bulk_modulus",
                "micromodulus",
                "youngs_modulus",
                "poisson_ratio",
                "shear_modulus",
                "influence",
                "critical_stretch",
                "fracture_energy",
                "unbreakable",
                "compression",
                "fatigue",
                "cycles_per_impact",
            ],
        );
        let m = match (density, stiffness, failure, compression, cycles) {
            (Some(density), Some(stiffness), Some(failure), Some(compression), Some(cycles)) => {
                let law = match law {
                    Some(Some(l)) => Some(l),
                    Some(None) => return self.materials.push((name, None)),
                    None => None,
                };
                let fatigue = match fatigue {
                    Some(Some(l)) => Some(peri_core::Fatigue {
                        law: l,
                        cycles_per_impact: cycles,
                    }),
                    Some(None) => return self.materials.push((name, None)),
                    None => None,
                };
                let lps = match lps {
                    Some(Some(l)) => Some(l),
                    Some(None) => return self.materials.push((name, None)),
                    None => None,
                };
                Some(PmbMaterial {
                    name: name.text.clone(),
                    density,
                    stiffness,
                    failure,
                    compression,
                    law,
                    fatigue,
                    lps,
                })
            }
            _ => None,
        };
        self.materials.push((name, m));
    }

    pub(super) fn failure(
        &mut self,
        f: &mut Fields<'_>,
        b: &Block,
        required: bool,
    ) -> Option<Failure> {
        let s = f.take("critical_stretch");
        let g = f.take("fracture_energy");
        let u = if required {
            f.take("unbreakable")
        } else {
            None
        };
        let given: Vec<&Val> = [&s, &g, &u].into_iter().flatten().collect();
        if given.len() > 1 {
            self.diags.push(
                Diagnostic::new(
                    given[1].span,
                    "give one of `critical_stretch`, `fracture_energy`, `unbreakable`",
                    "second failure law",
                )
                .also(given[0].span, "first failure law")
                .help(
                    "the critical stretch follows from the fracture energy: s00 = sqrt(5G/(9kδ))",
                ),
            );
            return None;
        }
        if let Some(s) = s {
            return self
                .positive(&s, Dim::NONE, "critical_stretch")
                .map(Failure::CriticalStretch);
        }
        if let Some(g) = g {
            return self
                .positive(&g, Dim::ENERGY_PER_AREA, "fracture_energy")
                .map(Failure::FractureEnergy);
        }
        if let Some(u) = u {
            return match word(&u).as_deref() {
                Some("true") => Some(Failure::Unbreakable),
                _ => {
                    self.diags.push(
                        Diagnostic::new(u.span, "`unbreakable` takes `true`", "not `true`").help(
                            "leave it out and give `critical_stretch` or `fracture_energy` instead",
                        ),
                    );
                    None
                }
            };
        }
        if required {
            self.missing(b, "critical_stretch", "e.g. `critical_stretch = 5e-4`, `fracture_energy = 10 J/m^2` or `unbreakable = true`");
        }
        None
    }

    /// `youngs_modulus` with `poisson_ratio`, as an engineer states an elastic solid: the
    /// bulk modulus K = E/(3(1 − 2ν)). Bond-based PMB has ν = 1/4 in 3-D whatever its
    /// stiffness, so any other ν is refused with the reason.
    fn youngs(&mut self, e: &Val, nu: Option<Val>, b: &Block) -> Option<Stiffness> {
        let Some(nu) = nu else {
            self.missing(
                b,
                "poisson_ratio",
                "`youngs_modulus` goes with `poisson_ratio = 0.25` (a PMB material's ν is 1/4)",
            );
            return None;
        };
        let (e_si, nu_si) = (
            self.positive(e, Dim::PRESSURE, "youngs_modulus"),
            self.quantity(&nu, Dim::NONE, "poisson_ratio"),
        );
        let (e_si, nu_si) = (e_si?, nu_si?);
        if (nu_si - 0.25).abs() > 1e-9 {
            self.diags.push(
                Diagnostic::new(nu.span, format!("a PMB material cannot have Poisson's ratio {nu_si}"), "not 1/4")
                    .help("bond-based peridynamics (PMB) fixes Poisson's ratio at 1/4 in 3-D: give `poisson_ratio = 0.25` (then K = E/1.5), or the bulk modulus you want to match (`bulk_modulus = …`); other ratios need the state-based `model = lps`"),
            );
            return None;
        }
        Some(Stiffness::BulkModulus(e_si / (3.0 * (1.0 - 2.0 * nu_si))))
    }

    /// An LPS material's bulk modulus [Pa] and its [`Lps`]: two of `bulk_modulus`,
    /// `shear_modulus`, `youngs_modulus`, `poisson_ratio` (not E with μ, which leaves ν
    /// ill-conditioned near 1/2: give ν), and `influence = unit | inverse`.
    fn lps_moduli(&mut self, f: &mut Fields<'_>, b: &Block) -> Option<(f64, Lps)> {
        let influence = match f.take("influence") {
            None => Some(Influence::Unit),
            Some(v) => match word(&v).as_deref() {
                Some("unit") => Some(Influence::Unit),
                Some("inverse") => Some(Influence::Inverse),
                _ => {
                    self.diags.push(
                        Diagnostic::new(v.span, "unknown influence function", "not `unit` or `inverse`")
                            .help("`influence = unit` weighs every bond alike (ω = 1), `influence = inverse` by δ/|ξ| (as LAMMPS' peri/lps)"),
                    );
                    None
                }
            },
        };
        let k = f.take("bulk_modulus");
        let mu = f.take("shear_modulus");
        let e = f.take("youngs_modulus");
        let nu = f.take("poisson_ratio");
        if let Some(c) = f.take("micromodulus") {
            self.diags.push(
                Diagnostic::new(c.span, "an LPS material has no micromodulus", "bond-based only")
                    .help("give `bulk_modulus` with `shear_modulus` or `poisson_ratio` (or `youngs_modulus` with `poisson_ratio`)"),
            );
            return None;
        }
        let given: Vec<&Val> = [&k, &mu, &e, &nu].into_iter().flatten().collect();
        let eg = "e.g. `bulk_modulus = 13.9 GPa  poisson_ratio = 0.2`, `bulk_modulus = …  shear_modulus = …` or `youngs_modulus = …  poisson_ratio = …`";
        if given.len() < 2 {
            let missing = if k.is_some() || e.is_some() {
                "poisson_ratio"
            } else {
                "bulk_modulus"
            };
            self.missing(
                b,
                missing,
                &format!("an LPS material needs two elastic constants, {eg}"),
            );
            return None;
        }
        if given.len() > 2 || (e.is_some() && mu.is_some()) {
            self.diags.push(
                Diagnostic::new(
                    given[given.len() - 1].span,
                    "give two elastic constants of an LPS material",
                    "one too many, or E with μ",
                )
                .also(given[0].span, "first")
                .help(eg),
            );
            return None;
        }
        let k = k.and_then(|v| self.positive(&v, Dim::PRESSURE, "bulk_modulus"));
        let mu_v = mu.and_then(|v| self.positive(&v, Dim::PRESSURE, "shear_modulus"));
        let e = e.and_then(|v| self.positive(&v, Dim::PRESSURE, "youngs_modulus"));
        let nu_v = match nu {
            Some(v) => {
                let x = self.quantity(&v, Dim::NONE, "poisson_ratio")?;
                if !(x > -1.0 && x < 0.5) {
                    self.diags.push(
                        Diagnostic::new(v.span, format!("Poisson's ratio {x} is not that of a stable solid"), "not in (−1, 1/2)")
                            .help("an isotropic solid has −1 < ν < 1/2; concrete is about 0.2, steel 0.3, rubber close to (but below) 0.5"),
                    );
                    return None;
                }
                Some(x)
            }
            None => None,
        };
        let (k, mu) = match (k, mu_v, e, nu_v) {
            (Some(k), Some(mu), None, None) => (k, mu),
            (Some(k), None, None, Some(nu)) => (k, 3.0 * k * (1.0 - 2.0 * nu) / (2.0 * (1.0 + nu))),
            (None, None, Some(e), Some(nu)) => {
                (e / (3.0 * (1.0 - 2.0 * nu)), e / (2.0 * (1.0 + nu)))
            }
            (None, Some(mu), None, Some(nu)) => {
                (2.0 * mu * (1.0 + nu) / (3.0 * (1.0 - 2.0 * nu)), mu)
            }
            // A value refused above (reported).
            _ => return None,
        };
        Some((
            k,
            Lps {
                shear_modulus: mu,
                influence: influence?,
            },
        ))
    }

    /// `bulk_modulus`, `micromodulus`, or `youngs_modulus` with `poisson_ratio` (one of
    /// them).
    fn stiffness(&mut self, f: &mut Fields<'_>, b: &Block) -> Option<Stiffness> {
        let (e, nu) = (f.take("youngs_modulus"), f.take("poisson_ratio"));
        if let (None, Some(nu)) = (&e, &nu) {
            self.diags.push(
                Diagnostic::new(
                    nu.span,
                    "`poisson_ratio` goes with `youngs_modulus`",
                    "alone",
                )
                .help(
                    "give `youngs_modulus = …` beside it, or drop it and give `bulk_modulus = …`",
                ),
            );
        }
        match (f.take("bulk_modulus"), f.take("micromodulus"), e) {
            (None, None, Some(e)) => self.youngs(&e, nu, b),
            (k, c, Some(e)) if k.is_some() || c.is_some() => {
                let other = k.or(c).expect("one of them");
                self.diags.push(
                    Diagnostic::new(e.span, "give one stiffness: `youngs_modulus` (with `poisson_ratio`), `bulk_modulus` or `micromodulus`", "second stiffness")
                        .also(other.span, "first stiffness")
                        .help("for PMB, K = E/(3(1 − 2ν)) = E/1.5 at its ν = 1/4"),
                );
                None
            }
            (Some(k), None, _) => self
                .positive(&k, Dim::PRESSURE, "bulk_modulus")
                .map(Stiffness::BulkModulus),
            (None, Some(c), _) => self
                .positive(&c, Dim::MICROMODULUS, "micromodulus")
                .map(Stiffness::Micromodulus),
            (Some(k), Some(c), _) => {
                self.diags.push(
                    Diagnostic::new(
                        c.span,
                        "give `bulk_modulus` or `micromodulus`, not both",
                        "second stiffness",
                    )
                    .also(k.span, "first stiffness")
                    .help("the micromodulus follows from the bulk modulus: c = 18k/(πδ⁴)"),
                );
                None
            }
            (None, None, _) => {
                self.missing(
                    b,
                    "bulk_modulus",
                    "e.g. `bulk_modulus = 14.9 GPa` (or `micromodulus = … N/m^6`, or `youngs_modulus = 22.35 GPa  poisson_ratio = 0.25`)",
                );
                None
            }
        }
    }

    /// `model` (PMB, LPS or a plugin), `fatigue` and `cycles_per_impact`: `None` is PMB
    /// or LPS (or no fatigue), `Some(None)` a plugin that failed (reported); the cycles
    /// are `None` after an error; last, whether the model is LPS.
    #[allow(clippy::type_complexity)]
    fn laws(
        &mut self,
        f: &mut Fields<'_>,
    ) -> (
        Option<Option<Law<dyn BondLaw>>>,
        Option<Option<Law<dyn FatigueLaw>>>,
        Option<f64>,
        bool,
    ) {
        let mut lps = false;
        // `None`: PMB; `Some(None)`: a plugin that failed (reported).
        let mut law: Option<Option<Law<dyn BondLaw>>> = None;
        if let Some(m) = f.take("model") {
            match call(&m) {
            Some((n, _)) if n.text == "plugin" => {
                law = Some(match self.plugin(&m, PluginKind::Material) {
                    Some(PluginModel::Material(l)) => Some(l),
                    _ => None,
                });
            }
            _ if word(&m).as_deref() == Some("pmb") => {}
            _ if word(&m).as_deref() == Some("lps") => lps = true,
            _ => self.diags.push(
                Diagnostic::new(m.span, "unknown material model", "not `pmb`, `lps` or a plugin")
                    .help("write `model = pmb` (bond-based, built in), `model = lps` (state-based, built in) or `model = plugin(\"microplastic\", yield_stretch = 0.00164, break_stretch = 0.25)`; `peri plugins` lists the plugins found"),
            ),
        }
        }
        let fatigue = match f.take("fatigue") {
            Some(v) => match self.plugin(&v, PluginKind::Fatigue) {
                Some(PluginModel::Fatigue(l)) => Some(Some(l)),
                _ => Some(None),
            },
            None => None,
        };
        let cycles = match f.take("cycles_per_impact") {
            Some(v) if fatigue.is_some() => self.positive(&v, Dim::NONE, "cycles_per_impact"),
            Some(v) => {
                self.diags.push(
                    Diagnostic::new(
                        v.span,
                        "`cycles_per_impact` needs a `fatigue` model",
                        "no fatigue here",
                    )
                    .help("add `fatigue = plugin(\"fatigue\", A = …, m = …)` or drop this key"),
                );
                None
            }
            None => Some(1.0),
        };
        (law, fatigue, cycles, lps)
    }
}
