//! Inverse dynamics of many independent task states: the virtual-work torques (SPEC §4.1) of
//! a slice of states written into a slice of results, on the calling thread
//! ([`virtual_work_serial`], no heap allocation on success) or over every core in chunks of
//! `CHUNK` states ([`virtual_work_parallel`], rayon). Both run the four-lane kernel of
//! [`super::batch_simd`]: each result equals [`virtual_work::inverse_dynamics`] of its state to
//! rounding, and where that fails (or a state is near a singularity or the edge of the
//! reach) it is that very result.

use nalgebra::Vector3;
use rayon::prelude::*;

use super::batch_simd::{virtual_work_lanes, VirtualWorkLanes};
use super::DynamicsError;
use super::TaskState;
use crate::Model;

/// States per parallel task of [`virtual_work_parallel`].
pub(crate) const CHUNK: usize = 1024;

/// τ (N·m) of `states[k]` into `out[k]`, on this thread.
///
/// # Panics
/// If the slices differ in length.
pub fn virtual_work_serial(
    model: &Model,
    states: &[TaskState],
    out: &mut [Result<Vector3<f64>, DynamicsError>],
) {
    virtual_work_lanes(&VirtualWorkLanes::new(model), model, states, out);
}

/// τ (N·m) of `states[k]` into `out[k]`, in chunks of `CHUNK` states over rayon's pool.
///
/// # Panics
/// If the slices differ in length.
pub fn virtual_work_parallel(
    model: &Model,
    states: &[TaskState],
    out: &mut [Result<Vector3<f64>, DynamicsError>],
) {
    assert_eq!(states.len(), out.len(), "one result per state");
    let lanes = VirtualWorkLanes::new(model);
    states
        .par_chunks(CHUNK)
        .zip(out.par_chunks_mut(CHUNK))
        .for_each(|(s, o)| virtual_work_lanes(&lanes, model, s, o));
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dynamics::virtual_work;
    use crate::state::WorkingMode;

    #[test]
    fn batches_equal_the_scalar_method_to_rounding() {
        let model = Model::default();
        let states: Vec<TaskState> = (0..5000)
            .map(|k| {
                let t = k as f64 * 1e-3;
                TaskState {
                    x: Vector3::new(0.85 + 0.1 * t.sin(), 0.2 * (3.0 * t).sin(), -0.15 * t.cos()),
                    x_dot: Vector3::new(0.1 * t.cos(), 0.6 * (3.0 * t).cos(), 0.15 * t.sin()),
                    x_ddot: Vector3::new(-0.1 * t.sin(), -1.8 * (3.0 * t).sin(), 0.15 * t.cos()),
                    mode: WorkingMode::from_index(k % 8),
                }
            })
            .collect();
        let mut serial = vec![Ok(Vector3::zeros()); states.len()];
        let mut parallel = serial.clone();
        virtual_work_serial(&model, &states, &mut serial);
        virtual_work_parallel(&model, &states, &mut parallel);
        let mut ok = 0;
        assert_eq!(serial, parallel);
        for (k, s) in states.iter().enumerate() {
            let want = virtual_work::inverse_dynamics(&model, s);
            match (&serial[k], &want) {
                // Far from singularities (the full comparison is tests/batch_kernels.rs).
                (Ok(got), Ok(w)) => assert!((got - w).amax() <= 1e-13 * w.amax(), "state {k}"),
                _ => assert_eq!(serial[k], want, "state {k}"),
            }
            ok += usize::from(want.is_ok());
        }
        assert!(ok > 1000, "only {ok} states solved");
    }
}
