//! The independent checks a report shows: agreement of the two analytic inverse-dynamics
//! methods and the power balance along a sampled trajectory ([`TrajectoryChecks`]), and the
//! multibody torques against virtual work along a trajectory ([`MultibodyComparison`]).

use nalgebra::Vector3;

use super::method::{InverseDynamics, MethodError, Multibody, MultibodyWorkspace};
use crate::dynamics::{virtual_work, DynamicsError, TaskState};
use crate::kinematics::inverse::WorkingMode;
use crate::multibody::manipulator::{Manipulator, ManipulatorError};
use crate::trajectory::samples::Sample;
use crate::trajectory::Trajectory;
use crate::Model;

/// |a − reference| / |reference| (dimensionless; a zero reference counts as 1e-300).
pub fn relative_difference(a: &Vector3<f64>, reference: &Vector3<f64>) -> f64 {
    (a - reference).norm() / reference.norm().max(1e-300)
}

/// The worst values of the checks over a sampled trajectory.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrajectoryChecks {
    /// Largest |τ_Lagrange − τ_virtual work| / |τ_virtual work| (dimensionless).
    pub method_agreement: f64,
    /// Largest |Σ τ·θ̇ + F·Ȯ7 − d(T+V)/dt| (W).
    pub power_residual: f64,
    /// Largest |actuator power| or |d(T+V)/dt| (W): the scale of the residual.
    pub peak_power: f64,
    /// Smallest serial-singularity measure (dimensionless).
    pub min_serial: f64,
    /// Smallest parallel-singularity measure (dimensionless).
    pub min_parallel: f64,
}

impl TrajectoryChecks {
    /// The checks of `samples`.
    pub fn of(samples: &[Sample]) -> TrajectoryChecks {
        let mut agree = 0.0f64;
        let mut power = 0.0f64;
        let mut power_scale = 0.0f64;
        for s in samples {
            agree = agree.max(relative_difference(&s.tau_lagrange, &s.tau_virtual_work));
            power = power.max(s.power_residual.abs());
            power_scale = power_scale
                .max(s.actuator_power.abs())
                .max(s.energy_rate.abs());
        }
        let min_serial = samples
            .iter()
            .map(|s| s.singularity.serial)
            .fold(f64::INFINITY, f64::min);
        let min_parallel = samples
            .iter()
            .map(|s| s.singularity.parallel)
            .fold(f64::INFINITY, f64::min);
        TrajectoryChecks {
            method_agreement: agree,
            power_residual: power,
            peak_power: power_scale,
            min_serial,
            min_parallel,
        }
    }
}

/// The multibody torques against the virtual-work torques at sample times of a trajectory.
#[derive(Debug, Clone, PartialEq)]
pub struct MultibodyComparison {
    /// Sample times (s).
    pub times: Vec<f64>,
    /// τ by the multibody module (N·m), one per time.
    pub multibody: Vec<Vector3<f64>>,
    /// τ by virtual work (N·m), one per time.
    pub virtual_work: Vec<Vector3<f64>>,
    /// Largest |τ_multibody − τ_virtual work| / |τ_virtual work| (dimensionless).
    pub worst: f64,
}

/// Why a comparison could not be made; the message is that of the cause.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ComparisonError {
    /// The multibody mechanism of the model.
    #[error(transparent)]
    Multibody(#[from] ManipulatorError),
    /// The multibody torques of a state.
    #[error(transparent)]
    Method(#[from] MethodError),
    /// The sample times of the trajectory.
    #[error(transparent)]
    Trajectory(#[from] crate::trajectory::TrajectoryError),
    /// A state of the trajectory.
    #[error(transparent)]
    Dynamics(#[from] DynamicsError),
}

impl MultibodyComparison {
    /// Both methods at `rate_hz` (Hz) along `traj` in working mode `mode`.
    pub fn along(
        model: &Model,
        traj: &Trajectory,
        mode: WorkingMode,
        rate_hz: f64,
    ) -> Result<MultibodyComparison, ComparisonError> {
        let mechanism = Manipulator::new(model)?;
        let mut ws = MultibodyWorkspace {
            data: mechanism.data(),
            mechanism,
        };
        let times: Vec<f64> = traj.sample_times(1.0 / rate_hz)?.collect();
        let mut out = MultibodyComparison {
            times: Vec::with_capacity(times.len()),
            multibody: Vec::with_capacity(times.len()),
            virtual_work: Vec::with_capacity(times.len()),
            worst: 0.0,
        };
        for &t in &times {
            let state: TaskState = traj.state(t, mode);
            let tau_mb = Multibody.torques(model, &mut ws, &state)?;
            let tau_vw = virtual_work::inverse_dynamics(model, &state)?;
            out.worst = out.worst.max(relative_difference(&tau_mb, &tau_vw));
            out.times.push(t);
            out.multibody.push(tau_mb);
            out.virtual_work.push(tau_vw);
        }
        Ok(out)
    }

    /// The comparison as CSV: t and both torque triples (N·m), one row per time.
    pub fn to_csv(&self) -> String {
        let mut csv = String::from("t,tau1_multibody,tau2_multibody,tau3_multibody,tau1_virtual_work,tau2_virtual_work,tau3_virtual_work\n");
        for ((t, mb), vw) in self
            .times
            .iter()
            .zip(&self.multibody)
            .zip(&self.virtual_work)
        {
            csv.push_str(&format!(
                "{t},{},{},{},{},{},{}\n",
                mb.x, mb.y, mb.z, vw.x, vw.y, vw.z
            ));
        }
        csv
    }
}
