//! The drives of an `[actuator]` section in every dynamics path: the three inverse-dynamics
//! methods give the drive torque τ_rigid + N² J_m θ̈ + b θ̇ + f_c sign(θ̇) and agree; the power
//! balance accounts for the friction; forward dynamics and computed-torque control run on
//! the drives, with the effect of the regularised Coulomb friction bounded.

mod common;
use common::{models, random_state};
use nalgebra::Vector3;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rrs3::actuator::{Actuator, COULOMB_SMOOTHING_SPEED};
use rrs3::analysis::Method;
use rrs3::dynamics::lagrange;
use rrs3::kinematics::inverse::WorkingMode;
use rrs3::simulate::reduced::{ReducedModel, ReducedState};
use rrs3::simulate::run::{Sampling, SimOptions};
use rrs3::simulate::tracking::{
    control_run, open_loop_run, replay_piecewise, trajectory_torques, ControlOptions,
    ControllerKind, Engine,
};
use rrs3::trajectory::samples::sample_trajectory;
use rrs3::trajectory::Trajectory;
use rrs3::Model;

const SEED: u64 = 0x12_d21e;
const MODE: WorkingMode = WorkingMode::OOO;

fn drive(coulomb: f64) -> Actuator {
    Actuator {
        gear_ratio: 100.0,
        rotor_inertia: 1.2e-4,
        viscous: 2.0,
        coulomb,
        ..Actuator::default()
    }
}

fn with_drive(model: &Model, coulomb: f64) -> Model {
    model.with_actuator(Some(drive(coulomb))).unwrap()
}

/// Every method gives the rigid-body torque of the model without the section plus the drive
/// terms at the joint rates and accelerations of Lagrange's own coordinate solve, and the
/// three agree to 1e-9 relative (measured about 1e-13), on random states, modes and models.
#[test]
fn every_method_gives_the_drive_torque_and_they_agree() {
    let mut rng = ChaCha8Rng::seed_from_u64(SEED);
    let mut worst = [0.0f64; 3];
    for (name, rigid) in models() {
        let model = with_drive(&rigid, 5.0);
        let a = drive(5.0);
        for mode in WorkingMode::all() {
            for _ in 0..5 {
                let s = random_state(&mut rng, &model, mode);
                let cs = lagrange::coordinates(&model, &s).unwrap();
                let expected = Vector3::from_fn(|i, _| {
                    a.drive_torque(cs.rate.theta[i], cs.acceleration.theta[i])
                });
                let scale = |t: &Vector3<f64>| t.norm().max(1.0);
                for (k, method) in Method::ALL.into_iter().enumerate() {
                    let tau = method.inverse_dynamics(&model, &s).unwrap();
                    let tau_rigid = method.inverse_dynamics(&rigid, &s).unwrap();
                    let e = (tau - tau_rigid - expected).norm() / scale(&tau);
                    worst[k] = worst[k].max(e);
                    assert!(
                        e < 1e-9,
                        "{name} {mode} {method}: {tau} {tau_rigid} {expected}"
                    );
                }
                let vw = Method::VirtualWork.inverse_dynamics(&model, &s).unwrap();
                for method in [Method::Lagrange, Method::Multibody] {
                    let tau = method.inverse_dynamics(&model, &s).unwrap();
                    let e = (tau - vw).norm() / scale(&vw);
                    assert!(e < 1e-9, "{name} {mode} {method}: {tau} vs {vw} ({e:e})");
                }
            }
        }
    }
    eprintln!("worst relative drive-term error (virtual work, Lagrange, multibody): {worst:?}");
}

/// The supplied power equals the rate of the energy (rotors included) plus the power the
/// friction dissipates: the power residual of the analysed trajectory is round-off, while the
/// dissipation itself is not small.
#[test]
fn the_power_balance_accounts_for_rotors_and_friction() {
    let model = with_drive(&Model::default(), 5.0);
    let samples = sample_trajectory(&model, &Trajectory::default(), MODE, 200.0).unwrap();
    let a = drive(5.0);
    let mut worst = 0.0f64;
    let mut peak_dissipation = 0.0f64;
    for s in &samples {
        worst = worst.max(s.power_residual.abs() / s.energy_rate.abs().max(1.0));
        let d: f64 = (0..3)
            .map(|i| a.friction_torque(s.theta[1][i]) * s.theta[1][i])
            .sum();
        peak_dissipation = peak_dissipation.max(d);
        assert!(
            (s.tau_virtual_work - s.tau_lagrange).norm() < 1e-9 * s.tau_lagrange.norm().max(1.0)
        );
    }
    assert!(worst < 1e-9, "{worst}");
    assert!(peak_dissipation > 1.0, "{peak_dissipation}");
}

/// Open-loop replay (restarted at every waypoint, where the machine is at rest) of the
/// feed-forward torques on both plants, with and without Coulomb friction, tracks to the
/// rigid figures of tests/simulate.rs (1e-6 m, 1.5e-5 rad): the drives change nothing in the
/// accuracy, because the replayed torques carry the plants' own regularised friction
/// f_c sat(θ̇/ε). Replaying the exact inverse-dynamics torques (f_c sign(θ̇)) instead leaves
/// the path: every start from rest crosses the band |θ̇| < ε, where the two frictions differ
/// by up to f_c, and the open-loop-unstable machine amplifies that (asserted: at least 100
/// times the consistent replay's error).
#[test]
fn open_loop_replay_runs_on_the_drives() {
    let traj = Trajectory::default();
    for coulomb in [0.0, 5.0] {
        let model = with_drive(&Model::default(), coulomb);
        for engine in [Engine::Reduced, Engine::Multibody] {
            let run = replay_piecewise(&model, &traj, MODE, engine, 1000.0, 1).unwrap();
            assert!(run.completed());
            let e = run.max_abs_error();
            eprintln!(
                "open-loop replay, coulomb {coulomb} N m, {engine:?}: error {:?}",
                e.as_slice()
            );
            assert!(
                e.x <= 1e-6 && e.y.max(e.z) <= 1.5e-5,
                "{coulomb} {engine:?}: {e}"
            );
        }
    }
    // The feed-forward differs from the exact inverse dynamics by at most f_c, and only
    // inside the band.
    let f_c = 5.0;
    let model = with_drive(&Model::default(), f_c);
    let mut inside = 0;
    let mut t = traj.start_time();
    while t <= traj.end_time() {
        let s = traj.state(t, MODE);
        let exact = rrs3::dynamics::virtual_work::inverse_dynamics(&model, &s).unwrap();
        let ff = trajectory_torques(&model, &traj, MODE, t).unwrap();
        let w = lagrange::coordinates(&model, &s).unwrap().rate.theta;
        for i in 0..3 {
            let d = (ff[i] - exact[i]).abs();
            if w[i].abs() >= COULOMB_SMOOTHING_SPEED {
                assert!(d <= 1e-9 * exact[i].abs().max(1.0), "t = {t}: {d}");
            } else {
                assert!(d <= f_c * (1.0 + 1e-12), "t = {t}: {d}");
                inside += (d > 0.0) as usize;
            }
        }
        t += 1e-3;
    }
    assert!(inside > 0, "no sample inside the band");
    // The exact torques replayed instead, segment by segment as above (reduced model).
    let mut worst = 0.0f64;
    for w in traj.waypoints().windows(2) {
        let p = traj.eval(w[0].t);
        let start = ReducedState {
            x: p.x,
            x_dot: p.x_dot,
        };
        let opts = SimOptions {
            start_time: w[0].t,
            duration: w[1].t - w[0].t,
            rate_hz: 1000.0,
            ..SimOptions::default()
        };
        let mut exact =
            |t: f64| rrs3::dynamics::virtual_work::inverse_dynamics(&model, &traj.state(t, MODE));
        let run = open_loop_run(
            &model,
            &traj,
            MODE,
            Engine::Reduced,
            &start,
            &mut exact,
            &opts,
            1,
            None,
        )
        .unwrap();
        worst = worst.max(run.max_abs_error().max());
    }
    eprintln!("open-loop replay of the exact sign(θ̇) torques: error {worst:e}");
    assert!(worst > 100.0 * 1.5e-5, "{worst}");
}

/// Computed torque with the exact model (continuous sampling) on the drives. Without Coulomb
/// friction it tracks to the integration error, as on the rigid machine. With it, the
/// controller cancels f_c sign(θ̇) while the plant integrates f_c sat(θ̇/ε): the error obeys
/// ë + 2ω ė + ω² e = M⁻¹ Δτ with |Δτ_i| ≤ f_c, and the impulse response t e^(−ωt) of that
/// critically damped system is positive with integral 1/ω², so
/// |e_k| ≤ max_t Σ_j |M⁻¹(t)_kj| f_c / ω² — the bound asserted, computed along the
/// trajectory. The error is not zero (the regularisation acts) and below the bound (measured
/// 1.1e-4 m and 3.4e-4 rad against 1.8e-4 m and 6.0e-4 rad, with ε = 0.01 rad/s).
#[test]
fn computed_torque_on_the_drives_and_the_bound_of_the_regularisation() {
    let traj = Trajectory::default();
    let options = ControlOptions {
        sampling: Sampling::Continuous,
        ..ControlOptions::default()
    };
    let no_coulomb = with_drive(&Model::default(), 0.0);
    let run = control_run(
        &no_coulomb,
        &traj,
        MODE,
        ControllerKind::ComputedTorque,
        &options,
    )
    .unwrap();
    let e0 = run.max_abs_error();
    assert!(e0.x <= 1e-10 && e0.y.max(e0.z) <= 1e-10, "{e0}");

    let f_c = 5.0;
    let model = with_drive(&Model::default(), f_c);
    let run = control_run(
        &model,
        &traj,
        MODE,
        ControllerKind::ComputedTorque,
        &options,
    )
    .unwrap();
    assert!(run.completed());
    let e = run.max_abs_error();
    let plant = ReducedModel::new(&model, MODE);
    let mut row_sums = Vector3::<f64>::zeros();
    let mut t = traj.start_time();
    while t <= traj.start_time() + traj.duration() {
        let s = traj.state(t, MODE);
        let (m, _) = plant.mass_and_bias(&s.x, &Vector3::zeros()).unwrap();
        let inv = m.try_inverse().unwrap();
        row_sums = row_sums.sup(&Vector3::from_fn(|k, _| inv.row(k).abs().sum()));
        t += 0.01;
    }
    let omega = options.computed_torque.omega_n;
    // 10 % on the sampled maximum of M⁻¹ and the tracking's own small departure from x_d.
    let bound = row_sums * (1.1 * f_c / (omega * omega));
    eprintln!(
        "computed torque with Coulomb friction: error {e}, bound {bound}, eps {COULOMB_SMOOTHING_SPEED} rad/s"
    );
    for k in 0..3 {
        assert!(e[k] <= bound[k], "{k}: {e} > {bound}");
    }
    assert!(e.max() > 1e3 * e0.max(), "{e} vs {e0}");
}
