//! References for the controllers: segments in time order, each reached along a quintic
//! (minimum-jerk) ramp whose rates and accelerations are fed forward, and optionally a load
//! trajectory that gives the desired load position, velocity and acceleration.

use uosl_controllers::Reference;

use super::trajectory::LoadTrajectory;

/// One reference segment: from `t_start` it moves from the previous segment's values to its
/// own over `ramp` seconds along a quintic (minimum-jerk) path, then holds.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ReferenceSegment {
    /// Start [s].
    pub t_start: f64,
    /// Transition time [s]; 0 is a step.
    pub ramp: f64,
    /// The values it reaches.
    pub reference: Reference,
}

/// A reference as a sequence of segments in time order.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ReferenceProfile {
    /// Segments; before the first, the first applies.
    pub segments: Vec<ReferenceSegment>,
    /// A load trajectory: its position, velocity and acceleration replace the segments' load
    /// velocity (the segments still give yaw and the rest).
    pub path: Option<LoadTrajectory>,
}

impl ReferenceProfile {
    /// The reference at time `t`, with the ramp's rates and accelerations as feedforward
    /// (`load_acceleration`, `attitude_rates`, `attitude_accel`).
    pub fn at(&self, t: f64) -> Reference {
        let r = self.of_segments(t);
        match &self.path {
            None => r,
            Some(path) => {
                let p = path.at(t);
                Reference {
                    load_position: Some(p.position),
                    load_velocity: p.velocity,
                    load_acceleration: p.acceleration,
                    ..r
                }
            }
        }
    }

    /// The segments' reference at `t`.
    fn of_segments(&self, t: f64) -> Reference {
        let Some(i) = self.segments.iter().rposition(|s| s.t_start <= t + 1e-12) else {
            return self
                .segments
                .first()
                .map(|s| s.reference)
                .unwrap_or_default();
        };
        let seg = &self.segments[i];
        let tau = if seg.ramp > 0.0 {
            (t - seg.t_start) / seg.ramp
        } else {
            1.0
        };
        if i == 0 || tau >= 1.0 {
            return seg.reference;
        }
        let (a, b) = (&self.segments[i - 1].reference, &seg.reference);
        // s(τ) = 10τ³ − 15τ⁴ + 6τ⁵ and its time derivatives.
        let s = tau * tau * tau * (10.0 - 15.0 * tau + 6.0 * tau * tau);
        let ds = 30.0 * tau * tau * (1.0 - tau) * (1.0 - tau) / seg.ramp;
        let dds = 60.0 * tau * (1.0 - tau) * (1.0 - 2.0 * tau) / (seg.ramp * seg.ramp);
        let mut attitude = a.attitude + (b.attitude - a.attitude) * s;
        attitude.z = a.yaw + (b.yaw - a.yaw) * s;
        let mut d_att = b.attitude - a.attitude;
        d_att.z = b.yaw - a.yaw;
        // A move between held load positions: the ramp's velocity and acceleration are fed
        // forward (the segments' load velocities are zero then, checked by the config).
        let (load_position, load_acceleration) = match (a.load_position, b.load_position) {
            (Some(pa), Some(pb)) => (
                Some(pa + (pb - pa) * s),
                (b.load_velocity - a.load_velocity) * ds + (pb - pa) * dds,
            ),
            _ => (b.load_position, (b.load_velocity - a.load_velocity) * ds),
        };
        let load_velocity = a.load_velocity + (b.load_velocity - a.load_velocity) * s;
        let load_velocity = match (a.load_position, b.load_position) {
            (Some(pa), Some(pb)) => load_velocity + (pb - pa) * ds,
            _ => load_velocity,
        };
        Reference {
            load_velocity,
            load_acceleration,
            load_position,
            yaw: attitude.z,
            attitude,
            attitude_rates: d_att * ds,
            attitude_accel: d_att * dds,
            collective: a.collective + (b.collective - a.collective) * s,
        }
    }
}
