//! Forward dynamics in time: fixed-step classical Runge–Kutta (RK4) on the index-1 equations
//! of [`System::forward_accelerations`], with projection of positions and velocities onto the
//! constraint manifold after every step ([`System::project`]).
//!
//! The integrated state is, per body, (r, q, v, ω) with q the orientation quaternion and
//!
//! ```text
//!   ṙ = v,    q̇ = ½ (0, ω) ⊗ q   (ω in the base frame),    (v̇, ω̇) = (a, α) from the KKT system
//! ```
//!
//! The quaternion equation is linear in q and keeps |q| = 1 exactly, so the RK4 stages use the
//! raw (not renormalised) quaternion in q̇ — renormalising the stages would cost an order of
//! accuracy — and only the evaluation of R(q/|q|) in the dynamics sees the normalised one.
//! After each step q is renormalised and the state projected; the residuals before projection
//! measure the drift one step produces, those after it what the projection leaves.

use nalgebra::{DVector, Quaternion, UnitQuaternion, Vector3};

use super::body::Placement;
use super::system::{State, System, Workspace};
use super::MultibodyError;

/// Options of a forward-dynamics run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ForwardOptions {
    /// Fixed time step (s), > 0.
    pub dt: f64,
    /// Project positions and velocities onto the constraint manifold after every step.
    pub project: bool,
}

impl Default for ForwardOptions {
    fn default() -> Self {
        ForwardOptions {
            dt: 1e-3,
            project: true,
        }
    }
}

/// Constraint drift over a run.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct DriftReport {
    /// Steps taken.
    pub steps: usize,
    /// Largest |Φ| after an RK4 step, before projection (m or rad).
    pub max_position_drift: f64,
    /// Largest |J v| after an RK4 step, before projection (m/s or rad/s).
    pub max_velocity_drift: f64,
    /// Largest |Φ| left after projection (m or rad); equals the drift without projection.
    pub max_position_residual: f64,
    /// Largest |J v| left after projection (m/s or rad/s).
    pub max_velocity_residual: f64,
}

/// Scratch space of the integrator (RK4 stages), sized for one [`System`].
#[derive(Debug, Clone)]
pub struct ForwardWorkspace {
    ws: Workspace,
    k_r: [Vec<Vector3<f64>>; 4],
    k_q: [Vec<Quaternion<f64>>; 4],
    k_v: [DVector<f64>; 4],
    stage_q: Vec<Quaternion<f64>>,
    stage: State,
    acc: DVector<f64>,
    lambda: DVector<f64>,
    torques: Vec<f64>,
}

impl ForwardWorkspace {
    /// Scratch space for `system`.
    pub fn new(system: &System) -> ForwardWorkspace {
        let nb = system.bodies().len();
        let n = system.n();
        ForwardWorkspace {
            ws: Workspace::new(system),
            k_r: std::array::from_fn(|_| vec![Vector3::zeros(); nb]),
            k_q: std::array::from_fn(|_| vec![Quaternion::identity(); nb]),
            k_v: std::array::from_fn(|_| DVector::zeros(n)),
            stage_q: vec![Quaternion::identity(); nb],
            stage: State::new(system),
            acc: DVector::zeros(n),
            lambda: DVector::zeros(system.max_rows().max(n)),
            torques: vec![0.0; system.actuators().len()],
        }
    }
}

impl System {
    /// Integrates the free motion (no prescribed drivers) from `state` at time `t0` for
    /// `steps` steps of `opts.dt`, with actuator torques `torques(t, state, out)` (N·m, one per
    /// actuator). `observe(t, state)` is called at the start and after every step. On return
    /// `state` is the final state.
    #[allow(clippy::too_many_arguments)]
    pub fn simulate(
        &self,
        fw: &mut ForwardWorkspace,
        state: &mut State,
        t0: f64,
        steps: usize,
        opts: &ForwardOptions,
        mut torques: impl FnMut(f64, &State, &mut [f64]),
        mut observe: impl FnMut(f64, &State),
    ) -> Result<DriftReport, MultibodyError> {
        if !(opts.dt.is_finite() && opts.dt > 0.0 && t0.is_finite()) {
            return Err(MultibodyError::NotFinite {
                what: "time step or start time",
            });
        }
        let h = opts.dt;
        let nb = self.bodies().len();
        let mut report = DriftReport::default();
        observe(t0, state);
        for step in 0..steps {
            let t = t0 + h * step as f64;
            // Stage s at time t + c_s h from the state plus c_s h times the previous slope.
            for s in 0..4 {
                let (c, prev) = match s {
                    0 => (0.0, None),
                    1 => (0.5, Some(0)),
                    2 => (0.5, Some(1)),
                    _ => (1.0, Some(2)),
                };
                for k in 0..nb {
                    let (r, q) = match prev {
                        None => (state.pos[k].r, *state.pos[k].q.quaternion()),
                        Some(p) => (
                            state.pos[k].r + fw.k_r[p][k] * (c * h),
                            state.pos[k].q.quaternion() + fw.k_q[p][k] * (c * h),
                        ),
                    };
                    fw.stage_q[k] = q;
                    fw.stage.pos[k] = Placement {
                        r,
                        q: UnitQuaternion::new_normalize(q),
                    };
                }
                match prev {
                    None => fw.stage.vel.copy_from(&state.vel),
                    Some(p) => {
                        fw.stage.vel.copy_from(&state.vel);
                        fw.stage.vel.axpy(c * h, &fw.k_v[p], 1.0);
                    }
                }
                torques(t + c * h, &fw.stage, &mut fw.torques);
                self.forward_accelerations(
                    &mut fw.ws,
                    &fw.stage,
                    &fw.torques,
                    &mut fw.acc,
                    &mut fw.lambda,
                )?;
                for k in 0..nb {
                    let v = fw.stage.vel.fixed_rows::<3>(6 * k).into_owned();
                    let w = fw.stage.vel.fixed_rows::<3>(6 * k + 3).into_owned();
                    fw.k_r[s][k] = v;
                    fw.k_q[s][k] = Quaternion::from_imag(w) * fw.stage_q[k] * 0.5;
                }
                fw.k_v[s].copy_from(&fw.acc);
            }
            // y ← y + h/6 (k1 + 2 k2 + 2 k3 + k4).
            for k in 0..nb {
                let dr = (fw.k_r[0][k] + fw.k_r[1][k] * 2.0 + fw.k_r[2][k] * 2.0 + fw.k_r[3][k])
                    * (h / 6.0);
                let dq = (fw.k_q[0][k] + fw.k_q[1][k] * 2.0 + fw.k_q[2][k] * 2.0 + fw.k_q[3][k])
                    * (h / 6.0);
                let p = &mut state.pos[k];
                p.r += dr;
                p.q = UnitQuaternion::new_normalize(p.q.quaternion() + dq);
            }
            for s in 0..4 {
                let wgt = if s == 0 || s == 3 { h / 6.0 } else { h / 3.0 };
                state.vel.axpy(wgt, &fw.k_v[s], 1.0);
            }
            report.steps += 1;
            if opts.project {
                let pr = self.project(&mut fw.ws, state)?;
                report.max_position_drift = report.max_position_drift.max(pr.position_before);
                report.max_velocity_drift = report.max_velocity_drift.max(pr.velocity_before);
                report.max_position_residual = report.max_position_residual.max(pr.position_after);
                report.max_velocity_residual = report.max_velocity_residual.max(pr.velocity_after);
            } else {
                let p = self.constraint_residual(&state.pos);
                let v = self.velocity_residual(state);
                report.max_position_drift = report.max_position_drift.max(p);
                report.max_velocity_drift = report.max_velocity_drift.max(v);
                report.max_position_residual = report.max_position_drift;
                report.max_velocity_residual = report.max_velocity_drift;
            }
            observe(t + h, state);
        }
        Ok(report)
    }
}
