//! Inverse dynamics: actuator torques for a task-space state (SPEC §4).
//!
//! Every method has the same shape, `(model, state) -> torques` ([`InverseDynamicsFn`]), so
//! that tests and the CLI can swap them (`crate::analysis::method::Method` names them):
//! `fn inverse_dynamics(model: &Model, state: &TaskState) -> Result<Vector3<f64>, KinematicsError>`.
//! τ_i is the torque that actuator i applies to its lower link about its joint axis
//! Z(α_i)·(0, 1, 0), conjugate to θ_i (N·m).

pub mod energy;
pub mod lagrange;
pub mod task_space;
pub mod virtual_work;

use nalgebra::Vector3;

use crate::kinematics::inverse::WorkingMode;
use crate::{KinematicsError, Model};

/// A task-space state: x = (O7z, ψx, ψy) (m, rad, rad), its first and second time
/// derivatives (m/s, rad/s; m/s², rad/s²), and the working mode that selects the legs' branch.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TaskState {
    /// x = (O7z, ψx, ψy) (m, rad, rad).
    pub x: Vector3<f64>,
    /// ẋ (m/s, rad/s, rad/s).
    pub x_dot: Vector3<f64>,
    /// ẍ (m/s², rad/s², rad/s²).
    pub x_ddot: Vector3<f64>,
    /// Working mode of the legs.
    pub mode: WorkingMode,
}

impl TaskState {
    /// A state at rest (ẋ = ẍ = 0).
    pub fn at_rest(x: Vector3<f64>, mode: WorkingMode) -> TaskState {
        TaskState {
            x,
            x_dot: Vector3::zeros(),
            x_ddot: Vector3::zeros(),
            mode,
        }
    }
}

/// The shape every inverse-dynamics function has: the actuator torques τ (N·m) of a task
/// state (e.g. [`virtual_work::inverse_dynamics`], [`lagrange::inverse_dynamics`]).
pub type InverseDynamicsFn = fn(&Model, &TaskState) -> Result<Vector3<f64>, KinematicsError>;
