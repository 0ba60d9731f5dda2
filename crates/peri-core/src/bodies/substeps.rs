//! Contact substeps: a node that touches a rigid body integrates that body's push in
//! substeps of the time step, everything else in one.
//!
//! The penalty spring of a rigid body is stiff beside the bonds of a node: at the default
//! penalty a node alone against one body turns about 1 rad per step, and a node caught
//! between two (a sheet squeezed between an impactor and a floor, debris under a hammer)
//! 1.4 rad, with no bond to hold it in the direction of the squeeze. At such phases the
//! step is still stable but no longer accurate: every bounce on a moving wall comes out
//! with a little more energy than it went in with, and a squeezed node gains without
//! bound. So a step splits the force on a node into the slow part (bonds, node–node
//! contact, body force), which kicks it at the ends of the step as before, and the rigid
//! bodies' pushes, which are integrated with velocity Verlet in N substeps of Δt/N along
//! the bodies' own motion through the step (the impulse method of multiple time
//! stepping: Grubmüller et al. 1991, Tuckerman, Berne & Martyna 1992). N is chosen per
//! node at the start of each step, from the bodies it touches there or would touch at
//! the end of a plain step: the phase √(K/m)·Δt/N of their summed penalty K [N/m] on its
//! mass m is at most [`PHASE_PER_SUBSTEP`]. With N = 1 the step is the plain velocity
//! Verlet step, bit for bit.
//!
//! Momentum stays exact: an impactor takes minus every impulse the nodes get. Its opening
//! half kick takes the whole force at the start, as in the plain step, so that it drifts
//! through the step at its mean velocity (and the work it does on the nodes is what it
//! loses); its closing kick takes the rest: the substeps' impulses, the ends' pushes
//! weighted by 1/N, less what the opening kick took beyond the nodes' share (see
//! [`super::RigidBodies::sum_reactions`]). An impactor drifts straight through the step,
//! as in the plain step, and an indenter follows its path.

use crate::parallel::exact_sum::ExactSum;

use super::rigid::{IndenterState, RigidState, SupportState};

/// The largest phase √(K/m)·h [rad] of a node on the rigid bodies' penalty in one
/// substep h: the energy error of a bounce grows as its square.
pub const PHASE_PER_SUBSTEP: f64 = 0.25;

/// The most substeps of one step (a deck's own penalty can be far stiffer than the default).
pub const MAX_SUBSTEPS: u8 = 64;

/// Substeps for a node of mass `mass` [kg] on a summed penalty `stiffness` [N/m] in a
/// step of `dt` [s].
pub(crate) fn substeps_for(stiffness: f64, mass: f64, dt: f64) -> u8 {
    if stiffness.is_nan() || stiffness <= 0.0 {
        return 1;
    }
    let n = (dt * (stiffness / mass).sqrt() / PHASE_PER_SUBSTEP).ceil();
    if n.is_nan() {
        // A node whose state is no longer a number: the guard's to report.
        return 1;
    }
    n.clamp(1.0, f64::from(MAX_SUBSTEPS)) as u8
}

/// The deeper of two penetrations [m], if either is one.
fn deeper(a: Option<(f64, [f64; 3])>, b: Option<(f64, [f64; 3])>) -> Option<f64> {
    match (a, b) {
        (None, None) => None,
        _ => Some([a, b].into_iter().flatten().fold(0.0, |p, x| p.max(x.0))),
    }
}

/// The rigid bodies as they move through one step from time `t0` [s]: impactors drifting
/// from where they started it, supports still, indenters along their paths.
pub(crate) struct Sweep<'a> {
    pub impactors: &'a [RigidState],
    pub supports: &'a [SupportState],
    pub indenters: &'a [IndenterState],
    /// The time at the start of the step [s].
    pub t0: f64,
}

impl Sweep<'_> {
    /// The summed push [N] on a node at `y` a time `s` [s] into the step, and each
    /// impactor's and indenter's part of it through `each(k, push)`, k counting the
    /// impactors, then the indenters.
    #[inline]
    fn push_at(&self, y: [f64; 4], s: f64, mut each: impl FnMut(usize, [f64; 3])) -> [f64; 3] {
        let mut sum = [0.0; 3];
        let mut add = |p: [f64; 3]| (0..3).for_each(|d| sum[d] += p[d]);
        for (k, rb) in self.impactors.iter().enumerate() {
            let at = [0, 1, 2].map(|d| rb.start[d] + s * rb.velocity[d]);
            if let Some(pen) = rb.shape.penetration_at(at, y) {
                let p = pen.1.map(|c| rb.stiffness * pen.0 * c);
                each(k, p);
                add(p);
            }
        }
        for sp in self.supports {
            add(sp.push(y));
        }
        let ni = self.impactors.len();
        for (k, ind) in self.indenters.iter().enumerate() {
            if let Some((p, n)) = ind.shape.penetration_at(ind.position_at(self.t0 + s), y) {
                let p = n.map(|c| ind.stiffness * p * p * c);
                each(ni + k, p);
                add(p);
            }
        }
        sum
    }

    /// The substeps for a node at `y` with velocity `v` [m/s], acceleration `a` [m/s²]
    /// and density `rho` [kg/m³] in a step of `dt` [s]: from the bodies it is inside now,
    /// or would be inside at the end of a plain step.
    #[inline]
    pub fn substeps(&self, dt: f64, y: [f64; 4], v: [f64; 3], a: [f64; 3], rho: f64) -> u8 {
        let mut end = y;
        for d in 0..3 {
            end[d] += dt * (v[d] + 0.5 * dt * a[d]);
        }
        let mut k = 0.0;
        // (An impactor's position is already start + Δt·v, an indenter's the end of its
        // step's move.)
        for rb in self.impactors {
            let (p0, p1) = (rb.shape.penetration_at(rb.start, y), rb.penetration(end));
            if deeper(p0, p1).is_some() {
                k += rb.stiffness;
            }
        }
        for sp in self.supports {
            if deeper(sp.penetration(y), sp.penetration(end)).is_some() {
                k += sp.stiffness;
            }
        }
        for ind in self.indenters {
            let (p0, p1) = (ind.shape.penetration_at(ind.start, y), ind.penetration(end));
            if let Some(p) = deeper(p0, p1) {
                k += 2.0 * ind.stiffness * p;
            }
        }
        substeps_for(k, rho * y[3], dt)
    }

    /// The first half kick and the drift of a node through `n` > 1 substeps: position
    /// `y`, velocity `v`, acceleration `a` at the start of the step (pushes included),
    /// density `rho` [kg/m³], step `dt` [s]. Adds to `inner[k]` what impactor or
    /// indenter k is owed beyond its opening kick's whole push: the push less its share
    /// 1/n, and the impulses of the substeps between the ends, each as a force [N] times
    /// Δt/2.
    pub fn drift(
        &self,
        dt: f64,
        n: u8,
        node: (&mut [f64; 4], &mut [f64; 3]),
        a: [f64; 3],
        rho: f64,
        inner: &mut [[ExactSum; 3]],
    ) {
        let (y, v) = node;
        let inv_m = 1.0 / (rho * y[3]);
        let h = dt / f64::from(n);
        let (w, owed) = (2.0 / f64::from(n), 1.0 - 1.0 / f64::from(n));
        let p0 = self.push_at(*y, 0.0, |k, p| {
            (0..3).for_each(|d| inner[k][d].add(owed * p[d]))
        });
        for d in 0..3 {
            v[d] += 0.5 * dt * (a[d] - p0[d] * inv_m) + 0.5 * h * p0[d] * inv_m;
        }
        for j in 1..=n {
            for d in 0..3 {
                y[d] += h * v[d];
            }
            if j == n {
                break;
            }
            let p = self.push_at(*y, f64::from(j) * h, |k, p| {
                (0..3).for_each(|d| inner[k][d].add(-w * p[d]))
            });
            for d in 0..3 {
                v[d] += h * p[d] * inv_m;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_substeps_keep_the_phase_per_substep() {
        // √(K/m)·Δt = 1 rad → 4 substeps of 0.25 rad.
        assert_eq!(substeps_for(4.0, 4.0, 1.0), 4);
        assert_eq!(substeps_for(4.0, 4.0, 1.01), 5);
        assert_eq!(substeps_for(0.0, 4.0, 1.0), 1);
        assert_eq!(substeps_for(1e30, 1.0, 1.0), MAX_SUBSTEPS);
        assert_eq!(substeps_for(1.0, 0.0, 1.0), MAX_SUBSTEPS);
        assert_eq!(substeps_for(f64::NAN, 1.0, 1.0), 1);
        assert_eq!(substeps_for(1.0, f64::NAN, 1.0), 1);
    }
}
