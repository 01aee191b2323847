//! The direct form of the Lagrange method, kept as the reference the fast path of
//! [`super::solve`] is tested against, and used by it where its structured solves would be
//! ill-conditioned (near a singularity) or an error must be named.
//!
//! Everything is formed on the twelve generalized coordinates: q from the inverse kinematics
//! (angles), q̇ and q̈ from the 9×9 dependent-coordinate block of Γ_q (one LU, two solves),
//! the left-hand sides from [`super::equations_of_motion_lhs`], and λ from the 9×9 passive
//! block Γ_Pᵀ (one LU); both LU factors are checked against [`super::PIVOT_RATIO_TOL`].

use nalgebra::{SMatrix, SVector, Vector3};

use super::{
    check_pivots, constraint_bias, constraint_jacobian, equations_of_motion_lhs, generalized,
    solve_failed, Coordinates, LagrangeSolution,
};
use crate::dynamics::energy::{O7, PHI, PSI, THETA};
use crate::dynamics::error::{DynamicsError, DynamicsSingularCause, LagrangeJacobian};
use crate::dynamics::TaskState;
use crate::error::KinematicsError;
use crate::kinematics::inverse::inverse_kinematics_mode;
use crate::model::Model;
use crate::pose::Pose;
use crate::state::{CoordinateRates, MechanismState};

/// Inverse dynamics by Lagrange's equations with multipliers, in the direct form: torques,
/// multipliers, sphere forces and the generalized coordinates used.
pub fn solve(model: &Model, state: &TaskState) -> Result<LagrangeSolution, DynamicsError> {
    let [q, qd, qdd] = generalized(&coordinates(model, state)?);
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

/// The mechanism state of a task state in the direct form: q from the pose constraints and
/// the inverse kinematics of `state.mode`; q̇ and q̈ from Γ_q q̇ = 0 and Γ_q q̈ = −(Γ̇_q q̇)
/// with the independent components (O7z, ψx, ψy) given by ẋ and ẍ.
pub fn coordinates(model: &Model, state: &TaskState) -> Result<MechanismState, DynamicsError> {
    for (name, v) in [
        ("z_dot", state.x_dot[0]),
        ("psi_x_dot", state.x_dot[1]),
        ("psi_y_dot", state.x_dot[2]),
        ("z_ddot", state.x_ddot[0]),
        ("psi_x_ddot", state.x_ddot[1]),
        ("psi_y_ddot", state.x_ddot[2]),
    ] {
        if !v.is_finite() {
            return Err(KinematicsError::NotFinite { name, value: v }.into());
        }
    }
    let pose = Pose::new(model, state.x[0], state.x[1], state.x[2])?;
    let ik = inverse_kinematics_mode(model, &pose, state.mode)?;
    if let Some(leg) = ik.leg_singular.iter().position(|&s| s) {
        let e = (ik.phi[leg] - ik.theta[leg]).sin().abs();
        return Err(DynamicsError::singular(DynamicsSingularCause::LegFlagged {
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
    q[PSI + 2] = pose.psi_z();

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
    Ok(MechanismState {
        pose,
        joints: ik,
        rate: rates_of(&qd),
        acceleration: rates_of(&qdd),
    })
}

/// The rates (or accelerations) of a 12-vector of generalized rates.
fn rates_of(v: &Coordinates) -> CoordinateRates {
    CoordinateRates {
        theta: std::array::from_fn(|i| v[THETA + i]),
        phi: std::array::from_fn(|i| v[PHI + i]),
        o7: Vector3::new(v[O7], v[O7 + 1], v[O7 + 2]),
        psi: Vector3::new(v[PSI], v[PSI + 1], v[PSI + 2]),
    }
}
