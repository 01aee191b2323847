//! `rrs3 paper`: the whole analysis of the model in one run (the main job).

use std::path::PathBuf;

use anyhow::Result;
use rrs3::report::paper::{write_paper, PaperOptions};
use rrs3::Model;

/// Arguments of `rrs3 paper`.
#[derive(clap::Args)]
#[command(after_help = "\
Example: rrs3 paper --out out/paper    (then open out/paper/report.html in a browser)

Runs inverse kinematics of the worked example (all 8 working modes), forward kinematics of its
joint angles (every assembly mode, drawn), the default trajectory with torques by virtual work
and by Lagrange's equations, the checks (method agreement, power balance), and the verification
against the independent multibody formulation; writes report.html (self-contained, readable
offline) with every CSV and figure (SVG and PNG) beside it.")]
pub struct Args {
    /// Output directory (created if needed).
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
    /// Sampling rate of the trajectory analysis (Hz).
    #[arg(long, default_value_t = 1000.0, value_name = "HZ")]
    pub rate: f64,
    /// Trajectory file to analyse (TOML, SI; see the README) [default: the embedded one, made
    /// for the default model's workspace].
    #[arg(long, value_name = "T.toml")]
    pub trajectory: Option<PathBuf>,
    /// MuJoCo cross-check summary (written by bash scripts/mujoco_check.sh [--model FILE]);
    /// shown only when it records this model. A FILE given here must exist and be JSON
    /// (an error otherwise); the default may be absent [default: $RRS3_MUJOCO_CHECK, else
    /// out/mujoco_check.json of the source tree rrs3 was built from].
    #[arg(long, value_name = "FILE")]
    pub mujoco: Option<PathBuf>,
}

pub fn run(model: &Model, a: Args) -> Result<()> {
    if !(a.rate.is_finite() && a.rate >= 10.0 && a.rate <= 1e5) {
        anyhow::bail!("--rate {}: must be a rate in Hz in [10, 1e5]", a.rate);
    }
    let mut opts = PaperOptions::new(&a.out);
    opts.rate_hz = a.rate;
    opts.mujoco_summary = a.mujoco;
    opts.trajectory = a
        .trajectory
        .as_deref()
        .map(rrs3::trajectory::Trajectory::from_file)
        .transpose()?;
    let started = std::time::Instant::now();
    let out = write_paper(model, &opts)?;
    for line in &out.headlines {
        println!("{line}");
    }
    println!(
        "wrote {} files to {} in {:.2} s; open {}",
        out.files.len(),
        a.out.display(),
        started.elapsed().as_secs_f64(),
        out.report.display()
    );
    Ok(())
}
