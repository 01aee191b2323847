//! Forward dynamics and control (the reduced 3-DOF model; the multibody module has its own
//! integrator).

pub mod control;
pub mod reduced;
