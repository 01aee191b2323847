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

use nalgebra::{Matrix3, Vector3};

use crate::kinematics::inverse::{solve_leg, IkSolution, LegMode, WorkingMode};
use crate::kinematics::singularity::{inverse_condition, singularity_measures};
use crate::kinematics::velocity::{point_jacobian, PlatformFrame};
use crate::model::{Model, LEG_DIRECTIONS};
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

/// [`pose_measures`] without trigonometry of the joint angles: each leg's elbow follows from
/// the circle intersection in its plane (as in `solve_leg`, cos θ and sin θ from the vector
/// form, no atan2), the upper-link direction e(φ) = (S − E)/l2, and the rows of A are
/// e(φ_i)ᵀ J_S_i as in `LegConstraints::new`. Equal to it to round-off (tested).
#[inline]
pub fn pose_measures_fast(model: &Model, z: f64, psi_x: f64, psi_y: f64, mode: WorkingMode) -> Option<(f64, f64)> {
    let pose = Pose::new(model, z, psi_x, psi_y).ok()?;
    let frame = PlatformFrame::new(model, &pose);
    let (j_omega, _, j_o7) = frame.jacobians(model.p());
    let (b, l1, l2) = (model.b(), model.l1(), model.l2());
    let (min_reach, max_reach) = ((l1 - l2).abs(), l1 + l2);
    let tol = 1e-12 * max_reach;
    let mut a = Matrix3::zeros();
    let mut serial = f64::INFINITY;
    for i in 0..3 {
        let s = pose.o7 + frame.spheres[i];
        let (c, sn) = LEG_DIRECTIONS[i];
        let rho = c * s.x + sn * s.y - b;
        let zz = s.z;
        let d2 = rho * rho + zz * zz;
        let d = d2.sqrt();
        if d > max_reach + tol || d < min_reach - tol || d == 0.0 {
            return None;
        }
        let r = 2.0 * l1 * d;
        let (cos_g, sin_g) = (-2.0 * l1 * rho / r, 2.0 * l1 * zz / r);
        let cos_d = (-(d2 + l1 * l1 - l2 * l2) / r).clamp(-1.0, 1.0);
        let disc = (l1 + l2 - d) * (l2 - l1 + d) * (l1 - l2 + d) * (l1 + l2 + d);
        let root = disc.max(0.0).sqrt();
        let sin_d = root / r;
        serial = serial.min((root / (2.0 * l1 * l2)).min(1.0));
        let sigma = if mode.0[i] == LegMode::In { 1.0 } else { -1.0 };
        let ct = cos_g * cos_d - sigma * sin_g * sin_d;
        let st = sin_g * cos_d + sigma * cos_g * sin_d;
        // S − E in the leg plane: radial ρ − l1 cos θ, vertical z + l1 sin θ.
        let (er, ez) = ((rho - l1 * ct) / l2, (zz + l1 * st) / l2);
        let e_phi = Vector3::new(er * c, er * sn, ez);
        let j_s = point_jacobian(&j_o7, &j_omega, &frame.spheres[i]);
        a.set_row(i, &(e_phi.transpose() * j_s));
    }
    let p = model.p();
    let scale = Matrix3::from_diagonal(&Vector3::new(1.0, 1.0 / p, 1.0 / p));
    Some((serial, inverse_condition(&(a * scale))))
}

/// Whether pose (z, ψx, ψy) is usable in `mode` (module docs). No allocation.
#[inline]
pub fn pose_usable(model: &Model, z: f64, psi_x: f64, psi_y: f64, mode: WorkingMode, th: &Thresholds) -> bool {
    match pose_measures_fast(model, z, psi_x, psi_y, mode) {
        Some((serial, parallel)) => serial >= th.min_serial && parallel >= th.min_parallel,
        None => false,
    }
}

/// The end of the usable part of the ray at `azimuth` (rad) from tilt 0 (assumed usable):
/// the largest tilt known usable, within [`RAY_TOLERANCE`] of the first unusable one.
pub fn ray_capacity(model: &Model, z: f64, azimuth: f64, mode: WorkingMode, th: &Thresholds) -> f64 {
    ray_capacity_below(model, z, azimuth, mode, th, f64::INFINITY)
}

/// [`ray_capacity`] when it is below `bound`; otherwise some tilt ≥ `bound` (the ray is then
/// only stepped to the first grid tilt at or above `bound`). The minimum over rays is the
/// same as with [`ray_capacity`]: a ray usable on every step up to the first one ≥ `bound`
/// ends beyond it.
pub fn ray_capacity_below(model: &Model, z: f64, azimuth: f64, mode: WorkingMode, th: &Thresholds, bound: f64) -> f64 {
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
        if lo >= bound {
            return lo;
        }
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
        let c = ray_capacity_below(model, z, a, mode, th, worst);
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
    use rand::{Rng, SeedableRng};

    /// The fast measures against `solve_leg` + `singularity_measures`, over random poses,
    /// modes and geometries.
    #[test]
    fn fast_measures_match_the_reference() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(10);
        let base = Model::default();
        let mut compared = 0;
        for case in 0..20_000 {
            let model = if case % 4 == 0 {
                base.clone()
            } else {
                let g = crate::model::Geometry {
                    base_radius: rng.random_range(0.3..0.8),
                    platform_radius: rng.random_range(0.2..0.7),
                    lower_link_length: rng.random_range(0.4..1.0),
                    upper_link_length: rng.random_range(0.5..1.1),
                };
                Model::new(9.81, g, *base.lower_link(), *base.upper_link(), *base.platform(), None, None).unwrap()
            };
            let mode = WorkingMode::from_index(rng.random_range(0..8));
            let z = rng.random_range(0.2..1.6);
            let (px, py) = (rng.random_range(-0.8..0.8), rng.random_range(-0.8..0.8));
            let slow = pose_measures(&model, z, px, py, mode);
            let fast = pose_measures_fast(&model, z, px, py, mode);
            match (slow, fast) {
                (None, None) => {}
                (Some((s0, p0)), Some((s1, p1))) => {
                    compared += 1;
                    assert!((s0 - s1).abs() <= 1e-13, "serial {s0} vs {s1}");
                    // Near a parallel singularity the measure is relative to 1/cond.
                    assert!((p0 - p1).abs() <= 1e-11 * (1.0 + 1.0 / p0.max(1e-3)), "parallel {p0} vs {p1}");
                }
                other => panic!("reachability differs: {other:?} at z = {z}, psi = ({px}, {py}), mode {mode}"),
            }
        }
        assert!(compared > 5_000, "{compared}");
    }

    /// The bounded rays give the same minimum as full rays.
    #[test]
    fn bounded_rays_give_the_full_minimum() {
        let model = Model::default();
        let th = Thresholds::default();
        for z in [0.8, 0.9, 1.0] {
            let mut full = f64::INFINITY;
            for j in 0..90 {
                let a = j as f64 * std::f64::consts::TAU / 90.0;
                full = full.min(ray_capacity(&model, z, a, WorkingMode::OOO, &th));
            }
            let mut worst = f64::INFINITY;
            for j in 0..90 {
                let a = j as f64 * std::f64::consts::TAU / 90.0;
                worst = worst.min(ray_capacity_below(&model, z, a, WorkingMode::OOO, &th, worst));
            }
            assert_eq!(full, worst);
        }
    }

    /// The tilt capacity against a brute-force dense scan of (tilt, azimuth): every scanned
    /// orientation below the capacity is usable, and some orientation just above it is not.
    #[test]
    fn tilt_capacity_against_a_dense_scan() {
        let model = Model::default();
        let th = Thresholds::default();
        for z in [0.85, 1.0] {
            let cap = tilt_capacity(&model, z, WorkingMode::OOO, &th);
            assert!(cap > 0.1 && cap < RAY_END, "{cap}");
            let mut broken_above = false;
            for j in 0..1440 {
                let a = j as f64 * std::f64::consts::TAU / 1440.0;
                for k in 0..=200 {
                    let t = cap * k as f64 / 200.0;
                    let (px, py) = psi_of_tilt(t, a);
                    assert!(pose_usable(&model, z, px, py, WorkingMode::OOO, &th), "z {z}: unusable at t = {t} < {cap}, a = {a}");
                }
                let (px, py) = psi_of_tilt(cap + 2e-3, a);
                broken_above |= !pose_usable(&model, z, px, py, WorkingMode::OOO, &th);
            }
            assert!(broken_above, "z {z}: nothing breaks just above {cap}");
        }
    }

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
