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
//! Rules: at least two [[waypoint]] tables; every value a finite number; times increasing,
//! each segment lasting at least 1e-9 s (or 1e-12 of |t| for very large times; repeat a
//! waypoint at a later time to hold still); no other keys. The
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

pub mod blend;
mod file;
pub mod fourier;
pub mod samples;
pub mod sizing;
pub mod validation;

pub use blend::septic;
pub use fourier::{FourierSeries, MAX_HARMONICS};
pub use validation::{
    validate, validate_with, WorkspaceLimits, WorkspaceReport, MIN_ELBOW_SINE, MIN_PARALLEL_MEASURE,
};

use std::fmt;

use nalgebra::Vector3;
use thiserror::Error;

use crate::dynamics::TaskState;
use crate::error::{num, KinematicsError};
use crate::kinematics::inverse::WorkingMode;

/// Shortest segment between two waypoints (s); see [`min_segment`].
pub const MIN_SEGMENT: f64 = 1e-9;

/// Most samples of a trajectory analysed or simulated at once (1000 s at 1 kHz): each sample
/// holds about 0.5 kB of results and 0.6 kB of CSV.
pub const MAX_SAMPLES: usize = 1_000_000;

/// The default trajectory (9 s, 8 waypoints, heave and both tilts), as TOML.
pub const DEFAULT_TRAJECTORY_TOML: &str = include_str!("default_trajectory.toml");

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
    /// A `kind = "fourier"` trajectory breaks a rule.
    #[error("{source_name}{}: fourier: {why}", line_suffix(*line))]
    InvalidFourier {
        /// File name.
        source_name: String,
        /// 1-based line of the offending key or harmonic, when known.
        line: Option<usize>,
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
    /// Sampling the trajectory at the step asked for would take more samples than allowed.
    #[error("{} s sampled every {} s is {samples:.4e} samples, more than the limit of {limit} (sample less often or shorten the trajectory)", crate::error::num(*duration), crate::error::num(*dt))]
    TooManySamples {
        /// Duration of the trajectory (s).
        duration: f64,
        /// The step asked for (s).
        dt: f64,
        /// The number of samples it takes.
        samples: f64,
        /// [`MAX_SAMPLES`].
        limit: usize,
    },
    /// The workspace check would take more poses than allowed.
    #[error("the path of the trajectory needs {checks:.4e} workspace checks, more than the limit of {limit}")]
    TooManyChecks {
        /// The number of poses the check would examine.
        checks: f64,
        /// The limit.
        limit: usize,
    },
    /// A pose of the trajectory cannot be reached.
    #[error("trajectory leaves the workspace at t = {t:.4} s (x = ({:.4} m, {:.3}°, {:.3}°)): {error}", .x[0], .x[1].to_degrees(), .x[2].to_degrees())]
    OutOfWorkspace {
        /// Time (s).
        t: f64,
        /// Task coordinates there (m, rad, rad).
        x: [f64; 3],
        /// Leg that cannot reach (1-based), if the failure is a leg's.
        leg: Option<usize>,
        /// Why the pose cannot be reached.
        #[source]
        error: KinematicsError,
    },
    /// A leg comes closer to a serial singularity than allowed.
    #[error("trajectory comes too close to a leg singularity at t = {t:.4} s (x = ({:.4} m, {:.3}°, {:.3}°)): leg {leg} {} with |sin(phi - theta)| = {} < {threshold}", .x[0], .x[1].to_degrees(), .x[2].to_degrees(), if *stretched { "nearly stretched" } else { "nearly folded" }, crate::error::num_below(*elbow_sine, *threshold))]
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
    #[error("trajectory comes too close to a parallel (platform) singularity at t = {t:.4} s (x = ({:.4} m, {:.3}°, {:.3}°)): measure 1/cond = {} < {threshold}", .x[0], .x[1].to_degrees(), .x[2].to_degrees(), crate::error::num_below(*measure, *threshold))]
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
    Limits(#[source] Box<crate::workspace::WorkspaceError>),
}

/// Shortest segment allowed ending at time `t` (s): [`MIN_SEGMENT`], or 1e-12 of |t| when
/// that is longer (a shorter step would not be resolved in the times).
pub fn min_segment(t: f64) -> f64 {
    MIN_SEGMENT.max(1e-12 * t.abs())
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
    /// The series of a `kind = "fourier"` trajectory; its waypoints are then its two ends.
    fourier: Option<Box<FourierSeries>>,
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
                let min = min_segment(w.t);
                if (w.t - prev).is_nan() || w.t - prev < min {
                    let why = if w.t > prev {
                        format!(
                            "t = {} s is only {} s after waypoint {k} (t = {} s); a segment must last at least {} s (1e-9 s, or 1e-12 of |t| for large t)",
                            num(w.t), num(w.t - prev), num(prev), num(min)
                        )
                    } else {
                        format!(
                            "t = {} s is not after waypoint {k} (t = {} s); times must increase strictly",
                            num(w.t), num(prev)
                        )
                    };
                    return Err(bad(why));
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
            fourier: None,
        })
    }

    /// A `kind = "fourier"` trajectory of `series` (module docs of [`fourier`]); `mode` is
    /// the working mode it is meant for, if any. Errors name `<trajectory>` as the source.
    pub fn fourier(
        series: FourierSeries,
        mode: Option<WorkingMode>,
        description: Option<String>,
    ) -> Result<Trajectory, TrajectoryError> {
        Trajectory::build_fourier(series, &[None; 3], mode, description, "<trajectory>")
    }

    /// `lines`: the lines of the `duration` key, the `centre` key and of each `[[harmonic]]`.
    fn build_fourier(
        series: FourierSeries,
        lines: &[Option<usize>],
        mode: Option<WorkingMode>,
        description: Option<String>,
        source: &str,
    ) -> Result<Trajectory, TrajectoryError> {
        let line = |k: usize| lines.get(k).copied().flatten();
        let bad = |line: Option<usize>, why: String| TrajectoryError::InvalidFourier {
            source_name: source.to_string(),
            line,
            why,
        };
        let k = series.harmonics();
        if series.cos.len() != k {
            return Err(bad(
                None,
                format!(
                    "{k} sine but {} cosine coefficient vectors",
                    series.cos.len()
                ),
            ));
        }
        if !(1..=MAX_HARMONICS).contains(&k) {
            return Err(bad(
                None,
                format!("{k} [[harmonic]] tables; a Fourier trajectory has 1 to {MAX_HARMONICS}"),
            ));
        }
        if !series.start.is_finite() {
            return Err(bad(
                None,
                format!("start = {} is not a finite number", series.start),
            ));
        }
        let min = min_segment(series.start + series.duration);
        if !(series.duration.is_finite() && series.duration >= min) {
            return Err(bad(
                line(0),
                format!(
                    "duration = {} s must be a finite number ≥ {} s",
                    num(series.duration),
                    num(min)
                ),
            ));
        }
        for (j, name) in ["z", "psi_x", "psi_y"].iter().enumerate() {
            if !series.centre[j].is_finite() {
                return Err(bad(
                    line(1),
                    format!(
                        "centre {name} = {} is not a finite number",
                        series.centre[j]
                    ),
                ));
            }
        }
        for h in 0..k {
            for (kind, v) in [("sin", &series.sin[h]), ("cos", &series.cos[h])] {
                for (j, name) in ["z", "psi_x", "psi_y"].iter().enumerate() {
                    if !v[j].is_finite() {
                        return Err(bad(
                            line(2 + h),
                            format!(
                                "harmonic {}: {kind} {name} = {} is not a finite number",
                                h + 1,
                                v[j]
                            ),
                        ));
                    }
                }
            }
        }
        let rest = series.rest_pose();
        let t0 = series.start;
        let t1 = series.start + series.duration;
        let ends = vec![Waypoint { t: t0, x: rest }, Waypoint { t: t1, x: rest }];
        let mut traj = Trajectory::build(ends, &[None, None], mode, description, source)?;
        traj.fourier = Some(Box::new(series));
        Ok(traj)
    }

    /// The series of a `kind = "fourier"` trajectory, `None` for waypoints.
    pub fn fourier_series(&self) -> Option<&FourierSeries> {
        self.fourier.as_deref()
    }

    /// The waypoints, in time order. A `kind = "fourier"` trajectory has two: its ends, where
    /// it rests at the same pose.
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
        if let Some(f) = &self.fourier {
            if t.is_nan() {
                return f.eval(f.start);
            }
            return f.eval(t);
        }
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
    /// makes the spacing ≤ `dt` (s). `dt` must be positive and finite, and `n + 1` at most
    /// [`MAX_SAMPLES`] (checked before anything is allocated).
    pub fn sample_times(
        &self,
        dt: f64,
    ) -> Result<impl ExactSizeIterator<Item = f64> + Clone, TrajectoryError> {
        if !(dt.is_finite() && dt > 0.0) {
            return Err(TrajectoryError::BadStep { dt });
        }
        let (t0, d) = (self.start_time(), self.duration());
        // The tolerance keeps duration/dt = 10.000000000000002 from adding a step.
        let steps = ((d / dt) * (1.0 - 1e-12)).ceil().max(1.0);
        if steps.is_nan() || steps >= MAX_SAMPLES as f64 {
            return Err(TrajectoryError::TooManySamples {
                duration: d,
                dt,
                samples: steps + 1.0,
                limit: MAX_SAMPLES,
            });
        }
        let n = steps as usize;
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
        match &self.fourier {
            Some(s) => write!(
                f,
                "Fourier series of {} harmonics over {:.3} s",
                s.harmonics(),
                self.duration()
            )?,
            None => write!(
                f,
                "{} waypoints over {:.3} s",
                self.waypoints.len(),
                self.duration()
            )?,
        }
        if let Some(m) = self.mode {
            write!(f, ", mode {m}")?;
        }
        Ok(())
    }
}
