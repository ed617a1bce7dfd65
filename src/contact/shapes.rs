//! The bodies' collision shapes (vehicle file `[load.shape]`, `[uav.landing_gear]`;
//! docs/contact.md 1): what of the load and the UAV can touch the ground and the obstacles.

use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

/// The load's collision shape, centred on its centre of mass and upright (the load translates
/// and does not tilt in this model, docs/contact.md 1). The cable runs to the centre of mass
/// through the top of the shape, so `cable_length` stays the hook-to-CoM distance.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum LoadShape {
    /// A ball.
    Sphere {
        /// Radius [m].
        radius: f64,
    },
    /// A box with edges along the NED axes.
    Box {
        /// Edge lengths `[x, y, z]` [m].
        size: [f64; 3],
    },
    /// A cylinder with its axis vertical.
    Cylinder {
        /// Radius [m].
        radius: f64,
        /// Height [m].
        height: f64,
    },
}

impl Default for LoadShape {
    /// A 3 cm ball: a small payload, when the vehicle file gives no shape.
    fn default() -> Self {
        LoadShape::Sphere { radius: 0.03 }
    }
}

impl LoadShape {
    /// From the centre of mass down to the shape's lowest point [m] (and up to its top: the
    /// shapes are symmetric).
    pub fn half_height(&self) -> f64 {
        match *self {
            LoadShape::Sphere { radius } => radius,
            LoadShape::Box { size } => 0.5 * size[2],
            LoadShape::Cylinder { height, .. } => 0.5 * height,
        }
    }

    /// Every length of the shape, named, for checks (`(field, value)`).
    pub fn sizes(&self) -> Vec<(&'static str, f64)> {
        match *self {
            LoadShape::Sphere { radius } => vec![("radius", radius)],
            LoadShape::Box { size } => vec![
                ("size[0]", size[0]),
                ("size[1]", size[1]),
                ("size[2]", size[2]),
            ],
            LoadShape::Cylinder { radius, height } => vec![("radius", radius), ("height", height)],
        }
    }

    /// Half-extents of the shape's axis-aligned box [m].
    pub fn half_extents(&self) -> Vector3<f64> {
        match *self {
            LoadShape::Sphere { radius } => Vector3::repeat(radius),
            LoadShape::Box { size } => Vector3::from(size) * 0.5,
            LoadShape::Cylinder { radius, height } => Vector3::new(radius, radius, 0.5 * height),
        }
    }

    /// Principal inertia of the solid shape of uniform density and mass `mass` [kg] about its
    /// centre [kg·m²]: a ball `2/5 m r²`; a box `m (b² + c²)/12` about each edge direction; a
    /// cylinder `m r²/2` about its axis (z) and `m (3r² + h²)/12` across it.
    pub fn solid_inertia(&self, mass: f64) -> Vector3<f64> {
        match *self {
            LoadShape::Sphere { radius } => Vector3::repeat(0.4 * mass * radius * radius),
            LoadShape::Box { size: [a, b, c] } => {
                Vector3::new(b * b + c * c, a * a + c * c, a * a + b * b) * (mass / 12.0)
            }
            LoadShape::Cylinder { radius, height } => {
                let across = mass * (3.0 * radius * radius + height * height) / 12.0;
                Vector3::new(across, across, 0.5 * mass * radius * radius)
            }
        }
    }

    /// Distance of `point` (in the shape's frame, from its centre) [m] from the shape's
    /// surface: 0 on it, positive outside, negative inside.
    pub fn surface_distance(&self, point: &Vector3<f64>) -> f64 {
        // The signed distance of a box of half-extents `h` (exact outside and inside).
        let boxed = |p: Vector3<f64>, h: Vector3<f64>| {
            let q = p.abs() - h;
            q.map(|x| x.max(0.0)).norm() + q.max().min(0.0)
        };
        match *self {
            LoadShape::Sphere { radius } => point.norm() - radius,
            LoadShape::Box { size } => boxed(*point, Vector3::from(size) * 0.5),
            LoadShape::Cylinder { radius, height } => {
                let radial = point.xy().norm() - radius;
                let axial = point.z.abs() - 0.5 * height;
                let q = nalgebra::Vector2::new(radial, axial);
                q.map(|x| x.max(0.0)).norm() + q.max().min(0.0)
            }
        }
    }

    /// Largest horizontal distance of the shape from its centre [m] (its footprint's radius).
    pub fn horizontal_extent(&self) -> f64 {
        match *self {
            LoadShape::Sphere { radius } | LoadShape::Cylinder { radius, .. } => radius,
            LoadShape::Box { size } => 0.5 * size[0].hypot(size[1]),
        }
    }
}

/// How the UAV stands on the ground (vehicle file `[uav.landing_gear]`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum GearKind {
    /// Four feet, balls at the corners of a `length` × `track` rectangle.
    #[default]
    Feet,
    /// Two skids, tubes of `length` along body x at `y = ±track/2`.
    Skids,
}

/// The UAV's landing gear, in the body frame FRD below the centre of mass.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LandingGear {
    /// Feet or skids.
    pub kind: GearKind,
    /// From the centre of mass down (body +z) to the gear's lowest point [m].
    pub height: f64,
    /// Lateral spacing of the feet or skids (body y) [m].
    pub track: f64,
    /// Fore-aft spacing of the feet, or the skids' length (body x) [m].
    pub length: f64,
    /// Radius of a foot or of a skid's tube [m].
    pub radius: f64,
}

impl Default for LandingGear {
    /// Four feet 12 cm below the CoM on a 24 cm square (a 450-class frame's).
    fn default() -> Self {
        Self {
            kind: GearKind::Feet,
            height: 0.12,
            track: 0.24,
            length: 0.24,
            radius: 0.01,
        }
    }
}

/// One piece of the gear: a ball (a foot) or a tube along body x (a skid), in the body frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum GearPart {
    /// A foot: centre [m, body FRD] and radius [m].
    Foot(Vector3<f64>, f64),
    /// A skid: centre [m, body FRD], half-length [m] along body x, tube radius [m].
    Skid(Vector3<f64>, f64, f64),
}

impl LandingGear {
    /// The gear's pieces in the body frame.
    pub fn parts(&self) -> Vec<GearPart> {
        let z = self.height - self.radius;
        let (x, y) = (0.5 * self.length, 0.5 * self.track);
        match self.kind {
            GearKind::Feet => [(x, y), (x, -y), (-x, y), (-x, -y)]
                .iter()
                .map(|&(a, b)| GearPart::Foot(Vector3::new(a, b, z), self.radius))
                .collect(),
            GearKind::Skids => [y, -y]
                .iter()
                .map(|&b| GearPart::Skid(Vector3::new(0.0, b, z), x, self.radius))
                .collect(),
        }
    }

    /// The points the gear touches with, in the world, for a UAV at `position` [m] turned by
    /// `rotation` (body to world): each foot's centre and each skid's two ends, with their radius.
    pub fn world_points(
        &self,
        rotation: &nalgebra::Matrix3<f64>,
        position: &Vector3<f64>,
    ) -> Vec<(Vector3<f64>, f64)> {
        let mut out = Vec::new();
        for part in self.parts() {
            match part {
                GearPart::Foot(c, r) => out.push((position + rotation * c, r)),
                GearPart::Skid(c, half, r) => {
                    for s in [-1.0, 1.0] {
                        out.push((position + rotation * (c + Vector3::x() * (s * half)), r));
                    }
                }
            }
        }
        out
    }

    /// Every length of the gear, named, for checks.
    pub fn sizes(&self) -> [(&'static str, f64); 4] {
        [
            ("height", self.height),
            ("track", self.track),
            ("length", self.length),
            ("radius", self.radius),
        ]
    }
}

/// What of the vehicle can touch: the load's shape, the gear, and the frame, a flat box
/// around the rotors (`frame_half_extents`).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct VehicleShapes {
    /// The load's shape.
    pub load: LoadShape,
    /// The UAV's landing gear.
    pub gear: LandingGear,
}

/// Thickness of the frame's box [m]: a flat plate through the CoM.
pub const FRAME_THICKNESS_M: f64 = 0.05;

/// Half-extents of the UAV frame's box in the body frame [m]: it covers the four rotor discs
/// (quad-X: rotors at `arm/√2` along both axes), `FRAME_THICKNESS_M` thick.
pub fn frame_half_extents(arm_length: f64, rotor_radius: f64) -> Vector3<f64> {
    let a = arm_length * std::f64::consts::FRAC_1_SQRT_2 + rotor_radius;
    Vector3::new(a, a, 0.5 * FRAME_THICKNESS_M)
}
