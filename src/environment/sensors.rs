//! Sensors: the controller sees an estimate, not the truth (docs/disturbances.md 5). Three sensors, each
//! with its own rate (sample and hold), delay, white Gaussian noise and constant bias, seeded:
//! - IMU/AHRS: attitude `η` and Euler rates `η̇`;
//! - optical flow: UAV velocity `ξ̇_q`;
//! - cable-angle encoder: swing angles `σ` and rates `σ̇` (the paper does not describe it).
//!
//! The UAV position is passed through unchanged (the paper's controllers do not use it).

use std::collections::VecDeque;

use nalgebra::{SVector, Vector2, Vector3};
use rand::rngs::Xoshiro256PlusPlus;
use rand::{RngExt, SeedableRng};
use rand_distr::StandardNormal;

use crate::model::State;
use uosl_controllers::Estimate;

/// One sensor's sampling: its rate and its delay.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct SensorChannel {
    /// Rate [Hz]; 0 = every plant step.
    pub rate_hz: f64,
    /// Delay [s].
    pub delay_s: f64,
}

/// The error model of the three sensors (SI units and radians).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct SensorSettings {
    /// IMU rate and delay.
    pub imu: SensorChannel,
    /// Optical-flow rate and delay.
    pub flow: SensorChannel,
    /// Cable-encoder rate and delay.
    pub swing: SensorChannel,
    /// Attitude noise σ [rad].
    pub attitude_noise: f64,
    /// Attitude bias [rad].
    pub attitude_bias: Vector3<f64>,
    /// Euler-rate noise σ [rad/s].
    pub rate_noise: f64,
    /// Euler-rate bias [rad/s].
    pub rate_bias: Vector3<f64>,
    /// Velocity noise σ [m/s].
    pub velocity_noise: f64,
    /// Swing-angle noise σ [rad].
    pub swing_noise: f64,
    /// Swing-rate noise σ [rad/s].
    pub swing_rate_noise: f64,
    /// RNG seed (combined with the run's seed).
    pub seed: u64,
}

impl SensorSettings {
    /// True when the sensors are perfect (no noise, bias, rate limit or delay).
    pub fn is_perfect(&self) -> bool {
        *self
            == Self {
                seed: self.seed,
                ..Self::default()
            }
    }

    /// True when a sensor adds random noise.
    pub fn has_noise(&self) -> bool {
        [
            self.attitude_noise,
            self.rate_noise,
            self.velocity_noise,
            self.swing_noise,
            self.swing_rate_noise,
        ]
        .iter()
        .any(|s| *s > 0.0)
    }
}

/// A sampled, delayed measurement of N values.
#[derive(Clone, Debug)]
struct Channel<const N: usize> {
    spec: SensorChannel,
    next_sample: f64,
    queue: VecDeque<(f64, SVector<f64, N>)>,
    current: Option<SVector<f64, N>>,
}

impl<const N: usize> Channel<N> {
    fn new(spec: SensorChannel) -> Self {
        Self {
            spec,
            next_sample: 0.0,
            queue: VecDeque::new(),
            current: None,
        }
    }

    /// Feeds the true value at `t` (through `measure`, which adds noise) and returns the value
    /// the controller sees.
    fn update(&mut self, t: f64, measure: impl FnOnce() -> SVector<f64, N>) -> SVector<f64, N> {
        if t >= self.next_sample - 1e-12 {
            self.queue.push_back((t, measure()));
            self.next_sample = if self.spec.rate_hz > 0.0 {
                ((t * self.spec.rate_hz + 1e-9).floor() + 1.0) / self.spec.rate_hz
            } else {
                t
            };
        }
        // The newest measurement at least `delay` old.
        while let Some(&(tm, v)) = self.queue.front() {
            if tm <= t - self.spec.delay_s + 1e-12 {
                self.current = Some(v);
                self.queue.pop_front();
            } else {
                break;
            }
        }
        // Before the first delayed measurement arrives, the first one stands in.
        self.current.unwrap_or_else(|| {
            self.queue
                .front()
                .map(|x| x.1)
                .unwrap_or_else(SVector::zeros)
        })
    }
}

/// The sensors of one run.
#[derive(Clone, Debug)]
pub struct Sensors {
    spec: SensorSettings,
    rng: Xoshiro256PlusPlus,
    imu: Channel<6>,
    flow: Channel<3>,
    swing: Channel<4>,
}

impl Sensors {
    /// Sensors with their own random stream, seeded by `spec.seed` and the run's `seed`.
    pub fn new(spec: SensorSettings, seed: u64) -> Self {
        let rng = Xoshiro256PlusPlus::seed_from_u64(
            spec.seed ^ seed.wrapping_mul(0xD1B5_4A32_D192_ED03) ^ 0x5345_4E53,
        );
        Self {
            spec,
            rng,
            imu: Channel::new(spec.imu),
            flow: Channel::new(spec.flow),
            swing: Channel::new(spec.swing),
        }
    }

    fn noise(rng: &mut Xoshiro256PlusPlus, sigma: f64) -> f64 {
        if sigma > 0.0 {
            sigma * rng.sample::<f64, _>(StandardNormal)
        } else {
            0.0
        }
    }

    /// What the controller sees at time `t` of the true `state`.
    pub fn measure(&mut self, t: f64, state: &State) -> Estimate {
        let truth = perfect_estimate(state);
        let s = self.spec;
        let rng = &mut self.rng;
        let imu = self.imu.update(t, || {
            let att = truth.attitude
                + s.attitude_bias
                + Vector3::from_fn(|_, _| Self::noise(rng, s.attitude_noise));
            let rates = truth.attitude_rates
                + s.rate_bias
                + Vector3::from_fn(|_, _| Self::noise(rng, s.rate_noise));
            SVector::<f64, 6>::from_iterator(att.iter().chain(rates.iter()).copied())
        });
        let rng = &mut self.rng;
        let flow = self.flow.update(t, || {
            truth.uav_velocity + Vector3::from_fn(|_, _| Self::noise(rng, s.velocity_noise))
        });
        let rng = &mut self.rng;
        let swing = self.swing.update(t, || {
            let a = truth.swing_angles + Vector2::from_fn(|_, _| Self::noise(rng, s.swing_noise));
            let r =
                truth.swing_rates + Vector2::from_fn(|_, _| Self::noise(rng, s.swing_rate_noise));
            SVector::<f64, 4>::new(a.x, a.y, r.x, r.y)
        });
        Estimate {
            uav_position: truth.uav_position,
            uav_velocity: flow,
            attitude: imu.fixed_rows::<3>(0).into_owned(),
            attitude_rates: imu.fixed_rows::<3>(3).into_owned(),
            swing_angles: swing.fixed_rows::<2>(0).into_owned(),
            swing_rates: swing.fixed_rows::<2>(2).into_owned(),
            cable_distance: None,
        }
    }
}

/// The estimate a perfect sensor suite gives: the true state in the controller's terms.
pub fn perfect_estimate(state: &State) -> Estimate {
    Estimate {
        uav_velocity: state.uav_velocity(),
        uav_position: state.uav_position(),
        attitude: state.attitude(),
        attitude_rates: state.attitude_rates(),
        swing_angles: state.swing_angles(),
        swing_rates: state.swing_rates(),
        cable_distance: None,
    }
}
