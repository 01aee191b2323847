//! The scaling rules: the model of a design point, built from the base model, the free
//! parameters and the mass-scaling rules of [`crate::design`] (module docs, "Scaling rules").

use super::file::{LinkScaling, PlatformScaling, Scaling};
use super::Parameter;
use crate::error::ModelError;
use crate::model::{Geometry, Link, Model, PlatformBody};

/// The parts of a scaled model, before validation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ScaledParts {
    /// Lengths (m).
    pub geometry: Geometry,
    /// Lower links.
    pub lower_link: Link,
    /// Upper links.
    pub upper_link: Link,
    /// Platform.
    pub platform: PlatformBody,
}

impl ScaledParts {
    /// 3·(m1 + m2) + mp + payload mass (kg), with the payload of `base`.
    pub fn moving_mass(&self, base: &Model) -> f64 {
        3.0 * (self.lower_link.mass + self.upper_link.mass)
            + self.platform.mass
            + base.payload().map_or(0.0, |p| p.mass)
    }
}

fn scale_link(link: &Link, s: f64, rule: LinkScaling) -> Link {
    match rule {
        LinkScaling::Fixed => *link,
        LinkScaling::Length => Link {
            mass: link.mass * s,
            com_distance: link.com_distance * s,
            inertia: link.inertia * s * s * s,
        },
    }
}

/// The geometry and scaled bodies for parameter values `values` (m) of `params`.
pub fn scaled_parts(
    base: &Model,
    params: &[Parameter],
    values: &[f64],
    rules: &Scaling,
) -> ScaledParts {
    let mut g = *base.geometry();
    for (p, &v) in params.iter().zip(values) {
        match p {
            Parameter::BaseRadius => g.base_radius = v,
            Parameter::PlatformRadius => g.platform_radius = v,
            Parameter::LowerLinkLength => g.lower_link_length = v,
            Parameter::UpperLinkLength => g.upper_link_length = v,
        }
    }
    let s1 = g.lower_link_length / base.l1();
    let s2 = g.upper_link_length / base.l2();
    let sp = g.platform_radius / base.p();
    let pl = base.platform();
    let (fm, fi) = match rules.platform {
        PlatformScaling::Fixed => (1.0, 1.0),
        PlatformScaling::Length => (sp, sp * sp * sp),
        PlatformScaling::Area => (sp * sp, sp * sp * sp * sp),
    };
    ScaledParts {
        geometry: g,
        lower_link: scale_link(base.lower_link(), s1, rules.links),
        upper_link: scale_link(base.upper_link(), s2, rules.links),
        platform: PlatformBody {
            mass: pl.mass * fm,
            inertia: pl.inertia.map(|i| i.map(|v| v * fi)),
            inertia_full: pl.inertia_full.map(|i| i.map(|v| v * fi)),
            ..*pl
        },
    }
}

/// The validated model of a design point: `base` with the scaled parts; gravity, payload,
/// external load and joint limits as in `base`. The base's `home` key is not carried over:
/// the home of each design is computed by the workspace layer.
pub fn scaled_model(base: &Model, parts: &ScaledParts) -> Result<Model, ModelError> {
    let m = Model::new(
        base.gravity(),
        parts.geometry,
        parts.lower_link,
        parts.upper_link,
        parts.platform,
        base.payload().copied(),
        base.external_load().copied(),
    )?;
    if base.limits().is_empty() {
        Ok(m)
    } else {
        m.with_limits(*base.limits())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn base_values_give_the_base_model() {
        let base = Model::default();
        let params = Parameter::ALL;
        let values = params.map(|p| p.of(&base));
        for links in [LinkScaling::Fixed, LinkScaling::Length] {
            for platform in [
                PlatformScaling::Fixed,
                PlatformScaling::Length,
                PlatformScaling::Area,
            ] {
                let parts = scaled_parts(&base, &params, &values, &Scaling { links, platform });
                assert_eq!(
                    scaled_model(&base, &parts).unwrap(),
                    base.with_home(None).unwrap()
                );
            }
        }
    }

    #[test]
    fn doubling_lengths_follows_the_rules() {
        let base = Model::default();
        let params = Parameter::ALL;
        let values = params.map(|p| 2.0 * p.of(&base));
        let rules = Scaling {
            links: LinkScaling::Length,
            platform: PlatformScaling::Area,
        };
        let m = scaled_model(&base, &scaled_parts(&base, &params, &values, &rules)).unwrap();
        let (l0, l) = (base.lower_link(), m.lower_link());
        assert_eq!(l.mass, 2.0 * l0.mass);
        assert_eq!(l.com_distance, 2.0 * l0.com_distance);
        // I ∝ m·l²: the inertia about the centre of mass of a slender rod m l²/12.
        assert!((l.inertia - 8.0 * l0.inertia).abs() < 1e-12 * l.inertia);
        assert_eq!(m.platform().mass, 4.0 * base.platform().mass);
        assert_eq!(
            m.platform().inertia_uvw()[(2, 2)],
            16.0 * base.platform().inertia_uvw()[(2, 2)]
        );
        assert_eq!(m.platform().com_offset, base.platform().com_offset);
        assert_eq!(m.payload(), base.payload());
        assert_eq!(m.external_force(), base.external_force());
    }
}
