//! Forward dynamics and control end to end: the open-loop replay of the inverse-dynamics
//! torques on the reduced model and on the multibody module, computed-torque and PD control
//! with model error, torque limits and noise, and the `rrs3 simulate` command.
//!
//! Figures measured on the default model and trajectory are quoted beside each assertion;
//! the bounds leave a margin over them.

mod common;
use common::cli::{fails, rrs3};
use nalgebra::Vector3;
use rrs3::dynamics::task_space::static_torques;
use rrs3::kinematics::inverse::WorkingMode;
use rrs3::simulate::control::{joint_inertia, ComputedTorqueGains};
use rrs3::simulate::reduced::ReducedModel;
use rrs3::simulate::run::{NoiseStd, Sampling, SimRun, Stop};
use rrs3::simulate::tracking::{
    control_run, controller_model, open_loop, replay_piecewise, start_state, trajectory_torques,
    ControlOptions, ControllerKind, Engine, OpenLoopOptions, PdBandwidth,
};
use rrs3::trajectory::Trajectory;
use rrs3::Model;

const MODE: WorkingMode = WorkingMode::OOO;

/// The first `n` waypoints of the default trajectory.
fn head(n: usize) -> Trajectory {
    Trajectory::new(Trajectory::default().waypoints()[..n].to_vec(), None).unwrap()
}

fn max_diff(a: &SimRun, b: &SimRun) -> Vector3<f64> {
    assert_eq!(a.samples.len(), b.samples.len());
    a.samples
        .iter()
        .zip(&b.samples)
        .fold(Vector3::zeros(), |m, (p, q)| {
            m.sup(&(p.state.x - q.state.x).abs())
        })
}

// ---------------------------------------------------------------- open loop

/// Requirement: the inverse-dynamics torques fed open loop into the reduced model reproduce
/// the trajectory to 1e-6 m and 1e-5 rad over its whole 9 s. The machine is open-loop
/// unstable (next test), so the replay restarts from the exactly known rest state at every
/// waypoint. Measured with RK4 steps of 0.5 ms: 2.8e-9 m, 3.6e-7 rad. The error is
/// integration error: halving the step divides it by 16.
#[test]
fn open_loop_replay_on_the_reduced_model_tracks_the_whole_trajectory() {
    let model = Model::default();
    let traj = Trajectory::default();
    let run = replay_piecewise(&model, &traj, MODE, Engine::Reduced, 1000.0, 2).unwrap();
    assert!(run.completed());
    assert_eq!(run.samples.len(), 9001);
    assert_eq!(run.samples.last().unwrap().t, 9.0);
    let e = run.max_abs_error();
    assert!(e.x <= 1e-6 && e.y <= 1e-5 && e.z <= 1e-5, "{e}");
    // Fourth order: 1 ms steps against 0.5 ms steps on the worst segment (3.5 s to 4.8 s).
    let seg = Trajectory::new(traj.waypoints()[3..5].to_vec(), None).unwrap();
    let coarse = replay_piecewise(&model, &seg, MODE, Engine::Reduced, 1000.0, 1).unwrap();
    let fine = replay_piecewise(&model, &seg, MODE, Engine::Reduced, 1000.0, 2).unwrap();
    let ratio = coarse.max_abs_error().max() / fine.max_abs_error().max();
    assert!((13.0..19.0).contains(&ratio), "order ratio {ratio}");
}

/// Why the replay is restarted: a single run from t = 0 stays within 1e-6 m / 1e-5 rad only
/// for about 4 s (3.6 s to 4.0 s measured: the moment depends on round-off at the 1e-15 level,
/// which changes with any reordering of the arithmetic) and then passes 1 mm, as the growth of
/// a perturbation along the reference predicts (10^36.2 over the 9 s: no 16-digit arithmetic
/// can track 9 s open loop).
#[test]
fn a_single_open_loop_run_diverges_as_the_instability_predicts() {
    let model = Model::default();
    let traj = Trajectory::default();
    let opts = OpenLoopOptions {
        multibody_substeps: None,
        ..OpenLoopOptions::default()
    };
    let study = open_loop(&model, &traj, MODE, &opts).unwrap();
    let until = study.tracked_until(1e-6, 1e-5);
    assert!((3.0..5.0).contains(&until), "tracked until {until} s");
    match study.continuous.stopped {
        Some(Stop::Diverged { t, .. }) => {
            assert!(t > until && t < until + 1.5, "diverged at {t}")
        }
        ref other => panic!("expected divergence, got {other:?}"),
    }
    let (t_end, log_a) = *study.growth.last().unwrap();
    assert_eq!(t_end, 9.0);
    assert!((33.0..40.0).contains(&log_a), "log10 amplification {log_a}");
    // The growth estimate explains the single run: over the second before it leaves the
    // tolerance, its error grows by about as many decades as the perturbation does.
    let at = |t: f64| {
        let s = &study.continuous.samples;
        s[s.partition_point(|x| x.t < t).min(s.len() - 1)]
            .error()
            .abs()
            .max()
    };
    let growth_at = |t: f64| {
        let g = &study.growth;
        g[g.partition_point(|p| p.0 < t - 1e-9).min(g.len() - 1)].1
    };
    let observed = (at(until) / at(until - 1.0)).log10();
    let predicted = growth_at(until) - growth_at(until - 1.0);
    assert!(
        observed > 2.0 && (observed - predicted).abs() < 1.0,
        "{observed} {predicted}"
    );
    // The piecewise replay of the study meets the requirement with its 0.25 ms steps.
    let e = study.reduced.max_abs_error();
    assert!(e.x <= 1e-8 && e.y.max(e.z) <= 1e-7, "{e}");
}

/// The same piecewise replay on the independent multibody module (projection on), 1 ms
/// steps. Measured: 4.4e-8 m, 5.6e-6 rad, drift per step before projection 1.0e-13 m and
/// 1.0e-13 m/s; and the two engines' trajectories differ by less than the error of either.
#[test]
fn open_loop_replay_on_the_multibody_module() {
    let model = Model::default();
    let traj = Trajectory::default();
    let mb = replay_piecewise(&model, &traj, MODE, Engine::Multibody, 1000.0, 1).unwrap();
    assert!(mb.completed());
    let e = mb.max_abs_error();
    assert!(e.x <= 2e-7 && e.y.max(e.z) <= 1.5e-5, "{e}");
    let d = mb.drift.unwrap();
    assert_eq!(d.steps, 9000);
    assert!(d.max_position_drift <= 1e-11, "{d:?}");
    assert!(d.max_velocity_drift <= 1e-12, "{d:?}");
    assert!(d.max_position_residual <= 1e-11, "{d:?}");
    let reduced = replay_piecewise(&model, &traj, MODE, Engine::Reduced, 1000.0, 1).unwrap();
    let diff = max_diff(&mb, &reduced);
    assert!(diff.max() <= 0.2 * e.max(), "{diff} vs {e}");
}

// ---------------------------------------------------------------- control

fn ct(options: &ControlOptions) -> SimRun {
    control_run(
        &Model::default(),
        &Trajectory::default(),
        MODE,
        ControllerKind::ComputedTorque,
        options,
    )
    .unwrap()
}

fn pd(options: &ControlOptions) -> SimRun {
    control_run(
        &Model::default(),
        &Trajectory::default(),
        MODE,
        ControllerKind::Pd,
        options,
    )
    .unwrap()
}

/// Perfect model, no noise. With the controller evaluated at every RK4 stage the closed loop
/// is one smooth ODE and the error is the integration error: 1.1e-11 m and 1.8e-11 rad with
/// 1 ms steps, 4e-14 m with 0.25 ms steps. With a 1 kHz zero-order hold it is the hold's:
/// 7.9e-6 m and 5.6e-5 rad, halved at 2 kHz.
#[test]
fn computed_torque_with_a_perfect_model_tracks_to_the_integration_error() {
    let base = ControlOptions::default();
    let cont = ct(&ControlOptions {
        sampling: Sampling::Continuous,
        ..base
    });
    assert!(cont.completed());
    let e = cont.max_abs_error();
    assert!(e.x <= 1e-10 && e.y.max(e.z) <= 1e-10, "{e}");
    let fine = ct(&ControlOptions {
        sampling: Sampling::Continuous,
        substeps: 2,
        ..base
    });
    let ratio = e.max() / fine.max_abs_error().max();
    assert!((10.0..22.0).contains(&ratio), "order ratio {ratio}");
    let held = ct(&base);
    let eh = held.max_abs_error();
    assert!(eh.x <= 2e-5 && eh.y.max(eh.z) <= 1e-4, "{eh}");
    let held_2k = ct(&ControlOptions {
        rate_hz: 2000.0,
        ..base
    });
    let ratio = eh.max() / held_2k.max_abs_error().max();
    assert!((1.7..2.3).contains(&ratio), "hold ratio {ratio}");
}

/// +20 % payload mass in the controller: the error stays bounded and small (measured
/// 1.1 mm, 0.046°, 0.062°). It is the offset the loop leaves: at rest the plant needs g(x)
/// and gets M̂(x) K_p (x_d − x) + ĝ(x), so x − x_d = M̂⁻¹ (ĝ − g) / ω_n², with M̂ the
/// controller's actuator-space mass matrix and ĝ − g its static torque error, both at the
/// final x. Checked after a 1 s hold at the last waypoint, where the transient has decayed
/// by (1 + ω_n t) e^(−ω_n t) ≈ 4e-10.
#[test]
fn computed_torque_with_a_payload_error_stays_close() {
    let model = Model::default();
    let options = ControlOptions {
        payload_error: 0.2,
        ..ControlOptions::default()
    };
    let run = ct(&options);
    assert!(run.completed());
    let e = run.max_abs_error();
    assert!(e.x <= 2e-3 && e.y.max(e.z) <= 0.1f64.to_radians(), "{e}");
    assert!(e.x >= 5e-4, "a 10 kg error must show: {e}");
    let mut waypoints = Trajectory::default().waypoints().to_vec();
    let mut hold = *waypoints.last().unwrap();
    hold.t += 1.0;
    waypoints.push(hold);
    let held = Trajectory::new(waypoints, None).unwrap();
    let run = control_run(
        &model,
        &held,
        MODE,
        ControllerKind::ComputedTorque,
        &options,
    )
    .unwrap();
    let last = run.samples.last().unwrap();
    let wrong = controller_model(&model, 0.2).unwrap();
    let controller = ReducedModel::new(&wrong, MODE);
    let x = last.state.x;
    let ks = ReducedModel::new(&model, MODE)
        .kinematics(&x, &Vector3::zeros())
        .unwrap();
    let ks_wrong = controller.kinematics(&x, &Vector3::zeros()).unwrap();
    let dg = static_torques(&wrong, &ks_wrong).unwrap() - static_torques(&model, &ks).unwrap();
    let (m, _) = controller.mass_and_bias(&x, &Vector3::zeros()).unwrap();
    let w = ComputedTorqueGains::default().omega_n;
    let predicted = m.lu().solve(&dg).unwrap() / (w * w);
    let got = last.error();
    assert!(
        (got - predicted).norm() <= 1e-6 * predicted.norm(),
        "{got} vs {predicted}"
    );
}

/// PD in joint space with gravity compensation, ω = 40 rad/s: within 1.5 mm and 0.3°
/// (measured 1.15 mm, 0.23°, 0.27°). The error is the uncompensated inertia torque over K_p:
/// doubling ω divides it by about 4. With +20 % payload it stays within 2 mm and 0.35°.
#[test]
fn pd_tracks_within_a_few_tenths_of_a_degree() {
    let base = ControlOptions::default();
    let run = pd(&base);
    assert!(run.completed());
    let e = run.max_abs_error();
    assert!(e.x <= 1.5e-3 && e.y.max(e.z) <= 0.3f64.to_radians(), "{e}");
    let stiff = pd(&ControlOptions {
        pd: PdBandwidth {
            omega: 80.0,
            zeta: 1.0,
        },
        ..base
    });
    let ratio = e.max() / stiff.max_abs_error().max();
    assert!((3.0..5.5).contains(&ratio), "ratio {ratio}");
    let wrong = pd(&ControlOptions {
        payload_error: 0.2,
        ..base
    });
    let e = wrong.max_abs_error();
    assert!(e.x <= 2e-3 && e.y.max(e.z) <= 0.35f64.to_radians(), "{e}");
    // The gains follow the joint-space inertia at the start pose.
    let m = joint_inertia(
        &Model::default(),
        MODE,
        &start_state(&Trajectory::default()).x,
    )
    .unwrap();
    assert!(m[(0, 0)] > 30.0 && m[(0, 0)] < 50.0, "{m}");
}

/// Limits just below the peak torques each controller asks for (computed torque 1185 N·m,
/// PD 1232 N·m) and above the 1150 N·m peak of the static torques: every applied torque
/// respects the limit, it clips at some samples (135 and 163), and the loop still tracks
/// (measured 1.3e-4 m / 2.2e-4 rad and 1.1e-3 m / 4.6e-3 rad). The machine works close to its
/// torque capacity at t ≈ 4.8 s: a limit of 1100 N·m, below the static torque there, lets the
/// platform sag by decimetres before the trajectory brings it back.
#[test]
fn torque_limits_are_respected() {
    let run = |kind, limit| {
        control_run(
            &Model::default(),
            &Trajectory::default(),
            MODE,
            kind,
            &ControlOptions {
                torque_limit: Some(limit),
                ..ControlOptions::default()
            },
        )
        .unwrap()
    };
    for (kind, limit, bound) in [
        (ControllerKind::ComputedTorque, 1180.0, (3e-4, 5e-4)),
        (ControllerKind::Pd, 1220.0, (1.5e-3, 6e-3)),
    ] {
        let r = run(kind, limit);
        assert!(r.completed(), "{kind:?}");
        assert!(r.peak_torque().max() <= limit, "{kind:?}");
        let clipped = r.samples.iter().filter(|s| s.saturated).count();
        assert!(
            (50..400).contains(&clipped),
            "{kind:?} clipped {clipped} times"
        );
        assert!(r
            .samples
            .iter()
            .filter(|s| s.saturated)
            .all(|s| s.tau.iter().any(|v| v.abs() == limit)));
        let e = r.max_abs_error();
        assert!(e.x <= bound.0 && e.y.max(e.z) <= bound.1, "{kind:?} {e}");
    }
    let weak = run(ControllerKind::ComputedTorque, 1100.0);
    assert!(weak.peak_torque().max() <= 1100.0);
    assert!(weak.max_abs_error().x > 0.1, "{}", weak.max_abs_error());
}

/// Seeded noise: the same seed gives the same run bit for bit, another seed another run;
/// the noise raises the error of computed torque above the noiseless one and keeps it small
/// (measured 2.4e-5 m, 4.7e-3°).
#[test]
fn sensor_noise_is_reproducible_and_bounded() {
    let noise = NoiseStd {
        x: Vector3::new(1e-5, 2e-5, 2e-5),
        x_dot: Vector3::new(1e-3, 2e-3, 2e-3),
    };
    let traj = head(3);
    let run = |seed: u64| {
        control_run(
            &Model::default(),
            &traj,
            MODE,
            ControllerKind::ComputedTorque,
            &ControlOptions {
                noise,
                seed,
                ..ControlOptions::default()
            },
        )
        .unwrap()
    };
    let a = run(5);
    let b = run(5);
    let c = run(6);
    assert_eq!(a, b);
    assert_ne!(a.samples[10].tau, c.samples[10].tau);
    let quiet = control_run(
        &Model::default(),
        &traj,
        MODE,
        ControllerKind::ComputedTorque,
        &ControlOptions::default(),
    )
    .unwrap();
    let (e, e0) = (a.max_abs_error(), quiet.max_abs_error());
    assert!(e.x > 1.5 * e0.x, "{e} {e0}");
    assert!(e.x <= 5e-5 && e.y.max(e.z) <= 2e-4, "{e}");
}

/// The multibody module as the plant of computed-torque control (first 2.2 s): it follows
/// the reduced plant's run to 1e-9 m / 1e-8 rad.
#[test]
fn computed_torque_on_the_multibody_plant_matches_the_reduced_plant() {
    let traj = head(3);
    let run = |engine| {
        control_run(
            &Model::default(),
            &traj,
            MODE,
            ControllerKind::ComputedTorque,
            &ControlOptions {
                engine,
                ..ControlOptions::default()
            },
        )
        .unwrap()
    };
    let mb = run(Engine::Multibody);
    let red = run(Engine::Reduced);
    assert!(mb.completed() && mb.drift.is_some());
    let d = max_diff(&mb, &red);
    assert!(d.x <= 1e-9 && d.y.max(d.z) <= 1e-8, "{d}");
}

#[test]
fn a_controller_model_error_needs_a_payload() {
    let bare = Model::default().with_payload(None).unwrap();
    assert!(controller_model(&bare, 0.2).is_err());
    assert!(controller_model(&Model::default(), -1.5).is_err());
    let m = controller_model(&Model::default(), 0.2).unwrap();
    assert!((m.payload().unwrap().mass - 60.0).abs() < 1e-12);
}

// ---------------------------------------------------------------- command line

fn read_csv(path: &std::path::Path) -> (Vec<String>, Vec<Vec<f64>>) {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    let header = lines.next().unwrap().split(',').map(String::from).collect();
    let rows = lines
        .map(|l| l.split(',').map(|v| v.parse().unwrap()).collect())
        .collect();
    (header, rows)
}

/// A trajectory file of the first two waypoints (1 s) of the default trajectory.
fn short_trajectory(dir: &std::path::Path) -> std::path::PathBuf {
    let path = dir.join("short.toml");
    std::fs::write(&path, head(2).to_toml()).unwrap();
    path
}

#[test]
fn cli_computed_torque_writes_the_csv_and_plots() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("sim");
    let o = rrs3()
        .args(["simulate", "--out", out.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let stdout = String::from_utf8(o.stdout).unwrap();
    assert!(stdout.contains("computed-torque"), "{stdout}");
    let (header, rows) = read_csv(&out.join("simulation.csv"));
    assert_eq!(header, SimRun::CSV_HEADER);
    assert_eq!(rows.len(), 9001);
    // Same numbers as the library's run.
    let lib = ct(&ControlOptions::default());
    for (row, s) in rows.iter().zip(&lib.samples).step_by(997) {
        assert_eq!(row[0], s.t);
        assert_eq!(row[4], s.state.x.x);
        assert_eq!(row[13], s.tau.x);
    }
    for f in ["tracking.svg", "tracking.png", "torques.svg", "torques.png"] {
        assert!(std::fs::metadata(out.join(f)).unwrap().len() > 1000, "{f}");
    }
}

#[test]
fn cli_pd_with_payload_error_limit_and_noise() {
    let dir = tempfile::tempdir().unwrap();
    let traj = short_trajectory(dir.path());
    let args = |out: &str, seed: &str| {
        vec![
            "simulate".to_string(),
            "--file".into(),
            traj.to_str().unwrap().into(),
            "--controller".into(),
            "pd".into(),
            "--payload-error".into(),
            "0.2".into(),
            "--torque-limit".into(),
            "1000".into(),
            "--noise-z".into(),
            "1e-5".into(),
            "--noise-psi".into(),
            "0.001".into(),
            "--seed".into(),
            seed.into(),
            "--rate".into(),
            "500".into(),
            "--out".into(),
            dir.path().join(out).to_str().unwrap().into(),
        ]
    };
    for (out, seed) in [("a", "9"), ("b", "9"), ("c", "10")] {
        let o = rrs3().args(args(out, seed)).output().unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    }
    let (_, a) = read_csv(&dir.path().join("a/simulation.csv"));
    let (_, b) = read_csv(&dir.path().join("b/simulation.csv"));
    let (_, c) = read_csv(&dir.path().join("c/simulation.csv"));
    assert_eq!(a.len(), 501);
    assert_eq!(a, b, "same seed, same run");
    assert_ne!(a, c, "another seed, another run");
    for row in &a {
        assert!(row[13..16].iter().all(|v| v.abs() <= 1000.0));
        assert!(row[7].abs() < 5e-3, "z error {}", row[7]);
    }
}

/// Open loop from a torque table: `t,tau1,tau2,tau3` (and the trajectory.csv columns) at
/// 1 kHz, linearly interpolated, over the first second: within 1e-6 m and 1e-5 rad on both
/// engines.
#[test]
fn cli_open_loop_from_a_torque_table() {
    let dir = tempfile::tempdir().unwrap();
    let traj_file = short_trajectory(dir.path());
    let (model, traj) = (Model::default(), head(2));
    let mut plain = String::from("t,tau1,tau2,tau3\n");
    let mut vw = String::from("t,z,tau1_virtual_work,tau2_virtual_work,tau3_virtual_work\n");
    for k in 0..=1000 {
        let t = k as f64 * 1e-3;
        let tau = trajectory_torques(&model, &traj, MODE, t).unwrap();
        plain += &format!("{t},{},{},{}\n", tau.x, tau.y, tau.z);
        vw += &format!("{t},0.9,{},{},{}\n", tau.x, tau.y, tau.z);
    }
    std::fs::write(dir.path().join("tau.csv"), plain).unwrap();
    std::fs::write(dir.path().join("trajectory.csv"), vw).unwrap();
    for (table, engine) in [("tau.csv", "reduced"), ("trajectory.csv", "multibody")] {
        let out = dir.path().join(format!("out-{engine}"));
        let o = rrs3()
            .args([
                "simulate",
                "--file",
                traj_file.to_str().unwrap(),
                "--torques",
                dir.path().join(table).to_str().unwrap(),
                "--engine",
                engine,
                "--out",
                out.to_str().unwrap(),
            ])
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let (_, rows) = read_csv(&out.join("simulation.csv"));
        assert_eq!(rows.len(), 1001);
        let ez = rows.iter().map(|r| r[7].abs()).fold(0.0, f64::max);
        let epsi = rows
            .iter()
            .map(|r| r[8].abs().max(r[9].abs()))
            .fold(0.0, f64::max);
        assert!(ez <= 1e-6 && epsi <= 1e-5, "{engine}: {ez} {epsi}");
    }
}

#[test]
fn cli_errors_are_one_line_and_leave_no_output() {
    let dir = tempfile::tempdir().unwrap();
    let traj_file = short_trajectory(dir.path());
    let bad = dir.path().join("bad.csv");
    std::fs::write(&bad, "t,tau1,tau2,tau3\n0,1,2,3\n0.5,1,x,3\n1,1,2,3\n").unwrap();
    let out = dir.path().join("out");
    let o = out.to_str().unwrap();
    let t = traj_file.to_str().unwrap();
    let err = fails(&[
        "simulate",
        "--file",
        t,
        "--torques",
        bad.to_str().unwrap(),
        "--out",
        o,
    ]);
    assert!(err.contains("bad.csv, row 2, column tau2"), "{err}");
    assert!(!out.join("simulation.csv").exists());
    let short = dir.path().join("short.csv");
    std::fs::write(&short, "t,tau1,tau2,tau3\n0,1,2,3\n0.5,1,2,3\n").unwrap();
    let err = fails(&[
        "simulate",
        "--file",
        t,
        "--torques",
        short.to_str().unwrap(),
        "--out",
        o,
    ]);
    assert!(err.contains("short.csv") && err.contains("0.5"), "{err}");
    let err = fails(&[
        "simulate",
        "--torques",
        bad.to_str().unwrap(),
        "--controller",
        "pd",
        "--out",
        o,
    ]);
    assert!(err.contains("usage"), "{err}");
    let err = fails(&["simulate", "--stop-error-z", "0.01", "--out", o]);
    assert!(err.contains("usage"), "{err}");
    let err = fails(&["simulate", "--controller", "lqr", "--out", o]);
    assert!(err.contains("lqr"), "{err}");
    let err = fails(&["simulate", "--file", t, "--torque-limit", "-5", "--out", o]);
    assert!(err.contains("--torque-limit"), "{err}");
    let err = fails(&["simulate", "--file", t, "--rate", "0", "--out", o]);
    assert!(err.contains("rate"), "{err}");
    let err = fails(&["simulate", "--file", t, "--noise-psi", "-1", "--out", o]);
    assert!(err.contains("noise"), "{err}");
    let err = fails(&[
        "simulate",
        "--file",
        dir.path().join("none.toml").to_str().unwrap(),
        "--out",
        o,
    ]);
    assert!(err.contains("none.toml"), "{err}");
    assert!(!out.exists() || std::fs::read_dir(&out).unwrap().next().is_none());
}

/// A torque table whose header names a column it reads twice (`t`, or a torque column) is
/// refused with one line and exit status 2, instead of reading the first copy.
#[test]
fn cli_torque_table_with_a_column_twice_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let traj_file = short_trajectory(dir.path());
    let out = dir.path().join("out");
    for (name, text, column) in [
        ("t2.csv", "t,tau1,tau2,tau3,t\n0,1,2,3,5\n1,1,2,3,6\n", "t"),
        (
            "vw2.csv",
            "t,tau1_virtual_work,tau2_virtual_work,tau3_virtual_work,tau3_virtual_work\n0,1,2,3,4\n1,1,2,3,4\n",
            "tau3_virtual_work",
        ),
    ] {
        let table = dir.path().join(name);
        std::fs::write(&table, text).unwrap();
        let o = rrs3()
            .args(["simulate", "--file"])
            .arg(&traj_file)
            .arg("--torques")
            .arg(&table)
            .arg("--out")
            .arg(&out)
            .output()
            .unwrap();
        let e = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{e}");
        assert_eq!(e.trim_end().lines().count(), 1, "{e}");
        assert!(
            e.contains(&format!(
                "{name}: column '{column}' appears more than once in the header"
            )),
            "{e}"
        );
        assert!(!out.join("simulation.csv").exists());
    }
}

#[test]
fn cli_help_explains_the_options() {
    let o = rrs3().args(["simulate", "--help"]).output().unwrap();
    assert!(o.status.success());
    let help = String::from_utf8(o.stdout).unwrap();
    for word in [
        "--torques",
        "--controller",
        "--engine",
        "--payload-error",
        "--torque-limit",
        "--noise-z",
        "--noise-psi",
        "--seed",
        "--rate",
        "simulation.csv",
        "tau1_virtual_work",
        "Example",
    ] {
        assert!(help.contains(word), "help lacks {word}:\n{help}");
    }
}

#[test]
fn open_loop_stops_on_the_height_in_m_or_the_angles_in_degrees() {
    let dir = tempfile::tempdir().unwrap();
    let traj_file = short_trajectory(dir.path());
    // No torque at all: the platform falls. About the static torques (−475 N·m each at the
    // start) but uneven: it tilts.
    let mut zero = String::from("t,tau1,tau2,tau3\n");
    let mut uneven = zero.clone();
    for k in 0..=10 {
        zero += &format!("{},0,0,0\n", k as f64 * 0.1);
        uneven += &format!("{},-415,-475,-535\n", k as f64 * 0.1);
    }
    let zero_table = dir.path().join("zero.csv");
    std::fs::write(&zero_table, zero).unwrap();
    let uneven_table = dir.path().join("uneven.csv");
    std::fs::write(&uneven_table, uneven).unwrap();
    let run = |table: &std::path::Path, z: &str, psi: &str| {
        let out = dir.path().join(format!("out-{z}-{psi}"));
        let table = table.to_path_buf();
        let o = rrs3()
            .args(["simulate", "--trajectory", traj_file.to_str().unwrap()])
            .args(["--torques", table.to_str().unwrap()])
            .args(["--stop-error-z", z, "--stop-error-psi", psi])
            .args(["--out", out.to_str().unwrap()])
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let text = String::from_utf8(o.stdout).unwrap();
        let note = text
            .lines()
            .find(|l| l.starts_with("note: the run stopped early"))
            .unwrap_or_else(|| panic!("no stop: {text}"))
            .to_string();
        let (_, rows) = read_csv(&out.join("simulation.csv"));
        let last = rows.last().unwrap().clone();
        (note, last)
    };
    // A tight height threshold (1 mm) and a loose angle one (45°): it stops on O7z.
    let (note, last) = run(&zero_table, "0.001", "45");
    assert!(
        note.contains("O7z error") && note.contains(" m passed"),
        "{note}"
    );
    assert!(last[7].abs() > 0.001 && last[8].abs().max(last[9].abs()) < 45f64.to_radians());
    // A loose height threshold (1 m) and a tight angle one (0.01°, in degrees on the command
    // line, 1.745e-4 rad in the note): it stops on an angle.
    let (note, last) = run(&uneven_table, "1", "0.01");
    assert!(
        note.contains("ψ") && note.contains("threshold 1.745e-4 rad"),
        "{note}"
    );
    assert!(last[8].abs().max(last[9].abs()) > 0.01f64.to_radians() && last[7].abs() < 1.0);
}
