//! Several vehicles carrying one point load (docs/team.md 4): the cooperative geometric law of
//! Lee, Sreenath and Kumar (CDC 2013, "Geometric control of cooperating multiple quadrotor UAVs
//! with a suspended payload"), reduced to a point-mass load, in three parts that need no
//! allocation: the load's force law ([`LoadForceLaw`]), its distribution over the cables
//! ([`distribute`]), and each vehicle's cable-direction and attitude law ([`CableFollower`]).
//!
//! Frames: NED and FRD. Their z-up "ẍ + g e3" becomes `ẍ − g e3`, their body-up thrust axis
//! `R e3` becomes `−R e3`. The cable unit vector `q_i` points from the hook to the load (our
//! `n`), as theirs points from the quadrotor to the payload.
//!
//! Their simplifications, kept and stated: the desired cable directions are held constant
//! between ticks (`q̇_d = ω_d = ω̇_d = 0`), and so are the desired attitudes (`Ω_d = Ω̇_d = 0`),
//! as in the one-vehicle geometric baseline. The hook offset, which their model has not, enters
//! as a feedforward: the torque of the desired tension about the CoM is cancelled.

use nalgebra::Vector3;

use crate::kinematics::{
    attitude_from_axis, body_to_inertial, cable_direction, euler_rate_matrix, swing_jacobian, vee,
};
use crate::mixer::saturate;
use crate::{Command, Estimate, Reference, VehicleModel};

/// Gains of the cooperative law, per unit mass.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CooperativeGains {
    /// Load position gain `k_x` [1/s²] (N, E, D).
    pub k_x: Vector3<f64>,
    /// Load velocity gain `k_v` [1/s] (N, E, D).
    pub k_v: Vector3<f64>,
    /// Cable direction gain `k_q` [1/s²].
    pub k_q: f64,
    /// Cable rate gain `k_ω` [1/s].
    pub k_w: f64,
    /// Attitude gain `k_R` [1/s²] per body axis.
    pub k_r: Vector3<f64>,
    /// Body-rate gain `k_Ω` [1/s] per body axis.
    pub k_omega: Vector3<f64>,
}

impl Default for CooperativeGains {
    /// The cable and attitude loops of the one-vehicle geometric baseline (`(s+3.2)² + 1` and
    /// `(s+13.6)² + 1`, yaw `(s+5.2)² + 1`); the load loop a third of the cable loop's
    /// bandwidth, `s² + 1.6 s + 1` horizontally (ζ = 0.8) and `s² + 2.8 s + 2` vertically.
    fn default() -> Self {
        Self {
            k_x: Vector3::new(1.0, 1.0, 2.0),
            k_v: Vector3::new(1.6, 1.6, 2.8),
            k_q: 3.2 * 3.2 + 1.0,
            k_w: 6.4,
            k_r: Vector3::new(13.6 * 13.6 + 1.0, 13.6 * 13.6 + 1.0, 5.2 * 5.2 + 1.0),
            k_omega: Vector3::new(27.2, 27.2, 10.4),
        }
    }
}

crate::gains::tunable!(CooperativeGains {
    "k_x" => k_x: 3, Positive, "1/s²", "load position gain k_x (N, E, D), per unit mass";
    "k_v" => k_v: 3, Positive, "1/s", "load velocity gain k_v (N, E, D), per unit mass";
    "k_q" => k_q: 1, Positive, "1/s²", "cable direction gain k_q";
    "k_w" => k_w: 1, Positive, "1/s", "cable rate gain k_ω";
    "k_r" => k_r: 3, Positive, "1/s²", "attitude gain k_R (body x, y, z)";
    "k_omega" => k_omega: 3, Positive, "1/s", "body-rate gain k_Ω (body x, y, z)";
});

/// The load's force law: the total force the cables should put on the load,
/// `F = m_p (ẍ_d − g e3 − k_x e_x − k_v e_v)` (their eq. for `F_d`, point mass, NED).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LoadForceLaw {
    /// Load mass `m_p` [kg] as the law believes it.
    pub load_mass: f64,
    /// Gravity [m/s²].
    pub gravity: f64,
    /// Gains (`k_x`, `k_v` are read).
    pub gains: CooperativeGains,
}

impl LoadForceLaw {
    /// `F` [N] for the load at `position` moving at `velocity` [m, m/s]; without a reference
    /// position, the velocity alone is tracked (`e_x = 0`).
    pub fn force(
        &self,
        position: &Vector3<f64>,
        velocity: &Vector3<f64>,
        reference: &Reference,
    ) -> Vector3<f64> {
        let e_x = reference
            .load_position
            .map_or(Vector3::zeros(), |p| position - p);
        let e_v = velocity - reference.load_velocity;
        (reference.load_acceleration
            - Vector3::z() * self.gravity
            - self.gains.k_x.component_mul(&e_x)
            - self.gains.k_v.component_mul(&e_v))
            * self.load_mass
    }
}

/// Each cable's desired force on the load `μ_i` [N] for a total `force`: the least-norm
/// distribution `F/N` plus the nominal internal forces `μ_i0 − F_0/N` (their null-space term,
/// which holds the vehicles apart), where `nominal` are the hover's `μ_i0` and `F_0 = Σ μ_i0`.
/// `out` has one entry per cable.
pub fn distribute(force: &Vector3<f64>, nominal: &[Vector3<f64>], out: &mut [Vector3<f64>]) {
    let n = nominal.len() as f64;
    let f0: Vector3<f64> = nominal.iter().sum();
    for (mu, mu0) in out.iter_mut().zip(nominal) {
        *mu = mu0 + (force - f0) / n;
    }
}

/// One vehicle's part of the cooperative law: from its cable's desired force `μ_i` to its
/// thrust vector (their `u_i = u_i∥ + u_i⊥`), its attitude and its rotor thrusts.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CableFollower {
    /// The vehicle as the law believes it is.
    pub vehicle: VehicleModel,
    /// Gains (`k_q`, `k_w`, `k_r`, `k_omega` are read).
    pub gains: CooperativeGains,
    /// Upper bound of the thrust [N].
    pub max_collective: f64,
}

impl CableFollower {
    /// The command for one tick: `mu` is the cable's desired force on the load [N] and
    /// `load_accel` the load's commanded acceleration less gravity, `a = F/m_p` [m/s²].
    pub fn update(
        &self,
        e: &Estimate,
        mu: &Vector3<f64>,
        load_accel: &Vector3<f64>,
        yaw: f64,
    ) -> Command {
        let v = self.vehicle;
        let g = self.gains;
        let (m, l) = (v.uav_mass, v.cable_length);
        let q = cable_direction(&e.swing_angles);
        let q_dot = swing_jacobian(&e.swing_angles) * e.swing_rates;
        let w_cable = q.cross(&q_dot);
        // The desired direction points from the hook to the load, against the cable's pull.
        let q_d = -mu.normalize();
        let e_q = q_d.cross(&q);
        // u∥ = q (q·μ + m l |ω|² + m q·a): the tension the cable must carry (q·μ < 0).
        let u_par = q * (q.dot(mu) + m * l * w_cable.norm_squared() + m * q.dot(load_accel));
        // u⊥ = m l q × (−k_q e_q − k_ω ω) − m q̂² a.
        let u_perp = q.cross(&(-e_q * g.k_q - w_cable * g.k_w)) * (m * l)
            + (load_accel - q * q.dot(load_accel)) * m;
        let u = u_par + u_perp;
        let r = body_to_inertial(&e.attitude);
        let up = -r.column(2);
        let thrust = u.dot(&up).clamp(0.0, self.max_collective);
        let r_d = attitude_from_axis(&(-u.normalize()), yaw);
        let w = euler_rate_matrix(&e.attitude) * e.attitude_rates;
        let e_r = vee(&(r_d.transpose() * r - r.transpose() * r_d)) * 0.5;
        let inertia = v.uav_inertia;
        // The desired tension's torque about the CoM through the hook, cancelled.
        let tension = (-q.dot(mu)).max(0.0);
        let hook = v.suspension_point.cross(&(r.transpose() * q * tension));
        let torque = inertia
            .component_mul(&(-g.k_r.component_mul(&e_r) - g.k_omega.component_mul(&w)))
            + w.cross(&inertia.component_mul(&w))
            - hook;
        let mut cmd = Command {
            collective: -thrust,
            body_torque: torque,
            tension_desired: *mu,
            thrust_vector: u,
            attitude_desired: crate::kinematics::euler_from_rotation(&r_d),
            ..Command::default()
        };
        let (f, clipped) = saturate(&v.mixer(), -thrust, &torque, v.max_rotor_thrust);
        cmd.rotor_thrusts = f;
        cmd.saturated = clipped || thrust >= self.max_collective;
        cmd
    }
}
