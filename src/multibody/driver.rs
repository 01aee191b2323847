//! Drivers and loads: prescribed-motion equations, joint torque actuators and point forces.
//!
//! A [`Driver`] is one scalar coordinate q_d(q) of the mechanism. Prescribing it adds the
//! equation Φ_d = q_d(q) − s(t) = 0, so that (see [`super::constraint_row`])
//!
//! ```text
//!   J_d v = ṡ(t),        J_d a = s̈(t) − quad_d
//! ```
//!
//! and its Lagrange multiplier is the generalized force the driver exerts, conjugate to q_d:
//! for a joint angle, the torque applied to the child body about the joint axis (and its
//! opposite to the parent).
//!
//! The prescribed values s, ṡ, s̈ at an instant are a [`Motion`]; as functions of time they are
//! any `Fn(f64) -> Motion` ([`MotionLaw`]).

use nalgebra::Vector3;

use super::body::BodyId;
use super::constraint_row::{BodyMotion, Row};

/// A scalar coordinate that can be prescribed.
#[derive(Debug, Clone, PartialEq)]
pub enum Driver {
    /// The angle of a revolute joint (rad), positive about its axis (see
    /// [`super::joint::JointKind::Revolute`]).
    JointAngle {
        /// Index of a revolute joint.
        joint: usize,
    },
    /// The coordinate along a fixed base-frame unit `direction` of a point fixed on a body (m):
    /// q_d = e·(r + R s).
    PointCoordinate {
        /// The body.
        body: usize,
        /// The point in the body frame (m).
        point: Vector3<f64>,
        /// Unit direction in the base frame (normalised when the system is built).
        direction: Vector3<f64>,
    },
    /// The first angle ψx (rad) of the x-y-z Euler angles R = X(ψx)·Y(ψy)·Z(ψz) of a body's
    /// frame. It depends on the body's third axis w = R e3 = (sin ψy, −sin ψx cos ψy,
    /// cos ψx cos ψy) alone: ψx = atan2(−w_y, w_z), so it is independent of ψz.
    EulerX {
        /// The body.
        body: usize,
    },
    /// The second angle ψy (rad) of the x-y-z Euler angles of a body's frame: ψy = asin(w_x),
    /// valid for |ψy| < 90°.
    EulerY {
        /// The body.
        body: usize,
    },
}

/// Whether the coordinate is an angle (its residual is wrapped to (−π, π]).
pub(crate) fn is_angle(d: &Driver) -> bool {
    !matches!(d, Driver::PointCoordinate { .. })
}

/// Prescribed value, rate and acceleration of a driver coordinate at an instant (SI: m or rad,
/// per second, per second squared).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Motion {
    /// s.
    pub value: f64,
    /// ṡ.
    pub rate: f64,
    /// s̈.
    pub accel: f64,
}

impl Motion {
    /// A motion from value, rate, acceleration.
    pub fn new(value: f64, rate: f64, accel: f64) -> Motion {
        Motion { value, rate, accel }
    }
}

/// A prescribed motion as a function of time t (s).
pub trait MotionLaw {
    /// The motion at time t.
    fn at(&self, t: f64) -> Motion;
}

impl<F: Fn(f64) -> Motion> MotionLaw for F {
    fn at(&self, t: f64) -> Motion {
        self(t)
    }
}

/// One driver with its prescribed motion at an instant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Prescribed {
    /// Index of the driver in the system.
    pub driver: usize,
    /// Its prescribed value, rate and acceleration.
    pub motion: Motion,
}

/// A torque actuator on a revolute joint: the torque τ (N·m) acts on the child about the joint
/// axis h, and −τ h on the parent.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Actuator {
    /// Index of a revolute joint.
    pub joint: usize,
}

/// A constant force (base frame, N) applied at a point fixed on a body (body frame, m).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PointForce {
    /// The body.
    pub body: usize,
    /// The point of application in the body frame (m).
    pub point: Vector3<f64>,
    /// The force in the base frame (N).
    pub force: Vector3<f64>,
}

/// The row of a body-fixed coordinate driver, with the body as the "child" of the ground.
pub(crate) fn body_driver_row(d: &Driver, c: &BodyMotion) -> Option<Row> {
    let g = BodyMotion::ground();
    match d {
        Driver::PointCoordinate {
            point, direction, ..
        } => {
            // q_d = e·(r + A) = −[e·(P_ground − P_c)] with P_ground = 0.
            let a = c.rot * point;
            let mut row = Row::point_difference(direction, &Vector3::zeros(), &g, &a, c);
            row.value = -row.value;
            row.jc = -row.jc;
            row.jp = -row.jp;
            row.rate = -row.rate;
            row.quad = -row.quad;
            Some(row)
        }
        Driver::EulerX { .. } => {
            // ψx = atan2(−w_y, w_z): dot products of the ground-fixed −e_y, e_z with w = R e3.
            let w = c.rot.column(2).into_owned();
            let y = Row::dot(&-Vector3::y(), &w, &g, c);
            let x = Row::dot(&Vector3::z(), &w, &g, c);
            Some(Row::atan2(&y, &x))
        }
        Driver::EulerY { .. } => {
            let w = c.rot.column(2).into_owned();
            Some(Row::asin(&Row::dot(&Vector3::x(), &w, &g, c)))
        }
        Driver::JointAngle { .. } => None,
    }
}

/// The body a body-fixed driver acts on.
pub(crate) fn driver_body(d: &Driver) -> Option<BodyId> {
    match d {
        Driver::PointCoordinate { body, .. }
        | Driver::EulerX { body }
        | Driver::EulerY { body } => Some(BodyId::Body(*body)),
        Driver::JointAngle { .. } => None,
    }
}
