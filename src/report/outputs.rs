//! Output sets written to a directory: the analysed trajectory (`rrs3 trajectory`) — samples
//! CSV, actuator summary, plots and key frames. Every file is written atomically.

use std::path::{Path, PathBuf};

use super::drawing::trajectory_sheet;
use super::figures::{
    actuator_csv, joints_figure, platform_figure, power_figure, singularity_figure, torques_figure,
};
use super::plot::Figure;
use super::{write_atomic, ReportError};
use crate::kinematics::inverse::WorkingMode;
use crate::trajectory::samples::{sample_trajectory, write_csv, Sample};
use crate::trajectory::{validate, Trajectory};
use crate::Model;

/// What [`write_trajectory_outputs`] produced.
#[derive(Debug, Clone)]
pub struct TrajectoryOutputs {
    /// The analysed samples.
    pub samples: Vec<Sample>,
    /// Every file written.
    pub files: Vec<PathBuf>,
}

/// Creates `dir` if needed.
pub fn ensure_dir(dir: &Path) -> Result<(), ReportError> {
    std::fs::create_dir_all(dir).map_err(|e| ReportError::Io {
        path: dir.display().to_string(),
        message: e.to_string(),
    })
}

/// Saves a figure as `stem.svg` and `stem.png` in `dir`, appending both paths to `files`.
pub fn save_figure(
    fig: &Figure,
    dir: &Path,
    stem: &str,
    files: &mut Vec<PathBuf>,
) -> Result<(), ReportError> {
    let path = dir.join(stem);
    fig.save_both(&path)?;
    files.push(path.with_extension("svg"));
    files.push(path.with_extension("png"));
    Ok(())
}

/// Validates, samples and analyses `trajectory` at `rate_hz`, and writes to `dir`:
/// `trajectory.csv` (every sample), `actuators.csv` (summary), the figures
/// `platform`, `joints`, `torques`, `power`, `singularity` (SVG + PNG) and `keyframes`.
pub fn write_trajectory_outputs(
    model: &Model,
    trajectory: &Trajectory,
    mode: WorkingMode,
    rate_hz: f64,
    dir: &Path,
) -> Result<TrajectoryOutputs, ReportError> {
    validate(model, trajectory, mode, (1.0 / rate_hz).min(1e-3))
        .map_err(|e| ReportError::Analysis(e.to_string()))?;
    let samples = sample_trajectory(model, trajectory, mode, rate_hz)
        .map_err(|e| ReportError::Analysis(e.to_string()))?;
    ensure_dir(dir)?;
    let mut files = Vec::new();
    let csv = dir.join("trajectory.csv");
    write_atomic(&csv, write_csv(&samples).as_bytes())?;
    files.push(csv);
    let summary = dir.join("actuators.csv");
    write_atomic(&summary, actuator_csv(&samples).as_bytes())?;
    files.push(summary);
    for (fig, stem) in [
        (platform_figure(&samples), "platform"),
        (joints_figure(&samples), "joints"),
        (torques_figure(&samples), "torques"),
        (power_figure(&samples, model.external_force()), "power"),
        (singularity_figure(&samples), "singularity"),
    ] {
        save_figure(&fig, dir, stem, &mut files)?;
    }
    let sheet = trajectory_sheet(model, trajectory, mode, "Key frames of the trajectory")
        .map_err(|e| ReportError::Analysis(e.to_string()))?
        .columns(4);
    let stem = dir.join("keyframes");
    sheet.save_svg(&stem.with_extension("svg"))?;
    sheet.save_png(&stem.with_extension("png"))?;
    files.push(stem.with_extension("svg"));
    files.push(stem.with_extension("png"));
    Ok(TrajectoryOutputs { samples, files })
}
