//! The analyses of a [`System`]: kinematically driven motion, inverse dynamics (multipliers
//! and joint reactions), forward-dynamics accelerations and projection onto the constraint
//! manifold.
//!
//! # Kinematically driven motion
//!
//! With k prescribed drivers and joint equations such that m = rows = n (J square), the
//! configuration solves Φ(q) = 0 (joints) and q_d(q) = s (drivers) by Newton's method in the
//! velocity coordinates: J Δ = −Φ, then r ← r + Δr, R ← exp(skew(Δθ)) R for every body. At the
//! solution,
//!
//! ```text
//!   J v = (0, ṡ),     J a = γ = (−quad_joints, s̈ − quad_drivers)
//! ```
//!
//! with one LU factorization of J for both.
//!
//! # Inverse dynamics
//!
//! With the motion (q, v, a) known and the *actuated* coordinates prescribed (J square again,
//! but now with the drivers of the actuated joints), the KKT system
//!
//! ```text
//!   [ M  Jᵀ ] [ a  ]   [ f ]
//!   [ J  0  ] [ −λ ] = [ γ ]
//! ```
//!
//! has its second block satisfied by the given a, and its first reads Jᵀλ = M a − f: one
//! transposed solve with the LU factors of J. The multipliers are ordered as the equations:
//! joint rows first (see [`System::joint_row_start`]), then the prescribed drivers in the
//! order given. Since M a = f + Jᵀλ, the constraint force of row i on body k is
//! λ_i·J_i,k (a force and a moment about the COM). A joint-angle driver's Jacobian row on the
//! child is h (the axis, on the constraint manifold), so its multiplier is the torque the
//! driver applies to the child about h: the actuator torque.
//!
//! # Forward dynamics
//!
//! Eliminating a = M⁻¹(f + Jᵀλ) from J a = γ gives the Schur complement system (index 1):
//!
//! ```text
//!   (J M⁻¹ Jᵀ) λ = γ − J M⁻¹ f,        a = M⁻¹ f + M⁻¹ Jᵀ λ
//! ```
//!
//! J M⁻¹ Jᵀ is symmetric positive definite when the joint equations are independent; M⁻¹ is
//! block diagonal (1/m, I_w⁻¹ = R I_b⁻¹ Rᵀ). The same matrix gives the projections onto the
//! constraint manifold that are closest in the kinetic-energy metric M:
//!
//! ```text
//!   positions (Newton):  Δ = −M⁻¹ Jᵀ (J M⁻¹ Jᵀ)⁻¹ Φ,     velocities:  v ← v − M⁻¹ Jᵀ (J M⁻¹ Jᵀ)⁻¹ J v
//! ```
//!
//! The velocity projection removes only the kinetic energy of the constraint-violating part,
//! so it never adds energy.

use nalgebra::{DMatrix, DVector, Vector3};

use super::body::{BodyId, Placement};
use super::driver::Prescribed;
use super::linalg::{cholesky_factor, cholesky_solve, lu_factor, lu_solve, lu_solve_transpose};
use super::system::{motion_of, State, System, Workspace};
use super::MultibodyError;

/// Newton's method stops when every residual is below this (m or rad).
pub(crate) const ASSEMBLY_TOL: f64 = 1e-13;
/// Newton iterations allowed.
pub(crate) const ASSEMBLY_MAX_ITER: usize = 40;
/// LU pivots below this times the largest Jacobian entry count as singular.
pub(crate) const PIVOT_TOL: f64 = 1e-11;

/// The outcome of an assembly (position solve).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AssemblyReport {
    /// Newton iterations performed.
    pub iterations: usize,
    /// Largest residual left, joints and drivers (m or rad).
    pub residual: f64,
}

/// The reaction of a joint: what the parent body exerts on the child through the joint's
/// constraint equations, in the base frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointReaction {
    /// The joint point on the child (m).
    pub point: Vector3<f64>,
    /// Force exerted by the parent on the child (N).
    pub force: Vector3<f64>,
    /// Couple exerted by the parent on the child about `point` (N·m): perpendicular to the
    /// axis for a revolute joint, zero for a spherical one. The torque of a driver or actuator
    /// on the same joint is not included.
    pub moment: Vector3<f64>,
}

/// Residual figures of a projection onto the constraint manifold.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ProjectionReport {
    /// Largest |Φ| before the position projection (m or rad).
    pub position_before: f64,
    /// Largest |Φ| after it.
    pub position_after: f64,
    /// Largest |J v| before the velocity projection (m/s or rad/s).
    pub velocity_before: f64,
    /// Largest |J v| after it.
    pub velocity_after: f64,
}

fn singular(what: &'static str) -> impl Fn((f64, usize)) -> MultibodyError {
    move |(pivot, column)| MultibodyError::Singular {
        what,
        pivot,
        column,
    }
}

impl System {
    fn require_square(&self, prescribed: &[Prescribed]) -> Result<usize, MultibodyError> {
        self.check_prescribed(prescribed)?;
        let rows = self.joint_rows + prescribed.len();
        if rows != self.n() {
            return Err(MultibodyError::NotSquare {
                rows,
                cols: self.n(),
            });
        }
        Ok(rows)
    }

    /// Copies the square Jacobian into the LU buffer and factors it.
    fn factor_jacobian(
        &self,
        ws: &mut Workspace,
        what: &'static str,
    ) -> Result<(), MultibodyError> {
        let n = self.n();
        ws.lu
            .view_mut((0, 0), (n, n))
            .copy_from(&ws.jac.view((0, 0), (n, n)));
        lu_factor(&mut ws.lu, n, &mut ws.piv, PIVOT_TOL).map_err(singular(what))
    }

    /// Solves the positions of a kinematically driven system (joint equations plus
    /// `prescribed` drivers, exactly as many as velocity coordinates) by Newton's method from
    /// the placements in `pos`, which are overwritten.
    pub fn assemble(
        &self,
        ws: &mut Workspace,
        pos: &mut [Placement],
        prescribed: &[Prescribed],
    ) -> Result<AssemblyReport, MultibodyError> {
        let n = self.require_square(prescribed)?;
        for iterations in 0..=ASSEMBLY_MAX_ITER {
            self.evaluate(ws, pos, None, prescribed);
            let residual = ws.phi.rows(0, n).amax();
            if !residual.is_finite() {
                return Err(MultibodyError::NotConverged {
                    iterations,
                    residual,
                });
            }
            if residual <= ASSEMBLY_TOL {
                return Ok(AssemblyReport {
                    iterations,
                    residual,
                });
            }
            if iterations == ASSEMBLY_MAX_ITER {
                return Err(MultibodyError::NotConverged {
                    iterations,
                    residual,
                });
            }
            self.factor_jacobian(ws, "constraint Jacobian (joints and drivers)")?;
            for i in 0..n {
                ws.rhs[i] = -ws.phi[i];
            }
            lu_solve(&ws.lu, n, &ws.piv, &mut ws.rhs.as_mut_slice()[..n]);
            for (k, p) in pos.iter_mut().enumerate() {
                let dr = Vector3::new(ws.rhs[6 * k], ws.rhs[6 * k + 1], ws.rhs[6 * k + 2]);
                let dth = Vector3::new(ws.rhs[6 * k + 3], ws.rhs[6 * k + 4], ws.rhs[6 * k + 5]);
                p.displace(&dr, &dth);
            }
        }
        unreachable!("the loop returns on its last iteration")
    }

    /// Kinematically driven motion: assembles the positions ([`System::assemble`]), then solves
    /// J v = (0, ṡ) into `state.vel` and J a = γ into `acc` (length n).
    pub fn kinematics(
        &self,
        ws: &mut Workspace,
        state: &mut State,
        acc: &mut DVector<f64>,
        prescribed: &[Prescribed],
    ) -> Result<AssemblyReport, MultibodyError> {
        let report = self.assemble(ws, &mut state.pos, prescribed)?;
        let n = self.n();
        // `assemble` returned right after evaluating the Jacobian at the final positions.
        self.factor_jacobian(ws, "constraint Jacobian (joints and drivers)")?;
        let m = self.joint_rows;
        state.vel.fill(0.0);
        for (k, p) in prescribed.iter().enumerate() {
            state.vel[m + k] = p.motion.rate;
        }
        lu_solve(&ws.lu, n, &ws.piv, state.vel.as_mut_slice());
        self.evaluate(ws, &state.pos, Some(&state.vel), prescribed);
        for i in 0..n {
            acc[i] = -ws.quad[i];
        }
        for (k, p) in prescribed.iter().enumerate() {
            acc[m + k] += p.motion.accel;
        }
        lu_solve(&ws.lu, n, &ws.piv, acc.as_mut_slice());
        Ok(report)
    }

    /// Inverse dynamics: the multipliers λ (length n) of the joint equations and of the
    /// `prescribed` drivers (the actuated coordinates, making J square) for a known motion:
    /// positions and velocities `state`, accelerations `acc`, actuator torques `torques`
    /// (N·m, one per actuator, applied as loads). Solves Jᵀλ = M a − f.
    pub fn multipliers(
        &self,
        ws: &mut Workspace,
        state: &State,
        acc: &DVector<f64>,
        prescribed: &[Prescribed],
        torques: &[f64],
        lambda: &mut DVector<f64>,
    ) -> Result<(), MultibodyError> {
        let n = self.require_square(prescribed)?;
        self.evaluate(ws, &state.pos, Some(&state.vel), prescribed);
        self.factor_jacobian(ws, "constraint Jacobian (joints and actuated drivers)")?;
        self.dynamics_terms(ws, torques);
        for k in 0..self.bodies.len() {
            let m = self.bodies[k].mass;
            let a = acc.fixed_rows::<3>(6 * k);
            let alpha = acc.fixed_rows::<3>(6 * k + 3);
            let lin = a * m - ws.force.fixed_rows::<3>(6 * k);
            let ang = ws.inertia_w[k] * alpha - ws.force.fixed_rows::<3>(6 * k + 3);
            lambda.fixed_rows_mut::<3>(6 * k).copy_from(&lin);
            lambda.fixed_rows_mut::<3>(6 * k + 3).copy_from(&ang);
        }
        lu_solve_transpose(&ws.lu, n, &ws.piv, &mut lambda.as_mut_slice()[..n]);
        Ok(())
    }

    /// The reaction of joint `j` from the multipliers `lambda` (joint rows first, as returned
    /// by [`System::multipliers`] or [`System::forward_accelerations`]) at positions `pos`.
    /// The force and moment are Σ_i λ_i J_i,child over the joint's rows (a force and a moment
    /// about the child's COM), the moment then taken about the joint point P:
    /// M_P = M_G − (P − r_c) × F. If the child is the ground, the parent side is used with the
    /// opposite sign (the two are equal and opposite).
    pub fn joint_reaction(
        &self,
        pos: &[Placement],
        j: usize,
        lambda: &DVector<f64>,
    ) -> JointReaction {
        let joint = &self.joints[j];
        let p = motion_of(pos, None, joint.parent);
        let c = motion_of(pos, None, joint.child);
        let (rows, count) = joint.constraint_rows(&p, &c);
        let start = self.joint_row_start[j];
        let (sp, sc) = joint.points();
        let (on_child, body, offset) = match joint.child {
            BodyId::Body(_) => (true, c, c.rot * sc),
            BodyId::Ground => (false, p, p.rot * sp),
        };
        let mut force = Vector3::zeros();
        let mut moment = Vector3::zeros();
        for (r, row) in rows.iter().take(count).enumerate() {
            let coef = if on_child { &row.jc } else { &row.jp };
            let l = lambda[start + r];
            force += coef.fixed_rows::<3>(0) * l;
            moment += coef.fixed_rows::<3>(3) * l;
        }
        moment -= offset.cross(&force);
        let sign = if on_child { 1.0 } else { -1.0 };
        JointReaction {
            point: body.r + offset,
            force: force * sign,
            moment: moment * sign,
        }
    }

    /// Fills `ws.minv_jt` = M⁻¹ Jᵀ and `ws.schur` = J M⁻¹ Jᵀ for the first `m` rows of
    /// `ws.jac` (mass terms must be current).
    fn schur_complement(&self, ws: &mut Workspace, m: usize) {
        let nb = self.bodies.len();
        for k in 0..nb {
            let inv_m = 1.0 / self.bodies[k].mass;
            let inv_i = ws.inv_inertia_w[k];
            for i in 0..m {
                for c in 0..3 {
                    ws.minv_jt[(6 * k + c, i)] = ws.jac[(i, 6 * k + c)] * inv_m;
                }
                let w = Vector3::new(
                    ws.jac[(i, 6 * k + 3)],
                    ws.jac[(i, 6 * k + 4)],
                    ws.jac[(i, 6 * k + 5)],
                );
                let iw = inv_i * w;
                for c in 0..3 {
                    ws.minv_jt[(6 * k + 3 + c, i)] = iw[c];
                }
            }
        }
        ws.schur.view_mut((0, 0), (m, m)).fill(0.0);
        for k in 0..nb {
            // Rows of J that touch body k (the others contribute nothing).
            for i in 0..m {
                let ji = ws.jac.fixed_view::<1, 6>(i, 6 * k);
                if ji.iter().all(|&x| x == 0.0) {
                    continue;
                }
                for l in 0..=i {
                    let mut s = 0.0;
                    for c in 0..6 {
                        s += ji[c] * ws.minv_jt[(6 * k + c, l)];
                    }
                    ws.schur[(i, l)] += s;
                }
            }
        }
        for i in 0..m {
            for l in 0..i {
                ws.schur[(l, i)] = ws.schur[(i, l)];
            }
        }
    }

    /// Forward dynamics at an instant: the accelerations `acc` (length n) and joint multipliers
    /// `lambda` (length ≥ joint rows) of the free motion under gravity, point forces and actuator
    /// `torques` (N·m), from the index-1 KKT system via its Schur complement (module docs).
    pub fn forward_accelerations(
        &self,
        ws: &mut Workspace,
        state: &State,
        torques: &[f64],
        acc: &mut DVector<f64>,
        lambda: &mut DVector<f64>,
    ) -> Result<(), MultibodyError> {
        let m = self.evaluate(ws, &state.pos, Some(&state.vel), &[]);
        self.dynamics_terms(ws, torques);
        self.schur_complement(ws, m);
        // M⁻¹ f.
        for k in 0..self.bodies.len() {
            let f = ws.force.fixed_rows::<3>(6 * k) / self.bodies[k].mass;
            let nn = ws.inv_inertia_w[k] * ws.force.fixed_rows::<3>(6 * k + 3);
            ws.tmp_n.fixed_rows_mut::<3>(6 * k).copy_from(&f);
            ws.tmp_n.fixed_rows_mut::<3>(6 * k + 3).copy_from(&nn);
        }
        // γ − J M⁻¹ f, with γ = −quad.
        for i in 0..m {
            let mut s = -ws.quad[i];
            for c in 0..self.n() {
                s -= ws.jac[(i, c)] * ws.tmp_n[c];
            }
            lambda[i] = s;
        }
        cholesky_factor(&mut ws.schur, m, 1e-13).map_err(singular("J M⁻¹ Jᵀ (joint equations)"))?;
        cholesky_solve(&ws.schur, m, &mut lambda.as_mut_slice()[..m]);
        for c in 0..self.n() {
            let mut s = ws.tmp_n[c];
            for i in 0..m {
                s += ws.minv_jt[(c, i)] * lambda[i];
            }
            acc[c] = s;
        }
        Ok(())
    }

    /// Projects a state onto the joint constraint manifold in the mass metric (module docs):
    /// Newton iterations on the positions until |Φ| ≤ `ASSEMBLY_TOL`, then the velocities.
    pub fn project(
        &self,
        ws: &mut Workspace,
        state: &mut State,
    ) -> Result<ProjectionReport, MultibodyError> {
        let n = self.n();
        let mut position_before = f64::NAN;
        let mut position_after = f64::NAN;
        for it in 0..=ASSEMBLY_MAX_ITER {
            let m = self.evaluate(ws, &state.pos, None, &[]);
            let res = ws.phi.rows(0, m).amax();
            if it == 0 {
                position_before = res;
            }
            position_after = res;
            if res <= ASSEMBLY_TOL || !res.is_finite() {
                break;
            }
            if it == ASSEMBLY_MAX_ITER {
                return Err(MultibodyError::NotConverged {
                    iterations: it,
                    residual: res,
                });
            }
            self.mass_terms(ws);
            self.schur_complement(ws, m);
            cholesky_factor(&mut ws.schur, m, 1e-13)
                .map_err(singular("J M⁻¹ Jᵀ (joint equations)"))?;
            ws.tmp_m.rows_mut(0, m).copy_from(&ws.phi.rows(0, m));
            cholesky_solve(&ws.schur, m, &mut ws.tmp_m.as_mut_slice()[..m]);
            for c in 0..n {
                let mut s = 0.0;
                for i in 0..m {
                    s -= ws.minv_jt[(c, i)] * ws.tmp_m[i];
                }
                ws.tmp_n[c] = s;
            }
            for (k, p) in state.pos.iter_mut().enumerate() {
                let dr = Vector3::new(ws.tmp_n[6 * k], ws.tmp_n[6 * k + 1], ws.tmp_n[6 * k + 2]);
                let dth = Vector3::new(
                    ws.tmp_n[6 * k + 3],
                    ws.tmp_n[6 * k + 4],
                    ws.tmp_n[6 * k + 5],
                );
                p.displace(&dr, &dth);
            }
        }
        if !position_after.is_finite() {
            return Err(MultibodyError::NotConverged {
                iterations: 0,
                residual: position_after,
            });
        }
        // Velocities at the projected positions.
        let m = self.evaluate(ws, &state.pos, None, &[]);
        self.mass_terms(ws);
        self.schur_complement(ws, m);
        let mut velocity_before = 0.0f64;
        for i in 0..m {
            let mut s = 0.0;
            for c in 0..n {
                s += ws.jac[(i, c)] * state.vel[c];
            }
            ws.tmp_m[i] = s;
            velocity_before = velocity_before.max(s.abs());
        }
        cholesky_factor(&mut ws.schur, m, 1e-13).map_err(singular("J M⁻¹ Jᵀ (joint equations)"))?;
        cholesky_solve(&ws.schur, m, &mut ws.tmp_m.as_mut_slice()[..m]);
        for c in 0..n {
            let mut s = 0.0;
            for i in 0..m {
                s += ws.minv_jt[(c, i)] * ws.tmp_m[i];
            }
            state.vel[c] -= s;
        }
        let velocity_after = self.velocity_residual(state);
        Ok(ProjectionReport {
            position_before,
            position_after,
            velocity_before,
            velocity_after,
        })
    }

    // ----- Allocating forms, for analysis and tests ("obviously right" references). -----

    /// The stacked Jacobian J (joints, then the `prescribed` drivers) at `pos` (allocates).
    pub fn jacobian(&self, pos: &[Placement], prescribed: &[Prescribed]) -> DMatrix<f64> {
        let mut ws = Workspace::new(self);
        let m = self.evaluate(&mut ws, pos, None, prescribed);
        ws.jac.rows(0, m).into_owned()
    }

    /// γ = −quad + s̈ of the stacked equations at a state (allocates).
    pub fn gamma(&self, state: &State, prescribed: &[Prescribed]) -> DVector<f64> {
        let mut ws = Workspace::new(self);
        let m = self.evaluate(&mut ws, &state.pos, Some(&state.vel), prescribed);
        let mut g = -ws.quad.rows(0, m).into_owned();
        for (k, p) in prescribed.iter().enumerate() {
            g[self.joint_rows + k] += p.motion.accel;
        }
        g
    }

    /// The mass matrix M = blockdiag(m_k·1, I_w,k) (n × n, allocates).
    pub fn mass_matrix(&self, pos: &[Placement]) -> DMatrix<f64> {
        let mut m = DMatrix::zeros(self.n(), self.n());
        for (k, b) in self.bodies.iter().enumerate() {
            let rot = pos[k].q.to_rotation_matrix().into_inner();
            for c in 0..3 {
                m[(6 * k + c, 6 * k + c)] = b.mass;
            }
            m.view_mut((6 * k + 3, 6 * k + 3), (3, 3))
                .copy_from(&b.inertia_world(&rot));
        }
        m
    }

    /// The generalized applied forces f (gravity, point forces, actuator torques, minus the
    /// gyroscopic terms) at a state (allocates).
    pub fn applied_forces(&self, state: &State, torques: &[f64]) -> DVector<f64> {
        let mut ws = Workspace::new(self);
        self.load_motion(&mut ws, &state.pos, Some(&state.vel));
        self.dynamics_terms(&mut ws, torques);
        ws.force
    }
}
