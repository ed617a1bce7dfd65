//! What the paper's model leaves out, measured (docs/model_form.md 5): a run of the richer
//! world (the rigid load, the cable with mass and stretch) against its paper twin, the same
//! scenario with the vehicle's paper model ([`crate::model::Params::paper_model`]) flown the
//! same way, and where their difference passes 1 cm or 1°. `uosl validate` and the sweeps
//! (`against_paper_model`) report it.

use serde::Serialize;

use crate::config::Scenario;
use crate::record::Trajectory;

/// The load-position difference that counts as the paper's model being wrong [m].
pub const POSITION_BOUND_M: f64 = 0.01;
/// The swing-angle difference that counts as the paper's model being wrong [rad] (1°).
pub const SWING_BOUND_RAD: f64 = std::f64::consts::PI / 180.0;

/// How far the paper's model of a run is from the run itself.
#[derive(Clone, Copy, Debug, Default, Serialize, PartialEq)]
pub struct ModelError {
    /// Largest load-position difference [m].
    pub load_position_m: f64,
    /// Largest swing-angle difference (either angle) [deg].
    pub swing_deg: f64,
    /// When the load-position difference first passes [`POSITION_BOUND_M`] [s]; `None`: never.
    pub first_1cm_s: Option<f64>,
    /// When the swing difference first passes [`SWING_BOUND_RAD`] [s]; `None`: never.
    pub first_1deg_s: Option<f64>,
    /// The run's RMS swing (both angles) over its paper twin's: above 1, the richer load swings
    /// more under the same controller (its swing is damped less).
    pub swing_rms_ratio: f64,
}

/// The RMS over the samples of `|σ|` [rad].
fn swing_rms(t: &Trajectory) -> f64 {
    let n = t.samples.len().max(1) as f64;
    (t.samples
        .iter()
        .map(|s| s.state.swing_angles().norm_squared())
        .sum::<f64>()
        / n)
        .sqrt()
}

/// The model error of `paper` (a paper twin's trajectory) against `run`, at the times they
/// share.
pub fn model_error(run: &Trajectory, paper: &Trajectory) -> ModelError {
    let mut e = ModelError::default();
    for (a, b) in crate::record::shared(run, paper) {
        let dp = (a.load_position - b.load_position).norm();
        let ds = (a.state.swing_angles() - b.state.swing_angles()).amax();
        e.load_position_m = e.load_position_m.max(dp);
        e.swing_deg = e.swing_deg.max(ds.to_degrees());
        if dp > POSITION_BOUND_M && e.first_1cm_s.is_none() {
            e.first_1cm_s = Some(a.time);
        }
        if ds > SWING_BOUND_RAD && e.first_1deg_s.is_none() {
            e.first_1deg_s = Some(a.time);
        }
    }
    e.swing_rms_ratio = swing_rms(run) / swing_rms(paper).max(f64::MIN_POSITIVE);
    e
}

/// The paper twin of `sc`: the same scenario with the paper's model of its vehicle (a point
/// load at the centre of mass with all the suspended mass, on an inextensible massless cable at
/// its static length), flown the same way.
pub fn paper_twin(sc: &Scenario) -> Scenario {
    let mut twin = sc.clone();
    twin.params = sc.params.paper_model();
    twin
}

/// A one-line account of what `sc`'s vehicle has beyond the paper's model.
pub fn describe(sc: &Scenario) -> String {
    let p = &sc.params;
    let mut parts = Vec::new();
    if let Some(r) = &p.form.rigid_load {
        parts.push(format!(
            "a rigid {:?} load tied at {:?} m (inertia {:?} kg·m²)",
            p.shapes.load,
            [r.attachment.x, r.attachment.y, r.attachment.z],
            [r.inertia.x, r.inertia.y, r.inertia.z],
        ));
    }
    let c = &p.form.cable;
    if c.mass_per_length > 0.0 {
        let n = sc
            .plant
            .rapier
            .cable_segments
            .unwrap_or(crate::plant::rapier::DEFAULT_CABLE_SEGMENTS);
        parts.push(format!(
            "a cable of {:.4} kg ({:.0} % of the load) in {n} segments",
            c.mass(p.cable_length),
            100.0 * c.mass(p.cable_length) / p.load_mass
        ));
    }
    if let Some(k) = c.stiffness {
        parts.push(format!(
            "an elastic cable, {k} N/m and {} N·s/m (static stretch {:.2} mm)",
            c.damping,
            p.static_stretch() * 1e3
        ));
    }
    parts.join("; ")
}
