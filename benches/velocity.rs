//! Criterion benchmarks of the velocity and acceleration maps (SPEC §3.3). Run with
//! `cargo bench --bench velocity`; the figures of `rrs3 bench` (`velocity_ns`) time the same
//! task → joint operation.

use criterion::{criterion_group, criterion_main, Criterion};
use nalgebra::Vector3;
use rrs3::kinematics::acceleration::task_accelerations;
use rrs3::kinematics::inverse::{inverse_kinematics_mode, WorkingMode};
use rrs3::kinematics::singularity::singularity_measures;
use rrs3::kinematics::velocity::KinematicState;
use rrs3::{Model, Pose};
use std::hint::black_box;

fn velocity(c: &mut Criterion) {
    let model = Model::default();
    let x = Vector3::new(0.9, (-10f64).to_radians(), 15f64.to_radians());
    let x_dot = Vector3::new(0.1, 0.349, -0.1745);
    let x_ddot = Vector3::new(0.5, -0.873, 1.396);
    let pose = Pose::new(&model, x.x, x.y, x.z).unwrap();
    let joints = inverse_kinematics_mode(&model, &pose, WorkingMode::OOO).unwrap();
    let state = KinematicState::new(&model, &pose, &joints, &x_dot).unwrap();
    let motion = state.motion(&x_ddot);

    c.bench_function("task_to_joint_state_from_x", |b| {
        b.iter(|| {
            KinematicState::from_task(&model, black_box(&x), black_box(&x_dot), WorkingMode::OOO)
                .map(|s| s.motion(black_box(&x_ddot)))
        })
    });
    c.bench_function("task_to_joint_state_from_pose_and_ik", |b| {
        b.iter(|| {
            KinematicState::new(
                &model,
                black_box(&pose),
                black_box(&joints),
                black_box(&x_dot),
            )
        })
    });
    c.bench_function("joint_to_task_accelerations", |b| {
        b.iter(|| {
            task_accelerations(
                &model,
                black_box(&pose),
                black_box(&joints),
                black_box(&motion.theta_dot),
                black_box(&motion.theta_ddot),
            )
        })
    });
    c.bench_function("singularity_measures", |b| {
        b.iter(|| singularity_measures(&model, black_box(&pose), black_box(&joints)))
    });
}

criterion_group!(benches, velocity);
criterion_main!(benches);
