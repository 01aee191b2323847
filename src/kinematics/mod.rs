//! Position, velocity and acceleration kinematics (SPEC §3).

pub mod inverse;
