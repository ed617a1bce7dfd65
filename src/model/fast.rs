//! The equations of motion evaluated for integration: the same `M q̈ = Q − C q̇ − G` as
//! [`super::dynamics`] (docs/model.md 2.3-2.6), specialised for speed. `tests/model.rs` checks it
//! against that dense reference to round-off at random states.
//!
//! Everything that does not depend on the input is computed once per state ([`ModelAt`]): the
//! trigonometry, the kinematics, the velocity terms and the factorised mass matrix. The analytic
//! plant keeps the one of the state it ends a step in, which serves both the load motion it
//! reports and the first stage of the next step.
//!
//! **Block solve of M.** `M = [[m I₃, B], [Bᵀ, D]]` with `m = m_q + m_p`,
//! `B = m_p [J_L | l N_σ]` and `D = [[J_q + m_p J_Lᵀ J_L, m_p l J_Lᵀ N_σ], [·, m_p l² diag(1, cα²)]]`.
//! Eliminating the translation (a multiple of the identity) leaves the Schur complement
//! `S = D − BᵀB/m`, which with the reduced mass `μ = m_q m_p/m` and `N_σᵀ N_σ = diag(1, cα²)` is
//! `S = [[J_q + μ J_Lᵀ J_L, μ l J_Lᵀ N_σ], [·, μ l² diag(1, cα²)]]`. Since
//! `J_L = −R_b^i [L]× R_v` and `R_b^i` is orthogonal, `J_q + μ J_Lᵀ J_L = R_vᵀ K R_v` with the
//! constant `K = I_q + μ (|L|² I₃ − L Lᵀ)`. The swing block of `S` is diagonal, so eliminating it
//! too leaves a 3×3 system for `η̈`:
//! `(S_ηη − S_ησ S_σσ⁻¹ S_σηᵀ) η̈ = r_η − S_ησ S_σσ⁻¹ r_σ`, then `σ̈ = S_σσ⁻¹ (r_σ − S_σηᵀ η̈)`
//! and `ξ̈_q = (r_ξ − B [η̈; σ̈])/m`, where `r = [r_ξ; r_η − J_Lᵀ r_ξ m_p/m; r_σ − l N_σᵀ r_ξ m_p/m]`.
//!
//! **Forces grouped by body.** Every force on the load enters through `J_pᵀ` (gravity, the
//! load's share of `C q̇`, external forces), so `Q − C q̇ − G` is `J_pᵀ (f_p + m_p g e3 − m_p a_p)`
//! plus the UAV's own thrust, torques, gravity and gyroscopic terms.

use nalgebra::{Matrix3, Matrix3x2, Vector2, Vector3};

use super::{ExternalWrench, ModelError, Params, State, Vector8};
use uosl_controllers::kinematics::{
    cable_accel_bias_of, cable_direction_of, euler_rate_matrix_dot_of, euler_rate_matrix_of,
    hook_acceleration, load_position, load_velocity, rotation_of, swing_jacobian_of, EulerTrig,
    SwingTrig,
};
use uosl_controllers::Wrench;

/// The input-independent part of the equations of motion at one state.
#[derive(Clone, Debug)]
pub struct ModelAt {
    r: Matrix3<f64>,
    /// `R_v`'s second and third columns (its first is `e1`): `c1 = (0, cφ, −sφ)`,
    /// `c2 = (−sθ, sφ cθ, cφ cθ)`.
    rv_cols: (Vector3<f64>, Vector3<f64>),
    ns: Matrix3x2<f64>,
    /// The offset `L` [m], body axes.
    offset: Vector3<f64>,
    /// Body rate `ω = R_v η̇`.
    w: Vector3<f64>,
    /// `m_p (g e3 − a_p)`: the load's gravity and velocity terms, before external forces.
    load_side: Vector3<f64>,
    /// `m_q g e3`.
    uav_gravity: Vector3<f64>,
    /// `I_q Ṙ_v η̇ + ω × I_q ω`, body axes.
    gyro: Vector3<f64>,
    /// `S_ησ = μ l J_Lᵀ N_σ`.
    s_eta_sigma: Matrix3x2<f64>,
    /// `1 / diag(S_σσ)`.
    s_sigma_inv: Vector2<f64>,
    /// The factorised 3×3 reduced system, `None` at a singular state.
    reduced: Option<Cholesky3>,
    load_position: Vector3<f64>,
    load_velocity: Vector3<f64>,
    sigma_dot: Vector2<f64>,
    uav_velocity: Vector3<f64>,
    /// `(cos θ, cos α)`.
    cos_pitch_and_swing: (f64, f64),
}

impl ModelAt {
    /// Evaluates everything at `state` that the input does not change.
    pub fn new(p: &Params, state: &State) -> Self {
        Self::build(p, state, true)
    }

    /// [`ModelAt::new`] for an intermediate stage of an integrator, which needs the
    /// accelerations only: the load motion is left at zero.
    pub fn stage(p: &Params, state: &State) -> Self {
        Self::build(p, state, false)
    }

    fn build(p: &Params, state: &State, with_load: bool) -> Self {
        // The trigonometry of the state, once (docs/conventions.md 1.2), by the libm crate's
        // sincos (docs/model.md 2.10: speed).
        let et = EulerTrig::with(&state.attitude(), libm::sincos);
        let sw = SwingTrig::with(&state.swing_angles(), libm::sincos);
        let eta_dot = state.attitude_rates();
        let sigma_dot = state.swing_rates();
        let r = rotation_of(&et);
        let rv = euler_rate_matrix_of(&et);
        // R_v = [e1 | c1 | c2], so R_v v = v₁ e1 + v₂ c1 + v₃ c2 and R_vᵀ v = (v₁, c1·v, c2·v):
        // no products with its zeros.
        let (c1, c2) = (rv.column(1).into_owned(), rv.column(2).into_owned());
        let rv_dot_eta = euler_rate_matrix_dot_of(&et, &eta_dot) * eta_dot;
        let w = rv_apply(&c1, &c2, &eta_dot);

        // Kinematics of hook and load (docs/model.md 2.1).
        let offset = p.suspension_point;
        let l = p.cable_length;
        let ns = swing_jacobian_of(&sw);
        let a_p = hook_acceleration(&r, &rv_dot_eta, &w, &offset)
            + cable_accel_bias_of(&sw, &sigma_dot) * l;
        let uav_velocity = state.uav_velocity();
        let (load_position, load_velocity) = if with_load {
            (
                load_position(
                    &state.uav_position(),
                    &r,
                    &offset,
                    &cable_direction_of(&sw),
                    l,
                ),
                load_velocity(&uav_velocity, &r, &w, &offset, &ns, &sigma_dot, l),
            )
        } else {
            (Vector3::zeros(), Vector3::zeros())
        };

        let (mq, mp, g) = (p.uav_mass, p.load_mass, p.gravity);
        let inertia = p.uav_inertia;
        let gyro = inertia.component_mul(&rv_dot_eta) + w.cross(&inertia.component_mul(&w));

        // The reduced mass matrix (module doc).
        let mu = mq * mp / (mq + mp);
        let k = Matrix3::from_diagonal(&inertia)
            + (Matrix3::identity() * offset.norm_squared() - offset * offset.transpose()) * mu;
        // S_ηη = R_vᵀ K R_v is K₁₁ and five dot products (its lower triangle: all the
        // factorisation reads).
        let (k_c1, k_c2) = (k * c1, k * c2);
        let s_eta_lower = [
            k[(0, 0)],
            k_c1.x,
            c1.dot(&k_c1),
            k_c2.x,
            c1.dot(&k_c2),
            c2.dot(&k_c2),
        ];
        // μ l J_Lᵀ N_σ with J_Lᵀ = R_vᵀ [L]× R_i^b (module doc), column by column: R_vᵀ v is
        // (v₁, c1·v, c2·v).
        let body_ns = r.transpose() * ns;
        let rv_t = |v: Vector3<f64>| rv_transpose_apply(&c1, &c2, &v) * (mu * l);
        let s_eta_sigma = Matrix3x2::from_columns(&[
            rv_t(offset.cross(&body_ns.column(0).into_owned())),
            rv_t(offset.cross(&body_ns.column(1).into_owned())),
        ]);
        let s_sigma = Vector2::new(mu * l * l, mu * l * l * sw.ca * sw.ca);
        let s_sigma_inv = s_sigma.map(|x| 1.0 / x);
        // S_ηη − S_ησ S_σσ⁻¹ S_σηᵀ, lower triangle.
        let reduced_at = |lower: f64, i: usize, j: usize| {
            lower
                - s_eta_sigma[(i, 0)] * s_sigma_inv.x * s_eta_sigma[(j, 0)]
                - s_eta_sigma[(i, 1)] * s_sigma_inv.y * s_eta_sigma[(j, 1)]
        };
        let reduced = Cholesky3::new([
            reduced_at(s_eta_lower[0], 0, 0),
            reduced_at(s_eta_lower[1], 1, 0),
            reduced_at(s_eta_lower[2], 1, 1),
            reduced_at(s_eta_lower[3], 2, 0),
            reduced_at(s_eta_lower[4], 2, 1),
            reduced_at(s_eta_lower[5], 2, 2),
        ]);
        Self {
            r,
            rv_cols: (c1, c2),
            ns,
            offset,
            w,
            load_side: (Vector3::z() * g - a_p) * mp,
            uav_gravity: Vector3::z() * (mq * g),
            gyro,
            s_eta_sigma,
            s_sigma_inv,
            reduced,
            load_position,
            load_velocity,
            sigma_dot,
            uav_velocity,
            cos_pitch_and_swing: (et.ct, sw.ca),
        }
    }

    /// `(cos θ, cos α)` at this state (for the plants' domain check).
    pub fn cos_pitch_and_swing(&self) -> (f64, f64) {
        self.cos_pitch_and_swing
    }

    /// Load position [m] at this state.
    pub fn load_position(&self) -> Vector3<f64> {
        self.load_position
    }

    /// Load velocity [m/s] at this state.
    pub fn load_velocity(&self) -> Vector3<f64> {
        self.load_velocity
    }

    /// `q̈` under the rotor wrench and the external wrench; `state` is the one this was built
    /// at (for the error message).
    pub fn accelerations(
        &self,
        p: &Params,
        state: &State,
        rotors: &Wrench,
        external: &ExternalWrench,
    ) -> Result<Vector8, ModelError> {
        let Some(reduced) = &self.reduced else {
            let mut q = [0.0; 8];
            q.copy_from_slice(state.q.as_slice());
            return Err(ModelError::Singular(q));
        };
        let (mq, mp, l) = (p.uav_mass, p.load_mass, p.cable_length);
        let m = mq + mp;
        // Right-hand side Q − C q̇ − G, grouped by body, with the translation eliminated
        // (module doc): the load's forces act on η and σ through J_Lᵀ and l N_σᵀ, less the
        // share m_p/m of the total force that the translation takes.
        let load_side = self.load_side + external.load_force;
        let thrust = self.r.column(2) * rotors.collective;
        let r_xi = thrust + external.uav_force + self.uav_gravity + load_side;
        let torque = rotors.torque + external.uav_torque;
        let share = mp / m;
        let through_hook = load_side - r_xi * share;
        // J_Lᵀ v = R_vᵀ (L × R_i^b v).
        let (c1, c2) = &self.rv_cols;
        let r_eta = rv_transpose_apply(
            c1,
            c2,
            &(torque - self.gyro + self.offset.cross(&(self.r.transpose() * through_hook))),
        );
        let r_sigma = self.ns.transpose() * through_hook * l;
        let r_sigma_scaled = r_sigma.component_mul(&self.s_sigma_inv);
        let eta_dd = reduced.solve(&(r_eta - self.s_eta_sigma * r_sigma_scaled));
        let sigma_dd = r_sigma_scaled
            - (self.s_eta_sigma.transpose() * eta_dd).component_mul(&self.s_sigma_inv);
        // J_L η̈ = R_b^i ((R_v η̈) × L).
        let hook_part = self.r * rv_apply(c1, c2, &eta_dd).cross(&self.offset);
        let xi_dd = (r_xi - (hook_part + self.ns * sigma_dd * l) * mp) / m;
        let mut qdd = Vector8::zeros();
        qdd.fixed_rows_mut::<3>(0).copy_from(&xi_dd);
        qdd.fixed_rows_mut::<3>(3).copy_from(&eta_dd);
        qdd.fixed_rows_mut::<2>(6).copy_from(&sigma_dd);

        Ok(qdd)
    }

    /// The input power `Q·q̇` of the rotor and external forces at this state (what the input
    /// work integrates; docs/model.md 2.10).
    pub fn input_power(&self, p: &Params, rotors: &Wrench, external: &ExternalWrench) -> f64 {
        // Each force times the velocity of the point it acts on, `τ·ω` for the torques (not
        // gravity or inertia).
        let thrust = self.r.column(2) * rotors.collective;
        let torque = rotors.torque + external.uav_torque;
        let f_load = external.load_force;
        // `J_L η̇ = R_b^i (ω × L)`: the hook's velocity relative to the CoM (here, not in
        // `build`: only the input work needs it).
        let hook_rate = self.r * self.w.cross(&self.offset);
        (thrust + external.uav_force + f_load).dot(&self.uav_velocity)
            + torque.dot(&self.w)
            + f_load.dot(&hook_rate)
            + (self.ns.transpose() * f_load * p.cable_length).dot(&self.sigma_dot)
    }
}

/// `R_v v` from `R_v`'s last two columns (its first is `e1`).
#[inline]
fn rv_apply(c1: &Vector3<f64>, c2: &Vector3<f64>, v: &Vector3<f64>) -> Vector3<f64> {
    c1 * v.y + c2 * v.z + Vector3::new(v.x, 0.0, 0.0)
}

/// `R_vᵀ v` from `R_v`'s last two columns (its first is `e1`).
#[inline]
fn rv_transpose_apply(c1: &Vector3<f64>, c2: &Vector3<f64>, v: &Vector3<f64>) -> Vector3<f64> {
    Vector3::new(v.x, c1.dot(v), c2.dot(v))
}

/// The Cholesky factor `L` (lower triangular, `A = L Lᵀ`) of a symmetric positive definite
/// 3×3 matrix, written out with the reciprocals of its diagonal: each factor is solved once per
/// RK4 stage, so a division saved in the solve is one saved per stage.
#[derive(Clone, Copy, Debug)]
struct Cholesky3 {
    /// `L₂₁, L₃₁, L₃₂`.
    off: [f64; 3],
    /// `1 / L₁₁, 1 / L₂₂, 1 / L₃₃`.
    inv_diag: [f64; 3],
}

impl Cholesky3 {
    /// The factor of the matrix whose lower triangle is `[a₁₁, a₂₁, a₂₂, a₃₁, a₃₂, a₃₃]`, or
    /// `None` if it is not positive definite.
    fn new(lower: [f64; 6]) -> Option<Self> {
        let [a11, a21, a22, a31, a32, a33] = lower;
        let pivot = |d: f64| (d.is_finite() && d > 0.0).then(|| 1.0 / d.sqrt());
        let i1 = pivot(a11)?;
        let l21 = a21 * i1;
        let l31 = a31 * i1;
        let i2 = pivot(a22 - l21 * l21)?;
        let l32 = (a32 - l31 * l21) * i2;
        let i3 = pivot(a33 - l31 * l31 - l32 * l32)?;
        Some(Self {
            off: [l21, l31, l32],
            inv_diag: [i1, i2, i3],
        })
    }

    /// `x` with `L Lᵀ x = b`.
    fn solve(&self, b: &Vector3<f64>) -> Vector3<f64> {
        let [l21, l31, l32] = self.off;
        let [i1, i2, i3] = self.inv_diag;
        let y1 = b.x * i1;
        let y2 = (b.y - l21 * y1) * i2;
        let y3 = (b.z - l31 * y1 - l32 * y2) * i3;
        let x3 = y3 * i3;
        let x2 = (y2 - l32 * x3) * i2;
        let x1 = (y1 - l21 * x2 - l31 * x3) * i1;
        Vector3::new(x1, x2, x3)
    }
}

/// `q̈` and the input power `Q·q̇` at `state` under the rotor wrench and the external wrench
/// ([`ModelAt`] built and used once).
pub fn accelerations(
    p: &Params,
    state: &State,
    rotors: &Wrench,
    external: &ExternalWrench,
) -> Result<(Vector8, f64), ModelError> {
    let at = ModelAt::new(p, state);
    let qdd = at.accelerations(p, state, rotors, external)?;
    Ok((qdd, at.input_power(p, rotors, external)))
}
