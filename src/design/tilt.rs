//! Usable poses and the tilt capacity of a height, as the design evaluation measures them.
//!
//! The definitions are the workspace layer's ([`crate::workspace`]): a pose is *usable* when
//! every leg reaches it, it is inside every joint limit, min |sin(φ_i − θ_i)| ≥ `min_serial`
//! and the parallel measure ≥ `min_parallel`; the *tilt capacity* at height z is the smallest
//! ray capacity over 720 azimuths a_k = −π + 2πk/720 (each ray stepped by 0.25° to its first
//! unusable tilt, bisected to 1e-7 rad, ending at 89°), refined by a golden-section search
//! between the neighbours of the worst azimuth.
//!
//! [`tilt_capacity`] computes exactly that, faster, for the many models of a sweep:
//! - for a model without joint limits, the usable test is [`pose_measures_fast`], a
//!   trigonometry-free form of the same measures (equal to round-off, tested), and rays are
//!   only stepped up to the smallest capacity found so far ([`ray_capacity_below`]), which
//!   leaves the minimum unchanged;
//! - with joint limits it calls [`crate::workspace::tilt_capacity`] itself.

use nalgebra::Matrix3;

use crate::kinematics::inverse::{solve_leg, IkSolution, LegPlane, Reach, WorkingMode};
use crate::kinematics::singularity::{inverse_condition, singularity_measures};
use crate::kinematics::velocity::{point_jacobian, PlatformFrame};
use crate::model::{Model, LEG_DIRECTIONS};
use crate::orientation::psi_of_tilt;
use crate::pose::{sin_cos, Pose};
pub use crate::workspace::capacity::RAY_END;
use crate::workspace::capacity::{scan_ray_covered, RayCover, COARSE};
use crate::workspace::kernel::{
    scaled_columns, tilt_sin_cos, tilt_usable_certified, tilt_usable_decision, Decision,
    RayCertificate,
};
use crate::workspace::{Thresholds, WorkspaceError};

/// Azimuths per height.
pub const AZIMUTHS: usize = 720;

/// The serial and parallel measures of pose (z, ψx, ψy) in `mode`, or `None` if a leg cannot
/// reach it. No allocation.
#[inline]
pub fn pose_measures(
    model: &Model,
    z: f64,
    psi_x: f64,
    psi_y: f64,
    mode: WorkingMode,
) -> Option<(f64, f64)> {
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
pub fn pose_measures_fast(
    model: &Model,
    z: f64,
    psi_x: f64,
    psi_y: f64,
    mode: WorkingMode,
) -> Option<(f64, f64)> {
    kernel(model, z, psi_x, psi_y, mode).map(|(serial, a, _)| (serial, inverse_condition(&a)))
}

/// The trigonometry of a pose (O7z, ψx, ψy) (m, rad, rad), computed once for the many models
/// of a sweep: the pose of a model is then [`Pose::new`]'s, bit for bit
/// (`Pose::from_sin_cos`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PoseTrig {
    z: f64,
    /// ψx and (sin ψx, cos ψx), ψy and (sin ψy, cos ψy).
    x: (f64, (f64, f64)),
    y: (f64, (f64, f64)),
    /// cos ψx + cos ψy.
    sum: f64,
}

impl PoseTrig {
    /// The trigonometry of (z, ψx, ψy); `None` where [`Pose::new`] refuses the pose on every
    /// model (a coordinate not finite, cos ψx + cos ψy ≤ 1e-9).
    pub fn new(z: f64, psi_x: f64, psi_y: f64) -> Option<PoseTrig> {
        if !(z.is_finite() && psi_x.is_finite() && psi_y.is_finite()) {
            return None;
        }
        let (x, y) = (sin_cos(psi_x), sin_cos(psi_y));
        let sum = x.1 + y.1;
        if sum <= 1e-9 {
            return None;
        }
        Some(PoseTrig {
            z,
            x: (psi_x, x),
            y: (psi_y, y),
            sum,
        })
    }

    /// The pose on `model`: [`Pose::new`]'s.
    #[inline]
    pub fn pose(&self, model: &Model) -> Pose {
        Pose::from_sin_cos(model, self.z, self.x, self.y, self.sum)
    }
}

/// [`pose_measures_fast`] at a pose of trigonometry `trig`, with the parallel measure p
/// replaced by a lower bound of it, in [`floor`, p], wherever the bound without any
/// eigenvalue, σ3/σ1 = |det Â|/(σ1²σ2) ≥ |det Â|/‖Â‖_F³ (less a relative 1e-9 for round-off),
/// is at least `floor` and 1e-3 (where the closed form of p is accurate to far better than
/// that): a minimum over poses of the second value, once it is below `floor`, is the minimum
/// of p.
#[inline]
pub fn pose_measures_floor_at(
    model: &Model,
    trig: &PoseTrig,
    mode: WorkingMode,
    floor: f64,
) -> Option<(f64, f64)> {
    kernel_at(model, &trig.pose(model), mode).map(|(serial, a, _)| {
        let f2 = a.norm_squared();
        let lower = a.determinant().abs() / (f2 * f2.sqrt()) * (1.0 - 1e-9);
        if lower >= floor && lower >= 1e-3 {
            (serial, lower)
        } else {
            (serial, inverse_condition(&a))
        }
    })
}

/// The serial measure, Â = A·diag(1, 1/p, 1/p) and the legs' distances d_i (m) of a pose, or
/// `None` if a leg cannot reach.
#[inline(always)]
fn kernel(
    model: &Model,
    z: f64,
    psi_x: f64,
    psi_y: f64,
    mode: WorkingMode,
) -> Option<(f64, Matrix3<f64>, [f64; 3])> {
    let pose = Pose::new(model, z, psi_x, psi_y).ok()?;
    kernel_at(model, &pose, mode)
}

/// [`kernel`] at `pose`.
#[inline(always)]
fn kernel_at(
    model: &Model,
    pose: &Pose,
    mode: WorkingMode,
) -> Option<(f64, Matrix3<f64>, [f64; 3])> {
    let frame = PlatformFrame::new(model, pose);
    let (j_omega, _, j_o7) = frame.jacobians(model.p());
    let (b, l1, l2) = (model.b(), model.l1(), model.l2());
    let tol = 1e-12 * (l1 + l2);
    let mut a = Matrix3::zeros();
    let mut serial = f64::INFINITY;
    let mut dist = [0.0; 3];
    for (i, &(c, sn)) in LEG_DIRECTIONS.iter().enumerate() {
        let s = pose.o7 + frame.spheres[i];
        let leg = LegPlane::new(l1, l2, c * s.x + sn * s.y - b, s.z);
        // Beyond the reach by more than round-off, or d = 0: no solution. At the edge the
        // clamped algebra gives the stretched or folded leg.
        if leg.reach(tol) == Reach::Outside || leg.d == 0.0 {
            return None;
        }
        dist[i] = leg.d;
        serial = serial.min(leg.elbow_sine);
        let j_s = point_jacobian(&j_o7, &j_omega, &frame.spheres[i]);
        a.set_row(i, &leg.a_row(mode.0[i], (c, sn), &j_s));
    }
    Some((serial, scaled_columns(a, model.p()), dist))
}

/// Whether pose (z, ψx, ψy) is usable in `mode`, joint limits left out. No allocation.
///
/// The parallel test first tries a certified lower bound of the measure: with σ1 ≥ σ2 ≥ σ3
/// the singular values of Â, σ3/σ1 = |det Â|/(σ1²σ2) ≥ |det Â|/σ1³ ≥ |det Â|/‖Â‖_F³. When
/// the bound clears the threshold (with a margin far above rounding) the pose passes without
/// the closed-form singular values; otherwise they decide, exactly as in the reference.
#[inline]
pub fn pose_usable(
    model: &Model,
    z: f64,
    psi_x: f64,
    psi_y: f64,
    mode: WorkingMode,
    th: &Thresholds,
) -> bool {
    kernel(model, z, psi_x, psi_y, mode).is_some_and(|(serial, a, _)| usable_of(serial, &a, th))
}

/// The decision of [`pose_usable`] from the kernel's serial measure and Â.
#[inline(always)]
fn usable_of(serial: f64, a: &Matrix3<f64>, th: &Thresholds) -> bool {
    // NaN fails too.
    if serial.is_nan() || serial < th.min_serial {
        return false;
    }
    let f2 = a.norm_squared();
    let bound = a.determinant().abs() / (f2 * f2.sqrt());
    if bound.is_finite() && bound >= th.min_parallel * (1.0 + 1e-9) + 1e-300 {
        return true;
    }
    inverse_condition(a) >= th.min_parallel
}

/// [`pose_usable`] at tilt t (rad) and azimuth a ((sin a, cos a)) of a ray, with the length
/// h ≥ 0 of the cell [t, t + h] of the ray that `cert` certifies usable
/// ([`RayCertificate`]: every tilt there passes [`pose_usable`] too; h = 0 without `cert`).
///
/// The trigonometry-free kernel of the workspace layer
/// ([`crate::workspace::kernel::tilt_usable_certified`]) decides where it is clear of the
/// thresholds by [`crate::workspace::kernel::MARGIN`], far above the round-off of either
/// kernel, so there its answer is [`pose_usable`]'s; elsewhere [`pose_usable`] decides itself.
#[inline]
fn pose_usable_ahead(
    model: &Model,
    z: f64,
    (t, a): (f64, f64),
    sc: (f64, f64),
    mode: WorkingMode,
    th: &Thresholds,
    cert: Option<&RayCertificate>,
) -> (bool, f64) {
    let fast = match cert {
        Some(cert) => tilt_usable_certified(model, z, t, sc, mode, th, cert),
        None => (
            tilt_usable_decision(model, z, tilt_sin_cos(t), sc, mode, th),
            0.0,
        ),
    };
    match fast {
        (Decision::Usable, h) => return (true, h),
        (Decision::Unusable, _) => return (false, 0.0),
        (Decision::Undecided, _) => {}
    }
    let (px, py) = psi_of_tilt(t, a);
    (pose_usable(model, z, px, py, mode, th), 0.0)
}

/// The capacity of the ray at `azimuth` (rad) of a model without limits, as
/// [`crate::workspace::ray_capacity`] defines it.
pub fn ray_capacity(
    model: &Model,
    z: f64,
    azimuth: f64,
    mode: WorkingMode,
    th: &Thresholds,
) -> f64 {
    ray_capacity_below(model, z, azimuth, mode, th, f64::INFINITY)
}

/// [`ray_capacity`] when it is at most `bound`; otherwise some usable tilt > `bound` (the ray
/// is then stepped only to its first step beyond `bound`). A ray usable on every step up to
/// one beyond `bound` has its capacity beyond that step, so the minimum over rays is
/// unchanged. Steps inside a cell certified usable by [`RayCertificate`] are not evaluated
/// (same answer: see [`crate::workspace::capacity`]).
pub fn ray_capacity_below(
    model: &Model,
    z: f64,
    azimuth: f64,
    mode: WorkingMode,
    th: &Thresholds,
    bound: f64,
) -> f64 {
    let cert = RayCertificate::new(model, th);
    ray_scan(model, z, azimuth, mode, th, bound, cert.as_ref(), None)
}

/// [`ray_capacity_below`] with the certificate of the model's rays, and the cells of earlier
/// rays of height `z` in `cover` (see [`crate::workspace::capacity`]: the answer is the same).
#[allow(clippy::too_many_arguments)]
fn ray_scan(
    model: &Model,
    z: f64,
    azimuth: f64,
    mode: WorkingMode,
    th: &Thresholds,
    bound: f64,
    cert: Option<&RayCertificate>,
    cover: Option<&mut RayCover>,
) -> f64 {
    let sc = azimuth.sin_cos();
    scan_ray_covered(
        |t, certify| {
            let cert = cert.filter(|_| certify);
            pose_usable_ahead(model, z, (t, azimuth), sc, mode, th, cert)
        },
        bound,
        cover.map(|c| (c, azimuth)),
    )
}

/// The tilt capacity at height `z` (m) in `mode` (rad; module docs). Fails only for a model
/// with limits whose home pose cannot be found (the socket axis may depend on it).
pub fn tilt_capacity(
    model: &Model,
    z: f64,
    mode: WorkingMode,
    th: &Thresholds,
) -> Result<f64, WorkspaceError> {
    if !model.limits().is_empty() {
        let ev = crate::workspace::Evaluator::new(model, mode, *th)?;
        return Ok(crate::workspace::tilt_capacity(&ev, z, AZIMUTHS)?.capacity);
    }
    Ok(tilt_capacity_without_limits(model, z, mode, th))
}

/// [`tilt_capacity`] of a model without joint limits (the limits are not looked at).
pub fn tilt_capacity_without_limits(
    model: &Model,
    z: f64,
    mode: WorkingMode,
    th: &Thresholds,
) -> f64 {
    tilt_capacity_scan(model, z, mode, th, true)
}

/// [`tilt_capacity_without_limits`], with the rays sharing their certified cells (`covered`)
/// or each on its own.
fn tilt_capacity_scan(
    model: &Model,
    z: f64,
    mode: WorkingMode,
    th: &Thresholds,
    covered: bool,
) -> f64 {
    if !pose_usable(model, z, 0.0, 0.0, mode, th) {
        return 0.0;
    }
    let n = AZIMUTHS;
    let az = |k: usize| -std::f64::consts::PI + 2.0 * std::f64::consts::PI * k as f64 / n as f64;
    let (mut k_min, mut best_t) = (0, f64::INFINITY);
    // Every `COARSE`-th azimuth first, for a small bound early (fewer rays bisected); ties
    // go to the smaller index, so the minimum and its first azimuth are those of the scan in
    // index order (a ray returns its exact capacity when that is at most its bound).
    let order = (0..n)
        .step_by(COARSE)
        .chain((0..n).filter(|k| k % COARSE != 0));
    // The cells certified on each ray serve the next ones (same answers, fewer poses).
    let cert = RayCertificate::new(model, th);
    let mut cover = RayCover::new();
    let mut ray = |a: f64, bound: f64| {
        let cover = Some(&mut cover).filter(|_| covered);
        ray_scan(model, z, a, mode, th, bound, cert.as_ref(), cover)
    };
    for k in order {
        let c = ray(az(k), best_t);
        if c < best_t || (c == best_t && k < k_min) {
            (k_min, best_t) = (k, c);
        }
    }
    // Golden-section refinement between the neighbours of the worst azimuth, step for step
    // as in the workspace layer.
    let mut f = |a: f64| ray(a, f64::INFINITY);
    let step = 2.0 * std::f64::consts::PI / n as f64;
    let (mut lo, mut hi) = (az(k_min) - step, az(k_min) + step);
    let g = 0.5 * (5f64.sqrt() - 1.0);
    let mut x1 = hi - g * (hi - lo);
    let mut x2 = lo + g * (hi - lo);
    let mut f1 = f(x1);
    let mut f2 = f(x2);
    for _ in 0..30 {
        best_t = best_t.min(f1).min(f2);
        if f1 < f2 {
            hi = x2;
            (x2, f2) = (x1, f1);
            x1 = hi - g * (hi - lo);
            f1 = f(x1);
        } else {
            lo = x1;
            (x1, f1) = (x2, f2);
            x2 = lo + g * (hi - lo);
            f2 = f(x2);
        }
    }
    best_t.min(f1).min(f2)
}

/// The home pose (z, ψx, ψy) (m, rad, rad) of a model as the workspace layer resolves it: the
/// model's `home` key, or the computed one.
pub fn home_pose(
    model: &Model,
    mode: WorkingMode,
    th: &Thresholds,
) -> Result<[f64; 3], WorkspaceError> {
    Ok(crate::workspace::Evaluator::new(model, mode, *th)?.home())
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    /// A model of random geometry (radii 0.3–0.8 and 0.2–0.7 m, links 0.4–1.0 and
    /// 0.5–1.1 m) with the bodies of `base`.
    fn random_model(rng: &mut rand_chacha::ChaCha8Rng, base: &Model) -> Model {
        let g = crate::model::Geometry {
            base_radius: rng.random_range(0.3..0.8),
            platform_radius: rng.random_range(0.2..0.7),
            lower_link_length: rng.random_range(0.4..1.0),
            upper_link_length: rng.random_range(0.5..1.1),
        };
        Model::new(
            9.81,
            g,
            *base.lower_link(),
            *base.upper_link(),
            *base.platform(),
            None,
            None,
        )
        .unwrap()
    }

    /// Case `case` of the random pose tests: the default model every fourth case, else a
    /// random geometry; a random working mode, height z (m) and (ψx, ψy) (rad).
    fn random_pose_case(
        rng: &mut rand_chacha::ChaCha8Rng,
        base: &Model,
        case: usize,
    ) -> (Model, WorkingMode, f64, f64, f64) {
        let model = if case % 4 == 0 {
            base.clone()
        } else {
            random_model(rng, base)
        };
        let mode = WorkingMode::from_index(rng.random_range(0..8));
        let z = rng.random_range(0.2..1.6);
        let (px, py) = (rng.random_range(-0.8..0.8), rng.random_range(-0.8..0.8));
        (model, mode, z, px, py)
    }

    /// The fast measures against `solve_leg` + `singularity_measures`, over random poses,
    /// modes and geometries.
    #[test]
    fn fast_measures_match_the_reference() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(10);
        let base = Model::default();
        let mut compared = 0;
        for case in 0..20_000 {
            let (model, mode, z, px, py) = random_pose_case(&mut rng, &base, case);
            let slow = pose_measures(&model, z, px, py, mode);
            let fast = pose_measures_fast(&model, z, px, py, mode);
            match (slow, fast) {
                (None, None) => {}
                (Some((s0, p0)), Some((s1, p1))) => {
                    compared += 1;
                    assert!((s0 - s1).abs() <= 1e-13, "serial {s0} vs {s1}");
                    // Near a parallel singularity the measure is relative to 1/cond.
                    assert!(
                        (p0 - p1).abs() <= 1e-11 * (1.0 + 1.0 / p0.max(1e-3)),
                        "parallel {p0} vs {p1}"
                    );
                }
                other => panic!(
                    "reachability differs: {other:?} at z = {z}, psi = ({px}, {py}), mode {mode}"
                ),
            }
        }
        assert!(compared > 5_000, "{compared}");
    }

    /// The pose of precomputed trigonometry is `Pose::new`'s bit for bit (and missing exactly
    /// where `Pose::new` refuses it), and the floored measures at it bound the exact ones: the
    /// serial measure equal, the parallel one equal or in [floor, p] (and ≥ 1e-3), both cases
    /// met, over random poses (near the tilt bound cos ψx + cos ψy = 1e-9 too), modes,
    /// geometries and floors.
    #[test]
    fn trig_poses_and_their_floored_measures() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(14);
        let base = Model::default();
        let (mut exact, mut floored, mut refused) = (0, 0, 0);
        for case in 0..20_000 {
            let (model, mode, z, mut px, mut py) = random_pose_case(&mut rng, &base, case);
            match case % 50 {
                0 => px = f64::NAN,
                1 => py = f64::INFINITY,
                2 | 3 => {
                    // cos ψx + cos ψy within round-off of 1e-9.
                    px = std::f64::consts::PI - rng.random_range(0.0..1e-4);
                    py = (-px.cos() + 1e-9 * rng.random_range(0.0..2.0)).acos();
                }
                _ => {}
            }
            let trig = PoseTrig::new(z, px, py);
            let pose = Pose::new(&model, z, px, py);
            match (&trig, &pose) {
                (Some(trig), Ok(pose)) => assert_eq!(&trig.pose(&model), pose),
                (None, Err(_)) => refused += 1,
                other => panic!("{other:?} at {z} {px} {py}"),
            }
            let Some(trig) = trig else { continue };
            let floor = rng.random_range(0.0..0.4);
            let want = pose_measures_fast(&model, z, px, py, mode);
            let got = pose_measures_floor_at(&model, &trig, mode, floor);
            match (want, got) {
                (None, None) => {}
                (Some((s0, p0)), Some((s1, p1))) => {
                    assert_eq!(s0.to_bits(), s1.to_bits());
                    if p0.to_bits() == p1.to_bits() {
                        exact += 1;
                    } else {
                        floored += 1;
                        assert!(p1 >= floor && p1 >= 1e-3 && p1 <= p0, "{p1} {p0} {floor}");
                    }
                }
                other => panic!("{other:?}"),
            }
        }
        assert!(
            exact > 1_000 && floored > 1_000 && refused > 500,
            "{exact} {floored} {refused}"
        );
    }

    /// The bounded usable test against the measures, on random poses and thresholds.
    #[test]
    fn usable_test_matches_the_measures() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
        let model = Model::default();
        for _ in 0..20_000 {
            let mode = WorkingMode::from_index(rng.random_range(0..8));
            let (z, px, py) = (
                rng.random_range(0.3..1.5),
                rng.random_range(-0.9..0.9),
                rng.random_range(-0.9..0.9),
            );
            let th = Thresholds {
                min_serial: rng.random_range(0.0..0.5),
                min_parallel: rng.random_range(0.0..0.5),
            };
            let want = pose_measures_fast(&model, z, px, py, mode)
                .is_some_and(|(s, p)| s >= th.min_serial && p >= th.min_parallel);
            assert_eq!(pose_usable(&model, z, px, py, mode, &th), want);
        }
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
                worst = worst.min(ray_capacity_below(
                    &model,
                    z,
                    a,
                    WorkingMode::OOO,
                    &th,
                    worst,
                ));
            }
            assert_eq!(full, worst);
        }
    }

    /// The tilt capacity with the rays sharing their certified cells equals the one with
    /// every ray on its own, bit for bit, over seeded random geometries, modes, heights and
    /// thresholds (infeasible designs included).
    #[test]
    fn shared_cells_give_the_same_tilt_capacity() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(13);
        let base = Model::default();
        let mut positive = 0;
        for case in 0..24 {
            let model = if case == 0 {
                base.clone()
            } else {
                random_model(&mut rng, &base)
            };
            let mode = WorkingMode::from_index(rng.random_range(0..8));
            let z = rng.random_range(0.5..1.3) * (model.l1() + model.l2()) * 0.6;
            let th = Thresholds {
                min_serial: rng.random_range(0.05..0.4),
                min_parallel: rng.random_range(0.01..0.2),
            };
            let shared = tilt_capacity_scan(&model, z, mode, &th, true);
            let alone = tilt_capacity_scan(&model, z, mode, &th, false);
            assert_eq!(
                shared.to_bits(),
                alone.to_bits(),
                "case {case}: {shared} {alone}"
            );
            positive += usize::from(shared > 0.05);
        }
        assert!(positive >= 6, "{positive}");
    }

    /// The fast tilt capacity equals the workspace layer's, bit for bit, on several geometries.
    #[test]
    fn tilt_capacity_equals_the_workspace_layer() {
        let base = Model::default();
        let th = Thresholds::default();
        for (b, p) in [(0.544, 0.544), (0.62, 0.38), (0.45, 0.5)] {
            let g = crate::model::Geometry {
                base_radius: b,
                platform_radius: p,
                ..*base.geometry()
            };
            let model = Model::new(
                9.81,
                g,
                *base.lower_link(),
                *base.upper_link(),
                *base.platform(),
                None,
                None,
            )
            .unwrap();
            let ev = crate::workspace::Evaluator::new(&model, WorkingMode::OOO, th).unwrap();
            for z in [0.8, 1.0] {
                let fast = tilt_capacity(&model, z, WorkingMode::OOO, &th).unwrap();
                let slow = crate::workspace::tilt_capacity(&ev, z, AZIMUTHS)
                    .unwrap()
                    .capacity;
                assert_eq!(fast, slow, "b = {b}, p = {p}, z = {z}");
            }
        }
    }

    /// The tilt capacity against a brute-force dense scan of (tilt, azimuth): every scanned
    /// orientation below the capacity is usable, and some orientation just above it is not.
    #[test]
    fn tilt_capacity_against_a_dense_scan() {
        let model = Model::default();
        let th = Thresholds::default();
        for z in [0.85, 1.0] {
            let cap = tilt_capacity(&model, z, WorkingMode::OOO, &th).unwrap();
            assert!(cap > 0.1 && cap < RAY_END, "{cap}");
            let mut broken_above = false;
            for j in 0..1440 {
                let a = j as f64 * std::f64::consts::TAU / 1440.0;
                for k in 0..=200 {
                    let t = cap * k as f64 / 200.0;
                    let (px, py) = psi_of_tilt(t, a);
                    assert!(
                        pose_usable(&model, z, px, py, WorkingMode::OOO, &th),
                        "z {z}: unusable at t = {t} < {cap}, a = {a}"
                    );
                }
                let (px, py) = psi_of_tilt(cap + 2e-3, a);
                broken_above |= !pose_usable(&model, z, px, py, WorkingMode::OOO, &th);
            }
            assert!(broken_above, "z {z}: nothing breaks just above {cap}");
        }
    }
}
