//! Rotations and cable kinematics shared by the controllers and the model
//! (docs/conventions.md 1.2, docs/model.md 2.1): the one copy of each formula. Angles in radians.

#[allow(unused_imports)] // supplies sin_cos etc. when built without std
use nalgebra::{ComplexField, RealField};
use nalgebra::{Matrix3, Matrix3x2, SimdRealField, Vector2, Vector3};

/// The numbers the model's formulas take: `f64`, or a group of `f64` lanes (simba's
/// `AutoSimd`) on which each operation is the same IEEE operation lane by lane, so a lane's
/// result is bit for bit the `f64` one (docs/model.md 2.10: the analytic plants of a batch step
/// four at a time).
pub trait Real: SimdRealField<Element = f64> + Copy {}

impl<T: SimdRealField<Element = f64> + Copy> Real for T {}

/// `x` in every lane.
#[inline(always)]
fn c<T: Real>(x: f64) -> T {
    T::splat(x)
}

/// `[v]×`, the skew matrix with `[v]× w = v × w`.
#[inline]
pub fn skew(v: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -v.z, v.y, v.z, 0.0, -v.x, -v.y, v.x, 0.0)
}

/// Sines and cosines of the Euler angles, computed once and shared by every matrix of them.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EulerTrig<T = f64> {
    /// `sin φ`.
    pub sf: T,
    /// `cos φ`.
    pub cf: T,
    /// `sin θ`.
    pub st: T,
    /// `cos θ`.
    pub ct: T,
    /// `sin ψ`.
    pub sp: T,
    /// `cos ψ`.
    pub cp: T,
}

impl EulerTrig {
    /// The sines and cosines of `η = [φ, θ, ψ]`.
    #[inline]
    pub fn new(eta: &Vector3<f64>) -> Self {
        Self::with(eta, f64::sin_cos)
    }
}

impl<T: Real> EulerTrig<T> {
    /// [`EulerTrig::new`] with another implementation of `x ↦ (sin x, cos x)`.
    #[inline(always)]
    pub fn with(eta: &Vector3<T>, sin_cos: impl Fn(T) -> (T, T)) -> Self {
        Self::from_sin_cos([sin_cos(eta.x), sin_cos(eta.y), sin_cos(eta.z)])
    }

    /// From `(sin, cos)` of `φ`, `θ` and `ψ`.
    #[inline(always)]
    pub fn from_sin_cos(roll_pitch_yaw: [(T, T); 3]) -> Self {
        let [(sf, cf), (st, ct), (sp, cp)] = roll_pitch_yaw;
        Self {
            sf,
            cf,
            st,
            ct,
            sp,
            cp,
        }
    }
}

/// Sines and cosines of the swing angles, computed once.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SwingTrig<T = f64> {
    /// `sin α`.
    pub sa: T,
    /// `cos α`.
    pub ca: T,
    /// `sin β`.
    pub sb: T,
    /// `cos β`.
    pub cb: T,
}

impl SwingTrig {
    /// The sines and cosines of `σ = [α, β]`.
    #[inline]
    pub fn new(sigma: &Vector2<f64>) -> Self {
        Self::with(sigma, f64::sin_cos)
    }
}

impl<T: Real> SwingTrig<T> {
    /// [`SwingTrig::new`] with another implementation of `x ↦ (sin x, cos x)`.
    #[inline(always)]
    pub fn with(sigma: &Vector2<T>, sin_cos: impl Fn(T) -> (T, T)) -> Self {
        Self::from_sin_cos([sin_cos(sigma.x), sin_cos(sigma.y)])
    }

    /// From `(sin, cos)` of `α` and `β`.
    #[inline(always)]
    pub fn from_sin_cos(alpha_beta: [(T, T); 2]) -> Self {
        let [(sa, ca), (sb, cb)] = alpha_beta;
        Self { sa, ca, sb, cb }
    }
}

/// `R_b^i = Rz(ψ) Ry(θ) Rx(φ)`, body to inertial (docs/conventions.md 1.2, F1).
#[inline]
pub fn body_to_inertial(eta: &Vector3<f64>) -> Matrix3<f64> {
    rotation_of(&EulerTrig::new(eta))
}

/// [`body_to_inertial`] from the angles' sines and cosines.
#[inline(always)]
pub fn rotation_of<T: Real>(t: &EulerTrig<T>) -> Matrix3<T> {
    let EulerTrig {
        sf,
        cf,
        st,
        ct,
        sp,
        cp,
    } = *t;
    #[rustfmt::skip]
    let r = Matrix3::new(
        ct * cp, sf * st * cp - cf * sp, cf * st * cp + sf * sp,
        ct * sp, sf * st * sp + cf * cp, cf * st * sp - sf * cp,
        -st, sf * ct, cf * ct,
    );
    r
}

/// ZYX Euler angles `[φ, θ, ψ]` of a rotation matrix `R_b^i`, ψ in (−π, π].
#[inline]
pub fn euler_from_rotation(r: &Matrix3<f64>) -> Vector3<f64> {
    let theta = (-r[(2, 0)]).clamp(-1.0, 1.0).asin();
    let phi = r[(2, 1)].atan2(r[(2, 2)]);
    let psi = r[(1, 0)].atan2(r[(0, 0)]);
    Vector3::new(phi, theta, psi)
}

/// Euler-rate matrix `R_v` with `ω_b = R_v η̇` (docs/conventions.md 1.2).
#[inline]
pub fn euler_rate_matrix(eta: &Vector3<f64>) -> Matrix3<f64> {
    euler_rate_matrix_of(&EulerTrig::new(eta))
}

/// [`euler_rate_matrix`] from the angles' sines and cosines.
#[inline(always)]
pub fn euler_rate_matrix_of<T: Real>(t: &EulerTrig<T>) -> Matrix3<T> {
    let EulerTrig { sf, cf, st, ct, .. } = *t;
    let (one, zero) = (T::one(), T::zero());
    Matrix3::new(one, zero, -st, zero, cf, sf * ct, zero, -sf, cf * ct)
}

/// `Ṙ_v` (docs/conventions.md 1.2).
#[inline]
pub fn euler_rate_matrix_dot(eta: &Vector3<f64>, eta_dot: &Vector3<f64>) -> Matrix3<f64> {
    euler_rate_matrix_dot_of(&EulerTrig::new(eta), eta_dot)
}

/// [`euler_rate_matrix_dot`] from the angles' sines and cosines.
#[inline(always)]
pub fn euler_rate_matrix_dot_of<T: Real>(t: &EulerTrig<T>, eta_dot: &Vector3<T>) -> Matrix3<T> {
    let EulerTrig { sf, cf, st, ct, .. } = *t;
    let (fd, td) = (eta_dot.x, eta_dot.y);
    let zero = T::zero();
    #[rustfmt::skip]
    let m = Matrix3::new(
        zero, zero, -ct * td,
        zero, -sf * fd, cf * ct * fd - sf * st * td,
        zero, -cf * fd, -sf * ct * fd - cf * st * td,
    );
    m
}

/// `η̇ = R_v⁻¹ ω` (gyro to Euler rates; singular at θ = ±90°).
#[inline]
pub fn euler_rates_from_body_rates(eta: &Vector3<f64>, w: &Vector3<f64>) -> Vector3<f64> {
    let (sf, cf) = eta.x.sin_cos();
    let (st, ct) = eta.y.sin_cos();
    let yaw_rate = (w.y * sf + w.z * cf) / ct;
    Vector3::new(w.x + st * yaw_rate, w.y * cf - w.z * sf, yaw_rate)
}

/// Cable direction `n = R_p^i e3 = [cα sβ, −sα, cα cβ]` (hook to load, inertial).
#[inline]
pub fn cable_direction(sigma: &Vector2<f64>) -> Vector3<f64> {
    cable_direction_of(&SwingTrig::new(sigma))
}

/// [`cable_direction`] from the angles' sines and cosines.
#[inline(always)]
pub fn cable_direction_of<T: Real>(t: &SwingTrig<T>) -> Vector3<T> {
    let SwingTrig { sa, ca, sb, cb } = *t;
    Vector3::new(ca * sb, -sa, ca * cb)
}

/// `R_p^i = Ry(β) Rx(α)` (docs/conventions.md 1.2).
#[inline]
pub fn swing_rotation(sigma: &Vector2<f64>) -> Matrix3<f64> {
    swing_rotation_of(&SwingTrig::new(sigma))
}

/// [`swing_rotation`] from the angles' sines and cosines.
#[inline]
pub fn swing_rotation_of(t: &SwingTrig) -> Matrix3<f64> {
    let SwingTrig { sa, ca, sb, cb } = *t;
    Matrix3::new(cb, sa * sb, ca * sb, 0.0, ca, -sa, -sb, sa * cb, ca * cb)
}

/// `N_σ = ∂n/∂σ` (docs/model.md 2.1): columns orthogonal, norms 1 and cos α, both ⟂ n.
#[inline]
pub fn swing_jacobian(sigma: &Vector2<f64>) -> Matrix3x2<f64> {
    swing_jacobian_of(&SwingTrig::new(sigma))
}

/// [`swing_jacobian`] from the angles' sines and cosines.
#[inline(always)]
pub fn swing_jacobian_of<T: Real>(t: &SwingTrig<T>) -> Matrix3x2<T> {
    let SwingTrig { sa, ca, sb, cb } = *t;
    Matrix3x2::new(-sa * sb, ca * cb, -ca, T::zero(), -sa * cb, -ca * sb)
}

/// `a_n`, the velocity-product part of the cable direction's acceleration,
/// `n̈ = N_σ σ̈ + a_n` (docs/model.md 2.1).
#[inline]
pub fn cable_accel_bias(sigma: &Vector2<f64>, sigma_dot: &Vector2<f64>) -> Vector3<f64> {
    cable_accel_bias_of(&SwingTrig::new(sigma), sigma_dot)
}

/// [`cable_accel_bias`] from the angles' sines and cosines.
#[inline(always)]
pub fn cable_accel_bias_of<T: Real>(t: &SwingTrig<T>, sigma_dot: &Vector2<T>) -> Vector3<T> {
    let SwingTrig { sa, ca, sb, cb } = *t;
    let (ad, bd) = (sigma_dot.x, sigma_dot.y);
    let s2 = ad * ad + bd * bd;
    let two = c::<T>(2.0);
    Vector3::new(
        -ca * sb * s2 - two * sa * cb * ad * bd,
        sa * ad * ad,
        -ca * cb * s2 + two * sa * sb * ad * bd,
    )
}

/// `J_L = ∂(R_b^i L)/∂η = −R_b^i [L]× R_v` (docs/conventions.md 1.4), from `r = R_b^i`, the
/// offset `L` and `rv = R_v`.
#[inline]
pub fn hook_jacobian(r: &Matrix3<f64>, offset: &Vector3<f64>, rv: &Matrix3<f64>) -> Matrix3<f64> {
    -r * skew(offset) * rv
}

/// The hook's acceleration relative to the CoM, `R̈_b^i L = R_b^i (ω̇ × L + ω × (ω × L))`
/// (docs/model.md 2.1), from `r = R_b^i`, the body angular acceleration `ω̇`, the body rate `ω`
/// and the offset `L`.
#[inline(always)]
pub fn hook_acceleration<T: Real>(
    r: &Matrix3<T>,
    w_dot: &Vector3<T>,
    w: &Vector3<T>,
    offset: &Vector3<T>,
) -> Vector3<T> {
    r * (w_dot.cross(offset) + w.cross(&w.cross(offset)))
}

/// The velocity part of [`hook_acceleration`]: `ω̇ = R_v η̈ + Ṙ_v η̇` without its `η̈` term,
/// `R_b^i ((Ṙ_v η̇) × L + ω × (ω × L))`, from `rv_dot = Ṙ_v` and the Euler rates.
#[inline]
pub fn hook_accel_bias(
    r: &Matrix3<f64>,
    rv_dot: &Matrix3<f64>,
    eta_dot: &Vector3<f64>,
    w: &Vector3<f64>,
    offset: &Vector3<f64>,
) -> Vector3<f64> {
    hook_acceleration(r, &(rv_dot * eta_dot), w, offset)
}

/// The load's position `ξ_p = ξ_q + R_b^i L + l n` (docs/model.md 2.1), from the UAV position,
/// `r = R_b^i`, the offset `L`, the cable direction `n` and the cable length `l`.
#[inline(always)]
pub fn load_position<T: Real>(
    uav_position: &Vector3<T>,
    r: &Matrix3<T>,
    offset: &Vector3<T>,
    n: &Vector3<T>,
    cable_length: T,
) -> Vector3<T> {
    (uav_position + r * offset) + n * cable_length
}

/// The load's velocity `ξ̇_p = ξ̇_q + R_b^i (ω × L) + l N_σ σ̇` (docs/model.md 2.1), from the
/// UAV velocity, `r = R_b^i`, the body rate `ω`, the offset `L`, `ns = N_σ`, the swing rates and
/// the cable length `l`.
#[inline(always)]
pub fn load_velocity<T: Real>(
    uav_velocity: &Vector3<T>,
    r: &Matrix3<T>,
    w: &Vector3<T>,
    offset: &Vector3<T>,
    ns: &Matrix3x2<T>,
    sigma_dot: &Vector2<T>,
    cable_length: T,
) -> Vector3<T> {
    uav_velocity + r * w.cross(offset) + ns * sigma_dot * cable_length
}

/// Wraps an angle to (−π, π].
#[inline]
pub fn wrap_angle(a: f64) -> f64 {
    use core::f64::consts::{PI, TAU};
    let w = a - TAU * libm_floor((a + PI) / TAU);
    if w <= -PI {
        w + TAU
    } else {
        w
    }
}

fn libm_floor(x: f64) -> f64 {
    // `f64::floor` is not in core; nalgebra's ComplexField (libm in no_std) provides it.
    nalgebra::ComplexField::floor(x)
}

/// `x^∨` of a skew matrix.
pub fn vee(m: &Matrix3<f64>) -> Vector3<f64> {
    Vector3::new(m[(2, 1)], m[(0, 2)], m[(1, 0)])
}

/// Desired attitude from a desired body-down axis and a heading (FRD: `b1 × b2 = b3`).
pub fn attitude_from_axis(b3: &Vector3<f64>, yaw: f64) -> Matrix3<f64> {
    let b1d = Vector3::new(
        nalgebra::ComplexField::cos(yaw),
        nalgebra::ComplexField::sin(yaw),
        0.0,
    );
    let b2 = b3.cross(&b1d).normalize();
    let b1 = b2.cross(b3);
    Matrix3::from_columns(&[b1, b2, *b3])
}
