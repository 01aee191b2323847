//! The structured Lagrange solve (`lagrange::solve`, `lagrange::coordinates`,
//! `lagrange::solve_state`) against the direct twelve-coordinate form kept as the reference
//! (`lagrange::reference`): torques, multipliers, sphere forces and every coordinate, rate
//! and acceleration to 1e-13 relative (divided by the singularity measure near
//! singularities), over seeded random states in all eight working modes on several
//! geometries (b ≠ p, general centres of mass and inertias, a drives section), near serial and
//! parallel singularities, and the same errors wherever the reference fails.

mod common;

use nalgebra::Vector3;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use common::models;
use num_dual::Dual64;
use rrs3::actuator::Actuator;
use rrs3::dynamics::energy::{energies, energy_rate_dual, kinetic_energy, potential_energy};
use rrs3::dynamics::lagrange::{self, reference, LagrangeConstants, LagrangeSolution};
use rrs3::dynamics::{virtual_work, TaskState};
use rrs3::kinematics::inverse::{
    inverse_kinematics_mode, solve_legs_cos_sin, JointCosSin, WorkingMode,
};
use rrs3::kinematics::singularity::{singularity_measures, SingularityMeasures};
use rrs3::kinematics::velocity::KinematicState;
use rrs3::state::{CoordinateRates, MechanismState};
use rrs3::trajectory::samples::analyse;
use rrs3::{Model, Pose};

const SEED: u64 = 0x1a9_fa57;
const TOL: f64 = 1e-13;

/// The models of [`models`] and the default one with a drives section.
fn all_models() -> Vec<(&'static str, Model)> {
    let mut all = models();
    let drive = Actuator {
        gear_ratio: 100.0,
        rotor_inertia: 1.2e-4,
        viscous: 2.0,
        coulomb: 5.0,
        ..Actuator::default()
    };
    let d = Model::default().with_actuator(Some(drive)).unwrap();
    all.push(("drives", d));
    all
}

/// A random task state over a wide box (z ∈ [0.6, 1.4] m, |ψ| ≤ 40°, |ż| ≤ 2 m/s,
/// |ψ̇| ≤ 3 rad/s, |z̈| ≤ 20 m/s², |ψ̈| ≤ 40 rad/s²), reachable or not.
fn wide_state(rng: &mut ChaCha8Rng, mode: WorkingMode) -> TaskState {
    let lim = 40f64.to_radians();
    TaskState {
        x: Vector3::new(
            rng.random_range(0.6..1.4),
            rng.random_range(-lim..lim),
            rng.random_range(-lim..lim),
        ),
        x_dot: Vector3::new(
            rng.random_range(-2.0..2.0),
            rng.random_range(-3.0..3.0),
            rng.random_range(-3.0..3.0),
        ),
        x_ddot: Vector3::new(
            rng.random_range(-20.0..20.0),
            rng.random_range(-40.0..40.0),
            rng.random_range(-40.0..40.0),
        ),
        mode,
    }
}

/// min(serial, parallel) singularity measure of a state's configuration, capped at 1.
fn measure(model: &Model, s: &TaskState) -> f64 {
    let pose = Pose::new(model, s.x[0], s.x[1], s.x[2]).unwrap();
    let joints = inverse_kinematics_mode(model, &pose, s.mode).unwrap();
    let m = singularity_measures(model, &pose, &joints);
    m.serial.min(m.parallel).min(1.0)
}

/// Largest relative difference of two vectors (relative to the larger norm, at least `floor`).
fn rel(a: &[f64], b: &[f64], floor: f64) -> f64 {
    let n = |v: &[f64]| v.iter().map(|x| x * x).sum::<f64>().sqrt();
    let d: Vec<f64> = a.iter().zip(b).map(|(x, y)| x - y).collect();
    n(&d) / n(a).max(n(b)).max(floor)
}

/// The worst relative difference between two Lagrange solutions over τ, λ, q, q̇, q̈.
fn solution_error(a: &LagrangeSolution, b: &LagrangeSolution) -> f64 {
    let wrap = |d: f64| d - 2.0 * std::f64::consts::PI * (d / (2.0 * std::f64::consts::PI)).round();
    let dq: Vec<f64> =
        a.q.iter()
            .zip(b.q.iter())
            .map(|(x, y)| wrap(x - y))
            .collect();
    [
        rel(a.tau.as_slice(), b.tau.as_slice(), 1e-6),
        rel(a.lambda.as_slice(), b.lambda.as_slice(), 1e-6),
        rel(&dq, &[0.0; 12], 1.0),
        rel(a.q_dot.as_slice(), b.q_dot.as_slice(), 1e-9),
        rel(a.q_ddot.as_slice(), b.q_ddot.as_slice(), 1e-9),
    ]
    .into_iter()
    .fold(0.0, f64::max)
}

fn mechanism_error(a: &MechanismState, b: &MechanismState) -> f64 {
    let [qa, qda, qdda] = lagrange::generalized(a);
    let [qb, qdb, qddb] = lagrange::generalized(b);
    [
        rel(qa.as_slice(), qb.as_slice(), 1.0),
        rel(qda.as_slice(), qdb.as_slice(), 1e-9),
        rel(qdda.as_slice(), qddb.as_slice(), 1e-9),
    ]
    .into_iter()
    .fold(0.0, f64::max)
}

#[test]
fn structured_solve_equals_the_reference_on_random_states() {
    let mut rng = ChaCha8Rng::seed_from_u64(SEED);
    let mut worst = 0.0f64;
    let mut compared = 0;
    for (name, model) in all_models() {
        for mode in WorkingMode::all() {
            let mut n = 0;
            while n < 40 {
                let s = wide_state(&mut rng, mode);
                let want = reference::solve(&model, &s);
                let got = lagrange::solve(&model, &s);
                let (Ok(want), Ok(got)) = (&want, &got) else {
                    assert_eq!(want, got, "{name} {mode} {s:?}");
                    continue;
                };
                n += 1;
                let e = solution_error(got, want) * measure(&model, &s).clamp(1e-3, 1.0);
                worst = worst.max(e);
                assert!(e < TOL, "{name} {mode}: {e:.2e}\n{got:?}\n{want:?}");
                let tau = lagrange::inverse_dynamics(&model, &s).unwrap();
                assert_eq!(tau, got.tau, "inverse_dynamics is solve's tau");
                let cs = lagrange::coordinates(&model, &s).unwrap();
                let cr = reference::coordinates(&model, &s).unwrap();
                assert!(mechanism_error(&cs, &cr) < TOL, "{name} {mode}");
                assert_eq!(cs.joints.mode, mode);
                compared += 1;
            }
        }
    }
    eprintln!("fast vs reference Lagrange: {compared} states, worst {worst:.2e} (x measure)");
}

/// The mechanism state of a trajectory sample: the pose and joints of `ks` and the rates and
/// accelerations of its velocity maps.
fn shared_state(ks: &KinematicState, s: &TaskState) -> MechanismState {
    let m = ks.motion(&s.x_ddot);
    let rates =
        |t: Vector3<f64>, p: Vector3<f64>, d: Vector3<f64>, x: Vector3<f64>| CoordinateRates {
            theta: t.into(),
            phi: p.into(),
            o7: Vector3::new(d.x, d.y, x.x),
            psi: Vector3::new(x.y, x.z, d.z),
        };
    MechanismState {
        pose: ks.pose,
        joints: ks.joints(),
        rate: rates(m.theta_dot, m.phi_dot, m.dependent_dot, s.x_dot),
        acceleration: rates(m.theta_ddot, m.phi_ddot, m.dependent_ddot, s.x_ddot),
    }
}

/// The models of [`all_models`] and the leg-length geometries of
/// [`common::leg_length_variants`], each also with the drives section of [`all_models`].
fn power_models() -> Vec<(String, Model)> {
    let mut out: Vec<(String, Model)> = all_models()
        .into_iter()
        .map(|(n, m)| (n.to_string(), m))
        .collect();
    let drive = out.last().unwrap().1.actuator().copied();
    for (name, m) in common::leg_length_variants(&Model::default()) {
        out.push((
            format!("{name} with drives"),
            m.with_actuator(drive).unwrap(),
        ));
        out.push((name, m));
    }
    out
}

/// The scale of the power terms of a state: |dT/dt| + |dV/dt| by the dual-number energies.
fn power_scale(model: &Model, state: &MechanismState) -> f64 {
    let [q, q_dot, q_ddot] = lagrange::generalized(state);
    let dq: [Dual64; 12] = std::array::from_fn(|j| Dual64::new(q[j], q_dot[j]));
    let dqd: [Dual64; 12] = std::array::from_fn(|j| Dual64::new(q_dot[j], q_ddot[j]));
    let (t, v) = energies(model, &dq, &dqd);
    t.eps.abs() + v.eps.abs()
}

/// A trajectory sample (`samples::analyse`) against the same quantities formed one by one:
/// every field bit for bit as the kinematic state, the virtual work, `solve_state` with the
/// joints solved again and the singularity measures give them; the energy rate and the
/// power residual to 1e-13 of the power scale Σ|τ_i θ̇_i| + |F·Ȯ7| + |dT/dt| + |dV/dt| with
/// the dual-number energy rate. The residual is itself round-off on that scale.
#[test]
fn trajectory_samples_equal_the_quantities_formed_one_by_one() {
    let mut rng = ChaCha8Rng::seed_from_u64(SEED + 6);
    let mut worst = [0.0f64; 2];
    for (name, model) in power_models() {
        let consts = LagrangeConstants::new(&model);
        for mode in WorkingMode::all() {
            let mut n = 0;
            while n < 10 {
                let s = wide_state(&mut rng, mode);
                let got = analyse(&model, 0.25, &s);
                let Ok(ks) = KinematicState::from_task(&model, &s.x, &s.x_dot, s.mode) else {
                    assert!(got.is_err(), "{name} {mode}");
                    continue;
                };
                let Ok(tau_vw) = virtual_work::torques(&model, &ks, &s.x_ddot) else {
                    assert!(got.is_err(), "{name} {mode}");
                    continue;
                };
                let state = shared_state(&ks, &s);
                let joints =
                    JointCosSin::of_mode(&solve_legs_cos_sin(&model, &ks.pose).unwrap(), mode);
                let Ok(lag) = lagrange::solve_state(&model, &consts, &state, &joints, &s) else {
                    assert!(got.is_err(), "{name} {mode}");
                    continue;
                };
                let got = got.unwrap();
                let m = ks.motion(&s.x_ddot);
                assert_eq!(got.x, [s.x, s.x_dot, s.x_ddot]);
                assert_eq!(got.theta[1], m.theta_dot);
                assert_eq!(got.theta[2], m.theta_ddot);
                assert_eq!(got.phi[2], m.phi_ddot);
                assert_eq!(got.dependent[2], m.dependent_ddot);
                assert_eq!(got.tau_virtual_work, tau_vw, "{name} {mode}");
                assert_eq!(got.tau_lagrange, lag.tau, "{name} {mode}");
                assert_eq!(got.sphere_forces, lag.sphere_forces, "{name} {mode}");
                assert_eq!(
                    got.singularity,
                    SingularityMeasures::from_constraints(&model, &ks.constraints)
                );
                let theta_dot = m.theta_dot;
                let actuator_power = tau_vw.dot(&theta_dot);
                assert_eq!(got.actuator_power, actuator_power);
                let [q, q_dot, q_ddot] = lagrange::generalized(&state);
                let rate = energy_rate_dual(&model, &q.into(), &q_dot.into(), &q_ddot.into());
                let external = model.external_force().dot(&state.rate.o7);
                let friction: f64 = model.actuator().map_or(0.0, |d| {
                    (0..3)
                        .map(|i| d.friction_torque(theta_dot[i]) * theta_dot[i])
                        .sum()
                });
                let residual = actuator_power + external - rate - friction;
                let scale = (0..3)
                    .map(|i| (tau_vw[i] * theta_dot[i]).abs())
                    .sum::<f64>()
                    + external.abs()
                    + power_scale(&model, &state);
                let e = [
                    (got.energy_rate - rate).abs() / scale,
                    (got.power_residual - residual).abs() / scale,
                ];
                for k in 0..2 {
                    worst[k] = worst[k].max(e[k]);
                }
                assert!(e[0] < TOL && e[1] < TOL, "{name} {mode}: {e:?}");
                assert!(got.power_residual.abs() < TOL * scale, "{name} {mode}");
                n += 1;
            }
        }
    }
    eprintln!(
        "samples vs one by one: energy rate {:.2e}, residual {:.2e}",
        worst[0], worst[1]
    );
}

/// The Lagrange path of a trajectory sample: the rates and accelerations of the velocity maps
/// of [`KinematicState`] and the left-hand sides and multipliers of [`lagrange::solve_state`].
#[test]
fn shared_kinematics_path_equals_the_reference() {
    let mut rng = ChaCha8Rng::seed_from_u64(SEED + 1);
    let mut worst = 0.0f64;
    for (name, model) in all_models() {
        let consts = LagrangeConstants::new(&model);
        for mode in WorkingMode::all() {
            let mut n = 0;
            while n < 20 {
                let s = wide_state(&mut rng, mode);
                let Ok(want) = reference::solve(&model, &s) else {
                    continue;
                };
                let ks = KinematicState::from_task(&model, &s.x, &s.x_dot, s.mode).unwrap();
                let state = shared_state(&ks, &s);
                let legs = solve_legs_cos_sin(&model, &ks.pose).unwrap();
                let joints = JointCosSin::of_mode(&legs, mode);
                let got = lagrange::solve_state(&model, &consts, &state, &joints, &s).unwrap();
                let e = solution_error(&got, &want) * measure(&model, &s).clamp(1e-3, 1.0);
                worst = worst.max(e);
                assert!(e < TOL, "{name} {mode}: {e:.2e}");
                n += 1;
            }
        }
    }
    eprintln!("shared-kinematics Lagrange vs reference: worst {worst:.2e} (x measure)");
}

/// Along a line towards a stretched leg (b = p, level pose, z → l1 + l2) and towards the
/// edge of the workspace, and at states of small parallel measure: the two forms agree to
/// 1e-13 divided by the measure, or fail with the same error.
#[test]
fn near_singularities_both_forms_agree_or_fail_alike() {
    let mut worst = 0.0f64;
    let mut check = |model: &Model, s: &TaskState| {
        let want = reference::solve(model, s);
        let got = lagrange::solve(model, s);
        match (&got, &want) {
            (Ok(g), Ok(w)) => {
                let e = solution_error(g, w) * measure(model, s).min(1.0);
                worst = worst.max(e);
                assert!(e < TOL, "{s:?}: {e:.2e}");
            }
            _ => assert_eq!(got, want, "{s:?}"),
        }
    };
    let m = Model::default();
    let reach = m.l1() + m.l2();
    for k in 0..=60 {
        // Distances 1e-1 .. 1e-13 of the stretched leg.
        let gap = 10f64.powf(-1.0 - 12.0 * k as f64 / 60.0);
        let mut s = TaskState::at_rest(Vector3::new(reach - gap, 0.0, 0.0), WorkingMode::OOO);
        s.x_dot = Vector3::new(0.01, 0.02, -0.03);
        s.x_ddot = Vector3::new(0.1, -0.2, 0.3);
        check(&m, &s);
    }
    // Random states of every model; those within 5e-2 of a parallel or serial singularity
    // are kept (found by rejection over a wider box).
    let mut rng = ChaCha8Rng::seed_from_u64(SEED + 2);
    let mut near = 0;
    for (_, model) in all_models() {
        for mode in WorkingMode::all() {
            for _ in 0..400 {
                let mut s = wide_state(&mut rng, mode);
                s.x[0] = rng.random_range(0.3..1.5);
                s.x[1] *= 1.5;
                s.x[2] *= 1.5;
                let Ok(pose) = Pose::new(&model, s.x[0], s.x[1], s.x[2]) else {
                    continue;
                };
                let Ok(joints) = inverse_kinematics_mode(&model, &pose, mode) else {
                    continue;
                };
                let ms = singularity_measures(&model, &pose, &joints);
                if ms.serial.min(ms.parallel) < 5e-2 {
                    near += 1;
                    check(&model, &s);
                }
            }
        }
    }
    assert!(near > 50, "only {near} states near a singularity");
    eprintln!("near singularities: {near} random states, worst {worst:.2e} (x measure)");
}

/// Invalid and unreachable states give the reference's errors, exactly.
#[test]
fn errors_are_those_of_the_reference() {
    let m = Model::default();
    let reach = m.l1() + m.l2();
    let mut states = vec![
        TaskState::at_rest(Vector3::new(reach, 0.0, 0.0), WorkingMode::OOO),
        TaskState::at_rest(Vector3::new(3.0, 0.0, 0.0), WorkingMode::OOO),
        TaskState::at_rest(Vector3::new(0.9, 3.0, 3.0), WorkingMode::OOO),
        TaskState::at_rest(Vector3::new(0.9, 0.1, f64::INFINITY), WorkingMode::OOO),
    ];
    for k in 0..6 {
        let mut s = TaskState::at_rest(Vector3::new(0.9, 0.1, 0.1), WorkingMode::OOO);
        if k < 3 {
            s.x_dot[k] = f64::NAN;
        } else {
            s.x_ddot[k - 3] = f64::NAN;
        }
        states.push(s);
    }
    // Compared as text: a NaN in an error is not equal to itself.
    let same = |a: String, b: String| assert_eq!(a, b);
    for s in &states {
        let want = reference::solve(&m, s);
        assert!(want.is_err(), "{s:?}");
        same(format!("{:?}", lagrange::solve(&m, s)), format!("{want:?}"));
        same(
            format!("{:?}", lagrange::inverse_dynamics(&m, s)),
            format!("{:?}", want.map(|w| w.tau)),
        );
        same(
            format!("{:?}", lagrange::coordinates(&m, s)),
            format!("{:?}", reference::coordinates(&m, s)),
        );
    }
}

/// The shared-trigonometry energies are the two energy definitions, bit for bit, values and
/// time derivatives (dual numbers along q̇, q̈).
#[test]
fn energies_are_the_kinetic_and_potential_energies() {
    use num_dual::Dual64;
    let mut rng = ChaCha8Rng::seed_from_u64(SEED + 3);
    let mut checked = 0;
    for (name, model) in all_models() {
        for mode in WorkingMode::all() {
            let s = wide_state(&mut rng, mode);
            let Ok(sol) = reference::solve(&model, &s) else {
                continue;
            };
            let q: [Dual64; 12] = std::array::from_fn(|j| Dual64::new(sol.q[j], sol.q_dot[j]));
            let qd: [Dual64; 12] =
                std::array::from_fn(|j| Dual64::new(sol.q_dot[j], sol.q_ddot[j]));
            let (t, v) = energies(&model, &q, &qd);
            assert_eq!(t, kinetic_energy(&model, &q, &qd), "{name} {mode}");
            assert_eq!(v, potential_energy(&model, &q), "{name} {mode}");
            assert!(t.re > 0.0 && t.eps.is_finite() && v.eps.is_finite());
            checked += 1;
        }
    }
    assert!(checked > 10, "{checked}");
}
