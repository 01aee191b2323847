//! Task-space dynamics of the reduced 3-DOF model in the task coordinates x = (O7z, ψx, ψy):
//! the task-space mass matrix M_x, the bias load L(0), the actuator-space form τ = M ẍ + h
//! and the static (holding) torques.
//!
//! # Equations of motion
//!
//! The principle of virtual work (SPEC §4.1, [`crate::dynamics::virtual_work`]) reads
//! J_θᵀ τ + L(ẍ) = 0, where L is the task-space generalized load of everything but the
//! actuators: gravity, the external force, and the inertia (D'Alembert) loads. Every body
//! velocity is a Jacobian times ẋ (v_G = J_v ẋ, ω = J_ω ẋ), and its acceleration is
//! a_G = J_v ẍ + J̇_v ẋ, α = J_ω ẍ + J̇_ω ẋ, so L is affine in ẍ:
//!
//! ```text
//!   L(ẍ) = L(0) − M_x ẍ,      M_x = Σ_bodies ( m J_vᵀ J_v + J_ωᵀ I_w J_ω )             (R1)
//! ```
//!
//! (for a leg link I_w is the scalar moment about its centre-of-mass axis, parallel to the
//! joint axis; for the platform and payload I_w = R·diag(I)·Rᵀ). M_x is the task-space mass
//! matrix: the kinetic energy is T = ½ ẋᵀ M_x ẋ, so M_x is symmetric positive definite
//! wherever the velocity maps exist. L(0) collects gravity, the external force, J̇ẋ terms and
//! the gyroscopic terms ω × I_w ω. The equations of motion and their actuator-space form:
//!
//! ```text
//!   M_x ẍ = J_θᵀ τ + L(0)                                                             (R2)
//!   τ = M ẍ + h,    M = J_θ⁻ᵀ M_x,    h = −J_θ⁻ᵀ L(0)                                  (R3)
//! ```
//!
//! # Drives
//!
//! With an `[actuator]` section τ is the drive torque τ_rigid + N² J_m θ̈ + f(θ̇), f the
//! friction b θ̇ + f_c sign(θ̇) ([`crate::actuator`]). With θ̇ = J_θ ẋ, θ̈ = J_θ ẍ + J̇_θ ẋ
//! the drives enter (R1) and L(0) as
//!
//! ```text
//!   M_x += N² J_m J_θᵀ J_θ,    L(0) −= J_θᵀ (N² J_m J̇_θ ẋ + f(θ̇))                          (R5)
//! ```
//!
//! [`TaskDynamics::new`] uses the exact friction (inverse dynamics, control);
//! [`TaskDynamics::for_integration`] the regularised Coulomb friction of the plants.

use nalgebra::{Matrix3, Vector3};

use super::error::{DynamicsError, DynamicsSingularCause};
use crate::actuator::Actuator;
use crate::dynamics::virtual_work::generalized_loads;
use crate::kinematics::velocity::KinematicState;
use crate::Model;

/// The task-space equations of motion (R2) at one state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TaskDynamics {
    /// M_x (R1): symmetric positive definite task-space mass matrix, T = ½ ẋᵀ M_x ẋ
    /// (units: kg for the O7z entry, kg·m per rad for the mixed ones, kg·m² per rad² for the
    /// angle ones).
    pub mass: Matrix3<f64>,
    /// L(0): generalized load of gravity, the external force and the velocity terms at
    /// ẍ = 0 (N for the O7z row, N·m for the ψ rows).
    pub bias: Vector3<f64>,
    /// J_θ (θ̇ = J_θ ẋ; rad per m, rad per rad).
    pub j_theta: Matrix3<f64>,
}

impl TaskDynamics {
    /// M_x (R1), L(0) and J_θ of a prepared kinematic state (whose ẋ is used), with the
    /// drives (R5) and their exact friction.
    #[must_use]
    pub fn new(model: &Model, ks: &KinematicState) -> TaskDynamics {
        Self::with_friction(model, ks, |a, v| a.friction_torque(v))
    }

    /// [`TaskDynamics::new`] with the drives' Coulomb friction regularised for integration
    /// ([`crate::actuator::Actuator::smooth_friction_torque`]).
    #[must_use]
    pub fn for_integration(model: &Model, ks: &KinematicState) -> TaskDynamics {
        Self::with_friction(model, ks, |a, v| a.smooth_friction_torque(v))
    }

    fn with_friction(
        model: &Model,
        ks: &KinematicState,
        friction: impl Fn(&Actuator, f64) -> f64,
    ) -> TaskDynamics {
        let mut td = Self::rigid(model, ks);
        if let Some(a) = model.actuator() {
            // (R5).
            let j = &ks.theta.j;
            let theta_dot = ks.theta.rate(&ks.x_dot);
            let r = a.reflected_inertia();
            td.mass += j.transpose() * j * r;
            let f = Vector3::from_fn(|i, _| r * ks.theta.jdot_xdot[i] + friction(a, theta_dot[i]));
            td.bias -= j.transpose() * f;
        }
        td
    }

    /// M_x (R1), L(0) and J_θ of the rigid bodies alone (no drives).
    #[must_use]
    pub fn rigid(model: &Model, ks: &KinematicState) -> TaskDynamics {
        // (R1) body by body. Leg links: I_w is the scalar moment about the COM axis
        // parallel to the joints, and J_ω maps onto that axis (ω = θ̇ a_i or φ̇ a_i).
        let mut mass = Matrix3::zeros();
        for (link, maps) in [
            (model.lower_link(), &ks.lower),
            (model.upper_link(), &ks.upper),
        ] {
            for body in maps.iter() {
                mass += body.v.j.transpose() * body.v.j * link.mass
                    + body.omega.j.transpose() * body.omega.j * link.inertia;
            }
        }
        let r = ks.pose.rotation;
        for (body, maps) in model.platform_bodies().zip(ks.platform_bodies()) {
            let i_w = r * body.inertia_uvw() * r.transpose();
            mass += maps.v.j.transpose() * maps.v.j * body.mass
                + maps.omega.j.transpose() * i_w * maps.omega.j;
        }
        // Symmetrise: the products above are symmetric up to round-off only.
        let mass = (mass + mass.transpose()) * 0.5;
        TaskDynamics {
            mass,
            bias: generalized_loads(model, ks, &Vector3::zeros()),
            j_theta: ks.theta.j,
        }
    }

    /// ẍ = M_x⁻¹ (J_θᵀ τ + L(0)) (R2) for actuator torques τ (N·m).
    pub fn acceleration(&self, tau: &Vector3<f64>) -> Result<Vector3<f64>, DynamicsError> {
        let rhs = self.j_theta.transpose() * tau + self.bias;
        self.mass.cholesky().map(|c| c.solve(&rhs)).ok_or_else(|| {
            DynamicsError::singular(DynamicsSingularCause::TaskMassNotPositiveDefinite)
        })
    }

    /// τ = J_θ⁻ᵀ (M_x ẍ − L(0)) (R2 solved for τ): the inverse dynamics of this state.
    pub fn torques(&self, x_ddot: &Vector3<f64>) -> Result<Vector3<f64>, DynamicsError> {
        solve_jt(&self.j_theta, &(self.mass * x_ddot - self.bias))
    }

    /// (M, h) of the actuator-space form τ = M ẍ + h (R3).
    pub fn actuator_form(&self) -> Result<(Matrix3<f64>, Vector3<f64>), DynamicsError> {
        let lu = self.j_theta.transpose().lu();
        let m = lu.solve(&self.mass).ok_or_else(j_theta_singular)?;
        let h = lu.solve(&(-self.bias)).ok_or_else(j_theta_singular)?;
        Ok((m, h))
    }
}

fn j_theta_singular() -> DynamicsError {
    DynamicsError::singular(DynamicsSingularCause::JThetaLoads)
}

/// y with J_θᵀ y = b.
fn solve_jt(j_theta: &Matrix3<f64>, b: &Vector3<f64>) -> Result<Vector3<f64>, DynamicsError> {
    j_theta
        .transpose()
        .lu()
        .solve(b)
        .ok_or_else(j_theta_singular)
}

/// The static actuator torques (N·m) that hold the state's pose against gravity and the
/// external force: τ_g = −J_θ⁻ᵀ (Σ_bodies m J_vᵀ g⃗ + J_O7ᵀ F), g⃗ = (0, 0, −g). Only the
/// Jacobians of `ks` are used (not its ẋ), so this is the inverse dynamics at rest, ID(x, 0, 0).
pub fn static_torques(model: &Model, ks: &KinematicState) -> Result<Vector3<f64>, DynamicsError> {
    let g = Vector3::new(0.0, 0.0, -model.gravity());
    let mut load = ks.o7.j.transpose() * model.external_force();
    for (link, maps) in [
        (model.lower_link(), &ks.lower),
        (model.upper_link(), &ks.upper),
    ] {
        for body in maps.iter() {
            load += body.v.j.transpose() * (g * link.mass);
        }
    }
    for (body, maps) in model.platform_bodies().zip(ks.platform_bodies()) {
        load += maps.v.j.transpose() * (g * body.mass);
    }
    solve_jt(&ks.theta.j, &(-load))
}
