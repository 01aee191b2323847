//! The manipulator model: geometry, inertial parameters and the load case (SPEC §2.1, §2.3, §6).
//!
//! A [`Model`] is validated once, when it is built, and is immutable afterwards: every
//! algorithm of the crate takes `&Model` and trusts its invariants (positive lengths, masses
//! and inertias; a geometry that can be assembled somewhere).
//!
//! The TOML file format is the one of SPEC §6; `payload` and `external_load` are optional.

use nalgebra::Vector3;
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;
use std::path::Path;

pub use crate::actuator::Actuator;
use crate::error::ModelError;
use crate::limits::Limits;
pub use crate::platform_body::PlatformBody;
use num_dual::DualNum;

mod text;

/// The model of SPEC §2.3 (the IZTECH manipulator and the paper's load case), as TOML.
pub const DEFAULT_MODEL_TOML: &str = include_str!("default_model.toml");

/// Leg angles α_i about the base z axis (rad): 0°, 120°, 240°.
pub const ALPHA: [f64; 3] = [0.0, 2.0 * PI / 3.0, 4.0 * PI / 3.0];

/// (cos α_i, sin α_i) of the three legs, exact to the last bit (hot loops use these instead of
/// evaluating sines).
pub const LEG_DIRECTIONS: [(f64, f64); 3] = [
    (1.0, 0.0),
    (-0.5, 0.866_025_403_784_438_6),
    (-0.5, -0.866_025_403_784_438_6),
];

/// Lengths of the mechanism (m).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Geometry {
    /// b: circumradius of the base triangle of active-joint centres B_i (m).
    pub base_radius: f64,
    /// p: circumradius of the platform triangle of sphere centres S_i (m).
    pub platform_radius: f64,
    /// l1: lower link, active axis to elbow axis (m).
    pub lower_link_length: f64,
    /// l2: upper link, elbow axis to sphere centre (m).
    pub upper_link_length: f64,
}

/// A leg link turning about an axis parallel to the joint axes.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Link {
    /// Mass (kg).
    pub mass: f64,
    /// Distance of the centre of mass from the link's proximal axis, along the link (m).
    pub com_distance: f64,
    /// Moment of inertia about the axis through the centre of mass parallel to the joint axes (kg·m²).
    pub inertia: f64,
}

/// A constant external force applied at O7.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ExternalLoad {
    /// Force in the base frame (N).
    #[serde(deserialize_with = "exact_force")]
    pub force: [f64; 3],
}

/// The `force` of `[external_load]`: exactly three numbers
/// ([`crate::limits::exact_numbers`]).
fn exact_force<'de, D: serde::Deserializer<'de>>(d: D) -> Result<[f64; 3], D::Error> {
    crate::limits::exact_numbers(d, "external_load.force")
}

/// Largest length of a model (m): radii, link lengths and centre-of-mass offsets.
pub const MAX_LENGTH: f64 = 100.0;
/// Largest mass of a body (kg).
pub const MAX_MASS: f64 = 1e6;
/// Largest moment of inertia of a body (kg·m²).
pub const MAX_INERTIA: f64 = 1e6;
/// Largest gravity (m/s²).
pub const MAX_GRAVITY: f64 = 100.0;
/// Largest component of the external force (N).
pub const MAX_FORCE: f64 = 1e7;

/// The file form of a model, exactly the TOML of SPEC §6.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct ModelFile {
    gravity: f64,
    #[serde(
        default,
        skip_serializing_if = "Option::is_none",
        deserialize_with = "crate::limits::home_pose"
    )]
    home: Option<[f64; 3]>,
    geometry: Geometry,
    lower_link: Link,
    upper_link: Link,
    platform: PlatformBody,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    payload: Option<PlatformBody>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    external_load: Option<ExternalLoad>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    actuator: Option<Actuator>,
    /// Written by [`Model::to_toml`] as the last section, with absent keys commented.
    #[serde(default, skip_serializing)]
    limits: Limits,
}

/// A validated, immutable 3-RRS model. Build it with [`Model::from_toml_str`],
/// [`Model::from_file`], [`Model::new`] or take [`Model::default`] (SPEC §2.3).
#[derive(Debug, Clone, PartialEq)]
pub struct Model {
    file: ModelFile,
}

impl Default for Model {
    /// The IZTECH manipulator with the paper's load case (SPEC §2.3).
    fn default() -> Self {
        Model::from_toml_str(DEFAULT_MODEL_TOML, "<default model>")
            .expect("the embedded default model is valid")
    }
}

impl Model {
    /// Builds and validates a model from its parts.
    pub fn new(
        gravity: f64,
        geometry: Geometry,
        lower_link: Link,
        upper_link: Link,
        platform: PlatformBody,
        payload: Option<PlatformBody>,
        external_load: Option<ExternalLoad>,
    ) -> Result<Model, ModelError> {
        let model = Model {
            file: ModelFile {
                gravity,
                geometry,
                lower_link,
                upper_link,
                platform,
                payload,
                external_load,
                actuator: None,
                home: None,
                limits: Limits::default(),
            },
        };
        model.validate("<model>")?;
        Ok(model)
    }

    /// Parses and validates a model from TOML text; `source` names it in error messages.
    pub fn from_toml_str(text: &str, source: &str) -> Result<Model, ModelError> {
        let file: ModelFile = toml::from_str(text).map_err(|e| {
            let line = e
                .span()
                .map(|s| text[..s.start.min(text.len())].matches('\n').count() + 1);
            ModelError::Parse {
                source_name: source.to_string(),
                line,
                message: e.message().trim().replace('\n', " "),
            }
        })?;
        let model = Model { file };
        model.validate(source)?;
        Ok(model)
    }

    /// Reads, parses and validates a model file.
    pub fn from_file(path: &Path) -> Result<Model, ModelError> {
        let name = path.display().to_string();
        let text = crate::input_file::read_text(path, crate::input_file::MODEL_LIMIT, "model file")
            .map_err(|e| ModelError::Io {
                source_name: name.clone(),
                message: e.reason(),
            })?;
        Model::from_toml_str(&text, &name)
    }

    /// The model as TOML text in the file format of SPEC §6, with the alternative key forms
    /// of the platform bodies and an absent `[actuator]` section shown as comments, and the
    /// `[limits]` section last (absent keys, and an absent `home`, as comments).
    pub fn to_toml(&self) -> String {
        let text = toml::to_string(&self.file).expect("a model always serializes");
        let text = match self.file.home {
            Some(_) => text,
            None => text.replacen(
                "\n",
                "\n# home = [z, psi_x, psi_y]   # home pose (m, rad); absent: computed from the workspace\n",
                1,
            ),
        };
        let text = text::annotate(&text, self);
        format!("{text}\n{}", self.file.limits.to_toml_lines())
    }

    /// Returns a copy with the given drives (or none); validated again.
    pub fn with_actuator(&self, actuator: Option<Actuator>) -> Result<Model, ModelError> {
        let mut file = self.file.clone();
        file.actuator = actuator;
        let model = Model { file };
        model.validate("<model>")?;
        Ok(model)
    }

    /// Returns a copy with the given joint limits; validated again.
    pub fn with_limits(&self, limits: Limits) -> Result<Model, ModelError> {
        let mut file = self.file.clone();
        file.limits = limits;
        let model = Model { file };
        model.validate("<model>")?;
        Ok(model)
    }

    /// Returns a copy with the given platform body; validated again.
    pub fn with_platform(&self, platform: PlatformBody) -> Result<Model, ModelError> {
        let mut file = self.file.clone();
        file.platform = platform;
        let model = Model { file };
        model.validate("<model>")?;
        Ok(model)
    }

    /// Returns a copy with the given home pose [z, ψx, ψy] (m, rad) or none; validated again.
    pub fn with_home(&self, home: Option<[f64; 3]>) -> Result<Model, ModelError> {
        let mut file = self.file.clone();
        file.home = home;
        let model = Model { file };
        model.validate("<model>")?;
        Ok(model)
    }

    /// Returns a copy with the given lower and upper links; validated again.
    pub fn with_links(&self, lower: Link, upper: Link) -> Result<Model, ModelError> {
        let mut file = self.file.clone();
        file.lower_link = lower;
        file.upper_link = upper;
        let model = Model { file };
        model.validate("<model>")?;
        Ok(model)
    }

    /// The joint limits of the `[limits]` section (empty when absent).
    pub fn limits(&self) -> &Limits {
        &self.file.limits
    }

    /// The home pose [O7z, ψx, ψy] (m, rad, rad) of the top-level `home` key, if given (see
    /// [`crate::workspace::home_pose`] for the computed one).
    pub fn home(&self) -> Option<[f64; 3]> {
        self.file.home
    }

    /// Returns a copy with the given payload (or none); validated again.
    pub fn with_payload(&self, payload: Option<PlatformBody>) -> Result<Model, ModelError> {
        let mut file = self.file.clone();
        file.payload = payload;
        let model = Model { file };
        model.validate("<model>")?;
        Ok(model)
    }

    /// Returns a copy with the given external load (or none); validated again.
    pub fn with_external_load(&self, load: Option<ExternalLoad>) -> Result<Model, ModelError> {
        let mut file = self.file.clone();
        file.external_load = load;
        let model = Model { file };
        model.validate("<model>")?;
        Ok(model)
    }

    /// Returns a copy with gravity g (m/s², magnitude, acting along −z); validated again.
    pub fn with_gravity(&self, gravity: f64) -> Result<Model, ModelError> {
        let mut file = self.file.clone();
        file.gravity = gravity;
        let model = Model { file };
        model.validate("<model>")?;
        Ok(model)
    }

    /// Returns a copy with every mass and inertia multiplied by `factor` (> 0).
    pub fn with_scaled_inertia(&self, factor: f64) -> Result<Model, ModelError> {
        let mut f = self.file.clone();
        for link in [&mut f.lower_link, &mut f.upper_link] {
            link.mass *= factor;
            link.inertia *= factor;
        }
        for body in std::iter::once(&mut f.platform).chain(f.payload.as_mut()) {
            body.mass *= factor;
            body.inertia.iter_mut().flatten().for_each(|i| *i *= factor);
            body.inertia_full
                .iter_mut()
                .flatten()
                .for_each(|i| *i *= factor);
        }
        let model = Model { file: f };
        model.validate("<model>")?;
        Ok(model)
    }

    /// Gravitational acceleration magnitude g (m/s²); gravity acts along −z of the base frame.
    pub fn gravity(&self) -> f64 {
        self.file.gravity
    }
    /// The geometry (m).
    pub fn geometry(&self) -> &Geometry {
        &self.file.geometry
    }
    /// b: base circumradius (m).
    pub fn b(&self) -> f64 {
        self.file.geometry.base_radius
    }
    /// p: platform circumradius (m).
    pub fn p(&self) -> f64 {
        self.file.geometry.platform_radius
    }
    /// l1: lower link length (m).
    pub fn l1(&self) -> f64 {
        self.file.geometry.lower_link_length
    }
    /// l2: upper link length (m).
    pub fn l2(&self) -> f64 {
        self.file.geometry.upper_link_length
    }
    /// The lower links (m1, d1, I1).
    pub fn lower_link(&self) -> &Link {
        &self.file.lower_link
    }
    /// The upper links (m2, d2, I2).
    pub fn upper_link(&self) -> &Link {
        &self.file.upper_link
    }
    /// The platform (mp, dp, Ip).
    pub fn platform(&self) -> &PlatformBody {
        &self.file.platform
    }
    /// The payload fixed to the platform, if any.
    pub fn payload(&self) -> Option<&PlatformBody> {
        self.file.payload.as_ref()
    }
    /// The external force at O7 in the base frame (N); zero when the model has none.
    pub fn external_force(&self) -> Vector3<f64> {
        self.file
            .external_load
            .map(|l| Vector3::from(l.force))
            .unwrap_or_else(Vector3::zeros)
    }
    /// The drives of the active joints (section `[actuator]`), if any.
    pub fn actuator(&self) -> Option<&Actuator> {
        self.file.actuator.as_ref()
    }
    /// The external load section, if any.
    pub fn external_load(&self) -> Option<&ExternalLoad> {
        self.file.external_load.as_ref()
    }
    /// The bodies fixed to the platform frame: the platform itself, then the payload if any.
    pub fn platform_bodies(&self) -> impl Iterator<Item = &PlatformBody> {
        std::iter::once(&self.file.platform).chain(self.file.payload.as_ref())
    }
    /// The position B_i of active joint i in the base frame (m).
    pub fn base_joint(&self, leg: usize) -> Vector3<f64> {
        let (c, s) = LEG_DIRECTIONS[leg];
        Vector3::new(self.b() * c, self.b() * s, 0.0)
    }
    /// The sphere centre of leg i in the platform frame uvw (m).
    pub fn platform_joint(&self, leg: usize) -> Vector3<f64> {
        let (c, s) = LEG_DIRECTIONS[leg];
        Vector3::new(self.p() * c, self.p() * s, 0.0)
    }
    /// The unit joint axis of leg i, Z(α_i)·(0, 1, 0), in the base frame.
    pub fn joint_axis(&self, leg: usize) -> Vector3<f64> {
        let (c, s) = LEG_DIRECTIONS[leg];
        Vector3::new(-s, c, 0.0)
    }
    /// The unit radial direction of leg i, Z(α_i)·(1, 0, 0), in the base frame.
    pub fn radial(&self, leg: usize) -> Vector3<f64> {
        let (c, s) = LEG_DIRECTIONS[leg];
        Vector3::new(c, s, 0.0)
    }

    fn validate(&self, source: &str) -> Result<(), ModelError> {
        let f = &self.file;
        let err = |key: &str, value: f64, why: &str| ModelError::Invalid {
            source_name: source.to_string(),
            key: key.to_string(),
            value,
            why: why.to_string(),
        };
        // Every value in a physically meaningful range (the MAX_ constants): beyond them the
        // products of the dynamics overflow to infinity.
        let positive = |key: &str, v: f64, max: f64, unit: &str| {
            if v.is_finite() && v > 0.0 && v <= max {
                Ok(())
            } else {
                Err(err(
                    key,
                    v,
                    &format!("must be a number in (0, {max:e}] {unit}"),
                ))
            }
        };
        let finite = |key: &str, v: f64, max: f64, unit: &str| {
            if v.is_finite() && v.abs() <= max {
                Ok(())
            } else {
                Err(err(
                    key,
                    v,
                    &format!("must be a number in [-{max:e}, {max:e}] {unit}"),
                ))
            }
        };
        if !(f.gravity.is_finite() && f.gravity >= 0.0 && f.gravity <= MAX_GRAVITY) {
            return Err(err(
                "gravity",
                f.gravity,
                &format!("must be a number in [0, {MAX_GRAVITY:e}] m/s^2"),
            ));
        }
        let g = &f.geometry;
        let (len, m, kgm2) = (MAX_LENGTH, MAX_MASS, MAX_INERTIA);
        positive("geometry.base_radius", g.base_radius, len, "m")?;
        positive("geometry.platform_radius", g.platform_radius, len, "m")?;
        positive("geometry.lower_link_length", g.lower_link_length, len, "m")?;
        positive("geometry.upper_link_length", g.upper_link_length, len, "m")?;
        for (name, link) in [("lower_link", &f.lower_link), ("upper_link", &f.upper_link)] {
            positive(&format!("{name}.mass"), link.mass, m, "kg")?;
            positive(&format!("{name}.inertia"), link.inertia, kgm2, "kg m^2")?;
            finite(&format!("{name}.com_distance"), link.com_distance, len, "m")?;
        }
        let bodies = std::iter::once(("platform", &f.platform))
            .chain(f.payload.as_ref().map(|p| ("payload", p)));
        for (name, body) in bodies {
            // The ranges first (on whichever keys are given), then the key forms and the
            // physical consistency of the inertia.
            positive(&format!("{name}.mass"), body.mass, m, "kg")?;
            if let Some(d) = body.com_offset {
                finite(&format!("{name}.com_offset"), d, len, "m")?;
            }
            for (k, &c) in body.com.iter().flatten().enumerate() {
                finite(&format!("{name}.com[{k}]"), c, len, "m")?;
            }
            for (k, &i) in body.inertia.iter().flatten().enumerate() {
                positive(&format!("{name}.inertia[{k}]"), i, kgm2, "kg m^2")?;
            }
            for (k, &i) in body.inertia_full.iter().flatten().enumerate() {
                finite(&format!("{name}.inertia_full[{k}]"), i, kgm2, "kg m^2")?;
            }
            body.check().map_err(|p| match p.value {
                Some(value) => ModelError::Invalid {
                    source_name: source.to_string(),
                    key: format!("{name}.{}", p.key),
                    value,
                    why: p.why,
                },
                None => ModelError::Keys {
                    source_name: source.to_string(),
                    key: format!("{name}.{}", p.key),
                    why: p.why,
                },
            })?;
        }
        if let Some(a) = &f.actuator {
            a.check()
                .map_err(|(key, value, why)| err(&format!("actuator.{key}"), value, &why))?;
        }
        if let Some(h) = f.home {
            crate::limits::check_home(h).map_err(|(v, why)| err("home", v, &why))?;
        }
        f.limits
            .validate()
            .map_err(|(key, v, why)| err(&key, v, &why))?;
        if let Some(load) = &f.external_load {
            for (k, &v) in load.force.iter().enumerate() {
                finite(&format!("external_load.force[{k}]"), v, MAX_FORCE, "N")?;
            }
        }
        if !self.assembles_somewhere() {
            return Err(ModelError::NoAssembly {
                source_name: source.to_string(),
                detail: format!(
                    "no pose is reachable by all three legs (|p - b| = {:.6} m, l1 + l2 = {:.6} m, |l1 - l2| = {:.6} m)",
                    (g.platform_radius - g.base_radius).abs(),
                    g.lower_link_length + g.upper_link_length,
                    (g.lower_link_length - g.upper_link_length).abs()
                ),
            });
        }
        Ok(())
    }

    /// Whether some pose can be reached by all three legs. The level pose (ψx = ψy = 0) puts
    /// every sphere at radial offset p − b from its active axis, so it is reachable at some
    /// height exactly when |p − b| ≤ l1 + l2; otherwise a grid of tilted and lifted poses is
    /// searched before the geometry is declared unassemblable.
    fn assembles_somewhere(&self) -> bool {
        let (b, p, l1, l2) = (self.b(), self.p(), self.l1(), self.l2());
        if (p - b).abs() <= l1 + l2 {
            return true;
        }
        let reach = l1 + l2;
        let n = 24;
        for iz in 0..=2 * n {
            let z = -reach + 2.0 * reach * iz as f64 / (2 * n) as f64;
            for ix in 0..=n {
                let psi_x = -1.45 + 2.9 * ix as f64 / n as f64;
                for iy in 0..=n {
                    let psi_y = -1.45 + 2.9 * iy as f64 / n as f64;
                    // |ψx|, |ψy| ≤ 1.45 keep cos ψx + cos ψy > 0, so ψz is defined.
                    let s = sphere_centres_of(p, z, psi_x, psi_y);
                    let ok = (0..3).all(|i| {
                        let (rho, zz) = leg_plane_coordinates(self, i, &Vector3::from(s[i]));
                        let d = (rho * rho + zz * zz).sqrt();
                        d <= l1 + l2 && d >= (l1 - l2).abs()
                    });
                    if ok {
                        return true;
                    }
                }
            }
        }
        false
    }
}

// Position-level constraint geometry on the model parameters (SPEC §2.2), generic for
// automatic differentiation; re-exported by `crate::pose`.

/// A real number or a dual number over f64: what the position-level code is generic over.
pub trait Scalar: DualNum<Primitive = f64> + Copy {}
impl<T: DualNum<Primitive = f64> + Copy> Scalar for T {}

/// ψz (rad) from ψx, ψy (rad): the condition R21 = R12 (SPEC §2.2). Valid while
/// cos ψx + cos ψy > 0, which [`crate::Pose::new`] checks.
#[inline]
pub fn psi_z_of<T: Scalar>(psi_x: T, psi_y: T) -> T {
    (-(psi_x.sin() * psi_y.sin()) / (psi_x.cos() + psi_y.cos())).atan()
}

/// R = X(ψx)·Y(ψy)·Z(ψz), rows then columns: `r[j][k]` is R_(j+1)(k+1).
#[inline]
pub fn rotation_xyz<T: Scalar>(psi_x: T, psi_y: T, psi_z: T) -> [[T; 3]; 3] {
    let (sa, ca) = psi_x.sin_cos();
    let (sb, cb) = psi_y.sin_cos();
    let (sc, cc) = psi_z.sin_cos();
    [
        [cb * cc, -(cb * sc), sb],
        [sa * sb * cc + ca * sc, ca * cc - sa * sb * sc, -(sa * cb)],
        [sa * sc - ca * sb * cc, ca * sb * sc + sa * cc, ca * cb],
    ]
}

/// The dependent coordinates (O7x, O7y, ψz) (m, m, rad) and R of a task pose, generic.
#[inline]
pub fn dependent_coordinates<T: Scalar>(p: f64, psi_x: T, psi_y: T) -> (T, T, T, [[T; 3]; 3]) {
    let psi_z = psi_z_of(psi_x, psi_y);
    let r = rotation_xyz(psi_x, psi_y, psi_z);
    let o7x = (r[0][0] - r[1][1]) * (0.5 * p);
    let o7y = -(r[1][0] * p);
    (o7x, o7y, psi_z, r)
}

/// The sphere centres S_i (m, base frame) of a task pose (O7z, ψx, ψy), generic.
#[inline]
pub fn sphere_centres_of<T: Scalar>(p: f64, z: T, psi_x: T, psi_y: T) -> [[T; 3]; 3] {
    let (o7x, o7y, _, r) = dependent_coordinates(p, psi_x, psi_y);
    let o7 = [o7x, o7y, z];
    std::array::from_fn(|i| {
        let (c, s) = LEG_DIRECTIONS[i];
        let (u, v) = (p * c, p * s);
        std::array::from_fn(|j| o7[j] + r[j][0] * u + r[j][1] * v)
    })
}

/// (ρ_i, z_i) of a point in the plane of leg i: ρ = radial coordinate − b, z = height (m).
#[inline]
pub fn leg_plane_coordinates(model: &Model, leg: usize, s: &Vector3<f64>) -> (f64, f64) {
    let (c, sn) = LEG_DIRECTIONS[leg];
    (c * s.x + sn * s.y - model.b(), s.z)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_model_round_trips_through_toml() {
        let m = Model::default();
        assert_eq!(m.l1(), 0.700);
        assert_eq!(m.payload().unwrap().mass, 50.0);
        let again = Model::from_toml_str(&m.to_toml(), "again").unwrap();
        assert_eq!(m, again);
    }

    #[test]
    fn unknown_key_is_named_with_file_and_line() {
        let text = DEFAULT_MODEL_TOML.replace("mass = 28.55", "mass = 28.55\ncolour = 1");
        let e = Model::from_toml_str(&text, "m.toml")
            .unwrap_err()
            .to_string();
        assert!(e.contains("m.toml") && e.contains("colour"), "{e}");
        assert!(!e.contains('\n'), "{e}");
    }

    #[test]
    fn missing_key_is_named() {
        let text = DEFAULT_MODEL_TOML.replace("com_distance = 0.200\n", "");
        let e = Model::from_toml_str(&text, "m.toml")
            .unwrap_err()
            .to_string();
        assert!(e.contains("com_distance"), "{e}");
    }

    #[test]
    fn non_positive_values_are_rejected_by_key() {
        for (from, to, key) in [
            (
                "lower_link_length = 0.700",
                "lower_link_length = 0.0",
                "geometry.lower_link_length",
            ),
            ("mass = 35.87", "mass = -1.0", "platform.mass"),
            ("inertia = 2.09", "inertia = 0.0", "upper_link.inertia"),
            (
                "inertia = [1.0, 0.7, 1.3]",
                "inertia = [1.0, -0.7, 1.3]",
                "payload.inertia[1]",
            ),
        ] {
            let text = DEFAULT_MODEL_TOML.replace(from, to);
            let e = Model::from_toml_str(&text, "m.toml")
                .unwrap_err()
                .to_string();
            assert!(e.contains(key), "{e}");
        }
    }

    #[test]
    fn unassemblable_geometry_is_rejected() {
        let text = DEFAULT_MODEL_TOML.replace("base_radius = 0.544", "base_radius = 5.0");
        let e = Model::from_toml_str(&text, "m.toml").unwrap_err();
        assert!(matches!(e, ModelError::NoAssembly { .. }), "{e}");
    }

    #[test]
    fn optional_sections_may_be_absent() {
        let text: String = DEFAULT_MODEL_TOML
            .split("[payload]")
            .next()
            .unwrap()
            .to_string();
        let m = Model::from_toml_str(&text, "m.toml").unwrap();
        assert!(m.payload().is_none());
        assert_eq!(m.external_force(), Vector3::zeros());
    }

    #[test]
    fn general_platform_keys_and_the_actuator_round_trip() {
        let text = DEFAULT_MODEL_TOML
            .replace("com_offset = 0.150", "com = [0.01, -0.02, 0.15]")
            .replace(
                "inertia = [0.27, 0.27, 0.54]",
                "inertia_full = [0.27, 0.28, 0.54, 0.01, -0.02, 0.005]",
            )
            + "\n[actuator]\ngear_ratio = 100.0\nrotor_inertia = 1.2e-4\nviscous = 2.0\ncoulomb = 5.0\npeak_torque = 1500.0\n";
        let m = Model::from_toml_str(&text, "m.toml").unwrap();
        assert_eq!(m.platform().com_uvw(), Vector3::new(0.01, -0.02, 0.15));
        assert_eq!(m.platform().inertia_uvw()[(1, 2)], 0.005);
        assert_eq!(m.actuator().unwrap().peak_torque, Some(1500.0));
        let printed = m.to_toml();
        assert!(printed.contains("# com_offset") && printed.contains("# inertia = "));
        assert!(!printed.contains("# [actuator]"), "{printed}");
        assert_eq!(Model::from_toml_str(&printed, "again").unwrap(), m);
        let d = Model::default().to_toml();
        assert!(
            d.contains("# com = [0.0, 0.0, 0.15]") && d.contains("# [actuator]"),
            "{d}"
        );
    }

    #[test]
    fn both_forms_of_one_quantity_are_an_error() {
        for (from, to, key) in [
            (
                "com_offset = 0.150",
                "com_offset = 0.150\ncom = [0.0, 0.0, 0.15]",
                "platform.com",
            ),
            (
                "inertia = [1.0, 0.7, 1.3]",
                "inertia = [1.0, 0.7, 1.3]\ninertia_full = [1.0, 0.7, 1.3, 0.0, 0.0, 0.0]",
                "payload.inertia_full",
            ),
            ("com_offset = 0.250\n", "", "payload.com_offset"),
            (
                "inertia = [0.27, 0.27, 0.54]",
                "inertia_full = [0.27, 0.27, 0.54, 0.5, 0.0, 0.0]",
                "platform.inertia_full",
            ),
        ] {
            let text = DEFAULT_MODEL_TOML.replace(from, to);
            let e = Model::from_toml_str(&text, "m.toml")
                .unwrap_err()
                .to_string();
            assert!(
                e.contains(key) && e.contains("m.toml") && !e.contains('\n'),
                "{e}"
            );
        }
        let text = format!("{DEFAULT_MODEL_TOML}\n[actuator]\nviscous = -1.0\n");
        let e = Model::from_toml_str(&text, "m.toml")
            .unwrap_err()
            .to_string();
        assert!(e.contains("actuator.viscous"), "{e}");
    }
}
