//! A plain cascaded PID, PX4-style (docs/baselines.md 4): velocity PI -> point-mass thrust vector ->
//! attitude P -> body-rate PD. Offset-agnostic. The paper flies it for take-off and landing.

use nalgebra::Vector3;

use super::{point_mass_thrust, ThrustLimits};
use crate::kinematics::{euler_rate_matrix, wrap_angle};
use crate::mixer::saturate;
use crate::{Command, Controller, Estimate, Reference, VehicleModel};

/// Loop gains.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PidGains {
    /// Velocity P [1/s].
    pub velocity_p: Vector3<f64>,
    /// Velocity I [1/s²].
    pub velocity_i: Vector3<f64>,
    /// Attitude P [1/s]: body-rate setpoint per radian of error.
    pub attitude_p: Vector3<f64>,
    /// Rate P [1/s]: angular acceleration per rad/s of rate error.
    pub rate_p: Vector3<f64>,
}

impl Default for PidGains {
    /// Attitude and rate gains give `s² + k_r s + k_r k_a` = the proposed inner loop's
    /// `(s + 13.6)² + 1` for roll/pitch and `(s + 5.2)² + 1` for yaw.
    fn default() -> Self {
        let kr = Vector3::new(27.2, 27.2, 10.4);
        let ka =
            Vector3::new(13.6 * 13.6 + 1.0, 13.6 * 13.6 + 1.0, 5.2 * 5.2 + 1.0).component_div(&kr);
        Self {
            velocity_p: Vector3::new(1.4, 1.4, 4.0),
            velocity_i: Vector3::new(0.1, 0.1, 0.4),
            attitude_p: ka,
            rate_p: kr,
        }
    }
}

crate::gains::tunable!(PidGains {
    "velocity_p" => velocity_p: 3, Positive, "1/s", "velocity P (N, E, D)";
    "velocity_i" => velocity_i: 3, NonNegative, "1/s²", "velocity I (N, E, D); 0 switches it off";
    "attitude_p" => attitude_p: 3, Positive, "1/s", "attitude P: body-rate setpoint per radian (roll, pitch, yaw)";
    "rate_p" => rate_p: 3, Positive, "1/s", "body-rate P: angular acceleration per rad/s (x, y, z)";
});

/// The cascaded PID.
#[derive(Clone, Debug)]
pub struct CascadedPid {
    /// Vehicle.
    pub vehicle: VehicleModel,
    /// Gains.
    pub gains: PidGains,
    /// Limits.
    pub limits: ThrustLimits,
    /// Outer (velocity) loop on.
    pub outer_loops: bool,
    integral: Vector3<f64>,
}

impl CascadedPid {
    /// A PID with the given gains.
    pub fn new(vehicle: VehicleModel, gains: PidGains) -> Self {
        Self {
            vehicle,
            gains,
            limits: ThrustLimits::default(),
            outer_loops: true,
            integral: Vector3::zeros(),
        }
    }
}

impl Controller for CascadedPid {
    fn name(&self) -> &'static str {
        "pid"
    }

    /// The point-mass thrust of UAV and load, `(m_q + m_p)(a − g e3)`.
    fn feedforward_mass(&self) -> Option<f64> {
        Some(self.vehicle.uav_mass + self.vehicle.load_mass)
    }

    fn reset(&mut self) {
        self.integral = Vector3::zeros();
    }

    fn update(&mut self, e: &Estimate, r: &Reference, dt: f64) -> Command {
        let v = self.vehicle;
        let g = self.gains;
        let mut cmd = Command::default();
        let mut rates_d = Vector3::zeros();
        let (eta_d, collective) = if self.outer_loops {
            let err = r.load_velocity - e.uav_velocity;
            let accel = r.load_acceleration
                + g.velocity_p.component_mul(&err)
                + g.velocity_i.component_mul(&self.integral);
            let pm = point_mass_thrust(
                e,
                r,
                &accel,
                v.uav_mass + v.load_mass,
                v.gravity,
                &self.limits,
            );
            // Anti-windup: integrate only while nothing saturates.
            if !pm.limited {
                self.integral += err * dt;
            }
            cmd.thrust_vector = pm.thrust_vector;
            cmd.saturated |= pm.limited;
            (pm.attitude, pm.collective)
        } else {
            rates_d = r.attitude_rates;
            (r.attitude, r.collective)
        };
        let mut err = eta_d - e.attitude;
        err.z = wrap_angle(err.z);
        // Rate setpoint from the Euler error (R_v maps Euler rates to body rates).
        let rv = euler_rate_matrix(&e.attitude);
        let w_d = rv * (g.attitude_p.component_mul(&err) + rates_d);
        let w = rv * e.attitude_rates;
        let i = v.uav_inertia;
        let tau =
            i.component_mul(&g.rate_p.component_mul(&(w_d - w))) + w.cross(&i.component_mul(&w));
        cmd.attitude_desired = eta_d;
        cmd.collective = collective;
        cmd.body_torque = tau;
        let (f, clipped) = saturate(&v.mixer(), collective, &tau, v.max_rotor_thrust);
        cmd.rotor_thrusts = f;
        cmd.saturated |= clipped;
        cmd
    }
}
