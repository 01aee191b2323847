//! Self-timing of the hot paths, as `rrs3 bench` prints them (like MuJoCo's `testspeed`).
//!
//! Each entry runs its operation in batches, times every batch with [`std::time::Instant`]
//! and reports the median time per call. The model and inputs are prepared outside the timed
//! loop; [`std::hint::black_box`] keeps the optimiser from removing the work.

use std::hint::black_box;
use std::time::Instant;

use super::method::{InverseDynamics, MethodError, Multibody};
use crate::dynamics::{lagrange, virtual_work, DynamicsError, TaskState};
use crate::kinematics::forward::forward_kinematics;
use crate::kinematics::inverse::{
    inverse_kinematics, inverse_kinematics_cos_sin, inverse_kinematics_mode, WorkingMode,
};
use crate::kinematics::velocity::KinematicState;
use crate::simulate::control::{ComputedTorque, ComputedTorqueGains};
use crate::simulate::plant::{PlantError, ReducedPlant};
use crate::simulate::reduced::ReducedModel;
use crate::simulate::run::{run_closed_loop, SimError, SimOptions, SimRun, Stop};
use crate::simulate::tracking::start_state;
use crate::trajectory::Trajectory;
use crate::workspace::{
    tilt_capacity, volume_study, Evaluator, Thresholds, WorkspaceError, WorkspaceMap,
};
use crate::{KinematicsError, Model, Pose};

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

/// Why an entry could not be measured: its first, untimed call failed. Each wraps its cause.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum BenchError {
    /// The kinematics or an analytic method.
    #[error(transparent)]
    Dynamics(#[from] DynamicsError),
    /// An inverse-dynamics method (the multibody one).
    #[error(transparent)]
    Method(#[from] MethodError),
    /// The simulation could not be set up.
    #[error("simulation singularity: {0}")]
    Simulation(#[source] SimError),
    /// The simulation stopped before its end.
    #[error(transparent)]
    Stopped(#[from] PlantError),
}

impl From<KinematicsError> for BenchError {
    fn from(e: KinematicsError) -> BenchError {
        BenchError::Dynamics(e.into())
    }
}

/// The moving state of the worked-example pose that the velocity and inverse-dynamics
/// entries time: x = (0.9 m, −10°, 15°), ẋ = (0.1 m/s, 20°/s, −10°/s),
/// ẍ = (0.5 m/s², −50°/s², 80°/s²), mode ooo.
#[must_use]
pub fn bench_state() -> TaskState {
    TaskState {
        x: nalgebra::Vector3::new(0.9, (-10f64).to_radians(), 15f64.to_radians()),
        x_dot: nalgebra::Vector3::new(0.1, 20f64.to_radians(), (-10f64).to_radians()),
        x_ddot: nalgebra::Vector3::new(0.5, (-50f64).to_radians(), 80f64.to_radians()),
        mode: WorkingMode::OOO,
    }
}

/// Runs every entry on `model`.
pub fn run_all(model: &Model, cfg: &BenchConfig) -> Result<Vec<BenchResult>, BenchError> {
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
    out.push(BenchResult {
        key: "ik_cos_sin_ns",
        value: 1e9
            * time_per_call(cfg, || {
                let p = Pose::new(
                    model,
                    black_box(0.9),
                    black_box(-0.17453),
                    black_box(0.261799),
                );
                p.and_then(|p| inverse_kinematics_cos_sin(model, &p))
            }),
        what: "IK of one pose, all 8 solutions as cos/sin of theta, phi (no angles; pose constraints included)",
    });
    let theta = inverse_kinematics_mode(model, &pose, WorkingMode::OOO)?.theta;
    forward_kinematics(model, &theta)?;
    out.push(BenchResult {
        key: "fk_ns",
        value: 1e9 * time_per_call(cfg, || forward_kinematics(model, black_box(&theta))),
        what: "FK of the worked-example theta, every real assembly mode, refined",
    });
    // One moving state of the worked-example pose, shared by the entries below.
    let state = bench_state();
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
    out.push(bench_batch(model, cfg, &state)?);
    lagrange::inverse_dynamics(model, &state)?;
    out.push(BenchResult {
        key: "id_lagrange_ns",
        value: 1e9 * time_per_call(cfg, || lagrange::inverse_dynamics(model, black_box(&state))),
        what: "inverse dynamics by Lagrange's equations, (x, x_dot, x_ddot) -> tau (kinematics included)",
    });
    out.push(bench_multibody(model, cfg)?);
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
    out.push(bench_reduced(model, cfg)?);
    // The workspace entries need a usable home; a model without one skips them.
    match bench_workspace(model, cfg) {
        Ok(entries) => out.extend(entries),
        Err(WorkspaceError::Kinematics(e)) => return Err(e.into()),
        Err(_) => {}
    }
    out.push(super::design_bench::bench_entry(cfg));
    Ok(out)
}

/// The `id_multibody_ns` entry: one task state (x, ẋ, ẍ) → τ by the multibody module
/// (first guess from inverse kinematics included), with the mechanism and its data prepared
/// outside the timed loop.
fn bench_multibody(model: &Model, cfg: &BenchConfig) -> Result<BenchResult, MethodError> {
    let mut ws = Multibody.prepare(model)?;
    let state = TaskState {
        x: nalgebra::Vector3::new(0.9, (-10f64).to_radians(), 15f64.to_radians()),
        x_dot: nalgebra::Vector3::new(0.1, 0.3, -0.2),
        x_ddot: nalgebra::Vector3::new(0.5, -1.0, 0.8),
        mode: WorkingMode::OOO,
    };
    Multibody.dynamics(&mut ws, model, &state)?;
    let seconds = time_per_call(cfg, || {
        Multibody
            .dynamics(&mut ws, model, black_box(&state))
            .map(|d| d.tau)
    });
    Ok(BenchResult {
        key: "id_multibody_ns",
        value: 1e9 * seconds,
        what: "multibody inverse dynamics of one state (assembly, velocity, acceleration, torques and reactions)",
    })
}

/// The `simulate_reduced_1s_ms` entry: 1 s of the default trajectory under computed-torque
/// control at 1 kHz on the reduced model (one RK4 step per period), in ms.
fn bench_reduced(model: &Model, cfg: &BenchConfig) -> Result<BenchResult, BenchError> {
    let trajectory = Trajectory::default();
    let mode = WorkingMode::OOO;
    let sim = SimOptions {
        duration: 1.0,
        ..SimOptions::default()
    };
    let once = || -> Result<SimRun, BenchError> {
        let mut plant =
            ReducedPlant::new(ReducedModel::new(model, mode), start_state(&trajectory), 1);
        let mut c = ComputedTorque::new(
            ReducedModel::new(model, mode),
            &trajectory,
            ComputedTorqueGains::default(),
        );
        let run = run_closed_loop(&mut plant, &mut c, &trajectory, &sim)
            .map_err(BenchError::Simulation)?;
        match &run.stopped {
            Some(Stop::Failed { error, .. }) => Err(error.clone().into()),
            _ => Ok(run),
        }
    };
    once()?;
    let seconds = time_per_call(cfg, || once().map(|r| r.samples.len()));
    Ok(BenchResult {
        key: "simulate_reduced_1s_ms",
        value: 1e3 * seconds,
        what: "1 s of the default trajectory, computed torque at 1 kHz on the reduced model (RK4)",
    })
}

/// The `batch_id_states_per_s` entry: the virtual-work torques of 10⁶ task states about the
/// worked example (every fourth in another working mode's neighbour, all moving) by
/// [`crate::dynamics::batch::virtual_work_parallel`] over every core, results into a
/// prepared slice; reported as states per second.
fn bench_batch(
    model: &Model,
    cfg: &BenchConfig,
    state: &TaskState,
) -> Result<BenchResult, DynamicsError> {
    use crate::dynamics::batch::virtual_work_parallel;
    const N: usize = 1_000_000;
    let states: Vec<TaskState> = (0..N)
        .map(|k| {
            let t = k as f64 / N as f64;
            let mut s = *state;
            s.x += nalgebra::Vector3::new(0.05 * t, 0.05 * (7.0 * t).sin(), -0.05 * t);
            s.x_dot *= 1.0 - t;
            s
        })
        .collect();
    let mut out = vec![Ok(nalgebra::Vector3::zeros()); N];
    virtual_work_parallel(model, &states, &mut out);
    if let Some(Err(e)) = out.iter().find(|r| r.is_err()) {
        return Err(e.clone());
    }
    let slow = BenchConfig {
        batches: cfg.batches.min(5),
        batch_seconds: 0.0,
    };
    let seconds = time_per_call(&slow, || virtual_work_parallel(model, &states, &mut out));
    Ok(BenchResult {
        key: "batch_id_states_per_s",
        value: N as f64 / seconds,
        what: "virtual-work inverse dynamics of 10^6 states into a slice (states/s, all cores)",
    })
}

/// The entries `workspace_map_201_ms`, `tilt_capacity_ms` and `workspace_3d_ms` on `model` in
/// mode ooo at its home height, with the default thresholds and T = 40°.
fn bench_workspace(model: &Model, cfg: &BenchConfig) -> Result<Vec<BenchResult>, WorkspaceError> {
    let ev = Evaluator::new(model, WorkingMode::OOO, Thresholds::default())?;
    let z = ev.home()[0];
    let t = 40f64.to_radians();
    let slow = BenchConfig {
        batches: cfg.batches.min(9),
        batch_seconds: 0.0,
    };
    let mut map = WorkspaceMap::compute(&ev, z, t, 201)?;
    let mut out = vec![BenchResult {
        key: "workspace_map_201_ms",
        value: 1e3
            * time_per_call(&slow, || {
                map.recompute(&ev, std::hint::black_box(z));
                map.cells.len()
            }),
        what: "one 201x201 map at the home height, every measure (both cores)",
    }];
    tilt_capacity(&ev, z, 720)?;
    out.push(BenchResult {
        key: "tilt_capacity_ms",
        value: 1e3 * time_per_call(&slow, || tilt_capacity(&ev, std::hint::black_box(z), 720)),
        what: "tilt capacity at the home height, 720 azimuths bisected to 1e-7 rad (both cores)",
    });
    let once = BenchConfig {
        batches: cfg.batches.min(3),
        batch_seconds: 0.0,
    };
    out.push(BenchResult {
        key: "workspace_3d_ms",
        value: 1e3 * time_per_call(&once, || volume_study(&ev, t, 41, 101, 720)),
        what: "heave range, tilt capacity at 41 heights (720 azimuths), volume from 41 maps of 101x101",
    });
    Ok(out)
}
