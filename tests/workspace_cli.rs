//! `rrs3 workspace` end to end: output files, CSV columns, JSON keys, bad input (exit 2, one
//! line); and --tilt/--azimuth wherever --psi-x/--psi-y are accepted.

mod common;
use common::cli::{fails, names_in, rrs3};
use rrs3::model::DEFAULT_MODEL_TOML;
use serde_json::Value;

const MAP_COLUMNS: &str = "psi_x,psi_y,tilt,azimuth,reachable,usable,serial,parallel,conditioning,speed_ratio_max,speed_ratio_min,margin_theta,margin_elbow,margin_cone,tau_static_1,tau_static_2,tau_static_3";

fn write_model(dir: &std::path::Path, text: &str) -> String {
    let p = dir.join("m.toml");
    std::fs::write(&p, text).unwrap();
    p.display().to_string()
}

#[test]
fn one_height_writes_every_file_and_the_json_summary() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("ws");
    let model = write_model(
        dir.path(),
        &format!("{DEFAULT_MODEL_TOML}\n[limits]\ntheta = [-1.2, 0.2]\nsphere_cone = 0.5\n"),
    );
    let o = rrs3()
        .args([
            "--model",
            &model,
            "workspace",
            "--z",
            "0.9",
            "--resolution",
            "41",
            "--json",
            "--out",
        ])
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: Value = serde_json::from_slice(&o.stdout).unwrap();
    for key in [
        "z",
        "mode",
        "area_rad2",
        "tilt_capacity_rad",
        "tilt_capacity_azimuth_rad",
        "loci",
    ] {
        assert!(v.get(key).is_some(), "{key} missing: {v}");
    }
    assert_eq!(v["mode"], "ooo");
    assert!(!v["loci"]["parallel"].as_array().unwrap().is_empty());
    assert!(v["loci"]["serial"].is_array());
    let p0 = &v["loci"]["parallel"][0][0];
    assert_eq!(p0.as_array().unwrap().len(), 2);
    let file: Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(file, v);
    let csv = std::fs::read_to_string(out.join("map.csv")).unwrap();
    let mut lines = csv.lines();
    assert_eq!(lines.next().unwrap(), MAP_COLUMNS);
    let rows: Vec<&str> = lines.collect();
    assert_eq!(rows.len(), 41 * 41);
    // Row-major with psi_y fastest; no NaN; the absent elbow limit is an empty cell.
    assert!(!csv.contains("NaN") && !csv.contains("nan"));
    let first: Vec<&str> = rows[0].split(',').collect();
    let second: Vec<&str> = rows[1].split(',').collect();
    assert_eq!(first[0], second[0]);
    assert!(second[1].parse::<f64>().unwrap() > first[1].parse::<f64>().unwrap());
    for r in &rows {
        let c: Vec<&str> = r.split(',').collect();
        assert_eq!(c.len(), 17);
        assert_eq!(c[12], "", "{r}");
        if c[4] == "0" {
            assert!(c[6..].iter().all(|s| s.is_empty()), "{r}");
        } else {
            assert!(!c[11].is_empty() && !c[13].is_empty(), "{r}");
        }
    }
    let loci = std::fs::read_to_string(out.join("loci.csv")).unwrap();
    assert!(loci.starts_with("kind,curve,psi_x,psi_y\nparallel,0,"));
    for stem in [
        "map_usable",
        "map_serial",
        "map_parallel",
        "map_margin_theta",
        "tilt_capacity_polar",
    ] {
        for ext in ["svg", "png"] {
            let p = out.join(format!("{stem}.{ext}"));
            assert!(
                std::fs::metadata(&p).unwrap().len() > 1000,
                "{}",
                p.display()
            );
        }
    }
    assert!(!out.join("map_margin_elbow.svg").exists());
}

#[test]
fn whole_workspace_json_has_the_contract_keys() {
    let o = rrs3().args(["workspace", "--json"]).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: Value = serde_json::from_slice(&o.stdout).unwrap();
    for key in [
        "mode",
        "heave_range_m",
        "volume_m_rad2",
        "tilt_capacity_by_z",
        "best_z_m",
        "best_tilt_capacity_rad",
    ] {
        assert!(v.get(key).is_some(), "{key} missing");
    }
    let by_z = v["tilt_capacity_by_z"].as_array().unwrap();
    assert_eq!(by_z.len(), 41);
    let h = v["heave_range_m"].as_array().unwrap();
    assert!(h[0].as_f64().unwrap() < 0.9 && 0.9 < h[1].as_f64().unwrap());
    let best = v["best_tilt_capacity_rad"].as_f64().unwrap();
    assert!(by_z.iter().all(|p| p[1].as_f64().unwrap() <= best));
}

#[test]
fn bad_input_is_one_line_and_exit_2() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("o").display().to_string();
    for args in [
        vec!["workspace", "--z", "0.9", "--tilt-max", "90", "--out", &out],
        vec!["workspace", "--z", "0.9", "--tilt-max", "-5", "--out", &out],
        vec![
            "workspace",
            "--z",
            "0.9",
            "--resolution",
            "2",
            "--out",
            &out,
        ],
        vec![
            "workspace",
            "--z",
            "0.9",
            "--resolution",
            "4002",
            "--out",
            &out,
        ],
        vec![
            "workspace",
            "--z",
            "0.9",
            "--min-serial",
            "2",
            "--out",
            &out,
        ],
        vec![
            "workspace",
            "--z",
            "0.9",
            "--tilt-max",
            "120",
            "--out",
            &out,
        ],
        vec![
            "workspace",
            "--z",
            "0.9",
            "--tilt-max",
            "nan",
            "--out",
            &out,
        ],
        vec!["workspace", "--tilt-max", "90", "--json"],
        vec![
            "workspace",
            "--z",
            "0.9",
            "--resolution",
            "-3",
            "--out",
            &out,
        ],
        vec!["workspace", "--resolution", "0", "--json"],
        vec!["workspace", "--z", "nan", "--out", &out],
    ] {
        let e = fails(&args);
        assert!(e.starts_with("rrs3: "), "{e}");
        let code = rrs3().args(&args).output().unwrap().status.code();
        assert_eq!(code, Some(2));
    }
    for (text, what) in [
        (
            DEFAULT_MODEL_TOML.replace("home = [0.9, 0.0, 0.0]", "home = [1.6, 0.0, 0.0]"),
            "home",
        ),
        (
            format!("{DEFAULT_MODEL_TOML}\n[limits]\ntheta = [0.6, -1.4]\n"),
            "limits.theta",
        ),
        (
            format!("{DEFAULT_MODEL_TOML}\n[limits]\nsphere_axis = [0.0, 0.0, 0.0]\n"),
            "sphere_axis",
        ),
        (
            format!("{DEFAULT_MODEL_TOML}\n[limits]\ntheta = [0.1, 0.6]\n"),
            "home",
        ),
        (
            format!("{DEFAULT_MODEL_TOML}\n[limits]\nelbow = [-0.3, -2.9]\n"),
            "limits.elbow",
        ),
        (
            format!("{DEFAULT_MODEL_TOML}\n[limits]\ntheta = [nan, 0.6]\n"),
            "limits.theta",
        ),
        (
            format!("{DEFAULT_MODEL_TOML}\n[limits]\nsphere_cone = -0.1\n"),
            "limits.sphere_cone",
        ),
        (
            format!("{DEFAULT_MODEL_TOML}\n[limits]\nsphere_cone = 0.6\nsphere_axis = [nan, 0.0, 1.0]\n"),
            "sphere_axis",
        ),
        (
            format!("{DEFAULT_MODEL_TOML}\n[limits]\nsphere_axis = [inf, 0.0, 1.0]\n"),
            "sphere_axis",
        ),
        (
            format!("{DEFAULT_MODEL_TOML}\n[limits]\nsphere_axis = [1e-320, 0.0, 0.0]\n"),
            "sphere_axis",
        ),
    ] {
        let model = write_model(dir.path(), &text);
        let e = fails(&["--model", &model, "workspace", "--z", "0.9", "--out", &out]);
        assert!(e.contains(what), "{e}");
        let code = rrs3()
            .args(["--model", &model, "workspace", "--json"])
            .output()
            .unwrap()
            .status
            .code();
        assert_eq!(code, Some(2));
    }
    assert!(!std::path::Path::new(&out).join("map.csv").exists());
}

#[test]
fn tilt_and_azimuth_select_the_same_pose_as_psi() {
    let (t, a) = (20.0f64, 35.0f64);
    let (px, py) = rrs3::orientation::psi_of_tilt(t.to_radians(), a.to_radians());
    let (px, py) = (px.to_degrees().to_string(), py.to_degrees().to_string());
    let run = |args: &[&str]| -> Value {
        let o = rrs3().args(args).output().unwrap();
        assert!(
            o.status.success(),
            "{args:?}: {}",
            String::from_utf8_lossy(&o.stderr)
        );
        serde_json::from_slice(&o.stdout).unwrap()
    };
    let by_psi = run(&["ik", "--z", "0.9", "--psi-x", &px, "--psi-y", &py, "--json"]);
    let by_tilt = run(&[
        "ik",
        "--z",
        "0.9",
        "--tilt",
        "20",
        "--azimuth",
        "35",
        "--json",
    ]);
    for k in ["psi_x", "psi_y"] {
        let d = by_psi["pose"][k].as_f64().unwrap() - by_tilt["pose"][k].as_f64().unwrap();
        assert!(d.abs() < 1e-12, "{k}");
    }
    let v1 = run(&[
        "velocity", "--z", "0.9", "--psi-x", &px, "--psi-y", &py, "--rates", "0.1,2,3", "--json",
    ]);
    let v2 = run(&[
        "velocity",
        "--z",
        "0.9",
        "--tilt",
        "20",
        "--azimuth",
        "35",
        "--rates",
        "0.1,2,3",
        "--json",
    ]);
    let d1 = run(&[
        "dynamics", "--z", "0.9", "--psi-x", &px, "--psi-y", &py, "--json",
    ]);
    let d2 = run(&[
        "dynamics",
        "--z",
        "0.9",
        "--tilt",
        "20",
        "--azimuth",
        "35",
        "--json",
    ]);
    let diff = |a: &Value, b: &Value| -> f64 {
        let (a, b) = (a.to_string(), b.to_string());
        let na: Vec<f64> = a
            .split(|c: char| !(c.is_ascii_digit() || c == '.' || c == '-' || c == 'e'))
            .filter_map(|s| s.parse().ok())
            .collect();
        let nb: Vec<f64> = b
            .split(|c: char| !(c.is_ascii_digit() || c == '.' || c == '-' || c == 'e'))
            .filter_map(|s| s.parse().ok())
            .collect();
        assert_eq!(na.len(), nb.len());
        na.iter()
            .zip(&nb)
            .map(|(x, y)| (x - y).abs() / (1.0 + x.abs()))
            .fold(0.0, f64::max)
    };
    assert!(diff(&v1, &v2) < 1e-9, "velocity");
    assert!(diff(&d1, &d2) < 1e-9, "dynamics");
    let e = fails(&["ik", "--z", "0.9", "--tilt", "95", "--azimuth", "0"]);
    assert!(e.contains("--tilt"), "{e}");
    fails(&["ik", "--z", "0.9", "--tilt", "10"]);
    fails(&[
        "ik",
        "--z",
        "0.9",
        "--tilt",
        "10",
        "--azimuth",
        "0",
        "--psi-x",
        "3",
    ]);
    let dir = tempfile::tempdir().unwrap();
    let xml = dir.path().join("m.xml");
    let o = rrs3()
        .args(["export-mjcf", "--tilt", "20", "--azimuth", "35", "--out"])
        .arg(&xml)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

#[test]
fn a_failed_run_leaves_the_output_folder_as_it_was() {
    let dir = tempfile::tempdir().unwrap();
    // A folder rrs3 did not write, with a directory where a figure would go: refused whole,
    // before anything is written.
    let ud = dir.path().join("ud");
    std::fs::create_dir(&ud).unwrap();
    std::fs::write(ud.join("map.csv"), "old\n").unwrap();
    std::fs::create_dir(ud.join("map_usable.svg")).unwrap();
    let u = ud.to_str().unwrap();
    for args in [
        &["workspace", "--z", "0.9", "--resolution", "3", "--out", u][..],
        &["workspace", "--resolution", "3", "--out", u][..],
    ] {
        let err = fails(args);
        assert!(err.contains("ud") && err.contains("no rrs3"), "{err}");
        assert_eq!(names_in(&ud), ["map.csv", "map_usable.svg"]);
        assert_eq!(
            std::fs::read_to_string(ud.join("map.csv")).unwrap(),
            "old\n"
        );
        assert_eq!(names_in(dir.path()), ["ud"]);
    }
    // An earlier result is replaced whole, with its manifest, and nothing is left beside it.
    let ws = dir.path().join("ws");
    let w = ws.to_str().unwrap();
    for _ in 0..2 {
        let o = rrs3()
            .args(["workspace", "--z", "0.9", "--resolution", "5", "--out", w])
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let names = names_in(&ws);
        assert!(names.contains(&"map.csv".to_string()), "{names:?}");
        let manifest = std::fs::read_to_string(ws.join("rrs3-manifest.txt")).unwrap();
        for n in names.iter().filter(|n| *n != "rrs3-manifest.txt") {
            assert!(manifest.lines().any(|l| l == n), "{n} not listed");
        }
        assert_eq!(names_in(dir.path()), ["ud", "ws"]);
    }
    // A run refused after the folder was checked (bad option) leaves the result as it was.
    let before = names_in(&ws);
    fails(&["workspace", "--z", "0.9", "--resolution", "2", "--out", w]);
    assert_eq!(names_in(&ws), before);
    assert_eq!(names_in(dir.path()), ["ud", "ws"]);
}

/// At a height where even the level pose is not usable the map has no usable area, and the
/// table says why instead of leaving a bare capacity of 0.
#[test]
fn a_height_without_a_usable_level_pose_says_why() {
    let dir = tempfile::tempdir().unwrap();
    let run = |z: &str| {
        let out = dir.path().join(format!("w{z}"));
        let out = rrs3()
            .args(["workspace", "--z", z, "--resolution", "5", "--out"])
            .arg(out)
            .output()
            .unwrap();
        assert!(out.status.success());
        String::from_utf8(out.stdout).unwrap()
    };
    let text = run("5");
    assert!(
        text.contains("the level pose (0, 0) is not usable at this height: leg 1 cannot reach"),
        "{text}"
    );
    let text = run("0.9");
    assert!(!text.contains("is not usable"), "{text}");
}
