//! The linear peridynamic solid (LPS, Silling et al. 2007), ordinary state-based, as a
//! plugin on ABI v2: the yardstick of state-based plugins, giving what peri's built-in
//! `model = lps` gives (without its compression term α), and its speed beside it.
//!
//! Per node, over its live bonds (ω the influence function, ξ = |ξ|, e = |y| − ξ = s ξ,
//! V = β V_j the far volume): the weighted volume `m = Σ ω ξ² V`, found once, on the
//! first node pass (so a broken bond leaves it as it was, as in the built-in LPS,
//! LAMMPS and Peridigm), and the dilatation `θ = (3/m) Σ ω ξ e V`, every step. The
//! bond's force density is the pair `t_ij + t_ji` with
//! `t_ij = ω ((3K − 5μ) θ_i/m_i ξ + 15μ/m_i e)`, and the node's energy density
//! `W = K θ²/2 + (15μ/2m) Σ ω (e − θξ/3)² V` with θ found from the family as it is.
//!
//! Node state: `[m, θ, a, b]` with the bond force's factors `a = (3K − 5μ) θ/m` and
//! `b = 15μ/m` (so that a bond costs no division): `t_ij = ω (a_i ξ + b_i e)`. No bond
//! state.

use peri_plugin::{Bonds, Energy, Family, Material, Param};

/// LPS with bulk and shear moduli, an influence function and a critical stretch.
pub struct Lps {
    /// Bulk modulus K [Pa].
    k: f64,
    /// Shear modulus μ [Pa].
    mu: f64,
    /// ω = δ/ξ (true) or 1 (false).
    inverse: bool,
    /// Critical stretch s0.
    s0: f64,
}

impl Lps {
    /// ω of a bond of length `xi` [m] in a horizon `delta` [m].
    #[inline(always)]
    fn omega(&self, xi: f64, delta: f64) -> f64 {
        if self.inverse {
            delta / xi
        } else {
            1.0
        }
    }

    /// `Σ ω ξ² V` (with `squares`) or `Σ ω ξ e V` over the family, one loop for each
    /// influence function so that it vectorises.
    #[inline(always)]
    fn weighed(&self, f: &Family<'_>, squares: bool) -> f64 {
        let term = |(&xi, &s): (&f64, &f64)| if squares { xi * xi } else { xi * (s * xi) };
        let bonds = f.length.iter().zip(f.stretch);
        match self.inverse {
            true => (bonds.zip(f.volume))
                .map(|(b, &v)| f.horizon / b.0 * term(b) * v)
                .sum(),
            false => (bonds.zip(f.volume)).map(|(b, &v)| term(b) * v).sum(),
        }
    }
}

impl Material for Lps {
    const NAME: &'static str = "lps";
    const VERSION: &'static str = env!("CARGO_PKG_VERSION");
    const DOC: &'static str =
        "the linear peridynamic solid (state-based): bulk and shear moduli, ω = 1 or δ/|ξ|, breaks past critical_stretch";
    const PARAMS: &'static [Param] = &[
        Param::required("bulk_modulus", "Pa", "K: the bulk modulus (> 0)"),
        Param::required("shear_modulus", "Pa", "μ: the shear modulus (> 0)"),
        Param::optional(
            "influence",
            "1",
            0.0,
            "the influence function: 0 for ω = 1, 1 for ω = δ/|ξ|",
        ),
        Param::optional(
            "critical_stretch",
            "1",
            f64::INFINITY,
            "s0: a bond breaks past this stretch (> 0; ∞ never)",
        ),
    ];
    const STATE_SLOTS: usize = 0;
    const NODE_SLOTS: usize = 4;

    fn create(p: &[f64]) -> Result<Self, String> {
        let (k, mu, influence, s0) = (p[0], p[1], p[2], p[3]);
        if !(k > 0.0 && k.is_finite() && mu > 0.0 && mu.is_finite()) {
            return Err(format!(
                "bulk_modulus and shear_modulus must be positive and finite, got {k} and {mu}"
            ));
        }
        if influence != 0.0 && influence != 1.0 {
            return Err(format!(
                "influence must be 0 (ω = 1) or 1 (ω = δ/|ξ|), got {influence}"
            ));
        }
        if s0.is_nan() || s0 <= 0.0 {
            return Err(format!("critical_stretch must be positive, got {s0}"));
        }
        Ok(Self {
            k,
            mu,
            inverse: influence == 1.0,
            s0,
        })
    }

    fn node(&self, f: &Family<'_>, node: &mut [f64]) {
        if node[0] == 0.0 {
            node[0] = self.weighed(f, true);
        }
        let m = node[0];
        if m > 0.0 {
            let theta = 3.0 * self.weighed(f, false) / m;
            node[1] = theta;
            node[2] = (3.0 * self.k - 5.0 * self.mu) * theta / m;
            node[3] = 15.0 * self.mu / m;
        }
    }

    fn forces(&self, b: &mut Bonds<'_>) {
        let (ai, bi) = (b.node[2], b.node[3]);
        let bonds = (b.length.iter().zip(b.stretch))
            .zip(b.far.chunks_exact(4))
            .zip(b.force.iter_mut().zip(b.broken.iter_mut()));
        for (((&xi, &s), far), (f, broken)) in bonds {
            let w = self.omega(xi, b.horizon);
            *f = w * ((ai + far[2]) * xi + (bi + far[3]) * (s * xi));
            *broken = (s > self.s0) as u8;
        }
    }

    /// W from the family as it is (θ found anew from its live bonds, m as kept), so that
    /// a bond leaving the family takes its share of both terms.
    fn energy(&self, f: &Family<'_>, node: &[f64]) -> Option<Energy> {
        let m = node[0];
        if m <= 0.0 {
            return Some(Energy::default());
        }
        // Σ ω e² V, Σ ω ξ e V, Σ ω ξ² V.
        let mut sums = [0.0; 3];
        for ((&xi, &s), &v) in f.length.iter().zip(f.stretch).zip(f.volume) {
            let (w, e) = (self.omega(xi, f.horizon) * v, s * xi);
            sums[0] += w * e * e;
            sums[1] += w * xi * e;
            sums[2] += w * xi * xi;
        }
        let theta = 3.0 * sums[1] / m;
        let dev = sums[0] - 2.0 * theta / 3.0 * sums[1] + theta * theta / 9.0 * sums[2];
        Some(Energy {
            stored: 0.5 * self.k * theta * theta + 7.5 * self.mu / m * dev,
            dissipated: 0.0,
        })
    }
}

peri_plugin::export_material!(Lps);
