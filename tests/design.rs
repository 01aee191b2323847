//! `rrs3 design`: the design file's checks, chunked sweeps, metrics against the other
//! commands, the Pareto file against brute-force dominance, the optimiser against brute-force
//! scans, and the result usable by `rrs3 paper`.

mod common;

use std::path::{Path, PathBuf};

use common::cli::{fails, names_in, rrs3, sparse_3gb};
use rrs3::design::evaluate::{sweep, Evaluator};
use rrs3::design::optimise::{minimise, Trial};
use rrs3::design::pareto::pareto_front_brute_force;
use rrs3::design::{Design, Metric, EXAMPLE_DESIGN_TOML};

/// The embedded example design file (`EXAMPLE_DESIGN_TOML`: the design problem of the
/// documentation, the one `rrs3 bench` sweeps) with `samples` samples.
fn example(samples: u64) -> String {
    set(EXAMPLE_DESIGN_TOML, "samples", &samples.to_string())
}

/// The key of a line of a design file: `key` of `key = value  # comment`, `[section]` of a
/// section header, "" for a comment or a blank line. (The example has no `#` in a string.)
fn key_of(line: &str) -> &str {
    let code = line.split('#').next().unwrap_or("").trim();
    if code.starts_with('[') {
        code
    } else {
        code.split('=').next().unwrap_or("").trim()
    }
}

/// `text` with its one line of key `key` (a name or `[section]`, see [`key_of`]) replaced by
/// `lines`; panics unless exactly one line has that key.
fn edit(text: &str, key: &str, lines: &[&str]) -> String {
    let mut found = 0;
    let mut out = String::new();
    for line in text.lines() {
        if key_of(line) == key {
            found += 1;
            lines.iter().for_each(|l| out.push_str(&format!("{l}\n")));
        } else {
            out.push_str(&format!("{line}\n"));
        }
    }
    assert_eq!(found, 1, "{found} lines set '{key}' in:\n{text}");
    out
}

/// `text` with `key = value` in place of its line of key `key` (comment dropped).
fn set(text: &str, key: &str, value: &str) -> String {
    edit(text, key, &[&format!("{key} = {value}")])
}

/// `text` without its line of key `key`.
fn remove(text: &str, key: &str) -> String {
    edit(text, key, &[])
}

/// `text` with `line` after the header of `[section]`.
fn after(text: &str, section: &str, line: &str) -> String {
    edit(text, section, &[section, line])
}

fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

fn parse(text: &str) -> Design {
    Design::from_toml_str(text, "d.toml", Path::new(".")).unwrap()
}

#[test]
fn bad_design_files_get_one_line_naming_file_line_and_key() {
    let dir = tempfile::tempdir().unwrap();
    let good = example(4);
    let cases: Vec<(String, &str)> = vec![
        (edit(&good, "[space]", &["colour = 1", "[space]"]), "colour"),
        (
            edit(&good, "base_radius", &["base_radiuss = [0.35, 0.70]"]),
            "space.base_radiuss",
        ),
        (
            set(&good, "base_radius", "[0.70, 0.35]"),
            "space.base_radius",
        ),
        (
            set(&good, "base_radius", "[0.35, 0.35]"),
            "space.base_radius",
        ),
        (
            set(&good, "base_radius", "[0.35, inf]"),
            "space.base_radius",
        ),
        (
            set(&good, "base_radius", "[-0.1, 0.70]"),
            "space.base_radius",
        ),
        (set(&good, "base_radius", "[0.35]"), "space.base_radius"),
        (set(&good, "tilt", "nan"), "task.tilt"),
        (set(&good, "tilt", "2.0"), "task.tilt"),
        (set(&good, "heights", "[1.0, 0.8]"), "task.heights"),
        (
            after(
                &remove(&good, "trajectory"),
                "[objectives]",
                "peak_speed = \"minimise\"",
            ),
            "objectives.peak_speed",
        ),
        (remove(&good, "tilt"), "objectives.tilt_capacity"),
        (set(&good, "links", "\"mass\""), "scaling.links"),
        (set(&good, "platform", "\"volume\""), "scaling.platform"),
        (
            set(&good, "peak_torque", "\"smaller\""),
            "objectives.peak_torque",
        ),
        (
            edit(&good, "moving_mass", &["mass = \"minimise\""]),
            "objectives.mass",
        ),
        (set(&good, "best_by", "\"peak_speed\""), "best_by"),
        (remove(&good, "best_by"), "best_by"),
        (set(&good, "samples", "0"), "sweep.samples"),
        (set(&good, "seed", "-1"), "sweep.seed"),
        (set(&good, "seed", "1.5"), "seed"),
        (set(&good, "base", "\"missing.toml\""), "base"),
        (set(&good, "trajectory", "\"none.toml\""), "task.trajectory"),
        (after(&good, "[task]", "mode = \"oxo\""), "task.mode"),
        (after(&good, "[task]", "rate = 0"), "task.rate"),
        (
            after(&good, "[task]", "min_serial = 1.5"),
            "task.min_serial",
        ),
        (
            edit(
                &good,
                "[sweep]",
                &["[optimise]", "particles = 1", "[sweep]"],
            ),
            "optimise.particles",
        ),
        (remove(&good, "[task]"), "heights"),
    ];
    let out = dir.path().join("out");
    for (k, (text, key)) in cases.iter().enumerate() {
        let file = write(dir.path(), &format!("bad{k}.toml"), text);
        let err = fails(&[
            "design",
            "--file",
            file.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ]);
        assert!(
            err.contains(&format!("bad{k}.toml")) && err.contains(key),
            "case {k}: {err}"
        );
        if !err.contains("is missing") {
            assert!(err.contains("line "), "case {k} has no line: {err}");
        }
        let status = rrs3()
            .args([
                "design",
                "--file",
                file.to_str().unwrap(),
                "--out",
                out.to_str().unwrap(),
            ])
            .output()
            .unwrap()
            .status;
        assert_eq!(status.code(), Some(2), "case {k}");
    }
    assert!(!out.exists(), "a failed run wrote output");
    let file = write(dir.path(), "good.toml", &good);
    let err = fails(&[
        "design",
        "--file",
        file.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--optimise",
        "speed",
    ]);
    assert!(err.contains("--optimise speed"), "{err}");
}

#[test]
fn chunks_concatenate_to_the_whole_sweep_bit_for_bit() {
    let text = remove(&example(10), "trajectory");
    let design = parse(&text);
    let whole = sweep(&design, 0..10).unwrap();
    let mut chunks = sweep(&design, 0..3).unwrap();
    chunks.extend(sweep(&design, 3..4).unwrap());
    chunks.extend(sweep(&design, 4..10).unwrap());
    assert_eq!(whole, chunks);
    assert!(whole
        .iter()
        .all(|e| e.metrics.iter().flatten().all(|v| v.is_finite())));
    // Sample k depends on (seed, k) only, not on the sample count.
    let more = parse(&set(&text, "samples", "99"));
    assert_eq!(sweep(&more, 7..8).unwrap()[0], whole[7]);
    let other = parse(&set(&text, "seed", "2"));
    assert_ne!(sweep(&other, 7..8).unwrap()[0].params, whole[7].params);
}

fn actuator_maxima(csv: &str) -> [f64; 4] {
    let mut m = [0.0f64; 4];
    for line in csv.lines().skip(1) {
        let v: Vec<f64> = line
            .split(',')
            .skip(1)
            .map(|x| x.parse().unwrap())
            .collect();
        for k in 0..4 {
            m[k] = m[k].max(v[k]);
        }
    }
    m
}

/// Three sampled designs: their metrics equal what `rrs3 trajectory` and `rrs3 workspace`
/// report for their model files (peak and RMS torque, peak speed and power, tilt capacity:
/// bit for bit), the static torques equal
/// `rrs3 dynamics` on the grid's poses, and the moving mass the model files' masses.
#[test]
fn metrics_of_sampled_designs_equal_the_other_commands() {
    let dir = tempfile::tempdir().unwrap();
    let design = parse(&example(12));
    let ev = Evaluator::new(&design);
    let rows = sweep(&design, 0..12).unwrap();
    let feasible: Vec<_> = rows.iter().filter(|e| e.feasible).take(3).collect();
    assert_eq!(feasible.len(), 3, "need three feasible samples");
    for e in feasible {
        let model = ev.model_of(&e.params).unwrap();
        let mfile = write(dir.path(), "m.toml", &model.to_toml());
        let out = dir.path().join("traj");
        rrs3()
            .args([
                "--model",
                mfile.to_str().unwrap(),
                "trajectory",
                "--rate",
                "100",
                "--out",
                out.to_str().unwrap(),
            ])
            .assert()
            .success();
        let csv = std::fs::read_to_string(out.join("actuators.csv")).unwrap();
        let [peak, rms, speed, power] = actuator_maxima(&csv);
        assert_eq!(e.metric(Metric::PeakTorque), Some(peak));
        assert_eq!(e.metric(Metric::RmsTorque), Some(rms));
        assert_eq!(e.metric(Metric::PeakSpeed), Some(speed));
        assert_eq!(e.metric(Metric::PeakPower), Some(power));
        // Tilt capacity: the worst of `rrs3 workspace --z` at the three task heights.
        let mut worst = f64::INFINITY;
        for z in ["0.8", "0.9", "1"] {
            let o = rrs3()
                .args([
                    "--model",
                    mfile.to_str().unwrap(),
                    "workspace",
                    "--z",
                    z,
                    "--resolution",
                    "3",
                    "--json",
                    "--out",
                ])
                .arg(dir.path().join("ws"))
                .output()
                .unwrap();
            assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
            let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
            worst = worst.min(v["tilt_capacity_rad"].as_f64().unwrap());
        }
        assert_eq!(e.metric(Metric::TiltCapacity), Some(worst));
        let again = rrs3::Model::from_file(&mfile).unwrap();
        let mass = 3.0 * (again.lower_link().mass + again.upper_link().mass)
            + again.platform().mass
            + again.payload().map_or(0.0, |p| p.mass);
        assert!((e.metric(Metric::MovingMass).unwrap() - mass).abs() <= 1e-12 * mass);
    }

    // Static torques on the grid against `rrs3 dynamics` on a states file of the same poses.
    let text = remove(&example(6), "trajectory");
    let design = parse(&text);
    let ev = Evaluator::new(&design);
    let rows = sweep(&design, 0..6).unwrap();
    let e = rows
        .iter()
        .find(|e| e.feasible)
        .expect("a feasible static design");
    let model = ev.model_of(&e.params).unwrap();
    let mfile = write(dir.path(), "s.toml", &model.to_toml());
    let mut states =
        String::from("z,psi_x,psi_y,z_dot,psi_x_dot,psi_y_dot,z_ddot,psi_x_ddot,psi_y_ddot\n");
    let tilt = 0.35;
    for z in [0.8, 0.9, 1.0] {
        states.push_str(&format!("{z},0,0,0,0,0,0,0,0\n"));
        for k in 1..=4 {
            for j in 0..24 {
                let (t, a) = (
                    tilt * k as f64 / 4.0,
                    std::f64::consts::TAU * j as f64 / 24.0,
                );
                let (px, py) = rrs3::orientation::psi_of_tilt(t, a);
                states.push_str(&format!("{z},{px},{py},0,0,0,0,0,0\n"));
            }
        }
    }
    let sfile = write(dir.path(), "states.csv", &states);
    let tfile = dir.path().join("tau.csv");
    rrs3()
        .args([
            "--model",
            mfile.to_str().unwrap(),
            "dynamics",
            "--states",
            sfile.to_str().unwrap(),
            "--out",
            tfile.to_str().unwrap(),
        ])
        .assert()
        .success();
    let tau = std::fs::read_to_string(&tfile).unwrap();
    let mut peak = 0.0f64;
    let mut sum_sq = [0.0f64; 3];
    let mut n = 0.0;
    for line in tau.lines().skip(1) {
        let v: Vec<f64> = line.split(',').map(|x| x.parse().unwrap()).collect();
        for i in 0..3 {
            peak = peak.max(v[9 + i].abs());
            sum_sq[i] += v[9 + i] * v[9 + i];
        }
        n += 1.0;
    }
    let rms = sum_sq.map(|s| (s / n).sqrt());
    assert_eq!(n, 291.0);
    let close = |a: f64, b: f64| (a - b).abs() <= 1e-12 * b.abs();
    assert!(
        close(e.metric(Metric::PeakTorque).unwrap(), peak),
        "{e:?} vs {peak}"
    );
    assert!(close(
        e.metric(Metric::RmsTorque).unwrap(),
        rms[0].max(rms[1]).max(rms[2])
    ));
}

fn read_csv(path: &Path) -> (Vec<String>, Vec<Vec<String>>) {
    let mut r = csv::Reader::from_path(path).unwrap();
    let header = r.headers().unwrap().iter().map(String::from).collect();
    let rows = r
        .records()
        .map(|x| x.unwrap().iter().map(String::from).collect())
        .collect();
    (header, rows)
}

/// The command end to end: files, JSON keys, pareto.csv against a brute-force dominance check
/// of designs.csv, and `rrs3 paper` on best.toml with best_trajectory.toml.
#[test]
fn design_command_end_to_end() {
    let dir = tempfile::tempdir().unwrap();
    let file = write(dir.path(), "design.toml", &example(24));
    let out = dir.path().join("out");
    let o = rrs3()
        .args([
            "design",
            "--file",
            file.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--json",
        ])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["evaluated"], 24);
    for f in [
        "designs.csv",
        "pareto.csv",
        "best.toml",
        "best_trajectory.toml",
        "design.html",
        "pareto.svg",
        "pareto.png",
        "parameters.svg",
        "parameters.png",
        "sketches.svg",
        "sketches.png",
    ] {
        assert!(out.join(f).exists(), "{f}");
    }
    let (header, rows) = read_csv(&out.join("designs.csv"));
    assert_eq!(
        header,
        [
            "sample",
            "base_radius",
            "platform_radius",
            "lower_link_length",
            "upper_link_length",
            "moving_mass",
            "tilt_capacity",
            "peak_torque",
            "rms_torque",
            "peak_speed",
            "peak_power",
            "feasible",
            "reason"
        ]
    );
    assert_eq!(rows.len(), 24);
    let feasible: Vec<&Vec<String>> = rows.iter().filter(|r| r[11] == "true").collect();
    assert_eq!(v["feasible"], feasible.len());
    assert!(rows.iter().all(|r| (r[11] == "true") == r[12].is_empty()));
    // Objectives: peak_torque (min), moving_mass (min), tilt_capacity (max).
    let points: Vec<Vec<f64>> = feasible
        .iter()
        .map(|r| {
            vec![
                r[7].parse().unwrap(),
                r[5].parse().unwrap(),
                -r[6].parse::<f64>().unwrap(),
            ]
        })
        .collect();
    let want: Vec<String> = pareto_front_brute_force(&points)
        .into_iter()
        .map(|i| feasible[i][0].clone())
        .collect();
    let (_, pareto) = read_csv(&out.join("pareto.csv"));
    let got: Vec<String> = pareto.iter().map(|r| r[0].clone()).collect();
    assert_eq!(got, want);
    assert_eq!(v["pareto"].as_array().unwrap().len(), want.len());
    let entry = &v["pareto"][0];
    assert_eq!(entry["params"].as_object().unwrap().len(), 4);
    assert!(entry["metrics"]["tilt_capacity"].is_number());
    // best: the smallest peak torque among feasible designs.
    let best = feasible
        .iter()
        .min_by(|a, b| {
            a[7].parse::<f64>()
                .unwrap()
                .total_cmp(&b[7].parse().unwrap())
        })
        .unwrap();
    assert_eq!(
        v["best"]["metrics"]["peak_torque"].as_f64().unwrap(),
        best[7].parse::<f64>().unwrap()
    );
    assert_eq!(
        v["best"]["params"]["base_radius"].as_f64().unwrap(),
        best[1].parse::<f64>().unwrap()
    );
    let model = rrs3::Model::from_file(&out.join("best.toml")).unwrap();
    assert_eq!(model.b(), best[1].parse::<f64>().unwrap());
    let html = std::fs::read_to_string(out.join("design.html")).unwrap();
    assert!(!html.contains("src=\"http") && html.contains("<svg"));

    let paper = dir.path().join("paper");
    let o = rrs3()
        .args([
            "--model",
            out.join("best.toml").to_str().unwrap(),
            "paper",
            "--trajectory",
            out.join("best_trajectory.toml").to_str().unwrap(),
            "--out",
            paper.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(paper.join("report.html").exists());
}

/// A cheap design problem for the optimiser tests: static torques at zero tilt over a wide
/// height range, so that the task cuts the space (the constraint can be active).
fn cheap_problem(space: &str) -> Design {
    parse(&format!(
        r#"best_by = "peak_torque"
[space]
{space}
[task]
heights = [0.70, 1.25]
[objectives]
peak_torque = "minimise"
"#
    ))
}

/// The optimiser against a brute-force scan: the same optimum within the scan's resolution.
fn check_against_scan(design: &Design, n: usize) {
    let ev = Evaluator::new(design);
    let bounds: Vec<[f64; 2]> = design.space.iter().map(|(_, r)| *r).collect();
    let dims = bounds.len();
    let total = n.pow(dims as u32);
    let mut best: Option<(f64, Vec<f64>)> = None;
    for k in 0..total {
        let x: Vec<f64> = (0..dims)
            .map(|j| {
                let i = (k / n.pow(j as u32)) % n;
                bounds[j][0] + (bounds[j][1] - bounds[j][0]) * i as f64 / (n - 1) as f64
            })
            .collect();
        let e = ev.evaluate(&x);
        if e.feasible {
            let f = e.metric(Metric::PeakTorque).unwrap();
            if best.as_ref().is_none_or(|(b, _)| f < *b) {
                best = Some((f, x));
            }
        }
    }
    let (f_scan, x_scan) = best.expect("a feasible scan point");
    let sweep_rows = sweep(design, 0..16).unwrap();
    let seeds: Vec<(Vec<f64>, Trial)> = sweep_rows
        .iter()
        .map(|e| {
            (
                e.params.clone(),
                Trial {
                    objective: e.metric(Metric::PeakTorque).unwrap_or(f64::NAN),
                    violation: e.violation,
                },
            )
        })
        .collect();
    let f = |x: &[f64]| {
        let e = ev.evaluate(x);
        Trial {
            objective: e.metric(Metric::PeakTorque).unwrap_or(f64::NAN),
            violation: e.violation,
        }
    };
    let opt = minimise(&bounds, &f, &seeds, &design.optimise).unwrap();
    assert!(opt.trial.feasible());
    // Never worse than the scan (it may be better between the scan's points).
    assert!(
        opt.trial.objective <= f_scan * (1.0 + 1e-9),
        "{} > scan {f_scan}",
        opt.trial.objective
    );
    for j in 0..dims {
        let step = (bounds[j][1] - bounds[j][0]) / (n - 1) as f64;
        assert!(
            (opt.x[j] - x_scan[j]).abs() <= 1.01 * step,
            "parameter {j}: optimum {:?} vs scan {x_scan:?} (step {step})",
            opt.x
        );
    }
}

#[test]
fn optimiser_matches_a_brute_force_scan_in_one_parameter() {
    check_against_scan(&cheap_problem("upper_link_length = [0.40, 1.20]"), 801);
}

#[test]
fn optimiser_matches_a_brute_force_scan_in_two_parameters() {
    check_against_scan(
        &cheap_problem("base_radius = [0.35, 0.75]\nupper_link_length = [0.40, 1.20]"),
        81,
    );
}

/// A base model with joint limits: the limits scale unchanged into every design, feasibility
/// agrees with `rrs3 trajectory` (which checks the limits along the motion) and the tilt
/// capacity with `rrs3 workspace`.
#[test]
fn designs_of_a_model_with_limits_agree_with_the_other_commands() {
    let dir = tempfile::tempdir().unwrap();
    let base = rrs3::model::DEFAULT_MODEL_TOML.to_string() + "\n[limits]\ntheta = [-1.4, 0.6]\nelbow = [-2.9, -0.3]\nsphere_cone = 0.6\nsphere_axis = \"home\"\n";
    write(dir.path(), "limited.toml", &base);
    let text = set(&example(8), "base", "\"limited.toml\"");
    let design = Design::from_toml_str(&text, "d.toml", dir.path()).unwrap();
    let ev = Evaluator::new(&design);
    let rows = sweep(&design, 0..8).unwrap();
    let mut checked = 0;
    for e in &rows {
        let Ok(model) = ev.model_of(&e.params) else {
            continue;
        };
        assert_eq!(model.limits(), design.base.limits());
        let mfile = write(dir.path(), "m.toml", &model.to_toml());
        let out = dir.path().join("traj");
        let o = rrs3()
            .args([
                "--model",
                mfile.to_str().unwrap(),
                "trajectory",
                "--rate",
                "100",
                "--out",
                out.to_str().unwrap(),
            ])
            .output()
            .unwrap();
        // A feasible design's motion passes; one whose first reason is the motion fails there
        // with the same message (other reasons come first and say nothing of the motion).
        match e.reason.as_deref() {
            None => assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr)),
            Some(r) if r.starts_with("trajectory") => {
                assert!(!o.status.success());
                assert!(String::from_utf8_lossy(&o.stderr).contains(r), "{r}");
            }
            Some(_) => {}
        }
        if e.feasible {
            let mut worst = f64::INFINITY;
            for z in ["0.8", "0.9", "1"] {
                let o = rrs3()
                    .args([
                        "--model",
                        mfile.to_str().unwrap(),
                        "workspace",
                        "--z",
                        z,
                        "--resolution",
                        "3",
                        "--json",
                        "--out",
                    ])
                    .arg(dir.path().join("ws"))
                    .output()
                    .unwrap();
                assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
                let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
                worst = worst.min(v["tilt_capacity_rad"].as_f64().unwrap());
            }
            assert_eq!(e.metric(Metric::TiltCapacity), Some(worst));
        }
        checked += 1;
    }
    assert!(checked >= 4, "{checked}");
    assert!(
        rows.iter().any(|e| e.feasible),
        "no feasible design with limits"
    );
}

#[test]
fn a_design_file_too_large_or_not_regular_is_refused_at_once() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let o = out.to_str().unwrap();
    // A sparse file of 3 GB: refused by its size, not read.
    let big = dir.path().join("big.toml");
    sparse_3gb(&big);
    let started = std::time::Instant::now();
    let err = fails(&["design", "--file", big.to_str().unwrap(), "--out", o]);
    assert!(
        err.contains("big.toml") && err.contains("larger than the limit"),
        "{err}"
    );
    assert!(started.elapsed() < std::time::Duration::from_secs(5));
    #[cfg(unix)]
    {
        let err = fails(&["design", "--file", "/dev/zero", "--out", o]);
        assert!(
            err.contains("/dev/zero") && err.contains("not a regular file"),
            "{err}"
        );
    }
    assert!(!out.exists());
}

#[test]
fn the_design_folder_is_written_as_a_whole() {
    let dir = tempfile::tempdir().unwrap();
    let file = write(dir.path(), "design.toml", &example(4));
    let f = file.to_str().unwrap();
    // A folder rrs3 did not write: refused before the sweep, untouched.
    let ud = dir.path().join("ud");
    std::fs::create_dir(&ud).unwrap();
    std::fs::write(ud.join("designs.csv"), "old\n").unwrap();
    let err = fails(&["design", "--file", f, "--out", ud.to_str().unwrap()]);
    assert!(err.contains("no rrs3"), "{err}");
    assert_eq!(names_in(&ud), ["designs.csv"]);
    assert_eq!(
        std::fs::read_to_string(ud.join("designs.csv")).unwrap(),
        "old\n"
    );
    // Written twice into the same folder: the new result replaces the old one whole, with a
    // manifest listing every file, and nothing is left beside it.
    let out = dir.path().join("out");
    for _ in 0..2 {
        let run = rrs3()
            .args(["design", "--file", f, "--out", out.to_str().unwrap()])
            .output()
            .unwrap();
        assert!(
            run.status.success(),
            "{}",
            String::from_utf8_lossy(&run.stderr)
        );
        let stdout = String::from_utf8(run.stdout).unwrap();
        assert!(stdout.contains(&format!("open {}", out.join("design.html").display())));
        let names = names_in(&out);
        for n in [
            "designs.csv",
            "pareto.csv",
            "design.html",
            "rrs3-manifest.txt",
        ] {
            assert!(names.contains(&n.to_string()), "{n} missing: {names:?}");
        }
        let manifest = std::fs::read_to_string(out.join("rrs3-manifest.txt")).unwrap();
        for n in names.iter().filter(|n| *n != "rrs3-manifest.txt") {
            assert!(manifest.lines().any(|l| l == n), "{n} not listed");
        }
        assert_eq!(names_in(dir.path()), ["design.toml", "out", "ud"]);
    }
}
