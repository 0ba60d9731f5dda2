//! Cyclic bond fatigue after Silling & Askari, "Peridynamic model for fatigue cracking"
//! (2014): every bond has a remaining life λ (1 when new) that each load cycle lowers by
//!
//! `dλ/dN = −A (ε − ε∞)^m` for a cyclic strain range ε = s_max − s_min above the
//! endurance threshold ε∞ (nothing below it),
//!
//! and the bond breaks when λ ≤ 0 (to within 1e-12, the round-off of adding up cycles). One simulated cycle may stand for N real ones; the
//! life then drops by N·A(ε − ε∞)^m at once. (The 2014 model's phase II, with its
//! separate constants near a crack tip, is not modelled: one phase, as for crack
//! nucleation; ε∞ = 0 by default.)

use peri_plugin::{Cycle, Fatigue, Param};

/// Life below this counts as spent.
const LIFE_EPSILON: f64 = 1e-12;

/// The fatigue law with its constants.
pub struct BondFatigue {
    a: f64,
    m: f64,
    threshold: f64,
}

impl Fatigue for BondFatigue {
    const NAME: &'static str = "fatigue";
    const VERSION: &'static str = env!("CARGO_PKG_VERSION");
    const DOC: &'static str = "remaining life per bond, dλ/dN = −A (ε − ε∞)^m; breaks at λ ≤ 0";
    const PARAMS: &'static [Param] = &[
        Param::required("A", "1", "life lost per cycle at unit strain range (> 0)"),
        Param::required("m", "1", "exponent of the strain range (> 0)"),
        Param::optional(
            "threshold",
            "1",
            0.0,
            "ε∞: strain ranges up to this do no harm (≥ 0)",
        ),
    ];

    fn create(p: &[f64]) -> Result<Self, String> {
        let (a, m, t) = (p[0], p[1], p[2]);
        if !(a > 0.0 && a.is_finite()) {
            return Err(format!("A must be positive, got {a}"));
        }
        if !(m > 0.0 && m.is_finite()) {
            return Err(format!("m must be positive, got {m}"));
        }
        if !(t >= 0.0 && t.is_finite()) {
            return Err(format!("threshold must be ≥ 0, got {t}"));
        }
        Ok(Self { a, m, threshold: t })
    }

    fn cycle(&self, b: &mut Cycle<'_>) {
        for k in 0..b.life.len() {
            let range = b.stretch_max[k] - b.stretch_min[k];
            if range > self.threshold {
                b.life[k] -= b.cycles * self.a * (range - self.threshold).powf(self.m);
            }
            // (A life within round-off of zero is spent: N cycles of 1/N each add up
            // to 1 − 1e-16, not 1.)
            b.broken[k] = (b.life[k] <= LIFE_EPSILON) as u8;
        }
    }
}

peri_plugin::export_fatigue!(BondFatigue);
