//! Sorting the few candidates a node finds in a list build (16 on average in the fracture
//! bench's debris, 27 in an intact lattice): on AVX-512, up to 32 keys go through a bitonic
//! network held in two vector registers, with no branch on the keys, where the library's
//! sort spent about 110 ns a node on its compares and moves. The order is the same: keys
//! ascending (equal keys are equal, so stability cannot show).

use crate::forces::isa::Isa;

/// The most keys the network sorts; longer runs take the library's sort.
const NETWORK: usize = 32;

/// Sorts `keys` ascending, on the path `isa` names.
#[inline]
pub(crate) fn sort_keys(keys: &mut [u32], isa: Isa) {
    #[cfg(target_arch = "x86_64")]
    if isa == Isa::Avx512 && keys.len() <= NETWORK {
        // SAFETY: the kernel holds the AVX-512 path only once the CPU was found to have it.
        unsafe { x86::sort32(keys) };
        return;
    }
    let _ = isa;
    keys.sort_unstable();
}

#[cfg(target_arch = "x86_64")]
mod x86 {
    use std::arch::x86_64::*;

    /// Lane l's partner l ^ j in a compare-exchange at distance j.
    const fn partners(j: u32) -> [u32; 16] {
        let mut p = [0; 16];
        let mut l = 0;
        while l < 16 {
            p[l] = l as u32 ^ j;
            l += 1;
        }
        p
    }

    /// The lanes that keep the smaller of their pair at distance j, in blocks of k sorted
    /// ascending where l & k is 0 and descending elsewhere (k = 16: all ascending).
    const fn keeps_min(k: u32, j: u32) -> u16 {
        let mut m = 0u16;
        let mut l = 0u32;
        while l < 16 {
            if ((l & j) == 0) == ((l & k) == 0) {
                m |= 1 << l;
            }
            l += 1;
        }
        m
    }

    /// The steps (k, j) of the bitonic network on 16 lanes.
    const STEPS: [(u32, u32); 10] = [
        (2, 1),
        (4, 2),
        (4, 1),
        (8, 4),
        (8, 2),
        (8, 1),
        (16, 8),
        (16, 4),
        (16, 2),
        (16, 1),
    ];

    /// One compare-exchange of every lane with its partner at distance j.
    #[target_feature(enable = "avx512f")]
    #[inline]
    fn exchange(v: __m512i, k: u32, j: u32) -> __m512i {
        let p = partners(j);
        // SAFETY: the load reads a local array of 16 u32.
        let index = unsafe { _mm512_loadu_si512(p.as_ptr() as *const _) };
        let other = _mm512_permutexvar_epi32(index, v);
        let (lo, hi) = (_mm512_min_epu32(v, other), _mm512_max_epu32(v, other));
        _mm512_mask_blend_epi32(keeps_min(k, j), hi, lo)
    }

    /// 16 keys ascending.
    #[target_feature(enable = "avx512f")]
    #[inline]
    fn sort16(mut v: __m512i) -> __m512i {
        for (k, j) in STEPS {
            v = exchange(v, k, j);
        }
        v
    }

    /// Sorts up to 32 keys ascending: the lanes past them are u32::MAX, which sort last.
    ///
    /// # Safety
    /// The CPU must have AVX-512F, and `keys` hold at most 32.
    #[target_feature(enable = "avx512f")]
    pub(super) unsafe fn sort32(keys: &mut [u32]) {
        let n = keys.len();
        debug_assert!(n <= 32);
        let lanes = |k: usize| ((1u32 << k.min(16)) - 1) as u16;
        let (m0, m1) = (lanes(n), lanes(n.saturating_sub(16)));
        let top = _mm512_set1_epi32(-1);
        let at = keys.as_mut_ptr() as *mut i32;
        // SAFETY: the masked loads and stores touch only the first n keys.
        unsafe {
            let a = sort16(_mm512_mask_loadu_epi32(top, m0, at));
            if n <= 16 {
                _mm512_mask_storeu_epi32(at, m0, a);
                return;
            }
            let b = sort16(_mm512_mask_loadu_epi32(top, m1, at.add(16)));
            // a ascending against b descending: the smaller of each pair are the 16
            // smallest keys, in a bitonic run, and the larger the rest.
            let reverse = partners(15);
            let b = _mm512_permutexvar_epi32(_mm512_loadu_si512(reverse.as_ptr() as *const _), b);
            let (mut lo, mut hi) = (_mm512_min_epu32(a, b), _mm512_max_epu32(a, b));
            for j in [8, 4, 2, 1] {
                lo = exchange(lo, 16, j);
                hi = exchange(hi, 16, j);
            }
            _mm512_storeu_si512(at as *mut _, lo);
            _mm512_mask_storeu_epi32(at.add(16), m1, hi);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sorts_as_the_library_does_on_every_path_and_length() {
        let mut rnd = super::super::uniform(4242);
        for isa in Isa::available() {
            for n in 0..=70 {
                for round in 0..20 {
                    // Few distinct keys in some rounds (ties), any u32 in others.
                    let range = [4.0, 7000.0, 4.3e9][round % 3];
                    let keys: Vec<u32> = (0..n).map(|_| (rnd() * range) as u32).collect();
                    let mut want = keys.clone();
                    want.sort_unstable();
                    let mut got = keys.clone();
                    sort_keys(&mut got, isa);
                    assert_eq!(got, want, "{isa}, {n} keys: {keys:?}");
                }
            }
            // Already sorted, reversed, and the largest key itself.
            for n in [16, 17, 31, 32] {
                let up: Vec<u32> = (0..n as u32).collect();
                let mut down: Vec<u32> = up.iter().rev().copied().collect();
                sort_keys(&mut down, isa);
                assert_eq!(down, up, "{isa}");
                let mut tops = vec![u32::MAX; n];
                tops[0] = 3;
                sort_keys(&mut tops, isa);
                assert_eq!(tops[n - 1], u32::MAX);
                assert_eq!(tops[0], 3, "{isa}");
            }
        }
    }
}
