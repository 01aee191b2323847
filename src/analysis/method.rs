//! The inverse-dynamics methods behind one interface, and batches of states.
//!
//! Every method is an [`InverseDynamics`]: it prepares a workspace once per model (nothing
//! for the analytic methods; the mechanism, its solver data and nothing else for the
//! multibody module) and then maps task states to actuator torques τ (N·m, conjugate to θ).
//! [`Method`] names the three on the command line and dispatches to them.

use nalgebra::Vector3;

use crate::dynamics::{lagrange, virtual_work, DynamicsError, InverseDynamicsFn, TaskState};
use crate::kinematics::singularity::{check_parallel, check_serial};
use crate::kinematics::velocity::KinematicState;
use crate::multibody::manipulator::{
    Manipulator, ManipulatorData, ManipulatorDynamics, ManipulatorError,
};
pub use crate::simulate::plant::assembly_guess;
use crate::{KinematicsError, Model};

/// Why a method gives no torques: the state itself (out of range, out of reach, singular:
/// the same for every method) or an analytic method ([`DynamicsError`]), or the multibody
/// module (building, assembling or solving the mechanism). Each wraps its cause; the message
/// is the cause's. A kinematic error is always `Dynamics(DynamicsError::Kinematics(_))`.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MethodError {
    /// The state, its kinematics or an analytic method.
    #[error(transparent)]
    Dynamics(#[from] DynamicsError),
    /// The multibody module.
    #[error(transparent)]
    Multibody(#[from] ManipulatorError),
}

impl From<KinematicsError> for MethodError {
    fn from(e: KinematicsError) -> MethodError {
        MethodError::Dynamics(e.into())
    }
}

impl MethodError {
    /// The kind of singularity the error reports, if it is one.
    pub fn singularity(&self) -> Option<crate::error::SingularityKind> {
        match self {
            MethodError::Dynamics(e) => e.singularity(),
            MethodError::Multibody(e) => e.singularity(),
        }
    }
}

/// An inverse-dynamics method with the data it prepares once per model.
pub trait InverseDynamics: Sync {
    /// What the method prepares once per model and reuses from state to state.
    type Workspace;

    /// The workspace of `model`.
    fn prepare(&self, model: &Model) -> Result<Self::Workspace, MethodError>;

    /// The actuator torques τ (N·m) of `state`.
    fn torques(
        &self,
        model: &Model,
        workspace: &mut Self::Workspace,
        state: &TaskState,
    ) -> Result<Vector3<f64>, MethodError>;
}

/// The checks every method makes before and after it computes τ, so that all of them refuse
/// the same states with the same error: the state within its ranges
/// ([`TaskState::check_ranges`]), reachable in its working mode, no leg within
/// [`SERIAL_TOL`](crate::kinematics::singularity::SERIAL_TOL) of a serial singularity and
/// the platform not within [`PARALLEL_TOL`](crate::kinematics::singularity::PARALLEL_TOL)
/// of a parallel one (the serial check first, as in the velocity maps).
pub fn check_state(model: &Model, state: &TaskState) -> Result<(), KinematicsError> {
    state.check_ranges()?;
    let ks = KinematicState::from_task(model, &state.x, &state.x_dot, state.mode)?;
    check_serial(&ks.joints())?;
    check_parallel(model, &ks.constraints)?;
    Ok(())
}

/// τ unless a component is not finite.
fn finite_torques(tau: Vector3<f64>) -> Result<Vector3<f64>, DynamicsError> {
    DynamicsError::check_torques("actuator torque", tau)
}

/// An analytic method, a plain function `(model, state) -> τ` that prepares nothing.
#[derive(Debug, Clone, Copy)]
pub struct Analytic(pub InverseDynamicsFn);

/// The principle of virtual work over the analytic Jacobians (SPEC §4.1).
pub const VIRTUAL_WORK: Analytic = Analytic(virtual_work::inverse_dynamics);

/// Lagrange's equations with 9 multipliers over 12 coordinates (SPEC §4.2).
pub const LAGRANGE: Analytic = Analytic(lagrange::inverse_dynamics);

/// The independent rigid multibody formulation (SPEC §5), assembled from the inverse
/// kinematics of the state's working mode.
#[derive(Debug, Clone, Copy, Default)]
pub struct Multibody;

impl InverseDynamics for Analytic {
    type Workspace = ();
    fn prepare(&self, _: &Model) -> Result<(), MethodError> {
        Ok(())
    }
    fn torques(
        &self,
        model: &Model,
        _: &mut (),
        state: &TaskState,
    ) -> Result<Vector3<f64>, MethodError> {
        check_state(model, state)?;
        Ok((self.0)(model, state).and_then(finite_torques)?)
    }
}

/// The multibody mechanism of a model and its solver data.
#[derive(Debug, Clone)]
pub struct MultibodyWorkspace {
    /// The mechanism.
    pub mechanism: Manipulator,
    /// Its per-call data (solver workspace, last state solved).
    pub data: ManipulatorData,
}

impl Multibody {
    /// Torques, every joint reaction and the motion of `state` (see
    /// [`Manipulator::inverse_dynamics`]).
    pub fn dynamics(
        &self,
        ws: &mut MultibodyWorkspace,
        model: &Model,
        state: &TaskState,
    ) -> Result<ManipulatorDynamics, MethodError> {
        let guess = assembly_guess(model, state)?;
        Ok(ws.mechanism.inverse_dynamics(&mut ws.data, state, &guess)?)
    }
}

impl InverseDynamics for Multibody {
    type Workspace = MultibodyWorkspace;
    fn prepare(&self, model: &Model) -> Result<MultibodyWorkspace, MethodError> {
        let mechanism = Manipulator::new(model)?;
        let data = mechanism.data();
        Ok(MultibodyWorkspace { mechanism, data })
    }
    fn torques(
        &self,
        model: &Model,
        ws: &mut MultibodyWorkspace,
        state: &TaskState,
    ) -> Result<Vector3<f64>, MethodError> {
        check_state(model, state)?;
        let tau = self.dynamics(ws, model, state)?.tau;
        Ok(finite_torques(tau)?)
    }
}

/// Actuator torques, every joint reaction (force and couple exerted by the parent body on the
/// child, base frame, N and N·m) and the motion of a task state by the multibody module.
/// Builds the mechanism on every call; for sweeps prepare one [`MultibodyWorkspace`].
pub fn multibody_dynamics(
    model: &Model,
    state: &TaskState,
) -> Result<ManipulatorDynamics, MethodError> {
    let mut ws = Multibody.prepare(model)?;
    Multibody.dynamics(&mut ws, model, state)
}

/// Actuator torques τ (N·m) of a task state by the multibody module (see
/// [`multibody_dynamics`]).
pub fn multibody_inverse_dynamics(
    model: &Model,
    state: &TaskState,
) -> Result<Vector3<f64>, MethodError> {
    multibody_dynamics(model, state).map(|d| d.tau)
}

/// The inverse-dynamics methods by name.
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

    /// The actuator torques τ (N·m) of `state` by this method, after the same
    /// [`check_state`] for every method.
    pub fn inverse_dynamics(
        self,
        model: &Model,
        state: &TaskState,
    ) -> Result<Vector3<f64>, MethodError> {
        check_state(model, state)?;
        let tau = match self {
            Method::VirtualWork => virtual_work::inverse_dynamics(model, state)?,
            Method::Lagrange => lagrange::inverse_dynamics(model, state)?,
            Method::Multibody => multibody_inverse_dynamics(model, state)?,
        };
        Ok(finite_torques(tau)?)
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

/// τ for every state of a batch by `method`, in parallel (rayon): one workspace per chunk
/// of 256 states; one result per state, in order. If the workspace cannot be prepared,
/// every state of the chunk gets that error.
pub fn batch<M: InverseDynamics>(
    method: &M,
    model: &Model,
    states: &[TaskState],
    progress: impl Fn(usize) + Sync,
) -> Vec<Result<Vector3<f64>, MethodError>> {
    use rayon::prelude::*;
    states
        .par_chunks(256)
        .flat_map_iter(|chunk| {
            let out: Vec<_> = match method.prepare(model) {
                Ok(mut ws) => chunk
                    .iter()
                    .map(|s| method.torques(model, &mut ws, s))
                    .collect(),
                Err(e) => chunk.iter().map(|_| Err(e.clone())).collect(),
            };
            progress(chunk.len());
            out
        })
        .collect()
}

/// τ for every state of a batch by the named method (see [`batch`]).
pub fn inverse_dynamics_batch(
    model: &Model,
    method: Method,
    states: &[TaskState],
    progress: impl Fn(usize) + Sync,
) -> Vec<Result<Vector3<f64>, MethodError>> {
    match method {
        Method::VirtualWork => batch(&VIRTUAL_WORK, model, states, progress),
        Method::Lagrange => batch(&LAGRANGE, model, states, progress),
        Method::Multibody => batch(&Multibody, model, states, progress),
    }
}
