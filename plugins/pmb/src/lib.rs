//! The prototype microelastic brittle bond (Silling & Askari 2004, eqs. 7–11) as a
//! plugin: `f = c s`, breaking for good past the critical stretch s0 (without the
//! compression term α, which needs the neighbours' stretches). It is the yardstick of
//! the plugin path: the same results as the built-in PMB, and its speed beside it.

use peri_plugin::{Bonds, Energy, Family, Material, Param};

/// PMB with a critical stretch.
pub struct Pmb {
    s0: f64,
}

impl Material for Pmb {
    const NAME: &'static str = "pmb";
    const VERSION: &'static str = env!("CARGO_PKG_VERSION");
    const DOC: &'static str = "f = c s, breaks past critical_stretch (the built-in PMB with α = 0)";
    const PARAMS: &'static [Param] = &[Param::optional(
        "critical_stretch",
        "1",
        f64::INFINITY,
        "s0: the bond breaks past this stretch (> 0; ∞ never)",
    )];
    const STATE_SLOTS: usize = 0;

    fn create(p: &[f64]) -> Result<Self, String> {
        if p[0] > 0.0 {
            Ok(Self { s0: p[0] })
        } else {
            Err(format!("critical_stretch must be positive, got {}", p[0]))
        }
    }

    fn forces(&self, b: &mut Bonds<'_>) {
        let c = b.micromodulus;
        for ((f, br), &s) in b.force.iter_mut().zip(b.broken.iter_mut()).zip(b.stretch) {
            *br = (s > self.s0) as u8;
            *f = c * s;
        }
    }

    /// Each end holds half of a bond's energy c s² ξ/2 per unit volume²: W = Σ c s² ξ V/4.
    fn energy(&self, f: &Family<'_>, _: &[f64]) -> Option<Energy> {
        let mut w = 0.0;
        for ((&s, &xi), &v) in f.stretch.iter().zip(f.length).zip(f.volume) {
            w += s * s * xi * v;
        }
        Some(Energy {
            stored: 0.25 * f.micromodulus * w,
            dissipated: 0.0,
        })
    }
}

peri_plugin::export_material!(Pmb);
