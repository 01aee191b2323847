//! Simulation runs: closed loop (a [`Controller`] on a [`Plant`]) and open loop (torques as a
//! function of time), with actuator torque limits and seeded sensor noise, sampled at a fixed
//! rate into a [`SimRun`].
//!
//! **Closed loop.** The controller runs at `rate_hz`. At every update t_k = t_0 + k/rate it
//! reads the plant's state plus measurement noise, computes τ, clips it to the actuator limit
//! and, with [`Sampling::Hold`] (a digital controller), holds it constant until t_k+1
//! (zero-order hold) while the plant integrates. With [`Sampling::Continuous`] the controller
//! is evaluated at every integrator stage instead (an analogue controller): the closed loop
//! is then one smooth ODE and its tracking error with a perfect model is the integration
//! error alone (with noise, every evaluation after the first of a period measures anew).
//!
//! **Noise.** Each measurement adds independent zero-mean Gaussian noise of the given
//! standard deviations to (O7z, ψx, ψy) and to (Ȯ7z, ψ̇x, ψ̇y). The generator ([`Noise`]) is
//! seeded, so a run is reproducible bit for bit.

use nalgebra::Vector3;
use thiserror::Error;

use super::control::{Controller, Reference};
use super::plant::{Plant, PlantError};
use super::reduced::ReducedState;
use crate::dynamics::DynamicsError;
use crate::multibody::forward_dynamics::DriftReport;

/// A seeded Gaussian noise source (SplitMix64 uniform numbers and the Box–Muller transform),
/// reproducible across runs and platforms.
#[derive(Debug, Clone)]
pub struct Noise {
    state: u64,
    spare: Option<f64>,
}

impl Noise {
    /// A generator from a seed.
    pub fn new(seed: u64) -> Noise {
        Noise {
            state: seed,
            spare: None,
        }
    }

    /// A uniform number in (0, 1): SplitMix64 (Steele, Lea and Flood 2014), top 53 bits.
    fn uniform(&mut self) -> f64 {
        self.state = self.state.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.state;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
        ((z >> 11) as f64 + 0.5) / (1u64 << 53) as f64
    }

    /// A standard normal sample: for u, v uniform in (0, 1), r = √(−2 ln u) and
    /// (r cos 2πv, r sin 2πv) are two independent standard normals (Box–Muller).
    pub fn normal(&mut self) -> f64 {
        if let Some(s) = self.spare.take() {
            return s;
        }
        let (u, v) = (self.uniform(), self.uniform());
        let r = (-2.0 * u.ln()).sqrt();
        let (s, c) = (2.0 * std::f64::consts::PI * v).sin_cos();
        self.spare = Some(r * s);
        r * c
    }

    /// `s` plus noise of standard deviations `std` (six normals are drawn every time, so the
    /// sequence does not depend on which deviations are zero).
    pub fn measure(&mut self, s: &ReducedState, std: &NoiseStd) -> ReducedState {
        let nx = Vector3::from_fn(|_, _| self.normal());
        let nv = Vector3::from_fn(|_, _| self.normal());
        ReducedState {
            x: s.x + std.x.component_mul(&nx),
            x_dot: s.x_dot + std.x_dot.component_mul(&nv),
        }
    }
}

/// Standard deviations of the measurement noise.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct NoiseStd {
    /// On (O7z, ψx, ψy) (m, rad, rad).
    pub x: Vector3<f64>,
    /// On (Ȯ7z, ψ̇x, ψ̇y) (m/s, rad/s, rad/s).
    pub x_dot: Vector3<f64>,
}

impl NoiseStd {
    /// No noise.
    pub const NONE: NoiseStd = NoiseStd {
        x: Vector3::new(0.0, 0.0, 0.0),
        x_dot: Vector3::new(0.0, 0.0, 0.0),
    };
}

/// When the controller is evaluated.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Sampling {
    /// At the control instants only, the torque held in between (zero-order hold).
    #[default]
    Hold,
    /// At every integrator stage (a continuous-time controller).
    Continuous,
}

/// Options of a run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SimOptions {
    /// Time of the first sample (s).
    pub start_time: f64,
    /// Duration (s).
    pub duration: f64,
    /// Controller and sampling rate (Hz).
    pub rate_hz: f64,
    /// Held or continuous control (closed loop only).
    pub sampling: Sampling,
    /// Symmetric actuator limit |τ_i| ≤ limit (N·m); `None` for no limit.
    pub torque_limit: Option<f64>,
    /// Measurement noise (closed loop only).
    pub noise: NoiseStd,
    /// Seed of the noise.
    pub seed: u64,
}

impl Default for SimOptions {
    /// 1 s from t = 0 at 1 kHz, held control, no limit, no noise, seed 1.
    fn default() -> Self {
        SimOptions {
            start_time: 0.0,
            duration: 1.0,
            rate_hz: 1000.0,
            sampling: Sampling::Hold,
            torque_limit: None,
            noise: NoiseStd::NONE,
            seed: 1,
        }
    }
}

/// Options that cannot be simulated.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum SimError {
    /// An option out of its range.
    #[error("{name} = {value}: {why}")]
    BadOption {
        /// The option.
        name: &'static str,
        /// Its value.
        value: f64,
        /// The rule it breaks.
        why: &'static str,
    },
    /// The run would take more samples than allowed (checked before anything is allocated).
    #[error("{} s at {} Hz is {samples:.4e} samples, more than the limit of {limit} (lower the rate or shorten the trajectory)", crate::error::num(*duration), crate::error::num(*rate_hz))]
    TooManySamples {
        /// Duration (s).
        duration: f64,
        /// Sampling rate (Hz).
        rate_hz: f64,
        /// The number of samples it takes.
        samples: f64,
        /// The limit, [`crate::trajectory::MAX_SAMPLES`].
        limit: usize,
    },
    /// The start state could not be set up (out of reach, singular, assembly failed).
    #[error("cannot start the simulation: {0}")]
    Start(#[source] PlantError),
    /// The controller's model could not be built.
    #[error("controller model: {0}")]
    Model(#[from] crate::ModelError),
}

impl SimOptions {
    /// Checks every option: finite, rates and durations positive, limits positive, noise ≥ 0.
    pub fn validate(&self) -> Result<(), SimError> {
        let bad = |name, value, why| Err(SimError::BadOption { name, value, why });
        if !self.start_time.is_finite() {
            return bad("start time", self.start_time, "must be finite");
        }
        if !(self.duration.is_finite() && self.duration >= 0.0) {
            return bad(
                "duration",
                self.duration,
                "must be a finite number of seconds >= 0",
            );
        }
        if !(self.rate_hz.is_finite() && self.rate_hz > 0.0 && self.rate_hz <= 1e7) {
            return bad("rate", self.rate_hz, "must be a rate in Hz in (0, 1e7]");
        }
        let samples = self.duration * self.rate_hz;
        if self.duration > 0.0 && samples < 1.0 {
            // One interval would end past the trajectory by more than its whole duration.
            return bad(
                "rate",
                self.rate_hz,
                "gives no full sampling interval within the duration (the rate must be at least 1/duration)",
            );
        }
        if samples.is_nan() || samples >= crate::trajectory::MAX_SAMPLES as f64 {
            return Err(SimError::TooManySamples {
                duration: self.duration,
                rate_hz: self.rate_hz,
                samples: self.duration * self.rate_hz + 1.0,
                limit: crate::trajectory::MAX_SAMPLES,
            });
        }
        if let Some(l) = self.torque_limit {
            if !(l.is_finite() && l > 0.0) {
                return bad("torque limit", l, "must be a finite torque > 0 N m");
            }
        }
        for v in self.noise.x.iter().chain(self.noise.x_dot.iter()) {
            if !(v.is_finite() && *v >= 0.0) {
                return bad("noise standard deviation", *v, "must be finite and >= 0");
            }
        }
        Ok(())
    }

    /// The number of sampling intervals: round(duration · rate), at least 1 for a positive
    /// duration.
    pub fn steps(&self) -> usize {
        let n = (self.duration * self.rate_hz).round() as usize;
        if self.duration > 0.0 {
            n.max(1)
        } else {
            n
        }
    }

    fn clip(&self, raw: Vector3<f64>) -> Vector3<f64> {
        match self.torque_limit {
            Some(l) => raw.map(|v| v.clamp(-l, l)),
            None => raw,
        }
    }
}

/// One sample of a run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SimSample {
    /// Time (s).
    pub t: f64,
    /// The plant's true state.
    pub state: ReducedState,
    /// Desired x_d and ẋ_d.
    pub reference: ReducedState,
    /// Torques applied from this instant (after the limit) (N·m).
    pub tau: Vector3<f64>,
    /// Whether the limit clipped some torque at this instant.
    pub saturated: bool,
}

impl SimSample {
    /// Tracking error x − x_d (m, rad, rad): simulated minus desired.
    pub fn error(&self) -> Vector3<f64> {
        self.state.x - self.reference.x
    }
}

/// Why a run ended before its duration.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum Stop {
    /// The plant or the controller failed (a pose out of reach, a singularity).
    #[error("t = {t:.4} s: {error}")]
    Failed {
        /// Time of the last good sample (s).
        t: f64,
        /// What failed.
        #[source]
        error: PlantError,
    },
    /// The tracking error passed the divergence threshold of an open-loop run.
    #[error("t = {t:.4} s: the {coordinate} error {error:.3e} {unit} passed the threshold {threshold:.3e} {unit}")]
    Diverged {
        /// Time (s).
        t: f64,
        /// The task coordinate that passed its threshold: "O7z", "ψx" or "ψy".
        coordinate: &'static str,
        /// Its |x_i − x_d,i| there (m or rad).
        error: f64,
        /// Its threshold (m or rad).
        threshold: f64,
        /// The unit of `error` and `threshold`: "m" or "rad".
        unit: &'static str,
    },
}

/// The samples of a run and how it ended.
#[derive(Debug, Clone, PartialEq)]
pub struct SimRun {
    /// Samples at t_0 + k/rate, k = 0, 1, ... (the last good one if the run stopped).
    pub samples: Vec<SimSample>,
    /// `None` if the run reached its duration.
    pub stopped: Option<Stop>,
    /// Constraint drift of a multibody plant.
    pub drift: Option<DriftReport>,
    /// The plant's name ("reduced", "multibody").
    pub plant: &'static str,
}

impl SimRun {
    /// Whether the run reached its duration.
    pub fn completed(&self) -> bool {
        self.stopped.is_none()
    }

    /// Largest |x_i − x_d,i| over the samples, per coordinate (m, rad, rad).
    pub fn max_abs_error(&self) -> Vector3<f64> {
        self.samples
            .iter()
            .fold(Vector3::zeros(), |m, s| m.sup(&s.error().abs()))
    }

    /// Root mean square of x_i − x_d,i over the samples (m, rad, rad).
    pub fn rms_error(&self) -> Vector3<f64> {
        let n = self.samples.len().max(1) as f64;
        let sum = self.samples.iter().fold(Vector3::zeros(), |a, s| {
            a + s.error().component_mul(&s.error())
        });
        (sum / n).map(f64::sqrt)
    }

    /// Largest |τ_i| over the samples (N·m).
    pub fn peak_torque(&self) -> Vector3<f64> {
        self.samples
            .iter()
            .fold(Vector3::zeros(), |m, s| m.sup(&s.tau.abs()))
    }

    /// Fraction of the samples at which the torque limit clipped.
    pub fn saturated_fraction(&self) -> f64 {
        let n = self.samples.iter().filter(|s| s.saturated).count();
        n as f64 / self.samples.len().max(1) as f64
    }

    /// The CSV columns of [`SimRun::to_csv`].
    pub const CSV_HEADER: [&'static str; 17] = [
        "t",
        "z_ref",
        "psi_x_ref",
        "psi_y_ref",
        "z",
        "psi_x",
        "psi_y",
        "z_err",
        "psi_x_err",
        "psi_y_err",
        "z_dot",
        "psi_x_dot",
        "psi_y_dot",
        "tau1",
        "tau2",
        "tau3",
        "saturated",
    ];

    /// The samples as CSV (SI: s, m, rad, m/s, rad/s, N·m; `saturated` is 0 or 1), one row
    /// per sample, errors simulated minus reference.
    pub fn to_csv(&self) -> String {
        let mut out = Self::CSV_HEADER.join(",");
        out.push('\n');
        for s in &self.samples {
            let e = s.error();
            let row = [
                s.t,
                s.reference.x.x,
                s.reference.x.y,
                s.reference.x.z,
                s.state.x.x,
                s.state.x.y,
                s.state.x.z,
                e.x,
                e.y,
                e.z,
                s.state.x_dot.x,
                s.state.x_dot.y,
                s.state.x_dot.z,
                s.tau.x,
                s.tau.y,
                s.tau.z,
            ];
            let text: Vec<String> = row.iter().map(|v| v.to_string()).collect();
            out.push_str(&text.join(","));
            out.push_str(if s.saturated { ",1\n" } else { ",0\n" });
        }
        out
    }
}

fn reference_state(reference: &dyn Reference, t: f64) -> ReducedState {
    let (x, x_dot, _) = reference.at(t);
    ReducedState { x, x_dot }
}

/// A torque command with a non-finite component ends the run instead of being applied.
fn finite_torque(tau: Vector3<f64>) -> Result<Vector3<f64>, DynamicsError> {
    DynamicsError::check_torques("torque command", tau)
}

/// Runs `controller` on `plant` (from the plant's current state) against `reference`,
/// sampling at `opts.rate_hz` from `opts.start_time` for `opts.duration` (module docs).
/// Errors only for bad options; a failure during the run ends it with [`SimRun::stopped`] set
/// and the samples up to there.
pub fn run_closed_loop(
    plant: &mut dyn Plant,
    controller: &mut dyn Controller,
    reference: &dyn Reference,
    opts: &SimOptions,
) -> Result<SimRun, SimError> {
    opts.validate()?;
    let dt = 1.0 / opts.rate_hz;
    let steps = opts.steps();
    let mut noise = Noise::new(opts.seed);
    let mut samples = Vec::with_capacity(steps + 1);
    let mut stopped = None;
    for k in 0..=steps {
        let t = opts.start_time + k as f64 * dt;
        let s = plant.state();
        let measured = noise.measure(&s, &opts.noise);
        let raw = match controller.torque(t, &measured).and_then(finite_torque) {
            Ok(raw) => raw,
            Err(error) => {
                stopped = Some(Stop::Failed {
                    t,
                    error: error.into(),
                });
                break;
            }
        };
        let tau = opts.clip(raw);
        samples.push(SimSample {
            t,
            state: s,
            reference: reference_state(reference, t),
            tau,
            saturated: opts.torque_limit.is_some() && tau != raw,
        });
        if k == steps {
            break;
        }
        let result = match opts.sampling {
            Sampling::Hold => plant.advance(t, dt, &mut |_, _| Ok(tau)),
            Sampling::Continuous => {
                let mut first = true;
                plant.advance(t, dt, &mut |ts, st| {
                    // The first stage is at the sample itself: reuse its torque (and its
                    // noise draw); later stages measure again.
                    if std::mem::take(&mut first) {
                        return Ok(tau);
                    }
                    let m = noise.measure(st, &opts.noise);
                    controller.torque(ts, &m).map(|u| opts.clip(u))
                })
            }
        };
        if let Err(error) = result {
            stopped = Some(Stop::Failed { t, error });
            break;
        }
    }
    Ok(SimRun {
        samples,
        stopped,
        drift: plant.drift(),
        plant: plant.name(),
    })
}

/// Runs `plant` open loop under the torques `tau(t)` (N·m), evaluated at every integrator
/// stage and clipped to `opts.torque_limit`, sampling at `opts.rate_hz` (noise and sampling
/// options are not used). If `stop_error` = (m, rad, rad) is given, the run stops once some
/// |x_i − x_d,i| exceeds its threshold (an open-loop motion of this machine diverges exponentially,
/// see [`super::tracking`]).
pub fn run_open_loop(
    plant: &mut dyn Plant,
    tau: &mut dyn FnMut(f64) -> Result<Vector3<f64>, DynamicsError>,
    reference: &dyn Reference,
    opts: &SimOptions,
    stop_error: Option<Vector3<f64>>,
) -> Result<SimRun, SimError> {
    opts.validate()?;
    let dt = 1.0 / opts.rate_hz;
    let steps = opts.steps();
    let mut samples = Vec::with_capacity(steps + 1);
    let mut stopped = None;
    for k in 0..=steps {
        let t = opts.start_time + k as f64 * dt;
        let raw = match tau(t).and_then(finite_torque) {
            Ok(raw) => raw,
            Err(error) => {
                stopped = Some(Stop::Failed {
                    t,
                    error: error.into(),
                });
                break;
            }
        };
        let applied = opts.clip(raw);
        let sample = SimSample {
            t,
            state: plant.state(),
            reference: reference_state(reference, t),
            tau: applied,
            saturated: opts.torque_limit.is_some() && applied != raw,
        };
        samples.push(sample);
        if let Some(thresholds) = stop_error {
            let e = sample.error().abs();
            // NaN counts as passed: a run that broke down must stop.
            if let Some(i) = (0..3).find(|&i| e[i] > thresholds[i] || e[i].is_nan()) {
                stopped = Some(Stop::Diverged {
                    t,
                    coordinate: ["O7z", "ψx", "ψy"][i],
                    error: e[i],
                    threshold: thresholds[i],
                    unit: if i == 0 { "m" } else { "rad" },
                });
                break;
            }
        }
        if k == steps {
            break;
        }
        if let Err(error) = plant.advance(t, dt, &mut |ts, _| tau(ts).map(|u| opts.clip(u))) {
            stopped = Some(Stop::Failed { t, error });
            break;
        }
    }
    Ok(SimRun {
        samples,
        stopped,
        drift: plant.drift(),
        plant: plant.name(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn noise_is_standard_normal_and_reproducible() {
        let mut a = Noise::new(7);
        let mut b = Noise::new(7);
        let xs: Vec<f64> = (0..200_000).map(|_| a.normal()).collect();
        assert_eq!(
            xs[..10],
            (0..10).map(|_| b.normal()).collect::<Vec<_>>()[..]
        );
        let n = xs.len() as f64;
        let mean = xs.iter().sum::<f64>() / n;
        let var = xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n;
        let kurt = xs.iter().map(|x| (x - mean).powi(4)).sum::<f64>() / n / (var * var);
        // Standard errors: mean 1/√n = 0.0022, variance √(2/n) = 0.0032, kurtosis √(24/n) = 0.011.
        assert!(
            mean.abs() < 0.01 && (var - 1.0).abs() < 0.015 && (kurt - 3.0).abs() < 0.06,
            "{mean} {var} {kurt}"
        );
        // Lag-1 correlation of consecutive draws (Box–Muller pairs included): ≈ 0 ± 0.0022.
        let c = xs.windows(2).map(|w| w[0] * w[1]).sum::<f64>() / n;
        assert!(c.abs() < 0.01, "{c}");
        // Another seed gives another sequence.
        let mut other = Noise::new(8);
        assert!((0..10).any(|k| other.normal() != xs[k]));
    }

    #[test]
    fn options_are_checked() {
        let ok = SimOptions::default();
        assert!(ok.validate().is_ok());
        for bad in [
            SimOptions { rate_hz: 0.0, ..ok },
            SimOptions {
                rate_hz: 0.99 / ok.duration,
                ..ok
            },
            SimOptions {
                duration: f64::NAN,
                ..ok
            },
            SimOptions {
                torque_limit: Some(-1.0),
                ..ok
            },
            SimOptions {
                noise: NoiseStd {
                    x: Vector3::new(0.0, -1e-3, 0.0),
                    x_dot: Vector3::zeros(),
                },
                ..ok
            },
        ] {
            assert!(matches!(bad.validate(), Err(SimError::BadOption { .. })));
        }
        assert_eq!(ok.steps(), 1000);
    }
}
