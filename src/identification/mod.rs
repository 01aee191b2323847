//! Identification of the dynamic parameters from measured joint angles and torques.
//!
//! - [`regressor`]: τ = Y(x, ẋ, ẍ) π + τ_F, linear in the standard parameters π;
//! - [`base`]: the identifiable combinations b = K π (base parameters), named and printed;
//! - [`sampling`]: seeded random states of a model's workspace.

pub mod base;
pub mod estimate;
pub mod filter;
pub mod measurements;
pub mod regressor;
pub mod sampling;
pub mod synthetic;

use nalgebra::Matrix3;

/// The platform-and-payload inertia about O7 (kg·m², uvw) held in standard parameters π.
pub fn platform_body_matrix(pi: &regressor::StandardParameters) -> Matrix3<f64> {
    let p = regressor::PLATFORM + 4;
    crate::platform_body::inertia_matrix(&[
        pi[p],
        pi[p + 1],
        pi[p + 2],
        pi[p + 3],
        pi[p + 4],
        pi[p + 5],
    ])
}
