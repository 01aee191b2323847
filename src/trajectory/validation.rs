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

/// What the workspace check saw along a trajectory's path.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WorkspaceReport {
    /// Number of poses checked (along the path, see [`validate`]).
    pub samples: usize,
    /// The smallest |sin(φ_i − θ_i)| met, with its time (s) and leg (1-based).
    pub min_elbow_sine: (f64, f64, usize),
    /// The smallest parallel-singularity measure met, with its time (s).
    pub min_parallel: (f64, f64),
    /// Per leg, the range [min, max] of θ_i met in the working mode (rad).
    pub theta_range: [[f64; 2]; 3],
}

/// Largest step in O7z between two poses checked along a path (m).
pub const CHECK_STEP_Z: f64 = 5e-4;
/// Largest step in ψx or ψy between two poses checked along a path (rad, 0.05°).
pub const CHECK_STEP_PSI: f64 = 8.7e-4;
/// Most poses one workspace check examines.
pub const MAX_CHECKS: usize = 20_000_000;

/// The number of steps of one straight segment from `a` to `b` of the path: the smallest
/// that keeps every step within [`CHECK_STEP_Z`] and [`CHECK_STEP_PSI`], at least 1.
fn segment_steps(dx: &nalgebra::Vector3<f64>) -> f64 {
    (dx[0].abs() / CHECK_STEP_Z)
        .max(dx[1].abs() / CHECK_STEP_PSI)
        .max(dx[2].abs() / CHECK_STEP_PSI)
        .ceil()
        .max(1.0)
}

/// The time in [t0, t1] at which the septic blend of a segment has covered the fraction `s`
/// of it (s is monotone in time: bisection to the last bit).
fn time_at_fraction(t0: f64, t1: f64, s: f64) -> f64 {
    if s <= 0.0 {
        return t0;
    }
    if s >= 1.0 {
        return t1;
    }
    let (mut lo, mut hi) = (0.0f64, 1.0f64);
    for _ in 0..60 {
        let mid = 0.5 * (lo + hi);
        if super::septic(mid)[0] < s {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    t0 + (t1 - t0) * 0.5 * (lo + hi)
}

/// Checks the trajectory's path against the workspace of `model` in working mode `mode`:
/// every pose must be reachable by inverse kinematics, every leg must keep
/// |sin(φ − θ)| ≥ [`MIN_ELBOW_SINE`] (serial singularity), and the platform's parallel
/// measure must stay ≥ [`MIN_PARALLEL_MEASURE`]. The path is the polyline of the waypoints
/// (module docs of [`super`]), so poses are checked along it in the path parameter, not in
/// time: each segment is cut into steps of at most [`CHECK_STEP_Z`] in height and
/// [`CHECK_STEP_PSI`] in each tilt, whatever its duration, so a motion of 3 ms is checked as
/// densely as the same motion over an hour. The first failure is returned with its time (the
/// instant the blend reaches that pose) and leg.
pub fn validate(
    model: &Model,
    trajectory: &Trajectory,
    mode: WorkingMode,
) -> Result<WorkspaceReport, TrajectoryError> {
    validate_with(model, trajectory, mode, &WorkspaceLimits::default())
}

/// [`validate`] with explicit thresholds.
pub fn validate_with(
    model: &Model,
    trajectory: &Trajectory,
    mode: WorkingMode,
    limits: &WorkspaceLimits,
) -> Result<WorkspaceReport, TrajectoryError> {
    let waypoints = trajectory.waypoints();
    let fourier = trajectory.fourier_series();
    // A Fourier trajectory is checked in time, at a step that moves no coordinate by more
    // than the path steps (from the bound of its speeds).
    let fourier_steps = fourier.map(|f| {
        let v = f.speed_bound() * f.duration;
        (v[0] / CHECK_STEP_Z)
            .max(v[1] / CHECK_STEP_PSI)
            .max(v[2] / CHECK_STEP_PSI)
            .ceil()
            .max(1.0)
    });
    // The work is bounded before it starts.
    let checks: f64 = if let Some(n) = fourier_steps {
        1.0 + n
    } else {
        1.0 + waypoints
            .windows(2)
            .map(|w| segment_steps(&(w[1].x - w[0].x)))
            .sum::<f64>()
    };
    if checks.is_nan() || checks > MAX_CHECKS as f64 {
        return Err(TrajectoryError::TooManyChecks {
            checks,
            limit: MAX_CHECKS,
        });
    }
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
                .map_err(|e| TrajectoryError::Limits(Box::new(e)))?,
        )
    };
    let lc = limit_check.as_ref();
    check_pose(
        model,
        mode,
        limits,
        lc,
        &mut report,
        waypoints[0].x,
        &|| waypoints[0].t,
    )?;
    if let (Some(f), Some(n)) = (fourier, fourier_steps) {
        let n = n as usize;
        for j in 1..=n {
            let t = f.start + f.duration * j as f64 / n as f64;
            let x = trajectory.eval(t).x;
            check_pose(model, mode, limits, lc, &mut report, x, &|| t)?;
        }
        return Ok(report);
    }
    for w in waypoints.windows(2) {
        let dx = w[1].x - w[0].x;
        let n = segment_steps(&dx) as usize;
        for j in 1..=n {
            let s = j as f64 / n as f64;
            let x = if j == n { w[1].x } else { w[0].x + dx * s };
            check_pose(model, mode, limits, lc, &mut report, x, &|| {
                time_at_fraction(w[0].t, w[1].t, s)
            })?;
        }
    }
    Ok(report)
}

/// Checks one pose `x` of the path (see [`validate`]); `time` gives its instant, computed
/// only for a failure or a new extreme.
fn check_pose(
    model: &Model,
    mode: WorkingMode,
    limits: &WorkspaceLimits,
    limit_check: Option<&crate::workspace::Evaluator>,
    report: &mut WorkspaceReport,
    x: nalgebra::Vector3<f64>,
    time: &dyn Fn() -> f64,
) -> Result<(), TrajectoryError> {
    let xa = [x[0], x[1], x[2]];
    let pose = Pose::new(model, x[0], x[1], x[2]).map_err(|e| TrajectoryError::OutOfWorkspace {
        t: time(),
        x: xa,
        leg: None,
        error: e,
    })?;
    let s = pose.sphere_centres();
    let mut legs = [LegSolutions::default(); 3];
    for (i, s_i) in s.iter().enumerate() {
        let leg = solve_leg(model, i, s_i).map_err(|e| TrajectoryError::OutOfWorkspace {
            t: time(),
            x: xa,
            leg: Some(i + 1),
            error: e,
        })?;
        if leg.elbow_sine < limits.min_elbow_sine {
            let (theta, phi) = leg.get(mode.0[i]);
            return Err(TrajectoryError::LegSingular {
                t: time(),
                x: xa,
                leg: i + 1,
                elbow_sine: leg.elbow_sine,
                threshold: limits.min_elbow_sine,
                stretched: (phi - theta).cos() > 0.0,
            });
        }
        if leg.elbow_sine < report.min_elbow_sine.0 {
            report.min_elbow_sine = (leg.elbow_sine, time(), i + 1);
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
            t: time(),
            x: xa,
            measure,
            threshold: limits.min_parallel,
        });
    }
    if let Some(b) = limit_check.and_then(|ev| ev.limit_breach(&pose, &joints)) {
        return Err(TrajectoryError::LimitBroken {
            t: time(),
            x: xa,
            leg: b.leg,
            limit: b.limit,
            value: b.value,
            range: b.range,
        });
    }
    if measure < report.min_parallel.0 {
        report.min_parallel = (measure, time());
    }
    report.samples += 1;
    Ok(())
}
