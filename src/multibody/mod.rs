//! An independent rigid multibody module (SPEC §5): the role SimMechanics played for the
//! original authors.
//!
//! It knows nothing of the analytic kinematics and dynamics of SPEC §3–4. A mechanism is a set
//! of rigid [bodies](body::Body) joined by [joints](joint::Joint) (revolute, spherical, fixed),
//! closed loops allowed, with [prescribed-motion drivers](driver::Driver), joint
//! [torque actuators](driver::Actuator) and constant [point forces](driver::PointForce), under
//! a uniform gravity field. [`manipulator`] builds the 3-RRS manipulator out of these parts from a
//! [`Model`](crate::Model) and measures actuator torques and joint reactions.
//!
//! # Coordinates and equations
//!
//! Maximal coordinates: body k has the position r_k of its centre of mass and its orientation
//! R_k (unit quaternion; R_k maps the body frame to the base frame), both in the base frame.
//! Its velocity is the twist (v_k, ω_k): COM velocity and angular velocity, both in the base
//! frame; accelerations are (a_k, α_k) likewise. With nb bodies there are n = 6·nb velocity
//! coordinates, ordered body by body as (v, ω).
//!
//! Newton–Euler per body, written in the base frame about the centre of mass:
//!
//! ```text
//!   m a = f,        I_w α + ω × I_w ω = n,        I_w = R I_b Rᵀ
//! ```
//!
//! with I_b the inertia about the COM in the body frame, f the sum of applied forces (gravity
//! m·(0, 0, −g) included) and n the sum of applied moments about the COM.
//!
//! Joints and drivers are scalar algebraic equations Φ(q, t) = 0. Differentiating along the
//! motion, with J = Φ_q the constraint Jacobian with respect to the velocity coordinates:
//!
//! ```text
//!   Φ̇ = J v + Φ_t = 0,            Φ̈ = J a + J̇ v + Φ_tt = 0  ⇒  J a = γ,  γ = −J̇ v − Φ_tt
//! ```
//!
//! Constraint forces are Jᵀλ (Lagrange multipliers λ), so the equations of motion are the KKT
//! system
//!
//! ```text
//!   [ M  Jᵀ ] [ a  ]   [ f ]          M = blockdiag(m_k·1, I_w,k),
//!   [ J  0  ] [ −λ ] = [ γ ],         f = applied forces and moments − (0, ω × I_w ω).
//! ```
//!
//! i.e. M a = f + Jᵀλ. The multiplier of a joint row is the generalized constraint force of
//! that row; the multiplier of a joint-angle driver is the torque the driver applies to the
//! child body about the joint axis (see [`solve`]).
//!
//! The analysis paths, all in [`solve`] and [`forward_dynamics`]:
//! - *Kinematically driven* (as many driver equations as degrees of freedom, J square):
//!   Newton on Φ = 0 for the positions, J v = −Φ_t, J a = γ.
//! - *Inverse dynamics*: with the motion known, the multipliers follow from Jᵀλ = M a − f
//!   for the system whose drivers are the actuated joints.
//! - *Forward dynamics*: index-1 KKT solve through the Schur complement J M⁻¹ Jᵀ, RK4 in
//!   time, projection of positions and velocities onto the constraint manifold after each step.

pub mod body;
pub mod constraint_row;
pub mod driver;
pub mod forward_dynamics;
pub mod joint;
mod linalg;
pub mod manipulator;
pub mod solve;
pub mod system;

pub use body::{Body, BodyId, Placement};
pub use driver::{Actuator, Driver, Motion, PointForce, Prescribed};
pub use joint::{HingeEnd, Joint, JointKind, WeldEnd};
pub use system::{State, System, SystemBuilder, Workspace};

use thiserror::Error;

/// What can go wrong in the multibody module.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum MultibodyError {
    /// A part of the mechanism description is malformed (bad index, zero axis, non-positive
    /// mass...).
    #[error("multibody description: {what}: {why}")]
    Invalid {
        /// Which part (e.g. "joint 3").
        what: String,
        /// The rule it breaks.
        why: String,
    },
    /// A square solve was asked of a system that is not square (rows ≠ velocity coordinates).
    #[error("{rows} constraint and driver equations for {cols} velocity coordinates: the system is not kinematically determined")]
    NotSquare {
        /// Equations.
        rows: usize,
        /// Velocity coordinates (6 per body).
        cols: usize,
    },
    /// A linear system is singular: the configuration is singular for the given drivers.
    #[error(
        "{what} is singular: pivot {pivot:.3e} at column {column} (relative to the largest entry)"
    )]
    Singular {
        /// Which matrix.
        what: &'static str,
        /// The relative size of the failing pivot.
        pivot: f64,
        /// The column (velocity coordinate) where elimination failed.
        column: usize,
    },
    /// Newton's method on the position constraints did not converge.
    #[error("assembly did not converge: residual {residual:.3e} after {iterations} iterations")]
    NotConverged {
        /// Iterations done.
        iterations: usize,
        /// Largest constraint residual left.
        residual: f64,
    },
    /// An input number is NaN or infinite.
    #[error("{what} is not finite")]
    NotFinite {
        /// Which input.
        what: &'static str,
    },
}
