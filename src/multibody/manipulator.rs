//! The 3-RRS manipulator built from a [`Model`] out of generic multibody parts, and its
//! inverse dynamics (torques and joint reactions) and forward dynamics through them.
//!
//! # Bodies (body frames have their origin at the centre of mass)
//!
//! - Lower link i: frame Z(α_i)·Y(θ_i): x along the link from B_i to the elbow E_i, y the joint
//!   axis, z = x × y. COM at d1 along x from B_i. Inertia diag(I1/10, I1, I1) by default: I1
//!   about the joint-axis direction as the model gives it; the two other principal moments are
//!   not in the model. They never enter the dynamics of a link turning about a fixed principal
//!   axis (ω = θ̇ y, so I_w α + ω × I_w ω = I1 θ̈ y), and [`LinkInertiaChoice`] sets them (a test
//!   checks that they change no torque): a thin rod has its transverse moment equal to I1 and a
//!   small axial one; I1/10 keeps the mass matrix well conditioned.
//! - Upper link i: frame Z(α_i)·Y(φ_i), COM at d2 from the elbow, inertia diag(I2/10, I2, I2).
//! - Platform: frame uvw (R), COM at O7 + R·c (c in uvw), inertia I (about the COM, uvw).
//! - Payload (if the model has one): frame uvw, COM at O7 + offset·w, its inertia in uvw, welded
//!   to the platform.
//!
//! # Joints, drivers, loads
//!
//! - Base hinge i: revolute, ground → lower link i, at B_i about model.joint_axis(i), zero angle
//!   along model.radial(i); its angle is θ_i (SPEC §2.1 sign: positive about the axis points the
//!   link down). Elbow i: revolute, lower → upper link i at E_i (its angle is φ_i − θ_i).
//!   Sphere i: spherical, upper link i → platform at S_i. Weld: fixed, platform → payload.
//! - Drivers: the three hinge angles (actuated coordinates) and the three task coordinates on
//!   the platform: O7z (point coordinate of O7 along z), ψx and ψy (x-y-z Euler angles of uvw,
//!   functions of w alone). ψz, O7x, O7y are left to the constraint solve.
//! - Actuators on the three base hinges (forward dynamics); the external force at O7 on the
//!   platform; gravity (0, 0, −g).
//! - Drives (an `[actuator]` section): the reflected rotor inertia N² J_m is added to the lower
//!   link's moment about its hinge axis; the friction b θ̇ + f_c sign(θ̇) at the hinge rates is
//!   added to the inverse-dynamics torques and, regularised ([`crate::actuator`]), subtracted
//!   from the actuator torques in forward dynamics ([`Manipulator::applied_torques`]).
//!
//! # Inverse dynamics of a task state (x, ẋ, ẍ)
//!
//! 1. Newton on the 45 (39 without payload) joint equations plus the three task drivers,
//!    from the first guess the caller passes as data ([`AssemblyGuess`]): the configuration,
//!    including ψz, O7x, O7y.
//! 2. Velocities and accelerations from J v = (0, ẋ), J a = γ: every body's twist and
//!    acceleration, from which θ̇, θ̈ of the hinges are read (driver rates).
//! 3. With the hinge angles prescribed instead (θ, θ̇, θ̈ from step 2), Jᵀλ = M a − f: the
//!    hinge drivers' multipliers are the actuator torques τ_i, the joint multipliers give the
//!    reactions.

//!
//! # What it takes from outside
//!
//! The module reads only the [`Model`] (geometry, masses, inertias, load case), the task state
//! (x, ẋ, ẍ; its working mode is not used) and, for each assembly, an [`AssemblyGuess`]: leg
//! angles and a platform placement that select the assembly branch Newton converges to. It
//! calls no analytic kinematics or dynamics; the analysis layer
//! ([`crate::analysis::method::Multibody`]) takes the guess from inverse kinematics.

use nalgebra::{DVector, Matrix3, UnitQuaternion, Vector3};
use thiserror::Error;

use super::body::{Body, BodyId, Placement};
use super::driver::{Actuator, Driver, Motion, PointForce, Prescribed};
use super::forward_dynamics::{DriftReport, ForwardOptions, ForwardWorkspace};
use super::joint::{HingeEnd, Joint, WeldEnd};
use super::solve::JointReaction;
use super::system::{State, System, SystemBuilder, Workspace};
use super::MultibodyError;
use crate::model::{Model, ALPHA};
use crate::pose::Pose;
use crate::state::TaskState;

/// What can go wrong in the manipulator, by stage; each wraps the module's error as its
/// source. Building the mechanism (`Model`) is told apart from assembling it (`Assembly`:
/// [`MultibodyError::NotConverged`] carries the iterations and the residual left).
#[derive(Debug, Clone, PartialEq, Error)]
pub enum ManipulatorError {
    /// Building the mechanism from the model.
    #[error("multibody model: {0}")]
    Model(#[source] MultibodyError),
    /// Assembly (Newton on the positions), velocities and accelerations. A singular solve
    /// there is a leg (serial) singularity.
    #[error("{}", stage_message(Stage::Assembly, .0))]
    Assembly(#[source] MultibodyError),
    /// The multipliers: torques and reactions. A singular solve is a platform singularity.
    #[error("{}", stage_message(Stage::Dynamics, .0))]
    Dynamics(#[source] MultibodyError),
    /// Forward dynamics. A singular solve is a platform singularity.
    #[error("{}", stage_message(Stage::Simulation, .0))]
    Simulation(#[source] MultibodyError),
    /// A task rate or acceleration is NaN or infinite.
    #[error("{name} = {value} is not a finite number")]
    NotFinite {
        /// Which input.
        name: &'static str,
        /// Its value.
        value: f64,
    },
}

impl ManipulatorError {
    /// The singularity a singular solve stands for: serial (a leg) in the assembly, parallel
    /// (the platform) in the dynamics and in every failure of forward dynamics; `None` for
    /// every other failure.
    pub fn singularity(&self) -> Option<crate::error::SingularityKind> {
        use crate::error::SingularityKind;
        match self {
            ManipulatorError::Assembly(MultibodyError::Singular { .. }) => {
                Some(SingularityKind::Serial)
            }
            ManipulatorError::Dynamics(MultibodyError::Singular { .. })
            | ManipulatorError::Simulation(_) => Some(SingularityKind::Parallel),
            _ => None,
        }
    }
}

#[derive(Clone, Copy)]
enum Stage {
    Assembly,
    Dynamics,
    Simulation,
}

/// The one-line message of an error at a stage: a singular solve is named as the singularity
/// it is (serial in the assembly, parallel in the dynamics), a failed Newton solve as an
/// assembly failure; every failure of forward dynamics stops the platform's motion.
fn stage_message(stage: Stage, e: &MultibodyError) -> String {
    use crate::error::SingularityKind;
    match e {
        _ if matches!(stage, Stage::Simulation) => format!(
            "{} singularity: multibody forward dynamics: {e}",
            SingularityKind::Parallel
        ),
        MultibodyError::Singular { .. } => {
            let kind = match stage {
                Stage::Assembly => SingularityKind::Serial,
                Stage::Dynamics | Stage::Simulation => SingularityKind::Parallel,
            };
            format!("{kind} singularity: multibody: {e}")
        }
        MultibodyError::NotFinite { what } => format!("{what} = NaN is not a finite number"),
        _ => format!("multibody assembly singularity: {e}"),
    }
}

/// A first guess of the assembly, given as data: leg angles θ_i, φ_i (rad) and a platform
/// placement (O7 in m, R; base frame). Newton converges to the assembly branch nearest to it
/// (e.g. the working mode of the leg angles).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AssemblyGuess {
    /// Lower-link angles θ_i (rad).
    pub theta: [f64; 3],
    /// Upper-link angles φ_i (rad).
    pub phi: [f64; 3],
    /// O7 (m, base frame).
    pub o7: Vector3<f64>,
    /// Platform orientation R (columns u, v, w in the base frame).
    pub rotation: Matrix3<f64>,
}

impl AssemblyGuess {
    /// The guess of leg angles (θ, φ) (rad) and a platform pose.
    pub fn new(theta: [f64; 3], phi: [f64; 3], pose: &Pose) -> AssemblyGuess {
        AssemblyGuess {
            theta,
            phi,
            o7: pose.o7,
            rotation: pose.rotation,
        }
    }
}

/// The principal moments of the leg links that the model does not give, as fractions of the
/// given moment I about the joint-axis direction (dimensionless, > 0).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LinkInertiaChoice {
    /// Moment about the link's own axis (x), as a fraction of I.
    pub axial: f64,
    /// Moment about the third principal axis (z = x × axis), as a fraction of I.
    pub transverse: f64,
}

impl Default for LinkInertiaChoice {
    /// A thin rod: transverse moment I, axial I/10.
    fn default() -> Self {
        LinkInertiaChoice {
            axial: 0.1,
            transverse: 1.0,
        }
    }
}

/// The 3-RRS as a multibody [`System`], with the indices of its parts.
#[derive(Debug, Clone)]
pub struct Manipulator {
    model: Model,
    system: System,
    lower: [usize; 3],
    upper: [usize; 3],
    platform: usize,
    payload: Option<usize>,
    base_joint: [usize; 3],
    elbow_joint: [usize; 3],
    sphere_joint: [usize; 3],
    weld: Option<usize>,
    hinge_driver: [usize; 3],
    task_driver: [usize; 3],
}

/// Per-call data of [`Manipulator`]: the solver workspace and the last state solved.
#[derive(Debug, Clone)]
pub struct ManipulatorData {
    ws: Workspace,
    state: State,
    acc: DVector<f64>,
    lambda: DVector<f64>,
}

impl ManipulatorData {
    /// The positions and velocities of every body after the last successful solve.
    pub fn state(&self) -> &State {
        &self.state
    }
    /// The body accelerations (a, α per body, base frame) after the last successful solve.
    pub fn acc(&self) -> &DVector<f64> {
        &self.acc
    }
    /// Mutable access to the state, e.g. to start an assembly from another guess.
    pub fn state_mut(&mut self) -> &mut State {
        &mut self.state
    }
}

/// The motion of the mechanism for a task state, as the multibody module finds it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ManipulatorMotion {
    /// Active joint angles θ_i (rad), rates (rad/s) and accelerations (rad/s²).
    pub theta: Vector3<f64>,
    /// θ̇ (rad/s).
    pub theta_dot: Vector3<f64>,
    /// θ̈ (rad/s²).
    pub theta_ddot: Vector3<f64>,
    /// O7 (m), its velocity (m/s) and acceleration (m/s²), base frame.
    pub o7: Vector3<f64>,
    /// Ȯ7 (m/s).
    pub o7_dot: Vector3<f64>,
    /// Ö7 (m/s²).
    pub o7_ddot: Vector3<f64>,
    /// Platform orientation R (columns u, v, w in the base frame).
    pub rotation: Matrix3<f64>,
    /// Platform angular velocity (rad/s) and acceleration (rad/s²), base frame.
    pub omega: Vector3<f64>,
    /// Platform angular acceleration (rad/s²).
    pub omega_dot: Vector3<f64>,
    /// Largest joint constraint residual after assembly (m or rad).
    pub residual: f64,
    /// Newton iterations of the assembly.
    pub iterations: usize,
}

/// Joint reactions of the 3-RRS: force (N) and couple (N·m) exerted by the parent body on the
/// child, base frame (see [`JointReaction`]). Parents: ground → lower link (base hinge), lower →
/// upper link (elbow), upper link → platform (sphere), platform → payload (weld).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ManipulatorReactions {
    /// Base hinges B_i (couple ⊥ axis; the actuator torque is in τ).
    pub base: [JointReaction; 3],
    /// Elbows E_i (couple ⊥ axis).
    pub elbow: [JointReaction; 3],
    /// Spheres S_i (couple zero).
    pub sphere: [JointReaction; 3],
    /// The weld of the payload to the platform, at the payload's COM.
    pub payload: Option<JointReaction>,
}

/// Inverse dynamics by the multibody module: torques, reactions and the motion.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ManipulatorDynamics {
    /// τ_i: torque actuator i applies to its lower link about model.joint_axis(i) (N·m).
    pub tau: Vector3<f64>,
    /// The joint reactions.
    pub reactions: ManipulatorReactions,
    /// The motion found.
    pub motion: ManipulatorMotion,
}

/// A sample of a forward-dynamics run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ManipulatorSample {
    /// Time (s).
    pub t: f64,
    /// Task coordinates (O7z, ψx, ψy) read from the platform (m, rad).
    pub x: Vector3<f64>,
    /// Their rates.
    pub x_dot: Vector3<f64>,
    /// Active joint angles θ (rad).
    pub theta: Vector3<f64>,
    /// θ̇ (rad/s).
    pub theta_dot: Vector3<f64>,
    /// Kinetic energy (J).
    pub kinetic: f64,
    /// Gravitational potential energy (J).
    pub potential: f64,
}

fn rot_zy(alpha: f64, angle: f64) -> UnitQuaternion<f64> {
    UnitQuaternion::from_axis_angle(&Vector3::z_axis(), alpha)
        * UnitQuaternion::from_axis_angle(&Vector3::y_axis(), angle)
}

impl Manipulator {
    /// Builds the mechanism of `model` with the default [`LinkInertiaChoice`].
    pub fn new(model: &Model) -> Result<Manipulator, ManipulatorError> {
        Manipulator::with_link_inertia(model, LinkInertiaChoice::default())
    }

    /// Builds the mechanism of `model` with the given unobservable link moments; a part the
    /// system builder refuses is a [`ManipulatorError::Model`].
    pub fn with_link_inertia(
        model: &Model,
        choice: LinkInertiaChoice,
    ) -> Result<Manipulator, ManipulatorError> {
        Manipulator::build(model, choice).map_err(ManipulatorError::Model)
    }

    fn build(model: &Model, choice: LinkInertiaChoice) -> Result<Manipulator, MultibodyError> {
        let mut b = SystemBuilder::new(Vector3::new(0.0, 0.0, -model.gravity()));
        let (l1, l2) = (model.l1(), model.l2());
        let (lo, up) = (model.lower_link(), model.upper_link());
        let link_inertia = |i: f64| {
            Matrix3::from_diagonal(&Vector3::new(choice.axial * i, i, choice.transverse * i))
        };
        let body_index = |id: BodyId| match id {
            BodyId::Body(k) => k,
            BodyId::Ground => unreachable!("add_body returns a body"),
        };
        let mut lower = [0; 3];
        let mut upper = [0; 3];
        for i in 0..3 {
            // A drive's rotor turns about the hinge axis (local y) with θ: its reflected
            // inertia N² J_m adds to the link's moment about that axis (exact for a fixed
            // axis: the rotor has no other motion).
            let mut lower_inertia = link_inertia(lo.inertia);
            if let Some(drive) = model.actuator() {
                lower_inertia[(1, 1)] += drive.reflected_inertia();
            }
            lower[i] = body_index(b.add_body(Body::new(
                &format!("lower link {}", i + 1),
                lo.mass,
                lower_inertia,
            )));
            upper[i] = body_index(b.add_body(Body::new(
                &format!("upper link {}", i + 1),
                up.mass,
                link_inertia(up.inertia),
            )));
        }
        let pl = model.platform();
        let dp = pl.com_uvw();
        let platform = body_index(b.add_body(Body::new("platform", pl.mass, pl.inertia_uvw())));
        let payload = model
            .payload()
            .map(|py| body_index(b.add_body(Body::new("payload", py.mass, py.inertia_uvw()))));
        let (ex, ey) = (Vector3::x(), Vector3::y());
        let mut base_joint = [0; 3];
        let mut elbow_joint = [0; 3];
        let mut sphere_joint = [0; 3];
        for i in 0..3 {
            let (lw, uw) = (BodyId::Body(lower[i]), BodyId::Body(upper[i]));
            base_joint[i] = b.add_joint(Joint::revolute(
                &format!("base hinge {}", i + 1),
                HingeEnd {
                    body: BodyId::Ground,
                    point: model.base_joint(i),
                    axis: model.joint_axis(i),
                    reference: model.radial(i),
                },
                HingeEnd {
                    body: lw,
                    point: Vector3::new(-lo.com_distance, 0.0, 0.0),
                    axis: ey,
                    reference: ex,
                },
            ));
            elbow_joint[i] = b.add_joint(Joint::revolute(
                &format!("elbow {}", i + 1),
                HingeEnd {
                    body: lw,
                    point: Vector3::new(l1 - lo.com_distance, 0.0, 0.0),
                    axis: ey,
                    reference: ex,
                },
                HingeEnd {
                    body: uw,
                    point: Vector3::new(-up.com_distance, 0.0, 0.0),
                    axis: ey,
                    reference: ex,
                },
            ));
            sphere_joint[i] = b.add_joint(Joint::spherical(
                &format!("sphere {}", i + 1),
                uw,
                BodyId::Body(platform),
                Vector3::new(l2 - up.com_distance, 0.0, 0.0),
                model.platform_joint(i) - dp,
            ));
        }
        let weld = payload.map(|k| {
            let off = model.payload().map_or(Vector3::zeros(), |p| p.com_uvw());
            b.add_joint(Joint::fixed(
                "payload weld",
                WeldEnd {
                    body: BodyId::Body(platform),
                    point: off - dp,
                    frame: Matrix3::identity(),
                },
                WeldEnd {
                    body: BodyId::Body(k),
                    point: Vector3::zeros(),
                    frame: Matrix3::identity(),
                },
            ))
        });
        let hinge_driver = base_joint.map(|joint| b.add_driver(Driver::JointAngle { joint }));
        let o7_in_platform = -dp;
        let task_driver = [
            b.add_driver(Driver::PointCoordinate {
                body: platform,
                point: o7_in_platform,
                direction: Vector3::z(),
            }),
            b.add_driver(Driver::EulerX { body: platform }),
            b.add_driver(Driver::EulerY { body: platform }),
        ];
        for joint in base_joint {
            b.add_actuator(Actuator { joint });
        }
        if model.external_load().is_some() {
            b.add_force(PointForce {
                body: platform,
                point: o7_in_platform,
                force: model.external_force(),
            });
        }
        Ok(Manipulator {
            model: model.clone(),
            system: b.build()?,
            lower,
            upper,
            platform,
            payload,
            base_joint,
            elbow_joint,
            sphere_joint,
            weld,
            hinge_driver,
            task_driver,
        })
    }

    /// The multibody system.
    pub fn system(&self) -> &System {
        &self.system
    }
    /// The model it was built from.
    pub fn model(&self) -> &Model {
        &self.model
    }
    /// Fresh per-call data.
    pub fn data(&self) -> ManipulatorData {
        let n = self.system.n();
        ManipulatorData {
            ws: Workspace::new(&self.system),
            state: State::new(&self.system),
            acc: DVector::zeros(n),
            lambda: DVector::zeros(n.max(self.system.max_rows())),
        }
    }
    /// Body indices of the lower links.
    pub fn lower_links(&self) -> [usize; 3] {
        self.lower
    }
    /// Body indices of the upper links.
    pub fn upper_links(&self) -> [usize; 3] {
        self.upper
    }
    /// Body index of the platform.
    pub fn platform(&self) -> usize {
        self.platform
    }
    /// Body index of the payload, if any.
    pub fn payload(&self) -> Option<usize> {
        self.payload
    }
    /// Joint indices of the base hinges.
    pub fn base_joints(&self) -> [usize; 3] {
        self.base_joint
    }
    /// Driver indices of the hinge angles θ_i.
    pub fn hinge_drivers(&self) -> [usize; 3] {
        self.hinge_driver
    }
    /// Driver indices of the task coordinates (O7z, ψx, ψy).
    pub fn task_drivers(&self) -> [usize; 3] {
        self.task_driver
    }
    /// O7 in the platform's body frame (m).
    pub fn o7_in_platform(&self) -> Vector3<f64> {
        -self.model.platform().com_uvw()
    }

    /// The prescribed task coordinates of a state.
    pub fn task_prescription(&self, state: &TaskState) -> [Prescribed; 3] {
        std::array::from_fn(|k| Prescribed {
            driver: self.task_driver[k],
            motion: Motion::new(state.x[k], state.x_dot[k], state.x_ddot[k]),
        })
    }

    /// Places every body from the leg angles (θ_i, φ_i) (rad) and a platform placement (O7 in m,
    /// R): the map from the SPEC's coordinates to the bodies, used for initial guesses.
    pub fn placements(
        &self,
        theta: &[f64; 3],
        phi: &[f64; 3],
        o7: &Vector3<f64>,
        rot: &Matrix3<f64>,
        pos: &mut [Placement],
    ) {
        let (lo, up) = (self.model.lower_link(), self.model.upper_link());
        for i in 0..3 {
            let ql = rot_zy(ALPHA[i], theta[i]);
            let qu = rot_zy(ALPHA[i], phi[i]);
            let bi = self.model.base_joint(i);
            let elbow = bi + ql * Vector3::x() * self.model.l1();
            pos[self.lower[i]] = Placement {
                r: bi + ql * Vector3::x() * lo.com_distance,
                q: ql,
            };
            pos[self.upper[i]] = Placement {
                r: elbow + qu * Vector3::x() * up.com_distance,
                q: qu,
            };
        }
        let com = self.model.platform().com_uvw();
        pos[self.platform] = Placement::from_matrix(o7 + rot * com, rot);
        if let (Some(k), Some(py)) = (self.payload, self.model.payload()) {
            pos[k] = Placement::from_matrix(o7 + rot * py.com_uvw(), rot);
        }
    }

    /// Writes a first guess of the assembly into `data`.
    pub fn set_guess(&self, data: &mut ManipulatorData, guess: &AssemblyGuess) {
        self.placements(
            &guess.theta,
            &guess.phi,
            &guess.o7,
            &guess.rotation,
            &mut data.state.pos,
        );
    }

    /// Assembles from the placements already in `data` and solves the driven velocities and
    /// accelerations for the task state (steps 1 and 2 of the module docs, without the guess).
    pub fn solve_motion_from_current(
        &self,
        data: &mut ManipulatorData,
        state: &TaskState,
    ) -> Result<ManipulatorMotion, ManipulatorError> {
        for (name, v) in [("x_dot", &state.x_dot), ("x_ddot", &state.x_ddot)] {
            if let Some(&value) = v.iter().find(|x| !x.is_finite()) {
                return Err(ManipulatorError::NotFinite { name, value });
            }
        }
        let task = self.task_prescription(state);
        let report = self
            .system
            .kinematics(&mut data.ws, &mut data.state, &mut data.acc, &task)
            .map_err(ManipulatorError::Assembly)?;
        Ok(self.read_motion(data, report.iterations))
    }

    /// Steps 1 and 2: the motion of every body for a task state, assembled from `guess`.
    pub fn solve_motion(
        &self,
        data: &mut ManipulatorData,
        state: &TaskState,
        guess: &AssemblyGuess,
    ) -> Result<ManipulatorMotion, ManipulatorError> {
        self.set_guess(data, guess);
        self.solve_motion_from_current(data, state)
    }

    fn read_motion(&self, data: &ManipulatorData, iterations: usize) -> ManipulatorMotion {
        let sys = &self.system;
        let st = &data.state;
        let hinge = self
            .hinge_driver
            .map(|d| sys.driver_motion(d, st, Some(&data.acc)));
        let k = self.platform;
        let pl = st.pos[k];
        let rot = pl.q.to_rotation_matrix().into_inner();
        let a = rot * self.o7_in_platform();
        let v = st.vel.fixed_rows::<3>(6 * k).into_owned();
        let w = st.vel.fixed_rows::<3>(6 * k + 3).into_owned();
        let acc = data.acc.fixed_rows::<3>(6 * k).into_owned();
        let alpha = data.acc.fixed_rows::<3>(6 * k + 3).into_owned();
        ManipulatorMotion {
            theta: Vector3::from_fn(|i, _| hinge[i].value),
            theta_dot: Vector3::from_fn(|i, _| hinge[i].rate),
            theta_ddot: Vector3::from_fn(|i, _| hinge[i].accel),
            o7: pl.r + a,
            o7_dot: v + w.cross(&a),
            o7_ddot: acc + alpha.cross(&a) + w.cross(&w.cross(&a)),
            rotation: rot,
            omega: w,
            omega_dot: alpha,
            residual: sys.constraint_residual(&st.pos),
            iterations,
        }
    }

    /// Step 3 on the motion already in `data` (from [`Manipulator::solve_motion`]): actuator torques
    /// and joint reactions.
    pub fn dynamics_of_current(
        &self,
        data: &mut ManipulatorData,
        motion: ManipulatorMotion,
    ) -> Result<ManipulatorDynamics, ManipulatorError> {
        let hinge: [Prescribed; 3] = std::array::from_fn(|i| Prescribed {
            driver: self.hinge_driver[i],
            motion: Motion::new(motion.theta[i], motion.theta_dot[i], motion.theta_ddot[i]),
        });
        self.system
            .multipliers(
                &mut data.ws,
                &data.state,
                &data.acc,
                &hinge,
                &[0.0; 3],
                &mut data.lambda,
            )
            .map_err(ManipulatorError::Dynamics)?;
        let m = self.system.joint_rows();
        let mut tau = Vector3::new(data.lambda[m], data.lambda[m + 1], data.lambda[m + 2]);
        if let Some(drive) = self.model.actuator() {
            // The drive's friction at the hinge rates of this motion (the rotor inertia is
            // in the lower links).
            for i in 0..3 {
                tau[i] += drive.friction_torque(motion.theta_dot[i]);
            }
        }
        let pos = &data.state.pos;
        let sys = &self.system;
        let reaction = |j: usize| sys.joint_reaction(pos, j, &data.lambda);
        let reactions = ManipulatorReactions {
            base: self.base_joint.map(reaction),
            elbow: self.elbow_joint.map(reaction),
            sphere: self.sphere_joint.map(reaction),
            payload: self.weld.map(reaction),
        };
        Ok(ManipulatorDynamics {
            tau,
            reactions,
            motion,
        })
    }

    /// Inverse dynamics of a task state: torques, reactions and motion (module docs),
    /// assembled from `guess`.
    pub fn inverse_dynamics(
        &self,
        data: &mut ManipulatorData,
        state: &TaskState,
        guess: &AssemblyGuess,
    ) -> Result<ManipulatorDynamics, ManipulatorError> {
        let motion = self.solve_motion(data, state, guess)?;
        self.dynamics_of_current(data, motion)
    }

    /// The torques the hinges receive when the actuators deliver `tau` (N·m) at `state`:
    /// `tau` less the drives' friction b θ̇ + f_c sat(θ̇/ε), Coulomb friction regularised for
    /// integration ([`crate::actuator`]); `tau` itself without an `[actuator]` section.
    pub fn applied_torques(&self, state: &State, tau: &Vector3<f64>) -> Vector3<f64> {
        let Some(drive) = self.model.actuator() else {
            return *tau;
        };
        let sys = &self.system;
        let th = self.hinge_driver.map(|d| sys.driver_motion(d, state, None));
        Vector3::from_fn(|i, _| tau[i] - drive.smooth_friction_torque(th[i].rate))
    }

    /// Kinetic and potential energy (J) of the state in `data`.
    pub fn energies(&self, state: &State) -> (f64, f64) {
        (
            self.system.kinetic_energy(state),
            self.system.potential_energy(&state.pos),
        )
    }

    /// A sample of a state: task coordinates and hinge angles read through the drivers.
    pub fn sample(&self, t: f64, state: &State) -> ManipulatorSample {
        let sys = &self.system;
        let x = self.task_driver.map(|d| sys.driver_motion(d, state, None));
        let th = self.hinge_driver.map(|d| sys.driver_motion(d, state, None));
        let (kinetic, potential) = self.energies(state);
        ManipulatorSample {
            t,
            x: Vector3::from_fn(|i, _| x[i].value),
            x_dot: Vector3::from_fn(|i, _| x[i].rate),
            theta: Vector3::from_fn(|i, _| th[i].value),
            theta_dot: Vector3::from_fn(|i, _| th[i].rate),
            kinetic,
            potential,
        }
    }

    /// Forward dynamics: from the task state `start` (position and velocity; ẍ is ignored),
    /// assembled from `guess`, runs `steps` RK4 steps of `opts.dt` under the actuator torques
    /// `torques(t)` (N·m, conjugate to θ), calling `observe` at the start and after every
    /// step. Returns the constraint drift.
    pub fn simulate(
        &self,
        start: &TaskState,
        guess: &AssemblyGuess,
        steps: usize,
        opts: &ForwardOptions,
        mut torques: impl FnMut(f64) -> Vector3<f64>,
        mut observe: impl FnMut(&ManipulatorSample),
    ) -> Result<DriftReport, ManipulatorError> {
        let mut data = self.data();
        let start = TaskState {
            x_ddot: Vector3::zeros(),
            ..*start
        };
        self.solve_motion(&mut data, &start, guess)?;
        let mut fw = ForwardWorkspace::new(&self.system);
        let mut state = data.state.clone();
        self.system
            .simulate(
                &mut fw,
                &mut state,
                0.0,
                steps,
                opts,
                |t, s, out| out.copy_from_slice(self.applied_torques(s, &torques(t)).as_slice()),
                |t, s| observe(&self.sample(t, s)),
            )
            .map_err(ManipulatorError::Simulation)
    }
}
