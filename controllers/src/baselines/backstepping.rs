//! Offset-agnostic backstepping ("BS", docs/baselines.md 1): Bouabdallah & Siegwart's per-axis law
//! applied as if the load hung from the CoM. No cable-torque term anywhere; the velocity loop
//! treats the vehicle as a point mass.

use nalgebra::Vector3;

use super::{point_mass_thrust, ThrustLimits};
use crate::kinematics::wrap_angle;
use crate::mixer::saturate;
use crate::{Command, Controller, Estimate, Reference, VehicleModel};

/// BS gains: `(α1, α2)` per axis and the velocity-loop gains.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BacksteppingGains {
    /// `α1` for roll, pitch, yaw (docs/baselines.md: 13.6, 13.6, 5.2 for the same bandwidth).
    pub alpha1: Vector3<f64>,
    /// `α2` for roll, pitch, yaw.
    pub alpha2: Vector3<f64>,
    /// Velocity gains [1/s] (the proposed per-unit-mass `K_ξp`: 1.4, 1.4, 4).
    pub velocity: Vector3<f64>,
}

impl Default for BacksteppingGains {
    fn default() -> Self {
        Self {
            alpha1: Vector3::new(13.6, 13.6, 5.2),
            alpha2: Vector3::new(13.6, 13.6, 5.2),
            velocity: Vector3::new(1.4, 1.4, 4.0),
        }
    }
}

crate::gains::tunable!(BacksteppingGains {
    "alpha1" => alpha1: 3, Positive, "1/s", "backstepping α1 (roll, pitch, yaw)";
    "alpha2" => alpha2: 3, Positive, "1/s", "backstepping α2 (roll, pitch, yaw)";
    "k_velocity" => velocity: 3, Positive, "1/s", "UAV velocity gain (N, E, D)";
});

/// The BS controller.
#[derive(Clone, Debug)]
pub struct Backstepping {
    /// Vehicle.
    pub vehicle: VehicleModel,
    /// Gains.
    pub gains: BacksteppingGains,
    /// Limits of the velocity loop.
    pub limits: ThrustLimits,
    /// Outer (velocity) loop on; off tracks `Reference::attitude` and `Reference::collective`.
    pub outer_loops: bool,
    /// The mass the velocity loop believes it carries [kg] (default `m_q + m_p`).
    pub believed_mass: f64,
}

impl Backstepping {
    /// BS with default gains, believing it carries `m_q + m_p`.
    pub fn new(vehicle: VehicleModel, gains: BacksteppingGains) -> Self {
        Self {
            believed_mass: vehicle.uav_mass + vehicle.load_mass,
            vehicle,
            gains,
            limits: ThrustLimits::default(),
            outer_loops: true,
        }
    }

    /// Body torque of the per-axis backstepping law for a desired attitude with rates and
    /// accelerations: `U = (1/b)(z1 − a ẋ ẏ − α1 (z2 + α1 z1) − α2 z2 + ẍ_d)`,
    /// `z1 = x_d − x`, `z2 = ẋ − ẋ_d − α1 z1` (docs/baselines.md 1; `ẍ_d = 0` there).
    pub fn attitude_torque(
        &self,
        e: &Estimate,
        eta_d: &Vector3<f64>,
        rates_d: &Vector3<f64>,
        accel_d: &Vector3<f64>,
    ) -> Vector3<f64> {
        let i = self.vehicle.uav_inertia;
        let r = e.attitude_rates;
        // a1 θ̇ψ̇, a2 φ̇ψ̇, a3 φ̇θ̇ with a1 = (Iyy−Izz)/Ixx etc. (rotor gyroscopic term dropped).
        let coupling = Vector3::new(
            (i.y - i.z) / i.x * r.y * r.z,
            (i.z - i.x) / i.y * r.x * r.z,
            (i.x - i.y) / i.z * r.x * r.y,
        );
        let mut z1 = eta_d - e.attitude;
        z1.z = wrap_angle(z1.z);
        let (a1, a2) = (self.gains.alpha1, self.gains.alpha2);
        let z2 = r - rates_d - a1.component_mul(&z1);
        let u =
            z1 - coupling - a1.component_mul(&(z2 + a1.component_mul(&z1))) - a2.component_mul(&z2)
                + accel_d;
        i.component_mul(&u)
    }
}

impl Controller for Backstepping {
    fn name(&self) -> &'static str {
        "backstepping"
    }

    /// The point-mass thrust of the believed mass.
    fn feedforward_mass(&self) -> Option<f64> {
        Some(self.believed_mass)
    }

    fn update(&mut self, e: &Estimate, r: &Reference, _dt: f64) -> Command {
        let v = self.vehicle;
        let mut cmd = Command::default();
        let (mut rates_d, mut accel_d) = (Vector3::zeros(), Vector3::zeros());
        let (eta_d, collective) = if self.outer_loops {
            let accel = r.load_acceleration
                + self
                    .gains
                    .velocity
                    .component_mul(&(r.load_velocity - e.uav_velocity));
            let pm = point_mass_thrust(e, r, &accel, self.believed_mass, v.gravity, &self.limits);
            cmd.thrust_vector = pm.thrust_vector;
            cmd.saturated |= pm.limited;
            (pm.attitude, pm.collective)
        } else {
            rates_d = r.attitude_rates;
            accel_d = r.attitude_accel;
            (r.attitude, r.collective)
        };
        cmd.attitude_desired = eta_d;
        cmd.collective = collective;
        cmd.body_torque = self.attitude_torque(e, &eta_d, &rates_d, &accel_d);
        let (f, clipped) = saturate(&v.mixer(), collective, &cmd.body_torque, v.max_rotor_thrust);
        cmd.rotor_thrusts = f;
        cmd.saturated |= clipped;
        cmd
    }
}
