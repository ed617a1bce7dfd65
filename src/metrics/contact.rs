//! The load's contact over a run (docs/contact.md 6): when it lifted off and was set down, how
//! hard the cable pulled around the lift, how fast it touched down, how deep it went. A
//! [`ContactLog`] listens to every step (events are located within a step by the plants, and
//! are compared between plants to the step, 1 ms, not to the 10 ms sample grid).

use serde::Serialize;

use crate::contact::LoadContact;
use crate::record::{Recorder, Sample};

/// A load that leaves a surface for less than this has hopped, not lifted off [s]; a load that
/// touches one for less than this has bounced, not been set down.
pub const MIN_PHASE_S: f64 = 0.1;

/// The tension's peak around the lift-off is taken over this long before it and after it [s].
pub const LIFT_WINDOW_S: (f64, f64) = (0.5, 1.0);

/// The approach before a set-down over which its touchdown speed is taken [s].
pub const TOUCHDOWN_WINDOW_S: f64 = 0.01;

/// One stretch of a contact state.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct ContactInterval {
    /// Its first step's end [s].
    pub start_s: f64,
    /// The next stretch's start, or the run's end [s].
    pub end_s: f64,
    /// Airborne, resting or sliding.
    pub state: LoadContact,
}

/// The contact metrics of a run (`metrics.json` `contact`).
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct ContactMetrics {
    /// Start of the first stretch off every surface that lasts at least [`MIN_PHASE_S`] and
    /// follows contact [s].
    pub lift_off_time_s: Option<f64>,
    /// First touch of the first stay on a surface after the lift-off (or from the start, for a
    /// load that starts in the air) that lasts at least [`MIN_PHASE_S`], hops shorter than that
    /// included (or to the run's end) [s].
    pub set_down_time_s: Option<f64>,
    /// Largest cable pull on the load from 0.5 s before the lift-off to 1 s after it [N].
    pub peak_lift_tension_n: Option<f64>,
    /// The load's fastest downward speed over the [`TOUCHDOWN_WINDOW_S`] before the set-down
    /// [m/s] (rapier's speculative contact starts braking the load in the step before it
    /// touches, so the last step's speed alone would not be the approach speed).
    pub touchdown_speed_m_s: Option<f64>,
    /// Deepest the load's shape went into a surface over the run [m].
    pub max_penetration_m: f64,
    /// Every stretch of one contact state, in order (resting and sliding apart).
    pub intervals: Vec<ContactInterval>,
}

/// Listens to every step of a run with contact and keeps what [`ContactMetrics`] needs.
#[derive(Clone, Debug, Default)]
pub struct ContactLog {
    intervals: Vec<ContactInterval>,
    /// `(time, cable pull on the load [N], load's downward speed [m/s])` of every step.
    steps: Vec<(f64, f64, f64)>,
    max_penetration: f64,
}

impl Recorder for ContactLog {
    fn record(&mut self, s: &Sample) -> anyhow::Result<()> {
        let Some(c) = s.contact else {
            return Ok(());
        };
        if self.steps.last().is_some_and(|l| l.0 >= s.time) {
            return Ok(()); // a sample twice (on the grid and asked for)
        }
        self.steps
            .push((s.time, s.cable_force.norm(), s.load_velocity.z));
        self.max_penetration = self.max_penetration.max(c.penetration);
        match self.intervals.last_mut() {
            Some(last) if last.state == c.state => last.end_s = s.time,
            _ => {
                if let Some(last) = self.intervals.last_mut() {
                    last.end_s = s.time;
                }
                self.intervals.push(ContactInterval {
                    start_s: s.time,
                    end_s: s.time,
                    state: c.state,
                });
            }
        }
        Ok(())
    }

    fn wants(&self, _step: u64, _time: f64) -> bool {
        true
    }
}

impl ContactLog {
    /// The run's contact metrics.
    pub fn metrics(&self) -> ContactMetrics {
        // On a surface (resting or sliding) or off every one: `(start, end, on)` runs.
        let mut runs: Vec<(f64, f64, bool)> = Vec::new();
        for i in &self.intervals {
            let on = i.state.on_surface();
            match runs.last_mut() {
                Some(r) if r.2 == on => r.1 = i.end_s,
                _ => runs.push((i.start_s, i.end_s, on)),
            }
        }
        let end = self.steps.last().map_or(0.0, |s| s.0);
        let long = |r: &(f64, f64, bool)| r.1 >= end || r.1 - r.0 >= MIN_PHASE_S;
        // Lift-off: the first long stretch in the air after contact.
        let lift = runs
            .iter()
            .enumerate()
            .skip_while(|(_, r)| !r.2)
            .find(|(_, r)| !r.2 && long(r))
            .map(|(k, _)| k);
        let lift_off = lift.map(|k| runs[k].0);
        // Set-down: the first contact after it (or from the start, for a load that starts in
        // the air) from which the load leaves the surface only in hops shorter than MIN_PHASE_S
        // until it has been on it for MIN_PHASE_S (or the run ends); it starts at the first
        // touch, bounces included.
        let from = lift.or_else(|| runs.first().filter(|r| !r.2).map(|_| 0));
        let set_down = from.and_then(|k| {
            let mut first_touch = None;
            let mut on_since = 0.0;
            for r in &runs[k + 1..] {
                match (r.2, first_touch) {
                    (true, None) => {
                        first_touch = Some(r.0);
                        on_since = r.1 - r.0;
                    }
                    (true, Some(_)) => on_since += r.1 - r.0,
                    (false, Some(_)) if long(r) => {
                        first_touch = None;
                        continue;
                    }
                    (false, _) => continue,
                }
                if on_since >= MIN_PHASE_S || r.1 >= end {
                    return first_touch;
                }
            }
            first_touch
        });
        let peak = lift_off.map(|t| {
            self.steps
                .iter()
                .filter(|s| s.0 >= t - LIFT_WINDOW_S.0 && s.0 <= t + LIFT_WINDOW_S.1)
                .map(|s| s.1)
                .fold(0.0, f64::max)
        });
        let touchdown = set_down.map(|t| {
            self.steps
                .iter()
                .filter(|s| s.0 < t - 1e-12 && s.0 >= t - TOUCHDOWN_WINDOW_S - 1e-12)
                .map(|s| s.2)
                .fold(0.0, f64::max)
        });
        ContactMetrics {
            lift_off_time_s: lift_off,
            set_down_time_s: set_down,
            peak_lift_tension_n: peak,
            touchdown_speed_m_s: touchdown,
            max_penetration_m: self.max_penetration,
            intervals: self.intervals.clone(),
        }
    }
}
