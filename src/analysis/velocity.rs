//! The velocity and acceleration analysis of one configuration, as `rrs3 velocity` shows it:
//! task → joint from task rates, or joint → task from actuator rates (then every other rate
//! from the task rates found), with the singularity measures.

use nalgebra::Vector3;

use crate::error::SingularityKind;
use crate::kinematics::acceleration::task_accelerations;
use crate::kinematics::singularity::SingularityMeasures;
use crate::kinematics::velocity::{KinematicState, LegConstraints, Motion};
use crate::state::JointConfiguration;
use crate::{KinematicsError, Model, Pose};

/// The rates an analysis starts from.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum RatesGiven {
    /// Task rates ẋ and accelerations ẍ (m/s, rad/s; m/s², rad/s²).
    Task {
        /// ẋ.
        x_dot: Vector3<f64>,
        /// ẍ.
        x_ddot: Vector3<f64>,
    },
    /// Actuator rates θ̇ and accelerations θ̈ (rad/s, rad/s²).
    Joint {
        /// θ̇.
        theta_dot: Vector3<f64>,
        /// θ̈.
        theta_ddot: Vector3<f64>,
    },
}

/// Why a velocity analysis cannot be made; each wraps the kinematic error of its map.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum VelocityError {
    /// The joint → task map (a parallel singularity, non-finite rates).
    #[error("joint -> task map at this pose: {0}")]
    JointToTask(#[source] KinematicsError),
    /// The task → joint map (a serial singularity from task rates, a parallel one).
    #[error("task -> joint map at this pose: {0}")]
    TaskToJoint(#[source] KinematicsError),
}

/// The rates and accelerations of one configuration.
#[derive(Debug, Clone, PartialEq)]
pub struct VelocityAnalysis {
    /// Task rates ẋ (m/s, rad/s).
    pub x_dot: Vector3<f64>,
    /// Task accelerations ẍ (m/s², rad/s²).
    pub x_ddot: Vector3<f64>,
    /// Every joint and body rate from ẋ, ẍ; `None` when the rates were the actuators' and a
    /// leg is at a serial singularity (ẋ, ẍ are defined, the maps from them are not).
    pub motion: Option<Motion>,
    /// The singularity measures of the configuration.
    pub measures: SingularityMeasures,
}

impl VelocityAnalysis {
    /// The analysis of `joints` at `pose` from the rates `given`.
    pub fn new(
        model: &Model,
        pose: &Pose,
        joints: &JointConfiguration,
        given: &RatesGiven,
    ) -> Result<VelocityAnalysis, VelocityError> {
        let measures =
            SingularityMeasures::from_constraints(model, &LegConstraints::new(model, pose, joints));
        let (x_dot, x_ddot) = match *given {
            RatesGiven::Task { x_dot, x_ddot } => (x_dot, x_ddot),
            RatesGiven::Joint {
                theta_dot,
                theta_ddot,
            } => task_accelerations(model, pose, joints, &theta_dot, &theta_ddot)
                .map_err(VelocityError::JointToTask)?,
        };
        let from_joints = matches!(given, RatesGiven::Joint { .. });
        let motion = match KinematicState::new(model, pose, joints, &x_dot) {
            Ok(state) => Some(state.motion(&x_ddot)),
            Err(KinematicsError::Singular {
                kind: SingularityKind::Serial,
                ..
            }) if from_joints => None,
            Err(e) => return Err(VelocityError::TaskToJoint(e)),
        };
        Ok(VelocityAnalysis {
            x_dot,
            x_ddot,
            motion,
            measures,
        })
    }
}
