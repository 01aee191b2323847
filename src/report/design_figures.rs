//! Figures and the HTML page of a design sweep (`rrs3 design`): the Pareto front as pairwise
//! scatter plots of the objectives (infeasible designs in grey), every free parameter against
//! every objective, line sketches of a few Pareto designs at their home pose at one scale, and
//! the optimiser's convergence history.

use std::path::{Path, PathBuf};

use super::drawing::Sheet;
use super::html::{HtmlDocument, Table};
use super::plot::{Figure, Panel, Series};
use super::trajectory_files::{ensure_dir, save_figure};
use super::ReportError;
use crate::analysis::trajectory::configuration_at;
use crate::design::evaluate::Evaluation;
use crate::design::optimise::HistoryPoint;
use crate::design::{Design, Metric, Sense};
use crate::model::Model;

/// Palette index of infeasible designs (grey).
const GREY: usize = 7;

fn axis_label(m: Metric) -> String {
    format!("{} ({})", m.name(), m.unit())
}

fn split_points(
    evaluations: &[Evaluation],
    x: impl Fn(&Evaluation) -> Option<f64>,
    y: impl Fn(&Evaluation) -> Option<f64>,
    pareto: &[usize],
) -> [Vec<(f64, f64)>; 3] {
    let mut out = [Vec::new(), Vec::new(), Vec::new()];
    for (r, e) in evaluations.iter().enumerate() {
        if let (Some(a), Some(b)) = (x(e), y(e)) {
            let k = if !e.feasible {
                0
            } else if pareto.binary_search(&r).is_ok() {
                2
            } else {
                1
            };
            out[k].push((a, b));
        }
    }
    out
}

fn scatter(panel: Panel, pts: [Vec<(f64, f64)>; 3]) -> Panel {
    let [infeasible, feasible, front] = pts;
    panel
        .with(Series::new("infeasible", infeasible).markers().colour(GREY))
        .with(Series::new("feasible", feasible).markers().colour(0))
        .with(Series::new("Pareto", front).markers().colour(3))
}

/// The Pareto front: one scatter panel per pair of objectives (one objective: against the
/// sample index), infeasible designs in grey, the front in red.
pub fn pareto_figure(design: &Design, evaluations: &[Evaluation], pareto: &[usize]) -> Figure {
    let objectives: Vec<Metric> = design.objectives.iter().map(|(m, _)| *m).collect();
    let mut fig = Figure::new("Pareto front of the objectives");
    if objectives.len() == 1 {
        let m = objectives[0];
        let pts = split_points(
            evaluations,
            |e| e.index.map(|k| k as f64),
            |e| e.metric(m),
            pareto,
        );
        fig = fig.panel(scatter(Panel::new(m.name(), "sample", &axis_label(m)), pts));
    }
    for i in 0..objectives.len() {
        for j in i + 1..objectives.len() {
            let (a, b) = (objectives[i], objectives[j]);
            let pts = split_points(evaluations, |e| e.metric(a), |e| e.metric(b), pareto);
            fig = fig.panel(scatter(
                Panel::new(
                    &format!("{} vs {}", b.name(), a.name()),
                    &axis_label(a),
                    &axis_label(b),
                ),
                pts,
            ));
        }
    }
    let n = fig.panels().len();
    fig.columns(n.min(2)).size(1200, 420)
}

/// Every free parameter against every objective (rows: objectives, columns: parameters).
pub fn parameters_figure(design: &Design, evaluations: &[Evaluation], pareto: &[usize]) -> Figure {
    let mut fig = Figure::new("Free parameters against the objectives");
    for (m, _) in &design.objectives {
        for (j, (p, _)) in design.space.iter().enumerate() {
            let pts = split_points(evaluations, |e| Some(e.params[j]), |e| e.metric(*m), pareto);
            fig = fig.panel(scatter(
                Panel::new(
                    &format!("{} vs {}", m.name(), p.name()),
                    &format!("{} (m)", p.name()),
                    &axis_label(*m),
                ),
                pts,
            ));
        }
    }
    fig.columns(design.space.len().min(4))
        .size(300 * design.space.len().clamp(2, 4) as u32, 300)
}

/// The optimiser's history: every evaluation's objective (feasible ones) and the best so far.
pub fn convergence_figure(objective: Metric, sense: Sense, history: &[HistoryPoint]) -> Figure {
    let sign = match sense {
        Sense::Minimise => 1.0,
        Sense::Maximise => -1.0,
    };
    let mut panel = Panel::new("Convergence", "evaluation", &axis_label(objective));
    for (phase, colour) in [("swarm", 0), ("polish", 2)] {
        let pts: Vec<(f64, f64)> = history
            .iter()
            .filter(|h| h.phase == phase && h.feasible)
            .map(|h| (h.evaluation as f64, sign * h.objective))
            .collect();
        panel = panel.with(
            Series::new(&format!("{phase} evaluations"), pts)
                .markers()
                .colour(colour),
        );
    }
    let best: Vec<(f64, f64)> = history
        .iter()
        .filter(|h| h.best.is_finite())
        .map(|h| (h.evaluation as f64, sign * h.best))
        .collect();
    panel = panel.with(Series::new("best so far", best).colour(3));
    Figure::new(&format!("Optimisation of {}", objective.name())).panel(panel)
}

/// A design to sketch: its label, model and home pose x = (z, ψx, ψy).
pub struct SketchItem {
    /// Label (may have several lines).
    pub label: String,
    /// The design's model.
    pub model: Model,
    /// Home pose (m, rad, rad).
    pub home: [f64; 3],
}

/// Line sketches of designs at their home pose, at one scale.
pub fn sketches_sheet<'a>(
    items: &'a [SketchItem],
    mode: crate::state::WorkingMode,
) -> Result<Sheet<'a>, ReportError> {
    let first = items.first().ok_or_else(|| ReportError::BadInput {
        what: "design sketches".to_string(),
        why: "no design to draw".to_string(),
    })?;
    let mut sheet = Sheet::new(
        &first.model,
        "Pareto designs at their home pose (one scale)",
    )
    .columns(4.min(items.len()));
    for it in items {
        let x = nalgebra::Vector3::new(it.home[0], it.home[1], it.home[2]);
        let c = configuration_at(&it.model, &x, mode)
            .map_err(|e| ReportError::Analysis(e.to_string()))?;
        sheet = sheet.cell_of(&it.label, &it.model, c);
    }
    Ok(sheet)
}

/// What goes into `design.html` besides the figures made here.
pub struct DesignPage<'a> {
    /// The design.
    pub design: &'a Design,
    /// Every evaluation of the sweep.
    pub evaluations: &'a [Evaluation],
    /// Pareto rows.
    pub pareto: &'a [usize],
    /// Best row.
    pub best: Option<usize>,
    /// Sketches of some Pareto designs.
    pub sketches: &'a [SketchItem],
    /// The optimiser's report: objective, sense, history, a summary table.
    pub optimum: Option<(Metric, Sense, &'a [HistoryPoint], Table)>,
    /// Seconds the sweep took.
    pub seconds: f64,
}

/// Writes the figures (SVG + PNG) and `design.html` to `dir`; returns every file written.
pub fn write_design_report(page: &DesignPage, dir: &Path) -> Result<Vec<PathBuf>, ReportError> {
    ensure_dir(dir)?;
    let d = page.design;
    let mut files = Vec::new();
    let pareto_fig = pareto_figure(d, page.evaluations, page.pareto);
    let params_fig = parameters_figure(d, page.evaluations, page.pareto);
    save_figure(&pareto_fig, dir, "pareto", &mut files)?;
    save_figure(&params_fig, dir, "parameters", &mut files)?;
    let mut doc = HtmlDocument::new("rrs3 design sweep");
    doc.subtitle(&format!(
        "{}: {} designs evaluated in {:.1} s, {} feasible, {} on the Pareto front",
        d.source,
        page.evaluations.len(),
        page.seconds,
        page.evaluations.iter().filter(|e| e.feasible).count(),
        page.pareto.len()
    ));
    doc.section("Design problem");
    let mut items: Vec<String> = d
        .space
        .iter()
        .map(|(p, [lo, hi])| format!("{} in [{lo}, {hi}] m", p.name()))
        .collect();
    items.push(format!(
        "task: heights [{}, {}] m, required tilt {}, {}, mode {}",
        d.task.heights[0],
        d.task.heights[1],
        d.task.tilt.map_or("none".to_string(), |t| format!(
            "{t} rad ({:.2} deg)",
            t.to_degrees()
        )),
        match &d.task.motion {
            crate::design::Motion::Trajectory { name, .. } =>
                format!("trajectory {name} at {} Hz", d.task.rate_hz),
            crate::design::Motion::StaticGrid =>
                "static torques on the required workspace".to_string(),
        },
        d.task.mode
    ));
    items.push(format!(
        "objectives: {}; best by {}",
        d.objectives
            .iter()
            .map(|(m, s)| format!("{} {}", s.name(), m.name()))
            .collect::<Vec<_>>()
            .join(", "),
        d.best_by.name()
    ));
    items.push(format!(
        "{} scrambled Sobol samples, seed {}",
        d.samples, d.seed
    ));
    doc.list(&items);

    doc.section("Pareto front");
    doc.figure_svg(&pareto_fig.to_svg_string()?, "Pairwise objectives: infeasible designs in grey, feasible in blue, the Pareto front in red.");
    doc.figure_svg(
        &params_fig.to_svg_string()?,
        "Each free parameter against each objective.",
    );
    let metrics = d.measured_metrics();
    let mut header: Vec<String> = vec!["sample".to_string()];
    header.extend(d.space.iter().map(|(p, _)| format!("{} (m)", p.name())));
    header.extend(
        metrics
            .iter()
            .map(|m| format!("{} ({})", m.name(), m.unit())),
    );
    let hdr: Vec<&str> = header.iter().map(String::as_str).collect();
    let mut table = Table::new(&hdr).caption("The Pareto designs (pareto.csv has every digit).");
    for &r in page.pareto.iter().take(40) {
        let e = &page.evaluations[r];
        let mut row = vec![e.index.map(|k| k.to_string()).unwrap_or_default()];
        row.extend(e.params.iter().map(|v| format!("{v:.4}")));
        row.extend(
            metrics
                .iter()
                .map(|&m| e.metric(m).map_or(String::new(), |v| format!("{v:.4}"))),
        );
        table.push_row(&row);
    }
    doc.table(&table);
    if !page.sketches.is_empty() {
        let sheet = sketches_sheet(page.sketches, d.task.mode)?;
        let stem = dir.join("sketches");
        sheet.save_svg(&stem.with_extension("svg"))?;
        sheet.save_png(&stem.with_extension("png"))?;
        files.push(stem.with_extension("svg"));
        files.push(stem.with_extension("png"));
        doc.figure_svg(
            &sheet.to_svg_string()?,
            "Some Pareto designs at their home pose, drawn at one scale.",
        );
    }
    doc.section("Best design");
    match page.best {
        Some(r) => {
            let e = &page.evaluations[r];
            doc.paragraph(&format!(
                "Best feasible design by {}: sample {}; best.toml is its model file, best_trajectory.toml the motion its metrics were measured on.",
                d.best_by.name(),
                e.index.map(|k| k.to_string()).unwrap_or_default()
            ));
            let mut t = Table::new(&["quantity", "value"]);
            for (j, (p, _)) in d.space.iter().enumerate() {
                t.push_row(&[format!("{} (m)", p.name()), format!("{:.6}", e.params[j])]);
            }
            for &m in &metrics {
                t.push_row(&[
                    format!("{} ({})", m.name(), m.unit()),
                    e.metric(m).map_or(String::new(), |v| format!("{v:.6}")),
                ]);
            }
            doc.table(&t);
        }
        None => {
            doc.paragraph("No design of the sweep is feasible: best.toml was not written.");
        }
    }
    if let Some((m, s, history, table)) = &page.optimum {
        doc.section("Optimisation");
        let fig = convergence_figure(*m, *s, history);
        save_figure(&fig, dir, "convergence", &mut files)?;
        doc.figure_svg(
            &fig.to_svg_string()?,
            "Every feasible evaluation of the swarm and of the polish, and the best so far.",
        );
        doc.table(table);
    }
    doc.footer("rrs3 design: SI units in every file; designs.csv lists every sample with its reason when infeasible.");
    let html = dir.join("design.html");
    doc.save(&html)?;
    files.push(html);
    Ok(files)
}
