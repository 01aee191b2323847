//! The outputs of `rrs3 excite`: the trajectory file (`kind = "fourier"`), the figure of the
//! motion and a summary. Written as a whole folder ([`OutputDir`]).

use std::path::{Path, PathBuf};

use super::plot::{Figure, Panel};
use super::trajectory_files::save_figure;
use super::{write_atomic, ReportError};
use crate::analysis::excitation::Excitation;
use crate::atomic_file::OutputDir;

/// Points of the figure of the motion.
const FIGURE_POINTS: usize = 1000;

/// The motion of the task coordinates of the optimised excitation against the seeded start:
/// O7z (m), ψx and ψy (°) over time (s).
pub fn motion_figure(ex: &Excitation) -> Figure {
    let traj = &ex.trajectory;
    let seed = &ex.seed_trajectory;
    let (t0, d) = (traj.start_time(), traj.duration());
    let t: Vec<f64> = (0..=FIGURE_POINTS)
        .map(|k| t0 + d * k as f64 / FIGURE_POINTS as f64)
        .collect();
    let mut fig = Figure::new(&format!(
        "Excitation trajectory (condition number {:.4e}, seeded start {:.4e})",
        ex.condition, ex.seed_condition
    ));
    for (j, (name, unit, scale)) in [
        ("O7z", "O7z (m)", 1.0),
        ("psi_x", "psi_x (deg)", 1f64.to_degrees()),
        ("psi_y", "psi_y (deg)", 1f64.to_degrees()),
    ]
    .into_iter()
    .enumerate()
    {
        let opt: Vec<f64> = t.iter().map(|&s| traj.eval(s).x[j] * scale).collect();
        let start: Vec<f64> = t.iter().map(|&s| seed.eval(s).x[j] * scale).collect();
        fig = fig.panel(
            Panel::new(name, "t (s)", unit)
                .series("optimised", &t, &opt)
                .dashed("seeded start", &t, &start),
        );
    }
    fig
}

/// The summary lines printed by `rrs3 excite` and written to `summary.txt`.
pub fn summary(ex: &Excitation) -> String {
    let f = ex
        .trajectory
        .fourier_series()
        .expect("an excitation is a Fourier series");
    let mut s = format!(
        "excitation: {} harmonics over {} s, {} base parameters\n",
        f.harmonics(),
        f.duration,
        ex.base.len()
    );
    s.push_str(&format!(
        "condition number: {:.4e} (seeded start {:.4e}), {} evaluations, step {:.4}\n",
        ex.condition, ex.seed_condition, ex.evaluations, ex.step
    ));
    s.push_str(&format!(
        "min |sin(phi - theta)| {:.4}, min parallel measure {:.4}\n",
        ex.min_elbow_sine, ex.min_parallel
    ));
    s.push_str(&format!(
        "peak |tau| {:.3}, {:.3}, {:.3} N m; peak |theta_dot| {:.4}, {:.4}, {:.4} rad/s\n",
        ex.peak_torque[0],
        ex.peak_torque[1],
        ex.peak_torque[2],
        ex.peak_speed[0],
        ex.peak_speed[1],
        ex.peak_speed[2]
    ));
    s
}

/// Writes the folder `dir` as a whole ([`OutputDir`]: an earlier rrs3 result there is
/// replaced, anything else refused): `excitation.toml` (the trajectory), `summary.txt` and
/// the figure `motion` (SVG + PNG); returns the files written.
pub fn write_excitation_outputs(ex: &Excitation, dir: &Path) -> Result<Vec<PathBuf>, ReportError> {
    let out = OutputDir::begin(dir)?;
    let mut files = Vec::new();
    for (name, text) in [
        ("excitation.toml", ex.trajectory.to_toml()),
        ("summary.txt", summary(ex)),
    ] {
        let path = out.path().join(name);
        write_atomic(&path, text.as_bytes())?;
        files.push(path);
    }
    save_figure(&motion_figure(ex), out.path(), "motion", &mut files)?;
    for f in &mut files {
        *f = out.final_name(f);
    }
    out.commit()?;
    Ok(files)
}
