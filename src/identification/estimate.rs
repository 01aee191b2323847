//! Identification of the base parameters from measurements, and a physically consistent
//! model that reproduces them.
//!
//! 1. **Poses.** Forward kinematics of every measured θ. The first sample takes, among the
//!    assembly modes whose legs are in the requested working mode, the one nearest the home
//!    pose (the model's `home`, or the computed one of the workspace analysis, see
//!    [`home_pose`]); each later sample takes the assembly mode nearest the previous pose
//!    (distance |Δz|/(l1 + l2) + |Δψx| + |Δψy|), so the motion stays on one branch.
//! 2. **Filtering.** The task coordinates and the torques are put on a uniform grid and
//!    filtered by the same zero-phase low-pass ([`crate::identification::filter`]); ẋ and ẍ are
//!    central differences of the filtered x. The regressor is evaluated at every filtered
//!    state and each of its columns is filtered again by the same filter, as the torques
//!    were (Y π is linear in π, so the filtered torques are the filtered columns times π; this
//!    keeps the Coulomb steps consistent). Samples within 1/f_c of either end are dropped
//!    (the filter's edge effects) and the rest is decimated to 2.5 f_c (parallel filtering
//!    and decimation: the filter removes everything above f_c, so nothing is lost). Each τ
//!    is taken as the torque at its t, like θ: a torque command held over each control period
//!    (zero-order hold) and logged as the held value is, below f_c, the applied torque half a
//!    period early, which biases the estimate; log the torque applied over the period
//!    centred on t (its mean) instead.
//! 3. **Least squares.** W b = τ − τ_F, W stacked from the base regressor
//!    ([`crate::identification::base`]), one row per drive i and decimated sample. Rows where
//!    the filtered joint speed |θ̇_i| is below a threshold are left out: near rest Coulomb
//!    friction is not f_c sign(θ̇) (stiction, the Stribeck dip, a drive's or a simulation's
//!    regularisation), so those rows would bias the fit. The threshold is
//!    [`IdentifyOptions::min_speed`], by default [`DEFAULT_MIN_SPEED_FRACTION`] (5 %) of the
//!    largest |θ̇_i| of the motion; 0 keeps every row. Ordinary least squares first, then each
//!    drive's rows weighted by the inverse of its residual standard deviation σ_i (weighted
//!    least squares). The standard deviations account for the correlation the filter gives
//!    the torque noise: taking the noise as white before filtering (independent between the
//!    drives), the filtered noise of two rows of drive i lags apart has the correlation ρ of
//!    [`noise_correlation`] (about 0.33 between neighbours at the decimation of 2.5 f_c, −0.16
//!    between the next ones, negligible beyond 8/f_c), so with the weighted system W̃ and R
//!    the rows' correlation matrix the covariance of b is the sandwich c A (W̃ᵀ R W̃) A,
//!    A = (W̃ᵀ W̃)⁻¹, with c = |r̃|² / (m − tr(A W̃ᵀ R W̃)) the unbiased noise scale from the m
//!    weighted residuals r̃ (|r̃|²/(m − r) when R = I). The condition number is that of W with
//!    unit-norm columns.
//! 4. **Consistent model.** The standard parameters closest to the nominal ones in the scaled
//!    norm Σ_j ((π_j − π_nom,j)/s_j)² that reproduce the base parameters exactly, K π = b:
//!    π = π_nom + S² Kᵀ (K S² Kᵀ)⁻¹ (b − K π_nom), s_j = max(|π_nom,j|, a floor of 1 % of the
//!    largest nominal value of the same kind). What the data cannot tell (the null space of K)
//!    stays nominal in that norm. The payload of the nominal model is kept and the platform
//!    takes the rest of the platform-and-payload body; if that rest is not a rigid body (a
//!    non-positive mass or an inertia that is not positive definite or breaks the triangle
//!    inequality), platform and payload are merged into the platform. The result must pass
//!    every check of [`Model`] (positive masses, positive link inertias, positive definite
//!    platform inertia with the triangle inequalities, non-negative drive parameters). If
//!    the projection is not consistent, the null space of K is searched (Nelder–Mead with a
//!    penalty on the consistency margins). If no point of it is consistent (noise along a
//!    poorly excited direction pushes b just outside the set of consistent base parameters),
//!    the model takes the nearest consistent base parameters in the Mahalanobis distance of
//!    the estimate, (K π − b)ᵀ C⁻¹ (K π − b) with C the covariance of b, so it moves b along
//!    the poorly determined directions only; the constraints (positive definite 2 × 2 blocks
//!    [J h; h m] of the links, the 4 × 4 pseudo-inertia [½ tr(J) I − J, h; hᵀ, m] of the
//!    platform-and-payload body, which is positive definite exactly when the mass is positive
//!    and the inertia positive definite with the triangle inequalities, non-negative drive
//!    terms) are convex in π, so this is a convex problem, solved by a log-barrier Newton
//!    method from the nominal parameters ([`nearest_consistent_parameters`]); the distance is
//!    reported. Should that fail too, the reproduced base parameters are moved toward the
//!    nominal ones by the smallest fraction λ that admits a consistent model, and λ is
//!    reported.

use nalgebra::{DMatrix, DVector, Matrix3, Vector3};

use super::base::{base_parameters, condition_number, BaseParameters};
use super::filter::{default_cutoff, derivatives, filtfilt, noise_correlation, resample_uniform};
use super::measurements::{IdentifyError, Measurements};
use super::regressor::{
    regressor_of_state, standard_parameters, StandardParameters, DRIVE, N_STANDARD, PLATFORM,
};
use super::sampling::level_height_range;
use crate::actuator::Actuator;
use crate::dynamics::TaskState;
use crate::kinematics::forward::forward_kinematics;
use crate::kinematics::inverse::WorkingMode;
use crate::model::{Link, PlatformBody};
use crate::platform_body::inertia_elements;
use crate::{Model, Pose};

/// Fewest samples accepted.
pub const MIN_SAMPLES: usize = 50;
/// Largest condition number of the scaled base regressor accepted: above it some base
/// parameter is not excited.
pub const MAX_CONDITION: f64 = 1e7;

/// The default speed threshold of the rows, as a fraction of the largest joint speed of the
/// motion: rows of drive i where |θ̇_i| is below 5 % of the peak |θ̇| (over the three drives)
/// are left out of the least squares (module documentation, step 3).
pub const DEFAULT_MIN_SPEED_FRACTION: f64 = 0.05;

/// Options of [`identify`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IdentifyOptions {
    /// The working mode of the legs.
    pub mode: WorkingMode,
    /// Low-pass cutoff (Hz); `None` chooses it from the data ([`default_cutoff`]).
    pub cutoff_hz: Option<f64>,
    /// Speed threshold (rad/s, joint side): the rows of drive i where the filtered |θ̇_i| is
    /// below it are left out of the least squares; `None` takes
    /// [`DEFAULT_MIN_SPEED_FRACTION`] of the largest |θ̇_i| of the motion, `Some(0.0)` keeps
    /// every row.
    pub min_speed: Option<f64>,
}

impl Default for IdentifyOptions {
    /// Working mode ooo, the default cutoff and the default speed threshold.
    fn default() -> Self {
        IdentifyOptions {
            mode: WorkingMode::OOO,
            cutoff_hz: None,
            min_speed: None,
        }
    }
}

/// The result of [`identify`].
#[derive(Debug, Clone)]
pub struct Identification {
    /// Samples read.
    pub samples: usize,
    /// Decimated samples used by the least squares (after trimming and decimation, those with
    /// at least one drive above the speed threshold).
    pub used: usize,
    /// Rows used by the least squares: one per drive and decimated sample whose |θ̇_i| is at
    /// least `min_speed`.
    pub rows: usize,
    /// The low-pass cutoff used (Hz).
    pub cutoff_hz: f64,
    /// The speed threshold used (rad/s).
    pub min_speed: f64,
    /// Condition number of the scaled, stacked base regressor.
    pub condition_number: f64,
    /// The base parameters' definition.
    pub base: BaseParameters,
    /// Identified base parameters.
    pub values: DVector<f64>,
    /// Their standard deviations.
    pub std: DVector<f64>,
    /// Their values in the nominal model.
    pub nominal: DVector<f64>,
    /// RMS of measured (filtered) minus predicted torque per actuator (N·m).
    pub rms_residual_nm: [f64; 3],
    /// Times of the filtered samples kept (s).
    pub t: Vec<f64>,
    /// Filtered measured torques (N·m).
    pub measured: Vec<[f64; 3]>,
    /// Torques of the identified base parameters (N·m).
    pub predicted: Vec<[f64; 3]>,
    /// The identified standard parameters (those of `model`).
    pub standard: StandardParameters,
    /// The physically consistent identified model.
    pub model: Model,
    /// Whether the payload had to be merged into the platform.
    pub merged_payload: bool,
    /// When the identified base parameters admit no physically consistent model: the
    /// Mahalanobis distance √((b_m − b)ᵀ C⁻¹ (b_m − b)) (in standard deviations, C the
    /// covariance of b) of the base parameters b_m of the model, the nearest consistent ones
    /// in that distance; 0 when the model reproduces b exactly.
    pub moved_sigma: f64,
    /// λ: the model reproduces b + λ (b_nominal − b); 0 unless neither an exact model nor the
    /// nearest consistent one could be found (a last resort).
    pub shrink: f64,
}

/// The home pose of a working mode: the model's `home` key if given, else the computed home
/// pose of the workspace analysis ([`crate::workspace::home_pose`]), else the level pose at the
/// middle of the heights where the mode reaches with every leg away from its serial
/// singularity.
pub fn home_pose(model: &Model, mode: WorkingMode) -> Option<Pose> {
    let given = model.home().or_else(|| {
        let ev =
            crate::workspace::Evaluator::new(model, mode, crate::workspace::Thresholds::default())
                .ok()?;
        crate::workspace::home_pose(&ev).ok()
    });
    if let Some([z, psi_x, psi_y]) = given {
        if let Ok(p) = Pose::new(model, z, psi_x, psi_y) {
            return Some(p);
        }
    }
    let (lo, hi) = level_height_range(model, mode)?;
    Pose::new(model, 0.5 * (lo + hi), 0.0, 0.0).ok()
}

fn distance(model: &Model, a: &Pose, b: &Pose) -> f64 {
    (a.o7.z - b.o7.z).abs() / (model.l1() + model.l2())
        + (a.psi_x - b.psi_x).abs()
        + (a.psi_y - b.psi_y).abs()
}

/// The task coordinates (O7z, ψx, ψy) of every sample, with continuity (step 1).
pub fn task_coordinates(
    model: &Model,
    m: &Measurements,
    mode: WorkingMode,
    source: &str,
) -> Result<Vec<Vector3<f64>>, IdentifyError> {
    let row_err = |k: usize, why: String| IdentifyError::BadRow {
        source_name: source.to_string(),
        row: m.line[k],
        why,
    };
    let home = home_pose(model, mode).ok_or_else(|| IdentifyError::BadData {
        source_name: source.to_string(),
        why: format!("working mode {mode} reaches no level pose of this model"),
    })?;
    let mut out = Vec::with_capacity(m.len());
    let mut prev: Option<Pose> = None;
    for k in 0..m.len() {
        let th = m.theta[k];
        let deg = th.map(f64::to_degrees);
        let fk = forward_kinematics(model, &th).map_err(|_| {
            row_err(
                k,
                format!(
                    "theta = ({:.4}, {:.4}, {:.4}) deg fits no assembly mode",
                    deg[0], deg[1], deg[2]
                ),
            )
        })?;
        let pick = match &prev {
            None => fk.iter().filter(|s| s.mode == Some(mode)).min_by(|a, b| {
                distance(model, &a.pose, &home).total_cmp(&distance(model, &b.pose, &home))
            }),
            Some(p) => fk
                .iter()
                .min_by(|a, b| distance(model, &a.pose, p).total_cmp(&distance(model, &b.pose, p))),
        };
        let Some(sol) = pick else {
            return Err(row_err(
                k,
                format!(
                    "theta = ({:.4}, {:.4}, {:.4}) deg fits no assembly mode of working mode {mode}",
                    deg[0], deg[1], deg[2]
                ),
            ));
        };
        if let Some(p) = &prev {
            let d = distance(model, &sol.pose, p);
            if d > 0.2 || sol.mode != Some(mode) {
                return Err(row_err(
                    k,
                    format!(
                        "the pose leaves the assembly branch of the previous sample (jump {d:.3}, mode {})",
                        sol.mode.map_or("singular".to_string(), |m| m.to_string())
                    ),
                ));
            }
        }
        out.push(Vector3::new(sol.pose.o7.z, sol.pose.psi_x, sol.pose.psi_y));
        prev = Some(sol.pose);
    }
    Ok(out)
}

/// Identifies the base parameters of `nominal`'s geometry from `m` and builds the consistent
/// model (module documentation). `source` names the data in messages.
pub fn identify(
    nominal: &Model,
    m: &Measurements,
    options: &IdentifyOptions,
    source: &str,
) -> Result<Identification, IdentifyError> {
    let bad = |why: String| IdentifyError::BadData {
        source_name: source.to_string(),
        why,
    };
    let n = m.len();
    if n < MIN_SAMPLES {
        return Err(bad(format!(
            "too few samples: {n} (at least {MIN_SAMPLES})"
        )));
    }
    let mode = options.mode;
    let moved = (0..3).any(|i| {
        let (lo, hi) = m
            .theta
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), t| {
                (lo.min(t[i]), hi.max(t[i]))
            });
        hi - lo > 1e-6
    });
    if !moved {
        return Err(bad(
            "the motion does not excite the base parameters: no joint angle moves by more than 1e-6 rad".into(),
        ));
    }
    let x = task_coordinates(nominal, m, mode, source)?;

    // Step 2: uniform grid, filter, differentiate.
    let dt = (m.t[n - 1] - m.t[0]) / (n - 1) as f64;
    let fs = 1.0 / dt;
    let col = |f: &dyn Fn(usize) -> f64| -> Vec<f64> {
        resample_uniform(&m.t, &(0..n).map(f).collect::<Vec<_>>())
    };
    let xs: Vec<Vec<f64>> = (0..3).map(|j| col(&|k| x[k][j])).collect();
    let taus: Vec<Vec<f64>> = (0..3).map(|j| col(&|k| m.tau[k][j])).collect();
    let thetas: Vec<Vec<f64>> = (0..3).map(|j| col(&|k| m.theta[k][j])).collect();
    let fc = match options.cutoff_hz {
        Some(f) if f.is_finite() && f > 0.0 && f < 0.45 * fs => f,
        Some(f) => {
            return Err(bad(format!(
                "--cutoff {f} Hz must be a number in (0, {:.4}) Hz (0.45 of the sampling rate {fs:.4} Hz)",
                0.45 * fs
            )))
        }
        None => default_cutoff(&[&thetas[0], &thetas[1], &thetas[2]], fs),
    };
    let xf: Vec<Vec<f64>> = xs.iter().map(|s| filtfilt(s, fs, fc)).collect();
    let tf: Vec<Vec<f64>> = taus.iter().map(|s| filtfilt(s, fs, fc)).collect();
    let d: Vec<(Vec<f64>, Vec<f64>)> = xf.iter().map(|s| derivatives(s, dt)).collect();
    let trim = ((fs / fc).ceil() as usize).min(n / 4);
    let keep: Vec<usize> = (trim..n - trim).collect();
    let step = ((fs / (2.5 * fc)).floor() as usize).max(1);
    if keep.len() / step < MIN_SAMPLES.min(keep.len()) || keep.len() < 10 {
        return Err(bad(format!(
            "too few samples after removing the filter's edges: {} of {n}",
            keep.len()
        )));
    }
    let state = |k: usize| TaskState {
        x: Vector3::new(xf[0][k], xf[1][k], xf[2][k]),
        x_dot: Vector3::new(d[0].0[k], d[1].0[k], d[2].0[k]),
        x_ddot: Vector3::new(d[0].1[k], d[1].1[k], d[2].1[k]),
        mode,
    };
    let t_grid = |k: usize| m.t[0] + dt * k as f64;
    let row_of = |k: usize| {
        // The file line of the measured sample nearest grid point k.
        let tk = t_grid(k);
        let j = m.t.partition_point(|&t| t < tk).min(n - 1);
        m.line[j]
    };

    // Step 3: stacked base regressor and weighted least squares.
    let base = base_parameters(nominal, mode, true);
    let r = base.len();
    // The regressor at every grid sample, each of its columns then filtered like the torques
    // (Y π is linear in π, so filter(Y) π = filter(Y π): the Coulomb steps and every other
    // component are smoothed exactly as the measured torques were). The joint speeds θ̇_i of
    // the filtered motion (the viscous column) select the rows.
    let mut series = vec![vec![0.0; n]; 3 * (r + 1)];
    let mut speed = vec![[0.0; 3]; n];
    #[allow(clippy::needless_range_loop)]
    for k in 0..n {
        let reg = regressor_of_state(nominal, &state(k)).map_err(|e| IdentifyError::BadRow {
            source_name: source.to_string(),
            row: row_of(k),
            why: format!("the filtered motion cannot be used: {e}"),
        })?;
        let yb = base.base_columns(&reg.y);
        for i in 0..3 {
            for c in 0..r {
                series[i * (r + 1) + c][k] = yb[(i, c)];
            }
            series[i * (r + 1) + r][k] = reg.known[i];
            speed[k][i] = reg.y[(i, DRIVE + 1)];
        }
    }
    let series: Vec<Vec<f64>> = series.iter().map(|s| filtfilt(s, fs, fc)).collect();
    let regressors: Vec<(usize, DMatrix<f64>, Vector3<f64>)> = keep
        .iter()
        .map(|&k| {
            let yb = DMatrix::from_fn(3, r, |i, c| series[i * (r + 1) + c][k]);
            let known = Vector3::from_fn(|i, _| series[i * (r + 1) + r][k]);
            (k, yb, known)
        })
        .collect();
    let peak_speed = keep
        .iter()
        .flat_map(|&k| speed[k])
        .fold(0.0f64, |a, v| a.max(v.abs()));
    let min_speed = match options.min_speed {
        None => DEFAULT_MIN_SPEED_FRACTION * peak_speed,
        Some(v) if v.is_finite() && v >= 0.0 => v,
        Some(v) => return Err(bad(format!("--min-speed {v} rad/s must be a number >= 0"))),
    };
    // The rows: drive i at decimated sample k, when |θ̇_i(k)| ≥ min_speed.
    let decimated: Vec<usize> = keep.iter().copied().step_by(step).collect();
    let rows: Vec<(usize, usize)> = decimated
        .iter()
        .flat_map(|&k| (0..3).map(move |i| (k, i)))
        .filter(|&(k, i)| speed[k][i].abs() >= min_speed)
        .collect();
    let used = {
        let mut ks: Vec<usize> = rows.iter().map(|&(k, _)| k).collect();
        ks.dedup();
        ks.len()
    };
    let fewest = MIN_SAMPLES.max(3 * r);
    if rows.len() < fewest {
        return Err(bad(format!(
            "too few rows at joint speeds of at least {min_speed:.4e} rad/s: {} of {} (at least {fewest}; the peak joint speed is {peak_speed:.4e} rad/s, see --min-speed)",
            rows.len(),
            3 * decimated.len()
        )));
    }
    let mut w = DMatrix::<f64>::zeros(rows.len(), r);
    let mut y = DVector::<f64>::zeros(rows.len());
    for (s, &(k, i)) in rows.iter().enumerate() {
        let (_, yb, known) = &regressors[k - trim];
        for c in 0..r {
            w[(s, c)] = yb[(i, c)];
        }
        y[s] = tf[i][k] - known[i];
    }
    for c in 0..r {
        if w.column(c).norm() == 0.0 {
            return Err(bad(format!(
                "the motion does not excite base parameter {} = {}",
                BaseParameters::name(c),
                base.expression(c)
            )));
        }
    }
    let cond = condition_number(&w);
    if cond.is_nan() || cond > MAX_CONDITION {
        return Err(bad(format!(
            "the motion does not excite every base parameter: condition number {cond:.3e} of the scaled base regressor (at most {MAX_CONDITION:.0e}); use an excitation trajectory (rrs3 excite)"
        )));
    }
    let solve = |w: &DMatrix<f64>, y: &DVector<f64>| -> DVector<f64> {
        // Column scaling, then SVD.
        let scale = DVector::from_fn(r, |c, _| 1.0 / w.column(c).norm());
        let ws = w * DMatrix::from_diagonal(&scale);
        let sol = ws.svd(true, true).solve(y, 0.0).expect("SVD solve");
        sol.component_mul(&scale)
    };
    let b_ols = solve(&w, &y);
    let res = &y - &w * &b_ols;
    let sigma: [f64; 3] = std::array::from_fn(|i| {
        let (ss, count) = rows
            .iter()
            .zip(res.iter())
            .filter(|((_, d), _)| *d == i)
            .fold((0.0, 0usize), |(ss, c), (_, e)| (ss + e * e, c + 1));
        (ss / count.max(1) as f64)
            .sqrt()
            .max(1e-12 * y.amax().max(1.0))
    });
    let mut ww = w.clone();
    let mut yw = y.clone();
    for (s, &(_, i)) in rows.iter().enumerate() {
        ww.row_mut(s).scale_mut(1.0 / sigma[i]);
        yw[s] /= sigma[i];
    }
    let b = solve(&ww, &yw);
    let rw = &yw - &ww * &b;
    let a_inv = (ww.transpose() * &ww)
        .try_inverse()
        .ok_or_else(|| bad("the information matrix of the base parameters is singular".into()))?;
    // The filtered noise of rows of one drive is correlated (ρ of the filter, white noise
    // before filtering); rows of different drives are not. M = W̃ᵀ R W̃ and the covariance is
    // the sandwich c A M A, A = (W̃ᵀ W̃)⁻¹, with the noise scale c = |r̃|² / (m − tr(A M)), the
    // unbiased estimate for that correlation (m − r when R = I).
    let rho = noise_correlation(fs, fc, step);
    let mut meat = DMatrix::<f64>::zeros(r, r);
    for (s, &(k, i)) in rows.iter().enumerate() {
        for (s2, &(k2, i2)) in rows.iter().enumerate().skip(s) {
            let lag = (k2 - k) / step;
            if lag >= rho.len() {
                break;
            }
            if i2 != i {
                continue;
            }
            let weight = if s2 == s { rho[0] } else { 2.0 * rho[lag] };
            // Symmetric: w_s w_s2ᵀ + w_s2 w_sᵀ for distinct rows.
            for c in 0..r {
                for c2 in 0..r {
                    meat[(c, c2)] +=
                        0.5 * weight * (ww[(s, c)] * ww[(s2, c2)] + ww[(s2, c)] * ww[(s, c2)]);
                }
            }
        }
    }
    let am = &a_inv * &meat;
    let effective = (rows.len() as f64 - am.trace()).max(1.0);
    let cov = &am * &a_inv * (rw.norm_squared() / effective);
    let std = DVector::from_fn(r, |c, _| cov[(c, c)].max(0.0).sqrt());

    // Predictions and residuals on every kept sample.
    let mut t = Vec::with_capacity(keep.len());
    let mut measured = Vec::with_capacity(keep.len());
    let mut predicted = Vec::with_capacity(keep.len());
    let mut ss = [0.0; 3];
    for (k, yb, known) in &regressors {
        let p = yb * &b;
        let pr = [p[0] + known[0], p[1] + known[1], p[2] + known[2]];
        let me = [tf[0][*k], tf[1][*k], tf[2][*k]];
        for i in 0..3 {
            ss[i] += (me[i] - pr[i]).powi(2);
        }
        t.push(t_grid(*k));
        measured.push(me);
        predicted.push(pr);
    }
    let rms_residual_nm = ss.map(|v| (v / keep.len() as f64).sqrt());

    // Step 4: the consistent model.
    let pi_nom = standard_parameters(nominal);
    let nominal_b = base.values(&pi_nom);
    // When the estimate admits no consistent model (noise along a poorly excited direction),
    // the base parameters reproduced are moved toward the nominal ones by the smallest
    // fraction λ (bisection to 1e-3) for which one exists; λ = 0 when it exists.
    let attempt = |lambda: f64| {
        let target = &b + (&nominal_b - &b) * lambda;
        let pi = consistent_parameters(&base, &pi_nom, &target);
        model_of_parameters(nominal, &pi).map(|(model, merged)| (pi, model, merged))
    };
    let (mut shrink, mut moved_sigma, mut found) = (0.0, 0.0, attempt(0.0));
    if found.is_err() {
        let info = cov
            .clone()
            .try_inverse()
            .map(|c| (&c + c.transpose()) * 0.5);
        if let Some(pi) = info.and_then(|c| nearest_consistent_parameters(&base, &pi_nom, &b, &c)) {
            if let Ok((model, merged)) = model_of_parameters(nominal, &pi) {
                let info = cov.clone().try_inverse().expect("inverted above");
                let d = base.values(&pi) - &b;
                moved_sigma = d.dot(&(&info * &d)).max(0.0).sqrt();
                found = Ok((pi, model, merged));
            }
        }
    }
    if let Err(first) = &found {
        let first = first.clone();
        let (mut lo, mut hi) = (0.0, 1.0);
        let mut best = attempt(1.0).map_err(|_| first.clone())?;
        while hi - lo > 1e-3 {
            let mid = 0.5 * (lo + hi);
            match attempt(mid) {
                Ok(r) => {
                    best = r;
                    hi = mid;
                }
                Err(_) => lo = mid,
            }
        }
        shrink = hi;
        found = Ok(best);
    }
    let (pi, model, merged_payload) = found?;
    Ok(Identification {
        samples: n,
        used,
        rows: rows.len(),
        cutoff_hz: fc,
        min_speed,
        condition_number: cond,
        base,
        values: b,
        std,
        nominal: nominal_b,
        rms_residual_nm,
        t,
        measured,
        predicted,
        standard: pi,
        model,
        merged_payload,
        moved_sigma,
        shrink,
    })
}

/// The scale s_j of each standard parameter for the consistent projection: |π_nom,j| with a
/// floor of 1 % of the largest nominal magnitude of its kind (masses, first moments, inertias,
/// drive terms each their own kind).
fn scales(pi_nom: &StandardParameters) -> StandardParameters {
    let kinds: [usize; N_STANDARD] = [0, 1, 2, 0, 1, 2, 0, 1, 1, 1, 2, 2, 2, 2, 2, 2, 3, 4, 5];
    let mut largest = [0.0f64; 6];
    for j in 0..N_STANDARD {
        largest[kinds[j]] = largest[kinds[j]].max(pi_nom[j].abs());
    }
    StandardParameters::from_fn(|j, _| {
        let floor = match kinds[j] {
            k if k >= 3 => (0.01 * largest[k]).max(1e-3),
            k => 0.01 * largest[k],
        };
        pi_nom[j].abs().max(floor).max(1e-9)
    })
}

/// π = π_nom + S² Kᵀ (K S² Kᵀ)⁻¹ (b − K π_nom): the standard parameters nearest the nominal
/// ones (scaled norm) with K π = b; then, if that π is not physically consistent, the point
/// of its affine set {π : K π = b} (moved along the null space of K, which leaves every
/// torque unchanged) that minimises the same distance plus a penalty on the consistency
/// margins ([`consistency_violation`]), by Nelder–Mead from the first point.
pub fn consistent_parameters(
    base: &BaseParameters,
    pi_nom: &StandardParameters,
    b: &DVector<f64>,
) -> StandardParameters {
    let s = scales(pi_nom);
    let s2 = DMatrix::from_diagonal(&DVector::from_fn(N_STANDARD, |j, _| s[j] * s[j]));
    let k = &base.k;
    let pn = DVector::from_column_slice(pi_nom.as_slice());
    let gap = b - k * &pn;
    let m = k * &s2 * k.transpose();
    let lambda = m
        .lu()
        .solve(&gap)
        .unwrap_or_else(|| DVector::zeros(gap.len()));
    let pi0 = StandardParameters::from_column_slice((pn + &s2 * k.transpose() * lambda).as_slice());
    if consistency_violation(&pi0, &s) == 0.0 {
        return pi0;
    }
    // Null space of K in scaled coordinates: π = π0 + S N z.
    let ks = k * DMatrix::from_diagonal(&DVector::from_fn(N_STANDARD, |j, _| s[j]));
    // K padded with zero rows to a square matrix: its right singular vectors of zero
    // singular value span the null space.
    let full = nalgebra::SVD::new(
        DMatrix::from_fn(N_STANDARD, N_STANDARD, |i, j| {
            if i < ks.nrows() {
                ks[(i, j)]
            } else {
                0.0
            }
        }),
        false,
        true,
    );
    let vt = full.v_t.expect("v_t requested");
    let null: Vec<DVector<f64>> = (0..N_STANDARD)
        .filter(|&i| full.singular_values[i] <= 1e-10 * full.singular_values.max())
        .map(|i| DVector::from_fn(N_STANDARD, |j, _| vt[(i, j)] * s[j]))
        .collect();
    if null.is_empty() {
        return pi0;
    }
    let at = |z: &[f64]| {
        let mut p = pi0;
        for (dir, zi) in null.iter().zip(z) {
            for j in 0..N_STANDARD {
                p[j] += dir[j] * zi;
            }
        }
        p
    };
    let cost = |z: &[f64], mu: f64| {
        let p = at(z);
        let dist: f64 = (0..N_STANDARD)
            .map(|j| ((p[j] - pi_nom[j]) / s[j]).powi(2))
            .sum();
        dist + mu * consistency_violation(&p, &s)
    };
    let mut z = vec![0.0; null.len()];
    for mu in [1e2, 1e4, 1e6, 1e8] {
        z = nelder_mead(|z| cost(z, mu), &z, 0.5, 4000);

        if consistency_violation(&at(&z), &s) == 0.0 {
            break;
        }
    }
    at(&z)
}

/// The blocks that are positive definite exactly when π is physically consistent (strictly):
/// [J h; h m] of each link, the pseudo-inertia [½ tr(J) I − J, h; hᵀ, m] of the
/// platform-and-payload body about O7, and each drive term (1 × 1). Affine in π.
fn consistency_blocks(pi: &StandardParameters) -> Vec<DMatrix<f64>> {
    let mut v = Vec::with_capacity(6);
    for (m, h, j) in [(0, 1, 2), (3, 4, 5)] {
        v.push(DMatrix::from_row_slice(2, 2, &[pi[j], pi[h], pi[h], pi[m]]));
    }
    let jm = super::platform_body_matrix(pi);
    let sigma = Matrix3::identity() * (0.5 * jm.trace()) - jm;
    let mut p = DMatrix::zeros(4, 4);
    for r in 0..3 {
        for c in 0..3 {
            p[(r, c)] = sigma[(r, c)];
        }
        p[(r, 3)] = pi[PLATFORM + 1 + r];
        p[(3, r)] = pi[PLATFORM + 1 + r];
    }
    p[(3, 3)] = pi[PLATFORM];
    v.push(p);
    for k in DRIVE..N_STANDARD {
        v.push(DMatrix::from_element(1, 1, pi[k]));
    }
    v
}

/// The physically consistent standard parameters whose base parameters are nearest `b` in
/// the Mahalanobis distance (K π − b)ᵀ `info` (K π − b) (`info` the inverse covariance of b),
/// ties in the null space of K broken toward the nominal ones (a term 10⁻⁶ Σ_j
/// ((π_j − π_nom,j)/s_j)²). Convex: a log-barrier method (Newton steps with backtracking on
/// t q(π) − Σ log det of the [`consistency_blocks`], t from 1 to 10⁹) from the nominal
/// parameters (made strictly consistent: 0.1 % of the scale added to masses and inertias,
/// drive terms raised to their scale if not positive). `None` when that start is not strictly
/// consistent or a Newton system cannot be solved.
pub fn nearest_consistent_parameters(
    base: &BaseParameters,
    pi_nom: &StandardParameters,
    b: &DVector<f64>,
    info: &DMatrix<f64>,
) -> Option<StandardParameters> {
    const TIE: f64 = 1e-6;
    let s = scales(pi_nom);
    let k = &base.k;
    let zero = consistency_blocks(&StandardParameters::zeros());
    // d block / d π_j (the blocks are affine in π).
    let deriv: Vec<Vec<DMatrix<f64>>> = (0..N_STANDARD)
        .map(|j| {
            let mut e = StandardParameters::zeros();
            e[j] = 1.0;
            consistency_blocks(&e)
                .iter()
                .zip(&zero)
                .map(|(a, z)| a - z)
                .collect()
        })
        .collect();
    let h_q = k.transpose() * info * k * 2.0
        + DMatrix::from_fn(N_STANDARD, N_STANDARD, |i, j| {
            if i == j {
                2.0 * TIE / (s[i] * s[i])
            } else {
                0.0
            }
        });
    let q = |pi: &StandardParameters| {
        let d = k * DVector::from_column_slice(pi.as_slice()) - b;
        let tie: f64 = (0..N_STANDARD)
            .map(|j| ((pi[j] - pi_nom[j]) / s[j]).powi(2))
            .sum();
        d.dot(&(info * &d)) + TIE * tie
    };
    let grad_q = |pi: &StandardParameters| {
        let d = k * DVector::from_column_slice(pi.as_slice()) - b;
        k.transpose() * (info * &d) * 2.0
            + DVector::from_fn(N_STANDARD, |j, _| {
                2.0 * TIE * (pi[j] - pi_nom[j]) / (s[j] * s[j])
            })
    };
    let log_det = |pi: &StandardParameters| -> Option<f64> {
        consistency_blocks(pi).into_iter().try_fold(0.0, |acc, a| {
            let c = a.cholesky()?;
            Some(acc + 2.0 * c.l().diagonal().map(f64::ln).sum())
        })
    };
    // The start: the nominal parameters made strictly consistent (a point mass, a thin disc
    // or a zero drive term lies on the boundary): 0.1 % of the scale added to the masses and
    // to the inertias (isotropically for the platform), drive terms at least their scale.
    let mut pi = *pi_nom;
    for j in [
        0,
        2,
        3,
        5,
        PLATFORM,
        PLATFORM + 4,
        PLATFORM + 5,
        PLATFORM + 6,
    ] {
        pi[j] += 1e-3 * s[j];
    }
    for j in DRIVE..N_STANDARD {
        if pi[j] <= 0.0 {
            pi[j] = s[j];
        }
    }
    log_det(&pi)?;
    let mut t = 1.0;
    while t <= 1e9 {
        for _ in 0..100 {
            let mut g = grad_q(&pi) * t;
            let mut h = &h_q * t;
            for (bi, a) in consistency_blocks(&pi).into_iter().enumerate() {
                let a_inv = a.try_inverse()?;
                let p: Vec<DMatrix<f64>> =
                    (0..N_STANDARD).map(|j| &a_inv * &deriv[j][bi]).collect();
                for j in 0..N_STANDARD {
                    g[j] -= p[j].trace();
                    for l in j..N_STANDARD {
                        let v = (&p[j] * &p[l]).trace();
                        h[(j, l)] += v;
                        if l != j {
                            h[(l, j)] += v;
                        }
                    }
                }
            }
            let dx = -h.cholesky()?.solve(&g);
            let decrement = -g.dot(&dx);
            if decrement < 1e-10 {
                break;
            }
            let f0 = t * q(&pi) - log_det(&pi)?;
            let mut a = 1.0;
            loop {
                let mut c = pi;
                for j in 0..N_STANDARD {
                    c[j] += a * dx[j];
                }
                if let Some(ld) = log_det(&c) {
                    if t * q(&c) - ld <= f0 - 0.25 * a * decrement {
                        pi = c;
                        break;
                    }
                }
                a *= 0.5;
                if a < 1e-12 {
                    break;
                }
            }
            if a < 1e-12 {
                break;
            }
        }
        t *= 10.0;
    }
    Some(pi)
}

/// Σ of squared shortfalls of the consistency margins of π (zero when consistent with
/// margin): masses ≥ 1 % of their scale, link inertias about their centres of mass ≥ 1 % of
/// the scale of J, the platform-and-payload inertia about its centre of mass with smallest
/// principal moment and triangle excess ≥ 1 % of the inertia scale, drive terms ≥ 0.
pub fn consistency_violation(pi: &StandardParameters, s: &StandardParameters) -> f64 {
    let mut v = 0.0;
    let mut need = |g: f64, scale: f64| {
        let short = 0.01 - g / scale;
        if short > 0.0 {
            v += short * short;
        }
    };
    for (m, h, j) in [(0, 1, 2), (3, 4, 5)] {
        need(pi[m], s[m]);
        let mass = pi[m].max(1e-12 * s[m]);
        need(pi[j] - pi[h] * pi[h] / mass, s[j]);
    }
    need(pi[PLATFORM], s[PLATFORM]);
    let mass = pi[PLATFORM].max(1e-12 * s[PLATFORM]);
    let h = Vector3::new(pi[PLATFORM + 1], pi[PLATFORM + 2], pi[PLATFORM + 3]);
    let c = h / mass;
    let ic = super::platform_body_matrix(pi)
        - (Matrix3::identity() * c.norm_squared() - c * c.transpose()) * mass;
    let pm = crate::platform_body::principal_moments(&ic);
    let js = s[PLATFORM + 4].max(s[PLATFORM + 5]).max(s[PLATFORM + 6]);
    need(pm[0], js);
    need(pm[0] + pm[1] - pm[2], js);
    for k in DRIVE..N_STANDARD {
        let short = -pi[k] / s[k];
        if short > 0.0 {
            v += short * short;
        }
    }
    v
}

/// Nelder–Mead minimisation of `f` from `x0` with initial simplex step `step`.
fn nelder_mead(f: impl Fn(&[f64]) -> f64, x0: &[f64], step: f64, max_iter: usize) -> Vec<f64> {
    let n = x0.len();
    let mut pts: Vec<Vec<f64>> = vec![x0.to_vec()];
    for i in 0..n {
        let mut p = x0.to_vec();
        p[i] += step;
        pts.push(p);
    }
    let mut vals: Vec<f64> = pts.iter().map(|p| f(p)).collect();
    for _ in 0..max_iter {
        let mut idx: Vec<usize> = (0..=n).collect();
        idx.sort_by(|&a, &b| vals[a].total_cmp(&vals[b]));
        pts = idx.iter().map(|&i| pts[i].clone()).collect();
        vals = idx.iter().map(|&i| vals[i]).collect();
        if (vals[n] - vals[0]).abs() <= 1e-14 * (1.0 + vals[0].abs()) {
            break;
        }
        let centroid: Vec<f64> = (0..n)
            .map(|j| pts[..n].iter().map(|p| p[j]).sum::<f64>() / n as f64)
            .collect();
        let along = |t: f64| -> Vec<f64> {
            (0..n)
                .map(|j| centroid[j] + t * (pts[n][j] - centroid[j]))
                .collect()
        };
        let xr = along(-1.0);
        let fr = f(&xr);
        if fr < vals[0] {
            let xe = along(-2.0);
            let fe = f(&xe);
            if fe < fr {
                pts[n] = xe;
                vals[n] = fe;
            } else {
                pts[n] = xr;
                vals[n] = fr;
            }
        } else if fr < vals[n - 1] {
            pts[n] = xr;
            vals[n] = fr;
        } else {
            let xc = if fr < vals[n] {
                along(-0.5)
            } else {
                along(0.5)
            };
            let fc = f(&xc);
            if fc < vals[n].min(fr) {
                pts[n] = xc;
                vals[n] = fc;
            } else {
                for i in 1..=n {
                    pts[i] = (0..n)
                        .map(|j| pts[0][j] + 0.5 * (pts[i][j] - pts[0][j]))
                        .collect();
                    vals[i] = f(&pts[i]);
                }
            }
        }
    }
    let best = (0..=n)
        .min_by(|&a, &b| vals[a].total_cmp(&vals[b]))
        .unwrap_or(0);
    pts[best].clone()
}

/// A platform body from mass (kg), first moment h (kg·m, uvw) and inertia about O7
/// (kg·m², uvw), or `None` when that is not a rigid body.
fn body_of(mass: f64, h: &Vector3<f64>, j_o7: &Matrix3<f64>) -> Option<PlatformBody> {
    if mass.is_nan() || mass <= 0.0 {
        return None;
    }
    let c = h / mass;
    let ic = j_o7 - (Matrix3::identity() * c.norm_squared() - c * c.transpose()) * mass;
    let body = PlatformBody::general(mass, [c.x, c.y, c.z], inertia_elements(&ic));
    body.check().ok().map(|_| body)
}

/// The model with `nominal`'s geometry, gravity, external load and drive limits and the
/// standard parameters `pi`; `true` when the payload had to be merged into the platform.
pub fn model_of_parameters(
    nominal: &Model,
    pi: &StandardParameters,
) -> Result<(Model, bool), IdentifyError> {
    let inconsistent = |why: String| IdentifyError::Inconsistent { why };
    let link = |name: &str, m: f64, h: f64, j: f64| -> Result<Link, IdentifyError> {
        if m.is_nan() || m <= 0.0 {
            return Err(inconsistent(format!(
                "{name} mass {m:.6e} kg is not positive"
            )));
        }
        let d = h / m;
        let i = j - m * d * d;
        if i.is_nan() || i <= 0.0 {
            return Err(inconsistent(format!(
                "{name} inertia about its centre of mass {i:.6e} kg m^2 is not positive"
            )));
        }
        Ok(Link {
            mass: m,
            com_distance: d,
            inertia: i,
        })
    };
    let lower = link("lower link", pi[0], pi[1], pi[2])?;
    let upper = link("upper link", pi[3], pi[4], pi[5])?;
    let mass = pi[PLATFORM];
    let h = Vector3::new(pi[PLATFORM + 1], pi[PLATFORM + 2], pi[PLATFORM + 3]);
    let j = super::platform_body_matrix(pi);
    let mut merged = false;
    let mut payload = nominal.payload().copied();
    let platform = match payload {
        Some(p) => {
            let c = p.com_uvw();
            let jp = p.inertia_uvw()
                + (Matrix3::identity() * c.norm_squared() - c * c.transpose()) * p.mass;
            body_of(mass - p.mass, &(h - c * p.mass), &(j - jp))
        }
        None => None,
    };
    let platform = match platform {
        Some(b) => b,
        None => {
            merged = payload.is_some();
            payload = None;
            body_of(mass, &h, &j).ok_or_else(|| {
                inconsistent(format!(
                    "the platform with its payload (mass {mass:.6e} kg) is not a rigid body: its inertia is not positive definite or breaks the triangle inequality"
                ))
            })?
        }
    };
    for (k, name) in [
        (DRIVE, "reflected rotor inertia"),
        (DRIVE + 1, "viscous friction"),
        (DRIVE + 2, "Coulomb friction"),
    ] {
        if pi[k] < 0.0 {
            return Err(inconsistent(format!(
                "drive {name} {:.6e} is negative",
                pi[k]
            )));
        }
    }
    let nominal_drive = nominal.actuator().copied().unwrap_or_default();
    let n = nominal_drive.gear_ratio;
    let actuator = Actuator {
        rotor_inertia: pi[DRIVE] / (n * n),
        viscous: pi[DRIVE + 1],
        coulomb: pi[DRIVE + 2],
        ..nominal_drive
    };
    let model = Model::new(
        nominal.gravity(),
        *nominal.geometry(),
        lower,
        upper,
        platform,
        payload,
        nominal.external_load().copied(),
    )
    .and_then(|m| m.with_actuator(Some(actuator)))
    .map_err(|e| inconsistent(e.to_string()))?;
    Ok((model, merged))
}
