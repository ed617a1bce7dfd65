//! Actuators: first-order motor lag and per-rotor thrust limits, between the mixer and the
//! plant (docs/architecture.md 1). The controllers already saturate with the priority of docs/controller.md P6
//! (keep roll/pitch torque, give up the collective first); this clips what reaches the plant.

use serde::{Deserialize, Serialize};

/// `[actuators]` in a scenario.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ActuatorSettings {
    /// Motor time constant [s] (docs/parameters.md 5.4: 0.03); 0 = no lag.
    pub motor_time_constant_s: f64,
    /// Clip each rotor to [0, `max_rotor_thrust`] of the vehicle.
    pub limit_thrust: bool,
}

/// Rotor states of one run.
#[derive(Clone, Debug)]
pub struct Actuators {
    spec: ActuatorSettings,
    max_thrust: f64,
    thrust: Option<[f64; 4]>,
    /// `(dt, 1 − e^{−dt/τ})` of the last step: the lag's coefficient, computed once per step
    /// length.
    lag: Option<(f64, f64)>,
}

impl Actuators {
    /// Motors that start at the first command (no spin-up transient).
    pub fn new(spec: ActuatorSettings, max_thrust: f64) -> Self {
        Self {
            spec,
            max_thrust,
            thrust: None,
            lag: None,
        }
    }

    /// The thrusts [N] the rotors deliver over the next `dt` for commands `cmd`: the exact
    /// first-order response `f ← f + (c − f)(1 − e^{−dt/τ})`, then the limits.
    pub fn apply(&mut self, cmd: &[f64; 4], dt: f64) -> [f64; 4] {
        let limit = |x: f64| {
            if self.spec.limit_thrust {
                x.clamp(0.0, self.max_thrust)
            } else {
                x
            }
        };
        let target = cmd.map(limit);
        let f = match (self.thrust, self.spec.motor_time_constant_s) {
            (Some(f), tau) if tau > 0.0 => {
                let a = match self.lag {
                    Some((h, a)) if h == dt => a,
                    _ => {
                        let a = 1.0 - (-dt / tau).exp();
                        self.lag = Some((dt, a));
                        a
                    }
                };
                [0, 1, 2, 3].map(|i| f[i] + (target[i] - f[i]) * a)
            }
            _ => target,
        };
        self.thrust = Some(f);
        f
    }
}
