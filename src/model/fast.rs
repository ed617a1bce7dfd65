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

use arrayvec::ArrayVec;
use nalgebra::{Matrix3, Matrix3x2, SMatrix, SVector, SimdBool, Vector2, Vector3};

use super::lanes::ModelReal;
use super::{ExternalWrench, ModelError, Params, State, Vector8};
use uosl_controllers::kinematics::{
    cable_accel_bias_of, cable_direction_of, euler_rate_matrix_dot_of, euler_rate_matrix_of,
    hook_acceleration, load_position, load_velocity, rotation_of, swing_jacobian_of, EulerTrig,
    Real, SwingTrig,
};
use uosl_controllers::Wrench;

/// `x` in every lane.
#[inline(always)]
fn c<T: Real>(x: f64) -> T {
    T::splat(x)
}

/// What drives one evaluation of the model: the rotor wrench and the external wrench, lane by
/// lane (for `T = f64`, one [`Wrench`] and one [`ExternalWrench`]).
#[derive(Clone, Copy, Debug)]
pub struct Forces<T> {
    /// Collective thrust `F_l` [N] along body z.
    pub collective: T,
    /// Rotor torque `τ_b` [N·m], body axes.
    pub rotor_torque: Vector3<T>,
    /// External force on the UAV [N], inertial.
    pub uav_force: Vector3<T>,
    /// External torque on the UAV [N·m], body axes.
    pub uav_torque: Vector3<T>,
    /// External force on the load [N], inertial.
    pub load_force: Vector3<T>,
}

impl Forces<f64> {
    /// The forces of one rotor wrench and one external wrench.
    #[inline]
    pub fn of(rotors: &Wrench, external: &ExternalWrench) -> Self {
        Self {
            collective: rotors.collective,
            rotor_torque: rotors.torque,
            uav_force: external.uav_force,
            uav_torque: external.uav_torque,
            load_force: external.load_force,
        }
    }
}

impl<T: Real> Forces<T> {
    /// The lanes' forces side by side: lane `i` is `lanes[i]` (`T::LANES` of them).
    #[inline(always)]
    pub fn from_lanes(lanes: &[&Forces<f64>]) -> Self {
        let scalar = |get: fn(&Forces<f64>) -> f64| {
            let mut v = T::splat(get(lanes[0]));
            for (k, f) in lanes.iter().enumerate().take(T::LANES).skip(1) {
                v.replace(k, get(f));
            }
            v
        };
        let vector = |get: fn(&Forces<f64>) -> &Vector3<f64>| {
            let parts: ArrayVec<&Vector3<f64>, 8> = lanes.iter().map(|f| get(f)).collect();
            pack(&parts)
        };
        Self {
            collective: scalar(|f| f.collective),
            rotor_torque: vector(|f| &f.rotor_torque),
            uav_force: vector(|f| &f.uav_force),
            uav_torque: vector(|f| &f.uav_torque),
            load_force: vector(|f| &f.load_force),
        }
    }
}

/// The load's motion at a state, and the cosines the plants' domain check reads.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LoadMotion<T> {
    /// Load position [m], NED.
    pub position: Vector3<T>,
    /// Load velocity [m/s], NED.
    pub velocity: Vector3<T>,
    /// `(cos θ, cos α)`.
    pub cos_pitch_and_swing: (T, T),
}

impl<T: ModelReal> LoadMotion<T> {
    /// The load's motion at `(q, q̇)` (docs/model.md 2.1): the same numbers as
    /// [`ModelAt::build`]'s, without the rest of the model.
    #[inline(always)]
    pub fn at(p: &Params, q: &SVector<T, 8>, qdot: &SVector<T, 8>) -> Self {
        let (et, sw) = trig_of(q);
        let rv = euler_rate_matrix_of(&et);
        let (c1, c2) = (rv.column(1).into_owned(), rv.column(2).into_owned());
        let w = rv_apply(&c1, &c2, &qdot.fixed_rows::<3>(3).into_owned());
        Self::of(
            p,
            q,
            qdot,
            &rotation_of(&et),
            &w,
            &p.suspension_point.map(c::<T>),
            &swing_jacobian_of(&sw),
            &sw,
            (et.ct, sw.ca),
        )
    }

    /// The load's motion from the state's rotation `r`, body rate `w`, offset, `N_σ` and swing
    /// trigonometry.
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    fn of(
        p: &Params,
        q: &SVector<T, 8>,
        qdot: &SVector<T, 8>,
        r: &Matrix3<T>,
        w: &Vector3<T>,
        offset: &Vector3<T>,
        ns: &Matrix3x2<T>,
        sw: &SwingTrig<T>,
        cos_pitch_and_swing: (T, T),
    ) -> Self {
        let l = c::<T>(p.cable_length);
        Self {
            position: load_position(
                &q.fixed_rows::<3>(0).into_owned(),
                r,
                offset,
                &cable_direction_of(sw),
                l,
            ),
            velocity: load_velocity(
                &qdot.fixed_rows::<3>(0).into_owned(),
                r,
                w,
                offset,
                ns,
                &qdot.fixed_rows::<2>(6).into_owned(),
                l,
            ),
            cos_pitch_and_swing,
        }
    }
}

/// The input-independent part of the equations of motion at one state, or (for a `T` of
/// several lanes) at one state per lane.
#[derive(Clone, Debug)]
pub struct ModelAt<T: Real = f64> {
    r: Matrix3<T>,
    /// `R_v`'s second and third columns (its first is `e1`): `c1 = (0, cφ, −sφ)`,
    /// `c2 = (−sθ, sφ cθ, cφ cθ)`.
    rv_cols: (Vector3<T>, Vector3<T>),
    ns: Matrix3x2<T>,
    /// The offset `L` [m], body axes.
    offset: Vector3<T>,
    /// Body rate `ω = R_v η̇`.
    w: Vector3<T>,
    /// `m_p (g e3 − a_p)`: the load's gravity and velocity terms, before external forces.
    load_side: Vector3<T>,
    /// `m_q g e3`.
    uav_gravity: Vector3<T>,
    /// `I_q Ṙ_v η̇ + ω × I_q ω`, body axes.
    gyro: Vector3<T>,
    /// `S_ησ = μ l J_Lᵀ N_σ`.
    s_eta_sigma: Matrix3x2<T>,
    /// `1 / diag(S_σσ)`.
    s_sigma_inv: Vector2<T>,
    /// The factorised 3×3 reduced system (meaningless in a singular lane).
    reduced: Cholesky3<T>,
    /// Bit `i` set: lane `i`'s reduced system is positive definite (otherwise the state is
    /// singular).
    regular_lanes: u64,
    /// The load's motion (zero for an integrator's stage) and `(cos θ, cos α)`.
    load: LoadMotion<T>,
    sigma_dot: Vector2<T>,
    uav_velocity: Vector3<T>,
}

impl ModelAt {
    /// Evaluates everything at `state` that the input does not change.
    pub fn new(p: &Params, state: &State) -> Self {
        Self::build(p, &state.q, &state.qdot, true)
    }

    /// [`ModelAt::new`] for an intermediate stage of an integrator, which needs the
    /// accelerations only: the load motion is left at zero.
    pub fn stage(p: &Params, state: &State) -> Self {
        Self::build(p, &state.q, &state.qdot, false)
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
        if self.regular_lanes == 0 {
            let mut q = [0.0; 8];
            q.copy_from_slice(state.q.as_slice());
            return Err(ModelError::Singular(q));
        }
        Ok(self.accelerations_of(p, &Forces::of(rotors, external)))
    }

    /// The input power `Q·q̇` of the rotor and external forces at this state (what the input
    /// work integrates; docs/model.md 2.10).
    pub fn input_power(&self, p: &Params, rotors: &Wrench, external: &ExternalWrench) -> f64 {
        self.input_power_of(p, &Forces::of(rotors, external))
    }
}

impl<T: ModelReal> ModelAt<T> {
    /// Evaluates everything at `(q, q̇)` that the input does not change, the load motion too
    /// if `with_load` (else it is left at zero).
    #[inline(always)]
    pub fn build(p: &Params, q: &SVector<T, 8>, qdot: &SVector<T, 8>, with_load: bool) -> Self {
        let (et, sw) = trig_of(q);
        let eta_dot = qdot.fixed_rows::<3>(3).into_owned();
        let sigma_dot = qdot.fixed_rows::<2>(6).into_owned();
        let r = rotation_of(&et);
        let rv = euler_rate_matrix_of(&et);
        // R_v = [e1 | c1 | c2], so R_v v = v₁ e1 + v₂ c1 + v₃ c2 and R_vᵀ v = (v₁, c1·v, c2·v):
        // no products with its zeros.
        let (c1, c2) = (rv.column(1).into_owned(), rv.column(2).into_owned());
        let rv_dot_eta = euler_rate_matrix_dot_of(&et, &eta_dot) * eta_dot;
        let w = rv_apply(&c1, &c2, &eta_dot);

        // Kinematics of hook and load (docs/model.md 2.1).
        let offset = p.suspension_point.map(c::<T>);
        let l = p.cable_length;
        let ns = swing_jacobian_of(&sw);
        let a_p = hook_acceleration(&r, &rv_dot_eta, &w, &offset)
            + cable_accel_bias_of(&sw, &sigma_dot) * c::<T>(l);
        let uav_velocity = qdot.fixed_rows::<3>(0).into_owned();
        let cos_pitch_and_swing = (et.ct, sw.ca);
        let load = if with_load {
            LoadMotion::of(p, q, qdot, &r, &w, &offset, &ns, &sw, cos_pitch_and_swing)
        } else {
            LoadMotion {
                position: Vector3::zeros(),
                velocity: Vector3::zeros(),
                cos_pitch_and_swing,
            }
        };

        let (mq, mp, g) = (p.uav_mass, p.load_mass, p.gravity);
        let inertia = p.uav_inertia.map(c::<T>);
        let gyro = inertia.component_mul(&rv_dot_eta) + w.cross(&inertia.component_mul(&w));

        // The reduced mass matrix (module doc).
        let mu = mq * mp / (mq + mp);
        let offset_m = p.suspension_point;
        let k = (Matrix3::from_diagonal(&p.uav_inertia)
            + (Matrix3::identity() * offset_m.norm_squared() - offset_m * offset_m.transpose())
                * mu)
            .map(c::<T>);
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
        let rv_t = |v: Vector3<T>| rv_transpose_apply(&c1, &c2, &v) * c::<T>(mu * l);
        let s_eta_sigma = Matrix3x2::from_columns(&[
            rv_t(offset.cross(&body_ns.column(0).into_owned())),
            rv_t(offset.cross(&body_ns.column(1).into_owned())),
        ]);
        let s_sigma = Vector2::new(c::<T>(mu * l * l), c::<T>(mu * l * l) * sw.ca * sw.ca);
        let s_sigma_inv = s_sigma.map(|x| T::one() / x);
        // S_ηη − S_ησ S_σσ⁻¹ S_σηᵀ, lower triangle.
        let reduced_at = |lower: T, i: usize, j: usize| {
            lower
                - s_eta_sigma[(i, 0)] * s_sigma_inv.x * s_eta_sigma[(j, 0)]
                - s_eta_sigma[(i, 1)] * s_sigma_inv.y * s_eta_sigma[(j, 1)]
        };
        let (reduced, regular_lanes) = Cholesky3::new([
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
            load_side: (Vector3::z() * c::<T>(g) - a_p) * c::<T>(mp),
            uav_gravity: Vector3::z() * c::<T>(mq * g),
            gyro,
            s_eta_sigma,
            s_sigma_inv,
            reduced,
            regular_lanes,
            load,
            sigma_dot,
            uav_velocity,
        }
    }

    /// `(cos θ, cos α)` at this state (for the plants' domain check).
    pub fn cos_pitch_and_swing(&self) -> (T, T) {
        self.load.cos_pitch_and_swing
    }

    /// Load position [m] at this state.
    pub fn load_position(&self) -> Vector3<T> {
        self.load.position
    }

    /// Load velocity [m/s] at this state.
    pub fn load_velocity(&self) -> Vector3<T> {
        self.load.velocity
    }

    /// The load's motion and `(cos θ, cos α)` at this state.
    pub fn load_motion(&self) -> &LoadMotion<T> {
        &self.load
    }

    /// Bit `i` set: the state of lane `i` is regular (its mass matrix is positive definite);
    /// [`ModelAt::accelerations_of`] is meaningless in the others.
    pub fn regular_lanes(&self) -> u64 {
        self.regular_lanes
    }

    /// `q̈` under `forces`, lane by lane (see [`ModelAt::regular_lanes`]).
    #[inline(always)]
    pub fn accelerations_of(&self, p: &Params, forces: &Forces<T>) -> SVector<T, 8> {
        let (mq, mp, l) = (p.uav_mass, p.load_mass, p.cable_length);
        let m = mq + mp;
        // Right-hand side Q − C q̇ − G, grouped by body, with the translation eliminated
        // (module doc): the load's forces act on η and σ through J_Lᵀ and l N_σᵀ, less the
        // share m_p/m of the total force that the translation takes.
        let load_side = self.load_side + forces.load_force;
        let thrust = self.r.column(2) * forces.collective;
        let r_xi = thrust + forces.uav_force + self.uav_gravity + load_side;
        let torque = forces.rotor_torque + forces.uav_torque;
        let share = mp / m;
        let through_hook = load_side - r_xi * c::<T>(share);
        // J_Lᵀ v = R_vᵀ (L × R_i^b v).
        let (c1, c2) = &self.rv_cols;
        let r_eta = rv_transpose_apply(
            c1,
            c2,
            &(torque - self.gyro + self.offset.cross(&(self.r.transpose() * through_hook))),
        );
        let r_sigma = self.ns.transpose() * through_hook * c::<T>(l);
        let r_sigma_scaled = r_sigma.component_mul(&self.s_sigma_inv);
        let eta_dd = self
            .reduced
            .solve(&(r_eta - self.s_eta_sigma * r_sigma_scaled));
        let sigma_dd = r_sigma_scaled
            - (self.s_eta_sigma.transpose() * eta_dd).component_mul(&self.s_sigma_inv);
        // J_L η̈ = R_b^i ((R_v η̈) × L).
        let hook_part = self.r * rv_apply(c1, c2, &eta_dd).cross(&self.offset);
        let xi_dd = (r_xi - (hook_part + self.ns * sigma_dd * c::<T>(l)) * c::<T>(mp)) / c::<T>(m);
        let mut qdd = SVector::<T, 8>::zeros();
        qdd.fixed_rows_mut::<3>(0).copy_from(&xi_dd);
        qdd.fixed_rows_mut::<3>(3).copy_from(&eta_dd);
        qdd.fixed_rows_mut::<2>(6).copy_from(&sigma_dd);
        qdd
    }

    /// The input power `Q·q̇` of `forces` at this state, lane by lane (docs/model.md 2.10).
    #[inline(always)]
    pub fn input_power_of(&self, p: &Params, forces: &Forces<T>) -> T {
        // Each force times the velocity of the point it acts on, `τ·ω` for the torques (not
        // gravity or inertia).
        let thrust = self.r.column(2) * forces.collective;
        let torque = forces.rotor_torque + forces.uav_torque;
        let f_load = forces.load_force;
        // `J_L η̇ = R_b^i (ω × L)`: the hook's velocity relative to the CoM (here, not in
        // `build`: only the input work needs it).
        let hook_rate = self.r * self.w.cross(&self.offset);
        (thrust + forces.uav_force + f_load).dot(&self.uav_velocity)
            + torque.dot(&self.w)
            + f_load.dot(&hook_rate)
            + (self.ns.transpose() * f_load * c::<T>(p.cable_length)).dot(&self.sigma_dot)
    }
}

/// A matrix of lanes from one matrix per lane (`T::LANES` of `parts`).
#[inline(always)]
pub(crate) fn pack<T: Real, const R: usize, const C: usize>(
    parts: &[&SMatrix<f64, R, C>],
) -> SMatrix<T, R, C> {
    SMatrix::from_fn(|i, j| {
        let mut v = T::splat(parts[0][(i, j)]);
        for (k, part) in parts.iter().enumerate().take(T::LANES).skip(1) {
            v.replace(k, part[(i, j)]);
        }
        v
    })
}

/// The trigonometry of the state `q`, once (docs/conventions.md 1.2), by the libm crate's
/// sincos (docs/model.md 2.10: speed).
#[inline(always)]
fn trig_of<T: ModelReal>(q: &SVector<T, 8>) -> (EulerTrig<T>, SwingTrig<T>) {
    (
        EulerTrig::from_sin_cos([q[3].sincos(), q[4].sincos(), q[5].sincos()]),
        SwingTrig::from_sin_cos([q[6].sincos(), q[7].sincos()]),
    )
}

/// `R_v v` from `R_v`'s last two columns (its first is `e1`).
#[inline(always)]
fn rv_apply<T: Real>(c1: &Vector3<T>, c2: &Vector3<T>, v: &Vector3<T>) -> Vector3<T> {
    c1 * v.y + c2 * v.z + Vector3::new(v.x, T::zero(), T::zero())
}

/// `R_vᵀ v` from `R_v`'s last two columns (its first is `e1`).
#[inline(always)]
fn rv_transpose_apply<T: Real>(c1: &Vector3<T>, c2: &Vector3<T>, v: &Vector3<T>) -> Vector3<T> {
    Vector3::new(v.x, c1.dot(v), c2.dot(v))
}

/// The Cholesky factor `L` (lower triangular, `A = L Lᵀ`) of a symmetric positive definite
/// 3×3 matrix, written out with the reciprocals of its diagonal: each factor is solved once per
/// RK4 stage, so a division saved in the solve is one saved per stage.
#[derive(Clone, Copy, Debug)]
struct Cholesky3<T> {
    /// `L₂₁, L₃₁, L₃₂`.
    off: [T; 3],
    /// `1 / L₁₁, 1 / L₂₂, 1 / L₃₃`.
    inv_diag: [T; 3],
}

impl<T: Real> Cholesky3<T> {
    /// The factor of the matrix whose lower triangle is `[a₁₁, a₂₁, a₂₂, a₃₁, a₃₂, a₃₃]`, and
    /// the lanes (bit `i` for lane `i`) in which that matrix is positive definite; in the
    /// others the factor is meaningless.
    #[inline(always)]
    fn new(lower: [T; 6]) -> (Self, u64) {
        let [a11, a21, a22, a31, a32, a33] = lower;
        // A pivot is usable when it is positive and finite (NaN is neither).
        let pivot = |d: T| {
            (
                T::one() / d.simd_sqrt(),
                d.simd_gt(T::zero()) & d.simd_lt(c::<T>(f64::INFINITY)),
            )
        };
        let (i1, ok1) = pivot(a11);
        let l21 = a21 * i1;
        let l31 = a31 * i1;
        let (i2, ok2) = pivot(a22 - l21 * l21);
        let l32 = (a32 - l31 * l21) * i2;
        let (i3, ok3) = pivot(a33 - l31 * l31 - l32 * l32);
        (
            Self {
                off: [l21, l31, l32],
                inv_diag: [i1, i2, i3],
            },
            (ok1 & ok2 & ok3).bitmask(),
        )
    }

    /// `x` with `L Lᵀ x = b`.
    #[inline(always)]
    fn solve(&self, b: &Vector3<T>) -> Vector3<T> {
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
