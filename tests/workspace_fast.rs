//! The trigonometry-free measures of a pose (the map cells, `Evaluator::measure`) against the
//! kept reference `Evaluator::measure_reference` (joint angles, kinematic state, generalized
//! loads): over seeded random poses on several geometries, in every working mode, with and
//! without joint limits, and near the serial and parallel singularities.

mod common;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rrs3::kinematics::inverse::WorkingMode;
use rrs3::limits::{Limits, SphereAxis};
use rrs3::workspace::{Evaluator, PoseMeasures, Thresholds, WorkspaceMap};
use rrs3::Model;

/// Relative tolerance of the values built from the circle intersection's cosines and sines.
const TOL: f64 = 1e-13;

/// The models: the default, every limit set (both socket-axis kinds), a platform centre of
/// mass off its axis with a payload, and three other leg geometries.
fn models() -> Vec<(String, Model)> {
    let d = Model::default();
    let limits = |axis| Limits {
        theta: Some([-0.9, -0.3]),
        elbow: Some([-2.05, -1.6]),
        sphere_cone: Some(0.5),
        sphere_axis: Some(axis),
    };
    let mut out = vec![
        ("default".to_string(), d.clone()),
        (
            "limits, home axis".to_string(),
            d.clone().with_limits(limits(SphereAxis::Home)).unwrap(),
        ),
        (
            "limits, corner axis".to_string(),
            d.clone()
                .with_limits(limits(SphereAxis::Corner([0.1, 0.0, 0.995])))
                .unwrap(),
        ),
        (
            "general platform".to_string(),
            common::general_platform_model(),
        ),
    ];
    out.extend(common::leg_length_variants(&d));
    out
}

/// The evaluators of a model in every mode: the default thresholds where the home is usable
/// with them, else none (only the limits and the reach decide), else the limits-only
/// evaluator.
fn evaluators(model: &Model) -> Vec<Evaluator<'_>> {
    WorkingMode::all()
        .into_iter()
        .filter_map(|mode| {
            Evaluator::new(model, mode, Thresholds::default())
                .or_else(|_| {
                    Evaluator::new(
                        model,
                        mode,
                        Thresholds {
                            min_serial: 0.0,
                            min_parallel: 0.0,
                        },
                    )
                })
                .or_else(|_| Evaluator::limits_only(model, mode))
                .ok()
        })
        .collect()
}

/// The largest normalised differences seen, per quantity.
#[derive(Default, Debug)]
struct Worst {
    serial: f64,
    parallel: f64,
    det_a: f64,
    conditioning: f64,
    speed_ratios: f64,
    torques: f64,
}

/// Asserts `got` (fast) against `want` (reference): the decisions, the reach, the margins,
/// tilt and azimuth bit for bit; the rest to `TOL` relative, divided by the singularity
/// measure min(serial, parallel) (the conditioning of the leg closure) near singularities.
fn compare(got: &PoseMeasures, want: &PoseMeasures, worst: &mut Worst, what: &str) {
    let bits = |v: f64| if v.is_nan() { u64::MAX } else { v.to_bits() };
    assert_eq!(
        (got.reachable, got.unreachable_leg, got.usable),
        (want.reachable, want.unreachable_leg, want.usable),
        "{what}: {got:?} vs {want:?}"
    );
    assert_eq!(got.margin_legs, want.margin_legs, "{what}");
    for (a, b) in [
        (got.z, want.z),
        (got.psi_x, want.psi_x),
        (got.psi_y, want.psi_y),
        (got.tilt, want.tilt),
        (got.azimuth, want.azimuth),
    ]
    .into_iter()
    .chain(got.margins.into_iter().zip(want.margins))
    .chain(got.leg_reach.into_iter().zip(want.leg_reach))
    {
        assert_eq!(bits(a), bits(b), "{what}: {got:?} vs {want:?}");
    }
    if !want.reachable {
        return;
    }
    let m = want.serial.min(want.parallel).clamp(1e-300, 1.0);
    // Undefined values (a serial singularity) are undefined in both.
    let rel = |a: f64, b: f64, scale: f64| -> f64 {
        assert_eq!(a.is_nan(), b.is_nan(), "{what}: {got:?} vs {want:?}");
        if a.is_nan() {
            0.0
        } else {
            (a - b).abs() / scale * m
        }
    };
    let up = |w: &mut f64, e: f64| {
        assert!(e <= TOL, "{what}: {e:e} > {TOL:e}: {got:?} vs {want:?}");
        *w = w.max(e);
    };
    up(&mut worst.serial, rel(got.serial, want.serial, 1.0));
    up(&mut worst.parallel, rel(got.parallel, want.parallel, 1.0));
    up(&mut worst.det_a, rel(got.det_a, want.det_a, 1.0));
    up(
        &mut worst.conditioning,
        rel(got.conditioning, want.conditioning, 1.0),
    );
    let smax = want.speed_ratio_max;
    up(
        &mut worst.speed_ratios,
        rel(got.speed_ratio_max, smax, smax).max(rel(
            got.speed_ratio_min,
            want.speed_ratio_min,
            smax,
        )),
    );
    let tau_scale = want
        .tau_static
        .iter()
        .fold(0.0f64, |a, t| a.max(t.abs()))
        .max(1e-300);
    for k in 0..3 {
        up(
            &mut worst.torques,
            rel(got.tau_static[k], want.tau_static[k], tau_scale),
        );
    }
}

#[test]
fn fast_measures_match_the_reference_on_random_poses() {
    let mut rng = ChaCha8Rng::seed_from_u64(0x5eed_0022);
    let mut worst = Worst::default();
    let (mut evaluated, mut reachable, mut usable, mut near) = (0, 0, 0, 0);
    for (name, model) in models() {
        let evs = evaluators(&model);
        assert!(!evs.is_empty(), "{name}: no evaluator");
        let reach = model.l1() + model.l2();
        for ev in &evs {
            let z0 = ev.home()[0];
            for _ in 0..1500 {
                let z = z0 + rng.random_range(-0.5..0.5) * reach;
                let (px, py) = (rng.random_range(-0.9..0.9), rng.random_range(-0.9..0.9));
                let got = ev.measure(z, px, py);
                let want = ev.measure_reference(z, px, py);
                let what = format!("{name} {} z={z} px={px} py={py}", ev.mode());
                compare(&got, &want, &mut worst, &what);
                evaluated += 1;
                reachable += usize::from(want.reachable);
                usable += usize::from(want.usable);
                near += usize::from(want.reachable && want.serial.min(want.parallel) < 1e-3);
            }
        }
    }
    eprintln!("{worst:?}");
    // Every kind of cell occurs, a good share of them near a singularity.
    assert!(
        reachable > evaluated / 4 && usable > evaluated / 10,
        "{evaluated} {reachable} {usable}"
    );
    assert!(near > 20, "{near}");
}

#[test]
fn fast_measures_match_the_reference_near_singularities() {
    // Along a random height line, the ends of the reach (serial: a leg stretched or folded)
    // found by bisection on the reference; along ψx, the sign changes of det Â (parallel).
    // The fast measures are compared at 10^-k of both.
    let mut rng = ChaCha8Rng::seed_from_u64(0x5eed_0023);
    let mut worst = Worst::default();
    let (mut serial_pts, mut parallel_pts) = (0, 0);
    for (name, model) in models() {
        for ev in &evaluators(&model) {
            let z0 = ev.home()[0];
            let reach = model.l1() + model.l2();
            for _ in 0..6 {
                let (px, py) = (rng.random_range(-0.6..0.6), rng.random_range(-0.6..0.6));
                let what = |z: f64, px: f64, py: f64| {
                    format!("{name} {} z={z} px={px} py={py}", ev.mode())
                };
                // Serial: bisect the reach boundary above the home height.
                let (mut lo, mut hi) = (z0, z0 + reach);
                if ev.measure_reference(lo, px, py).reachable
                    && !ev.measure_reference(hi, px, py).reachable
                {
                    for _ in 0..80 {
                        let mid = 0.5 * (lo + hi);
                        if ev.measure_reference(mid, px, py).reachable {
                            lo = mid;
                        } else {
                            hi = mid;
                        }
                    }
                    for k in 2..14 {
                        for z in [lo - 10f64.powi(-k), hi + 10f64.powi(-k), lo] {
                            let want = ev.measure_reference(z, px, py);
                            compare(&ev.measure(z, px, py), &want, &mut worst, &what(z, px, py));
                            serial_pts += usize::from(want.reachable && want.serial < 1e-2);
                        }
                    }
                }
                // Parallel: a sign change of det Â along ψx at this height.
                let z = z0 + rng.random_range(-0.2..0.2) * reach;
                let det = |x: f64| ev.measure_reference(z, x, py).det_a;
                let xs: Vec<f64> = (0..=60).map(|k| -1.2 + 0.04 * k as f64).collect();
                for w in xs.windows(2) {
                    let (mut a, mut b) = (w[0], w[1]);
                    let (da, db) = (det(a), det(b));
                    if !(da.is_finite() && db.is_finite() && da * db < 0.0) {
                        continue;
                    }
                    for _ in 0..80 {
                        let mid = 0.5 * (a + b);
                        let dm = det(mid);
                        if !dm.is_finite() {
                            break;
                        }
                        if dm * da < 0.0 {
                            b = mid;
                        } else {
                            a = mid;
                        }
                    }
                    for k in 3..12 {
                        for x in [a - 10f64.powi(-k), b + 10f64.powi(-k)] {
                            let want = ev.measure_reference(z, x, py);
                            compare(&ev.measure(z, x, py), &want, &mut worst, &what(z, x, py));
                            parallel_pts += usize::from(want.reachable && want.parallel < 1e-3);
                        }
                    }
                }
            }
        }
    }
    eprintln!("{worst:?} serial {serial_pts} parallel {parallel_pts}");
    assert!(
        serial_pts > 100 && parallel_pts > 100,
        "{serial_pts} {parallel_pts}"
    );
}

#[test]
fn map_cells_match_the_reference() {
    // Whole maps (every cell of the grid, its precomputed trigonometry) on each geometry and
    // mode, at heights where legs stretch and fold inside the map.
    let mut worst = Worst::default();
    for (name, model) in models() {
        for ev in evaluators(&model).iter().step_by(3) {
            let z0 = ev.home()[0];
            let reach = model.l1() + model.l2();
            let mut map = WorkspaceMap::compute(ev, z0, 45f64.to_radians(), 41).unwrap();
            for z in [z0, z0 + 0.25 * reach, z0 - 0.25 * reach] {
                map.recompute(ev, z);
                for c in &map.cells {
                    let want = ev.measure_reference(z, c.psi_x, c.psi_y);
                    let what = format!("{name} {} z={z} {} {}", ev.mode(), c.psi_x, c.psi_y);
                    compare(c, &want, &mut worst, &what);
                }
            }
        }
    }
    eprintln!("{worst:?}");
}
