//! Forward dynamics of the reduced 3-DOF model in the task coordinates x = (O7z, ψx, ψy).
//!
//! Every inverse-dynamics method of this crate gives τ = ID(x, ẋ, ẍ), and τ is affine in ẍ
//! (the equations of motion are linear in the accelerations):
//!
//! ```text
//!   τ = M(x) ẍ + h(x, ẋ),   h(x, ẋ) = ID(x, ẋ, 0),   M(x) e_k = ID(x, 0, e_k) − ID(x, 0, 0)
//! ```
//!
//! M (3×3, the task-space inertia seen through the actuators, N·m per unit ẍ) and h (gravity,
//! payload, external force and velocity terms, N·m) are obtained from four ID evaluations;
//! forward dynamics is then ẍ = M⁻¹ (τ − h). M is symmetric only after multiplying by J_θᵀ,
//! which is not needed here: a plain LU solve is used.

use nalgebra::{Matrix3, Vector3};

use crate::dynamics::{Method, TaskState};
use crate::kinematics::inverse::WorkingMode;
use crate::{KinematicsError, Model};

/// The reduced model of one machine: a model, the legs' working mode and the ID method.
#[derive(Debug, Clone, Copy)]
pub struct ReducedModel<'a> {
    /// The mechanism and load case (kg, m, N).
    pub model: &'a Model,
    /// Working mode of the legs.
    pub mode: WorkingMode,
    /// Inverse-dynamics method the model is built from.
    pub method: Method,
}

impl<'a> ReducedModel<'a> {
    /// A reduced model over `model` in `mode` using the virtual-work method.
    pub fn new(model: &'a Model, mode: WorkingMode) -> Self {
        ReducedModel {
            model,
            mode,
            method: Method::VirtualWork,
        }
    }

    fn id(
        &self,
        x: Vector3<f64>,
        x_dot: Vector3<f64>,
        x_ddot: Vector3<f64>,
    ) -> Result<Vector3<f64>, KinematicsError> {
        self.method.inverse_dynamics(
            self.model,
            &TaskState {
                x,
                x_dot,
                x_ddot,
                mode: self.mode,
            },
        )
    }

    /// (M(x), h(x, ẋ)) with τ = M ẍ + h.
    pub fn mass_and_bias(
        &self,
        x: &Vector3<f64>,
        x_dot: &Vector3<f64>,
    ) -> Result<(Matrix3<f64>, Vector3<f64>), KinematicsError> {
        let h = self.id(*x, *x_dot, Vector3::zeros())?;
        let h0 = if x_dot.iter().all(|v| *v == 0.0) {
            h
        } else {
            self.id(*x, Vector3::zeros(), Vector3::zeros())?
        };
        let mut m = Matrix3::zeros();
        for k in 0..3 {
            let col = self.id(*x, Vector3::zeros(), Vector3::ith(k, 1.0))? - h0;
            m.set_column(k, &col);
        }
        Ok((m, h))
    }

    /// ẍ = M⁻¹ (τ − h) for actuator torques τ (N·m).
    pub fn acceleration(
        &self,
        x: &Vector3<f64>,
        x_dot: &Vector3<f64>,
        tau: &Vector3<f64>,
    ) -> Result<Vector3<f64>, KinematicsError> {
        let (m, h) = self.mass_and_bias(x, x_dot)?;
        m.lu()
            .solve(&(tau - h))
            .ok_or_else(|| KinematicsError::Singular {
                kind: "parallel (platform)",
                detail: format!(
                    "the reduced mass matrix is singular at x = ({:.6} m, {:.4} deg, {:.4} deg)",
                    x.x,
                    x.y.to_degrees(),
                    x.z.to_degrees()
                ),
            })
    }
}

/// State of the reduced model: x and ẋ.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReducedState {
    /// x = (O7z, ψx, ψy) (m, rad, rad).
    pub x: Vector3<f64>,
    /// ẋ (m/s, rad/s, rad/s).
    pub x_dot: Vector3<f64>,
}

/// One classical Runge–Kutta step of length `dt` (s) with torques τ(t, state) (N·m).
pub fn rk4_step(
    plant: &ReducedModel<'_>,
    t: f64,
    s: &ReducedState,
    dt: f64,
    tau: &mut impl FnMut(f64, &ReducedState) -> Vector3<f64>,
) -> Result<ReducedState, KinematicsError> {
    let f = |t: f64,
             s: &ReducedState,
             tau: &mut dyn FnMut(f64, &ReducedState) -> Vector3<f64>|
     -> Result<(Vector3<f64>, Vector3<f64>), KinematicsError> {
        let u = tau(t, s);
        Ok((s.x_dot, plant.acceleration(&s.x, &s.x_dot, &u)?))
    };
    let add = |s: &ReducedState, k: &(Vector3<f64>, Vector3<f64>), h: f64| ReducedState {
        x: s.x + k.0 * h,
        x_dot: s.x_dot + k.1 * h,
    };
    let k1 = f(t, s, tau)?;
    let k2 = f(t + 0.5 * dt, &add(s, &k1, 0.5 * dt), tau)?;
    let k3 = f(t + 0.5 * dt, &add(s, &k2, 0.5 * dt), tau)?;
    let k4 = f(t + dt, &add(s, &k3, dt), tau)?;
    Ok(ReducedState {
        x: s.x + (k1.0 + 2.0 * k2.0 + 2.0 * k3.0 + k4.0) * (dt / 6.0),
        x_dot: s.x_dot + (k1.1 + 2.0 * k2.1 + 2.0 * k3.1 + k4.1) * (dt / 6.0),
    })
}
