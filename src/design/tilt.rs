//! Usable poses and the tilt capacity of a height, as the design layer measures them.
//!
//! The interface the design evaluation is written against: [`pose_usable`] and
//! [`tilt_capacity`] of (model, z, working mode, thresholds). The definitions are the
//! workspace layer's:
//!
//! - a pose is *usable* when every leg reaches it, min |sin(φ_i − θ_i)| ≥ `min_serial` and the
//!   parallel measure ≥ `min_parallel` (and, with joint limits in the model, inside them);
//! - orientation by tilt and azimuth: the platform normal w = (sin t cos a, sin t sin a, cos t)
//!   = (sin ψy, −sin ψx cos ψy, cos ψx cos ψy), so ψy = asin(w_x), ψx = atan2(−w_y, w_z);
//! - the *tilt capacity* at height z: the largest t such that every orientation of tilt ≤ t at
//!   every azimuth is usable. Per azimuth, the ray from tilt 0 is stepped outwards by 0.25°
//!   to the first unusable tilt, and that bracket is bisected to 1e-7 rad (rays end at 89°);
//!   720 azimuths 0.5° apart, then the worst is refined by a golden-section search over the
//!   ±0.5° around it. 0 when the zero-tilt pose is not usable.

use crate::kinematics::inverse::{solve_leg, IkSolution, WorkingMode};
use crate::kinematics::singularity::singularity_measures;
use crate::model::Model;
use crate::pose::Pose;

/// Thresholds of a usable pose.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Thresholds {
    /// Smallest usable min_i |sin(φ_i − θ_i)|.
    pub min_serial: f64,
    /// Smallest usable parallel measure.
    pub min_parallel: f64,
}

impl Default for Thresholds {
    /// The trajectory check's thresholds (0.2 and 0.05).
    fn default() -> Self {
        Thresholds {
            min_serial: crate::trajectory::MIN_ELBOW_SINE,
            min_parallel: crate::trajectory::MIN_PARALLEL_MEASURE,
        }
    }
}

/// Rays end at this tilt (rad): 89°.
pub const RAY_END: f64 = 89.0 * std::f64::consts::PI / 180.0;
/// Outward step along a ray (rad): 0.25°.
pub const RAY_STEP: f64 = 0.25 * std::f64::consts::PI / 180.0;
/// Bisection tolerance of a ray's end (rad).
pub const RAY_TOLERANCE: f64 = 1e-7;
/// Azimuths per height.
pub const AZIMUTHS: usize = 720;

/// (ψx, ψy) (rad) of the orientation with tilt `tilt` and azimuth `azimuth` (rad).
#[inline]
pub fn psi_of_tilt(tilt: f64, azimuth: f64) -> (f64, f64) {
    let (st, ct) = tilt.sin_cos();
    let (sa, ca) = azimuth.sin_cos();
    let (wx, wy, wz) = (st * ca, st * sa, ct);
    ((-wy).atan2(wz), wx.clamp(-1.0, 1.0).asin())
}

/// The serial and parallel measures of pose (z, ψx, ψy) in `mode`, or `None` if a leg cannot
/// reach it. No allocation.
#[inline]
pub fn pose_measures(model: &Model, z: f64, psi_x: f64, psi_y: f64, mode: WorkingMode) -> Option<(f64, f64)> {
    let pose = Pose::new(model, z, psi_x, psi_y).ok()?;
    let s = pose.sphere_centres();
    let mut joints = IkSolution {
        mode,
        theta: [0.0; 3],
        phi: [0.0; 3],
        leg_singular: [false; 3],
    };
    let mut serial = f64::INFINITY;
    for (i, s_i) in s.iter().enumerate() {
        let leg = solve_leg(model, i, s_i).ok()?;
        serial = serial.min(leg.elbow_sine);
        let (theta, phi) = leg.get(mode.0[i]);
        joints.theta[i] = theta;
        joints.phi[i] = phi;
        joints.leg_singular[i] = leg.singular();
    }
    let parallel = singularity_measures(model, &pose, &joints).parallel;
    Some((serial, parallel))
}

/// Whether pose (z, ψx, ψy) is usable in `mode` (module docs). No allocation.
#[inline]
pub fn pose_usable(model: &Model, z: f64, psi_x: f64, psi_y: f64, mode: WorkingMode, th: &Thresholds) -> bool {
    match pose_measures(model, z, psi_x, psi_y, mode) {
        Some((serial, parallel)) => serial >= th.min_serial && parallel >= th.min_parallel,
        None => false,
    }
}

/// The end of the usable part of the ray at `azimuth` (rad) from tilt 0 (assumed usable):
/// the largest tilt known usable, within [`RAY_TOLERANCE`] of the first unusable one.
pub fn ray_capacity(model: &Model, z: f64, azimuth: f64, mode: WorkingMode, th: &Thresholds) -> f64 {
    let usable = |t: f64| {
        let (px, py) = psi_of_tilt(t, azimuth);
        pose_usable(model, z, px, py, mode, th)
    };
    let steps = (RAY_END / RAY_STEP).round() as usize;
    let mut lo = 0.0;
    for k in 1..=steps {
        let t = if k == steps { RAY_END } else { k as f64 * RAY_STEP };
        if !usable(t) {
            let mut hi = t;
            while hi - lo > RAY_TOLERANCE {
                let mid = 0.5 * (lo + hi);
                if usable(mid) {
                    lo = mid;
                } else {
                    hi = mid;
                }
            }
            return lo;
        }
        lo = t;
    }
    RAY_END
}

/// The tilt capacity at height `z` (m) in `mode` (rad; module docs).
pub fn tilt_capacity(model: &Model, z: f64, mode: WorkingMode, th: &Thresholds) -> f64 {
    if !pose_usable(model, z, 0.0, 0.0, mode, th) {
        return 0.0;
    }
    let da = std::f64::consts::TAU / AZIMUTHS as f64;
    let (mut worst, mut worst_a) = (f64::INFINITY, 0.0);
    for j in 0..AZIMUTHS {
        let a = j as f64 * da;
        let c = ray_capacity(model, z, a, mode, th);
        if c < worst {
            (worst, worst_a) = (c, a);
        }
    }
    // Golden-section refinement of the worst azimuth over ±one azimuth step.
    let g = 0.5 * (5f64.sqrt() - 1.0);
    let (mut a0, mut a1) = (worst_a - da, worst_a + da);
    let f = |a: f64| ray_capacity(model, z, a, mode, th);
    let (mut x1, mut x2) = (a1 - g * (a1 - a0), a0 + g * (a1 - a0));
    let (mut f1, mut f2) = (f(x1), f(x2));
    worst = worst.min(f1).min(f2);
    for _ in 0..20 {
        if f1 < f2 {
            a1 = x2;
            (x2, f2) = (x1, f1);
            x1 = a1 - g * (a1 - a0);
            f1 = f(x1);
            worst = worst.min(f1);
        } else {
            a0 = x1;
            (x1, f1) = (x2, f2);
            x2 = a0 + g * (a1 - a0);
            f2 = f(x2);
            worst = worst.min(f2);
        }
    }
    worst
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tilt_and_azimuth_give_the_platform_normal() {
        for (t, a) in [(0.3, 0.0), (0.5, 1.0), (1.2, -2.5), (0.01, 3.0)] {
            let (px, py) = psi_of_tilt(t, a);
            let w = [py.sin(), -px.sin() * py.cos(), px.cos() * py.cos()];
            let want = [t.sin() * a.cos(), t.sin() * a.sin(), t.cos()];
            for k in 0..3 {
                assert!((w[k] - want[k]).abs() < 1e-15, "{w:?} vs {want:?}");
            }
        }
    }
}
