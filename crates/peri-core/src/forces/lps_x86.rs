//! The LPS loops on AVX-512: the portable lanes of [`super::lps`], eight bonds in one
//! vector, lane for lane the same IEEE-754 operations in the same order (separate multiply
//! and add, never fused), so the sums are the same bits. A group whose bonds are all
//! broken is skipped, as there; the bonds after the last whole group go to the portable
//! code, lane by lane.

use std::arch::x86_64::*;

use super::lps::{group_bit, Layout, LpsClass, LpsContext};
use super::pmb::{all_broken, Family, PairKernel, Sums, LANES};
use super::pmb_x86::{pair_c, past_thresholds};
use crate::model::bonds::family::FIX_SCALE;
use crate::model::bonds::stiffness::FamilySlices;

pub(crate) use super::pmb_x86::MAX_GATHERED_NODES;

/// 1/|ξ| of bonds `base..base + 8`, refined as [`crate::model::bonds::family::refined`].
#[target_feature(enable = "avx512f,avx2")]
#[inline]
pub(crate) unsafe fn inverse_lengths(inv_length: &[f32], inv_fix: &[i8], base: usize) -> __m512d {
    // SAFETY: the loads read the bounds-checked subslices `base..base + 8`.
    unsafe {
        let f = _mm512_cvtps_pd(_mm256_loadu_ps(inv_length[base..base + LANES].as_ptr()));
        let fix = _mm_loadl_epi64(inv_fix[base..base + LANES].as_ptr() as *const __m128i);
        let fix = _mm512_cvtepi32_pd(_mm256_cvtepi8_epi32(fix));
        _mm512_add_pd(
            f,
            _mm512_mul_pd(f, _mm512_mul_pd(fix, _mm512_set1_pd(FIX_SCALE))),
        )
    }
}

/// Weights of bonds `base..base + 8` as f64.
#[target_feature(enable = "avx512f,avx2")]
#[inline]
pub(crate) unsafe fn weights(weight: &[u16], base: usize) -> __m512d {
    // SAFETY: the load reads the bounds-checked subslice `base..base + 8`.
    unsafe {
        let w = _mm_loadu_si128(weight[base..base + LANES].as_ptr() as *const __m128i);
        _mm512_cvtepi32_pd(_mm256_cvtepu16_epi32(w))
    }
}

/// The lanes whose pair is LPS, of bonds `base..base + 8`.
#[inline(always)]
fn lps_lanes(pair: &[u8], lps_pair: &[bool], base: usize) -> __mmask8 {
    let mut m = 0u8;
    for l in 0..LANES {
        m |= (lps_pair[pair[base + l] as usize] as u8) << l;
    }
    m
}

/// Offsets 4·j into the rows of the far ends j of bonds `base..base + 8`.
#[target_feature(enable = "avx512f,avx2")]
#[inline]
pub(crate) unsafe fn row_offsets(neighbour: &[u32], base: usize) -> __m256i {
    // SAFETY: the load reads the bounds-checked subslice `base..base + 8`.
    unsafe {
        let jn = _mm256_loadu_si256(neighbour[base..base + LANES].as_ptr() as *const __m256i);
        _mm256_slli_epi32::<2>(jn)
    }
}

/// Column `o` of the 4-wide rows of `origin` at offsets `j`.
///
/// # Safety
/// Every offset `j + o` must lie inside the rows (not checked).
#[target_feature(enable = "avx512f,avx2")]
#[inline]
unsafe fn column(j: __m256i, o: i32, origin: *const f64) -> __m512d {
    // SAFETY: the caller vouches for the offsets.
    unsafe { _mm512_i32gather_pd::<8>(_mm256_add_epi32(j, _mm256_set1_epi32(o)), origin) }
}

/// The deformed bonds y_j − y_i to the far ends of bonds `base..base + 8` (neighbours
/// `nb`) in `state`, from `yi` (x, y, z broadcast), their far volumes V_j and their
/// lengths, as the portable loops compute them: `([dx, dy, dz], v, r)`. A macro, as
/// [`offsets8`](super::pmb_x86::offsets8) is (called, a function returned its five
/// vectors through memory: an eighth of the LPS fracture bench); the rows are read
/// through bounds-checked indices.
macro_rules! far_ends {
    ($state:expr, $nb:expr, $base:expr, $yi:expr) => {{
        let (d, v, rr) = $crate::forces::pmb_x86::offsets8!($state, $nb, $base, $yi);
        (d, v, ::std::arch::x86_64::_mm512_sqrt_pd(rr))
    }};
}
pub(crate) use far_ends;

/// The whole groups of the LPS force loop (bonds `0..full`), into the lanes of `sums`;
/// the groups ([`group_bit`]s) in which a live bond passed the threshold screen and, where
/// every pair has the same s00 and α, its exact threshold s00 − α max(s_min,i, s_min,j) too
/// (node i's least stretch and every node's, at the last step, in `least`), as `breaks`
/// computes it: in damaged material most groups pass the screen, and the scalar walk of
/// [`super::lps`]'s `break_bonds` then ran for two families in three where few have a bond
/// that breaks; it now walks only the groups returned.
///
/// # Safety
/// The CPU must have AVX-512F and AVX2; `state` and `cx.coef` hold at most
/// [`MAX_GATHERED_NODES`] nodes, `least.1` at least as many as `state`, and every
/// neighbour index of `fam` is below the length of all three (the gathers are not
/// bounds-checked).
#[allow(clippy::too_many_arguments)]
#[target_feature(enable = "avx512f,avx2")]
pub(crate) unsafe fn force_groups<const L: u8>(
    yi: [f64; 4],
    fam: &Family<'_>,
    full: usize,
    state: &[[f64; 4]],
    least: (f64, &[f64]),
    cx: &LpsContext<'_>,
    k: &PairKernel,
    sums: &mut Sums,
) -> u64 {
    // SAFETY: every load and store is of a bounds-checked slice or a local array, but the
    // gathers, which the caller vouches for.
    unsafe {
        let corigin = cx.coef.as_ptr() as *const f64;
        let yi = [yi[0], yi[1], yi[2]].map(|c| _mm512_set1_pd(c));
        let ci = cx.own.map(|c| _mm512_set1_pd(c));
        let (lower, one, zero) = (
            _mm512_set1_pd(k.lowest),
            _mm512_set1_pd(1.0),
            _mm512_setzero_pd(),
        );
        let (mut fx, mut fy, mut fz) = (zero, zero, zero);
        let mut s_min = _mm512_set1_pd(f64::INFINITY);
        let mut past = 0;
        let mut base = 0;
        while base < full {
            if all_broken(fam.weight, base) {
                base += LANES;
                continue;
            }
            let j = row_offsets(fam.neighbour, base);
            let ([dx, dy, dz], v, r) = far_ends!(state, fam.neighbour, base, yi);
            // The far ends' coefficients: two of the row but where both kinds of ω are.
            let cj = if L == Layout::MIXED {
                [0, 1, 2, 3].map(|o| column(j, o, corigin))
            } else {
                [column(j, 0, corigin), column(j, 1, corigin), zero, zero]
            };
            let w = weights(fam.weight, base);
            let inv = inverse_lengths(fam.inv_length, fam.inv_fix, base);
            let lps = lps_lanes(fam.pair, cx.pair, base);
            let ri = _mm512_mul_pd(r, inv);
            let s = _mm512_sub_pd(ri, one);
            let live = _mm512_cmp_pd_mask::<_CMP_NEQ_OQ>(w, zero);
            let screened = _mm512_cmp_pd_mask::<_CMP_GT_OQ>(s, lower) & live;
            let passed = match k.uniform {
                Some(u) => screened & past_thresholds(s, &fam.neighbour[base..], least, u),
                None => screened,
            };
            if passed != 0 {
                past |= group_bit(base);
            }
            let wv = _mm512_mul_pd(w, v);
            // As `t_of::<L>`.
            let sum = |a: usize| _mm512_add_pd(ci[a], cj[a]);
            let (a, b) = (sum(0), sum(1));
            let t = match L {
                Layout::UNIT => _mm512_add_pd(a, _mm512_mul_pd(b, s)),
                Layout::INVERSE => _mm512_add_pd(
                    _mm512_mul_pd(a, inv),
                    _mm512_mul_pd(_mm512_mul_pd(b, inv), s),
                ),
                _ => _mm512_add_pd(
                    _mm512_add_pd(a, _mm512_mul_pd(b, inv)),
                    _mm512_mul_pd(_mm512_add_pd(sum(2), _mm512_mul_pd(sum(3), inv)), s),
                ),
            };
            let f_lps = _mm512_div_pd(_mm512_mul_pd(t, wv), ri);
            // A group of LPS bonds only (almost every one) skips the PMB division.
            let f = if lps == 0xff {
                f_lps
            } else {
                let c = pair_c(fam.pair, base, k.c_table());
                let f_pmb = _mm512_div_pd(_mm512_mul_pd(_mm512_mul_pd(c, s), wv), r);
                _mm512_mask_blend_pd(lps, f_pmb, f_lps)
            };
            let f = _mm512_maskz_mov_pd(live, f);
            fx = _mm512_add_pd(fx, _mm512_mul_pd(f, dx));
            fy = _mm512_add_pd(fy, _mm512_mul_pd(f, dy));
            fz = _mm512_add_pd(fz, _mm512_mul_pd(f, dz));
            // min(s, s_min) keeps s_min where s is NaN, as f64::min does.
            s_min = _mm512_mask_blend_pd(live, s_min, _mm512_min_pd(s, s_min));
            base += LANES;
        }
        _mm512_storeu_pd(sums.fx.as_mut_ptr(), fx);
        _mm512_storeu_pd(sums.fy.as_mut_ptr(), fy);
        _mm512_storeu_pd(sums.fz.as_mut_ptr(), fz);
        _mm512_storeu_pd(sums.s_min.as_mut_ptr(), s_min);
        past
    }
}

/// The whole groups of the dilatation sum (bonds `0..full`): per lane Σ ω ξ² s w V over the
/// live LPS bonds.
///
/// # Safety
/// As [`force_groups`], for `state`.
#[target_feature(enable = "avx512f,avx2")]
pub(crate) unsafe fn dilatation_groups(
    yi: [f64; 4],
    lc: &LpsClass,
    fam: &FamilySlices<'_>,
    full: usize,
    state: &[[f64; 4]],
    lps_pair: &[bool],
) -> [f64; LANES] {
    // SAFETY: as in `force_groups`.
    unsafe {
        let yi = [yi[0], yi[1], yi[2]].map(|c| _mm512_set1_pd(c));
        let (p, q, one, zero) = (
            _mm512_set1_pd(lc.p),
            _mm512_set1_pd(lc.q),
            _mm512_set1_pd(1.0),
            _mm512_setzero_pd(),
        );
        let mut acc = zero;
        let mut base = 0;
        while base < full {
            if all_broken(fam.weight, base) {
                base += LANES;
                continue;
            }
            let (_, v, r) = far_ends!(state, fam.neighbour, base, yi);
            let w = weights(fam.weight, base);
            let inv = inverse_lengths(fam.inv_length, fam.inv_fix, base);
            let s = _mm512_sub_pd(_mm512_mul_pd(r, inv), one);
            let om = _mm512_add_pd(p, _mm512_mul_pd(q, inv));
            let term = _mm512_mul_pd(
                _mm512_mul_pd(
                    _mm512_div_pd(_mm512_mul_pd(om, s), _mm512_mul_pd(inv, inv)),
                    w,
                ),
                v,
            );
            let live =
                _mm512_cmp_pd_mask::<_CMP_NEQ_OQ>(w, zero) & lps_lanes(fam.pair, lps_pair, base);
            acc = _mm512_add_pd(acc, _mm512_maskz_mov_pd(live, term));
            base += LANES;
        }
        let mut out = [0.0; LANES];
        _mm512_storeu_pd(out.as_mut_ptr(), acc);
        out
    }
}
