//! What a sweep produces: the rows of `designs.csv` and `pareto.csv`, the best design, the
//! `--json` summary and the trajectory beside `best.toml` (SI throughout).
//!
//! CSV columns: `sample`, the free parameters (m) in [`Parameter::ALL`] order, every metric
//! the task measures in [`Metric::ALL`] order, `feasible` (`true`/`false`) and `reason`
//! (empty when feasible). A metric that is not defined for a row (a model that cannot be
//! built, a motion out of the workspace) is an empty cell, never NaN. Numbers are written
//! with the shortest text that reads back to the same f64.

use serde_json::{json, Map, Value};

use super::evaluate::Evaluation;
use super::file::{Design, Motion};
use super::pareto::pareto_front;
use super::{Metric, Sense};
use crate::trajectory::{Trajectory, Waypoint};

/// The header of `designs.csv` and `pareto.csv`.
pub fn csv_header(design: &Design) -> Vec<String> {
    let mut h = vec!["sample".to_string()];
    h.extend(design.space.iter().map(|(p, _)| p.name().to_string()));
    h.extend(
        design
            .measured_metrics()
            .iter()
            .map(|m| m.name().to_string()),
    );
    h.push("feasible".to_string());
    h.push("reason".to_string());
    h
}

/// The rows `rows` of `evaluations` as CSV text with [`csv_header`].
pub fn csv_text(
    design: &Design,
    evaluations: &[Evaluation],
    rows: impl IntoIterator<Item = usize>,
) -> String {
    let mut w = csv::Writer::from_writer(Vec::new());
    let metrics = design.measured_metrics();
    w.write_record(csv_header(design)).expect("in memory");
    for r in rows {
        let e = &evaluations[r];
        let mut rec: Vec<String> = vec![e.index.map(|k| k.to_string()).unwrap_or_default()];
        rec.extend(e.params.iter().map(|v| v.to_string()));
        rec.extend(
            metrics
                .iter()
                .map(|&m| e.metric(m).map(|v| v.to_string()).unwrap_or_default()),
        );
        rec.push(e.feasible.to_string());
        rec.push(e.reason.clone().unwrap_or_default());
        w.write_record(&rec).expect("in memory");
    }
    String::from_utf8(w.into_inner().expect("in memory")).expect("UTF-8")
}

/// Objective vector of an evaluation, every objective turned into one to minimise; `None`
/// when an objective is undefined.
pub fn costs(design: &Design, e: &Evaluation) -> Option<Vec<f64>> {
    design
        .objectives
        .iter()
        .map(|&(m, s)| e.metric(m).map(|v| s.to_cost(v)))
        .collect()
}

/// Positions (into `evaluations`) of the non-dominated feasible designs of every objective,
/// in order.
pub fn pareto_rows(design: &Design, evaluations: &[Evaluation]) -> Vec<usize> {
    let (rows, points): (Vec<usize>, Vec<Vec<f64>>) = evaluations
        .iter()
        .enumerate()
        .filter(|(_, e)| e.feasible)
        .filter_map(|(r, e)| costs(design, e).map(|c| (r, c)))
        .unzip();
    pareto_front(&points).into_iter().map(|i| rows[i]).collect()
}

/// Position of the best feasible design by `best_by` (the earliest of equal ones).
pub fn best_row(design: &Design, evaluations: &[Evaluation]) -> Option<usize> {
    let sense = design.sense_of(design.best_by).unwrap_or(Sense::Minimise);
    let mut best: Option<(usize, f64)> = None;
    for (r, e) in evaluations.iter().enumerate() {
        if !e.feasible {
            continue;
        }
        if let Some(v) = e.metric(design.best_by) {
            let c = sense.to_cost(v);
            if best.is_none_or(|(_, b)| c < b) {
                best = Some((r, c));
            }
        }
    }
    best.map(|(r, _)| r)
}

/// `{"params": {...}, "metrics": {...}}` of one evaluation (SI); undefined metrics are null.
pub fn evaluation_json(design: &Design, e: &Evaluation) -> Value {
    let params: Map<String, Value> = design
        .space
        .iter()
        .zip(&e.params)
        .map(|((p, _), v)| (p.name().to_string(), json!(v)))
        .collect();
    let metrics: Map<String, Value> = design
        .measured_metrics()
        .into_iter()
        .map(|m| {
            (
                m.name().to_string(),
                e.metric(m).map_or(Value::Null, |v| json!(v)),
            )
        })
        .collect();
    json!({"params": params, "metrics": metrics})
}

/// The `--json` summary: `{"evaluated", "feasible", "pareto": [...], "best": {...} | null}`.
pub fn summary_json(design: &Design, evaluations: &[Evaluation]) -> Value {
    let pareto: Vec<Value> = pareto_rows(design, evaluations)
        .into_iter()
        .map(|r| evaluation_json(design, &evaluations[r]))
        .collect();
    let best = best_row(design, evaluations)
        .map_or(Value::Null, |r| evaluation_json(design, &evaluations[r]));
    json!({
        "evaluated": evaluations.len(),
        "feasible": evaluations.iter().filter(|e| e.feasible).count(),
        "pareto": pareto,
        "best": best,
    })
}

/// Seconds per segment of the tour written for a task without a trajectory.
pub const TOUR_SEGMENT_S: f64 = 1.5;

/// The trajectory the metrics were measured on: the task's, or, for static torques, a slow
/// rest-to-rest tour of the required workspace (zero tilt at the three heights, then the
/// required tilt about both axes in both directions at the middle height).
pub fn task_trajectory(design: &Design) -> Trajectory {
    match &design.task.motion {
        Motion::Trajectory { trajectory, .. } => trajectory.clone(),
        Motion::StaticGrid => {
            let [lo, mid, hi] = design.task.check_heights();
            let tilt = design.task.tilt.unwrap_or(0.0);
            let mut poses = vec![
                [mid, 0.0, 0.0],
                [lo, 0.0, 0.0],
                [hi, 0.0, 0.0],
                [mid, 0.0, 0.0],
            ];
            if tilt > 0.0 {
                for (px, py) in [(tilt, 0.0), (-tilt, 0.0), (0.0, tilt), (0.0, -tilt)] {
                    poses.push([mid, px, py]);
                    poses.push([mid, 0.0, 0.0]);
                }
            }
            let waypoints = poses
                .iter()
                .enumerate()
                .map(|(k, x)| Waypoint::new(k as f64 * TOUR_SEGMENT_S, x[0], x[1], x[2]))
                .collect();
            Trajectory::new(waypoints, Some(design.task.mode))
                .expect("increasing times, finite values")
        }
    }
}

/// The list of `Metric` names for messages, e.g. "peak_torque, moving_mass".
pub fn metric_names(metrics: &[Metric]) -> String {
    metrics
        .iter()
        .map(|m| m.name())
        .collect::<Vec<_>>()
        .join(", ")
}
