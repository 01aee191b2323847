//! Criterion benchmarks of the forward dynamics: one evaluation of the reduced model's
//! accelerations (analytic and from four inverse-dynamics evaluations), one RK4 step, and
//! 1 s of computed-torque control of the default trajectory at 1 kHz. Models, trajectories
//! and states are built outside the timed loops. Run with `cargo bench --bench simulate`.

use criterion::{criterion_group, criterion_main, Criterion};
use nalgebra::Vector3;
use std::hint::black_box;

use rrs3::kinematics::inverse::WorkingMode;
use rrs3::simulate::control::{ComputedTorque, ComputedTorqueGains};
use rrs3::simulate::plant::ReducedPlant;
use rrs3::simulate::reduced::{rk4_step, ReducedModel, ReducedState};
use rrs3::simulate::run::{run_closed_loop, SimOptions};
use rrs3::simulate::tracking::start_state;
use rrs3::trajectory::Trajectory;
use rrs3::Model;

fn bench_reduced(c: &mut Criterion) {
    let model = Model::default();
    let mode = WorkingMode::OOO;
    let x = Vector3::new(0.9, (-10f64).to_radians(), 15f64.to_radians());
    let x_dot = Vector3::new(0.1, 0.3, -0.2);
    let tau = Vector3::new(-600.0, -400.0, -500.0);
    let analytic = ReducedModel::new(&model, mode);
    let evaluated =
        ReducedModel::evaluated(&model, mode, rrs3::dynamics::virtual_work::inverse_dynamics);
    c.bench_function("reduced_acceleration_analytic", |b| {
        b.iter(|| analytic.acceleration(black_box(&x), black_box(&x_dot), black_box(&tau)))
    });
    c.bench_function("reduced_acceleration_four_id_evaluations", |b| {
        b.iter(|| evaluated.acceleration(black_box(&x), black_box(&x_dot), black_box(&tau)))
    });
    let s = ReducedState { x, x_dot };
    c.bench_function("reduced_rk4_step_1ms", |b| {
        b.iter(|| rk4_step(&analytic, 0.0, black_box(&s), 1e-3, &mut |_, _| Ok(tau)))
    });
}

fn bench_closed_loop(c: &mut Criterion) {
    let model = Model::default();
    let mode = WorkingMode::OOO;
    let trajectory = Trajectory::default();
    let sim = SimOptions {
        duration: 1.0,
        ..SimOptions::default()
    };
    let mut group = c.benchmark_group("closed_loop");
    group.sample_size(20);
    group.bench_function("computed_torque_1s_at_1khz", |b| {
        b.iter(|| {
            let mut plant =
                ReducedPlant::new(ReducedModel::new(&model, mode), start_state(&trajectory), 1);
            let mut ctrl = ComputedTorque::new(
                ReducedModel::new(&model, mode),
                &trajectory,
                ComputedTorqueGains::default(),
            );
            run_closed_loop(&mut plant, &mut ctrl, &trajectory, black_box(&sim))
        })
    });
    group.finish();
}

criterion_group!(benches, bench_reduced, bench_closed_loop);
criterion_main!(benches);
