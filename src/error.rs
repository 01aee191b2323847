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

/// A length for a message (m): six decimals for ordinary lengths, scientific notation with
/// six decimals below 1 mm or from 1000 km on (a micrometre link is not printed as 0.000000).
pub fn length(v: f64) -> String {
    if v == 0.0 || !v.is_finite() || (1e-3..1e6).contains(&v.abs()) {
        format!("{v:.6}")
    } else {
        format!("{v:.6e}")
    }
}

/// `value` for a message that says it is below `threshold`: four decimals, or as many more as
/// it takes for the printed value to be below the printed threshold (0.19999 is not printed
/// as 0.2000 against a threshold of 0.2).
pub fn num_below(value: f64, threshold: f64) -> String {
    (4..=17)
        .map(|d| format!("{value:.d$}"))
        .find(|text| value >= threshold || text.parse::<f64>().is_ok_and(|v| v < threshold))
        .unwrap_or_else(|| format!("{value}"))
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
    /// The tilt is so large that cos ψx + cos ψy ≤ 1e-9 and ψz is undefined (SPEC §2.2; at 0
    /// exactly, and within round-off of it).
    #[error("tilt out of range: cos(psi_x) + cos(psi_y) = {sum:.3e} <= 1e-9, psi_z is undefined")]
    TiltOutOfRange {
        /// cos ψx + cos ψy.
        sum: f64,
    },
    /// Leg `leg` (1-based) cannot reach its sphere centre.
    #[error("pose unreachable: leg {leg} {} by {} m (sphere at {} m from the active axis, reach {}..{} m)", if *too_far { "falls short" } else { "cannot fold close enough" }, length(*shortfall), length(*distance), length(*min_reach), length(*max_reach))]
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
    /// A velocity or acceleration map, or the forward kinematics, is singular at this
    /// configuration (the singularities only the dynamics meets are
    /// `crate::dynamics::error::DynamicsSingularCause`).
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

    /// The kind of singularity the error reports, if it is one.
    pub fn singularity(&self) -> Option<SingularityKind> {
        match self {
            KinematicsError::Singular { kind, .. } => Some(*kind),
            _ => None,
        }
    }
}

/// Which test of the kinematics found a [`KinematicsError::Singular`], with the numbers it
/// compared. Each cause belongs to one [`SingularityKind`] ([`SingularCause::kind`]). Only
/// kinematic tests are here; those of the dynamics are
/// `crate::dynamics::error::DynamicsSingularCause`.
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
    /// The inverse condition number of the normalised constraint Jacobian A is below the
    /// parallel threshold (`crate::kinematics::singularity::check_parallel`), or A has no
    /// inverse.
    ConstraintJacobianCondition {
        /// 1/κ of the normalised A (dimensionless, 0 = singular).
        measure: f64,
        /// The threshold it fell below (dimensionless).
        threshold: f64,
    },
    /// The elimination polynomial of the forward kinematics vanishes identically: a continuum
    /// of assembly modes.
    ForwardEliminationDegenerate,
}

impl SingularCause {
    /// The kind of singularity this cause reveals.
    pub fn kind(&self) -> SingularityKind {
        match self {
            SingularCause::LegStretchedOrFolded { .. } => SingularityKind::Serial,
            SingularCause::ConstraintJacobianCondition { .. }
            | SingularCause::ForwardEliminationDegenerate => SingularityKind::Parallel,
        }
    }

    /// The leg (1-based) at fault, when one is named.
    pub fn leg(&self) -> Option<usize> {
        match self {
            SingularCause::LegStretchedOrFolded { leg, .. } => Some(*leg),
            _ => None,
        }
    }

    /// The measure that crossed its threshold (|sin(φ − θ)| or inverse condition number;
    /// dimensionless), when there is one.
    pub fn measure(&self) -> Option<f64> {
        match self {
            SingularCause::LegStretchedOrFolded { measure, .. }
            | SingularCause::ConstraintJacobianCondition { measure, .. } => Some(*measure),
            SingularCause::ForwardEliminationDegenerate => None,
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
            SingularCause::ConstraintJacobianCondition { measure, threshold } => write!(
                f,
                "inverse condition number of the normalised constraint Jacobian = {measure:.3e} < {threshold:.0e}: the platform can move with the actuators locked, so the task rates of a joint motion are undefined"
            ),
            SingularCause::ForwardEliminationDegenerate => f.write_str(
                "forward kinematics degenerate: the elimination polynomial vanishes identically (a continuum of assembly modes)",
            ),
        }
    }
}

/// The kind of a singularity ([`KinematicsError::Singular`],
/// `crate::dynamics::DynamicsError::Singular`).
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

    // Every singularity message, kinematic and dynamic, is spelled out in
    // `crate::dynamics::error` (the one module that sees both error types).

    /// Lengths keep six significant decimals at every scale.
    #[test]
    fn lengths_keep_their_digits() {
        assert_eq!(length(0.016583), "0.016583");
        assert_eq!(length(1.475), "1.475000");
        assert_eq!(length(0.0), "0.000000");
        assert_eq!(length(2e-9), "2.000000e-9");
        assert_eq!(length(1e300), "1.000000e300");
        assert_eq!(length(f64::INFINITY), "inf");
    }

    /// A value printed as below its threshold is printed below it; four decimals otherwise.
    #[test]
    fn values_below_a_threshold_print_below_it() {
        assert_eq!(num_below(0.19999, 0.2), "0.19999");
        assert_eq!(num_below(0.1999999999, 0.2), "0.1999999999");
        assert_eq!(num_below(0.1234567, 0.2), "0.1235");
        assert_eq!(num_below(0.25, 0.2), "0.2500");
        assert_eq!(num_below(0.0, 1e-9), "0.0000");
        for k in 0..2000 {
            let threshold = 1e-9 * 1.37f64.powi(k % 60);
            let value = threshold * (1.0 - 1e-15 * (k + 1) as f64);
            let text = num_below(value, threshold);
            assert!(
                text.parse::<f64>().unwrap() < threshold,
                "{value} {threshold} {text}"
            );
        }
    }

    /// The leg and measure a cause reports are the numbers it carries, and the kind the
    /// error reports is the cause's.
    #[test]
    fn causes_report_their_leg_and_measure() {
        let c = SingularCause::LegStretchedOrFolded {
            leg: 2,
            stretched: true,
            measure: 0.5,
            threshold: 1e-9,
        };
        assert_eq!((c.leg(), c.measure()), (Some(2), Some(0.5)));
        assert_eq!(
            KinematicsError::singular(c).singularity(),
            Some(SingularityKind::Serial)
        );
        let c = SingularCause::ConstraintJacobianCondition {
            measure: 1e-12,
            threshold: 1e-9,
        };
        assert_eq!((c.leg(), c.measure()), (None, Some(1e-12)));
        assert_eq!(
            KinematicsError::singular(c).singularity(),
            Some(SingularityKind::Parallel)
        );
        assert_eq!(SingularCause::ForwardEliminationDegenerate.measure(), None);
        let e = KinematicsError::NoAssembly { theta: [0.0; 3] };
        assert_eq!(e.singularity(), None);
    }
}
