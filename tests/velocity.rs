//! Velocity and acceleration maps (SPEC §3.3) checked by independent means:
//!
//! - every Jacobian against forward-mode automatic differentiation (num-dual `Dual64`) of the
//!   generic position-level code (`dependent_coordinates`, `sphere_centres_of`,
//!   `joint_angles_generic`, `rotation_xyz`);
//! - every second-order term J̇ẋ against d²/ds² q(x + s ẋ) by `Dual2_64` (= ẋᵀ H ẋ), and the
//!   platform's angular quantities against ω = vee(Ṙ Rᵀ), α = vee(R̈ Rᵀ) by AD of R;
//! - round trips task → joint → task in every working mode;
//! - the singularity measures and errors at constructed serial and parallel singularities;
//! - the `rrs3 velocity` command end to end.
//!
//! Random states are drawn from a seeded ChaCha8 generator; states near a singularity
//! (serial measure < 0.05 or parallel measure < 0.02) are rejected, since there the maps'
//! conditioning, not their correctness, limits the agreement.

mod common;

use common::cli::WORKED_EXAMPLE_MOTION;
use nalgebra::{Matrix3, Vector3};
use num_dual::{Dual2_64, Dual64, HyperDual64};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use rrs3::kinematics::acceleration::task_accelerations;
use rrs3::kinematics::inverse::{
    inverse_kinematics_mode, joint_angles_generic, IkSolution, WorkingMode,
};
use rrs3::kinematics::singularity::{singularity_measures, PARALLEL_KIND, SERIAL_KIND};
use rrs3::kinematics::velocity::{task_rates, KinematicState, TaskMap};
use rrs3::model::{ALPHA, DEFAULT_MODEL_TOML};
use rrs3::pose::{dependent_coordinates, sphere_centres_of, Scalar};
use rrs3::{KinematicsError, Model, Pose};

/// Required agreement of analytic maps with automatic differentiation (relative).
const AD_TOL: f64 = 1e-10;
/// States per working mode and model.
const STATES_PER_MODE: usize = 60;

/// The default model, and a second geometry with b ≠ p, other centres of mass and no payload.
fn models() -> Vec<(&'static str, Model)> {
    let other = DEFAULT_MODEL_TOML
        .replace("base_radius = 0.544", "base_radius = 0.61")
        .replace("platform_radius = 0.544", "platform_radius = 0.38")
        .replace("com_distance = 0.200", "com_distance = 0.33")
        .replace("com_offset = 0.150", "com_offset = -0.07");
    let other = other.split("[payload]").next().unwrap().to_string()
        + "[external_load]\nforce = [100.0, 200.0, 150.0]\n";
    vec![
        ("default", Model::default()),
        ("b != p", Model::from_toml_str(&other, "other").unwrap()),
    ]
}

/// A random non-singular state (x, ẋ, ẍ) in `mode`, with its pose and IK solution.
struct Sample {
    x: Vector3<f64>,
    x_dot: Vector3<f64>,
    x_ddot: Vector3<f64>,
    pose: Pose,
    joints: IkSolution,
}

fn samples(model: &Model, mode: WorkingMode, rng: &mut ChaCha8Rng, n: usize) -> Vec<Sample> {
    let mut out = Vec::new();
    let mut tries = 0;
    while out.len() < n {
        tries += 1;
        assert!(tries < 200 * n, "too few reachable states in mode {mode}");
        let x = Vector3::new(
            rng.random_range(0.4..1.45),
            rng.random_range(-0.6..0.6),
            rng.random_range(-0.6..0.6),
        );
        let Ok(pose) = Pose::new(model, x.x, x.y, x.z) else {
            continue;
        };
        let Ok(joints) = inverse_kinematics_mode(model, &pose, mode) else {
            continue;
        };
        let m = singularity_measures(model, &pose, &joints);
        if m.serial < 0.05 || m.parallel < 0.02 {
            continue;
        }
        let x_dot = Vector3::new(
            rng.random_range(-0.5..0.5),
            rng.random_range(-2.0..2.0),
            rng.random_range(-2.0..2.0),
        );
        let x_ddot = Vector3::new(
            rng.random_range(-3.0..3.0),
            rng.random_range(-10.0..10.0),
            rng.random_range(-10.0..10.0),
        );
        out.push(Sample {
            x,
            x_dot,
            x_ddot,
            pose,
            joints,
        });
    }
    out
}

/// Every position-level quantity whose rate the state maps, as generic 3-vectors, in the
/// order of [`analytic_maps`]; computed only from the generic position code.
fn positions<T: Scalar>(model: &Model, mode: WorkingMode, x: [T; 3]) -> Vec<[T; 3]> {
    let [z, psi_x, psi_y] = x;
    let (o7x, o7y, psi_z, r) = dependent_coordinates(model.p(), psi_x, psi_y);
    let s = sphere_centres_of(model.p(), z, psi_x, psi_y);
    let (theta, phi) = joint_angles_generic(model, mode, z, psi_x, psi_y);
    let (l1, d1, d2) = (
        model.l1(),
        model.lower_link().com_distance,
        model.upper_link().com_distance,
    );
    let link = |i: usize, a: T| {
        let (sn, c) = ALPHA[i].sin_cos();
        [a.cos() * c, a.cos() * sn, -a.sin()]
    };
    let mut out = vec![[o7x, o7y, psi_z], [o7x, o7y, z]];
    out.extend(s);
    out.push(theta);
    out.push(phi);
    for (i, &t) in theta.iter().enumerate() {
        let b = model.base_joint(i);
        let e = link(i, t);
        out.push(std::array::from_fn(|k| e[k] * d1 + b[k]));
    }
    for i in 0..3 {
        let b = model.base_joint(i);
        let (e, f) = (link(i, theta[i]), link(i, phi[i]));
        out.push(std::array::from_fn(|k| e[k] * l1 + f[k] * d2 + b[k]));
    }
    for body in model.platform_bodies() {
        let o7 = [o7x, o7y, z];
        let c = body.com_uvw();
        out.push(std::array::from_fn(|k| {
            o7[k] + r[k][0] * c.x + r[k][1] * c.y + r[k][2] * c.z
        }));
    }
    out
}

/// The analytic maps in the order of [`positions`].
fn analytic_maps(st: &KinematicState) -> Vec<(String, TaskMap)> {
    let mut out = vec![
        ("dependent".to_string(), st.dependent),
        ("o7".to_string(), st.o7),
    ];
    for (i, m) in st.spheres.iter().enumerate() {
        out.push((format!("sphere {}", i + 1), *m));
    }
    out.push(("theta".into(), st.theta));
    out.push(("phi".into(), st.phi));
    for (i, b) in st.lower.iter().enumerate() {
        out.push((format!("lower link {} com", i + 1), b.v));
    }
    for (i, b) in st.upper.iter().enumerate() {
        out.push((format!("upper link {} com", i + 1), b.v));
    }
    for (k, b) in st.platform_bodies().enumerate() {
        out.push((format!("platform body {k} com"), b.v));
    }
    out
}

/// The platform rotation R(x) of the generic code, as a 3×3 array.
fn rotation<T: Scalar>(model: &Model, x: [T; 3]) -> [[T; 3]; 3] {
    dependent_coordinates(model.p(), x[1], x[2]).3
}

/// vee of the antisymmetric part of M.
fn vee(m: &Matrix3<f64>) -> Vector3<f64> {
    0.5 * Vector3::new(
        m[(2, 1)] - m[(1, 2)],
        m[(0, 2)] - m[(2, 0)],
        m[(1, 0)] - m[(0, 1)],
    )
}

/// Relative difference of two matrices: max |Δ| / max |reference|.
fn rel_mat(got: &Matrix3<f64>, want: &Matrix3<f64>) -> f64 {
    (got - want).amax() / want.amax().max(f64::MIN_POSITIVE)
}

/// Relative difference of two vectors, with a scale floor for vectors that are nearly zero
/// by coincidence: max |Δ| / max(max |reference|, floor).
fn rel_vec(got: &Vector3<f64>, want: &Vector3<f64>, floor: f64) -> f64 {
    (got - want).amax() / want.amax().max(floor)
}

/// Jacobian of the generic quantities by forward AD, one column per task direction.
fn ad_jacobians(model: &Model, mode: WorkingMode, x: &Vector3<f64>) -> Vec<Matrix3<f64>> {
    let cols: Vec<Vec<[Dual64; 3]>> = (0..3)
        .map(|k| {
            let xd: [Dual64; 3] =
                std::array::from_fn(|j| Dual64::new(x[j], if j == k { 1.0 } else { 0.0 }));
            positions(model, mode, xd)
        })
        .collect();
    (0..cols[0].len())
        .map(|q| Matrix3::from_fn(|r, k| cols[k][q][r].eps))
        .collect()
}

/// (d/ds, d²/ds²) of the generic quantities along x + s ẋ, by `Dual2_64`.
fn ad_along(
    model: &Model,
    mode: WorkingMode,
    x: &Vector3<f64>,
    x_dot: &Vector3<f64>,
) -> Vec<(Vector3<f64>, Vector3<f64>)> {
    let xd: [Dual2_64; 3] = std::array::from_fn(|j| Dual2_64::new(x[j], x_dot[j], 0.0));
    positions(model, mode, xd)
        .iter()
        .map(|q| {
            (
                Vector3::from_fn(|r, _| q[r].v1),
                Vector3::from_fn(|r, _| q[r].v2),
            )
        })
        .collect()
}

/// Per component of each quantity, Σ_jk |H_jk ẋ_j ẋ_k| with H its Hessian by `HyperDual64`:
/// the size of the terms whose sum is ẋᵀHẋ, the scale of the rounding error of any way of
/// computing it (and ≥ |ẋᵀHẋ|, so never a looser measure than the plain relative error).
fn ad_term_scale(
    model: &Model,
    mode: WorkingMode,
    x: &Vector3<f64>,
    x_dot: &Vector3<f64>,
) -> Vec<Vector3<f64>> {
    let mut scale: Vec<Vector3<f64>> = Vec::new();
    for j in 0..3 {
        for k in 0..3 {
            let xd: [HyperDual64; 3] = std::array::from_fn(|m| {
                let unit = |n: usize| if m == n { 1.0 } else { 0.0 };
                HyperDual64::new(x[m], unit(j), unit(k), 0.0)
            });
            let q = positions(model, mode, xd);
            scale.resize(q.len(), Vector3::zeros());
            for (sc, qi) in scale.iter_mut().zip(&q) {
                for r in 0..3 {
                    sc[r] += (qi[r].eps1eps2 * x_dot[j] * x_dot[k]).abs();
                }
            }
        }
    }
    scale
}

#[test]
fn jacobians_match_automatic_differentiation() {
    let mut rng = ChaCha8Rng::seed_from_u64(0x5eed_0001);
    let mut worst = (0.0, String::new());
    for (name, model) in models() {
        for mode in WorkingMode::all() {
            for s in samples(&model, mode, &mut rng, STATES_PER_MODE) {
                let st = KinematicState::new(&model, &s.pose, &s.joints, &s.x_dot).unwrap();
                let ad = ad_jacobians(&model, mode, &s.x);
                let maps = analytic_maps(&st);
                assert_eq!(ad.len(), maps.len());
                for ((what, map), want) in maps.iter().zip(&ad) {
                    let e = rel_mat(&map.j, want);
                    if e > worst.0 {
                        worst = (e, format!("{name} {mode} {what} at x = {:?}", s.x));
                    }
                }
                // Angular velocities: the platform's from [ω]× = Ṙ Rᵀ by AD of R; the links'
                // are θ̇ a_i and φ̇ a_i with the AD rates of θ and φ.
                let r0 = Matrix3::from_fn(|j, k| rotation(&model, s.x.into())[j][k]);
                let j_omega = Matrix3::from_fn(|row, k| {
                    let xd: [Dual64; 3] = std::array::from_fn(|j| {
                        Dual64::new(s.x[j], if j == k { 1.0 } else { 0.0 })
                    });
                    let r = rotation(&model, xd);
                    vee(&(Matrix3::from_fn(|a, b| r[a][b].eps) * r0.transpose()))[row]
                });
                let (j_theta, j_phi) = (ad[5], ad[6]);
                let mut pairs = vec![
                    ("platform omega".to_string(), st.omega.j, j_omega),
                    (
                        "platform body omega".to_string(),
                        st.platform.omega.j,
                        j_omega,
                    ),
                ];
                for i in 0..3 {
                    let a = model.joint_axis(i);
                    pairs.push((
                        format!("lower {} omega", i + 1),
                        st.lower[i].omega.j,
                        a * j_theta.row(i),
                    ));
                    pairs.push((
                        format!("upper {} omega", i + 1),
                        st.upper[i].omega.j,
                        a * j_phi.row(i),
                    ));
                }
                for (what, got, want) in pairs {
                    let e = rel_mat(&got, &want);
                    if e > worst.0 {
                        worst = (e, format!("{name} {mode} {what} at x = {:?}", s.x));
                    }
                }
            }
        }
    }
    println!(
        "worst relative Jacobian error vs AD: {:.3e} ({})",
        worst.0, worst.1
    );
    assert!(worst.0 < AD_TOL, "{:.3e}: {}", worst.0, worst.1);
}

#[test]
fn second_order_terms_match_automatic_differentiation() {
    let mut rng = ChaCha8Rng::seed_from_u64(0x5eed_0002);
    let mut worst = (0.0, String::new());
    let mut worst_rate: f64 = 0.0;
    for (name, model) in models() {
        for mode in WorkingMode::all() {
            for s in samples(&model, mode, &mut rng, STATES_PER_MODE) {
                let st = KinematicState::new(&model, &s.pose, &s.joints, &s.x_dot).unwrap();
                let ad = ad_along(&model, mode, &s.x, &s.x_dot);
                let scale = ad_term_scale(&model, mode, &s.x, &s.x_dot);
                for (((what, map), (d1, d2)), sc) in analytic_maps(&st).iter().zip(&ad).zip(&scale)
                {
                    worst_rate = worst_rate.max(rel_vec(&map.rate(&s.x_dot), d1, 1e-300));
                    let e = rel_vec(&map.jdot_xdot, d2, sc.amax());
                    if e > worst.0 {
                        worst = (
                            e,
                            format!(
                                "{name} {mode} {what} at x = {:?}, x_dot = {:?}: {:?} vs {:?}",
                                s.x, s.x_dot, map.jdot_xdot, d2
                            ),
                        );
                    }
                }
                // Platform angular acceleration at ẍ = 0: α = vee(R̈ Rᵀ) (the part R'R'ᵀ is
                // symmetric), with R̈ = d²/ds² R(x + s ẋ).
                let xd: [Dual2_64; 3] =
                    std::array::from_fn(|j| Dual2_64::new(s.x[j], s.x_dot[j], 0.0));
                let r = rotation(&model, xd);
                let r0 = Matrix3::from_fn(|a, b| r[a][b].re);
                let r1 = Matrix3::from_fn(|a, b| r[a][b].v1);
                let r2 = Matrix3::from_fn(|a, b| r[a][b].v2);
                let omega = vee(&(r1 * r0.transpose()));
                let alpha = vee(&(r2 * r0.transpose()));
                worst_rate = worst_rate.max(rel_vec(&st.omega.rate(&s.x_dot), &omega, 1e-300));
                let (t2, p2) = (ad[5].1, ad[6].1);
                // α₂ is a quadratic form in (ψ̇x, ψ̇y) with coefficients of order one (A2), so
                // its natural scale is ψ̇x² + ψ̇y²; the links' is that of θ₂ and φ₂.
                let psi_scale = s.x_dot.y.powi(2) + s.x_dot.z.powi(2);
                let (ts, ps) = (scale[5], scale[6]);
                let mut pairs = vec![
                    (
                        "platform alpha".to_string(),
                        st.omega.jdot_xdot,
                        alpha,
                        psi_scale,
                    ),
                    (
                        "platform body alpha".to_string(),
                        st.platform.omega.jdot_xdot,
                        alpha,
                        psi_scale,
                    ),
                ];
                for i in 0..3 {
                    let a = model.joint_axis(i);
                    pairs.push((
                        format!("lower {} alpha", i + 1),
                        st.lower[i].omega.jdot_xdot,
                        a * t2[i],
                        ts[i],
                    ));
                    pairs.push((
                        format!("upper {} alpha", i + 1),
                        st.upper[i].omega.jdot_xdot,
                        a * p2[i],
                        ps[i],
                    ));
                }
                for (what, got, want, floor) in pairs {
                    let e = rel_vec(&got, &want, floor);
                    if e > worst.0 {
                        worst = (
                            e,
                            format!("{name} {mode} {what} at x = {:?}: {got:?} vs {want:?}", s.x),
                        );
                    }
                }
            }
        }
    }
    println!("worst relative rate error vs AD: {worst_rate:.3e}");
    println!(
        "worst relative second-order error vs AD: {:.3e} ({})",
        worst.0, worst.1
    );
    assert!(worst_rate < AD_TOL, "{worst_rate:.3e}");
    assert!(worst.0 < AD_TOL, "{:.3e}: {}", worst.0, worst.1);
}

/// Relative difference of two states over every map (max over fields of rel_mat / rel_vec).
fn state_difference(a: &KinematicState, b: &KinematicState) -> f64 {
    let (ma, mb) = (analytic_maps(a), analytic_maps(b));
    let mut worst: f64 = 0.0;
    for ((_, x), (_, y)) in ma.iter().zip(&mb) {
        worst = worst.max(rel_mat(&x.j, &y.j));
        worst = worst.max(rel_vec(&x.jdot_xdot, &y.jdot_xdot, 1e-12));
    }
    worst = worst.max(rel_mat(&a.omega.j, &b.omega.j));
    worst.max(rel_vec(&a.omega.jdot_xdot, &b.omega.jdot_xdot, 1e-12))
}

/// Angle difference modulo 2π (rad).
fn angle_gap(a: f64, b: f64) -> f64 {
    let d = (a - b).rem_euclid(std::f64::consts::TAU);
    d.min(std::f64::consts::TAU - d)
}

#[test]
fn state_from_task_agrees_with_the_reference_inverse_kinematics() {
    // `from_task` solves the legs in vector form; `new` takes the angles of
    // `inverse_kinematics_mode`. Both must give the same joints and maps.
    let mut rng = ChaCha8Rng::seed_from_u64(0x5eed_0003);
    for (_, model) in models() {
        for mode in WorkingMode::all() {
            for s in samples(&model, mode, &mut rng, 40) {
                let fast = KinematicState::from_task(&model, &s.x, &s.x_dot, mode).unwrap();
                let reference = KinematicState::new(&model, &s.pose, &s.joints, &s.x_dot).unwrap();
                let joints = fast.joints();
                assert_eq!(joints.mode, mode);
                assert_eq!(joints.leg_singular, s.joints.leg_singular);
                for i in 0..3 {
                    assert!(angle_gap(joints.theta[i], s.joints.theta[i]) < 1e-14);
                    assert!(angle_gap(joints.phi[i], s.joints.phi[i]) < 1e-14);
                }
                let d = state_difference(&fast, &reference);
                assert!(d < 1e-12, "{mode} at {:?}: {d:.3e}", s.x);
                // The in-place update gives the same state again.
                let mut w = reference;
                w.update(&model, &s.pose, &s.joints, &s.x_dot).unwrap();
                assert_eq!(w, reference);
            }
        }
    }
}

#[test]
fn angular_velocity_is_the_formula_of_the_spec() {
    // ω = (ψ̇x + sin ψy ψ̇z, cos ψx ψ̇y − sin ψx cos ψy ψ̇z, sin ψx ψ̇y + cos ψx cos ψy ψ̇z)
    // with ψ̇z from AD of ψz(ψx, ψy).
    let model = Model::default();
    let mut rng = ChaCha8Rng::seed_from_u64(0x5eed_0004);
    for s in samples(&model, WorkingMode::OOO, &mut rng, 200) {
        let st = KinematicState::new(&model, &s.pose, &s.joints, &s.x_dot).unwrap();
        let psi_z_dot = ad_along(&model, WorkingMode::OOO, &s.x, &s.x_dot)[0].0.z;
        let (a, b) = (s.x.y, s.x.z);
        let (ad, bd) = (s.x_dot.y, s.x_dot.z);
        let want = Vector3::new(
            ad + b.sin() * psi_z_dot,
            a.cos() * bd - a.sin() * b.cos() * psi_z_dot,
            a.sin() * bd + a.cos() * b.cos() * psi_z_dot,
        );
        let got = st.omega.rate(&s.x_dot);
        assert!(rel_vec(&got, &want, 1e-12) < 1e-13, "{got} vs {want}");
    }
}

#[test]
fn task_joint_task_round_trip_in_every_mode() {
    let mut rng = ChaCha8Rng::seed_from_u64(0x5eed_0005);
    let mut worst: f64 = 0.0;
    for (_, model) in models() {
        for mode in WorkingMode::all() {
            for s in samples(&model, mode, &mut rng, STATES_PER_MODE) {
                let st = KinematicState::from_task(&model, &s.x, &s.x_dot, mode).unwrap();
                let m = st.motion(&s.x_ddot);
                // θ̇ and θ̈ satisfy the leg closure A ẋ = B θ̇ at both orders ...
                let c = st.constraints;
                let lhs = c.a * s.x_dot;
                assert!(rel_vec(&lhs, &c.b.component_mul(&m.theta_dot), 1e-9) < 1e-13);
                // ... and the joint → task maps give ẋ, ẍ back.
                let xd = task_rates(&model, &s.pose, &s.joints, &m.theta_dot).unwrap();
                let (xd2, xdd) =
                    task_accelerations(&model, &s.pose, &s.joints, &m.theta_dot, &m.theta_ddot)
                        .unwrap();
                assert_eq!(xd, xd2);
                let e = rel_vec(&xd, &s.x_dot, 1e-9).max(rel_vec(&xdd, &s.x_ddot, 1e-9));
                worst = worst.max(e);
                assert!(e < 1e-11, "{mode} at {:?}: {e:.3e}", s.x);
                // Joint → task → joint: θ̈ back from the ẍ found.
                let back = KinematicState::new(&model, &s.pose, &s.joints, &xd).unwrap();
                let tdd = back.theta.acceleration(&xdd);
                assert!(rel_vec(&tdd, &m.theta_ddot, 1e-9) < 1e-11);
            }
        }
    }
    println!("worst round-trip relative error: {worst:.3e}");
}

#[test]
fn measures_are_normalised_and_match_the_leg_solution() {
    let mut rng = ChaCha8Rng::seed_from_u64(0x5eed_0006);
    let model = Model::default();
    for mode in WorkingMode::all() {
        for _ in 0..200 {
            let x = Vector3::new(
                rng.random_range(0.3..1.45),
                rng.random_range(-0.8..0.8),
                rng.random_range(-0.8..0.8),
            );
            let Ok(pose) = Pose::new(&model, x.x, x.y, x.z) else {
                continue;
            };
            let Ok(j) = inverse_kinematics_mode(&model, &pose, mode) else {
                continue;
            };
            let m = singularity_measures(&model, &pose, &j);
            assert!((0.0..=1.0).contains(&m.serial) && (0.0..=1.0).contains(&m.parallel));
            let sines: [f64; 3] = std::array::from_fn(|i| (j.phi[i] - j.theta[i]).sin().abs());
            for (got, want) in m.leg_sines.iter().zip(sines) {
                assert!((got - want).abs() < 1e-14);
            }
            assert_eq!(m.serial, m.leg_sines[m.serial_leg - 1]);
            assert!(m.leg_sines.iter().all(|&v| v >= m.serial));
        }
    }
}

fn singular_kind(e: &KinematicsError) -> rrs3::SingularityKind {
    match e {
        KinematicsError::Singular { kind, .. } => *kind,
        other => panic!("expected a singularity error, got: {other}"),
    }
}

/// The largest height of the tilted pose (ψx, ψy) = (−10°, 15°) that the legs of "ooo" can
/// reach, by bisection on the success of inverse kinematics: there one leg is exactly
/// stretched.
fn stretched_pose(model: &Model) -> (Pose, IkSolution) {
    let (psi_x, psi_y) = ((-10f64).to_radians(), 15f64.to_radians());
    let ik = |z: f64| {
        let pose = Pose::new(model, z, psi_x, psi_y).unwrap();
        inverse_kinematics_mode(model, &pose, WorkingMode::OOO).map(|j| (pose, j))
    };
    let (mut lo, mut hi) = (0.9, 2.0);
    assert!(ik(lo).is_ok() && ik(hi).is_err());
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if mid == lo || mid == hi {
            break;
        }
        if ik(mid).is_ok() {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    ik(lo).unwrap()
}

#[test]
fn serial_singularity_is_reported_by_the_task_to_joint_maps() {
    let model = Model::default();
    let (pose, joints) = stretched_pose(&model);
    let singular: Vec<usize> = (0..3).filter(|&i| joints.leg_singular[i]).collect();
    assert_eq!(singular.len(), 1, "{joints:?}");
    let leg = singular[0] + 1;
    let m = singularity_measures(&model, &pose, &joints);
    assert!(m.serial < 1e-12, "{m:?}");
    assert_eq!(m.serial_leg, leg);
    assert!(m.parallel > 0.05, "{m:?}");
    let xd = Vector3::new(0.1, 0.2, -0.3);
    for e in [
        KinematicState::new(&model, &pose, &joints, &xd).unwrap_err(),
        KinematicState::from_task(&model, &pose.task(), &xd, WorkingMode::OOO).unwrap_err(),
    ] {
        assert_eq!(singular_kind(&e), SERIAL_KIND);
        let text = e.to_string();
        assert!(
            text.starts_with("serial") && text.contains(&format!("leg {leg}")),
            "{text}"
        );
    }
    // The joint → task maps still exist there: the stretched leg's actuator cannot move its
    // sphere along the link, so that leg's θ̇ drops out of ẋ = A⁻¹ B θ̇.
    let mut td = Vector3::new(0.3, -0.2, 0.5);
    let xd = task_rates(&model, &pose, &joints, &td).unwrap();
    td[leg - 1] += 10.0;
    let xd_other = task_rates(&model, &pose, &joints, &td).unwrap();
    assert!((xd - xd_other).amax() < 1e-12 * xd.amax().max(1.0) * 10.0);
    // All three legs stretched: the level pose at z = l1 + l2.
    let level = Pose::new(&model, model.l1() + model.l2(), 0.0, 0.0).unwrap();
    let j = inverse_kinematics_mode(&model, &level, WorkingMode::OOO).unwrap();
    let e = KinematicState::new(&model, &level, &j, &Vector3::zeros()).unwrap_err();
    assert_eq!(singular_kind(&e), SERIAL_KIND);
}

/// det A along ψx at z = 1.25 m, ψy = −22.5° in mode "ooo".
fn parallel_path(model: &Model, psi_x: f64) -> (Pose, IkSolution) {
    let pose = Pose::new(model, 1.25, psi_x, (-22.5f64).to_radians()).unwrap();
    let joints = inverse_kinematics_mode(model, &pose, WorkingMode::OOO).unwrap();
    (pose, joints)
}

/// A parallel singularity of the default model: the root of det A on the path above between
/// ψx = −29° and −28° (a scan of the workspace finds det A changing sign there), by bisection.
fn parallel_singular_psi_x(model: &Model) -> f64 {
    let det = |psi_x: f64| {
        let (pose, joints) = parallel_path(model, psi_x);
        rrs3::kinematics::velocity::LegConstraints::new(model, &pose, &joints)
            .a
            .determinant()
    };
    let (mut lo, mut hi) = ((-29f64).to_radians(), (-28f64).to_radians());
    let f_lo = det(lo);
    assert!(f_lo * det(hi) < 0.0, "no sign change of det A on the path");
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if mid == lo || mid == hi {
            break;
        }
        if det(mid) * f_lo > 0.0 {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    lo
}

#[test]
fn parallel_singularity_measure_vanishes_and_joint_to_task_maps_fail() {
    let model = Model::default();
    let root = parallel_singular_psi_x(&model);
    // Approaching the root the measure vanishes linearly (a simple root of det A).
    let mut ratios = Vec::new();
    for h in [1e-2, 1e-4, 1e-6, 1e-8] {
        let (pose, joints) = parallel_path(&model, root + h);
        let m = singularity_measures(&model, &pose, &joints);
        assert!(m.serial > 0.2, "{m:?}");
        ratios.push(m.parallel / h);
    }
    let (rmin, rmax) = ratios
        .iter()
        .fold((f64::INFINITY, 0.0f64), |(a, b), &r| (a.min(r), b.max(r)));
    println!("parallel measure / distance from the singularity (1/rad): {ratios:?}");
    assert!(rmax / rmin < 1.5, "measure / distance: {ratios:?}");
    // Away from it the joint → task map works ...
    let (pose, joints) = parallel_path(&model, root + 1e-4);
    task_rates(&model, &pose, &joints, &Vector3::new(0.1, 0.2, 0.3)).unwrap();
    // ... at it both joint → task maps fail, naming the kind.
    let (pose, joints) = parallel_path(&model, root);
    let m = singularity_measures(&model, &pose, &joints);
    assert!(m.parallel < 1e-12, "{m:?}");
    let td = Vector3::new(0.1, 0.2, 0.3);
    for e in [
        task_rates(&model, &pose, &joints, &td).unwrap_err(),
        task_accelerations(&model, &pose, &joints, &td, &td).unwrap_err(),
    ] {
        assert_eq!(singular_kind(&e), PARALLEL_KIND);
        assert!(e.to_string().starts_with("parallel"), "{e}");
    }
    // The task → joint maps exist, and the platform motion along the null vector of A needs
    // no actuator motion: it is free while the actuators are locked.
    let st = KinematicState::new(&model, &pose, &joints, &Vector3::zeros()).unwrap();
    let svd = st.constraints.a.svd(false, true);
    let k = svd.singular_values.imin();
    let null: Vector3<f64> = svd.v_t.unwrap().row(k).transpose();
    let td_null = st.theta.rate(&null);
    assert!(td_null.amax() < 1e-12 * st.theta.j.amax(), "{td_null}");
}

// ---------------------------------------------------------------------------------------
// The `rrs3 velocity` command.

fn rrs3() -> assert_cmd::Command {
    assert_cmd::Command::cargo_bin("rrs3").unwrap()
}

fn json_of(args: &[&str]) -> serde_json::Value {
    let out = rrs3().args(args).output().unwrap();
    assert!(
        out.status.success(),
        "{args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).unwrap()
}

fn vec3(v: &serde_json::Value, key: &str) -> Vector3<f64> {
    let a = v[key]
        .as_array()
        .unwrap_or_else(|| panic!("{key} missing in {v}"));
    assert_eq!(a.len(), 3, "{key}");
    Vector3::from_fn(|i, _| a[i].as_f64().unwrap())
}

/// Runs `args`, expects failure with exactly one line on stderr, and returns it.
fn one_line_error(args: &[&str]) -> String {
    let out = rrs3().args(args).output().unwrap();
    assert!(!out.status.success(), "{args:?} succeeded");
    let err = String::from_utf8_lossy(&out.stderr).to_string();
    assert_eq!(err.trim_end().lines().count(), 1, "{args:?}: {err}");
    assert!(err.starts_with("rrs3: error:"), "{err}");
    err
}

#[test]
fn cli_task_to_joint_json_matches_the_library() {
    let model = Model::default();
    for mode in ["ooo", "ioi"] {
        let v = json_of(
            &[
                &["velocity"][..],
                &WORKED_EXAMPLE_MOTION,
                &["--mode", mode, "--json"],
            ]
            .concat(),
        );
        let x = Vector3::new(0.9, (-10f64).to_radians(), 15f64.to_radians());
        let xd = Vector3::new(0.1, 20f64.to_radians(), (-10f64).to_radians());
        let xdd = Vector3::new(0.5, (-50f64).to_radians(), 80f64.to_radians());
        let st = KinematicState::from_task(&model, &x, &xd, mode.parse().unwrap()).unwrap();
        let m = st.motion(&xdd);
        for (key, want) in [
            ("theta_dot", m.theta_dot),
            ("theta_ddot", m.theta_ddot),
            ("phi_dot", m.phi_dot),
            ("phi_ddot", m.phi_ddot),
            ("omega", m.omega),
            ("alpha", m.alpha),
            ("dependent_dot", m.dependent_dot),
            ("dependent_ddot", m.dependent_ddot),
            ("x_dot", xd),
            ("x_ddot", xdd),
        ] {
            let got = vec3(&v, key);
            assert!(
                rel_vec(&got, &want, 1e-12) < 1e-14,
                "{key}: {got} vs {want}"
            );
        }
        assert_eq!(v["mode"], mode);
        let par = v["singularity"]["parallel"].as_f64().unwrap();
        assert!(par > 0.0 && par <= 1.0);
    }
}

#[test]
fn cli_table_prints_the_joint_rates_in_degrees() {
    // The worked example's pose and rates, no accelerations.
    let out = rrs3()
        .arg("velocity")
        .args(&WORKED_EXAMPLE_MOTION[..8])
        .output()
        .unwrap();
    assert!(out.status.success());
    let text = String::from_utf8(out.stdout).unwrap();
    let model = Model::default();
    let st = KinematicState::from_task(
        &model,
        &Vector3::new(0.9, (-10f64).to_radians(), 15f64.to_radians()),
        &Vector3::new(0.1, 20f64.to_radians(), (-10f64).to_radians()),
        WorkingMode::OOO,
    )
    .unwrap();
    let td = st.theta.rate(&st.x_dot).map(f64::to_degrees);
    let line = text
        .lines()
        .find(|l| l.starts_with("theta_1..3"))
        .unwrap_or_else(|| panic!("{text}"));
    let numbers: Vec<f64> = line
        .split_whitespace()
        .filter_map(|w| w.parse().ok())
        .collect();
    for i in 0..3 {
        assert!((numbers[i] - td[i]).abs() < 1e-5, "{line} vs {td}");
    }
}

#[test]
fn cli_joint_to_task_recovers_the_task_rates() {
    let model = Model::default();
    let x = Vector3::new(0.9, (-10f64).to_radians(), 15f64.to_radians());
    let xd = Vector3::new(0.1, 20f64.to_radians(), (-10f64).to_radians());
    let xdd = Vector3::new(0.5, (-50f64).to_radians(), 80f64.to_radians());
    let st = KinematicState::from_task(&model, &x, &xd, WorkingMode::OOO).unwrap();
    let m = st.motion(&xdd);
    let deg = |v: Vector3<f64>| {
        format!(
            "{:?},{:?},{:?}",
            v.x.to_degrees(),
            v.y.to_degrees(),
            v.z.to_degrees()
        )
    };
    let (td, tdd) = (deg(m.theta_dot), deg(m.theta_ddot));
    let v = json_of(
        &[
            &["velocity"][..],
            &WORKED_EXAMPLE_MOTION[..6],
            &[
                "--theta-rates",
                td.as_str(),
                "--theta-accels",
                tdd.as_str(),
                "--json",
            ],
        ]
        .concat(),
    );
    assert!(rel_vec(&vec3(&v, "x_dot"), &xd, 1e-9) < 1e-12);
    assert!(rel_vec(&vec3(&v, "x_ddot"), &xdd, 1e-9) < 1e-12);
    assert!(rel_vec(&vec3(&v, "theta_dot"), &m.theta_dot, 1e-9) < 1e-12);
    assert!(rel_vec(&vec3(&v, "alpha"), &m.alpha, 1e-9) < 1e-11);
}

#[test]
fn cli_errors_are_one_line() {
    let pose = ["velocity", "--z", "0.9", "--psi-x", "-10", "--psi-y", "15"];
    let with = |extra: &[&'static str]| -> Vec<&'static str> {
        pose.iter().chain(extra).copied().collect()
    };
    let e = one_line_error(&with(&["--rates", "0.1,20"]));
    assert!(e.contains("--rates"), "{e}");
    let e = one_line_error(&with(&["--rates", "0.1,x,3"]));
    assert!(e.contains("'x'"), "{e}");
    let e = one_line_error(&with(&["--rates", "0,0,0", "--accels", "1,nan,0"]));
    assert!(e.contains("--accels"), "{e}");
    let e = one_line_error(&with(&["--theta-rates", "1,2,inf"]));
    assert!(e.contains("--theta-rates"), "{e}");
    let e = one_line_error(&[
        "velocity", "--z", "3", "--psi-x", "0", "--psi-y", "0", "--rates", "0,0,0",
    ]);
    assert!(e.contains("unreachable"), "{e}");
    // A stretched leg: the task → joint map is singular.
    let e = one_line_error(&[
        "velocity", "--z", "1.475", "--psi-x", "0", "--psi-y", "0", "--rates", "0.1,0,0",
    ]);
    assert!(e.contains("serial"), "{e}");
}

#[test]
fn cli_joint_to_task_fails_at_a_parallel_singularity() {
    let model = Model::default();
    let psi_x = format!("{:?}", parallel_singular_psi_x(&model).to_degrees());
    let e = one_line_error(&[
        "velocity",
        "--z",
        "1.25",
        "--psi-x",
        &psi_x,
        "--psi-y",
        "-22.5",
        "--theta-rates",
        "1,2,3",
    ]);
    assert!(e.contains("parallel"), "{e}");
    // The task → joint direction is fine there and reports the measure near zero.
    let v = json_of(&[
        "velocity", "--z", "1.25", "--psi-x", &psi_x, "--psi-y", "-22.5", "--rates", "0,1,1",
        "--json",
    ]);
    assert!(v["singularity"]["parallel"].as_f64().unwrap() < 1e-9, "{v}");
}

#[test]
fn cli_ik_reports_singularity_measures() {
    let v = json_of(&[
        "ik", "--z", "0.9", "--psi-x", "-10", "--psi-y", "15", "--json",
    ]);
    let sols = v["solutions"].as_array().unwrap();
    assert_eq!(sols.len(), 8);
    let model = Model::default();
    let pose = Pose::new(&model, 0.9, (-10f64).to_radians(), 15f64.to_radians()).unwrap();
    for s in sols {
        let mode: WorkingMode = s["mode"].as_str().unwrap().parse().unwrap();
        let j = inverse_kinematics_mode(&model, &pose, mode).unwrap();
        let m = singularity_measures(&model, &pose, &j);
        assert_eq!(s["singularity"]["serial"].as_f64().unwrap(), m.serial);
        assert_eq!(s["singularity"]["parallel"].as_f64().unwrap(), m.parallel);
        assert!(s["theta"].is_array() && s["phi"].is_array());
    }
}
