//! Singularities of the velocity maps (SPEC §3.3) and normalised measures of closeness to
//! them. Both measures are dimensionless, 0 exactly at the singularity and 1 at best.
//!
//! The leg closure at velocity level is A ẋ = B θ̇ (see [`crate::kinematics::velocity`],
//! eq. V5), with A_i = e(φ_i)ᵀ J_S_i the rate of sphere centre i along its upper link per unit
//! ẋ and B = diag(l1 sin(φ_i − θ_i)).
//!
//! - **Serial (leg) singularity**: B is singular, i.e. some leg is stretched (φ = θ) or
//!   folded (φ = θ + π). The task → joint map θ̇ = B⁻¹A ẋ is unbounded there (the leg
//!   cannot move its sphere along the link); the joint → task map loses rank but exists.
//!   Measure: `serial = min_i |sin(φ_i − θ_i)|`, the sine of the angle between the two
//!   links of the worst leg (1 when they are perpendicular).
//! - **Parallel (platform) singularity**: A is singular, i.e. some ẋ ≠ 0 keeps every sphere's
//!   rate along its upper link at zero, so the platform moves while the actuators are locked.
//!   The full passive constraint Jacobian (in x and φ) has determinant ±l2³ det A, so this is
//!   exactly the singularity of the passive-coordinate constraints. The joint → task map
//!   ẋ = A⁻¹ B θ̇ does not exist there. Measure: `parallel = σ_min(Â) / σ_max(Â)`, the
//!   inverse condition number of Â = A·diag(1, 1/p, 1/p), A made dimensionless by expressing
//!   the rotation rates as rim speeds p·ψ̇ of the platform (p the platform radius). It is 1
//!   when the platform's sphere-along-link rates respond isotropically to (Ȯ7z, pψ̇x, pψ̇y).

use nalgebra::{Matrix3, Vector3};

use crate::error::KinematicsError;
use crate::error::{SingularCause, SingularityKind};
use crate::kinematics::velocity::LegConstraints;
use crate::model::Model;
use crate::pose::Pose;
use crate::state::{JointConfiguration, LEG_SINGULAR_TOL};

/// Below this serial measure min |sin(φ_i − θ_i)| the task → joint maps report
/// [`KinematicsError::Singular`] (serial).
pub const SERIAL_TOL: f64 = LEG_SINGULAR_TOL;

/// Below this parallel measure 1/κ(Â) the joint → task maps report
/// [`KinematicsError::Singular`] (parallel). A κ of 1e9 would cost nine of sixteen digits.
pub const PARALLEL_TOL: f64 = 1e-9;

/// The `kind` of a serial singularity error.
pub const SERIAL_KIND: SingularityKind = SingularityKind::Serial;
/// The `kind` of a parallel singularity error.
pub const PARALLEL_KIND: SingularityKind = SingularityKind::Parallel;

/// Closeness of a configuration to the two kinds of singularity (0 = singular, 1 = best).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SingularityMeasures {
    /// min_i |sin(φ_i − θ_i)| ∈ [0, 1].
    pub serial: f64,
    /// The leg (1-based) that attains `serial`.
    pub serial_leg: usize,
    /// |sin(φ_i − θ_i)| of each leg.
    pub leg_sines: [f64; 3],
    /// σ_min(Â)/σ_max(Â) ∈ [0, 1], Â = A·diag(1, 1/p, 1/p).
    pub parallel: f64,
}

impl SingularityMeasures {
    /// The measures of a leg closure A ẋ = B θ̇.
    #[must_use]
    pub fn from_constraints(model: &Model, c: &LegConstraints) -> SingularityMeasures {
        let leg_sines: [f64; 3] = std::array::from_fn(|i| (c.b[i] / model.l1()).abs());
        let serial_leg = (0..3)
            .min_by(|&i, &k| leg_sines[i].total_cmp(&leg_sines[k]))
            .unwrap_or(0);
        SingularityMeasures {
            serial: leg_sines[serial_leg],
            serial_leg: serial_leg + 1,
            leg_sines,
            parallel: parallel_measure(model, &c.a),
        }
    }
}

/// Both measures at a pose and one of its IK solutions.
#[must_use]
pub fn singularity_measures(
    model: &Model,
    pose: &Pose,
    joints: &JointConfiguration,
) -> SingularityMeasures {
    SingularityMeasures::from_constraints(model, &LegConstraints::new(model, pose, joints))
}

/// 1/κ of Â = A·diag(1, 1/p, 1/p); 0 for a zero or non-finite A.
fn parallel_measure(model: &Model, a: &Matrix3<f64>) -> f64 {
    let scale = Matrix3::from_diagonal(&Vector3::new(1.0, 1.0 / model.p(), 1.0 / model.p()));
    inverse_condition(&(a * scale))
}

/// σ_min(M)/σ_max(M) of a 3×3 matrix without an iterative SVD (this runs at every sample of a
/// trajectory). The eigenvalues λ1 ≥ λ2 ≥ λ3 of G = MᵀM follow in closed form (the
/// trigonometric solution of the characteristic cubic); λ1 and λ2 are well conditioned, while
/// λ3 would lose all its digits near a singularity, so σ3 is taken from the determinant
/// instead: σ1 σ2 σ3 = |det M|, σ3 = |det M| / √(λ1 λ2).
pub fn inverse_condition(m: &Matrix3<f64>) -> f64 {
    let g = m.transpose() * m;
    let q = g.trace() / 3.0;
    let off = g[(0, 1)].powi(2) + g[(0, 2)].powi(2) + g[(1, 2)].powi(2);
    let dev =
        (g[(0, 0)] - q).powi(2) + (g[(1, 1)] - q).powi(2) + (g[(2, 2)] - q).powi(2) + 2.0 * off;
    let pp = (dev / 6.0).sqrt();
    if !(q.is_finite() && pp.is_finite()) || q <= 0.0 {
        return 0.0;
    }
    if pp <= 1e-15 * q {
        return 1.0;
    }
    let b = (g - Matrix3::identity() * q) / pp;
    let r = (b.determinant() / 2.0).clamp(-1.0, 1.0);
    let angle = r.acos() / 3.0;
    let l1 = q + 2.0 * pp * angle.cos();
    let l3 = q + 2.0 * pp * (angle + 2.0 * std::f64::consts::PI / 3.0).cos();
    let l2 = 3.0 * q - l1 - l3;
    let s12 = (l1 * l2.max(0.0)).sqrt();
    let s1 = l1.sqrt();
    if s12 <= 0.0 {
        return 0.0;
    }
    (m.determinant().abs() / s12 / s1).clamp(0.0, 1.0)
}

/// Ok unless some leg of `joints` is within [`SERIAL_TOL`] of a serial singularity.
pub fn check_serial(joints: &JointConfiguration) -> Result<(), KinematicsError> {
    for i in 0..3 {
        let d = joints.phi[i] - joints.theta[i];
        let s = d.sin();
        if s.is_nan() || s.abs() < SERIAL_TOL {
            return Err(KinematicsError::singular(
                SingularCause::LegStretchedOrFolded {
                    leg: i + 1,
                    stretched: d.cos() > 0.0,
                    measure: s.abs(),
                    threshold: SERIAL_TOL,
                },
            ));
        }
    }
    Ok(())
}

/// A⁻¹, unless A is within [`PARALLEL_TOL`] of a parallel singularity.
pub fn check_parallel(model: &Model, c: &LegConstraints) -> Result<Matrix3<f64>, KinematicsError> {
    let measure = parallel_measure(model, &c.a);
    let singular = || {
        KinematicsError::singular(SingularCause::ConstraintJacobianCondition {
            measure,
            threshold: PARALLEL_TOL,
        })
    };
    if measure.is_nan() || measure < PARALLEL_TOL {
        return Err(singular());
    }
    c.a.try_inverse().ok_or_else(singular)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    /// The serial error carries the leg and the measure as numbers, and its message is
    /// the one-line text printed by the command line.
    #[test]
    fn serial_error_carries_leg_and_measure() {
        let joints = JointConfiguration::from_angles([0.1, 0.2, 0.3], [-0.5, 0.2 + PI, 0.9]);
        assert_eq!(joints.leg_singular, [false, true, false]);
        let e = check_serial(&joints).unwrap_err();
        let KinematicsError::Singular { kind, cause } = &e else {
            panic!("{e}");
        };
        assert_eq!((*kind, cause.leg()), (SingularityKind::Serial, Some(2)));
        let m = cause.measure().unwrap();
        assert!(m < 1e-15, "{m}");
        assert_eq!(
            e.to_string(),
            format!("serial (leg) singularity: leg 2 is folded: |sin(phi - theta)| = {m:.3e} < 1e-9, the joint rates of a task motion are unbounded")
        );
    }

    /// The closed form against nalgebra's SVD, on matrices from well to badly conditioned.
    #[test]
    fn inverse_condition_matches_the_svd() {
        let mut seed = 0x2545_f491_4f6c_dd1du64;
        let mut next = || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            (seed >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
        };
        for k in 0..2000 {
            let mut m = Matrix3::from_fn(|_, _| next());
            // Push a third of the cases towards singularity: shrink one singular value.
            if k % 3 == 0 {
                let svd = m.svd(true, true);
                let mut s = svd.singular_values;
                s[2] *= 10f64.powi(-(k % 12));
                m = svd.u.unwrap() * Matrix3::from_diagonal(&s) * svd.v_t.unwrap();
            }
            let sv = m.singular_values();
            let want = sv.min() / sv.max();
            let got = inverse_condition(&m);
            assert!(
                (got - want).abs() <= 1e-12 * want.max(1e-300) + 1e-15,
                "{got} vs {want}"
            );
        }
        assert_eq!(inverse_condition(&Matrix3::identity()), 1.0);
        assert_eq!(inverse_condition(&Matrix3::zeros()), 0.0);
    }
}
