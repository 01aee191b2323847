//! The command line end to end: output formats, SI JSON, and bad input (exit status, one
//! line on stderr, no panic).

mod common;
use common::cli::{fails, rrs3};
use serde_json::Value;

#[test]
fn model_prints_the_default_as_loadable_toml() {
    let out = rrs3().arg("model").output().unwrap();
    assert!(out.status.success());
    let text = String::from_utf8(out.stdout).unwrap();
    let m = rrs3::Model::from_toml_str(&text, "stdout").unwrap();
    assert_eq!(m, rrs3::Model::default());
}

#[test]
fn ik_json_is_si_and_matches_the_worked_example() {
    let out = rrs3()
        .args([
            "ik", "--z", "0.9", "--psi-x", "-10", "--psi-y", "15", "--json",
        ])
        .output()
        .unwrap();
    assert!(out.status.success());
    let v: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["pose"]["z"].as_f64().unwrap(), 0.9);
    assert!((v["pose"]["psi_x"].as_f64().unwrap() - (-10f64).to_radians()).abs() < 1e-15);
    let sols = v["solutions"].as_array().unwrap();
    assert_eq!(sols.len(), 8);
    let ooo = sols.iter().find(|s| s["mode"] == "ooo").unwrap();
    let theta: Vec<f64> = ooo["theta"]
        .as_array()
        .unwrap()
        .iter()
        .map(|t| t.as_f64().unwrap().to_degrees())
        .collect();
    for (got, want) in theta.iter().zip([-27.83, -32.40, -43.99]) {
        assert!((got - want).abs() < 0.006, "{theta:?}");
    }
}

#[test]
fn ik_one_mode_and_equals_sign_forms() {
    let out = rrs3()
        .args([
            "ik",
            "--z=0.9",
            "--psi-x=-10",
            "--psi-y=15",
            "--mode",
            "ioi",
            "--json",
        ])
        .output()
        .unwrap();
    assert!(out.status.success());
    let v: Value = serde_json::from_slice(&out.stdout).unwrap();
    let sols = v["solutions"].as_array().unwrap();
    assert_eq!(sols.len(), 1);
    assert_eq!(sols[0]["mode"], "ioi");
}

#[test]
fn ik_table_is_in_degrees() {
    let out = rrs3()
        .args(["ik", "--z", "0.9", "--psi-x", "-10", "--psi-y", "15"])
        .output()
        .unwrap();
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(text.contains("-27.8279") && text.contains("ooo"), "{text}");
}

#[test]
fn bad_inputs_fail_with_one_clear_line() {
    let e = fails(&["ik", "--z", "3", "--psi-x", "0", "--psi-y", "0"]);
    assert!(e.contains("leg 1") && e.contains("1.525"), "{e}");
    let e = fails(&[
        "ik", "--z", "0.9", "--psi-x", "0", "--psi-y", "0", "--mode", "oxo",
    ]);
    assert!(e.contains("oxo"), "{e}");
    let e = fails(&["--model", "/nonexistent/m.toml", "model"]);
    assert!(e.contains("/nonexistent/m.toml"), "{e}");
}

/// Standard output that cannot be written (a full device) ends the run with one line and
/// exit 2, as any other error; standard error that cannot be written does not turn an error
/// into a crash (an abort, exit 134).
#[test]
fn unwritable_standard_streams_end_with_exit_2() {
    let full = || {
        std::fs::OpenOptions::new()
            .write(true)
            .open("/dev/full")
            .unwrap()
    };
    let run = |args: &[&str], stdout: bool| {
        let mut c = std::process::Command::new(env!("CARGO_BIN_EXE_rrs3"));
        c.args(args);
        if stdout {
            c.stdout(full());
        } else {
            c.stderr(full());
        }
        c.output().unwrap()
    };
    let ik = ["ik", "--z", "0.9", "--psi-x", "0", "--psi-y", "0"];
    for args in [&["model"][..], &ik] {
        let out = run(args, true);
        assert_eq!(out.status.code(), Some(2), "{args:?}");
        let err = String::from_utf8(out.stderr).unwrap();
        assert_eq!(
            err.trim_end(),
            "rrs3: error: cannot write to standard output: No space left on device (os error 28)",
            "{args:?}"
        );
    }
    let unreachable = ["ik", "--z", "9", "--psi-x", "0", "--psi-y", "0"];
    assert_eq!(run(&unreachable, false).status.code(), Some(2));
    assert_eq!(run(&["model"], false).status.code(), Some(0));
}

/// A negative number after a space is a value in every command, so it reaches the range
/// check of its option with the message of the form with `=`.
#[test]
fn negative_numbers_after_a_space_reach_the_range_checks() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("t");
    let out = out.to_str().unwrap();
    for (command, option, value) in [
        ("trajectory", "--rate", "-5"),
        ("excite", "--duration", "-1"),
        ("export-mjcf", "--timestep", "-1"),
    ] {
        let spaced = fails(&[command, "--out", out, option, value]);
        assert!(
            spaced.contains(option) && !spaced.contains("unexpected argument"),
            "{spaced}"
        );
        let joined = format!("{option}={value}");
        assert_eq!(fails(&[command, "--out", out, &joined]), spaced);
    }
    assert!(!std::path::Path::new(out).exists());
}

/// A rate that would take more samples than the limit is refused with that cause, not as a
/// rate that is not a finite number.
#[test]
fn too_many_samples_are_named_as_such() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("t");
    let e = fails(&[
        "trajectory",
        "--rate",
        "1e6",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(
        e.contains("samples, more than the limit of 1000000") && !e.contains("not a finite"),
        "{e}"
    );
    assert!(!out.exists());
}

#[test]
fn bad_model_files_are_named_with_the_key() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("bad.toml");
    let text = rrs3::model::DEFAULT_MODEL_TOML.replace("mass = 25.32", "mass = 25.32\ncolor = 3");
    std::fs::write(&path, text).unwrap();
    let e = fails(&["--model", path.to_str().unwrap(), "model"]);
    assert!(e.contains("bad.toml") && e.contains("color"), "{e}");
    let text = rrs3::model::DEFAULT_MODEL_TOML.replace("mass = 25.32", "mass = 0");
    std::fs::write(&path, text).unwrap();
    let e = fails(&[
        "--model",
        path.to_str().unwrap(),
        "ik",
        "--z",
        "1",
        "--psi-x",
        "0",
        "--psi-y",
        "0",
    ]);
    assert!(e.contains("upper_link.mass"), "{e}");
}

#[test]
fn other_geometry_through_a_model_file() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("wide.toml");
    let text = rrs3::model::DEFAULT_MODEL_TOML.replace("base_radius = 0.544", "base_radius = 0.8");
    std::fs::write(&path, text).unwrap();
    let out = rrs3()
        .args([
            "--model",
            path.to_str().unwrap(),
            "ik",
            "--z",
            "1.0",
            "--psi-x",
            "5",
            "--psi-y",
            "-5",
            "--json",
        ])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

#[test]
fn velocity_from_joint_rates_covers_every_assembly_mode_and_round_trips() {
    let out = rrs3()
        .args([
            "velocity",
            "--theta",
            "-27.83,-32.40,-43.99",
            "--theta-rates",
            "5,-3,2",
            "--theta-accels",
            "10,0,-20",
            "--json",
        ])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: Value = serde_json::from_slice(&out.stdout).unwrap();
    let sols = v["solutions"].as_array().unwrap();
    let fk = rrs3::kinematics::forward::forward_kinematics(
        &rrs3::Model::default(),
        &[
            -27.83f64.to_radians(),
            -32.40f64.to_radians(),
            -43.99f64.to_radians(),
        ],
    )
    .unwrap();
    assert_eq!(sols.len(), fk.len());
    for s in sols {
        // Task -> joint of the task rates found must give back the actuator rates.
        let td: Vec<f64> = s["theta_dot"]
            .as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_f64().unwrap())
            .collect();
        let tdd: Vec<f64> = s["theta_ddot"]
            .as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_f64().unwrap())
            .collect();
        for (got, want) in td.iter().zip([5.0, -3.0, 2.0]) {
            assert!((got - f64::to_radians(want)).abs() < 1e-10, "{td:?}");
        }
        for (got, want) in tdd.iter().zip([10.0, 0.0, -20.0]) {
            assert!((got - f64::to_radians(want)).abs() < 1e-9, "{tdd:?}");
        }
    }
}

#[test]
fn fk_draws_every_assembly_mode_on_one_sheet() {
    let dir = tempfile::tempdir().unwrap();
    for name in ["modes.svg", "modes.png"] {
        let path = dir.path().join(name);
        let out = rrs3()
            .args([
                "fk",
                "--theta",
                "-27.83,-32.40,-43.99",
                "--draw",
                path.to_str().unwrap(),
            ])
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let bytes = std::fs::read(&path).unwrap();
        if name.ends_with(".png") {
            assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n");
            assert!(bytes.len() > 50_000, "{} bytes", bytes.len());
        } else {
            let svg = String::from_utf8(bytes).unwrap();
            // One labelled cell per assembly mode (8 for this theta).
            assert_eq!(svg.matches("assembly mode #").count(), 8, "cells");
            assert!(svg.contains("</svg>"));
        }
    }
    // Any other extension is refused before anything is written.
    for name in ["modes.pdf", "modes"] {
        let path = dir.path().join(name);
        let err = fails(&["fk", "--theta", "0,0,0", "--draw", path.to_str().unwrap()]);
        assert!(err.contains(".svg or .png"), "{err}");
        assert!(!path.exists());
    }
}

#[test]
fn help_lists_the_values_and_names_no_spec_section() {
    for cmd in [
        "ik",
        "fk",
        "velocity",
        "dynamics",
        "trajectory",
        "simulate",
        "paper",
        "view",
        "export-mjcf",
    ] {
        let out = rrs3().args([cmd, "--help"]).output().unwrap();
        let help = String::from_utf8(out.stdout).unwrap();
        assert!(
            !help.contains("SPEC") && !help.contains('§'),
            "{cmd}: {help}"
        );
        if help.contains("--mode <") {
            assert!(
                help.contains("'o' elbow-out") && help.contains("'i' elbow-in"),
                "{cmd}"
            );
        }
        for bad in ["deg per s", "s^2", " d/s"] {
            assert!(!help.contains(bad), "{cmd}: {bad}");
        }
    }
    let out = rrs3().args(["dynamics", "--help"]).output().unwrap();
    let help = String::from_utf8(out.stdout).unwrap();
    assert!(
        help.contains("virtual-work") && help.contains("lagrange") && help.contains("multibody")
    );
    // --trajectory everywhere, --file kept as an alias.
    for cmd in ["trajectory", "simulate", "view", "paper"] {
        let out = rrs3().args([cmd, "--help"]).output().unwrap();
        let help = String::from_utf8(out.stdout).unwrap();
        assert!(help.contains("--trajectory <T.toml>"), "{cmd}");
    }
}
