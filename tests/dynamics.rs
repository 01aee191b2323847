//! The checks of SPEC §4.3 across every inverse-dynamics method ([`Method::ALL`]):
//!
//! - agreement of virtual work with Lagrange's equations (≤ 1e-9) and with the independent
//!   multibody module (≤ 1e-8), in the workspace, over a much wider one, and approaching a
//!   serial singularity (within the conditioning there);
//! - torques equal to those of Lagrange's equations in the three independent coordinates with
//!   every derivative by automatic differentiation (a third derivation);
//! - power balance Σ τ_i θ̇_i + F·Ȯ7 = d(T + V)/dt with the rates and the derivative by AD;
//! - statics from the potential energy, by AD and by finite differences;
//! - zero torque without gravity, load or motion; torques doubling with masses and inertias;
//! - errors, never panics, for singular, unreachable and non-finite states.
//!
//! Every random state comes from a ChaCha8 generator with a fixed seed, in every working mode,
//! on the model variants of [`common::models_with_zero_gravity`].
mod common;

use nalgebra::{Matrix3, Vector3};
use num_dual::{Dual, Dual64, HyperDual64};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use common::{
    coordinates_by_ad, derivatives, models, models_with_zero_gravity, random_state, rel_err,
    static_torques_from_potential,
};
use rrs3::analysis::method::{InverseDynamics, MethodError, Multibody};
use rrs3::analysis::Method;
use rrs3::dynamics::energy::{kinetic_energy, potential_energy, O7};
use rrs3::dynamics::{lagrange, virtual_work, TaskState};
use rrs3::kinematics::inverse::{inverse_kinematics_mode, wrap_angle, WorkingMode};
use rrs3::pose::dependent_coordinates;
use rrs3::{DynamicsError, KinematicsError, Model, Pose};

const SEED: u64 = 0xd7_0a11;

/// Relative difference |a − b| / |b| of two torque vectors.
fn rel(a: &Vector3<f64>, b: &Vector3<f64>) -> f64 {
    (a - b).norm() / b.norm().max(f64::MIN_POSITIVE)
}

/// The power balance Σ τ_i θ̇_i + F·Ȯ7 = d/dt(T + V) for torques `tau` at `s`, as a relative
/// error against the largest term. Every rate comes from forward AD of the position-level code
/// (not from the method under test), and d/dt(T + V) from AD of the direct energies of
/// [`rrs3::dynamics::energy`] along q(t), q̇(t).
fn power_balance_error(model: &Model, s: &TaskState, tau: &Vector3<f64>) -> f64 {
    let (q, qd, qdd) = coordinates_by_ad(model, s);
    let qt: [Dual64; 12] = std::array::from_fn(|j| Dual64::new(q[j], qd[j]));
    let qdt: [Dual64; 12] = std::array::from_fn(|j| Dual64::new(qd[j], qdd[j]));
    let dt = kinetic_energy(model, &qt, &qdt).eps;
    let dv = potential_energy(model, &qt).eps;
    let p_act: [f64; 3] = std::array::from_fn(|i| tau[i] * qd[i]);
    let p_ext = model
        .external_force()
        .dot(&Vector3::new(qd[O7], qd[O7 + 1], qd[O7 + 2]));
    let scale = p_act
        .iter()
        .chain(&[p_ext, dt, dv])
        .fold(0.0f64, |m, v| m.max(v.abs()));
    rel_err(p_act.iter().sum::<f64>() + p_ext, dt + dv, scale)
}

/// θ (rad), O7 (m) and V (J) of the pose x in `mode`, from the f64 position code only: pose
/// constraints, inverse kinematics and the potential energy of the direct definition.
fn position_of(
    model: &Model,
    x: &Vector3<f64>,
    mode: WorkingMode,
) -> ([f64; 3], Vector3<f64>, f64) {
    let pose = Pose::new(model, x[0], x[1], x[2]).unwrap();
    let ik = inverse_kinematics_mode(model, &pose, mode).unwrap();
    let (o7x, o7y, psi_z, _) = dependent_coordinates(model.p(), x[1], x[2]);
    let q = [
        ik.theta[0],
        ik.theta[1],
        ik.theta[2],
        ik.phi[0],
        ik.phi[1],
        ik.phi[2],
        o7x,
        o7y,
        x[0],
        x[1],
        x[2],
        psi_z,
    ];
    (ik.theta, pose.o7, potential_energy(model, &q))
}

/// Static torques from finite differences of the potential energy: J_θᵀ τ = ∇_x V − J_O7ᵀ F
/// with J_θ, J_O7 and ∇_x V by 8th-order central differences (step 1e-3) of the f64 position
/// code. Independent of AD and of every inverse-dynamics method.
fn static_torques_by_finite_differences(
    model: &Model,
    x: &Vector3<f64>,
    mode: WorkingMode,
) -> Vector3<f64> {
    let (theta0, _, _) = position_of(model, x, mode);
    let f = model.external_force();
    let mut j_theta = Matrix3::zeros();
    let mut rhs = Vector3::zeros();
    for k in 0..3 {
        let at = |t: f64| position_of(model, &(x + Vector3::ith(k, t)), mode);
        for i in 0..3 {
            // θ is wrapped to (−π, π]: differentiate its continuous branch through θ(0).
            let (d, _) = derivatives(|t| theta0[i] + wrap_angle(at(t).0[i] - theta0[i]), 1e-3);
            j_theta[(i, k)] = d;
        }
        let (dv, _) = derivatives(|t| at(t).2, 1e-3);
        let d_o7 = Vector3::from_fn(|j, _| derivatives(|t| at(t).1[j], 1e-3).0);
        rhs[k] = dv - f.dot(&d_o7);
    }
    j_theta.transpose().lu().solve(&rhs).unwrap()
}

/// The reduced Lagrangian L̃(x, ẋ) = T(q(x), q̇) − V(q(x)) with q̇ = (∂q/∂x) ẋ (J), generic for
/// AD. q(x) (position code only) parametrizes the constraint manifold, so L̃ needs no
/// multipliers; q̇ comes from an inner dual number along ẋ.
fn reduced_lagrangian<T: rrs3::pose::Scalar>(
    model: &Model,
    mode: WorkingMode,
    x: [T; 3],
    x_dot: [T; 3],
) -> T {
    let xe: [Dual<T>; 3] = std::array::from_fn(|k| Dual::new(x[k], x_dot[k]));
    let q = common::q_of_x(model, mode, xe[0], xe[1], xe[2]);
    let (q, q_dot) = (q.map(|v| v.re), q.map(|v| v.eps));
    kinetic_energy(model, &q, &q_dot) - potential_energy(model, &q)
}

/// τ from Lagrange's equations in the independent coordinates x, every derivative by AD:
///
/// ```text
///   d/dt(∂L̃/∂ẋ_k) − ∂L̃/∂x_k = Σ_i τ_i ∂θ_i/∂x_k + F·∂O7/∂x_k      (k = 1, 2, 3)
/// ```
///
/// d/dt(∂L̃/∂ẋ_k) is the mixed second derivative of L̃ along the motion (x, ẋ) → (ẋ, ẍ) and
/// the seed ẋ_k (hyper-dual); ∂L̃/∂x_k, J_θ and J_O7 are first derivatives. This is a third
/// derivation of the inverse dynamics, sharing nothing with the methods but the direct
/// energies and the position code. Unlike the power balance it checks all three components,
/// so it also sees powerless terms (the gyroscopic ω × I_w ω, for one).
fn torques_by_reduced_lagrangian(model: &Model, s: &TaskState) -> Vector3<f64> {
    let mut g = Vector3::zeros();
    let mut j_theta = Matrix3::zeros();
    let f = model.external_force();
    for k in 0..3 {
        let seed = |j: usize| if j == k { 1.0 } else { 0.0 };
        let x: [HyperDual64; 3] =
            std::array::from_fn(|j| HyperDual64::new(s.x[j], s.x_dot[j], 0.0, 0.0));
        let xd: [HyperDual64; 3] =
            std::array::from_fn(|j| HyperDual64::new(s.x_dot[j], s.x_ddot[j], seed(j), 0.0));
        let ddt_dl_dxd = reduced_lagrangian(model, s.mode, x, xd).eps1eps2;
        let x: [Dual64; 3] = std::array::from_fn(|j| Dual64::new(s.x[j], seed(j)));
        let xd: [Dual64; 3] = std::array::from_fn(|j| Dual64::from_re(s.x_dot[j]));
        let dl_dx = reduced_lagrangian(model, s.mode, x, xd).eps;
        let q = common::q_of_x(model, s.mode, x[0], x[1], x[2]);
        for i in 0..3 {
            j_theta[(i, k)] = q[i].eps;
        }
        let d_o7 = Vector3::new(q[O7].eps, q[O7 + 1].eps, q[O7 + 2].eps);
        g[k] = ddt_dl_dxd - dl_dx - f.dot(&d_o7);
    }
    j_theta.transpose().lu().solve(&g).unwrap()
}

#[test]
fn every_method_equals_the_torques_of_the_reduced_lagrangian() {
    let mut rng = ChaCha8Rng::seed_from_u64(SEED + 11);
    let mut worst = [0.0f64; 3];
    for (name, model) in models_with_zero_gravity() {
        for mode in WorkingMode::all() {
            for _ in 0..8 {
                let s = random_state(&mut rng, &model, mode);
                let want = torques_by_reduced_lagrangian(&model, &s);
                for (k, method) in Method::ALL.into_iter().enumerate() {
                    let tau = method.inverse_dynamics(&model, &s).unwrap();
                    let e = rel(&tau, &want);
                    assert!(
                        e <= 1e-9,
                        "{method} {name} {mode} {s:?}: {tau} vs {want} ({e:.2e})"
                    );
                    worst[k] = worst[k].max(e);
                }
            }
        }
    }
    for (method, w) in Method::ALL.iter().zip(worst) {
        eprintln!("reduced Lagrangian by AD, {method}: worst relative {w:.2e}");
    }
}

#[test]
fn virtual_work_agrees_with_lagrange_and_multibody() {
    let mut rng = ChaCha8Rng::seed_from_u64(SEED);
    let (mut worst_lag, mut worst_mb) = (0.0f64, 0.0f64);
    let mut count = 0;
    for (name, model) in models_with_zero_gravity() {
        let mut ws = Multibody.prepare(&model).unwrap();
        for mode in WorkingMode::all() {
            for _ in 0..20 {
                let s = random_state(&mut rng, &model, mode);
                let vw = virtual_work::inverse_dynamics(&model, &s).unwrap();
                let lag = lagrange::inverse_dynamics(&model, &s).unwrap();
                let mbd = Multibody.dynamics(&mut ws, &model, &s).unwrap().tau;
                let (e_lag, e_mb) = (rel(&vw, &lag), rel(&vw, &mbd));
                assert!(
                    e_lag <= 1e-9,
                    "{name} {mode} {s:?}: {vw} vs Lagrange {lag} ({e_lag:.2e})"
                );
                assert!(
                    e_mb <= 1e-8,
                    "{name} {mode} {s:?}: {vw} vs multibody {mbd} ({e_mb:.2e})"
                );
                worst_lag = worst_lag.max(e_lag);
                worst_mb = worst_mb.max(e_mb);
                count += 1;
            }
        }
    }
    eprintln!(
        "{count} states: virtual work vs Lagrange worst relative {worst_lag:.2e}, vs multibody {worst_mb:.2e}"
    );
}

/// A state anywhere the pose is reachable in `mode`: z ∈ [0.3, 1.45] m, |ψx|, |ψy| ≤ 40°,
/// |ż| ≤ 1 m/s, |ψ̇| ≤ 2 rad/s, |z̈| ≤ 5 m/s², |ψ̈| ≤ 10 rad/s², and the smallest leg
/// |sin(φ − θ)| of its inverse kinematics. No distance from the singularities is imposed.
fn wide_state(rng: &mut ChaCha8Rng, model: &Model, mode: WorkingMode) -> (TaskState, f64) {
    let lim = 40f64.to_radians();
    loop {
        let x = Vector3::new(
            rng.random_range(0.3..1.45),
            rng.random_range(-lim..lim),
            rng.random_range(-lim..lim),
        );
        let Ok(pose) = Pose::new(model, x[0], x[1], x[2]) else {
            continue;
        };
        let Ok(ik) = inverse_kinematics_mode(model, &pose, mode) else {
            continue;
        };
        let sine = (0..3)
            .map(|i| (ik.phi[i] - ik.theta[i]).sin().abs())
            .fold(f64::INFINITY, f64::min);
        let s = TaskState {
            x,
            x_dot: Vector3::from_fn(|k, _| rng.random_range(-1.0..1.0) * [1.0, 2.0, 2.0][k]),
            x_ddot: Vector3::from_fn(|k, _| rng.random_range(-1.0..1.0) * [5.0, 10.0, 10.0][k]),
            mode,
        };
        return (s, sine);
    }
}

#[test]
fn the_methods_agree_over_the_whole_reachable_workspace() {
    // Random states far wider than random_state's, with no margin from the singularities:
    // either every method declines a state, or every method answers and they agree.
    let mut rng = ChaCha8Rng::seed_from_u64(SEED + 10);
    let (mut worst_lag, mut worst_mb, mut declined, mut n) = (0.0f64, 0.0f64, 0, 0);
    let mut least_sine = f64::INFINITY;
    for (name, model) in models_with_zero_gravity() {
        let mut ws = Multibody.prepare(&model).unwrap();
        for mode in WorkingMode::all() {
            for _ in 0..60 {
                let (s, sine) = wide_state(&mut rng, &model, mode);
                let vw = virtual_work::inverse_dynamics(&model, &s).map_err(MethodError::from);
                let lag = lagrange::inverse_dynamics(&model, &s).map_err(MethodError::from);
                let mbd = Multibody.dynamics(&mut ws, &model, &s).map(|d| d.tau);
                let (Ok(vw), Ok(lag), Ok(mbd)) = (&vw, &lag, &mbd) else {
                    assert!(
                        vw.is_err() && lag.is_err() && mbd.is_err(),
                        "{name} {mode} sine {sine:.2e}: {vw:?} {lag:?} {mbd:?}"
                    );
                    declined += 1;
                    continue;
                };
                n += 1;
                least_sine = least_sine.min(sine);
                let (e_lag, e_mb) = (rel(vw, lag), rel(vw, mbd));
                assert!(
                    e_lag <= 1e-9,
                    "{name} {mode} {s:?}: {vw} vs Lagrange {lag} ({e_lag:.2e})"
                );
                assert!(
                    e_mb <= 1e-8,
                    "{name} {mode} {s:?}: {vw} vs multibody {mbd} ({e_mb:.2e})"
                );
                worst_lag = worst_lag.max(e_lag);
                worst_mb = worst_mb.max(e_mb);
            }
        }
    }
    eprintln!(
        "wide workspace, {n} states (smallest leg sine {least_sine:.2e}, {declined} declined): virtual work vs Lagrange {worst_lag:.2e}, vs multibody {worst_mb:.2e}"
    );
}

#[test]
fn every_method_satisfies_the_power_balance() {
    let mut rng = ChaCha8Rng::seed_from_u64(SEED + 1);
    let mut worst = [0.0f64; 3];
    for (name, model) in models_with_zero_gravity() {
        for mode in WorkingMode::all() {
            for _ in 0..10 {
                let s = random_state(&mut rng, &model, mode);
                for (k, method) in Method::ALL.into_iter().enumerate() {
                    let tau = method.inverse_dynamics(&model, &s).unwrap();
                    let e = power_balance_error(&model, &s, &tau);
                    assert!(e <= 1e-9, "{method} {name} {mode} {s:?}: relative {e:.2e}");
                    worst[k] = worst[k].max(e);
                }
            }
        }
    }
    for (method, w) in Method::ALL.iter().zip(worst) {
        eprintln!("power balance, {method}: worst relative error {w:.2e}");
    }
}

#[test]
fn the_power_balance_detects_wrong_torques() {
    // The check is sharp: torques off by 1e-6 of their norm, in the direction that does work
    // along θ̇, break it by far more than its tolerance.
    let mut rng = ChaCha8Rng::seed_from_u64(SEED + 2);
    let model = Model::default();
    for mode in WorkingMode::all() {
        let s = random_state(&mut rng, &model, mode);
        let tau = virtual_work::inverse_dynamics(&model, &s).unwrap();
        let (_, qd, _) = coordinates_by_ad(&model, &s);
        let push = Vector3::new(qd[0].signum(), qd[1].signum(), qd[2].signum());
        let wrong = tau + push * (1e-6 * tau.norm());
        assert!(power_balance_error(&model, &s, &tau) < 1e-9);
        let e = power_balance_error(&model, &s, &wrong);
        assert!(e > 1e-8, "{mode}: {e:.2e}");
    }
}

#[test]
fn every_method_gives_the_static_torques_of_the_potential_energy() {
    let mut rng = ChaCha8Rng::seed_from_u64(SEED + 3);
    let mut worst = [0.0f64; 3];
    let mut worst_fd = 0.0f64;
    for (name, model) in models() {
        // F = 0 as SPEC §4.3 states the check, and with the external force as well.
        let no_f = model.with_external_load(None).unwrap();
        for m in [&no_f, &model] {
            for mode in WorkingMode::all() {
                for _ in 0..3 {
                    let s = TaskState::at_rest(random_state(&mut rng, m, mode).x, mode);
                    let by_ad = static_torques_from_potential(m, s.x, mode);
                    let by_fd = static_torques_by_finite_differences(m, &s.x, mode);
                    let e_fd = rel(&by_fd, &by_ad);
                    assert!(e_fd < 1e-8, "{name} {mode}: AD {by_ad} vs FD {by_fd}");
                    worst_fd = worst_fd.max(e_fd);
                    for (k, method) in Method::ALL.into_iter().enumerate() {
                        let tau = method.inverse_dynamics(m, &s).unwrap();
                        let e = rel(&tau, &by_ad);
                        assert!(
                            e <= 1e-9,
                            "{method} {name} {mode}: {tau} vs {by_ad} ({e:.2e})"
                        );
                        assert!(
                            rel(&tau, &by_fd) <= 1e-8,
                            "{method} {name} {mode}: {tau} vs {by_fd}"
                        );
                        worst[k] = worst[k].max(e);
                    }
                }
            }
        }
    }
    eprintln!(
        "static torques: potential by AD vs by finite differences, worst relative {worst_fd:.2e}"
    );
    for (method, w) in Method::ALL.iter().zip(worst) {
        eprintln!("static torques, {method} vs potential energy: worst relative {w:.2e}");
    }
}

#[test]
fn every_method_gives_zero_torque_without_gravity_load_or_motion() {
    let bare = Model::default()
        .with_gravity(0.0)
        .unwrap()
        .with_external_load(None)
        .unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(SEED + 4);
    for model in [bare.clone(), bare.with_payload(None).unwrap()] {
        for mode in WorkingMode::all() {
            for _ in 0..5 {
                let s = TaskState::at_rest(random_state(&mut rng, &model, mode).x, mode);
                for method in Method::ALL {
                    let tau = method.inverse_dynamics(&model, &s).unwrap();
                    assert!(tau.norm() < 1e-12, "{method} {mode} {s:?}: {tau}");
                }
            }
        }
    }
    // Not a vacuous check: the same poses under gravity need torque.
    let s = TaskState::at_rest(Vector3::new(0.9, 0.1, -0.1), WorkingMode::OOO);
    for method in Method::ALL {
        let tau = method.inverse_dynamics(&Model::default(), &s).unwrap();
        assert!(tau.norm() > 10.0, "{method}: {tau}");
    }
}

#[test]
fn every_method_doubles_the_torques_when_masses_and_inertias_double() {
    let mut rng = ChaCha8Rng::seed_from_u64(SEED + 5);
    let mut worst = [0.0f64; 3];
    for (name, model) in models() {
        let m1 = model.with_external_load(None).unwrap();
        let m2 = m1.with_scaled_inertia(2.0).unwrap();
        for mode in WorkingMode::all() {
            for _ in 0..4 {
                let s = random_state(&mut rng, &m1, mode);
                for (k, method) in Method::ALL.into_iter().enumerate() {
                    let t1 = method.inverse_dynamics(&m1, &s).unwrap();
                    let t2 = method.inverse_dynamics(&m2, &s).unwrap();
                    let e = rel(&t2, &(2.0 * t1));
                    assert!(e < 1e-12, "{method} {name} {mode}: {t1} {t2}");
                    worst[k] = worst[k].max(e);
                }
            }
        }
        // With the external force the torques do not simply double.
        if model.external_force() != Vector3::zeros() {
            let s = random_state(&mut rng, &model, WorkingMode::OOO);
            let heavy = model.with_scaled_inertia(2.0).unwrap();
            for method in Method::ALL {
                let t1 = method.inverse_dynamics(&model, &s).unwrap();
                let t2 = method.inverse_dynamics(&heavy, &s).unwrap();
                assert!(rel(&t2, &(2.0 * t1)) > 1e-3, "{method} {name}");
            }
        }
    }
    for (method, w) in Method::ALL.iter().zip(worst) {
        eprintln!("mass scaling, {method}: worst relative {w:.2e}");
    }
}

/// Whether `r` is one of the errors a serial singularity may give: the leg is stretched or
/// folded (`Singular`), or round-off put the sphere just outside the reach (`OutOfReach`).
fn is_serial_error(r: &Result<Vector3<f64>, MethodError>) -> bool {
    match r {
        Err(MethodError::Dynamics(DynamicsError::Kinematics(KinematicsError::OutOfReach {
            ..
        }))) => true,
        Err(e) => e.singularity() == Some(rrs3::SingularityKind::Serial),
        _ => false,
    }
}

/// The largest z at which the pose (ψx, ψy) is reachable, by bisection on the reach of the
/// inverse kinematics: there some leg is stretched.
fn highest_reachable_z(model: &Model, psi_x: f64, psi_y: f64) -> f64 {
    let reachable = |z: f64| {
        Pose::new(model, z, psi_x, psi_y)
            .and_then(|p| inverse_kinematics_mode(model, &p, WorkingMode::OOO))
            .is_ok()
    };
    let (mut lo, mut hi) = (0.5, 2.0 * (model.l1() + model.l2()));
    assert!(reachable(lo) && !reachable(hi));
    loop {
        let mid = 0.5 * (lo + hi);
        if mid <= lo || mid >= hi {
            return lo;
        }
        if reachable(mid) {
            lo = mid;
        } else {
            hi = mid;
        }
    }
}

#[test]
fn virtual_work_reports_serial_singularities_and_never_panics() {
    let rates = TaskState {
        x: Vector3::zeros(),
        x_dot: Vector3::new(0.1, -0.3, 0.2),
        x_ddot: Vector3::new(0.5, 1.0, -2.0),
        mode: WorkingMode::OOO,
    };
    let mut cases = Vec::new();
    for (name, model) in models() {
        // Level pose: every sphere is at ρ = p − b in its leg plane; at z = sqrt((l1 + l2)² − ρ²)
        // every leg is stretched, at z = sqrt((l1 − l2)² − ρ²) (if real) folded.
        let rho = model.p() - model.b();
        let stretched = ((model.l1() + model.l2()).powi(2) - rho * rho).sqrt();
        cases.push((name, model.clone(), Vector3::new(stretched, 0.0, 0.0)));
        let folded2 = (model.l1() - model.l2()).powi(2) - rho * rho;
        if folded2 > 0.0 {
            cases.push((name, model.clone(), Vector3::new(folded2.sqrt(), 0.0, 0.0)));
        }
        // Tilted poses: the highest reachable z has one leg stretched.
        let mut rng = ChaCha8Rng::seed_from_u64(SEED + 6);
        for _ in 0..4 {
            let (px, py) = (rng.random_range(-0.3..0.3), rng.random_range(-0.3..0.3));
            let z = highest_reachable_z(&model, px, py);
            cases.push((name, model.clone(), Vector3::new(z, px, py)));
        }
    }
    for (name, model, x) in cases {
        for mode in WorkingMode::all() {
            for s in [TaskState::at_rest(x, mode), TaskState { x, mode, ..rates }] {
                let r = virtual_work::inverse_dynamics(&model, &s).map_err(MethodError::from);
                assert!(is_serial_error(&r), "{name} {mode} x = {x}: {r:?}");
            }
        }
    }
}

#[test]
fn unreachable_and_invalid_states_are_errors_for_every_method() {
    let model = Model::default();
    let reach = model.l1() + model.l2();
    for method in Method::ALL {
        for mode in WorkingMode::all() {
            for x in [
                Vector3::new(3.0, 0.0, 0.0),          // far above the reach of every leg
                Vector3::new(reach + 1e-6, 0.0, 0.0), // just beyond the stretched legs
                Vector3::new(0.01, 0.0, 0.0),         // closer than |l1 − l2|
                Vector3::new(-3.0, 0.2, 0.1),         // far below the base
            ] {
                let r = method.inverse_dynamics(&model, &TaskState::at_rest(x, mode));
                assert!(
                    matches!(
                        r,
                        Err(MethodError::Dynamics(DynamicsError::Kinematics(
                            KinematicsError::OutOfReach { .. }
                        )))
                    ),
                    "{method} {mode} {x}: {r:?}"
                );
            }
            // ψz undefined: cos ψx + cos ψy ≤ 0.
            let s = TaskState::at_rest(Vector3::new(0.9, 2.0, 2.0), mode);
            let r = method.inverse_dynamics(&model, &s);
            assert!(
                matches!(
                    r,
                    Err(MethodError::Dynamics(DynamicsError::Kinematics(
                        KinematicsError::TiltOutOfRange { .. }
                    )))
                ),
                "{method} {mode}: {r:?}"
            );
            // Non-finite inputs in any of x, ẋ, ẍ.
            for k in 0..9 {
                let mut s = TaskState {
                    x: Vector3::new(0.9, 0.1, -0.1),
                    x_dot: Vector3::new(0.1, 0.2, 0.3),
                    x_ddot: Vector3::new(0.1, 0.2, 0.3),
                    mode,
                };
                let bad = [f64::NAN, f64::INFINITY, f64::NEG_INFINITY][k % 3];
                match k / 3 {
                    0 => s.x[k % 3] = bad,
                    1 => s.x_dot[k % 3] = bad,
                    _ => s.x_ddot[k % 3] = bad,
                }
                let r = method.inverse_dynamics(&model, &s);
                assert!(
                    matches!(
                        r,
                        Err(MethodError::Dynamics(DynamicsError::Kinematics(
                            KinematicsError::NotFinite { .. }
                        )))
                    ),
                    "{method} {mode} {s:?}: {r:?}"
                );
            }
        }
    }
}

#[test]
fn an_out_of_reach_error_names_the_leg_that_cannot_reach() {
    // Tilting about x lifts the sphere of leg 2 or 3 (leg 1 lies on the x axis): just below the
    // highest reachable z of such a pose only that leg fails once z is raised a little.
    let model = Model::default();
    for (psi_x, leg) in [(0.2, 2), (-0.2, 3)] {
        let z = highest_reachable_z(&model, psi_x, 0.0) + 1e-6;
        let s = TaskState::at_rest(Vector3::new(z, psi_x, 0.0), WorkingMode::OOO);
        for method in Method::ALL {
            match method.inverse_dynamics(&model, &s) {
                Err(MethodError::Dynamics(DynamicsError::Kinematics(
                    KinematicsError::OutOfReach {
                        leg: l, shortfall, ..
                    },
                ))) => {
                    assert_eq!(l, leg, "{method} ψx = {psi_x}");
                    assert!(shortfall > 0.0 && shortfall < 1e-5, "{method}: {shortfall}");
                }
                other => panic!("{method} ψx = {psi_x}: {other:?}"),
            }
        }
    }
}

#[test]
fn near_a_serial_singularity_the_methods_agree_within_its_conditioning() {
    // Approach the stretched leg of a tilted pose: z = z* − δz, δz = 10⁻¹ … 10⁻¹⁵ m. The leg's
    // |sin(φ − θ)| falls like √δz and the torques of a moving state grow without bound; the
    // round-off of z alone (ε z) moves them by a relative ~ε z / δz, so that is the agreement
    // to expect. Every method answers, or every method declines with a serial singularity:
    // none returns numbers where another finds the leg singular.
    let model = Model::default();
    let mut ws = Multibody.prepare(&model).unwrap();
    let mut answered = 0;
    for (px, py) in [(0.1, 0.05), (-0.2, 0.15), (0.05, -0.25)] {
        let z_star = highest_reachable_z(&model, px, py);
        for mode in WorkingMode::all() {
            for k in 1..=15 {
                let dz = 10f64.powi(-k);
                let s = TaskState {
                    x: Vector3::new(z_star - dz, px, py),
                    x_dot: Vector3::new(0.1, -0.3, 0.2),
                    x_ddot: Vector3::new(0.5, 1.0, -2.0),
                    mode,
                };
                let vw = virtual_work::inverse_dynamics(&model, &s).map_err(MethodError::from);
                let lag = lagrange::inverse_dynamics(&model, &s).map_err(MethodError::from);
                let mbd = Multibody.dynamics(&mut ws, &model, &s).map(|d| d.tau);
                match (&vw, &lag, &mbd) {
                    (Ok(vw), Ok(lag), Ok(mbd)) => {
                        answered += 1;
                        let bound = 1e-9 + 50.0 * f64::EPSILON * z_star / dz;
                        let (e_lag, e_mb) = (rel(vw, lag), rel(vw, mbd));
                        assert!(e_lag <= bound, "{mode} δz {dz:.0e}: Lagrange {e_lag:.2e}");
                        assert!(e_mb <= bound, "{mode} δz {dz:.0e}: multibody {e_mb:.2e}");
                    }
                    _ => {
                        for r in [&vw, &lag, &mbd] {
                            assert!(
                                is_serial_error(r),
                                "{mode} δz {dz:.0e}: {vw:?} {lag:?} {mbd:?}"
                            );
                        }
                    }
                }
            }
        }
    }
    assert!(answered >= 3 * 8 * 10, "only {answered} states answered");
}

/// A singularity only the dynamics meets keeps its one-line message and its kind through
/// `MethodError` (no source to add to the command line's error chain), and a kinematic error
/// keeps its variant, message and kind through both wrappers.
#[test]
fn dynamics_errors_keep_their_message_and_kind_through_method_error() {
    use rrs3::dynamics::error::{DynamicsSingularCause, LagrangeJacobian};
    use rrs3::error::SingularCause;
    use std::error::Error as _;
    let d = DynamicsError::singular(DynamicsSingularCause::PivotRatio {
        jacobian: LagrangeJacobian::Passive,
        ratio: 4.0e-12,
    });
    let m = MethodError::from(d.clone());
    assert_eq!(
        m.to_string(),
        "parallel (platform) singularity: passive-coordinate constraint Jacobian: pivot ratio = 4.000e-12"
    );
    assert_eq!(m.singularity(), Some(rrs3::SingularityKind::Parallel));
    assert!(m.source().is_none());
    assert_eq!(m, MethodError::Dynamics(d));
    let d = DynamicsError::singular(DynamicsSingularCause::LegFlagged {
        leg: 3,
        measure: 2.0e-10,
    });
    let m = MethodError::from(d);
    assert_eq!(
        m.to_string(),
        "serial (leg) singularity: leg 3: |sin(phi - theta)| = 2.000e-10"
    );
    assert_eq!(m.singularity(), Some(rrs3::SingularityKind::Serial));
    let k = KinematicsError::singular(SingularCause::LegStretchedOrFolded {
        leg: 1,
        stretched: true,
        measure: 1e-12,
        threshold: 1e-9,
    });
    let m = MethodError::from(k.clone());
    assert_eq!(
        m,
        MethodError::Dynamics(DynamicsError::Kinematics(k.clone()))
    );
    assert_eq!(m.to_string(), k.to_string());
    assert_eq!(m.singularity(), Some(rrs3::SingularityKind::Serial));
    let m = MethodError::from(DynamicsError::TorqueNotFinite {
        name: "actuator torque",
        value: f64::INFINITY,
    });
    assert_eq!(
        m.to_string(),
        "actuator torque = inf is not a finite number"
    );
    assert_eq!(m.singularity(), None);
}
