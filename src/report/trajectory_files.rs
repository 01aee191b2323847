//! Output sets written to a directory: the analysed trajectory (`rrs3 trajectory`) — samples
//! CSV, actuator summary, plots and key frames. Every file is written atomically.

use std::path::{Path, PathBuf};

use super::drawing::trajectory_sheet;
use super::plot::Figure;
use super::trajectory_figures::{
    actuator_csv, drives_csv, joints_figure, platform_figure, power_figure, singularity_figure,
    torque_speed_figure, torques_figure,
};
use super::{check_finite_csv, write_atomic, ReportError};
use crate::analysis::trajectory::{KeyFrames, TrajectoryAnalysis};
use crate::atomic_file::OutputDir;
use crate::state::WorkingMode;
use crate::trajectory::samples::{write_csv, Sample};
use crate::trajectory::sizing::sizing_csv;
use crate::trajectory::Trajectory;
use crate::Model;

/// What [`write_trajectory_outputs`] produced.
#[derive(Debug, Clone)]
pub struct TrajectoryOutputs {
    /// The analysed samples.
    pub samples: Vec<Sample>,
    /// The drive sizing (`[actuator]` models only).
    pub sizing: Option<[crate::trajectory::sizing::DriveSizing; 3]>,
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

/// Validates, samples and analyses `trajectory` at `rate_hz`, and writes the folder `dir`
/// as a whole ([`OutputDir`]: an earlier rrs3 result there is replaced, anything else
/// refused): `trajectory.csv` (every sample), `actuators.csv` (summary), the figures
/// `platform`, `joints`, `torques`, `power`, `singularity` (SVG + PNG) and `keyframes`; with
/// an `[actuator]` section also `drives.csv` (motor side), `sizing.csv` and the figure
/// `torque_speed`.
pub fn write_trajectory_outputs(
    model: &Model,
    trajectory: &Trajectory,
    mode: WorkingMode,
    rate_hz: f64,
    dir: &Path,
) -> Result<TrajectoryOutputs, ReportError> {
    let out = OutputDir::begin(dir)?;
    let mut outputs = write_trajectory_files(model, trajectory, mode, rate_hz, out.path())?;
    for f in &mut outputs.files {
        *f = out.final_name(f);
    }
    out.commit()?;
    Ok(outputs)
}

/// [`write_trajectory_outputs`] into an existing folder `dir`, file by file (each atomic).
pub fn write_trajectory_files(
    model: &Model,
    trajectory: &Trajectory,
    mode: WorkingMode,
    rate_hz: f64,
    dir: &Path,
) -> Result<TrajectoryOutputs, ReportError> {
    let TrajectoryAnalysis { samples, sizing } =
        TrajectoryAnalysis::of(model, trajectory, mode, rate_hz)
            .map_err(|e| ReportError::Analysis(e.to_string()))?;
    let csv_text = write_csv(&samples);
    check_finite_csv(&csv_text, "trajectory.csv")?;
    let summary_text = actuator_csv(&samples);
    check_finite_csv(&summary_text, "actuators.csv")?;
    ensure_dir(dir)?;
    let mut files = Vec::new();
    let csv = dir.join("trajectory.csv");
    write_atomic(&csv, csv_text.as_bytes())?;
    files.push(csv);
    let summary = dir.join("actuators.csv");
    write_atomic(&summary, summary_text.as_bytes())?;
    files.push(summary);
    for (fig, stem) in [
        (platform_figure(&samples), "platform"),
        (joints_figure(&samples), "joints"),
        (torques_figure(&samples), "torques"),
        (
            power_figure(&samples, model.external_force(), model.actuator()),
            "power",
        ),
        (singularity_figure(&samples), "singularity"),
    ] {
        save_figure(&fig, dir, stem, &mut files)?;
    }
    if let (Some(a), Some(sizing)) = (model.actuator(), &sizing) {
        // The drives: motor side per sample, the sizing and the torque–speed plane.
        for (name, text) in [
            ("drives.csv", drives_csv(a, &samples)),
            ("sizing.csv", sizing_csv(sizing)),
        ] {
            check_finite_csv(&text, name)?;
            let path = dir.join(name);
            write_atomic(&path, text.as_bytes())?;
            files.push(path);
        }
        save_figure(
            &torque_speed_figure(a, &samples),
            dir,
            "torque_speed",
            &mut files,
        )?;
    }
    let frames =
        KeyFrames::of(model, trajectory, mode).map_err(|e| ReportError::Analysis(e.to_string()))?;
    let sheet = trajectory_sheet(model, &frames, "Key frames of the trajectory").columns(4);
    let stem = dir.join("keyframes");
    sheet.save_svg(&stem.with_extension("svg"))?;
    sheet.save_png(&stem.with_extension("png"))?;
    files.push(stem.with_extension("svg"));
    files.push(stem.with_extension("png"));
    Ok(TrajectoryOutputs {
        samples,
        sizing,
        files,
    })
}
