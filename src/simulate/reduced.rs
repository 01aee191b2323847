//! Forward dynamics of the reduced 3-DOF model in the task coordinates x = (O7z, ψx, ψy).
//!
//! # Equations of motion
//!
//! The task-space equations M_x ẍ = J_θᵀ τ + L(0) (R2) and their actuator-space form
//! τ = M ẍ + h (R3) are derived in [`crate::dynamics::task_space`].
//!
//! Forward dynamics (R2) needs one [`KinematicState`] and one 3×3 Cholesky solve
//! ([`Formulation::Analytic`], the default). Any inverse-dynamics method of the crate gives
//! the same M and h from four evaluations, because τ = ID(x, ẋ, ẍ) is affine in ẍ:
//!
//! ```text
//!   h = ID(x, ẋ, 0),    M e_k = ID(x, 0, e_k) − ID(x, 0, 0)                             (R4)
//! ```
//!
//! ([`Formulation::Evaluated`]); (R4) is exact up to round-off (no finite differences), and
//! the tests check that both formulations agree, that ½ ẋᵀ M_x ẋ is the kinetic energy of
//! [`crate::dynamics::energy`], and that an open-loop run of the inverse-dynamics torques
//! reproduces the trajectory they came from.
//!
//! # Integration
//!
//! Classical fixed-step RK4 on the first-order system (x, ẋ)' = (ẋ, ẍ(x, ẋ, τ)) with
//! torques τ(t, state) evaluated at every stage ([`rk4_step`]). Everything is fixed-size; no
//! step allocates. With an `[actuator]` section the drives are part of the equations (R5 of
//! [`crate::dynamics::task_space`]) and their Coulomb friction is regularised
//! ([`crate::actuator`]).

use nalgebra::{Matrix3, Vector3};

use crate::dynamics::error::{DynamicsError, DynamicsSingularCause};
use crate::dynamics::task_space::TaskDynamics;
use crate::dynamics::{InverseDynamicsFn, TaskState};
use crate::kinematics::inverse::WorkingMode;
use crate::kinematics::velocity::KinematicState;
use crate::{KinematicsError, Model};

/// How a [`ReducedModel`] forms its equations of motion.
#[derive(Debug, Clone, Copy)]
pub enum Formulation {
    /// The task-space mass matrix (R1) and bias load of one [`KinematicState`]; ẍ from
    /// (R2) by a Cholesky solve. The default and the fastest (about one velocity analysis
    /// per evaluation).
    Analytic,
    /// M and h from four evaluations (R4) of an inverse-dynamics method (three when ẋ = 0);
    /// ẍ = M⁻¹ (τ − h) by LU. Slower; lets the plant be built on Lagrange's equations or on
    /// the multibody module instead of the virtual-work maps.
    Evaluated(InverseDynamicsFn),
}

/// The reduced model of one machine: a model, the legs' working mode and the formulation.
#[derive(Debug, Clone, Copy)]
pub struct ReducedModel<'a> {
    /// The mechanism and load case (kg, m, N).
    pub model: &'a Model,
    /// Working mode of the legs.
    pub mode: WorkingMode,
    /// How M and h are formed.
    pub formulation: Formulation,
}

impl<'a> ReducedModel<'a> {
    /// A reduced model over `model` in `mode` with the [`Formulation::Analytic`] equations.
    pub fn new(model: &'a Model, mode: WorkingMode) -> Self {
        ReducedModel {
            model,
            mode,
            formulation: Formulation::Analytic,
        }
    }

    /// A reduced model whose M and h come from four evaluations (R4) of `method` (e.g.
    /// [`crate::dynamics::lagrange::inverse_dynamics`]).
    pub fn evaluated(model: &'a Model, mode: WorkingMode, method: InverseDynamicsFn) -> Self {
        ReducedModel {
            model,
            mode,
            formulation: Formulation::Evaluated(method),
        }
    }

    fn id(
        &self,
        method: InverseDynamicsFn,
        x: Vector3<f64>,
        x_dot: Vector3<f64>,
        x_ddot: Vector3<f64>,
    ) -> Result<Vector3<f64>, DynamicsError> {
        method(
            self.model,
            &TaskState {
                x,
                x_dot,
                x_ddot,
                mode: self.mode,
            },
        )
    }

    /// The kinematic state (every Jacobian) of (x, ẋ) in this model's working mode.
    pub fn kinematics(
        &self,
        x: &Vector3<f64>,
        x_dot: &Vector3<f64>,
    ) -> Result<KinematicState, KinematicsError> {
        KinematicState::from_task(self.model, x, x_dot, self.mode)
    }

    /// (M(x), h(x, ẋ)) of the actuator-space form τ = M ẍ + h (R3; R4 when evaluated).
    /// M in N·m per (m/s², rad/s², rad/s²), h in N·m.
    pub fn mass_and_bias(
        &self,
        x: &Vector3<f64>,
        x_dot: &Vector3<f64>,
    ) -> Result<(Matrix3<f64>, Vector3<f64>), DynamicsError> {
        let method = match self.formulation {
            Formulation::Analytic => {
                return TaskDynamics::new(self.model, &self.kinematics(x, x_dot)?).actuator_form()
            }
            Formulation::Evaluated(m) => m,
        };
        let h = self.id(method, *x, *x_dot, Vector3::zeros())?;
        let h0 = if x_dot.iter().all(|v| *v == 0.0) {
            h
        } else {
            self.id(method, *x, Vector3::zeros(), Vector3::zeros())?
        };
        let mut m = Matrix3::zeros();
        for k in 0..3 {
            let col = self.id(method, *x, Vector3::zeros(), Vector3::ith(k, 1.0))? - h0;
            m.set_column(k, &col);
        }
        Ok((m, h))
    }

    /// ẍ (m/s², rad/s², rad/s²) under actuator torques τ (N·m): (R2), or M⁻¹ (τ − h) when
    /// evaluated.
    pub fn acceleration(
        &self,
        x: &Vector3<f64>,
        x_dot: &Vector3<f64>,
        tau: &Vector3<f64>,
    ) -> Result<Vector3<f64>, DynamicsError> {
        if matches!(self.formulation, Formulation::Analytic) {
            return TaskDynamics::for_integration(self.model, &self.kinematics(x, x_dot)?)
                .acceleration(tau);
        }
        let (m, mut h) = self.mass_and_bias(x, x_dot)?;
        if let Some(a) = self.model.actuator().filter(|a| a.coulomb != 0.0) {
            // The Coulomb friction of h regularised for integration (crate::actuator).
            let theta_dot = self.kinematics(x, x_dot)?.theta.rate(x_dot);
            for i in 0..3 {
                h[i] += a.smoothing_difference(theta_dot[i]);
            }
        }
        m.lu().solve(&(tau - h)).ok_or_else(|| {
            DynamicsError::singular(DynamicsSingularCause::ReducedMassMatrix { x: [x.x, x.y, x.z] })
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

impl ReducedState {
    /// The state at rest at x.
    pub fn at_rest(x: Vector3<f64>) -> ReducedState {
        ReducedState {
            x,
            x_dot: Vector3::zeros(),
        }
    }
}

/// One classical Runge–Kutta step of length `dt` (s) from time `t` (s) with torques
/// τ(t, state) (N·m) evaluated at each of the four stages:
///
/// ```text
///   k1 = f(t, y),  k2 = f(t + h/2, y + h/2 k1),  k3 = f(t + h/2, y + h/2 k2),
///   k4 = f(t + h, y + h k3),   y ← y + h/6 (k1 + 2 k2 + 2 k3 + k4),
///   y = (x, ẋ),  f = (ẋ, ẍ(x, ẋ, τ(t, y))).
/// ```
///
/// For a torque held constant over the step (a zero-order hold), pass `|_, _| Ok(tau)`. An
/// error of the torque function or of the dynamics (a pose out of reach, a singularity)
/// ends the step.
pub fn rk4_step(
    plant: &ReducedModel<'_>,
    t: f64,
    s: &ReducedState,
    dt: f64,
    tau: &mut impl FnMut(f64, &ReducedState) -> Result<Vector3<f64>, DynamicsError>,
) -> Result<ReducedState, DynamicsError> {
    let mut f = |t: f64, s: &ReducedState| -> Result<ReducedState, DynamicsError> {
        let u = tau(t, s)?;
        Ok(ReducedState {
            x: s.x_dot,
            x_dot: plant.acceleration(&s.x, &s.x_dot, &u)?,
        })
    };
    let add = |s: &ReducedState, k: &ReducedState, h: f64| ReducedState {
        x: s.x + k.x * h,
        x_dot: s.x_dot + k.x_dot * h,
    };
    let k1 = f(t, s)?;
    let k2 = f(t + 0.5 * dt, &add(s, &k1, 0.5 * dt))?;
    let k3 = f(t + 0.5 * dt, &add(s, &k2, 0.5 * dt))?;
    let k4 = f(t + dt, &add(s, &k3, dt))?;
    Ok(ReducedState {
        x: s.x + (k1.x + 2.0 * k2.x + 2.0 * k3.x + k4.x) * (dt / 6.0),
        x_dot: s.x_dot + (k1.x_dot + 2.0 * k2.x_dot + 2.0 * k3.x_dot + k4.x_dot) * (dt / 6.0),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dynamics::energy::kinetic_energy;
    use crate::dynamics::task_space::static_torques;
    use crate::dynamics::{lagrange, virtual_work};
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// Random states inside the workspace of the default model in mode "ooo".
    fn states(n: usize) -> Vec<TaskState> {
        let mut rng = ChaCha8Rng::seed_from_u64(41);
        (0..n)
            .map(|_| TaskState {
                x: Vector3::new(
                    rng.random_range(0.82..1.05),
                    rng.random_range(-0.25..0.25),
                    rng.random_range(-0.25..0.25),
                ),
                x_dot: Vector3::from_fn(|_, _| rng.random_range(-0.6..0.6)),
                x_ddot: Vector3::from_fn(|_, _| rng.random_range(-3.0..3.0)),
                mode: WorkingMode::OOO,
            })
            .collect()
    }

    /// (R1): ½ ẋᵀ M_x ẋ equals the body-by-body kinetic energy of the energy module, which
    /// is built from the 12 generalized coordinates of the Lagrange path, not from the maps.
    #[test]
    fn task_mass_matrix_gives_the_kinetic_energy() {
        let model = Model::default();
        for s in states(200) {
            let ks = KinematicState::from_task(&model, &s.x, &s.x_dot, s.mode).unwrap();
            let td = TaskDynamics::new(&model, &ks);
            let lag = lagrange::solve(&model, &s).unwrap();
            let q: [f64; 12] = lag.q.into();
            let q_dot: [f64; 12] = lag.q_dot.into();
            let t_ref = kinetic_energy(&model, &q, &q_dot);
            let t = 0.5 * s.x_dot.dot(&(td.mass * s.x_dot));
            assert!((t - t_ref).abs() <= 1e-12 * t_ref.max(1.0), "{t} {t_ref}");
            assert!(td.mass.cholesky().is_some());
        }
    }

    /// (R3) from the maps against (R4) from Lagrange's equations (independent code), and the
    /// torques of (R2) against the virtual-work inverse dynamics.
    #[test]
    fn analytic_and_evaluated_forms_agree() {
        let model = Model::default();
        let analytic = ReducedModel::new(&model, WorkingMode::OOO);
        let evaluated =
            ReducedModel::evaluated(&model, WorkingMode::OOO, lagrange::inverse_dynamics);
        for s in states(100) {
            let (m_a, h_a) = analytic.mass_and_bias(&s.x, &s.x_dot).unwrap();
            let (m_e, h_e) = evaluated.mass_and_bias(&s.x, &s.x_dot).unwrap();
            assert!((m_a - m_e).norm() <= 1e-9 * m_e.norm(), "{m_a} {m_e}");
            assert!((h_a - h_e).norm() <= 1e-9 * h_e.norm(), "{h_a} {h_e}");
            let ks = analytic.kinematics(&s.x, &s.x_dot).unwrap();
            let tau = TaskDynamics::new(&model, &ks).torques(&s.x_ddot).unwrap();
            let tau_ref = virtual_work::inverse_dynamics(&model, &s).unwrap();
            assert!((tau - tau_ref).norm() <= 1e-10 * tau_ref.norm());
        }
    }

    /// Forward of inverse: ẍ(ID(x, ẋ, ẍ)) = ẍ in both formulations.
    #[test]
    fn acceleration_inverts_the_inverse_dynamics() {
        let model = Model::default();
        let plants = [
            ReducedModel::new(&model, WorkingMode::OOO),
            ReducedModel::evaluated(&model, WorkingMode::OOO, virtual_work::inverse_dynamics),
        ];
        for s in states(100) {
            let tau = lagrange::inverse_dynamics(&model, &s).unwrap();
            for plant in &plants {
                let a = plant.acceleration(&s.x, &s.x_dot, &tau).unwrap();
                assert!(
                    (a - s.x_ddot).norm() <= 1e-9 * s.x_ddot.norm().max(1.0),
                    "{a} {}",
                    s.x_ddot
                );
            }
        }
    }

    #[test]
    fn static_torques_are_the_inverse_dynamics_at_rest() {
        let model = Model::default();
        for s in states(100) {
            // A moving state: static_torques must ignore its ẋ.
            let ks = KinematicState::from_task(&model, &s.x, &s.x_dot, s.mode).unwrap();
            let tau = static_torques(&model, &ks).unwrap();
            let rest = TaskState::at_rest(s.x, s.mode);
            let tau_ref = lagrange::inverse_dynamics(&model, &rest).unwrap();
            assert!(
                (tau - tau_ref).norm() <= 1e-10 * tau_ref.norm(),
                "{tau} {tau_ref}"
            );
        }
    }

    /// RK4 is fourth order: halving the step divides the error of a free (τ = static torque
    /// at the start) motion over 0.2 s by about 16.
    #[test]
    fn rk4_converges_at_fourth_order() {
        let model = Model::default();
        let plant = ReducedModel::new(&model, WorkingMode::OOO);
        let x0 = Vector3::new(0.95, 0.1, -0.05);
        let ks = plant.kinematics(&x0, &Vector3::zeros()).unwrap();
        // Hold 90 % of the static torque: the platform sags and swings.
        let tau = static_torques(&model, &ks).unwrap() * 0.9;
        let run = |n: usize| {
            let h = 0.2 / n as f64;
            let mut s = ReducedState::at_rest(x0);
            for k in 0..n {
                s = rk4_step(&plant, k as f64 * h, &s, h, &mut |_, _| Ok(tau)).unwrap();
            }
            s.x
        };
        let reference = run(1600);
        let e1 = (run(25) - reference).norm();
        let e2 = (run(50) - reference).norm();
        let ratio = e1 / e2;
        assert!((12.0..20.0).contains(&ratio), "{e1} {e2} {ratio}");
        assert!((run(25) - x0).norm() > 1e-3, "the platform should move");
    }
}
