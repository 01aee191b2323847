//! The drives of the three active joints (model section `[actuator]`, the same for every leg).
//!
//! A geared motor adds to the rigid-body torque τ_rigid,i of actuator i the joint-side drive
//! torque
//!
//! ```text
//!   τ_i = τ_rigid,i + N² J_m θ̈_i + b θ̇_i + f_c sign(θ̇_i)        (sign(0) = 0)
//! ```
//!
//! with N the gear ratio (motor turns per joint turn), J_m the rotor inertia on the motor side,
//! b the viscous and f_c the Coulomb friction on the joint side. On the motor side the speed is
//! N θ̇ and the torque τ / N (an ideal gear). Rated torque, peak torque and maximum speed are
//! only used for sizing.
//!
//! # Coulomb friction in integration
//!
//! Inverse dynamics uses sign(θ̇) exactly. Forward dynamics (simulation) cannot: the jump at
//! θ̇ = 0 makes the equations of motion discontinuous, and a fixed-step integrator chatters
//! there. The plants therefore integrate the regularised friction
//!
//! ```text
//!   f_c sat(θ̇ / ε),   sat(s) = max(−1, min(1, s)),   ε = COULOMB_SMOOTHING_SPEED = 0.01 rad/s
//! ```
//!
//! which equals f_c sign(θ̇) wherever |θ̇| ≥ ε and differs from it by at most f_c (1 − |θ̇|/ε)
//! inside the band: a joint near rest sees a steep viscous law (slope f_c/ε) instead of
//! stiction. Its effect on a run is bounded in `tests/drives.rs`.

use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

/// ε (rad/s, joint side): the half-width of the band in which the plants replace
/// f_c sign(θ̇) by the linear f_c θ̇/ε (module documentation).
pub const COULOMB_SMOOTHING_SPEED: f64 = 0.01;

/// Smallest gear ratio N (motor turns per joint turn): below it τ/N leaves the range of the
/// other torques.
pub const MIN_GEAR_RATIO: f64 = 1e-3;
/// Largest gear ratio N (motor turns per joint turn).
pub const MAX_GEAR_RATIO: f64 = 1e5;
/// Largest rotor inertia J_m (kg·m², motor side).
pub const MAX_ROTOR_INERTIA: f64 = 1e6;
/// Largest viscous friction b (N·m·s/rad, joint side).
pub const MAX_VISCOUS: f64 = 1e7;
/// Largest drive torque (N·m, joint side): Coulomb friction, rated and peak torque.
pub const MAX_DRIVE_TORQUE: f64 = 1e7;
/// Largest joint speed limit (rad/s).
pub const MAX_DRIVE_SPEED: f64 = 1e4;

/// The drive of each active joint (SI units; joint side unless said otherwise).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Actuator {
    /// N: motor turns per joint turn, in [[`MIN_GEAR_RATIO`], [`MAX_GEAR_RATIO`]].
    #[serde(default = "one")]
    pub gear_ratio: f64,
    /// J_m: rotor inertia on the motor side (kg·m², in [0, [`MAX_ROTOR_INERTIA`]]); N² J_m at
    /// the joint.
    #[serde(default)]
    pub rotor_inertia: f64,
    /// b: viscous friction on the joint side (N·m·s/rad, in [0, [`MAX_VISCOUS`]]).
    #[serde(default)]
    pub viscous: f64,
    /// f_c: Coulomb friction on the joint side (N·m, in [0, [`MAX_DRIVE_TORQUE`]]),
    /// f_c sign(θ̇), 0 at rest.
    #[serde(default)]
    pub coulomb: f64,
    /// Continuous (rated) torque on the joint side (N·m); sizing only.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rated_torque: Option<f64>,
    /// Peak torque on the joint side (N·m); sizing only, and the default torque limit of
    /// simulation.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub peak_torque: Option<f64>,
    /// Maximum joint speed (rad/s); sizing only.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_speed: Option<f64>,
}

fn one() -> f64 {
    1.0
}

impl Default for Actuator {
    /// A direct drive without friction or rotor inertia (N = 1, everything else 0, no limits).
    fn default() -> Self {
        Actuator {
            gear_ratio: 1.0,
            rotor_inertia: 0.0,
            viscous: 0.0,
            coulomb: 0.0,
            rated_torque: None,
            peak_torque: None,
            max_speed: None,
        }
    }
}

impl Actuator {
    /// N² J_m: the rotor inertia reflected to the joint (kg·m²).
    #[inline]
    pub fn reflected_inertia(&self) -> f64 {
        self.gear_ratio * self.gear_ratio * self.rotor_inertia
    }

    /// The joint-side drive torque added to the rigid-body torque (N·m) at joint rate θ̇
    /// (rad/s) and acceleration θ̈ (rad/s²): N² J_m θ̈ + b θ̇ + f_c sign(θ̇), sign(0) = 0.
    #[inline]
    pub fn drive_torque(&self, theta_dot: f64, theta_ddot: f64) -> f64 {
        self.reflected_inertia() * theta_ddot
            + self.viscous * theta_dot
            + self.coulomb * sign(theta_dot)
    }

    /// The joint-side friction torque (N·m) at joint rate θ̇ (rad/s): b θ̇ + f_c sign(θ̇).
    #[inline]
    pub fn friction_torque(&self, theta_dot: f64) -> f64 {
        self.viscous * theta_dot + self.coulomb * sign(theta_dot)
    }

    /// The friction torque (N·m) the plants integrate: b θ̇ + f_c sat(θ̇/ε) with
    /// ε = [`COULOMB_SMOOTHING_SPEED`] (module documentation).
    #[inline]
    pub fn smooth_friction_torque(&self, theta_dot: f64) -> f64 {
        self.viscous * theta_dot
            + self.coulomb * (theta_dot / COULOMB_SMOOTHING_SPEED).clamp(-1.0, 1.0)
    }

    /// What the regularisation changes in the friction at joint rate θ̇ (rad/s):
    /// f_c (sat(θ̇/ε) − sign(θ̇)) (N·m), zero for |θ̇| ≥ ε and at most f_c in magnitude.
    #[inline]
    pub fn smoothing_difference(&self, theta_dot: f64) -> f64 {
        self.smooth_friction_torque(theta_dot) - self.friction_torque(theta_dot)
    }

    /// The drive torques of the three joints (N·m): N² J_m θ̈ + b θ̇ + f_c sign(θ̇), per joint.
    #[inline]
    pub fn drive_torques(
        &self,
        theta_dot: &Vector3<f64>,
        theta_ddot: &Vector3<f64>,
    ) -> Vector3<f64> {
        Vector3::from_fn(|i, _| self.drive_torque(theta_dot[i], theta_ddot[i]))
    }

    /// The motor-side torque (N·m) of a joint-side torque τ: τ / N.
    #[inline]
    pub fn motor_torque(&self, joint_torque: f64) -> f64 {
        joint_torque / self.gear_ratio
    }

    /// The motor-side speed (rad/s) of a joint rate θ̇: N θ̇.
    #[inline]
    pub fn motor_speed(&self, theta_dot: f64) -> f64 {
        self.gear_ratio * theta_dot
    }

    /// Checks the values against their ranges (the `MAX_` constants); on failure the key
    /// (within `[actuator]`), its value and the rule.
    pub fn check(&self) -> Result<(), (&'static str, f64, String)> {
        // (key, value, lower bound, whether it is allowed, upper bound, unit)
        let required = [
            (
                "gear_ratio",
                self.gear_ratio,
                MIN_GEAR_RATIO,
                true,
                MAX_GEAR_RATIO,
                "",
            ),
            (
                "rotor_inertia",
                self.rotor_inertia,
                0.0,
                true,
                MAX_ROTOR_INERTIA,
                " kg m^2",
            ),
            (
                "viscous",
                self.viscous,
                0.0,
                true,
                MAX_VISCOUS,
                " N m s/rad",
            ),
            ("coulomb", self.coulomb, 0.0, true, MAX_DRIVE_TORQUE, " N m"),
        ];
        let optional = [
            ("rated_torque", self.rated_torque, MAX_DRIVE_TORQUE, " N m"),
            ("peak_torque", self.peak_torque, MAX_DRIVE_TORQUE, " N m"),
            ("max_speed", self.max_speed, MAX_DRIVE_SPEED, " rad/s"),
        ];
        let given = optional
            .iter()
            .filter_map(|&(key, v, max, unit)| v.map(|v| (key, v, 0.0, false, max, unit)));
        for (key, v, lo, lo_allowed, max, unit) in required.into_iter().chain(given) {
            let above = if lo_allowed { v >= lo } else { v > lo };
            if !(v.is_finite() && above && v <= max) {
                let open = if lo_allowed { '[' } else { '(' };
                let lo = if lo == 0.0 {
                    "0".to_string()
                } else {
                    format!("{lo:e}")
                };
                return Err((
                    key,
                    v,
                    format!("must be a number in {open}{lo}, {max:e}]{unit}"),
                ));
            }
        }
        if let (Some(r), Some(p)) = (self.rated_torque, self.peak_torque) {
            if r > p {
                return Err(("rated_torque", r, "exceeds peak_torque".to_string()));
            }
        }
        Ok(())
    }
}

/// sign(v) with sign(0) = 0 (and 0 for NaN).
#[inline]
pub fn sign(v: f64) -> f64 {
    if v > 0.0 {
        1.0
    } else if v < 0.0 {
        -1.0
    } else {
        0.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn drive_torque_is_the_sum_of_its_terms() {
        let a = Actuator {
            gear_ratio: 100.0,
            rotor_inertia: 1.2e-4,
            viscous: 2.0,
            coulomb: 5.0,
            ..Actuator::default()
        };
        assert!((a.reflected_inertia() - 1.2).abs() < 1e-12);
        assert_eq!(a.drive_torque(0.0, 0.0), 0.0);
        assert!((a.drive_torque(0.5, 2.0) - (1.2 * 2.0 + 1.0 + 5.0)).abs() < 1e-12);
        assert!((a.drive_torque(-0.5, 0.0) - (-1.0 - 5.0)).abs() < 1e-12);
        assert_eq!(a.motor_speed(0.03), 3.0);
        assert_eq!(a.motor_torque(600.0), 6.0);
    }

    #[test]
    fn the_smoothed_coulomb_friction_is_exact_outside_its_band_and_bounded_inside() {
        let a = Actuator {
            viscous: 2.0,
            coulomb: 5.0,
            ..Actuator::default()
        };
        let eps = COULOMB_SMOOTHING_SPEED;
        for k in -400..=400 {
            let v = k as f64 * eps / 100.0;
            let d = a.friction_torque(v) - a.smooth_friction_torque(v);
            if v.abs() >= eps {
                assert_eq!(d, 0.0, "{v}");
            } else {
                assert!(d.abs() <= 5.0 * (1.0 - v.abs() / eps) + 1e-12, "{v}: {d}");
            }
        }
        assert_eq!(a.smooth_friction_torque(0.0), 0.0);
        assert!((a.smooth_friction_torque(0.5 * eps) - (2.0 * 0.5 * eps + 2.5)).abs() < 1e-12);
    }

    #[test]
    fn bad_values_are_named() {
        let a = Actuator {
            gear_ratio: 0.0,
            ..Actuator::default()
        };
        assert_eq!(a.check().unwrap_err().0, "gear_ratio");
        let a = Actuator {
            rated_torque: Some(2.0),
            peak_torque: Some(1.0),
            ..Actuator::default()
        };
        assert_eq!(a.check().unwrap_err().0, "rated_torque");
        // Each bound, inclusive or not, and NaN.
        let with = |f: &dyn Fn(&mut Actuator)| {
            let mut a = Actuator {
                peak_torque: Some(10.0),
                max_speed: Some(3.0),
                ..Actuator::default()
            };
            f(&mut a);
            a.check()
        };
        assert!(with(&|a| a.gear_ratio = MIN_GEAR_RATIO).is_ok());
        assert!(with(&|a| a.gear_ratio = MAX_GEAR_RATIO).is_ok());
        assert!(with(&|a| a.rotor_inertia = 0.0).is_ok());
        assert!(with(&|a| a.coulomb = MAX_DRIVE_TORQUE).is_ok());
        let e = with(&|a| a.gear_ratio = 0.5 * MIN_GEAR_RATIO).unwrap_err();
        assert_eq!(
            (e.0, e.2.as_str()),
            ("gear_ratio", "must be a number in [1e-3, 1e5]")
        );
        let e = with(&|a| a.viscous = -1.0).unwrap_err();
        assert_eq!(
            (e.0, e.2.as_str()),
            ("viscous", "must be a number in [0, 1e7] N m s/rad")
        );
        let e = with(&|a| a.rotor_inertia = f64::NAN).unwrap_err();
        assert_eq!(e.0, "rotor_inertia");
        let e = with(&|a| a.max_speed = Some(2.0 * MAX_DRIVE_SPEED)).unwrap_err();
        assert_eq!(
            (e.0, e.2.as_str()),
            ("max_speed", "must be a number in (0, 1e4] rad/s")
        );
        let e = with(&|a| a.peak_torque = Some(0.0)).unwrap_err();
        assert_eq!(e.0, "peak_torque");
        assert_eq!(with(&|a| a.coulomb = 1e308).unwrap_err().0, "coulomb");
    }
}
