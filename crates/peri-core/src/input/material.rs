//! Materials and interfaces as the scenario gives them.
//!
//! The prototype microelastic brittle (PMB) bond of Silling & Askari (2004, eqs. 7–14):
//! force density `f = μ c s (ξ+η)/|ξ+η|`, micromodulus `c = 18k/(πδ⁴)` (times the lattice
//! calibration κ of [`crate::model::bonds::partial_volume`]), critical stretch
//! `s00 = sqrt(5G/(9kδ))` from the fracture energy G, and a compression-dependent critical
//! stretch `s0_i = s00 − α·s_min,i`. How these become the properties of each pair of bond
//! classes is [`crate::model::pairs`].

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

/// A material: PMB bonds, or bonds of another [`BondLaw`] (a plugin's), optionally
/// fatiguing.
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
