//! Filling a shape with nodes on a simple cubic lattice.

use crate::geometry::{Shape, Vec3};

/// Points of the simple cubic lattice `anchor + Δx·(i, j, k)` that lie in `shape`, ordered
/// z-major then y then x (neighbours in space are close in memory). `anchor` defaults to
/// the shape's lower bound plus Δx/2, so a box of n·Δx holds n nodes per side, each at
/// the centre of its cell of volume Δx³. Returns `None` for an unbounded shape.
pub fn fill_cubic(shape: &Shape, spacing: f64, anchor: Option<Vec3>) -> Option<Vec<[f64; 3]>> {
    let b = shape.bounds()?;
    let anchor = anchor.unwrap_or(b.min + Vec3::repeat(0.5 * spacing));
    // A little slack so that points exactly on the bounds are tested, not skipped.
    let lo = |k: usize| ((b.min[k] - anchor[k]) / spacing - 1e-9).ceil() as i64;
    let hi = |k: usize| ((b.max[k] - anchor[k]) / spacing + 1e-9).floor() as i64;
    let mut out = Vec::new();
    for k in lo(2)..=hi(2) {
        for j in lo(1)..=hi(1) {
            for i in lo(0)..=hi(0) {
                let p = anchor + Vec3::new(i as f64, j as f64, k as f64) * spacing;
                if shape.contains(&p) {
                    out.push([p.x, p.y, p.z]);
                }
            }
        }
    }
    Some(out)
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
