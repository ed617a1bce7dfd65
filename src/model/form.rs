//! What the paper's model leaves out (docs/model_form.md): a load with size and inertia that
//! hangs from a point on its surface, and a cable with mass and stretch. The paper's point
//! load on a massless, inextensible cable is the default and the limit of both.
//!
//! The rapier plant builds all of it; the analytic plants fly the paper's model of the same
//! hardware ([`Params::paper_model`]), and the hybrid analytic plant also the elastic cable
//! ([`Params::point_load_model`]).

use nalgebra::Vector3;

use super::Params;

/// The load as a rigid body (vehicle file `[load.rigid_body]`; docs/model_form.md 1).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RigidLoad {
    /// Principal inertia about the load's centre of mass, in its own frame [kg·m²].
    pub inertia: Vector3<f64>,
    /// Where the cable is tied, from the load's centre of mass in its own frame [m] (a point
    /// on its surface: `[0, 0, −h/2]` is the top of an upright box of height `h`, z down).
    pub attachment: Vector3<f64>,
}

/// The cable's mass and stretch (vehicle file `[load.cable]`; docs/model_form.md 2).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct CableProperties {
    /// Mass per metre of rest length [kg/m]; 0 for the paper's massless cable.
    pub mass_per_length: f64,
    /// Axial stiffness of the whole cable, `EA/l` [N/m]; `None` for an inextensible cable.
    pub stiffness: Option<f64>,
    /// Axial damping of the whole cable [N·s/m] (Kelvin-Voigt: the tension is
    /// `max(0, k·s + c·ṡ)` while the stretch `s` is positive: a cable only pulls).
    pub damping: f64,
}

impl CableProperties {
    /// The cable's mass [kg] at rest length `length` [m].
    pub fn mass(&self, length: f64) -> f64 {
        self.mass_per_length * length
    }

    /// Whether this is the paper's cable: massless and inextensible.
    pub fn is_ideal(&self) -> bool {
        self.mass_per_length == 0.0 && self.stiffness.is_none()
    }
}

/// The load and the cable beyond the paper's model (`Params::form`).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ModelForm {
    /// The load as a rigid body; `None` for the paper's point mass.
    pub rigid_load: Option<RigidLoad>,
    /// The cable.
    pub cable: CableProperties,
}

impl ModelForm {
    /// Whether this is the paper's model: a point load on a massless, inextensible cable.
    pub fn is_paper(&self) -> bool {
        self.rigid_load.is_none() && self.cable.is_ideal()
    }
}

impl Params {
    /// The static stretch of the cable under the suspended weight with the UAV at rest [m]:
    /// the tension grows from `m_p g` at the load to `(m_p + μ l) g` at the hook, so the
    /// stretch is `∫ T/(EA) ds = g (m_p + μ l / 2) / k` (docs/model_form.md 2). 0 when
    /// inextensible.
    pub fn static_stretch(&self) -> f64 {
        let c = &self.form.cable;
        c.stiffness.map_or(0.0, |k| {
            self.gravity * (self.load_mass + 0.5 * c.mass(self.cable_length)) / k
        })
    }

    /// The same hardware as a point load on a massless cable, as one would model it for the
    /// paper's equations (docs/model_form.md 4): all the suspended mass (the load's and the
    /// cable's) at the load's centre of mass, and the cable to it from the hook, its rest
    /// length plus the distance of the centre of mass from the attachment. The stretch is
    /// kept: the elastic hybrid plant models it. The paper's model itself is unchanged (the
    /// same bits).
    pub fn point_load_model(&self) -> Params {
        if self.form.rigid_load.is_none() && self.form.cable.mass_per_length == 0.0 {
            return self.clone();
        }
        let mut p = self.clone();
        p.load_mass += self.form.cable.mass(self.cable_length);
        if let Some(body) = &self.form.rigid_load {
            p.cable_length += body.attachment.norm();
        }
        p.form.rigid_load = None;
        p.form.cable.mass_per_length = 0.0;
        p
    }

    /// The paper's model of this hardware (docs/model_form.md 4): [`Self::point_load_model`]
    /// with an inextensible cable at its length in a static hover (its rest length plus
    /// [`Self::static_stretch`]). What the rigid analytic plant flies and what every built-in
    /// controller believes; for the paper's hardware, the same bits.
    pub fn paper_model(&self) -> Params {
        if self.form.is_paper() {
            return self.clone();
        }
        let mut p = self.point_load_model();
        p.cable_length += self.static_stretch();
        *p.form = ModelForm::default();
        p
    }
}
