//! Helpers shared by the integration tests: the model variants every physics check runs on,
//! seeded random task states, the generalized coordinates as functions of the task
//! coordinates (position-level code only, generic for automatic differentiation), static
//! torques from the potential energy, and high-order central differences.
//!
//! Each test crate uses a subset of these, hence the `dead_code` allowance.
#![allow(dead_code)]

pub mod cli;

use nalgebra::{Matrix3, Vector3};
use num_dual::{Dual2_64, Dual64};
use rand::Rng;
use rand_chacha::ChaCha8Rng;

use rrs3::dynamics::energy::{potential_energy, O7};
use rrs3::dynamics::lagrange::solve;
use rrs3::dynamics::TaskState;
use rrs3::kinematics::inverse::{inverse_kinematics_mode, joint_angles_generic, WorkingMode};
use rrs3::model::Geometry;
use rrs3::pose::{dependent_coordinates, Scalar};
use rrs3::{Model, Pose};

/// The model variants every physics check runs on: the default (SPEC §2.3 with the paper's
/// load case), a base radius different from the platform's, no payload, no external load.
pub fn models() -> Vec<(&'static str, Model)> {
    let d = Model::default();
    let geometry = Geometry {
        base_radius: 0.62,
        platform_radius: 0.38,
        ..*d.geometry()
    };
    let unequal = Model::new(
        d.gravity(),
        geometry,
        *d.lower_link(),
        *d.upper_link(),
        *d.platform(),
        d.payload().copied(),
        d.external_load().copied(),
    )
    .unwrap();
    vec![
        ("default", d.clone()),
        ("b != p", unequal),
        ("no payload", d.with_payload(None).unwrap()),
        ("no external load", d.with_external_load(None).unwrap()),
        ("general platform", general_platform_model()),
    ]
}

/// [`models`] and the default model without gravity (payload and external force kept).
pub fn models_with_zero_gravity() -> Vec<(&'static str, Model)> {
    let mut all = models();
    all.push(("zero gravity", Model::default().with_gravity(0.0).unwrap()));
    all
}

/// A random state with z ∈ [0.8, 1.2] m, |ψx|, |ψy| ≤ 20°, |ż| ≤ 0.5 m/s, |ψ̇| ≤ 1 rad/s,
/// |z̈| ≤ 2 m/s², |ψ̈| ≤ 4 rad/s², whose legs in `mode` are far from singular
/// (|sin(φ − θ)| ≥ 0.1). Drawn until one fits.
pub fn random_state(rng: &mut ChaCha8Rng, model: &Model, mode: WorkingMode) -> TaskState {
    let lim = 20f64.to_radians();
    for _ in 0..1000 {
        let x = Vector3::new(
            rng.random_range(0.8..1.2),
            rng.random_range(-lim..lim),
            rng.random_range(-lim..lim),
        );
        let Ok(pose) = Pose::new(model, x[0], x[1], x[2]) else {
            continue;
        };
        let Ok(ik) = inverse_kinematics_mode(model, &pose, mode) else {
            continue;
        };
        if (0..3).any(|i| (ik.phi[i] - ik.theta[i]).sin().abs() < 0.1) {
            continue;
        }
        let state = TaskState {
            x,
            x_dot: Vector3::new(
                rng.random_range(-0.5..0.5),
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
            ),
            x_ddot: Vector3::new(
                rng.random_range(-2.0..2.0),
                rng.random_range(-4.0..4.0),
                rng.random_range(-4.0..4.0),
            ),
            mode,
        };
        if solve(model, &state).is_ok() {
            return state;
        }
    }
    panic!("no admissible state found for mode {mode}");
}

/// q(x) for one working mode, generic: θ, φ from the generic inverse kinematics, O7x, O7y,
/// ψz from the pose constraints (position-level code only).
pub fn q_of_x<T: Scalar>(model: &Model, mode: WorkingMode, z: T, psi_x: T, psi_y: T) -> [T; 12] {
    let (theta, phi) = joint_angles_generic(model, mode, z, psi_x, psi_y);
    let (o7x, o7y, psi_z, _) = dependent_coordinates(model.p(), psi_x, psi_y);
    [
        theta[0], theta[1], theta[2], phi[0], phi[1], phi[2], o7x, o7y, z, psi_x, psi_y, psi_z,
    ]
}

/// q, q̇, q̈ at t = 0 along x(t) = x + ẋ t + ½ ẍ t², by second-order forward AD of q(x(t)).
pub fn coordinates_by_ad(model: &Model, s: &TaskState) -> ([f64; 12], [f64; 12], [f64; 12]) {
    let xt: [Dual2_64; 3] = std::array::from_fn(|k| Dual2_64::new(s.x[k], s.x_dot[k], s.x_ddot[k]));
    let q = q_of_x(model, s.mode, xt[0], xt[1], xt[2]);
    (q.map(|v| v.re), q.map(|v| v.v1), q.map(|v| v.v2))
}

/// |a − b| / scale (scale floored at the smallest positive f64).
pub fn rel_err(a: f64, b: f64, scale: f64) -> f64 {
    (a - b).abs() / scale.max(f64::MIN_POSITIVE)
}

/// τ at rest from the principle of virtual work on V: for every admissible δx,
/// τ·δθ + F·δO7 = δV, i.e. J_θᵀ τ = ∇_x V − J_O7ᵀ F, with J_θ, J_O7 and ∇_x V by AD.
pub fn static_torques_from_potential(
    model: &Model,
    x: Vector3<f64>,
    mode: WorkingMode,
) -> Vector3<f64> {
    let mut j_theta = Matrix3::zeros();
    let mut rhs = Vector3::zeros();
    let f = model.external_force();
    for k in 0..3 {
        let xk: [Dual64; 3] =
            std::array::from_fn(|j| Dual64::new(x[j], if j == k { 1.0 } else { 0.0 }));
        let q = q_of_x(model, mode, xk[0], xk[1], xk[2]);
        for i in 0..3 {
            j_theta[(i, k)] = q[i].eps;
        }
        let dv = potential_energy(model, &q).eps;
        let d_o7 = Vector3::new(q[O7].eps, q[O7 + 1].eps, q[O7 + 2].eps);
        rhs[k] = dv - f.dot(&d_o7);
    }
    j_theta.transpose().lu().solve(&rhs).unwrap()
}

/// First and second derivatives at 0 by 8th-order central differences.
pub fn derivatives(mut f: impl FnMut(f64) -> f64, h: f64) -> (f64, f64) {
    let c1 = [4.0 / 5.0, -1.0 / 5.0, 4.0 / 105.0, -1.0 / 280.0];
    let c2 = [8.0 / 5.0, -1.0 / 5.0, 8.0 / 315.0, -1.0 / 560.0];
    let (mut d1, mut d2) = (0.0, -205.0 / 72.0 * f(0.0));
    for k in 0..4 {
        let t = (k + 1) as f64 * h;
        let (fp, fm) = (f(t), f(-t));
        d1 += c1[k] * (fp - fm);
        d2 += c2[k] * (fp + fm);
    }
    (d1 / h, d2 / (h * h))
}

/// The state at time t of x(t) = x + ẋ t + ½ ẍ t² (ẋ(t) = ẋ + ẍ t, ẍ(t) = ẍ).
pub fn along(st: &TaskState, t: f64) -> TaskState {
    TaskState {
        x: st.x + st.x_dot * t + st.x_ddot * (0.5 * t * t),
        x_dot: st.x_dot + st.x_ddot * t,
        x_ddot: st.x_ddot,
        mode: st.mode,
    }
}

/// The default model with a platform and payload of general inertial parameters: centres of
/// mass off the w axis and inertias with products (`com`, `inertia_full`).
#[allow(dead_code)]
pub fn general_platform_model() -> Model {
    let r = nalgebra::Rotation3::from_euler_angles(0.2, -0.35, 0.7).into_inner();
    let rot = |d: [f64; 3]| {
        let m = r * nalgebra::Matrix3::from_diagonal(&Vector3::from(d)) * r.transpose();
        rrs3::platform_body::inertia_elements(&m)
    };
    let d = Model::default();
    let platform =
        rrs3::model::PlatformBody::general(35.87, [0.03, -0.05, 0.15], rot([0.27, 0.3, 0.54]));
    let payload =
        rrs3::model::PlatformBody::general(50.0, [-0.04, 0.02, 0.25], rot([1.0, 0.7, 1.3]));
    d.with_platform(platform)
        .unwrap()
        .with_payload(Some(payload))
        .unwrap()
}

/// `d` with three other leg geometries (b, p, l1, l2 in m): l1 < l2 with b ≠ p, l1 = l2 with
/// b = p, and l1 > l2 with a small platform; named "b=.. p=.. l1=.. l2=..".
pub fn leg_length_variants(d: &Model) -> Vec<(String, Model)> {
    [
        (0.5, 0.3, 0.4, 0.9),
        (0.45, 0.45, 0.8, 0.8),
        (0.7, 0.2, 0.9, 0.5),
    ]
    .into_iter()
    .map(|(b, p, l1, l2)| {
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
        (format!("b={b} p={p} l1={l1} l2={l2}"), m)
    })
    .collect()
}
