//! `rrs3 simulate`: forward dynamics of a trajectory, open loop from a torque table or under
//! computed-torque or PD control, on the reduced model or the multibody module.

use std::path::PathBuf;

use anyhow::{bail, Result};
use nalgebra::Vector3;
use rrs3::kinematics::inverse::WorkingMode;
use rrs3::report::simulation_figures::{error_figure, torque_figure};
use rrs3::report::write_atomic;
use rrs3::simulate::control::ComputedTorqueGains;
use rrs3::simulate::run::{NoiseStd, SimOptions, SimRun};
use rrs3::simulate::torque_table::TorqueTable;
use rrs3::simulate::tracking::{
    control_run, open_loop_run, start_state, ControlOptions, ControllerKind, Engine, PdBandwidth,
};
use rrs3::trajectory::{validate, Trajectory};
use rrs3::Model;

use crate::common::check_range;
use rrs3::error::num;

/// Arguments of `rrs3 simulate`.
#[derive(clap::Args)]
#[command(after_help = "\
Examples:
  rrs3 simulate --out out/sim
      computed-torque control of the default trajectory on the reduced model, 1 kHz
  rrs3 simulate --controller pd --payload-error 0.2 --torque-limit 1220 --out out/pd
      PD control whose model has the payload 20 % too heavy, torques clipped at 1220 N m
  rrs3 simulate --controller computed-torque --noise-z 1e-5 --noise-psi 0.001 --seed 7 --out out/noisy
  rrs3 trajectory --out out/traj && rrs3 simulate --torques out/traj/trajectory.csv --engine multibody --out out/open
      open loop: replay the inverse-dynamics torques on the multibody module

What it does: the platform starts at rest at the trajectory's first waypoint and is
simulated over the trajectory's duration. With --controller (default computed-torque) the
controller runs at --rate and holds its torque between updates; it tracks the trajectory
using its own model of the machine (--payload-error makes that model wrong). With --torques
the torques come from a table instead (open loop, no feedback). This machine is open-loop
unstable: a replay of exact torques drifts away after a few seconds; the run stops where the
error passes --stop-error-z (m) or --stop-error-psi (deg) or the motion leaves the workspace (the files then hold the motion
up to there).

Torque table (CSV, SI): a header and one row per time, columns t,tau1,tau2,tau3 (s, N m),
or the trajectory.csv written by `rrs3 trajectory` (its tau1_virtual_work,tau2_virtual_work,
tau3_virtual_work columns are used). Times increase; torques are interpolated linearly.
It must cover the trajectory's time span.

Output in --out DIR (created if needed): simulation.csv with the columns
t, z_ref, psi_x_ref, psi_y_ref (reference), z, psi_x, psi_y (simulated),
z_err, psi_x_err, psi_y_err (simulated minus reference), z_dot, psi_x_dot, psi_y_dot,
tau1, tau2, tau3 (applied torques), saturated (1 where the limit clipped) -- SI units:
s, m, rad, m/s, rad/s, N m; and the plots tracking and torques as SVG and PNG.
On the command line angles are in degrees (--noise-psi, --noise-psi-dot).")]
pub struct Args {
    /// Trajectory file (TOML, SI units) [default: the embedded trajectory].
    #[arg(long, visible_alias = "file", value_name = "T.toml")]
    pub trajectory: Option<PathBuf>,
    /// Working mode: three letters, one per leg, 'o' elbow-out (sin(phi - theta) < 0) or
    /// 'i' elbow-in, e.g. ooo [default: the trajectory file's, else ooo].
    #[arg(long)]
    pub mode: Option<WorkingMode>,
    /// Open loop: torques from this CSV table instead of a controller.
    #[arg(long, value_name = "TORQUES.csv", conflicts_with_all = [
        "controller", "payload_error", "noise_z", "noise_psi", "noise_z_dot", "noise_psi_dot",
        "seed", "bandwidth",
    ])]
    pub torques: Option<PathBuf>,
    /// Open loop: stop once |O7z - O7z_ref| passes this (m) [default: 0.05].
    #[arg(
        long = "stop-error-z",
        value_name = "M",
        requires = "torques",
        allow_hyphen_values = true
    )]
    pub stop_error_z: Option<f64>,
    /// Open loop: stop once |psi_x - psi_x_ref| or |psi_y - psi_y_ref| passes this (deg)
    /// [default: 2.86, about 0.05 rad].
    #[arg(
        long = "stop-error-psi",
        value_name = "DEG",
        requires = "torques",
        allow_hyphen_values = true
    )]
    pub stop_error_psi: Option<f64>,
    /// Controller: computed-torque (task space, model-based) or pd (joint space, gravity
    /// compensated) [default: computed-torque].
    #[arg(long, value_parser = parse_controller)]
    pub controller: Option<ControllerKind>,
    /// Plant: reduced (3-DOF equations of motion) or multibody (independent module).
    #[arg(long, default_value = "reduced", value_parser = parse_engine)]
    pub engine: Engine,
    /// Payload mass error of the controller's model, as a fraction (0.2: 20 % too heavy).
    #[arg(long, value_name = "FRACTION", allow_hyphen_values = true)]
    pub payload_error: Option<f64>,
    /// Actuator torque limit |tau_i| <= NM (N m); commands beyond it are clipped [default: the
    /// model's actuator peak_torque if it gives one, else no limit].
    #[arg(long, value_name = "NM", allow_hyphen_values = true)]
    pub torque_limit: Option<f64>,
    /// Sensor noise: standard deviation on the measured height O7z (m).
    #[arg(long, value_name = "M", allow_hyphen_values = true)]
    pub noise_z: Option<f64>,
    /// Sensor noise: standard deviation on the measured psi_x and psi_y (degrees).
    #[arg(long, value_name = "DEG", allow_hyphen_values = true)]
    pub noise_psi: Option<f64>,
    /// Sensor noise: standard deviation on the measured rate of O7z (m/s).
    #[arg(long, value_name = "M/S", allow_hyphen_values = true)]
    pub noise_z_dot: Option<f64>,
    /// Sensor noise: standard deviation on the measured rates of psi_x, psi_y (degrees/s).
    #[arg(long, value_name = "DEG/S", allow_hyphen_values = true)]
    pub noise_psi_dot: Option<f64>,
    /// Seed of the sensor noise (the same seed gives the same run).
    #[arg(long, value_name = "N", allow_hyphen_values = true, value_parser = crate::common::parse_seed)]
    pub seed: Option<u64>,
    /// Closed-loop bandwidth (rad/s): the natural frequency of computed torque's error
    /// dynamics [default: 25], or of each joint under PD [default: 40]; critically damped.
    #[arg(long, value_name = "RAD/S", allow_hyphen_values = true)]
    pub bandwidth: Option<f64>,
    /// Controller and sampling rate (Hz).
    #[arg(
        long,
        default_value_t = 1000.0,
        value_name = "HZ",
        allow_hyphen_values = true
    )]
    pub rate: f64,
    /// Integration steps (RK4) per sampling period.
    #[arg(long, default_value_t = 1, value_name = "N")]
    pub substeps: usize,
    /// Output directory (created if needed).
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
}

fn parse_controller(s: &str) -> Result<ControllerKind, String> {
    s.parse()
}

fn parse_engine(s: &str) -> Result<Engine, String> {
    s.parse()
}

pub fn run(model: &Model, mut a: Args) -> Result<()> {
    if a.torque_limit.is_none() {
        a.torque_limit = model.actuator().and_then(|d| d.peak_torque);
    }
    if !(a.rate.is_finite() && a.rate > 0.0 && a.rate <= 1e6) {
        bail!("--rate {}: must be a rate in Hz in (0, 1e6]", num(a.rate));
    }
    if !(1..=1000).contains(&a.substeps) {
        bail!("--substeps {}: must be between 1 and 1000", a.substeps);
    }
    if let Some(w) = a.bandwidth {
        if !(w.is_finite() && w > 0.0 && w <= 1e4) {
            bail!(
                "--bandwidth {}: must be a frequency in (0, 1e4] rad/s",
                num(w)
            );
        }
    }
    if let Some(l) = a.torque_limit {
        if !(l.is_finite() && l > 0.0 && l <= 1e7) {
            bail!(
                "--torque-limit {}: must be a torque in (0, 1e7] N m",
                num(l)
            );
        }
    }
    check_range(
        "--payload-error",
        a.payload_error,
        -0.99,
        100.0,
        "(fraction)",
    )?;
    check_range("--noise-z", a.noise_z, 0.0, 1.0, "m")?;
    check_range("--noise-psi", a.noise_psi, 0.0, 90.0, "deg")?;
    check_range("--noise-z-dot", a.noise_z_dot, 0.0, 100.0, "m/s")?;
    check_range("--noise-psi-dot", a.noise_psi_dot, 0.0, 1e4, "deg/s")?;
    let traj = match &a.trajectory {
        Some(p) => Trajectory::from_file(p)?,
        None => Trajectory::default(),
    };
    let mode = a.mode.or(traj.mode()).unwrap_or(WorkingMode::OOO);
    validate(model, &traj, mode)?;

    let (run, label) = match &a.torques {
        Some(path) => open_loop(model, &traj, mode, &a, path)?,
        None => closed_loop(model, &traj, mode, &a)?,
    };
    let label = format!("{label}, {} plant", a.engine.name());

    // Everything is made in memory first, then written: a failure leaves no partial set.
    let runs = [(label.as_str(), &run)];
    let figures = [
        (
            error_figure(&format!("Tracking error: {label}"), &runs),
            "tracking",
        ),
        (
            torque_figure(&format!("Actuator torques: {label}"), &runs, a.torque_limit),
            "torques",
        ),
    ];
    let csv = run.to_csv();
    rrs3::report::check_finite_csv(&csv, "simulation.csv")?;
    let mut files: Vec<(String, Vec<u8>)> = vec![("simulation.csv".into(), csv.into_bytes())];
    for (fig, stem) in &figures {
        files.push((format!("{stem}.svg"), fig.to_svg_string()?.into_bytes()));
        files.push((format!("{stem}.png"), fig.to_png_bytes()?));
    }
    // The folder is written as a whole: the earlier result or the complete new one.
    let out = rrs3::atomic_file::OutputDir::begin(&a.out)?;
    for (name, bytes) in &files {
        write_atomic(&out.path().join(name), bytes)?;
    }
    out.commit()?;
    print_summary(&run, &label, a.rate);
    println!("wrote {} files to {}", files.len(), a.out.display());
    Ok(())
}

fn closed_loop(
    model: &Model,
    traj: &Trajectory,
    mode: WorkingMode,
    a: &Args,
) -> Result<(SimRun, String)> {
    let kind = a.controller.unwrap_or(ControllerKind::ComputedTorque);
    let mut options = ControlOptions {
        rate_hz: a.rate,
        substeps: a.substeps,
        engine: a.engine,
        payload_error: a.payload_error.unwrap_or(0.0),
        torque_limit: a.torque_limit,
        noise: NoiseStd {
            x: Vector3::new(
                a.noise_z.unwrap_or(0.0),
                a.noise_psi.unwrap_or(0.0).to_radians(),
                a.noise_psi.unwrap_or(0.0).to_radians(),
            ),
            x_dot: Vector3::new(
                a.noise_z_dot.unwrap_or(0.0),
                a.noise_psi_dot.unwrap_or(0.0).to_radians(),
                a.noise_psi_dot.unwrap_or(0.0).to_radians(),
            ),
        },
        seed: a.seed.unwrap_or(1),
        ..ControlOptions::default()
    };
    if let Some(w) = a.bandwidth {
        options.computed_torque = ComputedTorqueGains {
            omega_n: w,
            ..options.computed_torque
        };
        options.pd = PdBandwidth {
            omega: w,
            ..options.pd
        };
    }
    let run = control_run(model, traj, mode, kind, &options)?;
    let mut label = format!("{} control", kind.name());
    if options.payload_error != 0.0 {
        label += &format!(
            ", payload {:+.0} % in the model",
            100.0 * options.payload_error
        );
    }
    Ok((run, label))
}

fn open_loop(
    model: &Model,
    traj: &Trajectory,
    mode: WorkingMode,
    a: &Args,
    path: &std::path::Path,
) -> Result<(SimRun, String)> {
    let stop_z = a.stop_error_z.unwrap_or(0.05);
    if !(stop_z.is_finite() && stop_z > 0.0) {
        bail!("--stop-error-z {stop_z}: must be a positive height error in m");
    }
    let stop_psi = a.stop_error_psi.unwrap_or(2.86);
    if !(stop_psi.is_finite() && stop_psi > 0.0) {
        bail!("--stop-error-psi {stop_psi}: must be a positive angle error in degrees");
    }
    let stop = nalgebra::Vector3::new(stop_z, stop_psi.to_radians(), stop_psi.to_radians());
    let name = path.display().to_string();
    let text = rrs3::input_file::read_text(path, rrs3::input_file::TABLE_LIMIT, "torque table")
        .map_err(|e| anyhow::anyhow!("{name}: cannot read the torque table: {}", e.reason()))?;
    let table = TorqueTable::from_csv_str(&text, &name)?;
    let (t0, t1) = table.span();
    if !table.covers(traj.start_time(), traj.end_time()) {
        bail!(
            "{name}: the table covers t = [{t0}, {t1}] s but the trajectory runs over [{}, {}] s",
            traj.start_time(),
            traj.end_time()
        );
    }
    let opts = SimOptions {
        start_time: traj.start_time(),
        duration: traj.duration(),
        rate_hz: a.rate,
        torque_limit: a.torque_limit,
        ..SimOptions::default()
    };
    let run = open_loop_run(
        model,
        traj,
        mode,
        a.engine,
        &start_state(traj),
        &mut |t| Ok(table.at(t)),
        &opts,
        a.substeps,
        Some(stop),
    )?;
    let file = path
        .file_name()
        .map(|f| f.to_string_lossy().into_owned())
        .unwrap_or(name);
    Ok((run, format!("open loop from {file}")))
}

fn print_summary(run: &SimRun, label: &str, rate: f64) {
    let end = run.samples.last().map_or(0.0, |s| s.t);
    println!(
        "simulate: {label}; {} samples at {rate} Hz to t = {end:.3} s",
        run.samples.len()
    );
    let (e, rms) = (run.max_abs_error(), run.rms_error());
    println!(
        "{:<22} {:>14} {:>14} {:>14}",
        "tracking error", "O7z (mm)", "psi_x (deg)", "psi_y (deg)"
    );
    for (name, v) in [("max |x - x_ref|", e), ("RMS", rms)] {
        println!(
            "{name:<22} {:>14.6} {:>14.6} {:>14.6}",
            1e3 * v.x,
            v.y.to_degrees(),
            v.z.to_degrees()
        );
    }
    let p = run.peak_torque();
    println!(
        "peak |tau| (N m)       {:>14.2} {:>14.2} {:>14.2}",
        p.x, p.y, p.z
    );
    let sat = run.saturated_fraction();
    if sat > 0.0 {
        println!(
            "torque limit clipped at {:.1} % of the samples",
            100.0 * sat
        );
    }
    if let Some(d) = run.drift {
        println!(
            "multibody constraint drift per step (before projection): {:.2e} m, {:.2e} m/s",
            d.max_position_drift, d.max_velocity_drift
        );
    }
    if let Some(stop) = &run.stopped {
        println!("note: the run stopped early: {stop}");
    }
}
