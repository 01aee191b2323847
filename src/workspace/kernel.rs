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
use crate::kinematics::inverse::{LegPlane, Reach, WorkingMode};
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
    tilt_kernel_with_reach(model, z, (st, ct), (sa, ca), mode).map(|k| k.0)
}

/// [`tilt_kernel`], the legs' distances d_i (m) and the lengths of the ψ columns of their
/// sphere-centre Jacobians (m/rad) (for [`RayCertificate`]).
#[inline(always)]
fn tilt_kernel_with_reach(
    model: &Model,
    z: f64,
    (st, ct): (f64, f64),
    (sa, ca): (f64, f64),
    mode: WorkingMode,
) -> Option<(Kernel, [f64; 3], ColumnNorms)> {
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
    Some(kernel_with_reach(model, &o7, &frame, mode))
}

/// The kernel of a platform placement (O7 and its frame).
#[inline(always)]
fn kernel_of(model: &Model, o7: &Vector3<f64>, frame: &PlatformFrame, mode: WorkingMode) -> Kernel {
    kernel_with_reach(model, o7, frame, mode).0
}

/// |∂S_i/∂ψx| and |∂S_i/∂ψy| of each leg i (m/rad): the lengths of columns 1 and 2 of the
/// sphere-centre Jacobian J_S_i (whose rows of A are e(φ_i)ᵀ J_S_i).
pub(crate) type ColumnNorms = [[f64; 2]; 3];

/// [`kernel_of`], the legs' distances d_i = |S_i − B_i| in their planes (m) and the
/// [`ColumnNorms`] of the legs that reach (0 for the others).
#[inline(always)]
fn kernel_with_reach(
    model: &Model,
    o7: &Vector3<f64>,
    frame: &PlatformFrame,
    mode: WorkingMode,
) -> (Kernel, [f64; 3], ColumnNorms) {
    let mut dist = [0.0; 3];
    let mut cols = [[0.0; 2]; 3];
    let (j_omega, _, j_o7) = frame.jacobians(model.p());
    let (b, l1, l2) = (model.b(), model.l1(), model.l2());
    let mut a = Matrix3::zeros();
    let mut serial = f64::INFINITY;
    let mut near = false;
    for (i, &(c, sn)) in LEG_DIRECTIONS.iter().enumerate() {
        let s = o7 + frame.spheres[i];
        let leg = LegPlane::new(l1, l2, c * s.x + sn * s.y - b, s.z);
        match leg.reach(MARGIN) {
            Reach::Outside => return (Kernel::Unreachable, dist, cols),
            Reach::Edge => {
                near = true;
                continue;
            }
            Reach::Inside => {}
        }
        dist[i] = leg.d;
        serial = serial.min(leg.elbow_sine);
        let j_s = point_jacobian(&j_o7, &j_omega, &frame.spheres[i]);
        cols[i] = [j_s.column(1).norm(), j_s.column(2).norm()];
        a.set_row(i, &leg.a_row(mode.0[i], (c, sn), &j_s));
    }
    if near {
        return (Kernel::NearReach, dist, cols);
    }
    (
        Kernel::Measures {
            serial,
            a_hat: scaled_columns(a, model.p()),
        },
        dist,
        cols,
    )
}

/// Â = A·diag(1, 1/p, 1/p) for a finite A: the entries of the product, each scaled once.
#[inline(always)]
pub(crate) fn scaled_columns(mut a: Matrix3<f64>, p: f64) -> Matrix3<f64> {
    let inv_p = 1.0 / p;
    for j in 1..3 {
        for i in 0..3 {
            a[(i, j)] *= inv_p;
        }
    }
    a
}

/// (sin t, cos t), the bits of `t.sin_cos()`, looked up for the steps k·`RAY_STEP` of a ray
/// (and its end, [`super::capacity::RAY_END`]) and computed elsewhere.
#[inline]
#[must_use]
pub fn tilt_sin_cos(t: f64) -> (f64, f64) {
    use super::capacity::{ray_step, RAY_STEP};
    use std::sync::LazyLock;
    // (t, sin t, cos t) of every step (k beyond the last one gives the end), computed once,
    // in static memory.
    static STEPS: LazyLock<[(f64, f64, f64); 512]> = LazyLock::new(|| {
        std::array::from_fn(|k| {
            let t = ray_step(k);
            let (s, c) = t.sin_cos();
            (t, s, c)
        })
    });
    // The nearest step (a negative or NaN t gives 0, which is not it).
    let k = (t * (1.0 / RAY_STEP) + 0.5) as usize;
    if let Some(&(tk, s, c)) = STEPS.get(k) {
        if tk.to_bits() == t.to_bits() {
            return (s, c);
        }
    }
    t.sin_cos()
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

/// The decision of a kernel's measures against the thresholds (module documentation). Where
/// the serial measure clears its threshold, the parallel test first tries the bound without
/// any eigenvalue σ3/σ1 = |det Â|/(σ1²σ2) ≥ |det Â|/‖Â‖_F³ (its round-off ≈ 1e-15, far below
/// `MARGIN`), then those of [`singular_value_bounds`] and the closed form.
#[inline]
#[must_use]
pub fn decide(kernel: &Kernel, th: &Thresholds) -> Decision {
    if let Kernel::Measures { serial, a_hat } = kernel {
        if *serial >= th.min_serial + MARGIN {
            let f2 = a_hat.norm_squared();
            let lower = a_hat.determinant().abs() / (f2 * f2.sqrt());
            // NaN compares false.
            if lower >= (th.min_parallel + MARGIN) * (1.0 + 1e-12) {
                return Decision::Usable;
            }
        }
    }
    decide_with_bounds(kernel, th).0
}

/// [`decide`], with the bounds (s1, s3) of [`singular_value_bounds`] on Â when it computed
/// them. The parallel test first tries s3/s1 ≤ σ3/σ1 (to round-off ≈ 1e-15, far below
/// `MARGIN`), then the closed-form measure.
#[inline(always)]
fn decide_with_bounds(kernel: &Kernel, th: &Thresholds) -> (Decision, Option<(f64, f64)>) {
    let (serial, a) = match kernel {
        Kernel::Unreachable => return (Decision::Unusable, None),
        Kernel::NearReach => return (Decision::Undecided, None),
        Kernel::Measures { serial, a_hat } => (*serial, a_hat),
    };
    if serial < th.min_serial - MARGIN {
        return (Decision::Unusable, None);
    }
    if serial < th.min_serial + MARGIN {
        return (Decision::Undecided, None);
    }
    let (s1, s3) = singular_value_bounds(a);
    if s1 > 0.0 && s3 >= (th.min_parallel + MARGIN) * s1 {
        return (Decision::Usable, Some((s1, s3)));
    }
    let parallel = inverse_condition(a);
    let decision = if parallel >= th.min_parallel + MARGIN {
        Decision::Usable
    } else if parallel < th.min_parallel - MARGIN {
        Decision::Unusable
    } else {
        Decision::Undecided
    };
    (decision, Some((s1, s3)))
}

/// Margin of the ray certificate's thresholds: twice [`MARGIN`], so that every tilt it
/// certifies passes the fast test ([`decide`]) itself, not only the reference one.
pub const CERT_MARGIN: f64 = 2.0 * MARGIN;

/// A certified bound on how fast the measures can change along a tilt ray of a model without
/// joint limits: from the kernel at tilt t0 of a ray (azimuth a fixed), a length h ≥ 0 such
/// that every tilt in [t0, t0 + h] is usable (in exact arithmetic with [`CERT_MARGIN`] to
/// spare, so the fast and the reference tests both say usable there).
///
/// Along the ray the platform turns about the fixed horizontal axis k = (−sin a, cos a, 0):
/// R(t) = exp(t [k]×), so its angular velocity is k (|k| = 1), and O7(t) =
/// (−½ p (1 − cos t) cos 2a, ½ p (1 − cos t) sin 2a, z) moves at ½ p sin t. For a cell
/// [t0, t1] = [t0, t0 + H] (t1 < 90°) with σ ≥ sin t1 and 0 < γ ≤ cos t1, taken from
/// sin t0 and cos t0 without trigonometry (sin H ≤ H, 1 − H²/2 ≤ cos H ≤ 1 give
/// σ := min(1, sin t0 + H cos t0), γ := cos t0 (1 − H²/2) − H sin t0), every bound below
/// holds for all its tilts (each grows with σ and falls with γ):
///
/// 1. **Reach and serial.** |dS_i/dt| ≤ |dO7/dt| + |k × R s_i⁰| ≤ p (1 + ½ σ) =: v ≤ 1.5 p,
///    so d_i = |S_i − B_i| (a distance in the leg plane) moves at most v. The elbow sine
///    sin β(d) is the sine of the angle opposite d in the triangle (l1, l2, d), β growing from
///    0 to π with d, so sin β ≥ s ⟺ d² ∈ [l1² + l2² − 2 l1 l2 √(1 − s²),
///    l1² + l2² + 2 l1 l2 √(1 − s²)] =: [d_lo², d_hi²], and on an interval of d the smallest
///    sin β is at an end. With s_c := max(min_serial + [`CERT_MARGIN`], 0.01) (d_lo, d_hi
///    shrunk by a relative 1e-9) every leg stays strictly inside its reach with elbow sine
///    ≥ s_c while t − t0 ≤ h_d := min_i dist(d_i(t0), ℝ∖[d_lo, d_hi]) / (1.5 p); on the cell
///    the elbow sine of leg i is at least s_i := max(s_c, min sin β over d_i(t0) ± v (t1 − t0)).
/// 2. **Parallel.** Â(t) = A·diag(1, 1/p, 1/p) with rows e_iᵀ J_S_i. Upper-link direction:
///    e·Ṡ = e·Ė = l1 θ̇ (e·τ) with |e·τ| = elbow sine ≥ s_i, so |Ė| ≤ v/s_i and
///    |ė_i| ≤ E_i := v (1 + 1/s_i)/l2. Platform terms (the frame of [`tilt_kernel`]):
///    w_z = cos ψx cos ψy = cos t, k_ψ = 1 + cos t ≥ 1 + γ, |d k_ψ/dt| ≤ σ; |sin ψy| = |w_x| ≤ σ,
///    cos ψy ≥ w_z ≥ γ, |sin ψx| ≤ min(1, σ/γ); (sin ψy, cos ψy) and (cos ψx, sin ψx) turn at
///    most at 1 and P := 1/γ; |u̇|, |v̇|, |ẇ| ≤ 1. So the coefficients of ψ̇z,
///    c_x = −sin ψy/k_ψ and c_y = −sin ψx/k_ψ, are bounded by |c_x| ≤ σ/(1 + γ),
///    |ċ_x| ≤ 1/(1 + γ) + σ²/(1 + γ)², |c_y| ≤ min(1, σ/γ)/(1 + γ),
///    |ċ_y| ≤ P/(1 + γ) + min(1, σ/γ) σ/(1 + γ)²; the angular-velocity columns
///    ω_x = e_x + w c_x, ω_y = (0, cos ψx, sin ψx) + w c_y have |ω_x| ≤ 1 + |c_x|,
///    |ω̇_x| ≤ |c_x| + |ċ_x|, |ω_y| ≤ 1 + |c_y|, |ω̇_y| ≤ P + |c_y| + |ċ_y|. The ψ columns of
///    J_S_i, (½ p ((ω×u)_x − (ω×v)_y), −p (ω×u)_y, 0) + ω × s_i (|s_i| = p, |ṡ_i| ≤ p), are at
///    most (1 + √2) p |ω| with derivatives at most (1 + √2) p (|ω̇| + |ω|); the ż column is
///    e_z. On the cell a ψ column c_ij = ∂S_i/∂ψ_j is therefore also at most its length at
///    t0 plus H times that derivative bound: |c_ij| / p ≤ C_ij := min((1 + √2) |ω_j|,
///    |c_ij(t0)| / p + H (1 + √2)(|ω̇_j| + |ω_j|)) (the kernel hands the lengths at t0 over).
///    With Â_ij = e_iᵀ c_ij / p, |dÂ_i0/dt| ≤ E_i and |dÂ_ij/dt| ≤ E_i C_ij +
///    (1 + √2)(|ω̇_j| + |ω_j|) (j = 1, 2), and L := ‖those nine bounds‖_F ≥ ‖dÂ/dt‖₂. By
///    Weyl's inequality
///    σ3(t) ≥ σ3(t0) − L h and σ1(t) ≤ σ1(t0) + L h, so the parallel measure σ3/σ1 stays
///    ≥ q := min_parallel + [`CERT_MARGIN`] while h ≤ h_p := (σ3 − q σ1) / (L (1 + q)).
///
/// The certified length is the longer of min(H, h_p(H)) for the cells H = min(h_d, 0.2 rad,
/// 89° − t0) and H' = min(H, 2 min(H, h_p(H))), times (1 − 1e-9); 0 where a bound is not
/// positive. σ1 and σ3 of Â at t0 enter as bounds without trigonometry: with λ1 ≥ λ2 ≥ λ3 the
/// eigenvalues of G = ÂᵀÂ, mean q and ∑(λ_k − q)² = 6 r², λ1 ≤ q + 2r; λ3 is the smallest
/// root of det(λI − G) = λ³ − c2 λ² + c1 λ − c0 (c2 = tr G, c1 = ‖cof Â‖_F², c0 = det² Â),
/// concave and increasing on [0, λ3], so Newton's iterates from 0 (the first is c0/c1) rise
/// towards λ3 from below; the fifth of them, less a relative 1e-12, bounds λ3 from below
/// (round-off ≈ 1e-15 σ1, far below the margin).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RayCertificate {
    p: f64,
    l1: f64,
    l2: f64,
    d_lo: f64,
    d_hi: f64,
    s_c: f64,
    parallel: f64,
    /// 1/(2 l1 l2) (1/m²) and 1/l2 (1/m).
    inv_2l1l2: f64,
    inv_l2: f64,
}

impl RayCertificate {
    /// The certificate of a model's rays against `th`; `None` when no tilt can be certified
    /// (min_serial ≥ 1 − [`CERT_MARGIN`]).
    #[must_use]
    pub fn new(model: &Model, th: &Thresholds) -> Option<RayCertificate> {
        let (l1, l2, p) = (model.l1(), model.l2(), model.p());
        let s_c = (th.min_serial + CERT_MARGIN).max(0.01);
        if !(s_c < 1.0 && th.min_parallel.is_finite()) {
            return None;
        }
        let cb = (1.0 - s_c * s_c).sqrt();
        let (sq, pr) = (l1 * l1 + l2 * l2, 2.0 * l1 * l2 * cb);
        let d_lo = (sq - pr).max(0.0).sqrt() * (1.0 + 1e-9);
        let d_hi = (sq + pr).sqrt() * (1.0 - 1e-9);
        Some(RayCertificate {
            p,
            l1,
            l2,
            d_lo,
            d_hi,
            s_c,
            parallel: th.min_parallel + CERT_MARGIN,
            inv_2l1l2: 1.0 / (2.0 * l1 * l2),
            inv_l2: 1.0 / l2,
        })
    }

    /// (2 l1 l2 sin β)² of a leg at distance d (m), the IK discriminant, clamped at 0 (NaN
    /// too): the elbow sine is its square root over 2 l1 l2.
    #[inline]
    fn disc(&self, d: f64) -> f64 {
        let (l1, l2) = (self.l1, self.l2);
        ((l1 + l2 - d) * (l2 - l1 + d) * (l1 - l2 + d) * (l1 + l2 + d)).max(0.0)
    }

    /// min(H, h_p(H)) of the cell [t0, t0 + H], (sin t0, cos t0) = `(st, ct)` (type
    /// documentation).
    fn cell(
        &self,
        (st, ct): (f64, f64),
        big_h: f64,
        d: &[f64; 3],
        cols: &ColumnNorms,
        (s1, s3): (f64, f64),
    ) -> f64 {
        // σ ≥ sin(t0 + H) and γ ≤ cos(t0 + H), with a relative 1e-12 for round-off.
        let sg = ((st + big_h * ct) * (1.0 + 1e-12)).min(1.0);
        let gm = (ct * (1.0 - 0.5 * big_h * big_h) - big_h * st) * (1.0 - 1e-12) - 1e-300;
        if gm.is_nan() || gm <= 0.0 {
            return 0.0;
        }
        let v = self.p * (1.0 + 0.5 * sg);
        // 1/k_min and P = 1/γ; the products below round like the quotients (≈ 1e-16).
        let inv_k = 1.0 / (1.0 + gm);
        let big_p = 1.0 / gm;
        let sx = (sg * big_p).min(1.0);
        let cx = sg * inv_k;
        let cx_dot = inv_k + cx * cx;
        let cy = sx * inv_k;
        let cy_dot = big_p * inv_k + cy * cx;
        let (om_x, om_x_dot) = (1.0 + cx, cx + cx_dot);
        let (om_y, om_y_dot) = (1.0 + cy, big_p + cy + cy_dot);
        const K: f64 = 2.414_213_562_373_095 * (1.0 + 1e-12);
        let vh = v * big_h;
        // The ψ columns of J_S over p: at most K |ω_j| anywhere, and within H K (|ω̇_j| + |ω_j|)
        // of their lengths at t0 on the cell.
        let (dc_x, dc_y) = (K * (om_x_dot + om_x), K * (om_y_dot + om_y));
        let inv_p = 1.0 / self.p * (1.0 + 1e-12);
        let mut l2sum = 0.0;
        for (&di, &[n_x, n_y]) in d.iter().zip(cols) {
            // The smaller elbow sine of the interval's ends (the square root is monotone).
            let disc = self.disc(di - vh).min(self.disc(di + vh));
            let s = (disc.sqrt() * self.inv_2l1l2 * (1.0 - 1e-12)).max(self.s_c);
            let e = v * (1.0 + 1.0 / s) * self.inv_l2;
            let c_x = (K * om_x).min((n_x * inv_p + big_h * dc_x) * (1.0 + 1e-12));
            let c_y = (K * om_y).min((n_y * inv_p + big_h * dc_y) * (1.0 + 1e-12));
            let b1 = e * c_x + dc_x;
            let b2 = e * c_y + dc_y;
            l2sum += e * e + b1 * b1 + b2 * b2;
        }
        let lip = l2sum.sqrt() * (1.0 + 1e-12);
        let h_p = (s3 - self.parallel * s1) / (lip * (1.0 + self.parallel));
        big_h.min(h_p)
    }

    /// The certified length h (rad) of the cell [t0, t0 + h] from the legs' distances `d` (m)
    /// and Â of the kernel at tilt t0 (rad), (sin t0, cos t0) = `sc` (type documentation),
    /// the ψ columns of J_S bounded by (1 + √2) |ω_j| alone (their lengths at t0 unknown).
    #[must_use]
    pub fn length(&self, t0: f64, sc: (f64, f64), d: &[f64; 3], a_hat: &Matrix3<f64>) -> f64 {
        let unknown = [[f64::INFINITY; 2]; 3];
        self.length_with_bounds(t0, sc, d, &unknown, singular_value_bounds(a_hat))
    }

    /// [`RayCertificate::length`] with the bounds (s1, s3) of [`singular_value_bounds`] on Â
    /// and the [`ColumnNorms`] at t0 (∞ where unknown).
    #[inline]
    fn length_with_bounds(
        &self,
        t0: f64,
        sc: (f64, f64),
        d: &[f64; 3],
        cols: &ColumnNorms,
        bounds: (f64, f64),
    ) -> f64 {
        let room = d
            .iter()
            .map(|&di| (di - self.d_lo).min(self.d_hi - di))
            .fold(f64::INFINITY, f64::min);
        if room.is_nan() || room <= 0.0 {
            return 0.0;
        }
        let h_d = room / (1.5 * self.p);
        let big_h = h_d.min(0.2).min(super::capacity::RAY_END - t0);
        if big_h.is_nan() || big_h <= 0.0 {
            return 0.0;
        }
        let first = self.cell(sc, big_h, d, cols, bounds);
        let mut h = first;
        if first < big_h && first > 0.0 {
            h = h.max(self.cell(sc, big_h.min(2.0 * first), d, cols, bounds));
        }
        let h = h * (1.0 - 1e-9);
        if h > 0.0 {
            h
        } else {
            0.0
        }
    }
}

/// (s1, s3) with s1 ≥ σ1 and s3 ≤ σ3 (up to round-off ≈ 1e-15 σ1), bounds of the
/// largest and smallest singular values of a 3×3 matrix without trigonometry (the bounds of
/// [`RayCertificate`]'s documentation); (0, 0) where they are not finite or the matrix is
/// zero.
#[inline]
#[must_use]
pub fn singular_value_bounds(m: &Matrix3<f64>) -> (f64, f64) {
    let g = gram(m);
    let q = g.trace() / 3.0;
    let off = g[(0, 1)].powi(2) + g[(0, 2)].powi(2) + g[(1, 2)].powi(2);
    let dev =
        (g[(0, 0)] - q).powi(2) + (g[(1, 1)] - q).powi(2) + (g[(2, 2)] - q).powi(2) + 2.0 * off;
    let lam1 = (q + 2.0 * (dev / 6.0).sqrt()) * (1.0 + 1e-12);
    // Cofactors of m: the rows of its adjugate's transpose are cross products of its rows.
    let (r0, r1, r2) = (m.row(0), m.row(1), m.row(2));
    let (x0, x1, x2) = (r1.cross(&r2), r2.cross(&r0), r0.cross(&r1));
    let det = r0.dot(&x0);
    let c0 = det * det;
    let c1 = x0.norm_squared() + x1.norm_squared() + x2.norm_squared();
    let c2 = 3.0 * q;
    if !(lam1.is_finite() && c1.is_finite() && c0.is_finite()) || q <= 0.0 {
        return (0.0, 0.0);
    }
    if c1 <= 0.0 {
        return (lam1.sqrt(), 0.0);
    }
    let mut lam3 = c0 / c1;
    for _ in 0..4 {
        let p = ((lam3 - c2) * lam3 + c1) * lam3 - c0;
        let dp = (3.0 * lam3 - 2.0 * c2) * lam3 + c1;
        if !(dp > 0.0 && p < 0.0) {
            break;
        }
        lam3 -= p / dp;
    }
    (lam1.sqrt(), (lam3 * (1.0 - 1e-12)).max(0.0).sqrt())
}

/// G = MᵀM of a 3×3 matrix, each entry summed over the rows in order (symmetric).
#[inline(always)]
fn gram(m: &Matrix3<f64>) -> Matrix3<f64> {
    let e =
        |i: usize, j: usize| m[(0, i)] * m[(0, j)] + m[(1, i)] * m[(1, j)] + m[(2, i)] * m[(2, j)];
    let (g01, g02, g12) = (e(0, 1), e(0, 2), e(1, 2));
    #[rustfmt::skip]
    let g = Matrix3::new(
        e(0, 0), g01, g02,
        g01, e(1, 1), g12,
        g02, g12, e(2, 2),
    );
    g
}

/// (σ1, σ3), the largest and smallest singular values of a 3×3 matrix, by the closed form of
/// [`inverse_condition`] (σ3 = |det| / √(λ1 λ2)); (0, 0) where it has none.
#[inline]
#[must_use]
pub fn extreme_singular_values(m: &Matrix3<f64>) -> (f64, f64) {
    let g = m.transpose() * m;
    let q = g.trace() / 3.0;
    let off = g[(0, 1)].powi(2) + g[(0, 2)].powi(2) + g[(1, 2)].powi(2);
    let dev =
        (g[(0, 0)] - q).powi(2) + (g[(1, 1)] - q).powi(2) + (g[(2, 2)] - q).powi(2) + 2.0 * off;
    let pp = (dev / 6.0).sqrt();
    if !(q.is_finite() && pp.is_finite()) || q <= 0.0 {
        return (0.0, 0.0);
    }
    if pp <= 1e-15 * q {
        let s = q.sqrt();
        return (s, s);
    }
    let b = (g - Matrix3::identity() * q) / pp;
    let r = (b.determinant() / 2.0).clamp(-1.0, 1.0);
    let angle = r.acos() / 3.0;
    let l1 = q + 2.0 * pp * angle.cos();
    let l3 = q + 2.0 * pp * (angle + 2.0 * std::f64::consts::PI / 3.0).cos();
    let l2 = 3.0 * q - l1 - l3;
    let s12 = (l1 * l2.max(0.0)).sqrt();
    if s12 <= 0.0 {
        return (l1.max(0.0).sqrt(), 0.0);
    }
    (l1.sqrt(), m.determinant().abs() / s12)
}

/// The fast usable test at tilt t (rad) and azimuth a ((sin a, cos a)) with, when usable and
/// the kernel decided, the length of the cell [t, t + h] that `cert` certifies usable
/// ([`RayCertificate::length`]; 0 when undecided or unusable).
#[inline]
#[must_use]
pub fn tilt_usable_certified(
    model: &Model,
    z: f64,
    t: f64,
    azimuth: (f64, f64),
    mode: WorkingMode,
    th: &Thresholds,
    cert: &RayCertificate,
) -> (Decision, f64) {
    let sc = tilt_sin_cos(t);
    match tilt_kernel_with_reach(model, z, sc, azimuth, mode) {
        None => (Decision::Undecided, 0.0),
        Some((k, d, cols)) => match decide_with_bounds(&k, th) {
            (Decision::Usable, Some(bounds)) => (
                Decision::Usable,
                cert.length_with_bounds(t, sc, &d, &cols, bounds),
            ),
            (dec, _) => (dec, 0.0),
        },
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    /// The looked-up sine and cosine are `sin_cos`'s bits at every step, at the ray's end, next
    /// to the steps and at random, negative and non-finite tilts.
    #[test]
    fn step_sin_cos_is_sin_cos() {
        use super::super::capacity::{ray_step, ray_steps, RAY_END, RAY_STEP};
        let bits = |(s, c): (f64, f64)| (s.to_bits(), c.to_bits());
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0x5c05);
        let mut ts: Vec<f64> = (0..=ray_steps() + 2).map(ray_step).collect();
        ts.extend((0..ray_steps()).flat_map(|k| {
            let t = k as f64 * RAY_STEP;
            [t.next_up(), t.next_down(), t + 0.5 * RAY_STEP]
        }));
        ts.extend((0..2000).map(|_| rng.random_range(-0.5..2.0)));
        ts.extend([RAY_END, -0.0, -RAY_STEP, 1e300, f64::INFINITY]);
        for t in ts {
            assert_eq!(bits(tilt_sin_cos(t)), bits(t.sin_cos()), "t = {t}");
        }
        assert!(tilt_sin_cos(f64::NAN).0.is_nan());
    }

    /// The cells certified with the lengths of the ψ columns at t0 ([`tilt_usable_certified`])
    /// against those with the worst-case column bound alone ([`RayCertificate::length`]), over
    /// seeded random geometries of the example design's space, working modes, heights, rays
    /// and thresholds: sampled densely, every tilt of a cell passes the reference test, and the
    /// cells are longer on the whole (so the lengths at t0 are what decides them).
    #[test]
    fn column_lengths_give_longer_sound_cells() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0xc01e);
        let base = Model::default();
        let (mut cells, mut longer, mut sum_new, mut sum_old) = (0, 0, 0.0, 0.0);
        for _ in 0..160 {
            let g = crate::model::Geometry {
                base_radius: rng.random_range(0.35..0.70),
                platform_radius: rng.random_range(0.25..0.60),
                lower_link_length: rng.random_range(0.45..0.90),
                upper_link_length: rng.random_range(0.55..1.00),
            };
            let Ok(model) = Model::new(
                9.81,
                g,
                *base.lower_link(),
                *base.upper_link(),
                *base.platform(),
                None,
                None,
            ) else {
                continue;
            };
            let mode = WorkingMode::from_index(rng.random_range(0..8));
            let th = Thresholds {
                min_serial: rng.random_range(0.05..0.4),
                min_parallel: rng.random_range(0.01..0.2),
            };
            let Ok(ev) = crate::workspace::Evaluator::new(&model, mode, th) else {
                continue;
            };
            let cert = RayCertificate::new(&model, &th).unwrap();
            for _ in 0..12 {
                let z = ev.home()[0] + rng.random_range(-0.2..0.2);
                let a = rng.random_range(-std::f64::consts::PI..std::f64::consts::PI);
                let t0 = rng.random_range(0.0..0.9);
                let (dec, h) = tilt_usable_certified(&model, z, t0, a.sin_cos(), mode, &th, &cert);
                if dec != Decision::Usable {
                    continue;
                }
                let sc = tilt_sin_cos(t0);
                let Some((Kernel::Measures { a_hat, .. }, d, _)) =
                    tilt_kernel_with_reach(&model, z, sc, a.sin_cos(), mode)
                else {
                    panic!("usable without measures at z {z}, t {t0}, a {a}");
                };
                let old = cert.length(t0, sc, &d, &a_hat);
                cells += 1;
                longer += usize::from(h > old);
                (sum_new, sum_old) = (sum_new + h, sum_old + old);
                for j in 0..=200 {
                    let t = t0 + h * j as f64 / 200.0;
                    let (px, py) = crate::orientation::psi_of_tilt(t, a);
                    assert!(
                        ev.usable_reference(z, px, py),
                        "mode {mode}, z {z}, a {a}: {t} in [{t0}, {}] not usable",
                        t0 + h
                    );
                }
            }
        }
        assert!(
            cells > 300 && longer > cells / 2 && sum_new > 1.15 * sum_old,
            "{cells} cells, {longer} longer, total {sum_new} against {sum_old}"
        );
    }

    /// The scaled columns and the Gram matrix equal nalgebra's products bit for bit over seeded
    /// random matrices.
    #[test]
    fn scaled_columns_and_gram_equal_the_products() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0x6a4);
        for _ in 0..5000 {
            let m = Matrix3::from_fn(|_, _| rng.random_range(-3.0..3.0));
            let p = rng.random_range(0.1..1.0);
            let scale = Matrix3::from_diagonal(&Vector3::new(1.0, 1.0 / p, 1.0 / p));
            let want = m * scale;
            let got = scaled_columns(m, p);
            let g = gram(&m);
            let gw = m.transpose() * m;
            for (i, j) in (0..3).flat_map(|i| (0..3).map(move |j| (i, j))) {
                assert_eq!(got[(i, j)].to_bits(), want[(i, j)].to_bits());
                assert_eq!(g[(i, j)].to_bits(), gw[(i, j)].to_bits());
            }
        }
    }
}
