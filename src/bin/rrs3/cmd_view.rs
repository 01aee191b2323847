//! `rrs3 view`: the interactive 3-D view of the machine as one offline HTML file.

use std::path::PathBuf;

use anyhow::{bail, Context, Result};
use rrs3::kinematics::inverse::WorkingMode;
use rrs3::report::viewer::{viewer_page, ViewerData, MAX_FRAME_RATE_HZ, VIEWER_FRAME_RATE_HZ};
use rrs3::trajectory::Trajectory;
use rrs3::Model;

use crate::common::write_atomic;

/// Arguments of `rrs3 view`.
#[derive(clap::Args)]
#[command(after_help = "\
Example: rrs3 view --out out/view.html    (then open it in a browser)

One self-contained HTML file (script inline, nothing fetched): the base, legs and platform in
3-D, rotated by dragging and zoomed with the wheel; a time slider and a play button that
animate the trajectory at real speed; the eight working modes of the worked example pose
x = (0.9 m, -10 deg, 15 deg) and the assembly modes of its joint angles; a readout of the pose,
the joint angles and the torques.")]
pub struct Args {
    /// Trajectory file (TOML, SI units; see the README) [default: the embedded trajectory].
    #[arg(long, visible_alias = "file", value_name = "T.toml")]
    pub trajectory: Option<PathBuf>,
    /// Working mode of the trajectory: three letters, one per leg, 'o' elbow-out
    /// (sin(phi - theta) < 0) or 'i' elbow-in, e.g. ooo [default: the file's, else ooo].
    #[arg(long)]
    pub mode: Option<WorkingMode>,
    /// Frames per second of motion kept in the file (Hz, at most 100).
    #[arg(long, default_value_t = VIEWER_FRAME_RATE_HZ, value_name = "HZ")]
    pub rate: f64,
    /// Output HTML file (written atomically).
    #[arg(long, value_name = "FILE.html")]
    pub out: PathBuf,
}

pub fn run(model: &Model, a: Args) -> Result<()> {
    if !(a.rate.is_finite() && (1.0..=MAX_FRAME_RATE_HZ).contains(&a.rate)) {
        bail!(
            "--rate {}: must be a frame rate in Hz in [1, {MAX_FRAME_RATE_HZ}]",
            a.rate
        );
    }
    let ext = a
        .out
        .extension()
        .map(|e| e.to_string_lossy().to_lowercase());
    if !matches!(ext.as_deref(), Some("html" | "htm")) {
        bail!(
            "--out {}: the viewer is an HTML page; give a file name ending in .html",
            a.out.display()
        );
    }
    let traj = match &a.trajectory {
        Some(p) => Trajectory::from_file(p)?,
        None => Trajectory::default(),
    };
    let data = ViewerData::for_model(model, &traj, a.mode, a.rate)?;
    let html = viewer_page(model, &data);
    if let Some(dir) = a.out.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir)
            .with_context(|| format!("--out {}: cannot create the directory", a.out.display()))?;
    }
    write_atomic(&a.out, html.as_bytes()).with_context(|| format!("view: {}", a.out.display()))?;
    println!(
        "wrote {} ({} kB): {} frames at {} Hz of {}; {} working modes, {} assembly modes",
        a.out.display(),
        html.len().div_ceil(1024),
        data.frames.len(),
        data.frame_rate_hz,
        data.motion_title,
        data.working_modes.members.len(),
        data.assembly_modes.members.len()
    );
    Ok(())
}
