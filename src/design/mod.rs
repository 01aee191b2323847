//! Design: sweeps of the geometry over a design space, Pareto fronts of the objectives, and a
//! constrained optimisation of one objective (`rrs3 design`).
//!
//! # The design file (TOML, SI)
//!
//! ```toml
//! base = "iztech"              # or a model file (relative to the design file): what is scaled
//! best_by = "peak_torque"      # the objective that picks best.toml (optional with one objective)
//! [space]                      # free parameters [lo, hi] (m); the others stay as in base
//! base_radius = [0.35, 0.70]
//! platform_radius = [0.25, 0.60]
//! lower_link_length = [0.45, 0.90]
//! upper_link_length = [0.55, 1.00]
//! [scaling]                    # optional; these are the defaults
//! links = "length"             # "fixed" | "length"
//! platform = "area"            # "fixed" | "length" | "area"
//! [task]
//! heights = [0.80, 1.00]       # O7z range (m), checked at its ends and its middle
//! tilt = 0.35                  # optional: required tilt capacity at those heights (rad)
//! trajectory = "default"       # optional: "default" or a trajectory file; omitted: static grid
//! mode = "ooo"                 # optional: working mode (default: the trajectory's, else "ooo")
//! rate = 100                   # optional: trajectory sampling rate (Hz)
//! min_serial = 0.2             # optional: usable-pose thresholds
//! min_parallel = 0.05
//! [objectives]                 # "minimise" | "maximise" (also spelt with z)
//! peak_torque = "minimise"
//! moving_mass = "minimise"
//! tilt_capacity = "maximise"
//! [sweep]                      # optional
//! samples = 2000               # default 1000
//! seed = 1                     # default 0
//! [optimise]                   # optional: settings of --optimise
//! particles = 16               # particle swarm size
//! iterations = 30              # swarm iterations
//! polish_iterations = 60       # Nelder–Mead iterations
//! seed = 1                     # default: the sweep's seed
//! ```
//!
//! Unknown keys, wrong types, ranges with lo ≥ hi, non-finite numbers, lengths ≤ 0 and
//! objectives that the task does not measure are errors naming the file, the line and the key.
//! Free parameters are always ordered as in [`Parameter::ALL`], objectives and metric columns
//! as in [`Metric::ALL`], whatever the order in the file.
//!
//! # Scaling rules (documented contract)
//!
//! With s = l/l0 the ratio of a link's length to the base model's:
//! - `links = "length"`: m = m0·s, com distance d = d0·s, inertia I = I0·s³ (I ∝ m·l²);
//!   `"fixed"`: unchanged.
//!
//! With s = p/p0 the ratio of the platform radius to the base's:
//! - `platform = "area"`: m = m0·s², inertia I = I0·s⁴ (I ∝ m·p²); `"length"`: m = m0·s,
//!   I = I0·s³; `"fixed"`: unchanged. The platform's com offset is unchanged in every rule.
//!
//! The payload, the external load, gravity and the joint limits never scale.
//!
//! # Metrics
//!
//! - `moving_mass` (kg): 3·(m1 + m2) + mp + the payload's mass.
//! - `tilt_capacity` (rad, measured when the task gives `tilt`): the smallest tilt capacity
//!   of the three task heights, in the task's working mode and usable thresholds.
//! - `peak_torque` (N·m): max over actuators and samples of |τ_i|; `rms_torque` (N·m): max
//!   over actuators of the RMS of τ_i over time (trapezoidal, as `rrs3 trajectory` reports it).
//!   On a trajectory: the virtual-work torques at `rate` Hz. Without one: static torques
//!   (gravity, payload, external load) on the grid of the required workspace — the three
//!   heights × tilts 0, t/4, t/2, 3t/4, t (t the required tilt, 0 without one) × 24 azimuths
//!   15° apart (one pose for tilt 0) — RMS over the grid's poses.
//! - `peak_speed` (rad/s): max |θ̇_i|; `peak_power` (W): max |τ_i θ̇_i|; only on a trajectory.
//!
//! # Feasibility
//!
//! A design is feasible when its model is valid (it assembles), the zero-tilt pose is usable at
//! every task height, its tilt capacity reaches the required tilt there, and every pose of the
//! trajectory (sampled as `rrs3 trajectory` checks it) or of the static grid is usable. An
//! infeasible design stays in `designs.csv` with the first reason found.
//!
//! # Samples
//!
//! Sample k of a sweep is the point k of an Owen-scrambled Sobol sequence ([`sobol`]) seeded
//! by `seed`, mapped affinely onto the ranges: a function of (seed, k) alone, so a sweep split
//! into index ranges ([`evaluate::sweep`]) concatenates to the whole sweep bit for bit.

pub mod evaluate;
pub mod file;
pub mod optimise;
pub mod output;
pub mod pareto;
pub mod scaling;
pub mod sobol;
pub mod tilt;

use thiserror::Error;

pub use evaluate::{sweep, Evaluation, Evaluator};

/// The example design problem of the documentation and of `rrs3 bench` (TOML).
pub const EXAMPLE_DESIGN_TOML: &str = include_str!("example_design.toml");
pub use file::{Design, Motion, Task};

/// A design file that cannot be used.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum DesignError {
    /// The file could not be read.
    #[error("{source_name}: cannot read design file: {message}")]
    Io {
        /// File name.
        source_name: String,
        /// Operating-system message.
        message: String,
    },
    /// Malformed TOML, or a key unknown, missing or of the wrong type.
    #[error("{source_name}{}: {message}", line.map(|l| format!(", line {l}")).unwrap_or_default())]
    Parse {
        /// File name.
        source_name: String,
        /// 1-based line, when known.
        line: Option<usize>,
        /// What the parser found.
        message: String,
    },
    /// A value breaks a rule.
    #[error("{source_name}{}: {key}: {why}", line.map(|l| format!(", line {l}")).unwrap_or_default())]
    Invalid {
        /// File name.
        source_name: String,
        /// 1-based line, when known.
        line: Option<usize>,
        /// Dotted key, e.g. `space.base_radius`.
        key: String,
        /// The rule it breaks, with the numbers.
        why: String,
    },
}

/// A free geometric parameter of the design space.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Parameter {
    /// b, base circumradius (m).
    BaseRadius = 0,
    /// p, platform circumradius (m).
    PlatformRadius = 1,
    /// l1, lower link length (m).
    LowerLinkLength = 2,
    /// l2, upper link length (m).
    UpperLinkLength = 3,
}

impl Parameter {
    /// Every parameter, in the order of sample dimensions and CSV columns.
    pub const ALL: [Parameter; 4] = [
        Parameter::BaseRadius,
        Parameter::PlatformRadius,
        Parameter::LowerLinkLength,
        Parameter::UpperLinkLength,
    ];

    /// The key in `[space]`, the CSV column and the JSON key (as in the model's `[geometry]`).
    pub fn name(self) -> &'static str {
        match self {
            Parameter::BaseRadius => "base_radius",
            Parameter::PlatformRadius => "platform_radius",
            Parameter::LowerLinkLength => "lower_link_length",
            Parameter::UpperLinkLength => "upper_link_length",
        }
    }

    /// The parameter of a key.
    pub fn from_name(name: &str) -> Option<Parameter> {
        Parameter::ALL.into_iter().find(|p| p.name() == name)
    }

    /// Its value in `model` (m).
    pub fn of(self, model: &crate::Model) -> f64 {
        match self {
            Parameter::BaseRadius => model.b(),
            Parameter::PlatformRadius => model.p(),
            Parameter::LowerLinkLength => model.l1(),
            Parameter::UpperLinkLength => model.l2(),
        }
    }
}

/// A measured quality of a design.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Metric {
    /// Moving mass (kg).
    MovingMass = 0,
    /// Worst tilt capacity over the task heights (rad).
    TiltCapacity = 1,
    /// Peak |τ_i| (N·m).
    PeakTorque = 2,
    /// Largest per-actuator RMS torque (N·m).
    RmsTorque = 3,
    /// Peak |θ̇_i| (rad/s), trajectory only.
    PeakSpeed = 4,
    /// Peak |τ_i θ̇_i| (W), trajectory only.
    PeakPower = 5,
}

/// Number of metrics.
pub const METRIC_COUNT: usize = 6;

impl Metric {
    /// Every metric, in the order of CSV columns.
    pub const ALL: [Metric; METRIC_COUNT] = [
        Metric::MovingMass,
        Metric::TiltCapacity,
        Metric::PeakTorque,
        Metric::RmsTorque,
        Metric::PeakSpeed,
        Metric::PeakPower,
    ];

    /// The key in `[objectives]`, the CSV column and the JSON key.
    pub fn name(self) -> &'static str {
        match self {
            Metric::MovingMass => "moving_mass",
            Metric::TiltCapacity => "tilt_capacity",
            Metric::PeakTorque => "peak_torque",
            Metric::RmsTorque => "rms_torque",
            Metric::PeakSpeed => "peak_speed",
            Metric::PeakPower => "peak_power",
        }
    }

    /// The SI unit.
    pub fn unit(self) -> &'static str {
        match self {
            Metric::MovingMass => "kg",
            Metric::TiltCapacity => "rad",
            Metric::PeakTorque | Metric::RmsTorque => "N·m",
            Metric::PeakSpeed => "rad/s",
            Metric::PeakPower => "W",
        }
    }

    /// The metric of a key.
    pub fn from_name(name: &str) -> Option<Metric> {
        Metric::ALL.into_iter().find(|m| m.name() == name)
    }

    /// Whether `task` measures this metric.
    pub fn is_measured(self, task: &Task) -> bool {
        match self {
            Metric::MovingMass | Metric::PeakTorque | Metric::RmsTorque => true,
            Metric::TiltCapacity => task.tilt.is_some(),
            Metric::PeakSpeed | Metric::PeakPower => {
                matches!(task.motion, Motion::Trajectory { .. })
            }
        }
    }

    fn why_not_measured(self) -> &'static str {
        match self {
            Metric::TiltCapacity => "give task.tilt (0 for no requirement) to measure it",
            _ => "it needs a trajectory (task.trajectory)",
        }
    }
}

/// Whether an objective is minimised or maximised.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Sense {
    /// Smaller is better.
    Minimise,
    /// Larger is better.
    Maximise,
}

impl Sense {
    /// The value to minimise: `v` or −`v`.
    pub fn to_cost(self, v: f64) -> f64 {
        match self {
            Sense::Minimise => v,
            Sense::Maximise => -v,
        }
    }
    /// "minimise" or "maximise".
    pub fn name(self) -> &'static str {
        match self {
            Sense::Minimise => "minimise",
            Sense::Maximise => "maximise",
        }
    }
}
