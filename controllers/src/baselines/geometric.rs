//! Zeng & Sreenath (ACC 2019), geometric control of a quadrotor with a load suspended from an
//! offset, as in the authors' public code (docs/baselines.md 2), with its simplification: the UAV's
//! angular acceleration is taken as zero in the reference (`Ω_d = Ω̇_d = 0`, no `R (Ω̇)^ r`).
//!
//! Frames: the law is written with vectors and cross products only, so it holds in any
//! right-handed frame. Converting from their z-up world once: "v̇_L + g e3" (load acceleration
//! minus gravity) becomes `a_L − g_vec` with `g_vec = +g e3` in NED, and their body-up thrust
//! axis `R e3` becomes `−R e3` (FRD). The cable unit vector `q` is hook -> load (= our `n`).

use nalgebra::{Matrix3, Vector3};

use crate::kinematics::{
    attitude_from_axis, body_to_inertial, cable_direction, euler_rate_matrix,
    euler_rate_matrix_dot, load_velocity, skew, swing_jacobian, vee,
};
use crate::mixer::saturate;
use crate::{Command, Controller, Estimate, Reference, VehicleModel};

/// Gains, chosen for the same bandwidths as the proposed loops.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GeometricGains {
    /// Load velocity gain `k_v` [1/s] (per unit mass, like the proposed `K_ξp`).
    pub k_v: Vector3<f64>,
    /// Cable direction gain `k_q` [1/s²].
    pub k_q: f64,
    /// Cable rate gain `k_ω` [1/s].
    pub k_w: f64,
    /// Attitude gain `k_R` [1/s²] per axis.
    pub k_r: Vector3<f64>,
    /// Body-rate gain `k_Ω` [1/s] per axis.
    pub k_omega: Vector3<f64>,
}

impl Default for GeometricGains {
    /// `s² + k_Ω s + k_R` = the proposed inner loop's `(s+13.6)² + 1` (yaw `(s+5.2)² + 1`), and
    /// `s² + k_ω s + k_q` = the swing loop's `(s+3.2)² + 1`.
    fn default() -> Self {
        Self {
            k_v: Vector3::new(1.4, 1.4, 4.0),
            k_q: 3.2 * 3.2 + 1.0,
            k_w: 6.4,
            k_r: Vector3::new(13.6 * 13.6 + 1.0, 13.6 * 13.6 + 1.0, 5.2 * 5.2 + 1.0),
            k_omega: Vector3::new(27.2, 27.2, 10.4),
        }
    }
}

crate::gains::tunable!(GeometricGains {
    "k_v" => k_v: 3, Positive, "1/s", "load velocity gain k_v (N, E, D), per unit mass";
    "k_q" => k_q: 1, Positive, "1/s²", "cable direction gain k_q";
    "k_w" => k_w: 1, Positive, "1/s", "cable rate gain k_ω";
    "k_r" => k_r: 3, Positive, "1/s²", "attitude gain k_R (body x, y, z)";
    "k_omega" => k_omega: 3, Positive, "1/s", "body-rate gain k_Ω (body x, y, z)";
});

/// The geometric controller.
#[derive(Clone, Debug)]
pub struct Geometric {
    /// Vehicle.
    pub vehicle: VehicleModel,
    /// Gains.
    pub gains: GeometricGains,
    /// Outer loops on; off tracks `Reference::attitude` with `Reference::collective` (E1).
    pub outer_loops: bool,
    /// Upper bound of the thrust [N].
    pub max_collective: f64,
}

/// The terms of the coupled model (docs/baselines.md 2) at one state. `A12 = m_Q q q_bᵀ r^` is
/// left out: it multiplies Ω̇, which the simplification sets to zero.
struct Coupled {
    a11: Matrix3<f64>,
    a21: Matrix3<f64>,
    a22: Matrix3<f64>,
    g1: Matrix3<f64>,
    g2: Matrix3<f64>,
    d1: Vector3<f64>,
    d2: Vector3<f64>,
}

impl Coupled {
    fn new(
        v: &VehicleModel,
        r: &Matrix3<f64>,
        w: &Vector3<f64>,
        q: &Vector3<f64>,
        q_dot: &Vector3<f64>,
    ) -> Self {
        let (mq, ml, l) = (v.uav_mass, v.load_mass, v.cable_length);
        let off = v.suspension_point;
        let qb = r.transpose() * q;
        let rh = skew(&off);
        let j = Matrix3::from_diagonal(&v.uav_inertia);
        let rq = rh * qb;
        // q_bᵀ Ω^² r − l |ω|², with |ω| = |q × q̇| = |q̇| for a unit q.
        let s = qb.dot(&w.cross(&w.cross(&off))) - l * q_dot.norm_squared();
        Self {
            a11: Matrix3::identity() * (mq + ml),
            a21: -rq * q.transpose() * mq,
            a22: j + rq * rq.transpose() * mq,
            g1: q * q.transpose() * (mq * l),
            g2: -rq * q.transpose() * (mq * l),
            d1: q * (mq * s),
            d2: -rq * (mq * s),
        }
    }
}

impl Geometric {
    /// The controller with its default (matched-bandwidth) gains.
    pub fn new(vehicle: VehicleModel, gains: GeometricGains) -> Self {
        Self {
            vehicle,
            gains,
            outer_loops: true,
            max_collective: 25.0,
        }
    }

    /// `W2 = −Ω^ Rᵀ R_d Ω_d + Rᵀ R_d Ω̇_d − k_R e_R − k_Ω e_Ω` with the SO(3) errors of
    /// Lee-Leok-McClamroch, `e_R = ½(R_dᵀR − RᵀR_d)^∨`, `e_Ω = Ω − RᵀR_d Ω_d`.
    fn w2(
        &self,
        r: &Matrix3<f64>,
        r_d: &Matrix3<f64>,
        w: &Vector3<f64>,
        w_d: &Vector3<f64>,
        w_dot_d: &Vector3<f64>,
    ) -> Vector3<f64> {
        let e_r = vee(&(r_d.transpose() * r - r.transpose() * r_d)) * 0.5;
        let rr = r.transpose() * r_d;
        let e_w = w - rr * w_d;
        -w.cross(&(rr * w_d)) + rr * w_dot_d
            - self.gains.k_r.component_mul(&e_r)
            - self.gains.k_omega.component_mul(&e_w)
    }
}

impl Controller for Geometric {
    fn name(&self) -> &'static str {
        "geometric"
    }

    fn update(&mut self, e: &Estimate, reference: &Reference, _dt: f64) -> Command {
        let v = self.vehicle;
        let (mq, l) = (v.uav_mass, v.cable_length);
        let g_vec = Vector3::z() * v.gravity;
        let r = body_to_inertial(&e.attitude);
        let w = euler_rate_matrix(&e.attitude) * e.attitude_rates;
        let q = cable_direction(&e.swing_angles);
        let q_dot = swing_jacobian(&e.swing_angles) * e.swing_rates;
        let c = Coupled::new(&v, &r, &w, &q, &q_dot);
        let q_hat = skew(&q);
        let mut cmd = Command::default();
        let (mut w_d, mut w_dot_d) = (Vector3::zeros(), Vector3::zeros());
        let (r_d, w1, u_par, collective) = if self.outer_loops {
            let load_velocity = load_velocity(
                &e.uav_velocity,
                &r,
                &w,
                &v.suspension_point,
                &swing_jacobian(&e.swing_angles),
                &e.swing_rates,
                l,
            );
            // W1 = ẍ_Ld − g_vec − k_v e_v (velocity mode: no position error).
            let w1 = reference.load_acceleration
                - g_vec
                - self
                    .gains
                    .k_v
                    .component_mul(&(load_velocity - reference.load_velocity));
            // F = A11 W1 + A12 W2 − d1 with W2 ≈ 0: the reference generator's Ω̇ ≈ 0
            // simplification (docs/baselines.md 2), which the paper criticises.
            let f = c.a11 * w1 - c.d1;
            let u_par = q * (f.dot(&q) / (mq * l));
            let q_d = -f.normalize();
            let e_q = q_hat * q_hat * q_d;
            let e_w = q_dot; // q̇_d = 0: e_ω = q̇ − (q_d × q̇_d) × q
            let u_perp = e_q * self.gains.k_q
                + e_w * self.gains.k_w
                + q_hat * q_hat * r * w.cross(&w.cross(&v.suspension_point)) / l;
            let u = u_par + u_perp;
            // Thrust along body up (−R e3 in FRD): f = m_Q l (u · b_up), F_l = −f.
            let up = -r.column(2);
            let thrust = (mq * l * u.dot(&up)).clamp(0.0, self.max_collective);
            let b3 = -u.normalize();
            cmd.thrust_vector = u * (mq * l);
            (attitude_from_axis(&b3, reference.yaw), w1, u_par, -thrust)
        } else {
            // E1: attitude alone. The cable feedforward uses the first row of the coupled
            // model under Ω̇ ≈ 0: A11 W1 = G1 u_∥ + d1.
            let u = r.column(2) * (reference.collective / (mq * l));
            let u_par = q * q.dot(&u);
            let w1 = c.a11.try_inverse().unwrap_or_else(Matrix3::identity) * (c.g1 * u_par + c.d1);
            // Desired body rate and its derivative from the shaped Euler reference.
            let rv_d = euler_rate_matrix(&reference.attitude);
            w_d = rv_d * reference.attitude_rates;
            w_dot_d = rv_d * reference.attitude_accel
                + euler_rate_matrix_dot(&reference.attitude, &reference.attitude_rates)
                    * reference.attitude_rates;
            (
                body_to_inertial(&reference.attitude),
                w1,
                u_par,
                reference.collective,
            )
        };
        let w2 = self.w2(&r, &r_d, &w, &w_d, &w_dot_d);
        let j = Matrix3::from_diagonal(&v.uav_inertia);
        let m = w.cross(&(j * w)) + c.a21 * w1 + c.a22 * w2 - c.g2 * u_par - c.d2;
        cmd.attitude_desired = crate::kinematics::euler_from_rotation(&r_d);
        cmd.collective = collective;
        cmd.body_torque = m;
        let (f, clipped) = saturate(&v.mixer(), collective, &m, v.max_rotor_thrust);
        cmd.rotor_thrusts = f;
        cmd.saturated = clipped;
        cmd
    }
}
