//! The `rrs3 bench` entry of the design loop: `design_per_s`, designs evaluated per second
//! (every core) on the example design problem ([`crate::design::EXAMPLE_DESIGN_TOML`]).

use std::path::Path;

use super::bench::{time_per_call, BenchConfig, BenchResult};
use crate::design::{sweep, Design, EXAMPLE_DESIGN_TOML};

/// Samples per timed sweep.
pub const BENCH_SAMPLES: u64 = 64;

/// `design_per_s`: samples 0..64 of the example design (tilt capacity at 3 heights with 720
/// azimuths, the default trajectory at 100 Hz by virtual work), every core.
pub fn bench_entry(cfg: &BenchConfig) -> BenchResult {
    let design = Design::from_toml_str(EXAMPLE_DESIGN_TOML, "<example design>", Path::new("."))
        .expect("the embedded example design is valid");
    let n = if cfg.batch_seconds < 0.01 {
        8
    } else {
        BENCH_SAMPLES
    };
    let once = BenchConfig {
        batches: cfg.batches.min(3),
        batch_seconds: 0.0,
    };
    let seconds = time_per_call(&once, || sweep(&design, 0..n).map(|v| v.len()));
    BenchResult {
        key: "design_per_s",
        value: n as f64 / seconds,
        what: "designs per second, example design (tilt capacity at 3 heights x 720 azimuths, default trajectory at 100 Hz), all cores",
    }
}
