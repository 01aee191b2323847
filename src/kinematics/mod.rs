//! Position, velocity and acceleration kinematics (SPEC §3).

pub mod acceleration;
pub mod inverse;
pub mod singularity;
pub mod velocity;
