//! Forward-dynamics studies of a trajectory, ready for a report: open-loop replay of the
//! inverse-dynamics torques on both engines, and closed-loop tracking by computed-torque and
//! PD control with model error, torque limits and sensor noise. Figures of both are in
//! [`crate::report::simulation_figures`].
//!
//! # Open loop ([`open_loop`])
//!
//! The torques τ(t) = ID(x_d(t), ẋ_d(t), ẍ_d(t)) of the trajectory (virtual work), evaluated
//! exactly at every integrator stage, drive the plant from the trajectory's start state. If
//! forward and inverse dynamics are consistent, the simulated x(t) reproduces x_d(t) up to the
//! integration error. With Coulomb friction the replayed torques carry the plants' regularised
//! friction f_c sat(θ̇/ε) instead of f_c sign(θ̇) ([`trajectory_torques`]): the trajectory
//! starts and stops at rest, so every joint crosses the band |θ̇| < ε, where the exact sign
//! would push the plant by up to f_c away from the motion it is meant to replay, and the
//! open-loop-unstable machine amplifies that. Two facts shape the study:
//!
//! 1. *This machine is open-loop unstable along the default trajectory.* Holding torques
//!    give it no stiffness, and gravity on the raised, tilted platform pushes it away from
//!    the reference: a perturbation grows by about 10³⁶ over the 9 s (the largest
//!    finite-time Lyapunov exponent, ≈ 9 s⁻¹ on average, [`OpenLoopStudy::growth`]). No
//!    arithmetic of 16 digits can track 9 s open loop: a round-off error of 10⁻¹⁶ alone would
//!    grow to 10²⁰. The single run from t = 0 ([`OpenLoopStudy::continuous`]) therefore
//!    tracks only for the first seconds and is stopped once its error passes 1 mm.
//! 2. The default trajectory stops at every waypoint, where the state (x_k, 0) is known
//!    exactly. The *piecewise* runs ([`OpenLoopStudy::reduced`], [`OpenLoopStudy::multibody`])
//!    restart from it at every waypoint, so each stretch lasts 1–1.4 s, and cover the whole
//!    trajectory; their error is the RK4 truncation error amplified within one segment, and
//!    falls as h⁴.
//!
//! # Closed loop ([`control`])
//!
//! Computed-torque and joint-space PD control ([`super::control`]) of the trajectory from its
//! start state, at a fixed controller rate with a zero-order hold, on the reduced model (or
//! on the multibody module) as the plant. The controller's model may carry a payload mass
//! error, the torques may be clipped to a limit, and the measurements may be noisy (seeded).

use nalgebra::Vector3;

use super::control::{ComputedTorque, ComputedTorqueGains, JointPd, PdGains};
use super::plant::{MultibodyPlant, Plant, ReducedPlant};
use super::reduced::{rk4_step, ReducedModel, ReducedState};
use super::run::{
    run_closed_loop, run_open_loop, NoiseStd, Sampling, SimError, SimOptions, SimRun,
};
use crate::dynamics::virtual_work;
use crate::dynamics::DynamicsError;
use crate::kinematics::inverse::WorkingMode;
use crate::kinematics::velocity::KinematicState;
use crate::model::PlatformBody;
use crate::multibody::forward_dynamics::DriftReport;
use crate::multibody::manipulator::Manipulator;
use crate::trajectory::Trajectory;
use crate::Model;

/// Which equations simulate the machine.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Engine {
    /// The reduced 3-DOF model ([`super::reduced`]).
    #[default]
    Reduced,
    /// The independent multibody module ([`crate::multibody`]).
    Multibody,
}

impl Engine {
    /// The command-line name: `reduced` or `multibody`.
    pub fn name(self) -> &'static str {
        match self {
            Engine::Reduced => "reduced",
            Engine::Multibody => "multibody",
        }
    }
}

impl std::str::FromStr for Engine {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "reduced" => Ok(Engine::Reduced),
            "multibody" => Ok(Engine::Multibody),
            _ => Err(format!(
                "unknown engine '{s}': expected reduced or multibody"
            )),
        }
    }
}

/// Which controller closes the loop.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ControllerKind {
    /// Computed torque in task space ([`ComputedTorque`]).
    ComputedTorque,
    /// Joint-space PD with gravity compensation ([`JointPd`]).
    Pd,
}

impl ControllerKind {
    /// The command-line name: `computed-torque` or `pd`.
    pub fn name(self) -> &'static str {
        match self {
            ControllerKind::ComputedTorque => "computed-torque",
            ControllerKind::Pd => "pd",
        }
    }
    /// A name for legends: "computed torque" or "PD".
    pub fn label(self) -> &'static str {
        match self {
            ControllerKind::ComputedTorque => "computed torque",
            ControllerKind::Pd => "PD",
        }
    }
}

impl std::str::FromStr for ControllerKind {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "computed-torque" => Ok(ControllerKind::ComputedTorque),
            "pd" => Ok(ControllerKind::Pd),
            _ => Err(format!(
                "unknown controller '{s}': expected computed-torque or pd"
            )),
        }
    }
}

/// The feed-forward torques (N·m) of the trajectory at time t: the inverse dynamics (virtual
/// work) of the plants' equations. Without Coulomb friction these are the inverse-dynamics
/// torques; with it, the friction f_c sign(θ̇) of the inverse dynamics is replaced by the
/// regularised f_c sat(θ̇/ε) the plants integrate ([`crate::actuator`]), so that the reference
/// motion solves the plants' equations exactly and the replay is consistent (module docs).
/// The two differ by at most f_c, and only while a joint's reference rate is within ε of 0.
pub fn trajectory_torques(
    model: &Model,
    trajectory: &Trajectory,
    mode: WorkingMode,
    t: f64,
) -> Result<Vector3<f64>, DynamicsError> {
    let state = trajectory.state(t, mode);
    let tau = virtual_work::inverse_dynamics(model, &state)?;
    match model.actuator().filter(|a| a.coulomb != 0.0) {
        None => Ok(tau),
        Some(drive) => {
            let ks = KinematicState::from_task(model, &state.x, &state.x_dot, mode)?;
            let theta_dot = ks.theta.rate(&state.x_dot);
            Ok(tau + theta_dot.map(|w| drive.smoothing_difference(w)))
        }
    }
}

/// The start state of a trajectory: x_d and ẋ_d at its first waypoint.
pub fn start_state(trajectory: &Trajectory) -> ReducedState {
    let p = trajectory.eval(trajectory.start_time());
    ReducedState {
        x: p.x,
        x_dot: p.x_dot,
    }
}

/// A plant of `engine` for `model` at `start`: `substeps` RK4 steps per sample interval
/// (projection on for the multibody module). The multibody mechanism is built into `slot`.
fn make_plant<'a>(
    engine: Engine,
    model: &'a Model,
    mode: WorkingMode,
    start: &ReducedState,
    substeps: usize,
    slot: &'a mut Option<Manipulator>,
) -> Result<Box<dyn Plant + 'a>, SimError> {
    Ok(match engine {
        Engine::Reduced => Box::new(ReducedPlant::new(
            ReducedModel::new(model, mode),
            *start,
            substeps,
        )),
        Engine::Multibody => {
            let mech = slot.insert(Manipulator::new(model).map_err(|e| SimError::Start(e.into()))?);
            Box::new(
                MultibodyPlant::new(mech, start, mode, substeps, true).map_err(SimError::Start)?,
            )
        }
    })
}

/// An open-loop run of `engine` from `start` under `torques(t)` (N·m), sampled by `opts`,
/// `substeps` RK4 steps per sample interval; stops once an error passes its threshold in
/// `stop_error` = (m, rad, rad) if given.
#[allow(clippy::too_many_arguments)]
pub fn open_loop_run(
    model: &Model,
    trajectory: &Trajectory,
    mode: WorkingMode,
    engine: Engine,
    start: &ReducedState,
    torques: &mut dyn FnMut(f64) -> Result<Vector3<f64>, DynamicsError>,
    opts: &SimOptions,
    substeps: usize,
    stop_error: Option<Vector3<f64>>,
) -> Result<SimRun, SimError> {
    opts.validate()?;
    let mut slot = None;
    let mut plant = make_plant(engine, model, mode, start, substeps, &mut slot)?;
    run_open_loop(plant.as_mut(), torques, trajectory, opts, stop_error)
}

/// Options of [`open_loop`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OpenLoopOptions {
    /// Sampling rate of the stored series (Hz).
    pub rate_hz: f64,
    /// RK4 steps per sample interval of the reduced model.
    pub reduced_substeps: usize,
    /// RK4 steps per sample interval of the multibody module; `None` skips it.
    pub multibody_substeps: Option<usize>,
    /// The single run from the start stops when an error passes this (m or rad).
    pub divergence: f64,
    /// Interval of the renormalisation of the perturbation-growth estimate (s).
    pub growth_interval: f64,
}

impl Default for OpenLoopOptions {
    /// 1 kHz samples; RK4 steps of 0.25 ms (reduced) and 0.5 ms (multibody); divergence at
    /// 1 mm or 1 mrad; growth renormalised every 0.1 s.
    fn default() -> Self {
        OpenLoopOptions {
            rate_hz: 1000.0,
            reduced_substeps: 4,
            multibody_substeps: Some(2),
            divergence: 1e-3,
            growth_interval: 0.1,
        }
    }
}

/// The open-loop study of a trajectory (module docs).
#[derive(Debug, Clone, PartialEq)]
pub struct OpenLoopStudy {
    /// The options used.
    pub options: OpenLoopOptions,
    /// The restart intervals [t_k, t_k+1] (s): waypoint to waypoint.
    pub segments: Vec<(f64, f64)>,
    /// Reduced model, restarted at every waypoint: every sample of every segment (the start
    /// sample of a segment after the first is left out, so times increase; the end sample of
    /// each segment carries its accumulated error).
    pub reduced: SimRun,
    /// The same with the multibody module (drift in [`SimRun::drift`], over every segment).
    pub multibody: Option<SimRun>,
    /// Reduced model, one run from the start without restarts, until the error passes
    /// [`OpenLoopOptions::divergence`] or the trajectory ends.
    pub continuous: SimRun,
    /// (t, log₁₀ A(t)): the amplification A(t) of a small perturbation of the state carried
    /// along the reference from the start (weighted norm √(|δx|² + (0.1 s·|δẋ|)²), mixed m
    /// and rad), renormalised every [`OpenLoopOptions::growth_interval`].
    pub growth: Vec<(f64, f64)>,
}

impl OpenLoopStudy {
    /// The last time (s) up to which the single run from the start keeps |e_z| ≤ `tol_z` (m)
    /// and |e_ψ| ≤ `tol_psi` (rad).
    pub fn tracked_until(&self, tol_z: f64, tol_psi: f64) -> f64 {
        let s = &self.continuous.samples;
        let ok = |e: Vector3<f64>| e.x.abs() <= tol_z && e.y.abs().max(e.z.abs()) <= tol_psi;
        let end = s.iter().position(|x| !ok(x.error())).unwrap_or(s.len());
        if end == 0 {
            s.first().map_or(0.0, |x| x.t)
        } else {
            s[end - 1].t
        }
    }
}

/// Open-loop replay of the trajectory's inverse-dynamics torques on `engine`, restarted
/// from the reference state at every waypoint (see [`OpenLoopStudy::reduced`] for how the
/// segments are joined), sampled at `rate_hz` with `substeps` RK4 steps per sample interval.
/// The drift of a multibody run is the worst over all segments.
pub fn replay_piecewise(
    model: &Model,
    trajectory: &Trajectory,
    mode: WorkingMode,
    engine: Engine,
    rate_hz: f64,
    substeps: usize,
) -> Result<SimRun, SimError> {
    let mut out: Option<SimRun> = None;
    let mut drift = DriftReport::default();
    for w in trajectory.waypoints().windows(2) {
        let (t0, t1) = (w[0].t, w[1].t);
        let p = trajectory.eval(t0);
        let start = ReducedState {
            x: p.x,
            x_dot: p.x_dot,
        };
        let opts = SimOptions {
            start_time: t0,
            duration: t1 - t0,
            rate_hz,
            ..SimOptions::default()
        };
        let mut tau = |t: f64| trajectory_torques(model, trajectory, mode, t);
        let run = open_loop_run(
            model, trajectory, mode, engine, &start, &mut tau, &opts, substeps, None,
        )?;
        if let Some(d) = run.drift {
            drift.steps += d.steps;
            drift.max_position_drift = drift.max_position_drift.max(d.max_position_drift);
            drift.max_velocity_drift = drift.max_velocity_drift.max(d.max_velocity_drift);
            drift.max_position_residual = drift.max_position_residual.max(d.max_position_residual);
            drift.max_velocity_residual = drift.max_velocity_residual.max(d.max_velocity_residual);
        }
        match &mut out {
            None => out = Some(run),
            Some(acc) => {
                acc.samples
                    .extend_from_slice(&run.samples[1.min(run.samples.len())..]);
                if acc.stopped.is_none() {
                    acc.stopped = run.stopped;
                }
            }
        }
    }
    let mut run = out.expect("a trajectory has at least one segment");
    if run.drift.is_some() {
        run.drift = Some(drift);
    }
    Ok(run)
}

/// (t, log₁₀ A(t)) of a perturbation carried along the reference (see
/// [`OpenLoopStudy::growth`]): the perturbed state is integrated under the reference torques
/// and its distance from the reference renormalised to δ₀ = 10⁻⁹ every `interval`.
pub fn perturbation_growth(
    model: &Model,
    trajectory: &Trajectory,
    mode: WorkingMode,
    dt: f64,
    interval: f64,
) -> Result<Vec<(f64, f64)>, DynamicsError> {
    const D0: f64 = 1e-9;
    const T_C: f64 = 0.1;
    let plant = ReducedModel::new(model, mode);
    let (t_start, t_end) = (trajectory.start_time(), trajectory.end_time());
    let per = (interval / dt).round().max(1.0) as usize;
    let blocks = ((t_end - t_start) / (per as f64 * dt)).floor() as usize;
    let norm = |dx: Vector3<f64>, dv: Vector3<f64>| {
        (dx.norm_squared() + T_C * T_C * dv.norm_squared()).sqrt()
    };
    let reference = |t: f64| {
        let p = trajectory.eval(t);
        ReducedState {
            x: p.x,
            x_dot: p.x_dot,
        }
    };
    let mut dir = (Vector3::new(1.0, 1.0, 1.0) / 3f64.sqrt(), Vector3::zeros());
    let mut log_a = 0.0;
    let mut out = vec![(t_start, 0.0)];
    let mut tau = |t: f64, _: &ReducedState| trajectory_torques(model, trajectory, mode, t);
    for b in 0..blocks {
        let t0 = t_start + (b * per) as f64 * dt;
        let r0 = reference(t0);
        let mut s = ReducedState {
            x: r0.x + dir.0 * D0,
            x_dot: r0.x_dot + dir.1 * D0,
        };
        for k in 0..per {
            s = rk4_step(&plant, t0 + k as f64 * dt, &s, dt, &mut tau)?;
        }
        let t1 = t0 + (per as f64) * dt;
        let r1 = reference(t1);
        let (dx, dv) = (s.x - r1.x, s.x_dot - r1.x_dot);
        let n = norm(dx, dv);
        log_a += (n / D0).log10();
        dir = (dx / n, dv / n);
        out.push((t1, log_a));
    }
    Ok(out)
}

/// Open-loop replay of the inverse-dynamics torques of `trajectory` (module docs): the
/// piecewise runs on the reduced model and (if asked) the multibody module, the single run
/// from the start, and the growth of a perturbation.
pub fn open_loop(
    model: &Model,
    trajectory: &Trajectory,
    mode: WorkingMode,
    options: &OpenLoopOptions,
) -> Result<OpenLoopStudy, SimError> {
    if !(options.growth_interval.is_finite() && options.growth_interval > 0.0) {
        return Err(SimError::BadOption {
            name: "growth interval",
            value: options.growth_interval,
            why: "must be a positive number of seconds",
        });
    }
    let reduced = replay_piecewise(
        model,
        trajectory,
        mode,
        Engine::Reduced,
        options.rate_hz,
        options.reduced_substeps,
    )?;
    let multibody = options
        .multibody_substeps
        .map(|n| {
            replay_piecewise(
                model,
                trajectory,
                mode,
                Engine::Multibody,
                options.rate_hz,
                n,
            )
        })
        .transpose()?;
    let opts = SimOptions {
        start_time: trajectory.start_time(),
        duration: trajectory.duration(),
        rate_hz: options.rate_hz,
        ..SimOptions::default()
    };
    let mut tau = |t: f64| trajectory_torques(model, trajectory, mode, t);
    let continuous = open_loop_run(
        model,
        trajectory,
        mode,
        Engine::Reduced,
        &start_state(trajectory),
        &mut tau,
        &opts,
        options.reduced_substeps,
        Some(Vector3::repeat(options.divergence)),
    )?;
    let dt = 1.0 / (options.rate_hz * options.reduced_substeps.max(1) as f64);
    let growth = perturbation_growth(model, trajectory, mode, dt, options.growth_interval)
        .map_err(|e| SimError::Start(e.into()))?;
    let segments = trajectory
        .waypoints()
        .windows(2)
        .map(|w| (w[0].t, w[1].t))
        .collect();
    Ok(OpenLoopStudy {
        options: *options,
        segments,
        reduced,
        multibody,
        continuous,
        growth,
    })
}

/// Bandwidth of the joint-space PD gains ([`PdGains::from_bandwidth`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PdBandwidth {
    /// ω (rad/s).
    pub omega: f64,
    /// ζ.
    pub zeta: f64,
}

impl Default for PdBandwidth {
    /// ω = 40 rad/s, ζ = 1.
    fn default() -> Self {
        PdBandwidth {
            omega: 40.0,
            zeta: 1.0,
        }
    }
}

/// Options of the closed-loop runs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ControlOptions {
    /// Controller rate (Hz).
    pub rate_hz: f64,
    /// RK4 steps of the plant per control period.
    pub substeps: usize,
    /// Held (digital) or continuous control.
    pub sampling: Sampling,
    /// The plant.
    pub engine: Engine,
    /// Relative error of the payload mass in the controller's model: its payload mass is
    /// (1 + payload_error) times the true one (0.2 for +20 %). Needs a model with a payload.
    pub payload_error: f64,
    /// Symmetric actuator limit (N·m).
    pub torque_limit: Option<f64>,
    /// Measurement noise.
    pub noise: NoiseStd,
    /// Seed of the noise.
    pub seed: u64,
    /// Computed-torque gains.
    pub computed_torque: ComputedTorqueGains,
    /// PD gains, by bandwidth at the trajectory's start pose.
    pub pd: PdBandwidth,
}

impl Default for ControlOptions {
    /// 1 kHz held control of the reduced model, one RK4 step per period, exact model, no
    /// limit, no noise (seed 1), computed torque ω_n = 25 rad/s, PD ω = 40 rad/s, ζ = 1.
    fn default() -> Self {
        ControlOptions {
            rate_hz: 1000.0,
            substeps: 1,
            sampling: Sampling::Hold,
            engine: Engine::Reduced,
            payload_error: 0.0,
            torque_limit: None,
            noise: NoiseStd::NONE,
            seed: 1,
            computed_torque: ComputedTorqueGains::default(),
            pd: PdBandwidth::default(),
        }
    }
}

/// The controller's model: `model` with its payload mass scaled by 1 + `payload_error`
/// (inertia and centre of mass unchanged). Errors if the error is not > −1 or the model has
/// no payload while the error is not zero.
pub fn controller_model(model: &Model, payload_error: f64) -> Result<Model, SimError> {
    if payload_error == 0.0 {
        return Ok(model.clone());
    }
    if !(payload_error.is_finite() && payload_error > -1.0) {
        return Err(SimError::BadOption {
            name: "payload error",
            value: payload_error,
            why: "must be a finite fraction > -1 (0.2 for +20 %)",
        });
    }
    let Some(p) = model.payload() else {
        return Err(SimError::BadOption {
            name: "payload error",
            value: payload_error,
            why: "the model has no payload to misestimate",
        });
    };
    Ok(model.with_payload(Some(PlatformBody {
        mass: p.mass * (1.0 + payload_error),
        ..*p
    }))?)
}

/// The PD gains [`control_run`] uses: [`PdGains::from_bandwidth`] of the controller's model
/// at the trajectory's start pose.
pub fn pd_gains(
    controller: &Model,
    trajectory: &Trajectory,
    mode: WorkingMode,
    bandwidth: &PdBandwidth,
) -> Result<PdGains, SimError> {
    PdGains::from_bandwidth(
        controller,
        mode,
        &start_state(trajectory).x,
        bandwidth.omega,
        bandwidth.zeta,
    )
    .map_err(|e| SimError::Start(e.into()))
}

/// One closed-loop run of `kind` tracking `trajectory` from its start state over its whole
/// duration, with the options (module docs).
pub fn control_run(
    model: &Model,
    trajectory: &Trajectory,
    mode: WorkingMode,
    kind: ControllerKind,
    options: &ControlOptions,
) -> Result<SimRun, SimError> {
    let sim = SimOptions {
        start_time: trajectory.start_time(),
        duration: trajectory.duration(),
        rate_hz: options.rate_hz,
        sampling: options.sampling,
        torque_limit: options.torque_limit,
        noise: options.noise,
        seed: options.seed,
    };
    sim.validate()?;
    let ctrl_model = controller_model(model, options.payload_error)?;
    let mut slot = None;
    let mut plant = make_plant(
        options.engine,
        model,
        mode,
        &start_state(trajectory),
        options.substeps,
        &mut slot,
    )?;
    match kind {
        ControllerKind::ComputedTorque => {
            let mut c = ComputedTorque::new(
                ReducedModel::new(&ctrl_model, mode),
                trajectory,
                options.computed_torque,
            );
            run_closed_loop(plant.as_mut(), &mut c, trajectory, &sim)
        }
        ControllerKind::Pd => {
            let gains = pd_gains(&ctrl_model, trajectory, mode, &options.pd)?;
            let mut c = JointPd {
                model: &ctrl_model,
                mode,
                reference: trajectory,
                gains,
            };
            run_closed_loop(plant.as_mut(), &mut c, trajectory, &sim)
        }
    }
}

/// Both controllers on one trajectory with the same options.
#[derive(Debug, Clone, PartialEq)]
pub struct ControlStudy {
    /// The options used.
    pub options: ControlOptions,
    /// The PD gains used.
    pub pd_gains: PdGains,
    /// The computed-torque run.
    pub computed_torque: SimRun,
    /// The PD run.
    pub pd: SimRun,
}

/// Computed-torque and PD control of `trajectory` (module docs).
pub fn control(
    model: &Model,
    trajectory: &Trajectory,
    mode: WorkingMode,
    options: &ControlOptions,
) -> Result<ControlStudy, SimError> {
    let ctrl_model = controller_model(model, options.payload_error)?;
    Ok(ControlStudy {
        options: *options,
        pd_gains: pd_gains(&ctrl_model, trajectory, mode, &options.pd)?,
        computed_torque: control_run(
            model,
            trajectory,
            mode,
            ControllerKind::ComputedTorque,
            options,
        )?,
        pd: control_run(model, trajectory, mode, ControllerKind::Pd, options)?,
    })
}
