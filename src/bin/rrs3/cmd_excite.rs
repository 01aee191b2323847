//! `rrs3 excite`: an optimal excitation trajectory for identification.

use std::path::PathBuf;

use anyhow::Result;
use rrs3::analysis::excitation::{excite, ExciteOptions};
use rrs3::kinematics::inverse::WorkingMode;
use rrs3::report::excitation_report::{summary, write_excitation_outputs};
use rrs3::Model;

use crate::common::{parse_seed, print_json};

/// Arguments of `rrs3 excite`.
#[derive(clap::Args)]
#[command(after_help = "\
Example: rrs3 excite --duration 20 --harmonics 5 --out out/excite

A finite Fourier series of O7z, psi_x, psi_y with K harmonics in the rest-to-rest path parameter
sigma = s(t/S) (zero velocity and acceleration at both ends), chosen to minimise the condition
number of the stacked base regressor while every pose stays reachable, |sin(phi - theta)| >= 0.2,
the parallel measure >= 0.05, inside [limits] and, with [actuator], within peak_torque and
max_speed. Writes excitation.toml (kind = \"fourier\", usable by rrs3 trajectory and rrs3
simulate), summary.txt and the figure motion (SVG + PNG).")]
pub struct Args {
    /// Duration S of the motion (s).
    #[arg(long, value_name = "S")]
    pub duration: f64,
    /// Harmonics K of the series.
    #[arg(long, default_value_t = 5, value_name = "K")]
    pub harmonics: usize,
    /// Working mode of the legs.
    #[arg(long, default_value = "ooo")]
    pub mode: WorkingMode,
    /// Seed of the start and of the search.
    #[arg(long, default_value = "1", value_parser = parse_seed)]
    pub seed: u64,
    /// Iterations of the particle swarm.
    #[arg(long, default_value_t = 40, value_parser = clap::value_parser!(u64).range(0..=10_000))]
    pub iterations: u64,
    /// Output directory (created if needed).
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
    /// Print the result as JSON (SI units).
    #[arg(long)]
    pub json: bool,
}

pub fn run(model: &Model, a: Args) -> Result<()> {
    let opts = ExciteOptions {
        mode: a.mode,
        duration: a.duration,
        harmonics: a.harmonics,
        seed: a.seed,
        iterations: a.iterations,
        ..ExciteOptions::default()
    };
    let ex = excite(model, &opts)?;
    let files = write_excitation_outputs(&ex, &a.out)?;
    if a.json {
        return print_json(&serde_json::json!({
            "duration_s": a.duration,
            "harmonics": a.harmonics,
            "base_parameters": ex.base.len(),
            "condition_number": ex.condition,
            "seed_condition_number": ex.seed_condition,
            "evaluations": ex.evaluations,
            "step": ex.step,
            "min_elbow_sine": ex.min_elbow_sine,
            "min_parallel": ex.min_parallel,
            "peak_torque_nm": ex.peak_torque,
            "peak_speed_rad_s": ex.peak_speed,
            "trajectory": a.out.join("excitation.toml").display().to_string(),
        }));
    }
    print!("{}", summary(&ex));
    println!("wrote {} files to {}", files.len(), a.out.display());
    Ok(())
}
