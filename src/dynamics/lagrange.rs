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

pub mod reference;

use nalgebra::{Matrix3, SMatrix, SVector, Vector3};

use super::energy::{O7, PHI, PSI, THETA};
use super::error::{DynamicsError, DynamicsSingularCause, LagrangeJacobian};
use super::TaskState;
use crate::kinematics::inverse::{solve_legs_cos_sin, JointCosSin};
use crate::model::{Model, LEG_DIRECTIONS};
use crate::pose::{rotation_xyz, Pose};
use crate::state::{CoordinateRates, MechanismState};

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

/// Inverse dynamics by Lagrange's equations: the actuator torques τ (N·m) for a task state
/// (SPEC §4). Same signature as every other inverse-dynamics method of [`crate::dynamics`].
pub fn inverse_dynamics(model: &Model, state: &TaskState) -> Result<Vector3<f64>, DynamicsError> {
    let consts = LagrangeConstants::new(model);
    match solve_fast(model, &consts, state) {
        Some((_, sol)) => Ok(sol.tau),
        None => reference::solve(model, state).map(|s| s.tau),
    }
}

/// Inverse dynamics by Lagrange's equations with multipliers: torques, multipliers, sphere
/// forces and the generalized coordinates used (see the module documentation).
///
/// The twelve-coordinate equations are solved in their block structure (see "Structured
/// solves" below): the dependent rates from one 3×3 system and a 2×2 projection per leg, the
/// multipliers from one 6×6 system, with the cosines and sines of the joint angles from the
/// trigonometry-free inverse kinematics. Within [`FAST_MARGIN`] of a singularity, and for
/// every error, the direct form [`reference::solve`] is used instead (it applies
/// [`PIVOT_RATIO_TOL`] and names the error).
///
/// # Structured solves
///
/// With the joint axis a_i (⊥ the leg plane), n_i = r_i × a_i and e_k the columns of E, the
/// component of leg i's loop closure along a_i involves only the platform:
/// a_i·Ȯ7 + (E ψ̇)·n_i = 0 and a_i·Ö7 + (E ψ̈)·n_i = a_i·c_i, one 3×3 system in (O7x, O7y,
/// ψz) for both. In the leg plane, l1 θ̇ e′(θ) + l2 φ̇ e′(φ) = Ȯ7 + ω × r_i projected on e(φ)
/// and e′(φ) gives θ̇ and φ̇ (as in [`crate::kinematics::velocity`], eq. V5), and the same
/// with l1 θ̈ e′(θ) + l2 φ̈ e′(φ) = Ö7 − r_i × (E ψ̈) − c_i for the accelerations.
///
/// The φ_i equation of Γ_Pᵀ λ = (LHS − Q)_P fixes λ_i's component along e′(φ_i):
/// λ_i = μ_i e(φ_i) + (R_φi / l2) e′(φ_i) + ν_i a_i. The O7 and ψ equations,
/// −Σ λ_i = R_O7 and Σ_i (r_i × e_k)·λ_i = R_ψk, are then six equations in (μ, ν).
pub fn solve(model: &Model, state: &TaskState) -> Result<LagrangeSolution, DynamicsError> {
    let consts = LagrangeConstants::new(model);
    match solve_fast(model, &consts, state) {
        Some((joints, sol)) => {
            let joints = joints.configuration();
            let mut sol = sol;
            for i in 0..3 {
                sol.q[THETA + i] = joints.theta[i];
                sol.q[PHI + i] = joints.phi[i];
            }
            Ok(sol)
        }
        None => reference::solve(model, state),
    }
}

/// The mechanism state of a task state: the pose of the pose constraints, the joint angles
/// of the inverse kinematics of `state.mode`, and the rates and accelerations of every
/// coordinate, from Γ_q q̇ = 0 and Γ_q q̈ = −(Γ̇_q q̇) with the independent components
/// (O7z, ψx, ψy) given by ẋ and ẍ (structured as in [`solve`]; [`reference::coordinates`]
/// near a singularity and for every error).
pub fn coordinates(model: &Model, state: &TaskState) -> Result<MechanismState, DynamicsError> {
    let Some((pose, joints, trig)) = fast_configuration(model, state) else {
        return reference::coordinates(model, state);
    };
    let Some((rate, acceleration)) = rates(model, &trig, &state.x_dot, &state.x_ddot) else {
        return reference::coordinates(model, state);
    };
    Ok(MechanismState {
        pose,
        joints: joints.configuration(),
        rate,
        acceleration,
    })
}

/// The twelve-vectors q, q̇, q̈ (indices of [`super::energy`]) of a mechanism state.
pub fn generalized(state: &MechanismState) -> [Coordinates; 3] {
    let p = &state.pose;
    let j = &state.joints;
    let mut q = Coordinates::zeros();
    for i in 0..3 {
        q[THETA + i] = j.theta[i];
        q[PHI + i] = j.phi[i];
        q[O7 + i] = p.o7[i];
    }
    q[PSI] = p.psi_x;
    q[PSI + 1] = p.psi_y;
    q[PSI + 2] = p.psi_z();
    [
        q,
        rates_vector(&state.rate),
        rates_vector(&state.acceleration),
    ]
}

/// The twelve-vector q̇ (or q̈) of the rates (or accelerations) of every coordinate.
fn rates_vector(r: &CoordinateRates) -> Coordinates {
    let mut v = Coordinates::zeros();
    for i in 0..3 {
        v[THETA + i] = r.theta[i];
        v[PHI + i] = r.phi[i];
        v[O7 + i] = r.o7[i];
        v[PSI + i] = r.psi[i];
    }
    v
}

/// Below this |sin(φ_i − θ_i)|, this ratio of the smallest to the largest pivot of the 6×6
/// multiplier system, or this |det| of the 3×3 dependent-rate system (m), the structured
/// solves of [`solve`] hand the state to [`reference::solve`].
pub const FAST_MARGIN: f64 = 1e-6;

/// The model's constants of the Lagrange equations, formed once per model: the per-leg
/// inertias and gravity moments and the composite platform body.
#[derive(Debug, Clone, Copy)]
pub struct LagrangeConstants {
    /// a, c₂, e (kg·m²) and the gravity moments g (m1 d1 + m2 l1), g m2 d2 (N·m).
    leg: (f64, f64, f64, f64, f64),
    platform: PlatformInertia,
}

impl LagrangeConstants {
    /// The constants of `model`.
    pub fn new(model: &Model) -> LagrangeConstants {
        LagrangeConstants {
            leg: leg_constants(model),
            platform: platform_inertia(model),
        }
    }
}

/// Inverse dynamics by Lagrange's equations of a mechanism state whose rates and
/// accelerations are already known (e.g. from [`crate::kinematics::velocity::KinematicState`]),
/// so that the kinematics is shared with another method: the left-hand sides and the
/// multipliers only. `joints` are the cosines and sines of `state.joints`. Falls back to
/// [`reference::solve`] of `task` as [`solve`] does. The q, q̇, q̈ of the solution are
/// those of `state`.
pub fn solve_state(
    model: &Model,
    consts: &LagrangeConstants,
    state: &MechanismState,
    joints: &JointCosSin,
    task: &TaskState,
) -> Result<LagrangeSolution, DynamicsError> {
    let p = &state.pose;
    // The pose's stored sine–cosine pairs: the bits of `psi_x.sin_cos()`, `psi_y.sin_cos()`.
    let [psi_x, psi_y] = p.psi_sin_cos();
    let trig = Trig::new(model, p, psi_x, psi_y, joints);
    let fast = (min_elbow_sine(&trig) >= FAST_MARGIN)
        .then(|| multipliers(model, consts, &trig, &state.rate, &state.acceleration))
        .flatten();
    match fast {
        Some((tau, lambda)) => {
            let [q, q_dot, q_ddot] = generalized(state);
            Ok(solution(tau, lambda, q, q_dot, q_ddot))
        }
        None => reference::solve(model, task),
    }
}

/// The cosines and sines of one configuration and the platform's geometry.
#[derive(Debug, Clone, Copy)]
struct Trig {
    /// cos θ_i, sin θ_i, cos φ_i, sin φ_i.
    ct: [f64; 3],
    st: [f64; 3],
    cp: [f64; 3],
    sp: [f64; 3],
    /// sin, cos of ψx, ψy, ψz.
    sx: f64,
    cx: f64,
    sy: f64,
    cy: f64,
    sz: f64,
    cz: f64,
    /// R (platform to base).
    rot: Matrix3<f64>,
    /// r_i = R·(p cos α_i, p sin α_i, 0) (m, base frame).
    r: [Vector3<f64>; 3],
}

impl Trig {
    /// Inlined into both callers: left to the compiler, whether it is depends on how the
    /// crate is split into code-generation units.
    #[inline(always)]
    fn new(
        model: &Model,
        pose: &Pose,
        (sx, cx): (f64, f64),
        (sy, cy): (f64, f64),
        joints: &JointCosSin,
    ) -> Trig {
        // ψz from tan ψz = −sin ψx sin ψy / (cos ψx + cos ψy), |ψz| < 90° (SPEC §2.2).
        let tan_z = -(sx * sy) / (cx + cy);
        let cz = 1.0 / (1.0 + tan_z * tan_z).sqrt();
        let rot = pose.rotation;
        Trig {
            ct: joints.cos_theta,
            st: joints.sin_theta,
            cp: joints.cos_phi,
            sp: joints.sin_phi,
            sx,
            cx,
            sy,
            cy,
            sz: tan_z * cz,
            cz,
            rot,
            // Written out: `array::from_fn` of the closure is not always inlined.
            r: [
                rot * model.platform_joint(0),
                rot * model.platform_joint(1),
                rot * model.platform_joint(2),
            ],
        }
    }

    /// The columns e_x, e_y, e_z' of E(ψ) (ω = E ψ̇).
    #[inline]
    fn euler_columns(&self) -> [Vector3<f64>; 3] {
        [
            Vector3::x(),
            Vector3::new(0.0, self.cx, self.sx),
            Vector3::new(self.sy, -self.sx * self.cy, self.cx * self.cy),
        ]
    }

    /// sin(φ_i − θ_i), cos(φ_i − θ_i).
    #[inline]
    fn elbow(&self, i: usize) -> (f64, f64) {
        (
            self.sp[i] * self.ct[i] - self.cp[i] * self.st[i],
            self.cp[i] * self.ct[i] + self.sp[i] * self.st[i],
        )
    }

    /// e(θ_i), e′(θ_i), e(φ_i), e′(φ_i) and the joint axis a_i (base frame).
    #[inline]
    fn leg_frame(&self, i: usize) -> [Vector3<f64>; 5] {
        let (c, s) = LEG_DIRECTIONS[i];
        let (ct, st, cp, sp) = (self.ct[i], self.st[i], self.cp[i], self.sp[i]);
        [
            Vector3::new(ct * c, ct * s, -st),
            Vector3::new(-st * c, -st * s, -ct),
            Vector3::new(cp * c, cp * s, -sp),
            Vector3::new(-sp * c, -sp * s, -cp),
            Vector3::new(-s, c, 0.0),
        ]
    }
}

fn min_elbow_sine(trig: &Trig) -> f64 {
    (0..3).fold(f64::INFINITY, |m, i| m.min(trig.elbow(i).0.abs()))
}

/// The pose, the joints' cosines and sines and the trigonometry of a task state, or `None`
/// for anything the reference must decide (non-finite input, a tilt or leg out of range,
/// within [`FAST_MARGIN`] of a leg singularity).
fn fast_configuration(model: &Model, state: &TaskState) -> Option<(Pose, JointCosSin, Trig)> {
    let all_finite = state
        .x
        .iter()
        .chain(&state.x_dot)
        .chain(&state.x_ddot)
        .all(|v| v.is_finite());
    if !all_finite {
        return None;
    }
    let (psi_x, psi_y) = (state.x[1], state.x[2]);
    let (sx, cx) = psi_x.sin_cos();
    let (sy, cy) = psi_y.sin_cos();
    // The check of `Pose::new`, on the same cosines.
    let sum = cx + cy;
    if sum <= 1e-9 {
        return None;
    }
    let pose = Pose::from_sin_cos(model, state.x[0], (psi_x, (sx, cx)), (psi_y, (sy, cy)), sum);
    let legs = solve_legs_cos_sin(model, &pose).ok()?;
    let joints = JointCosSin::of_mode(&legs, state.mode);
    let trig = Trig::new(model, &pose, (sx, cx), (sy, cy), &joints);
    (min_elbow_sine(&trig) >= FAST_MARGIN).then_some((pose, joints, trig))
}

/// The fast path of [`solve`]; `None` where [`reference::solve`] must decide.
#[inline]
fn solve_fast(
    model: &Model,
    consts: &LagrangeConstants,
    state: &TaskState,
) -> Option<(JointCosSin, LagrangeSolution)> {
    let (pose, joints, trig) = fast_configuration(model, state)?;
    let (rate, acc) = rates(model, &trig, &state.x_dot, &state.x_ddot)?;
    let (tau, lambda) = multipliers(model, consts, &trig, &rate, &acc)?;
    // q: the angles θ, φ are filled in by `solve` only (atan2); τ needs none.
    let mut q = Coordinates::zeros();
    for k in 0..3 {
        q[O7 + k] = pose.o7[k];
    }
    q[PSI] = pose.psi_x;
    q[PSI + 1] = pose.psi_y;
    q[PSI + 2] = pose.psi_z();
    let (q_dot, q_ddot) = (rates_vector(&rate), rates_vector(&acc));
    Some((joints, solution(tau, lambda, q, q_dot, q_ddot)))
}

fn solution(
    tau: Vector3<f64>,
    lambda: SVector<f64, 9>,
    q: Coordinates,
    q_dot: Coordinates,
    q_ddot: Coordinates,
) -> LagrangeSolution {
    LagrangeSolution {
        tau,
        lambda,
        sphere_forces: std::array::from_fn(|i| -lambda.fixed_rows::<3>(3 * i).into_owned()),
        q,
        q_dot,
        q_ddot,
    }
}

/// The rates and accelerations of every coordinate from ẋ and ẍ by the structured solves of
/// [`solve`]; `None` if the 3×3 dependent system is within [`FAST_MARGIN`] of singular.
#[inline]
fn rates(
    model: &Model,
    trig: &Trig,
    x_dot: &Vector3<f64>,
    x_ddot: &Vector3<f64>,
) -> Option<(CoordinateRates, CoordinateRates)> {
    let (l1, l2) = (model.l1(), model.l2());
    let [ex, ey, ez] = trig.euler_columns();
    // Rows (a_ix, a_iy, e_z'·n_i) of the 3×3 system and the independent parts e_x·n_i,
    // e_y·n_i (a_iz = 0, so Ȯ7z does not enter).
    let mut m = Matrix3::zeros();
    let mut ind = [(0.0, 0.0); 3];
    for i in 0..3 {
        let (c, s) = LEG_DIRECTIONS[i];
        let n = trig.r[i].cross(&Vector3::new(-s, c, 0.0));
        m[(i, 0)] = -s;
        m[(i, 1)] = c;
        m[(i, 2)] = ez.dot(&n);
        ind[i] = (ex.dot(&n), ey.dot(&n));
    }
    let det = m.determinant().abs();
    if det.is_nan() || det < FAST_MARGIN {
        return None;
    }
    let m_inv = m.try_inverse()?;
    let legs = |o7: Vector3<f64>, psi: Vector3<f64>, w: &dyn Fn(usize) -> Vector3<f64>| {
        let mut out = CoordinateRates {
            theta: [0.0; 3],
            phi: [0.0; 3],
            o7,
            psi,
        };
        for i in 0..3 {
            let [_, _, e_phi, de_phi, _] = trig.leg_frame(i);
            let (sin_pt, cos_pt) = trig.elbow(i);
            let wi = w(i);
            let t = e_phi.dot(&wi) / (l1 * sin_pt);
            out.theta[i] = t;
            out.phi[i] = (de_phi.dot(&wi) - l1 * cos_pt * t) / l2;
        }
        out
    };

    // Rates: a_i·Ȯ7 + (E ψ̇)·n_i = 0.
    let b = Vector3::from_fn(|i, _| -(ind[i].0 * x_dot.y + ind[i].1 * x_dot.z));
    let d = m_inv * b;
    let o7_dot = Vector3::new(d.x, d.y, x_dot.x);
    let psi_dot = Vector3::new(x_dot.y, x_dot.z, d.z);
    let omega = ex * psi_dot.x + ey * psi_dot.y + ez * psi_dot.z;
    let rate = legs(o7_dot, psi_dot, &|i| o7_dot + omega.cross(&trig.r[i]));

    // The velocity-quadratic term c_i (module documentation).
    let (sx, cx, sy, cy) = (trig.sx, trig.cx, trig.sy, trig.cy);
    let (dx, dy, dz) = (psi_dot.x, psi_dot.y, psi_dot.z);
    let e_dot_psi_dot = Vector3::new(0.0, -sx, cx) * (dx * dy)
        + (Vector3::new(0.0, -cx * cy, -sx * cy) * dx + Vector3::new(cy, sx * sy, -cx * sy) * dy)
            * dz;
    let c_leg = |i: usize| {
        let (cs, sn) = LEG_DIRECTIONS[i];
        let (ct, st, cp, sp) = (trig.ct[i], trig.st[i], trig.cp[i], trig.sp[i]);
        let td2 = rate.theta[i] * rate.theta[i];
        let pd2 = rate.phi[i] * rate.phi[i];
        let r = &trig.r[i];
        let leg = Vector3::new(-ct * cs, -ct * sn, st) * (l1 * td2)
            + Vector3::new(-cp * cs, -cp * sn, sp) * (l2 * pd2);
        leg - e_dot_psi_dot.cross(r) - omega.cross(&omega.cross(r))
    };
    // Written out: `array::from_fn` of the closure is not always inlined.
    let c: [Vector3<f64>; 3] = [c_leg(0), c_leg(1), c_leg(2)];

    // Accelerations: a_i·Ö7 + (E ψ̈)·n_i = a_i·c_i.
    let b = Vector3::from_fn(|i, _| {
        let (cs, sn) = LEG_DIRECTIONS[i];
        -sn * c[i].x + cs * c[i].y - (ind[i].0 * x_ddot.y + ind[i].1 * x_ddot.z)
    });
    let d = m_inv * b;
    let o7_ddot = Vector3::new(d.x, d.y, x_ddot.x);
    let psi_ddot = Vector3::new(x_ddot.y, x_ddot.z, d.z);
    let e_psi_ddot = ex * psi_ddot.x + ey * psi_ddot.y + ez * psi_ddot.z;
    let acc = legs(o7_ddot, psi_ddot, &|i| {
        o7_ddot - trig.r[i].cross(&e_psi_ddot) - c[i]
    });
    let mut all = rate
        .theta
        .iter()
        .chain(&rate.phi)
        .chain(&acc.theta)
        .chain(&acc.phi);
    all.all(|v| v.is_finite()).then_some((rate, acc))
}

/// The torques and multipliers from the left-hand sides of a mechanism state (structured
/// solve of [`solve`]); `None` if the 6×6 system is within [`FAST_MARGIN`] of singular.
#[inline]
fn multipliers(
    model: &Model,
    consts: &LagrangeConstants,
    trig: &Trig,
    rate: &CoordinateRates,
    acc: &CoordinateRates,
) -> Option<(Vector3<f64>, SVector<f64, 9>)> {
    let (l1, l2) = (model.l1(), model.l2());
    let (legs_lhs, o7_eq, psi_eq) = lhs_structured(model, consts, trig, rate, acc);
    let e_cols = trig.euler_columns();

    // Columns (e(φ_i); [e_k·(e(φ_i) × r_i)]_k) for μ_i and (a_i; [e_k·(a_i × r_i)]_k) for ν_i;
    // right-hand sides −R_O7 − Σ k_i and R_ψk − Σ_i e_k·(k_i × r_i), k_i = (R_φi/l2) e′(φ_i).
    let mut a = [[0.0f64; 7]; 6];
    let mut force = -o7_eq;
    let mut moment = psi_eq;
    let mut known = [Vector3::zeros(); 3];
    let mut frames = [[Vector3::zeros(); 5]; 3];
    for i in 0..3 {
        let f = trig.leg_frame(i);
        let k = f[3] * (legs_lhs[i].1 / l2);
        let r = &trig.r[i];
        force -= k;
        let kr = k.cross(r);
        let er = f[2].cross(r);
        let ar = f[4].cross(r);
        for row in 0..3 {
            a[row][i] = f[2][row];
            a[row][3 + i] = f[4][row];
            a[3 + row][i] = e_cols[row].dot(&er);
            a[3 + row][3 + i] = e_cols[row].dot(&ar);
            moment[row] -= e_cols[row].dot(&kr);
        }
        known[i] = k;
        frames[i] = f;
    }
    for row in 0..3 {
        a[row][6] = force[row];
        a[3 + row][6] = moment[row];
    }
    let x = solve6(&mut a)?;
    let mut lambda = SVector::<f64, 9>::zeros();
    let mut tau = Vector3::zeros();
    for i in 0..3 {
        let [_, de_theta, e_phi, _, axis] = frames[i];
        let li = e_phi * x[i] + known[i] + axis * x[3 + i];
        lambda.fixed_rows_mut::<3>(3 * i).copy_from(&li);
        // τ_i = LHS_θi − (∂Γ_i/∂θ_i)·λ_i, ∂Γ_i/∂θ_i = l1 e′(θ_i).
        tau[i] = legs_lhs[i].0 - l1 * de_theta.dot(&li);
    }
    if let Some(drive) = model.actuator() {
        for i in 0..3 {
            tau[i] += drive.friction_torque(rate.theta[i]);
        }
    }
    (tau.iter().all(|v| v.is_finite())).then_some((tau, lambda))
}

/// Gaussian elimination with partial pivoting of the augmented 6×7 system; `None` if the
/// ratio of the smallest to the largest pivot is below [`FAST_MARGIN`]. Each elimination step
/// has its bounds fixed at compile time ([`eliminate`]), so that it unrolls; the operations
/// and their order per entry are those of [`solve6_reference`] (a test compares the two bit
/// for bit).
#[inline]
fn solve6(a: &mut [[f64; 7]; 6]) -> Option<[f64; 6]> {
    let (mut lo, mut hi) = (f64::INFINITY, 0.0f64);
    eliminate::<0>(a, &mut lo, &mut hi);
    eliminate::<1>(a, &mut lo, &mut hi);
    eliminate::<2>(a, &mut lo, &mut hi);
    eliminate::<3>(a, &mut lo, &mut hi);
    eliminate::<4>(a, &mut lo, &mut hi);
    eliminate::<5>(a, &mut lo, &mut hi);
    back_substitute6(a, lo, hi)
}

/// The solution of the eliminated system `a` (upper triangular in its first six columns),
/// `None` if the smallest pivot `lo` is below [`FAST_MARGIN`] times the largest `hi`.
#[inline(always)]
fn back_substitute6(a: &[[f64; 7]; 6], lo: f64, hi: f64) -> Option<[f64; 6]> {
    if lo.is_nan() || lo < FAST_MARGIN * hi {
        return None;
    }
    let mut x = [0.0; 6];
    for k in (0..6).rev() {
        let s = (k + 1..6).fold(a[k][6], |s, j| s - a[k][j] * x[j]);
        x[k] = s / a[k][k];
    }
    Some(x)
}

/// Step `K` of [`solve6`]: the pivot of column `K` (the last largest |a_iK|, i ≥ K, as
/// `max_by` picks it), the row swap, the pivot range and the elimination below it.
#[inline(always)]
fn eliminate<const K: usize>(a: &mut [[f64; 7]; 6], lo: &mut f64, hi: &mut f64) {
    let mut p = K;
    for i in K + 1..6 {
        // `max_by` keeps the later of equal elements.
        if a[i][K].abs().total_cmp(&a[p][K].abs()).is_ge() {
            p = i;
        }
    }
    a.swap(K, p);
    let pivot = a[K][K];
    *lo = lo.min(pivot.abs());
    *hi = hi.max(pivot.abs());
    let row_k = a[K];
    for row in a.iter_mut().skip(K + 1) {
        let f = row[K] / pivot;
        for j in K + 1..7 {
            row[j] -= f * row_k[j];
        }
    }
}

/// [`solve6`] with the loops of run-time bounds (the kept reference).
#[cfg(test)]
fn solve6_reference(a: &mut [[f64; 7]; 6]) -> Option<[f64; 6]> {
    let (mut lo, mut hi) = (f64::INFINITY, 0.0f64);
    for k in 0..6 {
        let p = (k..6)
            .max_by(|&i, &j| a[i][k].abs().total_cmp(&a[j][k].abs()))
            .unwrap_or(k);
        a.swap(k, p);
        let pivot = a[k][k];
        lo = lo.min(pivot.abs());
        hi = hi.max(pivot.abs());
        for i in k + 1..6 {
            let f = a[i][k] / pivot;
            let row_k = a[k];
            for (aij, akj) in a[i][k + 1..].iter_mut().zip(&row_k[k + 1..]) {
                *aij -= f * akj;
            }
        }
    }
    back_substitute6(a, lo, hi)
}

/// The left-hand sides minus Q_F of [`equations_of_motion_lhs`] from cosines and sines:
/// per leg (θ_i, φ_i), and the O7 and ψ equations.
#[inline]
fn lhs_structured(
    model: &Model,
    consts: &LagrangeConstants,
    trig: &Trig,
    rate: &CoordinateRates,
    acc: &CoordinateRates,
) -> ([(f64, f64); 3], Vector3<f64>, Vector3<f64>) {
    let (a, c2, e, g_theta, g_phi) = consts.leg;
    let legs = std::array::from_fn(|i| {
        // sin, cos of Δ = θ − φ.
        let (s_pt, c_d) = trig.elbow(i);
        let s_d = -s_pt;
        let (td, pd) = (rate.theta[i], rate.phi[i]);
        let (tdd, pdd) = (acc.theta[i], acc.phi[i]);
        (
            a * tdd + e * c_d * pdd + e * s_d * pd * pd - g_theta * trig.ct[i],
            c2 * pdd + e * c_d * tdd - e * s_d * td * td - g_phi * trig.cp[i],
        )
    });

    // In the body frame: ω_b = E_b ψ̇, α_b = E_b ψ̈ + Ė_b ψ̇; (R h)¨ = R (α_b × h + ω_b ×
    // (ω_b × h)); J_hᵀ v = E_bᵀ (h × Rᵀ v), so J_hᵀ Ö7 + g J_hᵀ ẑ = E_bᵀ (h × Rᵀ (Ö7 + g ẑ)).
    let pi = &consts.platform;
    let g = model.gravity();
    let [eb, d_y, d_z] = body_rate_map(trig.sy, trig.cy, trig.sz, trig.cz);
    let psi_d = rate.psi;
    let eb_dot = d_y * psi_d.y + d_z * psi_d.z;
    let omega_b = eb * psi_d;
    let alpha_b = eb * acc.psi + eb_dot * psi_d;
    let h = &pi.first_moment;
    let rh_dd_b = alpha_b.cross(h) + omega_b.cross(&omega_b.cross(h));
    let o7_eq = acc.o7 * pi.mass + trig.rot * rh_dd_b + Vector3::new(0.0, 0.0, pi.mass * g)
        - model.external_force();
    let j_omega_b = pi.inertia * omega_b;
    let d_psi = [Vector3::zeros(), d_y * psi_d, d_z * psi_d];
    let lin = trig.rot.transpose() * (acc.o7 + Vector3::new(0.0, 0.0, g));
    let psi_eq = eb.transpose() * (pi.inertia * alpha_b + h.cross(&lin))
        + Vector3::from_fn(|j, _| (eb_dot.column(j) - d_psi[j]).dot(&j_omega_b));
    (legs, o7_eq, psi_eq)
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

fn solve_failed(jacobian: LagrangeJacobian) -> DynamicsError {
    DynamicsError::singular(DynamicsSingularCause::JacobianSolve { jacobian })
}

/// Rejects an LU factor whose smallest pivot is below [`PIVOT_RATIO_TOL`] times the largest.
fn check_pivots(u: &SMatrix<f64, 9, 9>, jacobian: LagrangeJacobian) -> Result<(), DynamicsError> {
    let d = u.diagonal();
    let (lo, hi) = d.iter().fold((f64::INFINITY, 0.0f64), |(lo, hi), &x| {
        (lo.min(x.abs()), hi.max(x.abs()))
    });
    let ratio = lo / hi;
    if ratio.is_finite() && ratio >= PIVOT_RATIO_TOL {
        Ok(())
    } else {
        Err(DynamicsError::singular(DynamicsSingularCause::PivotRatio {
            jacobian,
            ratio,
        }))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The unrolled elimination against the kept loops, bit for bit: random systems, ties of
    /// pivots (equal magnitudes of either sign), zeros, near-singular and singular systems.
    #[test]
    fn unrolled_elimination_equals_its_reference_bit_for_bit() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0x5eed_6e11);
        let mut next = || rng.random_range(-1.0..1.0);
        let (mut solved, mut refused) = (0, 0);
        for case in 0..20_000 {
            let mut a = [[0.0f64; 7]; 6];
            for row in a.iter_mut() {
                for v in row.iter_mut() {
                    *v = next();
                }
            }
            match case % 5 {
                // Ties: entries of equal magnitude, either sign, in the pivot columns.
                1 => {
                    for row in a.iter_mut() {
                        for v in row.iter_mut().take(6) {
                            *v = (*v * 3.0).round() * 0.5;
                        }
                    }
                }
                // A near-singular system: row 5 close to a combination of rows 0 and 1.
                2 => {
                    let eps = 10f64.powf(-12.0 * next().abs());
                    let (r0, r1) = (a[0], a[1]);
                    for (j, v) in a[5].iter_mut().enumerate() {
                        *v = r0[j] - 2.0 * r1[j] + eps * *v;
                    }
                }
                // Exact zeros and a zero column.
                3 => {
                    for row in a.iter_mut() {
                        row[2] = 0.0;
                        if next() > 0.0 {
                            row[4] = 0.0;
                        }
                    }
                }
                // Very different scales per row.
                4 => {
                    for row in a.iter_mut() {
                        let s = 10f64.powf(8.0 * next());
                        for v in row.iter_mut() {
                            *v *= s;
                        }
                    }
                }
                _ => {}
            }
            let (mut fast, mut kept) = (a, a);
            let (x, y) = (solve6(&mut fast), solve6_reference(&mut kept));
            let bits = |v: Option<[f64; 6]>| v.map(|v| v.map(f64::to_bits));
            assert_eq!(bits(x), bits(y), "case {case}");
            for (r, q) in fast.iter().zip(&kept) {
                assert_eq!(r.map(f64::to_bits), q.map(f64::to_bits), "case {case}");
            }
            if x.is_some() {
                solved += 1;
            } else {
                refused += 1;
            }
        }
        // Both outcomes are exercised.
        assert!(solved > 5_000 && refused > 500, "{solved} {refused}");
    }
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
        for cs in [
            coordinates(&m, &state).unwrap(),
            reference::coordinates(&m, &state).unwrap(),
        ] {
            let [q, q_dot, q_ddot] = generalized(&cs);
            let g = constraint_jacobian(&m, &q);
            assert!((g * q_dot).norm() < 1e-14);
            let c = constraint_bias(&m, &q, &q_dot);
            assert!((g * q_ddot + c).norm() < 1e-13);
        }
    }
}
