//! Inverse dynamics by Lagrange's equations with multipliers (SPEC §4.2).
//!
//! # Coordinates and constraints
//!
//! Twelve generalized coordinates (indices in [`super::energy`]):
//!
//! ```text
//!   q = (θ1, θ2, θ3, φ1, φ2, φ3, O7x, O7y, O7z, ψx, ψy, ψz)
//! ```
//!
//! and nine loop-closure constraints, leg-side minus platform-side sphere centre of each leg
//! (base frame), with u_i = Z(α_i)·(1, 0, 0), e_z = (0, 0, 1), r_i = R·(p cos α_i, p sin α_i, 0):
//!
//! ```text
//!   Γ_i(q) = B_i + l1 (cos θ_i u_i − sin θ_i e_z) + l2 (cos φ_i u_i − sin φ_i e_z) − O7 − r_i = 0
//! ```
//!
//! # Constraint Jacobian Γ_q and its quadratic term
//!
//! With the platform's angular velocity ω = E(ψ) ψ̇ (SPEC §3.3), the columns of E being
//! e_x = (1, 0, 0), e_y = (0, cos ψx, sin ψx), e_z' = (sin ψy, −sin ψx cos ψy, cos ψx cos ψy),
//! and ṙ_i = ω × r_i:
//!
//! ```text
//!   ∂Γ_i/∂θ_i = −l1 (sin θ_i u_i + cos θ_i e_z)      ∂Γ_i/∂φ_i = −l2 (sin φ_i u_i + cos φ_i e_z)
//!   ∂Γ_i/∂O7  = −I₃                                  ∂Γ_i/∂ψ_k = −e_k × r_i = r_i × e_k
//! ```
//!
//! Differentiating Γ̇ = Γ_q q̇ once more, Γ̈ = Γ_q q̈ + c with the velocity-quadratic term
//! (Γ̇_q q̇); the angular acceleration is α = E ψ̈ + Ė ψ̇, so
//!
//! ```text
//!   c_i = l1 θ̇_i² (−cos θ_i u_i + sin θ_i e_z) + l2 φ̇_i² (−cos φ_i u_i + sin φ_i e_z)
//!         − (Ė ψ̇) × r_i − ω × (ω × r_i)
//!   Ė ψ̇ = ψ̇x ψ̇y ∂e_y/∂ψx + ψ̇z (ψ̇x ∂e_z'/∂ψx + ψ̇y ∂e_z'/∂ψy)
//! ```
//!
//! Given the independent rates (Ȯ7z, ψ̇x, ψ̇y) = ẋ, Γ_q q̇ = 0 is a 9×9 linear system for the
//! dependent rates (θ̇, φ̇, Ȯ7x, Ȯ7y, ψ̇z); Γ_q q̈ = −c is the same system for the accelerations.
//!
//! # Energies
//!
//! Per leg, with a = I1 + m1 d1² + m2 l1², c₂ = I2 + m2 d2², e = m2 l1 d2, Δ = θ − φ:
//! T_leg = ½ a θ̇² + ½ c₂ φ̇² + e cos Δ θ̇ φ̇ and V_leg = −g [(m1 d1 + m2 l1) sin θ + m2 d2 sin φ].
//!
//! The platform and the payload are rigidly joined, so they are one composite body about O7
//! with mass M = Σ m_k, first moment s = Σ m_k h_k along w (h_k the COM offset) and, since
//! |ẇ|² = |ω × w|² = ω_u² + ω_v², inertia about O7 in uvw J = Σ [I_k + m_k h_k² diag(1, 1, 0)]:
//!
//! ```text
//!   T_p = ½ M |Ȯ7|² + s Ȯ7·ẇ + ½ ψ̇ᵀ N(ψ) ψ̇,    N = E_bᵀ J E_b,    V_p = g (M O7z + s cos ψx cos ψy)
//!   ω_b = Rᵀ ω = E_b ψ̇,   E_b = [[cy cz, sz, 0], [−cy sz, cz, 0], [sy, 0, 1]]   (cy = cos ψy, ...)
//!   ẇ = J_w ψ̇,   J_w = ∂w/∂ψ = [[0, cy, 0], [−cx cy, sx sy, 0], [−sx cy, −cx sy, 0]]
//! ```
//!
//! # Left-hand sides d/dt(∂T/∂q̇) − ∂T/∂q + ∂V/∂q
//!
//! Legs (by direct differentiation of T_leg):
//!
//! ```text
//!   θ:  a θ̈ + e cos Δ φ̈ + e sin Δ φ̇² − g (m1 d1 + m2 l1) cos θ
//!   φ:  c₂ φ̈ + e cos Δ θ̈ − e sin Δ θ̇² − g m2 d2 cos φ
//! ```
//!
//! Platform: the term ½ M |Ȯ7|² gives M Ö7. The coupling s Ȯ7ᵀ J_w ψ̇ gives s ẅ on O7 and,
//! on ψ, d/dt(s J_wᵀ Ȯ7) − s ∂(Ȯ7ᵀ J_w ψ̇)/∂ψ = s J_wᵀ Ö7, because the column k of J̇_w is
//! Σ_l ∂²w/∂ψ_k∂ψ_l ψ̇_l = (∂J_w/∂ψ_k) ψ̇ (symmetry of second derivatives), which cancels the
//! ∂/∂ψ term. With D_j = ∂E_b/∂ψ_j (D_x = 0) and Ė_b = D_y ψ̇y + D_z ψ̇z, the rotational term
//! ½ ψ̇ᵀ N ψ̇ gives N ψ̈ + Ṅ ψ̇ − ½ ∂(ψ̇ᵀ N ψ̇)/∂ψ, i.e. on ψ_j
//!
//! ```text
//!   (N ψ̈)_j + (Ė_b e_j − D_j ψ̇)·(J ω_b) + (E_bᵀ J Ė_b ψ̇)_j
//! ```
//!
//! and ẅ = J_w ψ̈ + w_xx ψ̇x² + 2 w_xy ψ̇x ψ̇y + w_yy ψ̇y² (w_xy = ∂²w/∂ψx∂ψy, ...).
//!
//! # Multipliers and torques
//!
//! Lagrange's equations with the sign convention used here:
//!
//! ```text
//!   d/dt(∂T/∂q̇) − ∂T/∂q + ∂V/∂q = Q + Γ_qᵀ λ,     Q = (τ1, τ2, τ3, 0, 0, 0, F, 0, 0, 0)
//! ```
//!
//! where F (base frame) is the external force at O7, conjugate to O7. With this sign,
//! Γ_qᵀ λ is the generalized force of a force λ_i applied to the leg at its sphere centre
//! plus the reaction −λ_i applied to the platform at the same point (∂Γ_i/∂q is the
//! difference of the two points' Jacobians): **λ_i (N, base frame) is the force the platform
//! exerts on upper link i at S_i, and −λ_i the force upper link i exerts on the platform.**
//! The nine equations of the passive coordinates (φ, O7, ψ) are Γ_Pᵀ λ = (LHS − Q)_P, a 9×9
//! system (singular exactly at a parallel singularity); each θ_i equation then gives
//! τ_i = LHS_θi − (∂Γ_i/∂θ_i)·λ_i.
//!
//! # Drives
//!
//! With an `[actuator]` section the rotor of drive i turns with θ_i (T_rotor = ½ N² J_m θ̇_i²,
//! added to a) and its friction is a non-conservative generalized force −(b θ̇_i +
//! f_c sign θ̇_i) on θ_i, so τ_i is the drive torque at the joint.

use nalgebra::{Matrix3, SMatrix, SVector, Vector3};

use super::energy::{O7, PHI, PSI, THETA};
use super::TaskState;
use crate::error::KinematicsError;
use crate::error::{LagrangeJacobian, SingularCause};
use crate::kinematics::inverse::inverse_kinematics_mode;
use crate::model::Model;
use crate::pose::{rotation_xyz, Pose};

/// Twelve generalized coordinates q = (θ1..3, φ1..3, O7x, O7y, O7z, ψx, ψy, ψz) (rad, m),
/// or their rates or accelerations.
pub type Coordinates = SVector<f64, 12>;

/// The constraint Jacobian Γ_q = ∂Γ/∂q (9×12): rows 3i..3i+3 are leg i's loop closure.
pub type ConstraintJacobian = SMatrix<f64, 9, 12>;

/// Smallest accepted ratio of the smallest to the largest pivot of the 9×9 solves; below it
/// the configuration is reported as singular.
pub const PIVOT_RATIO_TOL: f64 = 1e-10;

/// Everything the Lagrange method computes for one state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LagrangeSolution {
    /// Actuator torques τ_i (N·m): torque actuator i applies to its lower link about
    /// `model.joint_axis(i)`, conjugate to θ_i.
    pub tau: Vector3<f64>,
    /// The nine multipliers λ = (λ_1, λ_2, λ_3) (N): λ_i is the force, in the base frame,
    /// that the platform exerts on upper link i at the sphere centre S_i.
    pub lambda: SVector<f64, 9>,
    /// Spherical-joint forces (N, base frame): `sphere_forces[i]` = −λ_i is the force upper
    /// link i exerts on the platform at S_i.
    pub sphere_forces: [Vector3<f64>; 3],
    /// Generalized coordinates q (rad, m).
    pub q: Coordinates,
    /// Generalized velocities q̇ (rad/s, m/s).
    pub q_dot: Coordinates,
    /// Generalized accelerations q̈ (rad/s², m/s²).
    pub q_ddot: Coordinates,
}

/// q, q̇ and q̈ of all twelve coordinates for a task state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CoordinateState {
    /// q (rad, m); θ and φ wrapped to (−π, π].
    pub q: Coordinates,
    /// q̇ (rad/s, m/s).
    pub q_dot: Coordinates,
    /// q̈ (rad/s², m/s²).
    pub q_ddot: Coordinates,
}

/// Inverse dynamics by Lagrange's equations: the actuator torques τ (N·m) for a task state
/// (SPEC §4). Same signature as every other inverse-dynamics method of [`crate::dynamics`].
pub fn inverse_dynamics(model: &Model, state: &TaskState) -> Result<Vector3<f64>, KinematicsError> {
    solve(model, state).map(|s| s.tau)
}

/// Inverse dynamics by Lagrange's equations with multipliers: torques, multipliers, sphere
/// forces and the generalized coordinates used (see the module documentation).
pub fn solve(model: &Model, state: &TaskState) -> Result<LagrangeSolution, KinematicsError> {
    let cs = coordinates(model, state)?;
    let (q, qd, qdd) = (cs.q, cs.q_dot, cs.q_ddot);
    let gq = constraint_jacobian(model, &q);
    let rhs = equations_of_motion_lhs(model, &q, &qd, &qdd);

    // Passive equations: Γ_Pᵀ λ = (LHS − Q)_P, P = (φ, O7, ψ) = columns 3..12.
    let gp_t: SMatrix<f64, 9, 9> = gq.fixed_columns::<9>(PHI).transpose();
    let lu = gp_t.lu();
    check_pivots(&lu.u(), LagrangeJacobian::Passive)?;
    let lambda = lu
        .solve(&rhs.fixed_rows::<9>(PHI).into_owned())
        .ok_or_else(|| solve_failed(LagrangeJacobian::Passive))?;

    // Active equations: τ_i = LHS_θi − (∂Γ/∂θ_i)ᵀ λ (only leg i's block is non-zero), plus
    // the drive's friction, a non-conservative generalized force −(b θ̇ + f_c sign θ̇) on θ_i.
    let mut tau = Vector3::from_fn(|i, _| {
        let col = gq.fixed_view::<3, 1>(3 * i, THETA + i);
        rhs[THETA + i] - col.dot(&lambda.fixed_rows::<3>(3 * i))
    });
    if let Some(drive) = model.actuator() {
        for i in 0..3 {
            tau[i] += drive.friction_torque(qd[THETA + i]);
        }
    }
    let sphere_forces = std::array::from_fn(|i| -lambda.fixed_rows::<3>(3 * i).into_owned());
    Ok(LagrangeSolution {
        tau,
        lambda,
        sphere_forces,
        q,
        q_dot: qd,
        q_ddot: qdd,
    })
}

/// q, q̇, q̈ of all twelve coordinates for a task state: q from the pose constraints and the
/// inverse kinematics of `state.mode`; q̇ and q̈ from Γ_q q̇ = 0 and Γ_q q̈ = −(Γ̇_q q̇) with the
/// independent components (O7z, ψx, ψy) given by ẋ and ẍ.
pub fn coordinates(model: &Model, state: &TaskState) -> Result<CoordinateState, KinematicsError> {
    for (name, v) in [
        ("z_dot", state.x_dot[0]),
        ("psi_x_dot", state.x_dot[1]),
        ("psi_y_dot", state.x_dot[2]),
        ("z_ddot", state.x_ddot[0]),
        ("psi_x_ddot", state.x_ddot[1]),
        ("psi_y_ddot", state.x_ddot[2]),
    ] {
        if !v.is_finite() {
            return Err(KinematicsError::NotFinite { name, value: v });
        }
    }
    let pose = Pose::new(model, state.x[0], state.x[1], state.x[2])?;
    let ik = inverse_kinematics_mode(model, &pose, state.mode)?;
    if let Some(leg) = ik.leg_singular.iter().position(|&s| s) {
        let e = (ik.phi[leg] - ik.theta[leg]).sin().abs();
        return Err(KinematicsError::singular(SingularCause::LegFlagged {
            leg: leg + 1,
            measure: e,
        }));
    }
    let mut q = Coordinates::zeros();
    for i in 0..3 {
        q[THETA + i] = ik.theta[i];
        q[PHI + i] = ik.phi[i];
        q[O7 + i] = pose.o7[i];
    }
    q[PSI] = pose.psi_x;
    q[PSI + 1] = pose.psi_y;
    q[PSI + 2] = pose.psi_z;

    // Dependent coordinates d = (θ, φ, O7x, O7y, ψz), independent (O7z, ψx, ψy).
    const DEP: [usize; 9] = [0, 1, 2, 3, 4, 5, 6, 7, 11];
    const IND: [usize; 3] = [8, 9, 10];
    let gq = constraint_jacobian(model, &q);
    let a_dep = SMatrix::<f64, 9, 9>::from_fn(|r, c| gq[(r, DEP[c])]);
    let lu = a_dep.lu();
    check_pivots(&lu.u(), LagrangeJacobian::Dependent)?;
    let ind_times = |v: &Vector3<f64>| -> SVector<f64, 9> {
        SVector::<f64, 9>::from_fn(|r, _| (0..3).map(|k| gq[(r, IND[k])] * v[k]).sum())
    };

    // Γ_q q̇ = 0  ⇒  A_dep ḋ = −A_ind ẋ.
    let mut qd = Coordinates::zeros();
    let dep_rate = lu
        .solve(&(-ind_times(&state.x_dot)))
        .ok_or_else(|| solve_failed(LagrangeJacobian::Dependent))?;
    for (k, &j) in DEP.iter().enumerate() {
        qd[j] = dep_rate[k];
    }
    for (k, &j) in IND.iter().enumerate() {
        qd[j] = state.x_dot[k];
    }

    // Γ_q q̈ = −c  ⇒  A_dep d̈ = −c − A_ind ẍ.
    let c = constraint_bias(model, &q, &qd);
    let mut qdd = Coordinates::zeros();
    let dep_acc = lu
        .solve(&(-c - ind_times(&state.x_ddot)))
        .ok_or_else(|| solve_failed(LagrangeJacobian::Dependent))?;
    for (k, &j) in DEP.iter().enumerate() {
        qdd[j] = dep_acc[k];
    }
    for (k, &j) in IND.iter().enumerate() {
        qdd[j] = state.x_ddot[k];
    }
    Ok(CoordinateState {
        q,
        q_dot: qd,
        q_ddot: qdd,
    })
}

/// E(ψ): ω = E ψ̇ (base frame), SPEC §3.3. Columns e_x, e_y, e_z'.
#[inline]
fn euler_rate_map(sx: f64, cx: f64, sy: f64, cy: f64) -> Matrix3<f64> {
    Matrix3::new(1.0, 0.0, sy, 0.0, cx, -sx * cy, 0.0, sx, cx * cy)
}

/// The constraint Jacobian Γ_q = ∂Γ/∂q (9×12) at q (module documentation, "Constraint
/// Jacobian"). Rows are in metres per unit of each coordinate.
pub fn constraint_jacobian(model: &Model, q: &Coordinates) -> ConstraintJacobian {
    let (sx, cx) = q[PSI].sin_cos();
    let (sy, cy) = q[PSI + 1].sin_cos();
    let rot = rotation(q);
    let e = euler_rate_map(sx, cx, sy, cy);
    let mut g = ConstraintJacobian::zeros();
    for i in 0..3 {
        let u = model.radial(i);
        let (st, ct) = q[THETA + i].sin_cos();
        let (sp, cp) = q[PHI + i].sin_cos();
        let r = rot * model.platform_joint(i);
        let d_theta = -model.l1() * Vector3::new(st * u.x, st * u.y, ct);
        let d_phi = -model.l2() * Vector3::new(sp * u.x, sp * u.y, cp);
        g.fixed_view_mut::<3, 1>(3 * i, THETA + i)
            .copy_from(&d_theta);
        g.fixed_view_mut::<3, 1>(3 * i, PHI + i).copy_from(&d_phi);
        g.fixed_view_mut::<3, 3>(3 * i, O7)
            .copy_from(&(-Matrix3::identity()));
        for k in 0..3 {
            g.fixed_view_mut::<3, 1>(3 * i, PSI + k)
                .copy_from(&r.cross(&e.column(k)));
        }
    }
    g
}

/// The velocity-quadratic term c = Γ̇_q q̇ (m/s², 9 components) at (q, q̇), so that
/// Γ̈ = Γ_q q̈ + c (module documentation).
pub fn constraint_bias(model: &Model, q: &Coordinates, q_dot: &Coordinates) -> SVector<f64, 9> {
    let (sx, cx) = q[PSI].sin_cos();
    let (sy, cy) = q[PSI + 1].sin_cos();
    let rot = rotation(q);
    let e = euler_rate_map(sx, cx, sy, cy);
    let psi_dot = Vector3::new(q_dot[PSI], q_dot[PSI + 1], q_dot[PSI + 2]);
    let omega = e * psi_dot;
    // Ė ψ̇ = ψ̇x ψ̇y ∂e_y/∂ψx + ψ̇z (ψ̇x ∂e_z'/∂ψx + ψ̇y ∂e_z'/∂ψy).
    let (dx, dy, dz) = (psi_dot.x, psi_dot.y, psi_dot.z);
    let e_dot_psi_dot = Vector3::new(0.0, -sx, cx) * (dx * dy)
        + (Vector3::new(0.0, -cx * cy, -sx * cy) * dx + Vector3::new(cy, sx * sy, -cx * sy) * dy)
            * dz;
    let mut c = SVector::<f64, 9>::zeros();
    for i in 0..3 {
        let u = model.radial(i);
        let (st, ct) = q[THETA + i].sin_cos();
        let (sp, cp) = q[PHI + i].sin_cos();
        let td2 = q_dot[THETA + i] * q_dot[THETA + i];
        let pd2 = q_dot[PHI + i] * q_dot[PHI + i];
        let r = rot * model.platform_joint(i);
        let leg = model.l1() * td2 * Vector3::new(-ct * u.x, -ct * u.y, st)
            + model.l2() * pd2 * Vector3::new(-cp * u.x, -cp * u.y, sp);
        let plat = -e_dot_psi_dot.cross(&r) - omega.cross(&omega.cross(&r));
        c.fixed_rows_mut::<3>(3 * i).copy_from(&(leg + plat));
    }
    c
}

/// The composite rigid body of platform and payload about O7.
#[derive(Debug, Clone, Copy)]
struct PlatformInertia {
    /// M = Σ m_k (kg).
    mass: f64,
    /// h = Σ m_k c_k (kg·m), first moment about O7 in uvw.
    first_moment: Vector3<f64>,
    /// J = Σ [I_k + m_k (|c_k|² 1 − c_k c_kᵀ)] (kg·m²), inertia about O7 in uvw.
    inertia: Matrix3<f64>,
}

fn platform_inertia(model: &Model) -> PlatformInertia {
    let mut out = PlatformInertia {
        mass: 0.0,
        first_moment: Vector3::zeros(),
        inertia: Matrix3::zeros(),
    };
    for b in model.platform_bodies() {
        let c = b.com_uvw();
        out.mass += b.mass;
        out.first_moment += c * b.mass;
        out.inertia +=
            b.inertia_uvw() + (Matrix3::identity() * c.norm_squared() - c * c.transpose()) * b.mass;
    }
    out
}

/// J_h = ∂(R h)/∂ψ = −R [h]× E_b (m·kg per rad): the rate of the base-frame first moment R h
/// is ω × R h = R (ω_b × h) = −R [h]× E_b ψ̇.
#[inline]
fn first_moment_jacobian(rot: &Matrix3<f64>, h: &Vector3<f64>, eb: &Matrix3<f64>) -> Matrix3<f64> {
    -rot * h.cross_matrix() * eb
}

/// Per-leg constants a = I1 + m1 d1² + m2 l1², c₂ = I2 + m2 d2², e = m2 l1 d2 (kg·m²) and the
/// gravity moments g (m1 d1 + m2 l1), g m2 d2 (N·m).
fn leg_constants(model: &Model) -> (f64, f64, f64, f64, f64) {
    let (ll, ul, l1, g) = (
        model.lower_link(),
        model.upper_link(),
        model.l1(),
        model.gravity(),
    );
    let mut a = ll.inertia + ll.mass * ll.com_distance.powi(2) + ul.mass * l1 * l1;
    if let Some(drive) = model.actuator() {
        // The rotor turns with θ: T_rotor = ½ N² J_m θ̇².
        a += drive.reflected_inertia();
    }
    let c2 = ul.inertia + ul.mass * ul.com_distance.powi(2);
    let e = ul.mass * l1 * ul.com_distance;
    let g_theta = g * (ll.mass * ll.com_distance + ul.mass * l1);
    let g_phi = g * ul.mass * ul.com_distance;
    (a, c2, e, g_theta, g_phi)
}

/// E_b(ψy, ψz) (ω_b = Rᵀω = E_b ψ̇) and its partial derivatives D_y, D_z.
fn body_rate_map(sy: f64, cy: f64, sz: f64, cz: f64) -> [Matrix3<f64>; 3] {
    let eb = Matrix3::new(cy * cz, sz, 0.0, -cy * sz, cz, 0.0, sy, 0.0, 1.0);
    let d_y = Matrix3::new(-sy * cz, 0.0, 0.0, sy * sz, 0.0, 0.0, cy, 0.0, 0.0);
    let d_z = Matrix3::new(-cy * sz, cz, 0.0, -cy * cz, -sz, 0.0, 0.0, 0.0, 0.0);
    [eb, d_y, d_z]
}

/// The mass matrix M(q) (12×12) of T = ½ q̇ᵀ M q̇ (kg, kg·m, kg·m²).
pub fn mass_matrix(model: &Model, q: &Coordinates) -> SMatrix<f64, 12, 12> {
    let (a, c2, e, _, _) = leg_constants(model);
    let pi = platform_inertia(model);
    let mut m = SMatrix::<f64, 12, 12>::zeros();
    for i in 0..3 {
        let m_tp = e * (q[THETA + i] - q[PHI + i]).cos();
        m[(THETA + i, THETA + i)] = a;
        m[(PHI + i, PHI + i)] = c2;
        m[(THETA + i, PHI + i)] = m_tp;
        m[(PHI + i, THETA + i)] = m_tp;
    }
    let (sy, cy) = q[PSI + 1].sin_cos();
    let (sz, cz) = q[PSI + 2].sin_cos();
    let [eb, _, _] = body_rate_map(sy, cy, sz, cz);
    let jw = first_moment_jacobian(&rotation(q), &pi.first_moment, &eb);
    let n = eb.transpose() * pi.inertia * eb;
    m.fixed_view_mut::<3, 3>(O7, O7)
        .copy_from(&(Matrix3::identity() * pi.mass));
    m.fixed_view_mut::<3, 3>(O7, PSI).copy_from(&jw);
    m.fixed_view_mut::<3, 3>(PSI, O7).copy_from(&jw.transpose());
    m.fixed_view_mut::<3, 3>(PSI, PSI).copy_from(&n);
    m
}

/// The left-hand sides of Lagrange's equations minus the external generalized force,
/// d/dt(∂T/∂q̇) − ∂T/∂q + ∂V/∂q − Q_F (N·m for θ, φ, ψ; N for O7), at (q, q̇, q̈): the
/// generalized force that the actuators and the constraints together must supply. Q_F is
/// the external force at O7 (on O7x, O7y, O7z). Valid for any q, q̇, q̈ (the constraints need
/// not hold).
pub fn equations_of_motion_lhs(
    model: &Model,
    q: &Coordinates,
    q_dot: &Coordinates,
    q_ddot: &Coordinates,
) -> Coordinates {
    let (a, c2, e, g_theta, g_phi) = leg_constants(model);
    let mut out = Coordinates::zeros();
    for i in 0..3 {
        let (th, ph) = (THETA + i, PHI + i);
        let (s_d, c_d) = (q[th] - q[ph]).sin_cos();
        // θ: a θ̈ + e cos Δ φ̈ + e sin Δ φ̇² − g (m1 d1 + m2 l1) cos θ
        out[th] = a * q_ddot[th] + e * c_d * q_ddot[ph] + e * s_d * q_dot[ph] * q_dot[ph]
            - g_theta * q[th].cos();
        // φ: c₂ φ̈ + e cos Δ θ̈ − e sin Δ θ̇² − g m2 d2 cos φ
        out[ph] = c2 * q_ddot[ph] + e * c_d * q_ddot[th]
            - e * s_d * q_dot[th] * q_dot[th]
            - g_phi * q[ph].cos();
    }

    let pi = platform_inertia(model);
    let (sy, cy) = q[PSI + 1].sin_cos();
    let (sz, cz) = q[PSI + 2].sin_cos();
    let o7_dd = q_ddot.fixed_rows::<3>(O7).into_owned();
    let psi_d = q_dot.fixed_rows::<3>(PSI).into_owned();
    let psi_dd = q_ddot.fixed_rows::<3>(PSI).into_owned();

    // (R h)¨ = α × R h + ω × (ω × R h), ω = R E_b ψ̇, α = R (E_b ψ̈ + Ė_b ψ̇).
    let [eb, d_y, d_z] = body_rate_map(sy, cy, sz, cz);
    let eb_dot = d_y * psi_d.y + d_z * psi_d.z;
    let rot = rotation(q);
    let rh = rot * pi.first_moment;
    let omega = rot * (eb * psi_d);
    let alpha = rot * (eb * psi_dd + eb_dot * psi_d);
    let rh_dd = alpha.cross(&rh) + omega.cross(&omega.cross(&rh));
    let jh = first_moment_jacobian(&rot, &pi.first_moment, &eb);

    // O7: M Ö7 + (R h)¨ + ∂V/∂O7 − F, ∂V/∂O7 = (0, 0, M g).
    let g = model.gravity();
    let f = model.external_force();
    let o7_eq = o7_dd * pi.mass + rh_dd + Vector3::new(0.0, 0.0, pi.mass * g) - f;

    // ψ: N ψ̈ + (Ė_b e_j − D_j ψ̇)·(J ω_b) + (E_bᵀ J Ė_b ψ̇)_j + J_hᵀ Ö7 + ∂V/∂ψ, where the
    // coupling ½·2 Ȯ7ᵀ J_h ψ̇ contributes J_hᵀ Ö7 only (its other terms cancel) and
    // ∂V/∂ψ = g J_hᵀ ẑ.
    let jm = pi.inertia;
    let j_omega_b = jm * (eb * psi_d);
    let n = eb.transpose() * jm * eb;
    let d_psi = [Vector3::zeros(), d_y * psi_d, d_z * psi_d];
    let second = eb.transpose() * (jm * (eb_dot * psi_d));
    let grad_v = jh.row(2).transpose() * g;
    let coupling = jh.transpose() * o7_dd;
    let psi_eq = n * psi_dd
        + Vector3::from_fn(|j, _| (eb_dot.column(j) - d_psi[j]).dot(&j_omega_b))
        + second
        + coupling
        + grad_v;

    out.fixed_rows_mut::<3>(O7).copy_from(&o7_eq);
    out.fixed_rows_mut::<3>(PSI).copy_from(&psi_eq);
    out
}

#[inline]
fn rotation(q: &Coordinates) -> Matrix3<f64> {
    let r = rotation_xyz(q[PSI], q[PSI + 1], q[PSI + 2]);
    Matrix3::from_fn(|j, k| r[j][k])
}

fn solve_failed(jacobian: LagrangeJacobian) -> KinematicsError {
    KinematicsError::singular(SingularCause::JacobianSolve { jacobian })
}

/// Rejects an LU factor whose smallest pivot is below [`PIVOT_RATIO_TOL`] times the largest.
fn check_pivots(u: &SMatrix<f64, 9, 9>, jacobian: LagrangeJacobian) -> Result<(), KinematicsError> {
    let d = u.diagonal();
    let (lo, hi) = d.iter().fold((f64::INFINITY, 0.0f64), |(lo, hi), &x| {
        (lo.min(x.abs()), hi.max(x.abs()))
    });
    let ratio = lo / hi;
    if ratio.is_finite() && ratio >= PIVOT_RATIO_TOL {
        Ok(())
    } else {
        Err(KinematicsError::singular(SingularCause::PivotRatio {
            jacobian,
            ratio,
        }))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kinematics::inverse::WorkingMode;

    #[test]
    fn level_pose_at_rest_is_symmetric() {
        let m = Model::default().with_external_load(None).unwrap();
        let s = solve(
            &m,
            &TaskState::at_rest(Vector3::new(1.0, 0.0, 0.0), WorkingMode::OOO),
        )
        .unwrap();
        assert!((s.tau[0] - s.tau[1]).abs() < 1e-9 * s.tau[0].abs());
        assert!((s.tau[0] - s.tau[2]).abs() < 1e-9 * s.tau[0].abs());
        let weight = (35.87 + 50.0) * 9.81;
        let fz: f64 = s.sphere_forces.iter().map(|f| f.z).sum();
        assert!((fz - weight).abs() < 1e-9 * weight, "{fz} vs {weight}");
    }

    #[test]
    fn constraints_hold_at_solved_coordinates() {
        let m = Model::default();
        let state = TaskState {
            x: Vector3::new(0.9, -0.17, 0.26),
            x_dot: Vector3::new(0.1, 0.3, -0.2),
            x_ddot: Vector3::new(-0.5, 1.0, 0.4),
            mode: WorkingMode::OOO,
        };
        let cs = coordinates(&m, &state).unwrap();
        let g = constraint_jacobian(&m, &cs.q);
        assert!((g * cs.q_dot).norm() < 1e-14);
        let c = constraint_bias(&m, &cs.q, &cs.q_dot);
        assert!((g * cs.q_ddot + c).norm() < 1e-13);
    }
}
