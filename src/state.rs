//! The state layer: what a configuration of the mechanism is, independent of how it was found.
//!
//! - [`TaskState`]: task coordinates x = (O7z, ψx, ψy), ẋ, ẍ and the working mode;
//! - [`JointConfiguration`]: the joint angles θ, φ with their [`WorkingMode`] and the
//!   per-leg serial-singularity flags (the elbow sign test and the leg-singularity test are
//!   written here once);
//! - [`Pose`]: the full platform pose (module [`crate::pose`], part of this layer).
//!
//! Inverse kinematics returns a [`JointConfiguration`], forward kinematics returns poses with
//! their [`JointConfiguration`] and residual, and every velocity, acceleration, singularity
//! and inverse-dynamics map takes these types. This layer depends only on [`crate::model`]
//! and [`crate::error`].

use std::fmt;
use std::str::FromStr;

use nalgebra::Vector3;

use crate::error::KinematicsError;
pub use crate::pose::Pose;

/// Below this |sin(φ − θ)| a leg is reported as singular (stretched or folded).
pub const LEG_SINGULAR_TOL: f64 = 1e-9;

/// The working mode of one leg.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum LegMode {
    /// Elbow-out: sin(φ − θ) < 0.
    Out,
    /// Elbow-in: sin(φ − θ) > 0.
    In,
}

impl LegMode {
    /// The mode of a leg with angles θ, φ (rad); `None` exactly at a leg singularity.
    pub fn of(theta: f64, phi: f64) -> Option<LegMode> {
        LegMode::of_elbow_sine((phi - theta).sin())
    }
    /// The mode of a leg from its signed elbow sine s = sin(φ − θ): elbow-out when s < 0,
    /// elbow-in when s > 0, `None` exactly at s = 0 (or NaN). The one place the sign test is
    /// written.
    #[inline]
    pub fn of_elbow_sine(s: f64) -> Option<LegMode> {
        if s < 0.0 {
            Some(LegMode::Out)
        } else if s > 0.0 {
            Some(LegMode::In)
        } else {
            None
        }
    }
    /// 'o' or 'i'.
    pub fn letter(self) -> char {
        match self {
            LegMode::Out => 'o',
            LegMode::In => 'i',
        }
    }
}

/// A working mode: one [`LegMode`] per leg, written as three letters such as "ooo".
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct WorkingMode(pub [LegMode; 3]);

impl WorkingMode {
    /// The default mode of the IZTECH machine, "ooo".
    pub const OOO: WorkingMode = WorkingMode([LegMode::Out; 3]);

    /// All eight modes in the order ooo, ooi, oio, oii, ioo, ioi, iio, iii.
    pub fn all() -> [WorkingMode; 8] {
        std::array::from_fn(WorkingMode::from_index)
    }

    /// The mode of index k ∈ 0..8 (bit 2 leg 1, bit 1 leg 2, bit 0 leg 3; set bit = 'i').
    pub fn from_index(k: usize) -> WorkingMode {
        WorkingMode(std::array::from_fn(|i| {
            if (k >> (2 - i)) & 1 == 1 {
                LegMode::In
            } else {
                LegMode::Out
            }
        }))
    }

    /// The index of this mode in [`WorkingMode::all`].
    pub fn index(self) -> usize {
        (0..3).fold(0, |k, i| (k << 1) | usize::from(self.0[i] == LegMode::In))
    }

    /// The mode of a configuration (θ, φ) (rad); `None` if some leg is exactly singular.
    pub fn of(theta: &[f64; 3], phi: &[f64; 3]) -> Option<WorkingMode> {
        let m0 = LegMode::of(theta[0], phi[0])?;
        let m1 = LegMode::of(theta[1], phi[1])?;
        let m2 = LegMode::of(theta[2], phi[2])?;
        Some(WorkingMode([m0, m1, m2]))
    }

    /// The mode of three signed elbow sines sin(φ_i − θ_i); `None` if one is exactly 0.
    pub fn of_elbow_sines(sines: [f64; 3]) -> Option<WorkingMode> {
        let m0 = LegMode::of_elbow_sine(sines[0])?;
        let m1 = LegMode::of_elbow_sine(sines[1])?;
        let m2 = LegMode::of_elbow_sine(sines[2])?;
        Some(WorkingMode([m0, m1, m2]))
    }
}

impl fmt::Display for WorkingMode {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for m in self.0 {
            write!(f, "{}", m.letter())?;
        }
        Ok(())
    }
}

impl FromStr for WorkingMode {
    type Err = KinematicsError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let bad = |why: &str| KinematicsError::BadMode {
            mode: s.to_string(),
            why: why.to_string(),
        };
        let chars: Vec<char> = s.chars().collect();
        if chars.len() != 3 {
            return Err(bad(
                "expected three letters, each 'o' (elbow-out) or 'i' (elbow-in), e.g. ooo",
            ));
        }
        let mut legs = [LegMode::Out; 3];
        for (leg, c) in legs.iter_mut().zip(chars) {
            *leg = match c {
                'o' | 'O' => LegMode::Out,
                'i' | 'I' => LegMode::In,
                _ => return Err(bad("each letter must be 'o' (elbow-out) or 'i' (elbow-in)")),
            };
        }
        Ok(WorkingMode(legs))
    }
}

/// A task-space state: x = (O7z, ψx, ψy) (m, rad, rad), its first and second time
/// derivatives (m/s, rad/s; m/s², rad/s²), and the working mode that selects the legs' branch.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TaskState {
    /// x = (O7z, ψx, ψy) (m, rad, rad).
    pub x: Vector3<f64>,
    /// ẋ (m/s, rad/s, rad/s).
    pub x_dot: Vector3<f64>,
    /// ẍ (m/s², rad/s², rad/s²).
    pub x_ddot: Vector3<f64>,
    /// Working mode of the legs.
    pub mode: WorkingMode,
}

/// Largest task speed |Ȯ7z| of a state (m/s).
pub const MAX_TASK_SPEED: f64 = 100.0;
/// Largest task angular rate |ψ̇x|, |ψ̇y| of a state (rad/s).
pub const MAX_TASK_ANGULAR_RATE: f64 = 1e3;
/// Largest task acceleration |Ö7z| of a state (m/s²).
pub const MAX_TASK_ACCEL: f64 = 1e5;
/// Largest task angular acceleration |ψ̈x|, |ψ̈y| of a state (rad/s²).
pub const MAX_TASK_ANGULAR_ACCEL: f64 = 1e6;

/// A part of a [`TaskState`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TaskPart {
    /// The coordinates x.
    Position,
    /// The rates ẋ.
    Rate,
    /// The accelerations ẍ.
    Acceleration,
}

impl TaskState {
    /// Ok if every component of ẍ is finite; else [`KinematicsError::NotFinite`] naming it.
    /// (x and ẋ are checked by the kinematics; ẍ only enters the loads.)
    pub fn check_accelerations_finite(&self) -> Result<(), KinematicsError> {
        for (name, value) in [
            ("z_ddot", self.x_ddot[0]),
            ("psi_x_ddot", self.x_ddot[1]),
            ("psi_y_ddot", self.x_ddot[2]),
        ] {
            if !value.is_finite() {
                return Err(KinematicsError::NotFinite { name, value });
            }
        }
        Ok(())
    }

    /// Ok if every coordinate is finite and every rate and acceleration is within its
    /// physically meaningful range (the `MAX_TASK_` constants); beyond them the dynamics
    /// overflows.
    pub fn check_ranges(&self) -> Result<(), KinematicsError> {
        self.check_parts().map_err(|(_, e)| e)
    }

    /// As [`TaskState::check_ranges`], with the part of the state (x, ẋ or ẍ) that fails.
    pub fn check_parts(&self) -> Result<(), (TaskPart, KinematicsError)> {
        let names = [
            ("z", "psi_x", "psi_y"),
            ("z_dot", "psi_x_dot", "psi_y_dot"),
            ("z_ddot", "psi_x_ddot", "psi_y_ddot"),
        ];
        let limits = [
            (f64::MAX, f64::MAX, ""),
            (MAX_TASK_SPEED, MAX_TASK_ANGULAR_RATE, "m/s, rad/s"),
            (MAX_TASK_ACCEL, MAX_TASK_ANGULAR_ACCEL, "m/s^2, rad/s^2"),
        ];
        let parts = [TaskPart::Position, TaskPart::Rate, TaskPart::Acceleration];
        for (k, v) in [self.x, self.x_dot, self.x_ddot].iter().enumerate() {
            let (lin, ang, unit) = limits[k];
            for (j, name) in [names[k].0, names[k].1, names[k].2].into_iter().enumerate() {
                let value = v[j];
                if !value.is_finite() {
                    return Err((parts[k], KinematicsError::NotFinite { name, value }));
                }
                let max = if j == 0 { lin } else { ang };
                if value.abs() > max {
                    let e = KinematicsError::OutOfRange {
                        name,
                        value,
                        max,
                        unit,
                    };
                    return Err((parts[k], e));
                }
            }
        }
        Ok(())
    }

    /// A state at rest (ẋ = ẍ = 0).
    pub fn at_rest(x: Vector3<f64>, mode: WorkingMode) -> TaskState {
        TaskState {
            x,
            x_dot: Vector3::zeros(),
            x_ddot: Vector3::zeros(),
            mode,
        }
    }
}

/// A joint configuration: the active angles θ, the upper-link angles φ, the working mode they
/// belong to and, per leg, whether it is at a serial singularity. Built by inverse kinematics
/// (which knows the requested mode), by forward kinematics, or from given angles with
/// [`JointConfiguration::from_angles`]; never field by field outside the crate.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub struct JointConfiguration {
    /// Its working mode. At a leg that is exactly singular both letters describe the same
    /// angles; [`JointConfiguration::from_angles`] labels such a leg 'o'.
    pub mode: WorkingMode,
    /// Active joint angles θ_i (rad), in (−π, π].
    pub theta: [f64; 3],
    /// Upper link angles φ_i (rad), in (−π, π].
    pub phi: [f64; 3],
    /// Per leg, whether it is at a serial singularity (|sin(φ_i − θ_i)| below
    /// [`LEG_SINGULAR_TOL`]).
    pub leg_singular: [bool; 3],
}

impl JointConfiguration {
    /// The configuration of the angles θ, φ (rad): each leg's mode by the elbow sign test
    /// ([`LegMode::of`]; 'o' for an exactly singular leg), each leg singular when
    /// |sin(φ_i − θ_i)| < [`LEG_SINGULAR_TOL`] (see [`leg_is_singular`]).
    pub fn from_angles(theta: [f64; 3], phi: [f64; 3]) -> JointConfiguration {
        JointConfiguration {
            mode: WorkingMode(std::array::from_fn(|i| {
                LegMode::of(theta[i], phi[i]).unwrap_or(LegMode::Out)
            })),
            theta,
            phi,
            leg_singular: std::array::from_fn(|i| leg_is_singular(theta[i], phi[i])),
        }
    }

    /// A configuration whose mode and singular flags a solver has established.
    pub(crate) fn solved(
        mode: WorkingMode,
        theta: [f64; 3],
        phi: [f64; 3],
        leg_singular: [bool; 3],
    ) -> JointConfiguration {
        JointConfiguration {
            mode,
            theta,
            phi,
            leg_singular,
        }
    }

    /// Whether some leg is at a serial singularity.
    pub fn any_leg_singular(&self) -> bool {
        self.leg_singular.iter().any(|&s| s)
    }
}

/// The serial-singularity test of one leg with angles θ, φ (rad): |sin(φ − θ)| <
/// [`LEG_SINGULAR_TOL`] (stretched or folded).
#[inline]
pub fn leg_is_singular(theta: f64, phi: f64) -> bool {
    (phi - theta).sin().abs() < LEG_SINGULAR_TOL
}

/// A full configuration of the mechanism: the joint configuration (θ, φ) and the platform
/// pose. Consistent when every leg-side sphere centre (from θ, φ) meets the platform-side one
/// (from the pose): [`Configuration::closure_error`] = 0.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Configuration {
    /// The joint angles θ, φ (rad) with their mode.
    pub joints: JointConfiguration,
    /// The full platform pose.
    pub pose: Pose,
}

impl Configuration {
    /// The configuration of joints `joints` and platform pose `pose`.
    pub fn new(joints: JointConfiguration, pose: Pose) -> Configuration {
        Configuration { joints, pose }
    }

    /// The base joint B_i, elbow E_i and leg-side sphere centre S_i of every leg (m, base
    /// frame): E_i = B_i + l1 (cos θ_i radial_i − sin θ_i ẑ), S_i = E_i + l2 (cos φ_i
    /// radial_i − sin φ_i ẑ).
    pub fn leg_points(&self, model: &crate::model::Model) -> [[Vector3<f64>; 3]; 3] {
        std::array::from_fn(|i| {
            let b = model.base_joint(i);
            let radial = model.radial(i);
            let (st, ct) = self.joints.theta[i].sin_cos();
            let (sp, cp) = self.joints.phi[i].sin_cos();
            let e = b + (radial * ct - Vector3::z() * st) * model.l1();
            let s = e + (radial * cp - Vector3::z() * sp) * model.l2();
            [b, e, s]
        })
    }

    /// The largest distance between a leg-side sphere centre (from θ, φ) and the
    /// platform-side one (from the pose) (m): zero for a consistent configuration.
    pub fn closure_error(&self, model: &crate::model::Model) -> f64 {
        let legs = self.leg_points(model);
        let s = self.pose.sphere_centres();
        (0..3)
            .map(|i| (legs[i][2] - s[i]).norm())
            .fold(0.0, f64::max)
    }
}

/// The rates (or the accelerations) of every coordinate of the mechanism that a [`Pose`] and
/// a [`JointConfiguration`] describe: per leg θ̇_i and φ̇_i (rad/s), the platform centre Ȯ7
/// (m/s, base frame) and the Euler-angle rates ψ̇ = (ψ̇x, ψ̇y, ψ̇z) (rad/s) of SPEC §3.3.
/// As accelerations the units are rad/s² and m/s².
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct CoordinateRates {
    /// θ̇_i (rad/s) or θ̈_i (rad/s²).
    pub theta: [f64; 3],
    /// φ̇_i (rad/s) or φ̈_i (rad/s²).
    pub phi: [f64; 3],
    /// Ȯ7 (m/s) or Ö7 (m/s²), base frame.
    pub o7: Vector3<f64>,
    /// (ψ̇x, ψ̇y, ψ̇z) (rad/s) or (ψ̈x, ψ̈y, ψ̈z) (rad/s²).
    pub psi: Vector3<f64>,
}

/// A configuration of the whole mechanism with the rates and accelerations of all its
/// coordinates: what a [`TaskState`] determines once the kinematics is solved (the pose
/// constraints, the inverse kinematics of its mode, and the dependent rates and
/// accelerations).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MechanismState {
    /// The platform pose.
    pub pose: Pose,
    /// The joint angles θ, φ and the working mode.
    pub joints: JointConfiguration,
    /// Rates of every coordinate.
    pub rate: CoordinateRates,
    /// Accelerations of every coordinate.
    pub acceleration: CoordinateRates,
}
