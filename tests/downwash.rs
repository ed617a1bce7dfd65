//! The merged-jet rotor wake (docs/disturbances.md 4) against first principles and
//! measurements: momentum conservation through every plane, the self-similar round-jet laws,
//! a multirotor's measured downwash, the turbulence's statistics, the ground's wall jet and
//! ground effect, and bit-identical repeats.

use nalgebra::{Matrix3, Rotation3, Vector3};
mod common;

use uosl::environment::{
    wall_jet_momentum_integral, wall_jet_profile, Downwash, DownwashSettings, Ground, MergedJet,
    RotorGeometry, RotorState, WakeTurbulence, WALL_JET_GROWTH,
};
use uosl::model::Params;

const RHO: f64 = 1.225;

/// The paper quad hovering at the origin with `tilt` (roll, pitch) [rad] and `thrusts` [N].
struct Hover {
    rotation: Matrix3<f64>,
    rotors: [Vector3<f64>; 4],
    thrusts: [f64; 4],
}

fn params() -> Params {
    common::paper_params()
}

fn vehicle_diameter(p: &Params) -> f64 {
    2.0 * p.mixer().rotor_positions()[0].xy().norm()
}

fn hover(tilt: [f64; 2], thrusts: [f64; 4]) -> Hover {
    let p = params();
    let rotation = *Rotation3::from_euler_angles(tilt[0], tilt[1], 0.0).matrix();
    Hover {
        rotation,
        rotors: p.mixer().rotor_positions().map(|r| rotation * r),
        thrusts,
    }
}

fn trimmed() -> [f64; 4] {
    let p = params();
    [p.total_mass() * p.gravity / 4.0; 4]
}

fn state(h: &Hover, drift: Vector3<f64>) -> RotorState<'_> {
    RotorState {
        rotation: &h.rotation,
        rotors: &h.rotors,
        thrusts: &h.thrusts,
        drift,
    }
}

fn downwash(settings: DownwashSettings, ground: Option<Ground>) -> Downwash {
    let p = params();
    Downwash::new(
        &settings,
        p.aero.rotor_radius,
        RHO,
        vehicle_diameter(&p),
        ground,
        7,
    )
}

fn jet() -> MergedJet {
    *downwash(DownwashSettings::default(), None).jet().unwrap()
}

/// `∫ ρ u² dA` over the plane across the rotor axis at `depth` below the rotor plane, by the
/// midpoint rule on a square of half-side `half` [m] with `n × n` cells; `u` the axial speed.
fn momentum_through_plane(
    speed: &dyn Fn(&Vector3<f64>) -> f64,
    h: &Hover,
    depth: f64,
    half: f64,
    n: usize,
) -> f64 {
    let (ex, ey, ez) = (
        h.rotation.column(0).into_owned(),
        h.rotation.column(1).into_owned(),
        h.rotation.column(2).into_owned(),
    );
    let cell = 2.0 * half / n as f64;
    let mut sum = 0.0;
    for i in 0..n {
        for j in 0..n {
            let (x, y) = (
                -half + (i as f64 + 0.5) * cell,
                -half + (j as f64 + 0.5) * cell,
            );
            let u = speed(&(ex * x + ey * y + ez * depth));
            sum += u * u;
        }
    }
    RHO * sum * cell * cell
}

/// Momentum conservation: through every plane below the vehicle, `∫ ρ u² dA` equals the
/// rotors' thrust once the wake's pressure has recovered (the far wake, `z > z_f = 4R`), and
/// `Σ T_i g(z)/2` in the near wake (`g = 1 + z/sqrt(z² + R²)`, the actuator disc's momentum
/// flux by continuity), where the rest of the thrust is still carried by the pressure field,
/// which has not yet returned to ambient (1.5 % of it at `z_f`). Level and tilted 15°, equal
/// and unequal rotor thrusts. Tolerance 0.5 %: the midpoint rule on cells of a tenth of a
/// rotor wake's half-width (spectrally accurate on a Gaussian) over ±4.5 column half-widths
/// (beyond which `u²` is below 1e-6 of its peak) resolves the flux to far better than that, so
/// a larger error is the model's. The check can fail: adding the four rotors'
/// Gaussian *velocities* instead (as a top-hat sum does where slipstreams overlap) carries 15 %
/// too much momentum at 0.6 m, 44 % at the load's 0.95 m and 3.6 times the thrust at 6 m.
#[test]
fn momentum_flux_through_every_plane_equals_the_thrust() {
    let d = downwash(DownwashSettings::default(), None);
    let jet = *d.jet().unwrap();
    let r0 = params().aero.rotor_radius;
    for (tilt, thrusts) in [
        ([0.0, 0.0], trimmed()),
        ([0.26, -0.1], [2.9, 3.6, 3.1, 4.0]),
    ] {
        let h = hover(tilt, thrusts);
        let total: f64 = thrusts.iter().sum();
        for depth in [0.05, 0.2, 0.45, 0.6, 0.95, 1.5, 3.0, 6.0] {
            let shape = jet.rotor_wake(depth);
            let b_m = (shape.half_width.powi(2) + 2.0 * 2f64.ln() * 0.225f64.powi(2)).sqrt();
            let half = 0.225 + 4.5 * b_m;
            // Cells of a tenth of a rotor wake's half-width.
            let n = (2.0 * half / (shape.half_width / 10.0)) as usize;
            let speed =
                |p: &Vector3<f64>| d.mean_at(p, &state(&h, Vector3::zeros())).velocity.norm();
            let flux = momentum_through_plane(&speed, &h, depth, half, n);
            let zf = 4.0 * r0;
            let g = |z: f64| 1.0 + z / (z * z + r0 * r0).sqrt();
            let expected = total * g(depth.min(zf)) / 2.0;
            let err = (flux / expected - 1.0).abs();
            assert!(
                err < 5e-3,
                "tilt {tilt:?}, depth {depth} m: ∫ρu²dA = {flux:.4} N, expected {expected:.4} N ({:.2} %)",
                100.0 * err
            );
            // Linear superposition of the same Gaussians: too much momentum where they overlap.
            if depth >= 0.6 {
                let linear = |p: &Vector3<f64>| {
                    h.rotors
                        .iter()
                        .zip(thrusts)
                        .map(|(c, t)| {
                            let q = p - c;
                            let axis = h.rotation.column(2).into_owned();
                            let across = (q - axis * q.dot(&axis)).norm_squared();
                            t.sqrt()
                                * shape.speed_per_root_thrust
                                * (-2f64.ln() * across / shape.half_width.powi(2)).exp()
                        })
                        .sum::<f64>()
                };
                let wrong = momentum_through_plane(&linear, &h, depth, half, n);
                println!(
                    "depth {depth} m: linear sum {:.3} of the thrust",
                    wrong / expected
                );
                assert!(
                    wrong > 1.1 * expected,
                    "depth {depth}: linear sum {wrong:.3} N"
                );
            }
        }
    }
}

/// The far wake is a self-similar round jet (Pope, *Turbulent Flows*, 2000, §5.1): far below
/// the vehicle the merged column's measured half-width (where the speed is half the
/// centreline's, found by bisection on the field itself) grows linearly at the spreading rate,
/// the centreline speed decays as `1/(z − z₀)`, the profile is Gaussian, and the decay
/// constant `B` in `U_c/U_J = B d/(z − z₀)` (with `U_J d = sqrt(4 M/(ρ π))`) lies within 10 %
/// of the round-jet measurements (5.8, Hussein, Capp and George 1994; 6.06, Panchapakesan and
/// Lumley 1993; here 6.26). Tolerances: 1 % on the growth and on `U_c (z − z₀)` between 15 and
/// 40 m, where the column's initial width (the rotor spacing, which the merged column keeps as
/// `b_m² = b² + 2 ln 2 d²`) has faded to under 1 % of its width.
#[test]
fn far_wake_follows_the_self_similar_round_jet_laws() {
    let d = downwash(DownwashSettings::default(), None);
    let s = DownwashSettings::default().spreading_rate;
    let h = hover([0.0, 0.0], trimmed());
    let st = state(&h, Vector3::zeros());
    let centreline = |z: f64| d.mean_at(&Vector3::new(0.0, 0.0, z), &st).velocity.z;
    let half_width = |z: f64| {
        let uc = centreline(z);
        let (mut lo, mut hi) = (0.0, 10.0);
        for _ in 0..60 {
            let mid = 0.5 * (lo + hi);
            if d.mean_at(&Vector3::new(mid, 0.0, z), &st).velocity.z > 0.5 * uc {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        0.5 * (lo + hi)
    };
    let (z1, z2) = (15.0, 40.0);
    let (b1, b2) = (half_width(z1), half_width(z2));
    let growth = (b2 - b1) / (z2 - z1);
    assert!((growth / s - 1.0).abs() < 0.01, "db/dz = {growth}, S = {s}");
    let z0 = z1 - b1 / growth;
    let (k1, k2) = (centreline(z1) * (z1 - z0), centreline(z2) * (z2 - z0));
    assert!((k2 / k1 - 1.0).abs() < 0.01, "U_c (z − z0): {k1} vs {k2}");
    for r in [0.5, 1.0, 1.5, 2.0] {
        let u = d.mean_at(&Vector3::new(r * b2, 0.0, z2), &st).velocity.z / centreline(z2);
        let gauss = (-(2f64.ln()) * r * r).exp();
        assert!((u - gauss).abs() < 0.01, "r/b = {r}: {u} vs {gauss}");
    }
    let m = h.thrusts.iter().sum::<f64>() / RHO;
    let b = k2 / (4.0 * m / std::f64::consts::PI).sqrt();
    println!("B = {b:.3}, z0 = {z0:.3} m, db/dz = {growth:.4}");
    assert!((b / 5.9 - 1.0).abs() < 0.10, "B = {b}");
}

/// The mean wake at the load, against the multirotor measurements of Bauersfeld, Muller,
/// Ziegler, Coletti and Scaramuzza, "Robotics meets fluid dynamics: a characterization of the
/// induced airflow below a quadrotor as a turbulent jet" (IEEE RA-L 2025, arXiv 2403.13321):
/// 16 h of motion-capture flight data from six quadrotors of different sizes, normalised by
/// momentum theory (the hover induced velocity `U_H = sqrt(m g/(2 ρ n π R²))` of one rotor)
/// and the motor distance `l`, give one far-field jet for all of them:
/// `U_c/U_H = 10.11/(s/l + 5.817)`, half-width `r_½/l = 0.0767 (s/l + 5.817)`, profile
/// `(1 + (√2 − 1) ξ²)^−2`, `ξ = r/r_½`, jet-like beyond 2.5 `l`. The constants are as
/// transcribed in the open-source GADEN simulator (the paper's text was not at hand); `l` is
/// read as the motor-to-motor distance across the vehicle, the one reading in which their law
/// carries the vehicle's thrust (76 % of it as mean momentum flux; the arm-length reading
/// carries 19 %). Scaled to this vehicle (1.386 kg, R = 0.127 m, l = 0.45 m), at the E3 load
/// (hook 12 cm behind and 5 cm above the CoM, 1 m cable: 0.95 m below the rotor plane,
/// 0.12 m off the axis) and on the axis at 1.5 and 2.5 m. Tolerance 25 %: a momentum-
/// conserving jet runs `1/sqrt(0.76) − 1 = 15 %` faster than their fit, and their vehicles'
/// scatter about it is of the order of 10 %.
#[test]
fn mean_wake_at_the_load_matches_a_measured_multirotor_downwash() {
    let p = params();
    let d = downwash(DownwashSettings::default(), None);
    let h = hover([0.0, 0.0], trimmed());
    let st = state(&h, Vector3::zeros());
    let l = vehicle_diameter(&p);
    let r0 = p.aero.rotor_radius;
    let u_h =
        (p.total_mass() * p.gravity / (2.0 * RHO * 4.0 * std::f64::consts::PI * r0 * r0)).sqrt();
    let measured = |s: f64, r: f64| {
        let x = s / l + 5.817;
        let (uc, half) = (u_h * 10.11 / x, l * 0.0767 * x);
        let xi = r / half;
        uc / (1.0 + (2f64.sqrt() - 1.0) * xi * xi).powi(2)
    };
    let hook = p.suspension_point;
    let load = hook + Vector3::new(0.0, 0.0, p.cable_length);
    for (point, what) in [
        (load, "E3 load"),
        (Vector3::new(0.0, 0.0, 1.5), "axis, 1.5 m"),
        (Vector3::new(0.0, 0.0, 2.5), "axis, 2.5 m"),
    ] {
        let ours = d.mean_at(&point, &st).velocity.norm();
        let theirs = measured(point.z, point.xy().norm());
        println!(
            "{what}: ours {ours:.3} m/s, measured {theirs:.3} m/s, ratio {:.3}",
            ours / theirs
        );
        assert!(
            (ours / theirs - 1.0).abs() < 0.25,
            "{what}: {ours} vs {theirs}"
        );
    }
}

/// The turbulence has the intensity and the spectrum asked for: at a fixed point in the wake,
/// each component's variance is `(I U)²` and its autocorrelation `exp(−τ/T)`, `T = L/V` — by
/// Wiener-Khinchin the Lorentzian spectrum `4 σ² T/(1 + (2π f T)²)`, whose periodogram is
/// checked in three bands too. 400 s at 1 kHz with T ≈ 20 ms is 2·10⁴ correlation times, so the
/// variance's standard error is about 1 % and the band powers' (averaged over 195 segments)
/// about 7 %: tolerances 4 % and 25 %.
#[test]
fn turbulence_has_the_asked_intensity_and_spectrum() {
    let (dt, n) = (1e-3, 400_000);
    let (intensity, scale) = ([0.3, 0.15], 0.4);
    let mut t = WakeTurbulence::new(intensity, scale, 3, 11);
    let rotation = Matrix3::identity();
    let (mean, half_width) = (6.0, 0.3);
    let corr_time = scale * half_width / mean;
    let x: Vec<Vector3<f64>> = (0..n)
        .map(|_| t.step(dt, mean, half_width, mean, &rotation))
        .collect();
    for (k, sigma) in [
        (2, intensity[0] * mean),
        (0, intensity[1] * mean),
        (1, intensity[1] * mean),
    ] {
        let s: Vec<f64> = x.iter().map(|v| v[k]).collect();
        let var = s.iter().map(|v| v * v).sum::<f64>() / n as f64;
        assert!(
            (var.sqrt() / sigma - 1.0).abs() < 0.04,
            "component {k}: rms {} vs {sigma}",
            var.sqrt()
        );
        for lag_t in [0.5, 1.0, 2.0] {
            let lag = (lag_t * corr_time / dt).round() as usize;
            let c =
                s.iter().zip(&s[lag..]).map(|(a, b)| a * b).sum::<f64>() / (n - lag) as f64 / var;
            let expected = (-(lag as f64) * dt / corr_time).exp();
            assert!(
                (c - expected).abs() < 0.03,
                "component {k}, lag {lag}: {c} vs {expected}"
            );
        }
        let psd = uosl::metrics::spectrum::welch(&s, 1.0 / dt, 4096).expect("long enough");
        for (lo, hi) in [(1.0, 3.0), (5.0, 10.0), (20.0, 40.0)] {
            let (mut got, mut want, mut m) = (0.0, 0.0, 0);
            for (f, p) in psd.frequencies.iter().zip(&psd.density) {
                if *f >= lo && *f < hi {
                    got += p;
                    let w = 2.0 * std::f64::consts::PI * f * corr_time;
                    want += 4.0 * sigma * sigma * corr_time / (1.0 + w * w);
                    m += 1;
                }
            }
            assert!(
                m > 0 && (got / want - 1.0).abs() < 0.25,
                "band {lo}-{hi} Hz: {got} vs {want}"
            );
        }
    }
}

/// Same seed, same bits; another seed, another stream.
#[test]
fn turbulence_repeats_bit_for_bit_with_its_seed() {
    let run = |seed: u64| {
        let mut d = downwash(
            DownwashSettings {
                seed,
                ..Default::default()
            },
            None,
        );
        let h = hover([0.05, 0.0], trimmed());
        let st = state(&h, Vector3::new(1.0, 0.5, 0.0));
        let load = Vector3::new(-0.12, 0.0, 0.95);
        (0..2000)
            .map(|_| {
                d.step(1e-3, &load, &Vector3::zeros(), &Vector3::zeros(), &st)
                    .turbulence
            })
            .collect::<Vec<_>>()
    };
    let a = run(5);
    assert_eq!(a, run(5));
    assert_ne!(a, run(6));
    assert!(a.iter().all(|v| v.norm() > 0.0));
}

/// The air carries the column: in a wind `w` across the vehicle, the column's centre at depth
/// `z` lies `w t(z)` downwind, `t` the transit time along a rotor's centreline: `∫ dz/U(z)`,
/// checked against a trapezoidal quadrature of the centreline speed (tolerance 0.1 %).
#[test]
fn wind_convects_the_column_by_the_transit_time() {
    let jet = jet();
    let h = hover([0.0, 0.0], trimmed());
    let wind = Vector3::new(2.0, 0.0, 0.0);
    let t_rotor = h.thrusts[0];
    for depth in [0.3, 0.95, 2.0] {
        let g = RotorGeometry::new(&h.rotation, &h.rotors, &h.thrusts, &wind).unwrap();
        let col = jet.column(depth, &g).unwrap();
        let n = 20_000;
        let dz = depth / n as f64;
        let transit: f64 = (0..n)
            .map(|i| {
                let (a, b) = (i as f64 * dz, (i + 1) as f64 * dz);
                let u = |z: f64| {
                    if z == 0.0 {
                        // v_h at the disc.
                        t_rotor.sqrt()
                            / (2.0 * RHO * std::f64::consts::PI * 0.127f64.powi(2)).sqrt()
                    } else {
                        jet.rotor_wake(z).speed_per_root_thrust * t_rotor.sqrt()
                    }
                };
                0.5 * dz * (1.0 / u(a) + 1.0 / u(b))
            })
            .sum();
        let shift = col.centre.x;
        assert!(
            (shift / (wind.x * transit) - 1.0).abs() < 1e-3,
            "depth {depth}: shift {shift} vs {}",
            wind.x * transit
        );
    }
}

/// Over a ground, the wake stops and turns: no velocity into the ground at the ground, and
/// the radial wall jet carries the column's momentum through every cylinder about the
/// impingement point beyond its onset (`2π r ∫ ρ u_r² dy` = the thrust, 3 % at r = 2.5 b_g and
/// beyond, where the onset factor is within 0.4 % of 1 and the quadrature within 1 %), with
/// its maximum decaying as `1/r` (measured: `r^−1.1`, Poreh, Tsuei and Cermak 1967; within
/// 10 % of that over the factor 2.4 checked) and Verhoff's profile at half its maximum at
/// `y = 0.09 r`.
#[test]
fn over_a_ground_the_wake_turns_into_a_wall_jet() {
    let ground = Ground {
        height: 1.5,
        ground_effect: true,
        ..Ground::default()
    };
    let d = downwash(DownwashSettings::default(), Some(ground));
    let h = hover([0.0, 0.0], trimmed());
    let st = state(&h, Vector3::zeros());
    let total: f64 = h.thrusts.iter().sum();
    // Nothing flows into the ground.
    for x in [0.0, 0.2, 0.5, 1.0] {
        let v = d.mean_at(&Vector3::new(x, 0.0, 1.5 - 1e-9), &st).velocity;
        assert!(v.z.abs() < 1e-6, "at x = {x}: {v}");
    }
    let g = RotorGeometry::new(&h.rotation, &h.rotors, &h.thrusts, &Vector3::zeros()).unwrap();
    let col = d.jet().unwrap().column(1.5, &g).unwrap();
    let b_g = col.half_width;
    let mut peaks = vec![];
    for r_over_b in [2.5, 4.0, 6.0] {
        let r = r_over_b * b_g;
        let (n, top) = (4000, 0.09 * r * 6.0);
        let dy = top / n as f64;
        let mut flux = 0.0;
        let mut peak: f64 = 0.0;
        for i in 0..n {
            let y = (i as f64 + 0.5) * dy;
            let v = d.mean_at(&Vector3::new(r, 0.0, 1.5 - y), &st).velocity;
            flux += v.x * v.x * dy;
            peak = peak.max(v.x);
        }
        let m = RHO * 2.0 * std::f64::consts::PI * r * flux;
        assert!(
            (m / total - 1.0).abs() < 0.03,
            "r = {r_over_b} b_g: {m} N vs {total} N"
        );
        peaks.push((r, peak));
    }
    let decay = (peaks[2].1 / peaks[0].1).ln() / (peaks[2].0 / peaks[0].0).ln();
    assert!((decay + 1.0).abs() < 0.02, "U_max ∝ r^{decay}");
    assert!((wall_jet_profile(1.0) - 0.5).abs() < 0.01);
    assert!(wall_jet_momentum_integral() > 0.0 && WALL_JET_GROWTH == 0.09);
    // Below the ground nothing (the run stops there anyway).
    assert_eq!(
        d.mean_at(&Vector3::new(0.0, 0.0, 1.6), &st).velocity,
        Vector3::zeros()
    );
}

/// Cheeseman and Bennett's ground effect: `1/(1 − (R/4z)²)`, 1.0159 at z = R, 1.0039 at 2R,
/// held at its z = R/2 value (4/3) closer than that.
#[test]
fn ground_effect_follows_cheeseman_bennett() {
    let r = 0.127;
    assert!((Ground::thrust_gain(r, r) - 1.0 / (1.0 - 1.0 / 16.0)).abs() < 1e-12);
    assert!((Ground::thrust_gain(r, 2.0 * r) - 1.0 / (1.0 - 1.0 / 64.0)).abs() < 1e-12);
    assert!((Ground::thrust_gain(r, 0.1 * r) - 4.0 / 3.0).abs() < 1e-12);
    assert!((Ground::thrust_gain(r, 100.0) - 1.0).abs() < 1e-5);
}

// ---- Runs, outputs and bad input, through the command line.

fn stderr(o: &std::process::Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// `uosl -q COMMAND... assets/scenarios/downwash_hover.toml --plant analytic --set S... --out
/// OUT` (no `--out` without `out`).
fn on_downwash_hover(
    command: &[&str],
    sets: &[&str],
    out: Option<&std::path::Path>,
) -> std::process::Output {
    let mut args = vec!["-q"];
    args.extend(command);
    args.extend([
        "assets/scenarios/downwash_hover.toml",
        "--plant",
        "analytic",
    ]);
    for s in sets {
        args.extend(["--set", s]);
    }
    if let Some(out) = out {
        args.extend(["--out", out.to_str().unwrap()]);
    }
    common::uosl(&args)
}

fn csv_columns(path: &std::path::Path) -> (Vec<String>, Vec<Vec<f64>>) {
    let mut r = csv::Reader::from_path(path).unwrap();
    let head: Vec<String> = r.headers().unwrap().iter().map(String::from).collect();
    let rows = r
        .records()
        .map(|x| x.unwrap().iter().map(|v| v.parse().unwrap()).collect())
        .collect();
    (head, rows)
}

/// A malformed `[downwash]` or `[ground]` is refused with the file, the field and the reason,
/// exit 1, and no output directory.
#[test]
fn bad_downwash_and_ground_settings_are_named_errors() {
    let dir = common::tmpdir("downwash-bad");
    for (set, words) in [
        (
            "downwash.model=nope",
            "unknown variant `nope`, expected `merged_jet` or `tophat`",
        ),
        (
            "downwash.turbulence_intensity=[-0.1,0.2]",
            "downwash.turbulence_intensity",
        ),
        (
            "downwash.turbulence_intensity=[0.2,3.0]",
            "lateral intensity 3",
        ),
        ("downwash.length_scale=-1", "downwash.length_scale"),
        ("downwash.length_scale=0", "downwash.length_scale"),
        ("downwash.spreading_rate=-0.1", "downwash.spreading_rate"),
        (
            "downwash.merge_diameters=[2.0,1.0]",
            "downwash.merge_diameters",
        ),
        ("downwash.near_wake_radii=nan", "downwash.near_wake_radii"),
        ("downwash.extra=1", "unknown field `extra`"),
        (
            "ground.height=-10.5",
            "the UAV starts at z = -10.0000 m, not above the ground",
        ),
        ("ground.height=-9.2", "the load starts at z ="),
        ("ground.height=inf", "ground.height"),
    ] {
        let out = dir.join("out");
        let o = on_downwash_hover(&["simulate"], &[set], Some(&out));
        assert_eq!(o.status.code(), Some(1), "{set}: {}", stderr(&o));
        let e = stderr(&o);
        assert!(
            e.contains("downwash_hover.toml") && e.contains(words),
            "{set}: {e}"
        );
        assert!(!out.exists(), "{set}: an output directory was left");
    }
    // The top-hat wake knows no ground.
    let o = on_downwash_hover(
        &["simulate"],
        &["downwash.model=tophat", "ground.height=0"],
        None,
    );
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("the tophat wake has no ground model"));
}

/// Nothing holds a body up at the ground yet, so a run that takes the load into it stops
/// there with an error that says so (exit 1), rather than fly on through it.
#[test]
fn a_load_driven_into_the_ground_stops_the_run() {
    let dir = common::tmpdir("downwash-ground");
    let out = dir.join("out");
    let o = on_downwash_hover(
        &["simulate"],
        &[
            "ground.height=-8.5",
            "reference=[{t_start=0.0, load_velocity=[0.0,0.0,0.5]}]",
        ],
        Some(&out),
    );
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("the load is") && stderr(&o).contains("below the ground"),
        "{}",
        stderr(&o)
    );
}

/// Runs with downwash have the wake's mean and turbulent parts as columns, adding up to the
/// total `wake_*`; runs without it do not (their files are unchanged). The top-hat wake has no
/// turbulence.
#[test]
fn downwash_columns_appear_only_with_downwash() {
    let dir = common::tmpdir("downwash-columns");
    let run = |name: &str, sets: &[&str]| {
        let out = dir.join(name);
        let mut all = vec!["duration=2.0"];
        all.extend(sets);
        let o = on_downwash_hover(&["simulate"], &all, Some(&out));
        assert!(o.status.success(), "{}", stderr(&o));
        csv_columns(&out.join("trajectory.csv"))
    };
    let (head, rows) = run("jet", &[]);
    let col = |name: &str| head.iter().position(|h| h == name).unwrap();
    for axis in ["x", "y", "z"] {
        let (t, m, u) = (
            col(&format!("wake_{axis}")),
            col(&format!("wake_mean_{axis}")),
            col(&format!("wake_turb_{axis}")),
        );
        for r in &rows {
            assert!((r[t] - r[m] - r[u]).abs() < 1e-9 * r[t].abs().max(1.0));
        }
    }
    let turb: f64 = rows.iter().map(|r| r[col("wake_turb_z")].abs()).sum();
    assert!(turb > 0.0);
    let (head, rows) = run("tophat", &["downwash.model=tophat"]);
    let i = head.iter().position(|h| h == "wake_turb_z").unwrap();
    assert!(rows.iter().all(|r| r[i] == 0.0));
    let (head, _) = run("off", &["disturbances.downwash=false"]);
    assert!(!head
        .iter()
        .any(|h| h.starts_with("wake_mean") || h.starts_with("wake_turb")));
    assert!(head.iter().any(|h| h == "wake_z"), "the old column stays");
}

/// `uosl compare --downwash` calls the paper's two observations: the merged jet makes the
/// load's swing rate oscillate above four pendulum frequencies where neither the still air
/// nor the top-hat wake (which misses this off-centre load) does, and halving the load's drag
/// area (the shell) reduces that oscillation by about half (linear in the drag area at these
/// amplitudes: 40-60 % accepted).
#[test]
fn compare_downwash_reports_the_oscillation_and_the_shell() {
    let dir = common::tmpdir("downwash-compare");
    let out = dir.join("out");
    let o = on_downwash_hover(&["compare", "--downwash"], &["duration=10.0"], Some(&out));
    assert!(o.status.success(), "{}", stderr(&o));
    for f in ["report.md", "downwash.json", "downwash.png"] {
        assert!(out.join(f).is_file(), "{f}");
    }
    let j: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("downwash.json")).unwrap()).unwrap();
    let hf = |i: usize| j["cases"][i]["swing_rate_hf_rms_deg_s"].as_f64().unwrap();
    let (none, tophat, jet, shell) = (hf(0), hf(1), hf(2), hf(3));
    assert!(
        jet > 0.05 && jet > 100.0 * none.max(tophat),
        "{none} {tophat} {jet}"
    );
    assert!(
        (0.4..0.6).contains(&(shell / jet)),
        "shell {shell} vs {jet}"
    );
    let md = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert!(md.contains("**The shell.**") && md.contains("**High-frequency oscillation.**"));
}

/// The wake's turbulence is a random process tied to the step, so `validate` skips its
/// converged reference for a turbulent wake (as for gusts and sensor noise), not for a wake
/// without turbulence or the top-hat's.
#[test]
fn a_turbulent_wake_is_not_deterministic() {
    let load = |sets: &[(&str, &str)]| {
        let sets: Vec<(String, String)> = sets
            .iter()
            .map(|(k, v)| (k.to_string(), v.to_string()))
            .collect();
        uosl::config::Scenario::load_with(
            &std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
                .join("assets/scenarios/downwash_hover.toml"),
            &sets,
        )
        .unwrap()
    };
    assert!(!load(&[]).is_deterministic());
    assert!(load(&[("downwash.model", "tophat")]).is_deterministic());
    assert!(load(&[("downwash.turbulence_intensity", "[0.0, 0.0]")]).is_deterministic());
    assert!(load(&[("disturbances.downwash", "false")]).is_deterministic());
}
