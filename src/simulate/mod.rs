//! Forward dynamics and control: the reduced 3-DOF equations of motion ([`reduced`]), plants
//! on either the reduced model or the multibody module ([`plant`]), computed-torque and PD
//! controllers ([`control`]), open- and closed-loop runs with torque limits and sensor noise
//! ([`run`]), torque tables for open-loop input ([`torque_table`]), and the open- and
//! closed-loop tracking studies a report embeds ([`tracking`]; their figures are in
//! [`crate::report::simulation_figures`]).
//!
//! ```
//! use rrs3::kinematics::inverse::WorkingMode;
//! use rrs3::simulate::tracking::{control_run, ControlOptions, ControllerKind};
//! use rrs3::trajectory::Trajectory;
//! use rrs3::Model;
//!
//! let model = Model::default();
//! // The first segment (1 s) of the default trajectory under computed-torque control at 1 kHz.
//! let traj = Trajectory::new(Trajectory::default().waypoints()[..2].to_vec(), None).unwrap();
//! let run = control_run(&model, &traj, WorkingMode::OOO, ControllerKind::ComputedTorque,
//!                       &ControlOptions::default()).unwrap();
//! assert!(run.completed());
//! assert!(run.max_abs_error().x < 1e-5); // m: the 1 kHz zero-order hold leaves about 5 µm
//! ```

pub mod control;
pub mod plant;
pub mod reduced;
pub mod run;
pub mod torque_table;
pub mod tracking;
