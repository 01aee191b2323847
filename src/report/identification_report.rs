//! The outputs of `rrs3 identify`: the identified model, the parameter table, figures of
//! measured against predicted torques and of the residuals, and an HTML page. Every file is
//! written atomically.

use std::path::{Path, PathBuf};

use super::html::{HtmlDocument, Table};
use super::plot::{Figure, Panel};
use super::trajectory_files::save_figure;
use super::{write_atomic, ReportError};
use crate::atomic_file::OutputDir;
use crate::identification::base::BaseParameters;
use crate::identification::estimate::Identification;

/// `parameters.csv`: `name,expression,value,std,nominal` (one row per base parameter; SI
/// units of the expression's standard parameters).
pub fn parameters_csv(id: &Identification) -> String {
    let mut s = String::from("name,expression,value,std,nominal\n");
    for k in 0..id.base.len() {
        s.push_str(&format!(
            "{},{},{:e},{:e},{:e}\n",
            BaseParameters::name(k),
            id.base.expression(k),
            id.values[k],
            id.std[k],
            id.nominal[k]
        ));
    }
    s
}

/// Measured (filtered) against predicted torques, one panel per actuator.
pub fn torques_figure(id: &Identification) -> Figure {
    let mut fig = Figure::new("Measured (filtered) and predicted actuator torques");
    for i in 0..3 {
        let m: Vec<f64> = id.measured.iter().map(|v| v[i]).collect();
        let p: Vec<f64> = id.predicted.iter().map(|v| v[i]).collect();
        fig = fig.panel(
            Panel::new(&format!("actuator {}", i + 1), "t (s)", "tau (N m)")
                .series("measured", &id.t, &m)
                .dashed("identified", &id.t, &p),
        );
    }
    fig
}

/// Residuals (measured − predicted), one panel per actuator.
pub fn residuals_figure(id: &Identification) -> Figure {
    let mut fig = Figure::new("Torque residuals, measured minus identified");
    for i in 0..3 {
        let r: Vec<f64> = id
            .measured
            .iter()
            .zip(&id.predicted)
            .map(|(m, p)| m[i] - p[i])
            .collect();
        fig = fig.panel(
            Panel::new(&format!("actuator {}", i + 1), "t (s)", "residual (N m)")
                .series("residual", &id.t, &r),
        );
    }
    fig
}

/// Writes the folder `dir` as a whole ([`OutputDir`]: an earlier rrs3 result there is
/// replaced, anything else refused): `identified.toml`, `parameters.csv`, `torques` and
/// `residuals` (SVG + PNG) and `identify.html`; returns the files written.
pub fn write_identification_outputs(
    id: &Identification,
    dir: &Path,
) -> Result<Vec<PathBuf>, ReportError> {
    let out = OutputDir::begin(dir)?;
    let mut files = write_identification_files(id, out.path())?;
    for f in &mut files {
        *f = out.final_name(f);
    }
    out.commit()?;
    Ok(files)
}

/// [`write_identification_outputs`] into an existing folder `dir`, file by file (each atomic).
pub fn write_identification_files(
    id: &Identification,
    dir: &Path,
) -> Result<Vec<PathBuf>, ReportError> {
    let mut files = Vec::new();
    let toml = format!(
        "# Identified by rrs3 identify from {} samples (cutoff {:.4} Hz, condition number {:.4e}).\n{}",
        id.samples,
        id.cutoff_hz,
        id.condition_number,
        id.model.to_toml()
    );
    for (name, text) in [
        ("identified.toml", toml),
        ("parameters.csv", parameters_csv(id)),
    ] {
        let path = dir.join(name);
        write_atomic(&path, text.as_bytes())?;
        files.push(path);
    }
    let torques = torques_figure(id);
    let residuals = residuals_figure(id);
    save_figure(&torques, dir, "torques", &mut files)?;
    save_figure(&residuals, dir, "residuals", &mut files)?;

    let mut doc = HtmlDocument::new("rrs3 identify: dynamic parameters from measurements");
    doc.subtitle(&format!(
        "{} samples, {} used by the least squares; low-pass cutoff {:.4} Hz; condition number {:.4e}",
        id.samples, id.used, id.cutoff_hz, id.condition_number
    ));
    doc.section("Base parameters");
    doc.paragraph(
        "Each base parameter is the combination of standard parameters that the torques determine \
         (m: mass, h: first moment, J: inertia about the joint axis or, for the platform with its \
         payload (p), about O7 in uvw; Ja = N² J_m, b viscous, fc Coulomb friction of the drives). \
         Standard deviations are those of the weighted least squares.",
    );
    let mut table = Table::new(&["name", "expression", "identified", "std", "nominal"]);
    for k in 0..id.base.len() {
        table.push_row(&[
            BaseParameters::name(k),
            id.base.expression(k),
            format!("{:.6}", id.values[k]),
            format!("{:.3e}", id.std[k]),
            format!("{:.6}", id.nominal[k]),
        ]);
    }
    doc.table(&table);
    doc.paragraph(&format!(
        "RMS residual per actuator: {:.4}, {:.4}, {:.4} N·m.",
        id.rms_residual_nm[0], id.rms_residual_nm[1], id.rms_residual_nm[2]
    ));
    doc.section("Torques");
    doc.figure_svg(
        &torques.to_svg_string()?,
        "Measured (filtered) and identified torques.",
    );
    doc.figure_svg(&residuals.to_svg_string()?, "Residuals.");
    doc.section("Identified model");
    if id.moved_sigma > 0.0 {
        doc.paragraph(&format!("The identified base parameters admit no physically consistent model: the model reproduces the nearest consistent ones, at a Mahalanobis distance of {:.3} standard deviations.", id.moved_sigma));
    }
    if id.shrink > 0.0 {
        doc.paragraph(&format!("The identified base parameters admit no physically consistent model: the model reproduces them moved by {:.1} % toward the nominal ones.", 100.0 * id.shrink));
    }
    if id.merged_payload {
        doc.paragraph("The platform and the payload were merged: the identified body minus the nominal payload is not a rigid body.");
    }
    doc.pre(&id.model.to_toml());
    let html = dir.join("identify.html");
    doc.save(&html)?;
    files.push(html);
    Ok(files)
}
