//! Position, velocity and acceleration kinematics (SPEC §3).

pub mod acceleration;
pub mod forward;
pub mod inverse;
pub mod poly;
pub mod singularity;
pub mod velocity;
