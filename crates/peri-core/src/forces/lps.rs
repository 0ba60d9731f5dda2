//! The linear peridynamic solid (LPS, Silling et al. 2007; the discrete form of Mitchell
//! 2011 and LAMMPS' `peri/lps`): a node pass, then the family force.
//!
//! For a node i of an LPS material, over its live LPS bonds (β the partial volume, ω the
//! influence function, ξ = |ξ|, e = |ξ+η| − ξ):
//!
//! - weighted volume `m_i = Σ ω ξ² β V_j` of the reference family (fixed: a broken bond
//!   leaves it as it was, as in LAMMPS and Peridigm);
//! - dilatation `θ_i = (3/m_i) Σ ω ξ e β V_j`;
//! - scalar force state `t_ij = ω ((3K − 5μ) θ_i/m_i · ξ + 15μ/m_i · e)`, i.e.
//!   `(3Kθ/m) ω ξ + (15μ/m) ω e^d` with `e^d = e − θξ/3`;
//! - force density on i: `Σ (t_ij + t_ji) β V_j (y_j − y_i)/|y_j − y_i|`, which pairs
//!   exactly with the one on j, so momentum is kept bond by bond.
//!
//! With ω = p + q/ξ (p = 1, q = 0 for ω = 1; p = 0, q = δ for ω = δ/ξ) the factor
//! ω(a ξ + b e), a = (3K − 5μ)θ/m, b = 15μ/m, is `p a ξ + q a + (p b + q b/ξ) e`: each node
//! carries its four coefficients `[p a, q a, p b, q b]` (with β's fixed-point scale folded
//! in), and a bond adds its two ends'. Where every LPS material has the same influence
//! function ([`Layout`]), the two that are not 0 are enough: `[p a, p b]` or `[q a, q b]`,
//! and the far end's pair is half the loads. Bonds of a pair that is not LPS (an LPS node bonded
//! to a PMB one) are PMB bonds. Bonds break by the PMB rule ([`super::pmb::breaks`]), the
//! bond found past its threshold acting in the step it breaks in, as there.
//!
//! The strain energy density is `W_i = K θ_i²/2 + (15μ/2m_i) Σ ω (e^d)² β V_j`; the force
//! is its exact gradient while the family is whole (with bonds broken and m kept, as in
//! the peers, it is to first order).

use super::isa::Isa;
#[cfg(target_arch = "x86_64")]
use super::lps_x86 as x86;
use super::pmb::{breaks, lane_sum, Family, PairKernel, Released, Sums, LANES};
use crate::input::{Influence, PmbMaterial};
use crate::model::bonds::family::{refined, BondFamilies, WEIGHT_ONE};
use crate::model::bonds::stiffness::FamilySlices;
use crate::model::pairs::{BondClass, PairProperties};

/// How the nodes' coefficients are laid out: all LPS materials with ω = 1 (`[a, b, 0, 0]`),
/// all with ω = δ/ξ (`[δa, δb, 0, 0]`), or both kinds (`[p a, q a, p b, q b]`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub(crate) enum Layout {
    #[default]
    Unit,
    Inverse,
    Mixed,
}

impl Layout {
    /// As a const parameter of the loops.
    pub const UNIT: u8 = 0;
    pub const INVERSE: u8 = 1;
    pub const MIXED: u8 = 2;
}

/// The constants of an LPS bond class: bulk and shear moduli and ω = p + q/ξ.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct LpsClass {
    /// Bulk modulus K [Pa].
    pub k: f64,
    /// Shear modulus μ [Pa].
    pub mu: f64,
    /// ω's constant part (dimensionless).
    pub p: f64,
    /// ω's 1/ξ part [m].
    pub q: f64,
}

impl LpsClass {
    /// ω(ξ) from 1/ξ `inv` [1/m].
    #[inline(always)]
    pub fn omega(&self, inv: f64) -> f64 {
        self.p + self.q * inv
    }

    /// The node's coefficients `[p a, q a, p b, q b]` for dilatation θ and weighted volume
    /// `m` [m⁵], β's fixed-point scale folded in (a node without LPS bonds, m = 0,
    /// adds nothing).
    #[inline]
    pub fn coefficients(&self, theta: f64, m: f64, layout: Layout) -> [f64; 4] {
        if m <= 0.0 {
            return [0.0; 4];
        }
        let a = (3.0 * self.k - 5.0 * self.mu) * theta / (m * WEIGHT_ONE);
        let b = 15.0 * self.mu / (m * WEIGHT_ONE);
        match layout {
            Layout::Unit => [a, b, 0.0, 0.0],
            Layout::Inverse => [self.q * a, self.q * b, 0.0, 0.0],
            Layout::Mixed => [self.p * a, self.q * a, self.p * b, self.q * b],
        }
    }

    /// W = K θ²/2 + (15μ/2m)(S2 − (2θ/3) S1 + (θ²/9) S0) [J/m³] from the sums over bonds
    /// `S2 = Σ ω e² β V`, `S1 = Σ ω ξ e β V`, `S0 = Σ ω ξ² β V` and weighted volume `m`
    /// (θ = 3 S1/m).
    pub fn energy(&self, [s2, s1, s0]: [f64; 3], m: f64) -> f64 {
        if m <= 0.0 {
            return 0.0;
        }
        let theta = 3.0 * s1 / m;
        let dev = s2 - 2.0 * theta / 3.0 * s1 + theta * theta / 9.0 * s0;
        0.5 * self.k * theta * theta + 7.5 * self.mu / m * dev
    }
}

/// The LPS part of a model: per class its constants, per pair whether its bonds are LPS,
/// and per node (owned, periodic images and bond ghosts) m, θ and the coefficients.
#[derive(Debug, Clone, Default)]
pub(crate) struct Lps {
    /// Per bond class: its constants, `None` for a class that is not LPS.
    pub classes: Vec<Option<LpsClass>>,
    /// Per pair: whether its bonds are LPS.
    pub pair: Vec<bool>,
    /// Weighted volume m_i [m⁵] (ω is dimensionless either way).
    pub m: Vec<f64>,
    /// Dilatation θ_i (dimensionless) at the last force pass.
    pub theta: Vec<f64>,
    /// Each node's coefficients at the last force pass ([`LpsClass::coefficients`]).
    pub coef: Vec<[f64; 4]>,
    /// Their layout.
    pub layout: Layout,
}

impl Lps {
    /// The LPS part of a model of these classes and pairs; `None` without LPS materials.
    pub fn new(
        classes: &[BondClass],
        materials: &[PmbMaterial],
        pairs: &[PairProperties],
    ) -> Option<Self> {
        let of = |c: &BondClass| {
            let m = &materials[c.material];
            let l = m.lps?;
            let k = match m.stiffness {
                crate::input::Stiffness::BulkModulus(k) => k,
                crate::input::Stiffness::Micromodulus(_) => return None,
            };
            let (p, q) = match l.influence {
                Influence::Unit => (1.0, 0.0),
                Influence::Inverse => (0.0, c.horizon),
            };
            Some(LpsClass {
                k,
                mu: l.shear_modulus,
                p,
                q,
            })
        };
        let classes: Vec<_> = classes.iter().map(of).collect();
        let kinds = |unit: bool| classes.iter().flatten().all(|c| (c.q == 0.0) == unit);
        let layout = match (kinds(true), kinds(false)) {
            (true, _) => Layout::Unit,
            (_, true) => Layout::Inverse,
            _ => Layout::Mixed,
        };
        classes.iter().any(Option::is_some).then(|| Self {
            classes,
            pair: pairs.iter().map(|p| p.lps).collect(),
            layout,
            ..Self::default()
        })
    }

    /// The LPS constants of class `c`, if it is LPS.
    #[inline(always)]
    pub fn class(&self, c: u8) -> Option<&LpsClass> {
        self.classes[c as usize].as_ref()
    }

    /// Sets m of the owned nodes from their (whole) families, and sizes θ and the
    /// coefficients for `len` nodes; the ghosts' m is the caller's to bring.
    pub fn weigh(&mut self, bonds: &BondFamilies, class: &[u8], state: &[[f64; 4]], len: usize) {
        let n = bonds.offsets.len() - 1;
        // The LPS loops read the far ends' rows and coefficients unchecked.
        assert!(
            bonds
                .neighbour
                .iter()
                .all(|&j| (j as usize) < len.min(state.len()))
                && bonds.pair.iter().all(|&p| (p as usize) < self.pair.len()),
            "a bond refers past the nodes or the pairs"
        );
        self.m = vec![0.0; len];
        self.theta = vec![0.0; len];
        self.coef = vec![[0.0; 4]; len];
        for i in 0..n {
            let Some(lc) = self.class(class[i]) else {
                continue;
            };
            let mut m = 0.0;
            for k in bonds.range(i) {
                if !self.pair[bonds.pair[k] as usize] || bonds.weight[k] == 0 {
                    continue;
                }
                let inv = bonds.inverse_length(k);
                let vj = state[bonds.neighbour[k] as usize][3];
                m += lc.omega(inv) / (inv * inv) * bonds.weight[k] as f64 * vj;
            }
            self.m[i] = m / WEIGHT_ONE;
        }
    }
}

/// The dilatation θ_i of a node of class `lc` at `yi`, weighted volume `m` [m⁵], over
/// its live LPS bonds `fam` (`lps_pair` per pair): (3/m) Σ ω ξ² s β V_j, bond b summed in
/// lane b mod [`LANES`] and the lanes added in a fixed order, whole groups on AVX-512 where
/// `isa` says so (the same bits).
#[inline]
pub(crate) fn dilatation(
    yi: [f64; 4],
    lc: &LpsClass,
    m: f64,
    fam: &FamilySlices<'_>,
    state: &[[f64; 4]],
    lps_pair: &[bool],
    isa: Isa,
) -> f64 {
    if m <= 0.0 {
        return 0.0;
    }
    let n = fam.neighbour.len();
    let (mut acc, mut from) = ([0.0; LANES], 0);
    #[cfg(target_arch = "x86_64")]
    if isa == Isa::Avx512 && state.len() <= x86::MAX_GATHERED_NODES {
        from = n / LANES * LANES;
        // SAFETY: the CPU has AVX-512F and AVX2 (the kernel's path was found so), the
        // state is small enough to gather from, and every neighbour index is below its
        // length (`Lps::weigh` checked them).
        acc = unsafe { x86::dilatation_groups(yi, lc, fam, from, state, lps_pair) };
    }
    #[cfg(not(target_arch = "x86_64"))]
    let _ = isa;
    for b in from..n {
        let Some((w, vj, inv, s)) = live_lps_bond(yi, fam, b, state, lps_pair) else {
            continue;
        };
        // ω ξ e = ω ξ² s.
        acc[b % LANES] += lc.omega(inv) * s / (inv * inv) * w * vj;
    }
    3.0 * lane_sum(acc) / (m * WEIGHT_ONE)
}

/// What the LPS family force reads besides the family: the nodes' coefficients, the LPS
/// pairs, and the node's own class and weighted volume (for the energy of bonds broken).
pub(crate) struct LpsContext<'a> {
    pub coef: &'a [[f64; 4]],
    pub layout: Layout,
    /// The node's own coefficients.
    pub own: [f64; 4],
    pub pair: &'a [bool],
    pub class: &'a LpsClass,
    pub m: f64,
}

/// Force density [N/m³] on an LPS node i at `yi` from its family, breaking bonds past
/// their threshold as [`super::pmb::family_force`] does; returns the force, the least
/// stretch of the bonds that act (0 when none does), whether a bond broke now, and what the
/// bonds broken now held at this end ([`Released`]: for LPS bonds the fall of W_i). With
/// [`crate::input::BreakOrder::SameStep`] a bond that breaks adds no force in the step
/// (its share of this step's θ stays: θ follows at the next).
///
/// The bonds go in groups of [`LANES`], each lane with its own sums added in a fixed order
/// at the end, as in the PMB loop: the same source compiled for each instruction set
/// ([`Isa`]), so every path gives the same bits.
#[allow(clippy::too_many_arguments)]
#[inline]
pub(crate) fn lps_family_force(
    yi: [f64; 4],
    s_min_i: f64,
    fam: Family<'_>,
    state: &[[f64; 4]],
    s_min_prev: &[f64],
    k: &PairKernel,
    cx: &LpsContext<'_>,
) -> ([f64; 3], f64, bool, Released) {
    let mut fam = fam;
    let n = fam.neighbour.len();
    let (mut sums, mut from, mut past) = (Sums::new(), 0, 0);
    #[cfg(target_arch = "x86_64")]
    if k.isa == Isa::Avx512
        && state.len() <= x86::MAX_GATHERED_NODES
        && cx.coef.len() <= x86::MAX_GATHERED_NODES
        && s_min_prev.len() >= state.len()
    {
        from = n / LANES * LANES;
        let s_min = (s_min_i, s_min_prev);
        // SAFETY: the CPU has AVX-512F and AVX2 (the kernel holds the path only then),
        // the arrays are small enough to gather from, and every neighbour index is below
        // their lengths (`Lps::weigh` checked them against the coefficients, which the
        // state outnumbers, and the least stretches cover the state).
        past = unsafe {
            match cx.layout {
                Layout::Unit => x86::force_groups::<{ Layout::UNIT }>(
                    yi, &fam, from, state, s_min, cx, k, &mut sums,
                ),
                Layout::Inverse => x86::force_groups::<{ Layout::INVERSE }>(
                    yi, &fam, from, state, s_min, cx, k, &mut sums,
                ),
                Layout::Mixed => x86::force_groups::<{ Layout::MIXED }>(
                    yi, &fam, from, state, s_min, cx, k, &mut sums,
                ),
            }
        };
    }
    let least = (s_min_i, s_min_prev);
    past |= match cx.layout {
        Layout::Unit => {
            force_lanes::<{ Layout::UNIT }>(yi, &fam, from, state, least, cx, k, &mut sums)
        }
        Layout::Inverse => {
            force_lanes::<{ Layout::INVERSE }>(yi, &fam, from, state, least, cx, k, &mut sums)
        }
        Layout::Mixed => {
            force_lanes::<{ Layout::MIXED }>(yi, &fam, from, state, least, cx, k, &mut sums)
        }
    };
    let broke = past != 0
        && break_bonds(
            yi, s_min_i, &mut fam, past, state, s_min_prev, k, cx, &mut sums,
        );
    let (f, s_min, released) = sums.finish();
    (f, s_min, broke, released)
}

/// T/ξ of an LPS bond [N/m⁷, β's scale folded in] from its ends' coefficients of layout
/// `L` ([`Layout`]), 1/ξ `inv` [1/m] and stretch `s`: `(PA + QA/ξ) + (PB + QB/ξ) s`, with
/// PA = pa_i + pa_j and so on; `A + B s` and `A/ξ + (B/ξ) s` where one kind is all (the
/// vector path does the same operations in this order).
#[inline(always)]
pub(crate) fn t_of<const L: u8>(ci: [f64; 4], cj: [f64; 4], inv: f64, s: f64) -> f64 {
    let (a, b) = (ci[0] + cj[0], ci[1] + cj[1]);
    match L {
        Layout::UNIT => a + b * s,
        Layout::INVERSE => a * inv + (b * inv) * s,
        _ => (a + b * inv) + ((ci[2] + cj[2]) + (ci[3] + cj[3]) * inv) * s,
    }
}

/// [`t_of`] for a layout known at run time.
#[inline]
pub(crate) fn t_over_length(layout: Layout, ci: [f64; 4], cj: [f64; 4], inv: f64, s: f64) -> f64 {
    match layout {
        Layout::Unit => t_of::<{ Layout::UNIT }>(ci, cj, inv, s),
        Layout::Inverse => t_of::<{ Layout::INVERSE }>(ci, cj, inv, s),
        Layout::Mixed => t_of::<{ Layout::MIXED }>(ci, cj, inv, s),
    }
}

/// The bit of the group of bonds from `base` in the mask [`break_bonds`] walks: bit g for
/// group g, bit 63 for group 63 and every one after it (and the family's tail with them).
#[inline(always)]
pub(crate) fn group_bit(base: usize) -> u64 {
    1 << (base / LANES).min(63)
}

/// The force loop over the family's live bonds from `from` (a whole number of groups) on,
/// bond b in lane b mod [`LANES`]; breaking is left to [`break_bonds`], to which it returns
/// the groups that hold a live bond past its threshold (node i's least stretch and every
/// node's at the last step in `least`) as [`group_bit`]s. The lanes of `sums` go on from
/// what they hold.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn force_lanes<const L: u8>(
    yi: [f64; 4],
    fam: &Family<'_>,
    from: usize,
    state: &[[f64; 4]],
    (s_min_i, s_min_prev): (f64, &[f64]),
    cx: &LpsContext<'_>,
    k: &PairKernel,
    sums: &mut Sums,
) -> u64 {
    let ci = cx.own;
    let n = fam.neighbour.len();
    let full = n / LANES * LANES;
    let lowest = k.lowest;
    let (mut fx, mut fy, mut fz, mut smin) = (sums.fx, sums.fy, sums.fz, sums.s_min);
    let mut past = 0;
    let mut base = from;
    while base < n {
        let lanes = if base < full { LANES } else { n - full };
        if lanes == LANES && super::pmb::all_broken(fam.weight, base) {
            base += LANES;
            continue;
        }
        for l in 0..LANES {
            if l >= lanes {
                break;
            }
            let b = base + l;
            // SAFETY: b < n; every neighbour is below the state's and the coefficients'
            // lengths (`Lps::weigh`), every pair below the pair tables'.
            let (j, p) = unsafe {
                (
                    *fam.neighbour.get_unchecked(b) as usize,
                    *fam.pair.get_unchecked(b) as usize,
                )
            };
            // SAFETY: as above.
            let (yj, cj, w, inv, lps, c) = unsafe {
                (
                    *state.get_unchecked(j),
                    *cx.coef.get_unchecked(j),
                    *fam.weight.get_unchecked(b),
                    refined(
                        *fam.inv_length.get_unchecked(b),
                        *fam.inv_fix.get_unchecked(b),
                    ),
                    *cx.pair.get_unchecked(p),
                    *k.c_scaled.get_unchecked(p),
                )
            };
            if w == 0 {
                continue;
            }
            let (dx, dy, dz) = (yj[0] - yi[0], yj[1] - yi[1], yj[2] - yi[2]);
            let r = (dx * dx + dy * dy + dz * dz).sqrt();
            let ri = r * inv;
            let s = ri - 1.0;
            let wv = w as f64 * yj[3];
            // T wV/r = (T/ξ) wV/(r/ξ).
            let f = if lps {
                t_of::<L>(ci, cj, inv, s) * wv / ri
            } else {
                c * s * wv / r
            };
            if s > lowest && breaks(s, p, s_min_i, j, s_min_prev, k) {
                past |= group_bit(base);
            }
            fx[l] += f * dx;
            fy[l] += f * dy;
            fz[l] += f * dz;
            smin[l] = smin[l].min(s);
        }
        base += LANES;
    }
    (sums.fx, sums.fy, sums.fz, sums.s_min) = (fx, fy, fz, smin);
    past
}

/// The exact test for every live bond of the groups `groups` ([`group_bit`]s; the others
/// hold none past the screen): a bond past its threshold gets weight 0, what it held at
/// this end goes to `sums.released` (PMB bonds: their energy; LPS bonds: the fall of W_i,
/// [`broken_energy`]) and, with [`crate::input::BreakOrder::SameStep`], its force leaves
/// the lane's sums. Returns whether one broke.
#[cold]
#[inline(never)]
#[allow(clippy::too_many_arguments)]
fn break_bonds(
    yi: [f64; 4],
    s_min_i: f64,
    fam: &mut Family<'_>,
    groups: u64,
    state: &[[f64; 4]],
    s_min_prev: &[f64],
    k: &PairKernel,
    cx: &LpsContext<'_>,
    sums: &mut Sums,
) -> bool {
    let released = &mut sums.released;
    // The broken LPS bonds' S2, S1, S0 (see [`LpsClass::energy`]), β unscaled.
    let mut gone = [0.0; 3];
    let mut broke = false;
    let n = fam.neighbour.len();
    // The groups in order, so the energies add up as a walk over every bond would.
    let walk = (0..64)
        .filter(|g| groups >> g & 1 != 0)
        .flat_map(|g: usize| {
            let start = g * LANES;
            start.min(n)..if g == 63 { n } else { (start + LANES).min(n) }
        });
    for b in walk {
        let w = fam.weight[b];
        if w == 0 {
            continue;
        }
        let (j, p) = (fam.neighbour[b] as usize, fam.pair[b] as usize);
        let yj = state[j];
        let (dx, dy, dz) = (yj[0] - yi[0], yj[1] - yi[1], yj[2] - yi[2]);
        let r = (dx * dx + dy * dy + dz * dz).sqrt();
        let inv = refined(fam.inv_length[b], fam.inv_fix[b]);
        let ri = r * inv;
        let s = ri - 1.0;
        if !(s > k.lowest && breaks(s, p, s_min_i, j, s_min_prev, k)) {
            continue;
        }
        let wv = w as f64 * yj[3];
        let f = if cx.pair[p] {
            let f = t_over_length(cx.layout, cx.own, cx.coef[j], inv, s) * wv / ri;
            let len = 1.0 / inv;
            let om = cx.class.omega(inv) * wv;
            let e = len * s;
            gone[0] += om * e * e;
            gone[1] += om * len * e;
            gone[2] += om * len * len;
            for (c, d) in released.force.iter_mut().zip([dx, dy, dz]) {
                *c += f * d;
            }
            f
        } else {
            let f = k.c_scaled[p] * s * wv / r;
            released.add(s, p, w, yj[3], 1.0 / inv, f, [dx, dy, dz], k);
            f
        };
        if !k.acts_while_breaking {
            let l = b % LANES;
            sums.fx[l] -= f * dx;
            sums.fy[l] -= f * dy;
            sums.fz[l] -= f * dz;
        }
        fam.weight[b] = 0;
        broke = true;
    }
    if gone[2] != 0.0 {
        sums.released.energy += broken_energy(yi, fam, state, cx, gone);
    }
    broke
}

/// The fall of W_i [J/m³] as the LPS bonds whose sums are `gone` (β unscaled) leave the
/// family `fam` (which no longer holds them).
#[cold]
#[inline(never)]
fn broken_energy(
    yi: [f64; 4],
    fam: &Family<'_>,
    state: &[[f64; 4]],
    cx: &LpsContext<'_>,
    gone: [f64; 3],
) -> f64 {
    let view = FamilySlices {
        neighbour: fam.neighbour,
        inv_length: fam.inv_length,
        inv_fix: fam.inv_fix,
        weight: fam.weight,
        pair: fam.pair,
    };
    let kept = sums(yi, cx.class, &view, state, cx.pair);
    let scale = |s: [f64; 3]| s.map(|x| x / WEIGHT_ONE);
    let before = [0, 1, 2].map(|c| kept[c] + gone[c]);
    cx.class.energy(scale(before), cx.m) - cx.class.energy(scale(kept), cx.m)
}

/// `[S2, S1, S0]` of [`LpsClass::energy`] over the live LPS bonds of `fam`, β unscaled
/// (times [`WEIGHT_ONE`]).
pub(crate) fn sums(
    yi: [f64; 4],
    lc: &LpsClass,
    fam: &FamilySlices<'_>,
    state: &[[f64; 4]],
    lps_pair: &[bool],
) -> [f64; 3] {
    let mut out = [0.0; 3];
    for b in 0..fam.neighbour.len() {
        let Some((w, vj, inv, s)) = live_lps_bond(yi, fam, b, state, lps_pair) else {
            continue;
        };
        let len = 1.0 / inv;
        let e = len * s;
        let om = lc.omega(inv) * w * vj;
        out[0] += om * e * e;
        out[1] += om * len * e;
        out[2] += om * len * len;
    }
    out
}

/// Bond `b` of `fam` seen from a node at `yi`, if it is a live LPS bond: its weight (fixed
/// point, as f64), far volume V_j [m³], 1/ξ [1/m] and stretch.
#[inline(always)]
fn live_lps_bond(
    yi: [f64; 4],
    fam: &FamilySlices<'_>,
    b: usize,
    state: &[[f64; 4]],
    lps_pair: &[bool],
) -> Option<(f64, f64, f64, f64)> {
    let w = fam.weight[b];
    if w == 0 || !lps_pair[fam.pair[b] as usize] {
        return None;
    }
    let yj = state[fam.neighbour[b] as usize];
    let (dx, dy, dz) = (yj[0] - yi[0], yj[1] - yi[1], yj[2] - yi[2]);
    let r = (dx * dx + dy * dy + dz * dz).sqrt();
    let inv = refined(fam.inv_length[b], fam.inv_fix[b]);
    Some((w as f64, yj[3], inv, r * inv - 1.0))
}
