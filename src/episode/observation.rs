//! The observation an agent gets (docs/learning.md 3): the sensors' estimate, as a controller
//! sees it, and the reference. Layout and bounds are fixed and named here once.

use std::f64::consts::{FRAC_PI_2, PI};

use crate::drive::wrap_angle;
use crate::plant::{MAX_DISTANCE_M, MAX_RATE_RAD_S, MAX_SPEED_M_S};
use uosl_controllers::position::LoadPositionLoop;
use uosl_controllers::{Estimate, Reference, VehicleModel};

/// Number of observation components.
pub const OBSERVATION_DIM: usize = 23;

/// Each component's name (SI units, radians), in order.
pub const OBSERVATION_NAMES: [&str; OBSERVATION_DIM] = [
    "uav_velocity_n",
    "uav_velocity_e",
    "uav_velocity_d",
    "uav_position_n",
    "uav_position_e",
    "uav_position_d",
    "roll",
    "pitch",
    "yaw",
    "roll_rate",
    "pitch_rate",
    "yaw_rate",
    "swing_alpha",
    "swing_beta",
    "swing_alpha_rate",
    "swing_beta_rate",
    "load_velocity_d_n",
    "load_velocity_d_e",
    "load_velocity_d_d",
    "load_position_error_n",
    "load_position_error_e",
    "load_position_error_d",
    "yaw_d",
];

/// Lowest and highest value of each component: the domain the plants keep (docs/model.md:
/// distance, speed and rates; roll, pitch and swing short of ±90°), yaw wrapped to ±π. An
/// episode ends before its true state leaves them; a noisy estimate is clipped to them.
pub fn observation_bounds() -> ([f64; OBSERVATION_DIM], [f64; OBSERVATION_DIM]) {
    (HIGH.map(|h| -h), HIGH)
}

/// The upper bounds (the lower ones are their negatives).
const HIGH: [f64; OBSERVATION_DIM] = {
    let (v, p, a, y, r, e) = (
        MAX_SPEED_M_S,
        MAX_DISTANCE_M,
        FRAC_PI_2,
        PI,
        MAX_RATE_RAD_S,
        2.0 * MAX_DISTANCE_M,
    );
    [
        v, v, v, p, p, p, a, a, y, r, r, r, a, a, r, r, v, v, v, e, e, e, y,
    ]
};

/// Writes the observation of estimate `e` and reference `r` into `obs`. The load position
/// error `ξ_pd − ξ̂_p` uses the believed vehicle `v` (as the position loop does); it is zero for
/// a velocity reference.
pub fn write(e: &Estimate, r: &Reference, v: &VehicleModel, obs: &mut [f64]) {
    let error = r
        .load_position
        .map(|p| p - LoadPositionLoop::estimated_load_position(v, e))
        .unwrap_or_default();
    let mut attitude = e.attitude;
    attitude.z = wrap_angle(attitude.z);
    let parts: [&[f64]; 9] = [
        e.uav_velocity.as_slice(),
        e.uav_position.as_slice(),
        attitude.as_slice(),
        e.attitude_rates.as_slice(),
        e.swing_angles.as_slice(),
        e.swing_rates.as_slice(),
        r.load_velocity.as_slice(),
        error.as_slice(),
        &[wrap_angle(r.yaw)],
    ];
    let (lo, hi) = observation_bounds();
    let mut i = 0;
    for p in parts {
        for &x in p {
            // Non-finite only if the plant failed this step (the episode terminates).
            obs[i] = if x.is_finite() {
                x.clamp(lo[i], hi[i])
            } else {
                0.0
            };
            i += 1;
        }
    }
    debug_assert_eq!(i, OBSERVATION_DIM);
}
