//! Closed-loop simulation of the reduced model: computed-torque and PD control, with model
//! mismatch, actuator torque limits and sensor noise as options.
//!
//! The plant is a [`ReducedModel`] of the true machine. The controller runs at a fixed rate
//! and holds its torque between updates (zero-order hold); the plant is integrated with
//! classical RK4 over each control period. Measurements are the true state plus seeded
//! Gaussian noise.

use nalgebra::Vector3;

use super::reduced::{rk4_step, ReducedModel, ReducedState};
use crate::KinematicsError;

/// A desired motion: x_d(t), ẋ_d(t), ẍ_d(t) (m, rad; m/s, rad/s; m/s², rad/s²).
pub trait Reference {
    /// (x_d, ẋ_d, ẍ_d) at time t (s).
    fn at(&self, t: f64) -> (Vector3<f64>, Vector3<f64>, Vector3<f64>);
}

impl<F: Fn(f64) -> (Vector3<f64>, Vector3<f64>, Vector3<f64>)> Reference for F {
    fn at(&self, t: f64) -> (Vector3<f64>, Vector3<f64>, Vector3<f64>) {
        self(t)
    }
}

/// A controller: torques (N·m) from the time (s) and the measured state.
pub trait Controller {
    /// Actuator torques τ for the measured state at time t.
    fn torque(&mut self, t: f64, measured: &ReducedState) -> Result<Vector3<f64>, KinematicsError>;
}

/// Computed-torque control in task space:
/// τ = M̂(x)·(ẍ_d + K_d (ẋ_d − ẋ) + K_p (x_d − x)) + ĥ(x, ẋ), where M̂, ĥ come from the
/// controller's own (possibly mismatched) model.
pub struct ComputedTorque<'a, R: Reference> {
    /// The controller's model of the machine.
    pub model: ReducedModel<'a>,
    /// The desired motion.
    pub reference: R,
    /// Proportional gains per task coordinate (1/s²).
    pub kp: Vector3<f64>,
    /// Derivative gains per task coordinate (1/s).
    pub kd: Vector3<f64>,
}

impl<R: Reference> Controller for ComputedTorque<'_, R> {
    fn torque(&mut self, t: f64, s: &ReducedState) -> Result<Vector3<f64>, KinematicsError> {
        let (xd, vd, ad) = self.reference.at(t);
        let command =
            ad + self.kd.component_mul(&(vd - s.x_dot)) + self.kp.component_mul(&(xd - s.x));
        let (m, h) = self.model.mass_and_bias(&s.x, &s.x_dot)?;
        Ok(m * command + h)
    }
}

/// Task-space PD control with feed-forward of the static (gravity and load) torques of the
/// controller's model at the measured pose: τ = ĥ(x, 0) + K_p (x_d − x) + K_d (ẋ_d − ẋ), gains
/// in N·m per unit of x and ẋ, applied through the actuators one-to-one (the three task
/// coordinates are steered by the torque pattern of the diagonal gain).
pub struct Pd<'a, R: Reference> {
    /// The controller's model (used only for the static feed-forward).
    pub model: ReducedModel<'a>,
    /// The desired motion.
    pub reference: R,
    /// Proportional gain matrix (N·m per m or rad), maps x error to τ.
    pub kp: nalgebra::Matrix3<f64>,
    /// Derivative gain matrix (N·m per m/s or rad/s).
    pub kd: nalgebra::Matrix3<f64>,
}

impl<R: Reference> Controller for Pd<'_, R> {
    fn torque(&mut self, t: f64, s: &ReducedState) -> Result<Vector3<f64>, KinematicsError> {
        let (xd, vd, _) = self.reference.at(t);
        let (_, g) = self.model.mass_and_bias(&s.x, &Vector3::zeros())?;
        Ok(g + self.kp * (xd - s.x) + self.kd * (vd - s.x_dot))
    }
}

/// A seeded Gaussian noise source (SplitMix64 + Box–Muller), reproducible across runs.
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
    fn uniform(&mut self) -> f64 {
        self.state = self.state.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.state;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
        ((z >> 11) as f64 + 0.5) / (1u64 << 53) as f64
    }
    /// A standard normal sample.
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
}

/// Options of a closed-loop run.
#[derive(Debug, Clone, Copy)]
pub struct SimOptions {
    /// Controller rate (Hz); the torque is held between updates.
    pub rate_hz: f64,
    /// Duration (s).
    pub duration: f64,
    /// Symmetric actuator limit |τ_i| ≤ limit (N·m); `None` for no limit.
    pub torque_limit: Option<f64>,
    /// Standard deviation of the measurement noise on (O7z, ψx, ψy) (m, rad) and on their
    /// rates (m/s, rad/s); zero for perfect sensors.
    pub noise_std: (Vector3<f64>, Vector3<f64>),
    /// Seed of the noise.
    pub seed: u64,
}

/// One sample of a run, at a controller update.
#[derive(Debug, Clone, Copy)]
pub struct SimSample {
    /// Time (s).
    pub t: f64,
    /// True state.
    pub state: ReducedState,
    /// Desired x_d and ẋ_d.
    pub reference: ReducedState,
    /// Applied torques (after the limit) (N·m).
    pub tau: Vector3<f64>,
    /// Whether a limit clipped some torque at this update.
    pub saturated: bool,
}

/// Runs `controller` on `plant` from `start` (the true initial state).
pub fn run_closed_loop(
    plant: &ReducedModel<'_>,
    controller: &mut dyn Controller,
    reference: &dyn Reference,
    start: ReducedState,
    opts: &SimOptions,
) -> Result<Vec<SimSample>, KinematicsError> {
    let dt = 1.0 / opts.rate_hz;
    let steps = (opts.duration * opts.rate_hz).round() as usize;
    let mut noise = Noise::new(opts.seed);
    let mut s = start;
    let mut out = Vec::with_capacity(steps + 1);
    for k in 0..=steps {
        let t = k as f64 * dt;
        let measured = ReducedState {
            x: s.x + Vector3::from_fn(|i, _| opts.noise_std.0[i] * noise.normal()),
            x_dot: s.x_dot + Vector3::from_fn(|i, _| opts.noise_std.1[i] * noise.normal()),
        };
        let raw = controller.torque(t, &measured)?;
        let tau = match opts.torque_limit {
            Some(l) => raw.map(|v| v.clamp(-l, l)),
            None => raw,
        };
        let (xd, vd, _) = reference.at(t);
        out.push(SimSample {
            t,
            state: s,
            reference: ReducedState { x: xd, x_dot: vd },
            tau,
            saturated: tau != raw,
        });
        if k < steps {
            s = rk4_step(plant, t, &s, dt, &mut |_, _| tau)?;
        }
    }
    Ok(out)
}

/// Runs the plant open loop with torques τ(t) evaluated at every RK4 stage, `substeps` RK4
/// steps per `1/rate_hz`; returns the states at the sample instants.
pub fn run_open_loop(
    plant: &ReducedModel<'_>,
    tau: &mut impl FnMut(f64) -> Vector3<f64>,
    start: ReducedState,
    rate_hz: f64,
    substeps: usize,
    duration: f64,
) -> Result<Vec<(f64, ReducedState)>, KinematicsError> {
    let steps = (duration * rate_hz).round() as usize;
    let h = 1.0 / (rate_hz * substeps as f64);
    let mut s = start;
    let mut out = Vec::with_capacity(steps + 1);
    out.push((0.0, s));
    for k in 0..steps {
        for j in 0..substeps {
            let t = (k * substeps + j) as f64 * h;
            s = rk4_step(plant, t, &s, h, &mut |t, _| tau(t))?;
        }
        out.push(((k + 1) as f64 / rate_hz, s));
    }
    Ok(out)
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
        let mean = xs.iter().sum::<f64>() / xs.len() as f64;
        let var = xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / xs.len() as f64;
        // Standard errors: mean 1/sqrt(n) = 0.0022, variance sqrt(2/n) = 0.0032.
        assert!(
            mean.abs() < 0.01 && (var - 1.0).abs() < 0.015,
            "{mean} {var}"
        );
    }
}
