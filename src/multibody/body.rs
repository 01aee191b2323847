//! Rigid bodies: inertial parameters, identifiers and placements.

use nalgebra::{Matrix3, UnitQuaternion, Vector3};

/// A body of the mechanism, or the fixed ground (the base frame itself).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum BodyId {
    /// The fixed ground, whose frame is the base frame; it has no coordinates.
    Ground,
    /// The moving body of this index (in the order bodies were added).
    Body(usize),
}

/// A rigid body. Its body frame has its origin at the centre of mass; points on the body
/// and its inertia are given in that frame.
#[derive(Debug, Clone, PartialEq)]
pub struct Body {
    /// A name for messages and reports.
    pub name: String,
    /// Mass m (kg), > 0.
    pub mass: f64,
    /// Inertia tensor I_b about the centre of mass, in the body frame (kg·m²); symmetric
    /// positive definite.
    pub inertia: Matrix3<f64>,
}

impl Body {
    /// A body with mass `mass` (kg) and inertia tensor `inertia` about its COM in its own frame
    /// (kg·m²).
    pub fn new(name: &str, mass: f64, inertia: Matrix3<f64>) -> Body {
        Body {
            name: name.to_string(),
            mass,
            inertia,
        }
    }

    /// The inertia tensor in the base frame, I_w = R I_b Rᵀ (kg·m²), for orientation `rot`.
    #[inline]
    pub fn inertia_world(&self, rot: &Matrix3<f64>) -> Matrix3<f64> {
        rot * self.inertia * rot.transpose()
    }
}

/// The placement of a body: position r of its centre of mass (m, base frame) and orientation
/// q, the rotation from the body frame to the base frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Placement {
    /// Position of the centre of mass in the base frame (m).
    pub r: Vector3<f64>,
    /// Orientation: body frame → base frame.
    pub q: UnitQuaternion<f64>,
}

impl Placement {
    /// The identity placement (COM at the origin, axes aligned with the base frame).
    pub fn identity() -> Placement {
        Placement {
            r: Vector3::zeros(),
            q: UnitQuaternion::identity(),
        }
    }

    /// A placement from a COM position (m) and a rotation matrix (orthonormal, det +1).
    pub fn from_matrix(r: Vector3<f64>, rot: &Matrix3<f64>) -> Placement {
        let rot = nalgebra::Rotation3::from_matrix_unchecked(*rot);
        Placement {
            r,
            q: UnitQuaternion::from_rotation_matrix(&rot),
        }
    }

    /// A body-frame point `s` (m) in the base frame: r + R s.
    #[inline]
    pub fn point(&self, s: &Vector3<f64>) -> Vector3<f64> {
        self.r + self.q * s
    }

    /// Moves the placement by a small displacement: r ← r + dr and R ← exp(skew(dθ)) R, with the
    /// rotation vector dθ in the base frame (the increment that matches the velocity
    /// coordinates (v, ω)).
    #[inline]
    pub fn displace(&mut self, dr: &Vector3<f64>, dtheta: &Vector3<f64>) {
        self.r += dr;
        self.q = UnitQuaternion::from_scaled_axis(*dtheta) * self.q;
        self.q.renormalize_fast();
    }
}
