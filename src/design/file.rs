//! The design file (TOML, SI): parsing and validation. Every key is checked the way the model
//! file's are: unknown keys, wrong types, ranges with lo ≥ hi, non-finite values and
//! objectives that the task does not measure are reported as one line naming the file, the
//! line and the key. The format is described in [`crate::design`].

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde::Deserialize;
use toml::Spanned;

use super::{DesignError, Metric, Parameter, Sense};
use crate::kinematics::inverse::WorkingMode;
use crate::model::Model;
use crate::trajectory::{Trajectory, MIN_ELBOW_SINE, MIN_PARALLEL_MEASURE};

/// Largest number of sweep samples a file may ask for.
pub const MAX_SAMPLES: u64 = 100_000_000;
/// Largest required tilt (rad): 89°, where the tilt-capacity rays end.
pub const MAX_TILT: f64 = 89.0 * std::f64::consts::PI / 180.0;
/// Default sampling rate of the task trajectory (Hz).
pub const DEFAULT_RATE_HZ: f64 = 100.0;

/// How the masses of the leg links follow their lengths.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LinkScaling {
    /// Mass, centre of mass and inertia stay as in the base model.
    Fixed,
    /// m ∝ l, com distance ∝ l, inertia ∝ m·l² (a slender link of constant section).
    Length,
}

/// How the platform's mass follows its radius p.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PlatformScaling {
    /// Mass and inertia stay as in the base model.
    Fixed,
    /// m ∝ p (a rim or frame), inertia ∝ m·p².
    Length,
    /// m ∝ p² (a plate of constant thickness), inertia ∝ m·p².
    Area,
}

/// The mass-scaling rules of a design (see [`crate::design`] for the formulas).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Scaling {
    /// Rule of both leg links.
    pub links: LinkScaling,
    /// Rule of the platform (payload and external load never scale).
    pub platform: PlatformScaling,
}

/// The motion on which torques are measured.
#[derive(Debug, Clone, PartialEq)]
pub enum Motion {
    /// A trajectory: the embedded default one (`"default"`) or a file.
    Trajectory {
        /// `"default"` or the path as written in the design file.
        name: String,
        /// The trajectory.
        trajectory: Trajectory,
    },
    /// No trajectory: static torques on a grid of the required workspace.
    StaticGrid,
}

/// The task every design must fulfil.
#[derive(Debug, Clone, PartialEq)]
pub struct Task {
    /// [lo, hi] of the platform height O7z where the requirement must hold (m); it is
    /// checked at lo, (lo + hi)/2 and hi.
    pub heights: [f64; 2],
    /// Required tilt capacity at each of those heights (rad); `None` when the file gives no
    /// `tilt` (then only the zero-tilt pose must be usable there).
    pub tilt: Option<f64>,
    /// The motion of the torque metrics.
    pub motion: Motion,
    /// Working mode of the legs.
    pub mode: WorkingMode,
    /// Sampling rate of the trajectory (Hz).
    pub rate_hz: f64,
    /// Smallest usable serial measure min |sin(φ − θ)|.
    pub min_serial: f64,
    /// Smallest usable parallel measure.
    pub min_parallel: f64,
}

impl Task {
    /// The three heights where the requirement is checked: lo, middle, hi (m).
    pub fn check_heights(&self) -> [f64; 3] {
        let [lo, hi] = self.heights;
        [lo, 0.5 * (lo + hi), hi]
    }
}

/// Settings of `--optimise` (section `[optimise]`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OptimiseSettings {
    /// Particles of the swarm.
    pub particles: usize,
    /// Iterations of the swarm.
    pub iterations: u64,
    /// Iterations of the Nelder–Mead polish.
    pub polish_iterations: u64,
    /// Seed of the swarm's random numbers.
    pub seed: u64,
}

/// A validated design problem.
#[derive(Debug, Clone, PartialEq)]
pub struct Design {
    /// The file it came from (for messages).
    pub source: String,
    /// `"iztech"` or the base model's path as written.
    pub base_name: String,
    /// The model whose masses and other parameters are scaled.
    pub base: Model,
    /// The free parameters with their ranges [lo, hi] (m), in [`Parameter::ALL`] order; sample
    /// dimension j is the j-th of them.
    pub space: Vec<(Parameter, [f64; 2])>,
    /// Mass-scaling rules.
    pub scaling: Scaling,
    /// The task.
    pub task: Task,
    /// Objectives, in [`Metric::ALL`] order.
    pub objectives: Vec<(Metric, Sense)>,
    /// The objective that picks `best.toml`.
    pub best_by: Metric,
    /// Number of sweep samples.
    pub samples: u64,
    /// Seed of the scrambled Sobol sequence.
    pub seed: u64,
    /// Settings of the optimiser.
    pub optimise: OptimiseSettings,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct FileToml {
    base: Option<Spanned<String>>,
    best_by: Option<Spanned<String>>,
    space: Spanned<BTreeMap<String, Spanned<Vec<f64>>>>,
    scaling: Option<ScalingToml>,
    task: Spanned<TaskToml>,
    objectives: Spanned<BTreeMap<String, Spanned<String>>>,
    sweep: Option<SweepToml>,
    optimise: Option<OptimiseToml>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct ScalingToml {
    links: Option<Spanned<String>>,
    platform: Option<Spanned<String>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct TaskToml {
    heights: Spanned<Vec<f64>>,
    tilt: Option<Spanned<f64>>,
    trajectory: Option<Spanned<String>>,
    mode: Option<Spanned<String>>,
    rate: Option<Spanned<f64>>,
    min_serial: Option<Spanned<f64>>,
    min_parallel: Option<Spanned<f64>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct SweepToml {
    samples: Option<Spanned<i64>>,
    seed: Option<Spanned<i64>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct OptimiseToml {
    particles: Option<Spanned<i64>>,
    iterations: Option<Spanned<i64>>,
    polish_iterations: Option<Spanned<i64>>,
    seed: Option<Spanned<i64>>,
}

/// Parsing context: the file name, its text (for line numbers) and its directory.
struct Ctx<'a> {
    source: &'a str,
    text: &'a str,
    dir: PathBuf,
}

impl Ctx<'_> {
    fn line(&self, span: std::ops::Range<usize>) -> usize {
        self.text[..span.start.min(self.text.len())]
            .matches('\n')
            .count()
            + 1
    }
    fn bad<T>(
        &self,
        span: std::ops::Range<usize>,
        key: &str,
        why: String,
    ) -> Result<T, DesignError> {
        Err(DesignError::Invalid {
            source_name: self.source.to_string(),
            line: Some(self.line(span)),
            key: key.to_string(),
            why,
        })
    }
    fn finite(&self, v: &Spanned<f64>, key: &str) -> Result<f64, DesignError> {
        let x = *v.get_ref();
        if x.is_finite() {
            Ok(x)
        } else {
            self.bad(v.span(), key, format!("{x} is not a finite number"))
        }
    }
    fn count(&self, v: &Spanned<i64>, key: &str, lo: i64, hi: i64) -> Result<i64, DesignError> {
        let x = *v.get_ref();
        if (lo..=hi).contains(&x) {
            Ok(x)
        } else {
            self.bad(
                v.span(),
                key,
                format!("{x} must be an integer in [{lo}, {hi}]"),
            )
        }
    }
    fn range(
        &self,
        v: &Spanned<Vec<f64>>,
        key: &str,
        positive: bool,
    ) -> Result<[f64; 2], DesignError> {
        let r = v.get_ref();
        if r.len() != 2 {
            return self.bad(
                v.span(),
                key,
                format!(
                    "must be a range [lo, hi] of 2 numbers, found {} numbers",
                    r.len()
                ),
            );
        }
        let (lo, hi) = (r[0], r[1]);
        if !(lo.is_finite() && hi.is_finite()) {
            return self.bad(
                v.span(),
                key,
                format!("[{lo}, {hi}] has a value that is not a finite number"),
            );
        }
        if positive && lo <= 0.0 {
            return self.bad(
                v.span(),
                key,
                format!("lo = {lo} must be > 0 (a length in m)"),
            );
        }
        if lo >= hi {
            return self.bad(v.span(), key, format!("lo = {lo} must be < hi = {hi}"));
        }
        Ok([lo, hi])
    }
}

impl Design {
    /// Reads and validates a design file; relative `base` and `trajectory` paths are taken
    /// from the file's directory.
    pub fn from_file(path: &Path) -> Result<Design, DesignError> {
        let name = path.display().to_string();
        let text =
            crate::input_file::read_text(path, crate::input_file::DESIGN_LIMIT, "design file")
                .map_err(|e| DesignError::Io {
                    source_name: name.clone(),
                    message: e.reason(),
                })?;
        let dir = path.parent().map(Path::to_path_buf).unwrap_or_default();
        Design::from_toml_str(&text, &name, &dir)
    }

    /// Parses and validates a design from TOML text; `source` names it in messages and
    /// relative paths are taken from `dir`.
    pub fn from_toml_str(text: &str, source: &str, dir: &Path) -> Result<Design, DesignError> {
        let cx = Ctx {
            source,
            text,
            dir: dir.to_path_buf(),
        };
        let file: FileToml = toml::from_str(text).map_err(|e| {
            let line = e.span().map(|s| cx.line(s));
            let message = e.message().trim().replace('\n', " ");
            // Name the key: quote the offending line when it is a `key = value` line.
            let quoted = line
                .and_then(|l| text.lines().nth(l - 1))
                .map(str::trim)
                .filter(|t| t.contains('=') && t.len() <= 80);
            DesignError::Parse {
                source_name: source.to_string(),
                line,
                message: match quoted {
                    Some(t) => format!("`{t}`: {message}"),
                    None => message,
                },
            }
        })?;

        // Base model.
        let (base_name, base) = match &file.base {
            None => ("iztech".to_string(), Model::default()),
            Some(b) if b.get_ref() == "iztech" => ("iztech".to_string(), Model::default()),
            Some(b) => {
                let p = cx.dir.join(b.get_ref());
                let model = Model::from_file(&p).map_err(|e| DesignError::Invalid {
                    source_name: source.to_string(),
                    line: Some(cx.line(b.span())),
                    key: "base".to_string(),
                    why: e.to_string(),
                })?;
                (b.get_ref().clone(), model)
            }
        };

        // Free parameters.
        let mut space = Vec::new();
        for (key, value) in file.space.get_ref() {
            let Some(param) = Parameter::from_name(key) else {
                return cx.bad(
                    value.span(),
                    &format!("space.{key}"),
                    format!(
                        "unknown parameter; expected one of {}",
                        Parameter::ALL.map(|p| p.name()).join(", ")
                    ),
                );
            };
            let r = cx.range(value, &format!("space.{key}"), true)?;
            space.push((param, r));
        }
        if space.is_empty() {
            return cx.bad(
                file.space.span(),
                "space",
                "names no free parameter".to_string(),
            );
        }
        space.sort_by_key(|(p, _)| *p as usize);

        // Scaling.
        let scaling = {
            let s = file.scaling.as_ref();
            let links = match s.and_then(|s| s.links.as_ref()) {
                None => LinkScaling::Length,
                Some(v) => match v.get_ref().as_str() {
                    "fixed" => LinkScaling::Fixed,
                    "length" => LinkScaling::Length,
                    other => {
                        return cx.bad(
                            v.span(),
                            "scaling.links",
                            format!("'{other}' is not a rule; expected \"fixed\" or \"length\""),
                        )
                    }
                },
            };
            let platform = match s.and_then(|s| s.platform.as_ref()) {
                None => PlatformScaling::Area,
                Some(v) => match v.get_ref().as_str() {
                    "fixed" => PlatformScaling::Fixed,
                    "length" => PlatformScaling::Length,
                    "area" => PlatformScaling::Area,
                    other => {
                        return cx.bad(
                            v.span(),
                            "scaling.platform",
                            format!(
                            "'{other}' is not a rule; expected \"fixed\", \"length\" or \"area\""
                        ),
                        )
                    }
                },
            };
            Scaling { links, platform }
        };

        // Task.
        let t = file.task.get_ref();
        let heights = cx.range(&t.heights, "task.heights", false)?;
        let tilt = match &t.tilt {
            None => None,
            Some(v) => {
                let x = cx.finite(v, "task.tilt")?;
                if !(0.0..MAX_TILT).contains(&x) {
                    return cx.bad(
                        v.span(),
                        "task.tilt",
                        format!("{x} rad must be in [0, 89°) = [0, {MAX_TILT:.6}) rad"),
                    );
                }
                Some(x)
            }
        };
        let motion = match &t.trajectory {
            None => Motion::StaticGrid,
            Some(v) if v.get_ref() == "default" => Motion::Trajectory {
                name: "default".to_string(),
                trajectory: Trajectory::default(),
            },
            Some(v) => {
                let p = cx.dir.join(v.get_ref());
                let trajectory = Trajectory::from_file(&p).map_err(|e| DesignError::Invalid {
                    source_name: source.to_string(),
                    line: Some(cx.line(v.span())),
                    key: "task.trajectory".to_string(),
                    why: e.to_string(),
                })?;
                Motion::Trajectory {
                    name: v.get_ref().clone(),
                    trajectory,
                }
            }
        };
        let mode = match &t.mode {
            Some(v) => v
                .get_ref()
                .parse::<WorkingMode>()
                .or_else(|e| cx.bad(v.span(), "task.mode", e.to_string()))?,
            None => match &motion {
                Motion::Trajectory { trajectory, .. } => {
                    trajectory.mode().unwrap_or(WorkingMode::OOO)
                }
                Motion::StaticGrid => WorkingMode::OOO,
            },
        };
        let rate_hz = match &t.rate {
            None => DEFAULT_RATE_HZ,
            Some(v) => {
                let x = cx.finite(v, "task.rate")?;
                if !(x > 0.0 && x <= 1e5) {
                    return cx.bad(v.span(), "task.rate", format!("{x} Hz must be in (0, 1e5]"));
                }
                x
            }
        };
        let unit_interval =
            |v: &Option<Spanned<f64>>, key: &str, default: f64| -> Result<f64, DesignError> {
                match v {
                    None => Ok(default),
                    Some(v) => {
                        let x = cx.finite(v, key)?;
                        if (0.0..1.0).contains(&x) {
                            Ok(x)
                        } else {
                            cx.bad(v.span(), key, format!("{x} must be in [0, 1)"))
                        }
                    }
                }
            };
        let min_serial = unit_interval(&t.min_serial, "task.min_serial", MIN_ELBOW_SINE)?;
        let min_parallel =
            unit_interval(&t.min_parallel, "task.min_parallel", MIN_PARALLEL_MEASURE)?;
        let task = Task {
            heights,
            tilt,
            motion,
            mode,
            rate_hz,
            min_serial,
            min_parallel,
        };

        // Objectives.
        let mut objectives = Vec::new();
        for (key, value) in file.objectives.get_ref() {
            let Some(metric) = Metric::from_name(key) else {
                return cx.bad(
                    value.span(),
                    &format!("objectives.{key}"),
                    format!(
                        "unknown metric; expected one of {}",
                        Metric::ALL.map(|m| m.name()).join(", ")
                    ),
                );
            };
            let sense = match value.get_ref().as_str() {
                "minimise" | "minimize" => Sense::Minimise,
                "maximise" | "maximize" => Sense::Maximise,
                other => {
                    return cx.bad(
                        value.span(),
                        &format!("objectives.{key}"),
                        format!("'{other}' must be \"minimise\" or \"maximise\""),
                    )
                }
            };
            if !metric.is_measured(&task) {
                return cx.bad(
                    value.span(),
                    &format!("objectives.{key}"),
                    format!(
                        "{key} is not measured by this task: {}",
                        metric.why_not_measured()
                    ),
                );
            }
            objectives.push((metric, sense));
        }
        if objectives.is_empty() {
            return cx.bad(
                file.objectives.span(),
                "objectives",
                "names no objective".to_string(),
            );
        }
        objectives.sort_by_key(|(m, _)| *m as usize);
        let best_by = match &file.best_by {
            Some(v) => {
                let Some(m) = Metric::from_name(v.get_ref()) else {
                    return cx.bad(
                        v.span(),
                        "best_by",
                        format!(
                            "'{}' is not a metric; expected one of {}",
                            v.get_ref(),
                            Metric::ALL.map(|m| m.name()).join(", ")
                        ),
                    );
                };
                if !objectives.iter().any(|(o, _)| *o == m) {
                    return cx.bad(
                        v.span(),
                        "best_by",
                        format!("'{}' is not one of the objectives", v.get_ref()),
                    );
                }
                m
            }
            None if objectives.len() == 1 => objectives[0].0,
            None => {
                return Err(DesignError::Invalid {
                    source_name: source.to_string(),
                    line: None,
                    key: "best_by".to_string(),
                    why: "is missing: with several objectives, name the one that picks best.toml"
                        .to_string(),
                })
            }
        };

        // Sweep and optimiser.
        let sw = file.sweep.as_ref();
        let samples = match sw.and_then(|s| s.samples.as_ref()) {
            None => 1000,
            Some(v) => cx.count(v, "sweep.samples", 1, MAX_SAMPLES as i64)? as u64,
        };
        let seed = match sw.and_then(|s| s.seed.as_ref()) {
            None => 0,
            Some(v) => cx.count(v, "sweep.seed", 0, i64::MAX)? as u64,
        };
        let op = file.optimise.as_ref();
        let optimise = OptimiseSettings {
            particles: match op.and_then(|o| o.particles.as_ref()) {
                None => 16,
                Some(v) => cx.count(v, "optimise.particles", 2, 10_000)? as usize,
            },
            iterations: match op.and_then(|o| o.iterations.as_ref()) {
                None => 30,
                Some(v) => cx.count(v, "optimise.iterations", 0, 1_000_000)? as u64,
            },
            polish_iterations: match op.and_then(|o| o.polish_iterations.as_ref()) {
                None => 60,
                Some(v) => cx.count(v, "optimise.polish_iterations", 0, 1_000_000)? as u64,
            },
            seed: match op.and_then(|o| o.seed.as_ref()) {
                None => seed,
                Some(v) => cx.count(v, "optimise.seed", 0, i64::MAX)? as u64,
            },
        };

        Ok(Design {
            source: source.to_string(),
            base_name,
            base,
            space,
            scaling,
            task,
            objectives,
            best_by,
            samples,
            seed,
            optimise,
        })
    }

    /// The metrics measured for this design's task, in [`Metric::ALL`] order.
    pub fn measured_metrics(&self) -> Vec<Metric> {
        Metric::ALL
            .into_iter()
            .filter(|m| m.is_measured(&self.task))
            .collect()
    }

    /// The sense of `metric` if it is an objective.
    pub fn sense_of(&self, metric: Metric) -> Option<Sense> {
        self.objectives
            .iter()
            .find(|(m, _)| *m == metric)
            .map(|(_, s)| *s)
    }
}
