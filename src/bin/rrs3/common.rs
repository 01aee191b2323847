//! Helpers shared by the subcommands: model loading, number parsing, output files.

use anyhow::{bail, Context, Result};
use rrs3::Model;
use std::io::Write;
use std::path::Path;

/// The model named by --model, or the embedded default.
pub fn load_model(path: Option<&Path>) -> Result<Model> {
    match path {
        Some(p) => Ok(Model::from_file(p)?),
        None => Ok(Model::default()),
    }
}

/// An error chain on one line.
pub fn one_line(e: &anyhow::Error) -> String {
    let parts: Vec<String> = e
        .chain()
        .map(|c| c.to_string().replace('\n', " "))
        .collect();
    parts.join(": ")
}

/// Parses "a,b,c" into three finite numbers; `what` names the option in errors.
pub fn parse_triple(text: &str, what: &str) -> Result<[f64; 3]> {
    let parts: Vec<&str> = text.split(',').map(str::trim).collect();
    if parts.len() != 3 {
        bail!("{what}: expected three comma-separated numbers, got '{text}'");
    }
    let mut out = [0.0; 3];
    for (o, p) in out.iter_mut().zip(&parts) {
        *o = p
            .parse::<f64>()
            .ok()
            .filter(|v| v.is_finite())
            .with_context(|| format!("{what}: '{p}' is not a finite number"))?;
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

/// Writes `bytes` to `path` atomically: a temporary file beside it, then a rename, so that
/// no half-written file is ever left under the final name.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    let dir = path
        .parent()
        .filter(|d| !d.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    let name = path
        .file_name()
        .with_context(|| format!("{}: not a file name", path.display()))?
        .to_string_lossy()
        .to_string();
    let tmp = dir.join(format!(".{name}.{}.tmp", std::process::id()));
    let result = (|| -> Result<()> {
        let mut f = std::fs::File::create(&tmp)
            .with_context(|| format!("{}: cannot create file", tmp.display()))?;
        f.write_all(bytes)
            .and_then(|_| f.sync_all())
            .with_context(|| format!("{}: cannot write file", tmp.display()))?;
        std::fs::rename(&tmp, path).with_context(|| {
            format!(
                "{}: cannot move the finished file into place",
                path.display()
            )
        })
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result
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
        "psi_x": pose.psi_x, "psi_y": pose.psi_y, "psi_z": pose.psi_z,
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
        pose.psi_z.to_degrees()
    )
}
