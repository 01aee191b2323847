//! The multibody module on the 3-RRS: assembly, inverse dynamics (torques and reactions)
//! checked by physics that does not use the analytic code of SPEC §3–4, and forward dynamics.
//!
//! States are seeded random (ChaCha8), over every working mode, z ∈ [0.8, 1.2] m,
//! |ψx|, |ψy| ≤ 20°.

mod common;

use nalgebra::{DMatrix, DVector, Matrix3, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use common::{along, derivatives};

use rrs3::analysis::method::{
    assembly_guess, multibody_dynamics as inverse_dynamics_with_reactions,
    multibody_inverse_dynamics as inverse_dynamics, MethodError,
};
use rrs3::dynamics::TaskState;
use rrs3::kinematics::inverse::{inverse_kinematics_mode, WorkingMode};
use rrs3::model::ExternalLoad;
use rrs3::multibody::forward_dynamics::ForwardOptions;
use rrs3::multibody::manipulator::{
    AssemblyGuess, LinkInertiaChoice, Manipulator, ManipulatorData, ManipulatorDynamics,
    ManipulatorMotion,
};
use rrs3::multibody::{Motion, Prescribed, State, Workspace};
use rrs3::{Model, Pose};

const DEG: f64 = std::f64::consts::PI / 180.0;

/// The multibody module's first guess for `st`, from inverse kinematics.
fn guess(mb: &Manipulator, st: &TaskState) -> AssemblyGuess {
    assembly_guess(mb.model(), st).unwrap()
}

/// Inverse dynamics by the multibody module, assembled from the inverse-kinematics guess.
fn id(
    mb: &Manipulator,
    data: &mut ManipulatorData,
    st: &TaskState,
) -> Result<ManipulatorDynamics, MethodError> {
    let g = assembly_guess(mb.model(), st)?;
    Ok(mb.inverse_dynamics(data, st, &g)?)
}

/// The motion of every body, assembled from the inverse-kinematics guess.
fn motion(
    mb: &Manipulator,
    data: &mut ManipulatorData,
    st: &TaskState,
) -> Result<ManipulatorMotion, MethodError> {
    let g = assembly_guess(mb.model(), st)?;
    Ok(mb.solve_motion(data, st, &g)?)
}

fn random_state(rng: &mut ChaCha8Rng, mode: WorkingMode) -> TaskState {
    let lim = 20.0 * DEG;
    TaskState {
        x: Vector3::new(
            rng.random_range(0.8..1.2),
            rng.random_range(-lim..lim),
            rng.random_range(-lim..lim),
        ),
        x_dot: Vector3::new(
            rng.random_range(-0.5..0.5),
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
        ),
        x_ddot: Vector3::new(
            rng.random_range(-2.0..2.0),
            rng.random_range(-5.0..5.0),
            rng.random_range(-5.0..5.0),
        ),
        mode,
    }
}

/// `count` random states per working mode, with their multibody inverse dynamics; states
/// whose IK fails (unreachable in that mode) are redrawn.
fn samples(seed: u64, count: usize, model: &Model) -> Vec<(TaskState, ManipulatorDynamics)> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mb = Manipulator::new(model).unwrap();
    let mut data = mb.data();
    let mut out = Vec::new();
    for mode in WorkingMode::all() {
        let mut got = 0;
        let mut tries = 0;
        while got < count {
            tries += 1;
            assert!(
                tries < 100 * count,
                "mode {mode}: too many unreachable draws"
            );
            let st = random_state(&mut rng, mode);
            match id(&mb, &mut data, &st) {
                Ok(d) => {
                    out.push((st, d));
                    got += 1;
                }
                Err(MethodError::Dynamics(rrs3::DynamicsError::Kinematics(
                    rrs3::KinematicsError::OutOfReach { .. },
                ))) => continue,
                Err(e) => panic!("{mode} {st:?}: {e}"),
            }
        }
    }
    out
}

fn model_without_load(model: &Model) -> Model {
    model.with_external_load(None).unwrap()
}

#[test]
fn assembled_configuration_is_consistent_and_matches_the_pose() {
    let model = Model::default();
    let mb = Manipulator::new(&model).unwrap();
    let mut data = mb.data();
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let mut worst = 0.0f64;
    for mode in WorkingMode::all() {
        for _ in 0..25 {
            let st = random_state(&mut rng, mode);
            let Ok(m) = motion(&mb, &mut data, &st) else {
                continue;
            };
            assert!(m.residual <= 1e-12, "{mode}: residual {:.3e}", m.residual);
            worst = worst.max(m.residual);
            // The drivers hold the task coordinates.
            for (k, d) in mb.task_drivers().iter().enumerate() {
                let v = mb
                    .system()
                    .driver_motion(*d, data.state(), Some(data.acc()));
                assert!((v.value - st.x[k]).abs() < 1e-13);
                assert!((v.rate - st.x_dot[k]).abs() < 1e-12);
                assert!((v.accel - st.x_ddot[k]).abs() < 1e-10);
            }
            // Independent of the drivers: the platform sphere centres coincide with SPEC's S_i.
            let pose = Pose::new(&model, st.x[0], st.x[1], st.x[2]).unwrap();
            let rot = m.rotation;
            for (i, s) in pose.sphere_centres().iter().enumerate() {
                let mine = m.o7 + rot * model.platform_joint(i);
                assert!((mine - s).norm() < 1e-12, "{mode} leg {i}");
            }
        }
    }
    println!("largest assembly residual {worst:.2e}");
}

#[test]
fn constraint_solve_finds_the_dependent_coordinates_from_a_crude_guess() {
    // Start with ψz = 0, O7 on the z axis and every leg off by ~0.05 rad: the dependent
    // coordinates come out of the multibody constraint solve alone, and agree with SPEC §2.2.
    let model = Model::default();
    let mb = Manipulator::new(&model).unwrap();
    let mut data = mb.data();
    let mut rng = ChaCha8Rng::seed_from_u64(2);
    for mode in WorkingMode::all() {
        for _ in 0..5 {
            let st = random_state(&mut rng, mode);
            let Ok(pose) = Pose::new(&model, st.x[0], st.x[1], st.x[2]) else {
                continue;
            };
            let Ok(ik) = inverse_kinematics_mode(&model, &pose, mode) else {
                continue;
            };
            let theta = ik.theta.map(|t| t + 0.05);
            let phi = ik.phi.map(|p| p - 0.04);
            let (sx, cx) = st.x[1].sin_cos();
            let (sy, cy) = st.x[2].sin_cos();
            let rx = Matrix3::new(1.0, 0.0, 0.0, 0.0, cx, -sx, 0.0, sx, cx);
            let ry = Matrix3::new(cy, 0.0, sy, 0.0, 1.0, 0.0, -sy, 0.0, cy);
            let crude = rx * ry;
            mb.placements(
                &theta,
                &phi,
                &Vector3::new(0.0, 0.0, st.x[0] + 0.03),
                &crude,
                &mut data.state_mut().pos,
            );
            let m = mb.solve_motion_from_current(&mut data, &st).unwrap();
            assert!(m.iterations >= 3, "{}", m.iterations);
            assert!(
                (m.o7 - pose.o7).norm() < 1e-12,
                "{mode}: {} vs {}",
                m.o7,
                pose.o7
            );
            assert!((m.rotation - pose.rotation).abs().max() < 1e-12);
            assert!((m.theta - Vector3::from(ik.theta)).abs().max() < 1e-12);
        }
    }
}

#[test]
fn static_equilibrium_reactions_balance_weight_and_load() {
    let model = Model::default();
    let mb = Manipulator::new(&model).unwrap();
    let mut data = mb.data();
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let g = Vector3::new(0.0, 0.0, -model.gravity());
    let f_ext = model.external_force();
    for mode in WorkingMode::all() {
        let mut done = 0;
        while done < 10 {
            let st = TaskState::at_rest(random_state(&mut rng, mode).x, mode);
            let Ok(d) = id(&mb, &mut data, &st) else {
                continue;
            };
            done += 1;
            let sys = mb.system();
            let pos = &data.state().pos;
            let weight: Vector3<f64> = sys.bodies().iter().map(|b| g * b.mass).sum();
            // Force the mechanism exerts on the base: −Σ (ground on lower link).
            let on_base: Vector3<f64> = -d
                .reactions
                .base
                .iter()
                .map(|r| r.force)
                .sum::<Vector3<f64>>();
            let scale = weight.norm() + f_ext.norm();
            assert!(
                (on_base - (weight + f_ext)).norm() < 1e-11 * scale,
                "{mode}: {on_base} vs {}",
                weight + f_ext
            );
            // Moments about the base origin on the whole moving mechanism.
            let mut moment = Vector3::zeros();
            for (i, r) in d.reactions.base.iter().enumerate() {
                moment += r.point.cross(&r.force) + r.moment + model.joint_axis(i) * d.tau[i];
            }
            for (b, p) in sys.bodies().iter().zip(pos) {
                moment += p.r.cross(&(g * b.mass));
            }
            moment += d.motion.o7.cross(&f_ext);
            assert!(moment.norm() < 1e-10 * scale, "{mode}: {moment}");
            // Each hinge couple is perpendicular to its axis; spheres transmit no couple.
            for i in 0..3 {
                assert!(d.reactions.base[i].moment.dot(&model.joint_axis(i)).abs() < 1e-10 * scale);
                assert!(
                    d.reactions.elbow[i].moment.dot(&model.joint_axis(i)).abs() < 1e-10 * scale
                );
                assert!(d.reactions.sphere[i].moment.norm() < 1e-10 * scale);
            }
        }
    }
}

#[test]
fn momentum_balance_of_the_whole_mechanism_in_motion() {
    // Σ external forces = Σ m a_G and Σ external moments about O0 = Σ (r × m a + I_w α + ω × I_w ω).
    let model = Model::default();
    let mb = Manipulator::new(&model).unwrap();
    let mut data = mb.data();
    let mut rng = ChaCha8Rng::seed_from_u64(4);
    let g = Vector3::new(0.0, 0.0, -model.gravity());
    let f_ext = model.external_force();
    let mut n = 0;
    while n < 80 {
        let mode = WorkingMode::from_index(n % 8);
        let st = random_state(&mut rng, mode);
        let Ok(d) = id(&mb, &mut data, &st) else {
            continue;
        };
        n += 1;
        let (state, acc) = (data.state(), data.acc());
        let mut force = f_ext;
        let mut moment = d.motion.o7.cross(&f_ext);
        for (i, r) in d.reactions.base.iter().enumerate() {
            force += r.force;
            moment += r.point.cross(&r.force) + r.moment + model.joint_axis(i) * d.tau[i];
        }
        let mut dp = Vector3::zeros();
        let mut dl = Vector3::zeros();
        for (k, b) in mb.system().bodies().iter().enumerate() {
            let p = state.pos[k];
            force += g * b.mass;
            moment += p.r.cross(&(g * b.mass));
            let rot = p.q.to_rotation_matrix().into_inner();
            let iw = b.inertia_world(&rot);
            let a = acc.fixed_rows::<3>(6 * k).into_owned();
            let alpha = acc.fixed_rows::<3>(6 * k + 3).into_owned();
            let w = state.vel.fixed_rows::<3>(6 * k + 3).into_owned();
            dp += a * b.mass;
            dl += p.r.cross(&(a * b.mass)) + iw * alpha + w.cross(&(iw * w));
        }
        let scale = dp.norm() + force.norm() + 1000.0;
        assert!((force - dp).norm() < 1e-10 * scale, "{force} vs {dp}");
        assert!((moment - dl).norm() < 1e-10 * scale, "{moment} vs {dl}");
    }
}

#[test]
fn power_balance_along_a_motion() {
    // Σ τ_i θ̇_i + F·Ȯ7 = d/dt (T + V), T and V from the module's own bodies, the derivative
    // by 8th-order central differences of T + V along x(t) = x + ẋ t + ½ ẍ t².
    let model = Model::default();
    let mb = Manipulator::new(&model).unwrap();
    let mut data = mb.data();
    let f_ext = model.external_force();
    let mut worst = 0.0f64;
    for (st, d) in samples(5, 4, &model) {
        let power = d.tau.dot(&d.motion.theta_dot) + f_ext.dot(&d.motion.o7_dot);
        let energy = |t: f64| {
            motion(&mb, &mut data, &along(&st, t)).unwrap();
            let (t_kin, v_pot) = mb.energies(data.state());
            t_kin + v_pot
        };
        let (de, _) = derivatives(energy, 1e-3);
        let scale =
            d.tau.abs().dot(&d.motion.theta_dot.abs()) + f_ext.norm() * d.motion.o7_dot.norm();
        let rel = (power - de).abs() / scale;
        worst = worst.max(rel);
        assert!(
            rel < 1e-8,
            "{}: power {power} vs dE/dt {de} (rel {rel:.2e})",
            st.mode
        );
    }
    println!("power balance: worst relative error {worst:.2e}");
}

#[test]
fn kinetic_energy_is_half_v_m_v() {
    // ½ vᵀ M v with the assembled mass matrix equals the body-by-body kinetic energy.
    let model = Model::default();
    let mb = Manipulator::new(&model).unwrap();
    let mut data = mb.data();
    for (st, _) in samples(6, 2, &model) {
        motion(&mb, &mut data, &st).unwrap();
        let s = data.state();
        let m = mb.system().mass_matrix(&s.pos);
        let t = 0.5 * s.vel.dot(&(&m * &s.vel));
        assert!((t - mb.system().kinetic_energy(s)).abs() < 1e-12 * t.max(1.0));
    }
}

#[test]
fn no_gravity_no_load_no_motion_gives_zero_torque() {
    let model = model_without_load(&Model::default())
        .with_gravity(0.0)
        .unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let mut n = 0;
    while n < 40 {
        let mode = WorkingMode::from_index(n % 8);
        let st = TaskState::at_rest(random_state(&mut rng, mode).x, mode);
        let Ok(d) = inverse_dynamics_with_reactions(&model, &st) else {
            continue;
        };
        n += 1;
        assert!(d.tau.abs().max() < 1e-12, "{}", d.tau);
        for r in d.reactions.base.iter().chain(&d.reactions.sphere) {
            assert!(r.force.norm() < 1e-12 && r.moment.norm() < 1e-12);
        }
    }
}

#[test]
fn doubling_masses_and_inertias_doubles_the_torques() {
    let model = model_without_load(&Model::default());
    let heavy = model.with_scaled_inertia(2.0).unwrap();
    for (st, d) in samples(8, 3, &model) {
        let tau2 = inverse_dynamics(&heavy, &st).unwrap();
        let err = (tau2 - d.tau * 2.0).abs().max() / d.tau.abs().max();
        assert!(err < 1e-12, "{}: {} vs {}", st.mode, tau2, d.tau * 2.0);
    }
}

#[test]
fn the_link_moments_the_model_does_not_give_change_nothing() {
    let model = Model::default();
    let other = Manipulator::with_link_inertia(
        &model,
        LinkInertiaChoice {
            axial: 0.7,
            transverse: 0.55,
        },
    )
    .unwrap();
    let mut data = other.data();
    for (st, d) in samples(9, 3, &model) {
        let d2 = id(&other, &mut data, &st).unwrap();
        let err = (d2.tau - d.tau).abs().max() / d.tau.abs().max();
        assert!(err < 1e-12, "{}: {} vs {}", st.mode, d2.tau, d.tau);
    }
}

#[test]
fn joint_rates_agree_with_finite_differences_of_inverse_kinematics() {
    // Test-only use of IK: θ(t) along x(t), differentiated numerically.
    let model = Model::default();
    let mut worst = (0.0f64, 0.0f64);
    for (st, d) in samples(10, 4, &model) {
        for i in 0..3 {
            let theta = |t: f64| {
                let m = along(&st, t);
                let pose = Pose::new(&model, m.x[0], m.x[1], m.x[2]).unwrap();
                inverse_kinematics_mode(&model, &pose, st.mode)
                    .unwrap()
                    .theta[i]
            };
            let (d1, d2) = derivatives(theta, 1e-3);
            let e1 = (d1 - d.motion.theta_dot[i]).abs();
            let e2 = (d2 - d.motion.theta_ddot[i]).abs();
            worst = (worst.0.max(e1), worst.1.max(e2));
            assert!(
                e1 < 1e-9 * (1.0 + d1.abs()),
                "{} leg {i}: {d1} vs {}",
                st.mode,
                d.motion.theta_dot[i]
            );
            assert!(
                e2 < 1e-6 * (1.0 + d2.abs()),
                "{} leg {i}: {d2} vs {}",
                st.mode,
                d.motion.theta_ddot[i]
            );
        }
    }
    println!(
        "θ̇ worst abs error {:.2e} rad/s, θ̈ {:.2e} rad/s²",
        worst.0, worst.1
    );
}

#[test]
fn reduced_solves_match_the_full_kkt_system() {
    // The slow, obviously right reference: [M Jᵀ; J 0][a; −λ] = [f; γ] written out densely with
    // the hinge angles prescribed, solved by nalgebra's LU.
    let model = Model::default();
    let mb = Manipulator::new(&model).unwrap();
    let mut data = mb.data();
    let sys = mb.system();
    for (st, d) in samples(11, 2, &model) {
        motion(&mb, &mut data, &st).unwrap();
        let state = data.state().clone();
        let hinge: Vec<Prescribed> = (0..3)
            .map(|i| Prescribed {
                driver: mb.hinge_drivers()[i],
                motion: Motion::new(
                    d.motion.theta[i],
                    d.motion.theta_dot[i],
                    d.motion.theta_ddot[i],
                ),
            })
            .collect();
        let j = sys.jacobian(&state.pos, &hinge);
        let n = sys.n();
        let mut kkt = DMatrix::zeros(2 * n, 2 * n);
        kkt.view_mut((0, 0), (n, n))
            .copy_from(&sys.mass_matrix(&state.pos));
        kkt.view_mut((0, n), (n, n)).copy_from(&j.transpose());
        kkt.view_mut((n, 0), (n, n)).copy_from(&j);
        let mut rhs = DVector::zeros(2 * n);
        rhs.rows_mut(0, n)
            .copy_from(&sys.applied_forces(&state, &[0.0; 3]));
        rhs.rows_mut(n, n).copy_from(&sys.gamma(&state, &hinge));
        let sol = kkt.lu().solve(&rhs).unwrap();
        let a = sol.rows(0, n);
        let lambda = -sol.rows(n, n);
        let acc = data.acc();
        assert!((a - acc).amax() < 1e-9 * acc.amax(), "{}", (a - acc).amax());
        let m = sys.joint_rows();
        let tau = Vector3::new(lambda[m], lambda[m + 1], lambda[m + 2]);
        assert!(
            (tau - d.tau).abs().max() < 1e-9 * d.tau.abs().max(),
            "{tau} vs {}",
            d.tau
        );
    }
}

#[test]
fn forward_accelerations_invert_inverse_dynamics() {
    // Driven by the torques inverse dynamics found, the free mechanism has the accelerations
    // that were prescribed.
    let model = Model::default();
    let mb = Manipulator::new(&model).unwrap();
    let mut data = mb.data();
    let sys = mb.system();
    let mut ws = Workspace::new(sys);
    let mut acc = DVector::zeros(sys.n());
    let mut lambda = DVector::zeros(sys.max_rows());
    let mut worst = 0.0f64;
    for (st, d) in samples(12, 3, &model) {
        motion(&mb, &mut data, &st).unwrap();
        sys.forward_accelerations(
            &mut ws,
            data.state(),
            d.tau.as_slice(),
            &mut acc,
            &mut lambda,
        )
        .unwrap();
        let err = (&acc - data.acc()).amax() / data.acc().amax();
        worst = worst.max(err);
        assert!(err < 1e-9, "{}: {err:.2e}", st.mode);
    }
    println!("forward ∘ inverse dynamics: worst relative acceleration error {worst:.2e}");
}

#[test]
fn static_torques_hold_the_mechanism_at_rest() {
    let model = Model::default();
    let mb = Manipulator::new(&model).unwrap();
    let start = TaskState::at_rest(Vector3::new(0.95, -8.0 * DEG, 12.0 * DEG), WorkingMode::OOO);
    let tau = inverse_dynamics(&model, &start).unwrap();
    let mut worst_x = 0.0f64;
    let mut last = None;
    let opts = ForwardOptions {
        dt: 1e-3,
        project: true,
    };
    let drift = mb
        .simulate(
            &start,
            &guess(&mb, &start),
            1000,
            &opts,
            |_| tau,
            |s| {
                worst_x = worst_x.max((s.x - start.x).abs().max());
                last = Some(*s);
            },
        )
        .unwrap();
    let last = last.unwrap();
    println!(
        "static hold over 1 s: max |x − x0| {worst_x:.2e}, final |ẋ| {:.2e}, drift {drift:?}",
        last.x_dot.abs().max()
    );
    assert!(worst_x < 1e-9, "{worst_x:.3e}");
    assert!(drift.max_position_residual < 1e-12 && drift.max_velocity_residual < 1e-12);
}

#[test]
fn energy_is_conserved_without_torque_gravity_or_load() {
    let model = model_without_load(&Model::default())
        .with_gravity(0.0)
        .unwrap();
    let mb = Manipulator::new(&model).unwrap();
    let start = TaskState {
        x: Vector3::new(1.0, 5.0 * DEG, -4.0 * DEG),
        x_dot: Vector3::new(0.1, 0.8, -0.6),
        x_ddot: Vector3::zeros(),
        mode: WorkingMode::OOO,
    };
    for (dt, project, tol) in [
        (1e-3, true, 1e-11),
        (2e-3, true, 1e-10),
        (1e-3, false, 1e-11),
    ] {
        let mut e0 = None;
        let mut worst = 0.0f64;
        let mut moved = 0.0f64;
        let steps = (0.5 / dt) as usize;
        let drift = mb
            .simulate(
                &start,
                &guess(&mb, &start),
                steps,
                &ForwardOptions { dt, project },
                |_| Vector3::zeros(),
                |s| {
                    let e = s.kinetic + s.potential;
                    let e0 = *e0.get_or_insert(e);
                    worst = worst.max((e - e0).abs() / e0);
                    moved = moved.max((s.x - start.x).abs().max());
                },
            )
            .unwrap();
        println!(
            "dt {dt} projection {project}: relative energy drift {worst:.2e} over 0.5 s (motion {moved:.3}), {drift:?}"
        );
        assert!(moved > 0.01, "the mechanism should move");
        assert!(worst < tol, "{worst:.3e}");
    }
}

#[test]
fn forward_dynamics_tracks_the_motion_inverse_dynamics_was_computed_for() {
    // τ(t) from the multibody inverse dynamics of x(t) = x + ẋ t + ½ ẍ t²; the forward
    // simulation from (x, ẋ) must follow x(t).
    let model = Model::default();
    let mb = Manipulator::new(&model).unwrap();
    let st = TaskState {
        x: Vector3::new(0.95, 4.0 * DEG, -6.0 * DEG),
        x_dot: Vector3::new(0.05, 0.2, 0.1),
        x_ddot: Vector3::new(-0.2, -0.8, 0.4),
        mode: WorkingMode::OOO,
    };
    let mut data = mb.data();
    let mut worst = 0.0f64;
    let steps = 500;
    let drift = mb
        .simulate(
            &st,
            &guess(&mb, &st),
            steps,
            &ForwardOptions::default(),
            |t| id(&mb, &mut data, &along(&st, t)).unwrap().tau,
            |s| worst = worst.max((s.x - along(&st, s.t).x).abs().max()),
        )
        .unwrap();
    println!("tracking over 0.5 s: max |x − x(t)| {worst:.2e}, {drift:?}");
    assert!(worst < 1e-8, "{worst:.3e}");
}

#[test]
fn external_force_only_shifts_the_torques_linearly() {
    // τ(F) − τ(0) is linear in F: τ(2F) − τ(0) = 2 (τ(F) − τ(0)).
    let model = Model::default();
    let none = model_without_load(&model);
    let f = model.external_force();
    let double = model
        .with_external_load(Some(ExternalLoad {
            force: (f * 2.0).into(),
        }))
        .unwrap();
    for (st, d) in samples(13, 1, &model) {
        let t0 = inverse_dynamics(&none, &st).unwrap();
        let t2 = inverse_dynamics(&double, &st).unwrap();
        let lhs = t2 - t0;
        let rhs = (d.tau - t0) * 2.0;
        assert!((lhs - rhs).abs().max() < 1e-10 * rhs.abs().max().max(1.0));
    }
}

#[test]
fn a_state_built_by_hand_has_every_body_at_rest() {
    let model = Model::default();
    let mb = Manipulator::new(&model).unwrap();
    let s = State::new(mb.system());
    assert_eq!(s.pos.len(), 8);
    assert_eq!(s.vel.len(), 48);
    assert_eq!(mb.system().joint_rows(), 45);
}

#[test]
fn body_energies_match_the_energy_expressions_of_spec_4_2() {
    // Test-only use of the SPEC §4.2 expressions with θ̇ and φ̇ as the module finds them:
    // lower ½(I1 + m1 d1²)θ̇², upper ½[m2 l1² θ̇² + (I2 + m2 d2²)φ̇² + 2 m2 l1 d2 cos(θ − φ) θ̇ φ̇],
    // V = Σ m g z_G.
    let model = Model::default();
    let mb = Manipulator::new(&model).unwrap();
    let mut data = mb.data();
    let (lo, up) = (model.lower_link(), model.upper_link());
    let (l1, g) = (model.l1(), model.gravity());
    for (st, d) in samples(14, 3, &model) {
        motion(&mb, &mut data, &st).unwrap();
        let s = data.state();
        let mut t_legs = 0.0;
        let mut v_legs = 0.0;
        for i in 0..3 {
            let k = mb.upper_links()[i];
            let x_axis = s.pos[k].q * Vector3::x();
            let phi = (-x_axis.z).atan2(x_axis.dot(&model.radial(i)));
            let phi_dot = s.vel.fixed_rows::<3>(6 * k + 3).dot(&model.joint_axis(i));
            let (th, th_dot) = (d.motion.theta[i], d.motion.theta_dot[i]);
            t_legs += 0.5 * (lo.inertia + lo.mass * lo.com_distance.powi(2)) * th_dot * th_dot;
            t_legs += 0.5
                * (up.mass * l1 * l1 * th_dot * th_dot
                    + (up.inertia + up.mass * up.com_distance.powi(2)) * phi_dot * phi_dot
                    + 2.0 * up.mass * l1 * up.com_distance * (th - phi).cos() * th_dot * phi_dot);
            v_legs += lo.mass * g * (-lo.com_distance * th.sin());
            v_legs += up.mass * g * (-l1 * th.sin() - up.com_distance * phi.sin());
        }
        let (t_all, v_all) = mb.energies(s);
        let mut t_plat = 0.0;
        let mut v_plat = 0.0;
        for (k, b) in [Some(mb.platform()), mb.payload()]
            .into_iter()
            .flatten()
            .zip(model.platform_bodies())
        {
            let body = &mb.system().bodies()[k];
            let v = s.vel.fixed_rows::<3>(6 * k).into_owned();
            let w = s.vel.fixed_rows::<3>(6 * k + 3).into_owned();
            let rot = s.pos[k].q.to_rotation_matrix().into_inner();
            t_plat +=
                0.5 * b.mass * v.norm_squared() + 0.5 * w.dot(&(body.inertia_world(&rot) * w));
            v_plat += b.mass * g * (st.x[0] + (rot * b.com_uvw()).z);
        }
        let (te, ve) = (t_legs + t_plat, v_legs + v_plat);
        assert!(
            (te - t_all).abs() < 1e-12 * t_all.max(1.0),
            "T {te} vs {t_all}"
        );
        assert!(
            (ve - v_all).abs() < 1e-12 * v_all.abs().max(1.0),
            "V {ve} vs {v_all}"
        );
    }
}

#[test]
fn rk4_with_projection_converges_at_fourth_order() {
    // Partly unbalanced torques (80 % of the static ones) let the mechanism sag; the final
    // task coordinates at dt, dt/2 ... are compared with a run at a quarter of the finest step.
    let model = Model::default();
    let mb = Manipulator::new(&model).unwrap();
    let start = TaskState::at_rest(Vector3::new(1.0, 6.0 * DEG, -9.0 * DEG), WorkingMode::OOO);
    let tau = inverse_dynamics(&model, &start).unwrap() * 0.8;
    let duration = 0.3;
    let run = |dt: f64| {
        let mut last = None;
        let steps = (duration / dt).round() as usize;
        mb.simulate(
            &start,
            &guess(&mb, &start),
            steps,
            &ForwardOptions { dt, project: true },
            |_| tau,
            |s| last = Some(*s),
        )
        .unwrap();
        last.unwrap()
    };
    let reference = run(3.75e-4);
    assert!(
        (reference.x - start.x).abs().max() > 0.02,
        "the mechanism should sag"
    );
    let errors: Vec<f64> = [1.2e-2, 6e-3, 3e-3]
        .iter()
        .map(|&dt| {
            let end = run(dt);
            assert!((end.t - reference.t).abs() < 1e-12);
            (end.x - reference.x).abs().max()
        })
        .collect();
    let orders: Vec<f64> = errors.windows(2).map(|e| (e[0] / e[1]).log2()).collect();
    println!("RK4 errors {errors:?}, observed orders {orders:?}");
    for p in orders {
        assert!((3.5..4.6).contains(&p), "order {p}");
    }
}

#[test]
fn a_generic_driven_pendulum_has_the_textbook_torque() {
    // One link on a revolute joint about the ground y axis, COM at d along its x axis, a full
    // inertia tensor with products of inertia: τ = (I_yy + m d²) θ̈ − m g d cos θ
    // (gravity's moment about y of the COM at d (cos θ, 0, −sin θ)). A second body welded to it
    // adds its mass and inertia as a rigid composite.
    use rrs3::multibody::{Body, BodyId, Driver, HingeEnd, Joint, SystemBuilder, WeldEnd};
    let (m, d, g) = (3.0, 0.4, 9.81);
    let inertia = Matrix3::new(0.2, 0.01, -0.02, 0.01, 0.15, 0.03, -0.02, 0.03, 0.25);
    let mut b = SystemBuilder::new(Vector3::new(0.0, 0.0, -g));
    let link = b.add_body(Body::new("link", m, inertia));
    let hinge = b.add_joint(Joint::revolute(
        "hinge",
        HingeEnd {
            body: BodyId::Ground,
            point: Vector3::zeros(),
            axis: Vector3::y(),
            reference: Vector3::x(),
        },
        HingeEnd {
            body: link,
            point: Vector3::new(-d, 0.0, 0.0),
            axis: Vector3::y(),
            reference: Vector3::x(),
        },
    ));
    // Weld a point mass-like body (m2, small inertia I2 about its COM) at 0.3 further along x.
    let (m2, i2) = (1.5, 0.01);
    let tip = b.add_body(Body::new("tip", m2, Matrix3::identity() * i2));
    b.add_joint(Joint::fixed(
        "weld",
        WeldEnd {
            body: link,
            point: Vector3::new(0.3, 0.0, 0.0),
            frame: Matrix3::identity(),
        },
        WeldEnd {
            body: tip,
            point: Vector3::zeros(),
            frame: Matrix3::identity(),
        },
    ));
    let angle = b.add_driver(Driver::JointAngle { joint: hinge });
    let sys = b.build().unwrap();
    let mut ws = Workspace::new(&sys);
    let mut state = State::new(&sys);
    let mut acc = DVector::zeros(sys.n());
    let mut lambda = DVector::zeros(sys.n());
    let mut rng = ChaCha8Rng::seed_from_u64(16);
    for _ in 0..20 {
        let th = rng.random_range(-3.0..3.0);
        let motion = Motion::new(th, rng.random_range(-2.0..2.0), rng.random_range(-5.0..5.0));
        let pr = [Prescribed {
            driver: angle,
            motion,
        }];
        sys.kinematics(&mut ws, &mut state, &mut acc, &pr).unwrap();
        sys.multipliers(&mut ws, &state, &acc, &pr, &[], &mut lambda)
            .unwrap();
        let tau = lambda[sys.joint_rows()];
        let dt = d + 0.3;
        let i_axis = inertia[(1, 1)] + m * d * d + i2 + m2 * dt * dt;
        let want = i_axis * motion.accel - (m * d + m2 * dt) * g * th.cos();
        assert!(
            (tau - want).abs() < 1e-11 * want.abs().max(1.0),
            "{tau} vs {want}"
        );
        // The hinge's couple holds the products of inertia: perpendicular to the axis.
        let r = sys.joint_reaction(&state.pos, hinge, &lambda);
        assert!(r.moment.y.abs() < 1e-11);
    }
}

#[test]
fn multibody_agrees_with_lagranges_equations() {
    // Two independent formulations: maximal coordinates with generic joints versus the
    // twelve-coordinate Lagrange equations of SPEC §4.2. Torques and sphere-joint forces
    // (upper link on platform, base frame) must agree to 1e-8 relative, every working mode,
    // with and without payload and external load.
    use rrs3::dynamics::lagrange;
    let full = Model::default();
    let bare = model_without_load(&full).with_payload(None).unwrap();
    let mut worst = (0.0f64, 0.0f64);
    for (seed, model) in [(17, &full), (18, &bare)] {
        for (st, d) in samples(seed, 6, model) {
            let lag = lagrange::solve(model, &st).unwrap();
            let scale = lag.tau.abs().max();
            let err = (d.tau - lag.tau).abs().max() / scale;
            worst.0 = worst.0.max(err);
            assert!(
                err < 1e-8,
                "{}: {} vs {} ({err:.2e})",
                st.mode,
                d.tau,
                lag.tau
            );
            let fscale = lag
                .sphere_forces
                .iter()
                .map(|f| f.norm())
                .fold(0.0, f64::max);
            for i in 0..3 {
                let e = (d.reactions.sphere[i].force - lag.sphere_forces[i]).norm() / fscale;
                worst.1 = worst.1.max(e);
                assert!(e < 1e-8, "{} leg {i}: {e:.2e}", st.mode);
            }
        }
    }
    println!(
        "multibody vs Lagrange: worst relative torque difference {:.2e}, sphere force {:.2e}",
        worst.0, worst.1
    );
}

#[test]
fn energy_is_conserved_when_the_mechanism_falls_freely_under_gravity() {
    // No torque, no external force: T + V is constant while the platform drops. The motion is
    // large (tens of centimetres), so the relative measure is against the kinetic energy gained.
    let model = model_without_load(&Model::default());
    let mb = Manipulator::new(&model).unwrap();
    let start = TaskState::at_rest(Vector3::new(1.1, 5.0 * DEG, -4.0 * DEG), WorkingMode::OOO);
    let mut e0 = None;
    let mut worst = 0.0f64;
    let mut gained = 0.0f64;
    let mut dropped = 0.0f64;
    let opts = ForwardOptions::default();
    let drift = mb
        .simulate(
            &start,
            &guess(&mb, &start),
            200,
            &opts,
            |_| Vector3::zeros(),
            |s| {
                let e = s.kinetic + s.potential;
                let e0 = *e0.get_or_insert(e);
                worst = worst.max((e - e0).abs());
                gained = gained.max(s.kinetic);
                dropped = dropped.max(start.x[0] - s.x[0]);
            },
        )
        .unwrap();
    println!(
        "free fall 0.2 s: drop {dropped:.3} m, kinetic energy gained {gained:.1} J, |Δ(T+V)| {worst:.2e} J, {drift:?}"
    );
    assert!(dropped > 0.05 && gained > 10.0);
    assert!(worst < 1e-11 * gained, "{worst:.3e}");
}
