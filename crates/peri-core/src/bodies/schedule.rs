//! Multi-impact schedules at run time: an impactor that, when one impact is over, is put
//! back at its starting point with its starting velocity, N times in all, while the target
//! keeps its damage (the input is [`crate::input::Schedule`]).
//!
//! An impact starts with the first step of contact force; what ends it is the schedule's
//! [`ImpactEnd`]: by default the impactor's first rest (below [`STOP_SPEED`] of its first
//! speed for as long as it took to get there from the first contact) or its rebound
//! (`settle_steps` steps away from the target); whatever the criterion, an impactor that
//! has passed through the target (`settle_steps` steps without contact, moving on, its
//! rear beyond the target's far side as built) has perforated it. Each impact leaves an
//! [`ImpactRecord`]; an impactor without a schedule is followed through one impact. While a [`crate::input::Rest`] is under way the impactor
//! waits at its start and the target's velocities decay.

use crate::bodies::rigid::RigidState;
use crate::checkpoint::{Persist, Reader, Writer};
use crate::geometry::norm;
use crate::input::{ImpactEnd, Schedule};

/// How an impact ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Outcome {
    /// The impactor came back off the target.
    #[default]
    Rebound,
    /// The impactor came to rest in or on the target.
    Stopped,
    /// The impactor passed through the target and flew on.
    Perforated,
}

impl Outcome {
    /// Every outcome, in the order of their numbers in a checkpoint.
    pub const ALL: [Outcome; 3] = [Outcome::Rebound, Outcome::Stopped, Outcome::Perforated];

    /// The word in `impacts.csv` and the summary.
    pub fn name(self) -> &'static str {
        match self {
            Outcome::Rebound => "rebound",
            Outcome::Stopped => "stopped",
            Outcome::Perforated => "perforated",
        }
    }
}

/// What one impact did.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ImpactRecord {
    /// Which impactor (index in the scenario).
    pub impactor: usize,
    /// Impact number, from 1.
    pub index: u32,
    /// First step with contact [s].
    pub start_time: f64,
    /// When the impact was judged over [s].
    pub end_time: f64,
    /// Last step with contact force [s]: when the impactor left the target (for a
    /// perforation, its exit; for one that stopped, the end).
    pub exit_time: f64,
    /// How it ended.
    pub outcome: Outcome,
    /// Velocity of the impactor at the end [m/s]: for a perforation, the residual velocity.
    pub residual_velocity: [f64; 3],
    /// Largest contact force on the impactor [N].
    pub peak_force: f64,
    /// Largest acceleration of the impactor [m/s²].
    pub peak_acceleration: f64,
    /// Speed of the impactor at the end [m/s] (rebound or residual speed).
    pub rebound_speed: f64,
    /// Kinetic energy of the impactor lost in the impact [J].
    pub energy_lost: f64,
    /// Broken bond ends in the target after the impact.
    pub broken_bond_ends: u64,
    /// Mean damage after the impact.
    pub mean_damage: f64,
    /// Largest damage after the impact.
    pub max_damage: f64,
}

/// With [`ImpactEnd::FirstStop`], the speed, as a fraction of the first, below which an
/// impactor is slow: a tenth, so that it keeps a hundredth of its kinetic energy (one
/// that pushes on into rubble at that speed can take many times the impact's duration to
/// lose the rest).
pub const STOP_SPEED: f64 = 0.1;

/// Follows one scheduled impactor.
#[derive(Debug, Clone)]
pub(crate) struct Tracker {
    pub impactor: usize,
    schedule: Schedule,
    start_position: [f64; 3],
    start_velocity: [f64; 3],
    /// Impacts finished.
    pub done: u32,
    contact_since: Option<f64>,
    /// Last time with contact force in this impact [s].
    last_contact: f64,
    peak_force: f64,
    /// Steps running separated (no contact force, not moving on along the approach).
    quiet: u32,
    /// Steps running through: no contact force, moving on along the approach, the rear
    /// of the impactor beyond `far`.
    through: u32,
    /// How far along the approach the target reaches, as built: the largest reference
    /// position of any node along it [m] (+∞, never passed, until the host sets it).
    pub far: f64,
    /// Steps running below the rest speed.
    slow: u32,
    /// With [`ImpactEnd::FirstStop`]: when the impactor last became slow, if it still is.
    slow_since: Option<f64>,
    /// While resting between impacts: when the rest ends [s].
    resting_until: Option<f64>,
    /// Whether the last [`Self::update`] put the impactor at its start (the host then
    /// moves it clear of any material that has come there).
    pub placed: bool,
}

/// An impact that has just ended, before the target's damage is added.
pub(crate) struct Ended {
    pub start_time: f64,
    pub exit_time: f64,
    pub outcome: Outcome,
    pub residual_velocity: [f64; 3],
    pub peak_force: f64,
    pub peak_acceleration: f64,
    pub rebound_speed: f64,
    pub energy_lost: f64,
}

impl Tracker {
    /// Follows impactor number `impactor`, starting as `start`.
    pub fn new(impactor: usize, schedule: Schedule, start: &RigidState) -> Self {
        Self {
            impactor,
            schedule,
            start_position: start.position,
            start_velocity: start.velocity,
            done: 0,
            contact_since: None,
            last_contact: 0.0,
            peak_force: 0.0,
            quiet: 0,
            through: 0,
            far: f64::INFINITY,
            slow: 0,
            slow_since: None,
            resting_until: None,
            placed: false,
        }
    }

    /// The direction [unit vector] in which the impactor first moved, if it moved.
    pub fn approach(&self) -> Option<[f64; 3]> {
        let v = norm(self.start_velocity);
        (v > 0.0).then(|| self.start_velocity.map(|c| c / v))
    }

    /// The decay time [s] of the target's damping while this impactor rests, else `None`.
    pub fn resting_decay(&self) -> Option<f64> {
        self.resting_until.and(self.schedule.rest).map(|r| r.decay)
    }

    /// The rest that relaxes the target, if this schedule has one and impacts remain.
    pub fn relaxed_rest(&self) -> Option<crate::input::RelaxedRest> {
        self.schedule.relax.filter(|_| !self.finished())
    }

    /// Whether every impact is over.
    pub fn finished(&self) -> bool {
        self.done >= self.schedule.impacts
    }

    /// Looks at the impactor after a step at time `t` [s]; when an impact ends, returns
    /// it and (unless it was the last) puts the impactor back at its start.
    pub fn update(&mut self, rb: &mut RigidState, t: f64) -> Option<Ended> {
        self.placed = false;
        if self.finished() {
            return None;
        }
        if let Some(until) = self.resting_until {
            // Held at the start, at rest, until the rest is over; then released.
            let v = if t >= until {
                self.resting_until = None;
                self.start_velocity
            } else {
                [0.0; 3]
            };
            self.place(rb, v);
            return None;
        }
        let f = norm(rb.force);
        if f > 0.0 && self.contact_since.is_none() {
            self.contact_since = Some(t);
        }
        let start = self.contact_since?;
        if f > 0.0 {
            self.last_contact = t;
        }
        self.peak_force = self.peak_force.max(f);
        let (v, v_in) = (norm(rb.velocity), self.start_velocity);
        let v0 = norm(v_in);
        // Speed on along the approach, times v0.
        let onward = rb.velocity[0] * v_in[0] + rb.velocity[1] * v_in[1] + rb.velocity[2] * v_in[2];
        // Separating: no contact, and not moving on in the direction it came (so that
        // grazing a loose fragment on the way in does not end the impact).
        self.quiet = if f == 0.0 && onward <= 0.0 {
            self.quiet + 1
        } else {
            0
        };
        // Through: free, moving on, and wholly past the far side of the target.
        let beyond = self.approach().is_some_and(|dir| {
            let rear = rb.shape.extreme(rb.position, dir.map(|c| -c));
            dir[0] * rear[0] + dir[1] * rear[1] + dir[2] * rear[2] > self.far
        });
        self.through = if f == 0.0 && onward > 0.0 && beyond {
            self.through + 1
        } else {
            0
        };
        self.slow = if v <= self.schedule.rest_fraction * v0 {
            self.slow + 1
        } else {
            0
        };
        self.slow_since = match self.slow_since {
            _ if v > STOP_SPEED * v0 => None,
            None => Some(t),
            since => since,
        };
        let settle = self.schedule.settle_steps;
        let stopped = match self.schedule.end {
            // Slow for as long as it took to get slow: an elastic rebound turns in a
            // fraction of that; a hammer sunk into rubble creeps on.
            ImpactEnd::FirstStop => self.slow_since.is_some_and(|s| t - s >= s - start),
            ImpactEnd::Settled => self.slow >= settle,
        };
        let outcome = if self.through >= settle {
            Outcome::Perforated
        } else if self.quiet >= settle {
            Outcome::Rebound
        } else if stopped {
            Outcome::Stopped
        } else {
            return None;
        };
        let ended = Ended {
            start_time: start,
            exit_time: if outcome == Outcome::Stopped {
                t
            } else {
                self.last_contact
            },
            outcome,
            residual_velocity: rb.velocity,
            peak_force: self.peak_force,
            peak_acceleration: self.peak_force / rb.mass,
            rebound_speed: v,
            energy_lost: 0.5 * rb.mass * (v0 * v0 - v * v),
        };
        self.done += 1;
        self.contact_since = None;
        self.peak_force = 0.0;
        self.quiet = 0;
        self.through = 0;
        self.slow = 0;
        self.slow_since = None;
        if !self.finished() {
            let v = match self.schedule.rest {
                Some(r) => {
                    self.resting_until = Some(t + r.time);
                    [0.0; 3]
                }
                None => self.start_velocity,
            };
            self.place(rb, v);
        }
        Some(ended)
    }

    /// Puts the impactor at its start with velocity `v`, free of forces.
    fn place(&mut self, rb: &mut RigidState, v: [f64; 3]) {
        self.placed = true;
        rb.position = self.start_position;
        rb.velocity = v;
        rb.acceleration = [0.0; 3];
        rb.force = [0.0; 3];
    }
}

/// A tracker's progress through its schedule.
impl Persist for Tracker {
    const WHAT: &'static str = "schedules";
    type Saved = Tracker;

    fn save(&self, w: &mut Writer) {
        w.u64(self.done as u64);
        w.f64(self.contact_since.unwrap_or(f64::NAN));
        w.f64(self.last_contact);
        w.f64(self.peak_force);
        w.u64(self.quiet as u64);
        w.u64(self.through as u64);
        w.u64(self.slow as u64);
        w.f64(self.slow_since.unwrap_or(f64::NAN));
        w.f64(self.resting_until.unwrap_or(f64::NAN));
    }

    fn read(&self, r: &mut Reader<'_>) -> Result<Tracker, String> {
        let mut t = self.clone();
        t.done = r.u64("schedule")? as u32;
        let since = r.f64("schedule")?;
        t.contact_since = (!since.is_nan()).then_some(since);
        t.last_contact = r.f64("schedule")?;
        t.peak_force = r.f64("schedule")?;
        t.quiet = r.u64("schedule")? as u32;
        t.through = r.u64("schedule")? as u32;
        t.slow = r.u64("schedule")? as u32;
        let since = r.f64("schedule")?;
        t.slow_since = (!since.is_nan()).then_some(since);
        let until = r.f64("schedule")?;
        t.resting_until = (!until.is_nan()).then_some(until);
        Ok(t)
    }

    fn install(&mut self, saved: Tracker) {
        *self = saved;
    }
}

/// An impact's record, as the list of records holds it.
impl Persist for ImpactRecord {
    const WHAT: &'static str = "impact records";
    type Saved = ImpactRecord;

    fn save(&self, w: &mut Writer) {
        w.u64(self.impactor as u64);
        w.u64(self.index as u64);
        w.u64(self.broken_bond_ends);
        w.u64(self.outcome as u64);
        w.f64s(
            [
                self.start_time,
                self.end_time,
                self.exit_time,
                self.residual_velocity[0],
                self.residual_velocity[1],
                self.residual_velocity[2],
                self.peak_force,
                self.peak_acceleration,
                self.rebound_speed,
                self.energy_lost,
                self.mean_damage,
                self.max_damage,
            ]
            .into_iter(),
        );
    }

    fn read(&self, r: &mut Reader<'_>) -> Result<ImpactRecord, String> {
        let what = Self::WHAT;
        let (impactor, index, broken) = (r.u64(what)? as usize, r.u64(what)? as u32, r.u64(what)?);
        let outcome = *Outcome::ALL
            .get(r.u64(what)? as usize)
            .ok_or("an impact record's outcome is not one of those known")?;
        let v = r.f64s(what, Some(12))?;
        Ok(ImpactRecord {
            impactor,
            index,
            start_time: v[0],
            end_time: v[1],
            exit_time: v[2],
            outcome,
            residual_velocity: [v[3], v[4], v[5]],
            peak_force: v[6],
            peak_acceleration: v[7],
            rebound_speed: v[8],
            energy_lost: v[9],
            broken_bond_ends: broken,
            mean_damage: v[10],
            max_damage: v[11],
        })
    }

    fn install(&mut self, saved: ImpactRecord) {
        *self = saved;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::RigidShape;
    use crate::input::Impactor;

    /// The step [s]: a power of two, so that the times are exact.
    const DT: f64 = 1.0 / 1_048_576.0;

    /// A 1 kg hammer of radius 1 cm at the origin struck at 5 m/s down, and its tracker with
    /// criterion `end`, at a target whose lowest node is 2 cm below the origin.
    fn hammer(end: ImpactEnd) -> (Tracker, RigidState) {
        let imp = Impactor {
            name: "hammer".into(),
            shape: RigidShape::Sphere { radius: 0.01 },
            mass: 1.0,
            position: [0.0; 3],
            velocity: [0.0, 0.0, -5.0],
            stiffness: Some(1.0),
            schedule: None,
        };
        let rb = RigidState::new(&imp, 1.0);
        let schedule = Schedule {
            end,
            ..Schedule::new(2)
        };
        let mut t = Tracker::new(0, schedule, &rb);
        t.far = 0.02;
        (t, rb)
    }

    /// Feeds the tracker the history `at(step) → (vertical velocity [m/s], contact force
    /// [N])` from step 1, one step of [`DT`] each, the hammer moving with that velocity,
    /// until an impact ends (or `steps` pass); the step it ended at and its record.
    fn follow(end: ImpactEnd, steps: u64, at: impl Fn(u64) -> (f64, f64)) -> Option<(u64, Ended)> {
        let (mut t, mut rb) = hammer(end);
        (1..=steps).find_map(|k| {
            let (v, f) = at(k);
            rb.velocity = [0.0, 0.0, v];
            rb.position[2] += v * DT;
            rb.force = [0.0, 0.0, f];
            t.update(&mut rb, k as f64 * DT).map(|e| (k, e))
        })
    }

    /// An elastic rebound: contact from step 10, the velocity turning from −5 to +3 m/s
    /// by step 90 under a force that dips to nothing around the turn (the chatter of a
    /// lattice face under a flat punch), then free flight at +3 m/s.
    fn rebound(k: u64) -> (f64, f64) {
        match k {
            0..10 => (-5.0, 0.0),
            10..90 => {
                let v = -5.0 + 8.0 * (k - 10) as f64 / 80.0;
                let f = if v.abs() < 0.6 { 0.0 } else { 1e5 };
                (v, f)
            }
            _ => (3.0, 0.0),
        }
    }

    /// A hammer sinking into rubble: contact from step 10, slowed to 0.4 m/s by step 50,
    /// then creeping on at 0.3 m/s under a weak push for good.
    fn sinking(k: u64) -> (f64, f64) {
        match k {
            0..10 => (-5.0, 0.0),
            10..50 => (-5.0 + 4.6 * (k - 10) as f64 / 40.0, 2e4),
            _ => (-0.3, 500.0),
        }
    }

    #[test]
    fn a_rebound_ends_once_the_hammer_has_been_away_for_the_settle_steps() {
        // Both criteria: not at the turn (slow from step 55 to 65, 45 steps after the first
        // contact), but in the 20th step after the contact ends at step 90.
        for end in ImpactEnd::ALL {
            let (k, e) = follow(end, 1000, rebound).expect("the impact ends");
            assert_eq!(k, 90 + 19, "{end:?}");
            assert_eq!(e.rebound_speed, 3.0);
            assert_eq!(e.start_time, 10.0 * DT);
            assert_eq!(e.energy_lost, 0.5 * (25.0 - 9.0));
            assert_eq!(e.outcome, Outcome::Rebound);
            assert_eq!(e.exit_time, 89.0 * DT);
        }
    }

    /// A hammer punching through: contact from step 10, slowed from 5 to 3 m/s by step
    /// 40, then flying on at 3 m/s down, its rear passing the target's far side 2 cm
    /// below the start after 0.03 m at about 3 m/s.
    fn punching(k: u64) -> (f64, f64) {
        match k {
            0..10 => (-5.0, 0.0),
            10..40 => (-5.0 + 2.0 * (k - 10) as f64 / 30.0, 3e4),
            _ => (-3.0, 0.0),
        }
    }

    #[test]
    fn a_hammer_that_passes_through_has_perforated_once_its_rear_is_past_the_far_side() {
        for end in ImpactEnd::ALL {
            let (k, e) = follow(end, 100_000, punching).expect("the impact ends");
            assert_eq!(e.outcome, Outcome::Perforated, "{end:?}");
            assert_eq!(e.residual_velocity, [0.0, 0.0, -3.0]);
            assert_eq!(e.exit_time, 39.0 * DT);
            assert_eq!(e.energy_lost, 0.5 * (25.0 - 9.0));
            // The rear (1 cm above the centre) below −2 cm: the centre below −3 cm, which
            // the hammer passes after 10 steps at 5 m/s, 30 at about 4, and the rest at 3.
            let travelled = |k: u64| (1..=k).map(|i| -punching(i).0 * DT).sum::<f64>();
            let first = (1..).find(|&i| travelled(i) > 0.03).unwrap();
            assert_eq!(k, first + 19, "{end:?}");
        }
    }

    #[test]
    fn a_hammer_sunk_into_rubble_is_at_rest_after_as_long_again_as_it_took_to_slow() {
        // Slow (below 0.5 m/s) from step 50, 40 steps after the first contact: at rest at
        // step 50 + 40. Waiting for 1 % of its speed, as `settled` does, it never ends.
        let (k, e) = follow(ImpactEnd::FirstStop, 100_000, sinking).expect("the impact ends");
        assert_eq!(k, 50 + 40);
        assert_eq!(e.rebound_speed, 0.3);
        assert_eq!(e.peak_force, 2e4);
        assert_eq!(e.outcome, Outcome::Stopped);
        assert!(follow(ImpactEnd::Settled, 100_000, sinking).is_none());
    }
}
