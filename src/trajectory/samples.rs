//! A trajectory sampled with its complete kinematics and dynamics: task and dependent
//! coordinates, joint angles and rates, the actuator torques by both analytic methods, the
//! spherical-joint forces, and the power balance as a running check.
//!
//! Each sample is independent, so sampling runs in parallel (rayon). Per sample: one
//! [`KinematicState`] feeds the virtual-work torques, and its joint angles, rates and
//! accelerations are the mechanism state of the Lagrange path
//! ([`lagrange::solve_state`]: the left-hand sides and the multipliers only), with the
//! cosines and sines of the joint angles that the maps were computed with. The power residual
//!
//! ```text
//!   r(t) = Σ τ_i θ̇_i + F·Ȯ7 − d/dt (T + V)
//! ```
//!
//! uses the virtual-work τ and the energies of [`crate::dynamics::energy`] differentiated
//! exactly by a dual number along (q, q̇) → (q̇, q̈) of that mechanism state
//! ([`energy_rate_dual`]): a check of the torques by energy conservation, independent of
//! both methods.

use std::sync::atomic::{AtomicBool, Ordering};

use nalgebra::Vector3;
use rayon::prelude::*;

use super::Trajectory;
use crate::dynamics::energy::energy_rate_dual;
use crate::dynamics::lagrange::{self, LagrangeConstants};
use crate::dynamics::{virtual_work, DynamicsError, TaskState};
use crate::kinematics::inverse::{solve_legs_cos_sin, JointCosSin, WorkingMode};
use crate::kinematics::singularity::SingularityMeasures;
use crate::kinematics::velocity::KinematicState;
use crate::state::{CoordinateRates, MechanismState};
use crate::{KinematicsError, Model};

/// One instant of an analysed trajectory. SI units, base frame.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Sample {
    /// Time (s).
    pub t: f64,
    /// Task coordinates x = (O7z, ψx, ψy) (m, rad, rad), ẋ and ẍ.
    pub x: [Vector3<f64>; 3],
    /// Dependent coordinates (O7x, O7y, ψz) (m, m, rad) and their rates and accelerations.
    pub dependent: [Vector3<f64>; 3],
    /// θ (rad), θ̇ (rad/s), θ̈ (rad/s²).
    pub theta: [Vector3<f64>; 3],
    /// φ (rad), φ̇ (rad/s), φ̈ (rad/s²).
    pub phi: [Vector3<f64>; 3],
    /// Actuator torques by virtual work (N·m).
    pub tau_virtual_work: Vector3<f64>,
    /// Actuator torques by Lagrange's equations (N·m).
    pub tau_lagrange: Vector3<f64>,
    /// Force of upper link i on the platform at S_i (N, base frame), from the multipliers.
    pub sphere_forces: [Vector3<f64>; 3],
    /// Σ τ_i θ̇_i (W), virtual-work τ.
    pub actuator_power: f64,
    /// Σ τ_i θ̇_i + F·Ȯ7 − d/dt(T + V) − Σ f(θ̇_i) θ̇_i (W), the last sum the power the
    /// drives' friction dissipates (with an `[actuator]` section): zero up to round-off.
    pub power_residual: f64,
    /// d/dt(T + V) (W), the scale of the residual.
    pub energy_rate: f64,
    /// Closeness to singularities (1 good, 0 singular).
    pub singularity: SingularityMeasures,
}

/// A sample that could not be analysed, with its time.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("t = {t:.4} s: {error}")]
pub struct SampleError {
    /// Time of the sample (s).
    pub t: f64,
    /// What went wrong there.
    pub error: DynamicsError,
}

/// Analyses one state at time `t`.
pub fn analyse(model: &Model, t: f64, state: &TaskState) -> Result<Sample, DynamicsError> {
    analyse_with(model, &LagrangeConstants::new(model), t, state)
}

/// [`analyse`] with the model's Lagrange constants formed once by the caller; the sample is
/// built where the caller keeps it (no zeroed slot written over).
#[inline(always)]
fn analyse_with(
    model: &Model,
    consts: &LagrangeConstants,
    t: f64,
    state: &TaskState,
) -> Result<Sample, DynamicsError> {
    // Borrowed where they lie, not moved out of the results (the state is a few kB).
    let ks = KinematicState::from_task(model, &state.x, &state.x_dot, state.mode);
    let ks = ks.as_ref().map_err(Clone::clone)?;
    let motion = ks.motion(&state.x_ddot);
    let tau_vw = virtual_work::torques(model, ks, &state.x_ddot)?;
    // The mechanism state of the kinematics above, shared with the Lagrange path.
    let coordinate_rates =
        |theta: Vector3<f64>, phi: Vector3<f64>, dep: Vector3<f64>, x: &Vector3<f64>| {
            CoordinateRates {
                theta: theta.into(),
                phi: phi.into(),
                o7: Vector3::new(dep.x, dep.y, x.x),
                psi: Vector3::new(x.y, x.z, dep.z),
            }
        };
    let mechanism = MechanismState {
        pose: ks.pose,
        joints: ks.joints(),
        rate: coordinate_rates(
            motion.theta_dot,
            motion.phi_dot,
            motion.dependent_dot,
            &state.x_dot,
        ),
        acceleration: coordinate_rates(
            motion.theta_ddot,
            motion.phi_ddot,
            motion.dependent_ddot,
            &state.x_ddot,
        ),
    };
    let joints = joint_cos_sin(model, ks, state.mode)?;
    let lag = lagrange::solve_state(model, consts, &mechanism, &joints, state)?;
    // The energies differentiated exactly along the motion: independent of both methods.
    let [q, q_dot, q_ddot] = lagrange::generalized(&mechanism);
    let energy_rate = energy_rate_dual(model, &q.into(), &q_dot.into(), &q_ddot.into());
    let actuator_power = tau_vw.dot(&motion.theta_dot);
    let o7_dot = mechanism.rate.o7;
    let mut power_residual = actuator_power + model.external_force().dot(&o7_dot) - energy_rate;
    if let Some(drive) = model.actuator() {
        // The drives' friction turns Σ f(θ̇_i) θ̇_i into heat (the rotors' kinetic energy is
        // in T).
        let theta_dot = &motion.theta_dot;
        power_residual -= (0..3)
            .map(|i| drive.friction_torque(theta_dot[i]) * theta_dot[i])
            .sum::<f64>();
    }
    let d = ks.pose;
    Ok(Sample {
        t,
        x: [state.x, state.x_dot, state.x_ddot],
        dependent: [
            Vector3::new(d.o7.x, d.o7.y, d.psi_z()),
            motion.dependent_dot,
            motion.dependent_ddot,
        ],
        theta: [
            Vector3::from(mechanism.joints.theta),
            motion.theta_dot,
            motion.theta_ddot,
        ],
        phi: [
            Vector3::from(mechanism.joints.phi),
            motion.phi_dot,
            motion.phi_ddot,
        ],
        tau_virtual_work: tau_vw,
        tau_lagrange: lag.tau,
        sphere_forces: lag.sphere_forces,
        actuator_power,
        power_residual,
        energy_rate,
        singularity: SingularityMeasures::from_constraints(model, &ks.constraints),
    })
}

/// The cosines and sines of the joints of `ks` as [`solve_legs_cos_sin`] gives them for its
/// pose in `mode`: those the maps were computed with when every elbow is regular (the maps of
/// [`KinematicState::from_task`] then come from that solution, bit for bit), else solved again.
fn joint_cos_sin(
    model: &Model,
    ks: &KinematicState,
    mode: WorkingMode,
) -> Result<JointCosSin, KinematicsError> {
    let c = &ks.cos_sin;
    // Twice the regularity margin of `from_task` (1e-6): the sines of the angles there differ
    // from the solver's only in the last bits.
    let regular = (0..3)
        .all(|i| (c.sin_phi[i] * c.cos_theta[i] - c.cos_phi[i] * c.sin_theta[i]).abs() >= 2e-6);
    if regular {
        Ok(*c)
    } else {
        Ok(JointCosSin::of_mode(
            &solve_legs_cos_sin(model, &ks.pose)?,
            mode,
        ))
    }
}

/// Samples `trajectory` at `rate_hz` (first and last instants included) in working mode
/// `mode`, in parallel. The first failing instant is returned as the error. The rate is
/// expected to give a valid sampling ([`Trajectory::sample_times`], which
/// [`crate::analysis::trajectory::TrajectoryAnalysis`] checks first and reports with its own
/// message); one that does not is reported at the start time as a rate that is not a finite
/// number.
pub fn sample_trajectory(
    model: &Model,
    trajectory: &Trajectory,
    mode: WorkingMode,
    rate_hz: f64,
) -> Result<Vec<Sample>, SampleError> {
    let times: Vec<f64> = trajectory
        .sample_times(1.0 / rate_hz)
        .map_err(|_| SampleError {
            t: trajectory.start_time(),
            error: KinematicsError::NotFinite {
                name: "rate",
                value: rate_hz,
            }
            .into(),
        })?
        .collect();
    let consts = LagrangeConstants::new(model);
    let sample = |t: f64| {
        analyse_with(model, &consts, t, &trajectory.state(t, mode))
            .map_err(|error| SampleError { t, error })
    };
    // Collected in place by the worker threads: one allocation, first touched (and so
    // faulted in) in parallel, never filled twice. After a failure the remaining instants
    // are skipped; the earliest failing one is found again below.
    let failed = AtomicBool::new(false);
    let mut samples = Vec::new();
    times
        .par_iter()
        .with_min_len(512)
        .map(|&t| {
            if failed.load(Ordering::Relaxed) {
                return Sample::default();
            }
            sample(t).unwrap_or_else(|_| {
                failed.store(true, Ordering::Relaxed);
                Sample::default()
            })
        })
        .collect_into_vec(&mut samples);
    if failed.into_inner() {
        // Threads stop at whichever failure they meet first: report the earliest instant.
        if let Some(e) = times.iter().find_map(|&t| sample(t).err()) {
            return Err(e);
        }
    }
    Ok(samples)
}

/// The column names of [`write_csv`], in order.
pub fn csv_header() -> Vec<String> {
    // Each group: three names, each with the suffixes of its derivatives.
    let group = |names: [String; 3], suffixes: &[&str]| -> Vec<String> {
        suffixes
            .iter()
            .flat_map(|sfx| names.iter().map(move |n| format!("{n}{sfx}")))
            .collect()
    };
    let numbered = |name: &str| [1, 2, 3].map(|i| format!("{name}{i}"));
    let plain = |names: [&str; 3]| names.map(String::from);
    let rates = ["", "_dot", "_ddot"];
    let mut h = vec!["t".to_string()];
    h.extend(group(plain(["z", "psi_x", "psi_y"]), &rates));
    h.extend(group(plain(["x", "y", "psi_z"]), &rates));
    h.extend(group(numbered("theta"), &rates));
    h.extend(group(numbered("phi"), &rates));
    h.extend(group(numbered("tau"), &["_virtual_work", "_lagrange"]));
    for i in 1..=3 {
        h.extend(group(["x", "y", "z"].map(|c| format!("f{i}{c}")), &[""]));
    }
    h.extend(
        [
            "actuator_power",
            "power_residual",
            "serial_measure",
            "parallel_measure",
        ]
        .map(String::from),
    );
    h
}

/// The samples as CSV text (SI units), with the header of [`csv_header`].
pub fn write_csv(samples: &[Sample]) -> String {
    let mut out = csv_header().join(",");
    out.push('\n');
    let mut row: Vec<f64> = Vec::with_capacity(64);
    for s in samples {
        row.clear();
        row.push(s.t);
        for group in [&s.x, &s.dependent, &s.theta, &s.phi] {
            for v in group.iter() {
                row.extend(v.iter());
            }
        }
        row.extend(s.tau_virtual_work.iter());
        row.extend(s.tau_lagrange.iter());
        for f in &s.sphere_forces {
            row.extend(f.iter());
        }
        row.extend([
            s.actuator_power,
            s.power_residual,
            s.singularity.serial,
            s.singularity.parallel,
        ]);
        let text: Vec<String> = row.iter().map(|v| v.to_string()).collect();
        out.push_str(&text.join(","));
        out.push('\n');
    }
    out
}

/// Peak and RMS figures of one actuator over a sampled trajectory.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ActuatorSummary {
    /// max |τ| (N·m).
    pub peak_torque: f64,
    /// RMS τ over time (N·m), trapezoidal in time.
    pub rms_torque: f64,
    /// max |θ̇| (rad/s).
    pub peak_speed: f64,
    /// max |τ θ̇| (W).
    pub peak_power: f64,
}

/// The actuator summary of a sampled trajectory (virtual-work torques).
pub fn actuator_summary(samples: &[Sample]) -> [ActuatorSummary; 3] {
    std::array::from_fn(|i| {
        let mut s = ActuatorSummary {
            peak_torque: 0.0,
            rms_torque: 0.0,
            peak_speed: 0.0,
            peak_power: 0.0,
        };
        let mut integral = 0.0;
        for (k, p) in samples.iter().enumerate() {
            let tau = p.tau_virtual_work[i];
            let speed = p.theta[1][i];
            s.peak_torque = s.peak_torque.max(tau.abs());
            s.peak_speed = s.peak_speed.max(speed.abs());
            s.peak_power = s.peak_power.max((tau * speed).abs());
            if k > 0 {
                let q = &samples[k - 1];
                integral += 0.5 * (tau * tau + q.tau_virtual_work[i].powi(2)) * (p.t - q.t);
            }
        }
        let duration = samples.last().map_or(0.0, |l| l.t) - samples.first().map_or(0.0, |f| f.t);
        s.rms_torque = if duration > 0.0 {
            (integral / duration).sqrt()
        } else {
            s.peak_torque
        };
        s
    })
}
