//! The fast usable-pose kernel: a trigonometry-free form of the serial and parallel measures
//! of a pose, and a usable test that decides only where it is clear of the thresholds.
//!
//! [`pose_kernel`] solves each leg by the circle intersection in its plane (cos θ and sin θ
//! from the vector form of `solve_leg`, no atan2), takes the upper-link direction
//! e(φ) = (S − E)/l2 and builds the rows of A as e(φ_i)ᵀ J_S_i exactly as
//! `LegConstraints::new` does; its serial measure is the elbow sine √disc/(2 l1 l2). Both agree
//! with the reference route (`solve_leg` + `SingularityMeasures`) to round-off (tested).
//!
//! [`usable_decision`] turns them into a decision that is the reference decision whenever it
//! is not [`Decision::Undecided`]: every comparison is made with a margin (`MARGIN`) far above
//! the kernel's round-off, and the parallel test first tries the certified lower bound
//! σ3/σ1 = |det Â|/(σ1²σ2) ≥ |det Â|/σ1³ ≥ |det Â|/‖Â‖_F³ before the closed-form singular
//! values. The caller falls back to the reference route on [`Decision::Undecided`].
//!
//! The kernel covers the thresholds only; joint limits need the joint angles and are decided
//! by the reference route.

use nalgebra::{Matrix3, Vector3};

use super::measures::Thresholds;
use crate::kinematics::inverse::{LegMode, WorkingMode};
use crate::kinematics::singularity::inverse_condition;
use crate::kinematics::velocity::{point_jacobian, PlatformFrame};
use crate::model::{Model, LEG_DIRECTIONS};
use crate::pose::Pose;

/// Margin of every fast comparison (dimensionless for the measures, m for the reach): far
/// above the kernel's round-off (≈ 1e-15) and far below anything a bisection to 1e-7 sees.
pub(crate) const MARGIN: f64 = 1e-9;

/// The answer of the fast usable test.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Decision {
    /// Usable (the reference test says so too).
    Usable,
    /// Not usable (the reference test says so too).
    Unusable,
    /// Within `MARGIN` of a threshold or of a leg's reach: ask the reference test.
    Undecided,
}

/// What the kernel computes at a pose.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Kernel {
    /// A leg cannot reach (by more than `MARGIN` beyond round-off).
    Unreachable,
    /// A leg is within `MARGIN` of its reach boundary.
    NearReach,
    /// Every leg reaches: the serial measure min |sin(φ_i − θ_i)| and Â = A·diag(1, 1/p, 1/p).
    Measures {
        /// min_i |sin(φ_i − θ_i)|.
        serial: f64,
        /// Â = A·diag(1, 1/p, 1/p) (rows: legs; columns: m/s per m/s, per rim speed).
        a_hat: Matrix3<f64>,
    },
}

/// The kernel at pose (O7z, ψx, ψy) (m, rad, rad) in `mode`; `None` when the pose does not
/// exist. No allocation, no trigonometry beyond the platform rotation's.
#[inline]
#[must_use]
pub fn pose_kernel(
    model: &Model,
    z: f64,
    psi_x: f64,
    psi_y: f64,
    mode: WorkingMode,
) -> Option<Kernel> {
    let pose = Pose::new(model, z, psi_x, psi_y).ok()?;
    let frame = PlatformFrame::new(model, &pose);
    Some(kernel_of(model, &pose.o7, &frame, mode))
}

/// The kernel at height z (m) and the orientation of tilt t and azimuth a given by
/// (sin t, cos t) and (sin a, cos a), built without any trigonometry: the zero-torsion
/// rotation R = cos t·I + sin t·[k]× + (1 − cos t)·k kᵀ about the horizontal axis
/// k = (−sin a, cos a, 0) (R e_z = w and R12 = R21, the rotation of
/// [`Pose::new`](crate::Pose::new) at [`psi_of_tilt`](crate::orientation::psi_of_tilt)(t, a),
/// equal to round-off, tested), and cos ψy = √(w_y² + w_z²), sin ψy = w_x,
/// cos ψx = w_z / cos ψy, sin ψx = −w_y / cos ψy for the Jacobians. `None` where
/// [`Pose::new`](crate::Pose::new) could refuse the pose (cos ψx + cos ψy within `MARGIN` of
/// its bound 1e-9), or at a tilt of 90° or more.
#[inline]
#[must_use]
pub fn tilt_kernel(
    model: &Model,
    z: f64,
    (st, ct): (f64, f64),
    (sa, ca): (f64, f64),
    mode: WorkingMode,
) -> Option<Kernel> {
    let w = Vector3::new(st * ca, st * sa, ct);
    let cos_y = (w.y * w.y + w.z * w.z).sqrt();
    if cos_y.is_nan() || cos_y <= 1e-6 || !z.is_finite() {
        return None;
    }
    let (sin_x, cos_x, sin_y) = (-w.y / cos_y, w.z / cos_y, w.x);
    if cos_x + cos_y <= 1e-9 + MARGIN {
        return None;
    }
    let (kx, ky) = (-sa, ca);
    let vc = 1.0 - ct;
    #[rustfmt::skip]
    let r = Matrix3::new(
        ct + vc * kx * kx, vc * kx * ky, st * ky,
        vc * kx * ky, ct + vc * ky * ky, -st * kx,
        -st * ky, st * kx, ct,
    );
    let p = model.p();
    let u = r.column(0).into_owned();
    let v = r.column(1).into_owned();
    let k = 1.0 + cos_x * cos_y;
    let dirs = &LEG_DIRECTIONS;
    let frame = PlatformFrame {
        sin_x,
        cos_x,
        sin_y,
        cos_y,
        k,
        dpsi_z: [-sin_y / k, -sin_x / k],
        u,
        v,
        w,
        spheres: std::array::from_fn(|i| u * (p * dirs[i].0) + v * (p * dirs[i].1)),
    };
    let o7 = Vector3::new(0.5 * p * (r[(0, 0)] - r[(1, 1)]), -(p * r[(1, 0)]), z);
    Some(kernel_of(model, &o7, &frame, mode))
}

/// The kernel of a platform placement (O7 and its frame).
#[inline(always)]
fn kernel_of(model: &Model, o7: &Vector3<f64>, frame: &PlatformFrame, mode: WorkingMode) -> Kernel {
    let (j_omega, _, j_o7) = frame.jacobians(model.p());
    let (b, l1, l2) = (model.b(), model.l1(), model.l2());
    let (min_reach, max_reach) = ((l1 - l2).abs(), l1 + l2);
    let mut a = Matrix3::zeros();
    let mut serial = f64::INFINITY;
    let mut near = false;
    for (i, &(c, sn)) in LEG_DIRECTIONS.iter().enumerate() {
        let s = o7 + frame.spheres[i];
        let rho = c * s.x + sn * s.y - b;
        let zz = s.z;
        let d2 = rho * rho + zz * zz;
        let d = d2.sqrt();
        if d > max_reach + MARGIN || d < min_reach - MARGIN {
            return Kernel::Unreachable;
        }
        if d > max_reach - MARGIN || d < min_reach + MARGIN || d <= MARGIN {
            near = true;
            continue;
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
    if near {
        return Kernel::NearReach;
    }
    let p = model.p();
    let scale = Matrix3::from_diagonal(&Vector3::new(1.0, 1.0 / p, 1.0 / p));
    Kernel::Measures {
        serial,
        a_hat: a * scale,
    }
}

/// The fast usable test of pose (O7z, ψx, ψy) in `mode` against the thresholds, joint limits
/// left out (module documentation). No allocation.
#[inline]
#[must_use]
pub fn usable_decision(
    model: &Model,
    z: f64,
    psi_x: f64,
    psi_y: f64,
    mode: WorkingMode,
    th: &Thresholds,
) -> Decision {
    match pose_kernel(model, z, psi_x, psi_y, mode) {
        None => Decision::Unusable,
        Some(k) => decide(&k, th),
    }
}

/// The fast usable test at tilt t and azimuth a (see [`tilt_kernel`]; (sin t, cos t),
/// (sin a, cos a)), joint limits left out. No allocation.
#[inline]
#[must_use]
pub fn tilt_usable_decision(
    model: &Model,
    z: f64,
    tilt: (f64, f64),
    azimuth: (f64, f64),
    mode: WorkingMode,
    th: &Thresholds,
) -> Decision {
    match tilt_kernel(model, z, tilt, azimuth, mode) {
        None => Decision::Undecided,
        Some(k) => decide(&k, th),
    }
}

/// The decision of a kernel's measures against the thresholds (module documentation).
#[inline]
#[must_use]
pub fn decide(kernel: &Kernel, th: &Thresholds) -> Decision {
    let (serial, a) = match kernel {
        Kernel::Unreachable => return Decision::Unusable,
        Kernel::NearReach => return Decision::Undecided,
        Kernel::Measures { serial, a_hat } => (*serial, a_hat),
    };
    if serial < th.min_serial - MARGIN {
        return Decision::Unusable;
    }
    if serial < th.min_serial + MARGIN {
        return Decision::Undecided;
    }
    let f2 = a.norm_squared();
    let bound = a.determinant().abs() / (f2 * f2.sqrt());
    if bound.is_finite() && bound >= th.min_parallel + MARGIN {
        return Decision::Usable;
    }
    let parallel = inverse_condition(a);
    if parallel >= th.min_parallel + MARGIN {
        Decision::Usable
    } else if parallel < th.min_parallel - MARGIN {
        Decision::Unusable
    } else {
        Decision::Undecided
    }
}
