//! Synthetic measurements for checking identification end to end: a motion of the task
//! coordinates, the exact torques of a "true" model along it (rigid bodies and drives, by the
//! regressor), θ quantised like an encoder and τ with seeded Gaussian noise.

use nalgebra::Vector3;

use super::measurements::Measurements;
use super::regressor::{regressor_of_state, standard_parameters};
use super::sampling::SplitMix64;
use crate::dynamics::{DynamicsError, TaskState};
use crate::kinematics::inverse::{inverse_kinematics_mode, WorkingMode};
use crate::{Model, Pose};

/// A multisine motion of x = (O7z, ψx, ψy) (m, rad): x_j(t) = c_j + Σ_k a_jk sin(2π k f0 t + φ_jk),
/// with its exact derivatives.
#[derive(Debug, Clone, PartialEq)]
pub struct Multisine {
    /// Centre c (m, rad, rad).
    pub centre: Vector3<f64>,
    /// Fundamental frequency f0 (Hz).
    pub f0: f64,
    /// Amplitudes a_jk (harmonic k + 1 of coordinate j).
    pub amplitude: Vec<[f64; 3]>,
    /// Phases φ_jk (rad).
    pub phase: Vec<[f64; 3]>,
}

impl Multisine {
    /// `harmonics` harmonics of f0 with random phases (seeded) and amplitudes falling as 1/k
    /// from `span` (m, rad, rad) for the first.
    pub fn random(
        centre: Vector3<f64>,
        span: [f64; 3],
        f0: f64,
        harmonics: usize,
        seed: u64,
    ) -> Multisine {
        let mut rng = SplitMix64::new(seed);
        let mut amplitude = Vec::new();
        let mut phase = Vec::new();
        for k in 1..=harmonics {
            let kk = k as f64;
            amplitude.push(std::array::from_fn(|j| span[j] * rng.range(0.5, 1.0) / kk));
            phase.push(std::array::from_fn(|_| {
                rng.range(0.0, 2.0 * std::f64::consts::PI)
            }));
        }
        Multisine {
            centre,
            f0,
            amplitude,
            phase,
        }
    }

    /// (x, ẋ, ẍ) at time t (s).
    pub fn at(&self, t: f64) -> (Vector3<f64>, Vector3<f64>, Vector3<f64>) {
        let mut x = self.centre;
        let (mut xd, mut xdd) = (Vector3::zeros(), Vector3::zeros());
        for (k, (a, p)) in self.amplitude.iter().zip(&self.phase).enumerate() {
            let w = 2.0 * std::f64::consts::PI * (k + 1) as f64 * self.f0;
            for j in 0..3 {
                let (s, c) = (w * t + p[j]).sin_cos();
                x[j] += a[j] * s;
                xd[j] += a[j] * w * c;
                xdd[j] -= a[j] * w * w * s;
            }
        }
        (x, xd, xdd)
    }
}

/// Encoder quantisation: θ rounded to the nearest multiple of 2π / 2^bits.
pub fn quantise(theta: f64, bits: u32) -> f64 {
    let q = 2.0 * std::f64::consts::PI / (1u64 << bits) as f64;
    (theta / q).round() * q
}

/// The exact torques of `truth` (rigid bodies and drives) at a state (N·m).
pub fn true_torques(truth: &Model, state: &TaskState) -> Result<Vector3<f64>, DynamicsError> {
    Ok(regressor_of_state(truth, state)?.torques(&standard_parameters(truth)))
}

/// Measurements of `motion` on `truth` at `rate_hz` for `duration` s: θ quantised to
/// `encoder_bits` bits, τ with Gaussian noise of standard deviation `noise_nm` (N·m), seeded.
#[allow(clippy::too_many_arguments)]
pub fn measure(
    truth: &Model,
    motion: &Multisine,
    mode: WorkingMode,
    duration: f64,
    rate_hz: f64,
    encoder_bits: u32,
    noise_nm: f64,
    seed: u64,
) -> Result<Measurements, DynamicsError> {
    let mut rng = SplitMix64::new(seed);
    let n = (duration * rate_hz).round() as usize + 1;
    let mut m = Measurements::default();
    for k in 0..n {
        let t = k as f64 / rate_hz;
        let (x, x_dot, x_ddot) = motion.at(t);
        let state = TaskState {
            x,
            x_dot,
            x_ddot,
            mode,
        };
        let pose = Pose::new(truth, x[0], x[1], x[2])?;
        let ik = inverse_kinematics_mode(truth, &pose, mode)?;
        let tau = true_torques(truth, &state)?;
        m.t.push(t);
        m.theta.push(ik.theta.map(|v| quantise(v, encoder_bits)));
        m.tau
            .push(std::array::from_fn(|i| tau[i] + noise_nm * rng.normal()));
        m.line.push(k + 2);
    }
    Ok(m)
}
