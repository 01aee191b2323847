//! Figures of the forward-dynamics studies ([`crate::simulate::tracking`]) and of single runs, as
//! [`Figure`]s for SVG/PNG files and HTML reports. Positions in m (errors of closed-loop
//! runs in mm), angles in degrees, torques in N·m, time in s.

use super::plot::{Figure, Panel, Series};
use crate::simulate::run::SimRun;
use crate::simulate::tracking::{ControlStudy, OpenLoopStudy};

fn times(run: &SimRun) -> Vec<f64> {
    run.samples.iter().map(|s| s.t).collect()
}

fn error_of(run: &SimRun, i: usize, scale: f64, abs: bool) -> Vec<f64> {
    run.samples
        .iter()
        .map(|s| {
            let e = s.error()[i] * scale;
            if abs {
                e.abs()
            } else {
                e
            }
        })
        .collect()
}

const DEG: f64 = 180.0 / std::f64::consts::PI;

/// The open-loop study: errors of the piecewise replays (restarted at every waypoint) on both
/// engines, the single run from the start, and the growth of a perturbation along the
/// reference. Errors on logarithmic axes.
pub fn tracking_figure(study: &OpenLoopStudy) -> Figure {
    let r = &study.reduced;
    let t = times(r);
    let mut z = Panel::new(
        "Height error, replay restarted at every waypoint",
        "t (s)",
        "|O7z − O7z,d| (m)",
    )
    .log_y()
    .with(Series::from_xy("reduced model", &t, &error_of(r, 0, 1.0, true)).colour(0));
    let mut psi = Panel::new(
        "Tilt error, replay restarted at every waypoint",
        "t (s)",
        "|ψ − ψd| (°)",
    )
    .log_y()
    .with(Series::from_xy("ψx reduced", &t, &error_of(r, 1, DEG, true)).colour(0))
    .with(Series::from_xy("ψy reduced", &t, &error_of(r, 2, DEG, true)).colour(1));
    if let Some(m) = &study.multibody {
        let tm = times(m);
        z = z.with(
            Series::from_xy("multibody", &tm, &error_of(m, 0, 1.0, true))
                .colour(3)
                .dashed(),
        );
        psi = psi
            .with(
                Series::from_xy("ψx multibody", &tm, &error_of(m, 1, DEG, true))
                    .colour(3)
                    .dashed(),
            )
            .with(
                Series::from_xy("ψy multibody", &tm, &error_of(m, 2, DEG, true))
                    .colour(4)
                    .dashed(),
            );
    }
    let c = &study.continuous;
    let tc = times(c);
    let single = Panel::new(
        "Single replay from t = 0, no restarts",
        "t (s)",
        "error (m; ° for ψ)",
    )
    .log_y()
    .x_range(
        r.samples.first().map_or(0.0, |s| s.t),
        t.last().copied().unwrap_or(1.0),
    )
    .with(Series::from_xy("|O7z − O7z,d| (m)", &tc, &error_of(c, 0, 1.0, true)).colour(0))
    .with(Series::from_xy("|ψx − ψx,d| (°)", &tc, &error_of(c, 1, DEG, true)).colour(1))
    .with(Series::from_xy("|ψy − ψy,d| (°)", &tc, &error_of(c, 2, DEG, true)).colour(2));
    let growth = Panel::new(
        "Open-loop growth of a small perturbation along the reference",
        "t (s)",
        "log₁₀ amplification",
    )
    .series_points("log₁₀ A(t)", study.growth.clone());
    Figure::new("Open-loop replay of the inverse-dynamics torques")
        .columns(2)
        .panel(z)
        .panel(psi)
        .panel(single)
        .panel(growth)
}

/// "what" alone for a single run, "label: what" when runs are compared.
fn panel_title(label: &str, what: &str, many: bool) -> String {
    if many {
        format!("{label}: {what}")
    } else {
        what.to_string()
    }
}

/// Tracking errors (O7z in mm, ψx and ψy in degrees) of runs, one pair of panels per run
/// (side by side when there are several, each titled with its label).
pub fn error_figure(title: &str, runs: &[(&str, &SimRun)]) -> Figure {
    let many = runs.len() > 1;
    let mut fig = Figure::new(title).columns(runs.len().clamp(1, 2));
    let mut z_panels = Vec::new();
    let mut psi_panels = Vec::new();
    for (label, run) in runs {
        let t = times(run);
        z_panels.push(
            Panel::new(
                &panel_title(label, "height error", many),
                "t (s)",
                "O7z − O7z,d (mm)",
            )
            .series("O7z", &t, &error_of(run, 0, 1e3, false)),
        );
        psi_panels.push(
            Panel::new(
                &panel_title(label, "tilt errors", many),
                "t (s)",
                "ψ − ψd (°)",
            )
            .series("ψx", &t, &error_of(run, 1, DEG, false))
            .series("ψy", &t, &error_of(run, 2, DEG, false)),
        );
    }
    for p in z_panels.into_iter().chain(psi_panels) {
        fig = fig.panel(p);
    }
    fig
}

/// Actuator torques of runs, one panel per run; ± the limit as dashed lines if given (N·m).
pub fn torque_figure(title: &str, runs: &[(&str, &SimRun)], limit: Option<f64>) -> Figure {
    let many = runs.len() > 1;
    let mut fig = Figure::new(title).columns(runs.len().clamp(1, 2));
    for (label, run) in runs {
        let t = times(run);
        let mut p = Panel::new(
            &panel_title(label, "actuator torques", many),
            "t (s)",
            "τ (N·m)",
        );
        for i in 0..3 {
            let tau: Vec<f64> = run.samples.iter().map(|s| s.tau[i]).collect();
            p = p.with(Series::from_xy(&format!("τ{}", i + 1), &t, &tau).colour(i));
        }
        if let (Some(l), Some(t0), Some(t1)) = (limit, t.first(), t.last()) {
            p = p
                .with(
                    Series::new("limit", vec![(*t0, l), (*t1, l)])
                        .colour(7)
                        .dashed(),
                )
                .with(
                    Series::new("−limit", vec![(*t0, -l), (*t1, -l)])
                        .colour(7)
                        .dashed(),
                );
        }
        fig = fig.panel(p);
    }
    fig
}

/// The control study: tracking errors and torques of computed-torque and PD control, side by
/// side (two figures).
pub fn control_figures(study: &ControlStudy) -> Vec<Figure> {
    let o = &study.options;
    let mut conditions = Vec::new();
    if o.payload_error != 0.0 {
        conditions.push(format!(
            "payload mass {:+.0} % in the controller",
            100.0 * o.payload_error
        ));
    }
    if let Some(l) = o.torque_limit {
        conditions.push(format!("|τ| ≤ {l} N·m"));
    }
    if o.noise != crate::simulate::run::NoiseStd::NONE {
        conditions.push("sensor noise".to_string());
    }
    let suffix = if conditions.is_empty() {
        String::new()
    } else {
        format!(" ({})", conditions.join(", "))
    };
    let runs = [
        ("Computed torque", &study.computed_torque),
        ("PD", &study.pd),
    ];
    vec![
        error_figure(&format!("Tracking error under control{suffix}"), &runs),
        torque_figure(
            &format!("Actuator torques under control{suffix}"),
            &runs,
            o.torque_limit,
        ),
    ]
}
