//! The controllers the paper compares against (docs/baselines.md): offset-agnostic backstepping,
//! Zeng & Sreenath's geometric controller, and a plain cascaded PID. Same bandwidths as the
//! proposed loops unless told otherwise.

pub mod backstepping;
pub mod geometric;
pub mod pid;

pub use backstepping::{Backstepping, BacksteppingGains};
pub use geometric::{Geometric, GeometricGains};
pub use pid::{CascadedPid, PidGains};

use nalgebra::Vector3;

use crate::cascade::inversions::{attitude_from_thrust, thrust_constraint};
use crate::{Estimate, Reference};

/// Limits shared by the point-mass outer loops.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ThrustLimits {
    /// `F_up` [N].
    pub max_collective: f64,
    /// `F_min` [N].
    pub min_collective: f64,
    /// Limit of |φ_d|, |θ_d| [rad].
    pub max_tilt: f64,
}

impl Default for ThrustLimits {
    fn default() -> Self {
        Self {
            max_collective: 25.0,
            min_collective: 0.5,
            max_tilt: 35f64.to_radians(),
        }
    }
}

/// A point-mass velocity loop's output.
pub(crate) struct PointMass {
    pub thrust_vector: Vector3<f64>,
    pub attitude: Vector3<f64>,
    pub collective: f64,
    pub limited: bool,
}

/// Velocity loop that treats the vehicle as a point mass `m` at the CoM ("ignores the offset"):
/// `F = m (a − g e3)`, `a = a_ref + k ∘ (v_ref − v_q)`, then the paper's thrust constraint and
/// attitude inversion (docs/controller.md 3 steps 7-8), which are not offset-specific.
pub(crate) fn point_mass_thrust(
    e: &Estimate,
    r: &Reference,
    accel_cmd: &Vector3<f64>,
    mass: f64,
    gravity: f64,
    limits: &ThrustLimits,
) -> PointMass {
    let f = (accel_cmd - Vector3::z() * gravity) * mass;
    let (fr, mut limited) = thrust_constraint(&f, limits.min_collective, limits.max_collective);
    let (mut phi, mut theta) = attitude_from_thrust(&fr, e.attitude.z);
    let lim = limits.max_tilt;
    if phi.abs() > lim || theta.abs() > lim {
        phi = phi.clamp(-lim, lim);
        theta = theta.clamp(-lim, lim);
        limited = true;
    }
    let collective = fr.z / (libm_cos(phi) * libm_cos(theta));
    PointMass {
        thrust_vector: fr,
        attitude: Vector3::new(phi, theta, r.yaw),
        collective,
        limited,
    }
}

fn libm_cos(x: f64) -> f64 {
    nalgebra::ComplexField::cos(x)
}
