//! Criterion benchmarks of the inverse-dynamics methods: one task state (x, ẋ, ẍ) to the
//! actuator torques τ, kinematics included. The model, the state and (for the multibody
//! module) the mechanism and its workspace are built outside the timed loop. Run with
//! `cargo bench --bench dynamics`; `rrs3 bench` times the same calls (`id_virtual_work_ns`,
//! `id_lagrange_ns`, `id_multibody_ns`).

use criterion::{criterion_group, criterion_main, Criterion};
use nalgebra::Vector3;
use std::hint::black_box;

use rrs3::analysis::method::{InverseDynamics, Multibody};
use rrs3::analysis::Method;
use rrs3::dynamics::batch::virtual_work_parallel;
use rrs3::dynamics::{lagrange, virtual_work, TaskState};
use rrs3::kinematics::inverse::WorkingMode;
use rrs3::kinematics::velocity::KinematicState;
use rrs3::Model;

fn state() -> TaskState {
    TaskState {
        x: Vector3::new(0.9, (-10f64).to_radians(), 15f64.to_radians()),
        x_dot: Vector3::new(0.1, 0.2, -0.3),
        x_ddot: Vector3::new(0.5, -1.0, 1.5),
        mode: WorkingMode::OOO,
    }
}

fn bench_virtual_work(c: &mut Criterion) {
    let model = Model::default();
    let s = state();
    c.bench_function("virtual_work_inverse_dynamics", |b| {
        b.iter(|| virtual_work::inverse_dynamics(&model, black_box(&s)))
    });
    // The loads and the J_θᵀ solve alone, on a prepared kinematic state.
    let ks = KinematicState::from_task(&model, &s.x, &s.x_dot, s.mode).unwrap();
    c.bench_function("virtual_work_torques_of_kinematic_state", |b| {
        b.iter(|| virtual_work::torques(&model, black_box(&ks), black_box(&s.x_ddot)))
    });
}

/// 10⁶ states about `state()` through the batch kernel over every core; criterion reports the
/// time of the whole batch (states/s = 10⁶ / that time, `batch_id_states_per_s` of `rrs3 bench`).
fn bench_batch(c: &mut Criterion) {
    let model = Model::default();
    let n = 1_000_000;
    let states: Vec<TaskState> = (0..n)
        .map(|k| {
            let t = k as f64 / n as f64;
            let mut s = state();
            s.x += Vector3::new(0.05 * t, 0.05 * (7.0 * t).sin(), -0.05 * t);
            s
        })
        .collect();
    let mut out = vec![Ok(Vector3::zeros()); n];
    let mut group = c.benchmark_group("batch");
    group.sample_size(10);
    group.throughput(criterion::Throughput::Elements(n as u64));
    group.bench_function("virtual_work_1e6_states_parallel", |b| {
        b.iter(|| virtual_work_parallel(&model, black_box(&states), &mut out))
    });
    group.finish();
}

fn bench_lagrange(c: &mut Criterion) {
    let model = Model::default();
    let s = state();
    c.bench_function("lagrange_inverse_dynamics", |b| {
        b.iter(|| lagrange::inverse_dynamics(&model, black_box(&s)))
    });
    c.bench_function("lagrange_solve_with_multipliers", |b| {
        b.iter(|| lagrange::solve(&model, black_box(&s)))
    });
}

fn bench_multibody(c: &mut Criterion) {
    let model = Model::default();
    let s = state();
    let mut ws = Multibody.prepare(&model).unwrap();
    c.bench_function("multibody_inverse_dynamics_prepared", |b| {
        b.iter(|| Multibody.torques(&model, &mut ws, black_box(&s)))
    });
    // Through the dispatch, which builds the mechanism on every call.
    c.bench_function("multibody_inverse_dynamics_with_build", |b| {
        b.iter(|| Method::Multibody.inverse_dynamics(&model, black_box(&s)))
    });
}

criterion_group!(
    benches,
    bench_virtual_work,
    bench_batch,
    bench_lagrange,
    bench_multibody
);
criterion_main!(benches);
