//! The bond force of a family whose pairs use other [`BondLaw`]s than PMB (or fatigue):
//! the general path, taken only when a scenario has such a material.
//!
//! The host computes each live bond's stretch, as the PMB kernel does; PMB bonds are
//! summed at once, and the bonds of each other pair are gathered into one batch per pair
//! — a node's family is one call, not one per bond — whose scalar forces are then
//! applied along the deformed bonds. The order of every sum is fixed by the family, so
//! results do not depend on threads.

use crate::forces::batch::{padded, Batch};
use crate::forces::isa::Isa;
use crate::forces::pmb::{breaks, Family, PairKernel, Released};
use crate::input::bond_law::{BondBatch, BondLaw, Law, NodeBatch};
use crate::model::bonds::family::{refined, WEIGHT_ONE};
use crate::model::bonds::stiffness::FamilySlices;
use crate::model::pairs::PairProperties;

/// What the general path needs besides the family.
pub(crate) struct GeneralContext<'a> {
    pub pairs: &'a [PairProperties],
    pub laws: &'a [Law<dyn BondLaw>],
    pub kernel: &'a PairKernel,
    /// State slots per bond end in the host's state array.
    pub stride: usize,
    /// Every node's state of state-based laws, `node_stride` slots a node (read only in
    /// the force pass).
    pub node_state: &'a [f64],
    /// Slots per node in `node_state`.
    pub node_stride: usize,
}

impl GeneralContext<'_> {
    /// Node `i`'s state of state-based laws.
    #[inline(always)]
    pub fn node(&self, i: usize) -> &[f64] {
        &self.node_state[i * self.node_stride..(i + 1) * self.node_stride]
    }
}

/// Per-thread buffers of the general path, sized for the largest family up front, each
/// on cache lines of its own (threads write their vectors' lengths on every call).
#[derive(Debug, Default)]
#[repr(align(128))]
pub(crate) struct LawScratch {
    /// |ξ| [m], from the stored 1/|ξ| (cheaper than reading a second array).
    len: Vec<f64>,
    /// (y_j − y_i) V_j/|y_j − y_i| [m³], by component.
    dx: Vec<f64>,
    dy: Vec<f64>,
    dz: Vec<f64>,
    s: Vec<f64>,
    /// β V_j [m³] (0 for a broken bond).
    vol: Vec<f64>,
    /// The volumes with this step's broken bonds at 0, for the energy they held.
    vol_after: Vec<f64>,
    /// The batch handed to a law.
    pub batch: Batch,
}

impl LawScratch {
    pub fn new(max_family: usize, stride: usize, node_stride: usize) -> Self {
        let v = || padded::<f64>(max_family);
        Self {
            len: v(),
            dx: v(),
            dy: v(),
            dz: v(),
            s: v(),
            vol: v(),
            vol_after: v(),
            batch: Batch::with_capacity(max_family, stride, node_stride),
        }
    }
}

/// The family's stretch extremes over the current cycle, for fatigue.
pub(crate) struct Extremes<'a> {
    pub hi: &'a mut [f64],
    pub lo: &'a mut [f64],
    /// Whether each pair fatigues.
    pub pair_fatigues: &'a [bool],
}

/// Bonds evaluated side by side, as in the PMB kernel.
const L: usize = 8;

/// Force density [N/m³] on a node at `yi` from its family, as `family_force` returns
/// it (force, least live stretch, whether a bond broke, what its PMB bonds broken now
/// held: a plugin law's energy is its own), with `law_state` the family's slots
/// (`stride` per bond end) and `extremes` updated when fatigue is on.
///
/// Stages: every bond's geometry; then either the whole family in one call to its one
/// plugin law (the usual case), or the PMB bonds summed at once and one batch per plugin
/// pair.
///
/// The loops are the same code on every instruction set: compiled for AVX2 or AVX-512
/// where the kernel runs those ([`Isa`]), they give the same bits (no fused
/// multiply-add, sums in the same order).
#[allow(clippy::too_many_arguments)]
#[inline(never)]
pub(crate) fn general_family_force(
    at: (usize, [f64; 4]),
    s_min_i: f64,
    fam: Family<'_>,
    state: &[[f64; 4]],
    s_min_prev: &[f64],
    cx: &GeneralContext<'_>,
    law_state: &mut [f64],
    extremes: Option<Extremes<'_>>,
    sc: &mut LawScratch,
) -> Result<([f64; 3], f64, bool, Released), String> {
    let args = (
        at, s_min_i, fam, state, s_min_prev, cx, law_state, extremes, sc,
    );
    #[cfg(target_arch = "x86_64")]
    match cx.kernel.isa {
        // SAFETY: the kernel takes a path only where the CPU runs it (`Isa::supported`).
        Isa::Avx512 => return unsafe { x86::family_avx512(args) },
        // SAFETY: as above.
        Isa::Avx2 => return unsafe { x86::family_avx2(args) },
        Isa::Portable => {}
    }
    family_body::<false>(args)
}

/// The arguments of [`general_family_force`], as one value for its instruction-set
/// versions.
type FamilyArgs<'a, 'b> = (
    (usize, [f64; 4]),
    f64,
    Family<'a>,
    &'b [[f64; 4]],
    &'b [f64],
    &'b GeneralContext<'b>,
    &'b mut [f64],
    Option<Extremes<'b>>,
    &'b mut LawScratch,
);

/// What the node pass of one node needs (see [`node_family`]).
type NodeArgs<'a> = (
    [f64; 4],
    &'a FamilySlices<'a>,
    &'a [[f64; 4]],
    (usize, &'a PairProperties),
    &'a dyn BondLaw,
    (&'a [f64], usize),
    &'a mut [f64],
    &'a mut LawScratch,
);

#[cfg(target_arch = "x86_64")]
mod x86 {
    //! The general path compiled for wider vectors: the same code, the same bits.
    use super::*;

    /// [`family_body`] with AVX2.
    ///
    /// # Safety
    /// The CPU must run AVX2.
    #[target_feature(enable = "avx2")]
    pub(super) unsafe fn family_avx2(
        a: FamilyArgs<'_, '_>,
    ) -> Result<([f64; 3], f64, bool, Released), String> {
        family_body::<false>(a)
    }

    /// [`family_body`] with AVX-512F.
    ///
    /// # Safety
    /// The CPU must run AVX-512F and AVX2.
    #[target_feature(enable = "avx512f,avx2")]
    pub(super) unsafe fn family_avx512(
        a: FamilyArgs<'_, '_>,
    ) -> Result<([f64; 3], f64, bool, Released), String> {
        family_body::<true>(a)
    }

    /// [`node_body`] with AVX2.
    ///
    /// # Safety
    /// The CPU must run AVX2.
    #[target_feature(enable = "avx2")]
    pub(super) unsafe fn node_avx2(a: NodeArgs<'_>) -> Result<(), String> {
        node_body::<false>(a)
    }

    /// [`node_body`] with AVX-512F.
    ///
    /// # Safety
    /// The CPU must run AVX-512F and AVX2.
    #[target_feature(enable = "avx512f,avx2")]
    pub(super) unsafe fn node_avx512(a: NodeArgs<'_>) -> Result<(), String> {
        node_body::<true>(a)
    }

    /// The whole groups (bonds `0..full`) of [`uniform_family`]'s sums on AVX-512, into
    /// its lanes `[fx, fy, fz, smin]`: force `force` × weight `w` along the columns
    /// `[dx, dy, dz]`, and the least stretch `s` of the bonds with weight; lane for lane
    /// the portable operations (a multiply, then an add), so the same bits.
    ///
    /// # Safety
    /// The CPU must have AVX-512F and AVX2.
    #[target_feature(enable = "avx512f,avx2")]
    pub(super) unsafe fn sum_groups(
        full: usize,
        force: &[f64],
        w: &[u16],
        [dx, dy, dz, s]: [&[f64]; 4],
        lanes: [&mut [f64; L]; 4],
    ) {
        use crate::forces::lps_x86::weights;
        use std::arch::x86_64::*;
        let load = |v: &[f64], base: usize| {
            // SAFETY: a bounds-checked subslice of eight values.
            unsafe { _mm512_loadu_pd(v[base..base + L].as_ptr()) }
        };
        let [fx, fy, fz, smin] = lanes;
        let (mut sx, mut sy, mut sz, mut sm) = (
            load(&fx[..], 0),
            load(&fy[..], 0),
            load(&fz[..], 0),
            load(&smin[..], 0),
        );
        let zero = _mm512_setzero_pd();
        for base in (0..full).step_by(L) {
            // SAFETY: bounds-checked loads of eight values.
            let wt = unsafe { weights(w, base) };
            let c = _mm512_mul_pd(load(force, base), wt);
            sx = _mm512_add_pd(sx, _mm512_mul_pd(c, load(dx, base)));
            sy = _mm512_add_pd(sy, _mm512_mul_pd(c, load(dy, base)));
            sz = _mm512_add_pd(sz, _mm512_mul_pd(c, load(dz, base)));
            let st = load(s, base);
            let live = _mm512_cmp_pd_mask::<_CMP_NEQ_OQ>(wt, zero);
            let less = _mm512_cmp_pd_mask::<_CMP_LT_OQ>(st, sm);
            sm = _mm512_mask_blend_pd(live & less, sm, st);
        }
        for (to, v) in [(fx, sx), (fy, sy), (fz, sz), (smin, sm)] {
            // SAFETY: eight values into an array of eight.
            unsafe { _mm512_storeu_pd(to.as_mut_ptr(), v) };
        }
    }

    /// The whole groups (bonds `0..full`) of [`geometry`] on AVX-512: eight bonds in one
    /// vector, the far ends' rows gathered, lane for lane the portable operations in the
    /// same order (no fused multiply-add), so the same bits.
    ///
    /// # Safety
    /// The CPU must have AVX-512F and AVX2; `state` holds at most
    /// `lps_x86::MAX_GATHERED_NODES` nodes and every neighbour index of `fam` is below its
    /// length (the gathers are not bounds-checked).
    #[target_feature(enable = "avx512f,avx2")]
    pub(super) unsafe fn geometry_groups<const DIRECTIONS: bool>(
        yi: [f64; 4],
        fam: &FamilySlices<'_>,
        full: usize,
        state: &[[f64; 4]],
        sc: &mut LawScratch,
    ) {
        use crate::forces::lps_x86::{far_ends, inverse_lengths, weights};
        use std::arch::x86_64::*;
        let y = [
            _mm512_set1_pd(yi[0]),
            _mm512_set1_pd(yi[1]),
            _mm512_set1_pd(yi[2]),
        ];
        let (one, scale) = (_mm512_set1_pd(1.0), _mm512_set1_pd(1.0 / WEIGHT_ONE));
        let store = |to: &mut [f64], base: usize, v: __m512d| {
            // SAFETY: a bounds-checked subslice of eight values.
            unsafe { _mm512_storeu_pd(to[base..base + L].as_mut_ptr(), v) }
        };
        for base in (0..full).step_by(L) {
            // SAFETY: the loads read bounds-checked subslices; the gathers' offsets are
            // the caller's to vouch for.
            unsafe {
                let (d, vj, r) = far_ends!(state, fam.neighbour, base, y);
                let inv = inverse_lengths(fam.inv_length, fam.inv_fix, base);
                let ri = _mm512_mul_pd(r, inv);
                let q = _mm512_div_pd(one, ri);
                store(&mut sc.s, base, _mm512_sub_pd(ri, one));
                store(&mut sc.len, base, _mm512_mul_pd(r, q));
                let w = _mm512_mul_pd(weights(fam.weight, base), scale);
                store(&mut sc.vol, base, _mm512_mul_pd(vj, w));
                if DIRECTIONS {
                    let g = _mm512_mul_pd(vj, _mm512_mul_pd(inv, q));
                    store(&mut sc.dx, base, _mm512_mul_pd(d[0], g));
                    store(&mut sc.dy, base, _mm512_mul_pd(d[1], g));
                    store(&mut sc.dz, base, _mm512_mul_pd(d[2], g));
                }
            }
        }
    }
}

/// [`general_family_force`]'s stages (`WIDE`: see [`geometry`]).
#[inline(always)]
fn family_body<const WIDE: bool>(
    ((i, yi), s_min_i, mut fam, state, s_min_prev, cx, law_state, extremes, sc): FamilyArgs<'_, '_>,
) -> Result<([f64; 3], f64, bool, Released), String> {
    geometry::<true, WIDE>(yi, &fam.slices(), state, sc);
    if extremes.is_none() {
        if let Some(p0) = uniform_pair(&fam, cx) {
            return uniform_family::<WIDE>((i, p0), fam, cx, law_state, sc);
        }
    }
    let mut acc = pmb_bonds(s_min_i, &mut fam, state, s_min_prev, cx, extremes, sc);
    law_batches(i, &mut fam, cx, law_state, sc, &mut acc)?;
    let (f, s_min, broke, released) = acc;
    let s_min = if s_min.is_finite() { s_min } else { 0.0 };
    Ok((f, s_min, broke, released))
}

/// Every bond's stretch, |ξ|, β V_j and (y_j − y_i) V_j/|y_j − y_i| into the scratch.
/// Without `DIRECTIONS` (a node pass), the three direction columns are left as they are.
/// With `WIDE` (only where the CPU runs AVX-512) the whole groups go to
/// `x86::geometry_groups`, the same arithmetic with the far ends' rows gathered.
// The stages are inlined into the one call per family, as the single function they were
// split from: apart, they cost 5 % more instructions on the plugin path (callgrind).
#[inline(always)]
fn geometry<const DIRECTIONS: bool, const WIDE: bool>(
    yi: [f64; 4],
    fam: &FamilySlices<'_>,
    state: &[[f64; 4]],
    sc: &mut LawScratch,
) {
    let n = fam.neighbour.len();
    // Every entry below n is written before it is read: grow only, never clear.
    for v in [
        &mut sc.dx,
        &mut sc.dy,
        &mut sc.dz,
        &mut sc.s,
        &mut sc.len,
        &mut sc.vol,
    ] {
        if v.len() < n {
            v.resize(n, 0.0);
        }
    }
    // Geometry of every bond, eight at a time so that the square roots and divisions
    // vectorise, as in the PMB kernel.
    let full = n / L * L;
    let (nb, il) = (&fam.neighbour[..n], &fam.inv_length[..n]);
    let mut base = 0;
    #[cfg(target_arch = "x86_64")]
    if WIDE && state.len() <= crate::forces::lps_x86::MAX_GATHERED_NODES {
        // SAFETY: WIDE only in the AVX-512 versions, which run where the CPU has it; the
        // gathers' offsets fit, and every neighbour index is a node of `state` (the
        // families' invariant, checked again on every restore).
        unsafe { x86::geometry_groups::<DIRECTIONS>(yi, fam, full, state, sc) };
        base = full;
    }
    while base < full {
        let mut dx = [0.0; L];
        let mut dy = [0.0; L];
        let mut dz = [0.0; L];
        let mut vj = [0.0; L];
        let mut inv = [0.0; L];
        for l in 0..L {
            let yj = state[nb[base + l] as usize];
            dx[l] = yj[0] - yi[0];
            dy[l] = yj[1] - yi[1];
            dz[l] = yj[2] - yi[2];
            vj[l] = yj[3];
            inv[l] = refined(il[base + l], fam.inv_fix[base + l]);
        }
        let mut s = [0.0; L];
        let mut g = [0.0; L];
        let mut len = [0.0; L];
        for l in 0..L {
            let r = (dx[l] * dx[l] + dy[l] * dy[l] + dz[l] * dz[l]).sqrt();
            let ri = r * inv[l];
            s[l] = ri - 1.0;
            // One division for both 1/|y| = q/|ξ| and |ξ| = q|y|, q = |ξ|/|y|.
            let q = 1.0 / ri;
            g[l] = vj[l] * (inv[l] * q);
            len[l] = r * q;
        }
        for l in 0..L {
            dx[l] *= g[l];
            dy[l] *= g[l];
            dz[l] *= g[l];
        }
        for l in 0..L {
            vj[l] *= fam.weight[base + l] as f64 * (1.0 / WEIGHT_ONE);
        }
        let w = base..base + L;
        sc.vol[w.clone()].copy_from_slice(&vj);
        if DIRECTIONS {
            sc.dx[w.clone()].copy_from_slice(&dx);
            sc.dy[w.clone()].copy_from_slice(&dy);
            sc.dz[w.clone()].copy_from_slice(&dz);
        }
        sc.s[w.clone()].copy_from_slice(&s);
        sc.len[w].copy_from_slice(&len);
        base += L;
    }
    for b in full..n {
        let yj = state[nb[b] as usize];
        let d = [yj[0] - yi[0], yj[1] - yi[1], yj[2] - yi[2]];
        let r = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
        let g = yj[3] / r;
        sc.dx[b] = d[0] * g;
        sc.dy[b] = d[1] * g;
        sc.dz[b] = d[2] * g;
        let inv = refined(il[b], fam.inv_fix[b]);
        sc.s[b] = r * inv - 1.0;
        sc.len[b] = 1.0 / inv;
        sc.vol[b] = yj[3] * (fam.weight[b] as f64 * (1.0 / WEIGHT_ONE));
    }
}

/// The family's one pair when every bond is of it and its plugin law's state fills the
/// host's slots: the family's arrays then go to the plugin as they are (dead bonds ride
/// along, their results unused) and its state slots are the host's own, uncopied.
#[inline(always)]
fn uniform_pair(fam: &Family<'_>, cx: &GeneralContext<'_>) -> Option<usize> {
    let n = fam.neighbour.len();
    let p0 = fam.pair.first().map_or(0, |&p| p as usize);
    let uniform = n > 0
        && cx.pairs[p0].law != 0
        && cx.laws[cx.pairs[p0].law as usize - 1].0.state_slots() == cx.stride
        // (A fold without early exit: it vectorises, where `all` scans byte by byte.)
        && fam.pair.iter().fold(true, |all, &p| all & (p as usize == p0));
    uniform.then_some(p0)
}

/// The whole family in one call to the law of pair `p0` (see [`uniform_pair`]), node
/// `i`'s.
#[inline(always)]
fn uniform_family<const WIDE: bool>(
    (i, p0): (usize, usize),
    fam: Family<'_>,
    cx: &GeneralContext<'_>,
    law_state: &mut [f64],
    sc: &mut LawScratch,
) -> Result<([f64; 3], f64, bool, Released), String> {
    let n = fam.neighbour.len();
    let full = n / L * L;
    let p = &cx.pairs[p0];
    let law = &cx.laws[p.law as usize - 1].0;
    let ns = law.node_slots();
    // (The plugin writes every force; only the flags need clearing.)
    let out = &mut sc.batch;
    out.force.resize(n, 0.0);
    out.broken.clear();
    out.broken.resize(n, 0);
    if ns > 0 {
        out.index.clear();
        out.index.extend(0..n as u32);
        let at = (cx.node_stride, ns);
        out.gather_nodes(cx.node(i), |b| fam.neighbour[b] as usize, cx.node_state, at);
    }
    let (node, far) = if ns > 0 {
        (&out.node[..], &out.far[..])
    } else {
        (&[][..], &[][..])
    };
    law.forces(&mut BondBatch {
        micromodulus: p.micromodulus,
        horizon: p.horizon,
        stretch: &sc.s[..n],
        length: &sc.len[..n],
        volume: &sc.vol[..n],
        state: &mut law_state[..n * cx.stride],
        node,
        far,
        force: &mut out.force,
        broken: &mut out.broken,
    })?;
    let w = &mut fam.weight[..n];
    let (force, brk) = (&out.force[..n], &out.broken[..n]);
    let (dx, dy, dz, st) = (&sc.dx[..n], &sc.dy[..n], &sc.dz[..n], &sc.s[..n]);
    // Eight lanes of sums, added in a fixed order (the dependency chains of one sum
    // would cost more than the arithmetic); a bond the law breaks gets weight 0, before
    // the sums or after them (when it acts in the step it breaks in).
    let (mut fx, mut fy, mut fz) = ([0.0; L], [0.0; L], [0.0; L]);
    let mut smin = [f64::INFINITY; L];
    // Breaks are rare: look for one with a cheap scan before touching weights.
    let any = brk.iter().fold(0, |any, &x| any | x) != 0;
    let (mut released, mut broke) = (Released::default(), false);
    let mut cut = |w: &mut [u16]| {
        for b in 0..n {
            if brk[b] != 0 && w[b] != 0 {
                let c = force[b] * (w[b] as f64 / WEIGHT_ONE);
                let d = [dx[b], dy[b], dz[b]];
                released.force = [0, 1, 2].map(|k| released.force[k] + c * d[k]);
                w[b] = 0;
                broke = true;
            }
        }
    };
    let keep = cx.kernel.acts_while_breaking;
    if any && !keep {
        cut(w);
    }
    let mut base = 0;
    #[cfg(target_arch = "x86_64")]
    if WIDE {
        let lanes = [&mut fx, &mut fy, &mut fz, &mut smin];
        // SAFETY: WIDE only in the AVX-512 versions, which run where the CPU has it.
        unsafe { x86::sum_groups(full, force, w, [dx, dy, dz, st], lanes) };
        base = full;
    }
    while base < full {
        let r = base..base + L;
        let lanes = |v: &[f64]| -> [f64; L] { v[r.clone()].try_into().unwrap() };
        let (f8, x8, y8, z8, s8) = (lanes(force), lanes(dx), lanes(dy), lanes(dz), lanes(st));
        let w8: [f64; L] = std::array::from_fn(|l| w[base + l] as f64);
        for l in 0..L {
            let c = f8[l] * w8[l];
            fx[l] += c * x8[l];
            fy[l] += c * y8[l];
            fz[l] += c * z8[l];
            // (As `min` for a stretch that is not NaN, and keeps the old least for
            // one that is, as `min` does: without `min`'s NaN blend it vectorises.)
            smin[l] = if w8[l] != 0.0 && s8[l] < smin[l] {
                s8[l]
            } else {
                smin[l]
            };
        }
        base += L;
    }
    for (l, b) in (full..n).enumerate() {
        let c = force[b] * w[b] as f64;
        fx[l] += c * dx[b];
        fy[l] += c * dy[b];
        fz[l] += c * dz[b];
        smin[l] = if w[b] != 0 {
            smin[l].min(st[b])
        } else {
            smin[l]
        };
    }
    if any && keep {
        cut(w);
    }
    if broke && law.knows_energy() {
        let fam = NodeBatch {
            micromodulus: p.micromodulus,
            horizon: p.horizon,
            stretch: &sc.s[..n],
            length: &sc.len[..n],
            volume: &sc.vol[..n],
            state: &law_state[..n * cx.stride],
            far,
        };
        released.energy = held_by(&**law, fam, node, brk, &mut sc.vol_after)?;
    }
    let sum = |a: [f64; L]| ((a[0] + a[1]) + (a[2] + a[3])) + ((a[4] + a[5]) + (a[6] + a[7]));
    let s_min = smin.iter().cloned().fold(f64::INFINITY, f64::min);
    let s_min = if s_min.is_finite() { s_min } else { 0.0 };
    let f = [sum(fx), sum(fy), sum(fz)];
    Ok((f.map(|x| x / WEIGHT_ONE), s_min, broke, released))
}

/// The energy density [J/m³] that the bonds of `family` flagged in `broken` held (stored
/// and dissipated): the fall of the law's energy of the node when their volumes go to 0,
/// `vol_after` the scratch for those volumes.
fn held_by(
    law: &dyn BondLaw,
    family: NodeBatch<'_>,
    node: &[f64],
    broken: &[u8],
    vol_after: &mut Vec<f64>,
) -> Result<f64, String> {
    let total =
        |e: Option<crate::input::bond_law::LawEnergy>| e.map_or(0.0, |e| e.stored + e.dissipated);
    let before = total(law.energy(&family, node)?);
    vol_after.clear();
    vol_after.extend(
        family
            .volume
            .iter()
            .zip(broken)
            .map(|(&v, &b)| if b != 0 { 0.0 } else { v }),
    );
    let after = total(law.energy(
        &NodeBatch {
            volume: vol_after,
            ..family
        },
        node,
    )?);
    Ok(before - after)
}

/// The PMB bonds of a family (breaking those past their threshold), summed, with the
/// fatiguing bonds' stretch extremes updated: the force, the least live stretch (∞ with
/// none), whether a bond broke and what the broken ones held ([`Released`]).
#[inline(always)]
fn pmb_bonds(
    s_min_i: f64,
    fam: &mut Family<'_>,
    state: &[[f64; 4]],
    s_min_prev: &[f64],
    cx: &GeneralContext<'_>,
    mut extremes: Option<Extremes<'_>>,
    sc: &LawScratch,
) -> ([f64; 3], f64, bool, Released) {
    let n = fam.neighbour.len();
    let mut f = [0.0; 3];
    let mut s_min = f64::INFINITY;
    let mut broke = false;
    let mut released = Released::default();
    let k = cx.kernel;
    for b in 0..n {
        if fam.weight[b] == 0 {
            continue;
        }
        let s = sc.s[b];
        let p = fam.pair[b] as usize;
        if let Some(e) = extremes.as_mut() {
            if e.pair_fatigues[p] {
                e.hi[b] = e.hi[b].max(s);
                e.lo[b] = e.lo[b].min(s);
            }
        }
        if cx.pairs[p].law != 0 {
            continue;
        }
        let (j, w) = (fam.neighbour[b] as usize, fam.weight[b] as f64);
        if s > k.lowest && breaks(s, p, s_min_i, j, s_min_prev, k) {
            // (The scratch's (y_j − y_i) V_j/|y_j − y_i| has the far volume in it.)
            let d = [sc.dx[b], sc.dy[b], sc.dz[b]];
            released.add(
                s,
                p,
                fam.weight[b],
                state[j][3],
                sc.len[b],
                k.c_scaled[p] * s * w,
                d,
                k,
            );
            fam.weight[b] = 0;
            broke = true;
            if !k.acts_while_breaking {
                continue;
            }
        }
        let c = k.c_scaled[p] * s * w;
        f[0] += c * sc.dx[b];
        f[1] += c * sc.dy[b];
        f[2] += c * sc.dz[b];
        s_min = s_min.min(s);
    }
    (f, s_min, broke, released)
}

/// One batch per plugin pair of node `i`'s family, its forces added to `acc` (force,
/// least live stretch, whether a bond broke, what the broken bonds held) and its state
/// written back.
#[inline(always)]
fn law_batches(
    i: usize,
    fam: &mut Family<'_>,
    cx: &GeneralContext<'_>,
    law_state: &mut [f64],
    sc: &mut LawScratch,
    acc: &mut ([f64; 3], f64, bool, Released),
) -> Result<(), String> {
    let n = fam.neighbour.len();
    let (f, s_min, broke, released) = (&mut acc.0, &mut acc.1, &mut acc.2, &mut acc.3);
    // One batch per pair (a law's pairs differ in c and δ), pairs in table order.
    for (pi, p) in cx.pairs.iter().enumerate() {
        if p.law == 0 {
            continue;
        }
        let law = &cx.laws[p.law as usize - 1];
        let (slots, ns) = (law.0.state_slots(), law.0.node_slots());
        let (w, s, len, vol) = (&*fam.weight, &sc.s, &sc.len, &sc.vol);
        let picked = sc.batch.gather(
            0..n,
            |b| w[b] != 0 && fam.pair[b] as usize == pi,
            |b| (s[b], len[b], vol[b]),
            law_state,
            cx.stride,
            slots,
        );
        if !picked {
            continue;
        }
        let own = if ns > 0 { cx.node(i) } else { &[] };
        let at = (cx.node_stride, ns);
        sc.batch
            .gather_nodes(own, |b| fam.neighbour[b] as usize, cx.node_state, at);
        law.0.forces(&mut sc.batch.bond_batch(p))?;
        let mut broke_here = false;
        for (b, st, force, broken) in sc.batch.results(slots) {
            law_state[b * cx.stride..b * cx.stride + slots].copy_from_slice(st);
            let c = force * (fam.weight[b] as f64 / WEIGHT_ONE);
            let d = [sc.dx[b], sc.dy[b], sc.dz[b]];
            if broken {
                fam.weight[b] = 0;
                broke_here = true;
                released.force = [0, 1, 2].map(|k| released.force[k] + c * d[k]);
                if !cx.kernel.acts_while_breaking {
                    continue;
                }
            }
            f[0] += c * d[0];
            f[1] += c * d[1];
            f[2] += c * d[2];
            *s_min = s_min.min(sc.s[b]);
        }
        *broke |= broke_here;
        if broke_here && law.0.knows_energy() {
            let b = &sc.batch;
            released.energy += held_by(
                &*law.0,
                b.node_batch(p, true),
                &b.node,
                &b.broken,
                &mut sc.vol_after,
            )?;
        }
    }
    Ok(())
}

/// A state-based law's node pass for a node at `yi`: its bonds of pair `pi` (`p`, law
/// `law`) to the law's node call, which writes `node`; `law_state` is the family's
/// bond-law state, `stride` slots a bond end. Broken bonds go with volume 0 when the
/// whole family is the pair's, and are left out otherwise.
/// On the kernel's instruction set `isa`, as [`general_family_force`].
pub(crate) fn node_family(isa: Isa, args: NodeArgs<'_>) -> Result<(), String> {
    #[cfg(target_arch = "x86_64")]
    match isa {
        // SAFETY: the kernel takes a path only where the CPU runs it (`Isa::supported`).
        Isa::Avx512 => return unsafe { x86::node_avx512(args) },
        // SAFETY: as above.
        Isa::Avx2 => return unsafe { x86::node_avx2(args) },
        Isa::Portable => {}
    }
    node_body::<false>(args)
}

/// [`node_family`]'s work (`WIDE`: see [`geometry`]).
#[inline(always)]
fn node_body<const WIDE: bool>(
    (yi, fam, state, (pi, p), law, (law_state, stride), node, sc): NodeArgs<'_>,
) -> Result<(), String> {
    geometry::<false, WIDE>(yi, fam, state, sc);
    let n = fam.neighbour.len();
    let slots = law.state_slots();
    // (A fold without early exit: it vectorises, where `all` goes byte by byte.)
    let whole = slots == stride
        && fam
            .pair
            .iter()
            .fold(true, |all, &q| all & (q as usize == pi));
    if whole {
        return law.node(
            &NodeBatch {
                micromodulus: p.micromodulus,
                horizon: p.horizon,
                stretch: &sc.s[..n],
                length: &sc.len[..n],
                volume: &sc.vol[..n],
                state: &law_state[..n * stride],
                far: &[],
            },
            node,
        );
    }
    let (s, len, vol) = (&sc.s, &sc.len, &sc.vol);
    sc.batch.gather(
        0..n,
        |b| fam.weight[b] != 0 && fam.pair[b] as usize == pi,
        |b| (s[b], len[b], vol[b]),
        law_state,
        stride,
        slots,
    );
    law.node(&sc.batch.node_batch(p, false), node)
}
