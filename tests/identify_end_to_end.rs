//! Identification end to end on synthetic measurements: a "true" model differing from the
//! nominal one (masses ±30 %, centres of mass, inertias, drive friction and rotor inertia),
//! θ quantised like a 20-bit encoder, τ with seeded noise; identified from the nominal model,
//! the torques of a different motion are predicted.

mod machines;

use nalgebra::Vector3;

use rrs3::dynamics::TaskState;
use rrs3::identification::estimate::{identify, IdentifyOptions};
use rrs3::identification::synthetic::{measure, true_torques, Multisine};
use rrs3::kinematics::inverse::WorkingMode;
use rrs3::Model;

use machines::{nominal, truth};

fn excitation(seed: u64) -> Multisine {
    Multisine::random(
        Vector3::new(0.9, 0.0, 0.0),
        [0.06, 0.25, 0.25],
        0.5,
        4,
        seed,
    )
}

/// RMS over a different motion of (predicted − true) relative to the RMS of the true torques.
fn prediction_error(identified: &Model, truth: &Model) -> f64 {
    let motion = Multisine::random(
        Vector3::new(0.92, 0.02, -0.03),
        [0.04, 0.1, 0.1],
        0.3,
        4,
        99,
    );
    let (mut se, mut st) = (0.0, 0.0);
    for k in 0..2000 {
        let (x, x_dot, x_ddot) = motion.at(k as f64 * 0.005);
        let s = TaskState {
            x,
            x_dot,
            x_ddot,
            mode: WorkingMode::OOO,
        };
        let a = true_torques(truth, &s).unwrap();
        let b = true_torques(identified, &s).unwrap();
        se += (a - b).norm_squared();
        st += a.norm_squared();
    }
    (se / st).sqrt()
}

#[test]
fn noise_free_measurements_predict_another_motion_within_0_1_percent() {
    let truth = truth();
    let m = measure(
        &truth,
        &excitation(7),
        WorkingMode::OOO,
        20.0,
        500.0,
        20,
        0.0,
        1,
    )
    .unwrap();
    let opts = IdentifyOptions {
        mode: WorkingMode::OOO,
        cutoff_hz: None,
        min_speed: None,
    };
    let id = identify(&nominal(), &m, &opts, "synthetic").unwrap();
    let e = prediction_error(&id.model, &truth);
    eprintln!(
        "noise-free: prediction error {:.3e} (RMS relative), cutoff {:.3} Hz, condition {:.1}, rms residual {:?}",
        e, id.cutoff_hz, id.condition_number, id.rms_residual_nm
    );
    assert!(e < 1e-3, "{e}");
    // The nominal model itself is far off: the test can fail.
    assert!(prediction_error(&nominal(), &truth) > 0.03);
}

#[test]
fn with_noise_predictions_stay_within_2_percent_and_the_deviations_are_honest() {
    let truth = truth();
    let nominal = nominal();
    let base = rrs3::identification::base::base_parameters(&nominal, WorkingMode::OOO, true);
    let b_true = base.values(&rrs3::identification::regressor::standard_parameters(
        &truth,
    ));
    let opts = IdentifyOptions {
        mode: WorkingMode::OOO,
        cutoff_hz: None,
        min_speed: None,
    };
    let (mut within1, mut within3, mut total, mut worst_z, mut worst_e) = (0, 0, 0, 0.0f64, 0.0f64);
    for seed in 0..8u64 {
        let m = measure(
            &truth,
            &excitation(7),
            WorkingMode::OOO,
            20.0,
            500.0,
            20,
            5.0,
            100 + seed,
        )
        .unwrap();
        let id = identify(&nominal, &m, &opts, "synthetic").unwrap();
        let e = prediction_error(&id.model, &truth);
        worst_e = worst_e.max(e);
        assert!(e < 0.02, "seed {seed}: {e}");
        for k in 0..base.len() {
            let z = (id.values[k] - b_true[k]) / id.std[k];
            worst_z = worst_z.max(z.abs());
            within1 += (z.abs() <= 1.0) as usize;
            total += 1;
            within3 += (z.abs() <= 3.0) as usize;
            assert!(z.abs() < 3.0, "seed {seed} b{k:02}: z = {z}");
        }
    }
    let frac = within1 as f64 / total as f64;
    eprintln!("noise 5 N m: worst prediction error {worst_e:.3e}, {frac:.3} of {total} within 1 sigma, {within3} within 3 sigma, worst |z| {worst_z:.2}");
    assert!((0.55..=0.82).contains(&frac), "{frac}");
    assert_eq!(within3, total);
}
