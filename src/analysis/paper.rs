//! What `rrs3 paper` and `rrs3 view` show besides the trajectory: the inverse kinematics of the
//! worked example with its singularity measures, the forward kinematics of its joint angles,
//! the static torques of every working and assembly mode, and the forward-dynamics studies.
//! The reports (`crate::report::paper`, `crate::report::viewer`) render these structs.

use nalgebra::Vector3;

use crate::analysis::Method;
use crate::kinematics::forward::{forward_kinematics, FkSolution, FkSolutions};
use crate::kinematics::inverse::inverse_kinematics;
use crate::kinematics::singularity::{singularity_measures, SingularityMeasures};
use crate::simulate::run::SimError;
use crate::simulate::tracking::{
    control, open_loop, ControlOptions, ControlStudy, OpenLoopOptions, OpenLoopStudy,
};
use crate::state::{Configuration, JointConfiguration, TaskState, WorkingMode};
use crate::trajectory::Trajectory;
use crate::{KinematicsError, Model, Pose};

/// The worked example of SPEC §3.1: x = (0.900 m, −10°, 15°).
pub const EXAMPLE_X: [f64; 3] = [
    0.9,
    -10.0 * std::f64::consts::PI / 180.0,
    15.0 * std::f64::consts::PI / 180.0,
];

/// The inverse kinematics of one pose: all eight working modes with their singularity
/// measures.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WorkedExample {
    /// The full platform pose of x.
    pub pose: Pose,
    /// Each working mode (in the order of [`WorkingMode::all`]) and its singularity measures.
    pub modes: [(JointConfiguration, SingularityMeasures); 8],
}

impl WorkedExample {
    /// The working modes of x = (O7z, ψx, ψy) (m, rad, rad).
    pub fn of(model: &Model, x: [f64; 3]) -> Result<WorkedExample, KinematicsError> {
        let pose = Pose::new(model, x[0], x[1], x[2])?;
        let sols = inverse_kinematics(model, &pose)?.configurations();
        Ok(WorkedExample {
            pose,
            modes: sols.map(|s| (s, singularity_measures(model, &pose, &s))),
        })
    }

    /// The active joint angles θ (rad) of working mode `mode` (zero if it is not among the
    /// solutions).
    pub fn theta_of(&self, mode: WorkingMode) -> [f64; 3] {
        self.modes
            .iter()
            .find(|(s, _)| s.mode == mode)
            .map_or([0.0; 3], |(s, _)| s.theta)
    }

    /// The configuration of each working mode.
    pub fn configurations(&self) -> impl Iterator<Item = Configuration> + '_ {
        self.modes
            .iter()
            .map(|(s, _)| Configuration::new(*s, self.pose))
    }
}

/// The forward kinematics of one set of active joint angles: every real assembly mode.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AssemblyModes {
    /// The active joint angles θ (rad).
    pub theta: [f64; 3],
    /// Every real assembly mode, with its residual, multiplicity and singular flag.
    pub solutions: FkSolutions,
}

impl AssemblyModes {
    /// The assembly modes of θ (rad).
    pub fn of(model: &Model, theta: &[f64; 3]) -> Result<AssemblyModes, KinematicsError> {
        Ok(AssemblyModes {
            theta: *theta,
            solutions: forward_kinematics(model, theta)?,
        })
    }

    /// The largest residual over the modes (m²).
    pub fn worst_residual(&self) -> f64 {
        self.solutions
            .iter()
            .map(|s| s.residual)
            .fold(0.0, f64::max)
    }
}

/// The static (holding) torques τ (N·m) at rest at x in working mode `mode`, by virtual work;
/// `None` where they do not exist (a singular state).
pub fn static_torque(model: &Model, x: Vector3<f64>, mode: WorkingMode) -> Option<[f64; 3]> {
    Method::VirtualWork
        .inverse_dynamics(model, &TaskState::at_rest(x, mode))
        .ok()
        .map(Into::into)
}

/// The working modes of a pose and the assembly modes of the joint angles of one of them,
/// each with its static torques at rest: what the 3-D viewer switches between.
#[derive(Debug, Clone, PartialEq)]
pub struct ModeSets {
    /// The pose x = (O7z, ψx, ψy) (m, rad, rad).
    pub x: [f64; 3],
    /// Its full platform pose.
    pub pose: Pose,
    /// Each working mode with its static torques (N·m), when they exist.
    pub working: Vec<(JointConfiguration, Option<[f64; 3]>)>,
    /// The θ (rad) of the chosen working mode (of the first solution if it is not there).
    pub theta: [f64; 3],
    /// Each assembly mode of θ with its static torques (N·m), when its legs have a mode and
    /// the torques exist.
    pub assembly: Vec<(FkSolution, Option<[f64; 3]>)>,
}

impl ModeSets {
    /// The mode sets of x and the assembly modes of the θ of working mode `mode`.
    pub fn of(model: &Model, x: [f64; 3], mode: WorkingMode) -> Result<ModeSets, KinematicsError> {
        let pose = Pose::new(model, x[0], x[1], x[2])?;
        let ik = inverse_kinematics(model, &pose)?.configurations();
        let xv = Vector3::from(x);
        let working = ik
            .iter()
            .map(|s| (*s, static_torque(model, xv, s.mode)))
            .collect();
        let theta = ik
            .iter()
            .find(|s| s.mode == mode)
            .map_or(ik[0].theta, |s| s.theta);
        let fk = forward_kinematics(model, &theta)?;
        let assembly = fk
            .iter()
            .map(|s| {
                (
                    *s,
                    s.mode.and_then(|m| static_torque(model, s.pose.task(), m)),
                )
            })
            .collect();
        Ok(ModeSets {
            x,
            pose,
            working,
            theta,
            assembly,
        })
    }

    /// The pose whose modes the viewer of `trajectory` shows: the worked example
    /// [`EXAMPLE_X`] when the model reaches it, else the trajectory's first waypoint.
    pub fn pose_for(model: &Model, trajectory: &Trajectory) -> [f64; 3] {
        let example_fits = Pose::new(model, EXAMPLE_X[0], EXAMPLE_X[1], EXAMPLE_X[2])
            .ok()
            .and_then(|p| inverse_kinematics(model, &p).ok())
            .is_some();
        if example_fits {
            EXAMPLE_X
        } else {
            trajectory.waypoints()[0].x.into()
        }
    }
}

/// The forward-dynamics studies of the paper: the open-loop replay of the inverse-dynamics
/// torques, closed-loop tracking with the exact model and, with a payload, with a payload
/// mass error of +20 %.
#[derive(Debug, Clone)]
pub struct SimulationStudies {
    /// The open-loop replay ([`open_loop`] with the default options).
    pub open_loop: OpenLoopStudy,
    /// Computed torque and PD with the exact model.
    pub nominal: ControlStudy,
    /// The same with the controller's payload mass 20 % high (models with a payload only).
    pub mismatched: Option<ControlStudy>,
}

impl SimulationStudies {
    /// The payload-mass error of [`SimulationStudies::mismatched`] (fraction).
    pub const PAYLOAD_ERROR: f64 = 0.2;

    /// Runs the open-loop replay only.
    pub fn open_loop(
        model: &Model,
        trajectory: &Trajectory,
        mode: WorkingMode,
    ) -> Result<OpenLoopStudy, SimError> {
        open_loop(model, trajectory, mode, &OpenLoopOptions::default())
    }

    /// Runs the control studies: nominal, and mismatched when the model has a payload.
    pub fn control(
        model: &Model,
        trajectory: &Trajectory,
        mode: WorkingMode,
    ) -> Result<(ControlStudy, Option<ControlStudy>), SimError> {
        let nominal = control(model, trajectory, mode, &ControlOptions::default())?;
        let mismatch = ControlOptions {
            payload_error: Self::PAYLOAD_ERROR,
            ..ControlOptions::default()
        };
        let mismatched = if model.payload().is_some() {
            Some(control(model, trajectory, mode, &mismatch)?)
        } else {
            None
        };
        Ok((nominal, mismatched))
    }

    /// Runs every study, in the order the paper shows them.
    pub fn run(
        model: &Model,
        trajectory: &Trajectory,
        mode: WorkingMode,
    ) -> Result<SimulationStudies, SimError> {
        let open_loop = Self::open_loop(model, trajectory, mode)?;
        let (nominal, mismatched) = Self::control(model, trajectory, mode)?;
        Ok(SimulationStudies {
            open_loop,
            nominal,
            mismatched,
        })
    }
}
