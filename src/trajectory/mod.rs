//! Trajectory design: rest-to-rest motions of the task coordinates x = (O7z, ψx, ψy) through
//! timed waypoints, the trajectory file, and a dense workspace check.
//!
//! # Blend
//!
//! Between consecutive waypoints (t_k, x_k) and (t_k+1, x_k+1) every coordinate follows the
//! 7th-order (septic) rest-to-rest polynomial
//!
//! ```text
//!   x(t) = x_k + (x_k+1 − x_k)·s(τ),   τ = (t − t_k)/T,   T = t_k+1 − t_k
//!   s(τ)   = 35τ⁴ − 84τ⁵ + 70τ⁶ − 20τ⁷
//!   s'(τ)  = 140 τ³ (1 − τ)³
//!   s''(τ) = 420 τ² (1 − τ)² (1 − 2τ)
//!   s'''(τ)= 840 τ (1 − τ) (1 − 5τ + 5τ²)
//! ```
//!
//! s is the unique septic with s(0) = 0, s(1) = 1 and s', s'', s''' zero at both ends, so
//! the motion stops at every waypoint with zero velocity, acceleration and jerk: x, ẋ, ẍ and
//! the jerk are continuous everywhere (jerk-continuous), and the ends are at rest. Because
//! s' ≥ 0, each coordinate moves monotonically from x_k to x_k+1: the path in task space is
//! exactly the polyline of the waypoints (no overshoot), so a trajectory whose waypoints and
//! straight connections lie in the workspace stays in it. Before the first waypoint and after
//! the last the platform rests at the end waypoint. A waypoint repeated with a later time is
//! a hold. (A globally smooth spline that flies through the waypoints would give shorter
//! motions, but it overshoots between waypoints; the stop-at-every-waypoint motion is the one
//! test rigs use and is what the analysis of a given pose sequence expects.)
//!
//! Peak values per segment of length T and step Δx: |ẋ| ≤ 2.1875 |Δx|/T (at τ = ½),
//! |ẍ| ≤ 7.513 |Δx|/T², |jerk| ≤ 52.5 |Δx|/T³.
//!
//! # Trajectory file (TOML)
//!
//! The section below is the user-facing description of the format.
//!
//! ```text
//! ## Trajectory files
//!
//! A trajectory is a TOML file of timed waypoints of the task coordinates
//! x = (O7z, ψx, ψy). Like every rrs3 file it is SI: seconds, metres, radians.
//!
//!     # optional: a one-line description, shown in reports
//!     description = "heave and tilt"
//!     # optional: working mode of the legs (three letters 'o'/'i'; default "ooo")
//!     mode = "ooo"
//!
//!     [[waypoint]]
//!     t = 0.0          # time (s)
//!     z = 0.9          # O7z, platform centre height above the base (m)
//!     psi_x = 0.0      # ψx, rotation about the base x axis (rad)
//!     psi_y = 0.0      # ψy, rotation about the y axis (rad)
//!
//!     [[waypoint]]
//!     t = 1.5
//!     z = 1.0
//!     psi_x = 0.2618   # 15°
//!     psi_y = 0.0
//!
//! Rules: at least two [[waypoint]] tables; every value a finite number; times strictly
//! increasing (repeat a waypoint at a later time to hold still); no other keys. The
//! platform stops at every waypoint: between two waypoints each coordinate follows the
//! 7th-order rest-to-rest polynomial s(τ) = 35τ⁴ − 84τ⁵ + 70τ⁶ − 20τ⁷, τ = (t − t_k)/T,
//! so position, velocity, acceleration and jerk are continuous and the path is the straight
//! line between the waypoints. ψz, O7x and O7y follow from the constraints. Before use the
//! trajectory is sampled densely and rejected, with the time and the leg, if any pose is
//! out of reach, closer to a leg singularity than |sin(φ − θ)| = 0.2, or closer to a
//! parallel (platform) singularity than an inverse condition number of 0.05.
//! ```
//!
//! Errors are one line naming the file, the line and the waypoint (1-based), e.g.
//! `traj.toml, line 14: waypoint 3: t = 1 s is not after waypoint 2 (t = 2 s)`.

pub mod samples;

use std::fmt;
use std::path::Path;

use nalgebra::Vector3;
use serde::{Deserialize, Serialize};
use thiserror::Error;

use crate::dynamics::TaskState;
use crate::kinematics::inverse::{solve_leg, IkSolution, WorkingMode};
use crate::kinematics::singularity::singularity_measures;
use crate::model::Model;
use crate::pose::Pose;

/// The default trajectory (9 s, 8 waypoints, heave and both tilts), as TOML.
pub const DEFAULT_TRAJECTORY_TOML: &str = include_str!("default_trajectory.toml");

/// Default lower bound of |sin(φ_i − θ_i)| along a trajectory: below it a leg is too close to
/// a serial singularity (stretched or folded; 0.2 is 11.5° from it).
pub const MIN_ELBOW_SINE: f64 = 0.2;

/// Default lower bound of the parallel-singularity measure along a trajectory (the inverse
/// condition number of the normalised constraint Jacobian, see
/// [`crate::kinematics::singularity`]): below it the platform is close to gaining freedom
/// with the actuators locked. On the default model in mode "ooo" it falls below 0.05 only
/// around 30° of combined tilt; the default trajectory keeps it above 0.19.
pub const MIN_PARALLEL_MEASURE: f64 = 0.05;

/// A trajectory that cannot be used.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum TrajectoryError {
    /// The file could not be read.
    #[error("{source_name}: cannot read trajectory file: {message}")]
    Io {
        /// File name.
        source_name: String,
        /// Operating-system message.
        message: String,
    },
    /// Malformed TOML, or a key unknown, missing or of the wrong type.
    #[error("{source_name}{}: {message}", line_suffix(*line))]
    Parse {
        /// File name.
        source_name: String,
        /// 1-based line, when known.
        line: Option<usize>,
        /// What the parser found.
        message: String,
    },
    /// Fewer than two waypoints.
    #[error("{source_name}: a trajectory needs at least 2 waypoints, found {count}")]
    TooFewWaypoints {
        /// File name.
        source_name: String,
        /// Number of waypoints found.
        count: usize,
    },
    /// A waypoint breaks a rule.
    #[error("{source_name}{}: waypoint {waypoint}: {why}", line_suffix(*line))]
    InvalidWaypoint {
        /// File name.
        source_name: String,
        /// 1-based line of the waypoint, when known.
        line: Option<usize>,
        /// 1-based index of the waypoint.
        waypoint: usize,
        /// The rule it breaks, with the numbers.
        why: String,
    },
    /// The `mode` key is not a working mode.
    #[error("{source_name}: mode: {message}")]
    BadMode {
        /// File name.
        source_name: String,
        /// Why.
        message: String,
    },
    /// The sampling step of a check is not a positive finite number.
    #[error("sampling step dt = {dt} s must be a finite number > 0")]
    BadStep {
        /// The step given (s).
        dt: f64,
    },
    /// A pose of the trajectory cannot be reached.
    #[error("trajectory leaves the workspace at t = {t:.4} s (x = ({:.4} m, {:.3}°, {:.3}°)): {why}", .x[0], .x[1].to_degrees(), .x[2].to_degrees())]
    OutOfWorkspace {
        /// Time (s).
        t: f64,
        /// Task coordinates there (m, rad, rad).
        x: [f64; 3],
        /// Leg that cannot reach (1-based), if the failure is a leg's.
        leg: Option<usize>,
        /// The kinematic error, one line.
        why: String,
    },
    /// A leg comes closer to a serial singularity than allowed.
    #[error("trajectory comes too close to a leg singularity at t = {t:.4} s (x = ({:.4} m, {:.3}°, {:.3}°)): leg {leg} {} with |sin(phi - theta)| = {elbow_sine:.4} < {threshold}", .x[0], .x[1].to_degrees(), .x[2].to_degrees(), if *stretched { "nearly stretched" } else { "nearly folded" })]
    LegSingular {
        /// Time (s).
        t: f64,
        /// Task coordinates there (m, rad, rad).
        x: [f64; 3],
        /// Leg (1-based).
        leg: usize,
        /// |sin(φ − θ)| of the leg there.
        elbow_sine: f64,
        /// The threshold it fell below.
        threshold: f64,
        /// True when the links are nearly aligned (cos(φ − θ) > 0), false when folded.
        stretched: bool,
    },
    /// The platform comes closer to a parallel singularity than allowed.
    #[error("trajectory comes too close to a parallel (platform) singularity at t = {t:.4} s (x = ({:.4} m, {:.3}°, {:.3}°)): measure 1/cond = {measure:.4} < {threshold}", .x[0], .x[1].to_degrees(), .x[2].to_degrees())]
    ParallelSingular {
        /// Time (s).
        t: f64,
        /// Task coordinates there (m, rad, rad).
        x: [f64; 3],
        /// The parallel measure there.
        measure: f64,
        /// The threshold it fell below.
        threshold: f64,
    },
    /// A joint limit of the model's `[limits]` section is broken.
    #[error("trajectory breaks the {limit} limit at t = {t:.4} s (x = ({:.4} m, {:.3}°, {:.3}°)): leg {leg} has {limit} = {value:.6} rad outside [{}, {}] rad", .x[0], .x[1].to_degrees(), .x[2].to_degrees(), .range[0], .range[1])]
    LimitBroken {
        /// Time (s).
        t: f64,
        /// Task coordinates there (m, rad, rad).
        x: [f64; 3],
        /// Leg (1-based).
        leg: usize,
        /// "theta", "elbow" or "sphere_cone".
        limit: &'static str,
        /// The joint angle there (rad).
        value: f64,
        /// The allowed range (rad).
        range: [f64; 2],
    },
    /// The limits of the model cannot be evaluated (the home pose of a `"home"` socket axis).
    #[error("joint limits: {0}")]
    Limits(String),
}

fn line_suffix(line: Option<usize>) -> String {
    line.map(|l| format!(", line {l}")).unwrap_or_default()
}

/// A waypoint: time (s) and task coordinates x = (O7z, ψx, ψy) (m, rad, rad).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Waypoint {
    /// Time (s).
    pub t: f64,
    /// x = (O7z, ψx, ψy) (m, rad, rad).
    pub x: Vector3<f64>,
}

impl Waypoint {
    /// A waypoint at time `t` (s) with O7z = `z` (m), ψx, ψy (rad).
    pub fn new(t: f64, z: f64, psi_x: f64, psi_y: f64) -> Waypoint {
        Waypoint {
            t,
            x: Vector3::new(z, psi_x, psi_y),
        }
    }
}

/// The task-space motion at one instant: x and its first three time derivatives.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrajectoryPoint {
    /// Time (s).
    pub t: f64,
    /// x = (O7z, ψx, ψy) (m, rad, rad).
    pub x: Vector3<f64>,
    /// ẋ (m/s, rad/s, rad/s).
    pub x_dot: Vector3<f64>,
    /// ẍ (m/s², rad/s², rad/s²).
    pub x_ddot: Vector3<f64>,
    /// Jerk d³x/dt³ (m/s³, rad/s³, rad/s³).
    pub x_jerk: Vector3<f64>,
}

impl TrajectoryPoint {
    /// The task state (x, ẋ, ẍ) of this point in working mode `mode`.
    pub fn state(&self, mode: WorkingMode) -> TaskState {
        TaskState {
            x: self.x,
            x_dot: self.x_dot,
            x_ddot: self.x_ddot,
            mode,
        }
    }
}

/// One rest-to-rest segment, precomputed for evaluation.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Segment {
    /// Start time (s).
    t0: f64,
    /// 1/T (1/s).
    inv_t: f64,
    /// Start position.
    x0: Vector3<f64>,
    /// Step x_k+1 − x_k.
    dx: Vector3<f64>,
}

/// A validated rest-to-rest trajectory through timed waypoints (see the module docs).
/// Evaluation ([`Trajectory::eval`]) allocates nothing.
#[derive(Debug, Clone, PartialEq)]
pub struct Trajectory {
    waypoints: Vec<Waypoint>,
    /// Waypoint times, apart for a cache-friendly search.
    times: Vec<f64>,
    segments: Vec<Segment>,
    mode: Option<WorkingMode>,
    description: Option<String>,
}

/// The file form of a trajectory.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct TrajectoryFile {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    description: Option<String>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    mode: Option<String>,
    #[serde(default, rename = "waypoint")]
    waypoints: Vec<toml::Spanned<WaypointFile>>,
}

#[derive(Debug, Clone, Copy, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct WaypointFile {
    t: f64,
    z: f64,
    psi_x: f64,
    psi_y: f64,
}

impl Default for Trajectory {
    /// The embedded default trajectory ([`DEFAULT_TRAJECTORY_TOML`]).
    fn default() -> Self {
        Trajectory::from_toml_str(DEFAULT_TRAJECTORY_TOML, "<default trajectory>")
            .expect("the embedded default trajectory is valid")
    }
}

impl Trajectory {
    /// A trajectory through `waypoints`; `mode` is the working mode it is meant for, if any.
    /// Errors name `<trajectory>` as the source.
    pub fn new(
        waypoints: Vec<Waypoint>,
        mode: Option<WorkingMode>,
    ) -> Result<Trajectory, TrajectoryError> {
        let lines = vec![None; waypoints.len()];
        Trajectory::build(waypoints, &lines, mode, None, "<trajectory>")
    }

    fn build(
        waypoints: Vec<Waypoint>,
        lines: &[Option<usize>],
        mode: Option<WorkingMode>,
        description: Option<String>,
        source: &str,
    ) -> Result<Trajectory, TrajectoryError> {
        if waypoints.len() < 2 {
            return Err(TrajectoryError::TooFewWaypoints {
                source_name: source.to_string(),
                count: waypoints.len(),
            });
        }
        for (k, w) in waypoints.iter().enumerate() {
            let bad = |why: String| TrajectoryError::InvalidWaypoint {
                source_name: source.to_string(),
                line: lines[k],
                waypoint: k + 1,
                why,
            };
            for (name, v) in [
                ("t", w.t),
                ("z", w.x[0]),
                ("psi_x", w.x[1]),
                ("psi_y", w.x[2]),
            ] {
                if !v.is_finite() {
                    return Err(bad(format!("{name} = {v} is not a finite number")));
                }
            }
            if k > 0 {
                let prev = waypoints[k - 1].t;
                // Require a step that survives the division 1/T (no denormal segments).
                if !(w.t > prev && (w.t - prev) > 1e-12 * w.t.abs().max(1.0)) {
                    return Err(bad(format!(
                        "t = {} s is not after waypoint {k} (t = {prev} s); times must increase strictly",
                        w.t
                    )));
                }
            }
        }
        let segments = waypoints
            .windows(2)
            .map(|w| Segment {
                t0: w[0].t,
                inv_t: 1.0 / (w[1].t - w[0].t),
                x0: w[0].x,
                dx: w[1].x - w[0].x,
            })
            .collect();
        Ok(Trajectory {
            times: waypoints.iter().map(|w| w.t).collect(),
            waypoints,
            segments,
            mode,
            description,
        })
    }

    /// Parses and validates a trajectory from TOML text; `source` names it in errors.
    pub fn from_toml_str(text: &str, source: &str) -> Result<Trajectory, TrajectoryError> {
        let line_of = |offset: usize| text[..offset.min(text.len())].matches('\n').count() + 1;
        let file: TrajectoryFile = toml::from_str(text).map_err(|e| TrajectoryError::Parse {
            source_name: source.to_string(),
            line: e.span().map(|s| line_of(s.start)),
            message: e.message().trim().replace('\n', " "),
        })?;
        let mode = match &file.mode {
            None => None,
            Some(m) => Some(
                m.parse::<WorkingMode>()
                    .map_err(|e| TrajectoryError::BadMode {
                        source_name: source.to_string(),
                        message: e.to_string(),
                    })?,
            ),
        };
        let lines: Vec<Option<usize>> = file
            .waypoints
            .iter()
            .map(|w| Some(line_of(w.span().start)))
            .collect();
        let waypoints = file
            .waypoints
            .iter()
            .map(|w| {
                let w = w.get_ref();
                Waypoint::new(w.t, w.z, w.psi_x, w.psi_y)
            })
            .collect();
        Trajectory::build(waypoints, &lines, mode, file.description, source)
    }

    /// Reads, parses and validates a trajectory file.
    pub fn from_file(path: &Path) -> Result<Trajectory, TrajectoryError> {
        let name = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|e| TrajectoryError::Io {
            source_name: name.clone(),
            message: e.to_string(),
        })?;
        Trajectory::from_toml_str(&text, &name)
    }

    /// The trajectory as TOML text in the file format (SI), readable by
    /// [`Trajectory::from_toml_str`].
    pub fn to_toml(&self) -> String {
        let file = TrajectoryFile {
            description: self.description.clone(),
            mode: self.mode.map(|m| m.to_string()),
            waypoints: self
                .waypoints
                .iter()
                .map(|w| {
                    toml::Spanned::new(
                        0..0,
                        WaypointFile {
                            t: w.t,
                            z: w.x[0],
                            psi_x: w.x[1],
                            psi_y: w.x[2],
                        },
                    )
                })
                .collect(),
        };
        toml::to_string(&file).expect("a trajectory always serializes")
    }

    /// The waypoints, in time order.
    pub fn waypoints(&self) -> &[Waypoint] {
        &self.waypoints
    }

    /// The working mode named by the file, if any.
    pub fn mode(&self) -> Option<WorkingMode> {
        self.mode
    }

    /// The description given in the file, if any.
    pub fn description(&self) -> Option<&str> {
        self.description.as_deref()
    }

    /// Time of the first waypoint (s).
    pub fn start_time(&self) -> f64 {
        self.times[0]
    }

    /// Time of the last waypoint (s).
    pub fn end_time(&self) -> f64 {
        self.times[self.times.len() - 1]
    }

    /// Duration from the first to the last waypoint (s).
    pub fn duration(&self) -> f64 {
        self.end_time() - self.start_time()
    }

    /// x, ẋ, ẍ and jerk at time `t` (s). Outside [start, end] the platform rests at the end
    /// waypoint. No allocation; a binary search over the waypoint times and one septic.
    #[inline]
    pub fn eval(&self, t: f64) -> TrajectoryPoint {
        let n = self.times.len();
        let rest = |x: Vector3<f64>| TrajectoryPoint {
            t,
            x,
            x_dot: Vector3::zeros(),
            x_ddot: Vector3::zeros(),
            x_jerk: Vector3::zeros(),
        };
        if t.is_nan() || t <= self.times[0] {
            return rest(self.waypoints[0].x);
        }
        if t >= self.times[n - 1] {
            return rest(self.waypoints[n - 1].x);
        }
        // times[k] ≤ t < times[k+1]; partition_point ≥ 1 here since t > times[0].
        let k = self.times.partition_point(|&tk| tk <= t) - 1;
        let s = &self.segments[k];
        let tau = (t - s.t0) * s.inv_t;
        let [p, v, a, j] = septic(tau);
        let it = s.inv_t;
        TrajectoryPoint {
            t,
            x: s.x0 + s.dx * p,
            x_dot: s.dx * (v * it),
            x_ddot: s.dx * (a * it * it),
            x_jerk: s.dx * (j * it * it * it),
        }
    }

    /// The task state (x, ẋ, ẍ) at time `t` (s) in working mode `mode`.
    #[inline]
    pub fn state(&self, t: f64, mode: WorkingMode) -> TaskState {
        self.eval(t).state(mode)
    }

    /// `n + 1` equally spaced times from start to end inclusive, with the smallest `n` that
    /// makes the spacing ≤ `dt` (s). `dt` must be positive and finite.
    pub fn sample_times(
        &self,
        dt: f64,
    ) -> Result<impl ExactSizeIterator<Item = f64> + Clone, TrajectoryError> {
        if !(dt.is_finite() && dt > 0.0) {
            return Err(TrajectoryError::BadStep { dt });
        }
        let (t0, d) = (self.start_time(), self.duration());
        // The tolerance keeps duration/dt = 10.000000000000002 from adding a step.
        let n = ((d / dt) * (1.0 - 1e-12)).ceil().max(1.0) as usize;
        Ok((0..n + 1).map(move |k| {
            if k == n {
                t0 + d
            } else {
                t0 + d * (k as f64) / (n as f64)
            }
        }))
    }
}

impl fmt::Display for Trajectory {
    /// A short summary: duration, waypoints and mode.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{} waypoints over {:.3} s",
            self.waypoints.len(),
            self.duration()
        )?;
        if let Some(m) = self.mode {
            write!(f, ", mode {m}")?;
        }
        Ok(())
    }
}

/// s(τ), s'(τ), s''(τ), s'''(τ) of the septic rest-to-rest blend (module docs), τ clamped
/// to [0, 1]. Factored forms: s' = 140 τ³(1−τ)³, s'' = 420 τ²(1−τ)²(1−2τ),
/// s''' = 840 τ(1−τ)(1 − 5τ + 5τ²).
#[inline]
pub fn septic(tau: f64) -> [f64; 4] {
    let t = tau.clamp(0.0, 1.0);
    let u = 1.0 - t;
    let t2 = t * t;
    let tu = t * u;
    // s(τ) = 1 − s(1 − τ): evaluate the polynomial on τ ≤ ½ only, where its terms do not
    // cancel (at τ = 1 the expanded form sums 35 − 84 + 70 − 20 and loses ~6 bits).
    let s = if t <= 0.5 {
        t2 * t2 * (35.0 + t * (-84.0 + t * (70.0 - 20.0 * t)))
    } else {
        let u2 = u * u;
        1.0 - u2 * u2 * (35.0 + u * (-84.0 + u * (70.0 - 20.0 * u)))
    };
    let v = 140.0 * tu * tu * tu;
    let a = 420.0 * tu * tu * (1.0 - 2.0 * t);
    let j = 840.0 * tu * (1.0 - 5.0 * t + 5.0 * t2);
    [s, v, a, j]
}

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
        let mut joints = IkSolution {
            mode,
            theta: [0.0; 3],
            phi: [0.0; 3],
            leg_singular: [false; 3],
        };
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
            let (theta, phi) = leg.get(mode.0[i]);
            (joints.theta[i], joints.phi[i]) = (theta, phi);
            joints.leg_singular[i] = leg.singular();
            let r = &mut report.theta_range[i];
            r[0] = r[0].min(theta);
            r[1] = r[1].max(theta);
        }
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn septic_boundary_values() {
        assert_eq!(septic(0.0), [0.0; 4]);
        let [s, v, a, j] = septic(1.0);
        assert!((s - 1.0).abs() < 1e-15 && v == 0.0 && a == 0.0 && j == 0.0);
        // Expanded polynomial against the factored derivatives at an interior point.
        let t: f64 = 0.3;
        let s_exp = 35.0 * t.powi(4) - 84.0 * t.powi(5) + 70.0 * t.powi(6) - 20.0 * t.powi(7);
        let j_exp = 840.0 * t - 5040.0 * t * t + 8400.0 * t.powi(3) - 4200.0 * t.powi(4);
        let [s, _, _, j] = septic(t);
        assert!((s - s_exp).abs() < 1e-15 && (j - j_exp).abs() < 1e-12);
        // Symmetry s(1 − τ) = 1 − s(τ).
        assert!((septic(0.7)[0] - (1.0 - septic(0.3)[0])).abs() < 1e-15);
    }
}
