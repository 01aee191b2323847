//! The analysis layer, on top of the algorithms: the inverse-dynamics methods behind one
//! interface and their batches ([`method`]), the checks a report shows ([`checks`]), the
//! velocity analysis of one configuration ([`velocity`]), the optimal excitation trajectories
//! of `rrs3 excite` ([`excitation`]), the workspace study of the paper ([`workspace_study`])
//! and the timed entries of `rrs3 bench` ([`bench`]).
//! Reports ([`crate::report`]) render what this
//! layer computes.

pub mod bench;
pub mod checks;
pub mod design_bench;
pub mod excitation;
pub mod method;
pub mod paper;
pub mod trajectory;
pub mod velocity;
pub mod workspace_study;

pub use method::{inverse_dynamics_batch, InverseDynamics, Method};
