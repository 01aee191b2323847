//! `rrs3 identify` end to end: the files, the `--json` keys, an identified model usable by
//! other commands, and one-line errors with exit status 2 for bad data.

mod common;

use std::path::Path;

use nalgebra::Vector3;

use common::cli::{fails, rrs3, sparse_3gb, WORKED_EXAMPLE_MOTION};
use rrs3::actuator::Actuator;
use rrs3::identification::synthetic::{measure, Multisine};
use rrs3::kinematics::inverse::WorkingMode;
use rrs3::Model;

fn write_data(dir: &std::path::Path) -> (std::path::PathBuf, std::path::PathBuf, usize) {
    let nominal = Model::default()
        .with_actuator(Some(Actuator {
            gear_ratio: 50.0,
            rotor_inertia: 2e-4,
            viscous: 1.0,
            coulomb: 3.0,
            ..Actuator::default()
        }))
        .unwrap();
    let truth = nominal.with_scaled_inertia(1.1).unwrap();
    let motion = Multisine::random(Vector3::new(0.9, 0.0, 0.0), [0.04, 0.1, 0.1], 0.4, 5, 3);
    let m = measure(&truth, &motion, WorkingMode::OOO, 10.0, 400.0, 20, 1.0, 5).unwrap();
    let data = dir.join("meas.csv");
    std::fs::write(&data, m.to_csv()).unwrap();
    let model = dir.join("nominal.toml");
    std::fs::write(&model, nominal.to_toml()).unwrap();
    (data, model, m.len())
}

#[test]
fn identify_writes_its_files_and_json_and_the_model_is_usable() {
    let dir = tempfile::tempdir().unwrap();
    let (data, model, n) = write_data(dir.path());
    let out = dir.path().join("out");
    let o = rrs3()
        .args([
            "identify",
            "--model",
            model.to_str().unwrap(),
            "--data",
            data.to_str().unwrap(),
        ])
        .args(["--out", out.to_str().unwrap(), "--json"])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let keys: Vec<&String> = v.as_object().unwrap().keys().collect();
    assert_eq!(keys.len(), 4, "{keys:?}");
    assert_eq!(v["samples"].as_u64().unwrap() as usize, n);
    assert!(v["condition_number"].as_f64().unwrap() > 1.0);
    assert_eq!(v["rms_residual_nm"].as_array().unwrap().len(), 3);
    let base = v["base_parameters"].as_array().unwrap();
    assert!(base.len() >= 10);
    for (k, b) in base.iter().enumerate() {
        let o = b.as_object().unwrap();
        assert_eq!(o.len(), 4);
        assert_eq!(o["name"].as_str().unwrap(), format!("b{k:02}"));
        for key in ["value", "std", "nominal"] {
            assert!(o[key].as_f64().unwrap().is_finite());
        }
    }
    for f in [
        "identified.toml",
        "parameters.csv",
        "torques.svg",
        "torques.png",
        "residuals.svg",
        "residuals.png",
        "identify.html",
    ] {
        assert!(out.join(f).is_file(), "{f}");
    }
    let csv = std::fs::read_to_string(out.join("parameters.csv")).unwrap();
    assert!(csv.starts_with("name,expression,value,std,nominal\n"));
    assert_eq!(csv.lines().count(), base.len() + 1);
    // The identified model is a complete model file for every command.
    let id = out.join("identified.toml");
    let m = Model::from_file(&id).unwrap();
    assert!(m.actuator().is_some());
    let o = rrs3()
        .args(["--model", id.to_str().unwrap(), "ik"])
        .args(&WORKED_EXAMPLE_MOTION[..6])
        .output()
        .unwrap();
    assert!(o.status.success());
    let o = rrs3()
        .args([
            "dynamics",
            "--model",
            id.to_str().unwrap(),
            "--z",
            "0.9",
            "--psi-x",
            "5",
            "--psi-y",
            "3",
        ])
        .args(["--rates", "0.1,0.2,0.3", "--accels", "0.1,0.2,0.3"])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

#[test]
fn bad_data_gets_one_line_naming_the_row_or_the_reason() {
    let dir = tempfile::tempdir().unwrap();
    let (data, model, _) = write_data(dir.path());
    let text = std::fs::read_to_string(&data).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    let out = dir.path().join("out");
    let run = |name: &str, body: String| {
        let p = dir.path().join(name);
        std::fs::write(&p, body).unwrap();
        fails(&[
            "identify",
            "--model",
            model.to_str().unwrap(),
            "--data",
            p.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ])
    };
    // Non-increasing t at file line 11.
    let mut l = lines.clone();
    let swapped = l[10].to_string();
    l[10] = l[9];
    let e = run("t.csv", l.join("\n"));
    assert!(
        e.contains("row 11") && e.contains("does not increase"),
        "{e}"
    );
    let _ = swapped;
    // NaN at line 21.
    let mut l: Vec<String> = lines.iter().map(|s| s.to_string()).collect();
    l[20] = l[20].replacen(',', ",NaN,", 1).replacen(",NaN,", ",NaN", 1);
    let mut parts: Vec<String> = lines[20].split(',').map(String::from).collect();
    parts[2] = "NaN".into();
    l[20] = parts.join(",");
    let e = run("nan.csv", l.join("\n"));
    assert!(e.contains("row 21") && e.contains("theta2 = NaN"), "{e}");
    // Too few samples.
    let e = run("few.csv", lines[..20].join("\n"));
    assert!(e.contains("too few samples"), "{e}");
    // A motion that excites nothing: the machine at rest.
    let mut body = String::from(lines[0]);
    for k in 0..400 {
        let parts: Vec<&str> = lines[1].split(',').collect();
        body.push_str(&format!("\n{},{}", k as f64 * 0.01, parts[1..].join(",")));
    }
    let e = run("rest.csv", body);
    assert!(e.contains("does not excite"), "{e}");
    // Angles that no assembly mode fits (line 31).
    let mut parts: Vec<String> = lines[30].split(',').map(String::from).collect();
    parts[1] = "3.0".into();
    parts[2] = "-3.0".into();
    let mut l: Vec<String> = lines.iter().map(|s| s.to_string()).collect();
    l[30] = parts.join(",");
    let e = run("fk.csv", l.join("\n"));
    assert!(e.contains("row 31"), "{e}");
    assert!(!out.exists(), "nothing is written on bad data");
}

/// Runs `rrs3 identify` on the model file `model` and the measurements `file` into `out`,
/// expects exit status 2, and returns stderr, checked to be one line without a panic.
fn identify_fails(model: &Path, file: &Path, out: &Path) -> String {
    let o = rrs3()
        .args(["identify", "--model", model.to_str().unwrap(), "--data"])
        .arg(file)
        .arg("--out")
        .arg(out)
        .output()
        .unwrap();
    let e = String::from_utf8_lossy(&o.stderr).into_owned();
    assert_eq!(o.status.code(), Some(2), "{file:?}: {e}");
    assert!(!e.contains("panicked"), "{e}");
    assert_eq!(e.trim_end().lines().count(), 1, "{e}");
    e
}

/// Every kind of bad data exits with status 2 (not only fails), and a motion that moves but
/// excites only some base parameters (pure heave) is refused with the reason.
#[test]
fn bad_data_exits_with_status_2_and_a_heave_only_motion_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let (data, model, _) = write_data(dir.path());
    let nominal = Model::from_file(&model).unwrap();
    let heave = Multisine::random(Vector3::new(0.9, 0.0, 0.0), [0.04, 0.0, 0.0], 0.4, 5, 3);
    let m = measure(&nominal, &heave, WorkingMode::OOO, 10.0, 400.0, 20, 0.0, 5).unwrap();
    let heave_csv = dir.path().join("heave.csv");
    std::fs::write(&heave_csv, m.to_csv()).unwrap();
    let text = std::fs::read_to_string(&data).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    let few = dir.path().join("few.csv");
    std::fs::write(&few, lines[..20].join("\n")).unwrap();
    let mut l: Vec<String> = lines.iter().map(|s| s.to_string()).collect();
    l.swap(9, 10);
    let swapped = dir.path().join("swapped.csv");
    std::fs::write(&swapped, l.join("\n")).unwrap();
    let out = dir.path().join("out");
    for (file, expect) in [
        (&heave_csv, "does not excite"),
        (&few, "too few samples"),
        (&swapped, "row 11"),
    ] {
        let e = identify_fails(&model, file, &out);
        assert!(e.contains(expect), "{e}");
    }
    assert!(!out.exists(), "nothing is written on bad data");
}

/// `--min-speed`: the rows of drives slower than it are left out (0 keeps every row; the
/// default leaves out the slowest); a negative value or one above every joint speed is refused
/// with exit status 2 and the reason.
#[test]
fn the_speed_threshold_selects_the_rows() {
    let dir = tempfile::tempdir().unwrap();
    let (data, model, _) = write_data(dir.path());
    let out = dir.path().join("out");
    let run = |extra: &[&str]| {
        rrs3()
            .args(["identify", "--model", model.to_str().unwrap(), "--data"])
            .arg(&data)
            .arg("--out")
            .arg(&out)
            .args(extra)
            .output()
            .unwrap()
    };
    // "(U used, R rows at joint speeds of at least V rad/s; ..."
    let counts = |extra: &[&str]| -> (usize, usize, f64) {
        let o = run(extra);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let text = String::from_utf8(o.stdout).unwrap();
        let line = text.lines().next().unwrap();
        let inner = &line[line.find('(').unwrap() + 1..];
        let words: Vec<&str> = inner.split_whitespace().collect();
        assert_eq!(
            (words[1], words[3], words[11]),
            ("used,", "rows", "rad/s;"),
            "{line}"
        );
        (
            words[0].parse().unwrap(),
            words[2].parse().unwrap(),
            words[10].parse().unwrap(),
        )
    };
    let (used, rows, v) = counts(&["--min-speed", "0"]);
    assert_eq!((rows, v), (3 * used, 0.0));
    let (used_d, rows_d, v_d) = counts(&[]);
    assert!(
        v_d > 0.0 && rows_d < 3 * used_d && used_d <= used,
        "{rows_d} {used_d} {v_d}"
    );
    let (_, rows_h, v_h) = counts(&["--min-speed", &format!("{}", 4.0 * v_d)]);
    assert!(v_h == 4.0 * v_d && rows_h < rows_d, "{rows_h} {rows_d}");
    for (arg, expect) in [
        ("--min-speed=-0.1", "--min-speed -0.1 rad/s must be"),
        ("--min-speed=1e3", "too few rows"),
    ] {
        let o = run(&[arg]);
        let e = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{e}");
        assert!(
            e.contains(expect) && e.trim_end().lines().count() == 1,
            "{e}"
        );
    }
}

/// The header of the measurement file holds each column once and no other column, the torques
/// lie within ±1e7 N·m, and only a regular file of at most 2 GiB is read: a duplicate, an
/// unknown column, a torque beyond the bound, a device, a FIFO and a file too large each get
/// one line naming the file and the reason, with exit status 2, before anything is computed.
#[test]
fn bad_headers_torques_and_files_are_refused_before_reading_on() {
    let dir = tempfile::tempdir().unwrap();
    let (data, model, _) = write_data(dir.path());
    let text = std::fs::read_to_string(&data).unwrap();
    let (header, rows) = text.split_once('\n').unwrap();
    assert_eq!(header, "t,theta1,theta2,theta3,tau1,tau2,tau3");
    let out = dir.path().join("out");
    let run = |file: &std::path::Path| identify_fails(&model, file, &out);
    let write = |name: &str, body: String| {
        let p = dir.path().join(name);
        std::fs::write(&p, body).unwrap();
        p
    };
    // theta1 twice: the first copy used to be read, the run failing later on.
    let twice: String = rows
        .lines()
        .map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            format!("{},{},{}\n", f[0], f[1], f[1..].join(","))
        })
        .collect();
    let p = write(
        "twice.csv",
        format!("t,theta1,theta1,theta2,theta3,tau1,tau2,tau3\n{twice}"),
    );
    let e = run(&p);
    assert!(
        e.contains("twice.csv: column 'theta1' appears more than once in the header"),
        "{e}"
    );
    // An unknown column, even with the seven needed ones.
    let extra: String = rows.lines().map(|l| format!("{l},1\n")).collect();
    let p = write("extra.csv", format!("{header},current\n{extra}"));
    let e = run(&p);
    assert!(
        e.contains("extra.csv: unknown column 'current' in the header"),
        "{e}"
    );
    // A torque beyond 1e7 N m at file line 6.
    let mut l: Vec<String> = text.lines().map(String::from).collect();
    let mut f: Vec<String> = l[5].split(',').map(String::from).collect();
    f[5] = "2.5e9".into();
    l[5] = f.join(",");
    let p = write("huge.csv", l.join("\n"));
    let e = run(&p);
    assert!(
        e.contains("huge.csv row 6: tau2 = 2500000000 N m is outside [-1e7, 1e7] N m"),
        "{e}"
    );
    // Files that are not read: a device, a FIFO (that would block), a sparse 3 GB file.
    #[cfg(unix)]
    {
        let e = run(std::path::Path::new("/dev/zero"));
        assert!(e.contains("/dev/zero: cannot read: it is a device"), "{e}");
        let fifo = dir.path().join("fifo");
        let made = std::process::Command::new("mkfifo")
            .arg(&fifo)
            .status()
            .unwrap();
        assert!(made.success());
        let e = run(&fifo);
        assert!(e.contains("it is a FIFO, not a regular file"), "{e}");
    }
    let big = dir.path().join("big.csv");
    sparse_3gb(&big);
    let e = run(&big);
    assert!(
        e.contains("3221225472 bytes is larger than the limit of 2147483648 bytes"),
        "{e}"
    );
    assert!(!out.exists(), "nothing is written on bad data");
}
