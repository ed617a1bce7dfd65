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
    let (u, p, w, s, v_d) = (
        &e.uav_velocity,
        &e.uav_position,
        &e.attitude_rates,
        &e.swing_angles,
        &r.load_velocity,
    );
    let (a, sr) = (&e.attitude, &e.swing_rates);
    let values: [f64; OBSERVATION_DIM] = [
        u.x,
        u.y,
        u.z,
        p.x,
        p.y,
        p.z,
        a.x,
        a.y,
        wrap_angle(a.z),
        w.x,
        w.y,
        w.z,
        s.x,
        s.y,
        sr.x,
        sr.y,
        v_d.x,
        v_d.y,
        v_d.z,
        error.x,
        error.y,
        error.z,
        wrap_angle(r.yaw),
    ];
    let obs = &mut obs[..OBSERVATION_DIM];
    for ((o, x), h) in obs.iter_mut().zip(values).zip(HIGH) {
        // Non-finite only if the plant failed this step (the episode terminates).
        *o = if x.is_finite() { x.clamp(-h, h) } else { 0.0 };
    }
}
