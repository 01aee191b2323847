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
    for i in 0..3 {
        let b = model.base_joint(i);
        let e = link(i, theta[i]);
        out.push(std::array::from_fn(|k| e[k] * d1 + b[k]));
    }
    for i in 0..3 {
        let b = model.base_joint(i);
        let (e, f) = (link(i, theta[i]), link(i, phi[i]));
        out.push(std::array::from_fn(|k| e[k] * l1 + f[k] * d2 + b[k]));
    }
    for body in model.platform_bodies() {
        let o7 = [o7x, o7y, z];
        out.push(std::array::from_fn(|k| o7[k] + r[k][2] * body.com_offset));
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
