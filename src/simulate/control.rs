//! Controllers of the reduced model: computed-torque control in task space and PD control
//! in joint space with gravity compensation, both from the controller's own (possibly
//! mismatched) model of the machine.
//!
//! Both read a measured task state (x, ẋ) = ((O7z, ψx, ψy), rates) and a desired motion
//! ([`Reference`]) and return actuator torques τ (N·m, conjugate to θ_i, SPEC §4).
//!
//! **Computed torque** ([`ComputedTorque`]). With the controller's equations of motion
//! τ = M̂(x) ẍ + ĥ(x, ẋ) (module [`super::reduced`], eq. R3):
//!
//! ```text
//!   τ = M̂(x) (ẍ_d + K_d (ẋ_d − ẋ) + K_p (x_d − x)) + ĥ(x, ẋ)
//! ```
//!
//! With a perfect model the closed loop is ë + K_d ė + K_p e = 0 for e = x_d − x, per task
//! coordinate; K_p = ω_n², K_d = 2ζω_n place both poles at −ζω_n ± ω_n√(ζ² − 1)
//! ([`ComputedTorqueGains`]). A model error leaves a forcing term M̂⁻¹ (M − M̂) ẍ + ... that
//! the loop attenuates by 1/ω_n².
//!
//! **Joint-space PD** ([`JointPd`]). θ is the inverse kinematics of the measured pose (in the
//! controller's working mode) and θ̇ = J_θ ẋ (the joint-rate map of
//! [`crate::kinematics::velocity::KinematicState`]); θ_d, θ̇_d likewise from x_d, ẋ_d:
//!
//! ```text
//!   τ = ĝ(x) + K_p (θ_d − θ) + K_d (θ̇_d − θ̇)      (K_p, K_d diagonal, per joint)
//! ```
//!
//! ĝ(x) = ID(x, 0, 0) are the static torques of gravity and the external load at the
//! measured pose ([`crate::dynamics::task_space::static_torques`]). The inertia and velocity torques are
//! not compensated: they are what the gains must reject, and the tracking error is of the
//! order of (M_θ θ̈) / K_p. [`PdGains::from_bandwidth`] sizes K_p = ω² m_i and
//! K_d = 2ζω m_i on the diagonal m_i of the joint-space inertia
//! M_θ = J_θ⁻ᵀ M_x J_θ⁻¹ at a pose, so that each joint alone would be a second-order system
//! of natural frequency ω.

use nalgebra::{Matrix3, Vector3};

use super::reduced::{Formulation, ReducedModel, ReducedState};
use crate::dynamics::error::{DynamicsError, DynamicsSingularCause};
use crate::dynamics::task_space::{static_torques, TaskDynamics};
use crate::kinematics::inverse::{wrap_angle, WorkingMode};
use crate::kinematics::velocity::KinematicState;
use crate::trajectory::Trajectory;
use crate::Model;

/// A desired motion: x_d(t), ẋ_d(t), ẍ_d(t) (m, rad; m/s, rad/s; m/s², rad/s²).
pub trait Reference {
    /// (x_d, ẋ_d, ẍ_d) at time t (s).
    fn at(&self, t: f64) -> (Vector3<f64>, Vector3<f64>, Vector3<f64>);
}

/// A reference from a function t ↦ (x_d, ẋ_d, ẍ_d).
#[derive(Debug, Clone, Copy)]
pub struct FnReference<F>(pub F);

impl<F: Fn(f64) -> (Vector3<f64>, Vector3<f64>, Vector3<f64>)> Reference for FnReference<F> {
    fn at(&self, t: f64) -> (Vector3<f64>, Vector3<f64>, Vector3<f64>) {
        (self.0)(t)
    }
}

impl<R: Reference + ?Sized> Reference for &R {
    fn at(&self, t: f64) -> (Vector3<f64>, Vector3<f64>, Vector3<f64>) {
        (**self).at(t)
    }
}

impl Reference for Trajectory {
    fn at(&self, t: f64) -> (Vector3<f64>, Vector3<f64>, Vector3<f64>) {
        let p = self.eval(t);
        (p.x, p.x_dot, p.x_ddot)
    }
}

/// A controller: torques (N·m) from the time (s) and the measured state.
pub trait Controller {
    /// Actuator torques τ for the measured state at time t.
    fn torque(&mut self, t: f64, measured: &ReducedState) -> Result<Vector3<f64>, DynamicsError>;
}

/// Gains of [`ComputedTorque`] from the natural frequency and damping ratio of the error
/// dynamics ë + 2ζω_n ė + ω_n² e = 0, the same for the three task coordinates.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ComputedTorqueGains {
    /// ω_n (rad/s).
    pub omega_n: f64,
    /// ζ (1 = critically damped).
    pub zeta: f64,
}

impl Default for ComputedTorqueGains {
    /// ω_n = 25 rad/s, ζ = 1: a settling time 4/(ζω_n) = 0.16 s, well below the 1–1.4 s
    /// segments of the default trajectory and 40 times slower than a 1 kHz loop.
    fn default() -> Self {
        ComputedTorqueGains {
            omega_n: 25.0,
            zeta: 1.0,
        }
    }
}

impl ComputedTorqueGains {
    /// (K_p, K_d) = (ω_n², 2ζω_n) per task coordinate (1/s², 1/s).
    pub fn kp_kd(&self) -> (Vector3<f64>, Vector3<f64>) {
        (
            Vector3::repeat(self.omega_n * self.omega_n),
            Vector3::repeat(2.0 * self.zeta * self.omega_n),
        )
    }
}

/// Computed-torque control in task space (module docs), from the controller's own model.
#[derive(Debug, Clone)]
pub struct ComputedTorque<'a, R: Reference> {
    /// The controller's model of the machine (may differ from the plant's).
    pub model: ReducedModel<'a>,
    /// The desired motion.
    pub reference: R,
    /// Proportional gains per task coordinate (1/s²).
    pub kp: Vector3<f64>,
    /// Derivative gains per task coordinate (1/s).
    pub kd: Vector3<f64>,
}

impl<'a, R: Reference> ComputedTorque<'a, R> {
    /// A controller on `model` tracking `reference` with `gains`.
    pub fn new(model: ReducedModel<'a>, reference: R, gains: ComputedTorqueGains) -> Self {
        let (kp, kd) = gains.kp_kd();
        ComputedTorque {
            model,
            reference,
            kp,
            kd,
        }
    }
}

impl<R: Reference> Controller for ComputedTorque<'_, R> {
    fn torque(&mut self, t: f64, s: &ReducedState) -> Result<Vector3<f64>, DynamicsError> {
        let (xd, vd, ad) = self.reference.at(t);
        let command =
            ad + self.kd.component_mul(&(vd - s.x_dot)) + self.kp.component_mul(&(xd - s.x));
        match self.model.formulation {
            Formulation::Analytic => {
                let ks = self.model.kinematics(&s.x, &s.x_dot)?;
                TaskDynamics::new(self.model.model, &ks).torques(&command)
            }
            Formulation::Evaluated(_) => {
                let (m, h) = self.model.mass_and_bias(&s.x, &s.x_dot)?;
                Ok(m * command + h)
            }
        }
    }
}

/// Per-joint gains of [`JointPd`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PdGains {
    /// K_p (N·m/rad), per actuator.
    pub kp: Vector3<f64>,
    /// K_d (N·m·s/rad), per actuator.
    pub kd: Vector3<f64>,
}

impl PdGains {
    /// K_p,i = ω² m_i, K_d,i = 2ζω m_i with m_i the i-th diagonal entry of the joint-space
    /// inertia M_θ = J_θ⁻ᵀ M_x J_θ⁻¹ (kg·m²) of `model` at the pose x (m, rad, rad) in
    /// working mode `mode` (module docs). ω in rad/s, ζ dimensionless.
    pub fn from_bandwidth(
        model: &Model,
        mode: WorkingMode,
        x: &Vector3<f64>,
        omega: f64,
        zeta: f64,
    ) -> Result<PdGains, DynamicsError> {
        let m = joint_inertia(model, mode, x)?;
        let diag = m.diagonal();
        Ok(PdGains {
            kp: diag * (omega * omega),
            kd: diag * (2.0 * zeta * omega),
        })
    }
}

/// The joint-space inertia M_θ = J_θ⁻ᵀ M_x J_θ⁻¹ (kg·m²) at the pose x: the kinetic energy is
/// ½ θ̇ᵀ M_θ θ̇.
pub fn joint_inertia(
    model: &Model,
    mode: WorkingMode,
    x: &Vector3<f64>,
) -> Result<Matrix3<f64>, DynamicsError> {
    let ks = KinematicState::from_task(model, x, &Vector3::zeros(), mode)?;
    let td = TaskDynamics::new(model, &ks);
    let j_inv = ks
        .theta
        .j
        .try_inverse()
        .ok_or_else(|| DynamicsError::singular(DynamicsSingularCause::JThetaInverse))?;
    Ok(j_inv.transpose() * td.mass * j_inv)
}

/// Joint-space PD control with gravity compensation (module docs).
#[derive(Debug, Clone)]
pub struct JointPd<'a, R: Reference> {
    /// The controller's model (kinematics and the static feed-forward ĝ).
    pub model: &'a Model,
    /// The working mode whose inverse kinematics gives θ.
    pub mode: WorkingMode,
    /// The desired motion.
    pub reference: R,
    /// The gains.
    pub gains: PdGains,
}

impl<R: Reference> Controller for JointPd<'_, R> {
    fn torque(&mut self, t: f64, s: &ReducedState) -> Result<Vector3<f64>, DynamicsError> {
        let (xd, vd, _) = self.reference.at(t);
        let measured = KinematicState::from_task(self.model, &s.x, &s.x_dot, self.mode)?;
        let desired = KinematicState::from_task(self.model, &xd, &vd, self.mode)?;
        let theta = Vector3::from(measured.joints().theta);
        let theta_d = Vector3::from(desired.joints().theta);
        let e = (theta_d - theta).map(wrap_angle);
        let e_dot = desired.theta.rate(&vd) - measured.theta.rate(&s.x_dot);
        let g = static_torques(self.model, &measured)?;
        Ok(g + self.gains.kp.component_mul(&e) + self.gains.kd.component_mul(&e_dot))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// M_θ is the joint-space form of the kinetic energy: ½ θ̇ᵀ M_θ θ̇ = ½ ẋᵀ M_x ẋ.
    #[test]
    fn joint_inertia_preserves_the_kinetic_energy() {
        let model = Model::default();
        let x = Vector3::new(0.9, -0.17, 0.26);
        let x_dot = Vector3::new(0.2, -0.4, 0.3);
        let m_theta = joint_inertia(&model, WorkingMode::OOO, &x).unwrap();
        let ks = KinematicState::from_task(&model, &x, &x_dot, WorkingMode::OOO).unwrap();
        let td = TaskDynamics::new(&model, &ks);
        let theta_dot = ks.theta.rate(&x_dot);
        let t_joint = 0.5 * theta_dot.dot(&(m_theta * theta_dot));
        let t_task = 0.5 * x_dot.dot(&(td.mass * x_dot));
        assert!(
            (t_joint - t_task).abs() < 1e-12 * t_task,
            "{t_joint} {t_task}"
        );
        assert!((m_theta - m_theta.transpose()).norm() < 1e-9 * m_theta.norm());
    }

    /// At the reference with zero error, PD gives exactly the static torques and computed
    /// torque the inverse dynamics of the reference.
    #[test]
    fn controllers_at_zero_error() {
        let model = Model::default();
        let traj = Trajectory::default();
        let mode = WorkingMode::OOO;
        let t = 2.7;
        let p = traj.eval(t);
        let s = ReducedState {
            x: p.x,
            x_dot: p.x_dot,
        };
        let gains = PdGains::from_bandwidth(&model, mode, &p.x, 30.0, 1.0).unwrap();
        let mut pd = JointPd {
            model: &model,
            mode,
            reference: &traj,
            gains,
        };
        let ks = KinematicState::from_task(&model, &p.x, &p.x_dot, mode).unwrap();
        let g = static_torques(&model, &ks).unwrap();
        assert!((pd.torque(t, &s).unwrap() - g).norm() < 1e-9 * g.norm());
        let mut ct = ComputedTorque::new(
            ReducedModel::new(&model, mode),
            &traj,
            ComputedTorqueGains::default(),
        );
        let id = crate::dynamics::lagrange::inverse_dynamics(&model, &p.state(mode)).unwrap();
        assert!((ct.torque(t, &s).unwrap() - id).norm() < 1e-9 * id.norm());
    }
}
