//! The only file of the extension that calls the `rrs3` library. Everything here is plain Rust
//! on fixed-size values and slices (no Python types), so that a change of the library's API is
//! absorbed in this file alone; `lib.rs` turns arrays into these calls and the results back.
//!
//! Units are SI throughout (m, rad, s, kg, N, N·m), frames those of the library: base frame
//! O0-xyz with z up, task coordinates x = (O7z, ψx, ψy).

use std::path::Path;

use nalgebra::Vector3;
use rrs3::analysis::method::MethodError;
use rrs3::analysis::{inverse_dynamics_batch, Method};
use rrs3::dynamics::{lagrange, DynamicsError, TaskState};
use rrs3::kinematics::forward::forward_kinematics;
use rrs3::kinematics::inverse::{inverse_kinematics, inverse_kinematics_mode};
use rrs3::kinematics::singularity::{singularity_measures, PARALLEL_KIND, SERIAL_KIND};
use rrs3::kinematics::velocity::KinematicState;
use rrs3::mjcf::{MjcfError, MjcfOptions};
use rrs3::model::{ExternalLoad, Geometry, Link, PlatformBody};
use rrs3::multibody::manipulator::ManipulatorError;
use rrs3::multibody::MultibodyError;
use rrs3::simulate::control::ComputedTorqueGains;
use rrs3::simulate::plant::PlantError;
use rrs3::simulate::run::{NoiseStd, SimError, SimOptions, SimRun};
use rrs3::simulate::torque_table::{TorqueTable, TorqueTableError};
use rrs3::simulate::tracking::{
    control_run, open_loop_run, start_state, ControlOptions, ControllerKind, Engine, PdBandwidth,
};
use rrs3::trajectory::samples::{sample_trajectory, Sample, SampleError};
use rrs3::trajectory::{validate, Trajectory, TrajectoryError, Waypoint};
use rrs3::{KinematicsError, Model, ModelError, Pose, SingularityKind};

pub use rrs3::kinematics::inverse::WorkingMode;
pub use rrs3::model::Model as LibModel;
pub use rrs3::workspace::PoseMeasures;

/// Which Python exception a failure becomes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    /// A model that cannot be used (`rrs3.ModelError`).
    Model,
    /// A pose or joint state out of reach (`rrs3.UnreachableError`).
    Unreachable,
    /// A singular velocity or force map (`rrs3.SingularityError`).
    Singularity,
    /// Any other bad value: a malformed mode, a non-finite input, an option out of range
    /// (`ValueError`).
    Value,
}

/// A failure of the library, with the numbers that the Python exception carries.
#[derive(Debug, Clone, PartialEq)]
pub struct Failure {
    /// Exception class.
    pub kind: Kind,
    /// One line: what, where, why.
    pub message: String,
    /// Leg (1-based) concerned, if any.
    pub leg: Option<usize>,
    /// How far outside its reach the leg is (m).
    pub shortfall: Option<f64>,
    /// Singularity measure at the failing state (0 = singular, 1 = best): serial
    /// min |sin(φ − θ)| or the parallel inverse condition number, per `singularity`.
    pub measure: Option<f64>,
    /// "serial" or "parallel" for a singularity.
    pub singularity: Option<&'static str>,
    /// Row of the batch that failed.
    pub index: Option<usize>,
    /// Time of the failing sample (s).
    pub t: Option<f64>,
}

impl Failure {
    fn new(kind: Kind, message: impl Into<String>) -> Failure {
        Failure {
            kind,
            message: message.into(),
            leg: None,
            shortfall: None,
            measure: None,
            singularity: None,
            index: None,
            t: None,
        }
    }

    /// A `ValueError` with `message`.
    pub fn value(message: impl Into<String>) -> Failure {
        Failure::new(Kind::Value, message)
    }

    /// The same failure, at row `index` of a batch.
    pub fn at_index(mut self, index: usize) -> Failure {
        self.index = Some(index);
        self.message = format!("row {index}: {}", self.message);
        self
    }

    fn from_kinematics(e: &KinematicsError) -> Failure {
        let message = e.to_string();
        match e {
            KinematicsError::OutOfReach { leg, shortfall, .. } => Failure {
                leg: Some(*leg),
                shortfall: Some(*shortfall),
                ..Failure::new(Kind::Unreachable, message)
            },
            KinematicsError::TiltOutOfRange { .. } | KinematicsError::NoAssembly { .. } => {
                Failure::new(Kind::Unreachable, message)
            }
            KinematicsError::Singular { kind, .. } => Failure::singular(Some(*kind), message),
            KinematicsError::NotFinite { .. }
            | KinematicsError::BadMode { .. }
            | KinematicsError::OutOfRange { .. } => Failure::new(Kind::Value, message),
        }
    }

    /// A `SingularityError` with `message`, its `singularity` attribute "serial", "parallel"
    /// or, without a kind, "other".
    fn singular(kind: Option<SingularityKind>, message: String) -> Failure {
        Failure {
            singularity: Some(match kind {
                Some(SERIAL_KIND) => "serial",
                Some(PARALLEL_KIND) => "parallel",
                None => "other",
            }),
            ..Failure::new(Kind::Singularity, message)
        }
    }

    /// A failure of the dynamics: a kinematic one as such, a singularity of the dynamics as a
    /// serial or parallel singularity, a non-finite torque as a value error.
    fn from_dynamics(e: &DynamicsError) -> Failure {
        match e {
            DynamicsError::Kinematics(k) => Failure::from_kinematics(k),
            DynamicsError::Singular { kind, .. } => Failure::singular(Some(*kind), e.to_string()),
            DynamicsError::TorqueNotFinite { .. } => Failure::value(e.to_string()),
        }
    }

    /// A kinematic failure at the task state (x, mode): a singularity gets its leg and measure
    /// from the library's singularity measures of that state.
    fn from_kinematics_at(
        e: &KinematicsError,
        model: &Model,
        x: &[f64; 3],
        mode: WorkingMode,
    ) -> Failure {
        Failure::from_kinematics(e).at_state(model, x, mode)
    }

    /// A failure of the multibody module: a singular solve is a serial or parallel
    /// singularity, a failed assembly an other one, a non-finite input a value error.
    fn from_multibody(e: &ManipulatorError) -> Failure {
        let message = e.to_string();
        if matches!(
            e,
            ManipulatorError::NotFinite { .. }
                | ManipulatorError::Assembly(MultibodyError::NotFinite { .. })
                | ManipulatorError::Dynamics(MultibodyError::NotFinite { .. })
        ) {
            return Failure::new(Kind::Value, message);
        }
        Failure::singular(e.singularity(), message)
    }

    fn from_method(e: &MethodError) -> Failure {
        match e {
            MethodError::Dynamics(d) => Failure::from_dynamics(d),
            MethodError::Multibody(m) => Failure::from_multibody(m),
        }
    }

    fn from_plant(e: &PlantError) -> Failure {
        match e {
            PlantError::Dynamics(d) => Failure::from_dynamics(d),
            PlantError::Multibody(m) => Failure::from_multibody(m),
        }
    }

    /// A singularity at the task state (x, mode) gets its leg and measure from the library's
    /// singularity measures of that state.
    fn at_state(self, model: &Model, x: &[f64; 3], mode: WorkingMode) -> Failure {
        let mut f = self;
        if f.kind == Kind::Singularity {
            if let Ok(pose) = Pose::new(model, x[0], x[1], x[2]) {
                if let Ok(joints) = inverse_kinematics_mode(model, &pose, mode) {
                    let m = singularity_measures(model, &pose, &joints);
                    match f.singularity {
                        Some("serial") => {
                            f.leg = Some(m.serial_leg);
                            f.measure = Some(m.serial);
                        }
                        Some("parallel") => f.measure = Some(m.parallel),
                        _ => {}
                    }
                }
            }
        }
        f
    }
}

impl From<ModelError> for Failure {
    fn from(e: ModelError) -> Failure {
        Failure::new(Kind::Model, e.to_string())
    }
}

impl From<KinematicsError> for Failure {
    fn from(e: KinematicsError) -> Failure {
        Failure::from_kinematics(&e)
    }
}

impl From<MjcfError> for Failure {
    fn from(e: MjcfError) -> Failure {
        match e {
            MjcfError::Kinematics(k) => k.into(),
            other => Failure::value(other.to_string()),
        }
    }
}

impl From<TrajectoryError> for Failure {
    fn from(e: TrajectoryError) -> Failure {
        let message = e.to_string();
        match e {
            TrajectoryError::OutOfWorkspace { t, leg, .. } => Failure {
                leg,
                t: Some(t),
                ..Failure::new(Kind::Unreachable, message)
            },
            TrajectoryError::LegSingular {
                t, leg, elbow_sine, ..
            } => Failure {
                leg: Some(leg),
                measure: Some(elbow_sine),
                singularity: Some("serial"),
                t: Some(t),
                ..Failure::new(Kind::Singularity, message)
            },
            TrajectoryError::ParallelSingular { t, measure, .. } => Failure {
                measure: Some(measure),
                singularity: Some("parallel"),
                t: Some(t),
                ..Failure::new(Kind::Singularity, message)
            },
            _ => Failure::value(message),
        }
    }
}

impl From<SampleError> for Failure {
    fn from(e: SampleError) -> Failure {
        Failure {
            t: Some(e.t),
            message: e.to_string(),
            ..Failure::from_dynamics(&e.error)
        }
    }
}

impl From<SimError> for Failure {
    fn from(e: SimError) -> Failure {
        match e {
            SimError::Start(k) => Failure {
                message: format!("cannot start the simulation: {k}"),
                ..Failure::from_plant(&k)
            },
            SimError::Model(m) => Failure::new(Kind::Model, format!("controller model: {m}")),
            other => Failure::value(other.to_string()),
        }
    }
}

impl From<TorqueTableError> for Failure {
    fn from(e: TorqueTableError) -> Failure {
        Failure::value(e.to_string())
    }
}

/// A working mode from its three letters ('o' elbow-out, 'i' elbow-in per leg).
pub fn parse_mode(text: &str) -> Result<WorkingMode, Failure> {
    text.parse::<WorkingMode>()
        .map_err(|e| Failure::value(e.to_string()))
}

/// The eight working modes in the library's order.
pub fn all_modes() -> [WorkingMode; 8] {
    WorkingMode::all()
}

// ---------------------------------------------------------------------------------------------
// Model

/// Every scalar parameter of a model, flat (SI: m, kg, kg·m², m/s², N).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Params {
    pub gravity: f64,
    pub base_radius: f64,
    pub platform_radius: f64,
    pub lower_link_length: f64,
    pub upper_link_length: f64,
    pub lower_link_mass: f64,
    pub lower_link_com_distance: f64,
    pub lower_link_inertia: f64,
    pub upper_link_mass: f64,
    pub upper_link_com_distance: f64,
    pub upper_link_inertia: f64,
    pub platform_mass: f64,
    pub platform_com_offset: f64,
    pub platform_inertia: [f64; 3],
    /// (mass, com_offset, inertia) of the payload, if any.
    pub payload: Option<(f64, f64, [f64; 3])>,
    /// External force at O7 (N, base frame), if any.
    pub external_force: Option<[f64; 3]>,
}

/// The default model (IZTECH manipulator with the paper's load case).
pub fn model_default() -> Model {
    Model::default()
}

/// A model from TOML text; `source` names it in errors.
pub fn model_from_toml(text: &str, source: &str) -> Result<Model, Failure> {
    Ok(Model::from_toml_str(text, source)?)
}

/// A model from a TOML file.
pub fn model_from_file(path: &Path) -> Result<Model, Failure> {
    Ok(Model::from_file(path)?)
}

/// The model as TOML text.
pub fn model_to_toml(model: &Model) -> String {
    model.to_toml()
}

/// The parameters of `model`.
pub fn params(model: &Model) -> Params {
    let (g, lo, up, pl) = (
        model.geometry(),
        model.lower_link(),
        model.upper_link(),
        model.platform(),
    );
    Params {
        gravity: model.gravity(),
        base_radius: g.base_radius,
        platform_radius: g.platform_radius,
        lower_link_length: g.lower_link_length,
        upper_link_length: g.upper_link_length,
        lower_link_mass: lo.mass,
        lower_link_com_distance: lo.com_distance,
        lower_link_inertia: lo.inertia,
        upper_link_mass: up.mass,
        upper_link_com_distance: up.com_distance,
        upper_link_inertia: up.inertia,
        platform_mass: pl.mass,
        // The on-axis form: w component of the centre of mass, diagonal of the inertia in uvw
        // (exact for bodies given with com_offset and inertia).
        platform_com_offset: pl.com_uvw().z,
        platform_inertia: diagonal(pl),
        payload: model
            .payload()
            .map(|b| (b.mass, b.com_uvw().z, diagonal(b))),
        external_force: model.external_load().map(|l| l.force),
    }
}

/// The joint limits of a model: θ range, elbow range (rad), sphere cone half-angle (rad) and
/// socket axis (None = the home direction, else a unit vector in the corner frame).
pub type LimitsView = (
    Option<[f64; 2]>,
    Option<[f64; 2]>,
    Option<f64>,
    Option<[f64; 3]>,
);

/// The joint limits of `model` (its `[limits]` section; `None` where absent).
pub fn limits(model: &Model) -> LimitsView {
    let l = model.limits();
    let axis = match l.axis() {
        rrs3::limits::SphereAxis::Home => None,
        rrs3::limits::SphereAxis::Corner(v) => Some(v),
    };
    (l.theta, l.elbow, l.sphere_cone, axis)
}

/// The home pose [O7z, ψx, ψy] (m, rad, rad) of the model file, if given.
pub fn home(model: &Model) -> Option<[f64; 3]> {
    model.home()
}

/// The diagonal of a platform body's inertia about its centre of mass in uvw (kg·m²).
fn diagonal(b: &PlatformBody) -> [f64; 3] {
    let i = b.inertia_uvw();
    [i[(0, 0)], i[(1, 1)], i[(2, 2)]]
}

/// A validated model from parameters, with the joint limits, home pose and drives of `base`.
pub fn model_from_params(base: &Model, p: &Params) -> Result<Model, Failure> {
    let model = Model::new(
        p.gravity,
        Geometry {
            base_radius: p.base_radius,
            platform_radius: p.platform_radius,
            lower_link_length: p.lower_link_length,
            upper_link_length: p.upper_link_length,
        },
        Link {
            mass: p.lower_link_mass,
            com_distance: p.lower_link_com_distance,
            inertia: p.lower_link_inertia,
        },
        Link {
            mass: p.upper_link_mass,
            com_distance: p.upper_link_com_distance,
            inertia: p.upper_link_inertia,
        },
        PlatformBody::on_axis(p.platform_mass, p.platform_com_offset, p.platform_inertia),
        p.payload
            .map(|(mass, com_offset, inertia)| PlatformBody::on_axis(mass, com_offset, inertia)),
        p.external_force.map(|force| ExternalLoad { force }),
    )?;
    Ok(model
        .with_limits(*base.limits())?
        .with_home(base.home())?
        .with_actuator(base.actuator().copied())?)
}

// ---------------------------------------------------------------------------------------------
// Kinematics

/// (θ, φ) (rad) of one inverse-kinematics solution.
pub type Joints = ([f64; 3], [f64; 3]);

/// θ and φ (rad) of the eight working modes of x, or the failure (out of reach, bad tilt).
pub fn ik_all(model: &Model, x: &[f64; 3]) -> Result<[Joints; 8], Failure> {
    let pose = Pose::new(model, x[0], x[1], x[2])?;
    let sols = inverse_kinematics(model, &pose)?.configurations();
    Ok(sols.map(|s| (s.theta, s.phi)))
}

/// θ and φ (rad) of one working mode of x.
pub fn ik_mode(model: &Model, x: &[f64; 3], mode: WorkingMode) -> Result<Joints, Failure> {
    let pose = Pose::new(model, x[0], x[1], x[2])?;
    let s = inverse_kinematics_mode(model, &pose, mode)?;
    Ok((s.theta, s.phi))
}

/// One assembly mode of forward kinematics.
#[derive(Debug, Clone, PartialEq)]
pub struct Assembly {
    /// O7 (m, base frame).
    pub o7: [f64; 3],
    /// (ψx, ψy, ψz) (rad).
    pub psi: [f64; 3],
    /// φ (rad).
    pub phi: [f64; 3],
    /// Residual of the distance equations (m²).
    pub residual: f64,
    /// Working mode, `None` for a leg exactly stretched or folded.
    pub mode: Option<String>,
    /// Coinciding assembly modes at this pose (1 for a simple root).
    pub multiplicity: usize,
    /// The closure Jacobian is ill-conditioned here (a fold of the assembly).
    pub singular: bool,
}

/// Every real assembly mode of θ (rad).
pub fn fk(model: &Model, theta: &[f64; 3]) -> Result<Vec<Assembly>, Failure> {
    let sols = forward_kinematics(model, theta)?;
    Ok(sols
        .iter()
        .map(|s| Assembly {
            o7: [s.pose.o7.x, s.pose.o7.y, s.pose.o7.z],
            psi: [s.pose.psi_x, s.pose.psi_y, s.pose.psi_z()],
            phi: s.joints.phi,
            residual: s.residual,
            mode: s.mode.map(|m| m.to_string()),
            multiplicity: s.multiplicity,
            singular: s.singular,
        })
        .collect())
}

/// Rates and accelerations of one task state; eight triples in the order theta_dot,
/// theta_ddot, phi_dot, phi_ddot, dependent_dot, dependent_ddot, omega, alpha, then the
/// singularity measures (serial, parallel).
pub type MotionRow = ([[f64; 3]; 8], [f64; 2]);

/// Task → joint velocity and acceleration of one state (as `rrs3 velocity --rates`).
pub fn velocity(
    model: &Model,
    x: &[f64; 3],
    x_dot: &[f64; 3],
    x_ddot: &[f64; 3],
    mode: WorkingMode,
) -> Result<MotionRow, Failure> {
    let run = || -> Result<MotionRow, KinematicsError> {
        let pose = Pose::new(model, x[0], x[1], x[2])?;
        let joints = inverse_kinematics_mode(model, &pose, mode)?;
        let ks = KinematicState::new(model, &pose, &joints, &Vector3::from(*x_dot))?;
        let m = ks.motion(&Vector3::from(*x_ddot));
        let measures = singularity_measures(model, &pose, &joints);
        let a = |v: Vector3<f64>| [v.x, v.y, v.z];
        Ok((
            [
                a(m.theta_dot),
                a(m.theta_ddot),
                a(m.phi_dot),
                a(m.phi_ddot),
                a(m.dependent_dot),
                a(m.dependent_ddot),
                a(m.omega),
                a(m.alpha),
            ],
            [measures.serial, measures.parallel],
        ))
    };
    run().map_err(|e| Failure::from_kinematics_at(&e, model, x, mode))
}

/// Joint → task (as `rrs3 velocity --theta-rates`): (ẋ, ẍ) in (m/s, rad/s, rad/s) and
/// (m/s², rad/s², rad/s²) of actuator rates θ̇ (rad/s) and accelerations θ̈ (rad/s²) at task
/// coordinates x in `mode`.
pub fn task_velocity(
    model: &Model,
    x: &[f64; 3],
    theta_dot: &[f64; 3],
    theta_ddot: &[f64; 3],
    mode: WorkingMode,
) -> Result<[[f64; 3]; 2], Failure> {
    let run = || -> Result<[[f64; 3]; 2], KinematicsError> {
        let pose = Pose::new(model, x[0], x[1], x[2])?;
        let joints = inverse_kinematics_mode(model, &pose, mode)?;
        let (xd, xdd) = rrs3::kinematics::acceleration::task_accelerations(
            model,
            &pose,
            &joints,
            &Vector3::from(*theta_dot),
            &Vector3::from(*theta_ddot),
        )?;
        Ok([[xd.x, xd.y, xd.z], [xdd.x, xdd.y, xdd.z]])
    };
    run().map_err(|e| Failure::from_kinematics_at(&e, model, x, mode))
}

// ---------------------------------------------------------------------------------------------
// Inverse dynamics

/// An inverse-dynamics method from its name: virtual-work, lagrange or multibody.
pub fn parse_method(name: &str) -> Result<Method, Failure> {
    name.parse::<Method>().map_err(Failure::value)
}

fn task_state(x: &[f64], xd: &[f64], xdd: &[f64], mode: WorkingMode) -> TaskState {
    TaskState {
        x: Vector3::new(x[0], x[1], x[2]),
        x_dot: Vector3::new(xd[0], xd[1], xd[2]),
        x_ddot: Vector3::new(xdd[0], xdd[1], xdd[2]),
        mode,
    }
}

/// τ (N·m) of one state.
pub fn torques(
    model: &Model,
    method: Method,
    x: &[f64; 3],
    x_dot: &[f64; 3],
    x_ddot: &[f64; 3],
    mode: WorkingMode,
) -> Result<[f64; 3], Failure> {
    let s = task_state(x, x_dot, x_ddot, mode);
    method
        .inverse_dynamics(model, &s)
        .map(|t| [t.x, t.y, t.z])
        .map_err(|e| Failure::from_method(&e).at_state(model, x, mode))
}

/// τ (N·m) of every state of a batch (rows of three in `x`, `x_dot`, `x_ddot`), written to
/// `tau` (3 per row), by the library's parallel batch. The first failing row is returned.
pub fn torques_batch(
    model: &Model,
    method: Method,
    x: &[f64],
    x_dot: &[f64],
    x_ddot: &[f64],
    mode: WorkingMode,
    tau: &mut [f64],
) -> Result<(), Failure> {
    let states: Vec<TaskState> = (0..x.len() / 3)
        .map(|k| {
            let r = 3 * k..3 * k + 3;
            task_state(&x[r.clone()], &x_dot[r.clone()], &x_ddot[r], mode)
        })
        .collect();
    let results = inverse_dynamics_batch(model, method, &states, |_| {});
    for (k, (r, out)) in results.iter().zip(tau.chunks_exact_mut(3)).enumerate() {
        match r {
            Ok(t) => out.copy_from_slice(t.as_slice()),
            Err(e) => {
                let xk = [x[3 * k], x[3 * k + 1], x[3 * k + 2]];
                return Err(Failure::from_method(e)
                    .at_state(model, &xk, mode)
                    .at_index(k));
            }
        }
    }
    Ok(())
}

/// Seconds that the library's parallel batch takes for these states, excluding the
/// construction of the states and the copy of the results (the Rust side of the benchmark).
pub fn torques_batch_seconds(
    model: &Model,
    method: Method,
    x: &[f64],
    x_dot: &[f64],
    x_ddot: &[f64],
    mode: WorkingMode,
) -> f64 {
    let states: Vec<TaskState> = (0..x.len() / 3)
        .map(|k| {
            let r = 3 * k..3 * k + 3;
            task_state(&x[r.clone()], &x_dot[r.clone()], &x_ddot[r], mode)
        })
        .collect();
    let start = std::time::Instant::now();
    let results = inverse_dynamics_batch(model, method, &states, |_| {});
    let seconds = start.elapsed().as_secs_f64();
    std::hint::black_box(results);
    seconds
}

/// Spherical-joint forces on the platform (N, base frame; three per leg) of one state, from
/// the Lagrange multipliers.
pub fn sphere_forces(
    model: &Model,
    x: &[f64; 3],
    x_dot: &[f64; 3],
    x_ddot: &[f64; 3],
    mode: WorkingMode,
) -> Result<[[f64; 3]; 3], Failure> {
    let s = task_state(x, x_dot, x_ddot, mode);
    lagrange::solve(model, &s)
        .map(|sol| sol.sphere_forces.map(|f| [f.x, f.y, f.z]))
        .map_err(|e| Failure::from_dynamics(&e).at_state(model, x, mode))
}

// ---------------------------------------------------------------------------------------------
// Trajectories and simulation

/// Where a trajectory comes from.
pub enum TrajectorySource<'a> {
    /// The embedded default trajectory.
    Default,
    /// TOML text.
    Text(&'a str),
    /// A TOML file.
    File(&'a Path),
    /// Waypoints (t, z, ψx, ψy) (s, m, rad, rad).
    Waypoints(Vec<[f64; 4]>),
}

/// A trajectory of the library.
pub type LibTrajectory = Trajectory;

/// Builds the trajectory.
pub fn load_trajectory(src: TrajectorySource<'_>) -> Result<Trajectory, Failure> {
    Ok(match src {
        TrajectorySource::Default => Trajectory::default(),
        TrajectorySource::Text(t) => Trajectory::from_toml_str(t, "<trajectory>")?,
        TrajectorySource::File(p) => Trajectory::from_file(p)?,
        TrajectorySource::Waypoints(w) => Trajectory::new(
            w.iter()
                .map(|r| Waypoint::new(r[0], r[1], r[2], r[3]))
                .collect(),
            None,
        )?,
    })
}

/// The working mode: the one given, else the trajectory's, else "ooo".
pub fn trajectory_mode(traj: &Trajectory, mode: Option<&str>) -> Result<WorkingMode, Failure> {
    match mode {
        Some(m) => parse_mode(m),
        None => Ok(traj.mode().unwrap_or(WorkingMode::OOO)),
    }
}

/// A trajectory analysed sample by sample (as `rrs3 trajectory` writes it to trajectory.csv).
pub fn analyse_trajectory(
    model: &Model,
    traj: &Trajectory,
    mode: WorkingMode,
    rate_hz: f64,
) -> Result<Vec<Sample>, Failure> {
    if !(rate_hz.is_finite() && rate_hz > 0.0 && rate_hz <= 1e6) {
        return Err(Failure::value(format!(
            "rate = {rate_hz}: must be a rate in Hz in (0, 1e6]"
        )));
    }
    validate(model, traj, mode)?;
    traj.sample_times(1.0 / rate_hz).map(drop)?;
    Ok(sample_trajectory(model, traj, mode, rate_hz)?)
}

/// The library's trajectory sample type.
pub type TrajectorySample = Sample;

/// Options of [`simulate`], those of `rrs3 simulate` (SI: angles in rad).
#[derive(Debug, Clone, PartialEq)]
pub struct SimulateOptions {
    /// "computed-torque" or "pd" (closed loop; ignored with `torques`).
    pub controller: String,
    /// "reduced" or "multibody".
    pub engine: String,
    /// Open-loop torque table (t, τ1, τ2, τ3) rows (s, N·m), instead of a controller.
    pub torques: Option<Vec<[f64; 4]>>,
    /// Controller rate (Hz).
    pub rate_hz: f64,
    /// RK4 steps per control interval.
    pub substeps: usize,
    /// Relative payload-mass error of the controller's model.
    pub payload_error: f64,
    /// Symmetric torque limit (N·m).
    pub torque_limit: Option<f64>,
    /// Noise standard deviations of (z, ψ) and (ż, ψ̇) (m, rad, m/s, rad/s).
    pub noise: [f64; 4],
    /// Noise seed.
    pub seed: u64,
    /// Controller bandwidth (rad/s), replacing the default gains.
    pub bandwidth: Option<f64>,
    /// Open loop: stop once the error of z passes stop_error[0] (m) or that of ψx or ψy
    /// passes stop_error[1] (rad).
    pub stop_error: [f64; 2],
}

/// Forward dynamics of a trajectory (as `rrs3 simulate`): closed loop, or open loop from a
/// torque table.
pub fn simulate(
    model: &Model,
    traj: &Trajectory,
    mode: WorkingMode,
    o: &SimulateOptions,
) -> Result<SimRun, Failure> {
    if !(o.rate_hz.is_finite() && o.rate_hz > 0.0 && o.rate_hz <= 1e6) {
        return Err(Failure::value(format!(
            "rate = {}: must be a rate in Hz in (0, 1e6]",
            o.rate_hz
        )));
    }
    if !(1..=1000).contains(&o.substeps) {
        return Err(Failure::value(format!(
            "substeps = {}: must be between 1 and 1000",
            o.substeps
        )));
    }
    if let Some(w) = o.bandwidth {
        if !(w.is_finite() && w > 0.0) {
            return Err(Failure::value(format!(
                "bandwidth = {w}: must be a positive frequency in rad/s"
            )));
        }
    }
    let engine: Engine = o.engine.parse().map_err(Failure::value)?;
    validate(model, traj, mode)?;
    if let Some(rows) = &o.torques {
        for (name, v) in [
            ("stop_error", o.stop_error[0]),
            ("stop_error_psi", o.stop_error[1]),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(Failure::value(format!(
                    "{name} = {v}: must be a positive error (m or rad)"
                )));
            }
        }
        let table = TorqueTable::new(
            rows.iter().map(|r| r[0]).collect(),
            rows.iter()
                .map(|r| Vector3::new(r[1], r[2], r[3]))
                .collect(),
        )?;
        let (t0, t1) = table.span();
        let tol = 1e-9 * traj.end_time().abs().max(1.0);
        if t0 > traj.start_time() + tol || t1 < traj.end_time() - tol {
            return Err(Failure::value(format!(
                "torques: the table covers t = [{t0}, {t1}] s but the trajectory runs over [{}, {}] s",
                traj.start_time(),
                traj.end_time()
            )));
        }
        let opts = SimOptions {
            start_time: traj.start_time(),
            duration: traj.duration(),
            rate_hz: o.rate_hz,
            torque_limit: o.torque_limit,
            ..SimOptions::default()
        };
        return Ok(open_loop_run(
            model,
            traj,
            mode,
            engine,
            &start_state(traj),
            &mut |t| Ok(table.at(t)),
            &opts,
            o.substeps,
            Some(Vector3::new(
                o.stop_error[0],
                o.stop_error[1],
                o.stop_error[1],
            )),
        )?);
    }
    let kind: ControllerKind = o.controller.parse().map_err(Failure::value)?;
    let mut options = ControlOptions {
        rate_hz: o.rate_hz,
        substeps: o.substeps,
        engine,
        payload_error: o.payload_error,
        torque_limit: o.torque_limit,
        noise: NoiseStd {
            x: Vector3::new(o.noise[0], o.noise[1], o.noise[1]),
            x_dot: Vector3::new(o.noise[2], o.noise[3], o.noise[3]),
        },
        seed: o.seed,
        ..ControlOptions::default()
    };
    if let Some(w) = o.bandwidth {
        options.computed_torque = ComputedTorqueGains {
            omega_n: w,
            ..options.computed_torque
        };
        options.pd = PdBandwidth {
            omega: w,
            ..options.pd
        };
    }
    Ok(control_run(model, traj, mode, kind, &options)?)
}

// ---------------------------------------------------------------------------------------------
// Workspace

impl From<rrs3::workspace::WorkspaceError> for Failure {
    fn from(e: rrs3::workspace::WorkspaceError) -> Failure {
        Failure::value(e.to_string())
    }
}

/// The workspace evaluator of `model` in `mode` with the given thresholds on the serial and
/// parallel measures (each in [0, 1]): the one every workspace function below starts from.
fn evaluator(
    model: &Model,
    mode: WorkingMode,
    min_serial: f64,
    min_parallel: f64,
) -> Result<rrs3::workspace::Evaluator<'_>, Failure> {
    let thresholds = rrs3::workspace::Thresholds {
        min_serial,
        min_parallel,
    };
    Ok(rrs3::workspace::Evaluator::new(model, mode, thresholds)?)
}

/// (capacity, worst azimuth, (azimuth, capacity) per ray), all in rad.
pub type Capacity = (f64, f64, Vec<(f64, f64)>);

/// Tilt capacity at height z (m) in `mode` (as `rrs3 workspace --z`): the largest tilt (rad)
/// usable in every azimuth, its worst azimuth (rad), and (azimuth, capacity) per ray.
pub fn tilt_capacity(
    model: &Model,
    z: f64,
    mode: WorkingMode,
    min_serial: f64,
    min_parallel: f64,
    n_azimuth: usize,
) -> Result<Capacity, Failure> {
    let ev = evaluator(model, mode, min_serial, min_parallel)?;
    let tc = rrs3::workspace::tilt_capacity(&ev, z, n_azimuth)?;
    Ok((tc.capacity, tc.azimuth, tc.per_azimuth))
}

/// A map at one height (as `rrs3 workspace --z`): every measure of every node, the loci and
/// the usable area connected to (0, 0) (rad²).
pub type MapStudy = (
    rrs3::workspace::map::WorkspaceMap,
    rrs3::workspace::Loci,
    f64,
);

/// The N×N map over [−T, T]² at height z (m), its loci and usable area (as `rrs3 workspace
/// --z Z`), in parallel.
pub fn workspace_map(
    model: &Model,
    z: f64,
    mode: WorkingMode,
    tilt_max: f64,
    resolution: usize,
    min_serial: f64,
    min_parallel: f64,
) -> Result<MapStudy, Failure> {
    if !z.is_finite() {
        return Err(Failure::value(format!("z = {z}: not a finite number")));
    }
    let ev = evaluator(model, mode, min_serial, min_parallel)?;
    let map = rrs3::workspace::map::WorkspaceMap::compute(&ev, z, tilt_max, resolution)?;
    let loci = rrs3::workspace::extract_loci(&ev, &map);
    let area = map.area();
    Ok((map, loci, area))
}

/// The 3-D study (as `rrs3 workspace` without `--z`): heave range, usable area and tilt
/// capacity at `n_heights` heights, volume, best height; with the evaluator's home pose.
// The arguments are those of the Python function, one to one.
#[allow(clippy::too_many_arguments)]
pub fn workspace(
    model: &Model,
    mode: WorkingMode,
    tilt_max: f64,
    min_serial: f64,
    min_parallel: f64,
    n_heights: usize,
    n_map: usize,
    n_azimuth: usize,
) -> Result<(rrs3::workspace::VolumeStudy, [f64; 3]), Failure> {
    let ev = evaluator(model, mode, min_serial, min_parallel)?;
    let study = rrs3::workspace::volume_study(&ev, tilt_max, n_heights, n_map, n_azimuth)?;
    Ok((study, ev.home()))
}

// ---------------------------------------------------------------------------------------------
// MuJoCo

/// The MJCF model with its keyframe `ik_pose` at x in `mode` (as `rrs3 export-mjcf`).
pub fn export_mjcf(
    model: &Model,
    x: &[f64; 3],
    mode: WorkingMode,
    timestep: Option<f64>,
) -> Result<String, Failure> {
    let pose = Pose::new(model, x[0], x[1], x[2])?;
    let joints = inverse_kinematics_mode(model, &pose, mode)?;
    let defaults = MjcfOptions::default();
    let timestep = timestep.unwrap_or(defaults.timestep);
    let options = MjcfOptions {
        timestep,
        constraint_timeconst: 2.0 * timestep,
        ..defaults
    };
    Ok(rrs3::mjcf::export_mjcf(model, &pose, &joints, &options)?)
}

// ---------------------------------------------------------------------------------------------
// Design sweeps

pub use rrs3::design::Design;

impl From<rrs3::design::DesignError> for Failure {
    fn from(e: rrs3::design::DesignError) -> Failure {
        Failure::value(e.to_string())
    }
}

/// A design problem from TOML text; `source` names it in messages and relative `base` and
/// `trajectory` paths are taken from `dir`.
pub fn design_from_toml(text: &str, source: &str, dir: &Path) -> Result<Design, Failure> {
    Ok(Design::from_toml_str(text, source, dir)?)
}

/// What the Python side shows of a design: the free parameters with their ranges (m), the
/// measured metrics with their units, the objectives with their senses, `best_by`, the
/// number of samples and the seed.
pub struct DesignInfo {
    /// (name, [lo, hi]) of each free parameter, in sample-dimension order.
    pub space: Vec<(&'static str, [f64; 2])>,
    /// (name, SI unit) of each measured metric, in column order.
    pub metrics: Vec<(&'static str, &'static str)>,
    /// (metric name, "minimise" | "maximise").
    pub objectives: Vec<(&'static str, &'static str)>,
    /// The objective that picks the best design.
    pub best_by: &'static str,
    /// Number of sweep samples.
    pub samples: u64,
    /// Seed of the scrambled Sobol sequence.
    pub seed: u64,
}

/// The [`DesignInfo`] of `design`.
pub fn design_info(design: &Design) -> DesignInfo {
    DesignInfo {
        space: design.space.iter().map(|(p, r)| (p.name(), *r)).collect(),
        metrics: design
            .measured_metrics()
            .into_iter()
            .map(|m| (m.name(), m.unit()))
            .collect(),
        objectives: design
            .objectives
            .iter()
            .map(|(m, s)| (m.name(), s.name()))
            .collect(),
        best_by: design.best_by.name(),
        samples: design.samples,
        seed: design.seed,
    }
}

/// The evaluated samples `start..stop` of a sweep, flat: parameter values (m, `P` per row),
/// measured metrics (SI, `M` per row, NaN where undefined), feasibility and reasons (empty
/// when feasible). A pure function of (design, start, stop), so chunks concatenate to the
/// whole sweep bit for bit.
pub struct SweepRows {
    /// Parameter values, row-major (n × P).
    pub params: Vec<f64>,
    /// Measured metrics, row-major (n × M), NaN where undefined.
    pub metrics: Vec<f64>,
    /// Whether each design fulfils the task.
    pub feasible: Vec<bool>,
    /// Why not (empty when feasible).
    pub reasons: Vec<String>,
}

/// Evaluates the samples `start..stop` of the sweep of `design` (in parallel).
pub fn sweep_chunk(design: &Design, start: u64, stop: u64) -> Result<SweepRows, Failure> {
    let evaluations = rrs3::design::sweep(design, start..stop)?;
    let metrics = design.measured_metrics();
    let mut rows = SweepRows {
        params: Vec::with_capacity(evaluations.len() * design.space.len()),
        metrics: Vec::with_capacity(evaluations.len() * metrics.len()),
        feasible: Vec::with_capacity(evaluations.len()),
        reasons: Vec::with_capacity(evaluations.len()),
    };
    for e in evaluations {
        rows.params.extend_from_slice(&e.params);
        rows.metrics
            .extend(metrics.iter().map(|&m| e.metric(m).unwrap_or(f64::NAN)));
        rows.feasible.push(e.feasible);
        rows.reasons.push(e.reason.unwrap_or_default());
    }
    Ok(rows)
}

/// The Pareto rows, the best row and the `rrs3 design --json` summary (JSON text) of the
/// evaluated samples `index` (rows of `rows`), computed by the library's own functions.
pub fn sweep_summary(
    design: &Design,
    index: &[u64],
    rows: &SweepRows,
) -> Result<(Vec<usize>, Option<usize>, String), Failure> {
    use rrs3::design::output::{best_row, pareto_rows, summary_json};
    use rrs3::design::{Evaluation, METRIC_COUNT};
    let (np, measured) = (design.space.len(), design.measured_metrics());
    let nm = measured.len();
    let n = index.len();
    if rows.params.len() != n * np
        || rows.metrics.len() != n * nm
        || rows.feasible.len() != n
        || rows.reasons.len() != n
    {
        return Err(Failure::value(format!(
            "sweep rows: {n} samples need {np} parameters and {nm} metrics each"
        )));
    }
    let evaluations: Vec<Evaluation> = (0..n)
        .map(|r| {
            let mut metrics = [None; METRIC_COUNT];
            for (j, &m) in measured.iter().enumerate() {
                let v = rows.metrics[r * nm + j];
                metrics[m as usize] = (!v.is_nan()).then_some(v);
            }
            Evaluation {
                index: Some(index[r]),
                params: rows.params[r * np..(r + 1) * np].to_vec(),
                metrics,
                feasible: rows.feasible[r],
                reason: (!rows.reasons[r].is_empty()).then(|| rows.reasons[r].clone()),
                violation: 0.0,
                margins: Default::default(),
            }
        })
        .collect();
    let pareto = pareto_rows(design, &evaluations);
    let best = best_row(design, &evaluations);
    let json = summary_json(design, &evaluations).to_string();
    Ok((pareto, best, json))
}

/// The complete model of free-parameter values `values` (m), scaled as the sweep scales it.
pub fn design_model(design: &Design, values: &[f64]) -> Result<Model, Failure> {
    if values.len() != design.space.len() {
        return Err(Failure::value(format!(
            "params: {} values given, the design has {} free parameters",
            values.len(),
            design.space.len()
        )));
    }
    Ok(rrs3::design::Evaluator::new(design).model_of(values)?)
}
