//! The recorded signals, once: each has its `trajectory.csv` column name and its `.rrd`
//! time-series path, so the CSV and the recording never disagree. SI units, radians.

use super::Sample;

/// One recorded signal.
pub struct Column {
    /// Column name in `trajectory.csv` (docs/model.md names).
    pub csv: &'static str,
    /// Entity path of its time series in the `.rrd`, under the run's root.
    pub rrd: &'static str,
    /// Its value in a sample (`None`: not defined, e.g. a controller internal in open loop).
    pub value: fn(&Sample) -> Option<f64>,
    /// Defined only in closed loop (a controller internal or the reference): left out of an
    /// open-loop run's files.
    pub closed_loop: bool,
}

macro_rules! col {
    ($csv:expr, $rrd:expr, |$s:ident| $e:expr) => {
        Column {
            csv: $csv,
            rrd: $rrd,
            value: |$s: &Sample| $e,
            closed_loop: false,
        }
    };
    (closed_loop $csv:expr, $rrd:expr, |$s:ident| $e:expr) => {
        Column {
            csv: $csv,
            rrd: $rrd,
            value: |$s: &Sample| $e,
            closed_loop: true,
        }
    };
}

/// Every column, in `trajectory.csv` order after `t`. The first 19 are the CLI contract.
pub const COLUMNS: &[Column] = &[
    col!("x_q", "plots/position/x_q", |s| Some(s.state.q[0])),
    col!("y_q", "plots/position/y_q", |s| Some(s.state.q[1])),
    col!("z_q", "plots/position/z_q", |s| Some(s.state.q[2])),
    col!("phi", "plots/attitude/phi", |s| Some(s.state.q[3])),
    col!("theta", "plots/attitude/theta", |s| Some(s.state.q[4])),
    col!("psi", "plots/attitude/psi", |s| Some(s.state.q[5])),
    col!("alpha", "plots/swing/alpha", |s| Some(s.state.q[6])),
    col!("beta", "plots/swing/beta", |s| Some(s.state.q[7])),
    col!("x_q_dot", "plots/velocity/x_q_dot", |s| Some(
        s.state.qdot[0]
    )),
    col!("y_q_dot", "plots/velocity/y_q_dot", |s| Some(
        s.state.qdot[1]
    )),
    col!("z_q_dot", "plots/velocity/z_q_dot", |s| Some(
        s.state.qdot[2]
    )),
    col!("phi_dot", "plots/attitude_rates/phi_dot", |s| Some(
        s.state.qdot[3]
    )),
    col!("theta_dot", "plots/attitude_rates/theta_dot", |s| Some(
        s.state.qdot[4]
    )),
    col!("psi_dot", "plots/attitude_rates/psi_dot", |s| Some(
        s.state.qdot[5]
    )),
    col!("alpha_dot", "plots/swing_rates/alpha_dot", |s| Some(
        s.state.qdot[6]
    )),
    col!("beta_dot", "plots/swing_rates/beta_dot", |s| Some(
        s.state.qdot[7]
    )),
    col!("xp_x", "plots/load_position/xp_x", |s| Some(
        s.load_position.x
    )),
    col!("xp_y", "plots/load_position/xp_y", |s| Some(
        s.load_position.y
    )),
    col!("xp_z", "plots/load_position/xp_z", |s| Some(
        s.load_position.z
    )),
    // Further columns.
    col!("xp_x_dot", "plots/load_velocity/x", |s| Some(
        s.load_velocity.x
    )),
    col!("xp_y_dot", "plots/load_velocity/y", |s| Some(
        s.load_velocity.y
    )),
    col!("xp_z_dot", "plots/load_velocity/z", |s| Some(
        s.load_velocity.z
    )),
    col!(closed_loop "xp_x_dot_d", "plots/load_velocity/x_d", |s| s
        .reference
        .map(|r| r.load_velocity.x)),
    col!(closed_loop "xp_y_dot_d", "plots/load_velocity/y_d", |s| s
        .reference
        .map(|r| r.load_velocity.y)),
    col!(closed_loop "xp_z_dot_d", "plots/load_velocity/z_d", |s| s
        .reference
        .map(|r| r.load_velocity.z)),
    col!("tension_x", "plots/tension/true_x", |s| Some(
        s.cable_force.x
    )),
    col!("tension_y", "plots/tension/true_y", |s| Some(
        s.cable_force.y
    )),
    col!("tension_z", "plots/tension/true_z", |s| Some(
        s.cable_force.z
    )),
    col!("tension", "plots/tension/true", |s| Some(s.tension())),
    col!("energy_kinetic", "plots/energy/kinetic", |s| Some(
        s.energy.kinetic
    )),
    col!("energy_potential", "plots/energy/potential", |s| Some(
        s.energy.potential
    )),
    col!("energy_total", "plots/energy/total", |s| Some(
        s.energy.total()
    )),
    col!("input_work", "plots/energy/input_work", |s| Some(
        s.input_work
    )),
    col!("f1", "plots/rotors/f1", |s| Some(s.rotor_thrusts[0])),
    col!("f2", "plots/rotors/f2", |s| Some(s.rotor_thrusts[1])),
    col!("f3", "plots/rotors/f3", |s| Some(s.rotor_thrusts[2])),
    col!("f4", "plots/rotors/f4", |s| Some(s.rotor_thrusts[3])),
    col!("wind_x", "plots/wind/x", |s| Some(s.air.wind.x)),
    col!("wind_y", "plots/wind/y", |s| Some(s.air.wind.y)),
    col!("wind_z", "plots/wind/z", |s| Some(s.air.wind.z)),
    col!("wake_x", "plots/wake/x", |s| Some(s.air.wake.x)),
    col!("wake_y", "plots/wake/y", |s| Some(s.air.wake.y)),
    col!("wake_z", "plots/wake/z", |s| Some(s.air.wake.z)),
    col!("dist_load_x", "plots/disturbance/load_x", |s| Some(
        s.external.load_force.x
    )),
    col!("dist_load_y", "plots/disturbance/load_y", |s| Some(
        s.external.load_force.y
    )),
    col!("dist_load_z", "plots/disturbance/load_z", |s| Some(
        s.external.load_force.z
    )),
    col!("dist_uav_x", "plots/disturbance/uav_x", |s| Some(
        s.external.uav_force.x
    )),
    col!("dist_uav_y", "plots/disturbance/uav_y", |s| Some(
        s.external.uav_force.y
    )),
    col!("dist_uav_z", "plots/disturbance/uav_z", |s| Some(
        s.external.uav_force.z
    )),
    // Controller internals (closed loop).
    col!(closed_loop "phi_d", "plots/attitude/phi_d", |s| s
        .command
        .map(|c| c.attitude_desired.x)),
    col!(closed_loop "theta_d", "plots/attitude/theta_d", |s| s
        .command
        .map(|c| c.attitude_desired.y)),
    col!(closed_loop "psi_d", "plots/attitude/psi_d", |s| s
        .command
        .map(|c| c.attitude_desired.z)),
    col!(closed_loop "alpha_d", "plots/swing/alpha_d", |s| s
        .command
        .map(|c| c.swing_desired.x)),
    col!(closed_loop "beta_d", "plots/swing/beta_d", |s| s
        .command
        .map(|c| c.swing_desired.y)),
    col!(closed_loop "alpha_ddot_cmd", "plots/swing_accel/alpha_cmd", |s| s
        .command
        .map(|c| c.swing_accel_cmd.x)),
    col!(closed_loop "beta_ddot_cmd", "plots/swing_accel/beta_cmd", |s| s
        .command
        .map(|c| c.swing_accel_cmd.y)),
    col!(closed_loop "alpha_ddot_v", "plots/swing_accel/alpha_v", |s| s
        .command
        .map(|c| c.swing_accel_virtual.x)),
    col!(closed_loop "beta_ddot_v", "plots/swing_accel/beta_v", |s| s
        .command
        .map(|c| c.swing_accel_virtual.y)),
    col!(closed_loop "hook_accel_x_d", "plots/hook_accel/x_d", |s| s
        .command
        .map(|c| c.hook_accel_desired.x)),
    col!(closed_loop "hook_accel_y_d", "plots/hook_accel/y_d", |s| s
        .command
        .map(|c| c.hook_accel_desired.y)),
    col!(closed_loop "hook_accel_z_d", "plots/hook_accel/z_d", |s| s
        .command
        .map(|c| c.hook_accel_desired.z)),
    col!(closed_loop "phi_ddot_tr", "plots/attitude_accel/phi_tr", |s| s
        .command
        .map(|c| c.attitude_accel_tr.x)),
    col!(closed_loop "theta_ddot_tr", "plots/attitude_accel/theta_tr", |s| s
        .command
        .map(|c| c.attitude_accel_tr.y)),
    col!(closed_loop "psi_ddot_tr", "plots/attitude_accel/psi_tr", |s| s
        .command
        .map(|c| c.attitude_accel_tr.z)),
    col!(closed_loop "collective", "plots/thrust/collective", |s| s
        .command
        .map(|c| c.collective)),
    col!(closed_loop "thrust_x", "plots/thrust/x", |s| s
        .command
        .map(|c| c.thrust_vector.x)),
    col!(closed_loop "thrust_y", "plots/thrust/y", |s| s
        .command
        .map(|c| c.thrust_vector.y)),
    col!(closed_loop "thrust_z", "plots/thrust/z", |s| s
        .command
        .map(|c| c.thrust_vector.z)),
    col!(closed_loop "tau_x", "plots/torque/tau_x", |s| s
        .command
        .map(|c| c.body_torque.x)),
    col!(closed_loop "tau_y", "plots/torque/tau_y", |s| s
        .command
        .map(|c| c.body_torque.y)),
    col!(closed_loop "tau_z", "plots/torque/tau_z", |s| s
        .command
        .map(|c| c.body_torque.z)),
    col!(closed_loop "tau_ft_x", "plots/torque/cable_x", |s| s
        .command
        .map(|c| c.cable_torque.x)),
    col!(closed_loop "tau_ft_y", "plots/torque/cable_y", |s| s
        .command
        .map(|c| c.cable_torque.y)),
    col!(closed_loop "tau_ft_z", "plots/torque/cable_z", |s| s
        .command
        .map(|c| c.cable_torque.z)),
    col!(closed_loop "tension_d_x", "plots/tension/desired_x", |s| s
        .command
        .map(|c| c.tension_desired.x)),
    col!(closed_loop "tension_d_y", "plots/tension/desired_y", |s| s
        .command
        .map(|c| c.tension_desired.y)),
    col!(closed_loop "tension_d_z", "plots/tension/desired_z", |s| s
        .command
        .map(|c| c.tension_desired.z)),
    col!(closed_loop "tension_est_x", "plots/tension/estimate_x", |s| s
        .command
        .and_then(|c| c.tension_estimate)
        .map(|f| f.x)),
    col!(closed_loop "tension_est_y", "plots/tension/estimate_y", |s| s
        .command
        .and_then(|c| c.tension_estimate)
        .map(|f| f.y)),
    col!(closed_loop "tension_est_z", "plots/tension/estimate_z", |s| s
        .command
        .and_then(|c| c.tension_estimate)
        .map(|f| f.z)),
    col!(closed_loop "tension_est", "plots/tension/estimate", |s| s
        .command
        .and_then(|c| c.tension_scalar(&s.state.swing_angles()))),
    col!(closed_loop "saturated", "plots/guards/saturated", |s| s
        .command
        .map(|c| f64::from(u8::from(c.saturated)))),
];

/// Columns of a run whose reference is a load position (after [`COLUMNS`]): the desired load
/// position and the distance to it.
pub const POSITION_REFERENCE: &[Column] = &[
    col!(closed_loop "xp_x_d", "plots/load_position/xp_x_d", |s| s
        .reference
        .and_then(|r| r.load_position)
        .map(|p| p.x)),
    col!(closed_loop "xp_y_d", "plots/load_position/xp_y_d", |s| s
        .reference
        .and_then(|r| r.load_position)
        .map(|p| p.y)),
    col!(closed_loop "xp_z_d", "plots/load_position/xp_z_d", |s| s
        .reference
        .and_then(|r| r.load_position)
        .map(|p| p.z)),
    col!("load_pos_err", "plots/load_position/error", |s| s
        .load_position_error()),
];

/// Columns of a run whose cable can go slack (the hybrid analytic plant, rapier's rope).
pub const SLACK_CABLE: &[Column] = &[
    col!("cable_taut", "plots/cable/taut", |s| s
        .cable
        .map(|c| f64::from(u8::from(c.taut)))),
    col!("cable_distance", "plots/cable/distance", |s| s
        .cable
        .map(|c| c.distance)),
];

/// Columns of a run with rotor downwash: the wake at the load split into its mean and its
/// turbulent part (`wake_*` is their sum), NED [m/s].
pub const DOWNWASH: &[Column] = &[
    col!("wake_mean_x", "plots/wake/mean_x", |s| Some(
        s.air.wake_mean.x
    )),
    col!("wake_mean_y", "plots/wake/mean_y", |s| Some(
        s.air.wake_mean.y
    )),
    col!("wake_mean_z", "plots/wake/mean_z", |s| Some(
        s.air.wake_mean.z
    )),
    col!("wake_turb_x", "plots/wake/turbulence_x", |s| Some(
        s.air.wake_turbulence.x
    )),
    col!("wake_turb_y", "plots/wake/turbulence_y", |s| Some(
        s.air.wake_turbulence.y
    )),
    col!("wake_turb_z", "plots/wake/turbulence_z", |s| Some(
        s.air.wake_turbulence.z
    )),
];

/// Columns of a run with contact (docs/contact.md 6): the load's contact state (0 airborne,
/// 1 resting, 2 sliding), the surfaces' normal force on it [N] (mean over the last step) and
/// how deep its shape is in the surface [m].
pub const CONTACT: &[Column] = &[
    col!("load_contact", "plots/contact/state", |s| s
        .contact
        .map(|c| f64::from(c.state.code()))),
    col!("ground_normal_force", "plots/contact/normal_force", |s| s
        .contact
        .map(|c| c.normal_force)),
    col!("load_penetration", "plots/contact/penetration", |s| s
        .contact
        .map(|c| c.penetration)),
];

/// Columns of a run with a rigid load (docs/model_form.md 6): its attitude, ZYX Euler angles of
/// its frame [rad], and its angular velocity in its own frame [rad/s].
pub const RIGID_LOAD: &[Column] = &[
    col!("load_phi", "plots/load_attitude/phi", |s| s
        .form
        .and_then(|f| f.load_attitude.map(|a| a.x))),
    col!("load_theta", "plots/load_attitude/theta", |s| s
        .form
        .and_then(|f| f.load_attitude.map(|a| a.y))),
    col!("load_psi", "plots/load_attitude/psi", |s| s
        .form
        .and_then(|f| f.load_attitude.map(|a| a.z))),
    col!("load_omega_x", "plots/load_rates/omega_x", |s| s
        .form
        .and_then(|f| f.load_body_rate.map(|w| w.x))),
    col!("load_omega_y", "plots/load_rates/omega_y", |s| s
        .form
        .and_then(|f| f.load_body_rate.map(|w| w.y))),
    col!("load_omega_z", "plots/load_rates/omega_z", |s| s
        .form
        .and_then(|f| f.load_body_rate.map(|w| w.z))),
];

/// The column of a run whose cable has mass or stretch: its stretch [m] (path length through
/// its nodes less its rest length; negative while slack).
pub const CABLE_STRETCH: &[Column] = &[col!("cable_stretch", "plots/cable/stretch", |s| s
    .form
    .map(|f| f.cable_stretch))];

/// One segment's three position columns, `segment{i}_x/y/z` [m], NED. Drawn in the `.rrd`'s 3D
/// scene, not as time series (their `rrd` path is empty).
macro_rules! segment_columns {
    ($($i:literal)*) => {
        &[$(
            col!(concat!("segment", $i, "_x"), "", |s| s.form.and_then(|f| f.segment($i)).map(|x| x.x)),
            col!(concat!("segment", $i, "_y"), "", |s| s.form.and_then(|f| f.segment($i)).map(|x| x.y)),
            col!(concat!("segment", $i, "_z"), "", |s| s.form.and_then(|f| f.segment($i)).map(|x| x.z)),
        )*]
    };
}

/// The segments' positions, three columns each, for as many as a cable has (its first
/// `3 N`; `crate::plant::rapier::MAX_CABLE_SEGMENTS` of them).
pub const SEGMENTS: &[Column] = segment_columns!(
    0 1 2 3 4 5 6 7 8 9 10 11 12 13 14 15 16 17 18 19 20 21 22 23 24 25 26 27 28 29 30 31
);

/// What a run records, for choosing its columns.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct RunKind {
    /// A controller flies it (else an open-loop schedule: no controller internals, no reference).
    pub closed_loop: bool,
    /// Its reference is a load position.
    pub position_reference: bool,
    /// Its cable can go slack.
    pub slack_cable: bool,
    /// The rotor wake reaches its load.
    pub downwash: bool,
    /// Its load can touch a surface.
    pub contact: bool,
    /// Its load is a rigid body (docs/model_form.md 1).
    pub rigid_load: bool,
    /// Its cable has mass or stretch (docs/model_form.md 2).
    pub cable_stretch: bool,
    /// Its cable's segments (0: none).
    pub segments: usize,
}

/// The columns of a run: those of [`COLUMNS`] that apply (an open-loop run has no controller
/// internals or reference, so those are left out rather than written empty), then
/// [`POSITION_REFERENCE`] when the reference is a load position, then [`SLACK_CABLE`] when the
/// cable can go slack, then [`DOWNWASH`] with downwash, then [`CONTACT`] with contact, then the
/// model form's ([`RIGID_LOAD`], [`CABLE_STRETCH`], [`SEGMENTS`]) in a run that has them.
pub fn for_run(kind: RunKind) -> Vec<&'static Column> {
    let pick = |on: bool, cols: &'static [Column]| if on { cols } else { &[] };
    COLUMNS
        .iter()
        .filter(|c| kind.closed_loop || !c.closed_loop)
        .chain(pick(kind.position_reference, POSITION_REFERENCE).iter())
        .chain(pick(kind.slack_cable, SLACK_CABLE).iter())
        .chain(pick(kind.downwash, DOWNWASH).iter())
        .chain(pick(kind.contact, CONTACT).iter())
        .chain(pick(kind.rigid_load, RIGID_LOAD).iter())
        .chain(pick(kind.cable_stretch, CABLE_STRETCH).iter())
        .chain(SEGMENTS[..3 * kind.segments.min(SEGMENTS.len() / 3)].iter())
        .collect()
}
