//! `rrs3 dynamics`: actuator torques of task-space states, from a CSV file or for one state.

use std::path::PathBuf;

use anyhow::{bail, Context, Result};
use nalgebra::Vector3;
use rayon::prelude::*;
use rrs3::actuator::Actuator;
use rrs3::analysis::checks::relative_difference;
use rrs3::analysis::{inverse_dynamics_batch, Method};
use rrs3::dynamics::states_file::{read_states_file, STATE_COLUMNS};
use rrs3::kinematics::inverse::WorkingMode;
use rrs3::kinematics::velocity::KinematicState;
use rrs3::state::{TaskPart, TaskState};
use rrs3::Model;
use serde_json::json;

use crate::common::{parse_triple, print_json, write_atomic};

/// Arguments of `rrs3 dynamics`.
#[derive(clap::Args)]
#[command(after_help = "\
Examples:
  rrs3 dynamics --states states.csv --out torques.csv --method lagrange
  rrs3 dynamics --z 0.9 --psi-x -10 --psi-y 15 --rates 0.1,20,-10 --accels 0.5,-50,80

A states file has the header z,psi_x,psi_y,z_dot,psi_x_dot,psi_y_dot,z_ddot,psi_x_ddot,psi_y_ddot
(m, rad, m/s, rad/s, m/s², rad/s²); the output repeats those columns and adds tau1,tau2,tau3 (N m),
and with an [actuator] section the motor side motor_torque1..3 (tau/N, N m) and motor_speed1..3
(N dtheta/dt, rad/s). On the command line (--z, --psi-x, --psi-y, --rates, --accels) angles are in degrees.")]
pub struct Args {
    /// CSV file of task-space states (SI units), one state per row.
    #[arg(long, value_name = "IN.csv", requires = "out", conflicts_with_all = ["z", "psi_x", "psi_y", "tilt"])]
    pub states: Option<PathBuf>,
    /// Output CSV file: the input columns plus tau1,tau2,tau3 (N·m); with an `[actuator]`
    /// section also motor_torque1..3 (τ/N, N·m) and motor_speed1..3 (N θ̇, rad/s).
    #[arg(long, value_name = "OUT.csv", requires = "states")]
    pub out: Option<PathBuf>,
    /// Inverse-dynamics method: virtual-work (analytic Jacobians), lagrange (Lagrange's
    /// equations with multipliers) or multibody (the general Newton-Euler module)
    /// [default: virtual-work; for one state on the terminal: all three].
    #[arg(long, value_parser = parse_method)]
    pub method: Option<Method>,
    /// Working mode: three letters, one per leg, 'o' elbow-out (sin(phi - theta) < 0) or
    /// 'i' elbow-in, e.g. ooo.
    #[arg(long, default_value = "ooo")]
    pub mode: WorkingMode,
    /// One state: platform centre height O7z (m).
    #[arg(long, allow_hyphen_values = true)]
    pub z: Option<f64>,
    /// One state: psi_x (deg).
    #[arg(long = "psi-x", allow_hyphen_values = true)]
    pub psi_x: Option<f64>,
    /// One state: psi_y (deg).
    #[arg(long = "psi-y", allow_hyphen_values = true)]
    pub psi_y: Option<f64>,
    /// Orientation by tilt instead of --psi-x/--psi-y: the platform normal's angle from the
    /// vertical (deg, in [0, 90)); needs --azimuth.
    #[arg(long, allow_hyphen_values = true, requires = "azimuth", conflicts_with_all = ["psi_x", "psi_y"])]
    pub tilt: Option<f64>,
    /// The direction the platform normal leans to, from the base x axis (deg); needs --tilt.
    #[arg(long, allow_hyphen_values = true, requires = "tilt")]
    pub azimuth: Option<f64>,
    /// One state: rates (m/s, deg/s, deg/s), e.g. 0.1,20,-10 [default: 0,0,0].
    #[arg(long, allow_hyphen_values = true)]
    pub rates: Option<String>,
    /// One state: accelerations (m/s², deg/s², deg/s²) [default: 0,0,0].
    #[arg(long, allow_hyphen_values = true)]
    pub accels: Option<String>,
    /// One state: print JSON in SI units.
    #[arg(long)]
    pub json: bool,
}

fn parse_method(s: &str) -> Result<Method, String> {
    s.parse()
}

pub fn run(model: &Model, a: Args) -> Result<()> {
    match (&a.states, &a.out) {
        (Some(input), Some(out)) => run_file(
            model,
            input,
            out,
            a.method.unwrap_or(Method::VirtualWork),
            a.mode,
        ),
        _ => run_one(model, &a),
    }
}

fn run_one(model: &Model, a: &Args) -> Result<()> {
    let (psi_x, psi_y) = crate::common::psi_or_tilt(a.psi_x, a.psi_y, a.tilt, a.azimuth)?;
    let (Some(z), Some(psi_x), Some(psi_y)) = (a.z, psi_x, psi_y) else {
        bail!(
            "give either --states IN.csv --out OUT.csv, or one state with --z, --psi-x and --psi-y"
        );
    };
    let rates = a
        .rates
        .as_deref()
        .map(|r| parse_triple(r, "--rates"))
        .transpose()?
        .unwrap_or([0.0; 3]);
    let accels = a
        .accels
        .as_deref()
        .map(|r| parse_triple(r, "--accels"))
        .transpose()?
        .unwrap_or([0.0; 3]);
    let state = TaskState {
        x: Vector3::new(z, psi_x.to_radians(), psi_y.to_radians()),
        x_dot: Vector3::new(rates[0], rates[1].to_radians(), rates[2].to_radians()),
        x_ddot: Vector3::new(accels[0], accels[1].to_radians(), accels[2].to_radians()),
        mode: a.mode,
    };
    if let Err((part, e)) = state.check_parts() {
        let flag = match part {
            TaskPart::Acceleration => "--accels",
            TaskPart::Rate => "--rates",
            TaskPart::Position => "--z, --psi-x, --psi-y",
        };
        bail!("{flag}: {e} (in SI units)");
    }
    let methods: Vec<Method> = match a.method {
        Some(m) => vec![m],
        None => Method::ALL.to_vec(),
    };
    let mut results = Vec::new();
    for m in &methods {
        results.push((*m, m.inverse_dynamics(model, &state)?));
    }
    let forces = rrs3::dynamics::lagrange::solve(model, &state)?.sphere_forces;
    // The motor side of the drives: τ/N of every method and N θ̇.
    let motor = model
        .actuator()
        .map(|d| Ok::<_, anyhow::Error>((d, motor_speeds(model, d, &state)?)))
        .transpose()?;
    if a.json {
        let mut map = serde_json::Map::new();
        for (m, tau) in &results {
            map.insert(m.name().to_string(), json!([tau.x, tau.y, tau.z]));
        }
        let sf: Vec<_> = forces.iter().map(|f| json!([f.x, f.y, f.z])).collect();
        let mut out = json!({"mode": a.mode.to_string(), "tau": map, "sphere_forces": sf});
        if let Some((d, speed)) = &motor {
            let mut torque = serde_json::Map::new();
            for (m, tau) in &results {
                let t = motor_torques(d, tau);
                torque.insert(m.name().to_string(), json!([t.x, t.y, t.z]));
            }
            out["motor_torque"] = torque.into();
            out["motor_speed"] = json!([speed.x, speed.y, speed.z]);
        }
        return print_json(&out);
    }
    println!(
        "state: z = {z} m, psi = ({psi_x}, {psi_y}) deg; rates ({}, {}, {}) m/s, deg/s; accels ({}, {}, {}) m/s², deg/s²; mode {}",
        rates[0], rates[1], rates[2], accels[0], accels[1], accels[2], a.mode
    );
    println!(
        "{:<14} {:>16} {:>16} {:>16}",
        "method", "tau1 (N m)", "tau2 (N m)", "tau3 (N m)"
    );
    for (m, tau) in &results {
        println!(
            "{:<14} {:>16.9} {:>16.9} {:>16.9}",
            m.name(),
            tau.x,
            tau.y,
            tau.z
        );
    }
    if results.len() > 1 {
        let base = results[0].1;
        for (m, tau) in &results[1..] {
            let rel = relative_difference(tau, &base);
            println!(
                "{:<14} relative difference from {}: {rel:.2e}",
                m.name(),
                results[0].0.name()
            );
        }
    }
    if let Some((d, speed)) = &motor {
        println!(
            "motor side (gear ratio {}): torque tau/N (N m) by method, speed N dtheta/dt (rad/s)",
            d.gear_ratio
        );
        for (m, tau) in &results {
            let t = motor_torques(d, tau);
            println!("{:<14} {:>16.9} {:>16.9} {:>16.9}", m.name(), t.x, t.y, t.z);
        }
        println!(
            "{:<14} {:>16.9} {:>16.9} {:>16.9}",
            "motor speed", speed.x, speed.y, speed.z
        );
    }
    println!(
        "spherical-joint forces on the platform (N, base frame; from the Lagrange multipliers):"
    );
    for (i, f) in forces.iter().enumerate() {
        println!(
            "  S{}: ({:>12.4}, {:>12.4}, {:>12.4})",
            i + 1,
            f.x,
            f.y,
            f.z
        );
    }
    Ok(())
}

fn run_file(
    model: &Model,
    input: &std::path::Path,
    out: &std::path::Path,
    method: Method,
    mode: WorkingMode,
) -> Result<()> {
    let states = read_states_file(input, mode)?;
    let bar = if states.len() >= 20_000 {
        indicatif::ProgressBar::new(states.len() as u64)
    } else {
        indicatif::ProgressBar::hidden()
    };
    bar.set_style(
        indicatif::ProgressStyle::with_template("{msg} [{bar:40}] {pos}/{len} rows ({eta})")
            .expect("valid template")
            .progress_chars("=> "),
    );
    bar.set_message(format!("{method}"));
    let torques = inverse_dynamics_batch(model, method, &states, |n| bar.inc(n as u64));
    bar.finish_and_clear();
    // With drives, the motor side of every row: N θ̇ from the joint rates of the state.
    let drive = model.actuator();
    let speeds: Vec<_> = match drive {
        Some(d) => states
            .par_iter()
            .map(|s| motor_speeds(model, d, s).ok())
            .collect(),
        None => Vec::new(),
    };
    let mut w = csv::Writer::from_writer(Vec::new());
    let mut header: Vec<&str> = STATE_COLUMNS.to_vec();
    header.extend(["tau1", "tau2", "tau3"]);
    if drive.is_some() {
        header.extend(MOTOR_COLUMNS);
    }
    w.write_record(&header)?;
    for (row, (s, tau)) in states.iter().zip(torques).enumerate() {
        let tau = tau.with_context(|| format!("{}, row {}", input.display(), row + 1))?;
        let mut values = vec![s.x, s.x_dot, s.x_ddot, tau];
        if let Some(d) = drive {
            // The torques exist, so the state's kinematics do.
            let speed = speeds[row]
                .with_context(|| format!("{}, row {}: no joint rates", input.display(), row + 1))?;
            values.extend([motor_torques(d, &tau), speed]);
        }
        w.write_record(values.iter().flat_map(|v| v.iter()).map(|x| x.to_string()))?;
    }
    let bytes = w.into_inner().context("cannot finish the CSV")?;
    write_atomic(out, &bytes)?;
    crate::say(&format!(
        "rrs3: wrote {} rows of torques ({method}) to {}",
        states.len(),
        out.display()
    ));
    Ok(())
}

/// The motor-side columns of a states-file output with drives, as in `drives.csv` of
/// `rrs3 trajectory`: τ/N (N·m) and N θ̇ (rad/s) per actuator.
const MOTOR_COLUMNS: [&str; 6] = [
    "motor_torque1",
    "motor_torque2",
    "motor_torque3",
    "motor_speed1",
    "motor_speed2",
    "motor_speed3",
];

/// τ_i / N (N·m) of joint-side torques τ (N·m).
fn motor_torques(drive: &Actuator, tau: &Vector3<f64>) -> Vector3<f64> {
    tau.map(|t| drive.motor_torque(t))
}

/// N θ̇_i (rad/s) at a task state, θ̇ = J_θ ẋ of its kinematics.
fn motor_speeds(
    model: &Model,
    drive: &Actuator,
    s: &TaskState,
) -> Result<Vector3<f64>, rrs3::KinematicsError> {
    let ks = KinematicState::from_task(model, &s.x, &s.x_dot, s.mode)?;
    Ok(ks.theta.rate(&s.x_dot).map(|w| drive.motor_speed(w)))
}
