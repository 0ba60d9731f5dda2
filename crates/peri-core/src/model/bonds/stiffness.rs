//! Sums over one node's family of a term of each bond: its pair's properties, β, 1/|ξ| and
//! the far node's volume V_j. The bond stiffness Σ c β V_j/|ξ| (stable step, default
//! penalty), its contact-aware variant, the uniform-expansion energy Σ c β V_j |ξ| (surface
//! correction) and the family weight Σ β V_j (damage) are all such sums; each is written
//! as its term alone, and the sum is always this one loop, in storage order.

use crate::model::bonds::family::refined;
use crate::model::bonds::{BondFamilies, WEIGHT_ONE};
use crate::model::pairs::PairProperties;

/// One bond end as the family sums see it.
#[derive(Debug, Clone, Copy)]
pub(crate) struct BondTerm<'a> {
    /// The bond's pair properties.
    pub pair: &'a PairProperties,
    /// Partial-volume factor β (dimensionless, 0 once broken).
    pub beta: f64,
    /// 1/|ξ| [1/m].
    pub inv_length: f64,
    /// Volume of the far node V_j [m³].
    pub volume: f64,
}

/// Σ_j term(bond j) over family `h` of `bonds`, with `volume` the node volumes [m³]
/// (`state[.][3]`).
#[inline]
pub(crate) fn family_sum(
    bonds: &BondFamilies,
    h: usize,
    pairs: &[PairProperties],
    state: &[[f64; 4]],
    term: impl Fn(BondTerm<'_>) -> f64,
) -> f64 {
    slices_sum(&FamilySlices::of(bonds, h), pairs, state, term)
}

/// One family's bond arrays, as the force pass holds them.
pub(crate) struct FamilySlices<'a> {
    pub neighbour: &'a [u32],
    pub inv_length: &'a [f32],
    pub inv_fix: &'a [i8],
    pub weight: &'a [u16],
    pub pair: &'a [u8],
}

impl<'a> FamilySlices<'a> {
    /// Node `i`'s family in `bonds`.
    pub fn of(bonds: &'a BondFamilies, i: usize) -> Self {
        let r = bonds.range(i);
        Self {
            neighbour: &bonds.neighbour[r.clone()],
            inv_length: &bonds.inv_length[r.clone()],
            inv_fix: &bonds.inv_length_fix[r.clone()],
            weight: &bonds.weight[r.clone()],
            pair: &bonds.pair[r],
        }
    }
}

/// [`family_sum`] over a family given as its slices: the same terms in the same order.
#[inline]
pub(crate) fn slices_sum(
    fam: &FamilySlices<'_>,
    pairs: &[PairProperties],
    state: &[[f64; 4]],
    term: impl Fn(BondTerm<'_>) -> f64,
) -> f64 {
    (0..fam.neighbour.len())
        .map(|b| {
            term(BondTerm {
                pair: &pairs[fam.pair[b] as usize],
                beta: fam.weight[b] as f64 / WEIGHT_ONE,
                inv_length: refined(fam.inv_length[b], fam.inv_fix[b]),
                volume: state[fam.neighbour[b] as usize][3],
            })
        })
        .sum()
}

/// Σ_j c_ij β_ij V_j / |ξ_ij| [N/m⁴]: the bond stiffness per unit volume.
pub(crate) fn bond_stiffness(b: BondTerm<'_>) -> f64 {
    b.pair.micromodulus * b.beta * b.inv_length * b.volume
}

/// Σ_j β_ij V_j [m³]: the family's weighted volume (live bonds only).
pub(crate) fn weighted_volume(b: BondTerm<'_>) -> f64 {
    b.beta * b.volume
}
