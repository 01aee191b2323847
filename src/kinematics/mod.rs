//! Position, velocity and acceleration kinematics (SPEC §3).

pub mod forward;
pub mod inverse;
pub mod poly;
