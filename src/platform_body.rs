//! Bodies fixed to the platform frame O7-uvw (the platform itself and the payload): the file
//! form of SPEC §6 with its two alternative key forms, and the general inertial quantities
//! every dynamics method uses.
//!
//! A body gives its centre of mass either as `com_offset = d` (on the w axis, G = O7 + d·w) or
//! as `com = [u, v, w]` (anywhere, in uvw, m), and its inertia about the centre of mass either
//! as `inertia = [Iu, Iv, Iw]` (principal along u, v, w) or as
//! `inertia_full = [Ixx, Iyy, Izz, Ixy, Ixz, Iyz]` (the elements of the symmetric matrix
//! I = [[Ixx, Ixy, Ixz], [Ixy, Iyy, Iyz], [Ixz, Iyz, Izz]] in uvw, kg·m²; a product element is
//! Ixy = −∫ u v dm, the order of MuJoCo's `fullinertia`). Exactly one form of each quantity must
//! be given; [`crate::Model`] checks it when it is built.

use nalgebra::{Matrix3, SymmetricEigen, Vector3};
use serde::{Deserialize, Serialize};

/// A rigid body fixed to the platform frame O7-uvw, in the file form of SPEC §6.
///
/// Read it through [`PlatformBody::com_uvw`] and [`PlatformBody::inertia_uvw`], which hold
/// whichever form the file used.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlatformBody {
    /// Mass (kg).
    pub mass: f64,
    /// Distance of the centre of mass from O7 along w (m); may be negative or zero.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub com_offset: Option<f64>,
    /// General centre of mass [u, v, w] in the platform frame (m), instead of `com_offset`.
    #[serde(
        default,
        skip_serializing_if = "Option::is_none",
        deserialize_with = "exact_com"
    )]
    pub com: Option<[f64; 3]>,
    /// Principal moments of inertia about the centre of mass, along u, v, w (kg·m²).
    #[serde(
        default,
        skip_serializing_if = "Option::is_none",
        deserialize_with = "exact_inertia"
    )]
    pub inertia: Option<[f64; 3]>,
    /// General inertia about the centre of mass in uvw, [Ixx, Iyy, Izz, Ixy, Ixz, Iyz]
    /// (matrix elements, kg·m²), instead of `inertia`.
    #[serde(
        default,
        skip_serializing_if = "Option::is_none",
        deserialize_with = "exact_inertia_full"
    )]
    pub inertia_full: Option<[f64; 6]>,
}

/// A present `com` ([`crate::limits::exact_numbers`]: exactly three numbers).
fn exact_com<'de, D: serde::Deserializer<'de>>(d: D) -> Result<Option<[f64; 3]>, D::Error> {
    crate::limits::exact_numbers(d, "com").map(Some)
}

/// A present `inertia` (exactly three numbers).
fn exact_inertia<'de, D: serde::Deserializer<'de>>(d: D) -> Result<Option<[f64; 3]>, D::Error> {
    crate::limits::exact_numbers(d, "inertia").map(Some)
}

/// A present `inertia_full` (exactly six numbers).
fn exact_inertia_full<'de, D: serde::Deserializer<'de>>(
    d: D,
) -> Result<Option<[f64; 6]>, D::Error> {
    crate::limits::exact_numbers(d, "inertia_full").map(Some)
}

/// Why a platform body's keys or values cannot be used: the offending key (relative to the
/// body's table), its value and the rule.
#[derive(Debug, Clone, PartialEq)]
pub struct BodyProblem {
    /// The key within the body's table, e.g. `inertia_full` or `inertia[1]`.
    pub key: String,
    /// The offending value (none when the problem is a missing or doubled key).
    pub value: Option<f64>,
    /// The rule it breaks.
    pub why: String,
}

impl PlatformBody {
    /// A body with its centre of mass on w at `com_offset` (m) and principal inertia
    /// `inertia` (kg·m²) along u, v, w — the classic form of SPEC §2.1.
    pub fn on_axis(mass: f64, com_offset: f64, inertia: [f64; 3]) -> PlatformBody {
        PlatformBody {
            mass,
            com_offset: Some(com_offset),
            com: None,
            inertia: Some(inertia),
            inertia_full: None,
        }
    }

    /// A body with a general centre of mass `com` (m, uvw) and inertia about it
    /// `inertia_full` = [Ixx, Iyy, Izz, Ixy, Ixz, Iyz] (kg·m², uvw).
    pub fn general(mass: f64, com: [f64; 3], inertia_full: [f64; 6]) -> PlatformBody {
        PlatformBody {
            mass,
            com_offset: None,
            com: Some(com),
            inertia: None,
            inertia_full: Some(inertia_full),
        }
    }

    /// The centre of mass in the platform frame uvw (m), whichever form was given.
    #[inline]
    pub fn com_uvw(&self) -> Vector3<f64> {
        match (self.com, self.com_offset) {
            (Some(c), _) => Vector3::from(c),
            (None, Some(d)) => Vector3::new(0.0, 0.0, d),
            (None, None) => Vector3::zeros(),
        }
    }

    /// The inertia matrix about the centre of mass in uvw (kg·m²), whichever form was given.
    #[inline]
    pub fn inertia_uvw(&self) -> Matrix3<f64> {
        match (self.inertia_full, self.inertia) {
            (Some(i), _) => inertia_matrix(&i),
            (None, Some(d)) => Matrix3::from_diagonal(&Vector3::from(d)),
            (None, None) => Matrix3::zeros(),
        }
    }

    /// Whether the centre of mass lies on w and the inertia is diagonal in uvw (the form of
    /// SPEC §2.1, which some closed forms assume).
    pub fn is_on_axis(&self) -> bool {
        let c = self.com_uvw();
        let i = self.inertia_uvw();
        c.x == 0.0 && c.y == 0.0 && i[(0, 1)] == 0.0 && i[(0, 2)] == 0.0 && i[(1, 2)] == 0.0
    }

    /// Checks the key forms (exactly one of each pair) and the values: finite, positive mass,
    /// positive definite inertia whose principal moments satisfy the triangle inequalities.
    pub fn check(&self) -> Result<(), BodyProblem> {
        let problem = |key: &str, value: f64, why: &str| BodyProblem {
            key: key.to_string(),
            value: Some(value),
            why: why.to_string(),
        };
        let form = |key: &str, why: &str| BodyProblem {
            key: key.to_string(),
            value: None,
            why: why.to_string(),
        };
        if !(self.mass.is_finite() && self.mass > 0.0) {
            return Err(problem("mass", self.mass, "must be a finite number > 0"));
        }
        match (self.com_offset, self.com) {
            (Some(_), Some(_)) => {
                return Err(form(
                    "com",
                    "is given together with com_offset: give one form of the centre of mass",
                ))
            }
            (None, None) => {
                return Err(form(
                    "com_offset",
                    "is missing: give com_offset (on w) or com = [u, v, w]",
                ))
            }
            (Some(d), None) if !d.is_finite() => {
                return Err(problem("com_offset", d, "must be a finite number"))
            }
            (None, Some(c)) => {
                for (k, &v) in c.iter().enumerate() {
                    if !v.is_finite() {
                        return Err(problem(&format!("com[{k}]"), v, "must be a finite number"));
                    }
                }
            }
            _ => {}
        }
        match (self.inertia, self.inertia_full) {
            (Some(_), Some(_)) => Err(form("inertia_full",
                "is given together with inertia: give one form of the inertia",
            )),
            (None, None) => Err(form("inertia",
                "is missing: give inertia = [Iu, Iv, Iw] or inertia_full = [Ixx, Iyy, Izz, Ixy, Ixz, Iyz]",
            )),
            (Some(d), None) => {
                for (k, &i) in d.iter().enumerate() {
                    if !(i.is_finite() && i > 0.0) {
                        return Err(problem(
                            &format!("inertia[{k}]"),
                            i,
                            "must be a finite number > 0",
                        ));
                    }
                }
                let [a, b, c] = d;
                if a + b < c || b + c < a || c + a < b {
                    return Err(problem(
                        "inertia",
                        a.max(b).max(c),
                        "violates the triangle inequality of principal moments (no rigid body has it)",
                    ));
                }
                Ok(())
            }
            (None, Some(full)) => {
                for (k, &i) in full.iter().enumerate() {
                    if !i.is_finite() {
                        return Err(problem(
                            &format!("inertia_full[{k}]"),
                            i,
                            "must be a finite number",
                        ));
                    }
                }
                let m = principal_moments(&inertia_matrix(&full));
                let scale = m.iter().fold(0.0f64, |a, &b| a.max(b.abs()));
                if m[0] <= 1e-12 * scale || m[0] <= 0.0 {
                    return Err(problem(
                        "inertia_full",
                        m[0],
                        "is not positive definite (the value is its smallest principal moment)",
                    ));
                }
                if m[0] + m[1] < m[2] * (1.0 - 1e-12) {
                    return Err(problem(
                        "inertia_full",
                        m[2],
                        "violates the triangle inequality of principal moments (the value is the largest; no rigid body has it)",
                    ));
                }
                Ok(())
            }
        }
    }
}

/// The symmetric matrix of [Ixx, Iyy, Izz, Ixy, Ixz, Iyz] (matrix elements).
#[inline]
pub fn inertia_matrix(i: &[f64; 6]) -> Matrix3<f64> {
    Matrix3::new(i[0], i[3], i[4], i[3], i[1], i[5], i[4], i[5], i[2])
}

/// [Ixx, Iyy, Izz, Ixy, Ixz, Iyz] of a symmetric matrix (its upper triangle is read).
#[inline]
pub fn inertia_elements(m: &Matrix3<f64>) -> [f64; 6] {
    [
        m[(0, 0)],
        m[(1, 1)],
        m[(2, 2)],
        m[(0, 1)],
        m[(0, 2)],
        m[(1, 2)],
    ]
}

/// The principal moments of a symmetric inertia matrix, ascending (kg·m²).
pub fn principal_moments(m: &Matrix3<f64>) -> [f64; 3] {
    let e = SymmetricEigen::new(*m).eigenvalues;
    let mut v = [e[0], e[1], e[2]];
    v.sort_by(|a, b| a.total_cmp(b));
    v
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn both_forms_agree() {
        let a = PlatformBody::on_axis(3.0, 0.2, [0.3, 0.4, 0.5]);
        let b = PlatformBody::general(3.0, [0.0, 0.0, 0.2], [0.3, 0.4, 0.5, 0.0, 0.0, 0.0]);
        assert_eq!(a.com_uvw(), b.com_uvw());
        assert_eq!(a.inertia_uvw(), b.inertia_uvw());
        assert!(a.is_on_axis() && b.is_on_axis());
        assert!(a.check().is_ok() && b.check().is_ok());
    }

    #[test]
    fn a_rotated_principal_inertia_is_accepted_and_its_moments_recovered() {
        let r = nalgebra::Rotation3::from_euler_angles(0.3, -0.7, 1.1).into_inner();
        let d = Matrix3::from_diagonal(&Vector3::new(0.3, 0.4, 0.6));
        let full = inertia_elements(&(r * d * r.transpose()));
        let body = PlatformBody::general(2.0, [0.1, -0.2, 0.05], full);
        assert!(body.check().is_ok());
        let m = principal_moments(&body.inertia_uvw());
        for (a, b) in m.iter().zip([0.3, 0.4, 0.6]) {
            assert!((a - b).abs() < 1e-14, "{m:?}");
        }
        assert!(!body.is_on_axis());
    }

    #[test]
    fn bad_forms_and_values_name_the_key() {
        let mut both = PlatformBody::on_axis(1.0, 0.1, [1.0, 1.0, 1.0]);
        both.com = Some([0.0, 0.0, 0.1]);
        assert_eq!(both.check().unwrap_err().key, "com");
        let mut both = PlatformBody::on_axis(1.0, 0.1, [1.0, 1.0, 1.0]);
        both.inertia_full = Some([1.0, 1.0, 1.0, 0.0, 0.0, 0.0]);
        assert_eq!(both.check().unwrap_err().key, "inertia_full");
        // Indefinite: a product element larger than the moments.
        let bad = PlatformBody::general(1.0, [0.0; 3], [1.0, 1.0, 1.0, 2.0, 0.0, 0.0]);
        assert!(bad.check().unwrap_err().why.contains("positive definite"));
        // Positive definite but not a rigid body: moments (0.1, 0.1, 1).
        let thin = PlatformBody::general(1.0, [0.0; 3], [0.1, 0.1, 1.0, 0.0, 0.0, 0.0]);
        assert!(thin.check().unwrap_err().why.contains("triangle"));
        let nan = PlatformBody::general(1.0, [0.0, f64::NAN, 0.0], [1.0, 1.0, 1.0, 0.0, 0.0, 0.0]);
        assert_eq!(nan.check().unwrap_err().key, "com[1]");
    }
}
