//! The dense workspace check of a trajectory: every sampled pose reachable in the working
//! mode, away from serial and parallel singularities.

use super::{Trajectory, TrajectoryError};
use crate::kinematics::inverse::{configuration_of_mode, solve_leg, LegSolutions, WorkingMode};
use crate::kinematics::singularity::singularity_measures;
use crate::model::Model;
use crate::pose::Pose;

/// Default lower bound of |sin(φ_i − θ_i)| along a trajectory: below it a leg is too close to
/// a serial singularity (stretched or folded; 0.2 is 11.5° from it).
pub const MIN_ELBOW_SINE: f64 = 0.2;

/// Default lower bound of the parallel-singularity measure along a trajectory (the inverse
/// condition number of the normalised constraint Jacobian, see
/// [`crate::kinematics::singularity`]): below it the platform is close to gaining freedom
/// with the actuators locked. On the default model in mode "ooo" it falls below 0.05 only
/// around 30° of combined tilt; the default trajectory keeps it above 0.19.
pub const MIN_PARALLEL_MEASURE: f64 = 0.05;

/// Thresholds of the workspace check.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WorkspaceLimits {
    /// Smallest allowed |sin(φ_i − θ_i)| of any leg (default [`MIN_ELBOW_SINE`]).
    pub min_elbow_sine: f64,
    /// Smallest allowed parallel-singularity measure (default [`MIN_PARALLEL_MEASURE`]).
    pub min_parallel: f64,
}

impl Default for WorkspaceLimits {
    fn default() -> Self {
        WorkspaceLimits {
            min_elbow_sine: MIN_ELBOW_SINE,
            min_parallel: MIN_PARALLEL_MEASURE,
        }
    }
}

/// What the workspace check saw along a trajectory.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WorkspaceReport {
    /// Number of poses checked.
    pub samples: usize,
    /// The smallest |sin(φ_i − θ_i)| met, with its time (s) and leg (1-based).
    pub min_elbow_sine: (f64, f64, usize),
    /// The smallest parallel-singularity measure met, with its time (s).
    pub min_parallel: (f64, f64),
    /// Per leg, the range [min, max] of θ_i met in the working mode (rad).
    pub theta_range: [[f64; 2]; 3],
}

/// Samples the trajectory every ≤ `dt` seconds (and at every waypoint) and checks each pose in
/// working mode `mode` against the workspace of `model`: it must be reachable by inverse
/// kinematics, every leg must keep |sin(φ − θ)| ≥ [`MIN_ELBOW_SINE`] (serial singularity),
/// and the platform's parallel measure must stay ≥ [`MIN_PARALLEL_MEASURE`]. The first
/// failure is returned with its time (and leg).
pub fn validate(
    model: &Model,
    trajectory: &Trajectory,
    mode: WorkingMode,
    dt: f64,
) -> Result<WorkspaceReport, TrajectoryError> {
    validate_with(model, trajectory, mode, dt, &WorkspaceLimits::default())
}

/// [`validate`] with explicit thresholds.
pub fn validate_with(
    model: &Model,
    trajectory: &Trajectory,
    mode: WorkingMode,
    dt: f64,
    limits: &WorkspaceLimits,
) -> Result<WorkspaceReport, TrajectoryError> {
    // Waypoint times are sampled too (they are the extremes of each straight segment), in
    // time order so that the first failure reported is the earliest one.
    let mut times: Vec<f64> = trajectory.sample_times(dt)?.collect();
    times.extend(trajectory.waypoints().iter().map(|w| w.t));
    times.sort_by(f64::total_cmp);
    times.dedup();
    let mut report = WorkspaceReport {
        samples: 0,
        min_elbow_sine: (f64::INFINITY, trajectory.start_time(), 1),
        min_parallel: (f64::INFINITY, trajectory.start_time()),
        theta_range: [[f64::INFINITY, f64::NEG_INFINITY]; 3],
    };
    // The joint limits of the model, if any (checked after the singularity measures).
    let limit_check = if model.limits().is_empty() {
        None
    } else {
        Some(
            crate::workspace::Evaluator::limits_only(model, mode)
                .map_err(|e| TrajectoryError::Limits(e.to_string()))?,
        )
    };
    for t in times {
        let x = trajectory.eval(t).x;
        let xa = [x[0], x[1], x[2]];
        let pose =
            Pose::new(model, x[0], x[1], x[2]).map_err(|e| TrajectoryError::OutOfWorkspace {
                t,
                x: xa,
                leg: None,
                why: e.to_string(),
            })?;
        let s = pose.sphere_centres();
        let mut legs = [LegSolutions::default(); 3];
        for (i, s_i) in s.iter().enumerate() {
            let leg = solve_leg(model, i, s_i).map_err(|e| TrajectoryError::OutOfWorkspace {
                t,
                x: xa,
                leg: Some(i + 1),
                why: e.to_string(),
            })?;
            if leg.elbow_sine < limits.min_elbow_sine {
                let (theta, phi) = leg.get(mode.0[i]);
                return Err(TrajectoryError::LegSingular {
                    t,
                    x: xa,
                    leg: i + 1,
                    elbow_sine: leg.elbow_sine,
                    threshold: limits.min_elbow_sine,
                    stretched: (phi - theta).cos() > 0.0,
                });
            }
            if leg.elbow_sine < report.min_elbow_sine.0 {
                report.min_elbow_sine = (leg.elbow_sine, t, i + 1);
            }
            let (theta, _) = leg.get(mode.0[i]);
            legs[i] = leg;
            let r = &mut report.theta_range[i];
            r[0] = r[0].min(theta);
            r[1] = r[1].max(theta);
        }
        let joints = configuration_of_mode(&legs, mode);
        let measure = singularity_measures(model, &pose, &joints).parallel;
        if measure.is_nan() || measure < limits.min_parallel {
            return Err(TrajectoryError::ParallelSingular {
                t,
                x: xa,
                measure,
                threshold: limits.min_parallel,
            });
        }
        if let Some(b) = limit_check
            .as_ref()
            .and_then(|ev| ev.limit_breach(&pose, &joints))
        {
            return Err(TrajectoryError::LimitBroken {
                t,
                x: xa,
                leg: b.leg,
                limit: b.limit,
                value: b.value,
                range: b.range,
            });
        }
        if measure < report.min_parallel.0 {
            report.min_parallel = (measure, t);
        }
        report.samples += 1;
    }
    Ok(report)
}
