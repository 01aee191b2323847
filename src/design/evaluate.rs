//! The evaluation of design points: the scaled model, the task's requirement at its heights,
//! the motion's workspace check and torques, and the metrics (see [`crate::design`]).
//!
//! An [`Evaluator`] prepares once what does not depend on the design (the trajectory's
//! states at the task rate, the poses of its workspace check, the static grid); evaluating a
//! point then allocates only its result (the per-pose loops allocate nothing).

use std::ops::Range;

use nalgebra::Vector3;
use rayon::prelude::*;

use super::file::{Design, Motion};
use super::scaling::{scaled_model, scaled_parts};
use super::sobol;
use super::tilt::{
    pose_measures_fast, pose_measures_floor_at, pose_usable, tilt_capacity_without_limits,
    PoseTrig, AZIMUTHS,
};
use super::{DesignError, Metric, Parameter, METRIC_COUNT};
use crate::dynamics::{virtual_work, TaskState};
use crate::kinematics::inverse::{solve_leg, IkSolution, WorkingMode};
use crate::kinematics::singularity::singularity_measures;
use crate::kinematics::velocity::KinematicState;
use crate::model::Model;
use crate::orientation::psi_of_tilt;
use crate::pose::Pose;
use crate::trajectory::TrajectoryError;
use crate::workspace::{self, Thresholds};

/// Azimuths of the static grid (15° apart).
pub const GRID_AZIMUTHS: usize = 24;
/// Non-zero tilt levels of the static grid: t/4, t/2, 3t/4, t.
pub const GRID_TILTS: usize = 4;

/// Signed margins of the constraints of a design (positive: satisfied with room).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Margins {
    /// Tilt capacity − required tilt at each task height (rad); `None` when not measured.
    pub tilt: [Option<f64>; 3],
    /// Smallest serial measure on the motion − `min_serial`; `None` if a pose is unreachable.
    pub serial: Option<f64>,
    /// Smallest parallel measure on the motion − `min_parallel`; `None` likewise.
    pub parallel: Option<f64>,
}

/// One evaluated design point.
#[derive(Debug, Clone, PartialEq)]
pub struct Evaluation {
    /// The sweep sample index, `None` for a point of the optimiser.
    pub index: Option<u64>,
    /// Values of the free parameters (m), in the design's order.
    pub params: Vec<f64>,
    /// Every metric, indexed by `Metric as usize`; `None` when not measured or not defined
    /// (a model that cannot be built, a motion out of the workspace).
    pub metrics: [Option<f64>; METRIC_COUNT],
    /// Whether the design fulfils the task.
    pub feasible: bool,
    /// Why not, when infeasible (the first reason found).
    pub reason: Option<String>,
    /// A measure of how far the task is broken (0 when feasible): guides the optimiser.
    pub violation: f64,
    /// The constraints' margins.
    pub margins: Margins,
}

impl Evaluation {
    /// The value of `metric`, if defined.
    pub fn metric(&self, metric: Metric) -> Option<f64> {
        self.metrics[metric as usize]
    }
}

/// The design-independent part of an evaluation, prepared once.
#[derive(Debug, Clone)]
pub struct Evaluator<'a> {
    design: &'a Design,
    params: Vec<Parameter>,
    thresholds: Thresholds,
    /// Task states at the task rate, with their times (trajectory only).
    states: Vec<(f64, TaskState)>,
    /// Poses of the workspace check with their times (as `rrs3 trajectory` checks them) and
    /// their trigonometry (`None` where no model has the pose).
    check: Vec<(f64, Vector3<f64>, Option<PoseTrig>)>,
    /// Static grid (z, ψx, ψy, tilt, azimuth) when there is no trajectory.
    grid: Vec<[f64; 5]>,
}

impl<'a> Evaluator<'a> {
    /// Prepares the evaluation of `design`.
    pub fn new(design: &'a Design) -> Evaluator<'a> {
        let task = &design.task;
        let mode = task.mode;
        let mut states = Vec::new();
        let mut check = Vec::new();
        let mut grid = Vec::new();
        match &task.motion {
            Motion::Trajectory { trajectory, .. } => {
                let rate = task.rate_hz;
                states = trajectory
                    .sample_times(1.0 / rate)
                    .expect("a validated rate")
                    .map(|t| (t, trajectory.state(t, mode)))
                    .collect();
                // The times of `trajectory::validate` at the step `rrs3 trajectory` uses.
                let dt = (1.0 / rate).min(1e-3);
                let mut times: Vec<f64> = trajectory
                    .sample_times(dt)
                    .expect("a validated step")
                    .collect();
                times.extend(trajectory.waypoints().iter().map(|w| w.t));
                times.sort_by(f64::total_cmp);
                times.dedup();
                check = times
                    .into_iter()
                    .map(|t| {
                        let x = trajectory.eval(t).x;
                        (t, x, PoseTrig::new(x[0], x[1], x[2]))
                    })
                    .collect();
            }
            Motion::StaticGrid => {
                let tilt = task.tilt.unwrap_or(0.0);
                for z in task.check_heights() {
                    grid.push([z, 0.0, 0.0, 0.0, 0.0]);
                    if tilt > 0.0 {
                        for k in 1..=GRID_TILTS {
                            let t = tilt * k as f64 / GRID_TILTS as f64;
                            for j in 0..GRID_AZIMUTHS {
                                let a = std::f64::consts::TAU * j as f64 / GRID_AZIMUTHS as f64;
                                let (px, py) = psi_of_tilt(t, a);
                                grid.push([z, px, py, t, a]);
                            }
                        }
                    }
                }
            }
        }
        Evaluator {
            design,
            params: design.space.iter().map(|(p, _)| *p).collect(),
            thresholds: Thresholds {
                min_serial: task.min_serial,
                min_parallel: task.min_parallel,
            },
            states,
            check,
            grid,
        }
    }

    /// The design.
    pub fn design(&self) -> &Design {
        self.design
    }

    /// The free parameters' values of sample `k` (m).
    pub fn sample_params(&self, k: u64) -> Vec<f64> {
        self.design
            .space
            .iter()
            .enumerate()
            .map(|(j, (_, [lo, hi]))| lo + (hi - lo) * sobol::scrambled(self.design.seed, k, j))
            .collect()
    }

    /// The validated model of parameter values `values` (m), or why it cannot be built.
    pub fn model_of(&self, values: &[f64]) -> Result<Model, crate::ModelError> {
        let d = self.design;
        scaled_model(
            &d.base,
            &scaled_parts(&d.base, &self.params, values, &d.scaling),
        )
    }

    /// Evaluates sample `k` of the sweep.
    pub fn evaluate_sample(&self, k: u64) -> Evaluation {
        let mut e = self.evaluate(&self.sample_params(k));
        e.index = Some(k);
        e
    }

    /// Evaluates the design with free-parameter values `values` (m).
    pub fn evaluate(&self, values: &[f64]) -> Evaluation {
        let d = self.design;
        let task = &d.task;
        let parts = scaled_parts(&d.base, &self.params, values, &d.scaling);
        let mut e = Evaluation {
            index: None,
            params: values.to_vec(),
            metrics: [None; METRIC_COUNT],
            feasible: false,
            reason: None,
            violation: 0.0,
            margins: Margins::default(),
        };
        e.metrics[Metric::MovingMass as usize] = Some(parts.moving_mass(&d.base));
        let mut fail = |e: &mut Evaluation, why: String, violation: f64| {
            if e.reason.is_none() {
                e.reason = Some(why);
            }
            e.violation += violation;
        };
        let model = match scaled_model(&d.base, &parts) {
            Ok(m) => m,
            Err(err) => {
                fail(&mut e, format!("model: {err}"), 1000.0);
                return e;
            }
        };
        let mode = task.mode;
        let th = &self.thresholds;
        // With joint limits the workspace layer decides usability (its evaluator resolves the
        // home pose and the socket axes); without, the fast kernel of `tilt`.
        let ws = if model.limits().is_empty() {
            None
        } else {
            match workspace::Evaluator::new(&model, mode, *th) {
                Ok(ev) => Some(ev),
                Err(err) => {
                    fail(&mut e, format!("workspace: {err}"), 1.0);
                    return e;
                }
            }
        };
        let usable = |z: f64, px: f64, py: f64| match &ws {
            Some(ev) => ev.usable(z, px, py),
            None => pose_usable(&model, z, px, py, mode, th),
        };

        // The requirement at the task heights.
        let mut capacities = [f64::INFINITY; 3];
        for (h, z) in task.check_heights().into_iter().enumerate() {
            let zero_ok = usable(z, 0.0, 0.0);
            if !zero_ok {
                fail(
                    &mut e,
                    format!("the zero-tilt pose is not usable at z = {z} m"),
                    1.0,
                );
            }
            if let Some(required) = task.tilt {
                let c = match &ws {
                    None => tilt_capacity_without_limits(&model, z, mode, th),
                    Some(ev) => match workspace::tilt_capacity(ev, z, AZIMUTHS) {
                        Ok(tc) => tc.capacity,
                        Err(err) => {
                            fail(&mut e, format!("workspace: {err}"), 1.0);
                            return e;
                        }
                    },
                };
                capacities[h] = c;
                e.margins.tilt[h] = Some(c - required);
                if zero_ok && c < required {
                    fail(
                        &mut e,
                        format!("tilt capacity {c:.6} rad < required {required} rad at z = {z} m"),
                        (required - c) / required.max(0.01),
                    );
                }
            }
        }
        if task.tilt.is_some() {
            e.metrics[Metric::TiltCapacity as usize] =
                Some(capacities.into_iter().fold(f64::INFINITY, f64::min));
        }

        // The motion.
        match &task.motion {
            Motion::Trajectory { .. } => {
                self.trajectory_metrics(&model, ws.as_ref(), mode, &mut e, &mut fail)
            }
            Motion::StaticGrid => self.grid_metrics(&model, ws.as_ref(), mode, &mut e, &mut fail),
        }
        e.feasible = e.reason.is_none();
        e
    }

    fn trajectory_metrics(
        &self,
        model: &Model,
        ws: Option<&workspace::Evaluator>,
        mode: WorkingMode,
        e: &mut Evaluation,
        fail: &mut impl FnMut(&mut Evaluation, String, f64),
    ) {
        let th = &self.thresholds;
        let mut first: Option<TrajectoryError> = None;
        let mut bad = 0usize;
        // The limit check of `trajectory::validate_with`, when the model has limits.
        let limits = match ws {
            None => None,
            Some(_) => match workspace::Evaluator::limits_only(model, mode) {
                Ok(ev) => Some(ev),
                Err(err) => {
                    return fail(e, TrajectoryError::Limits(Box::new(err)).to_string(), 1.0)
                }
            },
        };
        let (mut min_serial, mut min_parallel) = (f64::INFINITY, f64::INFINITY);
        let mut reachable = true;
        for &(t, x, trig) in &self.check {
            // The fast kernel decides when it is clear of the thresholds by far more than its
            // round-off; otherwise the reference check (and its error) decides. A parallel
            // measure certainly above the smallest so far is not needed exactly.
            let floor = min_parallel.max(th.min_parallel + 1e-12);
            let fast = trig.and_then(|trig| pose_measures_floor_at(model, &trig, mode, floor));
            if let Some((s, p)) = fast {
                if s >= th.min_serial + 1e-12 && p >= th.min_parallel + 1e-12 && ws.is_none() {
                    min_serial = min_serial.min(s);
                    min_parallel = min_parallel.min(p);
                    continue;
                }
            }
            match check_pose(model, limits.as_ref(), t, &x, mode, th) {
                Ok((s, p)) => {
                    min_serial = min_serial.min(s);
                    min_parallel = min_parallel.min(p);
                }
                Err((err, measures)) => {
                    bad += 1;
                    match measures {
                        Some((s, p)) => {
                            min_serial = min_serial.min(s);
                            min_parallel = min_parallel.min(p);
                        }
                        None => reachable = false,
                    }
                    if first.is_none() {
                        first = Some(err);
                    }
                }
            }
        }
        if reachable {
            e.margins.serial = Some(min_serial - th.min_serial);
            e.margins.parallel = Some(min_parallel - th.min_parallel);
        }
        if let Some(err) = first {
            fail(
                e,
                err.to_string(),
                1.0 + bad as f64 / self.check.len() as f64,
            );
            return;
        }
        // Torques, rates and power at the task rate, as `rrs3 trajectory` sums them.
        let mut peak_torque = [0.0f64; 3];
        let mut peak_speed = [0.0f64; 3];
        let mut peak_power = [0.0f64; 3];
        let mut integral = [0.0f64; 3];
        let mut prev: Option<(f64, Vector3<f64>)> = None;
        for (t, s) in &self.states {
            let ks = match KinematicState::from_task(model, &s.x, &s.x_dot, mode) {
                Ok(ks) => ks,
                Err(err) => return fail(e, format!("t = {t:.4} s: {err}"), 1.0),
            };
            let theta_dot = ks.motion(&s.x_ddot).theta_dot;
            let tau = match virtual_work::torques(model, &ks, &s.x_ddot) {
                Ok(tau) => tau,
                Err(err) => return fail(e, format!("t = {t:.4} s: {err}"), 1.0),
            };
            for i in 0..3 {
                peak_torque[i] = peak_torque[i].max(tau[i].abs());
                peak_speed[i] = peak_speed[i].max(theta_dot[i].abs());
                peak_power[i] = peak_power[i].max((tau[i] * theta_dot[i]).abs());
                if let Some((tq, q)) = prev {
                    integral[i] += 0.5 * (tau[i] * tau[i] + q[i].powi(2)) * (t - tq);
                }
            }
            prev = Some((*t, tau));
        }
        let duration =
            self.states.last().map_or(0.0, |l| l.0) - self.states.first().map_or(0.0, |f| f.0);
        let rms: [f64; 3] = std::array::from_fn(|i| {
            if duration > 0.0 {
                (integral[i] / duration).sqrt()
            } else {
                peak_torque[i]
            }
        });
        let max3 = |v: [f64; 3]| v[0].max(v[1]).max(v[2]);
        e.metrics[Metric::PeakTorque as usize] = Some(max3(peak_torque));
        e.metrics[Metric::RmsTorque as usize] = Some(max3(rms));
        e.metrics[Metric::PeakSpeed as usize] = Some(max3(peak_speed));
        e.metrics[Metric::PeakPower as usize] = Some(max3(peak_power));
    }

    fn grid_metrics(
        &self,
        model: &Model,
        ws: Option<&workspace::Evaluator>,
        mode: WorkingMode,
        e: &mut Evaluation,
        fail: &mut impl FnMut(&mut Evaluation, String, f64),
    ) {
        let th = &self.thresholds;
        let (mut min_serial, mut min_parallel) = (f64::INFINITY, f64::INFINITY);
        let mut reachable = true;
        let mut bad = 0usize;
        let mut first: Option<String> = None;
        for &[z, px, py, t, a] in &self.grid {
            let m = pose_measures_fast(model, z, px, py, mode);
            let why = match m {
                None => {
                    reachable = false;
                    Some("a leg cannot reach it".to_string())
                }
                Some((s, p)) => {
                    min_serial = min_serial.min(s);
                    min_parallel = min_parallel.min(p);
                    if s < th.min_serial {
                        Some(format!("serial measure {s:.4} < {}", th.min_serial))
                    } else if p < th.min_parallel {
                        Some(format!("parallel measure {p:.4} < {}", th.min_parallel))
                    } else {
                        ws.filter(|ev| !ev.usable(z, px, py))
                            .map(|ev| ev.why_not_usable(&ev.measure(z, px, py)))
                    }
                }
            };
            if let Some(why) = why {
                bad += 1;
                if first.is_none() {
                    first = Some(format!(
                        "static grid pose z = {z} m, tilt = {:.3} deg, azimuth = {:.1} deg is not usable: {why}",
                        t.to_degrees(),
                        a.to_degrees()
                    ));
                }
            }
        }
        if reachable {
            e.margins.serial = Some(min_serial - th.min_serial);
            e.margins.parallel = Some(min_parallel - th.min_parallel);
        }
        if let Some(why) = first {
            fail(e, why, 1.0 + bad as f64 / self.grid.len() as f64);
            return;
        }
        let mut peak = [0.0f64; 3];
        let mut sum_sq = [0.0f64; 3];
        for &[z, px, py, _, _] in &self.grid {
            let state = TaskState::at_rest(Vector3::new(z, px, py), mode);
            let tau = match virtual_work::inverse_dynamics(model, &state) {
                Ok(tau) => tau,
                Err(err) => return fail(e, format!("static torques at z = {z} m: {err}"), 1.0),
            };
            for i in 0..3 {
                peak[i] = peak[i].max(tau[i].abs());
                sum_sq[i] += tau[i] * tau[i];
            }
        }
        let n = self.grid.len() as f64;
        let rms = sum_sq.map(|s| (s / n).sqrt());
        e.metrics[Metric::PeakTorque as usize] = Some(peak[0].max(peak[1]).max(peak[2]));
        e.metrics[Metric::RmsTorque as usize] = Some(rms[0].max(rms[1]).max(rms[2]));
    }
}

/// The check of [`crate::trajectory::validate_with`] at one pose, with the same errors
/// (reach, serial, parallel, then the joint limits of `limits`): the serial and parallel
/// measures, or the failure (with the measures when the pose is reachable).
#[allow(clippy::type_complexity, clippy::result_large_err)]
fn check_pose(
    model: &Model,
    limits: Option<&workspace::Evaluator>,
    t: f64,
    x: &Vector3<f64>,
    mode: WorkingMode,
    th: &Thresholds,
) -> Result<(f64, f64), (TrajectoryError, Option<(f64, f64)>)> {
    let xa = [x[0], x[1], x[2]];
    let pose = Pose::new(model, x[0], x[1], x[2]).map_err(|err| {
        (
            TrajectoryError::OutOfWorkspace {
                t,
                x: xa,
                leg: None,
                error: err,
            },
            None,
        )
    })?;
    let s = pose.sphere_centres();
    let mut joints = IkSolution {
        mode,
        theta: [0.0; 3],
        phi: [0.0; 3],
        leg_singular: [false; 3],
    };
    let mut serial = f64::INFINITY;
    let mut serial_fail: Option<TrajectoryError> = None;
    for (i, s_i) in s.iter().enumerate() {
        let leg = match solve_leg(model, i, s_i) {
            Ok(leg) => leg,
            // `validate_with` stops at the first leg below the serial threshold, before the
            // later legs are solved.
            Err(_) if serial_fail.is_some() => {
                return Err((serial_fail.take().expect("set"), None))
            }
            Err(err) => {
                return Err((
                    TrajectoryError::OutOfWorkspace {
                        t,
                        x: xa,
                        leg: Some(i + 1),
                        error: err,
                    },
                    None,
                ))
            }
        };
        let (theta, phi) = leg.get(mode.0[i]);
        if leg.elbow_sine < th.min_serial && serial_fail.is_none() {
            serial_fail = Some(TrajectoryError::LegSingular {
                t,
                x: xa,
                leg: i + 1,
                elbow_sine: leg.elbow_sine,
                threshold: th.min_serial,
                stretched: (phi - theta).cos() > 0.0,
            });
        }
        serial = serial.min(leg.elbow_sine);
        (joints.theta[i], joints.phi[i]) = (theta, phi);
        joints.leg_singular[i] = leg.singular();
    }
    let parallel = singularity_measures(model, &pose, &joints).parallel;
    if let Some(err) = serial_fail {
        return Err((err, Some((serial, parallel))));
    }
    if parallel.is_nan() || parallel < th.min_parallel {
        return Err((
            TrajectoryError::ParallelSingular {
                t,
                x: xa,
                measure: parallel,
                threshold: th.min_parallel,
            },
            Some((serial, parallel)),
        ));
    }
    if let Some(b) = limits.and_then(|ev| ev.limit_breach(&pose, &joints)) {
        return Err((
            TrajectoryError::LimitBroken {
                t,
                x: xa,
                leg: b.leg,
                limit: b.limit,
                value: b.value,
                range: b.range,
            },
            Some((serial, parallel)),
        ));
    }
    Ok((serial, parallel))
}

/// The home pose (z, ψx, ψy) (m, rad, rad) at which a design is drawn: the workspace layer's
/// (the model's `home` key, or computed), or, if it has none, level at the middle of the
/// task's heights.
pub fn home_pose(model: &Model, design: &Design) -> [f64; 3] {
    let th = Thresholds {
        min_serial: design.task.min_serial,
        min_parallel: design.task.min_parallel,
    };
    super::tilt::home_pose(model, design.task.mode, &th).unwrap_or([
        design.task.check_heights()[1],
        0.0,
        0.0,
    ])
}

/// Evaluates the samples `range` of the sweep of `design`, in parallel, in index order: a
/// pure function of (design, range), so chunks concatenate to the whole sweep.
pub fn sweep(design: &Design, range: Range<u64>) -> Result<Vec<Evaluation>, DesignError> {
    sweep_with_progress(design, range, &|_| {})
}

/// [`sweep`], calling `progress(1)` after each sample (from any thread).
pub fn sweep_with_progress(
    design: &Design,
    range: Range<u64>,
    progress: &(dyn Fn(u64) + Sync),
) -> Result<Vec<Evaluation>, DesignError> {
    if range.end > 1u64 << 32 || range.start > range.end {
        return Err(DesignError::Invalid {
            source_name: design.source.clone(),
            line: None,
            key: "sweep range".to_string(),
            why: format!(
                "{}..{} must be an increasing range within 0..2^32",
                range.start, range.end
            ),
        });
    }
    let ev = Evaluator::new(design);
    let start = range.start;
    Ok((0..(range.end - range.start) as usize)
        .into_par_iter()
        .with_max_len(1)
        .map(|i| {
            let e = ev.evaluate_sample(start + i as u64);
            progress(1);
            e
        })
        .collect())
}

/// Every constraint of the optimum with its margin and whether it is active (margin within
/// its tolerance): parameter bounds (m, tolerance 1e-4 of the range), tilt capacity at each
/// task height (rad, 1e-4 rad), the serial and parallel measures on the motion (1e-3).
pub fn active_constraints(design: &Design, e: &Evaluation) -> Vec<(String, f64, bool)> {
    let mut out = Vec::new();
    for ((p, [lo, hi]), &x) in design.space.iter().zip(&e.params) {
        let tol = 1e-4 * (hi - lo);
        out.push((format!("{} >= {lo}", p.name()), x - lo, x - lo <= tol));
        out.push((format!("{} <= {hi}", p.name()), hi - x, hi - x <= tol));
    }
    for (z, m) in design.task.check_heights().iter().zip(e.margins.tilt) {
        if let Some(m) = m {
            out.push((format!("tilt capacity at z = {z} m"), m, m.abs() <= 1e-4));
        }
    }
    if let Some(m) = e.margins.serial {
        out.push((
            "serial measure on the motion".to_string(),
            m,
            m.abs() <= 1e-3,
        ));
    }
    if let Some(m) = e.margins.parallel {
        out.push((
            "parallel measure on the motion".to_string(),
            m,
            m.abs() <= 1e-3,
        ));
    }
    out
}
