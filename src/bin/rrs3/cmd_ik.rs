//! `rrs3 ik`: inverse kinematics of a pose.

use anyhow::Result;
use rrs3::kinematics::inverse::{inverse_kinematics, WorkingMode};
use rrs3::kinematics::singularity::singularity_measures;
use rrs3::{Model, Pose};
use serde_json::json;

use crate::common::{cols, deg3, pose_json, pose_line, print_json};

/// Arguments of `rrs3 ik`.
#[derive(clap::Args)]
#[command(after_help = "Example: rrs3 ik --z 0.9 --psi-x -10 --psi-y 15 --mode ooo")]
pub struct Args {
    /// Platform centre height O7z (m).
    #[arg(long, allow_hyphen_values = true)]
    pub z: f64,
    /// Platform rotation psi_x about x (deg).
    #[arg(
        long = "psi-x",
        allow_hyphen_values = true,
        required_unless_present = "tilt"
    )]
    pub psi_x: Option<f64>,
    /// Platform rotation psi_y about y (deg).
    #[arg(
        long = "psi-y",
        allow_hyphen_values = true,
        required_unless_present = "tilt"
    )]
    pub psi_y: Option<f64>,
    /// Orientation by tilt instead of --psi-x/--psi-y: the platform normal's angle from the
    /// vertical (deg, in [0, 90)); needs --azimuth.
    #[arg(long, allow_hyphen_values = true, requires = "azimuth", conflicts_with_all = ["psi_x", "psi_y"])]
    pub tilt: Option<f64>,
    /// The direction the platform normal leans to, from the base x axis (deg); needs --tilt.
    #[arg(long, allow_hyphen_values = true, requires = "tilt")]
    pub azimuth: Option<f64>,
    /// Only this working mode: three letters, one per leg, 'o' elbow-out (sin(phi - theta)
    /// < 0) or 'i' elbow-in, e.g. ooo [default: all eight].
    #[arg(long)]
    pub mode: Option<WorkingMode>,
    /// Print JSON in SI units instead of a table.
    #[arg(long)]
    pub json: bool,
}

pub fn run(model: &Model, a: Args) -> Result<()> {
    let (psi_x, psi_y) = crate::common::psi_or_tilt(a.psi_x, a.psi_y, a.tilt, a.azimuth)?;
    let (Some(psi_x), Some(psi_y)) = (psi_x, psi_y) else {
        anyhow::bail!("give the orientation with --psi-x and --psi-y, or --tilt and --azimuth");
    };
    let pose = Pose::new(model, a.z, psi_x.to_radians(), psi_y.to_radians())?;
    let all = inverse_kinematics(model, &pose)?.configurations();
    let chosen: Vec<_> = all
        .iter()
        .filter(|s| a.mode.is_none_or(|m| m == s.mode))
        .collect();
    if a.json {
        let sols: Vec<_> = chosen
            .iter()
            .map(|s| {
                let m = singularity_measures(model, &pose, s);
                json!({"mode": s.mode.to_string(), "theta": s.theta, "phi": s.phi,
                       "leg_singular": s.leg_singular,
                       "singularity": {"serial": m.serial, "serial_leg": m.serial_leg,
                                       "parallel": m.parallel}})
            })
            .collect();
        return print_json(&json!({"pose": pose_json(&pose), "solutions": sols}));
    }
    println!("pose: {}", pose_line(&pose));
    println!("{}", crate::cmd_velocity::MEASURES_HELP);
    println!(
        "{:<5} {:>29}   {:>29}   {:>6} {:>8}",
        "mode", "theta_1..3 (deg)", "phi_1..3 (deg)", "serial", "parallel"
    );
    for s in chosen {
        let flag = if s.leg_singular.iter().any(|&b| b) {
            "  leg singular"
        } else {
            ""
        };
        let m = singularity_measures(model, &pose, s);
        println!(
            "{:<5} {}   {}   {:>6.4} {:>8.4}{flag}",
            s.mode.to_string(),
            cols(&deg3(s.theta), 9, 4),
            cols(&deg3(s.phi), 9, 4),
            m.serial,
            m.parallel
        );
    }
    Ok(())
}
