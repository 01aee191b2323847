//! `rrs3 export-mjcf`: the mechanism as a MuJoCo MJCF model with an assembled keyframe.

use anyhow::{Context, Result};
use rrs3::kinematics::inverse::{inverse_kinematics_mode, WorkingMode};
use rrs3::mjcf::{export_mjcf, MjcfOptions};
use rrs3::{Model, Pose};

use crate::common::{pose_line, write_atomic};

/// The long help of `rrs3 export-mjcf --help`.
pub const LONG_ABOUT: &str = "Write the mechanism as a MuJoCo MJCF model: each leg a \
hinge chain (hinge theta_i at B_i, hinge elbow_i at the elbow), the platform a free body with the \
payload welded to it, the spherical joints as equality <connect> constraints between sites, \
motors (gear 1) on the three active hinges, explicit masses and inertias, gravity, no contacts. \
The keyframe 'ik_pose' is the inverse-kinematics solution of the given pose, so the model loads \
assembled. MuJoCo's qpos of hinge theta_i is theta_i; that of hinge elbow_i is phi_i - theta_i \
(phi is an absolute angle); the platform's free joint holds O7 and the quaternion of R. The \
external force at O7 is stored as <numeric name=\"external_force\"> for a script to apply \
through xfrc_applied.";

/// Arguments of `rrs3 export-mjcf`.
#[derive(clap::Args)]
#[command(
    after_help = "Example: rrs3 export-mjcf --out rrs3.xml --z 0.9 --psi-x -10 --psi-y 15 --mode ooo"
)]
pub struct Args {
    /// Output MJCF file (written atomically).
    #[arg(long, value_name = "FILE.xml")]
    pub out: std::path::PathBuf,
    /// Keyframe: platform centre height O7z (m).
    #[arg(long, allow_hyphen_values = true, default_value_t = 0.9)]
    pub z: f64,
    /// Keyframe: platform rotation psi_x about x (deg).
    #[arg(long = "psi-x", allow_hyphen_values = true, default_value_t = -10.0)]
    pub psi_x: f64,
    /// Keyframe: platform rotation psi_y about y (deg).
    #[arg(long = "psi-y", allow_hyphen_values = true, default_value_t = 15.0)]
    pub psi_y: f64,
    /// Keyframe orientation by tilt instead of --psi-x/--psi-y: the platform normal's angle from the
    /// vertical (deg, in [0, 90)); needs --azimuth.
    #[arg(long, allow_hyphen_values = true, requires = "azimuth", conflicts_with_all = ["psi_x", "psi_y"])]
    pub tilt: Option<f64>,
    /// The direction the platform normal leans to, from the base x axis (deg); needs --tilt.
    #[arg(long, allow_hyphen_values = true, requires = "tilt")]
    pub azimuth: Option<f64>,
    /// Keyframe working mode: three letters, one per leg, 'o' elbow-out (sin(phi - theta)
    /// < 0) or 'i' elbow-in.
    #[arg(long, default_value = "ooo")]
    pub mode: WorkingMode,
    /// Simulation time step written to <option timestep> (s, in [1e-7, 1]).
    #[arg(long, default_value_t = MjcfOptions::default().timestep)]
    pub timestep: f64,
}

pub fn run(model: &Model, a: Args) -> Result<()> {
    let (psi_x, psi_y) =
        crate::common::psi_or_tilt(Some(a.psi_x), Some(a.psi_y), a.tilt, a.azimuth)?;
    let (psi_x, psi_y) = (psi_x.unwrap_or(a.psi_x), psi_y.unwrap_or(a.psi_y));
    crate::common::check_range("--timestep", Some(a.timestep), 1e-7, 1.0, "s")?;
    let pose = Pose::new(model, a.z, psi_x.to_radians(), psi_y.to_radians())?;
    let joints = inverse_kinematics_mode(model, &pose, a.mode)?;
    let defaults = MjcfOptions::default();
    let options = MjcfOptions {
        timestep: a.timestep,
        // The stiffest stabilisation MuJoCo accepts at this step (it raises smaller ones).
        constraint_timeconst: 2.0 * a.timestep,
        ..defaults
    };
    let xml = export_mjcf(model, &pose, &joints, &options)?;
    write_atomic(&a.out, xml.as_bytes())
        .with_context(|| format!("export-mjcf: {}", a.out.display()))?;
    println!(
        "wrote {} (MJCF; keyframe ik_pose, mode {}: {})",
        a.out.display(),
        joints.mode,
        pose_line(&pose)
    );
    Ok(())
}
