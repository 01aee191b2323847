//! Criterion benchmarks of the kinematic hot paths on the default model (SPEC §2.3):
//! inverse kinematics of one pose (all 8 working modes) and forward kinematics of one θ
//! (every real assembly mode, refined). The model and inputs are built outside the timed
//! closures. Run with `cargo bench --bench hot_paths`; `rrs3 bench` gives the same figures
//! without criterion.

use std::hint::black_box;

use criterion::{criterion_group, criterion_main, Criterion};
use rrs3::kinematics::forward::forward_kinematics;
use rrs3::kinematics::inverse::{
    inverse_kinematics, inverse_kinematics_cos_sin, inverse_kinematics_mode, WorkingMode,
};
use rrs3::{Model, Pose};

fn kinematics(c: &mut Criterion) {
    let model = Model::default();
    // The worked example of SPEC §3.1: x = (0.9 m, −10°, 15°).
    let pose = Pose::new(&model, 0.9, (-10f64).to_radians(), 15f64.to_radians()).unwrap();
    let theta = inverse_kinematics_mode(&model, &pose, WorkingMode::OOO)
        .unwrap()
        .theta;
    c.bench_function("ik_all_8_modes", |b| {
        b.iter(|| inverse_kinematics(&model, black_box(&pose)))
    });
    // The same without angles: cosines and sines of θ, φ (trigonometry-free legs).
    c.bench_function("ik_all_8_modes_cos_sin", |b| {
        b.iter(|| inverse_kinematics_cos_sin(&model, black_box(&pose)))
    });
    c.bench_function("fk_worked_example", |b| {
        b.iter(|| forward_kinematics(&model, black_box(&theta)))
    });
    // A second θ with another count of modes (the lower links level, 4 modes).
    let level = [0.0, 0.0, 0.0];
    c.bench_function("fk_theta_zero", |b| {
        b.iter(|| forward_kinematics(&model, black_box(&level)))
    });
}

criterion_group!(benches, kinematics);
criterion_main!(benches);
