//! Inverse dynamics: actuator torques for a task-space state (SPEC §4).
//!
//! Every method has the same shape, `(model, state) -> torques`, so that tests and the CLI can
//! swap them: `fn inverse_dynamics(model: &Model, state: &TaskState) -> Result<Vector3<f64>, KinematicsError>`.
//! τ_i is the torque that actuator i applies to its lower link about its joint axis
//! Z(α_i)·(0, 1, 0), conjugate to θ_i (N·m).

pub mod energy;
pub mod lagrange;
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

/// The inverse-dynamics methods, all with the signature `(model, state) -> τ`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Method {
    /// The principle of virtual work over the analytic Jacobians (SPEC §4.1).
    VirtualWork,
    /// Lagrange's equations with 9 multipliers over 12 coordinates (SPEC §4.2).
    Lagrange,
    /// The independent rigid multibody formulation (SPEC §5).
    Multibody,
}

impl Method {
    /// Every method, in the order above.
    pub const ALL: [Method; 3] = [Method::VirtualWork, Method::Lagrange, Method::Multibody];

    /// The name used on the command line: `virtual-work`, `lagrange`, `multibody`.
    pub fn name(self) -> &'static str {
        match self {
            Method::VirtualWork => "virtual-work",
            Method::Lagrange => "lagrange",
            Method::Multibody => "multibody",
        }
    }

    /// The actuator torques τ (N·m) of `state` by this method.
    pub fn inverse_dynamics(
        self,
        model: &Model,
        state: &TaskState,
    ) -> Result<Vector3<f64>, KinematicsError> {
        match self {
            Method::VirtualWork => virtual_work::inverse_dynamics(model, state),
            Method::Lagrange => lagrange::inverse_dynamics(model, state),
            Method::Multibody => crate::multibody::manipulator::inverse_dynamics(model, state),
        }
    }
}

impl std::str::FromStr for Method {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Method::ALL
            .into_iter()
            .find(|m| m.name() == s)
            .ok_or_else(|| {
                format!("unknown method '{s}': expected virtual-work, lagrange or multibody")
            })
    }
}

impl std::fmt::Display for Method {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// τ for every state of a batch, in parallel (rayon); one result per state, in order.
pub fn inverse_dynamics_batch(
    model: &Model,
    method: Method,
    states: &[TaskState],
    progress: impl Fn(usize) + Sync,
) -> Vec<Result<Vector3<f64>, KinematicsError>> {
    use rayon::prelude::*;
    states
        .par_chunks(256)
        .flat_map_iter(|chunk| {
            let out: Vec<_> = match method {
                // The multibody mechanism is built once per chunk and its workspace reused.
                Method::Multibody => match crate::multibody::manipulator::Manipulator::new(model) {
                    Ok(mb) => {
                        let mut data = mb.data();
                        chunk
                            .iter()
                            .map(|s| mb.inverse_dynamics(&mut data, s).map(|d| d.tau))
                            .collect()
                    }
                    Err(e) => chunk
                        .iter()
                        .map(|_| {
                            Err(KinematicsError::Singular {
                                kind: "multibody assembly",
                                detail: e.to_string(),
                            })
                        })
                        .collect(),
                },
                _ => chunk
                    .iter()
                    .map(|s| method.inverse_dynamics(model, s))
                    .collect(),
            };
            progress(chunk.len());
            out
        })
        .collect()
}
