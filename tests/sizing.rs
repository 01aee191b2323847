//! Actuator sizing on the command line: `rrs3 trajectory` with an `[actuator]` section writes
//! the motor side, the sizing table and the torque–speed figure and prints one verdict per
//! drive; `rrs3 simulate` limits the torques to the peak torque by default; without the
//! section neither output changes.

mod common;
use common::cli::rrs3;
use rrs3::actuator::Actuator;
use rrs3::kinematics::inverse::WorkingMode;
use rrs3::trajectory::samples::{actuator_summary, sample_trajectory};
use rrs3::trajectory::sizing::drive_sizing;
use rrs3::trajectory::Trajectory;
use rrs3::Model;

const DRIVE: &str = "\n[actuator]\ngear_ratio = 100.0\nrotor_inertia = 1.2e-4\nviscous = 2.0\n\
                     coulomb = 5.0\nrated_torque = 600.0\npeak_torque = 1500.0\nmax_speed = 3.0\n";

fn read_csv(path: &std::path::Path) -> (Vec<String>, Vec<Vec<String>>) {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    let header = lines.next().unwrap().split(',').map(String::from).collect();
    let rows = lines
        .map(|l| l.split(',').map(String::from).collect())
        .collect();
    (header, rows)
}

fn model_file(dir: &std::path::Path, extra: &str) -> std::path::PathBuf {
    let path = dir.join("drives.toml");
    std::fs::write(&path, Model::default().to_toml() + extra).unwrap();
    path
}

/// The verdicts printed equal the library's; sizing.csv holds the operating values against
/// the limits (recomputed here from trajectory.csv-independent samples of the library), and
/// drives.csv the motor side τ/N and N θ̇ of every sample.
#[test]
fn trajectory_prints_a_verdict_per_drive_and_writes_the_sizing() {
    let dir = tempfile::tempdir().unwrap();
    let model_path = model_file(dir.path(), DRIVE);
    let out = dir.path().join("t");
    let o = rrs3()
        .args([
            "--model",
            model_path.to_str().unwrap(),
            "trajectory",
            "--rate",
            "200",
        ])
        .args(["--out", out.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let stdout = String::from_utf8(o.stdout).unwrap();

    let model = Model::from_file(&model_path).unwrap();
    let drive: Actuator = *model.actuator().unwrap();
    let samples =
        sample_trajectory(&model, &Trajectory::default(), WorkingMode::OOO, 200.0).unwrap();
    let sizing = drive_sizing(&drive, &samples);
    for s in &sizing {
        assert!(stdout.contains(&s.verdict()), "{stdout}\n{}", s.verdict());
    }
    // The default trajectory on these drives: the RMS torque of drive 1 is just above the
    // rated torque (604.6 N·m > 600 N·m at 1 kHz); the others pass.
    assert!(sizing[0].exceeded() && sizing[0].checks[1].exceeded());
    assert!(!sizing[1].exceeded() && !sizing[2].exceeded());
    assert!(
        stdout.contains("drive 1: TOO SMALL: RMS torque"),
        "{stdout}"
    );

    let (header, rows) = read_csv(&out.join("sizing.csv"));
    assert_eq!(
        header,
        ["actuator", "quantity", "value", "limit", "ratio", "t"]
    );
    assert_eq!(rows.len(), 9);
    let summary = actuator_summary(&samples);
    for (k, row) in rows.iter().enumerate() {
        let i = k / 3;
        let value: f64 = row[2].parse().unwrap();
        let (want, limit) = match k % 3 {
            0 => (summary[i].peak_torque, 1500.0),
            1 => (summary[i].rms_torque, 600.0),
            _ => (summary[i].peak_speed, 3.0),
        };
        assert_eq!(value, want, "{row:?}");
        assert_eq!(row[3].parse::<f64>().unwrap(), limit);
    }

    let (header, rows) = read_csv(&out.join("drives.csv"));
    assert_eq!(header.len(), 10);
    assert_eq!(rows.len(), samples.len());
    for (row, s) in rows.iter().zip(&samples).step_by(97) {
        let v: Vec<f64> = row.iter().map(|x| x.parse().unwrap()).collect();
        for i in 0..3 {
            assert_eq!(v[1 + i], s.tau_virtual_work[i]);
            assert!((v[4 + i] - s.tau_virtual_work[i] / 100.0).abs() <= 1e-12 * v[1 + i].abs());
            assert!((v[7 + i] - 100.0 * s.theta[1][i]).abs() <= 1e-12 * v[7 + i].abs().max(1.0));
        }
    }
    for f in ["torque_speed.svg", "torque_speed.png"] {
        assert!(std::fs::metadata(out.join(f)).unwrap().len() > 1000, "{f}");
    }
}

/// Without the section: no drive files and no verdicts.
#[test]
fn without_the_section_there_is_no_sizing() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("t");
    let o = rrs3()
        .args([
            "trajectory",
            "--rate",
            "100",
            "--out",
            out.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert!(o.status.success());
    let stdout = String::from_utf8(o.stdout).unwrap();
    assert!(
        !stdout.contains("drive 1") && !stdout.contains("motor"),
        "{stdout}"
    );
    for f in ["drives.csv", "sizing.csv", "torque_speed.svg"] {
        assert!(!out.join(f).exists(), "{f}");
    }
}

/// `rrs3 simulate` clips the commands at the drives' peak torque unless `--torque-limit` is
/// given: with a peak torque of 1100 N·m (below the 1180 N·m the trajectory needs) the
/// torques never exceed it and some commands are clipped; an explicit limit overrides it.
#[test]
fn simulate_limits_the_torque_to_the_peak_torque_by_default() {
    let dir = tempfile::tempdir().unwrap();
    let model_path = model_file(dir.path(), "\n[actuator]\npeak_torque = 1100.0\n");
    let peak = |extra: &[&str], name: &str| {
        let out = dir.path().join(name);
        let o = rrs3()
            .args(["--model", model_path.to_str().unwrap(), "simulate", "--out"])
            .arg(&out)
            .args(extra)
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let (header, rows) = read_csv(&out.join("simulation.csv"));
        let cols: Vec<usize> = ["tau1", "tau2", "tau3"]
            .iter()
            .map(|c| header.iter().position(|h| h == c).unwrap())
            .collect();
        rows.iter()
            .flat_map(|r| cols.iter().map(|&c| r[c].parse::<f64>().unwrap().abs()))
            .fold(0.0f64, f64::max)
    };
    let limited = peak(&[], "a");
    assert!(limited <= 1100.0 && limited > 1099.0, "{limited}");
    let explicit = peak(&["--torque-limit", "1000"], "b");
    assert!(explicit <= 1000.0 && explicit > 999.0, "{explicit}");
}
