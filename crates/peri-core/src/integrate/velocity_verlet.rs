//! Velocity-Verlet time integration, equivalent to the seed's central difference (eq. 16).
//!
//! `v ← v + ½Δt a; y ← y + Δt v;` forces at the new positions; `v ← v + ½Δt a`.
//! Components held by a kinematic constraint take the prescribed velocity instead of
//! the kicks. The two halves are separate passes so that positions can be exchanged with
//! other processes (ghost nodes) between them.

use crate::model::constraints::{held_of, Held};

/// First half kick and drift of a range of nodes, but those that take `substeps` > 1
/// (which [`crate::bodies::substeps`] moves).
#[inline]
pub(crate) fn kick_drift(
    dt: f64,
    state: &mut [[f64; 4]],
    velocity: &mut [[f64; 3]],
    acceleration: &[[f64; 3]],
    constraint: &[u8],
    held: &[Held],
    substeps: &[u8],
) {
    let half = 0.5 * dt;
    for ((((y, v), a), &c), &n) in state
        .iter_mut()
        .zip(velocity)
        .zip(acceleration)
        .zip(constraint)
        .zip(substeps)
    {
        if n > 1 {
            continue;
        }
        match held_of(held, c) {
            None => {
                for k in 0..3 {
                    v[k] += half * a[k];
                    y[k] += dt * v[k];
                }
            }
            Some(h) => {
                for k in 0..3 {
                    if h.mask[k] {
                        v[k] = h.velocity[k];
                    } else {
                        v[k] += half * a[k];
                    }
                    y[k] += dt * v[k];
                }
            }
        }
    }
}

/// Second half kick of one node, then the free components scaled by `damp` (1 but while
/// a target rests between impacts, when it is exp(−Δt/τ): viscous damping of decay time τ).
/// Returns the kinetic energy per mass the damping took [J/kg] (0 without).
#[inline]
pub(crate) fn kick(
    half_dt: f64,
    damp: f64,
    v: &mut [f64; 3],
    a: [f64; 3],
    held: Option<&Held>,
) -> f64 {
    let free = |k: usize| held.is_none_or(|h| !h.mask[k]);
    if damp != 1.0 {
        return damped_kick(half_dt, damp, v, a, free);
    }
    match held {
        None => {
            for k in 0..3 {
                v[k] += half_dt * a[k];
            }
        }
        Some(_) => {
            for k in (0..3).filter(|&k| free(k)) {
                v[k] += half_dt * a[k];
            }
        }
    }
    0.0
}

/// [`kick`] while a rest damps the target.
#[cold]
fn damped_kick(
    half_dt: f64,
    damp: f64,
    v: &mut [f64; 3],
    a: [f64; 3],
    free: impl Fn(usize) -> bool,
) -> f64 {
    let mut taken = 0.0;
    for k in (0..3).filter(|&k| free(k)) {
        let u = v[k] + half_dt * a[k];
        v[k] = u * damp;
        taken += 0.5 * (u * u - v[k] * v[k]);
    }
    taken
}
