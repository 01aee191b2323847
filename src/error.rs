//! Error types of the library. Each variant carries the numbers needed to act on it, and its
//! `Display` is one line: what went wrong, where, and why.

use thiserror::Error;

/// A number for a message: plain decimals for ordinary magnitudes, scientific notation for
/// very large or very small ones (1e308 is not printed as 309 digits).
pub fn num(v: f64) -> String {
    let a = v.abs();
    if v == 0.0 || !v.is_finite() || (1e-4..1e15).contains(&a) {
        format!("{v}")
    } else {
        format!("{v:e}")
    }
}

/// A model file that cannot be used.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum ModelError {
    /// The file could not be read.
    #[error("{source_name}: cannot read model file: {message}")]
    Io {
        /// File name.
        source_name: String,
        /// Operating-system message.
        message: String,
    },
    /// The TOML is malformed, or a key is unknown, missing or of the wrong type.
    #[error("{source_name}{}: {message}", line.map(|l| format!(", line {l}")).unwrap_or_default())]
    Parse {
        /// File name.
        source_name: String,
        /// 1-based line of the offending key, when known.
        line: Option<usize>,
        /// What the parser found.
        message: String,
    },
    /// A value is out of its physical range.
    #[error("{source_name}: {key} = {} {why}", num(*value))]
    Invalid {
        /// File name.
        source_name: String,
        /// Dotted key, e.g. `geometry.lower_link_length`.
        key: String,
        /// The offending value.
        value: f64,
        /// The rule it breaks.
        why: String,
    },
    /// A key is missing, or given together with another form of the same quantity.
    #[error("{source_name}: {key} {why}")]
    Keys {
        /// File name.
        source_name: String,
        /// Dotted key, e.g. `platform.com`.
        key: String,
        /// What is wrong with it.
        why: String,
    },
    /// The geometry cannot be assembled in any pose.
    #[error("{source_name}: geometry assembles nowhere: {detail}")]
    NoAssembly {
        /// File name.
        source_name: String,
        /// The lengths that make it impossible.
        detail: String,
    },
}

/// A pose or joint state that the kinematics cannot use.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum KinematicsError {
    /// An input is NaN or infinite.
    #[error("{name} = {value} is not a finite number")]
    NotFinite {
        /// Name of the input.
        name: &'static str,
        /// Its value.
        value: f64,
    },
    /// An input is outside its physically meaningful range.
    #[error("{name} = {} is outside the range [-{max:e}, {max:e}] {unit}", num(*value))]
    OutOfRange {
        /// Name of the input.
        name: &'static str,
        /// Its value.
        value: f64,
        /// The largest magnitude allowed.
        max: f64,
        /// Its unit.
        unit: &'static str,
    },
    /// The tilt is so large that cos ψx + cos ψy ≤ 0 and ψz is undefined (SPEC §2.2).
    #[error("tilt out of range: cos(psi_x) + cos(psi_y) = {sum:.3e} <= 0, psi_z is undefined")]
    TiltOutOfRange {
        /// cos ψx + cos ψy.
        sum: f64,
    },
    /// Leg `leg` (1-based) cannot reach its sphere centre.
    #[error("pose unreachable: leg {leg} {} by {shortfall:.6} m (sphere at {distance:.6} m from the active axis, reach {min_reach:.6}..{max_reach:.6} m)", if *too_far { "falls short" } else { "cannot fold close enough" })]
    OutOfReach {
        /// Leg number, 1-based.
        leg: usize,
        /// How far outside the reachable annulus the sphere centre lies (m, > 0).
        shortfall: f64,
        /// Distance of the sphere centre from the active axis in the leg plane (m).
        distance: f64,
        /// |l1 − l2| (m).
        min_reach: f64,
        /// l1 + l2 (m).
        max_reach: f64,
        /// True when the sphere is beyond l1 + l2, false when it is within |l1 − l2|.
        too_far: bool,
    },
    /// No assembly mode of the platform exists for the given active joint angles.
    #[error("no real assembly mode for theta = ({:.4}, {:.4}, {:.4}) deg: the three spheres cannot form the platform triangle", .theta[0].to_degrees(), .theta[1].to_degrees(), .theta[2].to_degrees())]
    NoAssembly {
        /// The active joint angles (rad).
        theta: [f64; 3],
    },
    /// A requested working mode does not exist at this pose, or the mode string is malformed.
    #[error("working mode '{mode}': {why}")]
    BadMode {
        /// The mode as given.
        mode: String,
        /// Why it cannot be used.
        why: String,
    },
    /// A velocity, acceleration or dynamics map is singular at this configuration.
    #[error("{kind} singularity: {cause}")]
    Singular {
        /// Which kind of singularity (always `cause.kind()`).
        kind: SingularityKind,
        /// Which test failed, with its numbers.
        cause: SingularCause,
    },
}

impl KinematicsError {
    /// The singularity error of `cause`, its kind taken from the cause.
    #[must_use]
    pub fn singular(cause: SingularCause) -> KinematicsError {
        KinematicsError::Singular {
            kind: cause.kind(),
            cause,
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

/// Which test found a [`KinematicsError::Singular`], with the numbers it compared. Each
/// cause belongs to one [`SingularityKind`] ([`SingularCause::kind`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum SingularCause {
    /// Leg `leg` is stretched or folded: |sin(φ − θ)| below the serial threshold
    /// (`crate::kinematics::singularity::check_serial`).
    LegStretchedOrFolded {
        /// Leg number, 1-based.
        leg: usize,
        /// True when stretched (cos(φ − θ) > 0), false when folded.
        stretched: bool,
        /// |sin(φ − θ)| (dimensionless; NaN when the angles are not finite).
        measure: f64,
        /// The threshold it fell below (dimensionless).
        threshold: f64,
    },
    /// Leg `leg` is flagged singular by the inverse kinematics of the working mode
    /// (`crate::dynamics::lagrange::coordinates`).
    LegFlagged {
        /// Leg number, 1-based.
        leg: usize,
        /// |sin(φ − θ)| (dimensionless).
        measure: f64,
    },
    /// The inverse condition number of the normalised constraint Jacobian A is below the
    /// parallel threshold (`crate::kinematics::singularity::check_parallel`), or A has no
    /// inverse.
    ConstraintJacobianCondition {
        /// 1/κ of the normalised A (dimensionless, 0 = singular).
        measure: f64,
        /// The threshold it fell below (dimensionless).
        threshold: f64,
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
    /// The elimination polynomial of the forward kinematics vanishes identically: a continuum
    /// of assembly modes.
    ForwardEliminationDegenerate,
}

impl SingularCause {
    /// The kind of singularity this cause reveals.
    pub fn kind(&self) -> SingularityKind {
        match self {
            SingularCause::LegStretchedOrFolded { .. } | SingularCause::LegFlagged { .. } => {
                SingularityKind::Serial
            }
            SingularCause::PivotRatio { jacobian, .. }
            | SingularCause::JacobianSolve { jacobian } => jacobian.kind(),
            SingularCause::ConstraintJacobianCondition { .. }
            | SingularCause::JThetaLoads
            | SingularCause::JThetaInverse
            | SingularCause::TaskMassNotPositiveDefinite
            | SingularCause::ReducedMassMatrix { .. }
            | SingularCause::ForwardEliminationDegenerate => SingularityKind::Parallel,
        }
    }

    /// The leg (1-based) at fault, when one is named.
    pub fn leg(&self) -> Option<usize> {
        match self {
            SingularCause::LegStretchedOrFolded { leg, .. }
            | SingularCause::LegFlagged { leg, .. } => Some(*leg),
            _ => None,
        }
    }

    /// The measure that crossed its threshold (|sin(φ − θ)|, inverse condition number or
    /// pivot ratio; dimensionless), when there is one.
    pub fn measure(&self) -> Option<f64> {
        match self {
            SingularCause::LegStretchedOrFolded { measure, .. }
            | SingularCause::LegFlagged { measure, .. }
            | SingularCause::ConstraintJacobianCondition { measure, .. } => Some(*measure),
            SingularCause::PivotRatio { ratio, .. } => Some(*ratio),
            SingularCause::JacobianSolve { .. } => Some(0.0),
            _ => None,
        }
    }
}

impl std::fmt::Display for SingularCause {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            SingularCause::LegStretchedOrFolded {
                leg,
                stretched,
                measure,
                threshold,
            } => write!(
                f,
                "leg {leg} is {}: |sin(phi - theta)| = {measure:.3e} < {threshold:.0e}, the joint rates of a task motion are unbounded",
                if *stretched { "stretched" } else { "folded" }
            ),
            SingularCause::LegFlagged { leg, measure } => {
                write!(f, "leg {leg}: |sin(phi - theta)| = {measure:.3e}")
            }
            SingularCause::ConstraintJacobianCondition { measure, threshold } => write!(
                f,
                "inverse condition number of the normalised constraint Jacobian = {measure:.3e} < {threshold:.0e}: the platform can move with the actuators locked, so the task rates of a joint motion are undefined"
            ),
            SingularCause::PivotRatio { jacobian, ratio } => {
                write!(f, "{}: pivot ratio = {ratio:.3e}", jacobian.name())
            }
            SingularCause::JacobianSolve { jacobian } => {
                write!(f, "{} = {:.3e}", jacobian.short_name(), 0.0)
            }
            SingularCause::JThetaLoads => {
                f.write_str("J_theta is singular: the actuators cannot balance the loads")
            }
            SingularCause::JThetaInverse => f.write_str("J_theta is singular"),
            SingularCause::TaskMassNotPositiveDefinite => {
                f.write_str("the task-space mass matrix is not positive definite")
            }
            SingularCause::ReducedMassMatrix { x } => write!(
                f,
                "the reduced mass matrix is singular at x = ({:.6} m, {:.4} deg, {:.4} deg)",
                x[0],
                x[1].to_degrees(),
                x[2].to_degrees()
            ),
            SingularCause::ForwardEliminationDegenerate => f.write_str(
                "forward kinematics degenerate: the elimination polynomial vanishes identically (a continuum of assembly modes)",
            ),
        }
    }
}

/// The kind of a [`KinematicsError::Singular`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum SingularityKind {
    /// A leg is stretched or folded: the task → joint maps are unbounded.
    Serial,
    /// The platform can move with the actuators locked: the joint → task maps are undefined.
    Parallel,
}

impl SingularityKind {
    /// The name used in messages: "serial (leg)", "parallel (platform)".
    pub fn name(self) -> &'static str {
        match self {
            SingularityKind::Serial => "serial (leg)",
            SingularityKind::Parallel => "parallel (platform)",
        }
    }
}

impl std::fmt::Display for SingularityKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every singularity message, spelled out as the text it has always had.
    #[test]
    fn singularity_messages_are_unchanged() {
        use LagrangeJacobian::{Dependent, Passive};
        use SingularCause::*;
        let cases: [(SingularCause, &str); 13] = [
            (
                LegStretchedOrFolded { leg: 2, stretched: false, measure: 1.2344e-12, threshold: 1e-9 },
                "serial (leg) singularity: leg 2 is folded: |sin(phi - theta)| = 1.234e-12 < 1e-9, the joint rates of a task motion are unbounded",
            ),
            (
                LegStretchedOrFolded { leg: 3, stretched: true, measure: f64::NAN, threshold: 1e-9 },
                "serial (leg) singularity: leg 3 is stretched: |sin(phi - theta)| = NaN < 1e-9, the joint rates of a task motion are unbounded",
            ),
            (
                LegFlagged { leg: 1, measure: 3.5e-10 },
                "serial (leg) singularity: leg 1: |sin(phi - theta)| = 3.500e-10",
            ),
            (
                ConstraintJacobianCondition { measure: 2.5e-11, threshold: 1e-9 },
                "parallel (platform) singularity: inverse condition number of the normalised constraint Jacobian = 2.500e-11 < 1e-9: the platform can move with the actuators locked, so the task rates of a joint motion are undefined",
            ),
            (
                PivotRatio { jacobian: Passive, ratio: 4.0e-12 },
                "parallel (platform) singularity: passive-coordinate constraint Jacobian: pivot ratio = 4.000e-12",
            ),
            (
                PivotRatio { jacobian: Dependent, ratio: f64::NAN },
                "serial (leg) singularity: dependent-coordinate constraint Jacobian: pivot ratio = NaN",
            ),
            (
                JacobianSolve { jacobian: Passive },
                "parallel (platform) singularity: passive Jacobian = 0.000e0",
            ),
            (
                JacobianSolve { jacobian: Dependent },
                "serial (leg) singularity: dependent Jacobian = 0.000e0",
            ),
            (
                JThetaLoads,
                "parallel (platform) singularity: J_theta is singular: the actuators cannot balance the loads",
            ),
            (JThetaInverse, "parallel (platform) singularity: J_theta is singular"),
            (
                TaskMassNotPositiveDefinite,
                "parallel (platform) singularity: the task-space mass matrix is not positive definite",
            ),
            (
                ReducedMassMatrix { x: [0.95, 0.1, -0.2] },
                "parallel (platform) singularity: the reduced mass matrix is singular at x = (0.950000 m, 5.7296 deg, -11.4592 deg)",
            ),
            (
                ForwardEliminationDegenerate,
                "parallel (platform) singularity: forward kinematics degenerate: the elimination polynomial vanishes identically (a continuum of assembly modes)",
            ),
        ];
        for (cause, text) in cases {
            let e = KinematicsError::singular(cause);
            assert_eq!(e.to_string(), text);
            let KinematicsError::Singular { kind, .. } = e else {
                unreachable!()
            };
            assert_eq!(kind, cause.kind());
        }
    }

    /// The leg and measure a cause reports are the numbers it carries.
    #[test]
    fn causes_report_their_leg_and_measure() {
        let c = SingularCause::LegFlagged {
            leg: 2,
            measure: 0.5,
        };
        assert_eq!((c.leg(), c.measure()), (Some(2), Some(0.5)));
        let c = SingularCause::PivotRatio {
            jacobian: LagrangeJacobian::Passive,
            ratio: 1e-12,
        };
        assert_eq!((c.leg(), c.measure()), (None, Some(1e-12)));
        assert_eq!(SingularCause::JThetaLoads.measure(), None);
    }
}
