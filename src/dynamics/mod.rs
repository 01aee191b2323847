//! Inverse dynamics: actuator torques for a task-space state (SPEC §4).
//!
//! Every method has the same shape, `(model, state) -> torques` ([`InverseDynamicsFn`]), so
//! that tests and the CLI can swap them (`crate::analysis::method::Method` names them):
//! `fn inverse_dynamics(model: &Model, state: &TaskState) -> Result<Vector3<f64>, DynamicsError>`.
//! τ_i is the torque that actuator i applies to its lower link about its joint axis
//! Z(α_i)·(0, 1, 0), conjugate to θ_i (N·m).

pub mod batch;
pub mod batch_simd;
pub mod energy;
pub mod error;
pub mod lagrange;
pub mod states_file;
pub mod task_space;
pub mod virtual_work;

use nalgebra::Vector3;

pub use crate::state::TaskState;
pub use error::DynamicsError;

use crate::Model;

/// The shape every inverse-dynamics function has: the actuator torques τ (N·m) of a task
/// state (e.g. [`virtual_work::inverse_dynamics`], [`lagrange::inverse_dynamics`]).
pub type InverseDynamicsFn = fn(&Model, &TaskState) -> Result<Vector3<f64>, DynamicsError>;
