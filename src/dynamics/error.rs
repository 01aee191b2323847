//! The error of the dynamics layer: a state the kinematics refuses, or a map that only the
//! dynamics needs (J_θ⁻ᵀ for the loads, the mass matrices, the constraint Jacobians of the
//! Lagrange model) found singular, or torques that are not finite.
//!
//! The singular causes are split by the layer that detects them. The kinematic ones
//! ([`SingularCause`](crate::error::SingularCause): a leg stretched or folded, the constraint
//! Jacobian A ill-conditioned, a degenerate forward elimination) stay in [`KinematicsError`]
//! and reach a dynamics caller through [`DynamicsError::Kinematics`]. The ones here
//! ([`DynamicsSingularCause`]) are raised only by dynamics code (this module, and the reduced
//! model, controllers and regressor built on it), never by the kinematics: no cause belongs
//! to both layers. A leg flagged singular by the inverse kinematics that the Lagrange model
//! takes its coordinates from is a dynamics cause, as that test is made by the Lagrange model
//! (the kinematics' own leg test is `LegStretchedOrFolded`).

use thiserror::Error;

use crate::error::{KinematicsError, SingularityKind};

/// Why the dynamics gives no result for a state. Each variant carries the numbers needed to
/// act on it; its `Display` is one line.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum DynamicsError {
    /// The state or its kinematics (out of range, out of reach, a kinematic singularity);
    /// the message is the cause's.
    #[error(transparent)]
    Kinematics(#[from] KinematicsError),
    /// A map of the dynamics is singular at this configuration.
    #[error("{kind} singularity: {cause}")]
    Singular {
        /// Which kind of singularity (always `cause.kind()`).
        kind: SingularityKind,
        /// Which test failed, with its numbers.
        cause: DynamicsSingularCause,
    },
    /// A computed torque is NaN or infinite (N·m).
    #[error("{name} = {value} is not a finite number")]
    TorqueNotFinite {
        /// What the torque is, e.g. "actuator torque".
        name: &'static str,
        /// The first non-finite component.
        value: f64,
    },
}

impl DynamicsError {
    /// The singularity error of `cause`, its kind taken from the cause.
    #[must_use]
    pub fn singular(cause: DynamicsSingularCause) -> DynamicsError {
        DynamicsError::Singular {
            kind: cause.kind(),
            cause,
        }
    }

    /// The kind of singularity the error reports (kinematic or dynamic), if it is one.
    pub fn singularity(&self) -> Option<SingularityKind> {
        match self {
            DynamicsError::Kinematics(e) => e.singularity(),
            DynamicsError::Singular { kind, .. } => Some(*kind),
            DynamicsError::TorqueNotFinite { .. } => None,
        }
    }

    /// `tau` unless a component is not finite, else [`DynamicsError::TorqueNotFinite`] with
    /// the first such component, named `name`.
    pub fn check_torques(
        name: &'static str,
        tau: nalgebra::Vector3<f64>,
    ) -> Result<nalgebra::Vector3<f64>, DynamicsError> {
        match tau.iter().find(|v| !v.is_finite()) {
            None => Ok(tau),
            Some(&value) => Err(DynamicsError::TorqueNotFinite { name, value }),
        }
    }
}

/// A constraint Jacobian of the twelve-coordinate Lagrange model (`crate::dynamics::lagrange`)
/// whose LU factor is tested.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum LagrangeJacobian {
    /// The columns of the passive coordinates (φ, O7, ψ), solved for the multipliers: singular
    /// at a parallel singularity.
    Passive,
    /// The columns of the dependent coordinates (θ, φ, O7x, O7y, ψz), solved for the rates:
    /// singular at a serial singularity.
    Dependent,
}

impl LagrangeJacobian {
    /// The kind of singularity at which this Jacobian is singular.
    pub fn kind(self) -> SingularityKind {
        match self {
            LagrangeJacobian::Passive => SingularityKind::Parallel,
            LagrangeJacobian::Dependent => SingularityKind::Serial,
        }
    }

    /// Its full name, e.g. "passive-coordinate constraint Jacobian".
    pub fn name(self) -> &'static str {
        match self {
            LagrangeJacobian::Passive => "passive-coordinate constraint Jacobian",
            LagrangeJacobian::Dependent => "dependent-coordinate constraint Jacobian",
        }
    }

    /// Its short name, e.g. "passive Jacobian".
    pub fn short_name(self) -> &'static str {
        match self {
            LagrangeJacobian::Passive => "passive Jacobian",
            LagrangeJacobian::Dependent => "dependent Jacobian",
        }
    }
}

/// Which test of the dynamics found a [`DynamicsError::Singular`], with the numbers it
/// compared. Each cause belongs to one [`SingularityKind`] ([`DynamicsSingularCause::kind`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum DynamicsSingularCause {
    /// Leg `leg` is flagged singular by the inverse kinematics of the working mode that the
    /// Lagrange model takes its coordinates from (`crate::dynamics::lagrange::coordinates`).
    LegFlagged {
        /// Leg number, 1-based.
        leg: usize,
        /// |sin(φ − θ)| (dimensionless).
        measure: f64,
    },
    /// The smallest LU pivot of a Lagrange-model constraint Jacobian is below its threshold
    /// times the largest.
    PivotRatio {
        /// Which Jacobian.
        jacobian: LagrangeJacobian,
        /// Smallest over largest pivot magnitude (dimensionless; NaN when not finite).
        ratio: f64,
    },
    /// The LU solve with a Lagrange-model constraint Jacobian failed.
    JacobianSolve {
        /// Which Jacobian.
        jacobian: LagrangeJacobian,
    },
    /// J_θ (θ̇ = J_θ ẋ) has no inverse, so the actuators cannot balance the loads (inverse
    /// dynamics, identification regressor).
    JThetaLoads,
    /// J_θ has no inverse, so the joint-space mass matrix J_θ⁻ᵀ M_x J_θ⁻¹ of the controller
    /// does not exist.
    JThetaInverse,
    /// The task-space mass matrix M_x is not positive definite (no Cholesky factor).
    TaskMassNotPositiveDefinite,
    /// The actuator-space mass matrix M = J_θ⁻ᵀ M_x of the reduced model is singular at the
    /// task pose `x`.
    ReducedMassMatrix {
        /// The task pose (O7z in m, ψx and ψy in rad).
        x: [f64; 3],
    },
}

impl DynamicsSingularCause {
    /// The kind of singularity this cause reveals.
    pub fn kind(&self) -> SingularityKind {
        match self {
            DynamicsSingularCause::LegFlagged { .. } => SingularityKind::Serial,
            DynamicsSingularCause::PivotRatio { jacobian, .. }
            | DynamicsSingularCause::JacobianSolve { jacobian } => jacobian.kind(),
            DynamicsSingularCause::JThetaLoads
            | DynamicsSingularCause::JThetaInverse
            | DynamicsSingularCause::TaskMassNotPositiveDefinite
            | DynamicsSingularCause::ReducedMassMatrix { .. } => SingularityKind::Parallel,
        }
    }

    /// The leg (1-based) at fault, when one is named.
    pub fn leg(&self) -> Option<usize> {
        match self {
            DynamicsSingularCause::LegFlagged { leg, .. } => Some(*leg),
            _ => None,
        }
    }

    /// The measure that crossed its threshold (|sin(φ − θ)| or pivot ratio; dimensionless),
    /// when there is one.
    pub fn measure(&self) -> Option<f64> {
        match self {
            DynamicsSingularCause::LegFlagged { measure, .. } => Some(*measure),
            DynamicsSingularCause::PivotRatio { ratio, .. } => Some(*ratio),
            DynamicsSingularCause::JacobianSolve { .. } => Some(0.0),
            _ => None,
        }
    }
}

impl std::fmt::Display for DynamicsSingularCause {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            DynamicsSingularCause::LegFlagged { leg, measure } => {
                write!(f, "leg {leg}: |sin(phi - theta)| = {measure:.3e}")
            }
            DynamicsSingularCause::PivotRatio { jacobian, ratio } => {
                write!(f, "{}: pivot ratio = {ratio:.3e}", jacobian.name())
            }
            DynamicsSingularCause::JacobianSolve { jacobian } => {
                write!(f, "{} = {:.3e}", jacobian.short_name(), 0.0)
            }
            DynamicsSingularCause::JThetaLoads => {
                f.write_str("J_theta is singular: the actuators cannot balance the loads")
            }
            DynamicsSingularCause::JThetaInverse => f.write_str("J_theta is singular"),
            DynamicsSingularCause::TaskMassNotPositiveDefinite => {
                f.write_str("the task-space mass matrix is not positive definite")
            }
            DynamicsSingularCause::ReducedMassMatrix { x } => write!(
                f,
                "the reduced mass matrix is singular at x = ({:.6} m, {:.4} deg, {:.4} deg)",
                x[0],
                x[1].to_degrees(),
                x[2].to_degrees()
            ),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::error::SingularCause;

    /// The message and kind of a kinematic singularity seen through the dynamics error.
    fn kinematic(cause: SingularCause) -> (String, SingularityKind) {
        let e = DynamicsError::from(KinematicsError::singular(cause));
        let kind = e.singularity().expect("a singularity");
        (e.to_string(), kind)
    }

    /// Every singularity message, kinematic and dynamic, spelled out as the text it has
    /// always had, with its kind.
    #[test]
    fn singularity_messages_are_unchanged() {
        use LagrangeJacobian::{Dependent, Passive};
        let serial = SingularityKind::Serial;
        let parallel = SingularityKind::Parallel;
        let kinematic_cases: [(SingularCause, SingularityKind, &str); 4] = [
            (
                SingularCause::LegStretchedOrFolded { leg: 2, stretched: false, measure: 1.2344e-12, threshold: 1e-9 },
                serial,
                "serial (leg) singularity: leg 2 is folded: |sin(phi - theta)| = 1.234e-12 < 1e-9, the joint rates of a task motion are unbounded",
            ),
            (
                SingularCause::LegStretchedOrFolded { leg: 3, stretched: true, measure: f64::NAN, threshold: 1e-9 },
                serial,
                "serial (leg) singularity: leg 3 is stretched: |sin(phi - theta)| = NaN < 1e-9, the joint rates of a task motion are unbounded",
            ),
            (
                SingularCause::ConstraintJacobianCondition { measure: 2.5e-11, threshold: 1e-9 },
                parallel,
                "parallel (platform) singularity: inverse condition number of the normalised constraint Jacobian = 2.500e-11 < 1e-9: the platform can move with the actuators locked, so the task rates of a joint motion are undefined",
            ),
            (
                SingularCause::ForwardEliminationDegenerate,
                parallel,
                "parallel (platform) singularity: forward kinematics degenerate: the elimination polynomial vanishes identically (a continuum of assembly modes)",
            ),
        ];
        for (cause, kind, text) in kinematic_cases {
            assert_eq!(kinematic(cause), (text.to_string(), kind));
            assert_eq!(KinematicsError::singular(cause).to_string(), text);
        }
        use DynamicsSingularCause::*;
        let dynamic_cases: [(DynamicsSingularCause, SingularityKind, &str); 9] = [
            (
                LegFlagged { leg: 1, measure: 3.5e-10 },
                serial,
                "serial (leg) singularity: leg 1: |sin(phi - theta)| = 3.500e-10",
            ),
            (
                PivotRatio { jacobian: Passive, ratio: 4.0e-12 },
                parallel,
                "parallel (platform) singularity: passive-coordinate constraint Jacobian: pivot ratio = 4.000e-12",
            ),
            (
                PivotRatio { jacobian: Dependent, ratio: f64::NAN },
                serial,
                "serial (leg) singularity: dependent-coordinate constraint Jacobian: pivot ratio = NaN",
            ),
            (
                JacobianSolve { jacobian: Passive },
                parallel,
                "parallel (platform) singularity: passive Jacobian = 0.000e0",
            ),
            (
                JacobianSolve { jacobian: Dependent },
                serial,
                "serial (leg) singularity: dependent Jacobian = 0.000e0",
            ),
            (
                JThetaLoads,
                parallel,
                "parallel (platform) singularity: J_theta is singular: the actuators cannot balance the loads",
            ),
            (JThetaInverse, parallel, "parallel (platform) singularity: J_theta is singular"),
            (
                TaskMassNotPositiveDefinite,
                parallel,
                "parallel (platform) singularity: the task-space mass matrix is not positive definite",
            ),
            (
                ReducedMassMatrix { x: [0.95, 0.1, -0.2] },
                parallel,
                "parallel (platform) singularity: the reduced mass matrix is singular at x = (0.950000 m, 5.7296 deg, -11.4592 deg)",
            ),
        ];
        for (cause, kind, text) in dynamic_cases {
            let e = DynamicsError::singular(cause);
            assert_eq!(e.to_string(), text);
            assert_eq!((e.singularity(), cause.kind()), (Some(kind), kind));
            let DynamicsError::Singular { kind: k, cause: c } = e else {
                unreachable!()
            };
            // Debug strings, so that a NaN ratio equals itself.
            assert_eq!((k, format!("{c:?}")), (kind, format!("{cause:?}")));
        }
    }

    /// A non-finite torque names itself and its value, as the kinematic "not a finite
    /// number" messages do; it is no singularity.
    #[test]
    fn torque_not_finite_message() {
        let e = DynamicsError::check_torques(
            "actuator torque",
            nalgebra::Vector3::new(1.0, f64::NAN, f64::INFINITY),
        )
        .unwrap_err();
        assert_eq!(
            e.to_string(),
            "actuator torque = NaN is not a finite number"
        );
        assert_eq!(e.singularity(), None);
        let e = DynamicsError::check_torques(
            "torque command",
            nalgebra::Vector3::new(f64::NEG_INFINITY, 0.0, 0.0),
        )
        .unwrap_err();
        assert_eq!(
            e.to_string(),
            "torque command = -inf is not a finite number"
        );
        let fine = nalgebra::Vector3::new(1.0, -2.0, 3.0);
        assert_eq!(
            DynamicsError::check_torques("actuator torque", fine),
            Ok(fine)
        );
        // The kinematic error of the same value reads the same: the text did not change
        // when the variant moved.
        let old = KinematicsError::NotFinite {
            name: "actuator torque",
            value: f64::NAN,
        };
        assert_eq!(
            old.to_string(),
            "actuator torque = NaN is not a finite number"
        );
    }

    /// A kinematic error keeps its message, its variant and its singularity kind (or none)
    /// through the dynamics error.
    #[test]
    fn kinematics_variant_is_transparent() {
        let k = KinematicsError::OutOfReach {
            leg: 2,
            shortfall: 0.01,
            distance: 1.5,
            min_reach: 0.2,
            max_reach: 1.49,
            too_far: true,
        };
        let e: DynamicsError = k.clone().into();
        assert_eq!(e.to_string(), k.to_string());
        assert_eq!(e.singularity(), None);
        assert_eq!(e, DynamicsError::Kinematics(k));
    }

    /// The leg and measure a cause reports are the numbers it carries.
    #[test]
    fn causes_report_their_leg_and_measure() {
        let c = DynamicsSingularCause::LegFlagged {
            leg: 2,
            measure: 0.5,
        };
        assert_eq!((c.leg(), c.measure()), (Some(2), Some(0.5)));
        let c = DynamicsSingularCause::PivotRatio {
            jacobian: LagrangeJacobian::Passive,
            ratio: 1e-12,
        };
        assert_eq!((c.leg(), c.measure()), (None, Some(1e-12)));
        let c = DynamicsSingularCause::JacobianSolve {
            jacobian: LagrangeJacobian::Dependent,
        };
        assert_eq!((c.leg(), c.measure()), (None, Some(0.0)));
        assert_eq!(DynamicsSingularCause::JThetaLoads.measure(), None);
    }
}
