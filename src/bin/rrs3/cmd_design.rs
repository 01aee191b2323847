//! `rrs3 design`: sweep a design space, extract the Pareto front, write the best design as a
//! model file, and optionally optimise one objective.

use std::path::PathBuf;
use std::time::Instant;

use anyhow::{bail, Result};
use rrs3::atomic_file::OutputDir;
use rrs3::design::evaluate::{
    active_constraints, home_pose, sweep_with_progress, Evaluation, Evaluator,
};
use rrs3::design::optimise::{minimise, Trial};
use rrs3::design::output::{
    best_row, csv_text, evaluation_json, pareto_rows, summary_json, task_trajectory,
};
use rrs3::design::{Design, Metric, Sense};
use rrs3::report::design_figures::{write_design_report, DesignPage, SketchItem};
use rrs3::report::html::Table;
use rrs3::report::write_atomic;
use rrs3::Model;

/// Arguments of `rrs3 design`.
#[derive(clap::Args)]
#[command(after_help = "\
Example: rrs3 design --file design.toml --out out/design --optimise peak_torque

The design file (TOML, SI) names the base model, the free parameters and their ranges, the
mass-scaling rules, the task (heights, required tilt, trajectory), the objectives and the
sweep (see the README). Writes designs.csv (every sample: parameters, metrics, feasible,
reason), pareto.csv, best.toml (a model file for --model) with best_trajectory.toml, the
figures pareto, parameters and sketches (SVG and PNG) and design.html. With --optimise:
optimum.toml, optimise.csv and the convergence figure. The global --model is not used: the
design file names its base model.")]
pub struct Args {
    /// Design file (TOML, SI units).
    #[arg(long, value_name = "DESIGN.toml")]
    pub file: PathBuf,
    /// Output directory (created if needed).
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
    /// Optimise this metric (e.g. peak_torque) with the task as the constraint, seeded from
    /// the sweep's best.
    #[arg(long, value_name = "OBJECTIVE")]
    pub optimise: Option<String>,
    /// Print the summary as JSON (SI) on standard output.
    #[arg(long)]
    pub json: bool,
}

/// The optimiser's report.
struct OptimiseReport {
    metric: Metric,
    sense: Sense,
    evaluation: Evaluation,
    history: Vec<rrs3::design::optimise::HistoryPoint>,
    active: Vec<(String, f64, bool)>,
}

pub fn run(_model: &Model, a: Args) -> Result<()> {
    let design = Design::from_file(&a.file)?;
    // Check --optimise before the sweep.
    let optimise = match &a.optimise {
        None => None,
        Some(name) => {
            let Some(m) = Metric::from_name(name) else {
                bail!(
                    "--optimise {name}: not a metric; expected one of {}",
                    Metric::ALL.map(|m| m.name()).join(", ")
                );
            };
            if !m.is_measured(&design.task) {
                bail!(
                    "--optimise {name}: {name} is not measured by the task of {}",
                    design.source
                );
            }
            let sense = design.sense_of(m).unwrap_or(if m == Metric::TiltCapacity {
                Sense::Maximise
            } else {
                Sense::Minimise
            });
            Some((m, sense))
        }
    };

    // The folder is written as a whole: the earlier result or the complete new one. It is
    // checked before the sweep, so that a folder that cannot be written is refused at once.
    let out = OutputDir::begin(&a.out)?;

    let start = Instant::now();
    let bar = indicatif::ProgressBar::new(design.samples);
    bar.set_style(
        indicatif::ProgressStyle::with_template("design [{bar:40}] {pos}/{len} ({per_sec}, {eta})")
            .expect("valid template")
            .progress_chars("=> "),
    );
    let evaluations = sweep_with_progress(&design, 0..design.samples, &|n| bar.inc(n))?;
    bar.finish_and_clear();
    let seconds = start.elapsed().as_secs_f64();
    let pareto = pareto_rows(&design, &evaluations);
    let best = best_row(&design, &evaluations);
    let evaluator = Evaluator::new(&design);

    let optimum = match optimise {
        None => None,
        Some((metric, sense)) => Some(run_optimiser(&evaluator, &evaluations, metric, sense)?),
    };

    // Files, into the temporary folder (named by their final names).
    let mut files = Vec::new();
    let mut put = |name: &str, text: &str| -> Result<()> {
        let p = out.path().join(name);
        write_atomic(&p, text.as_bytes())?;
        files.push(out.final_name(&p));
        Ok(())
    };
    put(
        "designs.csv",
        &csv_text(&design, &evaluations, 0..evaluations.len()),
    )?;
    put(
        "pareto.csv",
        &csv_text(&design, &evaluations, pareto.iter().copied()),
    )?;
    let mut best_model = None;
    if let Some(r) = best {
        let e = &evaluations[r];
        let model = evaluator.model_of(&e.params)?;
        put(
            "best.toml",
            &model_file_text(
                &design,
                e,
                &model,
                &format!("the best design by {}", design.best_by.name()),
            ),
        )?;
        put("best_trajectory.toml", &task_trajectory(&design).to_toml())?;
        best_model = Some(model);
    }
    if let Some(o) = &optimum {
        let model = evaluator.model_of(&o.evaluation.params)?;
        if o.evaluation.feasible {
            put(
                "optimum.toml",
                &model_file_text(
                    &design,
                    &o.evaluation,
                    &model,
                    &format!("the optimum of {}", o.metric.name()),
                ),
            )?;
        }
        let mut text = String::from("evaluation,phase,objective,feasible,best\n");
        for h in &o.history {
            let sign = o.sense.to_cost(1.0);
            let v = |x: f64| {
                if x.is_finite() {
                    (sign * x).to_string()
                } else {
                    String::new()
                }
            };
            text.push_str(&format!(
                "{},{},{},{},{}\n",
                h.evaluation,
                h.phase,
                v(h.objective),
                h.feasible,
                v(h.best)
            ));
        }
        put("optimise.csv", &text)?;
    }

    // Sketches of up to four Pareto designs spread along the first objective.
    let mut sketch_rows: Vec<usize> = pareto.clone();
    let first = design.objectives[0].0;
    sketch_rows.sort_by(|&i, &j| {
        evaluations[i]
            .metric(first)
            .unwrap_or(0.0)
            .total_cmp(&evaluations[j].metric(first).unwrap_or(0.0))
    });
    let picks: Vec<usize> = if sketch_rows.len() <= 4 {
        sketch_rows.clone()
    } else {
        (0..4)
            .map(|k| sketch_rows[k * (sketch_rows.len() - 1) / 3])
            .collect()
    };
    let sketches: Vec<SketchItem> = picks
        .iter()
        .filter_map(|&r| {
            let e = &evaluations[r];
            let model = evaluator.model_of(&e.params).ok()?;
            let label = format!(
                "sample {}\n{}",
                e.index.unwrap_or(0),
                design
                    .objectives
                    .iter()
                    .map(|(m, _)| format!(
                        "{} = {:.4} {}",
                        m.name(),
                        e.metric(*m).unwrap_or(f64::NAN),
                        m.unit()
                    ))
                    .collect::<Vec<_>>()
                    .join("\n")
            );
            let home = home_pose(&model, &design);
            Some(SketchItem { label, model, home })
        })
        .collect();
    let table = optimum.as_ref().map(|o| optimum_table(&design, o));
    let page = DesignPage {
        design: &design,
        evaluations: &evaluations,
        pareto: &pareto,
        best,
        sketches: &sketches,
        optimum: optimum
            .as_ref()
            .zip(table)
            .map(|(o, t)| (o.metric, o.sense, o.history.as_slice(), t)),
        seconds,
    };
    for f in write_design_report(&page, out.path())? {
        files.push(out.final_name(&f));
    }
    out.commit()?;

    if a.json {
        let mut v = summary_json(&design, &evaluations);
        if let Some(o) = &optimum {
            let mut opt = evaluation_json(&design, &o.evaluation);
            opt["objective"] = serde_json::json!(o.metric.name());
            opt["feasible"] = serde_json::json!(o.evaluation.feasible);
            opt["evaluations"] = serde_json::json!(o.history.len());
            opt["active_constraints"] = serde_json::json!(o
                .active
                .iter()
                .filter(|(_, _, act)| *act)
                .map(|(n, _, _)| n.clone())
                .collect::<Vec<_>>());
            opt["margins"] = serde_json::Value::Object(
                o.active
                    .iter()
                    .map(|(n, m, _)| (n.clone(), serde_json::json!(m)))
                    .collect(),
            );
            v["optimum"] = opt;
        }
        return crate::common::print_json(&v);
    }
    let feasible = evaluations.iter().filter(|e| e.feasible).count();
    println!(
        "design {}: {} samples of {} free parameters evaluated in {:.2} s",
        design.source,
        evaluations.len(),
        design.space.len(),
        seconds
    );
    println!(
        "feasible: {feasible}; Pareto front: {} designs",
        pareto.len()
    );
    match best {
        Some(r) => {
            let e = &evaluations[r];
            println!(
                "best by {}: sample {}: {}",
                design.best_by.name(),
                e.index.unwrap_or(0),
                metric_line(&design, e)
            );
        }
        None => println!("no feasible design: best.toml not written"),
    }
    if let Some(o) = &optimum {
        let e = &o.evaluation;
        println!(
            "optimum of {} after {} evaluations ({}): {}",
            o.metric.name(),
            o.history.len(),
            if e.feasible { "feasible" } else { "infeasible" },
            metric_line(&design, e)
        );
        let params: Vec<String> = design
            .space
            .iter()
            .zip(&e.params)
            .map(|((p, _), v)| format!("{} = {v:.6} m", p.name()))
            .collect();
        println!("  {}", params.join(", "));
        let active: Vec<&str> = o
            .active
            .iter()
            .filter(|x| x.2)
            .map(|x| x.0.as_str())
            .collect();
        println!(
            "  active constraints: {}",
            if active.is_empty() {
                "none".to_string()
            } else {
                active.join(", ")
            }
        );
    }
    let _ = best_model;
    println!(
        "wrote {} files to {}; open {}",
        files.len(),
        a.out.display(),
        a.out.join("design.html").display()
    );
    Ok(())
}

fn metric_line(design: &Design, e: &Evaluation) -> String {
    design
        .measured_metrics()
        .iter()
        .map(|&m| match e.metric(m) {
            Some(v) => format!("{} = {v:.4} {}", m.name(), m.unit()),
            None => format!("{} = -", m.name()),
        })
        .collect::<Vec<_>>()
        .join(", ")
}

fn model_file_text(design: &Design, e: &Evaluation, model: &Model, what: &str) -> String {
    let sample = e
        .index
        .map_or("an optimiser point".to_string(), |k| format!("sample {k}"));
    format!(
        "# {what} of {} ({sample}), scaled from base {}: rrs3 design\n{}",
        design.source,
        design.base_name,
        model.to_toml()
    )
}

fn run_optimiser(
    evaluator: &Evaluator,
    sweep: &[Evaluation],
    metric: Metric,
    sense: Sense,
) -> Result<OptimiseReport> {
    let design = evaluator.design();
    let trial_of = |e: &Evaluation| Trial {
        objective: e.metric(metric).map_or(f64::NAN, |v| sense.to_cost(v)),
        violation: e.violation,
    };
    let mut ranked: Vec<(Vec<f64>, Trial)> = sweep
        .iter()
        .map(|e| (e.params.clone(), trial_of(e)))
        .collect();
    ranked.sort_by(|a, b| a.1.cost().total_cmp(&b.1.cost()));
    ranked.truncate(design.optimise.particles);
    let bounds: Vec<[f64; 2]> = design.space.iter().map(|(_, r)| *r).collect();
    let f = |x: &[f64]| trial_of(&evaluator.evaluate(x));
    let opt = minimise(&bounds, &f, &ranked, &design.optimise)
        .map_err(|e| anyhow::anyhow!("optimiser: {e}"))?;
    let evaluation = evaluator.evaluate(&opt.x);
    let active = active_constraints(design, &evaluation);
    Ok(OptimiseReport {
        metric,
        sense,
        evaluation,
        history: opt.history,
        active,
    })
}

fn optimum_table(design: &Design, o: &OptimiseReport) -> Table {
    let mut t = Table::new(&["quantity", "value"]).caption(&format!(
        "The optimum of {} ({} evaluations: particle swarm, then Nelder–Mead); margins of the constraints, active ones marked.",
        o.metric.name(),
        o.history.len()
    ));
    for ((p, _), v) in design.space.iter().zip(&o.evaluation.params) {
        t.push_row(&[format!("{} (m)", p.name()), format!("{v:.6}")]);
    }
    for m in design.measured_metrics() {
        t.push_row(&[
            format!("{} ({})", m.name(), m.unit()),
            o.evaluation
                .metric(m)
                .map_or(String::new(), |v| format!("{v:.6}")),
        ]);
    }
    for (name, margin, active) in &o.active {
        t.push_row(&[
            format!("margin: {name}"),
            format!("{margin:.3e}{}", if *active { " (active)" } else { "" }),
        ]);
    }
    t
}
