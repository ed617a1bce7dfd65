//! Quad-X thrust allocation (docs/conventions.md 1.5, docs/controller.md 3 step 15) and its exact inverse.
//!
//! Rotor numbering is PX4 "Quad X": 1 front-right, 2 rear-left, 3 front-left, 4 rear-right;
//! rotors 1 and 2 spin CCW seen from above (reaction torque +z body, nose right), 3 and 4 CW.
//! Thrusts `F_i >= 0` push along body −z (up in FRD). `c_q` is a torque/thrust ratio in metres.

use nalgebra::{Matrix4, Vector3, Vector4};

/// Allocation between four rotor thrusts and the collective thrust / body torque `u`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Mixer {
    /// `l_ra = l_r/√2` [m]: the x and y distance of every rotor axis from the CoM.
    pub arm_projection: f64,
    /// `c_q` [m]: yaw reaction torque per newton of thrust.
    pub torque_ratio: f64,
    /// Which closed form [`Mixer::thrusts`] uses.
    pub inverse: MixerInverse,
}

/// The closed form of the allocation's inverse (docs/controller.md F22).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum MixerInverse {
    /// `A⁻¹`, exact (default).
    #[default]
    Exact,
    /// The paper's printed form, `l_rb = √2 c_q l_r`: its `F_l` and `τ_z` columns are `1/l_r`
    /// times too large (4.44× for `l_r = 0.225 m`); roll and pitch are right. For showing what
    /// the typo does, never for flying.
    Paper,
}

/// Collective thrust and body torque, the `u` of the model.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Wrench {
    /// `F_l` [N] along body z; negative is upward thrust (NED, docs/conventions.md 1.3).
    pub collective: f64,
    /// `τ_b` [N·m] about the CoM, body (FRD) axes.
    pub torque: Vector3<f64>,
}

/// Spin sense of each rotor: `+1` gives a `+c_q F_i` body z torque (docs/conventions.md 1.5).
pub const ROTOR_YAW_SIGN: [f64; 4] = [1.0, 1.0, -1.0, -1.0];

impl Mixer {
    /// A mixer for rotor axes at `arm_length` (= l_r, CoM to rotor axis [m]) on the diagonals.
    pub fn new(arm_length: f64, torque_ratio: f64) -> Self {
        Self {
            arm_projection: arm_length / core::f64::consts::SQRT_2,
            torque_ratio,
            inverse: MixerInverse::Exact,
        }
    }

    /// The same mixer with another closed-form inverse.
    pub fn with_inverse(self, inverse: MixerInverse) -> Self {
        Self { inverse, ..self }
    }

    /// Body-frame positions `(x_i, y_i, 0)` [m] of the four rotor axes (rotor plane at CoM height).
    pub fn rotor_positions(&self) -> [Vector3<f64>; 4] {
        let a = self.arm_projection;
        [
            Vector3::new(a, a, 0.0),
            Vector3::new(-a, -a, 0.0),
            Vector3::new(a, -a, 0.0),
            Vector3::new(-a, a, 0.0),
        ]
    }

    /// The allocation matrix `A` with `[F_l, τ_x, τ_y, τ_z] = A F` (docs/controller.md 3 step 15).
    pub fn matrix(&self) -> Matrix4<f64> {
        let a = self.arm_projection;
        let c = self.torque_ratio;
        Matrix4::new(
            -1.0, -1.0, -1.0, -1.0, //
            -a, a, a, -a, //
            a, -a, a, -a, //
            c, c, -c, -c,
        )
    }

    /// Rotor thrusts [N] to collective thrust and body torque: `u = A F`.
    pub fn wrench(&self, thrusts: &[f64; 4]) -> Wrench {
        let u = self.matrix() * Vector4::from_column_slice(thrusts);
        Wrench {
            collective: u[0],
            torque: Vector3::new(u[1], u[2], u[3]),
        }
    }

    /// Exact inverse `F = A⁻¹ u`, using that the rows of `A` are orthogonal:
    /// `A⁻¹ = Aᵀ diag(1/4, 1/(4 l_ra²), 1/(4 l_ra²), 1/(4 c_q²))` (docs/controller.md 3 step 15, fixes F22).
    pub fn thrusts(&self, wrench: &Wrench) -> [f64; 4] {
        if self.inverse == MixerInverse::Paper {
            return self.printed_thrusts(wrench);
        }
        let a = self.arm_projection;
        let c = self.torque_ratio;
        let f = -wrench.collective / 4.0;
        let tx = wrench.torque.x / (4.0 * a);
        let ty = wrench.torque.y / (4.0 * a);
        let tz = wrench.torque.z / (4.0 * c);
        [
            f - tx + ty + tz,
            f + tx - ty + tz,
            f + tx + ty - tz,
            f - tx - ty - tz,
        ]
    }
}

impl Mixer {
    /// The paper's printed closed form (F22), term by term:
    /// `F_1 = ((−(√2/2) F_l − τ_x + τ_y) c_q/2 + (√2/4) τ_z)/l_rb`, `l_rb = √2 c_q l_r`, and
    /// the other rotors with the printed signs.
    fn printed_thrusts(&self, wrench: &Wrench) -> [f64; 4] {
        let s2 = core::f64::consts::SQRT_2;
        let c = self.torque_ratio;
        let l_r = self.arm_projection * s2;
        let l_rb = s2 * c * l_r;
        let (fl, t) = (wrench.collective, wrench.torque);
        let row = |sx: f64, sy: f64, sz: f64| {
            ((-s2 / 2.0 * fl + sx * t.x + sy * t.y) * c / 2.0 + sz * s2 / 4.0 * t.z) / l_rb
        };
        [
            row(-1.0, 1.0, 1.0),
            row(1.0, -1.0, 1.0),
            row(1.0, 1.0, -1.0),
            row(-1.0, -1.0, -1.0),
        ]
    }
}

/// Rotor thrusts for `(F_l, τ_b)` within `[0, f_max]`, with the priority of docs/controller.md P6:
/// roll and pitch torque are kept, the collective gives way first, then yaw torque, and only
/// then roll and pitch are scaled. Returns the thrusts and whether anything was limited.
pub fn saturate(
    mixer: &Mixer,
    collective: f64,
    torque: &Vector3<f64>,
    f_max: f64,
) -> ([f64; 4], bool) {
    let f = mixer.thrusts(&Wrench {
        collective,
        torque: *torque,
    });
    if f.iter().all(|&x| (0.0..=f_max).contains(&x)) {
        return (f, false);
    }
    // Torque parts of the allocation around a zero collective.
    let parts = |t: &Vector3<f64>| {
        mixer.thrusts(&Wrench {
            collective: 0.0,
            torque: *t,
        })
    };
    let fit = |d: &[f64; 4], want: f64| -> Option<[f64; 4]> {
        let lo = d.iter().fold(f64::INFINITY, |m, &x| m.min(x));
        let hi = d.iter().fold(f64::NEG_INFINITY, |m, &x| m.max(x));
        if hi - lo > f_max {
            return None;
        }
        // Per-rotor share of the collective, moved only as far as needed.
        let c = want.clamp(-lo, f_max - hi);
        Some([d[0] + c, d[1] + c, d[2] + c, d[3] + c])
    };
    // Per-rotor share of the collective, from the mixer's own inverse (−F_l/4 when exact).
    let want = match mixer.inverse {
        MixerInverse::Exact => -collective / 4.0,
        MixerInverse::Paper => mixer.thrusts(&Wrench {
            collective,
            torque: Vector3::zeros(),
        })[0],
    };
    if let Some(out) = fit(&parts(torque), want) {
        return (out, true);
    }
    let no_yaw = Vector3::new(torque.x, torque.y, 0.0);
    if let Some(out) = fit(&parts(&no_yaw), want) {
        return (out, true);
    }
    // Scale roll/pitch torque so its spread equals f_max.
    let d = parts(&no_yaw);
    let lo = d.iter().fold(f64::INFINITY, |m, &x| m.min(x));
    let hi = d.iter().fold(f64::NEG_INFINITY, |m, &x| m.max(x));
    let s = f_max / (hi - lo);
    let d = [d[0] * s, d[1] * s, d[2] * s, d[3] * s];
    let out = fit(&d, want).unwrap_or([f_max / 2.0; 4]);
    (out, true)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn equations_sheet_vector() {
        // docs/controller.md 7: mixer(F_l = −13.6, τ_b = [0.1, −0.05, 0.02]).
        let m = Mixer::new(0.225, 0.016);
        let f = m.thrusts(&Wrench {
            collective: -13.6,
            torque: Vector3::new(0.1, -0.05, 0.02),
        });
        let expect = [3.476798, 3.948202, 3.166067, 3.008933];
        for i in 0..4 {
            assert!((f[i] - expect[i]).abs() < 1e-6, "{f:?}");
        }
    }

    #[test]
    fn inverse_is_exact() {
        let m = Mixer::new(0.225, 0.016);
        let f = [1.0, 2.5, 3.25, 0.5];
        let back = m.thrusts(&m.wrench(&f));
        for i in 0..4 {
            assert!((back[i] - f[i]).abs() < 1e-12);
        }
        // Rotor geometry agrees with the matrix: τ = Σ r_i × (0,0,−F_i) + yaw reaction.
        let w = m.wrench(&f);
        let mut tau = Vector3::zeros();
        for (i, r) in m.rotor_positions().iter().enumerate() {
            tau += r.cross(&Vector3::new(0.0, 0.0, -f[i]));
            tau.z += ROTOR_YAW_SIGN[i] * m.torque_ratio * f[i];
        }
        assert!((tau - w.torque).norm() < 1e-12);
    }
}
