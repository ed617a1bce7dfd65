//! Rotations and cable kinematics shared by the controllers and the model
//! (EQUATIONS.md 1.2, 2.1). Angles in radians.

#[allow(unused_imports)] // supplies sin_cos etc. when built without std
use nalgebra::{ComplexField, RealField};
use nalgebra::{Matrix3, Matrix3x2, Vector2, Vector3};

/// `[v]×`, the skew matrix with `[v]× w = v × w`.
pub fn skew(v: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -v.z, v.y, v.z, 0.0, -v.x, -v.y, v.x, 0.0)
}

/// `R_b^i = Rz(ψ) Ry(θ) Rx(φ)`, body to inertial (EQUATIONS.md 1.2, F1).
pub fn body_to_inertial(eta: &Vector3<f64>) -> Matrix3<f64> {
    let (sf, cf) = eta.x.sin_cos();
    let (st, ct) = eta.y.sin_cos();
    let (sp, cp) = eta.z.sin_cos();
    #[rustfmt::skip]
    let r = Matrix3::new(
        ct * cp, sf * st * cp - cf * sp, cf * st * cp + sf * sp,
        ct * sp, sf * st * sp + cf * cp, cf * st * sp - sf * cp,
        -st, sf * ct, cf * ct,
    );
    r
}

/// ZYX Euler angles `[φ, θ, ψ]` of a rotation matrix `R_b^i`, ψ in (−π, π].
pub fn euler_from_rotation(r: &Matrix3<f64>) -> Vector3<f64> {
    let theta = (-r[(2, 0)]).clamp(-1.0, 1.0).asin();
    let phi = r[(2, 1)].atan2(r[(2, 2)]);
    let psi = r[(1, 0)].atan2(r[(0, 0)]);
    Vector3::new(phi, theta, psi)
}

/// Euler-rate matrix `R_v` with `ω_b = R_v η̇` (EQUATIONS.md 1.2).
pub fn euler_rate_matrix(eta: &Vector3<f64>) -> Matrix3<f64> {
    let (sf, cf) = eta.x.sin_cos();
    let (st, ct) = eta.y.sin_cos();
    Matrix3::new(1.0, 0.0, -st, 0.0, cf, sf * ct, 0.0, -sf, cf * ct)
}

/// `Ṙ_v` (EQUATIONS.md 1.2).
pub fn euler_rate_matrix_dot(eta: &Vector3<f64>, eta_dot: &Vector3<f64>) -> Matrix3<f64> {
    let (sf, cf) = eta.x.sin_cos();
    let (st, ct) = eta.y.sin_cos();
    let (fd, td) = (eta_dot.x, eta_dot.y);
    #[rustfmt::skip]
    let m = Matrix3::new(
        0.0, 0.0, -ct * td,
        0.0, -sf * fd, cf * ct * fd - sf * st * td,
        0.0, -cf * fd, -sf * ct * fd - cf * st * td,
    );
    m
}

/// `η̇ = R_v⁻¹ ω` (gyro to Euler rates; singular at θ = ±90°).
pub fn euler_rates_from_body_rates(eta: &Vector3<f64>, w: &Vector3<f64>) -> Vector3<f64> {
    let (sf, cf) = eta.x.sin_cos();
    let (st, ct) = eta.y.sin_cos();
    let yaw_rate = (w.y * sf + w.z * cf) / ct;
    Vector3::new(w.x + st * yaw_rate, w.y * cf - w.z * sf, yaw_rate)
}

/// Cable direction `n = R_p^i e3 = [cα sβ, −sα, cα cβ]` (hook to load, inertial).
pub fn cable_direction(sigma: &Vector2<f64>) -> Vector3<f64> {
    let (sa, ca) = sigma.x.sin_cos();
    let (sb, cb) = sigma.y.sin_cos();
    Vector3::new(ca * sb, -sa, ca * cb)
}

/// `R_p^i = Ry(β) Rx(α)` (EQUATIONS.md 1.2).
pub fn swing_rotation(sigma: &Vector2<f64>) -> Matrix3<f64> {
    let (sa, ca) = sigma.x.sin_cos();
    let (sb, cb) = sigma.y.sin_cos();
    Matrix3::new(cb, sa * sb, ca * sb, 0.0, ca, -sa, -sb, sa * cb, ca * cb)
}

/// `N_σ = ∂n/∂σ` (EQUATIONS.md 2.1): columns orthogonal, norms 1 and cos α, both ⟂ n.
pub fn swing_jacobian(sigma: &Vector2<f64>) -> Matrix3x2<f64> {
    let (sa, ca) = sigma.x.sin_cos();
    let (sb, cb) = sigma.y.sin_cos();
    Matrix3x2::new(-sa * sb, ca * cb, -ca, 0.0, -sa * cb, -ca * sb)
}

/// Wraps an angle to (−π, π].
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
