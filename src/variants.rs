//! `uosl compare --variants`: the paper's controller flown with each printed form that
//! docs/controller.md corrects, one at a time and all together, against the corrected
//! controller (docs/controller.md 10). Each run reports whether it completes, when it fails
//! (a swing or tilt limit, or the plant leaving the model's domain) and its metrics where it
//! flies.

use anyhow::Result;
use serde::Serialize;

use crate::assemble::{self, RunOptions};
use crate::config::{Drive, Scenario};
use crate::metrics::{run_metrics, RunMetrics};
use crate::record::{Sample, Trajectory};
use uosl_controllers::cascade::{
    CableTorque, Kappa, OuterCTerm, SwingLoopC, TensionEstimate, VelocityGain,
};
use uosl_controllers::{CascadeOptions, MixerInverse};

/// One way of flying the controller.
pub struct Variant {
    /// The option as a user writes it in `[controller]`.
    pub name: &'static str,
    /// The correction it undoes (docs/controller.md).
    pub correction: &'static str,
    /// Sets the printed form.
    pub apply: fn(&mut CascadeOptions),
}

/// Every printed form that changes behaviour, one at a time.
pub const PRINTED_FORMS: &[Variant] = &[
    Variant {
        name: "cable_torque = \"paper\"",
        correction: "F6",
        apply: |o| o.cable_torque = CableTorque::Paper,
    },
    Variant {
        name: "swing_loop_c = \"paper\"",
        correction: "F12",
        apply: |o| o.swing_loop_c = SwingLoopC::Paper,
    },
    Variant {
        name: "outer_c_term = \"paper\"",
        correction: "F19",
        apply: |o| o.outer_c_term = OuterCTerm::Paper,
    },
    Variant {
        name: "mixer = \"paper\"",
        correction: "F22",
        apply: |o| o.mixer = MixerInverse::Paper,
    },
    Variant {
        name: "kappa = \"paper\"",
        correction: "F14",
        apply: |o| o.kappa = Kappa::Paper,
    },
    Variant {
        name: "tension = \"paper\"",
        correction: "F23",
        apply: |o| o.tension = TensionEstimate::Paper,
    },
    Variant {
        name: "velocity_gain = \"literal\"",
        correction: "F27",
        apply: |o| o.velocity_gain = VelocityGain::Literal,
    },
];

/// The corrected options: the scenario's limits and rates with every correction in place.
fn corrected(o: &CascadeOptions) -> CascadeOptions {
    let d = CascadeOptions::default();
    CascadeOptions {
        velocity_gain: d.velocity_gain,
        kappa: d.kappa,
        tension: d.tension,
        cable_torque: d.cable_torque,
        swing_loop_c: d.swing_loop_c,
        outer_c_term: d.outer_c_term,
        mixer: d.mixer,
        ..*o
    }
}

/// Bounds beyond which a run counts as failed.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct FailureLimits {
    /// Largest |α|, |β| [deg].
    pub max_swing_deg: f64,
    /// Largest |φ|, |θ| [deg].
    pub max_tilt_deg: f64,
}

impl FailureLimits {
    /// The scenario's `[limits] failure_swing_deg` and `failure_tilt_deg` (45° each unless it
    /// says otherwise).
    pub fn of(sc: &Scenario) -> Self {
        Self {
            max_swing_deg: sc.limits.failure_swing_deg,
            max_tilt_deg: sc.limits.failure_tilt_deg,
        }
    }
}

/// What happened to one variant.
#[derive(Clone, Debug, Serialize)]
pub struct Outcome {
    /// The variant (`corrected`, one printed form, or `all printed forms`).
    pub variant: String,
    /// The corrections it undoes.
    pub corrections: String,
    /// It flew the whole scenario within the limits.
    pub completed: bool,
    /// When it failed [s].
    pub failed_at_s: Option<f64>,
    /// Why.
    pub failure: Option<String>,
    /// Largest |α|, |β| and |φ|, |θ| reached before the end or the failure [deg].
    pub max_swing_deg: f64,
    /// Largest tilt [deg].
    pub max_tilt_deg: f64,
    /// Largest yaw error |ψ − ψ_d| [deg] (F6 makes yaw run away).
    pub max_yaw_error_deg: f64,
    /// The scenario's metrics (completed runs only).
    pub metrics: Option<RunMetrics>,
}

/// The first sample past `limits`, with the reason.
fn first_violation(samples: &[Sample], limits: &FailureLimits) -> Option<(f64, String)> {
    samples.iter().find_map(|s| {
        let swing = s.state.swing_angles().amax().to_degrees();
        let tilt = s.state.q[3].abs().max(s.state.q[4].abs()).to_degrees();
        if !(swing.is_finite() && tilt.is_finite()) {
            Some((s.time, "the state is not finite".to_string()))
        } else if swing > limits.max_swing_deg {
            Some((
                s.time,
                format!("swing {swing:.1}° > {}°", limits.max_swing_deg),
            ))
        } else if tilt > limits.max_tilt_deg {
            Some((
                s.time,
                format!("tilt {tilt:.1}° > {}°", limits.max_tilt_deg),
            ))
        } else {
            None
        }
    })
}

/// Flies one set of options.
fn fly(
    sc: &Scenario,
    o: &RunOptions,
    options: CascadeOptions,
    variant: String,
    corrections: String,
    limits: &FailureLimits,
) -> Result<Outcome> {
    let mut sc = sc.clone();
    if let Drive::ClosedLoop(cl) = &mut sc.drive {
        cl.options = options;
    }
    let mut run = assemble::run(&sc, o)?;
    let mut traj = Trajectory::default();
    let result = run.run(&mut traj, &mut |_, _| {});
    let samples = &traj.samples;
    let violation = first_violation(samples, limits);
    let diverged = result.err().map(|e| {
        let t = samples.last().map(|s| s.time).unwrap_or(0.0);
        (t, format!("{e}").lines().next().unwrap_or("").to_string())
    });
    // The earlier of a limit and the plant's failure.
    let failure = match (violation, diverged) {
        (Some(a), Some(b)) => Some(if a.0 <= b.0 { a } else { b }),
        (a, b) => a.or(b),
    };
    let upto = |s: &&Sample| failure.as_ref().is_none_or(|f| s.time <= f.0);
    let max_swing_deg = samples
        .iter()
        .filter(upto)
        .map(|s| s.state.swing_angles().amax().to_degrees())
        .fold(0.0, f64::max);
    let max_tilt_deg = samples
        .iter()
        .filter(upto)
        .map(|s| s.state.q[3].abs().max(s.state.q[4].abs()).to_degrees())
        .fold(0.0, f64::max);
    let max_yaw_error_deg = samples
        .iter()
        .filter(upto)
        .filter_map(|s| {
            let d = s.command?.attitude_desired.z;
            Some(
                uosl_controllers::kinematics::wrap_angle(s.state.q[5] - d)
                    .abs()
                    .to_degrees(),
            )
        })
        .fold(0.0, f64::max);
    let completed = failure.is_none();
    let label = assemble::label(&sc, o.controller);
    Ok(Outcome {
        variant,
        corrections,
        completed,
        failed_at_s: failure.as_ref().map(|f| f.0),
        failure: failure.map(|f| f.1),
        max_swing_deg,
        max_tilt_deg,
        max_yaw_error_deg,
        metrics: completed.then(|| run_metrics(samples, &sc.metrics, &label, o.plant.name())),
    })
}

/// Flies the corrected controller, each printed form alone, and all of them together;
/// `progress(i, n)` after each.
pub fn run_variants(
    sc: &Scenario,
    o: &RunOptions,
    limits: &FailureLimits,
    progress: &mut dyn FnMut(usize, usize),
) -> Result<Vec<Outcome>> {
    let Some(cl) = sc.closed_loop() else {
        anyhow::bail!(
            "{}: --variants needs a closed-loop scenario (a [controller] table)",
            sc.file.display()
        );
    };
    let base = corrected(&cl.options);
    let n = PRINTED_FORMS.len() + 2;
    let mut out = Vec::with_capacity(n);
    out.push(fly(
        sc,
        o,
        base,
        "corrected".into(),
        "none undone".into(),
        limits,
    )?);
    progress(1, n);
    let mut all = base;
    for v in PRINTED_FORMS {
        let mut opts = base;
        (v.apply)(&mut opts);
        (v.apply)(&mut all);
        out.push(fly(
            sc,
            o,
            opts,
            v.name.into(),
            v.correction.into(),
            limits,
        )?);
        progress(out.len(), n);
    }
    let every: Vec<&str> = PRINTED_FORMS.iter().map(|v| v.correction).collect();
    out.push(fly(
        sc,
        o,
        all,
        "all printed forms".into(),
        every.join(", "),
        limits,
    )?);
    progress(n, n);
    Ok(out)
}

/// The report: one row per variant, the outcome, and the scenario's step metrics and swing RMS
/// where it flies.
pub fn report(sc: &Scenario, plant: &str, limits: &FailureLimits, outcomes: &[Outcome]) -> String {
    use std::fmt::Write;
    let mut s = String::new();
    let _ = writeln!(
        s,
        "# {}: the paper as printed\n\nPlant: {plant}, dt = {} ms, {} s. Each printed form that docs/controller.md corrects, flown alone and all together; a run fails when |α| or |β| exceeds {}°, |φ| or |θ| exceeds {}°, or the plant leaves the model's domain.\n",
        sc.name,
        sc.dt() * 1e3,
        sc.duration,
        limits.max_swing_deg,
        limits.max_tilt_deg
    );
    // Step metrics of the scenario (settling time and RMSE), then swing RMS.
    let steps: Vec<(usize, &str)> = sc
        .metrics
        .iter()
        .enumerate()
        .filter(|(_, m)| m.kind == crate::metrics::MetricKind::Step)
        .map(|(i, m)| (i, m.name.as_str()))
        .collect();
    let mut head = String::from("| variant | undoes | outcome | fails at [s] | max swing [°] | max tilt [°] | max yaw error [°] |");
    let mut rule = String::from("|---|---|---|---|---|---|---|");
    for (_, name) in &steps {
        let _ = write!(head, " {name}: settling [s] | {name}: RMSE |");
        rule.push_str("---|---|");
    }
    head.push_str(" swing RMS α [°] | swing RMS β [°] |");
    rule.push_str("---|---|");
    let _ = writeln!(s, "{head}\n{rule}");
    let num = |x: f64| {
        if x.is_finite() {
            format!("{x:.3}")
        } else {
            "n/a".into()
        }
    };
    for o in outcomes {
        let outcome = match &o.failure {
            None => "completes".to_string(),
            Some(why) => format!("fails: {why}"),
        };
        let _ = write!(
            s,
            "| {} | {} | {outcome} | {} | {:.1} | {:.1} | {:.1} |",
            o.variant,
            o.corrections,
            o.failed_at_s
                .map(|t| format!("{t:.2}"))
                .unwrap_or_else(|| "—".into()),
            o.max_swing_deg,
            o.max_tilt_deg,
            o.max_yaw_error_deg
        );
        for (i, _) in &steps {
            match &o.metrics {
                Some(m) => {
                    let v = &m.metrics[*i].values;
                    let _ = write!(
                        s,
                        " {} | {} |",
                        num(v.get("settling_s").copied().unwrap_or(f64::NAN)),
                        num(v.get("rmse").copied().unwrap_or(f64::NAN))
                    );
                }
                None => s.push_str(" — | — |"),
            }
        }
        match &o.metrics {
            Some(m) => {
                let _ = writeln!(
                    s,
                    " {} | {} |",
                    num(m.swing_rms_alpha_deg),
                    num(m.swing_rms_beta_deg)
                );
            }
            None => s.push_str(" — | — |\n"),
        }
    }
    s
}
