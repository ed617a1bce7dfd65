//! Physical parameters of the vehicle and load (docs/parameters.md). The values live in the
//! vehicle files (`assets/vehicles/`), read by `crate::config`.

use nalgebra::Vector3;
use uosl_controllers::{Mixer, VehicleModel};

use super::form::ModelForm;
use crate::contact::VehicleShapes;

/// Everything the model and the plants need to know about the vehicle and its load.
#[derive(Clone, Debug, PartialEq)]
pub struct Params {
    /// Gravity `g` [m/s²], acting along +z (NED, down).
    pub gravity: f64,
    /// UAV mass `m_q` [kg].
    pub uav_mass: f64,
    /// UAV principal inertia `diag(I_xx, I_yy, I_zz)` [kg·m²] in the body frame FRD.
    pub uav_inertia: Vector3<f64>,
    /// Rotor arm `l_r` [m]: CoM to each rotor axis.
    pub arm_length: f64,
    /// Rotor torque/thrust ratio `c_q` [m].
    pub torque_ratio: f64,
    /// Upper limit of each rotor's thrust [N] (used by actuators and controllers, not the plant).
    pub max_rotor_thrust: f64,
    /// Load mass `m_p` [kg].
    pub load_mass: f64,
    /// Isotropic inertia of the load body in the rapier plant [kg·m²] (a point mass: tiny).
    pub load_inertia: f64,
    /// Cable length `l` [m].
    pub cable_length: f64,
    /// Hook offset `L` [m] from the UAV CoM, body frame FRD (docs/conventions.md 1.3).
    pub suspension_point: Vector3<f64>,
    /// Aerodynamics for drag and downwash (not part of the paper's model).
    pub aero: Aero,
    /// What of the vehicle can touch the ground and the obstacles (not part of the paper's
    /// model; docs/contact.md 1).
    pub shapes: VehicleShapes,
    /// The load as a rigid body and the cable's mass and stretch, beyond the paper's model
    /// (docs/model_form.md); the default is the paper's point load on an ideal cable. Boxed:
    /// one word here, so the parameters every step reads stay as compact as they were (inline,
    /// its 96 bytes slowed the analytic plant's step by 6 %: docs/model_form.md 7).
    pub form: Box<ModelForm>,
}

/// Aerodynamic constants (vehicle file `[aero]`; docs/parameters.md 5.4).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Aero {
    /// Rotor radius [m] (10" props: 0.127).
    pub rotor_radius: f64,
    /// Air density [kg/m³].
    pub air_density: f64,
    /// Load drag area `C_d A` [m²].
    pub load_cd_area: f64,
    /// Linear UAV drag coefficients [N·s/m], NED axes.
    pub uav_linear_drag: [f64; 3],
}

impl Default for Aero {
    fn default() -> Self {
        Self {
            rotor_radius: 0.127,
            air_density: 1.225,
            load_cd_area: 2.0 * 6e-4 / 1.225,
            uav_linear_drag: [0.25, 0.25, 0.35],
        }
    }
}

impl Params {
    /// The quad-X mixer of this vehicle.
    pub fn mixer(&self) -> Mixer {
        Mixer::new(self.arm_length, self.torque_ratio)
    }

    /// The vehicle as a controller knows it: the paper's model of it ([`Self::paper_model`];
    /// for the paper's hardware, exactly the vehicle).
    pub fn controller_model(&self) -> VehicleModel {
        let paper;
        let this = if self.form.is_paper() {
            self
        } else {
            paper = self.paper_model();
            &paper
        };
        this.vehicle_model()
    }

    fn vehicle_model(&self) -> VehicleModel {
        VehicleModel {
            gravity: self.gravity,
            uav_mass: self.uav_mass,
            uav_inertia: self.uav_inertia,
            load_mass: self.load_mass,
            cable_length: self.cable_length,
            suspension_point: self.suspension_point,
            arm_length: self.arm_length,
            torque_ratio: self.torque_ratio,
            max_rotor_thrust: self.max_rotor_thrust,
        }
    }

    /// Total mass `m_q + m_p` [kg].
    pub fn total_mass(&self) -> f64 {
        self.uav_mass + self.load_mass
    }
}
