//! Workspace, joint limits and singularity maps: where the machine can go.
//!
//! Every function works at one working mode and on the pose-level functions of the
//! kinematics and dynamics layers:
//!
//! - [`measures`]: what a pose is measured by — reachability (and which leg fails), signed
//!   limit margins, the serial and parallel singularity measures, the conditioning and extreme
//!   speed ratios of the normalised task Jacobian Ĵ = J_θ·diag(1, 1/p, 1/p), the static
//!   actuator torques, and the *usable* flag.
//! - [`map`]: N×N maps over (ψx, ψy) at one height, and the usable area connected to the home
//!   orientation.
//! - [`loci`]: the singularity curves (parallel: det A = 0; serial: a leg's reach boundary),
//!   and the outlines of the usable region and of the joint limits.
//! - [`kernel`]: the fast usable-pose kernel (trigonometry-free serial and parallel measures,
//!   a certified bound before the closed-form singular values), equal to the reference test.
//! - [`capacity`]: tilt capacity per azimuth (rays bisected to 1e-7 rad), the zero-tilt heave
//!   range (bisected to 1e-7 m), the computed home pose, and the usable volume.

pub mod capacity;
pub mod kernel;
mod lanes;
pub mod loci;
pub mod map;
pub mod measures;

pub use capacity::{
    heave_range, home_pose, ray_capacity, ray_capacity_below, tilt_capacity, tilt_capacity_min,
    usable_volume, volume_study, TiltCapacity, VolumeStudy,
};
pub use loci::{extract_loci, outline, zero_curves, Loci, LocusKind, Outlines};
pub use map::{usable_area, WorkspaceMap};
pub use measures::{Evaluator, LimitBreach, PoseMeasures, Thresholds};

use thiserror::Error;

use crate::KinematicsError;

/// A workspace study that cannot be made.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum WorkspaceError {
    /// An argument is out of its range.
    #[error("{what} = {value} {why}")]
    BadInput {
        /// The argument's name.
        what: &'static str,
        /// Its value.
        value: f64,
        /// The rule it breaks.
        why: &'static str,
    },
    /// The home pose (given or computed) is not usable.
    #[error("home pose (z = {z} m, psi_x = {psi_x} rad, psi_y = {psi_y} rad) is not usable in mode {mode}: {why}")]
    HomeNotUsable {
        /// O7z (m).
        z: f64,
        /// ψx (rad).
        psi_x: f64,
        /// ψy (rad).
        psi_y: f64,
        /// The working mode.
        mode: String,
        /// What fails there.
        why: String,
    },
    /// No zero-tilt pose between 0 and l1 + l2 is usable, so no home can be computed.
    #[error("no usable zero-tilt pose between z = 0 and z = l1 + l2 = {height} m in mode {mode}: the model has no home (give one with the home key)")]
    NoHome {
        /// l1 + l2 (m).
        height: f64,
        /// The working mode.
        mode: String,
    },
    /// The kinematics failed where it must not.
    #[error(transparent)]
    Kinematics(#[from] KinematicsError),
}
