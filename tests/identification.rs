//! The regressor and the base parameters: τ = Y π + τ_F equals the inverse dynamics of every
//! method (with the drives added), on seeded random states of every working mode and several
//! geometries; the base regressor reproduces the torques with fewer parameters.

mod common;

use nalgebra::{DVector, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use common::{models, random_state};
use rrs3::actuator::Actuator;
use rrs3::analysis::Method;
use rrs3::dynamics::TaskState;
use rrs3::identification::base::{base_parameters, base_torques};
use rrs3::identification::regressor::{regressor_of_state, standard_parameters, STANDARD_NAMES};
use rrs3::kinematics::inverse::WorkingMode;
use rrs3::Model;

const SEED: u64 = 0x1d_2026;

fn drive() -> Actuator {
    Actuator {
        gear_ratio: 100.0,
        rotor_inertia: 1.2e-4,
        viscous: 2.0,
        coulomb: 5.0,
        ..Actuator::default()
    }
}

/// The test models: every variant of `models()`, each also with drives, and two more
/// geometries with random inertial parameters.
fn test_models(rng: &mut ChaCha8Rng) -> Vec<(String, Model)> {
    let mut out = Vec::new();
    for (name, m) in models() {
        out.push((
            format!("{name} + drives"),
            m.with_actuator(Some(drive())).unwrap(),
        ));
        out.push((name.to_string(), m));
    }
    for k in 0..2 {
        let d = Model::default();
        let g = rrs3::model::Geometry {
            base_radius: rng.random_range(0.45..0.65),
            platform_radius: rng.random_range(0.35..0.6),
            ..*d.geometry()
        };
        let mut lo = *d.lower_link();
        let mut up = *d.upper_link();
        lo.mass *= rng.random_range(0.7..1.3);
        lo.com_distance *= rng.random_range(0.7..1.3);
        up.inertia *= rng.random_range(0.7..1.3);
        up.com_distance *= rng.random_range(0.7..1.3);
        let m = Model::new(
            d.gravity(),
            g,
            lo,
            up,
            *common::general_platform_model().platform(),
            None,
            d.external_load().copied(),
        )
        .unwrap()
        .with_actuator(Some(drive()))
        .unwrap();
        out.push((format!("random geometry {k}"), m));
    }
    out
}

fn rel(a: &Vector3<f64>, b: &Vector3<f64>) -> f64 {
    (a - b).norm() / b.norm().max(1.0)
}

/// τ by `method`: the drive torques when the model has drives (the methods include them).
fn torques_with_drives(model: &Model, method: Method, s: &TaskState) -> Vector3<f64> {
    method.inverse_dynamics(model, s).unwrap()
}

#[test]
fn the_regressor_times_the_standard_parameters_is_the_inverse_dynamics() {
    let mut rng = ChaCha8Rng::seed_from_u64(SEED);
    let mut worst = [0.0f64; 3];
    for (name, model) in test_models(&mut rng) {
        let pi = standard_parameters(&model);
        for mode in WorkingMode::all() {
            for _ in 0..6 {
                let s = random_state(&mut rng, &model, mode);
                let tau_y = regressor_of_state(&model, &s).unwrap().torques(&pi);
                for (k, method) in Method::ALL.into_iter().enumerate() {
                    let tau = torques_with_drives(&model, method, &s);
                    let e = rel(&tau_y, &tau);
                    worst[k] = worst[k].max(e);
                    let tol = if method == Method::VirtualWork {
                        1e-10
                    } else {
                        1e-9
                    };
                    assert!(e < tol, "{name} {mode} {method}: {tau_y} vs {tau} ({e:e})");
                }
            }
        }
    }
    eprintln!(
        "worst relative difference of Y pi from virtual work, Lagrange, multibody: {worst:?}"
    );
}

#[test]
fn the_regressor_does_not_depend_on_the_inertial_parameters() {
    let mut rng = ChaCha8Rng::seed_from_u64(SEED + 1);
    let a = Model::default();
    let b = common::general_platform_model()
        .with_scaled_inertia(1.7)
        .unwrap()
        .with_actuator(Some(drive()))
        .unwrap();
    for _ in 0..20 {
        let s = random_state(&mut rng, &a, WorkingMode::OOO);
        let (ya, yb) = (
            regressor_of_state(&a, &s).unwrap(),
            regressor_of_state(&b, &s).unwrap(),
        );
        assert!((ya.y - yb.y).abs().max() < 1e-12 * ya.y.abs().max());
    }
}

#[test]
fn base_parameters_reproduce_the_torques_and_are_named_stably() {
    let mut rng = ChaCha8Rng::seed_from_u64(SEED + 2);
    for (name, model) in test_models(&mut rng).into_iter().step_by(3) {
        let mode = WorkingMode::OOO;
        let base = base_parameters(&model, mode, true);
        let pi = standard_parameters(&model);
        let b = base.values(&pi);
        assert!(
            base.len() < STANDARD_NAMES.len() && base.len() >= 10,
            "{name}: {}",
            base.len()
        );
        // m1 never acts; the rotor inertia acts like the lower link's inertia about its axis.
        assert!(!base.independent.contains(&0), "{name}");
        let j1 = base.independent.iter().position(|&j| j == 2).unwrap();
        let e = base.expression(j1);
        assert!(
            e.starts_with("J1 + ") && e.contains("m2") && e.contains("Ja"),
            "{name}: {e}"
        );
        // The coefficient of m2 in b(J1) is l1² (the elbow's mass seen from the active axis).
        let c = base.k[(j1, 3)];
        assert!((c - model.l1().powi(2)).abs() < 1e-9, "{name}: {c}");
        for _ in 0..10 {
            let s = random_state(&mut rng, &model, mode);
            let r = regressor_of_state(&model, &s).unwrap();
            let tau = base_torques(&base.base_columns(&r.y), &b, &r.known);
            let full = r.torques(&pi);
            assert!(rel(&tau, &full) < 1e-10, "{name}: {tau} vs {full}");
        }
        // The same geometry, other inertial parameters: the same base parameters.
        let again = base_parameters(&model.with_scaled_inertia(0.6).unwrap(), mode, true);
        assert_eq!(again.independent, base.independent, "{name}");
        let diff: f64 = (&again.k - &base.k).abs().max();
        assert!(diff < 1e-9, "{name}: {diff}");
        let _ = DVector::<f64>::zeros(1);
    }
}

#[test]
fn the_base_parameters_of_the_default_model_with_drives() {
    let model = Model::default().with_actuator(Some(drive())).unwrap();
    let base = base_parameters(&model, WorkingMode::OOO, true);
    let names: Vec<String> = (0..base.len())
        .map(|k| {
            format!(
                "{} = {}",
                rrs3::identification::base::BaseParameters::name(k),
                base.expression(k)
            )
        })
        .collect();
    eprintln!("{}", names.join("\n"));
    assert_eq!(base.len(), 15, "{names:?}");
}

/// The nearest consistent standard parameters: for base parameters of a consistent model they
/// reproduce them (within 0.01 σ: the tie-break toward the nominal values, weight 1e-6); for
/// base parameters moved by ±40 σ, the result is a rigid-body model whose Mahalanobis
/// distance is no larger than that of the nominal model, the point the barrier method starts
/// from.
#[test]
fn nearest_consistent_parameters_reproduce_consistent_base_parameters() {
    use rrs3::identification::estimate::{model_of_parameters, nearest_consistent_parameters};
    let mut checked = 0;
    for (name, m) in models() {
        let nominal = m.with_actuator(Some(drive())).unwrap();
        let base = base_parameters(&nominal, WorkingMode::OOO, true);
        let pi_nom = standard_parameters(&nominal);
        let mut pi_true = pi_nom;
        for j in 0..pi_true.len() {
            // Every body scaled by 1.2 (still rigid bodies), the drive terms by 1.3.
            pi_true[j] *= if j < 16 { 1.2 } else { 1.3 };
        }
        let (true_model, _) = model_of_parameters(&nominal, &pi_true).unwrap();
        let b = base.values(&standard_parameters(&true_model));
        let sigma = b.map(|v| 1e-3 * v.abs().max(1e-3));
        let info = nalgebra::DMatrix::from_diagonal(&sigma.map(|s| 1.0 / (s * s)));
        let dist = |pi: &rrs3::identification::regressor::StandardParameters| {
            let d = base.values(pi) - &b;
            d.dot(&(&info * &d)).sqrt()
        };
        let pi = nearest_consistent_parameters(&base, &pi_nom, &b, &info).unwrap();
        assert!(model_of_parameters(&nominal, &pi).is_ok(), "{name}");
        assert!(dist(&pi) < 1e-2, "{name}: {} sigma", dist(&pi));

        let mut bad = b.clone();
        for k in 0..bad.len() {
            bad[k] += 40.0 * sigma[k] * if k % 2 == 0 { 1.0 } else { -1.0 };
        }
        let target = DVector::from(bad);
        let pi = nearest_consistent_parameters(&base, &pi_nom, &target, &info).unwrap();
        assert!(model_of_parameters(&nominal, &pi).is_ok(), "{name}");
        let far = |p: &rrs3::identification::regressor::StandardParameters| {
            let d = base.values(p) - &target;
            d.dot(&(&info * &d)).sqrt()
        };
        assert!(
            far(&pi) <= far(&pi_nom),
            "{name}: {} > {}",
            far(&pi),
            far(&pi_nom)
        );
        checked += 1;
    }
    assert_eq!(checked, models().len());
}
