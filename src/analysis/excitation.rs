//! Optimal excitation: a `kind = "fourier"` trajectory (see [`crate::trajectory::fourier`])
//! whose stacked base regressor is as well conditioned as possible, so that the base
//! parameters are identified from it with the least amplification of the noise.
//!
//! The free parameters are the centre c and the coefficients a_k, b_k (k = 1..K) of the
//! three task coordinates, 3 + 6K numbers in a box (c_z within ±¼ of the level room of
//! [`level_room`] about the home pose, tilt centres within ±3°, coefficients of harmonic k
//! within ±(½ of that room, 12°)/k). The objective is the condition number of the base
//! regressor stacked over [`ExciteOptions::samples`] equally spaced instants, its columns
//! scaled to unit norm ([`condition_number`]). The constraints, on the same instants with
//! a 10 % margin and then densely on the result:
//!
//! - usable: every pose reachable, |sin(φ − θ)| ≥ [`MIN_ELBOW_SINE`] on every leg and the
//!   parallel measure ≥ [`MIN_PARALLEL_MEASURE`] (the thresholds of the trajectory check);
//! - inside the model's `[limits]`;
//! - with an `[actuator]` section giving them: |τ_i| ≤ peak_torque (the model's own drive
//!   torques, rigid bodies and drives by the regressor) and |θ̇_i| ≤ max_speed (while
//!   optimising, |τ_i|, |θ̇_i| ≤ limit/(1 + margin)).
//!
//! The search is the constrained particle swarm and Nelder–Mead polish of
//! [`crate::design::optimise::minimise`], started from a seeded random series (amplitudes
//! halved until it is feasible). The result is checked densely ([`validate`], torques and
//! speeds at [`DENSE`] instants); if it fails there, the largest step λ ∈ [0, 1] from the seed
//! towards it that passes is taken (bisection).

use nalgebra::{DMatrix, Vector3};
use thiserror::Error;

use crate::design::optimise::{minimise, OptimiseSettings, Trial};
use crate::identification::base::{base_parameters, condition_number, BaseParameters};
use crate::identification::regressor::{regressor, standard_parameters, StandardParameters};
use crate::identification::sampling::SplitMix64;
use crate::kinematics::inverse::WorkingMode;
use crate::kinematics::singularity::singularity_measures;
use crate::kinematics::velocity::KinematicState;
use crate::trajectory::{
    validate, FourierSeries, Trajectory, MAX_HARMONICS, MIN_ELBOW_SINE, MIN_PARALLEL_MEASURE,
};
use crate::Model;

/// Relative margin on the usability thresholds while optimising on the sampled instants.
pub const MARGIN: f64 = 0.1;
/// Instants of the dense check of the torques and speeds of the result.
pub const DENSE: usize = 2000;

/// Options of [`excite`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ExciteOptions {
    /// Working mode of the legs.
    pub mode: WorkingMode,
    /// Duration S (s).
    pub duration: f64,
    /// Harmonics K (1..=[`MAX_HARMONICS`]).
    pub harmonics: usize,
    /// Instants the regressor is stacked over.
    pub samples: usize,
    /// Seed of the start and of the swarm.
    pub seed: u64,
    /// Particles of the swarm.
    pub particles: usize,
    /// Iterations of the swarm.
    pub iterations: u64,
    /// Iterations of the Nelder–Mead polish.
    pub polish_iterations: u64,
}

impl Default for ExciteOptions {
    fn default() -> Self {
        ExciteOptions {
            mode: WorkingMode::OOO,
            duration: 20.0,
            harmonics: 5,
            samples: 100,
            seed: 1,
            particles: 24,
            iterations: 40,
            polish_iterations: 300,
        }
    }
}

/// Why no excitation trajectory was found.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum ExciteError {
    /// An option out of range.
    #[error("{0}")]
    BadOption(String),
    /// The model has no usable pose to excite around.
    #[error("no usable excitation in mode {mode}: {why}")]
    NoStart {
        /// Working mode.
        mode: WorkingMode,
        /// Why.
        why: String,
    },
    /// The optimiser failed.
    #[error("excitation optimisation failed: {0}")]
    Optimiser(String),
}

/// The result of [`excite`].
#[derive(Debug, Clone, PartialEq)]
pub struct Excitation {
    /// The optimised trajectory (`kind = "fourier"`).
    pub trajectory: Trajectory,
    /// The seeded start.
    pub seed_trajectory: Trajectory,
    /// Condition number of the stacked base regressor of the start.
    pub seed_condition: f64,
    /// Condition number of the stacked base regressor of the result.
    pub condition: f64,
    /// The base parameters the regressor is of.
    pub base: BaseParameters,
    /// Objective evaluations of the search.
    pub evaluations: usize,
    /// The step from the seed to the optimum kept after the dense check (1 = the optimum).
    pub step: f64,
    /// Largest |τ_i| per actuator along the result (N·m, joint side, the model's drives).
    pub peak_torque: [f64; 3],
    /// Largest |θ̇_i| per actuator (rad/s).
    pub peak_speed: [f64; 3],
    /// Smallest |sin(φ − θ)| and parallel measure along the result (dense check).
    pub min_elbow_sine: f64,
    /// Smallest parallel measure along the result (dense check).
    pub min_parallel: f64,
}

/// What one candidate does on a set of instants.
struct Evaluation {
    /// Condition number of the stacked base regressor (∞ when rank deficient or unusable).
    condition: f64,
    /// Constraint violation (0 = feasible).
    violation: f64,
    peak_torque: [f64; 3],
    peak_speed: [f64; 3],
}

/// The fixed context of an excitation problem.
struct Problem<'m> {
    model: &'m Model,
    mode: WorkingMode,
    base: BaseParameters,
    pi: StandardParameters,
    limits: Option<crate::workspace::Evaluator<'m>>,
    peak_torque: Option<f64>,
    max_speed: Option<f64>,
    duration: f64,
    harmonics: usize,
}

impl Problem<'_> {
    fn series(&self, p: &[f64]) -> FourierSeries {
        let v = |k: usize| Vector3::new(p[k], p[k + 1], p[k + 2]);
        FourierSeries {
            start: 0.0,
            duration: self.duration,
            centre: v(0),
            sin: (0..self.harmonics).map(|k| v(3 + 6 * k)).collect(),
            cos: (0..self.harmonics).map(|k| v(6 + 6 * k)).collect(),
        }
    }

    /// The candidate on `n` equally spaced interior instants, with thresholds raised by
    /// `margin` (relative).
    fn evaluate(&self, series: &FourierSeries, n: usize, margin: f64) -> Evaluation {
        let r = self.base.len();
        let mut w = DMatrix::<f64>::zeros(3 * n, r);
        let mut violation = 0.0;
        let mut peak_torque = [0.0f64; 3];
        let mut peak_speed = [0.0f64; 3];
        let elbow_min = MIN_ELBOW_SINE * (1.0 + margin);
        let parallel_min = MIN_PARALLEL_MEASURE * (1.0 + margin);
        for s in 0..n {
            let t = series.duration * (s as f64 + 0.5) / n as f64;
            let p = series.eval(t);
            let Ok(ks) = KinematicState::from_task(self.model, &p.x, &p.x_dot, self.mode) else {
                violation += 1.0;
                continue;
            };
            let joints = ks.joints();
            for i in 0..3 {
                let e = (joints.phi[i] - joints.theta[i]).sin().abs();
                violation += (elbow_min - e).max(0.0);
            }
            let measure = singularity_measures(self.model, &ks.pose, &joints).parallel;
            if measure.is_nan() {
                violation += 1.0;
                continue;
            }
            violation += (parallel_min - measure).max(0.0);
            if let Some(b) = self
                .limits
                .as_ref()
                .and_then(|ev| ev.limit_breach(&ks.pose, &joints))
            {
                violation += 0.1 + (b.value - b.value.clamp(b.range[0], b.range[1])).abs();
            }
            let Ok(y) = regressor(self.model, &ks, &p.x_ddot) else {
                violation += 1.0;
                continue;
            };
            let tau = y.torques(&self.pi);
            let theta_dot = ks.theta.rate(&p.x_dot);
            for i in 0..3 {
                peak_torque[i] = peak_torque[i].max(tau[i].abs());
                peak_speed[i] = peak_speed[i].max(theta_dot[i].abs());
                if let Some(m) = self.peak_torque {
                    violation += (tau[i].abs() * (1.0 + margin) / m - 1.0).max(0.0);
                }
                if let Some(m) = self.max_speed {
                    violation += (theta_dot[i].abs() * (1.0 + margin) / m - 1.0).max(0.0);
                }
            }
            let yb = self.base.base_columns(&y.y);
            w.view_mut((3 * s, 0), (3, r)).copy_from(&yb);
        }
        let condition = if violation > 0.0 || !violation.is_finite() {
            f64::INFINITY
        } else {
            condition_number(&w)
        };
        Evaluation {
            condition,
            violation: if violation.is_finite() {
                violation
            } else {
                1e6
            },
            peak_torque,
            peak_speed,
        }
    }
}

/// The condition number of the base regressor of `model` in `mode` stacked over `samples`
/// equally spaced interior instants of `trajectory` (columns scaled to unit norm; ∞ when an
/// instant is unusable or the stack is rank deficient).
pub fn trajectory_condition(
    model: &Model,
    trajectory: &Trajectory,
    mode: WorkingMode,
    samples: usize,
) -> f64 {
    let base = base_parameters(model, mode, model.actuator().is_some());
    let r = base.len();
    let mut w = DMatrix::<f64>::zeros(3 * samples, r);
    let (t0, d) = (trajectory.start_time(), trajectory.duration());
    for s in 0..samples {
        let p = trajectory.eval(t0 + d * (s as f64 + 0.5) / samples as f64);
        let Ok(ks) = KinematicState::from_task(model, &p.x, &p.x_dot, mode) else {
            return f64::INFINITY;
        };
        let Ok(y) = regressor(model, &ks, &p.x_ddot) else {
            return f64::INFINITY;
        };
        w.view_mut((3 * s, 0), (3, r))
            .copy_from(&base.base_columns(&y.y));
    }
    condition_number(&w)
}

/// How far (m) the level pose can move up and down from height `z` with every leg at
/// |sin(φ − θ)| ≥ [`MIN_ELBOW_SINE`]·(1 + [`MARGIN`]) and the parallel measure above
/// [`MIN_PARALLEL_MEASURE`]·(1 + [`MARGIN`]): the smaller of the two, scanned in steps of
/// 1/1000 of l1 + l2.
pub fn level_room(model: &Model, mode: WorkingMode, z: f64) -> f64 {
    let step = (model.l1() + model.l2()) / 1000.0;
    let usable = |z: f64| {
        let Ok(ks) =
            KinematicState::from_task(model, &Vector3::new(z, 0.0, 0.0), &Vector3::zeros(), mode)
        else {
            return false;
        };
        let joints = ks.joints();
        (0..3).all(|i| {
            (joints.phi[i] - joints.theta[i]).sin().abs() >= MIN_ELBOW_SINE * (1.0 + MARGIN)
        }) && singularity_measures(model, &ks.pose, &joints).parallel
            >= MIN_PARALLEL_MEASURE * (1.0 + MARGIN)
    };
    let mut room = [0.0f64; 2];
    for (d, sign) in [1.0, -1.0].into_iter().enumerate() {
        for k in 0..1000 {
            if !usable(z + sign * step * k as f64) {
                break;
            }
            room[d] = step * k as f64;
        }
    }
    room[0].min(room[1])
}

/// The excitation trajectory of `model` (module docs).
pub fn excite(model: &Model, opts: &ExciteOptions) -> Result<Excitation, ExciteError> {
    if !(opts.duration.is_finite() && opts.duration > 0.0 && opts.duration <= 1e4) {
        return Err(ExciteError::BadOption(format!(
            "--duration {} s must be a finite number in (0, 10000]",
            opts.duration
        )));
    }
    if !(1..=MAX_HARMONICS).contains(&opts.harmonics) {
        return Err(ExciteError::BadOption(format!(
            "--harmonics {} must be in 1..={MAX_HARMONICS}",
            opts.harmonics
        )));
    }
    let mode = opts.mode;
    let home = crate::identification::estimate::home_pose(model, mode).ok_or_else(|| {
        ExciteError::NoStart {
            mode,
            why: "no home pose and no level pose keeps every leg with |sin(phi - theta)| >= 0.2"
                .into(),
        }
    })?;
    let (mid, quarter) = (home.o7.z, 0.5 * level_room(model, mode, home.o7.z));
    if quarter <= 0.0 {
        return Err(ExciteError::NoStart {
            mode,
            why: format!(
                "the level pose at the home height O7z = {:.4} m is not usable",
                home.o7.z
            ),
        });
    }
    let limits = if model.limits().is_empty() {
        None
    } else {
        Some(
            crate::workspace::Evaluator::limits_only(model, mode).map_err(|e| {
                ExciteError::NoStart {
                    mode,
                    why: format!("joint limits: {e}"),
                }
            })?,
        )
    };
    let actuator = model.actuator();
    let problem = Problem {
        model,
        mode,
        base: base_parameters(model, mode, actuator.is_some()),
        pi: standard_parameters(model),
        limits,
        peak_torque: actuator.and_then(|a| a.peak_torque),
        max_speed: actuator.and_then(|a| a.max_speed),
        duration: opts.duration,
        harmonics: opts.harmonics,
    };
    let tilt = 12f64.to_radians();
    let mut bounds = vec![
        [mid - 0.5 * quarter, mid + 0.5 * quarter],
        [-3f64.to_radians(), 3f64.to_radians()],
        [-3f64.to_radians(), 3f64.to_radians()],
    ];
    for k in 1..=opts.harmonics {
        let kk = k as f64;
        for _ in 0..2 {
            bounds.push([-quarter / kk, quarter / kk]);
            bounds.push([-tilt / kk, tilt / kk]);
            bounds.push([-tilt / kk, tilt / kk]);
        }
    }
    let n = opts.samples.max(4);
    let trial = |p: &[f64]| {
        let e = problem.evaluate(&problem.series(p), n, MARGIN);
        Trial {
            objective: if e.violation == 0.0 {
                e.condition
            } else {
                f64::NAN
            },
            violation: e.violation,
        }
    };
    // The seeded start: random coefficients at 30 % of their bounds, halved until feasible.
    let mut rng = SplitMix64::new(opts.seed);
    let mut seed_p: Vec<f64> = bounds
        .iter()
        .enumerate()
        .map(|(j, [a, b])| {
            if j < 3 {
                0.5 * (a + b) * (j == 0) as u8 as f64
            } else {
                0.3 * rng.range(*a, *b)
            }
        })
        .collect();
    let mut seed_trial = trial(&seed_p);
    for _ in 0..30 {
        if seed_trial.feasible() {
            break;
        }
        for v in &mut seed_p[3..] {
            *v *= 0.5;
        }
        seed_trial = trial(&seed_p);
    }
    if !seed_trial.feasible() {
        return Err(ExciteError::NoStart {
            mode,
            why: format!(
                "no small motion about the level pose at O7z = {mid:.4} m is usable (reach, singularities, limits or drives)"
            ),
        });
    }
    let settings = OptimiseSettings {
        particles: opts.particles,
        iterations: opts.iterations,
        polish_iterations: opts.polish_iterations,
        seed: opts.seed,
    };
    let optimum = minimise(&bounds, &trial, &[(seed_p.clone(), seed_trial)], &settings)
        .map_err(ExciteError::Optimiser)?;
    let evaluations = optimum.history.len();
    // Dense acceptance: the largest step from the seed towards the optimum that passes.
    let accept = |p: &[f64]| -> Option<(Trajectory, Evaluation, f64, f64)> {
        let traj = Trajectory::fourier(
            problem.series(p),
            Some(mode),
            Some(format!(
                "excitation: {} harmonics over {} s",
                opts.harmonics, opts.duration
            )),
        )
        .ok()?;
        let report = validate(model, &traj, mode).ok()?;
        let e = problem.evaluate(traj.fourier_series()?, DENSE, 0.0);
        (e.violation == 0.0).then_some((traj, e, report.min_elbow_sine.0, report.min_parallel.0))
    };
    let blend = |lambda: f64| -> Vec<f64> {
        seed_p
            .iter()
            .zip(&optimum.x)
            .map(|(s, o)| s + lambda * (o - s))
            .collect()
    };
    let (mut step, mut best) = (1.0, accept(&optimum.x));
    if best.is_none() {
        let (mut lo_l, mut hi_l) = (0.0, 1.0);
        best = accept(&seed_p);
        step = 0.0;
        for _ in 0..12 {
            let m = 0.5 * (lo_l + hi_l);
            match accept(&blend(m)) {
                Some(b) => {
                    lo_l = m;
                    step = m;
                    best = Some(b);
                }
                None => hi_l = m,
            }
        }
    }
    let (trajectory, e, min_elbow_sine, min_parallel) =
        best.ok_or_else(|| ExciteError::NoStart {
            mode,
            why: "the seeded start fails the dense trajectory check".into(),
        })?;
    let seed_trajectory = Trajectory::fourier(problem.series(&seed_p), Some(mode), None)
        .map_err(|e| ExciteError::Optimiser(e.to_string()))?;
    Ok(Excitation {
        seed_condition: seed_trial.objective,
        condition: problem
            .evaluate(trajectory.fourier_series().expect("fourier"), n, 0.0)
            .condition,
        trajectory,
        seed_trajectory,
        base: problem.base,
        evaluations,
        step,
        peak_torque: e.peak_torque,
        peak_speed: e.peak_speed,
        min_elbow_sine,
        min_parallel,
    })
}
