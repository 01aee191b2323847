//! The trigonometry-free inverse kinematics (`solve_leg_cos_sin`, `inverse_kinematics_cos_sin`)
//! against the reference angle solver (`solve_leg`, `inverse_kinematics`), which is kept as it
//! is: seeded random leg configurations and poses in every mode, on several geometries, near
//! serial singularities and with φ near ±180°. Agreement: 1e-13 divided by the leg's
//! singularity measure |sin(φ − θ)| (capped at 1) for cosines, sines and angles.

mod common;

use nalgebra::Vector3;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::f64::consts::PI;

use rrs3::kinematics::inverse::{
    inverse_kinematics, inverse_kinematics_cos_sin, solve_leg, solve_leg_cos_sin, wrap_angle,
    LegCosSin, LegSolutions,
};
use rrs3::model::Geometry;
use rrs3::{Model, Pose};

/// The models of the physics checks plus geometries with l1 < l2, l1 = l2 and l1 > l2.
fn geometries() -> Vec<(String, Model)> {
    let mut out: Vec<(String, Model)> = common::models()
        .into_iter()
        .map(|(n, m)| (n.to_string(), m))
        .collect();
    let d = Model::default();
    for (b, p, l1, l2) in [
        (0.5, 0.3, 0.4, 0.9),
        (0.45, 0.45, 0.8, 0.8),
        (0.7, 0.2, 0.9, 0.5),
    ] {
        let geometry = Geometry {
            base_radius: b,
            platform_radius: p,
            lower_link_length: l1,
            upper_link_length: l2,
        };
        let m = Model::new(
            d.gravity(),
            geometry,
            *d.lower_link(),
            *d.upper_link(),
            *d.platform(),
            d.payload().copied(),
            d.external_load().copied(),
        )
        .unwrap();
        out.push((format!("b={b} p={p} l1={l1} l2={l2}"), m));
    }
    out
}

/// The sphere centre of leg `i` at angles θ, φ: B_i + l1 e(θ) + l2 e(φ), e(β) = cos β u − sin β ẑ.
fn sphere_of(m: &Model, i: usize, theta: f64, phi: f64) -> Vector3<f64> {
    let u = m.radial(i);
    m.base_joint(i)
        + u * (m.l1() * theta.cos() + m.l2() * phi.cos())
        + Vector3::z() * (-m.l1() * theta.sin() - m.l2() * phi.sin())
}

/// Both solutions of the fast leg agree with the reference ones (cos, sin and the angles), and
/// the fast cosines and sines close the leg.
fn check_leg(m: &Model, i: usize, s: &Vector3<f64>, what: &str) -> bool {
    let Ok(reference) = solve_leg(m, i, s) else {
        let fast = solve_leg_cos_sin(m, i, s).unwrap_err();
        assert_eq!(
            fast.to_string(),
            solve_leg(m, i, s).unwrap_err().to_string()
        );
        return false;
    };
    let fast: LegCosSin = solve_leg_cos_sin(m, i, s).unwrap();
    let tol = 1e-13 / reference.elbow_sine.min(1.0);
    assert!(
        (fast.elbow_sine - reference.elbow_sine).abs() <= tol,
        "{what}: elbow sine {} vs {}",
        fast.elbow_sine,
        reference.elbow_sine
    );
    assert_eq!(fast.singular(), reference.singular(), "{what}");
    for k in 0..2 {
        let (st, ct) = reference.theta[k].sin_cos();
        let (sp, cp) = reference.phi[k].sin_cos();
        for (name, got, want) in [
            ("cos theta", fast.cos_theta[k], ct),
            ("sin theta", fast.sin_theta[k], st),
            ("cos phi", fast.cos_phi[k], cp),
            ("sin phi", fast.sin_phi[k], sp),
        ] {
            assert!(
                (got - want).abs() <= tol,
                "{what}, solution {k}: {name} {got} vs {want} (tol {tol:e})"
            );
        }
        // The closure from the fast cosines and sines alone.
        let u = m.radial(i);
        let closed = m.base_joint(i)
            + u * (m.l1() * fast.cos_theta[k] + m.l2() * fast.cos_phi[k])
            + Vector3::z() * (-m.l1() * fast.sin_theta[k] - m.l2() * fast.sin_phi[k]);
        assert!(
            (closed - s).norm() < 1e-14 * 4.0,
            "{what}: closure {}",
            (closed - s).norm()
        );
        let angles: LegSolutions = fast.angles();
        for (got, want) in [
            (angles.theta[k], reference.theta[k]),
            (angles.phi[k], reference.phi[k]),
        ] {
            assert!(got > -PI && got <= PI, "{what}: {got} not in (-pi, pi]");
            assert!(
                wrap_angle(got - want).abs() <= tol,
                "{what}, solution {k}: angle {got} vs {want}"
            );
        }
    }
    true
}

#[test]
fn legs_agree_with_the_reference_over_random_configurations() {
    let mut rng = ChaCha8Rng::seed_from_u64(15);
    for (name, m) in geometries() {
        let mut n = 0;
        for _ in 0..20_000 {
            let i = rng.random_range(0..3);
            let theta = rng.random_range(-PI..PI);
            let phi = rng.random_range(-PI..PI);
            let s = sphere_of(&m, i, theta, phi);
            n += usize::from(check_leg(
                &m,
                i,
                &s,
                &format!("{name}, leg {i}, θ {theta}, φ {phi}"),
            ));
        }
        assert!(n > 19_000, "{name}: only {n} legs compared");
    }
}

#[test]
fn legs_agree_near_serial_singularities_and_at_phi_near_180_degrees() {
    let mut rng = ChaCha8Rng::seed_from_u64(150);
    for (name, m) in geometries() {
        let mut n = 0;
        for _ in 0..5_000 {
            let i = rng.random_range(0..3);
            let theta = rng.random_range(-PI..PI);
            // |ε| from 1e-12 to 1e-1, log-uniform.
            let eps = 10f64.powf(rng.random_range(-12.0..-1.0))
                * if rng.random_bool(0.5) { 1.0 } else { -1.0 };
            for phi in [
                theta + eps,      // stretched
                theta + PI + eps, // folded
                PI + eps,         // φ near +180°
                -PI + eps,        // φ near −180°
            ] {
                let s = sphere_of(&m, i, theta, wrap_angle(phi));
                let what = format!("{name}, leg {i}, θ {theta}, φ {phi}, ε {eps:e}");
                n += usize::from(check_leg(&m, i, &s, &what));
            }
        }
        assert!(n > 15_000, "{name}: only {n} legs compared");
    }
}

#[test]
fn poses_agree_with_the_reference_in_every_mode() {
    let mut rng = ChaCha8Rng::seed_from_u64(1515);
    for (name, m) in geometries() {
        let lim = 35f64.to_radians();
        let reach = m.l1() + m.l2();
        let mut n = 0;
        for _ in 0..4_000 {
            let z = rng.random_range(0.1 * reach..1.05 * reach);
            let (a, b) = (rng.random_range(-lim..lim), rng.random_range(-lim..lim));
            let Ok(pose) = Pose::new(&m, z, a, b) else {
                continue;
            };
            let reference = inverse_kinematics(&m, &pose);
            let fast = inverse_kinematics_cos_sin(&m, &pose);
            let (reference, fast) = match (reference, fast) {
                (Ok(r), Ok(f)) => (r, f),
                (Err(r), Err(f)) => {
                    assert_eq!(r.to_string(), f.to_string(), "{name}");
                    continue;
                }
                (r, f) => panic!("{name}: {r:?} vs {f:?}"),
            };
            for (r, f) in reference.iter().zip(&fast) {
                let c = f.configuration();
                assert_eq!(c.mode, r.mode);
                assert_eq!(c.leg_singular, r.leg_singular);
                for i in 0..3 {
                    let measure = (r.phi[i] - r.theta[i]).sin().abs().min(1.0);
                    let tol = 1e-13 / measure;
                    for (got, want) in [(c.theta[i], r.theta[i]), (c.phi[i], r.phi[i])] {
                        assert!(
                            wrap_angle(got - want).abs() <= tol,
                            "{name}, z {z} ψ ({a}, {b}), mode {}: {got} vs {want}",
                            r.mode
                        );
                    }
                    assert!((f.cos_theta[i] - r.theta[i].cos()).abs() <= tol);
                    assert!((f.sin_phi[i] - r.phi[i].sin()).abs() <= tol);
                }
            }
            n += 1;
        }
        assert!(n > 500, "{name}: only {n} poses compared");
    }
}
