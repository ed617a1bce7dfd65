//! `[team]` and `[[vehicles]]`: several vehicles carrying one load (docs/team.md 6), read and
//! checked field by field into [`TeamSettings`].

use std::path::{Path, PathBuf};

use nalgebra::Vector3;
use serde::Deserialize;

use super::error::{Checker, ConfigError};
use crate::drive::{ControllerKind, NamedGains};
use crate::environment::RotorFault;
use crate::model::team::{SharedRigidLoad, TeamParams};
use uosl_controllers::team::CooperativeGains;
use uosl_controllers::Tunable;

/// Most vehicles in one team.
pub const MAX_VEHICLES: usize = 8;
/// Largest initial cable tilt from the vertical [deg]: short of the swing angles' ±90°.
pub const MAX_TILT_DEG: f64 = 75.0;

/// `[team]` as written.
#[derive(Clone, Debug, Default, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub(crate) struct TeamSpec {
    /// Mass of the shared load [kg]; default: the scenario's vehicle file's load.
    pub load_mass: Option<f64>,
    /// Where the load starts [m], NED.
    pub load_position: Option<[f64; 3]>,
    /// `"cooperative"` (default) or `"decentralised"`.
    pub controller: TeamLawSpec,
    /// Gains of the cooperative law by name.
    pub gains: toml::Table,
    /// The load's shape, when it is a rigid body (each vehicle then gives its `attachment`).
    pub load_shape: Option<crate::contact::LoadShape>,
    /// Its principal inertia [kg·m²]; default the solid shape's.
    pub load_inertia: Option<[f64; 3]>,
    /// Its inertia as a multiple of the solid shape's.
    pub load_inertia_factor: Option<f64>,
}

/// Which law drives the team.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub(crate) enum TeamLawSpec {
    /// Lee, Sreenath and Kumar's cooperative geometric law.
    #[default]
    Cooperative,
    /// Each vehicle its own single-vehicle controller.
    Decentralised,
}

/// One `[[vehicles]]` entry as written.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct VehicleEntrySpec {
    /// Its vehicle file (relative to the scenario); default: the scenario's `vehicle`.
    pub vehicle: Option<PathBuf>,
    /// Its hook offset `L` [m], body FRD; default: its vehicle file's.
    pub suspension_point: Option<[f64; 3]>,
    /// Its cable's length [m]; default: its vehicle file's.
    pub cable_length: Option<f64>,
    /// Its cable's angle from the vertical at the start [deg].
    #[serde(default)]
    pub tilt_deg: f64,
    /// Where it stands from the load at the start, clockwise from north [deg].
    #[serde(default)]
    pub bearing_deg: f64,
    /// Its heading at the start [deg].
    #[serde(default)]
    pub yaw_deg: f64,
    /// Its own controller in a decentralised team; default: `[controller] kind`.
    pub controller: Option<ControllerKind>,
    /// A rotor that weakens in flight.
    pub rotor_fault: Option<RotorFaultSpec>,
    /// Where its cable is tied on a rigid load, from the load's centre of mass in its frame
    /// (the NED axes at the start) [m], on its surface.
    pub attachment: Option<[f64; 3]>,
}

/// `rotor_fault` as written.
#[derive(Clone, Copy, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RotorFaultSpec {
    /// The rotor, 1 to 4.
    pub rotor: usize,
    /// When it starts to weaken [s].
    pub start_s: f64,
    /// How long it takes [s].
    #[serde(default)]
    pub ramp_s: f64,
    /// The fraction of its thrust it keeps, in [0, 1].
    pub efficiency: f64,
}

/// What drives a team.
#[derive(Clone, Debug, PartialEq)]
pub enum TeamLaw {
    /// The cooperative geometric law with these gains set by name (the rest default).
    Cooperative(NamedGains),
    /// Each vehicle its own single-vehicle controller, of these kinds (one per vehicle).
    Decentralised(Vec<ControllerKind>),
}

/// A validated team: its vehicles and load, where it starts, what drives it and what fails.
#[derive(Clone, Debug, PartialEq)]
pub struct TeamSettings {
    /// The vehicles and the load (each vehicle's `load_mass` is its share at the hover).
    pub params: TeamParams,
    /// Where the load starts [m], NED.
    pub load_position: Vector3<f64>,
    /// Each cable's direction at the start (unit, hook to load).
    pub directions: Vec<Vector3<f64>>,
    /// Each vehicle's heading at the start [rad].
    pub yaws: Vec<f64>,
    /// What drives the team.
    pub law: TeamLaw,
    /// Each vehicle's weakening rotor.
    pub faults: Vec<Option<RotorFault>>,
    /// The load's shape and rigid body, when it is one (docs/team.md 3.5); `None`: a point.
    pub rigid_load: Option<(crate::contact::LoadShape, SharedRigidLoad)>,
}

impl TeamSettings {
    /// Where each cable is tied on a rigid load, if the load is one.
    pub fn attachments(&self) -> Option<&[Vector3<f64>]> {
        self.rigid_load
            .as_ref()
            .map(|(_, r)| r.attachments.as_slice())
    }
}

/// Reads `[team]` and `[[vehicles]]` of `file` (`default_vehicle` is the scenario's vehicle
/// file, `default_kind` its `[controller] kind`, `load_vehicle` reads a vehicle file).
pub(crate) fn team_settings(
    c: &Checker,
    file: &Path,
    team: &TeamSpec,
    entries: &[VehicleEntrySpec],
    default_vehicle: &crate::model::Params,
    default_kind: Option<ControllerKind>,
    load_vehicle: &dyn Fn(&Path, &str) -> Result<crate::model::Params, ConfigError>,
) -> Result<TeamSettings, ConfigError> {
    if entries.is_empty() || entries.len() > MAX_VEHICLES {
        return Err(c.fail(
            "vehicles",
            format!(
                "a team has 1 to {MAX_VEHICLES} [[vehicles]], got {}",
                entries.len()
            ),
        ));
    }
    let dir = file.parent().unwrap_or(Path::new("."));
    let load_mass = match team.load_mass {
        Some(m) => {
            let (lo, hi) = super::vehicle::LOAD_MASS_RANGE;
            c.within(
                "team.load_mass",
                c.positive("team.load_mass", m)?,
                lo,
                hi,
                "kg",
            )?
        }
        None => default_vehicle.load_mass,
    };
    let load_position = Vector3::from(team.load_position.unwrap_or([0.0, 0.0, -10.0]));
    c.bounded_all("team.load_position", &load_position.into(), 1e5, "m")?;
    let mut vehicles = Vec::with_capacity(entries.len());
    let mut directions = Vec::with_capacity(entries.len());
    let mut yaws = Vec::with_capacity(entries.len());
    let mut kinds = Vec::with_capacity(entries.len());
    let mut faults = Vec::with_capacity(entries.len());
    for (i, e) in entries.iter().enumerate() {
        let f = |name: &str| format!("vehicles[{i}].{name}");
        let mut p = match &e.vehicle {
            Some(v) => load_vehicle(&dir.join(v), &f("vehicle"))?,
            None => default_vehicle.clone(),
        };
        if !p.form.is_paper() {
            return Err(c.fail(
                f("vehicle"),
                "a team carries a point load on massless cables: this vehicle file's [load.rigid_body] or [load.cable] has no team model yet (docs/team.md 8)",
            ));
        }
        if let Some(l) = e.suspension_point {
            c.bounded_all(&f("suspension_point"), &l, 10.0, "m")?;
            p.suspension_point = Vector3::from(l);
        }
        if let Some(l) = e.cable_length {
            let (lo, hi) = super::vehicle::CABLE_RANGE;
            p.cable_length = c.within(
                &f("cable_length"),
                c.positive(&f("cable_length"), l)?,
                lo,
                hi,
                "m",
            )?;
        }
        let tilt = c
            .within(&f("tilt_deg"), e.tilt_deg, 0.0, MAX_TILT_DEG, "deg")?
            .to_radians();
        let bearing = c
            .within(&f("bearing_deg"), e.bearing_deg, -360.0, 360.0, "deg")?
            .to_radians();
        let yaw = c
            .within(&f("yaw_deg"), e.yaw_deg, -360.0, 360.0, "deg")?
            .to_radians();
        // Hook to load: from where the vehicle stands (its bearing from the load) inwards.
        directions.push(Vector3::new(
            -tilt.sin() * bearing.cos(),
            -tilt.sin() * bearing.sin(),
            tilt.cos(),
        ));
        yaws.push(yaw);
        kinds.push(match (e.controller, default_kind) {
            (Some(k), _) | (None, Some(k)) => k,
            (None, None) => ControllerKind::from_name("proposed").expect("built in"),
        });
        faults.push(
            e.rotor_fault
                .map(|r| {
                    if !(1..=4).contains(&r.rotor) {
                        return Err(c.fail(
                            f("rotor_fault.rotor"),
                            format!("{} is not a rotor: 1 to 4", r.rotor),
                        ));
                    }
                    c.within(&f("rotor_fault.start_s"), r.start_s, 0.0, 1e6, "s")?;
                    c.within(&f("rotor_fault.ramp_s"), r.ramp_s, 0.0, 1e6, "s")?;
                    c.within(&f("rotor_fault.efficiency"), r.efficiency, 0.0, 1.0, "")?;
                    Ok(RotorFault {
                        rotor: r.rotor - 1,
                        start_s: r.start_s,
                        ramp_s: r.ramp_s,
                        efficiency: r.efficiency,
                    })
                })
                .transpose()?,
        );
        vehicles.push(p);
    }
    let rigid_load = match team.load_shape {
        None => {
            if let Some(i) = entries.iter().position(|e| e.attachment.is_some()) {
                return Err(c.fail(
                    format!("vehicles[{i}].attachment"),
                    "an attachment is where a cable is tied on a rigid load: give the load's shape in [team] load_shape",
                ));
            }
            if team.load_inertia.is_some() || team.load_inertia_factor.is_some() {
                return Err(c.fail(
                    "team.load_inertia",
                    "a point load has no inertia: give [team] load_shape",
                ));
            }
            None
        }
        Some(shape) => {
            for (name, v) in shape.sizes() {
                let field = format!("team.load_shape.{name}");
                c.positive(&field, v)?;
                c.within(&field, v, 0.0, 100.0, "m")?;
            }
            let inertia = match (team.load_inertia, team.load_inertia_factor) {
                (Some(_), Some(_)) => {
                    return Err(c.fail(
                        "team.load_inertia",
                        "give load_inertia or load_inertia_factor, not both",
                    ))
                }
                (Some(i), None) => {
                    for (k, x) in i.iter().enumerate() {
                        let f = format!("team.load_inertia[{k}]");
                        c.within(&f, c.positive(&f, *x)?, 1e-12, 1e6, "kg·m²")?;
                    }
                    Vector3::from(i)
                }
                (None, factor) => {
                    let k = factor.unwrap_or(1.0);
                    c.within(
                        "team.load_inertia_factor",
                        c.positive("team.load_inertia_factor", k)?,
                        1e-3,
                        1e3,
                        "",
                    )?;
                    shape.solid_inertia(load_mass) * k
                }
            };
            let mut attachments = Vec::with_capacity(entries.len());
            for (i, e) in entries.iter().enumerate() {
                let field = format!("vehicles[{i}].attachment");
                let a = e.attachment.ok_or_else(|| {
                    c.fail(&field, "a rigid load needs each cable's attachment, a point on its surface [m], load frame")
                })?;
                c.bounded_all(&field, &a, 100.0, "m")?;
                let a = Vector3::from(a);
                let off = shape.surface_distance(&a);
                if off.abs() > super::form::ATTACHMENT_TOLERANCE_M {
                    return Err(c.fail(
                        &field,
                        format!(
                            "{:?} is {:.4} m {} the load's surface: a cable is tied on it (within {} mm)",
                            [a.x, a.y, a.z],
                            off.abs(),
                            if off > 0.0 { "outside" } else { "inside" },
                            super::form::ATTACHMENT_TOLERANCE_M * 1e3
                        ),
                    ));
                }
                attachments.push(a);
            }
            Some((
                shape,
                SharedRigidLoad {
                    inertia,
                    attachments,
                },
            ))
        }
    };
    let attachments: Option<Vec<Vector3<f64>>> =
        rigid_load.as_ref().map(|(_, r)| r.attachments.clone());
    let mut params = TeamParams {
        gravity: default_vehicle.gravity,
        vehicles,
        load_mass,
    };
    if params.vehicles.iter().any(|v| v.gravity != params.gravity) {
        return Err(c.fail("vehicles", "every vehicle file must have the same gravity"));
    }
    let (tensions, residual) = crate::model::team::hover_tensions(&params, &directions, attachments.as_deref())
        .ok_or_else(|| c.fail("vehicles", "the cables' directions (tilt_deg, bearing_deg) hold the load only if a cable pushes: no hover"))?;
    if residual > crate::model::team::HOVER_RESIDUAL * params.total_mass() * params.gravity {
        return Err(c.fail(
            "vehicles",
            format!(
                "the cables' directions (tilt_deg, bearing_deg{}) cannot hold the load still: their pulls leave {residual:.3e} N unbalanced (e.g. two cables must lean towards each other, three around the load{})",
                if attachments.is_some() { ", attachment" } else { "" },
                if attachments.is_some() { ", and their pulls' moments about the load's centre must cancel" } else { "" },
            ),
        ));
    }
    // Each vehicle models its share: its cable's vertical pull at the hover (the whole load,
    // exactly, for a team of one).
    let whole = params.load_mass;
    let alone = params.vehicles.len() == 1;
    for ((v, t), n) in params.vehicles.iter_mut().zip(&tensions).zip(&directions) {
        v.load_mass = if alone {
            whole
        } else {
            (t * n.z / params.gravity).max(1e-6)
        };
    }
    let law = match team.controller {
        TeamLawSpec::Cooperative => {
            let mut gains: NamedGains = Vec::new();
            let mut probe = CooperativeGains::default();
            for (name, v) in &team.gains {
                let field = format!("team.gains.{name}");
                let value = super::scenario::gain_value(c, &field, v)?;
                probe
                    .set_gain(name, &value)
                    .map_err(|e| c.fail(&field, e.to_string()))?;
                gains.push((name.clone(), value));
            }
            TeamLaw::Cooperative(gains)
        }
        TeamLawSpec::Decentralised => {
            if !team.gains.is_empty() {
                return Err(c.fail(
                    "team.gains",
                    "a decentralised team's vehicles take their gains from [controller.gains]",
                ));
            }
            TeamLaw::Decentralised(kinds)
        }
    };
    if matches!(law, TeamLaw::Cooperative(_)) {
        if let Some(i) = entries.iter().position(|e| e.controller.is_some()) {
            return Err(c.fail(
                format!("vehicles[{i}].controller"),
                "a vehicle's own controller is for a decentralised team ([team] controller = \"decentralised\")",
            ));
        }
    }
    Ok(TeamSettings {
        params,
        load_position,
        directions,
        yaws,
        law,
        faults,
        rigid_load,
    })
}
