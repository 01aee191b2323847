//! Identification of the dynamic parameters from measured joint angles and torques.
//!
//! - [`regressor`]: τ = Y(x, ẋ, ẍ) π + τ_F, linear in the standard parameters π;
//! - [`base`]: the identifiable combinations b = K π (base parameters), named and printed;
//! - [`sampling`]: seeded random states of a model's workspace.

pub mod base;
pub mod regressor;
pub mod sampling;
