//! Materials and interfaces as the scenario gives them.
//!
//! The prototype microelastic brittle (PMB) bond of Silling & Askari (2004, eqs. 7–14):
//! force density `f = μ c s (ξ+η)/|ξ+η|`, micromodulus `c = 18k/(πδ⁴)` (times the lattice
//! calibration κ of [`crate::model::bonds::partial_volume`]), critical stretch
//! `s00 = sqrt(5G/(9kδ))` from the fracture energy G, and a compression-dependent critical
//! stretch `s0_i = s00 − α·s_min,i`. How these become the properties of each pair of bond
//! classes is [`crate::model::pairs`].
//!
//! A material may instead be the ordinary state-based linear peridynamic solid (LPS,
//! Silling et al. 2007), with its own bulk and shear moduli ([`Lps`]); its bonds fail by the
//! same critical stretch and α rule.

use crate::error::{finite, positive, CoreError, Result};
use crate::input::bond_law::{BondLaw, Fatigue, Law};

/// How a bond fails.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Failure {
    /// Never breaks.
    Unbreakable,
    /// Critical stretch s00 (dimensionless), > 0.
    CriticalStretch(f64),
    /// Fracture energy G [J/m²], > 0; s00 = sqrt(5G/(9kδ)).
    FractureEnergy(f64),
}

/// Where the micromodulus comes from.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Stiffness {
    /// Bulk modulus k [Pa], > 0: c = κ·18k/(πδ⁴) with κ the lattice calibration.
    BulkModulus(f64),
    /// Micromodulus c [N/m⁶], > 0, used as given.
    Micromodulus(f64),
}

/// The influence function ω(|ξ|) of a state-based material: how much a bond weighs in
/// the node's weighted volume and dilatation.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Influence {
    /// ω = 1.
    Unit,
    /// ω = δ/|ξ| (LAMMPS' `peri/lps` uses 1/|ξ|, which gives the same forces: ω enters as
    /// ω/m only).
    Inverse,
}

/// The linear peridynamic solid (LPS): force state
/// `t = (3K θ/m) ω |ξ| + (15μ/m) ω e^d`, with weighted volume `m = Σ ω |ξ|² β V_j`,
/// dilatation `θ = (3/m) Σ ω |ξ| e β V_j`, extension `e = |ξ+η| − |ξ|` and its deviatoric
/// part `e^d = e − θ|ξ|/3`. The bulk modulus K is the material's
/// [`Stiffness::BulkModulus`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Lps {
    /// Shear modulus μ [Pa], > 0.
    pub shear_modulus: f64,
    /// The influence function.
    pub influence: Influence,
}

impl Lps {
    /// The deviatoric and dilatational factors (A, B) of the fracture energy of LPS bonds,
    /// G = s00² δ (A μ + B (K − 5μ/3)): the energy of the bonds that cross a unit plane
    /// (Madenci & Oterkus 2014 for ω = δ/|ξ|, whose A = 3; with ω = 1 the same integral
    /// gives A = 25/8; B = (3/4)⁴ for both). At ν = 1/4 (K = 5μ/3) it is PMB's
    /// G = 9kδ s00²/5.
    pub fn fracture_factors(&self) -> (f64, f64) {
        let b = 0.75f64.powi(4);
        match self.influence {
            Influence::Unit => (25.0 / 8.0, b),
            Influence::Inverse => (3.0, b),
        }
    }

    /// G / s00² [J/m²] of bonds of horizon `delta` [m] for bulk modulus `k` [Pa].
    pub fn energy_per_stretch2(&self, k: f64, delta: f64) -> f64 {
        let (a, b) = self.fracture_factors();
        let mu = self.shear_modulus;
        delta * (a * mu + b * (k - 5.0 * mu / 3.0))
    }
}

/// A material: PMB bonds, LPS states, or bonds of another [`BondLaw`] (a plugin's),
/// optionally fatiguing.
#[derive(Debug, Clone, PartialEq)]
pub struct PmbMaterial {
    /// Name, for messages.
    pub name: String,
    /// Mass density ρ [kg/m³], > 0.
    pub density: f64,
    /// Stiffness: bulk modulus or micromodulus.
    pub stiffness: Stiffness,
    /// Failure law.
    pub failure: Failure,
    /// Compression factor α (dimensionless), ≥ 0; 0 switches the effect off. PMB only.
    pub compression: f64,
    /// The bond law; `None` is the built-in PMB. Another law gets the micromodulus from
    /// `stiffness` and decides breakage itself (`failure` is then ignored).
    pub law: Option<Law<dyn BondLaw>>,
    /// Bond fatigue, if any.
    pub fatigue: Option<Fatigue>,
    /// The linear peridynamic solid instead of PMB bonds; needs a bulk modulus, no plugin
    /// law and no fatigue.
    pub lps: Option<Lps>,
}

impl PmbMaterial {
    /// A material with bulk modulus k [Pa], critical stretch s00 and α = 0.
    pub fn new(name: &str, density: f64, bulk_modulus: f64, failure: Failure) -> Self {
        Self {
            name: name.to_owned(),
            density,
            stiffness: Stiffness::BulkModulus(bulk_modulus),
            failure,
            compression: 0.0,
            law: None,
            fatigue: None,
            lps: None,
        }
    }

    /// An LPS material with bulk modulus k [Pa], shear modulus μ [Pa], influence function
    /// ω and failure, α = 0.
    pub fn lps(
        name: &str,
        density: f64,
        (bulk_modulus, shear_modulus): (f64, f64),
        influence: Influence,
        failure: Failure,
    ) -> Self {
        Self {
            lps: Some(Lps {
                shear_modulus,
                influence,
            }),
            ..Self::new(name, density, bulk_modulus, failure)
        }
    }

    pub(crate) fn validate(&self) -> Result<()> {
        let n = &self.name;
        positive(
            || format!("density of material `{n}` [kg/m^3]"),
            self.density,
        )?;
        match self.stiffness {
            Stiffness::BulkModulus(k) => positive(|| format!("bulk modulus of `{n}` [Pa]"), k)?,
            Stiffness::Micromodulus(c) => positive(|| format!("micromodulus of `{n}` [N/m^6]"), c)?,
        };
        validate_failure(self.failure, &format!("material `{n}`"))?;
        if let Some(l) = &self.lps {
            positive(|| format!("shear modulus of `{n}` [Pa]"), l.shear_modulus)?;
            let why = if !matches!(self.stiffness, Stiffness::BulkModulus(_)) {
                Some("an LPS material takes a bulk modulus, not a micromodulus")
            } else if self.law.is_some() {
                Some("an LPS material has no plugin bond law: drop one of them")
            } else if self.fatigue.is_some() {
                Some("LPS bonds do not fatigue yet: drop the fatigue model or use PMB")
            } else {
                None
            };
            if let Some(why) = why {
                return Err(CoreError::BadMaterial {
                    what: format!("material `{n}`"),
                    why: why.into(),
                });
            }
        }
        if let Some(f) = &self.fatigue {
            if !(f.cycles_per_impact >= 1.0 && f.cycles_per_impact.is_finite()) {
                return Err(CoreError::OutOfRange {
                    what: format!("cycles per impact of the fatigue of `{n}`"),
                    range: "a finite number ≥ 1",
                    value: f.cycles_per_impact,
                });
            }
        }
        validate_alpha(self.compression, &format!("material `{n}`"))
    }
}

fn validate_failure(f: Failure, owner: &str) -> Result<()> {
    match f {
        Failure::Unbreakable => Ok(()),
        Failure::CriticalStretch(s) => {
            positive(|| format!("critical stretch of {owner}"), s).map(|_| ())
        }
        Failure::FractureEnergy(g) => {
            positive(|| format!("fracture energy of {owner} [J/m^2]"), g).map(|_| ())
        }
    }
}

fn validate_alpha(a: f64, owner: &str) -> Result<()> {
    finite(|| format!("compression factor α of {owner}"), a)?;
    if a < 0.0 {
        return Err(CoreError::OutOfRange {
            what: format!("compression factor α of {owner}"),
            range: "≥ 0",
            value: a,
        });
    }
    Ok(())
}

/// Bond properties between two materials, overriding the defaults for A–B bonds.
#[derive(Debug, Clone, PartialEq)]
pub struct Interface {
    /// First material (index into the scenario's materials).
    pub a: usize,
    /// Second material.
    pub b: usize,
    /// Micromodulus c_AB [N/m⁶]; default the harmonic mean of the two sides.
    pub micromodulus: Option<f64>,
    /// Failure of A–B bonds; default G_AB = min(G_A, G_B).
    pub failure: Option<Failure>,
    /// Compression factor α_AB; default min(α_A, α_B).
    pub compression: Option<f64>,
}

impl Interface {
    pub(crate) fn validate(&self, nmat: usize) -> Result<()> {
        for m in [self.a, self.b] {
            if m >= nmat {
                return Err(CoreError::BadIndex {
                    what: "an interface".into(),
                    kind: "material",
                    index: m,
                    count: nmat,
                    place: None,
                });
            }
        }
        let owner = format!("the interface {}–{}", self.a, self.b);
        if let Some(c) = self.micromodulus {
            positive(|| format!("micromodulus of {owner} [N/m^6]"), c)?;
        }
        if let Some(f) = self.failure {
            validate_failure(f, &owner)?;
        }
        if let Some(a) = self.compression {
            validate_alpha(a, &owner)?;
        }
        Ok(())
    }
}
