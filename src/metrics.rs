//! The paper's metrics: settling time, overshoot, RMSE, mean, std, max oscillation about the
//! mean, tension-estimate error. Computed from recorded samples over time windows.

pub mod contact;
pub mod spectrum;
pub mod team;

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

use crate::record::Sample;

/// A signal that metrics are computed on (units: m/s, deg, N).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Signal {
    /// Load velocity, north [m/s].
    LoadVx,
    /// Load velocity, east [m/s].
    LoadVy,
    /// Load velocity, down [m/s].
    LoadVz,
    /// Roll [deg].
    Phi,
    /// Pitch [deg].
    Theta,
    /// Yaw [deg].
    Psi,
    /// Roll minus the controller's desired roll [deg].
    PhiErr,
    /// Pitch error [deg].
    ThetaErr,
    /// Yaw error, wrapped [deg].
    PsiErr,
    /// Swing α [deg].
    Alpha,
    /// Swing β [deg].
    Beta,
    /// True tension magnitude `−n·F_t` [N] (positive when taut).
    TensionTrue,
    /// The controller's tension estimate `−n·F_t,est` [N].
    TensionEst,
    /// Estimate minus truth [N].
    TensionEstErr,
    /// Distance of the load from its desired position [m] (position references).
    LoadPosErr,
}

impl Signal {
    /// Unit for reports.
    pub fn unit(&self) -> &'static str {
        use Signal::*;
        match self {
            LoadVx | LoadVy | LoadVz => "m/s",
            TensionTrue | TensionEst | TensionEstErr => "N",
            LoadPosErr => "m",
            _ => "deg",
        }
    }

    /// The value in one sample; `None` when it needs a controller command that is absent.
    pub fn value(&self, s: &Sample) -> Option<f64> {
        use Signal::*;
        let q = &s.state.q;
        let deg = f64::to_degrees;
        let desired = s.command.map(|c| c.attitude_desired);
        let est = s
            .command
            .and_then(|c| c.tension_scalar(&s.state.swing_angles()))
            .map(|t| -t);
        Some(match self {
            LoadVx | LoadVy | LoadVz => s.load_velocity[*self as usize - LoadVx as usize],
            Phi => deg(q[3]),
            Theta => deg(q[4]),
            Psi => deg(q[5]),
            PhiErr => deg(q[3] - desired?.x),
            ThetaErr => deg(q[4] - desired?.y),
            PsiErr => deg(uosl_controllers::kinematics::wrap_angle(q[5] - desired?.z)),
            Alpha => deg(q[6]),
            Beta => deg(q[7]),
            TensionTrue => -s.tension(),
            TensionEst => est?,
            TensionEstErr => est? + s.tension(),
            LoadPosErr => s.load_position_error()?,
        })
    }
}

/// What a metric computes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum MetricKind {
    /// A step response: `settling_s` (inside ±band·|target − x₀| for the rest of the window,
    /// x₀ the signal at the window's start),
    /// `overshoot_pct`, `rmse` (about the target, transient included), `final_error`.
    Step,
    /// Statistics over a window: `mean`, `std`, `max_osc` (max |x − mean|), `rms`.
    Window,
    /// A tracking error over a window: `rmse` (RMS of the signal, an error about zero),
    /// `max` (largest |x|), `mean`.
    Error,
}

/// A metric as written in a scenario (`[[metrics]]`).
#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct MetricDef {
    /// Name in reports.
    pub name: String,
    /// Kind.
    pub kind: MetricKind,
    /// Signal.
    pub signal: Signal,
    /// Window start [s].
    pub t_start: f64,
    /// Window end [s].
    pub t_end: f64,
    /// Step target (step metrics).
    #[serde(default)]
    pub target: f64,
    /// Settling band, relative to the step size |target − x₀| (default 0.1, the paper's ±10 %).
    #[serde(default = "default_band")]
    pub band: f64,
    /// The paper's figures, by controller name, then by value name.
    #[serde(default)]
    pub paper: BTreeMap<String, BTreeMap<String, f64>>,
}

fn default_band() -> f64 {
    0.1
}

/// One computed metric.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct MetricValue {
    /// Name.
    pub name: String,
    /// Signal unit.
    pub unit: &'static str,
    /// Values by name (NaN, written as null, when undefined, e.g. never settled).
    pub values: BTreeMap<&'static str, f64>,
}

/// Samples of `signal` in `[t0, t1]`.
fn series(samples: &[Sample], signal: Signal, t0: f64, t1: f64) -> Vec<(f64, f64)> {
    samples
        .iter()
        .filter(|s| s.time >= t0 - 1e-9 && s.time <= t1 + 1e-9)
        .filter_map(|s| signal.value(s).map(|v| (s.time, v)))
        .collect()
}

/// Computes one metric.
pub fn compute(samples: &[Sample], m: &MetricDef) -> MetricValue {
    let xs = series(samples, m.signal, m.t_start, m.t_end);
    let mut values = BTreeMap::new();
    let n = xs.len() as f64;
    match m.kind {
        MetricKind::Step => {
            let x0 = xs.first().map(|x| x.1).unwrap_or(f64::NAN);
            // The band is relative to the step, from the window's first value to the target
            // (python-control's `step_info`), so a step back to zero settles too.
            let band = m.band * (m.target - x0).abs();
            // Last sample outside the band; settled just after it.
            let last_out = xs.iter().rposition(|(_, x)| (x - m.target).abs() > band);
            let settling = match last_out {
                None => 0.0,
                Some(i) if i + 1 < xs.len() => xs[i + 1].0 - m.t_start,
                Some(_) => f64::NAN,
            };
            let dir = (m.target - x0).signum();
            let step = (m.target - x0).abs();
            let peak = xs
                .iter()
                .map(|(_, x)| (x - m.target) * dir)
                .fold(0.0f64, f64::max);
            let rmse = (xs.iter().map(|(_, x)| (x - m.target).powi(2)).sum::<f64>() / n).sqrt();
            values.insert("settling_s", settling);
            values.insert(
                "overshoot_pct",
                if step > 0.0 {
                    100.0 * peak / step
                } else {
                    f64::NAN
                },
            );
            values.insert("rmse", rmse);
            values.insert(
                "final_error",
                xs.last().map(|x| x.1 - m.target).unwrap_or(f64::NAN),
            );
        }
        MetricKind::Error => {
            values.insert(
                "rmse",
                (xs.iter().map(|x| x.1 * x.1).sum::<f64>() / n).sqrt(),
            );
            values.insert("max", xs.iter().map(|x| x.1.abs()).fold(f64::NAN, f64::max));
            values.insert("mean", xs.iter().map(|x| x.1).sum::<f64>() / n);
        }
        MetricKind::Window => {
            let mean = xs.iter().map(|x| x.1).sum::<f64>() / n;
            let var = xs.iter().map(|x| (x.1 - mean).powi(2)).sum::<f64>() / n;
            values.insert("mean", mean);
            values.insert("std", var.sqrt());
            values.insert(
                "max_osc",
                xs.iter().map(|x| (x.1 - mean).abs()).fold(0.0, f64::max),
            );
            values.insert(
                "rms",
                (xs.iter().map(|x| x.1 * x.1).sum::<f64>() / n).sqrt(),
            );
        }
    }
    MetricValue {
        name: m.name.clone(),
        unit: m.signal.unit(),
        values,
    }
}

/// Metrics of one run: every scenario metric, plus swing RMSE over the whole run.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct RunMetrics {
    /// Controller (or schedule) name.
    pub controller: String,
    /// Plant name.
    pub plant: String,
    /// The scenario's metrics.
    pub metrics: Vec<MetricValue>,
    /// RMS of α over the run [deg].
    pub swing_rms_alpha_deg: f64,
    /// RMS of β over the run [deg].
    pub swing_rms_beta_deg: f64,
    /// Largest |φ|, |θ| over the run [deg].
    pub max_tilt_deg: f64,
    /// The columns of the run's `trajectory.csv`, in order (absent when nothing was written).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub columns: Vec<String>,
    /// Time the cable spent slack [s], for a cable that can go slack (absent otherwise).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub slack_time_s: Option<f64>,
    /// What the controller believed of the vehicle, beside the truth, when it was told
    /// something else (`[controller.model]`); absent otherwise.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub controller_model: Option<ModelRecord>,
    /// The load's lift-off, set-down and contacts, for a run with contact (absent otherwise).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub contact: Option<contact::ContactMetrics>,
}

/// The vehicle values a controller may be told wrong (SI units).
#[derive(Clone, Copy, Debug, Serialize, PartialEq)]
pub struct ModelValues {
    /// UAV mass [kg].
    pub uav_mass: f64,
    /// UAV inertia [kg·m²].
    pub uav_inertia: [f64; 3],
    /// Load mass [kg].
    pub load_mass: f64,
    /// Cable length [m].
    pub cable_length: f64,
    /// Hook offset L [m], body FRD.
    pub suspension_point: [f64; 3],
    /// Rotor arm [m].
    pub arm_length: f64,
    /// Torque/thrust ratio [m].
    pub torque_ratio: f64,
}

impl From<&uosl_controllers::VehicleModel> for ModelValues {
    fn from(v: &uosl_controllers::VehicleModel) -> Self {
        Self {
            uav_mass: v.uav_mass,
            uav_inertia: v.uav_inertia.into(),
            load_mass: v.load_mass,
            cable_length: v.cable_length,
            suspension_point: v.suspension_point.into(),
            arm_length: v.arm_length,
            torque_ratio: v.torque_ratio,
        }
    }
}

/// The believed vehicle and the true one.
#[derive(Clone, Copy, Debug, Serialize, PartialEq)]
pub struct ModelRecord {
    /// What the controller was told.
    pub believed: ModelValues,
    /// The vehicle the plant flies.
    pub truth: ModelValues,
}

/// Time the cable was slack [s]: each sample's interval to the next, while slack.
fn slack_time(samples: &[Sample]) -> Option<f64> {
    samples.first()?.cable?;
    Some(
        samples
            .windows(2)
            .filter(|w| w[0].cable.is_some_and(|c| !c.taut))
            .map(|w| w[1].time - w[0].time)
            .sum(),
    )
}

/// Computes a run's metrics.
pub fn run_metrics(
    samples: &[Sample],
    specs: &[MetricDef],
    controller: &str,
    plant: &str,
) -> RunMetrics {
    let rms = |k: usize| {
        (samples
            .iter()
            .map(|s| s.state.q[k].to_degrees().powi(2))
            .sum::<f64>()
            / samples.len().max(1) as f64)
            .sqrt()
    };
    RunMetrics {
        controller: controller.to_string(),
        plant: plant.to_string(),
        metrics: specs.iter().map(|m| compute(samples, m)).collect(),
        swing_rms_alpha_deg: rms(6),
        swing_rms_beta_deg: rms(7),
        max_tilt_deg: samples
            .iter()
            .map(|s| s.state.q[3].abs().max(s.state.q[4].abs()).to_degrees())
            .fold(0.0, f64::max),
        columns: Vec::new(),
        slack_time_s: slack_time(samples),
        controller_model: None,
        contact: None,
    }
}
