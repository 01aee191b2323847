//! Helpers shared by the subcommands: model loading, number parsing, output files.

use anyhow::{bail, Context, Result};
use rrs3::Model;
use std::path::Path;

/// The model named by --model, or the embedded default.
pub fn load_model(path: Option<&Path>) -> Result<Model> {
    match path {
        Some(p) => Ok(Model::from_file(p)?),
        None => Ok(Model::default()),
    }
}

/// Longest error line printed (characters); what it echoes of the input is cut.
const MAX_ERROR_LINE: usize = 400;

/// An error chain on one line: causes whose text the message already holds are left out,
/// control characters escaped, the whole cut to [`MAX_ERROR_LINE`] characters.
pub fn one_line(e: &anyhow::Error) -> String {
    let mut line = String::new();
    for c in e.chain() {
        let text = c.to_string().replace('\n', " ");
        if line.contains(&text) {
            continue;
        }
        if !line.is_empty() {
            line.push_str(": ");
        }
        line.push_str(&text);
    }
    cut(&line, MAX_ERROR_LINE)
}

/// Largest magnitude of a number in a comma-separated option (in its unit on the command
/// line: m, m/s, deg, deg/s, ...): beyond it the analysis overflows.
pub const MAX_OPTION_VALUE: f64 = 1e6;

/// Parses "a,b,c" into three finite numbers within ±[`MAX_OPTION_VALUE`]; `what` names the
/// option in errors.
pub fn parse_triple(text: &str, what: &str) -> Result<[f64; 3]> {
    let parts: Vec<&str> = text.split(',').map(str::trim).collect();
    if parts.len() != 3 {
        bail!(
            "{what}: expected three comma-separated numbers, got '{}'",
            cut(text, 60)
        );
    }
    let mut out = [0.0; 3];
    for (o, p) in out.iter_mut().zip(&parts) {
        *o = p
            .parse::<f64>()
            .ok()
            .filter(|v| v.is_finite())
            .with_context(|| format!("{what}: '{}' is not a finite number", cut(p, 40)))?;
        if o.abs() > MAX_OPTION_VALUE {
            bail!(
                "{what}: {} is outside the range [-{MAX_OPTION_VALUE:e}, {MAX_OPTION_VALUE:e}]",
                rrs3::error::num(*o)
            );
        }
    }
    Ok(out)
}

/// (ψx, ψy) in degrees from --psi-x/--psi-y, or from --tilt/--azimuth (degrees) when given:
/// w = (sin t cos a, sin t sin a, cos t) with zero torsion ([`rrs3::orientation`]).
pub fn psi_or_tilt(
    psi_x: Option<f64>,
    psi_y: Option<f64>,
    tilt: Option<f64>,
    azimuth: Option<f64>,
) -> Result<(Option<f64>, Option<f64>)> {
    match (tilt, azimuth) {
        (Some(t), Some(a)) => {
            if !(t.is_finite() && (0.0..90.0).contains(&t)) {
                bail!("--tilt {t}: must be a finite angle in [0, 90) degrees");
            }
            if !a.is_finite() {
                bail!("--azimuth {a}: not a finite number");
            }
            let (px, py) = rrs3::orientation::psi_of_tilt(t.to_radians(), a.to_radians());
            Ok((Some(px.to_degrees()), Some(py.to_degrees())))
        }
        (None, None) => Ok((psi_x, psi_y)),
        _ => bail!("--tilt and --azimuth go together"),
    }
}

/// Refuses an optional flag value outside [lo, hi] (`unit` is shown after the bounds).
pub fn check_range(flag: &str, value: Option<f64>, lo: f64, hi: f64, unit: &str) -> Result<()> {
    if let Some(v) = value {
        if !(v.is_finite() && v >= lo && v <= hi) {
            bail!(
                "{flag} {}: must be a number in [{lo}, {hi}] {unit}",
                rrs3::error::num(v)
            );
        }
    }
    Ok(())
}

/// Parses a seed: a whole number in 0..=2^64 − 1.
pub fn parse_seed(s: &str) -> std::result::Result<u64, String> {
    s.trim().parse::<u64>().map_err(|_| {
        format!(
            "'{}' must be a whole number from 0 to {}",
            cut(s, 40),
            u64::MAX
        )
    })
}

/// At most `max` characters of `text` (with "…" when cut), control characters escaped:
/// what an error message echoes of its input.
pub fn cut(text: &str, max: usize) -> String {
    let mut out = String::new();
    for (k, c) in text.chars().enumerate() {
        if k == max {
            out.push('…');
            break;
        }
        if c.is_control() {
            out.extend(c.escape_default());
        } else {
            out.push(c);
        }
    }
    out
}

/// Radians → degrees for a triple.
pub fn deg3(rad: [f64; 3]) -> [f64; 3] {
    rad.map(f64::to_degrees)
}

/// Formats numbers with a fixed number of decimals in columns of `width`.
pub fn cols(values: &[f64], width: usize, decimals: usize) -> String {
    values
        .iter()
        .map(|v| format!("{v:>width$.decimals$}"))
        .collect::<Vec<_>>()
        .join(" ")
}

/// Writes `bytes` to `path` atomically ([`rrs3::atomic_file::write_atomic`]): no
/// half-written file is ever left under the final name.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    Ok(rrs3::atomic_file::write_atomic(path, bytes)?)
}

/// Prints a JSON value on standard output.
pub fn print_json(value: &serde_json::Value) -> Result<()> {
    println!("{}", serde_json::to_string_pretty(value)?);
    Ok(())
}

/// The JSON form of a pose (SI): {"x","y","z","psi_x","psi_y","psi_z"}.
pub fn pose_json(pose: &rrs3::Pose) -> serde_json::Value {
    serde_json::json!({
        "x": pose.o7.x, "y": pose.o7.y, "z": pose.o7.z,
        "psi_x": pose.psi_x, "psi_y": pose.psi_y, "psi_z": pose.psi_z(),
    })
}

/// The terminal form of a pose: metres and degrees.
pub fn pose_line(pose: &rrs3::Pose) -> String {
    format!(
        "O7 = ({:.6}, {:.6}, {:.6}) m   psi = ({:.4}, {:.4}, {:.4}) deg",
        pose.o7.x,
        pose.o7.y,
        pose.o7.z,
        pose.psi_x.to_degrees(),
        pose.psi_y.to_degrees(),
        pose.psi_z().to_degrees()
    )
}
