//! Criterion benchmarks of the workspace layer on the default model (SPEC §2.3), mode ooo, at
//! the home height: one 201×201 map with every measure, the tilt capacity over 720 azimuths,
//! and the whole 3-D study (heave range, 41 heights, volume). The evaluator and buffers are
//! built outside the timed closures. Run with `cargo bench --bench workspace`; `rrs3 bench`
//! gives the same figures (`workspace_map_201_ms`, `tilt_capacity_ms`, `workspace_3d_ms`).

use std::hint::black_box;

use criterion::{criterion_group, criterion_main, Criterion};
use rrs3::kinematics::inverse::WorkingMode;
use rrs3::workspace::{tilt_capacity, volume_study, Evaluator, Thresholds, WorkspaceMap};
use rrs3::Model;

fn workspace(c: &mut Criterion) {
    let model = Model::default();
    let ev = Evaluator::new(&model, WorkingMode::OOO, Thresholds::default()).unwrap();
    let z = ev.home()[0];
    let t = 40f64.to_radians();
    let mut map = WorkspaceMap::compute(&ev, z, t, 201).unwrap();
    let mut g = c.benchmark_group("workspace");
    g.sample_size(10);
    g.bench_function("workspace_map_201", |b| {
        b.iter(|| map.recompute(&ev, black_box(z)))
    });
    g.bench_function("tilt_capacity", |b| {
        b.iter(|| tilt_capacity(&ev, black_box(z), 720).unwrap())
    });
    g.bench_function("workspace_3d", |b| {
        b.iter(|| volume_study(&ev, black_box(t), 41, 101, 720).unwrap())
    });
    g.finish();
}

criterion_group!(benches, workspace);
criterion_main!(benches);
