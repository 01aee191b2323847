//! Plants: the simulated machine, behind one interface so that open- and closed-loop runs
//! can use either engine.
//!
//! - [`ReducedPlant`]: the reduced 3-DOF model of [`super::reduced`] (task coordinates x, ẋ),
//!   RK4 with `substeps` steps per advance.
//! - [`MultibodyPlant`]: the independent multibody module ([`crate::multibody`], maximal
//!   coordinates, index-1 KKT, RK4 with projection onto the constraint manifold after every
//!   step). Its task coordinates are read from the platform through the task drivers; the
//!   constraint drift over the run is kept.
//!
//! Both take actuator torques τ (N·m, conjugate to θ_i, SPEC §4) as a function of the time
//! and of the plant's own state at every RK4 stage; a zero-order hold is the constant
//! function.

use nalgebra::Vector3;

use super::reduced::{rk4_step, ReducedModel, ReducedState};
use crate::dynamics::DynamicsError;
use crate::dynamics::TaskState;
use crate::kinematics::inverse::inverse_kinematics_mode;
use crate::kinematics::inverse::WorkingMode;
use crate::multibody::forward_dynamics::{DriftReport, ForwardOptions, ForwardWorkspace};
use crate::multibody::manipulator::{AssemblyGuess, Manipulator, ManipulatorError};
use crate::multibody::State;
use crate::pose::Pose;
use crate::KinematicsError;
use crate::Model;

/// Why a plant cannot start or advance: the kinematics or dynamics of a state (the reduced
/// model, the torques, the first guess of an assembly) or the multibody module. Each wraps
/// its cause; the message is the cause's. A kinematic error is always
/// `Dynamics(DynamicsError::Kinematics(_))`.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PlantError {
    /// A state's kinematics, the reduced model or the torques.
    #[error(transparent)]
    Dynamics(#[from] DynamicsError),
    /// The multibody module (assembly, forward dynamics).
    #[error(transparent)]
    Multibody(#[from] ManipulatorError),
}

/// Torques τ(t, state) (N·m) of the stages of one advance; an error stops the run.
pub type TorqueFn<'f> = dyn FnMut(f64, &ReducedState) -> Result<Vector3<f64>, DynamicsError> + 'f;

impl From<KinematicsError> for PlantError {
    fn from(e: KinematicsError) -> PlantError {
        PlantError::Dynamics(e.into())
    }
}

/// A simulated machine.
pub trait Plant {
    /// The current state in task coordinates x = (O7z, ψx, ψy) and ẋ (m, rad; m/s, rad/s).
    fn state(&self) -> ReducedState;
    /// Integrates from time `t` to `t + dt` (s) under the torques `tau(t, state)`, evaluated
    /// at every integrator stage.
    fn advance(&mut self, t: f64, dt: f64, tau: &mut TorqueFn<'_>) -> Result<(), PlantError>;
    /// The constraint drift so far, for plants that have constraints to drift from.
    fn drift(&self) -> Option<DriftReport> {
        None
    }
    /// A short name for legends and tables, e.g. "reduced".
    fn name(&self) -> &'static str;
}

/// The reduced model as a plant: RK4 with `substeps` equal steps per advance.
#[derive(Debug, Clone, Copy)]
pub struct ReducedPlant<'a> {
    /// The equations of motion.
    pub model: ReducedModel<'a>,
    /// The current state.
    pub state: ReducedState,
    /// RK4 steps per advance (≥ 1).
    pub substeps: usize,
}

impl<'a> ReducedPlant<'a> {
    /// A plant at `state` integrating with `substeps` RK4 steps per advance (0 is taken as 1).
    pub fn new(model: ReducedModel<'a>, state: ReducedState, substeps: usize) -> Self {
        ReducedPlant {
            model,
            state,
            substeps: substeps.max(1),
        }
    }
}

impl Plant for ReducedPlant<'_> {
    fn state(&self) -> ReducedState {
        self.state
    }
    fn advance(&mut self, t: f64, dt: f64, tau: &mut TorqueFn<'_>) -> Result<(), PlantError> {
        let h = dt / self.substeps as f64;
        let mut s = self.state;
        let mut f = &mut *tau;
        for j in 0..self.substeps {
            s = rk4_step(&self.model, t + j as f64 * h, &s, h, &mut f)?;
        }
        self.state = s;
        Ok(())
    }
    fn name(&self) -> &'static str {
        "reduced"
    }
}

/// The multibody module as a plant: RK4 in maximal coordinates with projection after every
/// step, `substeps` steps per advance.
pub struct MultibodyPlant<'a> {
    mechanism: &'a Manipulator,
    workspace: ForwardWorkspace,
    body_state: State,
    current: ReducedState,
    options: ForwardOptions,
    substeps: usize,
    drift: DriftReport,
}

impl<'a> MultibodyPlant<'a> {
    /// Assembles `mechanism` at the task state `start` (x, ẋ) in working mode `mode`;
    /// `substeps` RK4 steps per advance (0 is taken as 1), projection on if `project`.
    pub fn new(
        mechanism: &'a Manipulator,
        start: &ReducedState,
        mode: WorkingMode,
        substeps: usize,
        project: bool,
    ) -> Result<Self, PlantError> {
        let mut data = mechanism.data();
        let state = TaskState {
            x: start.x,
            x_dot: start.x_dot,
            x_ddot: Vector3::zeros(),
            mode,
        };
        let guess = assembly_guess(mechanism.model(), &state)?;
        mechanism.solve_motion(&mut data, &state, &guess)?;
        let body_state = data.state().clone();
        let current = read_task(mechanism, 0.0, &body_state);
        Ok(MultibodyPlant {
            mechanism,
            workspace: ForwardWorkspace::new(mechanism.system()),
            body_state,
            current,
            options: ForwardOptions { dt: 1e-3, project },
            substeps: substeps.max(1),
            drift: DriftReport::default(),
        })
    }

    /// The state of every body (positions, quaternions, twists).
    pub fn body_state(&self) -> &State {
        &self.body_state
    }
}

/// The first guess of the multibody assembly for `state`, given to the multibody module as
/// data: its pose and the inverse kinematics in its working mode.
pub fn assembly_guess(model: &Model, state: &TaskState) -> Result<AssemblyGuess, KinematicsError> {
    let pose = Pose::new(model, state.x[0], state.x[1], state.x[2])?;
    let ik = inverse_kinematics_mode(model, &pose, state.mode)?;
    Ok(AssemblyGuess::new(ik.theta, ik.phi, &pose))
}

fn read_task(mechanism: &Manipulator, t: f64, s: &State) -> ReducedState {
    let sample = mechanism.sample(t, s);
    ReducedState {
        x: sample.x,
        x_dot: sample.x_dot,
    }
}

impl Plant for MultibodyPlant<'_> {
    fn state(&self) -> ReducedState {
        self.current
    }
    fn advance(&mut self, t: f64, dt: f64, tau: &mut TorqueFn<'_>) -> Result<(), PlantError> {
        let opts = ForwardOptions {
            dt: dt / self.substeps as f64,
            ..self.options
        };
        let mech = self.mechanism;
        // The integrator's torque callback cannot fail: keep the first error and report it
        // after the step (the torques of a failed stage are zero and never used).
        let mut failure: Option<DynamicsError> = None;
        let report = mech
            .system()
            .simulate(
                &mut self.workspace,
                &mut self.body_state,
                t,
                self.substeps,
                &opts,
                |ts, s, out| {
                    if failure.is_some() {
                        out.fill(0.0);
                        return;
                    }
                    match tau(ts, &read_task(mech, ts, s)) {
                        Ok(u) => out.copy_from_slice(mech.applied_torques(s, &u).as_slice()),
                        Err(e) => {
                            failure = Some(e);
                            out.fill(0.0);
                        }
                    }
                },
                |_, _| {},
            )
            .map_err(ManipulatorError::Simulation)?;
        if let Some(e) = failure {
            return Err(e.into());
        }
        let d = &mut self.drift;
        d.steps += report.steps;
        d.max_position_drift = d.max_position_drift.max(report.max_position_drift);
        d.max_velocity_drift = d.max_velocity_drift.max(report.max_velocity_drift);
        d.max_position_residual = d.max_position_residual.max(report.max_position_residual);
        d.max_velocity_residual = d.max_velocity_residual.max(report.max_velocity_residual);
        self.current = read_task(mech, t + dt, &self.body_state);
        Ok(())
    }
    fn drift(&self) -> Option<DriftReport> {
        Some(self.drift)
    }
    fn name(&self) -> &'static str {
        "multibody"
    }
}
