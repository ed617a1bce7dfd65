//! Vehicle files (`assets/vehicles/*.toml`): the physical parameters of UAV and load.

use std::path::Path;

use nalgebra::Vector3;
use serde::Deserialize;

use super::error::{read_toml, Checker, ConfigError};
use super::form::{CableSpec, FormSpec, RigidBodySpec};
use crate::contact::{LandingGear, LoadShape, VehicleShapes};
use crate::model::{Aero, Params};

/// Plausible UAV mass [kg].
pub(crate) const MASS_RANGE: (f64, f64) = (1e-3, 1e4);
/// Plausible load mass [kg].
pub(crate) const LOAD_MASS_RANGE: (f64, f64) = (1e-6, 1e4);
/// Plausible cable length [m].
pub(crate) const CABLE_RANGE: (f64, f64) = (1e-3, 1e3);

/// Reads and validates a vehicle file (`assets/vehicles/*.toml`) into model parameters.
pub fn load_vehicle(file: &Path) -> Result<Params, ConfigError> {
    load_vehicle_parts(file).map(|(params, _)| params)
}

/// A vehicle file's parameters, and its `[load.rigid_body]` and `[load.cable]` as written, for
/// a scenario whose overrides change them (`Params::form` is already the file's own).
pub(crate) fn load_vehicle_parts(file: &Path) -> Result<(Params, FormSpec<'_>), ConfigError> {
    let v: VehicleFile = read_toml(file)?;
    let mut params = v.to_params(file)?;
    let form = FormSpec::of_vehicle(file, v.load.rigid_body, v.load.cable);
    *params.form = form.model_form(
        &params.shapes.load,
        params.load_mass,
        params.cable_length,
        params.gravity,
    )?;
    Ok((params, form))
}

/// A vehicle file as written.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct VehicleFile {
    /// A name for the reader (required by the format; the program does not use it).
    #[serde(rename = "name")]
    _name: String,
    /// Gravity `g` [m/s²] (NED: acts along +z).
    #[serde(default = "default_gravity")]
    pub gravity: f64,
    /// The UAV.
    pub uav: UavSpec,
    /// The slung load and its cable.
    pub load: LoadSpec,
    /// Aerodynamics for drag and downwash.
    #[serde(default)]
    pub aero: Aero,
}

fn default_gravity() -> f64 {
    9.81
}

/// UAV parameters.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct UavSpec {
    /// `m_q` [kg].
    pub mass: f64,
    /// Principal inertia `[I_xx, I_yy, I_zz]` [kg·m²], body FRD.
    pub inertia: [f64; 3],
    /// `l_r` [m], CoM to rotor axis.
    pub arm_length: f64,
    /// `c_q` [m], rotor torque/thrust ratio.
    pub torque_ratio: f64,
    /// Per-rotor thrust limit [N].
    pub max_rotor_thrust: f64,
    /// What the UAV stands on (docs/contact.md 1).
    #[serde(default)]
    pub landing_gear: LandingGear,
}

/// Load and cable parameters.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct LoadSpec {
    /// `m_p` [kg].
    pub mass: f64,
    /// `l` [m].
    pub cable_length: f64,
    /// Hook offset `L` [m] from the UAV CoM, body FRD.
    pub suspension_point: [f64; 3],
    /// Isotropic inertia of the load body in the rapier plant [kg·m²] (point mass: tiny).
    #[serde(default = "default_load_inertia")]
    pub inertia: f64,
    /// Collision shape (docs/contact.md 1), and the rigid load's shape.
    #[serde(default)]
    pub shape: LoadShape,
    /// The load as a rigid body (docs/model_form.md 1); absent: the paper's point mass.
    pub rigid_body: Option<RigidBodySpec>,
    /// The cable's mass and stretch (docs/model_form.md 2); absent: the paper's cable.
    pub cable: Option<CableSpec>,
}

fn default_load_inertia() -> f64 {
    1e-9
}

impl VehicleFile {
    /// `[load.shape]` and `[uav.landing_gear]`, checked: every length positive and at most
    /// 100 m, the gear's radius within its height.
    fn shapes(&self, c: &Checker) -> Result<VehicleShapes, ConfigError> {
        for (name, v) in self.load.shape.sizes() {
            let field = format!("load.shape.{name}");
            c.positive(&field, v)?;
            c.within(&field, v, 0.0, 100.0, "m")?;
        }
        let g = &self.uav.landing_gear;
        for (name, v) in g.sizes() {
            let field = format!("uav.landing_gear.{name}");
            c.positive(&field, v)?;
            c.within(&field, v, 0.0, 100.0, "m")?;
        }
        if g.radius > g.height {
            return Err(c.fail(
                "uav.landing_gear.radius",
                format!(
                    "{} m is more than the gear's height {} m below the CoM",
                    g.radius, g.height
                ),
            ));
        }
        Ok(VehicleShapes {
            load: self.load.shape,
            gear: *g,
        })
    }

    /// Validates and converts to model parameters.
    fn to_params(&self, file: &Path) -> Result<Params, ConfigError> {
        let c = Checker { file };
        c.finite("gravity", self.gravity)?;
        if self.gravity < 0.0 {
            return Err(c.fail(
                "gravity",
                format!(
                    "must be >= 0 (it acts along +z, down), got {}",
                    self.gravity
                ),
            ));
        }
        c.positive("uav.mass", self.uav.mass)?;
        for (i, x) in self.uav.inertia.iter().enumerate() {
            c.positive(&format!("uav.inertia[{i}]"), *x)?;
        }
        let [a, b, cc] = self.uav.inertia;
        if a + b < cc || a + cc < b || b + cc < a {
            return Err(c.fail(
                "uav.inertia",
                format!(
                    "{:?} violates the triangle inequality of principal moments",
                    self.uav.inertia
                ),
            ));
        }
        c.positive("uav.arm_length", self.uav.arm_length)?;
        c.positive("uav.torque_ratio", self.uav.torque_ratio)?;
        c.positive("uav.max_rotor_thrust", self.uav.max_rotor_thrust)?;
        c.positive("load.mass", self.load.mass)?;
        c.positive("load.cable_length", self.load.cable_length)?;
        c.positive("load.inertia", self.load.inertia)?;
        // Plausible physical ranges: wide enough for any vehicle a user may model, narrow enough
        // that the dynamics stay in double precision (a 1e-300 kg load or a 1e30 N rotor would
        // leave the solvers with nothing but round-off).
        c.within("gravity", self.gravity, 0.0, 1e3, "m/s²")?;
        c.within("uav.mass", self.uav.mass, MASS_RANGE.0, MASS_RANGE.1, "kg")?;
        for (i, x) in self.uav.inertia.iter().enumerate() {
            c.within(&format!("uav.inertia[{i}]"), *x, 1e-9, 1e4, "kg·m²")?;
        }
        c.within("uav.arm_length", self.uav.arm_length, 1e-3, 1e2, "m")?;
        c.within("uav.torque_ratio", self.uav.torque_ratio, 1e-6, 10.0, "m")?;
        c.within(
            "uav.max_rotor_thrust",
            self.uav.max_rotor_thrust,
            1e-6,
            1e6,
            "N",
        )?;
        c.within(
            "load.mass",
            self.load.mass,
            LOAD_MASS_RANGE.0,
            LOAD_MASS_RANGE.1,
            "kg",
        )?;
        c.within(
            "load.cable_length",
            self.load.cable_length,
            CABLE_RANGE.0,
            CABLE_RANGE.1,
            "m",
        )?;
        c.within("load.inertia", self.load.inertia, 1e-15, 1e3, "kg·m²")?;
        c.finite_all("load.suspension_point", &self.load.suspension_point)?;
        let l = Vector3::from(self.load.suspension_point);
        if l.norm() >= self.load.cable_length * 10.0 + 10.0 {
            return Err(c.fail(
                "load.suspension_point",
                format!("|L| = {} m is implausibly large", l.norm()),
            ));
        }
        let shapes = self.shapes(&c)?;
        Ok(Params {
            shapes,
            form: Default::default(),
            gravity: self.gravity,
            uav_mass: self.uav.mass,
            uav_inertia: Vector3::from(self.uav.inertia),
            arm_length: self.uav.arm_length,
            torque_ratio: self.uav.torque_ratio,
            max_rotor_thrust: self.uav.max_rotor_thrust,
            load_mass: self.load.mass,
            load_inertia: self.load.inertia,
            cable_length: self.load.cable_length,
            suspension_point: l,
            aero: {
                let a = &self.aero;
                c.positive("aero.rotor_radius", a.rotor_radius)?;
                c.positive("aero.air_density", a.air_density)?;
                c.within("aero.rotor_radius", a.rotor_radius, 1e-3, 1e2, "m")?;
                c.within("aero.air_density", a.air_density, 1e-3, 1e2, "kg/m³")?;
                c.within("aero.load_cd_area", a.load_cd_area, -1e3, 1e3, "m²")?;
                c.finite("aero.load_cd_area", a.load_cd_area)?;
                if a.load_cd_area < 0.0 {
                    return Err(c.fail("aero.load_cd_area", "must be >= 0"));
                }
                for (i, k) in a.uav_linear_drag.iter().enumerate() {
                    c.within(
                        &format!("aero.uav_linear_drag[{i}]"),
                        *k,
                        -1e4,
                        1e4,
                        "N·s/m",
                    )?;
                    if *k < 0.0 {
                        return Err(c.fail(format!("aero.uav_linear_drag[{i}]"), "must be >= 0"));
                    }
                }
                *a
            },
        })
    }
}
