//! Four numbers side by side for the analytic plants that a batch steps together
//! (docs/model.md 2.10), and their sines and cosines.

use simba::simd::{AutoF64x4, SimdBool, SimdPartialOrd, SimdSigned, SimdValue};
use uosl_controllers::kinematics::Real;

/// The numbers the model is evaluated in for integration: `f64` (one plant) or a [`Group`]
/// (four), with their sines and cosines, bit for bit `libm::sincos` in every lane. A method
/// rather than a function passed in, so that it is compiled into the group step (and for its
/// processor) like the rest.
pub trait ModelReal: Real {
    /// `(sin x, cos x)` in every lane, by `libm::sincos` (docs/model.md 2.10).
    fn sincos(self) -> (Self, Self);
}

impl ModelReal for f64 {
    #[inline(always)]
    fn sincos(self) -> (f64, f64) {
        libm::sincos(self)
    }
}

impl ModelReal for Group {
    #[inline(always)]
    fn sincos(self) -> (Group, Group) {
        group_sin_cos(self)
    }
}

/// Four `f64` lanes (simba's `AutoSimd`): each operation is the same IEEE operation lane by
/// lane, which the compiler turns into vector instructions.
pub type Group = AutoF64x4;

/// Lanes in a [`Group`].
pub const LANES: usize = 4;

// The coefficients of the libm crate's `k_sin` and `k_cos` (FreeBSD's, musl's; libm 0.2.16), by
// their bits.
const S1: f64 = f64::from_bits(0xbfc5_5555_5555_5549);
const S2: f64 = f64::from_bits(0x3f81_1111_1110_f8a6);
const S3: f64 = f64::from_bits(0xbf2a_01a0_19c1_61d5);
const S4: f64 = f64::from_bits(0x3ec7_1de3_57b1_fe7d);
const S5: f64 = f64::from_bits(0xbe5a_e5e6_8a2b_9ceb);
const S6: f64 = f64::from_bits(0x3de5_d93a_5acf_d57c);
const C1: f64 = f64::from_bits(0x3fa5_5555_5555_554c);
const C2: f64 = f64::from_bits(0xbf56_c16c_16c1_5177);
const C3: f64 = f64::from_bits(0x3efa_01a0_19cb_1590);
const C4: f64 = f64::from_bits(0xbe92_7e4f_809c_52ad);
const C5: f64 = f64::from_bits(0x3e21_ee9e_bdb4_b1c4);
const C6: f64 = f64::from_bits(0xbda8_fae9_be88_38d4);

/// `(sin x, cos x)` lane by lane, bit for bit `libm::sincos` of each lane (what one plant
/// uses). `libm::sincos` has no argument reduction for `|x| ≲ π/4`: it gives `(x, 1)` for
/// `|x| < 2⁻²⁷√2` and otherwise two polynomial kernels. When every lane is there (the attitude
/// and swing angles of a flight nearly always are, a yaw of zero too), the kernels run here in
/// the lanes, the same operations in the same order, four at once. Otherwise each lane goes
/// through `libm::sincos` itself.
#[inline(always)]
pub fn group_sin_cos(x: Group) -> (Group, Group) {
    // `libm::sincos`'s range tests are on the high word `ix` of |x|: `ix ≤ 0x3fe921fb` is
    // |x| < 0x1.921fcp-1 (the next high word's least value), `ix < 0x3e46a09e` is
    // |x| < 0x1.6a09ep-27: non-negative floats are ordered as their bits are, and NaN fails
    // both.
    let ax = x.simd_abs();
    if ax.simd_lt(c(f64::from_bits(0x3fe9_21fc_0000_0000))).all() {
        let tiny = ax.simd_lt(c(f64::from_bits(0x3e46_a09e_0000_0000)));
        return (x.select(tiny, k_sin(x)), c(1.0).select(tiny, k_cos(x)));
    }
    let mut s = x;
    let mut c = x;
    for i in 0..LANES {
        (s.0[i], c.0[i]) = libm::sincos(x.0[i]);
    }
    (s, c)
}

/// `x` in every lane.
#[inline(always)]
fn c(x: f64) -> Group {
    AutoF64x4::new(x, x, x, x)
}

/// libm's `k_sin(x, 0.0, 0)`: `sin x` for `|x| ≤ π/4`.
#[inline(always)]
fn k_sin(x: Group) -> Group {
    let z = x * x;
    let w = z * z;
    let r = c(S2) + z * (c(S3) + z * c(S4)) + z * w * (c(S5) + z * c(S6));
    let v = z * x;
    x + v * (c(S1) + z * r)
}

/// libm's `k_cos(x, 0.0)`: `cos x` for `|x| ≤ π/4`.
#[inline(always)]
fn k_cos(x: Group) -> Group {
    let y = c(0.0);
    let z = x * x;
    let w = z * z;
    let r = z * (c(C1) + z * (c(C2) + z * c(C3))) + w * w * (c(C4) + z * (c(C5) + z * c(C6)));
    let hz = c(0.5) * z;
    let w = c(1.0) - hz;
    w + (((c(1.0) - w) - hz) + (z * r - x * y))
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};

    /// The coefficients' bits are libm's decimal constants.
    #[test]
    #[allow(clippy::excessive_precision)]
    fn coefficients_are_libm_s() {
        let libm: [(f64, f64); 12] = [
            (S1, -1.66666666666666324348e-01),
            (S2, 8.33333333332248946124e-03),
            (S3, -1.98412698298579493134e-04),
            (S4, 2.75573137070700676789e-06),
            (S5, -2.50507602534068634195e-08),
            (S6, 1.58969099521155010221e-10),
            (C1, 4.16666666666666019037e-02),
            (C2, -1.38888888888741095749e-03),
            (C3, 2.48015872894767294178e-05),
            (C4, -2.75573143513906633035e-07),
            (C5, 2.08757232129817482790e-09),
            (C6, -1.13596475577881948265e-11),
        ];
        for (bits, decimal) in libm {
            assert_eq!(bits.to_bits(), decimal.to_bits());
        }
    }

    /// Every lane's sine and cosine is `libm::sincos`'s, bit for bit: a million random groups
    /// of angles within the kernels' range, below it (tiny angles, zeros, subnormals), at its
    /// edges (π/4, 2⁻²⁷√2, one unit in the last place either side) and beyond it (large
    /// angles, infinities, NaN), and groups that mix them.
    #[test]
    fn group_sines_are_libm_s() {
        let mut rng = rand::rngs::Xoshiro256PlusPlus::seed_from_u64(7);
        let edge = |bits: u64| f64::from_bits(bits);
        let quarter = std::f64::consts::FRAC_PI_4;
        let tiny = f64::from_bits(0x3e46_a09e_0000_0000);
        let special = [
            0.0,
            -0.0,
            1e-310,
            -1e-320,
            tiny,
            edge(tiny.to_bits() - 1),
            edge(tiny.to_bits() + 1),
            quarter,
            edge(quarter.to_bits() - 1),
            edge(quarter.to_bits() + 1),
            edge(0x3fe9_21fb_ffff_ffff),
            edge(0x3fe9_21fc_0000_0000),
            -quarter,
            1.0,
            3.0,
            -1e6,
            1e300,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NAN,
        ];
        let mut kernel_groups = 0;
        for k in 0..1_000_000 {
            let lane = |rng: &mut rand::rngs::Xoshiro256PlusPlus| match k % 4 {
                0 | 1 => rng.random_range(-0.8..0.8),
                2 => rng.random_range(-1e-7..1e-7) * [1.0, 1e-3, 1e-300][k % 3],
                _ => {
                    if rng.random_bool(0.9) {
                        rng.random_range(-0.78..0.78)
                    } else {
                        special[rng.random_range(0..special.len())]
                    }
                }
            };
            let x = AutoF64x4::new(
                lane(&mut rng),
                lane(&mut rng),
                lane(&mut rng),
                lane(&mut rng),
            );
            let (s, c) = group_sin_cos(x);
            for i in 0..LANES {
                let (ls, lc) = libm::sincos(x.0[i]);
                assert_eq!(s.0[i].to_bits(), ls.to_bits(), "sin {:e}", x.0[i]);
                assert_eq!(c.0[i].to_bits(), lc.to_bits(), "cos {:e}", x.0[i]);
            }
            kernel_groups += x.0.iter().all(|v| v.abs() <= quarter) as u32;
        }
        // Most groups went through the lanes' kernels.
        assert!(kernel_groups > 400_000, "{kernel_groups}");
    }
}
