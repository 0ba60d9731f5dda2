//! An exact sum of f64 values whose result does not depend on their order or grouping:
//! the reduction that makes distributed runs give one process's bits (seed §4; issue 9).
//! Partial sums of any split of the values, merged in any order, give the same sum.
//!
//! Every finite double is an integer multiple of 2⁻¹⁰⁷⁴, so an integer counted in units
//! of 2⁻¹⁰⁷⁴ can hold any sum of them exactly. The integer is kept in 32-bit limbs stored
//! in i64s (room for 2³⁰ additions between carries). [`ExactSum::value`] brings the limbs to
//! their one canonical form, so the double it returns depends only on the exact sum.

/// Limbs of 32 bits from 2⁻¹⁰⁷⁴ past the largest double (2¹⁰²⁴), with headroom.
const LIMBS: usize = (1074 + 1024) / 32 + 4;

/// Additions between carry propagations (each adds < 2³² to a limb).
const BETWEEN_CARRIES: u32 = 1 << 30;

/// An exact accumulator of doubles.
#[derive(Clone, PartialEq, Eq)]
pub struct ExactSum {
    limb: [i64; LIMBS],
    pending: u32,
    /// Set once a NaN or an infinity is added: the sum is then NaN.
    not_finite: bool,
    /// Whether anything but zeros was added since the last clear.
    touched: bool,
}

impl Default for ExactSum {
    fn default() -> Self {
        Self::new()
    }
}

impl std::fmt::Debug for ExactSum {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "ExactSum({:e})", self.value())
    }
}

impl ExactSum {
    /// Zero.
    pub fn new() -> Self {
        Self {
            limb: [0; LIMBS],
            pending: 0,
            not_finite: false,
            touched: false,
        }
    }

    /// Adds `x` exactly.
    pub fn add(&mut self, x: f64) {
        self.touched |= x != 0.0;
        if !x.is_finite() {
            self.not_finite = true;
            return;
        }
        if x == 0.0 {
            return;
        }
        let bits = x.to_bits();
        let exp = ((bits >> 52) & 0x7ff) as usize;
        let frac = bits & ((1u64 << 52) - 1);
        // x = m · 2^(pos − 1074), m < 2⁵³.
        let (m, pos) = if exp == 0 {
            (frac, 0)
        } else {
            (frac | (1u64 << 52), exp - 1)
        };
        let (k, shift) = (pos / 32, pos % 32);
        let wide = (m as u128) << shift;
        let parts = [
            (wide & 0xffff_ffff) as i64,
            ((wide >> 32) & 0xffff_ffff) as i64,
            (wide >> 64) as i64,
        ];
        let negative = bits >> 63 == 1;
        for (d, &p) in parts.iter().enumerate() {
            if negative {
                self.limb[k + d] -= p;
            } else {
                self.limb[k + d] += p;
            }
        }
        self.pending += 1;
        if self.pending >= BETWEEN_CARRIES {
            self.carry();
        }
    }

    /// Adds another accumulator's sum.
    pub fn merge(&mut self, other: &ExactSum) {
        self.carry();
        let mut o = other.clone();
        o.carry();
        for (a, b) in self.limb.iter_mut().zip(o.limb) {
            *a += b;
        }
        self.not_finite |= o.not_finite;
        self.touched |= o.touched;
        self.carry();
    }

    /// Integers in the form [`ExactSum::export`] writes: the limbs, then the count of
    /// non-finite values.
    pub const PARTS: usize = LIMBS + 1;

    /// Writes the sum as [`ExactSum::PARTS`] integers into `out`, in the canonical form;
    /// integer sums of such exports over processes (an MPI allreduce) import back into
    /// the sum of the accumulators.
    pub fn export(&self, out: &mut [i64]) {
        let mut s = self.clone();
        s.carry();
        out[..LIMBS].copy_from_slice(&s.limb);
        out[LIMBS] = s.not_finite as i64;
    }

    /// The accumulator holding what `parts` (written by [`ExactSum::export`], or summed
    /// exports) stand for.
    pub fn import(parts: &[i64]) -> Self {
        let mut s = Self::new();
        s.limb.copy_from_slice(&parts[..LIMBS]);
        s.not_finite = parts[LIMBS] != 0;
        s.touched = true;
        s.carry();
        s
    }

    /// Whether anything but zeros was added (or merged in) since the accumulator was
    /// made or cleared: when not, it is zero.
    pub fn touched(&self) -> bool {
        self.touched
    }

    /// Empties the accumulator.
    pub fn clear(&mut self) {
        self.limb = [0; LIMBS];
        self.pending = 0;
        self.not_finite = false;
        self.touched = false;
    }

    /// Brings every limb but the last into [0, 2³²), the last carrying the sign: the one
    /// form of the integer.
    fn carry(&mut self) {
        for i in 0..LIMBS - 1 {
            let c = self.limb[i] >> 32;
            self.limb[i] -= c << 32;
            self.limb[i + 1] += c;
        }
        self.pending = 0;
    }

    /// The sum, rounded to a double (NaN once a non-finite value was added). Depends only
    /// on the exact sum, not on how it was reached.
    pub fn value(&self) -> f64 {
        if self.not_finite {
            return f64::NAN;
        }
        let mut s = self.clone();
        s.carry();
        let negative = s.limb[LIMBS - 1] < 0;
        if negative {
            // Two's complement over the limbs: the magnitude, in canonical form again.
            for l in s.limb.iter_mut() {
                *l = -*l;
            }
            s.carry();
        }
        let Some(top) = (0..LIMBS).rev().find(|&i| s.limb[i] != 0) else {
            return 0.0;
        };
        // The three highest limbs hold 64+ significant bits: summed from the top, the
        // rounding error is far below an ulp of the result; lower limbs cannot change it
        // by more than that.
        let mut v = 0.0;
        for i in (top.saturating_sub(3)..=top).rev() {
            v += s.limb[i] as f64 * pow2(32 * (i as i32 - top as i32));
        }
        let v = scale(v, 32 * top as i32 - 1074);
        if negative {
            -v
        } else {
            v
        }
    }
}

/// 2^e for −1022 ≤ e ≤ 1023, exactly.
fn pow2(e: i32) -> f64 {
    f64::from_bits(((e + 1023) as u64) << 52)
}

/// x · 2^e without overflow or underflow on the way (one rounding at the end, if the
/// result is subnormal).
fn scale(mut x: f64, mut e: i32) -> f64 {
    while e > 1000 {
        x *= pow2(1000);
        e -= 1000;
    }
    while e < -1000 {
        x *= pow2(-1000);
        e += 1000;
    }
    x * pow2(e)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sum(xs: &[f64]) -> f64 {
        let mut s = ExactSum::new();
        xs.iter().for_each(|&x| s.add(x));
        s.value()
    }

    /// Values over 40 decades with both signs, from a fixed xorshift sequence.
    fn values(n: usize) -> Vec<f64> {
        let mut seed = 0x2545_f491_4f6c_dd1du64;
        (0..n)
            .map(|_| {
                seed ^= seed << 13;
                seed ^= seed >> 7;
                seed ^= seed << 17;
                let u = (seed >> 11) as f64 / (1u64 << 53) as f64;
                let e = ((seed >> 3) % 40) as i32 - 20;
                (u - 0.5) * 10f64.powi(e)
            })
            .collect()
    }

    #[test]
    fn cancellation_is_exact() {
        assert_eq!(sum(&[1e20, 1.0, -1e20]), 1.0);
        assert_eq!(sum(&[1e300, 1e-300, -1e300]), 1e-300);
        assert_eq!(
            sum(&[f64::MIN_POSITIVE / 4.0, -f64::MIN_POSITIVE / 4.0]),
            0.0
        );
        assert_eq!(sum(&[-2.5, 1.0]), -1.5);
        assert_eq!(sum(&[f64::MAX, -f64::MAX, 3.0]), 3.0);
        assert!(sum(&[1.0, f64::NAN]).is_nan());
        assert!(sum(&[f64::INFINITY]).is_nan());
        assert_eq!(sum(&[]), 0.0);
    }

    #[test]
    fn small_integers_and_binary_fractions_sum_to_their_value() {
        let xs: Vec<f64> = (1..=1000).map(|k| k as f64 * 0.125).collect();
        assert_eq!(sum(&xs), 0.125 * 500_500.0);
        let ys: Vec<f64> = xs.iter().map(|x| -x).collect();
        assert_eq!(sum(&ys), -0.125 * 500_500.0);
    }

    #[test]
    fn order_and_grouping_do_not_change_the_bits() {
        let xs = values(10_000);
        let forward = sum(&xs);
        let mut rev = xs.clone();
        rev.reverse();
        assert_eq!(sum(&rev).to_bits(), forward.to_bits());
        // Split into uneven pieces, summed apart and merged in another order.
        for cuts in [[1usize, 17, 5000], [3333, 3334, 9999], [0, 0, 10_000]] {
            let pieces = [
                &xs[..cuts[0]],
                &xs[cuts[0]..cuts[1]],
                &xs[cuts[1]..cuts[2]],
                &xs[cuts[2]..],
            ];
            let mut total = ExactSum::new();
            for p in pieces.iter().rev() {
                let mut s = ExactSum::new();
                p.iter().for_each(|&x| s.add(x));
                total.merge(&s);
            }
            assert_eq!(total.value().to_bits(), forward.to_bits(), "{cuts:?}");
        }
        // And it is the sum: within an ulp of a compensated (Kahan–Neumaier) sum.
        let (mut s, mut c) = (0.0f64, 0.0f64);
        for &x in &xs {
            let t = s + x;
            c += if s.abs() >= x.abs() {
                (s - t) + x
            } else {
                (x - t) + s
            };
            s = t;
        }
        let kahan = s + c;
        assert!(
            (forward - kahan).abs() <= 2.0 * f64::EPSILON * kahan.abs(),
            "{forward} vs {kahan}"
        );
    }
}
