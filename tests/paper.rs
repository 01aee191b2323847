//! The main job and the trajectory command end to end: every file is written, valid and
//! non-trivial, the report is self-contained, and the headline checks hold.

mod common;
use common::cli::{fails, names_in, rrs3, sparse_3gb};

#[test]
fn paper_writes_a_self_contained_report_with_its_files() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("paper");
    // No summary at the default place: the report says so.
    let run = rrs3()
        .args(["paper", "--out", out.to_str().unwrap()])
        .env("RRS3_MUJOCO_CHECK", "/nonexistent.json")
        .output()
        .unwrap();
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let stdout = String::from_utf8(run.stdout).unwrap();
    assert!(stdout.contains("report.html"), "{stdout}");
    let html = std::fs::read_to_string(out.join("report.html")).unwrap();
    // Self-contained: no external fetches of any kind.
    for bad in [
        "src=\"http",
        "href=\"http",
        "url(http",
        "<script src",
        "<link ",
    ] {
        assert!(!html.contains(bad), "report fetches something: {bad}");
    }
    // The sections and their figures are there (inline SVG).
    for section in [
        "Inverse kinematics",
        "Forward kinematics",
        "Trajectory",
        "Checks",
        "multibody",
        "MuJoCo",
    ] {
        assert!(html.contains(section), "missing section {section}");
    }
    assert!(html.matches("<svg").count() >= 9, "too few figures");
    // The interactive 3-D view, with its data and script inline.
    assert!(html.contains("id=\"rrs3-viewer\"") && html.contains("class=\"rrs3-data\""));
    assert!(html.len() > 200_000, "report too small: {}", html.len());
    // CSV files parse and have the expected sizes.
    let ik = std::fs::read_to_string(out.join("ik.csv")).unwrap();
    assert_eq!(ik.lines().count(), 1 + 8);
    let fk = std::fs::read_to_string(out.join("fk.csv")).unwrap();
    let modes = fk.lines().count() - 1;
    assert!((1..=16).contains(&modes));
    assert!(fk.lines().skip(1).any(|l| l.starts_with("ooo,")));
    let traj = std::fs::read_to_string(out.join("trajectory.csv")).unwrap();
    let header: Vec<&str> = traj.lines().next().unwrap().split(',').collect();
    for col in [
        "t",
        "z",
        "psi_x",
        "psi_y",
        "x",
        "y",
        "psi_z",
        "theta1",
        "phi3_dot",
        "tau1_virtual_work",
        "tau3_lagrange",
        "f2z",
        "power_residual",
    ] {
        assert!(header.contains(&col), "trajectory.csv lacks {col}");
    }
    // Headline checks: both methods agree along the whole trajectory, the power balances.
    let k_vw = header
        .iter()
        .position(|h| *h == "tau1_virtual_work")
        .unwrap();
    let k_lg = header.iter().position(|h| *h == "tau1_lagrange").unwrap();
    let k_res = header.iter().position(|h| *h == "power_residual").unwrap();
    let mut rows = 0;
    for line in traj.lines().skip(1) {
        let v: Vec<f64> = line.split(',').map(|x| x.parse().unwrap()).collect();
        for i in 0..3 {
            let (a, b) = (v[k_vw + i], v[k_lg + i]);
            assert!(
                (a - b).abs() <= 1e-9 * a.abs().max(1.0),
                "row {rows}: {a} vs {b}"
            );
        }
        assert!(
            v[k_res].abs() < 1e-8,
            "row {rows}: power residual {}",
            v[k_res]
        );
        rows += 1;
    }
    assert!(rows > 1000);
    // Every figure as a valid, non-trivial SVG and PNG.
    for stem in [
        "ik_modes",
        "fk_modes",
        "keyframes",
        "platform",
        "joints",
        "torques",
        "power",
        "singularity",
        "multibody_difference",
    ] {
        let svg = std::fs::read_to_string(out.join(format!("{stem}.svg"))).unwrap();
        assert!(
            svg.starts_with("<svg") || svg.starts_with("<?xml"),
            "{stem}.svg"
        );
        assert!(
            svg.trim_end().ends_with("</svg>") && svg.len() > 10_000,
            "{stem}.svg"
        );
        let png = std::fs::read(out.join(format!("{stem}.png"))).unwrap();
        assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n", "{stem}.png");
        assert!(png.len() > 20_000, "{stem}.png is {} bytes", png.len());
    }
    // No temporary file is left behind.
    for entry in std::fs::read_dir(&out).unwrap() {
        let name = entry.unwrap().file_name().to_string_lossy().to_string();
        assert!(
            !name.ends_with(".tmp") && !name.contains(".tmp."),
            "left over: {name}"
        );
    }
}

#[test]
fn trajectory_rejects_a_bad_file_with_one_line() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("t.toml");
    std::fs::write(&file, "[[waypoint]]\nt = 0.0\nz = 0.9\npsi_x = 0.0\npsi_y = 0.0\n[[waypoint]]\nt = 1.0\nz = 3.0\npsi_x = 0.0\npsi_y = 0.0\n").unwrap();
    let out = dir.path().join("out");
    let run = rrs3()
        .args([
            "trajectory",
            "--file",
            file.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert!(!run.status.success());
    let err = String::from_utf8(run.stderr).unwrap();
    assert_eq!(err.trim_end().lines().count(), 1, "{err}");
    assert!(err.contains("leg") && err.contains("t = "), "{err}");
    assert!(!out.exists() || std::fs::read_dir(&out).unwrap().next().is_none());
}

#[test]
fn trajectory_of_a_file_writes_samples_at_the_rate() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("t.toml");
    std::fs::write(&file, "mode = \"ooo\"\n[[waypoint]]\nt = 0.0\nz = 0.9\npsi_x = 0.0\npsi_y = 0.0\n[[waypoint]]\nt = 1.0\nz = 1.0\npsi_x = 0.1\npsi_y = -0.1\n").unwrap();
    let out = dir.path().join("out");
    let run = rrs3()
        .args([
            "trajectory",
            "--file",
            file.to_str().unwrap(),
            "--rate",
            "200",
            "--out",
            out.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let csv = std::fs::read_to_string(out.join("trajectory.csv")).unwrap();
    assert_eq!(csv.lines().count(), 1 + 201);
    let summary = std::fs::read_to_string(out.join("actuators.csv")).unwrap();
    assert_eq!(summary.lines().count(), 4);
}

#[test]
fn paper_runs_on_another_geometry_with_its_own_trajectory() {
    let dir = tempfile::tempdir().unwrap();
    let model = dir.path().join("small.toml");
    let text = rrs3::model::DEFAULT_MODEL_TOML
        .replace("base_radius = 0.544", "base_radius = 0.62")
        .replace("platform_radius = 0.544", "platform_radius = 0.40");
    std::fs::write(&model, text).unwrap();
    let traj = dir.path().join("t.toml");
    std::fs::write(
        &traj,
        "[[waypoint]]\nt = 0.0\nz = 0.9\npsi_x = 0.0\npsi_y = 0.0\n\
         [[waypoint]]\nt = 1.5\nz = 1.0\npsi_x = 0.15\npsi_y = -0.1\n\
         [[waypoint]]\nt = 3.0\nz = 0.9\npsi_x = 0.0\npsi_y = 0.0\n",
    )
    .unwrap();
    let out = dir.path().join("paper");
    let m = model.to_str().unwrap();
    // A passing MuJoCo summary, of the default model.
    let summary = dir.path().join("mujoco_check.json");
    std::fs::write(
        &summary,
        format!(
            "{{\"passed\": true, \"model\": {{\"file\": \"embedded default\", \"fingerprint\": \"{}\"}}, \"table\": [{{\"check\": \"(a)\", \"quantity\": \"gap\", \"value\": 1e-16, \"unit\": \"m\", \"limit\": \"≤ 1e-9 m\", \"passed\": true}}]}}",
            rrs3::report::mujoco::model_fingerprint(&rrs3::Model::default())
        ),
    )
    .unwrap();
    // The embedded trajectory leaves this model's workspace: one line says so and what to do.
    let err = fails(&["--model", m, "paper", "--out", out.to_str().unwrap()]);
    assert!(err.contains("--trajectory"), "{err}");
    let run = rrs3()
        .args([
            "--model",
            m,
            "paper",
            "--trajectory",
            traj.to_str().unwrap(),
        ])
        .args(["--out", out.to_str().unwrap(), "--mujoco"])
        .arg(&summary)
        .output()
        .unwrap();
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let html = std::fs::read_to_string(out.join("report.html")).unwrap();
    assert!(html.contains("base_radius = 0.62") && html.contains("platform_radius = 0.4"));
    // The MuJoCo summary of the default model is not shown as this model's verification.
    let stdout = String::from_utf8(run.stdout).unwrap();
    assert!(
        stdout.contains("MuJoCo cross-check: not in the report")
            && stdout.contains("another model"),
        "{stdout}"
    );
    assert!(
        html.contains("is of another model (embedded default")
            && !html.contains("<caption>MuJoCo cross-check</caption>")
    );
}

#[test]
fn a_mujoco_file_given_must_exist_and_be_json() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("p");
    let o = out.to_str().unwrap();
    let bad = dir.path().join("bad.json");
    std::fs::write(&bad, "{not json").unwrap();
    let big = dir.path().join("big.json");
    sparse_3gb(&big);
    let missing = dir.path().join("missing.json");
    for (file, why) in [
        (missing.to_str().unwrap(), "no such file"),
        (bad.to_str().unwrap(), "key must be a string"),
        (big.to_str().unwrap(), "larger than the limit"),
        ("/dev/zero", "not a regular file"),
        ("/dev/urandom", "not a regular file"),
    ] {
        let started = std::time::Instant::now();
        let err = fails(&["paper", "--rate", "50", "--mujoco", file, "--out", o]);
        assert!(
            err.contains(file) && err.contains("MuJoCo summary") && err.contains(why),
            "{err}"
        );
        // Refused before the analysis.
        assert!(
            started.elapsed() < std::time::Duration::from_secs(5),
            "{file}"
        );
        assert!(!out.exists());
    }
    assert_eq!(names_in(dir.path()), ["bad.json", "big.json"]);
    // The help says so.
    let help = rrs3().args(["paper", "--help"]).output().unwrap();
    let help = String::from_utf8(help.stdout).unwrap();
    assert!(help.contains("must exist and be JSON"), "{help}");
}

#[test]
fn rerunning_paper_into_its_folder_leaves_nothing_beside_it() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("P");
    for _ in 0..2 {
        let run = rrs3()
            .args(["paper", "--rate", "50", "--out", out.to_str().unwrap()])
            .env("RRS3_MUJOCO_CHECK", dir.path().join("none.json"))
            .output()
            .unwrap();
        assert!(
            run.status.success(),
            "{}",
            String::from_utf8_lossy(&run.stderr)
        );
        assert_eq!(names_in(dir.path()), ["P"]);
        assert!(out.join("workspace").is_dir());
    }
}
