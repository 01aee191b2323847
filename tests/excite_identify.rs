//! The synthetic identification experiment end to end: the excitation of `rrs3 excite`,
//! simulated under computed-torque control (on the nominal model) on a "true" machine that
//! differs from the nominal one (masses ±30 %, centres of mass, inertias, drive friction and
//! rotor inertia); θ recorded like a 20-bit encoder, τ with seeded noise; identified from the
//! nominal model; the torques of a different motion predicted.
//!
//! The plant is the reduced model of the true machine with its drives (rotor inertia, viscous
//! and Coulomb friction, the Coulomb term regularised for integration as in
//! `rrs3::actuator`), driven by the controller's drive torques τ_c; the recorded torque is
//! τ_c, the torque the drives applied. Outside the regularisation band (every |θ̇_i| ≥ ε) that
//! is the regressor torque of the true machine at the simulated state, which the test checks.

mod machines;

use nalgebra::Vector3;

use rrs3::actuator::COULOMB_SMOOTHING_SPEED;
use rrs3::analysis::excitation::{excite, ExciteOptions};
use rrs3::dynamics::TaskState;
use rrs3::identification::base::base_parameters;
use rrs3::identification::estimate::{identify, IdentifyOptions};
use rrs3::identification::measurements::Measurements;
use rrs3::identification::regressor::standard_parameters;
use rrs3::identification::sampling::SplitMix64;
use rrs3::identification::synthetic::{quantise, true_torques, Multisine};
use rrs3::kinematics::inverse::{inverse_kinematics_mode, WorkingMode};
use rrs3::simulate::control::{ComputedTorque, ComputedTorqueGains};
use rrs3::simulate::plant::ReducedPlant;
use rrs3::simulate::reduced::ReducedModel;
use rrs3::simulate::run::{run_closed_loop, SimOptions};
use rrs3::simulate::tracking::start_state;
use rrs3::trajectory::Trajectory;
use rrs3::{Model, Pose};

use machines::{nominal, truth};

const MODE: WorkingMode = WorkingMode::OOO;
const RATE_HZ: f64 = 500.0;

/// One simulated experiment: the states and the noise-free drive torques at every sample.
struct Experiment {
    t: Vec<f64>,
    theta: Vec<[f64; 3]>,
    tau: Vec<Vector3<f64>>,
    max_tracking_error: f64,
}

fn simulate(truth: &Model, nominal: &Model, excitation: &Trajectory) -> Experiment {
    let plant_model = ReducedModel::new(truth, MODE);
    let mut plant = ReducedPlant::new(plant_model, start_state(excitation), 1);
    let mut controller = ComputedTorque::new(
        ReducedModel::new(nominal, MODE),
        excitation.clone(),
        ComputedTorqueGains::default(),
    );
    let opts = SimOptions {
        start_time: 0.0,
        duration: excitation.duration(),
        rate_hz: RATE_HZ,
        ..SimOptions::default()
    };
    let run = run_closed_loop(&mut plant, &mut controller, excitation, &opts).unwrap();
    assert!(run.stopped.is_none(), "{:?}", run.stopped);
    let mut e = Experiment {
        t: Vec::new(),
        theta: Vec::new(),
        tau: Vec::new(),
        max_tracking_error: 0.0,
    };
    let coulomb = truth.actuator().unwrap().coulomb;
    let (mut worst_outside, mut worst_inside, mut outside) = (0.0f64, 0.0f64, 0usize);
    for s in &run.samples {
        let (x, x_dot) = (s.state.x, s.state.x_dot);
        let x_ddot = plant_model.acceleration(&x, &x_dot, &s.tau).unwrap();
        let state = TaskState {
            x,
            x_dot,
            x_ddot,
            mode: MODE,
        };
        let theta_dot = plant_model
            .kinematics(&x, &x_dot)
            .unwrap()
            .theta
            .rate(&x_dot);
        let exact = true_torques(truth, &state).unwrap();
        let d = (exact - s.tau).amax();
        if theta_dot.iter().all(|w| w.abs() >= COULOMB_SMOOTHING_SPEED) {
            worst_outside = worst_outside.max(d / s.tau.norm().max(1.0));
            outside += 1;
        } else {
            worst_inside = worst_inside.max(d);
        }
        let pose = Pose::new(truth, x[0], x[1], x[2]).unwrap();
        let ik = inverse_kinematics_mode(truth, &pose, MODE).unwrap();
        e.t.push(s.t);
        e.theta.push(ik.theta);
        e.tau.push(s.tau);
        e.max_tracking_error = e.max_tracking_error.max(s.error().amax());
    }
    // The applied torque is the true machine's regressor torque outside the band, and within
    // f_c of it inside the band (the regularisation moves the Coulomb term by at most f_c).
    assert!(worst_outside < 1e-8, "{worst_outside}");
    assert!(worst_inside <= coulomb * (1.0 + 1e-9), "{worst_inside}");
    // Most samples lie outside the band (7403 of 10001 here: the rest phases at both ends and
    // the reversals lie inside), so the first check covers most of the motion.
    assert!(
        outside * 2 > run.samples.len(),
        "{outside} of {}",
        run.samples.len()
    );
    e
}

/// The experiment recorded: θ quantised to 20 bits, τ with Gaussian noise of `noise_nm`. The
/// controller holds each torque over its period [t_k, t_k+1) (zero-order hold); the torque
/// recorded at t_k is the mean of the applied torque over the period centred on t_k,
/// (τ_{k−1} + τ_k)/2, as an averaging torque (current) measurement reports it, or, with `held`,
/// the held command τ_k itself, which below the filter's cutoff is the applied torque half a
/// period early.
fn record(e: &Experiment, noise_nm: f64, seed: u64, held: bool) -> Measurements {
    let mut rng = SplitMix64::new(seed);
    let mut m = Measurements::default();
    for k in 0..e.t.len() {
        let applied = if held || k == 0 {
            e.tau[k]
        } else {
            (e.tau[k - 1] + e.tau[k]) * 0.5
        };
        m.t.push(e.t[k]);
        m.theta.push(e.theta[k].map(|v| quantise(v, 20)));
        m.tau.push(std::array::from_fn(|i| {
            applied[i] + noise_nm * rng.normal()
        }));
        m.line.push(k + 2);
    }
    m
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
            mode: MODE,
        };
        let a = true_torques(truth, &s).unwrap();
        let b = true_torques(identified, &s).unwrap();
        se += (a - b).norm_squared();
        st += a.norm_squared();
    }
    (se / st).sqrt()
}

#[test]
fn the_excitation_simulated_under_control_identifies_the_true_machine() {
    let nominal = nominal();
    let truth = truth();
    let ex = excite(
        &nominal,
        &ExciteOptions {
            duration: 20.0,
            harmonics: 4,
            ..ExciteOptions::default()
        },
    )
    .unwrap();
    let e = simulate(&truth, &nominal, &ex.trajectory);
    let opts = IdentifyOptions {
        mode: MODE,
        ..IdentifyOptions::default()
    };
    // Noise-free (θ still quantised): within 0.1 % of the true torques of the other motion.
    let id = identify(&nominal, &record(&e, 0.0, 1, false), &opts, "synthetic").unwrap();
    let e0 = prediction_error(&id.model, &truth);
    let nominal_error = prediction_error(&nominal, &truth);
    eprintln!(
        "excitation condition {:.4e} (seed {:.4e}); tracking error max {:.3e}; noise-free: prediction error {e0:.3e} (nominal model {nominal_error:.3e}), identification condition {:.4e}, cutoff {:.3} Hz, {} of {} rows at speeds >= {:.4} rad/s",
        ex.condition,
        ex.seed_condition,
        e.max_tracking_error,
        id.condition_number,
        id.cutoff_hz,
        id.rows,
        3 * id.used,
        id.min_speed
    );
    assert!(e0 <= 1e-3, "{e0}");
    assert!(nominal_error > 0.03, "the test can fail: {nominal_error}");
    // What the two precautions do: every row kept (the regularised band of the plant inside
    // them), or the held commands recorded, the same data miss the target.
    let all_rows = IdentifyOptions {
        min_speed: Some(0.0),
        ..opts
    };
    let id_all = identify(&nominal, &record(&e, 0.0, 1, false), &all_rows, "synthetic").unwrap();
    let e_all = prediction_error(&id_all.model, &truth);
    let id_held = identify(&nominal, &record(&e, 0.0, 1, true), &opts, "synthetic").unwrap();
    let e_held = prediction_error(&id_held.model, &truth);
    eprintln!("noise-free, every row kept: {e_all:.3e}; held torques recorded: {e_held:.3e}");
    assert!(e_all > 1e-3 && e_held > 1e-3, "{e_all} {e_held}");

    // With noise: within 2 %, the base parameters within their standard deviations about
    // 68 % of the time and always within 3σ, over seeds.
    let base = base_parameters(&nominal, MODE, true);
    let b_true = base.values(&standard_parameters(&truth));
    let (mut within1, mut total, mut worst_z, mut worst_e) = (0, 0, 0.0f64, 0.0f64);
    for seed in 0..8u64 {
        let id = identify(
            &nominal,
            &record(&e, 5.0, 100 + seed, false),
            &opts,
            "synthetic",
        )
        .unwrap();
        let err = prediction_error(&id.model, &truth);
        worst_e = worst_e.max(err);
        assert!(err < 0.02, "seed {seed}: {err}");
        for k in 0..base.len() {
            let z = (id.values[k] - b_true[k]) / id.std[k];
            worst_z = worst_z.max(z.abs());
            within1 += (z.abs() <= 1.0) as usize;
            total += 1;
            assert!(z.abs() < 3.0, "seed {seed} b{k:02}: z = {z}");
        }
    }
    let frac = within1 as f64 / total as f64;
    eprintln!("noise 5 N m: worst prediction error {worst_e:.3e}, {frac:.3} of {total} within 1 sigma, worst |z| {worst_z:.2}");
    assert!((0.55..=0.80).contains(&frac), "{frac}");

    // Noise draws (3 of 200) whose estimate admits no physically consistent model that
    // reproduces it exactly (the true platform is near the triangle inequality along a poorly
    // excited direction): the model takes the nearest consistent base parameters in the
    // Mahalanobis distance, so it predicts as well as the least-squares estimate itself
    // (5.1e-4, 4.2e-4, 5.7e-4; moving b toward the nominal values gave 4.6e-3, 4.6e-2, 6.9e-2).
    for seed in [44u64, 83, 115] {
        let id = identify(
            &nominal,
            &record(&e, 5.0, 100 + seed, false),
            &opts,
            "synthetic",
        )
        .unwrap();
        let err = prediction_error(&id.model, &truth);
        let b_model = base.values(&standard_parameters(&id.model));
        // |Δb_k| / σ_k ≤ the Mahalanobis distance (Cauchy–Schwarz).
        let worst_move = (0..base.len())
            .map(|k| ((b_model[k] - id.values[k]) / id.std[k]).abs())
            .fold(0.0, f64::max);
        eprintln!(
            "seed {seed}: no exact consistent model; nearest at {:.3} sigma (largest |db|/sigma {worst_move:.3}), prediction error {err:.3e}",
            id.moved_sigma
        );
        assert!(
            id.moved_sigma > 0.0 && id.moved_sigma < 3.0,
            "{}",
            id.moved_sigma
        );
        assert!(worst_move <= id.moved_sigma * (1.0 + 1e-6), "{worst_move}");
        assert_eq!(id.shrink, 0.0);
        assert!(err < 2e-3, "seed {seed}: {err}");
    }
}
