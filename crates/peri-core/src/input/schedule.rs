//! When an impactor repeats (Silling & Askari 2004, example 2: a hammer striking a slab 125
//! times): the input side of a multi-impact schedule. The run-time side, which follows an
//! impactor and judges when an impact is over, is [`crate::bodies::schedule`].
//!
//! In a laboratory the blows of a hammer are seconds apart and the target has stopped
//! ringing before the next; a simulation that strikes again at once keeps every joule
//! of the last impact in the target. A schedule may therefore [`Rest`] between impacts:
//! the impactor waits at its start, at rest, while the target's velocities decay with a
//! viscous damping of decay time τ, then it is released.

use crate::error::{CoreError, Result};

/// When an impactor repeats.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Schedule {
    /// Number of impacts, ≥ 1.
    pub impacts: u32,
    /// What ends an impact; default [`ImpactEnd::FirstStop`].
    pub end: ImpactEnd,
    /// Steps separated (with [`ImpactEnd::Settled`] also steps slow) that end an impact;
    /// default 20.
    pub settle_steps: u32,
    /// With [`ImpactEnd::Settled`]: speed, as a fraction of the initial speed, below
    /// which the impactor is at rest; default 0.01.
    pub rest_fraction: f64,
    /// A damped pause between impacts; `None` strikes again at once.
    pub rest: Option<Rest>,
    /// Instead of a damped pause: the target relaxed to equilibrium between impacts, at
    /// once, by adaptive dynamic relaxation (see [`crate::Relaxation`]); the impactor
    /// is released again as soon as it is.
    pub relax: Option<RelaxedRest>,
}

/// A rest between impacts that relaxes the target to equilibrium: its motion stops (the
/// kinetic energy it had counts as damped) and it is relaxed until its residual force is
/// `tolerance` of the applied load, in at most `max_iterations` iterations, bonds past
/// their thresholds broken as in a load step. No simulated time passes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RelaxedRest {
    /// Residual over applied load at which the target is at equilibrium, in (0, 1).
    pub tolerance: f64,
    /// The most iterations one relaxation may take.
    pub max_iterations: u64,
}

/// What ends an impact (each starts with the first step of contact force).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum ImpactEnd {
    /// The impactor's first rest, or its rebound. At rest: below a tenth of its first
    /// speed (a hundredth of its kinetic energy left) for as long as it took to get
    /// there from the first contact — an elastic rebound turns in a fraction of that,
    /// while a hammer sunk into rubble would creep on for many times the impact's
    /// duration. Rebound: `settle_steps` steps running out of contact and not moving on
    /// along its approach. The seed's hammer is brought back "when it comes to rest
    /// after its initial impact". The default.
    #[default]
    FirstStop,
    /// `settle_steps` steps running either separated, as above, or below `rest_fraction`
    /// of its first speed: an impactor in contact with a ringing, damaged target can take
    /// many times the contact's duration to be that slow for that long.
    Settled,
}

impl ImpactEnd {
    /// Every criterion, the default first.
    pub const ALL: [ImpactEnd; 2] = [ImpactEnd::FirstStop, ImpactEnd::Settled];

    /// The deck's word for it.
    pub fn name(self) -> &'static str {
        match self {
            ImpactEnd::FirstStop => "first_stop",
            ImpactEnd::Settled => "settled",
        }
    }
}

/// A pause between impacts while the target is damped.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Rest {
    /// How long the impactor waits [s], > 0.
    pub time: f64,
    /// Decay time τ of the target's velocities meanwhile [s], > 0: each step multiplies
    /// them by exp(−Δt/τ).
    pub decay: f64,
}

impl Schedule {
    /// `impacts` impacts with the default end criterion.
    pub fn new(impacts: u32) -> Self {
        Self {
            impacts,
            end: ImpactEnd::FirstStop,
            settle_steps: 20,
            rest_fraction: 0.01,
            rest: None,
            relax: None,
        }
    }

    pub(crate) fn validate(&self, name: &str) -> Result<()> {
        if self.impacts == 0 || self.settle_steps == 0 {
            return Err(CoreError::OutOfRange {
                what: format!("impacts and settle steps of the schedule of impactor `{name}`"),
                range: "at least 1",
                value: self.impacts.min(self.settle_steps) as f64,
            });
        }
        if let Some(r) = self.rest {
            for (what, v) in [("time", r.time), ("decay time", r.decay)] {
                if !(v > 0.0 && v.is_finite()) {
                    return Err(CoreError::OutOfRange {
                        what: format!("rest {what} between the impacts of impactor `{name}` [s]"),
                        range: "positive and finite",
                        value: v,
                    });
                }
            }
        }
        if let Some(r) = self.relax {
            if self.rest.is_some() {
                return Err(CoreError::BadSolver {
                    why: format!("impactor `{name}` both rests damped for a time and relaxes between impacts: keep one"),
                });
            }
            if !(r.tolerance > 0.0 && r.tolerance < 1.0) || r.max_iterations == 0 {
                return Err(CoreError::OutOfRange {
                    what: format!("relaxation tolerance between the impacts of impactor `{name}` (with at least 1 iteration)"),
                    range: "in (0, 1)",
                    value: r.tolerance,
                });
            }
        }
        if !(self.rest_fraction >= 0.0 && self.rest_fraction < 1.0) {
            return Err(CoreError::OutOfRange {
                what: format!("rest fraction of the schedule of impactor `{name}`"),
                range: "in [0, 1)",
                value: self.rest_fraction,
            });
        }
        Ok(())
    }
}
