//! Wind: a constant mean plus Dryden turbulence (MIL-F-8785C, low altitude).
//!
//! Low-altitude forms (h < 1000 ft, h in feet): `L_w = h`, `L_u = L_v = h / (0.177 + 0.000823 h)^1.2`,
//! `σ_w = 0.1 W20`, `σ_u = σ_v = σ_w / (0.177 + 0.000823 h)^0.4`, with W20 the wind speed at
//! 20 ft. Axes: u along the mean wind, v across it, w vertical.
//! Spectra (frozen turbulence at speed V): `u` is first order, `H_u = σ_u sqrt(2L_u/(πV)) / (1 +
//! L_u s/V)`; `v`, `w` are second order, `H = σ sqrt(L/(πV)) (1 + √3 L s/V)/(1 + L s/V)²`.
//! Discretisation: `u` is the exact AR(1) of its Gauss-Markov process (`a = exp(−V dt/L)`);
//! `v` and `w` pass the same kind of AR(1) output through the lead-lag `(1 + √3 τ s)/(1 + τ s)`
//! (bilinear), which reproduces the Dryden spectrum and variance (tested).
//!
//! **Hover**: frozen turbulence needs an airspeed; V → 0 makes the correlation time L/V infinite.
//! We use `V = max(|v_wind − v_uav|, v_min)` with `v_min = 1 m/s` (a floor; users can change it),
//! i.e. turbulence advected past a hovering UAV at least at 1 m/s. The altitude is clamped to
//! [10, 1000] ft where the low-altitude forms hold.

use nalgebra::Vector3;
use rand::rngs::Xoshiro256PlusPlus;
use rand::{RngExt, SeedableRng};
use rand_distr::StandardNormal;
use serde::{Deserialize, Serialize};

/// Wind settings (`[wind]` in a scenario).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct WindSettings {
    /// Mean wind [m/s], NED (the air's velocity).
    pub mean: [f64; 3],
    /// Wind speed at 20 ft `W20` [m/s] for the Dryden intensities; 0 turns turbulence off.
    pub turbulence_w20: f64,
    /// Floor of the frozen-turbulence speed [m/s] (hover, see the module doc).
    pub min_airspeed: f64,
    /// RNG seed (combined with the run's seed).
    pub seed: u64,
}

impl Default for WindSettings {
    fn default() -> Self {
        Self {
            mean: [0.0; 3],
            turbulence_w20: 0.0,
            min_airspeed: 1.0,
            seed: 0,
        }
    }
}

/// Dryden scales at altitude `h` [m]: `(L_u, L_v, L_w)` [m] and `(σ_u, σ_v, σ_w)` [m/s].
pub fn dryden_scales(h_m: f64, w20: f64) -> ([f64; 3], [f64; 3]) {
    const FT: f64 = 0.3048;
    let h = (h_m / FT).clamp(10.0, 1000.0);
    let k = 0.177 + 0.000823 * h;
    let l_uv = h / k.powf(1.2) * FT;
    let l_w = h * FT;
    let s_w = 0.1 * w20;
    let s_uv = s_w / k.powf(0.4);
    ([l_uv, l_uv, l_w], [s_uv, s_uv, s_w])
}

/// Wind state of one run.
#[derive(Clone, Debug)]
pub struct Wind {
    spec: WindSettings,
    rng: Xoshiro256PlusPlus,
    /// AR(1) states (unit-variance-scaled outputs) for u, v, w.
    markov: [f64; 3],
    /// Lead-lag filter memory for v, w: (previous input, previous output).
    leadlag: [(f64, f64); 2],
    gust: Vector3<f64>,
    started: bool,
}

impl Wind {
    /// Wind with its own random stream, seeded by `spec.seed` and the run's `seed`.
    pub fn new(spec: WindSettings, seed: u64) -> Self {
        let rng = Xoshiro256PlusPlus::seed_from_u64(
            spec.seed ^ seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ 0x5749_4E44,
        );
        Self {
            spec,
            rng,
            markov: [0.0; 3],
            leadlag: [(0.0, 0.0); 2],
            gust: Vector3::zeros(),
            started: false,
        }
    }

    /// The mean wind [m/s].
    pub fn mean(&self) -> Vector3<f64> {
        Vector3::from(self.spec.mean)
    }

    /// The air velocity now [m/s] (mean + gust).
    pub fn velocity(&self) -> Vector3<f64> {
        self.mean() + self.gust
    }

    /// Advances the turbulence by `dt` at altitude `h` [m] for a vehicle moving at `v_uav` [m/s].
    pub fn step(&mut self, dt: f64, h: f64, v_uav: &Vector3<f64>) {
        if self.spec.turbulence_w20 <= 0.0 {
            return;
        }
        let (l, sigma) = dryden_scales(h, self.spec.turbulence_w20);
        let rel = self.mean() - v_uav;
        let speed = rel.norm().max(self.spec.min_airspeed);
        // u along the relative mean wind (north if none), v across it, w down.
        let u_dir = if rel.norm() > 1e-6 {
            Vector3::new(rel.x, rel.y, 0.0)
                .try_normalize(1e-9)
                .unwrap_or(Vector3::x())
        } else {
            Vector3::x()
        };
        let v_dir = Vector3::z().cross(&u_dir);
        let mut out = [0.0; 3];
        // u and v share their scale length, so their AR(1) coefficient: one exponential less.
        let mut last: Option<(f64, f64)> = None;
        for i in 0..3 {
            let tau = l[i] / speed;
            let a = match last {
                Some((t, a)) if t == tau => a,
                _ => (-dt / tau).exp(),
            };
            last = Some((tau, a));
            let n: f64 = self.rng.sample(StandardNormal);
            if !self.started {
                // Start in the stationary distribution.
                self.markov[i] = n;
            } else {
                self.markov[i] = a * self.markov[i] + (1.0 - a * a).sqrt() * n;
            }
            out[i] = self.markov[i];
            if i > 0 {
                // Lead-lag (1 + √3 τ s)/(1 + τ s), bilinear; its gain is such that the output
                // of the unit-variance Gauss-Markov input has the Dryden v/w spectrum, with
                // variance (1 + 3)/2... scaled back to unit variance below.
                let (x_prev, y_prev) = self.leadlag[i - 1];
                let k = 2.0 / dt;
                let (b0, b1) = (1.0 + 3f64.sqrt() * tau * k, 1.0 - 3f64.sqrt() * tau * k);
                let (a0, a1) = (1.0 + tau * k, 1.0 - tau * k);
                let x = self.markov[i];
                let y = if self.started {
                    (b0 * x + b1 * x_prev - a1 * y_prev) / a0
                } else {
                    x
                };
                self.leadlag[i - 1] = (x, y);
                // Variance of (1+√3τs)/(1+τs) applied to a first-order process of time constant τ:
                // σ_y² = σ_x² (1 + 3)/2 = 2 σ_x².
                out[i] = y / 2f64.sqrt();
            }
        }
        self.started = true;
        self.gust = u_dir * (sigma[0] * out[0])
            + v_dir * (sigma[1] * out[1])
            + Vector3::z() * (sigma[2] * out[2]);
    }
}
