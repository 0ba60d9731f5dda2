//! Filling a shape with nodes on a simple cubic lattice.

use rayon::prelude::*;

use crate::geometry::{Shape, Vec3};

/// Points of the simple cubic lattice `anchor + Δx·(i, j, k)` that lie in `shape`, ordered
/// z-major then y then x (neighbours in space are close in memory). `anchor` defaults to
/// the shape's lower bound plus Δx/2, so a box of n·Δx holds n nodes per side, each at
/// the centre of its cell of volume Δx³. Returns `None` for an unbounded shape. The
/// planes are filled in parallel on the current rayon pool; the order is the same.
pub fn fill_cubic(shape: &Shape, spacing: f64, anchor: Option<Vec3>) -> Option<Vec<[f64; 3]>> {
    let b = shape.bounds()?;
    let anchor = anchor.unwrap_or(b.min + Vec3::repeat(0.5 * spacing));
    // A little slack so that points exactly on the bounds are tested, not skipped.
    let lo = |k: usize| ((b.min[k] - anchor[k]) / spacing - 1e-9).ceil() as i64;
    let hi = |k: usize| ((b.max[k] - anchor[k]) / spacing + 1e-9).floor() as i64;
    // Planes in parallel (a surface's inside test is the cost), joined in order.
    let planes: Vec<Vec<[f64; 3]>> = (lo(2)..=hi(2))
        .into_par_iter()
        .map(|k| {
            let mut out = Vec::new();
            for j in lo(1)..=hi(1) {
                for i in lo(0)..=hi(0) {
                    let p = anchor + Vec3::new(i as f64, j as f64, k as f64) * spacing;
                    if shape.contains(&p) {
                        out.push([p.x, p.y, p.z]);
                    }
                }
            }
            out
        })
        .collect();
    Some(planes.concat())
}

/// About how many points [`fill_cubic`] would give, without making them: the points of
/// every `stride`-th plane, row and column counted, times `stride³`, with the stride
/// chosen so that at most about a million are tested. `None` for an unbounded shape.
pub fn count_cubic(shape: &Shape, spacing: f64, anchor: Option<Vec3>) -> Option<f64> {
    let b = shape.bounds()?;
    let anchor = anchor.unwrap_or(b.min + Vec3::repeat(0.5 * spacing));
    let lo = |k: usize| ((b.min[k] - anchor[k]) / spacing - 1e-9).ceil();
    let hi = |k: usize| ((b.max[k] - anchor[k]) / spacing + 1e-9).floor();
    let n = |k: usize| (hi(k) - lo(k) + 1.0).max(0.0);
    let total = n(0) * n(1) * n(2);
    if !total.is_finite() {
        return Some(f64::INFINITY);
    }
    let stride = (total / 1e6).cbrt().ceil().max(1.0);
    let mut hits = 0.0;
    let mut k = lo(2);
    while k <= hi(2) {
        let mut j = lo(1);
        while j <= hi(1) {
            let mut i = lo(0);
            while i <= hi(0) {
                if shape.contains(&(anchor + Vec3::new(i, j, k) * spacing)) {
                    hits += 1.0;
                }
                i += stride;
            }
            j += stride;
        }
        k += stride;
    }
    Some(hits * stride.powi(3))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_box_of_n_spacings_holds_n_cubed_nodes() {
        let s = Shape::Box {
            min: Vec3::zeros(),
            max: Vec3::new(0.01, 0.005, 0.003),
        };
        let p = fill_cubic(&s, 0.001, None).unwrap();
        assert_eq!(p.len(), 10 * 5 * 3);
        assert!((p[0][0] - 0.0005).abs() < 1e-15);
    }

    #[test]
    fn the_count_estimate_is_near_the_fill() {
        let s = Shape::Sphere {
            centre: Vec3::zeros(),
            radius: 0.01,
        };
        let exact = fill_cubic(&s, 1e-4, None).unwrap().len() as f64;
        let estimate = count_cubic(&s, 1e-4, None).unwrap();
        assert!(
            (estimate / exact - 1.0).abs() < 0.05,
            "{estimate} vs {exact}"
        );
        let small = count_cubic(&s, 1e-3, None).unwrap();
        assert_eq!(small, fill_cubic(&s, 1e-3, None).unwrap().len() as f64);
    }

    #[test]
    fn a_sphere_holds_about_its_volume() {
        let s = Shape::Sphere {
            centre: Vec3::zeros(),
            radius: 0.01,
        };
        let n = fill_cubic(&s, 0.0005, Some(Vec3::zeros())).unwrap().len() as f64;
        let expect = 4.0 / 3.0 * std::f64::consts::PI * 20f64.powi(3);
        assert!((n / expect - 1.0).abs() < 0.01, "{n} vs {expect}");
    }
}
