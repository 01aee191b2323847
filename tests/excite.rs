//! The `kind = "fourier"` trajectory and `rrs3 excite`: the file round-trips, the motion rests
//! at both ends, the optimised excitation is better conditioned than its seeded start, passes
//! the trajectory check and the drives' limits, and bad input gets one line with exit 2.

mod common;

use nalgebra::Vector3;

use common::cli::rrs3;
use rrs3::actuator::Actuator;
use rrs3::analysis::excitation::{excite, trajectory_condition, ExciteOptions};
use rrs3::identification::regressor::{regressor_of_state, standard_parameters};
use rrs3::kinematics::inverse::WorkingMode;
use rrs3::kinematics::velocity::KinematicState;
use rrs3::trajectory::{validate, FourierSeries, Trajectory, TrajectoryError};
use rrs3::Model;

const FILE: &str = r#"kind = "fourier"
description = "two harmonics"
mode = "ooo"
duration = 8.0
centre = [0.9, 0.0, 0.0]

[[harmonic]]
sin = [0.02, 0.05, -0.04]
cos = [0.01, 0.0, 0.03]

[[harmonic]]
sin = [0.0, -0.02, 0.01]
cos = [-0.01, 0.02, 0.0]
"#;

/// Runs `args`, expects exit status 2 and one line on stderr without a panic.
fn fails2(args: &[&str]) -> String {
    let out = rrs3().args(args).output().unwrap();
    assert_eq!(out.status.code(), Some(2), "{args:?}");
    let err = String::from_utf8(out.stderr).unwrap();
    assert!(!err.contains("panicked"), "{err}");
    assert_eq!(err.trim_end().lines().count(), 1, "not one line: {err}");
    err
}

#[test]
fn the_fourier_kind_round_trips_and_evaluates_its_series() {
    let t = Trajectory::from_toml_str(FILE, "f.toml").unwrap();
    let f = t.fourier_series().unwrap();
    assert_eq!(f.harmonics(), 2);
    assert_eq!((t.start_time(), t.duration()), (0.0, 8.0));
    assert_eq!(t.mode(), Some(WorkingMode::OOO));
    assert_eq!(t.description(), Some("two harmonics"));
    let again = Trajectory::from_toml_str(&t.to_toml(), "again").unwrap();
    assert_eq!(again, t);
    // The series by hand at τ = 0.3: σ = s(0.3), x = c + Σ a sin(2πkσ) + b cos(2πkσ).
    let tau: f64 = 0.3;
    let sigma = 35.0 * tau.powi(4) - 84.0 * tau.powi(5) + 70.0 * tau.powi(6) - 20.0 * tau.powi(7);
    let w = 2.0 * std::f64::consts::PI * sigma;
    let z = 0.9 + 0.02 * w.sin() + 0.01 * w.cos() + 0.0 * (2.0 * w).sin() - 0.01 * (2.0 * w).cos();
    assert!((t.eval(2.4).x[0] - z).abs() < 1e-14);
    // A waypoint file is unchanged by the new keys, and writes no kind.
    let d = Trajectory::default();
    assert!(d.fourier_series().is_none() && !d.to_toml().contains("kind"));
}

#[test]
fn a_fourier_trajectory_rests_exactly_at_both_ends() {
    let t = Trajectory::from_toml_str(FILE, "f.toml").unwrap();
    for time in [0.0, 8.0] {
        let p = t.eval(time);
        assert_eq!(p.x_dot, Vector3::zeros());
        assert_eq!(p.x_ddot, Vector3::zeros());
        assert_eq!(p.x, t.fourier_series().unwrap().rest_pose());
    }
    // Just inside the ends the rates vanish like τ³ and τ² (septic path parameter).
    let p = t.eval(8e-3);
    assert!(p.x_dot.norm() < 1e-7 && p.x_ddot.norm() < 1e-4, "{p:?}");
    let q = t.eval(8.0 - 8e-3);
    assert!(q.x_dot.norm() < 1e-7 && q.x_ddot.norm() < 1e-4, "{q:?}");
    // ... while the motion does move in between.
    assert!(t.eval(4.0).x_dot.norm() > 0.05);
}

#[test]
fn bad_fourier_files_get_one_line_naming_the_line() {
    let cases: [(&str, String, &str); 6] = [
        (
            "missing duration",
            FILE.replace("duration = 8.0\n", ""),
            "missing key duration",
        ),
        (
            "bad duration",
            FILE.replace("duration = 8.0", "duration = -1.0"),
            "line 4: fourier: duration = -1 s",
        ),
        (
            "nan",
            FILE.replace("sin = [0.0, -0.02, 0.01]", "sin = [0.0, nan, 0.01]"),
            "line 11: fourier: harmonic 2: sin psi_x = NaN",
        ),
        (
            "unknown kind",
            FILE.replace("\"fourier\"", "\"spline\""),
            "kind = \"spline\" is not a trajectory kind",
        ),
        (
            "waypoint keys",
            format!("{FILE}\n[[waypoint]]\nt = 0.0\nz = 0.9\npsi_x = 0.0\npsi_y = 0.0\n"),
            "no [[waypoint]] tables",
        ),
        (
            "no harmonics",
            FILE.split("[[harmonic]]").next().unwrap().to_string(),
            "0 [[harmonic]] tables",
        ),
    ];
    for (what, text, expect) in cases {
        let e = Trajectory::from_toml_str(&text, "f.toml")
            .unwrap_err()
            .to_string();
        assert!(e.contains(expect), "{what}: {e}");
        assert_eq!(e.lines().count(), 1, "{what}: {e}");
    }
    let fourier_keys = "description = \"x\"\nduration = 2.0\n[[waypoint]]\nt = 0.0\nz = 0.9\npsi_x = 0.0\npsi_y = 0.0\n[[waypoint]]\nt = 1.0\nz = 0.9\npsi_x = 0.0\npsi_y = 0.0\n";
    let e = Trajectory::from_toml_str(fourier_keys, "w.toml").unwrap_err();
    assert!(
        matches!(e, TrajectoryError::Parse { .. })
            && e.to_string().contains("duration belongs to kind"),
        "{e}"
    );
}

fn drive() -> Actuator {
    Actuator {
        gear_ratio: 100.0,
        rotor_inertia: 1.2e-4,
        viscous: 2.0,
        coulomb: 5.0,
        rated_torque: Some(600.0),
        peak_torque: Some(1500.0),
        max_speed: Some(0.6),
    }
}

#[test]
fn the_excitation_is_better_conditioned_than_its_start_and_keeps_every_limit() {
    let model = Model::default().with_actuator(Some(drive())).unwrap();
    let opts = ExciteOptions {
        duration: 20.0,
        harmonics: 4,
        ..ExciteOptions::default()
    };
    let ex = excite(&model, &opts).unwrap();
    let mode = WorkingMode::OOO;
    // The condition numbers, recomputed independently of the search.
    let c_opt = trajectory_condition(&model, &ex.trajectory, mode, opts.samples);
    let c_seed = trajectory_condition(&model, &ex.seed_trajectory, mode, opts.samples);
    eprintln!(
        "condition {c_opt:.4e} (seed {c_seed:.4e}), {} evaluations, step {}",
        ex.evaluations, ex.step
    );
    assert!(
        (c_opt - ex.condition).abs() <= 1e-9 * c_opt,
        "{c_opt} vs {}",
        ex.condition
    );
    assert!((c_seed - ex.seed_condition).abs() <= 1e-9 * c_seed);
    assert!(c_opt < 0.5 * c_seed, "{c_opt} vs {c_seed}");
    // More instants give about the same condition: it is a property of the motion.
    let c_dense = trajectory_condition(&model, &ex.trajectory, mode, 1000);
    assert!((c_dense / c_opt - 1.0).abs() < 0.5, "{c_dense} vs {c_opt}");
    // The trajectory check of `rrs3 trajectory`.
    let report = validate(&model, &ex.trajectory, mode).unwrap();
    assert!(report.min_elbow_sine.0 >= 0.2 && report.min_parallel.0 >= 0.05);
    // The drives' limits at 1 kHz, torques by the regressor of the model with its drives.
    let pi = standard_parameters(&model);
    let (mut tau_max, mut speed_max) = (0.0f64, 0.0f64);
    for k in 0..=20_000 {
        let s = ex.trajectory.state(k as f64 * 1e-3, mode);
        let tau = regressor_of_state(&model, &s).unwrap().torques(&pi);
        let ks = KinematicState::from_task(&model, &s.x, &s.x_dot, mode).unwrap();
        tau_max = tau_max.max(tau.amax());
        speed_max = speed_max.max(ks.theta.rate(&s.x_dot).amax());
    }
    eprintln!("peak torque {tau_max:.1} N m, peak speed {speed_max:.4} rad/s");
    assert!(
        tau_max <= 1500.0 && speed_max <= 0.6,
        "{tau_max} {speed_max}"
    );
    // The limits bind: without them the same search goes beyond.
    let free = excite(&Model::default(), &opts).unwrap();
    assert!(
        free.peak_torque.iter().cloned().fold(0.0, f64::max) > 1500.0
            || free.peak_speed.iter().cloned().fold(0.0, f64::max) > 0.6
    );
    // Seeded: the same options give the same trajectory.
    assert_eq!(excite(&model, &opts).unwrap().trajectory, ex.trajectory);
}

#[test]
fn a_fourier_series_built_in_code_is_validated_like_a_file() {
    let f = FourierSeries {
        start: 0.0,
        duration: 0.0,
        centre: Vector3::new(0.9, 0.0, 0.0),
        sin: vec![Vector3::zeros()],
        cos: vec![Vector3::zeros()],
    };
    let e = Trajectory::fourier(f, None, None).unwrap_err().to_string();
    assert!(
        e.starts_with("<trajectory>: fourier: duration = 0 s"),
        "{e}"
    );
}

#[test]
fn rrs3_excite_writes_a_trajectory_that_trajectory_and_simulate_accept() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("ex");
    let o = rrs3()
        .args([
            "excite",
            "--duration",
            "12",
            "--harmonics",
            "3",
            "--json",
            "--out",
        ])
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let j: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let (c, s) = (
        j["condition_number"].as_f64().unwrap(),
        j["seed_condition_number"].as_f64().unwrap(),
    );
    assert!(c < s, "{j}");
    for f in ["excitation.toml", "summary.txt", "motion.svg", "motion.png"] {
        assert!(out.join(f).is_file(), "{f}");
    }
    let traj = out.join("excitation.toml");
    let t = Trajectory::from_file(&traj).unwrap();
    assert_eq!(t.fourier_series().unwrap().harmonics(), 3);
    for cmd in ["trajectory", "simulate"] {
        let o = rrs3()
            .args([cmd, "--file", traj.to_str().unwrap(), "--out"])
            .arg(dir.path().join(cmd))
            .output()
            .unwrap();
        assert!(
            o.status.success(),
            "{cmd}: {}",
            String::from_utf8_lossy(&o.stderr)
        );
    }
    // Bad input: one line, exit 2, nothing written.
    let bad = dir.path().join("bad");
    let b = bad.to_str().unwrap();
    let e = fails2(&["excite", "--duration=-1", "--out", b]);
    assert!(e.contains("--duration -1"), "{e}");
    let e = fails2(&["excite", "--duration", "10", "--harmonics", "0", "--out", b]);
    assert!(e.contains("--harmonics 0"), "{e}");
    let e = fails2(&["excite", "--duration", "nan", "--out", b]);
    assert!(e.contains("duration"), "{e}");
    assert!(!bad.exists());
    let file = dir.path().join("f.toml");
    std::fs::write(&file, FILE.replace("duration = 8.0", "duration = 1e400")).unwrap();
    let e = fails2(&["trajectory", "--file", file.to_str().unwrap(), "--out", b]);
    assert!(e.contains("f.toml"), "{e}");
}
