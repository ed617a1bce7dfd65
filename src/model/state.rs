//! The state that both plants report, so that every comparison is one subtraction.

use nalgebra::{SVector, Vector2, Vector3};

/// An 8-vector of generalized coordinates, velocities or forces.
pub type Vector8 = SVector<f64, 8>;

/// Generalized coordinates and velocities `(q, q̇)` (docs/conventions.md 1.1).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct State {
    /// `q = [x_q, y_q, z_q, φ, θ, ψ, α, β]` [m, rad]: UAV CoM (NED), ZYX Euler angles, swing angles.
    pub q: Vector8,
    /// `q̇` [m/s, rad/s].
    pub qdot: Vector8,
}

impl State {
    /// A state from `q` and `q̇`.
    pub fn new(q: Vector8, qdot: Vector8) -> Self {
        Self { q, qdot }
    }

    /// UAV CoM position `ξ_q` [m], NED.
    pub fn uav_position(&self) -> Vector3<f64> {
        self.q.fixed_rows::<3>(0).into_owned()
    }

    /// UAV CoM velocity `ξ̇_q` [m/s], NED.
    pub fn uav_velocity(&self) -> Vector3<f64> {
        self.qdot.fixed_rows::<3>(0).into_owned()
    }

    /// Euler angles `η = [φ, θ, ψ]` [rad].
    pub fn attitude(&self) -> Vector3<f64> {
        self.q.fixed_rows::<3>(3).into_owned()
    }

    /// Euler rates `η̇` [rad/s].
    pub fn attitude_rates(&self) -> Vector3<f64> {
        self.qdot.fixed_rows::<3>(3).into_owned()
    }

    /// Swing angles `σ = [α, β]` [rad].
    pub fn swing_angles(&self) -> Vector2<f64> {
        self.q.fixed_rows::<2>(6).into_owned()
    }

    /// Swing rates `σ̇` [rad/s].
    pub fn swing_rates(&self) -> Vector2<f64> {
        self.qdot.fixed_rows::<2>(6).into_owned()
    }

    /// True when every component is finite.
    pub fn is_finite(&self) -> bool {
        // `v · 0` is ±0 for a finite `v` and NaN for an infinite or NaN one, so the sum is
        // finite exactly when every component is: one pass without a branch per component
        // (checked at every plant step).
        let mut zero = 0.0;
        for i in 0..8 {
            zero += self.q[i] * 0.0 + self.qdot[i] * 0.0;
        }
        zero.is_finite()
    }
}
