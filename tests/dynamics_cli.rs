//! `rrs3 dynamics` end to end (SPEC §6): states files through every method and working mode,
//! against the library; single-state mode; and bad input, which must fail with one line on
//! stderr, a non-zero exit status, and no output file written or touched.

mod common;

use common::cli::{fails, rrs3, WORKED_EXAMPLE_MOTION};
use std::path::{Path, PathBuf};

use nalgebra::Vector3;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde_json::Value;

use common::{models, random_state};
use rrs3::analysis::Method;
use rrs3::dynamics::{lagrange, TaskState};
use rrs3::kinematics::inverse::WorkingMode;
use rrs3::{DynamicsError, KinematicsError, Model};

const SEED: u64 = 0xc11_d7a;

/// The input columns of a states file, in the order of SPEC §6.
const COLUMNS: [&str; 9] = [
    "z",
    "psi_x",
    "psi_y",
    "z_dot",
    "psi_x_dot",
    "psi_y_dot",
    "z_ddot",
    "psi_x_ddot",
    "psi_y_ddot",
];

/// The nine numbers of a state in the column order of [`COLUMNS`].
fn values(s: &TaskState) -> [f64; 9] {
    [
        s.x[0],
        s.x[1],
        s.x[2],
        s.x_dot[0],
        s.x_dot[1],
        s.x_dot[2],
        s.x_ddot[0],
        s.x_ddot[1],
        s.x_ddot[2],
    ]
}

/// `n` seeded random states of `mode` (common::random_state) and their CSV text. Rust's
/// `Display` for f64 is the shortest text that parses back to the same number, so the file
/// holds the states exactly.
fn states_file(seed: u64, n: usize, model: &Model, mode: WorkingMode) -> (Vec<TaskState>, String) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let states: Vec<TaskState> = (0..n)
        .map(|_| random_state(&mut rng, model, mode))
        .collect();
    let mut text = COLUMNS.join(",") + "\n";
    for s in &states {
        let row: Vec<String> = values(s).iter().map(f64::to_string).collect();
        text += &(row.join(",") + "\n");
    }
    (states, text)
}

/// Header and rows of an output file.
fn read_output(path: &Path) -> (Vec<String>, Vec<Vec<f64>>) {
    let mut r = csv::Reader::from_path(path).unwrap();
    let header = r.headers().unwrap().iter().map(str::to_string).collect();
    let rows = r
        .records()
        .map(|rec| rec.unwrap().iter().map(|v| v.parse().unwrap()).collect())
        .collect();
    (header, rows)
}

/// The output header SPEC §6 asks for: the input columns, then tau1, tau2, tau3.
fn expected_header() -> Vec<String> {
    COLUMNS
        .iter()
        .chain(&["tau1", "tau2", "tau3"])
        .map(|s| s.to_string())
        .collect()
}

/// Runs `rrs3 dynamics --states IN --out OUT [extra]` and expects success.
fn run_file(input: &Path, out: &Path, extra: &[&str]) -> String {
    let output = rrs3()
        .args(["dynamics", "--states"])
        .arg(input)
        .arg("--out")
        .arg(out)
        .args(extra)
        .output()
        .unwrap();
    let err = String::from_utf8(output.stderr).unwrap();
    assert!(output.status.success(), "{extra:?}: {err}");
    err
}

/// Checks that an output file repeats `states` exactly and that its torques equal the
/// library's for `method` to 1e-12 relative; returns the torques and the worst difference.
fn check_against_library(
    model: &Model,
    method: Method,
    states: &[TaskState],
    out: &Path,
) -> (Vec<Vector3<f64>>, f64) {
    let (header, rows) = read_output(out);
    assert_eq!(header, expected_header());
    assert_eq!(rows.len(), states.len(), "row count");
    let mut worst = 0.0f64;
    let mut taus = Vec::with_capacity(rows.len());
    for (k, (row, s)) in rows.iter().zip(states).enumerate() {
        assert_eq!(row.len(), 12);
        assert_eq!(&row[..9], &values(s), "row {}: input columns", k + 1);
        let tau = Vector3::new(row[9], row[10], row[11]);
        let want = method.inverse_dynamics(model, s).unwrap();
        let e = (tau - want).norm() / want.norm();
        assert!(e <= 1e-12, "{method} row {}: {tau} vs {want}", k + 1);
        worst = worst.max(e);
        taus.push(tau);
    }
    (taus, worst)
}

/// Largest relative difference between two lists of torques.
fn worst_difference(a: &[Vector3<f64>], b: &[Vector3<f64>]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).norm() / y.norm())
        .fold(0.0, f64::max)
}

#[test]
fn every_method_writes_the_library_torques_and_the_methods_agree() {
    let dir = tempfile::tempdir().unwrap();
    let model = Model::default();
    let (states, text) = states_file(SEED, 300, &model, WorkingMode::OOO);
    let input = dir.path().join("states.csv");
    std::fs::write(&input, text).unwrap();
    let mut all = Vec::new();
    for method in Method::ALL {
        let out = dir.path().join(format!("{method}.csv"));
        let err = run_file(&input, &out, &["--method", method.name()]);
        assert!(err.contains("wrote 300 rows"), "{err}");
        let (taus, worst) = check_against_library(&model, method, &states, &out);
        eprintln!("{method}: file vs library worst relative {worst:.2e}");
        all.push(taus);
    }
    let (lag, mb) = (
        worst_difference(&all[1], &all[0]),
        worst_difference(&all[2], &all[0]),
    );
    eprintln!("files: Lagrange vs virtual work {lag:.2e}, multibody vs virtual work {mb:.2e}");
    assert!(lag <= 1e-8 && mb <= 1e-8, "{lag:.2e} {mb:.2e}");
    // The default method is virtual work, bit for bit.
    let out = dir.path().join("default.csv");
    run_file(&input, &out, &[]);
    assert_eq!(
        std::fs::read(&out).unwrap(),
        std::fs::read(dir.path().join("virtual-work.csv")).unwrap()
    );
}

#[test]
fn the_working_mode_option_selects_the_legs_branch() {
    let dir = tempfile::tempdir().unwrap();
    let model = Model::default();
    let ioi: WorkingMode = "ioi".parse().unwrap();
    let (states, text) = states_file(SEED + 1, 200, &model, ioi);
    let input = dir.path().join("states.csv");
    std::fs::write(&input, text).unwrap();
    for method in Method::ALL {
        let out = dir.path().join(format!("{method}.csv"));
        run_file(&input, &out, &["--mode", "ioi", "--method", method.name()]);
        let (taus, _) = check_against_library(&model, method, &states, &out);
        // Not the torques of mode ooo.
        let ooo: Vec<Vector3<f64>> = states
            .iter()
            .map(|s| {
                let s = TaskState {
                    mode: WorkingMode::OOO,
                    ..*s
                };
                method.inverse_dynamics(&model, &s).unwrap()
            })
            .collect();
        assert!(worst_difference(&taus, &ooo) > 1e-2, "{method}");
    }
}

#[test]
fn columns_may_come_in_any_order() {
    let dir = tempfile::tempdir().unwrap();
    let model = Model::default();
    let (states, _) = states_file(SEED + 2, 50, &model, WorkingMode::OOO);
    // Reversed columns, spaces around the cells.
    let mut text = COLUMNS
        .iter()
        .rev()
        .copied()
        .collect::<Vec<_>>()
        .join(" , ")
        + "\n";
    for s in &states {
        let row: Vec<String> = values(s).iter().rev().map(f64::to_string).collect();
        text += &(row.join(" , ") + "\n");
    }
    let input = dir.path().join("reversed.csv");
    std::fs::write(&input, text).unwrap();
    let out = dir.path().join("out.csv");
    run_file(&input, &out, &["--method", "lagrange"]);
    check_against_library(&model, Method::Lagrange, &states, &out);
}

#[test]
fn a_model_file_is_used_for_the_torques() {
    let dir = tempfile::tempdir().unwrap();
    let (_, model) = models().into_iter().find(|(n, _)| *n == "b != p").unwrap();
    let model_path = dir.path().join("model.toml");
    std::fs::write(&model_path, model.to_toml()).unwrap();
    let (states, text) = states_file(SEED + 3, 100, &model, WorkingMode::OOO);
    let input = dir.path().join("states.csv");
    std::fs::write(&input, text).unwrap();
    let out = dir.path().join("out.csv");
    let model_arg = model_path.to_str().unwrap();
    run_file(
        &input,
        &out,
        &["--model", model_arg, "--method", "multibody"],
    );
    let (taus, _) = check_against_library(&model, Method::Multibody, &states, &out);
    // Not the default model's torques.
    let default: Vec<Vector3<f64>> = states
        .iter()
        .map(|s| {
            Method::Multibody
                .inverse_dynamics(&Model::default(), s)
                .unwrap()
        })
        .collect();
    assert!(worst_difference(&taus, &default) > 1e-2);
}

#[test]
fn a_large_file_is_processed() {
    // 30 000 rows: the batch runs in parallel; no timing is asserted, only the result.
    let dir = tempfile::tempdir().unwrap();
    let model = Model::default();
    let (states, text) = states_file(SEED + 4, 30_000, &model, WorkingMode::OOO);
    let input = dir.path().join("large.csv");
    std::fs::write(&input, text).unwrap();
    for method in [Method::VirtualWork, Method::Multibody] {
        let out = dir.path().join(format!("{method}.csv"));
        let start = std::time::Instant::now();
        let err = run_file(&input, &out, &["--method", method.name()]);
        eprintln!(
            "{method}: 30 000 rows in {:.2} s",
            start.elapsed().as_secs_f64()
        );
        assert!(err.contains("wrote 30000 rows"), "{err}");
        let (header, rows) = read_output(&out);
        assert_eq!(header, expected_header());
        assert_eq!(rows.len(), states.len());
        for (k, (row, s)) in rows.iter().zip(&states).enumerate().step_by(997) {
            assert_eq!(&row[..9], &values(s), "row {}", k + 1);
            let want = method.inverse_dynamics(&model, s).unwrap();
            let tau = Vector3::new(row[9], row[10], row[11]);
            assert!((tau - want).norm() <= 1e-12 * want.norm(), "row {}", k + 1);
        }
    }
}

/// A valid row, as CSV text.
fn good_row(model: &Model, seed: u64) -> String {
    let (_, text) = states_file(seed, 1, model, WorkingMode::OOO);
    text.lines().nth(1).unwrap().to_string()
}

/// Runs the command on `text` as IN.csv for every method, once with no output file and once
/// with an existing one, and checks: failure with one line on stderr that contains every
/// string of `needles`, no output file created (nor any temporary beside it), and an existing
/// output file left as it was.
fn rejects(text: &str, needles: &[&str]) {
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("in.csv");
    std::fs::write(&input, text).unwrap();
    let out: PathBuf = dir.path().join("out.csv");
    let (i, o) = (input.to_str().unwrap(), out.to_str().unwrap());
    for method in Method::ALL {
        let args = [
            "dynamics",
            "--states",
            i,
            "--out",
            o,
            "--method",
            method.name(),
        ];
        let err = fails(&args);
        for n in needles {
            assert!(err.contains(n), "{method}: '{n}' not in: {err}");
        }
        assert!(err.contains("in.csv"), "{method}: file not named: {err}");
        let names: Vec<_> = std::fs::read_dir(dir.path())
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect();
        assert_eq!(names, ["in.csv"], "{method}: files left: {names:?}");
        std::fs::write(&out, "earlier results\n").unwrap();
        fails(&args);
        assert_eq!(std::fs::read_to_string(&out).unwrap(), "earlier results\n");
        std::fs::remove_file(&out).unwrap();
    }
}

#[test]
fn a_missing_column_is_named() {
    let header: Vec<&str> = COLUMNS
        .iter()
        .copied()
        .filter(|c| *c != "psi_y_dot")
        .collect();
    let row = vec!["0.1"; header.len()];
    rejects(
        &format!("{}\n{}\n", header.join(","), row.join(",")),
        &["lacks column 'psi_y_dot'"],
    );
}

#[test]
fn an_unknown_column_is_named() {
    let model = Model::default();
    let text = format!(
        "{},torque\n{},1.0\n",
        COLUMNS.join(","),
        good_row(&model, SEED + 5)
    );
    rejects(&text, &["unknown column 'torque'"]);
}

#[test]
fn a_repeated_column_is_named() {
    let model = Model::default();
    let text = format!(
        "{},z\n{},1.0\n",
        COLUMNS.join(","),
        good_row(&model, SEED + 6)
    );
    rejects(&text, &["column 'z' appears more than once"]);
}

#[test]
fn a_bad_cell_names_its_row_and_column() {
    let model = Model::default();
    let rows: Vec<String> = (0..5).map(|k| good_row(&model, SEED + 10 + k)).collect();
    for (bad, what) in [
        ("abc", "'abc'"),
        ("NaN", "'NaN'"),
        ("inf", "'inf'"),
        ("", "''"),
    ] {
        let mut cells: Vec<String> = rows[2].split(',').map(str::to_string).collect();
        cells[4] = bad.to_string();
        let mut body = rows.clone();
        body[2] = cells.join(",");
        let text = format!("{}\n{}\n", COLUMNS.join(","), body.join("\n"));
        rejects(&text, &["row 3", "column psi_x_dot", what]);
    }
}

#[test]
fn a_row_with_the_wrong_number_of_cells_is_named() {
    let model = Model::default();
    let text = format!(
        "{}\n{}\n{},0.5\n",
        COLUMNS.join(","),
        good_row(&model, SEED + 20),
        good_row(&model, SEED + 21)
    );
    rejects(&text, &["row 2"]);
}

#[test]
fn an_unreachable_row_names_the_row_and_the_leg() {
    // A pose where leg 2 alone falls short: ψx > 0 lifts the sphere of leg 2 (on +y).
    let model = Model::default();
    let x = Vector3::new(1.40, 0.2, 0.0);
    let leg = match Method::VirtualWork
        .inverse_dynamics(&model, &TaskState::at_rest(x, WorkingMode::OOO))
    {
        Err(rrs3::analysis::method::MethodError::Dynamics(DynamicsError::Kinematics(
            KinematicsError::OutOfReach { leg, .. },
        ))) => leg,
        other => panic!("the test pose should be out of reach: {other:?}"),
    };
    assert_eq!(leg, 2);
    let mut rows: Vec<String> = (0..6).map(|k| good_row(&model, SEED + 30 + k)).collect();
    rows[3] = format!("{},{},{},0,0,0,0,0,0", x[0], x[1], x[2]);
    let text = format!("{}\n{}\n", COLUMNS.join(","), rows.join("\n"));
    rejects(&text, &["row 4", "leg 2", "unreachable"]);
}

#[test]
fn a_singular_row_is_named() {
    // Level pose at z = l1 + l2 (b = p): every leg stretched.
    let model = Model::default();
    let rows = [
        good_row(&model, SEED + 40),
        format!("{},0,0,0.1,0,0,0,0,0", model.l1() + model.l2()),
    ];
    let text = format!("{}\n{}\n", COLUMNS.join(","), rows.join("\n"));
    rejects(&text, &["row 2", "singular"]);
}

#[test]
fn empty_and_missing_files_are_errors() {
    rejects("", &["empty file"]);
    rejects(&(COLUMNS.join(",") + "\n"), &["no states"]);
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out.csv");
    let err = fails(&[
        "dynamics",
        "--states",
        dir.path().join("absent.csv").to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(err.contains("absent.csv"), "{err}");
    assert!(!out.exists());
}

#[test]
fn an_output_in_a_missing_directory_is_an_error() {
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("in.csv");
    let (_, text) = states_file(SEED + 50, 5, &Model::default(), WorkingMode::OOO);
    std::fs::write(&input, text).unwrap();
    let out = dir.path().join("no").join("such").join("out.csv");
    let err = fails(&[
        "dynamics",
        "--states",
        input.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(err.contains(&format!("{}:", out.display())), "{err}");
    assert!(!err.contains(".out.csv."), "{err}");
    assert!(!out.exists());
}

/// `rrs3 BEFORE dynamics WORKED_EXAMPLE_MOTION AFTER`, which must succeed: its standard output.
fn single_state_stdout(before: &[&str], after: &[&str]) -> String {
    let out = rrs3()
        .args(before)
        .arg("dynamics")
        .args(WORKED_EXAMPLE_MOTION)
        .args(after)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout).unwrap()
}

/// `rrs3 dynamics` for the single state of the task with `extra` options, as JSON.
fn single_state_json(extra: &[&str]) -> Value {
    single_state_json_with(&[], extra)
}

/// The same with global options `before` (e.g. `--model FILE`).
fn single_state_json_with(before: &[&str], extra: &[&str]) -> Value {
    let json = [extra, &["--json"]].concat();
    serde_json::from_str(&single_state_stdout(before, &json)).unwrap()
}

/// The state of [`single_state_json`] in SI units.
fn single_state() -> TaskState {
    TaskState {
        x: Vector3::new(0.9, (-10f64).to_radians(), 15f64.to_radians()),
        x_dot: Vector3::new(0.1, 20f64.to_radians(), (-10f64).to_radians()),
        x_ddot: Vector3::new(0.5, (-50f64).to_radians(), 80f64.to_radians()),
        mode: WorkingMode::OOO,
    }
}

fn triple(v: &Value) -> Vector3<f64> {
    let a = v.as_array().unwrap();
    assert_eq!(a.len(), 3);
    Vector3::new(
        a[0].as_f64().unwrap(),
        a[1].as_f64().unwrap(),
        a[2].as_f64().unwrap(),
    )
}

#[test]
fn a_single_state_gives_every_method_in_si_json() {
    let model = Model::default();
    let v = single_state_json(&[]);
    assert_eq!(v["mode"], "ooo");
    let s = single_state();
    let tau = v["tau"].as_object().unwrap();
    assert_eq!(tau.len(), 3);
    let vw = triple(&tau["virtual-work"]);
    for method in Method::ALL {
        let got = triple(&tau[method.name()]);
        let want = method.inverse_dynamics(&model, &s).unwrap();
        assert!(
            (got - want).norm() <= 1e-12 * want.norm(),
            "{method}: {got} vs {want}"
        );
        assert!(
            (got - vw).norm() <= 1e-8 * vw.norm(),
            "{method}: {got} vs {vw}"
        );
    }
    let forces = v["sphere_forces"].as_array().unwrap();
    let want = lagrange::solve(&model, &s).unwrap().sphere_forces;
    assert_eq!(forces.len(), 3);
    for (f, w) in forces.iter().zip(&want) {
        assert!((triple(f) - w).norm() <= 1e-12 * w.norm());
    }
    // One method on request; equals-sign forms of negative numbers too.
    let one = single_state_json(&["--method", "multibody"]);
    let tau = one["tau"].as_object().unwrap();
    assert_eq!(tau.keys().collect::<Vec<_>>(), ["multibody"]);
    let out = rrs3()
        .args([
            "dynamics",
            "--z=0.9",
            "--psi-x=-10",
            "--psi-y=15",
            "--rates=0.1,20,-10",
            "--accels=0.5,-50,80",
            "--json",
        ])
        .output()
        .unwrap();
    assert!(out.status.success());
    let eq: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(eq["tau"], v["tau"]);
}

#[test]
fn a_single_state_in_another_mode_and_as_a_table() {
    let model = Model::default();
    let v = single_state_json(&["--mode", "ioi"]);
    assert_eq!(v["mode"], "ioi");
    let s = TaskState {
        mode: "ioi".parse().unwrap(),
        ..single_state()
    };
    for method in Method::ALL {
        let got = triple(&v["tau"][method.name()]);
        let want = method.inverse_dynamics(&model, &s).unwrap();
        assert!((got - want).norm() <= 1e-12 * want.norm(), "{method}");
    }
    let text = single_state_stdout(&[], &[]);
    for method in Method::ALL {
        assert!(text.contains(method.name()), "{text}");
    }
    // At rest (no --rates, --accels) the torques are the static ones.
    let out = rrs3()
        .args([
            "dynamics", "--z", "0.9", "--psi-x", "-10", "--psi-y", "15", "--json",
        ])
        .output()
        .unwrap();
    assert!(out.status.success());
    let v: Value = serde_json::from_slice(&out.stdout).unwrap();
    let rest = TaskState::at_rest(single_state().x, WorkingMode::OOO);
    let want = Method::Lagrange.inverse_dynamics(&model, &rest).unwrap();
    let got = triple(&v["tau"]["lagrange"]);
    assert!((got - want).norm() <= 1e-12 * want.norm());
}

#[test]
fn bad_options_fail_with_one_line() {
    let err = fails(&[
        "dynamics", "--z", "0.9", "--psi-x", "-10", "--psi-y", "15", "--method", "newton",
    ]);
    assert!(err.contains("newton"), "{err}");
    let err = fails(&[
        "dynamics", "--states", "a.csv", "--out", "b.csv", "--method", "euler",
    ]);
    assert!(err.contains("euler"), "{err}");
    assert!(!Path::new("b.csv").exists());
    let err = fails(&[
        "dynamics", "--z", "0.9", "--psi-x", "-10", "--psi-y", "15", "--mode", "oxo",
    ]);
    assert!(err.contains("oxo"), "{err}");
    for args in [
        &["dynamics", "--states", "a.csv"][..],
        &["dynamics", "--out", "b.csv"],
        &["dynamics"],
        &["dynamics", "--z", "0.9"],
        &[
            "dynamics", "--z", "0.9", "--psi-x", "0", "--psi-y", "0", "--rates", "1,2",
        ],
        &[
            "dynamics", "--z", "0.9", "--psi-x", "0", "--psi-y", "0", "--accels", "1,x,2",
        ],
        &["dynamics", "--z", "3", "--psi-x", "0", "--psi-y", "0"],
        &["dynamics", "--z", "nan", "--psi-x", "0", "--psi-y", "0"],
    ] {
        fails(args);
    }
}

/// With an `[actuator]` section a states file's output adds the motor side, the columns of
/// `drives.csv` of `rrs3 trajectory`: τ/N from the written torques (exactly) and N θ̇ with θ̇
/// from Lagrange's own coordinate solve (to 1e-9 relative); the one-state JSON adds
/// `motor_torque` (per method) and `motor_speed`, and the terminal output their lines.
#[test]
fn with_drives_the_motor_side_is_written() {
    let dir = tempfile::tempdir().unwrap();
    let drive = rrs3::actuator::Actuator {
        gear_ratio: 50.0,
        rotor_inertia: 2e-4,
        viscous: 1.5,
        coulomb: 4.0,
        ..Default::default()
    };
    let model = Model::default().with_actuator(Some(drive)).unwrap();
    let model_path = dir.path().join("drives.toml");
    std::fs::write(&model_path, model.to_toml()).unwrap();
    let model_arg = model_path.to_str().unwrap();
    let (states, text) = states_file(SEED + 9, 50, &model, WorkingMode::OOO);
    let input = dir.path().join("states.csv");
    std::fs::write(&input, text).unwrap();
    let out = dir.path().join("out.csv");
    run_file(&input, &out, &["--model", model_arg]);
    let (header, rows) = read_output(&out);
    let mut want = expected_header();
    for side in ["motor_torque", "motor_speed"] {
        want.extend((1..=3).map(|i| format!("{side}{i}")));
    }
    assert_eq!(header, want);
    for (k, (row, s)) in rows.iter().zip(&states).enumerate() {
        assert_eq!(row.len(), 18);
        let tau = Method::VirtualWork.inverse_dynamics(&model, s).unwrap();
        let theta_dot = lagrange::coordinates(&model, s).unwrap().rate.theta;
        for i in 0..3 {
            assert!((row[9 + i] - tau[i]).abs() <= 1e-12 * tau.norm(), "row {k}");
            assert_eq!(row[12 + i], row[9 + i] / 50.0, "row {k}");
            let speed = 50.0 * theta_dot[i];
            assert!(
                (row[15 + i] - speed).abs() <= 1e-9 * speed.abs().max(1.0),
                "row {k}: {} vs {speed}",
                row[15 + i]
            );
        }
    }
    let with_model = ["--model", model_arg];
    let v = single_state_json_with(&with_model, &[]);
    for m in Method::ALL {
        let tau = &v["tau"][m.name()];
        let motor = &v["motor_torque"][m.name()];
        for i in 0..3 {
            assert_eq!(motor[i].as_f64().unwrap(), tau[i].as_f64().unwrap() / 50.0);
        }
    }
    assert_eq!(v["motor_speed"].as_array().unwrap().len(), 3);
    let text = single_state_stdout(&with_model, &[]);
    assert!(text.contains("motor side (gear ratio 50)"), "{text}");
    assert!(text.contains("\nmotor speed "), "{text}");
    // Without the section: no motor side.
    let v = single_state_json(&[]);
    assert!(v.get("motor_torque").is_none() && v.get("motor_speed").is_none());
}
