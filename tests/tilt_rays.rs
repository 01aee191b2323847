//! The certified tilt rays: the same answers as the plain 0.25° scan, bit for bit, and the
//! certificate's cells usable when sampled densely.

use rand::{Rng, SeedableRng};
use rrs3::kinematics::inverse::WorkingMode;
use rrs3::limits::{Limits, SphereAxis};
use rrs3::model::DEFAULT_MODEL_TOML;
use rrs3::orientation::psi_of_tilt;
use rrs3::workspace::capacity::{ray_capacity_below, ray_capacity_stepped, RAY_END};
use rrs3::workspace::kernel::{
    singular_value_bounds, tilt_usable_certified, Decision, RayCertificate,
};
use rrs3::workspace::{heave_range, tilt_capacity, tilt_capacity_min, Evaluator, Thresholds};
use rrs3::Model;

fn with_geometry(b: f64, p: f64, l1: f64, l2: f64) -> Model {
    let text = DEFAULT_MODEL_TOML
        .replace("base_radius = 0.544", &format!("base_radius = {b}"))
        .replace("platform_radius = 0.544", &format!("platform_radius = {p}"))
        .replace(
            "lower_link_length = 0.700",
            &format!("lower_link_length = {l1}"),
        )
        .replace(
            "upper_link_length = 0.900",
            &format!("upper_link_length = {l2}"),
        )
        .replace("home = [0.9, 0.0, 0.0]\n", "");
    Model::from_toml_str(&text, "geometry").unwrap()
}

fn models() -> Vec<(Model, Thresholds)> {
    let th = Thresholds::default();
    let tight = Thresholds {
        min_serial: 0.5,
        min_parallel: 0.2,
    };
    let limited = Model::default()
        .with_limits(Limits {
            theta: Some([-0.9, -0.3]),
            elbow: Some([-2.05, -1.6]),
            sphere_cone: Some(0.5),
            sphere_axis: Some(SphereAxis::Home),
        })
        .unwrap();
    vec![
        (Model::default(), th),
        (with_geometry(0.62, 0.40, 0.7, 0.9), th),
        (with_geometry(0.45, 0.55, 0.6, 1.0), th),
        (with_geometry(0.50, 0.30, 0.8, 0.6), tight),
        (limited, th),
    ]
}

/// Every ray of 720 azimuths at three heights, bounded and not: the certified scan equals the
/// plain scan (every step evaluated) bit for bit, on geometries with b ≠ p, other
/// thresholds and a model with joint limits (where nothing is certified).
#[test]
fn certified_rays_equal_the_stepped_rays() {
    let mut skipped_any = false;
    for (model, th) in models() {
        assert_eq!(model.b() == model.p(), model.b() == 0.544);
        let ev = Evaluator::new(&model, WorkingMode::OOO, th).unwrap();
        let [lo, hi] = heave_range(&ev).unwrap();
        for z in [lo + 0.2 * (hi - lo), ev.home()[0], hi - 0.15 * (hi - lo)] {
            let mut bound = f64::INFINITY;
            for k in 0..720 {
                let a = -std::f64::consts::PI + std::f64::consts::TAU * k as f64 / 720.0;
                let fast = ray_capacity_below(&ev, z, a, f64::INFINITY);
                let slow = ray_capacity_stepped(&ev, z, a, f64::INFINITY);
                assert_eq!(fast.to_bits(), slow.to_bits(), "z {z} a {a}: {fast} {slow}");
                let fb = ray_capacity_below(&ev, z, a, bound);
                let sb = ray_capacity_stepped(&ev, z, a, bound);
                assert_eq!(fb.to_bits(), sb.to_bits(), "bounded, z {z} a {a}");
                bound = bound.min(fb);
                assert!((0.0..=RAY_END).contains(&fast));
            }
        }
        skipped_any |= ev.ray_certificate().is_some();
    }
    assert!(skipped_any);
}

/// The certificate's cells sampled densely: every tilt in [t0, t0 + h] passes the reference
/// test, and the cells are not empty where the margins are large (the test can fail both
/// ways), over seeded random rays, heights and thresholds.
#[test]
fn certified_cells_are_usable_when_sampled() {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0x0ce1_1000);
    let (mut cells, mut long) = (0, 0);
    for (model, _) in models().into_iter().take(4) {
        for _ in 0..300 {
            let th = Thresholds {
                min_serial: rng.random_range(0.0..0.6),
                min_parallel: rng.random_range(0.0..0.3),
            };
            let ev = Evaluator::new(&model, WorkingMode::OOO, th);
            let Ok(ev) = ev else { continue };
            let cert = RayCertificate::new(&model, &th).unwrap();
            let z = ev.home()[0] + rng.random_range(-0.25..0.25);
            let a = rng.random_range(-std::f64::consts::PI..std::f64::consts::PI);
            let t0 = rng.random_range(0.0..1.2);
            let (dec, h) =
                tilt_usable_certified(&model, z, t0, a.sin_cos(), WorkingMode::OOO, &th, &cert);
            if dec != Decision::Usable {
                assert_eq!(h, 0.0);
                continue;
            }
            cells += 1;
            if h > 0.25f64.to_radians() {
                long += 1;
            }
            for j in 0..=400 {
                let t = t0 + h * j as f64 / 400.0;
                let (px, py) = psi_of_tilt(t, a);
                assert!(
                    ev.usable_reference(z, px, py),
                    "z {z} a {a}: {t} in [{t0}, {}] not usable",
                    t0 + h
                );
            }
        }
    }
    assert!(
        cells > 200 && long > 50,
        "{cells} cells, {long} longer than a step"
    );
}

/// The scans of 720 azimuths, whose rays reuse the cells certified on the rays beside them
/// (in parallel, any order): every ray's capacity equals the plain scan's (every step
/// evaluated, nothing certified) bit for bit, and the bounded scan gives the same tilt
/// capacity and azimuth, on geometries with b ≠ p, other thresholds and joint limits.
#[test]
fn covered_scans_equal_the_stepped_rays() {
    for (model, th) in models() {
        let ev = Evaluator::new(&model, WorkingMode::OOO, th).unwrap();
        let [lo, hi] = heave_range(&ev).unwrap();
        for z in [lo + 0.2 * (hi - lo), ev.home()[0], hi - 0.15 * (hi - lo)] {
            let full = tilt_capacity(&ev, z, 720).unwrap();
            for &(a, c) in &full.per_azimuth {
                let slow = ray_capacity_stepped(&ev, z, a, f64::INFINITY);
                assert_eq!(c.to_bits(), slow.to_bits(), "z {z} a {a}: {c} {slow}");
            }
            let bounded = tilt_capacity_min(&ev, z, 720).unwrap();
            assert_eq!(full.capacity.to_bits(), bounded.capacity.to_bits());
            assert_eq!(full.azimuth.to_bits(), bounded.azimuth.to_bits());
        }
    }
}

/// A certificate's cell [t0, t0 + h] at azimuth a0 certifies the orientations (t, a) with
/// |t − t0| + λ |a − a0| ≤ h, λ = f (1 + f/2), f = 2 sin(t0/2) (`RayCover`): sampled on
/// that diamond's edge and inside it, every one passes the reference test, over seeded random
/// rays, heights and thresholds; many diamonds reach beyond the neighbouring azimuths (so the
/// test sees the cells that the scans reuse).
#[test]
fn certified_cells_cover_the_rays_beside_them() {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0x0ce1_1001);
    let (mut cells, mut wide) = (0, 0);
    let step = std::f64::consts::TAU / 720.0;
    for (model, _) in models().into_iter().take(4) {
        for _ in 0..150 {
            let th = Thresholds {
                min_serial: rng.random_range(0.0..0.6),
                min_parallel: rng.random_range(0.0..0.3),
            };
            let Ok(ev) = Evaluator::new(&model, WorkingMode::OOO, th) else {
                continue;
            };
            let cert = RayCertificate::new(&model, &th).unwrap();
            let z = ev.home()[0] + rng.random_range(-0.25..0.25);
            let a0 = rng.random_range(-std::f64::consts::PI..std::f64::consts::PI);
            let t0 = rng.random_range(0.0..1.2);
            let (dec, h) =
                tilt_usable_certified(&model, z, t0, a0.sin_cos(), WorkingMode::OOO, &th, &cert);
            if dec != Decision::Usable || h == 0.0 {
                continue;
            }
            cells += 1;
            let f = 2.0 * (0.5 * t0).sin();
            let lambda = f * (1.0 + 0.5 * f);
            if h > 3.0 * step * lambda {
                wide += 1;
            }
            for j in 0..400 {
                // On the edge (j even) or inside, on either side in tilt and azimuth.
                let u: f64 = if j % 2 == 0 {
                    1.0
                } else {
                    rng.random_range(0.0..1.0)
                };
                let share = rng.random_range(0.0..1.0);
                let dt = u * h * share * if j % 4 < 2 { 1.0 } else { -1.0 };
                let t = t0 + dt;
                if t < 0.0 {
                    continue;
                }
                let da = if lambda > 0.0 {
                    u * h * (1.0 - share) / lambda * if j % 3 == 0 { -1.0 } else { 1.0 }
                } else {
                    rng.random_range(-3.0..3.0)
                };
                let a = a0 + da;
                let (px, py) = psi_of_tilt(t, a);
                assert!(
                    ev.usable_reference(z, px, py),
                    "z {z}: (t {t}, a {a}) in the cell of ({t0}, {a0}) of length {h} not usable"
                );
            }
        }
    }
    assert!(cells > 100 && wide > 50, "{cells} cells, {wide} wide");
}

/// The certificate's singular-value bounds against nalgebra's SVD over seeded random matrices,
/// ill-conditioned ones (σ3 down to 1e-9 σ1) and ones with two or three equal singular values:
/// s1 ≥ σ1 and s3 ≤ σ3 (to round-off, 1e-14 σ1), s1 within 16 % of σ1, s3 within a relative
/// 1e-9 of σ3 where σ3 is clearly the smallest (σ2 ≥ 2 σ3), and never below 0.85 σ3.
#[test]
fn singular_value_bounds_bracket_the_svd() {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0x5b0d);
    let mut tight = 0;
    for k in 0..20_000 {
        let mut m = nalgebra::Matrix3::from_fn(|_, _| rng.random_range(-2.0..2.0));
        let svd = m.svd(true, true);
        let mut s = svd.singular_values;
        match k % 4 {
            1 => s[2] *= 10f64.powi(-(k % 10)),
            2 => {
                let v = s[0];
                s[1] = v;
                if k % 8 == 2 {
                    s[2] = v;
                }
            }
            _ => {}
        }
        m = svd.u.unwrap() * nalgebra::Matrix3::from_diagonal(&s) * svd.v_t.unwrap();
        let sv = m.singular_values();
        let (hi, lo) = (sv.max(), sv.min());
        let mid = sv.sum() - hi - lo;
        let (s1, s3) = singular_value_bounds(&m);
        assert!(s1 >= hi * (1.0 - 1e-14) && s1 <= hi * 1.16, "{s1} vs {sv}");
        let r = 1e-14 * hi;
        assert!(s3 <= lo + r, "{s3} vs {sv}");
        assert!(s3 >= 0.85 * lo - r, "{s3} vs {sv}");
        if mid >= 2.0 * lo {
            tight += 1;
            assert!(s3 >= lo * (1.0 - 1e-9) - r, "{s3} vs {sv}");
        }
    }
    assert!(tight > 5_000, "{tight}");
}
