//! Round trips between inverse (SPEC §3.1) and forward (SPEC §3.2) position kinematics over
//! seeded random poses, in every working mode and on several geometries (b = p and b ≠ p).
//!
//! - IK → FK: the θ of every IK solution has, among its FK assembly modes, the original pose
//!   (O7 and R to 1e-9), with the same φ and the same working mode.
//! - FK → IK: every FK solution of a θ, fed back to IK, gives back that θ in its mode.

use std::f64::consts::PI;

use nalgebra::{Matrix3, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rrs3::kinematics::forward::forward_kinematics;
use rrs3::kinematics::inverse::{inverse_kinematics, wrap_angle, WorkingMode};
use rrs3::model::Geometry;
use rrs3::{Model, Pose};

fn model_with(b: f64, p: f64, l1: f64, l2: f64) -> Model {
    let d = Model::default();
    Model::new(
        d.gravity(),
        Geometry {
            base_radius: b,
            platform_radius: p,
            lower_link_length: l1,
            upper_link_length: l2,
        },
        *d.lower_link(),
        *d.upper_link(),
        *d.platform(),
        None,
        None,
    )
    .unwrap()
}

fn geometries() -> Vec<Model> {
    vec![
        Model::default(),
        model_with(0.8, 0.3, 0.5, 0.9),
        model_with(0.25, 0.6, 0.7, 0.5),
        model_with(1.2, 0.9, 0.35, 0.4),
        model_with(0.4, 0.5, 0.45, 0.45),
    ]
}

/// Smallest singular value of ∂(|S_i − S_k|²)/∂(φ1, φ2, φ3) relative to its norm: the
/// distance of the assembly from a parallel singularity, where FK loses accuracy.
fn relative_sigma_min(model: &Model, theta: &[f64; 3], phi: &[f64; 3]) -> f64 {
    let alpha = [0.0, 2.0 * PI / 3.0, 4.0 * PI / 3.0];
    let radial = alpha.map(|a: f64| Vector3::new(a.cos(), a.sin(), 0.0));
    let s: [Vector3<f64>; 3] = std::array::from_fn(|i| {
        radial[i] * (model.b() + model.l1() * theta[i].cos() + model.l2() * phi[i].cos())
            - Vector3::z() * (model.l1() * theta[i].sin() + model.l2() * phi[i].sin())
    });
    let d: [Vector3<f64>; 3] = std::array::from_fn(|i| {
        (-radial[i] * phi[i].sin() - Vector3::z() * phi[i].cos()) * model.l2()
    });
    let mut j = Matrix3::zeros();
    for (q, (i, k)) in [(0, 1), (1, 2), (2, 0)].into_iter().enumerate() {
        j[(q, i)] = 2.0 * (s[i] - s[k]).dot(&d[i]);
        j[(q, k)] = -2.0 * (s[i] - s[k]).dot(&d[k]);
    }
    let sv = j.singular_values();
    sv.min() / sv.max()
}

#[test]
fn ik_then_fk_contains_the_pose_in_every_mode() {
    let mut rng = ChaCha8Rng::seed_from_u64(31);
    let mut per_mode = [0usize; 8];
    let mut skipped = 0;
    let mut worst = 0.0f64;
    for model in geometries() {
        let reach = model.l1() + model.l2();
        let mut poses = 0;
        while poses < 100 {
            let z = rng.random_range(-0.3 * reach..0.95 * reach);
            let (psi_x, psi_y) = (rng.random_range(-0.6..0.6), rng.random_range(-0.6..0.6));
            let Ok(pose) = Pose::new(&model, z, psi_x, psi_y) else {
                continue;
            };
            let Ok(ik) = inverse_kinematics(&model, &pose) else {
                continue;
            };
            poses += 1;
            for sol in ik.iter() {
                if sol.leg_singular.iter().any(|&s| s)
                    || relative_sigma_min(&model, &sol.theta, &sol.phi) < 1e-6
                {
                    skipped += 1;
                    continue;
                }
                let fk = forward_kinematics(&model, &sol.theta).unwrap();
                let hit = fk
                    .iter()
                    .min_by(|a, b| {
                        let da =
                            (a.pose.o7 - pose.o7).norm() + (a.pose.rotation - pose.rotation).norm();
                        let db =
                            (b.pose.o7 - pose.o7).norm() + (b.pose.rotation - pose.rotation).norm();
                        da.total_cmp(&db)
                    })
                    .unwrap();
                let err = (hit.pose.o7 - pose.o7)
                    .norm()
                    .max((hit.pose.rotation - pose.rotation).norm());
                assert!(
                    err < 1e-9,
                    "{:?} mode {} theta {:?}: pose missing (closest off by {err:e})",
                    model.geometry(),
                    sol.mode,
                    sol.theta
                );
                for i in 0..3 {
                    assert!(wrap_angle(hit.joints.phi[i] - sol.phi[i]).abs() < 1e-9);
                }
                assert!((hit.pose.psi_x - pose.psi_x).abs() < 1e-9);
                assert!((hit.pose.psi_y - pose.psi_y).abs() < 1e-9);
                assert!((hit.pose.psi_z() - pose.psi_z()).abs() < 1e-9);
                assert_eq!(hit.mode, Some(sol.mode));
                worst = worst.max(err);
                per_mode[sol.mode.index()] += 1;
            }
        }
    }
    eprintln!("IK -> FK round trips per mode {per_mode:?}, skipped {skipped}, worst {worst:e}");
    for (k, n) in per_mode.iter().enumerate() {
        assert!(*n >= 400, "mode {}: {n}", WorkingMode::from_index(k));
    }
    assert!(skipped * 50 < per_mode.iter().sum::<usize>());
}

#[test]
fn fk_then_ik_returns_theta() {
    let mut rng = ChaCha8Rng::seed_from_u64(32);
    let mut trips = 0;
    for model in geometries() {
        let mut thetas = 0;
        while thetas < 80 {
            // θ from a random pose and mode, or uniform (then often without assembly).
            let theta = if thetas % 2 == 0 {
                let reach = model.l1() + model.l2();
                let Ok(pose) = Pose::new(
                    &model,
                    rng.random_range(-0.3 * reach..0.95 * reach),
                    rng.random_range(-0.6..0.6),
                    rng.random_range(-0.6..0.6),
                ) else {
                    continue;
                };
                let Ok(ik) = inverse_kinematics(&model, &pose) else {
                    continue;
                };
                ik.get(rng.random_range(0..8)).theta
            } else {
                [0, 1, 2].map(|_| rng.random_range(-PI..PI))
            };
            let Ok(fk) = forward_kinematics(&model, &theta) else {
                thetas += 1;
                continue;
            };
            thetas += 1;
            for s in fk.iter() {
                let Some(mode) = s.mode else { continue };
                let ik = inverse_kinematics(&model, &s.pose).unwrap();
                let back = ik.configuration(mode);
                assert_eq!(back.mode, mode);
                if back.leg_singular.iter().any(|&b| b) {
                    continue;
                }
                for i in 0..3 {
                    assert!(
                        wrap_angle(back.theta[i] - theta[i]).abs() < 1e-9,
                        "{:?} theta {theta:?} mode {mode}: got {:?}",
                        model.geometry(),
                        back.theta
                    );
                    assert!(wrap_angle(back.phi[i] - s.joints.phi[i]).abs() < 1e-9);
                }
                trips += 1;
            }
        }
    }
    eprintln!("FK -> IK round trips: {trips}");
    assert!(trips >= 1500, "{trips}");
}
