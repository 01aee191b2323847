//! Seeded random task states inside a model's reachable workspace, for the numerical base
//! parameters and for tests (no dependence on a random-number crate: a SplitMix64 generator).

use nalgebra::Vector3;

use crate::dynamics::TaskState;
use crate::kinematics::inverse::{inverse_kinematics_mode, WorkingMode};
use crate::{Model, Pose};

/// SplitMix64: a small, fast, seeded generator of uniform numbers.
#[derive(Debug, Clone)]
pub struct SplitMix64(u64);

impl SplitMix64 {
    /// A generator with this seed.
    pub fn new(seed: u64) -> SplitMix64 {
        SplitMix64(seed)
    }
    /// The next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }
    /// Uniform in [0, 1).
    pub fn uniform(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }
    /// Uniform in [lo, hi).
    pub fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.uniform()
    }
    /// A standard normal number (Box–Muller).
    pub fn normal(&mut self) -> f64 {
        let u1 = self.uniform().max(1e-300);
        let u2 = self.uniform();
        (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos()
    }
}

/// The heights (m) of the level pose where every leg of `mode` reaches with
/// |sin(φ − θ)| ≥ 0.2, as (lowest, highest), scanned on a grid of 400 heights over ±(l1 + l2).
pub fn level_height_range(model: &Model, mode: WorkingMode) -> Option<(f64, f64)> {
    let reach = model.l1() + model.l2();
    let mut range: Option<(f64, f64)> = None;
    for k in 0..=400 {
        let z = -reach + 2.0 * reach * k as f64 / 400.0;
        let Ok(pose) = Pose::new(model, z, 0.0, 0.0) else {
            continue;
        };
        let Ok(ik) = inverse_kinematics_mode(model, &pose, mode) else {
            continue;
        };
        if (0..3).all(|i| (ik.phi[i] - ik.theta[i]).sin().abs() >= 0.2) {
            range = Some(match range {
                None => (z, z),
                Some((lo, hi)) => (lo.min(z), hi.max(z)),
            });
        }
    }
    range
}

/// `n` random states of `mode` around the middle of the level height range: heights within
/// the middle half of it, tilts within ±12°, rates |ż| ≤ 0.3 m/s, |ψ̇| ≤ 1 rad/s and
/// accelerations |z̈| ≤ 2 m/s², |ψ̈| ≤ 5 rad/s², each with its legs far from singular
/// (|sin(φ − θ)| ≥ 0.15) and every component of ẋ nonzero. Fewer when the workspace is too
/// small to find them in 100 n draws.
pub fn random_states(model: &Model, mode: WorkingMode, n: usize, seed: u64) -> Vec<TaskState> {
    let mut rng = SplitMix64::new(seed);
    let Some((lo, hi)) = level_height_range(model, mode) else {
        return Vec::new();
    };
    let (mid, half) = (0.5 * (lo + hi), 0.25 * (hi - lo));
    let tilt = 12f64.to_radians();
    let mut out = Vec::with_capacity(n);
    for _ in 0..100 * n {
        if out.len() == n {
            break;
        }
        let x = Vector3::new(
            rng.range(mid - half, mid + half),
            rng.range(-tilt, tilt),
            rng.range(-tilt, tilt),
        );
        let Ok(pose) = Pose::new(model, x[0], x[1], x[2]) else {
            continue;
        };
        let Ok(ik) = inverse_kinematics_mode(model, &pose, mode) else {
            continue;
        };
        if (0..3).any(|i| (ik.phi[i] - ik.theta[i]).sin().abs() < 0.15) {
            continue;
        }
        let state = TaskState {
            x,
            x_dot: Vector3::new(
                rng.range(-0.3, 0.3),
                rng.range(-1.0, 1.0),
                rng.range(-1.0, 1.0),
            ),
            x_ddot: Vector3::new(
                rng.range(-2.0, 2.0),
                rng.range(-5.0, 5.0),
                rng.range(-5.0, 5.0),
            ),
            mode,
        };
        if crate::identification::regressor::regressor_of_state(model, &state).is_ok() {
            out.push(state);
        }
    }
    out
}
