//! Notches cut bonds: a bond does not form when its segment passes through a shape
//! subtracted from a body (`difference(plate, slot)`) at a point no body fills.
//!
//! Without this, a slot narrower than the horizon removes nodes but not the bonds that
//! reach across it: the notch a user cut would carry load as if it were not there. The
//! segment is sampled at an eighth of the smallest lattice spacing (finer than any slot the
//! lattice resolves), and only where its bounding box meets the removed shape's.

use crate::geometry::shape::Aabb;
use crate::geometry::{Shape, Vec3};
use crate::input::{NodeSource, Scenario};

/// The removed shapes of a scenario's bodies and what fills space.
pub(crate) struct Notches<'a> {
    /// Each removed shape, its bounds (`None`: unbounded) and its body's name.
    removed: Vec<(Shape, Option<Aabb>, &'a str)>,
    /// The shapes of the lattice bodies: a point in any is material.
    solids: Vec<&'a Shape>,
    /// Sampling step along a segment [m].
    step: f64,
}

impl<'a> Notches<'a> {
    /// The notches of `sc`'s lattice bodies (none for bodies given node by node).
    pub fn new(sc: &'a Scenario) -> Self {
        let mut removed = Vec::new();
        let mut solids = Vec::new();
        let mut step = f64::INFINITY;
        for body in &sc.bodies {
            if let NodeSource::Lattice { shape, spacing, .. } = &body.nodes {
                solids.push(shape);
                step = step.min(spacing / 8.0);
                for r in shape.removed() {
                    let b = r.bounds();
                    removed.push((r, b, body.name.as_str()));
                }
            }
        }
        Self {
            removed,
            solids,
            step,
        }
    }

    /// How many removed shapes there are.
    pub fn len(&self) -> usize {
        self.removed.len()
    }

    /// What to call removed shape `k` in a report.
    pub fn name(&self, k: usize) -> String {
        format!("notch {} of body `{}`", k + 1, self.removed[k].2)
    }

    /// The first removed shape whose void the segment from `a` to `b` [m] crosses.
    pub fn blocking(&self, a: &[f64; 3], b: &[f64; 3]) -> Option<usize> {
        let (a, b) = (Vec3::from(*a), Vec3::from(*b));
        let lo = a.inf(&b);
        let hi = a.sup(&b);
        let n = ((b - a).norm() / self.step).ceil().max(1.0) as usize;
        self.removed.iter().position(|(shape, bounds, _)| {
            if let Some(r) = bounds {
                if (0..3).any(|k| hi[k] < r.min[k] || lo[k] > r.max[k]) {
                    return false;
                }
            }
            (1..n).any(|s| {
                let p = a + (b - a) * (s as f64 / n as f64);
                shape.contains(&p) && !self.solids.iter().any(|sh| sh.contains(&p))
            })
        })
    }
}
