//! `rrs3 trajectory`: analyse a trajectory and write its samples, plots and key frames.

use std::path::PathBuf;

use anyhow::Result;
use rrs3::kinematics::inverse::WorkingMode;
use rrs3::report::trajectory_files::write_trajectory_outputs;
use rrs3::trajectory::samples::actuator_summary;
use rrs3::trajectory::sizing::drive_sizing;
use rrs3::trajectory::Trajectory;
use rrs3::Model;

/// Arguments of `rrs3 trajectory`.
#[derive(clap::Args)]
#[command(after_help = "\
Example: rrs3 trajectory --out out/trajectory --rate 1000

Writes trajectory.csv (time, task and dependent coordinates, theta, phi and their rates,
torques by virtual work and by Lagrange, sphere-joint forces, power residual; SI units),
actuators.csv, and the figures platform, joints, torques, power, singularity and keyframes
as SVG and PNG. With an [actuator] section in the model the torques are the drive torques,
and drives.csv (motor-side torque and speed), sizing.csv and the figure torque_speed are
written too; the output ends with one sizing verdict per drive. Without --trajectory the
embedded default trajectory is used.")]
pub struct Args {
    /// Trajectory file (TOML, SI units; see the README) [default: the embedded trajectory].
    #[arg(long, visible_alias = "file", value_name = "T.toml")]
    pub trajectory: Option<PathBuf>,
    /// Sampling rate (Hz).
    #[arg(long, default_value_t = 1000.0, value_name = "HZ")]
    pub rate: f64,
    /// Working mode: three letters, one per leg, 'o' elbow-out (sin(phi - theta) < 0) or
    /// 'i' elbow-in, e.g. ooo [default: the file's, else ooo].
    #[arg(long)]
    pub mode: Option<WorkingMode>,
    /// Output directory (created if needed).
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
}

pub fn run(model: &Model, a: Args) -> Result<()> {
    if !(a.rate.is_finite() && a.rate > 0.0 && a.rate <= 1e6) {
        anyhow::bail!(
            "--rate {}: must be a rate in Hz in (0, 1e6]",
            rrs3::error::num(a.rate)
        );
    }
    let traj = match &a.trajectory {
        Some(p) => Trajectory::from_file(p)?,
        None => Trajectory::default(),
    };
    let mode = a.mode.or(traj.mode()).unwrap_or(WorkingMode::OOO);
    let out = write_trajectory_outputs(model, &traj, mode, a.rate, &a.out)?;
    // The summary names the file's mode; say the mode here only when it is another.
    let mode_note = if traj.mode() == Some(mode) {
        String::new()
    } else {
        format!(" in mode {mode}")
    };
    println!(
        "trajectory: {traj}; {} samples at {} Hz{mode_note}",
        out.samples.len(),
        a.rate
    );
    println!(
        "{:<9} {:>15} {:>13} {:>19} {:>15}",
        "actuator", "peak |tau| N m", "RMS tau N m", "peak |dtheta| deg/s", "peak power W"
    );
    for (i, s) in actuator_summary(&out.samples).iter().enumerate() {
        println!(
            "{:<9} {:>15.2} {:>13.2} {:>19.2} {:>15.2}",
            i + 1,
            s.peak_torque,
            s.rms_torque,
            s.peak_speed.to_degrees(),
            s.peak_power
        );
    }
    if let Some(d) = model.actuator() {
        println!(
            "{:<9} {:>21} {:>21}",
            "motor", "peak |tau/N| N m", "peak |N dtheta| rpm"
        );
        for (i, s) in actuator_summary(&out.samples).iter().enumerate() {
            println!(
                "{:<9} {:>21.3} {:>21.1}",
                i + 1,
                d.motor_torque(s.peak_torque),
                d.motor_speed(s.peak_speed) * 60.0 / std::f64::consts::TAU
            );
        }
        for s in drive_sizing(d, &out.samples) {
            println!("{}", s.verdict());
        }
    }
    println!("wrote {} files to {}", out.files.len(), a.out.display());
    Ok(())
}
