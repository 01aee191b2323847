//! Acceleration analysis: the second-order terms J̇ẋ of every map of
//! [`crate::kinematics::velocity`], so that q̈ = J ẍ + J̇ẋ (SPEC §3.3), and the joint → task
//! direction (ẋ, ẍ from θ̇, θ̈).
//!
//! All terms are analytic; the tests check them against second derivatives by automatic
//! differentiation along ẋ (d²/ds² q(x + s ẋ) = J̇ẋ for a position-level q). Base frame, SI.
//!
//! # Derivation (second order), with the equation tags of the velocity module
//!
//! **ψz.** Differentiating (V1), ∂ψz/∂ψx = −s_b/K, ∂ψz/∂ψy = −s_a/K with K = 1 + c_a c_b,
//! ∂K/∂ψx = −s_a c_b, ∂K/∂ψy = −c_a s_b:
//!
//! ```text
//!   ∂²ψz/∂ψx² = −s_a s_b c_b / K²,  ∂²ψz/∂ψx∂ψy = −(c_a + c_b) / K²,  ∂²ψz/∂ψy² = −s_a s_b c_a / K²
//!   ψ̈z = J ẍ + c₂,  c₂ = −[ s_a s_b (c_b ψ̇x² + c_a ψ̇y²) + 2 (c_a + c_b) ψ̇x ψ̇y ] / K².  (A1)
//! ```
//!
//! **Angular acceleration.** ω = ψ̇x x̂ + ψ̇y y′ + ψ̇z w with y′ = (0, c_a, s_a) = X(ψx)ŷ, so
//! α = ψ̈x x̂ + ψ̈y y′ + ψ̈z w + ψ̇y ẏ′ + ψ̇z ẇ with ẏ′ = ψ̇x (0, −s_a, c_a) and ẇ = ω × w:
//!
//! ```text
//!   α = J_ω ẍ + α₂,   α₂ = c₂ w + ψ̇x ψ̇y (0, −s_a, c_a) + ψ̇z (ω × w).              (A2)
//! ```
//!
//! **Platform points.** R̈ = \[α\]× R + \[ω\]×\[ω\]× R; its ẍ-free part applied to a column c of R is
//! α₂ × c + ω × (ω × c). From O7x = p (R11 − R22)/2, O7y = −p R21 (with Ö7z = z̈):
//!
//! ```text
//!   O7₂ = ( p/2 [(R̈₂u)_x − (R̈₂v)_y],  −p (R̈₂u)_y,  0 ),                             (A3)
//!   P₂  = O7₂ + α₂ × q + ω × (ω × q)        (a point at offset q from O7 on the platform).  (A4)
//! ```
//!
//! **Legs.** Differentiate the closure S = B + l1 e(θ) + l2 e(φ) twice, using e″ = −e:
//! S̈ = l1 (θ̈ e′(θ) − θ̇² e(θ)) + l2 (φ̈ e′(φ) − φ̇² e(φ)). Project on e(φ) and e′(φ), with
//! e(φ)·e(θ) = cos(φ − θ) and e′(φ)·e(θ) = −sin(φ − θ):
//!
//! ```text
//!   e(φ)·S̈  = l1 sin(φ − θ) θ̈ − l1 cos(φ − θ) θ̇² − l2 φ̇²
//!   e′(φ)·S̈ = l1 cos(φ − θ) θ̈ + l1 sin(φ − θ) θ̇² + l2 φ̈
//! ```
//!
//! With S̈ = J_S ẍ + S₂ this gives A ẍ = B θ̈ − c, c_i = e(φ)·S₂ + l1 cos(φ − θ) θ̇² + l2 φ̇²,
//! so the second-order terms are
//!
//! ```text
//!   θ₂ = c_i / (l1 sin(φ − θ)),   φ₂ = (e′(φ)·S₂ − l1 cos(φ − θ) θ₂ − l1 sin(φ − θ) θ̇²) / l2,  (A5)
//! ```
//!
//! and in the joint → task direction ẍ = A⁻¹ (B θ̈ − c), where φ̇ comes from (V5) with
//! e′(φ)·Ṡ, which stays defined at a serial singularity.
//!
//! **Link centres of mass and angular accelerations.** From (V6):
//! lower G̈ = d1 (θ̈ e′(θ) − θ̇² e(θ)), upper G̈ = l1 (θ̈ e′(θ) − θ̇² e(θ)) + d2 (φ̈ e′(φ) − φ̇² e(φ)),
//! angular accelerations θ̈ a_i and φ̈ a_i (fixed axes).                              (A6)

use nalgebra::Vector3;

use crate::error::KinematicsError;
use crate::kinematics::singularity::check_parallel;
use crate::kinematics::velocity::{point_jacobian, LegConstraints, LegTrig, PlatformFrame};
use crate::model::Model;
use crate::pose::Pose;
use crate::state::JointConfiguration;

/// The platform's second-order terms for task rates ẋ.
pub(crate) struct PlatformSecondOrder {
    /// ω = J_ω ẋ (rad/s).
    pub(crate) omega: Vector3<f64>,
    /// α₂ (A2) (rad/s²).
    pub(crate) alpha2: Vector3<f64>,
    /// (O7x, O7y, ψz) second-order terms (A1, A3).
    pub(crate) dep2: Vector3<f64>,
    /// O7 second-order term (A3) (m/s²).
    pub(crate) o72: Vector3<f64>,
}

impl PlatformSecondOrder {
    #[inline]
    pub(crate) fn new(
        frame: &PlatformFrame,
        p: f64,
        j_omega: &nalgebra::Matrix3<f64>,
        x_dot: &Vector3<f64>,
    ) -> Self {
        let (sa, ca, sb, cb) = (frame.sin_x, frame.cos_x, frame.sin_y, frame.cos_y);
        let (ad, bd) = (x_dot.y, x_dot.z);
        let psi_z_dot = frame.dpsi_z[0] * ad + frame.dpsi_z[1] * bd;
        // (A1)
        let c2 = -(sa * sb * (cb * ad * ad + ca * bd * bd) + 2.0 * (ca + cb) * ad * bd)
            / (frame.k * frame.k);
        let omega = j_omega * x_dot;
        // (A2)
        let alpha2 = frame.w * c2
            + Vector3::new(0.0, -sa, ca) * (ad * bd)
            + omega.cross(&frame.w) * psi_z_dot;
        // (A3)
        let ru = alpha2.cross(&frame.u) + omega.cross(&omega.cross(&frame.u));
        let rv = alpha2.cross(&frame.v) + omega.cross(&omega.cross(&frame.v));
        let ox2 = 0.5 * p * (ru.x - rv.y);
        let oy2 = -p * ru.y;
        PlatformSecondOrder {
            omega,
            alpha2,
            dep2: Vector3::new(ox2, oy2, c2),
            o72: Vector3::new(ox2, oy2, 0.0),
        }
    }

    /// P₂ of a point at offset q from O7 fixed to the platform (A4).
    #[inline]
    pub(crate) fn point(&self, q: &Vector3<f64>) -> Vector3<f64> {
        self.o72 + self.alpha2.cross(q) + self.omega.cross(&self.omega.cross(q))
    }
}

/// (θ̈ e′ − θ̇² e)-type term of a link at rate `rate` and second-order angle term `second`.
#[inline]
pub(crate) fn link_accel(
    e: &Vector3<f64>,
    de: &Vector3<f64>,
    rate: f64,
    second: f64,
) -> Vector3<f64> {
    de * second - e * (rate * rate)
}

/// θ₂ and φ₂ of one leg (A5) from the sphere's second-order term S₂ and the rates θ̇, φ̇.
#[inline]
pub(crate) fn leg_second_order(
    leg: &LegTrig,
    l1: f64,
    l2: f64,
    s2: &Vector3<f64>,
    theta_dot: f64,
    phi_dot: f64,
) -> (f64, f64) {
    let td2 = theta_dot * theta_dot;
    let c = leg.e_phi.dot(s2) + l1 * leg.cos_pt * td2 + l2 * phi_dot * phi_dot;
    let t2 = c / (l1 * leg.sin_pt);
    let p2 = (leg.de_phi.dot(s2) - l1 * leg.cos_pt * t2 - l1 * leg.sin_pt * td2) / l2;
    (t2, p2)
}

/// Joint → task at acceleration level: (ẋ, ẍ) from θ̇ (rad/s) and θ̈ (rad/s²) at a pose and
/// its IK solution (from forward kinematics, one assembly mode): ẋ = A⁻¹ B θ̇ and
/// ẍ = A⁻¹ (B θ̈ − c) (A5). Valid at serial singularities; fails with
/// [`KinematicsError::Singular`] (parallel) when A is singular.
pub fn task_accelerations(
    model: &Model,
    pose: &Pose,
    joints: &JointConfiguration,
    theta_dot: &Vector3<f64>,
    theta_ddot: &Vector3<f64>,
) -> Result<(Vector3<f64>, Vector3<f64>), KinematicsError> {
    for (name, v) in [("theta_dot", theta_dot), ("theta_ddot", theta_ddot)] {
        if let Some(&value) = v.iter().find(|x| !x.is_finite()) {
            return Err(KinematicsError::NotFinite { name, value });
        }
    }
    let (l1, l2) = (model.l1(), model.l2());
    let frame = PlatformFrame::new(model, pose);
    let (j_omega, _, j_o7) = frame.jacobians(model.p());
    let legs: [LegTrig; 3] =
        std::array::from_fn(|i| LegTrig::new(i, joints.theta[i], joints.phi[i]));
    let mut a = nalgebra::Matrix3::zeros();
    let mut j_s = [nalgebra::Matrix3::zeros(); 3];
    for i in 0..3 {
        j_s[i] = point_jacobian(&j_o7, &j_omega, &frame.spheres[i]);
        a.set_row(i, &(legs[i].e_phi.transpose() * j_s[i]));
    }
    let b = Vector3::from_fn(|i, _| l1 * legs[i].sin_pt);
    let a_inv = check_parallel(model, &LegConstraints { a, b })?;
    let x_dot = a_inv * b.component_mul(theta_dot);
    let pl = PlatformSecondOrder::new(&frame, model.p(), &j_omega, &x_dot);
    let mut rhs = Vector3::zeros();
    for i in 0..3 {
        let leg = &legs[i];
        let td = theta_dot[i];
        // (V5) in the form that holds at a serial singularity.
        let pd = (leg.de_phi.dot(&(j_s[i] * x_dot)) - l1 * leg.cos_pt * td) / l2;
        let s2 = pl.point(&frame.spheres[i]);
        let c = leg.e_phi.dot(&s2) + l1 * leg.cos_pt * td * td + l2 * pd * pd;
        // A ẍ = B θ̈ − c (A5).
        rhs[i] = b[i] * theta_ddot[i] - c;
    }
    Ok((x_dot, a_inv * rhs))
}
