//! `[load.rigid_body]` and `[load.cable]` of a vehicle file, and their `[vehicle_overrides]`
//! (docs/model_form.md 1-2): read, merged and checked into a [`ModelForm`].

use std::path::Path;

use nalgebra::Vector3;
use serde::Deserialize;

use super::error::{Checker, ConfigError};
use crate::contact::LoadShape;
use crate::model::{CableProperties, ModelForm, RigidLoad};

/// How far the cable's attachment may lie off the load's surface [m]: a knot or a small eye,
/// not a point inside or away from the load.
pub const ATTACHMENT_TOLERANCE_M: f64 = 1e-3;
/// Heaviest cable, as a multiple of the load's mass: a heavier chain is a different system
/// (the load is then the chain's tip), and rapier's solver converges slowly on it.
pub const MAX_CABLE_MASS_RATIO: f64 = 10.0;
/// Stiffest cable [N/m]: a 1 m steel wire of 8 mm. The analytic plant integrates the
/// cable's bounce (it takes sub-steps of at most a twentieth of its period), so a stiffer cable
/// costs it more than it could tell from an inextensible one.
pub const MAX_STIFFNESS_N_M: f64 = 1e7;
/// Largest static stretch, as a multiple of the rest length: a bungee that hangs its load
/// farther than this is not a cable.
pub const MAX_STATIC_STRAIN: f64 = 10.0;

/// `[load.rigid_body]`: the load as a rigid body. Every field may be left out.
#[derive(Clone, Copy, Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RigidBodySpec {
    /// Where the cable is tied, from the centre of mass in the load's frame [m]; default the
    /// top of the shape, `[0, 0, −half height]`.
    pub attachment: Option<[f64; 3]>,
    /// Principal inertia [kg·m²]; default the solid shape's.
    pub inertia: Option<[f64; 3]>,
    /// The inertia as a multiple of the solid shape's (a hollow box is more than 1).
    pub inertia_factor: Option<f64>,
}

impl RigidBodySpec {
    /// `self`'s fields where given, else `base`'s.
    fn over(self, base: Self) -> Self {
        Self {
            attachment: self.attachment.or(base.attachment),
            inertia: self.inertia.or(base.inertia),
            inertia_factor: self.inertia_factor.or(base.inertia_factor),
        }
    }
}

/// `[load.cable]`: the cable's mass and stretch. Every field may be left out.
#[derive(Clone, Copy, Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct CableSpec {
    /// [kg/m].
    pub mass_per_length: Option<f64>,
    /// The whole cable's `EA/l` [N/m].
    pub stiffness: Option<f64>,
    /// [N·s/m].
    pub damping: Option<f64>,
}

impl CableSpec {
    /// `self`'s fields where given, else `base`'s.
    fn over(self, base: Self) -> Self {
        Self {
            mass_per_length: self.mass_per_length.or(base.mass_per_length),
            stiffness: self.stiffness.or(base.stiffness),
            damping: self.damping.or(base.damping),
        }
    }
}

/// The form's tables as written in a vehicle file, and where they are named.
#[derive(Clone, Debug)]
pub(crate) struct FormSpec<'a> {
    /// `[load.rigid_body]`, the file it came from and its field prefix.
    pub rigid_body: Option<(RigidBodySpec, &'a Path, String)>,
    /// `[load.cable]`, the file and the prefix.
    pub cable: Option<(CableSpec, &'a Path, String)>,
}

impl<'a> FormSpec<'a> {
    /// The vehicle file's tables.
    pub fn of_vehicle(
        file: &'a Path,
        rigid_body: Option<RigidBodySpec>,
        cable: Option<CableSpec>,
    ) -> Self {
        Self {
            rigid_body: rigid_body.map(|r| (r, file, "load.rigid_body.".to_string())),
            cable: cable.map(|c| (c, file, "load.cable.".to_string())),
        }
    }

    /// With a scenario's `[vehicle_overrides] load_rigid_body` and `cable` over the vehicle's,
    /// field by field; a merged table is named as the override's.
    pub fn overridden(
        self,
        file: &'a Path,
        rigid_body: Option<RigidBodySpec>,
        cable: Option<CableSpec>,
    ) -> Self {
        Self {
            rigid_body: match (rigid_body, self.rigid_body) {
                (Some(o), base) => Some((
                    o.over(base.map(|b| b.0).unwrap_or_default()),
                    file,
                    "vehicle_overrides.load_rigid_body.".into(),
                )),
                (None, base) => base,
            },
            cable: match (cable, self.cable) {
                (Some(o), base) => Some((
                    o.over(base.map(|b| b.0).unwrap_or_default()),
                    file,
                    "vehicle_overrides.cable.".into(),
                )),
                (None, base) => base,
            },
        }
    }

    /// The checked model form of a load of `mass` [kg] and `shape` on a cable of rest length
    /// `cable_length` [m] at gravity `gravity`.
    pub fn model_form(
        &self,
        shape: &LoadShape,
        mass: f64,
        cable_length: f64,
        gravity: f64,
    ) -> Result<ModelForm, ConfigError> {
        let rigid_load = match &self.rigid_body {
            None => None,
            Some((r, file, prefix)) => Some(rigid_load(&Checker { file }, prefix, r, shape, mass)?),
        };
        let cable = match &self.cable {
            None => CableProperties::default(),
            Some((c, file, prefix)) => {
                cable(&Checker { file }, prefix, c, mass, cable_length, gravity)?
            }
        };
        Ok(ModelForm { rigid_load, cable })
    }
}

/// `[load.rigid_body]` checked: the attachment on the shape's surface, the inertia positive,
/// plausible and a valid set of principal moments.
fn rigid_load(
    c: &Checker,
    prefix: &str,
    r: &RigidBodySpec,
    shape: &LoadShape,
    mass: f64,
) -> Result<RigidLoad, ConfigError> {
    let field = |name: &str| format!("{prefix}{name}");
    let attachment = match r.attachment {
        Some(a) => {
            c.finite_all(&field("attachment"), &a)?;
            let a = Vector3::from(a);
            let off = shape.surface_distance(&a);
            if off.abs() > ATTACHMENT_TOLERANCE_M {
                return Err(c.fail(
                    field("attachment"),
                    format!(
                        "{:?} m is {:.4} m {} the load's surface ([load.shape]); the cable is \
                         tied to a point on it (within {ATTACHMENT_TOLERANCE_M} m)",
                        [a.x, a.y, a.z],
                        off.abs(),
                        if off > 0.0 { "outside" } else { "inside" }
                    ),
                ));
            }
            a
        }
        None => Vector3::new(0.0, 0.0, -shape.half_height()),
    };
    if attachment.norm() < 1e-6 {
        return Err(c.fail(
            field("attachment"),
            "is at the centre of mass: such a load is the paper's point mass (leave out \
             [load.rigid_body])",
        ));
    }
    let inertia = match (r.inertia, r.inertia_factor) {
        (Some(_), Some(_)) => {
            return Err(c.fail(
                field("inertia_factor"),
                "give the inertia or a factor on the solid shape's, not both",
            ))
        }
        (Some(i), None) => {
            for (k, x) in i.iter().enumerate() {
                c.positive(&field(&format!("inertia[{k}]")), *x)?;
                c.within(&field(&format!("inertia[{k}]")), *x, 1e-12, 1e3, "kg·m²")?;
            }
            let [a, b, cc] = i;
            if a + b < cc || a + cc < b || b + cc < a {
                return Err(c.fail(
                    field("inertia"),
                    format!("{i:?} violates the triangle inequality of principal moments"),
                ));
            }
            Vector3::from(i)
        }
        (None, factor) => {
            let f = factor.unwrap_or(1.0);
            if factor.is_some() {
                c.positive(&field("inertia_factor"), f)?;
                c.within(&field("inertia_factor"), f, 1e-3, 100.0, "")?;
            }
            shape.solid_inertia(mass) * f
        }
    };
    Ok(RigidLoad {
        inertia,
        attachment,
    })
}

/// `[load.cable]` checked: each given value positive (leave a field out for the paper's
/// cable), the cable at most [`MAX_CABLE_MASS_RATIO`] times the load, the stiffness within
/// [`MAX_STIFFNESS_N_M`] and the static stretch within [`MAX_STATIC_STRAIN`] rest lengths.
fn cable(
    c: &Checker,
    prefix: &str,
    s: &CableSpec,
    load_mass: f64,
    length: f64,
    gravity: f64,
) -> Result<CableProperties, ConfigError> {
    let field = |name: &str| format!("{prefix}{name}");
    let mut out = CableProperties::default();
    if let Some(mu) = s.mass_per_length {
        c.positive(&field("mass_per_length"), mu)?;
        if mu * length > MAX_CABLE_MASS_RATIO * load_mass {
            return Err(c.fail(
                field("mass_per_length"),
                format!(
                    "the cable's {:.4} kg is more than {MAX_CABLE_MASS_RATIO} times the load's \
                     {load_mass} kg",
                    mu * length
                ),
            ));
        }
        out.mass_per_length = mu;
    }
    if let Some(k) = s.stiffness {
        c.positive(&field("stiffness"), k)?;
        c.within(&field("stiffness"), k, 1e-6, MAX_STIFFNESS_N_M, "N/m")?;
        let stretch = gravity * (load_mass + 0.5 * out.mass(length)) / k;
        if stretch > MAX_STATIC_STRAIN * length {
            return Err(c.fail(
                field("stiffness"),
                format!(
                    "{k} N/m stretches the cable by {stretch:.3} m under its load, more than \
                     {MAX_STATIC_STRAIN} times its {length} m"
                ),
            ));
        }
        out.stiffness = Some(k);
    }
    if let Some(d) = s.damping {
        c.finite(&field("damping"), d)?;
        if d < 0.0 {
            return Err(c.fail(field("damping"), format!("must be >= 0, got {d}")));
        }
        c.within(&field("damping"), d, 0.0, 1e6, "N·s/m")?;
        if out.stiffness.is_none() {
            return Err(c.fail(
                field("damping"),
                "damps the cable's stretch, and the cable has no stiffness: give `stiffness` too",
            ));
        }
        out.damping = d;
    }
    Ok(out)
}
