//! Self-timing of the hot paths, as `rrs3 bench` prints them (like MuJoCo's `testspeed`).
//!
//! Each entry runs its operation in batches, times every batch with [`std::time::Instant`]
//! and reports the median time per call. The model and inputs are prepared outside the timed
//! loop; [`std::hint::black_box`] keeps the optimiser from removing the work.

use std::hint::black_box;
use std::time::Instant;

use crate::dynamics::{lagrange, virtual_work, TaskState};
use crate::kinematics::forward::forward_kinematics;
use crate::kinematics::inverse::{inverse_kinematics, inverse_kinematics_mode, WorkingMode};
use crate::kinematics::velocity::KinematicState;
use crate::{Model, Pose};

/// How long to measure.
#[derive(Debug, Clone, Copy)]
pub struct BenchConfig {
    /// Number of timed batches; the median over them is reported.
    pub batches: usize,
    /// Target duration of one batch (s).
    pub batch_seconds: f64,
}

impl Default for BenchConfig {
    fn default() -> Self {
        BenchConfig {
            batches: 21,
            batch_seconds: 0.02,
        }
    }
}

impl BenchConfig {
    /// A shorter run for smoke tests.
    pub fn quick() -> Self {
        BenchConfig {
            batches: 5,
            batch_seconds: 0.002,
        }
    }
}

/// One measured entry.
#[derive(Debug, Clone)]
pub struct BenchResult {
    /// JSON key, e.g. `ik_ns`.
    pub key: &'static str,
    /// Median value in the unit the key names (ns or ms).
    pub value: f64,
    /// What was timed.
    pub what: &'static str,
}

/// Median seconds per call of `f`, over `cfg.batches` batches sized to `cfg.batch_seconds`.
pub fn time_per_call<R>(cfg: &BenchConfig, mut f: impl FnMut() -> R) -> f64 {
    // Calibrate the batch size on a warm-up run.
    let mut n = 1usize;
    loop {
        let t = Instant::now();
        for _ in 0..n {
            black_box(f());
        }
        let dt = t.elapsed().as_secs_f64();
        if dt > cfg.batch_seconds / 4.0 || n > (1 << 30) {
            n = ((n as f64) * cfg.batch_seconds / dt.max(1e-9))
                .ceil()
                .max(1.0) as usize;
            break;
        }
        n *= 4;
    }
    let mut per_call: Vec<f64> = (0..cfg.batches.max(1))
        .map(|_| {
            let t = Instant::now();
            for _ in 0..n {
                black_box(f());
            }
            t.elapsed().as_secs_f64() / n as f64
        })
        .collect();
    per_call.sort_by(f64::total_cmp);
    per_call[per_call.len() / 2]
}

/// Runs every entry on `model`.
pub fn run_all(
    model: &Model,
    cfg: &BenchConfig,
) -> Result<Vec<BenchResult>, crate::KinematicsError> {
    let mut out = Vec::new();
    let pose = Pose::new(model, 0.9, (-10f64).to_radians(), 15f64.to_radians())?;
    inverse_kinematics(model, &pose)?;
    out.push(BenchResult {
        key: "ik_ns",
        value: 1e9
            * time_per_call(cfg, || {
                let p = Pose::new(
                    model,
                    black_box(0.9),
                    black_box(-0.17453),
                    black_box(0.261799),
                );
                p.and_then(|p| inverse_kinematics(model, &p))
            }),
        what: "IK of one pose, all 8 solutions (pose constraints included)",
    });
    let theta = inverse_kinematics_mode(model, &pose, WorkingMode::OOO)?.theta;
    forward_kinematics(model, &theta)?;
    out.push(BenchResult {
        key: "fk_ns",
        value: 1e9 * time_per_call(cfg, || forward_kinematics(model, black_box(&theta))),
        what: "FK of the worked-example theta, every real assembly mode, refined",
    });
    // One moving state of the worked-example pose, shared by the entries below.
    let state = TaskState {
        x: nalgebra::Vector3::new(0.9, (-10f64).to_radians(), 15f64.to_radians()),
        x_dot: nalgebra::Vector3::new(0.1, 20f64.to_radians(), (-10f64).to_radians()),
        x_ddot: nalgebra::Vector3::new(0.5, (-50f64).to_radians(), 80f64.to_radians()),
        mode: WorkingMode::OOO,
    };
    KinematicState::from_task(model, &state.x, &state.x_dot, state.mode)?;
    out.push(BenchResult {
        key: "velocity_ns",
        value: 1e9
            * time_per_call(cfg, || {
                let s = black_box(&state);
                KinematicState::from_task(model, &s.x, &s.x_dot, s.mode).map(|k| k.motion(&s.x_ddot))
            }),
        what: "task -> joint velocity + acceleration maps of one state, all bodies (pose, IK included)",
    });
    virtual_work::inverse_dynamics(model, &state)?;
    out.push(BenchResult {
        key: "id_virtual_work_ns",
        value: 1e9
            * time_per_call(cfg, || {
                virtual_work::inverse_dynamics(model, black_box(&state))
            }),
        what: "inverse dynamics by virtual work, (x, x_dot, x_ddot) -> tau (kinematics included)",
    });
    lagrange::inverse_dynamics(model, &state)?;
    out.push(BenchResult {
        key: "id_lagrange_ns",
        value: 1e9 * time_per_call(cfg, || lagrange::inverse_dynamics(model, black_box(&state))),
        what: "inverse dynamics by Lagrange's equations, (x, x_dot, x_ddot) -> tau (kinematics included)",
    });
    out.push(crate::multibody::rrs3::bench_inverse_dynamics(model, cfg)?);
    let trajectory = crate::trajectory::Trajectory::default();
    let mut t = 0.0;
    out.push(BenchResult {
        key: "trajectory_eval_ns",
        value: 1e9
            * time_per_call(cfg, || {
                t = if t > 9.0 { 0.0 } else { t + 1.37e-3 };
                trajectory.eval(black_box(t))
            }),
        what: "default trajectory (8 waypoints): x, x_dot, x_ddot and jerk at one time",
    });
    // The default trajectory stretched to 10 s, sampled at 10 kHz with the kinematics, both
    // analytic inverse-dynamics methods and the power balance (100 001 samples, rayon).
    let base = crate::trajectory::Trajectory::default();
    let scale = 10.0 / base.duration();
    let t0 = base.start_time();
    let stretched = crate::trajectory::Trajectory::new(
        base.waypoints()
            .iter()
            .map(|w| crate::trajectory::Waypoint {
                t: t0 + (w.t - t0) * scale,
                x: w.x,
            })
            .collect(),
        base.mode(),
    )
    .expect("a time-scaled valid trajectory is valid");
    let run = || {
        crate::trajectory::samples::sample_trajectory(model, &stretched, WorkingMode::OOO, 10_000.0)
    };
    run().map_err(|e| e.error)?;
    let slow = BenchConfig {
        batches: cfg.batches.min(7),
        batch_seconds: 0.0,
    };
    out.push(BenchResult {
        key: "trajectory_10khz_10s_ms",
        value: 1e3 * time_per_call(&slow, || run().map(|v| v.len())),
        what: "10 s trajectory at 10 kHz: kinematics, virtual work, Lagrange and power balance (all cores)",
    });
    out.push(crate::simulate::studies::bench_reduced(model, cfg)?);
    // The workspace entries need a usable home; a model without one skips them.
    match crate::workspace::timing::bench_entries(model, cfg) {
        Ok(entries) => out.extend(entries),
        Err(crate::workspace::WorkspaceError::Kinematics(e)) => return Err(e),
        Err(_) => {}
    }
    Ok(out)
}
