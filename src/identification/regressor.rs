//! The dynamic regressor: the actuator torques are linear in the standard inertial and drive
//! parameters π,
//!
//! ```text
//!   τ = Y(x, ẋ, ẍ) π + τ_F,      τ_F = −J_θ⁻ᵀ J_O7ᵀ F   (the known external force at O7)
//! ```
//!
//! # Derivation
//!
//! Virtual work (SPEC §4.1) gives J_θᵀ τ_rigid = Σ_bodies J_qᵀ f_q − J_O7ᵀ F, with f_q the load
//! each body needs (inertia plus weight) in its own coordinates q. Each f_q is linear in the
//! body's standard parameters:
//!
//! * lower link i (coordinate θ_i; J1 = I1 + m1 d1² about the active axis, h1 = m1 d1):
//!   f_θ = J1 θ̈ − g h1 cos θ;
//! * upper link i (coordinates θ_i, φ_i; J2 = I2 + m2 d2² about the elbow axis, h2 = m2 d2,
//!   Δ = θ − φ), from its Lagrangian (SPEC §4.2):
//!   f_θ = m2 (l1² θ̈ − g l1 cos θ) + h2 l1 (cos Δ φ̈ + sin Δ φ̇²),
//!   f_φ = J2 φ̈ + h2 (l1 (cos Δ θ̈ − sin Δ θ̇²) − g cos φ);
//! * platform with payload (one rigid body: mass m, first moment h = Σ m_k c_k and inertia J
//!   about O7, both in uvw), with a = Ö7 − g⃗ and ω_b = Rᵀω, α_b = Rᵀα, a_b = Rᵀa:
//!   force F_p = m a + ([α]× + [ω]×²) R h, moment about O7
//!   M_p = R (J α_b + ω_b × J ω_b) − R [a_b]× h, mapped by J_O7ᵀ F_p + J_ωᵀ M_p. J α is linear in
//!   the six elements [Jxx, Jyy, Jzz, Jxy, Jxz, Jyz] through
//!   L(α) = [[αx, 0, 0, αy, αz, 0], [0, αy, 0, αx, 0, αz], [0, 0, αz, 0, αx, αy]].
//!
//! The drives add N² J_m θ̈_i + b θ̇_i + f_c sign(θ̇_i) to τ_i directly (joint side). The lower
//! link's mass enters only through h1 and J1, so its column is zero; the base parameters
//! ([`crate::identification::base`]) remove it and every other unidentifiable combination.

use nalgebra::{Matrix3, SMatrix, SVector, Vector3};

use crate::actuator::sign;
use crate::dynamics::error::{DynamicsError, DynamicsSingularCause};
use crate::dynamics::TaskState;
use crate::kinematics::velocity::KinematicState;
use crate::platform_body::inertia_elements;
use crate::Model;

/// The number of standard parameters.
pub const N_STANDARD: usize = 19;

/// The standard parameters π, in their fixed order.
pub type StandardParameters = SVector<f64, N_STANDARD>;

/// A regressor matrix Y (3 × 19): row i is actuator i, column k multiplies π_k.
pub type RegressorMatrix = SMatrix<f64, 3, N_STANDARD>;

/// Stable names of the standard parameters (the keys of `parameters.csv` expressions).
pub const STANDARD_NAMES: [&str; N_STANDARD] = [
    "m1", "h1", "J1", "m2", "h2", "J2", "mp", "hpu", "hpv", "hpw", "Jpxx", "Jpyy", "Jpzz", "Jpxy",
    "Jpxz", "Jpyz", "Ja", "b", "fc",
];

/// What each standard parameter is, with its unit (same order as [`STANDARD_NAMES`]).
pub const STANDARD_MEANINGS: [&str; N_STANDARD] = [
    "lower link mass m1 (kg)",
    "lower link first moment m1 d1 along the link (kg m)",
    "lower link inertia I1 + m1 d1^2 about the active axis (kg m^2)",
    "upper link mass m2 (kg)",
    "upper link first moment m2 d2 along the link (kg m)",
    "upper link inertia I2 + m2 d2^2 about the elbow axis (kg m^2)",
    "platform + payload mass (kg)",
    "platform + payload first moment about O7 along u (kg m)",
    "platform + payload first moment about O7 along v (kg m)",
    "platform + payload first moment about O7 along w (kg m)",
    "platform + payload inertia about O7, element uu (kg m^2)",
    "platform + payload inertia about O7, element vv (kg m^2)",
    "platform + payload inertia about O7, element ww (kg m^2)",
    "platform + payload inertia about O7, element uv (kg m^2)",
    "platform + payload inertia about O7, element uw (kg m^2)",
    "platform + payload inertia about O7, element vw (kg m^2)",
    "drive reflected rotor inertia N^2 J_m (kg m^2)",
    "drive viscous friction b (N m s/rad)",
    "drive Coulomb friction f_c (N m)",
];

/// Index of the first platform parameter (mp) in π.
pub const PLATFORM: usize = 6;
/// Index of the first drive parameter (N² J_m) in π.
pub const DRIVE: usize = 16;

/// τ = Y π + τ_F at one state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Regressor {
    /// Y (N·m per unit of each parameter).
    pub y: RegressorMatrix,
    /// τ_F: the torques of the external force alone (N·m), independent of π.
    pub known: Vector3<f64>,
}

impl Regressor {
    /// τ = Y π + τ_F (N·m).
    #[inline]
    pub fn torques(&self, pi: &StandardParameters) -> Vector3<f64> {
        self.y * pi + self.known
    }
}

/// The standard parameters of a model (the drive's are zero without an `[actuator]` section).
pub fn standard_parameters(model: &Model) -> StandardParameters {
    let mut pi = StandardParameters::zeros();
    let (lo, up) = (model.lower_link(), model.upper_link());
    pi[0] = lo.mass;
    pi[1] = lo.mass * lo.com_distance;
    pi[2] = lo.inertia + lo.mass * lo.com_distance * lo.com_distance;
    pi[3] = up.mass;
    pi[4] = up.mass * up.com_distance;
    pi[5] = up.inertia + up.mass * up.com_distance * up.com_distance;
    let (mass, h, j) = platform_about_o7(model);
    pi[PLATFORM] = mass;
    pi.fixed_rows_mut::<3>(PLATFORM + 1).copy_from(&h);
    let e = inertia_elements(&j);
    for k in 0..6 {
        pi[PLATFORM + 4 + k] = e[k];
    }
    if let Some(a) = model.actuator() {
        pi[DRIVE] = a.reflected_inertia();
        pi[DRIVE + 1] = a.viscous;
        pi[DRIVE + 2] = a.coulomb;
    }
    pi
}

/// Mass (kg), first moment h (kg·m, uvw) and inertia about O7 (kg·m², uvw) of the platform
/// and payload together.
pub fn platform_about_o7(model: &Model) -> (f64, Vector3<f64>, Matrix3<f64>) {
    let (mut m, mut h, mut j) = (0.0, Vector3::zeros(), Matrix3::zeros());
    for b in model.platform_bodies() {
        let c = b.com_uvw();
        m += b.mass;
        h += c * b.mass;
        j +=
            b.inertia_uvw() + (Matrix3::identity() * c.norm_squared() - c * c.transpose()) * b.mass;
    }
    (m, h, j)
}

/// L(v): J v = L(v) [Jxx, Jyy, Jzz, Jxy, Jxz, Jyz].
#[inline]
fn inertia_operator(v: &Vector3<f64>) -> SMatrix<f64, 3, 6> {
    #[rustfmt::skip]
    let l = SMatrix::<f64, 3, 6>::new(
        v.x, 0.0, 0.0, v.y, v.z, 0.0,
        0.0, v.y, 0.0, v.x, 0.0, v.z,
        0.0, 0.0, v.z, 0.0, v.x, v.y,
    );
    l
}

/// The regressor of a task state. Fails like the inverse dynamics (unreachable, singular,
/// not finite).
pub fn regressor_of_state(model: &Model, state: &TaskState) -> Result<Regressor, DynamicsError> {
    state.check_accelerations_finite()?;
    let ks = KinematicState::from_task(model, &state.x, &state.x_dot, state.mode)?;
    regressor(model, &ks, &state.x_ddot)
}

/// The regressor for a prepared kinematic state (whose ẋ is used) and ẍ. Only the geometry,
/// gravity and external force of `model` are used, never its inertial parameters.
pub fn regressor(
    model: &Model,
    ks: &KinematicState,
    x_ddot: &Vector3<f64>,
) -> Result<Regressor, DynamicsError> {
    let g = model.gravity();
    let l1 = model.l1();
    // G: J_θᵀ τ_rigid = G π_rigid + g0 (columns 0..16).
    let mut big_g = SMatrix::<f64, 3, DRIVE>::zeros();
    let theta_dot = ks.theta.rate(&ks.x_dot);
    let theta_ddot = ks.theta.acceleration(x_ddot);
    let phi_dot = ks.phi.rate(&ks.x_dot);
    let phi_ddot = ks.phi.acceleration(x_ddot);
    let joints = ks.joints();
    for i in 0..3 {
        let jt = ks.theta.j.row(i).transpose();
        let jp = ks.phi.j.row(i).transpose();
        let (th, ph) = (joints.theta[i], joints.phi[i]);
        let (td, tdd, pd, pdd) = (theta_dot[i], theta_ddot[i], phi_dot[i], phi_ddot[i]);
        let (s_d, c_d) = (th - ph).sin_cos();
        let mut col = |k: usize, v: Vector3<f64>| {
            let mut c = big_g.column_mut(k);
            c += v;
        };
        col(1, jt * (-g * th.cos()));
        col(2, jt * tdd);
        col(3, jt * (l1 * l1 * tdd - g * l1 * th.cos()));
        col(
            4,
            jt * (l1 * (c_d * pdd + s_d * pd * pd))
                + jp * (l1 * (c_d * tdd - s_d * td * td) - g * ph.cos()),
        );
        col(5, jp * pdd);
    }
    let r = ks.pose.rotation;
    let a = ks.o7.acceleration(x_ddot) + Vector3::new(0.0, 0.0, g);
    let omega = ks.omega.rate(&ks.x_dot);
    let alpha = ks.omega.acceleration(x_ddot);
    let (j_o7, j_om) = (ks.o7.j, ks.omega.j);
    let (omega_b, alpha_b, a_b) = (
        r.transpose() * omega,
        r.transpose() * alpha,
        r.transpose() * a,
    );
    big_g.set_column(PLATFORM, &(j_o7.transpose() * a));
    let om_x = omega.cross_matrix();
    let h_cols = j_o7.transpose() * (alpha.cross_matrix() + om_x * om_x) * r
        - j_om.transpose() * r * a_b.cross_matrix();
    big_g
        .fixed_columns_mut::<3>(PLATFORM + 1)
        .copy_from(&h_cols);
    let j_cols = j_om.transpose()
        * r
        * (inertia_operator(&alpha_b) + omega_b.cross_matrix() * inertia_operator(&omega_b));
    big_g
        .fixed_columns_mut::<6>(PLATFORM + 4)
        .copy_from(&j_cols);
    let g0 = -(j_o7.transpose() * model.external_force());

    let lu = ks.theta.j.transpose().lu();
    let singular = || DynamicsError::singular(DynamicsSingularCause::JThetaLoads);
    let mut y = RegressorMatrix::zeros();
    let rigid = lu.solve(&big_g).ok_or_else(singular)?;
    if !rigid.iter().all(|v| v.is_finite()) {
        return Err(singular());
    }
    y.fixed_columns_mut::<DRIVE>(0).copy_from(&rigid);
    for i in 0..3 {
        y[(i, DRIVE)] = theta_ddot[i];
        y[(i, DRIVE + 1)] = theta_dot[i];
        y[(i, DRIVE + 2)] = sign(theta_dot[i]);
    }
    let known = lu.solve(&g0).ok_or_else(singular)?;
    Ok(Regressor { y, known })
}
