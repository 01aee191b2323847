//! The analysis of one trajectory that `rrs3 trajectory` and the paper show: the validated,
//! sampled trajectory with its drive sizing, and the mechanism's configuration at its key
//! frames (the reports render them).

use nalgebra::Vector3;

use crate::kinematics::inverse::inverse_kinematics_mode;
use crate::state::{Configuration, WorkingMode};
use crate::trajectory::samples::{sample_trajectory, Sample, SampleError};
use crate::trajectory::sizing::{drive_sizing, DriveSizing};
use crate::trajectory::{validate, Trajectory, TrajectoryError};
use crate::{KinematicsError, Model, Pose};

/// The configuration of task coordinates x = (O7z, ψx, ψy) (m, rad, rad) in working mode
/// `mode`, by inverse kinematics.
pub fn configuration_at(
    model: &Model,
    x: &Vector3<f64>,
    mode: WorkingMode,
) -> Result<Configuration, KinematicsError> {
    let pose = Pose::new(model, x[0], x[1], x[2])?;
    let joints = inverse_kinematics_mode(model, &pose, mode)?;
    Ok(Configuration::new(joints, pose))
}

/// Most key frames of a trajectory; longer trajectories show an even selection of waypoints.
pub const MAX_KEY_FRAMES: usize = 24;

/// The configurations of a trajectory at (a selection of) its waypoints.
#[derive(Debug, Clone, PartialEq)]
pub struct KeyFrames {
    /// The number of waypoints of the trajectory.
    pub waypoints: usize,
    /// At most [`MAX_KEY_FRAMES`] waypoints, evenly chosen, first and last included: the
    /// time (s) and the configuration there.
    pub frames: Vec<(f64, Configuration)>,
}

impl KeyFrames {
    /// The key frames of `trajectory` in working mode `mode`.
    pub fn of(
        model: &Model,
        trajectory: &Trajectory,
        mode: WorkingMode,
    ) -> Result<KeyFrames, KinematicsError> {
        let all = trajectory.waypoints();
        let n = all.len().min(MAX_KEY_FRAMES);
        // n ≥ 2 waypoints (a trajectory has at least two): the first, the last and evenly
        // spaced ones between.
        let frames = (0..n)
            .map(|k| all[k * (all.len() - 1) / (n - 1).max(1)])
            .map(|w| Ok((w.t, configuration_at(model, &w.x, mode)?)))
            .collect::<Result<_, KinematicsError>>()?;
        Ok(KeyFrames {
            waypoints: all.len(),
            frames,
        })
    }
}

/// A validated trajectory sampled and analysed at every sample, with the sizing of the drives
/// when the model has them.
#[derive(Debug, Clone)]
pub struct TrajectoryAnalysis {
    /// Every sample: kinematics, torques by two methods, energies, singularity measures.
    pub samples: Vec<Sample>,
    /// The operating points of each drive against its limits (`[actuator]` models only).
    pub sizing: Option<[DriveSizing; 3]>,
}

impl TrajectoryAnalysis {
    /// Validates `trajectory` in working mode `mode` ([`validate`]) and samples it at
    /// `rate_hz` (Hz).
    pub fn of(
        model: &Model,
        trajectory: &Trajectory,
        mode: WorkingMode,
        rate_hz: f64,
    ) -> Result<TrajectoryAnalysis, TrajectoryAnalysisError> {
        validate(model, trajectory, mode)?;
        trajectory.sample_times(1.0 / rate_hz).map(drop)?;
        let samples = sample_trajectory(model, trajectory, mode, rate_hz)?;
        let sizing = model.actuator().map(|a| drive_sizing(a, &samples));
        Ok(TrajectoryAnalysis { samples, sizing })
    }

    /// The samples of `trajectory` at `rate_hz` (Hz) without the validation (a trajectory
    /// shown as it is, e.g. by the 3-D viewer). A rate that gives no valid sampling (too
    /// many samples, [`Trajectory::sample_times`]) is [`TrajectoryAnalysisError::Invalid`].
    pub fn samples(
        model: &Model,
        trajectory: &Trajectory,
        mode: WorkingMode,
        rate_hz: f64,
    ) -> Result<Vec<Sample>, TrajectoryAnalysisError> {
        trajectory.sample_times(1.0 / rate_hz).map(drop)?;
        Ok(sample_trajectory(model, trajectory, mode, rate_hz)?)
    }
}

/// Why a trajectory cannot be analysed: it leaves the workspace or comes too close to a
/// singularity ([`validate`]), or a sample fails. The message is the cause's.
#[derive(Debug, Clone, thiserror::Error)]
pub enum TrajectoryAnalysisError {
    /// The validation.
    #[error(transparent)]
    Invalid(#[from] TrajectoryError),
    /// The sampling.
    #[error(transparent)]
    Sampling(#[from] SampleError),
}
