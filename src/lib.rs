//! # rrs3
//!
//! Complete kinematic and dynamic analysis of 3-RRS spatial parallel manipulators: every
//! inverse-kinematics branch and forward assembly mode, analytic velocity and acceleration
//! maps, inverse dynamics by two independent methods, an independent multibody check,
//! trajectories, plots and forward dynamics. SI units throughout (m, rad, kg, N, N·m).
//!
//! Frames and sign conventions follow the specification: base frame O0-xyz with z up,
//! legs at α = 0°, 120°, 240°, absolute link angles θ (lower) and φ (upper) measured from the
//! horizontal radial direction, positive pointing the link downwards; platform orientation
//! R = X(ψx)·Y(ψy)·Z(ψz).
//!
//! ```
//! use rrs3::{Model, Pose, kinematics::inverse::{inverse_kinematics_mode, WorkingMode}};
//! let model = Model::default();
//! let pose = Pose::new(&model, 0.9, (-10f64).to_radians(), 15f64.to_radians()).unwrap();
//! let sol = inverse_kinematics_mode(&model, &pose, WorkingMode::OOO).unwrap();
//! assert!((sol.theta[0].to_degrees() + 27.83).abs() < 0.01);
//! ```

#![warn(missing_docs)]

pub mod actuator;
pub mod analysis;
pub mod atomic_file;
pub mod csv_table;
pub mod design;
pub mod dynamics;
pub mod error;
pub mod identification;
pub mod input_file;
pub mod kinematics;
pub mod limits;
pub mod mjcf;
pub mod model;
pub mod multibody;
pub mod orientation;
pub mod platform_body;
pub mod pose;
pub mod report;
pub mod simulate;
pub mod state;
pub mod trajectory;
pub mod workspace;

pub use dynamics::DynamicsError;
pub use error::{KinematicsError, ModelError, SingularityKind};
pub use model::Model;
pub use pose::Pose;
