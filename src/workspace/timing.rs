//! The `rrs3 bench` entries of the workspace layer: one 201×201 map with every measure, the
//! tilt capacity at one height (720 azimuths) and the whole 3-D study, each on every core.

use crate::bench::{time_per_call, BenchConfig, BenchResult};
use crate::kinematics::inverse::WorkingMode;
use crate::Model;

use super::{tilt_capacity, volume_study, Evaluator, Thresholds, WorkspaceError, WorkspaceMap};

/// The entries `workspace_map_201_ms`, `tilt_capacity_ms` and `workspace_3d_ms` on `model` in
/// mode ooo at its home height, with the default thresholds and T = 40°.
pub fn bench_entries(model: &Model, cfg: &BenchConfig) -> Result<Vec<BenchResult>, WorkspaceError> {
    let ev = Evaluator::new(model, WorkingMode::OOO, Thresholds::default())?;
    let z = ev.home()[0];
    let t = 40f64.to_radians();
    let slow = BenchConfig {
        batches: cfg.batches.min(9),
        batch_seconds: 0.0,
    };
    let mut map = WorkspaceMap::compute(&ev, z, t, 201)?;
    let mut out = vec![BenchResult {
        key: "workspace_map_201_ms",
        value: 1e3
            * time_per_call(&slow, || {
                map.recompute(&ev, std::hint::black_box(z));
                map.cells.len()
            }),
        what: "one 201x201 map at the home height, every measure (both cores)",
    }];
    tilt_capacity(&ev, z, 720)?;
    out.push(BenchResult {
        key: "tilt_capacity_ms",
        value: 1e3 * time_per_call(&slow, || tilt_capacity(&ev, std::hint::black_box(z), 720)),
        what: "tilt capacity at the home height, 720 azimuths bisected to 1e-7 rad (both cores)",
    });
    let once = BenchConfig {
        batches: cfg.batches.min(3),
        batch_seconds: 0.0,
    };
    out.push(BenchResult {
        key: "workspace_3d_ms",
        value: 1e3 * time_per_call(&once, || volume_study(&ev, t, 41, 101, 720)),
        what: "heave range, tilt capacity at 41 heights (720 azimuths), volume from 41 maps of 101x101",
    });
    Ok(out)
}
