//! Joint limits of the model file (`[limits]` section) and the machine's home pose (top-level
//! `home` key).
//!
//! ```toml
//! home = [0.9, 0.0, 0.0]        # z (m), psi_x, psi_y (rad)
//! [limits]
//! theta = [-1.4, 0.6]           # actuated joint range θ_i (rad)
//! elbow = [-2.9, -0.3]          # passive elbow range φ_i − θ_i (rad)
//! sphere_cone = 0.6             # half-angle of the spherical joints' cone (rad)
//! sphere_axis = "home"          # socket axis: "home" or [radial, tangential, normal]
//! ```
//!
//! Every key is optional. Angles compared with `theta` and `elbow` are wrapped to (−π, π].
//! The spherical joint angle of leg i is the angle between its upper link, from S_i towards
//! E_i, and the socket axis fixed in the platform. The socket axis is given in the platform
//! corner frame of leg i, (R·(cos α_i, sin α_i, 0), R·(−sin α_i, cos α_i, 0), w): radial,
//! tangential and normal; any non-zero length (it is normalised). `"home"` takes the link
//! direction at the home pose, which depends on the working mode (see
//! [`crate::workspace`]).
//!
//! Values are checked while the file is parsed, so that an error names the file, the line
//! and the key.

use serde::{Deserialize, Deserializer, Serialize, Serializer};

/// The socket axis of the spherical joints.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum SphereAxis {
    /// The direction of the upper link (from S_i towards E_i) at the home pose.
    Home,
    /// A unit vector in the platform corner frame of each leg: (radial, tangential, normal).
    Corner([f64; 3]),
}

/// Joint limits; `None` for an absent key (no limit).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Limits {
    /// Range [lo, hi] of the actuated joint angles θ_i (rad), lo ≤ hi.
    #[serde(
        default,
        skip_serializing_if = "Option::is_none",
        deserialize_with = "theta_range"
    )]
    pub theta: Option<[f64; 2]>,
    /// Range [lo, hi] of the elbow angles φ_i − θ_i wrapped to (−π, π] (rad), lo ≤ hi.
    #[serde(
        default,
        skip_serializing_if = "Option::is_none",
        deserialize_with = "elbow_range"
    )]
    pub elbow: Option<[f64; 2]>,
    /// Half-angle of the spherical joints' cone (rad), in (0, π].
    #[serde(
        default,
        skip_serializing_if = "Option::is_none",
        deserialize_with = "cone_angle"
    )]
    pub sphere_cone: Option<f64>,
    /// The socket axis; meaningful with `sphere_cone` (default "home").
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sphere_axis: Option<SphereAxis>,
}

impl Limits {
    /// Whether no limit is set.
    pub fn is_empty(&self) -> bool {
        self.theta.is_none() && self.elbow.is_none() && self.sphere_cone.is_none()
    }

    /// The socket axis in use: the given one, or [`SphereAxis::Home`].
    pub fn axis(&self) -> SphereAxis {
        self.sphere_axis.unwrap_or(SphereAxis::Home)
    }

    /// Checks every value; the error names the key (`limits.theta`, ...) and why.
    pub fn validate(&self) -> Result<(), (String, f64, String)> {
        if let Some(r) = self.theta {
            check_range("theta", r).map_err(|(v, w)| ("limits.theta".to_string(), v, w))?;
        }
        if let Some(r) = self.elbow {
            check_range("elbow", r).map_err(|(v, w)| ("limits.elbow".to_string(), v, w))?;
        }
        if let Some(c) = self.sphere_cone {
            check_cone(c).map_err(|(v, w)| ("limits.sphere_cone".to_string(), v, w))?;
        }
        if let Some(SphereAxis::Corner(a)) = self.sphere_axis {
            check_axis(a).map_err(|(v, w)| ("limits.sphere_axis".to_string(), v, w))?;
        }
        Ok(())
    }

    /// The section as commented-or-not TOML lines for `rrs3 model`: every key, commented out
    /// (with an example value) where absent.
    pub fn to_toml_lines(&self) -> String {
        let mut s = String::from("[limits]\n");
        let range = |r: [f64; 2]| format!("[{:?}, {:?}]", r[0], r[1]);
        match self.theta {
            Some(r) => s += &format!("theta = {}\n", range(r)),
            None => {
                s += "# theta = [-1.4, 0.6]        # actuated joint range (rad); absent: no limit\n"
            }
        }
        match self.elbow {
            Some(r) => s += &format!("elbow = {}\n", range(r)),
            None => s +=
                "# elbow = [-2.9, -0.3]       # elbow range phi - theta (rad); absent: no limit\n",
        }
        match self.sphere_cone {
            Some(c) => s += &format!("sphere_cone = {c:?}\n"),
            None => s += "# sphere_cone = 0.6          # spherical joint cone half-angle (rad); absent: no limit\n",
        }
        match self.sphere_axis {
            Some(SphereAxis::Home) => s += "sphere_axis = \"home\"\n",
            Some(SphereAxis::Corner(a)) => {
                s += &format!("sphere_axis = [{:?}, {:?}, {:?}]\n", a[0], a[1], a[2])
            }
            None => s += "# sphere_axis = \"home\"       # socket axis: \"home\" or [radial, tangential, normal]\n",
        }
        s
    }
}

/// lo ≤ hi, both finite.
fn check_range(name: &str, [lo, hi]: [f64; 2]) -> Result<(), (f64, String)> {
    if !lo.is_finite() {
        return Err((lo, format!("{name}: lower end {lo} is not a finite number")));
    }
    if !hi.is_finite() {
        return Err((hi, format!("{name}: upper end {hi} is not a finite number")));
    }
    if lo > hi {
        return Err((
            lo,
            format!("{name}: contradictory range, lower end {lo} > upper end {hi} (rad)"),
        ));
    }
    Ok(())
}

fn check_cone(c: f64) -> Result<(), (f64, String)> {
    if c.is_finite() && c > 0.0 && c <= std::f64::consts::PI {
        Ok(())
    } else {
        Err((
            c,
            format!("sphere_cone = {c} must be a finite half-angle in (0, pi] (rad)"),
        ))
    }
}

fn check_axis(a: [f64; 3]) -> Result<(), (f64, String)> {
    if let Some(&v) = a.iter().find(|v| !v.is_finite()) {
        return Err((
            v,
            format!("sphere_axis component {v} is not a finite number"),
        ));
    }
    let n = (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt();
    if n.is_finite() && n > 1e-12 {
        Ok(())
    } else {
        Err((
            n,
            format!("sphere_axis has length {n}: it must be a non-zero direction"),
        ))
    }
}

/// Reads the value of the key `key` as an array of exactly `N` numbers (integers are taken as
/// numbers): a longer or shorter array, or an element that is not a number, is an error
/// naming the key (and the element), never truncated. Every fixed-length array of the model
/// and trajectory files is read with it.
pub(crate) fn exact_numbers<'de, D: Deserializer<'de>, const N: usize>(
    d: D,
    key: &'static str,
) -> Result<[f64; N], D::Error> {
    d.deserialize_seq(ExactNumbers::<N> { key })
}

/// The visitor of [`exact_numbers`].
struct ExactNumbers<const N: usize> {
    key: &'static str,
}

/// One element of an array read by [`exact_numbers`]: a number, or what else it is.
enum Element {
    Number(f64),
    Other(String),
}

impl<'de> Deserialize<'de> for Element {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> serde::de::Visitor<'de> for V {
            type Value = Element;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("a number")
            }
            fn visit_f64<E>(self, v: f64) -> Result<Element, E> {
                Ok(Element::Number(v))
            }
            fn visit_i64<E>(self, v: i64) -> Result<Element, E> {
                Ok(Element::Number(v as f64))
            }
            fn visit_u64<E>(self, v: u64) -> Result<Element, E> {
                Ok(Element::Number(v as f64))
            }
            fn visit_bool<E>(self, v: bool) -> Result<Element, E> {
                Ok(Element::Other(format!("{v}")))
            }
            fn visit_str<E>(self, v: &str) -> Result<Element, E> {
                Ok(Element::Other(format!("{v:?}")))
            }
            fn visit_seq<A: serde::de::SeqAccess<'de>>(
                self,
                mut a: A,
            ) -> Result<Element, A::Error> {
                while a.next_element::<serde::de::IgnoredAny>()?.is_some() {}
                Ok(Element::Other("an array".into()))
            }
            fn visit_map<A: serde::de::MapAccess<'de>>(
                self,
                mut a: A,
            ) -> Result<Element, A::Error> {
                while a
                    .next_entry::<serde::de::IgnoredAny, serde::de::IgnoredAny>()?
                    .is_some()
                {}
                Ok(Element::Other("a table".into()))
            }
        }
        d.deserialize_any(V)
    }
}

impl<'de, const N: usize> serde::de::Visitor<'de> for ExactNumbers<N> {
    type Value = [f64; N];

    fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
        write!(f, "{} to be an array of exactly {N} numbers", self.key)
    }

    fn visit_seq<A: serde::de::SeqAccess<'de>>(self, mut seq: A) -> Result<[f64; N], A::Error> {
        let mut out = [0.0; N];
        let mut n = 0;
        while let Some(e) = seq.next_element::<Element>()? {
            match e {
                Element::Number(v) if n < N => out[n] = v,
                Element::Number(_) => {}
                Element::Other(what) => {
                    return Err(serde::de::Error::custom(format!(
                    "{}[{n}] = {what} is not a number (expected an array of exactly {N} numbers)",
                    self.key
                )))
                }
            }
            n += 1;
        }
        if n != N {
            return Err(serde::de::Error::custom(format!(
                "{}: expected an array of exactly {N} numbers, found {n} element{}",
                self.key,
                if n == 1 { "" } else { "s" }
            )));
        }
        Ok(out)
    }
}

fn theta_range<'de, D: Deserializer<'de>>(d: D) -> Result<Option<[f64; 2]>, D::Error> {
    let r = exact_numbers::<D, 2>(d, "limits.theta")?;
    check_range("limits.theta", r).map_err(|(_, w)| serde::de::Error::custom(w))?;
    Ok(Some(r))
}

fn elbow_range<'de, D: Deserializer<'de>>(d: D) -> Result<Option<[f64; 2]>, D::Error> {
    let r = exact_numbers::<D, 2>(d, "limits.elbow")?;
    check_range("limits.elbow", r).map_err(|(_, w)| serde::de::Error::custom(w))?;
    Ok(Some(r))
}

fn cone_angle<'de, D: Deserializer<'de>>(d: D) -> Result<Option<f64>, D::Error> {
    let c = f64::deserialize(d)?;
    check_cone(c).map_err(|(_, w)| serde::de::Error::custom(format!("limits.{w}")))?;
    Ok(Some(c))
}

impl<'de> Deserialize<'de> for SphereAxis {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        #[derive(Deserialize)]
        #[serde(untagged)]
        enum Raw {
            Name(String),
            Vector([f64; 3]),
        }
        let bad = || {
            serde::de::Error::custom(
                "limits.sphere_axis: expected \"home\" or [radial, tangential, normal]",
            )
        };
        match Raw::deserialize(d).map_err(|_: D::Error| bad())? {
            Raw::Name(s) if s == "home" => Ok(SphereAxis::Home),
            Raw::Name(_) => Err(bad()),
            Raw::Vector(a) => {
                check_axis(a).map_err(|(_, w)| serde::de::Error::custom(format!("limits.{w}")))?;
                let n = (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt();
                Ok(SphereAxis::Corner(a.map(|v| v / n)))
            }
        }
    }
}

impl Serialize for SphereAxis {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        match self {
            SphereAxis::Home => s.serialize_str("home"),
            SphereAxis::Corner(a) => a.serialize(s),
        }
    }
}

/// Checks a home pose [z, ψx, ψy] (m, rad, rad): finite, with |ψx|, |ψy| < π/2.
pub fn check_home(home: [f64; 3]) -> Result<(), (f64, String)> {
    if let Some(&v) = home.iter().find(|v| !v.is_finite()) {
        return Err((
            v,
            "home: every component must be a finite number".to_string(),
        ));
    }
    for &a in &home[1..] {
        if a.abs() >= std::f64::consts::FRAC_PI_2 {
            return Err((
                a,
                "home: psi_x and psi_y must lie in (-pi/2, pi/2) (rad)".to_string(),
            ));
        }
    }
    Ok(())
}

/// Deserializes the top-level `home` key with [`check_home`].
pub(crate) fn home_pose<'de, D: Deserializer<'de>>(d: D) -> Result<Option<[f64; 3]>, D::Error> {
    let h = exact_numbers::<D, 3>(d, "home")?;
    check_home(h).map_err(|(_, w)| serde::de::Error::custom(w))?;
    Ok(Some(h))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ranges_and_axes_are_checked() {
        assert!(check_range("theta", [-1.0, 1.0]).is_ok());
        assert!(check_range("theta", [1.0, -1.0]).is_err());
        assert!(check_range("theta", [f64::NAN, 1.0]).is_err());
        assert!(check_axis([0.0, 0.0, 0.0]).is_err());
        assert!(check_axis([0.0, f64::INFINITY, 0.0]).is_err());
        assert!(check_axis([0.0, 0.0, 2.0]).is_ok());
        assert!(check_cone(0.0).is_err() && check_cone(4.0).is_err() && check_cone(0.5).is_ok());
    }

    /// A table with one array `a`, read with [`exact_numbers`].
    #[derive(Debug, Deserialize)]
    struct Two {
        #[serde(deserialize_with = "two")]
        #[allow(dead_code)]
        a: [f64; 2],
    }

    fn two<'de, D: Deserializer<'de>>(d: D) -> Result<[f64; 2], D::Error> {
        exact_numbers(d, "a")
    }

    #[test]
    fn fixed_length_arrays_are_exact_and_numeric() {
        assert_eq!(
            toml::from_str::<Two>("a = [1, -2.5]").unwrap().a,
            [1.0, -2.5]
        );
        for (text, message) in [
            (
                "a = [1.0, 2.0, 3.0]",
                "a: expected an array of exactly 2 numbers, found 3 elements",
            ),
            (
                "a = [1.0]",
                "a: expected an array of exactly 2 numbers, found 1 element",
            ),
            (
                "a = []",
                "a: expected an array of exactly 2 numbers, found 0 elements",
            ),
            ("a = [1.0, 2.0, \"x\"]", "a[2] = \"x\" is not a number"),
            ("a = [1.0, [1, 2]]", "a[1] = an array is not a number"),
            ("a = [true, 2.0]", "a[0] = true is not a number"),
            ("a = [1.0, { b = 1 }]", "a[1] = a table is not a number"),
            (
                "a = \"x\"",
                "expected a to be an array of exactly 2 numbers",
            ),
        ] {
            let e = toml::from_str::<Two>(text).unwrap_err();
            assert!(e.message().contains(message), "{text}: {}", e.message());
            assert!(e.span().is_some(), "{text}");
        }
        // The limits section reads its ranges so.
        let e = toml::from_str::<Limits>("theta = [-1.4, 0.6, 0.7]").unwrap_err();
        assert!(e
            .message()
            .starts_with("limits.theta: expected an array of exactly 2"));
        let e = toml::from_str::<Limits>("elbow = [-2.9, -0.3, \"zz\"]").unwrap_err();
        assert!(e
            .message()
            .starts_with("limits.elbow[2] = \"zz\" is not a number"));
    }
}
