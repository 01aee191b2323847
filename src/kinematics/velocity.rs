//! Velocity analysis: analytic Jacobians of every rate of the mechanism with respect to the
//! task rates ẋ = (Ȯ7z, ψ̇x, ψ̇y) (SPEC §3.3), in both directions (task → joint and
//! joint → task).
//!
//! All vectors are in the base frame O0-xyz; lengths in m, angles in rad, rates in m/s and
//! rad/s. A Jacobian J of a quantity q maps ẋ to q̇ = J ẋ; its columns are ∂q/∂O7z (unit of q
//! per m) and ∂q/∂ψx, ∂q/∂ψy (unit of q per rad). The acceleration-level terms (J̇ẋ) are
//! derived in [`crate::kinematics::acceleration`]; [`KinematicState`] holds both.
//!
//! # Derivation (first order)
//!
//! **Dependent coordinates.** With s_a, c_a = sin, cos ψx and s_b, c_b = sin, cos ψy,
//! ψz = atan(f), f = −s_a s_b / (c_a + c_b) (SPEC §2.2). Then
//!
//! ```text
//!   ∂ψz/∂ψx = (D ∂N/∂ψx − N ∂D/∂ψx) / (D² + N²),   N = −s_a s_b,  D = c_a + c_b,
//! ```
//!
//! and D² + N² = c_a² + c_b² + 2 c_a c_b + (1 − c_a²)(1 − c_b²) = (1 + c_a c_b)² =: K², so
//!
//! ```text
//!   ∂ψz/∂ψx = −s_b / K,   ∂ψz/∂ψy = −s_a / K,   K = 1 + cos ψx cos ψy.          (V1)
//! ```
//!
//! **Angular velocity.** R = X(ψx)·Y(ψy)·Z(ψz), so ω = ψ̇x·x̂ + ψ̇y·X(ψx)ŷ + ψ̇z·X(ψx)Y(ψy)ẑ,
//! and X(ψx)Y(ψy)ẑ = w (the third column of R). This is the formula of SPEC §3.3 written
//! with columns; with ψ̇z from (V1):
//!
//! ```text
//!   J_ω = [ 0 | x̂ + w ∂ψz/∂ψx | (0, c_a, s_a) + w ∂ψz/∂ψy ].                     (V2)
//! ```
//!
//! **Platform centre.** Ṙ = \[ω\]× R, so column k of ∂R/∂x is ω_k × (columns of R), with ω_k
//! the k-th column of J_ω. From O7x = p (R11 − R22)/2 and O7y = −p R21:
//!
//! ```text
//!   ∂O7x/∂x_k = p/2 [ (ω_k × u)_x − (ω_k × v)_y ],   ∂O7y/∂x_k = −p (ω_k × u)_y,   (V3)
//! ```
//!
//! and ∂O7z/∂x = (1, 0, 0). A point fixed to the platform at base-frame offset q = R·r from
//! O7 (a sphere centre, a centre of mass) moves with Ṗ = Ȯ7 + ω × q, so
//! J_P = J_O7 − \[q\]× J_ω.                                                            (V4)
//!
//! **Legs.** Leg i lives in the plane spanned by its radial unit vector u_i and ẑ. Let
//! e(β) = cos β·u_i − sin β·ẑ be the unit direction of a link at absolute angle β and
//! e′(β) = de/dβ = −sin β·u_i − cos β·ẑ = a_i × e(β), where a_i = ẑ × u_i is the joint
//! axis. The closure is S_i = B_i + l1 e(θ_i) + l2 e(φ_i) with S_i from the platform. Its
//! rate is Ṡ_i = l1 θ̇_i e′(θ_i) + l2 φ̇_i e′(φ_i). Project it on the upper link e(φ) (which
//! is ⊥ e′(φ)) and on e′(φ), using e(φ)·e′(θ) = sin(φ − θ) and e′(φ)·e′(θ) = cos(φ − θ):
//!
//! ```text
//!   e(φ)·Ṡ  = l1 sin(φ − θ) θ̇                       ⇒  θ̇_i = A_i ẋ / B_i,           (V5)
//!   e′(φ)·Ṡ = l1 cos(φ − θ) θ̇ + l2 φ̇               ⇒  φ̇_i = (e′(φ)·Ṡ − l1 cos(φ − θ) θ̇)/l2,
//! ```
//!
//! with the rows A_i = e(φ_i)ᵀ J_S_i (the "direct", parallel Jacobian: A ẋ = B θ̇) and the
//! diagonal B_ii = l1 sin(φ_i − θ_i) (the "inverse", serial Jacobian). So J_θ = B⁻¹A and,
//! given θ̇, ẋ = A⁻¹ B θ̇. B is singular when a leg is stretched or folded (serial
//! singularity); A is singular when the platform can move with the actuators locked
//! (parallel singularity). See [`crate::kinematics::singularity`].
//!
//! **Link centres of mass.** Lower link: G = B_i + d1 e(θ), Ġ = d1 θ̇ e′(θ). Upper link:
//! G = B_i + l1 e(θ) + d2 e(φ), Ġ = l1 θ̇ e′(θ) + d2 φ̇ e′(φ). Angular velocities θ̇ a_i and
//! φ̇ a_i (a positive angle about a_i turns the link downwards, as e′ = a × e shows).   (V6)
//! Platform and payload: G = O7 + R·c (c the body's centre of mass in uvw), through (V4).

use nalgebra::{Matrix3, RowVector3, Vector3};

use crate::error::KinematicsError;
use crate::kinematics::acceleration::{leg_second_order, link_accel, PlatformSecondOrder};
use crate::kinematics::inverse::{
    inverse_kinematics, IkSolutions, JointCosSin, LegPlane, SolutionAngles,
};
use crate::kinematics::singularity::{check_parallel, check_serial};
use crate::model::{Model, LEG_DIRECTIONS};
use crate::pose::Pose;
use crate::state::{JointConfiguration, LegMode, WorkingMode, LEG_SINGULAR_TOL};

/// A linear map from the task rates ẋ = (Ȯ7z, ψ̇x, ψ̇y) to the rate of a 3-vector quantity,
/// with the second-order term of its acceleration: q̇ = J ẋ, q̈ = J ẍ + J̇ẋ.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TaskMap {
    /// J = ∂q̇/∂ẋ. Columns: per m/s of Ȯ7z, per rad/s of ψ̇x, per rad/s of ψ̇y.
    pub j: Matrix3<f64>,
    /// J̇ẋ: the acceleration of q when ẍ = 0, quadratic in the ẋ the state was built with
    /// (unit of q per s²).
    pub jdot_xdot: Vector3<f64>,
}

impl TaskMap {
    /// The zero map.
    pub const ZERO: TaskMap = TaskMap {
        j: Matrix3::new(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0),
        jdot_xdot: Vector3::new(0.0, 0.0, 0.0),
    };
    /// q̇ = J ẋ.
    #[inline]
    #[must_use]
    pub fn rate(&self, x_dot: &Vector3<f64>) -> Vector3<f64> {
        self.j * x_dot
    }
    /// q̈ = J ẍ + J̇ẋ (J̇ẋ for the ẋ the state was built with).
    #[inline]
    #[must_use]
    pub fn acceleration(&self, x_ddot: &Vector3<f64>) -> Vector3<f64> {
        self.j * x_ddot + self.jdot_xdot
    }
}

/// The motion maps of one rigid body: its centre of mass and its angular velocity.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BodyMaps {
    /// Velocity of the centre of mass (m/s, base frame): J_v and the COM acceleration's
    /// second-order term (m/s²).
    pub v: TaskMap,
    /// Angular velocity (rad/s, base frame): J_ω and the angular acceleration's second-order
    /// term (rad/s²).
    pub omega: TaskMap,
}

/// The velocity closure of the three legs, A ẋ = B θ̇ (SPEC §3.3, eq. V5 of this module).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LegConstraints {
    /// A (parallel / direct Jacobian): row i = e(φ_i)ᵀ J_S_i, the rate of the sphere centre
    /// along the upper link per unit ẋ (columns: m/s per m/s, m/s per rad/s, m/s per rad/s).
    pub a: Matrix3<f64>,
    /// The diagonal of B (serial / inverse Jacobian): B_ii = l1 sin(φ_i − θ_i) (m/rad).
    pub b: Vector3<f64>,
}

impl LegConstraints {
    /// A and B at a pose and its inverse-kinematics solution.
    #[must_use]
    pub fn new(model: &Model, pose: &Pose, joints: &JointConfiguration) -> LegConstraints {
        let frame = PlatformFrame::new(model, pose);
        let (j_omega, _, j_o7) = frame.jacobians(model.p());
        let mut a = Matrix3::zeros();
        let mut b = Vector3::zeros();
        for i in 0..3 {
            let leg = LegTrig::new(i, joints.theta[i], joints.phi[i]);
            let j_s = point_jacobian(&j_o7, &j_omega, &frame.spheres[i]);
            a.set_row(i, &(leg.e_phi.transpose() * j_s));
            b[i] = model.l1() * leg.sin_pt;
        }
        LegConstraints { a, b }
    }
}

/// Every velocity Jacobian of one state, and the second-order terms of its accelerations:
/// what the virtual-work inverse dynamics (SPEC §4.1) needs, computed in one pass with no
/// allocation. Built by [`KinematicState::new`] (a pose and its IK solution) or
/// [`KinematicState::from_task`] (task coordinates and a working mode).
///
/// Every field is a [`TaskMap`] (J, J̇ẋ) or a pair of them per body; frames are the base
/// frame, units SI. The second-order terms belong to the stored [`KinematicState::x_dot`].
/// The joint angles themselves are formed only when asked for ([`KinematicState::joints`]):
/// every map is computed from their cosines and sines ([`KinematicState::cos_sin`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct KinematicState {
    /// The platform pose (task and dependent coordinates).
    pub pose: Pose,
    /// What the joint angles of each leg are formed from ([`KinematicState::joints`]).
    angles: [SolutionAngles; 3],
    /// The working mode and the cosines and sines of the joint angles that every map was
    /// computed with.
    pub cos_sin: JointCosSin,
    /// The task rates ẋ = (Ȯ7z, ψ̇x, ψ̇y) (m/s, rad/s, rad/s) the second-order terms are for.
    pub x_dot: Vector3<f64>,
    /// Dependent coordinates (O7x, O7y, ψz) (m, m, rad).
    pub dependent: TaskMap,
    /// Platform centre O7 (m).
    pub o7: TaskMap,
    /// Platform angular velocity ω (rad/s) and its acceleration term (rad/s²).
    pub omega: TaskMap,
    /// Sphere centres S_i (m).
    pub spheres: [TaskMap; 3],
    /// Active joint angles θ (rad): J_θ with θ̇ = J_θ ẋ, and θ̈'s second-order term.
    pub theta: TaskMap,
    /// Upper link angles φ (rad).
    pub phi: TaskMap,
    /// Lower links: centre of mass at d1 from B_i along the link; ω = θ̇_i a_i.
    pub lower: [BodyMaps; 3],
    /// Upper links: centre of mass at d2 from the elbow E_i along the link; ω = φ̇_i a_i.
    pub upper: [BodyMaps; 3],
    /// The platform: centre of mass at O7 + dp·w.
    pub platform: BodyMaps,
    /// The payload, if the model has one: centre of mass at O7 + offset·w.
    pub payload: Option<BodyMaps>,
    /// The leg velocity closure A ẋ = B θ̇.
    pub constraints: LegConstraints,
}

/// The rates and accelerations of one state, as the CLI prints them.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Motion {
    /// θ̇ (rad/s).
    pub theta_dot: Vector3<f64>,
    /// θ̈ (rad/s²).
    pub theta_ddot: Vector3<f64>,
    /// φ̇ (rad/s).
    pub phi_dot: Vector3<f64>,
    /// φ̈ (rad/s²).
    pub phi_ddot: Vector3<f64>,
    /// (Ȯ7x, Ȯ7y, ψ̇z) (m/s, m/s, rad/s).
    pub dependent_dot: Vector3<f64>,
    /// (Ö7x, Ö7y, ψ̈z) (m/s², m/s², rad/s²).
    pub dependent_ddot: Vector3<f64>,
    /// Platform angular velocity ω (rad/s, base frame).
    pub omega: Vector3<f64>,
    /// Platform angular acceleration α (rad/s², base frame).
    pub alpha: Vector3<f64>,
}

impl KinematicState {
    /// Working mode and joint angles θ, φ (rad, in (−π, π]) of the state: for
    /// [`KinematicState::from_task`] those of
    /// [`crate::kinematics::inverse::inverse_kinematics_mode`] bit for bit (six atan2, formed
    /// here), for [`KinematicState::new`] the given ones.
    pub fn joints(&self) -> JointConfiguration {
        let cs = &self.cos_sin;
        let mut theta = [0.0; 3];
        let mut phi = [0.0; 3];
        for i in 0..3 {
            (theta[i], phi[i]) = self.angles[i].resolve(cs.sin_theta[i], cs.cos_theta[i]);
        }
        JointConfiguration::solved(cs.mode, theta, phi, cs.leg_singular)
    }

    /// All maps of the state (pose, joints, ẋ). `joints` must be the inverse-kinematics
    /// solution of `pose` (any working mode). Fails with [`KinematicsError::Singular`]
    /// (serial) when a leg is stretched or folded, since J_θ does not exist there.
    pub fn new(
        model: &Model,
        pose: &Pose,
        joints: &JointConfiguration,
        x_dot: &Vector3<f64>,
    ) -> Result<KinematicState, KinematicsError> {
        check_rates(x_dot)?;
        check_serial(joints)?;
        Ok(from_angles(model, pose, joints, x_dot, Assembly::InPlace))
    }

    /// Recomputes this state in place for another (pose, joints, ẋ), as
    /// [`KinematicState::new`] does; for loops that keep one state as a workspace. On error
    /// the state is left unchanged.
    pub fn update(
        &mut self,
        model: &Model,
        pose: &Pose,
        joints: &JointConfiguration,
        x_dot: &Vector3<f64>,
    ) -> Result<(), KinematicsError> {
        check_rates(x_dot)?;
        check_serial(joints)?;
        *self = from_angles(model, pose, joints, x_dot, Assembly::InPlace);
        Ok(())
    }

    /// The state from task coordinates x = (O7z, ψx, ψy) (m, rad, rad), task rates ẋ and a
    /// working mode: pose constraints, inverse kinematics and every map. The legs are solved
    /// for the one solution of `mode` by the algebra of their two circles (cosines and sines
    /// of the joint angles without trigonometric functions, those of [`inverse_kinematics`])
    /// and the maps computed from those, in place; the joint angles, the same as
    /// [`crate::kinematics::inverse::inverse_kinematics_mode`]'s, are formed only by
    /// [`KinematicState::joints`]. At the edge of a leg's reach, and when a leg's elbow sine is
    /// below 1e-6, the state is that of [`KinematicState::from_task_reference`]'s route, with
    /// its errors. Equal to [`KinematicState::from_task_reference`] in the pose, the cosines
    /// and sines, the joint angles and the errors bit for bit, and in every map to round-off:
    /// the legs' maps are formed for the three legs at once, on the structure of the
    /// platform's maps and with reciprocals, which moves the last bits.
    pub fn from_task(
        model: &Model,
        x: &Vector3<f64>,
        x_dot: &Vector3<f64>,
        mode: WorkingMode,
    ) -> Result<KinematicState, KinematicsError> {
        from_task_in_place(model, x, x_dot, mode)
    }

    /// Recomputes this state in place for task coordinates x, task rates ẋ and a working
    /// mode, as [`KinematicState::from_task`] does; for loops that keep one state as a
    /// workspace. On error the state is left unchanged.
    pub fn update_from_task(
        &mut self,
        model: &Model,
        x: &Vector3<f64>,
        x_dot: &Vector3<f64>,
        mode: WorkingMode,
    ) -> Result<(), KinematicsError> {
        check_rates(x_dot)?;
        let pose = Pose::new(model, x.x, x.y, x.z)?;
        // Written out rather than through `from_task_in_place`: assigned from a `Result`,
        // the state would be built aside and copied.
        let (mut cos_sin, mut angles) = unset_legs(mode);
        if !mode_legs(model, &pose, mode, &mut cos_sin, &mut angles) {
            *self = from_task_general(model, x, x_dot, mode, Assembly::InPlace)?;
            return Ok(());
        }
        *self = KinematicState::with_maps(model, &pose, &angles, &cos_sin, x_dot);
        Ok(())
    }

    /// [`KinematicState::from_task`] by the route with every inverse-kinematics solution
    /// ([`inverse_kinematics`]) and the maps assembled from their parts, as it was computed
    /// before the in-place route: the reference that route is tested against. When a leg's
    /// elbow sine is below 1e-6 the state is [`KinematicState::new`] of the angles, with its
    /// errors.
    pub fn from_task_reference(
        model: &Model,
        x: &Vector3<f64>,
        x_dot: &Vector3<f64>,
        mode: WorkingMode,
    ) -> Result<KinematicState, KinematicsError> {
        check_rates(x_dot)?;
        from_task_general(model, x, x_dot, mode, Assembly::Reference)
    }

    /// The bodies fixed to the platform in the order of [`Model::platform_bodies`]: the
    /// platform, then the payload if any.
    pub fn platform_bodies(&self) -> impl Iterator<Item = &BodyMaps> {
        std::iter::once(&self.platform).chain(self.payload.as_ref())
    }

    /// The rates of the stored ẋ and the accelerations of `x_ddot` (m/s², rad/s²). Inlined
    /// so that a state just returned (`from_task(..).map(|k| k.motion(..))`) is read where it
    /// lies rather than moved first.
    #[inline]
    #[must_use]
    pub fn motion(&self, x_ddot: &Vector3<f64>) -> Motion {
        let xd = &self.x_dot;
        Motion {
            theta_dot: self.theta.rate(xd),
            theta_ddot: self.theta.acceleration(x_ddot),
            phi_dot: self.phi.rate(xd),
            phi_ddot: self.phi.acceleration(x_ddot),
            dependent_dot: self.dependent.rate(xd),
            dependent_ddot: self.dependent.acceleration(x_ddot),
            omega: self.omega.rate(xd),
            alpha: self.omega.acceleration(x_ddot),
        }
    }
}

/// Ok if every task rate is finite.
#[inline(always)]
pub(crate) fn check_rates(x_dot: &Vector3<f64>) -> Result<(), KinematicsError> {
    if x_dot.x.is_finite() & x_dot.y.is_finite() & x_dot.z.is_finite() {
        return Ok(());
    }
    rates_error(x_dot)
}

/// The error of [`check_rates`]: the first task rate that is not finite.
#[cold]
#[inline(never)]
fn rates_error(x_dot: &Vector3<f64>) -> Result<(), KinematicsError> {
    for (name, value) in [
        ("z_dot", x_dot.x),
        ("psi_x_dot", x_dot.y),
        ("psi_y_dot", x_dot.z),
    ] {
        if !value.is_finite() {
            return Err(KinematicsError::NotFinite { name, value });
        }
    }
    Ok(())
}

/// Joint → task at velocity level: ẋ = A⁻¹ B θ̇ (eq. V5) at a pose and its IK solution
/// (from forward kinematics, one assembly mode). θ̇ in rad/s, ẋ in (m/s, rad/s, rad/s).
/// Valid at serial singularities; fails with [`KinematicsError::Singular`] (parallel) when A
/// is singular.
pub fn task_rates(
    model: &Model,
    pose: &Pose,
    joints: &JointConfiguration,
    theta_dot: &Vector3<f64>,
) -> Result<Vector3<f64>, KinematicsError> {
    let c = LegConstraints::new(model, pose, joints);
    let a_inv = check_parallel(model, &c)?;
    Ok(a_inv * c.b.component_mul(theta_dot))
}

/// Unit direction e(β) = cos β·u − sin β·ẑ of a link at absolute angle β (sin, cos given) in
/// the plane of a leg with radial unit vector u.
#[inline]
fn link_dir(u: &Vector3<f64>, s: f64, c: f64) -> Vector3<f64> {
    Vector3::new(c * u.x, c * u.y, -s)
}

/// e′(β) = de/dβ = −sin β·u − cos β·ẑ.
#[inline]
fn link_dir_prime(u: &Vector3<f64>, s: f64, c: f64) -> Vector3<f64> {
    Vector3::new(-s * u.x, -s * u.y, -c)
}

/// Trigonometry of the platform pose shared by both derivative orders. K = 1 + cos ψx cos ψy
/// is > 0 for every pose of [`Pose::new`] (it vanishes only with the platform upside down).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct PlatformFrame {
    pub(crate) sin_x: f64,
    pub(crate) cos_x: f64,
    pub(crate) sin_y: f64,
    pub(crate) cos_y: f64,
    /// K = 1 + cos ψx cos ψy (V1).
    pub(crate) k: f64,
    /// ∂ψz/∂ψx, ∂ψz/∂ψy (V1).
    pub(crate) dpsi_z: [f64; 2],
    /// Columns u, v, w of R.
    pub(crate) u: Vector3<f64>,
    pub(crate) v: Vector3<f64>,
    pub(crate) w: Vector3<f64>,
    /// Offsets R·(p cos α_i, p sin α_i, 0) of the sphere centres from O7 (m).
    pub(crate) spheres: [Vector3<f64>; 3],
}

impl PlatformFrame {
    pub(crate) fn new(model: &Model, pose: &Pose) -> PlatformFrame {
        let [x, y] = pose.psi_sin_cos();
        PlatformFrame::from_sin_cos(model, pose, x, y)
    }

    /// [`PlatformFrame::new`] given (sin ψx, cos ψx) and (sin ψy, cos ψy) (from `sin_cos`).
    #[inline]
    pub(crate) fn from_sin_cos(
        _model: &Model,
        pose: &Pose,
        (sin_x, cos_x): (f64, f64),
        (sin_y, cos_y): (f64, f64),
    ) -> PlatformFrame {
        let k = 1.0 + cos_x * cos_y;
        let r = &pose.rotation;
        let u = r.column(0).into_owned();
        let v = r.column(1).into_owned();
        let w = r.column(2).into_owned();
        let spheres = pose.sphere_offsets();
        PlatformFrame {
            sin_x,
            cos_x,
            sin_y,
            cos_y,
            k,
            dpsi_z: [-sin_y / k, -sin_x / k],
            u,
            v,
            w,
            spheres,
        }
    }

    /// J_ω (V2), J of (O7x, O7y, ψz) (V1, V3) and J_O7.
    #[inline]
    pub(crate) fn jacobians(&self, p: f64) -> (Matrix3<f64>, Matrix3<f64>, Matrix3<f64>) {
        let om_x = Vector3::x() + self.w * self.dpsi_z[0];
        let om_y = Vector3::new(0.0, self.cos_x, self.sin_x) + self.w * self.dpsi_z[1];
        let dox = |om: &Vector3<f64>| 0.5 * p * (om.cross(&self.u).x - om.cross(&self.v).y);
        let doy = |om: &Vector3<f64>| -p * om.cross(&self.u).y;
        let (ox_x, ox_y, oy_x, oy_y) = (dox(&om_x), dox(&om_y), doy(&om_x), doy(&om_y));
        let j_omega = Matrix3::from_columns(&[Vector3::zeros(), om_x, om_y]);
        #[rustfmt::skip]
        let j_dep = Matrix3::new(
            0.0, ox_x, ox_y,
            0.0, oy_x, oy_y,
            0.0, self.dpsi_z[0], self.dpsi_z[1],
        );
        #[rustfmt::skip]
        let j_o7 = Matrix3::new(
            0.0, ox_x, ox_y,
            0.0, oy_x, oy_y,
            1.0, 0.0, 0.0,
        );
        (j_omega, j_dep, j_o7)
    }
}

/// J_P = J_O7 − [q]× J_ω of a point at base-frame offset q from O7 fixed to the platform (V4).
#[inline]
pub(crate) fn point_jacobian(
    j_o7: &Matrix3<f64>,
    j_omega: &Matrix3<f64>,
    q: &Vector3<f64>,
) -> Matrix3<f64> {
    let mut j = *j_o7;
    for k in 1..3 {
        let om = j_omega.column(k).into_owned();
        let mut col = j.column_mut(k);
        col += om.cross(q);
    }
    j
}

/// Trigonometry of one leg shared by both derivative orders.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct LegTrig {
    /// Joint axis a_i.
    pub(crate) axis: Vector3<f64>,
    /// e(θ), e′(θ), e(φ), e′(φ).
    pub(crate) e_theta: Vector3<f64>,
    pub(crate) de_theta: Vector3<f64>,
    pub(crate) e_phi: Vector3<f64>,
    pub(crate) de_phi: Vector3<f64>,
    /// sin(φ − θ), cos(φ − θ).
    pub(crate) sin_pt: f64,
    pub(crate) cos_pt: f64,
}

impl LegTrig {
    /// The trigonometry of leg `leg` at angles θ, φ (rad).
    #[inline]
    pub(crate) fn new(leg: usize, theta: f64, phi: f64) -> LegTrig {
        let (st, ct) = theta.sin_cos();
        let (sp, cp) = phi.sin_cos();
        LegTrig::from_sin_cos(leg, st, ct, sp, cp)
    }

    /// The same from sin θ, cos θ, sin φ, cos φ.
    #[inline]
    pub(crate) fn from_sin_cos(leg: usize, st: f64, ct: f64, sp: f64, cp: f64) -> LegTrig {
        let (c, s) = LEG_DIRECTIONS[leg];
        let u = Vector3::new(c, s, 0.0);
        LegTrig {
            axis: Vector3::new(-s, c, 0.0),
            e_theta: link_dir(&u, st, ct),
            de_theta: link_dir_prime(&u, st, ct),
            e_phi: link_dir(&u, sp, cp),
            de_phi: link_dir_prime(&u, sp, cp),
            sin_pt: sin_difference(st, ct, sp, cp),
            cos_pt: cp * ct + sp * st,
        }
    }
}

/// sin(φ − θ) = sin φ cos θ − cos φ sin θ from sin θ, cos θ, sin φ, cos φ.
#[inline(always)]
fn sin_difference(st: f64, ct: f64, sp: f64, cp: f64) -> f64 {
    sp * ct - cp * st
}

/// How the maps of a state are assembled: in place ([`KinematicState::with_maps`], the legs
/// by [`LegLanes`] and [`LinkLanes`]) or from their parts ([`compute`], the reference, the
/// legs by [`LegMaps::new`]). Both agree to round-off.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Assembly {
    InPlace,
    Reference,
}

/// The cosines and sines of given joint angles (`sin_cos`) and their leg trigonometry.
#[inline(always)]
fn angles_cos_sin(joints: &JointConfiguration) -> (JointCosSin, [LegTrig; 3]) {
    let mut cos_sin = JointCosSin::unset(joints.mode, joints.leg_singular);
    for i in 0..3 {
        (cos_sin.sin_theta[i], cos_sin.cos_theta[i]) = joints.theta[i].sin_cos();
        (cos_sin.sin_phi[i], cos_sin.cos_phi[i]) = joints.phi[i].sin_cos();
    }
    let legs = cos_sin.leg_trig();
    (cos_sin, legs)
}

/// The given joint angles, as the state keeps them.
#[inline(always)]
fn known_angles(joints: &JointConfiguration) -> [SolutionAngles; 3] {
    std::array::from_fn(|i| SolutionAngles::Known {
        theta: joints.theta[i],
        phi: joints.phi[i],
    })
}

/// The state of a pose and its joint angles, the leg trigonometry taken from the angles.
#[inline(always)]
fn from_angles(
    model: &Model,
    pose: &Pose,
    joints: &JointConfiguration,
    x_dot: &Vector3<f64>,
    assembly: Assembly,
) -> KinematicState {
    let (cos_sin, legs) = angles_cos_sin(joints);
    let angles = known_angles(joints);
    match assembly {
        Assembly::InPlace => KinematicState::with_maps(model, pose, &angles, &cos_sin, x_dot),
        Assembly::Reference => {
            let frame = PlatformFrame::new(model, pose);
            compute(model, pose, &frame, angles, &cos_sin, &legs, x_dot)
        }
    }
}

/// [`KinematicState::from_task`] for the build's target: inlined into its callers so that
/// the state is written where it is returned.
#[inline(always)]
pub(crate) fn from_task_in_place(
    model: &Model,
    x: &Vector3<f64>,
    x_dot: &Vector3<f64>,
    mode: WorkingMode,
) -> Result<KinematicState, KinematicsError> {
    check_rates(x_dot)?;
    let pose = Pose::new(model, x.x, x.y, x.z)?;
    let (mut cos_sin, mut angles) = unset_legs(mode);
    if !mode_legs(model, &pose, mode, &mut cos_sin, &mut angles) {
        return from_task_general(model, x, x_dot, mode, Assembly::InPlace);
    }
    Ok(KinematicState::with_maps(
        model, &pose, &angles, &cos_sin, x_dot,
    ))
}

/// [`KinematicState::from_task`] by every inverse-kinematics solution of the pose
/// ([`TaskSolution`]), the maps assembled as `assembly` says: the route at the edge of a
/// leg's reach and near leg singularities, and the reference.
#[cold]
#[inline(never)]
fn from_task_general(
    model: &Model,
    x: &Vector3<f64>,
    x_dot: &Vector3<f64>,
    mode: WorkingMode,
    assembly: Assembly,
) -> Result<KinematicState, KinematicsError> {
    let t = TaskSolution::new(model, x, mode)?;
    if !t.regular {
        // Near a leg singularity: the angles decide (and name the error).
        let joints = t.ik.configuration(mode);
        check_serial(&joints)?;
        return Ok(from_angles(model, &t.pose, &joints, x_dot, assembly));
    }
    let legs = t.ik.legs();
    let angles =
        std::array::from_fn(|i| legs[i].solution_angles(usize::from(mode.0[i] == LegMode::In)));
    Ok(match assembly {
        Assembly::InPlace => KinematicState::with_maps(model, &t.pose, &angles, &t.cos_sin, x_dot),
        Assembly::Reference => {
            compute(model, &t.pose, &t.frame, angles, &t.cos_sin, &t.legs, x_dot)
        }
    })
}

/// The start of a fill by [`mode_legs`]: zero cosines and sines of `mode` and zero angles.
#[inline(always)]
fn unset_legs(mode: WorkingMode) -> (JointCosSin, [SolutionAngles; 3]) {
    let angles = [SolutionAngles::Known {
        theta: 0.0,
        phi: 0.0,
    }; 3];
    (JointCosSin::unset(mode, [false; 3]), angles)
}

/// The one solution of `mode` of every leg of a pose, by [`LegPlane`] (the arithmetic of
/// [`inverse_kinematics`], so its cosines and sines bit for bit), with what its angles are
/// formed from, written into `cos_sin` and `angles` (filled in place, so that they are not
/// moved on their way into the state). False when some leg is not decided by the algebra
/// ([`LegPlane::decides`]) or its elbow sine is below [`CLOSURE_MARGIN`]: there the general
/// route decides (and what was written is to be dropped).
#[inline(always)]
fn mode_legs(
    model: &Model,
    pose: &Pose,
    mode: WorkingMode,
    cos_sin: &mut JointCosSin,
    angles: &mut [SolutionAngles; 3],
) -> bool {
    let s = pose.sphere_centres();
    for (i, s_i) in s.iter().enumerate() {
        let leg = LegPlane::of_sphere(model, i, s_i);
        if !leg.decides() {
            return false;
        }
        let m = mode.0[i];
        (
            cos_sin.cos_theta[i],
            cos_sin.sin_theta[i],
            cos_sin.cos_phi[i],
            cos_sin.sin_phi[i],
        ) = leg.cos_sin(m);
        cos_sin.leg_singular[i] = leg.elbow_sine < LEG_SINGULAR_TOL;
        angles[i] = leg.solution_angles(m);
    }
    // A NaN elbow sine compares false: the general route. (The leg trigonometry itself is
    // formed where the maps are, from the same cosines and sines: the same elbow sines.)
    // Without short circuits: three comparisons and one branch.
    let regular = |i: usize| cos_sin.elbow_sine(i).abs() >= CLOSURE_MARGIN;
    regular(0) & regular(1) & regular(2)
}

impl JointCosSin {
    /// sin(φ_i − θ_i) of leg i, as [`LegTrig::sin_pt`] holds it.
    #[inline(always)]
    fn elbow_sine(&self, i: usize) -> f64 {
        sin_difference(
            self.sin_theta[i],
            self.cos_theta[i],
            self.sin_phi[i],
            self.cos_phi[i],
        )
    }

    /// The trigonometry of the three legs (no trigonometric function).
    #[inline(always)]
    pub(crate) fn leg_trig(&self) -> [LegTrig; 3] {
        std::array::from_fn(|i| {
            LegTrig::from_sin_cos(
                i,
                self.sin_theta[i],
                self.cos_theta[i],
                self.sin_phi[i],
                self.cos_phi[i],
            )
        })
    }
}

/// Below this elbow sine |sin(φ − θ)| of some leg, [`TaskSolution::regular`] is false and
/// the maps are left to the reference route (the angles of
/// [`crate::kinematics::inverse::inverse_kinematics_mode`] and
/// [`KinematicState::new`], with its serial-singularity test and error).
pub(crate) const CLOSURE_MARGIN: f64 = 1e-6;

/// A task state's pose and legs, solved without trigonometric functions of the joint angles:
/// [`Pose::new`] (the two sine–cosine pairs of ψx, ψy, kept in the pose) and
/// [`inverse_kinematics`] (the cosines and sines of θ and φ of every leg by the algebra of
/// its two circles), for [`KinematicState::from_task`] and the virtual-work torques.
pub(crate) struct TaskSolution {
    /// The pose of x.
    pub(crate) pose: Pose,
    /// Its platform trigonometry.
    pub(crate) frame: PlatformFrame,
    /// Every inverse-kinematics solution of the pose.
    pub(crate) ik: IkSolutions,
    /// The cosines and sines of the joints of the requested mode.
    pub(crate) cos_sin: JointCosSin,
    /// Their leg trigonometry.
    pub(crate) legs: [LegTrig; 3],
    /// Whether every elbow sine is at least [`CLOSURE_MARGIN`] (then the maps are computed
    /// from `legs`; else by the reference route).
    pub(crate) regular: bool,
}

impl TaskSolution {
    /// Pose and legs of x = (O7z, ψx, ψy) (m, rad, rad) in `mode`. Fails as [`Pose::new`]
    /// and [`inverse_kinematics`] do.
    #[inline(always)]
    pub(crate) fn new(
        model: &Model,
        x: &Vector3<f64>,
        mode: WorkingMode,
    ) -> Result<TaskSolution, KinematicsError> {
        let pose = Pose::new(model, x.x, x.y, x.z)?;
        let frame = PlatformFrame::new(model, &pose);
        let ik = inverse_kinematics(model, &pose)?;
        let cos_sin = ik.cos_sin(mode);
        let legs = cos_sin.leg_trig();
        // A NaN elbow sine compares false: not regular.
        let regular = legs.iter().all(|l| l.sin_pt.abs() >= CLOSURE_MARGIN);
        Ok(TaskSolution {
            pose,
            frame,
            ik,
            cos_sin,
            legs,
            regular,
        })
    }
}

/// Whether J_O7, J_ω and the second-order term of O7 have the structure the fast leg maps
/// rely on: J_O7's first column ẑ and its last row (1, 0, 0), J_ω's first column zero, and no
/// second-order term in O7z (for the debug assertions of [`LegMaps::fast`] and
/// [`LegLanes::new`]).
fn platform_structure_holds(
    j_o7: &Matrix3<f64>,
    j_omega: &Matrix3<f64>,
    pl: &PlatformSecondOrder,
) -> bool {
    j_o7.column(0).into_owned() == Vector3::z()
        && j_o7[(2, 1)] == 0.0
        && j_o7[(2, 2)] == 0.0
        && j_omega.column(0).iter().all(|&x| x == 0.0)
        && pl.o72.z == 0.0
}

/// The maps of one leg (V4, V5, A4, A5) at the task rates ẋ.
#[derive(Debug, Clone, Copy)]
pub(crate) struct LegMaps {
    /// The sphere centre's J and second-order term.
    pub(crate) j_s: Matrix3<f64>,
    pub(crate) s2: Vector3<f64>,
    /// The leg's row of A and diagonal entry of B.
    pub(crate) a: RowVector3<f64>,
    pub(crate) b: f64,
    /// The rows of J_θ and J_φ, the rates θ̇, φ̇ (rad/s) and the second-order terms θ₂, φ₂
    /// (rad/s²).
    pub(crate) jt: RowVector3<f64>,
    pub(crate) jp: RowVector3<f64>,
    pub(crate) td: f64,
    pub(crate) pd: f64,
    pub(crate) t2: f64,
    pub(crate) p2: f64,
}

impl LegMaps {
    /// The maps of the leg of trigonometry `leg` whose sphere centre is at offset `sphere`
    /// from O7, given the platform's J_O7, J_ω and second-order terms.
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    pub(crate) fn new(
        leg: &LegTrig,
        l1: f64,
        l2: f64,
        j_o7: &Matrix3<f64>,
        j_omega: &Matrix3<f64>,
        sphere: &Vector3<f64>,
        pl: &PlatformSecondOrder,
        x_dot: &Vector3<f64>,
    ) -> LegMaps {
        let j_s = point_jacobian(j_o7, j_omega, sphere);
        // (V5): A_i = e(φ)ᵀ J_S, θ̇ = A_i ẋ / (l1 sin(φ − θ)),
        // φ̇ = (e′(φ)ᵀ J_S ẋ − l1 cos(φ − θ) θ̇) / l2.
        let a: RowVector3<f64> = leg.e_phi.transpose() * j_s;
        let b = l1 * leg.sin_pt;
        let jt = a / b;
        let jp = (leg.de_phi.transpose() * j_s - jt * (l1 * leg.cos_pt)) / l2;
        // (A5) at the rates θ̇_i, φ̇_i of this ẋ.
        let s2 = pl.point(sphere);
        let (td, pd) = ((jt * x_dot).x, (jp * x_dot).x);
        let (t2, p2) = leg_second_order(leg, l1, l2, &s2, td, pd);
        LegMaps {
            j_s,
            s2,
            a,
            b,
            jt,
            jp,
            td,
            pd,
            t2,
            p2,
        }
    }

    /// The maps of [`LegMaps::new`] written out on the structure of the platform's maps:
    /// J_O7 = [0 ∗ ∗; 0 ∗ ∗; 1 0 0] and the zero first column of J_ω (V2, V3), so that J_S
    /// has the first column ẑ and the first entries of A_i and of e′(φ)ᵀ J_S are e(φ)_z =
    /// −sin φ and e′(φ)_z = −cos φ; the divisions by B_ii and l2 taken as products with
    /// their reciprocals (`inv_l2` = 1/l2, 1/m). Equal to [`LegMaps::new`] to round-off (the
    /// reciprocals move the last bits).
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    pub(crate) fn fast(
        leg: &LegTrig,
        l1: f64,
        l2: f64,
        inv_l2: f64,
        j_o7: &Matrix3<f64>,
        j_omega: &Matrix3<f64>,
        sphere: &Vector3<f64>,
        pl: &PlatformSecondOrder,
        x_dot: &Vector3<f64>,
    ) -> LegMaps {
        debug_assert!(platform_structure_holds(j_o7, j_omega, pl));
        // (V4): columns 1 and 2 of J_S = J_O7 − [q]× J_ω; column 0 is ẑ.
        let c1 = j_omega.column(1).cross(sphere);
        let c2 = j_omega.column(2).cross(sphere);
        let s1 = Vector3::new(j_o7[(0, 1)] + c1.x, j_o7[(1, 1)] + c1.y, c1.z);
        let s2c = Vector3::new(j_o7[(0, 2)] + c2.x, j_o7[(1, 2)] + c2.y, c2.z);
        let (e, de) = (&leg.e_phi, &leg.de_phi);
        // (V5).
        let a = RowVector3::new(e.z, e.dot(&s1), e.dot(&s2c));
        let b = l1 * leg.sin_pt;
        let inv_b = 1.0 / b;
        let k = l1 * leg.cos_pt;
        let jt = a * inv_b;
        let jp = RowVector3::new(
            (de.z - jt.x * k) * inv_l2,
            (de.dot(&s1) - jt.y * k) * inv_l2,
            (de.dot(&s2c) - jt.z * k) * inv_l2,
        );
        // (A4) with the zero z of O7's second-order term.
        let (o, al) = (&pl.omega, &pl.alpha2);
        let aq = al.cross(sphere);
        let wwq = o.cross(&o.cross(sphere));
        let s2 = Vector3::new(
            pl.o72.x + aq.x + wwq.x,
            pl.o72.y + aq.y + wwq.y,
            aq.z + wwq.z,
        );
        // (A5).
        let td = jt.x * x_dot.x + jt.y * x_dot.y + jt.z * x_dot.z;
        let pd = jp.x * x_dot.x + jp.y * x_dot.y + jp.z * x_dot.z;
        let td2 = td * td;
        let t2 = (e.dot(&s2) + k * td2 + l2 * (pd * pd)) * inv_b;
        let p2 = (de.dot(&s2) - k * t2 - b * td2) * inv_l2;
        LegMaps {
            j_s: Matrix3::from_columns(&[Vector3::z(), s1, s2c]),
            s2,
            a,
            b,
            jt,
            jp,
            td,
            pd,
            t2,
            p2,
        }
    }

    /// The lower link's maps (V6, A6): centre of mass at `d1` (m) from B_i along the link.
    #[inline(always)]
    fn lower(&self, leg: &LegTrig, d1: f64) -> BodyMaps {
        BodyMaps {
            v: TaskMap {
                j: leg.de_theta * (self.jt * d1),
                jdot_xdot: self.lower_accel(leg) * d1,
            },
            omega: TaskMap {
                j: leg.axis * self.jt,
                jdot_xdot: leg.axis * self.t2,
            },
        }
    }

    /// The upper link's maps (V6, A6): centre of mass at `d2` (m) from the elbow along the
    /// link, l1 (m) the lower link's length.
    #[inline(always)]
    fn upper(&self, leg: &LegTrig, l1: f64, d2: f64) -> BodyMaps {
        let upper_acc = link_accel(&leg.e_phi, &leg.de_phi, self.pd, self.p2);
        BodyMaps {
            v: TaskMap {
                j: leg.de_theta * (self.jt * l1) + leg.de_phi * (self.jp * d2),
                jdot_xdot: self.lower_accel(leg) * l1 + upper_acc * d2,
            },
            omega: TaskMap {
                j: leg.axis * self.jp,
                jdot_xdot: leg.axis * self.p2,
            },
        }
    }

    /// θ₂ e′(θ) − θ̇² e(θ) (A6).
    #[inline(always)]
    fn lower_accel(&self, leg: &LegTrig) -> Vector3<f64> {
        link_accel(&leg.e_theta, &leg.de_theta, self.td, self.t2)
    }
}

/// The maps of a body fixed to the platform with centre of mass `c` (m, in uvw): G = O7 + R·c
/// (V4, A4), and the platform's angular-velocity map `omega`.
#[inline(always)]
fn platform_body(
    frame: &PlatformFrame,
    j_o7: &Matrix3<f64>,
    j_omega: &Matrix3<f64>,
    pl: &PlatformSecondOrder,
    omega: &TaskMap,
    c: Vector3<f64>,
) -> BodyMaps {
    let q = frame.u * c.x + frame.v * c.y + frame.w * c.z;
    BodyMaps {
        v: TaskMap {
            j: point_jacobian(j_o7, j_omega, &q),
            jdot_xdot: pl.point(&q),
        },
        omega: *omega,
    }
}

/// The terms of (V4) and (A4) at the platform normal w, the offset of a point at unit height
/// above O7: ω_k × w for the ψx and ψy columns of J_ω (1/rad) and α₂ × w + ω × (ω × w)
/// (1/s²). A point at c_z w has c_z times them, so the bodies whose centres of mass lie on w
/// share them.
struct NormalTerms {
    /// ω_1 × w and ω_2 × w, columns 1 and 2 of J_ω crossed with w.
    j1: Vector3<f64>,
    j2: Vector3<f64>,
    /// α₂ × w + ω × (ω × w).
    second: Vector3<f64>,
}

impl NormalTerms {
    /// The terms at the platform frame `frame`, J_ω and the second-order terms `pl`.
    #[inline(always)]
    fn new(frame: &PlatformFrame, j_omega: &Matrix3<f64>, pl: &PlatformSecondOrder) -> Self {
        let w = &frame.w;
        let o = &pl.omega;
        NormalTerms {
            j1: j_omega.column(1).cross(w),
            j2: j_omega.column(2).cross(w),
            second: pl.alpha2.cross(w) + o.cross(&o.cross(w)),
        }
    }
}

/// [`platform_body`] on the structure of the platform's maps (those of [`LegMaps::fast`]):
/// J_P's first column is ẑ and its third row J_O7's zeros plus ω_k × q, P₂'s z has no
/// O7 term; when c lies on w (SPEC §2.1), q = R c = c_z w and the cross products with q are
/// c_z times those with w (`normal`, shared by the bodies). Equal to [`platform_body`] to
/// round-off (c_z (ω × w) for ω × (c_z w) moves the last bits).
#[inline(always)]
fn platform_body_fast(
    frame: &PlatformFrame,
    j_o7: &Matrix3<f64>,
    j_omega: &Matrix3<f64>,
    pl: &PlatformSecondOrder,
    omega: &TaskMap,
    normal: &NormalTerms,
    c: Vector3<f64>,
) -> BodyMaps {
    if c.x == 0.0 && c.y == 0.0 {
        let (cz, n) = (c.z, normal);
        #[rustfmt::skip]
        let j = Matrix3::new(
            0.0, j_o7[(0, 1)] + cz * n.j1.x, j_o7[(0, 2)] + cz * n.j2.x,
            0.0, j_o7[(1, 1)] + cz * n.j1.y, j_o7[(1, 2)] + cz * n.j2.y,
            1.0, cz * n.j1.z, cz * n.j2.z,
        );
        return BodyMaps {
            v: TaskMap {
                j,
                jdot_xdot: Vector3::new(
                    pl.o72.x + cz * n.second.x,
                    pl.o72.y + cz * n.second.y,
                    cz * n.second.z,
                ),
            },
            omega: *omega,
        };
    }
    let q = frame.u * c.x + frame.v * c.y + frame.w * c.z;
    let c1 = j_omega.column(1).cross(&q);
    let c2 = j_omega.column(2).cross(&q);
    let (o, al) = (&pl.omega, &pl.alpha2);
    let aq = al.cross(&q);
    let wwq = o.cross(&o.cross(&q));
    #[rustfmt::skip]
    let j = Matrix3::new(
        0.0, j_o7[(0, 1)] + c1.x, j_o7[(0, 2)] + c2.x,
        0.0, j_o7[(1, 1)] + c1.y, j_o7[(1, 2)] + c2.y,
        1.0, c1.z, c2.z,
    );
    BodyMaps {
        v: TaskMap {
            j,
            jdot_xdot: Vector3::new(
                pl.o72.x + aq.x + wwq.x,
                pl.o72.y + aq.y + wwq.y,
                aq.z + wwq.z,
            ),
        },
        omega: *omega,
    }
}

/// Three numbers, one per leg (lane i for leg i).
type Lanes = Vector3<f64>;

/// Lane i of three lanes: leg i's vector.
#[inline(always)]
fn lane_vector(v: &[Lanes; 3], i: usize) -> Vector3<f64> {
    Vector3::new(v[0][i], v[1][i], v[2][i])
}

/// The maps of [`LegMaps::fast`] (V4, V5, A4, A5) computed for the three legs at once, leg i
/// in lane i of each number: the same arithmetic, number by number, in the layout the state
/// keeps J_θ, J_φ and A (by columns, a column holding the three legs).
struct LegLanes {
    /// J_S columns 1 and 2, by component (V4), and the second-order terms S₂ (A4).
    js: [[Lanes; 3]; 2],
    s2: [Lanes; 3],
    /// Columns of A, the diagonal of B, columns of J_θ and J_φ (V5).
    a: [Lanes; 3],
    b: Lanes,
    jt: [Lanes; 3],
    jp: [Lanes; 3],
    /// θ̇, φ̇ (rad/s) and θ₂, φ₂ (rad/s²) (A5).
    td: Lanes,
    pd: Lanes,
    t2: Lanes,
    p2: Lanes,
    /// e(θ), e′(θ), e(φ), e′(φ) by component and the two first components of a.
    e_theta: [Lanes; 3],
    de_theta: [Lanes; 3],
    e_phi: [Lanes; 3],
    de_phi: [Lanes; 3],
    axis: [Lanes; 2],
}

/// A 3×3 map of every leg at once: entry (r, k) holds the lanes of entry (r, k) of the three
/// legs' matrices.
type LaneMatrix = [[Lanes; 3]; 3];

/// Lane i of every entry of a lane matrix: leg i's matrix.
#[inline(always)]
fn lane_matrix(m: &LaneMatrix, i: usize) -> Matrix3<f64> {
    Matrix3::new(
        m[0][0][i], m[0][1][i], m[0][2][i], m[1][0][i], m[1][1][i], m[1][2][i], m[2][0][i],
        m[2][1][i], m[2][2][i],
    )
}

/// The maps of the links of the three legs (V6, A6) of [`LegMaps::lower`] and
/// [`LegMaps::upper`], leg i in lane i: the same arithmetic, number by number, except that
/// the angular-velocity maps, whose axis a_i has a zero z, get exact zeros in their third
/// rows.
struct LinkLanes {
    /// Lower and upper links: J_v and J̇ẋ of the centre of mass.
    lower_v: LaneMatrix,
    lower_a: [Lanes; 3],
    upper_v: LaneMatrix,
    upper_a: [Lanes; 3],
    /// J_ω rows 0 and 1 (row 2 is zero) and J̇ẋ of ω by its two first components.
    lower_w: [[Lanes; 3]; 2],
    upper_w: [[Lanes; 3]; 2],
    lower_w2: [Lanes; 2],
    upper_w2: [Lanes; 2],
}

impl LinkLanes {
    /// The links' maps of the legs `m`, centres of mass at d1 from B_i and d2 from the elbow
    /// (m), l1 (m) the lower link's length.
    #[inline(always)]
    fn new(m: &LegLanes, l1: f64, d1: f64, d2: f64) -> LinkLanes {
        let (jt, jp, axis) = (&m.jt, &m.jp, &m.axis);
        let (de_theta, de_phi) = (&m.de_theta, &m.de_phi);
        let td2 = m.td.component_mul(&m.td);
        let pd2 = m.pd.component_mul(&m.pd);
        let (jt_d1, jt_l1, jp_d2) = (
            [jt[0] * d1, jt[1] * d1, jt[2] * d1],
            [jt[0] * l1, jt[1] * l1, jt[2] * l1],
            [jp[0] * d2, jp[1] * d2, jp[2] * d2],
        );
        let lv = |r: usize, c: usize| de_theta[r].component_mul(&jt_d1[c]);
        let uv = |r: usize, c: usize| {
            de_theta[r].component_mul(&jt_l1[c]) + de_phi[r].component_mul(&jp_d2[c])
        };
        let la = |r: usize| de_theta[r].component_mul(&m.t2) - m.e_theta[r].component_mul(&td2);
        let ua = |r: usize| de_phi[r].component_mul(&m.p2) - m.e_phi[r].component_mul(&pd2);
        let lower_acc = [la(0), la(1), la(2)];
        let upper_acc = [ua(0), ua(1), ua(2)];
        let w = |r: usize, j: &[Lanes; 3]| {
            [
                axis[r].component_mul(&j[0]),
                axis[r].component_mul(&j[1]),
                axis[r].component_mul(&j[2]),
            ]
        };
        LinkLanes {
            lower_v: [
                [lv(0, 0), lv(0, 1), lv(0, 2)],
                [lv(1, 0), lv(1, 1), lv(1, 2)],
                [lv(2, 0), lv(2, 1), lv(2, 2)],
            ],
            lower_a: [lower_acc[0] * d1, lower_acc[1] * d1, lower_acc[2] * d1],
            upper_v: [
                [uv(0, 0), uv(0, 1), uv(0, 2)],
                [uv(1, 0), uv(1, 1), uv(1, 2)],
                [uv(2, 0), uv(2, 1), uv(2, 2)],
            ],
            upper_a: [
                lower_acc[0] * l1 + upper_acc[0] * d2,
                lower_acc[1] * l1 + upper_acc[1] * d2,
                lower_acc[2] * l1 + upper_acc[2] * d2,
            ],
            lower_w: [w(0, jt), w(1, jt)],
            upper_w: [w(0, jp), w(1, jp)],
            lower_w2: [axis[0].component_mul(&m.t2), axis[1].component_mul(&m.t2)],
            upper_w2: [axis[0].component_mul(&m.p2), axis[1].component_mul(&m.p2)],
        }
    }

    /// An angular-velocity map of leg i from its J_ω rows 0 and 1 and J̇ẋ components.
    #[inline(always)]
    fn omega(w: &[[Lanes; 3]; 2], w2: &[Lanes; 2], i: usize) -> TaskMap {
        TaskMap {
            j: Matrix3::new(
                w[0][0][i], w[0][1][i], w[0][2][i], w[1][0][i], w[1][1][i], w[1][2][i], 0.0, 0.0,
                0.0,
            ),
            jdot_xdot: Vector3::new(w2[0][i], w2[1][i], 0.0),
        }
    }

    /// The lower link of leg i.
    #[inline(always)]
    fn lower(&self, i: usize) -> BodyMaps {
        BodyMaps {
            v: TaskMap {
                j: lane_matrix(&self.lower_v, i),
                jdot_xdot: lane_vector(&self.lower_a, i),
            },
            omega: LinkLanes::omega(&self.lower_w, &self.lower_w2, i),
        }
    }

    /// The upper link of leg i.
    #[inline(always)]
    fn upper(&self, i: usize) -> BodyMaps {
        BodyMaps {
            v: TaskMap {
                j: lane_matrix(&self.upper_v, i),
                jdot_xdot: lane_vector(&self.upper_a, i),
            },
            omega: LinkLanes::omega(&self.upper_w, &self.upper_w2, i),
        }
    }
}

impl LegLanes {
    /// The legs' maps at the joints' cosines and sines `cs`, given 1/l2 (1/m), the
    /// platform's J_O7, J_ω and second-order terms, the sphere-centre offsets from O7 (m,
    /// base frame) and ẋ.
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    fn new(
        cs: &JointCosSin,
        model: &Model,
        inv_l2: f64,
        j_o7: &Matrix3<f64>,
        j_omega: &Matrix3<f64>,
        spheres: &[Vector3<f64>; 3],
        pl: &PlatformSecondOrder,
        x_dot: &Vector3<f64>,
    ) -> LegLanes {
        debug_assert!(platform_structure_holds(j_o7, j_omega, pl));
        let (l1, l2) = (model.l1(), model.l2());
        let ux = Lanes::from_fn(|i, _| LEG_DIRECTIONS[i].0);
        let uy = Lanes::from_fn(|i, _| LEG_DIRECTIONS[i].1);
        let (ct, st) = (Lanes::from(cs.cos_theta), Lanes::from(cs.sin_theta));
        let (cp, sp) = (Lanes::from(cs.cos_phi), Lanes::from(cs.sin_phi));
        // e(β) = (cos β u, −sin β), e′(β) = (−sin β u, −cos β), a = (−u_y, u_x, 0).
        let e_theta = [ct.component_mul(&ux), ct.component_mul(&uy), -st];
        let de_theta = [(-st).component_mul(&ux), (-st).component_mul(&uy), -ct];
        let e_phi = [cp.component_mul(&ux), cp.component_mul(&uy), -sp];
        let de_phi = [(-sp).component_mul(&ux), (-sp).component_mul(&uy), -cp];
        let axis = [-uy, ux];
        let sin_pt = sp.component_mul(&ct) - cp.component_mul(&st);
        let cos_pt = cp.component_mul(&ct) + sp.component_mul(&st);
        let q = [
            Lanes::new(spheres[0].x, spheres[1].x, spheres[2].x),
            Lanes::new(spheres[0].y, spheres[1].y, spheres[2].y),
            Lanes::new(spheres[0].z, spheres[1].z, spheres[2].z),
        ];
        // ω_k × q, lane by lane.
        let cross = |w: &Vector3<f64>| {
            [
                q[2] * w.y - q[1] * w.z,
                q[0] * w.z - q[2] * w.x,
                q[1] * w.x - q[0] * w.y,
            ]
        };
        let dot = |a: &[Lanes; 3], b: &[Lanes; 3]| {
            a[0].component_mul(&b[0]) + a[1].component_mul(&b[1]) + a[2].component_mul(&b[2])
        };
        // (V4): columns 1 and 2 of J_S = J_O7 − [q]× J_ω.
        let column = |k: usize| {
            let c = cross(&j_omega.column(k).into_owned());
            [
                c[0].add_scalar(j_o7[(0, k)]),
                c[1].add_scalar(j_o7[(1, k)]),
                c[2],
            ]
        };
        let js = [column(1), column(2)];
        // (V5).
        let a = [e_phi[2], dot(&e_phi, &js[0]), dot(&e_phi, &js[1])];
        let b = sin_pt * l1;
        let inv_b = Lanes::new(1.0 / b.x, 1.0 / b.y, 1.0 / b.z);
        let k = cos_pt * l1;
        let jt = [
            a[0].component_mul(&inv_b),
            a[1].component_mul(&inv_b),
            a[2].component_mul(&inv_b),
        ];
        let dp = [de_phi[2], dot(&de_phi, &js[0]), dot(&de_phi, &js[1])];
        let jp_c = |c: usize| (dp[c] - jt[c].component_mul(&k)) * inv_l2;
        let jp = [jp_c(0), jp_c(1), jp_c(2)];
        // (A4) with the zero z of O7's second-order term: α₂ × q + ω × (ω × q) = M q with
        // M = [α₂]× + ω ωᵀ − |ω|² I, formed once for the three legs (the diagonal as
        // −(ω_j² + ω_k²), without the cancellation of ω_i² − |ω|²).
        let (o, al) = (&pl.omega, &pl.alpha2);
        let (xx, yy, zz) = (o.x * o.x, o.y * o.y, o.z * o.z);
        let (xy, xz, yz) = (o.x * o.y, o.x * o.z, o.y * o.z);
        #[rustfmt::skip]
        let mm = [
            [-(yy + zz), xy - al.z, xz + al.y],
            [xy + al.z, -(xx + zz), yz - al.x],
            [xz - al.y, yz + al.x, -(xx + yy)],
        ];
        let mq = |r: usize| q[0] * mm[r][0] + q[1] * mm[r][1] + q[2] * mm[r][2];
        let s2 = [
            mq(0).add_scalar(pl.o72.x),
            mq(1).add_scalar(pl.o72.y),
            mq(2),
        ];
        // (A5).
        let rate = |j: &[Lanes; 3]| j[0] * x_dot.x + j[1] * x_dot.y + j[2] * x_dot.z;
        let (td, pd) = (rate(&jt), rate(&jp));
        let td2 = td.component_mul(&td);
        let pd2 = pd.component_mul(&pd);
        let t2 = (dot(&e_phi, &s2) + k.component_mul(&td2) + pd2 * l2).component_mul(&inv_b);
        let p2 = (dot(&de_phi, &s2) - k.component_mul(&t2) - b.component_mul(&td2)) * inv_l2;
        LegLanes {
            js,
            s2,
            a,
            b,
            jt,
            jp,
            td,
            pd,
            t2,
            p2,
            e_theta,
            de_theta,
            e_phi,
            de_phi,
            axis,
        }
    }

    /// The sphere centre's map of leg i.
    #[inline(always)]
    fn sphere(&self, i: usize) -> TaskMap {
        TaskMap {
            j: Matrix3::new(
                0.0,
                self.js[0][0][i],
                self.js[1][0][i],
                0.0,
                self.js[0][1][i],
                self.js[1][1][i],
                1.0,
                self.js[0][2][i],
                self.js[1][2][i],
            ),
            jdot_xdot: lane_vector(&self.s2, i),
        }
    }
}

impl KinematicState {
    /// The state of a pose, its joints (`angles` and `cos_sin`, whose leg trigonometry is
    /// formed here) and ẋ: every map (V1–V6, A1–A6) written once, into the state itself, the
    /// legs' and links' maps for the three legs at once ([`LegLanes`], [`LinkLanes`]). The
    /// caller has checked that no leg is singular. The maps of [`compute`] to round-off.
    /// Not inlined: returned from a call, the state is written straight into
    /// the caller's destination (the `Ok` of a `Result`, or `*self`); built inline it would
    /// be assembled aside and copied there.
    #[inline(never)]
    fn with_maps(
        model: &Model,
        pose: &Pose,
        angles: &[SolutionAngles; 3],
        cos_sin: &JointCosSin,
        x_dot: &Vector3<f64>,
    ) -> KinematicState {
        let p = model.p();
        let frame = PlatformFrame::new(model, pose);
        let (j_omega, j_dep, j_o7) = frame.jacobians(p);
        let pl = PlatformSecondOrder::new(&frame, p, &j_omega, x_dot);
        let inv_l2 = 1.0 / model.l2();
        let (d1, d2) = (
            model.lower_link().com_distance,
            model.upper_link().com_distance,
        );
        let m = LegLanes::new(
            cos_sin,
            model,
            inv_l2,
            &j_o7,
            &j_omega,
            &frame.spheres,
            &pl,
            x_dot,
        );
        let omega = TaskMap {
            j: j_omega,
            jdot_xdot: pl.alpha2,
        };
        let links = LinkLanes::new(&m, model.l1(), d1, d2);
        let normal = NormalTerms::new(&frame, &j_omega, &pl);
        KinematicState {
            pose: *pose,
            angles: *angles,
            cos_sin: *cos_sin,
            x_dot: *x_dot,
            dependent: TaskMap {
                j: j_dep,
                jdot_xdot: pl.dep2,
            },
            o7: TaskMap {
                j: j_o7,
                jdot_xdot: pl.o72,
            },
            omega,
            spheres: [m.sphere(0), m.sphere(1), m.sphere(2)],
            theta: TaskMap {
                j: Matrix3::from_columns(&m.jt),
                jdot_xdot: m.t2,
            },
            phi: TaskMap {
                j: Matrix3::from_columns(&m.jp),
                jdot_xdot: m.p2,
            },
            lower: [links.lower(0), links.lower(1), links.lower(2)],
            upper: [links.upper(0), links.upper(1), links.upper(2)],
            // Called directly, not through a closure shared with the payload: such a closure
            // is not inlined.
            platform: platform_body_fast(
                &frame,
                &j_o7,
                &j_omega,
                &pl,
                &omega,
                &normal,
                model.platform().com_uvw(),
            ),
            payload: model.payload().map(|b| {
                platform_body_fast(&frame, &j_o7, &j_omega, &pl, &omega, &normal, b.com_uvw())
            }),
            constraints: LegConstraints {
                a: Matrix3::from_columns(&m.a),
                b: m.b,
            },
        }
    }
}

/// The first-order maps of the legs and the platform with their second-order terms (V1–V5,
/// A1–A5) by the general leg maps ([`LegMaps::new`]): what every map of the reference route
/// ([`compute`]) is built from. The caller has checked that no leg is singular.
pub(crate) struct StateCore {
    /// J_ω, J of (O7x, O7y, ψz), J_O7 (V1–V3).
    pub(crate) j_omega: Matrix3<f64>,
    pub(crate) j_dep: Matrix3<f64>,
    pub(crate) j_o7: Matrix3<f64>,
    /// The platform's second-order terms (A1–A3).
    pub(crate) pl: PlatformSecondOrder,
    /// θ and φ maps (V5, A5).
    pub(crate) theta: TaskMap,
    pub(crate) phi: TaskMap,
    /// θ̇_i and φ̇_i at the state's ẋ (rad/s).
    pub(crate) theta_dot: [f64; 3],
    pub(crate) phi_dot: [f64; 3],
    /// Sphere-centre maps (V4, A4).
    pub(crate) spheres: [TaskMap; 3],
    /// A and B (V5).
    pub(crate) constraints: LegConstraints,
}

impl StateCore {
    /// The maps at the platform frame `frame`, the legs `legs` and the task rates ẋ.
    #[inline(always)]
    pub(crate) fn new(
        model: &Model,
        frame: &PlatformFrame,
        legs: &[LegTrig; 3],
        x_dot: &Vector3<f64>,
    ) -> StateCore {
        let (l1, l2) = (model.l1(), model.l2());
        let (j_omega, j_dep, j_o7) = frame.jacobians(model.p());
        let pl = PlatformSecondOrder::new(frame, model.p(), &j_omega, x_dot);
        let mut core = StateCore {
            j_omega,
            j_dep,
            j_o7,
            pl,
            theta: TaskMap::ZERO,
            phi: TaskMap::ZERO,
            theta_dot: [0.0; 3],
            phi_dot: [0.0; 3],
            spheres: [TaskMap::ZERO; 3],
            constraints: LegConstraints {
                a: Matrix3::zeros(),
                b: Vector3::zeros(),
            },
        };
        for (i, leg) in legs.iter().enumerate() {
            let m = LegMaps::new(
                leg,
                l1,
                l2,
                &j_o7,
                &j_omega,
                &frame.spheres[i],
                &core.pl,
                x_dot,
            );
            core.constraints.a.set_row(i, &m.a);
            core.constraints.b[i] = m.b;
            core.theta.j.set_row(i, &m.jt);
            core.theta.jdot_xdot[i] = m.t2;
            core.phi.j.set_row(i, &m.jp);
            core.phi.jdot_xdot[i] = m.p2;
            core.theta_dot[i] = m.td;
            core.phi_dot[i] = m.pd;
            core.spheres[i] = TaskMap {
                j: m.j_s,
                jdot_xdot: m.s2,
            };
        }
        core
    }

    /// The platform's angular-velocity map.
    #[inline(always)]
    pub(crate) fn omega(&self) -> TaskMap {
        TaskMap {
            j: self.j_omega,
            jdot_xdot: self.pl.alpha2,
        }
    }

    /// The map of O7.
    #[inline(always)]
    pub(crate) fn o7(&self) -> TaskMap {
        TaskMap {
            j: self.j_o7,
            jdot_xdot: self.pl.o72,
        }
    }
}

/// What the virtual-work torques read of a state: the platform's maps (V1–V3, A1–A3) and
/// the θ and φ maps of the legs (V5, A5) by [`LegMaps::fast`], with the rates θ̇, φ̇ at the
/// state's ẋ. The maps of [`StateCore`] to round-off, without the sphere-centre maps, the
/// leg closure and the dependent coordinates' map; each map is formed whole, none filled
/// row by row. The caller has checked that no leg is singular.
pub(crate) struct TorqueCore {
    /// J_ω and J_O7 (V2, V3).
    pub(crate) j_omega: Matrix3<f64>,
    pub(crate) j_o7: Matrix3<f64>,
    /// The platform's second-order terms (A1–A3).
    pub(crate) pl: PlatformSecondOrder,
    /// θ and φ maps (V5, A5).
    pub(crate) theta: TaskMap,
    pub(crate) phi: TaskMap,
    /// θ̇ and φ̇ at the state's ẋ (rad/s).
    pub(crate) theta_dot: Vector3<f64>,
    pub(crate) phi_dot: Vector3<f64>,
}

impl TorqueCore {
    /// The maps at the platform frame `frame`, the legs `legs` and the task rates ẋ.
    #[inline(always)]
    pub(crate) fn new(
        model: &Model,
        frame: &PlatformFrame,
        legs: &[LegTrig; 3],
        x_dot: &Vector3<f64>,
    ) -> TorqueCore {
        let (l1, l2) = (model.l1(), model.l2());
        let inv_l2 = 1.0 / l2;
        let (j_omega, _, j_o7) = frame.jacobians(model.p());
        let pl = PlatformSecondOrder::new(frame, model.p(), &j_omega, x_dot);
        let leg = |i: usize| {
            LegMaps::fast(
                &legs[i],
                l1,
                l2,
                inv_l2,
                &j_o7,
                &j_omega,
                &frame.spheres[i],
                &pl,
                x_dot,
            )
        };
        let m = [leg(0), leg(1), leg(2)];
        TorqueCore {
            j_omega,
            j_o7,
            theta: TaskMap {
                j: Matrix3::from_rows(&[m[0].jt, m[1].jt, m[2].jt]),
                jdot_xdot: Vector3::new(m[0].t2, m[1].t2, m[2].t2),
            },
            phi: TaskMap {
                j: Matrix3::from_rows(&[m[0].jp, m[1].jp, m[2].jp]),
                jdot_xdot: Vector3::new(m[0].p2, m[1].p2, m[2].p2),
            },
            theta_dot: Vector3::new(m[0].td, m[1].td, m[2].td),
            phi_dot: Vector3::new(m[0].pd, m[1].pd, m[2].pd),
            pl,
        }
    }
}

/// Every map of the state in one pass: the first- and second-order maps of [`StateCore`]
/// (V1–V5, A1–A5), then those of the bodies (V4, V6, A4, A6). The caller has checked that
/// no leg is singular. Inlined so that the state is built in its destination.
#[inline(always)]
fn compute(
    model: &Model,
    pose: &Pose,
    frame: &PlatformFrame,
    angles: [SolutionAngles; 3],
    cos_sin: &JointCosSin,
    legs: &[LegTrig; 3],
    x_dot: &Vector3<f64>,
) -> KinematicState {
    let l1 = model.l1();
    let (d1, d2) = (
        model.lower_link().com_distance,
        model.upper_link().com_distance,
    );
    let core = StateCore::new(model, frame, legs, x_dot);
    let omega = core.omega();
    let (j_o7, j_omega) = (&core.j_o7, &core.j_omega);
    // Platform-fixed bodies (V4, A4).
    let body = |c: Vector3<f64>| platform_body(frame, j_o7, j_omega, &core.pl, &omega, c);
    // The legs' maps as the core keeps them, for the links (V6, A6).
    let leg = |i: usize| LegMaps {
        j_s: core.spheres[i].j,
        s2: core.spheres[i].jdot_xdot,
        a: core.constraints.a.row(i).into_owned(),
        b: core.constraints.b[i],
        jt: core.theta.j.row(i).into_owned(),
        jp: core.phi.j.row(i).into_owned(),
        td: core.theta_dot[i],
        pd: core.phi_dot[i],
        t2: core.theta.jdot_xdot[i],
        p2: core.phi.jdot_xdot[i],
    };
    let lower = |i: usize| leg(i).lower(&legs[i], d1);
    let upper = |i: usize| leg(i).upper(&legs[i], l1, d2);
    KinematicState {
        pose: *pose,
        angles,
        cos_sin: *cos_sin,
        x_dot: *x_dot,
        dependent: TaskMap {
            j: core.j_dep,
            jdot_xdot: core.pl.dep2,
        },
        o7: core.o7(),
        omega,
        spheres: core.spheres,
        theta: core.theta,
        phi: core.phi,
        // Written out: `array::from_fn` of the closures is not inlined.
        lower: [lower(0), lower(1), lower(2)],
        upper: [upper(0), upper(1), upper(2)],
        platform: body(model.platform().com_uvw()),
        payload: model.payload().map(|p| body(p.com_uvw())),
        constraints: core.constraints,
    }
}
