//! `rrs3 identify`: the dynamic parameters of a machine from its measured angles and torques.

use std::path::PathBuf;

use anyhow::Result;
use rrs3::identification::base::BaseParameters;
use rrs3::identification::estimate::{identify, IdentifyOptions};
use rrs3::identification::measurements::Measurements;
use rrs3::kinematics::inverse::WorkingMode;
use rrs3::report::identification_report::write_identification_outputs;
use rrs3::Model;

use crate::common::print_json;

/// Arguments of `rrs3 identify`.
#[derive(clap::Args)]
#[command(after_help = "\
Example: rrs3 identify --model nominal.toml --data meas.csv --out out/identify

MEAS.csv has the columns t,theta1,theta2,theta3,tau1,tau2,tau3 (s, rad, N m; uniform or not).
The geometry comes from --model (the nominal model); the poses from forward kinematics, the
first in the assembly mode of --mode nearest the home pose, the others by continuity. Rates and
accelerations come from a zero-phase 4th-order Butterworth low-pass (run forward and backward)
and central differences; the same filter is applied to the torques and to the regressor, whose
rows are decimated to 2.5 x the cutoff. Rows of a drive slower than --min-speed are left out;
each drive's rows are weighted by its residual deviation, and the standard deviations account
for the correlation the filter gives the torque noise (white before filtering).
Writes identified.toml (a complete model), parameters.csv (name,expression,value,std,nominal),
torques and residuals (SVG + PNG) and identify.html.")]
pub struct Args {
    /// Measurements CSV: t,theta1,theta2,theta3,tau1,tau2,tau3 (SI).
    #[arg(long, value_name = "MEAS.csv")]
    pub data: PathBuf,
    /// Working mode of the legs.
    #[arg(long, default_value = "ooo")]
    pub mode: WorkingMode,
    /// Low-pass cutoff (Hz) [default: 4 x the frequency holding 99.9 % of the angles' power].
    #[arg(long, value_name = "HZ")]
    pub cutoff: Option<f64>,
    /// Leave out of the least squares the rows of drive i where the filtered joint speed
    /// |theta_dot_i| is below RAD_S (Coulomb friction is ill-defined near rest); 0 keeps every
    /// row [default: 5 % of the peak joint speed of the motion].
    #[arg(long, value_name = "RAD_S")]
    pub min_speed: Option<f64>,
    /// Output directory (created if needed).
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
    /// Print the result as JSON (SI units).
    #[arg(long)]
    pub json: bool,
}

pub fn run(model: &Model, a: Args) -> Result<()> {
    let source = a.data.display().to_string();
    let m = Measurements::from_file(&a.data)?;
    let options = IdentifyOptions {
        mode: a.mode,
        cutoff_hz: a.cutoff,
        min_speed: a.min_speed,
    };
    let id = identify(model, &m, &options, &source)?;
    let files = write_identification_outputs(&id, &a.out)?;
    if a.json {
        let base: Vec<serde_json::Value> = (0..id.base.len())
            .map(|k| {
                serde_json::json!({
                    "name": BaseParameters::name(k),
                    "value": id.values[k],
                    "std": id.std[k],
                    "nominal": id.nominal[k],
                })
            })
            .collect();
        return print_json(&serde_json::json!({
            "samples": id.samples,
            "condition_number": id.condition_number,
            "rms_residual_nm": id.rms_residual_nm,
            "base_parameters": base,
        }));
    }
    println!(
        "identified {} base parameters from {} samples ({} used, {} rows at joint speeds of at least {:.4e} rad/s; cutoff {:.4} Hz; condition number {:.4e})",
        id.base.len(),
        id.samples,
        id.used,
        id.rows,
        id.min_speed,
        id.cutoff_hz,
        id.condition_number
    );
    println!(
        "{:<5} {:>14} {:>11} {:>14}  expression",
        "name", "value", "std", "nominal"
    );
    for k in 0..id.base.len() {
        println!(
            "{:<5} {:>14.6} {:>11.3e} {:>14.6}  {}",
            BaseParameters::name(k),
            id.values[k],
            id.std[k],
            id.nominal[k],
            id.base.expression(k)
        );
    }
    println!(
        "RMS residual: {:.4}, {:.4}, {:.4} N m",
        id.rms_residual_nm[0], id.rms_residual_nm[1], id.rms_residual_nm[2]
    );
    if id.moved_sigma > 0.0 {
        println!(
            "note: no physically consistent model reproduces these values; identified.toml reproduces the nearest consistent ones, at a Mahalanobis distance of {:.3} standard deviations",
            id.moved_sigma
        );
    }
    if id.shrink > 0.0 {
        println!(
            "note: no physically consistent model reproduces these values; identified.toml reproduces them moved {:.1} % toward the nominal ones",
            100.0 * id.shrink
        );
    }
    println!("wrote {} files to {}", files.len(), a.out.display());
    Ok(())
}
