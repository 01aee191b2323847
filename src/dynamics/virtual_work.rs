//! Inverse dynamics by the principle of virtual work (SPEC §4.1).
//!
//! For every virtual displacement δx of the task coordinates the virtual work of the applied
//! and inertia (D'Alembert) loads vanishes. With every velocity written through the Jacobians
//! of [`KinematicState`] — δθ = J_θ δx, δr_G = J_v δx, δϑ = J_ω δx, δO7 = J_O7 δx:
//!
//! ```text
//!   τᵀ J_θ δx + Σ_bodies [ (m g⃗ − m a_G)ᵀ J_v + (−I_w α − ω × I_w ω)ᵀ J_ω ] δx + Fᵀ J_O7 δx = 0
//!   ⇒  J_θᵀ τ = −Σ_bodies [ J_vᵀ m (g⃗ − a_G) − J_ωᵀ (I_w α + ω × I_w ω) ] − J_O7ᵀ F
//! ```
//!
//! g⃗ = (0, 0, −g). Leg links turn about a fixed axis a_i, so I_w α reduces to I α along a_i
//! (I = I1 or I2 about the centre-of-mass axis parallel to the joints) and the gyroscopic term
//! vanishes. Platform and payload: I_w = R·I·Rᵀ about their centres of mass (I in uvw).
//!
//! With an `[actuator]` section the torque of actuator i is the drive torque at the joint:
//! the rigid-body τ_i above plus N² J_m θ̈_i + b θ̇_i + f_c sign(θ̇_i) ([`crate::actuator`]),
//! θ̇ = J_θ ẋ and θ̈ = J_θ ẍ + J̇_θ ẋ from the same velocity maps.

use nalgebra::Vector3;

use super::TaskState;
use crate::error::SingularCause;
use crate::kinematics::velocity::KinematicState;
use crate::{KinematicsError, Model};

/// The actuator torques τ (N·m, conjugate to θ) of a task-space state. Fails with
/// [`KinematicsError::NotFinite`] if any component of x, ẋ or ẍ is NaN or infinite.
pub fn inverse_dynamics(model: &Model, state: &TaskState) -> Result<Vector3<f64>, KinematicsError> {
    state.check_accelerations_finite()?;
    let ks = KinematicState::from_task(model, &state.x, &state.x_dot, state.mode)?;
    torques(model, &ks, &state.x_ddot)
}

/// τ (N·m) for a prepared kinematic state (whose ẋ is used) and the task accelerations ẍ:
/// the drive torques when the model has an `[actuator]` section (module documentation).
pub fn torques(
    model: &Model,
    ks: &KinematicState,
    x_ddot: &Vector3<f64>,
) -> Result<Vector3<f64>, KinematicsError> {
    let tau = rigid_torques(model, ks, x_ddot)?;
    Ok(match model.actuator() {
        None => tau,
        Some(a) => tau + a.drive_torques(&ks.theta.rate(&ks.x_dot), &ks.theta.acceleration(x_ddot)),
    })
}

/// The rigid-body part of [`torques`] (N·m): the torques without the drives.
pub fn rigid_torques(
    model: &Model,
    ks: &KinematicState,
    x_ddot: &Vector3<f64>,
) -> Result<Vector3<f64>, KinematicsError> {
    let rhs = generalized_loads(model, ks, x_ddot);
    // J_θᵀ τ = −rhs. J_θ = B⁻¹A is singular exactly where A is (a parallel singularity).
    ks.theta
        .j
        .transpose()
        .lu()
        .solve(&(-rhs))
        .ok_or_else(|| KinematicsError::singular(SingularCause::JThetaLoads))
}

/// Σ over bodies of Jᵀ·(applied + inertia loads), plus J_O7ᵀ F: the task-space generalized
/// load of everything but the actuators (N for the O7z row, N·m for the ψ rows).
pub fn generalized_loads(
    model: &Model,
    ks: &KinematicState,
    x_ddot: &Vector3<f64>,
) -> Vector3<f64> {
    let g = Vector3::new(0.0, 0.0, -model.gravity());
    let mut rhs = Vector3::zeros();
    let legs = [
        (model.lower_link(), &ks.lower),
        (model.upper_link(), &ks.upper),
    ];
    for (link, maps) in legs {
        for body in maps.iter() {
            let a_g = body.v.acceleration(x_ddot);
            let alpha = body.omega.acceleration(x_ddot);
            rhs += body.v.j.transpose() * (link.mass * (g - a_g));
            rhs -= body.omega.j.transpose() * (link.inertia * alpha);
        }
    }
    let r = ks.pose.rotation;
    for (body, maps) in model.platform_bodies().zip(ks.platform_bodies()) {
        let a_g = maps.v.acceleration(x_ddot);
        let omega = maps.omega.rate(&ks.x_dot);
        let alpha = maps.omega.acceleration(x_ddot);
        let i_w = r * body.inertia_uvw() * r.transpose();
        let iw = i_w * omega;
        rhs += maps.v.j.transpose() * (body.mass * (g - a_g));
        rhs -= maps.omega.j.transpose() * (i_w * alpha + omega.cross(&iw));
    }
    rhs + ks.o7.j.transpose() * model.external_force()
}
