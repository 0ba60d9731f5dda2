//! The per-pair bond properties: what each pair of bond classes gets from the materials
//! and interfaces of the scenario ([`crate::input::material`]).
//!
//! Properties belong to a *pair* of bond classes: a class is a (material, horizon, lattice)
//! combination, i.e. what one body brings. Pairs of one class take its material; a pair
//! of two classes takes the [`Interface`] between their materials where one is given, and
//! otherwise the handbook default: the harmonic mean of the micromoduli,
//! `c_AB = 2/(1/c_A + 1/c_B)`, the smaller fracture energy `G_AB = min(G_A, G_B)` (the
//! weaker of the two governs, which makes a bimaterial interface no stronger than its
//! weaker side), and the smaller compression factor. The horizon of a cross pair is the
//! smaller of the two.
//!
//! A pair of two LPS classes has LPS bonds ([`PairProperties::lps`]): their forces come
//! from both ends' states, and the micromodulus is only what the stable time step and the
//! contact stiffness read, that of the PMB solid with the same P-wave modulus,
//! K_eq = (K + 4μ/3)/1.8. A pair of an LPS and a PMB class is a PMB bond with the harmonic
//! mean of the two micromoduli. For the fracture energy an LPS class counts with the
//! micromodulus that gives its G = s00² δ (A μ + B (K − 5μ/3)) by PMB's G = π c s00² δ⁵/10
//! ([`crate::input::Lps::fracture_factors`]), so the rules above carry over.

use std::f64::consts::PI;

use crate::input::bond_law::{BondLaw, FatigueLaw, Law};
use crate::input::{Failure, Interface, PmbMaterial, Stiffness};

/// What one body brings to the bonds it takes part in.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct BondClass {
    pub material: usize,
    /// Horizon δ [m].
    pub horizon: f64,
    /// Lattice calibration κ (1 for explicit node lists).
    pub kappa: f64,
    /// In a no-fail zone: its bonds never break.
    pub no_fail: bool,
}

/// Bond properties of one pair of classes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PairProperties {
    /// Micromodulus c [N/m⁶].
    pub micromodulus: f64,
    /// Critical stretch s00 (∞ when unbreakable).
    pub critical_stretch: f64,
    /// Compression factor α.
    pub compression: f64,
    /// Horizon δ [m] of bonds of this pair.
    pub horizon: f64,
    /// The bond law: 0 for PMB, k for entry k − 1 of [`PairLaws::bond`].
    pub law: u8,
    /// The fatigue law: 0 for none, k for entry k − 1 of [`PairLaws::fatigue`].
    pub fatigue: u8,
    /// Both classes are LPS: the bond's force comes from the two ends' states.
    pub lps: bool,
}

/// The distinct laws the pairs refer to.
#[derive(Debug, Clone, Default)]
pub struct PairLaws {
    /// Bond laws other than PMB.
    pub bond: Vec<Law<dyn BondLaw>>,
    /// Fatigue laws with the cycles each impact stands for.
    pub fatigue: Vec<(Law<dyn FatigueLaw>, f64)>,
}

impl PairLaws {
    /// Per material: its bond-law and fatigue numbers as in [`PairProperties`], with the
    /// distinct laws collected.
    fn collect(materials: &[PmbMaterial]) -> (Self, Vec<(u8, u8)>) {
        let mut laws = PairLaws::default();
        let numbers = materials
            .iter()
            .map(|m| {
                let b = m
                    .law
                    .as_ref()
                    .map_or(0, |l| match laws.bond.iter().position(|x| x == l) {
                        Some(k) => k + 1,
                        None => {
                            laws.bond.push(l.clone());
                            laws.bond.len()
                        }
                    });
                let f = m.fatigue.as_ref().map_or(0, |f| {
                    match laws
                        .fatigue
                        .iter()
                        .position(|x| x.0 == f.law && x.1 == f.cycles_per_impact)
                    {
                        Some(k) => k + 1,
                        None => {
                            laws.fatigue.push((f.law.clone(), f.cycles_per_impact));
                            laws.fatigue.len()
                        }
                    }
                });
                (b as u8, f as u8)
            })
            .collect();
        (laws, numbers)
    }
}

/// Properties of a class alone: calibrated c, the continuum c that relates its critical
/// stretch and fracture energy, and G [J/m²].
fn class_props(m: &PmbMaterial, cl: &BondClass) -> (f64, f64, f64) {
    let d4 = cl.horizon.powi(4);
    let (c, c_cont) = match (m.stiffness, m.lps) {
        (Stiffness::BulkModulus(k), None) => {
            let c0 = 18.0 * k / (PI * d4);
            (cl.kappa * c0, c0)
        }
        (Stiffness::BulkModulus(k), Some(l)) => {
            let k_eq = (k + 4.0 * l.shear_modulus / 3.0) / 1.8;
            let c_fracture = 10.0 * l.energy_per_stretch2(k, cl.horizon) / (PI * d4 * cl.horizon);
            (cl.kappa * 18.0 * k_eq / (PI * d4), c_fracture)
        }
        (Stiffness::Micromodulus(c), _) => (c, c),
    };
    let g = match m.failure {
        Failure::Unbreakable => f64::INFINITY,
        Failure::FractureEnergy(g) => g,
        Failure::CriticalStretch(s) => energy_from_stretch(s, c_cont, cl.horizon),
    };
    (c, c_cont, g)
}

/// G = π c s00² δ⁵ / 10 (continuum c), the inverse of [`stretch_from_energy`].
fn energy_from_stretch(s: f64, c_cont: f64, delta: f64) -> f64 {
    PI * c_cont * s * s * delta.powi(5) / 10.0
}

/// s00 = sqrt(10 G/(π c δ⁵)) with the continuum c; equal to sqrt(5G/(9kδ)).
fn stretch_from_energy(g: f64, c_cont: f64, delta: f64) -> f64 {
    (10.0 * g / (PI * c_cont * delta.powi(5))).sqrt()
}

/// The upper-triangular table of pair properties, indexed by [`pair_index`], and the
/// laws they use. A pair of two materials with different bond (or fatigue) laws is PMB
/// (without fatigue), with the interface's or the default properties.
pub(crate) fn pair_table(
    classes: &[BondClass],
    materials: &[PmbMaterial],
    interfaces: &[Interface],
) -> (Vec<PairProperties>, PairLaws) {
    let (laws, numbers) = PairLaws::collect(materials);
    let mut out = Vec::with_capacity(classes.len() * (classes.len() + 1) / 2);
    for (ia, a) in classes.iter().enumerate() {
        for b in &classes[ia..] {
            let (ma, mb) = (&materials[a.material], &materials[b.material]);
            let (ca, cca, ga) = class_props(ma, a);
            let (cb, ccb, gb) = class_props(mb, b);
            let horizon = a.horizon.min(b.horizon);
            let same = a.material == b.material && a.horizon == b.horizon;
            let iface = interfaces.iter().rev().find(|i| {
                (i.a, i.b) == (a.material, b.material) || (i.b, i.a) == (a.material, b.material)
            });
            let harmonic = |x: f64, y: f64| 2.0 / (1.0 / x + 1.0 / y);
            let c_cont = harmonic(cca, ccb);
            let mut c = if same { ca } else { harmonic(ca, cb) };
            let mut g = ga.min(gb);
            let mut alpha = ma.compression.min(mb.compression);
            let mut s00 = None;
            if let Some(i) = iface.filter(|_| a.material != b.material) {
                if let Some(ci) = i.micromodulus {
                    c = ci;
                }
                match i.failure {
                    Some(Failure::CriticalStretch(s)) => s00 = Some(s),
                    Some(Failure::FractureEnergy(gi)) => g = gi,
                    Some(Failure::Unbreakable) => g = f64::INFINITY,
                    None => {}
                }
                if let Some(al) = i.compression {
                    alpha = al;
                }
            }
            let critical_stretch = match (s00, same, ma.failure) {
                (Some(s), _, _) => s,
                // A material's own stretch is kept exactly, not round-tripped through G.
                (None, true, Failure::CriticalStretch(s)) => s,
                _ if g.is_infinite() => f64::INFINITY,
                _ => stretch_from_energy(g, c_cont, horizon),
            };
            let (na, nb) = (numbers[a.material], numbers[b.material]);
            let no_fail = a.no_fail || b.no_fail;
            out.push(PairProperties {
                micromodulus: c,
                critical_stretch: if no_fail {
                    f64::INFINITY
                } else {
                    critical_stretch
                },
                compression: alpha,
                horizon,
                law: if na.0 == nb.0 { na.0 } else { 0 },
                fatigue: if na.1 == nb.1 && !no_fail { na.1 } else { 0 },
                lps: ma.lps.is_some() && mb.lps.is_some(),
            });
        }
    }
    (out, laws)
}

/// Index of the unordered pair (a, b) of `n` classes in the upper-triangular table.
#[inline]
pub(crate) fn pair_index(a: usize, b: usize, n: usize) -> usize {
    let (a, b) = if a <= b { (a, b) } else { (b, a) };
    a * n - a * (a + 1) / 2 + b
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fracture_energy_gives_the_seed_critical_stretch() {
        // s00 = sqrt(5G/(9kδ)): glass, k = 14.9 GPa, δ = 1.5 mm, G = 10 J/m².
        let m = PmbMaterial::new("glass", 2200.0, 14.9e9, Failure::FractureEnergy(10.0));
        let cl = BondClass {
            material: 0,
            horizon: 1.5e-3,
            kappa: 1.11,
            no_fail: false,
        };
        let p = pair_table(&[cl], &[m], &[]).0[0];
        let expect = (5.0 * 10.0 / (9.0 * 14.9e9 * 1.5e-3f64)).sqrt();
        assert!((p.critical_stretch / expect - 1.0).abs() < 1e-12);
        assert!(
            (p.micromodulus / (1.11 * 18.0 * 14.9e9 / (PI * 1.5e-3f64.powi(4))) - 1.0).abs()
                < 1e-12
        );
    }

    #[test]
    fn pair_index_enumerates_the_upper_triangle() {
        let n = 4;
        let mut seen = vec![];
        for a in 0..n {
            for b in a..n {
                seen.push(pair_index(a, b, n));
                assert_eq!(pair_index(a, b, n), pair_index(b, a, n));
            }
        }
        assert_eq!(seen, (0..n * (n + 1) / 2).collect::<Vec<_>>());
    }
}
