//! Checks of the Lagrange inverse dynamics (SPEC §4.2, §4.3) that need no second method:
//! hand derivatives against automatic differentiation, power balance, statics from the
//! potential energy, scaling laws, and the sphere-joint forces against Newton–Euler for the
//! platform. Every random state is drawn from a seeded ChaCha8 generator.

mod common;

use nalgebra::{Matrix3, SVector, Vector3};
use num_dual::{Dual2_64, Dual64, HyperDual64};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::f64::consts::PI;

use common::{coordinates_by_ad, models, random_state, rel_err, static_torques_from_potential};
use rrs3::dynamics::energy::{angular_velocity, kinetic_energy, potential_energy, O7, PSI};
use rrs3::dynamics::lagrange::{
    constraint_bias, constraint_jacobian, coordinates, equations_of_motion_lhs, generalized,
    inverse_dynamics, mass_matrix, solve, Coordinates,
};
use rrs3::dynamics::TaskState;
use rrs3::kinematics::inverse::WorkingMode;
use rrs3::model::{ExternalLoad, ALPHA};
use rrs3::pose::{rotation_xyz, Scalar};
use rrs3::{DynamicsError, KinematicsError, Model, Pose};

const SEED: u64 = 0x1a9_2a6e;

/// Γ(q) (9) written from its definition: leg-side minus platform-side sphere centres.
fn gamma<T: Scalar>(model: &Model, q: &[T; 12]) -> [T; 9] {
    let r = rotation_xyz(q[PSI], q[PSI + 1], q[PSI + 2]);
    let mut g = [T::zero(); 9];
    for i in 0..3 {
        let (sa, ca) = ALPHA[i].sin_cos();
        let radial = q[i].cos() * model.l1() + q[3 + i].cos() * model.l2();
        let leg = [
            radial * ca + model.b() * ca,
            radial * sa + model.b() * sa,
            -(q[i].sin() * model.l1() + q[3 + i].sin() * model.l2()),
        ];
        let (u, v) = (model.p() * ca, model.p() * sa);
        for k in 0..3 {
            g[3 * i + k] = leg[k] - q[O7 + k] - r[k][0] * u - r[k][1] * v;
        }
    }
    g
}

fn random_coords(rng: &mut ChaCha8Rng, scale: f64) -> Coordinates {
    Coordinates::from_fn(|_, _| rng.random_range(-scale..scale))
}

#[test]
fn coordinates_match_automatic_differentiation_of_position_code() {
    let mut rng = ChaCha8Rng::seed_from_u64(SEED);
    let mut worst = [0.0f64; 3];
    for (_, model) in models() {
        for mode in WorkingMode::all() {
            for _ in 0..10 {
                let s = random_state(&mut rng, &model, mode);
                let [cq, cqd, cqdd] = generalized(&coordinates(&model, &s).unwrap());
                let (q, qd, qdd) = coordinates_by_ad(&model, &s);
                for j in 0..12 {
                    // θ, φ are wrapped by the inverse kinematics, not by the generic form.
                    let dq = cq[j] - q[j];
                    let dq = dq - 2.0 * PI * (dq / (2.0 * PI)).round();
                    worst[0] = worst[0].max(dq.abs());
                    worst[1] = worst[1].max((cqd[j] - qd[j]).abs());
                    worst[2] = worst[2].max((cqdd[j] - qdd[j]).abs());
                }
            }
        }
    }
    eprintln!(
        "coordinates vs AD, worst abs error (q, q_dot, q_ddot): {:.2e} {:.2e} {:.2e}",
        worst[0], worst[1], worst[2]
    );
    assert!(worst[0] < 1e-13, "q: {worst:?}");
    assert!(worst[1] < 1e-12, "q_dot: {worst:?}");
    assert!(worst[2] < 1e-11, "q_ddot: {worst:?}");
}

#[test]
fn constraint_jacobian_and_bias_match_automatic_differentiation() {
    let mut rng = ChaCha8Rng::seed_from_u64(SEED + 1);
    for (_, model) in models() {
        for _ in 0..50 {
            // Any q: the derivatives of Γ hold off the constraint manifold too.
            let q = random_coords(&mut rng, 1.2);
            let qd = random_coords(&mut rng, 2.0);
            let gq = constraint_jacobian(&model, &q);
            for j in 0..12 {
                let qj: [Dual64; 12] =
                    std::array::from_fn(|k| Dual64::new(q[k], if k == j { 1.0 } else { 0.0 }));
                let g = gamma(&model, &qj);
                for r in 0..9 {
                    assert!((gq[(r, j)] - g[r].eps).abs() < 1e-14, "({r}, {j})");
                }
            }
            // Γ̇_q q̇ = d²/dt² Γ(q + q̇ t) at t = 0.
            let qt: [Dual2_64; 12] = std::array::from_fn(|k| Dual2_64::new(q[k], qd[k], 0.0));
            let g = gamma(&model, &qt);
            let c = constraint_bias(&model, &q, &qd);
            for r in 0..9 {
                assert!(
                    (c[r] - g[r].v2).abs() < 1e-13,
                    "bias {r}: {} vs {}",
                    c[r],
                    g[r].v2
                );
            }
        }
    }
}

/// d/dt(∂T/∂q̇) − ∂T/∂q + ∂V/∂q − Q_F by automatic differentiation of the direct energies.
fn lhs_by_ad(model: &Model, q: &Coordinates, qd: &Coordinates, qdd: &Coordinates) -> [f64; 12] {
    let f = model.external_force();
    std::array::from_fn(|k| {
        let delta = |j: usize| if j == k { 1.0 } else { 0.0 };
        // eps1: time along q(t) = q + q̇ t, q̇(t) = q̇ + q̈ t; eps2: the rate q̇_k.
        let qh: [HyperDual64; 12] =
            std::array::from_fn(|j| HyperDual64::new(q[j], qd[j], 0.0, 0.0));
        let qdh: [HyperDual64; 12] =
            std::array::from_fn(|j| HyperDual64::new(qd[j], qdd[j], delta(j), 0.0));
        let ddt_dt_dqd = kinetic_energy(model, &qh, &qdh).eps1eps2;
        let qk: [Dual64; 12] = std::array::from_fn(|j| Dual64::new(q[j], delta(j)));
        let qdk: [Dual64; 12] = std::array::from_fn(|j| Dual64::from_re(qd[j]));
        let dt_dq = kinetic_energy(model, &qk, &qdk).eps;
        let dv_dq = potential_energy(model, &qk).eps;
        let q_f = if (O7..O7 + 3).contains(&k) {
            f[k - O7]
        } else {
            0.0
        };
        ddt_dt_dqd - dt_dq + dv_dq - q_f
    })
}

#[test]
fn hand_derived_lagrange_terms_match_automatic_differentiation_of_energies() {
    let mut rng = ChaCha8Rng::seed_from_u64(SEED + 2);
    let mut worst = 0.0f64;
    for (_, model) in models() {
        for _ in 0..100 {
            let q = random_coords(&mut rng, 1.5);
            let qd = random_coords(&mut rng, 2.0);
            let qdd = random_coords(&mut rng, 5.0);
            let lhs = equations_of_motion_lhs(&model, &q, &qd, &qdd);
            let ad = lhs_by_ad(&model, &q, &qd, &qdd);
            let scale = ad.iter().fold(0.0f64, |m, v| m.max(v.abs()));
            for k in 0..12 {
                worst = worst.max(rel_err(lhs[k], ad[k], scale));
            }
        }
    }
    eprintln!("Lagrange left side vs AD of energies, worst relative error: {worst:.2e}");
    assert!(worst < 1e-13, "worst relative error {worst:.3e}");
}

#[test]
fn kinetic_energy_equals_half_qdot_m_qdot() {
    let mut rng = ChaCha8Rng::seed_from_u64(SEED + 3);
    for (_, model) in models() {
        for _ in 0..100 {
            let q = random_coords(&mut rng, 1.5);
            let qd = random_coords(&mut rng, 2.0);
            let m = mass_matrix(&model, &q);
            assert!((m - m.transpose()).norm() < 1e-15 * m.norm());
            let t_m = 0.5 * qd.dot(&(m * qd));
            let t = kinetic_energy(&model, &q.into(), &qd.into());
            assert!(t > 0.0 && rel_err(t_m, t, t) < 1e-14, "{t_m} vs {t}");
        }
    }
}

#[test]
fn power_balance_holds_in_every_mode_and_model() {
    let mut rng = ChaCha8Rng::seed_from_u64(SEED + 4);
    let mut worst = 0.0f64;
    for (name, model) in models() {
        let f = model.external_force();
        for mode in WorkingMode::all() {
            for _ in 0..25 {
                let s = random_state(&mut rng, &model, mode);
                let tau = inverse_dynamics(&model, &s).unwrap();
                // Rates from AD of the position-level code, not from the solver.
                let (q, qd, qdd) = coordinates_by_ad(&model, &s);
                let qt: [Dual64; 12] = std::array::from_fn(|j| Dual64::new(q[j], qd[j]));
                let qdt: [Dual64; 12] = std::array::from_fn(|j| Dual64::new(qd[j], qdd[j]));
                let dt = kinetic_energy(&model, &qt, &qdt).eps;
                let dv = potential_energy(&model, &qt).eps;
                let p_act: Vec<f64> = (0..3).map(|i| tau[i] * qd[i]).collect();
                let p_ext = f.dot(&Vector3::new(qd[O7], qd[O7 + 1], qd[O7 + 2]));
                let lhs = p_act.iter().sum::<f64>() + p_ext;
                let scale = p_act
                    .iter()
                    .chain([p_ext, dt, dv].iter())
                    .fold(0.0f64, |m, v| m.max(v.abs()));
                let e = rel_err(lhs, dt + dv, scale);
                assert!(
                    e < 1e-9,
                    "{name} {mode}: {lhs} vs {} (rel {e:.2e})",
                    dt + dv
                );
                worst = worst.max(e);
            }
        }
    }
    eprintln!("power balance, worst relative error: {worst:.2e}");
    assert!(worst < 1e-11, "worst relative power error {worst:.3e}");
}

#[test]
fn static_torques_equal_those_from_the_potential_energy() {
    let mut rng = ChaCha8Rng::seed_from_u64(SEED + 5);
    let mut worst = 0.0f64;
    for (name, model) in models() {
        // F = 0 as SPEC §4.3 states the check, and with the external force as well.
        let no_f = model.with_external_load(None).unwrap();
        for m in [&no_f, &model] {
            for mode in WorkingMode::all() {
                for _ in 0..10 {
                    let s = TaskState::at_rest(random_state(&mut rng, m, mode).x, mode);
                    let tau = inverse_dynamics(m, &s).unwrap();
                    let want = static_torques_from_potential(m, s.x, mode);
                    let e = (tau - want).norm() / want.norm();
                    assert!(e < 1e-11, "{name} {mode}: {tau} vs {want}");
                    worst = worst.max(e);
                }
            }
        }
    }
    eprintln!("static torques vs potential energy, worst relative error: {worst:.2e}");
    assert!(worst < 1e-12, "worst relative error {worst:.3e}");
}

#[test]
fn no_gravity_no_load_no_motion_gives_zero_torque() {
    let model = Model::default()
        .with_gravity(0.0)
        .unwrap()
        .with_payload(None)
        .unwrap()
        .with_external_load(None)
        .unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(SEED + 6);
    for mode in WorkingMode::all() {
        let s = TaskState::at_rest(random_state(&mut rng, &model, mode).x, mode);
        let sol = solve(&model, &s).unwrap();
        assert_eq!(sol.tau, Vector3::zeros(), "{mode}");
        assert_eq!(sol.lambda, SVector::<f64, 9>::zeros(), "{mode}");
    }
}

#[test]
fn torques_scale_with_masses_and_inertias_without_external_force() {
    let mut rng = ChaCha8Rng::seed_from_u64(SEED + 7);
    for (name, model) in models() {
        let m1 = model.with_external_load(None).unwrap();
        let m2 = m1.with_scaled_inertia(2.0).unwrap();
        for mode in WorkingMode::all() {
            for _ in 0..5 {
                let s = random_state(&mut rng, &m1, mode);
                let t1 = inverse_dynamics(&m1, &s).unwrap();
                let t2 = inverse_dynamics(&m2, &s).unwrap();
                assert!(
                    (t2 - 2.0 * t1).norm() < 1e-13 * t1.norm(),
                    "{name} {mode}: {t1} {t2}"
                );
            }
        }
        // With the external force the torques do not simply double.
        if model.external_force() != Vector3::zeros() {
            let s = random_state(&mut rng, &model, WorkingMode::OOO);
            let t1 = inverse_dynamics(&model, &s).unwrap();
            let t2 = inverse_dynamics(&model.with_scaled_inertia(2.0).unwrap(), &s).unwrap();
            assert!((t2 - 2.0 * t1).norm() > 1e-3 * t1.norm(), "{name}");
        }
    }
}

/// The platform bodies' total weight (N).
fn platform_weight(model: &Model) -> f64 {
    model.platform_bodies().map(|b| b.mass).sum::<f64>() * model.gravity()
}

#[test]
fn sphere_forces_balance_the_platform_at_rest() {
    let mut rng = ChaCha8Rng::seed_from_u64(SEED + 8);
    for (name, model) in models() {
        let no_f = model.with_external_load(None).unwrap();
        for m in [&no_f, &model] {
            let f = m.external_force();
            let w = platform_weight(m);
            for mode in WorkingMode::all() {
                let s = TaskState::at_rest(random_state(&mut rng, m, mode).x, mode);
                let sol = solve(m, &s).unwrap();
                let sum: Vector3<f64> = sol.sphere_forces.iter().sum();
                if f == Vector3::zeros() {
                    assert!((sum.z - w).abs() < 1e-12 * w, "{name} {mode}: {sum}");
                }
                // Σ f_i + F + weight = 0.
                let residual = sum + f - Vector3::new(0.0, 0.0, w);
                assert!(residual.norm() < 1e-12 * w, "{name} {mode}: {residual}");
                // Moments about O7: Σ r_i × f_i + Σ (h_k w) × (−m_k g e_z) = 0 (F acts at O7).
                let pose = Pose::new(m, s.x[0], s.x[1], s.x[2]).unwrap();
                let spheres = pose.sphere_centres();
                let mut moment = Vector3::zeros();
                for (s_i, f_i) in spheres.iter().zip(&sol.sphere_forces) {
                    moment += (s_i - pose.o7).cross(f_i);
                }
                for b in m.platform_bodies() {
                    moment += (pose.rotation * b.com_uvw()).cross(&Vector3::new(
                        0.0,
                        0.0,
                        -b.mass * m.gravity(),
                    ));
                }
                assert!(moment.norm() < 1e-12 * w, "{name} {mode}: {moment}");
            }
        }
    }
}

#[test]
fn sphere_forces_satisfy_newton_euler_for_the_moving_platform() {
    let mut rng = ChaCha8Rng::seed_from_u64(SEED + 9);
    for (name, model) in models() {
        let f = model.external_force();
        let g = model.gravity();
        for mode in WorkingMode::all() {
            for _ in 0..5 {
                let s = random_state(&mut rng, &model, mode);
                let sol = solve(&model, &s).unwrap();
                let (q, qd, qdd) = (sol.q, sol.q_dot, sol.q_ddot);
                let psi_t: [Dual2_64; 3] =
                    std::array::from_fn(|k| Dual2_64::new(q[PSI + k], qd[PSI + k], qdd[PSI + k]));
                let r = rotation_xyz(psi_t[0], psi_t[1], psi_t[2]);
                let rot = Matrix3::from_fn(|j, k| r[j][k].re);
                // (R c)¨ for a point c fixed in uvw, from the second derivative of R.
                let r_dd = Matrix3::from_fn(|j, k| r[j][k].v2);
                let psi_d: [Dual64; 3] =
                    std::array::from_fn(|k| Dual64::new(q[PSI + k], qd[PSI + k]));
                let psi_dd: [Dual64; 3] =
                    std::array::from_fn(|k| Dual64::new(qd[PSI + k], qdd[PSI + k]));
                let om = angular_velocity(psi_d, psi_dd);
                let omega = Vector3::new(om[0].re, om[1].re, om[2].re);
                let alpha = Vector3::new(om[0].eps, om[1].eps, om[2].eps);
                let o7_dd = Vector3::new(qdd[O7], qdd[O7 + 1], qdd[O7 + 2]);
                let o7 = Vector3::new(q[O7], q[O7 + 1], q[O7 + 2]);

                let mut force = f;
                let mut moment = Vector3::zeros();
                let mut inertia_force = Vector3::zeros();
                let mut inertia_moment = Vector3::zeros();
                for i in 0..3 {
                    force += sol.sphere_forces[i];
                    let r_i = rot * model.platform_joint(i);
                    moment += r_i.cross(&sol.sphere_forces[i]);
                }
                for b in model.platform_bodies() {
                    let h = rot * b.com_uvw();
                    let weight = Vector3::new(0.0, 0.0, -b.mass * g);
                    force += weight;
                    moment += h.cross(&weight);
                    let a_g = o7_dd + r_dd * b.com_uvw();
                    let i_w = rot * b.inertia_uvw() * rot.transpose();
                    inertia_force += a_g * b.mass;
                    inertia_moment +=
                        h.cross(&(a_g * b.mass)) + i_w * alpha + omega.cross(&(i_w * omega));
                }
                let scale = platform_weight(&model) + f.norm() + inertia_force.norm();
                assert!(
                    (force - inertia_force).norm() < 1e-11 * scale,
                    "{name} {mode}: {force} vs {inertia_force}"
                );
                assert!(
                    (moment - inertia_moment).norm() < 1e-11 * scale,
                    "{name} {mode}: {moment} vs {inertia_moment}"
                );
                assert!(
                    (o7 - Pose::new(&model, s.x[0], s.x[1], s.x[2]).unwrap().o7).norm() < 1e-15
                );
            }
        }
    }
}

#[test]
fn default_load_case_torques_are_finite_and_depend_on_the_load() {
    let d = Model::default();
    let s = TaskState {
        x: Vector3::new(0.9, (-10f64).to_radians(), 15f64.to_radians()),
        x_dot: Vector3::new(0.1, 0.2, -0.3),
        x_ddot: Vector3::new(0.5, -1.0, 1.5),
        mode: WorkingMode::OOO,
    };
    let full = inverse_dynamics(&d, &s).unwrap();
    let no_payload = inverse_dynamics(&d.with_payload(None).unwrap(), &s).unwrap();
    let no_force = inverse_dynamics(
        &d.with_external_load(Some(ExternalLoad {
            force: [0.0, 0.0, 0.0],
        }))
        .unwrap(),
        &s,
    )
    .unwrap();
    let none = inverse_dynamics(&d.with_external_load(None).unwrap(), &s).unwrap();
    assert!(full.iter().all(|t| t.is_finite()));
    assert!((full - no_payload).norm() > 1.0);
    assert!((full - no_force).norm() > 1.0);
    assert_eq!(no_force, none);
}

#[test]
fn singular_and_invalid_states_are_errors_not_panics() {
    let m = Model::default();
    // b = p: at the level pose every sphere is straight above its active axis, so at
    // z = l1 + l2 every leg is stretched.
    let s = TaskState::at_rest(Vector3::new(m.l1() + m.l2(), 0.0, 0.0), WorkingMode::OOO);
    match solve(&m, &s) {
        Err(e) if e.singularity().is_some() => {
            assert_eq!(e.singularity(), Some(rrs3::SingularityKind::Serial))
        }
        other => panic!("{other:?}"),
    }
    let mut s = TaskState::at_rest(Vector3::new(0.9, 0.1, 0.1), WorkingMode::OOO);
    s.x_ddot[1] = f64::NAN;
    assert!(matches!(
        solve(&m, &s),
        Err(DynamicsError::Kinematics(KinematicsError::NotFinite { .. }))
    ));
    let s = TaskState::at_rest(Vector3::new(3.0, 0.0, 0.0), WorkingMode::OOO);
    assert!(matches!(
        inverse_dynamics(&m, &s),
        Err(DynamicsError::Kinematics(
            KinematicsError::OutOfReach { .. }
        ))
    ));
}
