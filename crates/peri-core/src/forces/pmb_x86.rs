//! The PMB bond groups on x86-64 vector units: the portable `groups` of [`super::pmb`],
//! lane for lane. Each lane does the same IEEE-754 operations in the same order (separate
//! multiply and add, never fused), so the sums are the same bits.
//!
//! A node's `[x, y, z, V]` is one 256-bit row; four rows transposed give the x, y, z and
//! V of four bonds.

use std::arch::x86_64::*;

use super::pmb::{all_broken, End, Family, PairKernel, Pending, Sums, LANES};
use crate::model::bonds::family::FIX_SCALE;

/// x, y, z and V of bonds `b..b + 4` as four vectors.
#[target_feature(enable = "avx2")]
#[inline]
unsafe fn rows(state: &[[f64; 4]], nb: &[u32], b: usize) -> [__m256d; 4] {
    // SAFETY: each row is 4 f64 read through a bounds-checked index.
    unsafe {
        let r0 = _mm256_loadu_pd(state[nb[b] as usize].as_ptr());
        let r1 = _mm256_loadu_pd(state[nb[b + 1] as usize].as_ptr());
        let r2 = _mm256_loadu_pd(state[nb[b + 2] as usize].as_ptr());
        let r3 = _mm256_loadu_pd(state[nb[b + 3] as usize].as_ptr());
        let t0 = _mm256_unpacklo_pd(r0, r1); // x0 x1 z0 z1
        let t1 = _mm256_unpackhi_pd(r0, r1); // y0 y1 V0 V1
        let t2 = _mm256_unpacklo_pd(r2, r3); // x2 x3 z2 z3
        let t3 = _mm256_unpackhi_pd(r2, r3); // y2 y3 V2 V3
        [
            _mm256_permute2f128_pd(t0, t2, 0x20),
            _mm256_permute2f128_pd(t1, t3, 0x20),
            _mm256_permute2f128_pd(t0, t2, 0x31),
            _mm256_permute2f128_pd(t1, t3, 0x31),
        ]
    }
}

/// Weight (as f64), 1/|ξ| (refined, as [`refined`]) and c of bonds `b..b + 4`.
///
/// [`refined`]: crate::model::bonds::family::refined
#[target_feature(enable = "avx2")]
#[inline]
unsafe fn bond_data(fam: &Family<'_>, k: &PairKernel, b: usize) -> [__m256d; 3] {
    // SAFETY: the loads read the bounds-checked subslices `b..b + 4`; the gather, the
    // table at offsets below 256.
    unsafe {
        let w = _mm_loadl_epi64(fam.weight[b..b + 4].as_ptr() as *const __m128i);
        let f = _mm256_cvtps_pd(_mm_loadu_ps(fam.inv_length[b..b + 4].as_ptr()));
        let fix = fam.inv_fix[b..b + 4].as_ptr() as *const i32;
        let fix = _mm256_cvtepi32_pd(_mm_cvtepi8_epi32(_mm_cvtsi32_si128(fix.read_unaligned())));
        let fix = _mm256_mul_pd(fix, _mm256_set1_pd(FIX_SCALE));
        // The pairs' c gathered by pair number (a `u8`, so inside the 256 of the table).
        let p = fam.pair[b..b + 4].as_ptr() as *const i32;
        let p = _mm_cvtepu8_epi32(_mm_cvtsi32_si128(p.read_unaligned()));
        [
            _mm256_cvtepi32_pd(_mm_cvtepu16_epi32(w)),
            _mm256_add_pd(f, _mm256_mul_pd(f, fix)),
            _mm256_i32gather_pd::<8>(k.c_table().as_ptr(), p),
        ]
    }
}

/// [`Pending::settle`] with the exact thresholds four lanes at a time.
///
/// # Safety
/// The CPU must have AVX2.
#[target_feature(enable = "avx2")]
unsafe fn settle_avx2(
    pending: &mut Pending,
    n: usize,
    at: End<'_>,
    fam: &mut Family<'_>,
    k: &PairKernel,
    sums: &mut Sums,
) -> bool {
    let (s_min_i, s_min_prev) = (at.1, at.3);
    pending.settle(n, at, fam, k, sums, |s, nb, (s00, alpha)| {
        let mut exact = 0;
        for h in 0..2 {
            let far = |l: usize| s_min_prev[nb[4 * h + l] as usize];
            let far = _mm256_set_pd(far(3), far(2), far(1), far(0));
            let most = _mm256_max_pd(far, _mm256_set1_pd(s_min_i));
            let thr = _mm256_sub_pd(
                _mm256_set1_pd(s00),
                _mm256_mul_pd(_mm256_set1_pd(alpha), most),
            );
            // SAFETY: the four stretches of half h lie inside `s`.
            let sh = unsafe { _mm256_loadu_pd(s.as_ptr().add(4 * h)) };
            let over = _mm256_cmp_pd::<_CMP_GT_OQ>(sh, thr);
            exact |= _mm256_movemask_pd(over) << (4 * h);
        }
        exact as u8
    })
}

/// [`Pending::settle`] with the exact thresholds eight lanes at a time, the far ends'
/// least stretches gathered.
///
/// # Safety
/// The CPU must have AVX-512F and AVX2, and every neighbour index of `fam` must be below
/// `s_min_prev.len()` (the gather is not bounds-checked).
#[target_feature(enable = "avx512f,avx2")]
unsafe fn settle_avx512(
    pending: &mut Pending,
    n: usize,
    at: End<'_>,
    fam: &mut Family<'_>,
    k: &PairKernel,
    sums: &mut Sums,
) -> bool {
    let least = (at.1, at.3);
    pending.settle(n, at, fam, k, sums, |s, nb, uniform| {
        // SAFETY: the load reads `s`; every neighbour is below s_min_prev's length (the
        // caller's to vouch for).
        unsafe { past_thresholds(_mm512_loadu_pd(s.as_ptr()), nb, least, uniform) }
    })
}

/// The lanes of stretches `s` past their exact thresholds s00 − α max(s_min,i, s_min,j),
/// as `breaks` computes them, for the eight bonds to neighbours `nb`: `least` holds node
/// i's least stretch and every node's at the last step (the far ends' gathered), `uniform`
/// the s00 and α every pair has.
///
/// # Safety
/// The CPU must have AVX-512F and AVX2, and the first eight of `nb` must be below
/// `least.1.len()` (the gather is not bounds-checked).
#[target_feature(enable = "avx512f,avx2")]
#[inline]
pub(crate) unsafe fn past_thresholds(
    s: __m512d,
    nb: &[u32],
    (s_min_i, s_min_prev): (f64, &[f64]),
    (s00, alpha): (f64, f64),
) -> u8 {
    // SAFETY: the load reads the bounds-checked subslice of eight neighbours; the gather,
    // s_min_prev below its length (the caller's to vouch for).
    unsafe {
        let jn = _mm256_loadu_si256(nb[..LANES].as_ptr() as *const __m256i);
        let far = _mm512_i32gather_pd::<8>(jn, s_min_prev.as_ptr());
        let most = _mm512_max_pd(far, _mm512_set1_pd(s_min_i));
        let thr = _mm512_sub_pd(
            _mm512_set1_pd(s00),
            _mm512_mul_pd(_mm512_set1_pd(alpha), most),
        );
        _mm512_cmp_pd_mask::<_CMP_GT_OQ>(s, thr)
    }
}

/// The portable `groups` with AVX2: lanes 0–3 and 4–7 of each group in two vectors.
///
/// # Safety
/// The CPU must have AVX2.
#[allow(clippy::too_many_arguments)]
#[target_feature(enable = "avx2")]
pub(crate) unsafe fn groups_avx2(
    yi: [f64; 4],
    s_min_i: f64,
    fam: &mut Family<'_>,
    full: usize,
    state: &[[f64; 4]],
    s_min_prev: &[f64],
    k: &PairKernel,
    sums: &mut Sums,
) -> bool {
    // SAFETY: every load and store is of a bounds-checked slice or a local array.
    unsafe {
        let (xi, yi_, zi) = (
            _mm256_set1_pd(yi[0]),
            _mm256_set1_pd(yi[1]),
            _mm256_set1_pd(yi[2]),
        );
        let (lower, one, zero) = (
            _mm256_set1_pd(k.lowest),
            _mm256_set1_pd(1.0),
            _mm256_setzero_pd(),
        );
        let mut fx = [zero; 2];
        let mut fy = [zero; 2];
        let mut fz = [zero; 2];
        let mut s_min = [_mm256_set1_pd(f64::INFINITY); 2];
        let (mut broke, mut pending, mut n) = (false, Pending::new(), 0);
        let mut base = 0;
        while base < full {
            if all_broken(fam.weight, base) {
                base += LANES;
                continue;
            }
            let mut s = [zero; 2];
            let mut past = 0;
            let mut parts = [[zero; 8]; 2];
            for h in 0..2 {
                let b = base + 4 * h;
                let [x, y, z, v] = rows(state, fam.neighbour, b);
                let [w, inv, c] = bond_data(fam, k, b);
                let (dx, dy, dz) = (
                    _mm256_sub_pd(x, xi),
                    _mm256_sub_pd(y, yi_),
                    _mm256_sub_pd(z, zi),
                );
                let rr = _mm256_add_pd(
                    _mm256_add_pd(_mm256_mul_pd(dx, dx), _mm256_mul_pd(dy, dy)),
                    _mm256_mul_pd(dz, dz),
                );
                let r = _mm256_sqrt_pd(rr);
                s[h] = _mm256_sub_pd(_mm256_mul_pd(r, inv), one);
                let live = _mm256_cmp_pd::<_CMP_NEQ_OQ>(w, zero);
                let over = _mm256_cmp_pd::<_CMP_GT_OQ>(s[h], lower);
                past |= _mm256_movemask_pd(_mm256_and_pd(over, live)) << (4 * h);
                parts[h] = [dx, dy, dz, v, live, c, r, w];
            }
            let slot = pending.slot(n);
            _mm256_storeu_pd(slot, s[0]);
            _mm256_storeu_pd(slot.add(4), s[1]);
            if pending.keep(&mut n, base, past as u8) {
                let at = (yi, s_min_i, state, s_min_prev);
                broke |= settle_avx2(&mut pending, n, at, fam, k, sums);
                n = 0;
            }
            for h in 0..2 {
                let [dx, dy, dz, v, live, c, r, w] = parts[h];
                let f = _mm256_div_pd(
                    _mm256_mul_pd(_mm256_mul_pd(_mm256_mul_pd(c, s[h]), w), v),
                    r,
                );
                fx[h] = _mm256_add_pd(fx[h], _mm256_mul_pd(f, dx));
                fy[h] = _mm256_add_pd(fy[h], _mm256_mul_pd(f, dy));
                fz[h] = _mm256_add_pd(fz[h], _mm256_mul_pd(f, dz));
                // min(s, s_min) keeps s_min where s is NaN, as f64::min does.
                s_min[h] = _mm256_blendv_pd(s_min[h], _mm256_min_pd(s[h], s_min[h]), live);
            }
            base += LANES;
        }
        broke |= settle_avx2(
            &mut pending,
            n,
            (yi, s_min_i, state, s_min_prev),
            fam,
            k,
            sums,
        );
        for h in 0..2 {
            _mm256_storeu_pd(sums.fx.as_mut_ptr().add(4 * h), fx[h]);
            _mm256_storeu_pd(sums.fy.as_mut_ptr().add(4 * h), fy[h]);
            _mm256_storeu_pd(sums.fz.as_mut_ptr().add(4 * h), fz[h]);
            _mm256_storeu_pd(sums.s_min.as_mut_ptr().add(4 * h), s_min[h]);
        }
        broke
    }
}

/// The offsets y_j − y_i to the far ends of bonds (or contact candidates) `b..b + 8`
/// (neighbours `nb`, a `&[u32]`) in `state` (`&[[f64; 4]]`) from `yi` (x, y, z
/// broadcast, `[__m512d; 3]`), their far volumes V_j and their squared lengths
/// (x² + y²) + z², as the portable loops compute them: `([dx, dy, dz], v, rr)`. The rows
/// of bonds 0 and 2, 1 and 3, 4 and 6, 5 and 7 are loaded side by side, transposed
/// within 128-bit lanes and put in order (eight loads and eight shuffles, where four
/// gathers cost more).
///
/// A macro, not a function: a `#[target_feature]` function cannot be forced inline, and
/// called, it returns its five vectors through memory (a tenth of the fracture bench's
/// time went to that call). Expand it only where AVX-512F and AVX2 are enabled, inside
/// `unsafe`; each row is read through a bounds-checked index. The form
/// `offsets8!(rows ROW, yi)` takes the rows from `ROW(l)` (a closure giving bond l's row
/// as an `__m256d`) instead.
macro_rules! offsets8 {
    ($state:expr, $nb:expr, $b:expr, $yi:expr) => {{
        use ::std::arch::x86_64::_mm256_loadu_pd as load;
        let (state, nb, b): (&[[f64; 4]], &[u32], usize) = ($state, $nb, $b);
        $crate::forces::pmb_x86::offsets8!(rows |l: usize| load(state[nb[b + l] as usize].as_ptr()), $yi)
    }};
    (rows $row:expr, $yi:expr) => {{
        use ::std::arch::x86_64::*;
        let (row, yi): (_, [__m512d; 3]) = ($row, $yi);
        let pair =
            |l: usize, m: usize| _mm512_insertf64x4::<1>(_mm512_castpd256_pd512(row(l)), row(m));
        let (z0, z1, z2, z3) = (pair(0, 2), pair(1, 3), pair(4, 6), pair(5, 7));
        let t0 = _mm512_unpacklo_pd(z0, z1); // x0 x1 z0 z1 | x2 x3 z2 z3
        let t1 = _mm512_unpackhi_pd(z0, z1); // y0 y1 V0 V1 | y2 y3 V2 V3
        let t2 = _mm512_unpacklo_pd(z2, z3); // x4 x5 z4 z5 | x6 x7 z6 z7
        let t3 = _mm512_unpackhi_pd(z2, z3); // y4 y5 V4 V5 | y6 y7 V6 V7
        const EVEN: i32 = 0b10_00_10_00;
        const ODD: i32 = 0b11_01_11_01;
        let x = _mm512_shuffle_f64x2::<EVEN>(t0, t2);
        let y = _mm512_shuffle_f64x2::<EVEN>(t1, t3);
        let z = _mm512_shuffle_f64x2::<ODD>(t0, t2);
        let v = _mm512_shuffle_f64x2::<ODD>(t1, t3);
        let d = [
            _mm512_sub_pd(x, yi[0]),
            _mm512_sub_pd(y, yi[1]),
            _mm512_sub_pd(z, yi[2]),
        ];
        let rr = _mm512_add_pd(
            _mm512_add_pd(_mm512_mul_pd(d[0], d[0]), _mm512_mul_pd(d[1], d[1])),
            _mm512_mul_pd(d[2], d[2]),
        );
        (d, v, rr)
    }};
}
pub(crate) use offsets8;

/// c / WEIGHT_ONE of bonds `base..base + 8` gathered from the pairs' table by their pair
/// numbers (which, being `u8`, all lie in it).
#[target_feature(enable = "avx512f,avx2")]
#[inline]
pub(crate) unsafe fn pair_c(pair: &[u8], base: usize, table: &[f64; 256]) -> __m512d {
    // SAFETY: the load reads the bounds-checked subslice `base..base + 8`, and the gather
    // offsets are below 256.
    unsafe {
        let p = _mm_loadl_epi64(pair[base..base + LANES].as_ptr() as *const __m128i);
        _mm512_i32gather_pd::<8>(_mm256_cvtepu8_epi32(p), table.as_ptr())
    }
}

/// The most nodes (owned and ghosts) the AVX-512 paths can gather from: the i32 offsets
/// 4·j + 3 of a row's last column (the LPS coefficients) must not overflow. The PMB
/// path reads the state rows at j by plain loads and gathers only s_min, at j.
pub(crate) const MAX_GATHERED_NODES: usize = (i32::MAX as usize - 3) / 4;

/// The portable `groups` with AVX-512F: a whole group of 8 bonds in one vector.
///
/// # Safety
/// The CPU must have AVX-512F and AVX2; `state` holds at most [`MAX_GATHERED_NODES`]
/// nodes, `s_min_prev` at least as many as `state`, and every neighbour index of `fam` is
/// below `state.len()` (so the rows' loads and the gather of s_min, neither of them
/// bounds-checked, read inside `state` and `s_min_prev`).
#[allow(clippy::too_many_arguments)]
#[target_feature(enable = "avx512f,avx2")]
pub(crate) unsafe fn groups_avx512(
    yi: [f64; 4],
    s_min_i: f64,
    fam: &mut Family<'_>,
    full: usize,
    state: &[[f64; 4]],
    s_min_prev: &[f64],
    k: &PairKernel,
    sums: &mut Sums,
) -> bool {
    // SAFETY: every load and store is of a bounds-checked slice or a local array.
    unsafe {
        let y = [0, 1, 2].map(|c| _mm512_set1_pd(yi[c]));
        let (lower, one, zero) = (
            _mm512_set1_pd(k.lowest),
            _mm512_set1_pd(1.0),
            _mm512_setzero_pd(),
        );
        let c_table = k.c_table();
        let (mut fx, mut fy, mut fz) = (zero, zero, zero);
        let mut s_min = _mm512_set1_pd(f64::INFINITY);
        let (mut broke, mut pending, mut n) = (false, Pending::new(), 0);
        let mut base = 0;
        while base < full {
            if all_broken(fam.weight, base) {
                base += LANES;
                continue;
            }
            let nb: &[u32; LANES] = fam.neighbour[base..base + LANES].try_into().unwrap();
            // The rows unchecked: every neighbour index is below state.len() (as above).
            let row = |l: usize| _mm256_loadu_pd(state.get_unchecked(nb[l] as usize).as_ptr());
            let ([dx, dy, dz], v, rr) = offsets8!(rows row, y);
            let w = _mm_loadu_si128(fam.weight[base..base + LANES].as_ptr() as *const __m128i);
            let w = _mm512_cvtepi32_pd(_mm256_cvtepu16_epi32(w));
            let f = _mm512_cvtps_pd(_mm256_loadu_ps(fam.inv_length[base..base + LANES].as_ptr()));
            let fix = _mm_loadl_epi64(fam.inv_fix[base..base + LANES].as_ptr() as *const __m128i);
            let fix = _mm512_cvtepi32_pd(_mm256_cvtepi8_epi32(fix));
            let fix = _mm512_mul_pd(fix, _mm512_set1_pd(FIX_SCALE));
            let inv = _mm512_add_pd(f, _mm512_mul_pd(f, fix));
            let c = pair_c(fam.pair, base, c_table);
            let r = _mm512_sqrt_pd(rr);
            let s = _mm512_sub_pd(_mm512_mul_pd(r, inv), one);
            let live = _mm512_cmp_pd_mask::<_CMP_NEQ_OQ>(w, zero);
            let past = _mm512_cmp_pd_mask::<_CMP_GT_OQ>(s, lower) & live;
            _mm512_storeu_pd(pending.slot(n), s);
            if pending.keep(&mut n, base, past) {
                let at = (yi, s_min_i, state, s_min_prev);
                broke |= settle_avx512(&mut pending, n, at, fam, k, sums);
                n = 0;
            }
            let f = _mm512_div_pd(_mm512_mul_pd(_mm512_mul_pd(_mm512_mul_pd(c, s), w), v), r);
            fx = _mm512_add_pd(fx, _mm512_mul_pd(f, dx));
            fy = _mm512_add_pd(fy, _mm512_mul_pd(f, dy));
            fz = _mm512_add_pd(fz, _mm512_mul_pd(f, dz));
            // min(s, s_min) keeps s_min where s is NaN, as f64::min does.
            s_min = _mm512_mask_blend_pd(live, s_min, _mm512_min_pd(s, s_min));
            base += LANES;
        }
        broke |= settle_avx512(
            &mut pending,
            n,
            (yi, s_min_i, state, s_min_prev),
            fam,
            k,
            sums,
        );
        _mm512_storeu_pd(sums.fx.as_mut_ptr(), fx);
        _mm512_storeu_pd(sums.fy.as_mut_ptr(), fy);
        _mm512_storeu_pd(sums.fz.as_mut_ptr(), fz);
        _mm512_storeu_pd(sums.s_min.as_mut_ptr(), s_min);
        broke
    }
}
