//! Criterion benchmarks of the inverse-dynamics methods: one task state (x, ẋ, ẍ) to the
//! actuator torques τ, kinematics included. The model and state are built outside the timed
//! loop. Run with `cargo bench --bench dynamics`.

use criterion::{criterion_group, criterion_main, Criterion};
use nalgebra::Vector3;
use std::hint::black_box;

use rrs3::dynamics::{lagrange, TaskState};
use rrs3::kinematics::inverse::WorkingMode;
use rrs3::Model;

fn state() -> TaskState {
    TaskState {
        x: Vector3::new(0.9, (-10f64).to_radians(), 15f64.to_radians()),
        x_dot: Vector3::new(0.1, 0.2, -0.3),
        x_ddot: Vector3::new(0.5, -1.0, 1.5),
        mode: WorkingMode::OOO,
    }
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

criterion_group!(benches, bench_lagrange);
criterion_main!(benches);
