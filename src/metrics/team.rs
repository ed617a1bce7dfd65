//! A team's metrics (docs/team.md 7): how well the load follows its reference, how the cables
//! stand to each other, and how the load's weight is shared.

use serde::Serialize;

use crate::record::TeamSample;

/// One pair of cables: the angle between their directions [deg].
#[derive(Clone, Debug, Serialize)]
pub struct CablePair {
    /// The two vehicles.
    pub vehicles: [usize; 2],
    /// Smallest angle between the cables over the run [deg].
    pub min_deg: f64,
    /// Its mean [deg].
    pub mean_deg: f64,
    /// Largest [deg].
    pub max_deg: f64,
}

/// One vehicle's share.
#[derive(Clone, Debug, Serialize)]
pub struct VehicleShare {
    /// The vehicle.
    pub vehicle: usize,
    /// Its cable's mean tension over the mean of the tensions' sum.
    pub tension_share: f64,
    /// Its cable's mean, smallest and largest tension [N].
    pub tension_mean_n: f64,
    /// Smallest tension [N] (near 0: the cable nearly went slack).
    pub tension_min_n: f64,
    /// Largest tension [N].
    pub tension_max_n: f64,
    /// Largest tilt of the UAV [deg].
    pub max_tilt_deg: f64,
    /// Fraction of samples with a rotor at or below 0 or at its limit.
    pub saturated_fraction: f64,
    /// Largest rotor thrust over the rotors' limit: the vehicle's thrust margin is 1 less it.
    pub peak_rotor_fraction: f64,
}

/// A team run's metrics.
#[derive(Clone, Debug, Serialize)]
pub struct TeamMetrics {
    /// Who drove it.
    pub label: String,
    /// Which plant.
    pub plant: String,
    /// Number of vehicles.
    pub vehicles: usize,
    /// RMS of the load's position error [m], where the reference has a position.
    pub load_position_rmse_m: Option<f64>,
    /// Largest load position error [m], where the reference has a position.
    pub load_position_max_error_m: Option<f64>,
    /// RMS of the load's velocity error [m/s].
    pub load_velocity_rmse_m_s: f64,
    /// Every pair of cables.
    pub cable_pairs: Vec<CablePair>,
    /// Every vehicle's share.
    pub shares: Vec<VehicleShare>,
}

/// The metrics of `samples`, with `max_thrust[i]` each vehicle's rotor limit [N].
///
/// The sample at t = 0 is left out of the tensions: no step exists yet to measure them by.
pub fn team_metrics(
    samples: &[TeamSample],
    label: &str,
    plant: &str,
    max_thrust: &[f64],
) -> TeamMetrics {
    let stepped = samples.iter().filter(|s| s.step > 0);
    let tension_count = stepped.clone().count().max(1) as f64;
    let n = samples.first().map_or(0, |s| s.states.len());
    let count = samples.len().max(1) as f64;
    let mut pos: Option<(f64, f64)> = None;
    let mut vel = 0.0;
    for s in samples {
        if let Some(p) = s.reference.load_position {
            let e = (s.load_position - p).norm();
            let (sq, mx) = pos.unwrap_or((0.0, 0.0));
            pos = Some((sq + e * e, mx.max(e)));
        }
        vel += (s.load_velocity - s.reference.load_velocity).norm_squared();
    }
    let mut cable_pairs = Vec::new();
    for i in 0..n {
        for j in i + 1..n {
            let angles: Vec<f64> = stepped
                .clone()
                .map(|s| {
                    let (a, b) = (s.tensions[i], s.tensions[j]);
                    a.angle(&b).to_degrees()
                })
                .filter(|a| a.is_finite())
                .collect();
            let k = angles.len().max(1) as f64;
            cable_pairs.push(CablePair {
                vehicles: [i, j],
                min_deg: angles.iter().copied().fold(f64::INFINITY, f64::min),
                mean_deg: angles.iter().sum::<f64>() / k,
                max_deg: angles.iter().copied().fold(f64::NEG_INFINITY, f64::max),
            });
        }
    }
    let total: f64 = stepped
        .clone()
        .map(|s| s.tensions.iter().map(|t| t.norm()).sum::<f64>())
        .sum::<f64>()
        / tension_count;
    let shares = (0..n)
        .map(|i| {
            let t: Vec<f64> = stepped.clone().map(|s| s.tensions[i].norm()).collect();
            let mean = t.iter().sum::<f64>() / tension_count;
            let tilt = samples
                .iter()
                .map(|s| {
                    let a = s.states[i].attitude();
                    (a.x.cos() * a.y.cos()).clamp(-1.0, 1.0).acos().to_degrees()
                })
                .fold(0.0, f64::max);
            let limit = max_thrust.get(i).copied().unwrap_or(f64::INFINITY);
            let saturated = samples
                .iter()
                .filter(|s| s.rotor_thrusts[i].iter().any(|&f| f <= 0.0 || f >= limit))
                .count() as f64
                / count;
            let peak = samples
                .iter()
                .flat_map(|s| s.rotor_thrusts[i])
                .fold(0.0, f64::max)
                / limit;
            VehicleShare {
                vehicle: i,
                peak_rotor_fraction: peak,
                tension_share: mean / total,
                tension_mean_n: mean,
                tension_min_n: t.iter().copied().fold(f64::INFINITY, f64::min),
                tension_max_n: t.iter().copied().fold(0.0, f64::max),
                max_tilt_deg: tilt,
                saturated_fraction: saturated,
            }
        })
        .collect();
    TeamMetrics {
        label: label.into(),
        plant: plant.into(),
        vehicles: n,
        load_position_rmse_m: pos.map(|(sq, _)| (sq / count).sqrt()),
        load_position_max_error_m: pos.map(|(_, mx)| mx),
        load_velocity_rmse_m_s: (vel / count).sqrt(),
        cable_pairs,
        shares,
    }
}
