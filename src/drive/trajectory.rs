//! Load trajectories for the position loop (docs/controller.md 9): a minimum-snap path through
//! timed waypoints, a path that stops at each waypoint, or a table (from a CSV file). Each gives
//! the desired load position, velocity and acceleration at any time; before its first time it
//! holds its first point, after its last its last point.

use nalgebra::{DMatrix, Vector3};

/// How a path goes through its waypoints.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum PathKind {
    /// Minimum snap `∫‖ξ⁽⁴⁾‖² dt` with the times given: one 7th-degree polynomial per leg,
    /// continuous up to the 6th derivative at every waypoint, at rest (velocity, acceleration
    /// and jerk zero) at both ends (Mellinger & Kumar 2011, the unconstrained closed form).
    #[default]
    MinSnap,
    /// Rest to rest on every leg (a 7th-degree rest-to-rest polynomial): the load stops at each
    /// waypoint.
    Stops,
}

/// One row of a tabulated path.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PathRow {
    /// Time [s].
    pub t: f64,
    /// Load position [m], NED.
    pub position: Vector3<f64>,
    /// Load velocity [m/s], if the table gives it (else the slope between rows).
    pub velocity: Option<Vector3<f64>>,
    /// Load acceleration [m/s²], if the table gives it (else zero).
    pub acceleration: Option<Vector3<f64>>,
}

/// A validated path description (from `[trajectory]`).
#[derive(Clone, Debug, PartialEq)]
pub enum LoadPathSettings {
    /// Waypoints with their times (strictly increasing, at least two).
    Waypoints {
        /// Load positions [m], NED.
        points: Vec<Vector3<f64>>,
        /// Times [s].
        times: Vec<f64>,
        /// How the path goes through them.
        kind: PathKind,
    },
    /// A table, linearly interpolated (times strictly increasing, at least two rows).
    Table(Vec<PathRow>),
}

/// The desired load motion at one time.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PathPoint {
    /// Position [m].
    pub position: Vector3<f64>,
    /// Velocity [m/s].
    pub velocity: Vector3<f64>,
    /// Acceleration [m/s²].
    pub acceleration: Vector3<f64>,
}

/// Coefficients of one leg, per axis, in the leg's normalised time `s = (t − t_i)/T_i ∈ [0, 1]`.
type Leg = [[f64; 8]; 3];

/// A load trajectory, ready to evaluate.
#[derive(Clone, Debug, PartialEq)]
pub enum LoadTrajectory {
    /// Piecewise polynomials: the knot times and one leg between each pair.
    Polynomial {
        /// Knot times [s].
        times: Vec<f64>,
        /// Legs.
        legs: Vec<Leg>,
    },
    /// A table, linearly interpolated.
    Table(Vec<PathRow>),
}

/// `d^j/ds^j s^m` at `s`.
fn monomial_derivative(m: usize, j: usize, s: f64) -> f64 {
    if j > m {
        return 0.0;
    }
    let falling: f64 = ((m - j + 1)..=m).map(|k| k as f64).product();
    falling * s.powi((m - j) as i32)
}

/// The 7th-degree rest-to-rest blend `35s⁴ − 84s⁵ + 70s⁶ − 20s⁷` (zero velocity, acceleration
/// and jerk at both ends).
const REST_TO_REST: [f64; 8] = [0.0, 0.0, 0.0, 0.0, 35.0, -84.0, 70.0, -20.0];

impl LoadTrajectory {
    /// The trajectory a validated description asks for. Fails only when the waypoint times are
    /// so uneven that the minimum-snap system cannot be solved to round-off (the path would
    /// miss its waypoints).
    pub fn new(settings: &LoadPathSettings) -> Result<Self, String> {
        Ok(match settings {
            LoadPathSettings::Table(rows) => Self::Table(rows.clone()),
            LoadPathSettings::Waypoints {
                points,
                times,
                kind,
            } => {
                let legs = match kind {
                    PathKind::Stops => points
                        .windows(2)
                        .map(|w| {
                            let mut leg = [[0.0; 8]; 3];
                            for (a, c) in leg.iter_mut().enumerate() {
                                c[0] = w[0][a];
                                for m in 1..8 {
                                    c[m] = (w[1][a] - w[0][a]) * REST_TO_REST[m];
                                }
                            }
                            leg
                        })
                        .collect(),
                    PathKind::MinSnap => min_snap(points, times)?,
                };
                let path = Self::Polynomial {
                    times: times.clone(),
                    legs,
                };
                // The solve is checked, not trusted: the path must meet every waypoint.
                let scale = points.iter().map(|p| p.amax()).fold(1.0, f64::max);
                for (p, &t) in points.iter().zip(times) {
                    let miss = (path.at(t).position - p).amax();
                    if miss.is_nan() || miss > 1e-6 * scale {
                        return Err(format!(
                            "the minimum-snap path misses the waypoint at {t} s by {miss:e} m: the leg durations are too uneven for its linear system"
                        ));
                    }
                }
                path
            }
        })
    }

    /// The desired load motion at `t` [s].
    pub fn at(&self, t: f64) -> PathPoint {
        match self {
            Self::Polynomial { times, legs } => {
                let n = legs.len();
                let (i, s) = if t <= times[0] {
                    (0, 0.0)
                } else if t >= times[n] {
                    (n - 1, 1.0)
                } else {
                    let i = times
                        .partition_point(|&x| x <= t)
                        .saturating_sub(1)
                        .min(n - 1);
                    (i, (t - times[i]) / (times[i + 1] - times[i]))
                };
                let dur = times[i + 1] - times[i];
                let held = t <= times[0] || t >= times[n];
                let eval = |j: usize| {
                    Vector3::from_fn(|a, _| {
                        (0..8)
                            .map(|m| legs[i][a][m] * monomial_derivative(m, j, s))
                            .sum::<f64>()
                    }) / dur.powi(j as i32)
                };
                PathPoint {
                    position: eval(0),
                    velocity: if held { Vector3::zeros() } else { eval(1) },
                    acceleration: if held { Vector3::zeros() } else { eval(2) },
                }
            }
            Self::Table(rows) => {
                let last = rows.len() - 1;
                if t <= rows[0].t || t >= rows[last].t {
                    let r = if t <= rows[0].t { rows[0] } else { rows[last] };
                    return PathPoint {
                        position: r.position,
                        ..Default::default()
                    };
                }
                let i = rows
                    .partition_point(|r| r.t <= t)
                    .saturating_sub(1)
                    .min(last - 1);
                let (a, b) = (&rows[i], &rows[i + 1]);
                let w = (t - a.t) / (b.t - a.t);
                let lerp = |x: Vector3<f64>, y: Vector3<f64>| x + (y - x) * w;
                PathPoint {
                    position: lerp(a.position, b.position),
                    velocity: match (a.velocity, b.velocity) {
                        (Some(x), Some(y)) => lerp(x, y),
                        _ => (b.position - a.position) / (b.t - a.t),
                    },
                    acceleration: match (a.acceleration, b.acceleration) {
                        (Some(x), Some(y)) => lerp(x, y),
                        _ => Vector3::zeros(),
                    },
                }
            }
        }
    }

    /// The first and last knot times [s].
    pub fn span(&self) -> (f64, f64) {
        match self {
            Self::Polynomial { times, .. } => (times[0], times[times.len() - 1]),
            Self::Table(rows) => (rows[0].t, rows[rows.len() - 1].t),
        }
    }
}

/// The minimum-snap legs through `points` at `times`: per axis one linear system of `8N`
/// equations (positions at both ends of each leg, rest at both ends of the path, derivatives
/// 1-6 continuous at interior waypoints), the same matrix for all three axes. Each continuity
/// row is scaled by the shorter neighbouring leg's duration to the power of its order, so legs
/// of different lengths keep the system well conditioned.
fn min_snap(points: &[Vector3<f64>], times: &[f64]) -> Result<Vec<Leg>, String> {
    let n = points.len() - 1;
    let size = 8 * n;
    let mut a = DMatrix::<f64>::zeros(size, size);
    let mut b = DMatrix::<f64>::zeros(size, 3);
    let dur: Vec<f64> = times.windows(2).map(|w| w[1] - w[0]).collect();
    let mut row = 0;
    for i in 0..n {
        for m in 0..8 {
            a[(row, 8 * i + m)] = monomial_derivative(m, 0, 0.0);
            a[(row + 1, 8 * i + m)] = monomial_derivative(m, 0, 1.0);
        }
        for ax in 0..3 {
            b[(row, ax)] = points[i][ax];
            b[(row + 1, ax)] = points[i + 1][ax];
        }
        row += 2;
    }
    for j in 1..=3 {
        for m in 0..8 {
            a[(row, m)] = monomial_derivative(m, j, 0.0);
            a[(row + 1, 8 * (n - 1) + m)] = monomial_derivative(m, j, 1.0);
        }
        row += 2;
    }
    for k in 1..n {
        let t_min = dur[k - 1].min(dur[k]);
        for j in 1..=6 {
            let left = (t_min / dur[k - 1]).powi(j as i32);
            let right = (t_min / dur[k]).powi(j as i32);
            for m in 0..8 {
                a[(row, 8 * (k - 1) + m)] = monomial_derivative(m, j, 1.0) * left;
                a[(row, 8 * k + m)] = -monomial_derivative(m, j, 0.0) * right;
            }
            row += 1;
        }
    }
    debug_assert_eq!(row, size);
    let c = a
        .lu()
        .solve(&b)
        .ok_or("the minimum-snap system is singular for these waypoint times")?;
    if c.iter().any(|x| !x.is_finite()) {
        return Err("the minimum-snap system gave non-finite coefficients".into());
    }
    Ok((0..n)
        .map(|i| {
            let mut leg = [[0.0; 8]; 3];
            for (ax, coeffs) in leg.iter_mut().enumerate() {
                for (m, x) in coeffs.iter_mut().enumerate() {
                    *x = c[(8 * i + m, ax)];
                }
            }
            leg
        })
        .collect())
}
