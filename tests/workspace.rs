//! The workspace layer: maps, loci, tilt capacity, heave range and volume, each checked by an
//! independent route.

use nalgebra::{Matrix3, Vector3};
use rrs3::dynamics::{virtual_work, TaskState};
use rrs3::kinematics::inverse::{inverse_kinematics_mode, WorkingMode};
use rrs3::kinematics::singularity::singularity_measures;
use rrs3::kinematics::velocity::KinematicState;
use rrs3::limits::{Limits, SphereAxis};
use rrs3::model::{DEFAULT_MODEL_TOML, LEG_DIRECTIONS};
use rrs3::orientation::psi_of_tilt;
use rrs3::workspace::capacity::{ray_capacity, RAY_END};
use rrs3::workspace::{
    extract_loci, heave_range, tilt_capacity, usable_volume, Evaluator, Thresholds, WorkspaceMap,
};
use rrs3::{Model, Pose};

fn default_ev(m: &Model) -> Evaluator<'_> {
    Evaluator::new(m, WorkingMode::OOO, Thresholds::default()).unwrap()
}

/// A model with every limit set (explicit socket axis), tight enough to bind.
fn limited(axis: SphereAxis) -> Model {
    Model::default()
        .with_limits(Limits {
            theta: Some([-0.9, -0.3]),
            elbow: Some([-2.05, -1.6]),
            sphere_cone: Some(0.5),
            sphere_axis: Some(axis),
        })
        .unwrap()
}

/// A geometry with b ≠ p and its own home.
fn b_ne_p() -> Model {
    let text = DEFAULT_MODEL_TOML
        .replace("base_radius = 0.544", "base_radius = 0.62")
        .replace("platform_radius = 0.544", "platform_radius = 0.40")
        .replace("home = [0.9, 0.0, 0.0]", "home = [0.95, 0.0, 0.0]");
    Model::from_toml_str(&text, "b_ne_p").unwrap()
}

/// The elbow of leg i found as the intersection of two circles in the leg plane (elbow-out:
/// sin(φ − θ) < 0), without the inverse-kinematics code; returns (θ, φ, E).
fn elbow_by_circles(m: &Model, i: usize, s: &Vector3<f64>) -> (f64, f64, Vector3<f64>) {
    let (c, sn) = LEG_DIRECTIONS[i];
    let u = Vector3::new(c, sn, 0.0);
    let bpt = Vector3::new(m.b() * c, m.b() * sn, 0.0);
    let r = s.dot(&u) - m.b();
    let zz = s.z;
    let d = (r * r + zz * zz).sqrt();
    let (l1, l2) = (m.l1(), m.l2());
    let a = (l1 * l1 - l2 * l2 + d * d) / (2.0 * d);
    let h = (l1 * l1 - a * a).max(0.0).sqrt();
    let (ex0, ez0) = (a * r / d, a * zz / d);
    let mut best = None;
    for sign in [-1.0, 1.0] {
        let (er, ez) = (ex0 + sign * h * (-zz / d), ez0 + sign * h * (r / d));
        let theta = (-ez).atan2(er);
        let phi = (-(zz - ez)).atan2(r - er);
        if (phi - theta).sin() < 0.0 {
            best = Some((theta, phi, bpt + u * er + Vector3::z() * ez));
        }
    }
    best.expect("an elbow-out solution")
}

fn wrap(a: f64) -> f64 {
    rrs3::kinematics::inverse::wrap_angle(a)
}

#[test]
fn map_values_match_the_pose_level_functions() {
    let m = Model::default();
    let ev = default_ev(&m);
    let map = WorkspaceMap::compute(&ev, 0.9, 40f64.to_radians(), 41).unwrap();
    let mut checked = 0;
    for c in &map.cells {
        let pose = Pose::new(&m, 0.9, c.psi_x, c.psi_y).unwrap();
        let Ok(j) = inverse_kinematics_mode(&m, &pose, WorkingMode::OOO) else {
            assert!(!c.reachable);
            continue;
        };
        assert!(c.reachable);
        let sm = singularity_measures(&m, &pose, &j);
        // The cells' measures are built from the cosines and sines of the circle intersection,
        // not of the joint angles (tested against the reference route in
        // tests/workspace_fast.rs), so they agree with the angle route to round-off: 1e-13,
        // divided by the singularity measure near a singularity.
        let near = sm.serial.min(sm.parallel).clamp(1e-300, 1.0);
        for (a, b) in [(c.serial, sm.serial), (c.parallel, sm.parallel)] {
            assert!((a - b).abs() * near <= 1e-13, "{a} vs {b}: {c:?}");
        }
        let usable = sm.serial >= 0.2 && sm.parallel >= 0.05;
        assert_eq!(c.usable, usable);
        assert_eq!(ev.usable(0.9, c.psi_x, c.psi_y), c.usable);
        let tau = virtual_work::inverse_dynamics(
            &m,
            &TaskState::at_rest(Vector3::new(0.9, c.psi_x, c.psi_y), WorkingMode::OOO),
        );
        if let Ok(tau) = tau {
            for k in 0..3 {
                assert!((tau[k] - c.tau_static[k]).abs() <= 1e-9 * tau.norm());
            }
        }
        let ks = KinematicState::new(&m, &pose, &j, &Vector3::zeros()).unwrap();
        let p = m.p();
        let jh = ks.theta.j * Matrix3::from_diagonal(&Vector3::new(1.0, 1.0 / p, 1.0 / p));
        let sv = jh.singular_values();
        assert!((c.speed_ratio_max - sv.max()).abs() <= 1e-10 * sv.max());
        assert!((c.speed_ratio_min - sv.min()).abs() <= 1e-9 * sv.max());
        assert!((c.conditioning - sv.min() / sv.max()).abs() <= 1e-9);
        assert!(c.margins.iter().all(|v| v.is_nan()));
        checked += 1;
    }
    assert!(checked > 1000, "{checked}");
}

#[test]
fn limit_margins_match_a_direct_geometric_computation() {
    // An explicit axis near the home link direction, so that the cone binds on both sides.
    let home_model = limited(SphereAxis::Home);
    let a0 = default_ev(&home_model).socket_axes()[0];
    let axis = [a0[0] + 0.1, a0[1] - 0.05, a0[2]];
    for model in [limited(SphereAxis::Corner(axis)), home_model.clone()] {
        let ev = default_ev(&model);
        let home = ev.home();
        let home_pose = Pose::new(&model, home[0], home[1], home[2]).unwrap();
        // The socket axis of "home": the link direction at the home pose in the corner frame.
        let corner = |pose: &Pose, i: usize| {
            let (c, s) = LEG_DIRECTIONS[i];
            let r = pose.rotation;
            (
                r * Vector3::new(c, s, 0.0),
                r * Vector3::new(-s, c, 0.0),
                r * Vector3::z(),
            )
        };
        let axes: [Vector3<f64>; 3] = std::array::from_fn(|i| match model.limits().axis() {
            SphereAxis::Corner(a) => Vector3::from(a),
            SphereAxis::Home => {
                let s = home_pose.sphere_centres()[i];
                let (_, _, e) = elbow_by_circles(&model, i, &s);
                let u = (e - s).normalize();
                let (r, t, w) = corner(&home_pose, i);
                Vector3::new(u.dot(&r), u.dot(&t), u.dot(&w))
            }
        });
        let mut n = 0;
        let mut outside = [0; 3];
        for k in 0..400 {
            let t = (k % 20) as f64 * 1.6f64.to_radians();
            let a = (k / 20) as f64 * 18f64.to_radians();
            let (px, py) = psi_of_tilt(t, a);
            let z = 0.8 + 0.02 * (k % 7) as f64;
            let got = ev.measure(z, px, py);
            if !got.reachable {
                continue;
            }
            let pose = Pose::new(&model, z, px, py).unwrap();
            let s = pose.sphere_centres();
            let mut want = [f64::INFINITY; 3];
            for i in 0..3 {
                let (theta, phi, e) = elbow_by_circles(&model, i, &s[i]);
                let theta = wrap(theta);
                let el = wrap(phi - theta);
                want[0] = want[0].min((theta + 0.9).min(-0.3 - theta));
                want[1] = want[1].min((el + 2.05).min(-1.6 - el));
                let (r, tt, w) = corner(&pose, i);
                let ax = axes[i].normalize();
                let axis_base = r * ax.x + tt * ax.y + w * ax.z;
                let link = (e - s[i]).normalize();
                let angle = link.dot(&axis_base).clamp(-1.0, 1.0).acos();
                want[2] = want[2].min(0.5 - angle);
            }
            for k in 0..3 {
                assert!(
                    (got.margins[k] - want[k]).abs() < 1e-7,
                    "limit {k}: {} vs {}",
                    got.margins[k],
                    want[k]
                );
                if want[k] < 0.0 {
                    outside[k] += 1;
                }
            }
            let inside = want.iter().all(|v| *v >= 0.0);
            assert_eq!(
                got.usable,
                inside && got.serial >= 0.2 && got.parallel >= 0.05
            );
            n += 1;
        }
        assert!(n > 200, "{n}");
        // Every limit binds somewhere in the sample, so the comparison is not vacuous.
        assert!(outside.iter().all(|&c| c > 0), "{outside:?}");
    }
}

/// A by central differences of the leg constraints g_i(x) = |S_i(x) − E_i|² − l2² at fixed θ:
/// ∂g_i/∂x = 2 (S_i − E_i)ᵀ J_S_i = 2 l2 A_i.
fn det_a_by_differences(m: &Model, z: f64, px: f64, py: f64) -> f64 {
    let pose = Pose::new(m, z, px, py).unwrap();
    let s0 = pose.sphere_centres();
    let elbows: [Vector3<f64>; 3] = std::array::from_fn(|i| elbow_by_circles(m, i, &s0[i]).2);
    let g = |x: [f64; 3]| -> [f64; 3] {
        let p = Pose::new(m, x[0], x[1], x[2]).unwrap();
        let s = p.sphere_centres();
        std::array::from_fn(|i| (s[i] - elbows[i]).norm_squared() - m.l2() * m.l2())
    };
    let h = 1e-6;
    let x0 = [z, px, py];
    let mut a = Matrix3::zeros();
    for k in 0..3 {
        let (mut xp, mut xm) = (x0, x0);
        xp[k] += h;
        xm[k] -= h;
        let (gp, gm) = (g(xp), g(xm));
        for i in 0..3 {
            a[(i, k)] = (gp[i] - gm[i]) / (2.0 * h) / (2.0 * m.l2());
        }
    }
    let p = m.p();
    let ah = a * Matrix3::from_diagonal(&Vector3::new(1.0, 1.0 / p, 1.0 / p));
    let rows: f64 = (0..3).map(|i| ah.row(i).norm()).product();
    ah.determinant() / rows
}

/// The normalised IK discriminant of leg i, (l1 + l2 − d)(l2 − l1 + d)(l1 − l2 + d)(l1 + l2 + d)
/// / (2 l1 l2)², from the sphere centre's distance d to the active joint axis.
fn discriminant(m: &Model, z: f64, p: [f64; 2], i: usize) -> f64 {
    let pose = Pose::new(m, z, p[0], p[1]).unwrap();
    let s = pose.sphere_centres()[i];
    let (c, sn) = LEG_DIRECTIONS[i];
    let r = s.x * c + s.y * sn - m.b();
    let d = (r * r + s.z * s.z).sqrt();
    let (l1, l2) = (m.l1(), m.l2());
    (l1 + l2 - d) * (l2 - l1 + d) * (l1 - l2 + d) * (l1 + l2 + d) / (2.0 * l1 * l2).powi(2)
}

/// Whether consecutive points of every curve are within one cell diagonal and closed curves
/// end where they start.
fn assert_ordered(curves: &[Vec<[f64; 2]>], h: f64) {
    for curve in curves {
        assert!(curve.len() >= 2, "{curve:?}");
        for w in curve.windows(2) {
            let d = ((w[0][0] - w[1][0]).powi(2) + (w[0][1] - w[1][1]).powi(2)).sqrt();
            assert!(d < 1.5 * h, "gap {d} along a curve");
        }
    }
}

#[test]
fn loci_lie_on_det_a_zero_by_finite_differences() {
    // (model, height, parallel curves, closed?, serial curves): at the lower heights the
    // whole map is reachable and the locus is one closed curve (or four on b ≠ p at 0.5 m);
    // higher up three open curves run into the unreachable region.
    let t = 40f64.to_radians();
    let cases = [
        (Model::default(), 0.9, 1, true, 0),
        (Model::default(), 1.2, 3, false, 3),
        (b_ne_p(), 0.95, 1, true, 0),
        (b_ne_p(), 0.5, 4, false, 0),
        (b_ne_p(), 1.25, 3, false, 3),
    ];
    for (model, z, count, closed, serial) in cases {
        let ev = default_ev(&model);
        let map = WorkspaceMap::compute(&ev, z, t, 61).unwrap();
        let loci = extract_loci(&ev, &map);
        assert_eq!(loci.parallel.len(), count, "parallel curves at z = {z}");
        assert_eq!(loci.serial.len(), serial, "serial curves at z = {z}");
        let h = 2.0 * t / 60.0;
        assert_ordered(&loci.parallel, h);
        let mut n = 0;
        for curve in &loci.parallel {
            if closed {
                assert_eq!(curve.first(), curve.last());
            }
            for p in curve {
                assert!(ev.measure(z, p[0], p[1]).reachable, "{p:?}");
                let fd = det_a_by_differences(&model, z, p[0], p[1]);
                assert!(fd.abs() < 1e-7, "det by differences {fd} at {p:?}");
                assert!(ev.det_a(z, p[0], p[1]).abs() <= 1e-9);
                n += 1;
            }
        }
        assert!(n > 10);
        if serial > 0 && !closed {
            // Open curves end on the reach boundary (inside the map square): the smallest
            // discriminant is within BOUNDARY_LEVEL (1e-6) of zero there.
            let mut on_boundary = 0;
            for curve in &loci.parallel {
                for p in [curve[0], curve[curve.len() - 1]] {
                    let worst = (0..3)
                        .map(|i| discriminant(&model, z, p, i))
                        .fold(f64::INFINITY, f64::min);
                    let inside = p.iter().all(|v| v.abs() < t - 1e-9);
                    assert!(
                        !inside || (0.0..=1.1e-6).contains(&worst),
                        "z = {z}, end {p:?}: {worst}"
                    );
                    on_boundary += usize::from(inside);
                }
            }
            assert!(on_boundary >= 3, "{on_boundary}");
        }
        // And the same differences are far from zero at the home orientation.
        assert!(det_a_by_differences(&model, z, 0.0, 0.0).abs() > 0.1);
    }
}

#[test]
fn serial_loci_are_the_reach_boundary() {
    // High up the legs stretch within the map: the loci are the boundary of the reachable
    // region, every point on one leg's reach limit with the other two legs reaching.
    let t = 40f64.to_radians();
    for (m, z, count) in [
        (Model::default(), 1.36, 1),
        (Model::default(), 1.2, 3),
        (b_ne_p(), 1.25, 3),
    ] {
        let ev = Evaluator::new(&m, WorkingMode::OOO, Thresholds::default()).unwrap();
        let map = WorkspaceMap::compute(&ev, z, t, 61).unwrap();
        let loci = extract_loci(&ev, &map);
        assert_eq!(loci.serial.len(), count, "z = {z}");
        assert_ordered(&loci.serial, 2.0 * t / 60.0);
        for curve in &loci.serial {
            for p in curve {
                let disc: [f64; 3] = std::array::from_fn(|i| discriminant(&m, z, *p, i));
                let leg = (0..3).min_by(|&a, &b| disc[a].total_cmp(&disc[b])).unwrap();
                assert!(disc[leg].abs() <= 1e-12, "{disc:?} at {p:?}");
                assert!((0..3).all(|i| i == leg || disc[i] > 0.0), "{disc:?}");
                let pose = Pose::new(&m, z, p[0], p[1]).unwrap();
                let s = pose.sphere_centres();
                let (c, sn) = LEG_DIRECTIONS[leg];
                let r = s[leg].x * c + s[leg].y * sn - m.b();
                let d = (r * r + s[leg].z * s[leg].z).sqrt();
                let off = (d - (m.l1() + m.l2()))
                    .abs()
                    .min((d - (m.l1() - m.l2()).abs()).abs());
                assert!(off < 1e-9, "{off} at {p:?}");
            }
        }
    }
}

#[test]
fn tilt_capacity_matches_a_dense_scan() {
    let m = limited(SphereAxis::Home);
    let ev = default_ev(&m);
    for z in [0.85, 0.95] {
        let tc = tilt_capacity(&ev, z, 720).unwrap();
        // Brute force on every 8th azimuth: steps of 0.005° from zero to the first unusable.
        let step = 0.005f64.to_radians();
        for &(a, t) in tc.per_azimuth.iter().step_by(8) {
            let mut k = 0;
            while k as f64 * step < RAY_END {
                let (px, py) = psi_of_tilt(k as f64 * step, a);
                if !ev.usable(z, px, py) {
                    break;
                }
                k += 1;
            }
            let brute = (k as f64 * step).min(RAY_END);
            assert!(
                brute - step - 1e-7 <= t && t <= brute + 1e-7,
                "{a}: {t} vs {brute}"
            );
            if t < RAY_END {
                let (px, py) = psi_of_tilt(t, a);
                assert!(ev.usable(z, px, py));
                let (px, py) = psi_of_tilt(t + 1e-7, a);
                assert!(!ev.usable(z, px, py));
            }
        }
        let min = tc
            .per_azimuth
            .iter()
            .map(|p| p.1)
            .fold(f64::INFINITY, f64::min);
        assert!(tc.capacity <= min && tc.capacity > min - 1e-3);
        assert!((ray_capacity(&ev, z, tc.azimuth) - tc.capacity).abs() < 1e-12);
    }
}

#[test]
fn heave_range_ends_are_bisected() {
    for model in [Model::default(), limited(SphereAxis::Home), b_ne_p()] {
        let ev = default_ev(&model);
        let [lo, hi] = heave_range(&ev).unwrap();
        assert!(lo < ev.home()[0] && ev.home()[0] < hi);
        assert!(ev.usable(lo, 0.0, 0.0) && ev.usable(hi, 0.0, 0.0));
        assert!(!ev.usable(lo - 1e-7, 0.0, 0.0) && !ev.usable(hi + 1e-7, 0.0, 0.0));
    }
}

#[test]
fn computed_home_is_the_middle_of_the_widest_usable_interval() {
    let m = Model::default().with_home(None).unwrap();
    let ev = default_ev(&m);
    let [lo, hi] = heave_range(&ev).unwrap();
    assert!(
        (ev.home()[0] - 0.5 * (lo + hi)).abs() < 2e-7,
        "{:?} {lo} {hi}",
        ev.home()
    );
    assert_eq!(&ev.home()[1..], &[0.0, 0.0]);
}

/// Area and volume converge as the grid is refined. Measured sequence (default model, z = 0.9 m,
/// T = 40°): N = 51, 101, 201, 401 → area 0.786839, 0.785669, 0.785913, 0.785292 rad² (steps
/// 1.2e-3, 2.4e-4, 6.2e-4: the first-order boundary error, not monotone because the grid
/// meets the boundary differently at each N). Volume over the heave range (11 heights) with
/// maps of N = 41, 81, 161: 0.718666, 0.719439, 0.719861 m·rad² (steps 7.7e-4, 4.2e-4).
#[test]
fn area_and_volume_converge() {
    let m = Model::default();
    let ev = default_ev(&m);
    let t = 40f64.to_radians();
    let areas: Vec<f64> = [51, 101, 201, 401]
        .iter()
        .map(|&n| WorkspaceMap::compute(&ev, 0.9, t, n).unwrap().area())
        .collect();
    eprintln!("areas {areas:?}");
    let d: Vec<f64> = areas.windows(2).map(|w| (w[1] - w[0]).abs()).collect();
    assert!(d[2] < d[0] && d[2] < 2e-3, "{areas:?}");
    let heave = heave_range(&ev).unwrap();
    let vols: Vec<f64> = [41, 81, 161]
        .iter()
        .map(|&n| usable_volume(&ev, t, heave, 11, n).2)
        .collect();
    eprintln!("volumes {vols:?}");
    assert!((vols[2] - vols[1]).abs() < (vols[1] - vols[0]).abs().max(1e-4));
    assert!((vols[2] - vols[1]).abs() < 5e-3 * vols[2]);
}

/// The fast usable test (kernel + certified bound, reference fallback) against the reference
/// test on seeded random poses of two geometries and every working mode, and the kernel's
/// measures against `measure` (serial to 1e-13, parallel to 1e-11 relative to 1/cond).
#[test]
fn fast_usable_test_equals_the_reference() {
    use rand::{Rng, SeedableRng};
    use rrs3::workspace::kernel::{pose_kernel, usable_decision, Decision, Kernel};
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0x5eed_0010);
    let (mut decided, mut compared) = (0, 0);
    for model in [Model::default(), b_ne_p()] {
        for mode in WorkingMode::all() {
            let Ok(ev) = Evaluator::new(&model, mode, Thresholds::default()) else {
                continue;
            };
            let th = ev.thresholds();
            for _ in 0..4000 {
                let z = rng.random_range(0.4..1.4);
                let (px, py) = (rng.random_range(-0.9..0.9), rng.random_range(-0.9..0.9));
                let want = ev.usable_reference(z, px, py);
                assert_eq!(ev.usable(z, px, py), want, "{mode} {z} {px} {py}");
                match usable_decision(&model, z, px, py, mode, &th) {
                    Decision::Usable => assert!(want),
                    Decision::Unusable => assert!(!want),
                    Decision::Undecided => decided -= 1,
                }
                decided += 1;
                let m = ev.measure(z, px, py);
                if let Some(Kernel::Measures { serial, a_hat }) =
                    pose_kernel(&model, z, px, py, mode)
                {
                    assert!(m.reachable);
                    compared += 1;
                    assert!((serial - m.serial).abs() <= 1e-13, "{serial} {}", m.serial);
                    let p = rrs3::kinematics::singularity::inverse_condition(&a_hat);
                    assert!(
                        (p - m.parallel).abs() <= 1e-11 * (1.0 + 1.0 / m.parallel.max(1e-3)),
                        "{p} {}",
                        m.parallel
                    );
                }
            }
        }
    }
    assert!(
        decided > 60_000 && compared > 20_000,
        "{decided} {compared}"
    );
}

/// The fast test on the boundary itself: at each ray's capacity (usable) and 1e-7 beyond it
/// (not usable), where the kernel is closest to its thresholds, it agrees with the reference.
#[test]
fn fast_usable_test_equals_the_reference_at_ray_ends() {
    for model in [Model::default(), b_ne_p()] {
        let ev = default_ev(&model);
        let z = ev.home()[0];
        let tc = tilt_capacity(&ev, z, 720).unwrap();
        for &(a, t) in &tc.per_azimuth {
            for s in [t, t + 1e-7, t + 1e-9, t - 1e-9] {
                let (px, py) = psi_of_tilt(s, a);
                assert_eq!(ev.usable(z, px, py), ev.usable_reference(z, px, py));
            }
        }
    }
}

/// The tilt capacity of the default model (fast kernel) against a brute-force dense scan by
/// the reference test: steps of 0.005° along every 6th azimuth, then the bracket bisected.
#[test]
fn tilt_capacity_without_limits_matches_a_reference_dense_scan() {
    for model in [Model::default(), b_ne_p()] {
        let ev = default_ev(&model);
        let z = ev.home()[0];
        let tc = tilt_capacity(&ev, z, 720).unwrap();
        let step = 0.005f64.to_radians();
        for &(a, t) in tc.per_azimuth.iter().step_by(6) {
            let ok = |s: f64| {
                let (px, py) = psi_of_tilt(s, a);
                ev.usable_reference(z, px, py)
            };
            let mut k = 0;
            while (k as f64 * step) < RAY_END && ok(k as f64 * step) {
                k += 1;
            }
            let brute = (k as f64 * step).min(RAY_END);
            assert!(
                brute - step - 1e-7 <= t && t <= brute + 1e-7,
                "{a}: {t} vs {brute}"
            );
            if t < RAY_END {
                assert!(ok(t) && !ok(t + 1e-7), "{a}: {t}");
            }
        }
    }
}

/// The scan with rays bounded by the smallest capacity so far gives the same tilt capacity
/// and azimuth, bit for bit, and every other entry is at least the full ray's capacity or
/// above the tilt capacity.
#[test]
fn bounded_scan_gives_the_same_tilt_capacity() {
    use rrs3::workspace::tilt_capacity_min;
    for model in [Model::default(), b_ne_p(), limited(SphereAxis::Home)] {
        let ev = default_ev(&model);
        let [lo, hi] = heave_range(&ev).unwrap();
        for z in [ev.home()[0], lo + 0.3 * (hi - lo), hi - 0.1 * (hi - lo)] {
            let full = tilt_capacity(&ev, z, 720).unwrap();
            let fast = tilt_capacity_min(&ev, z, 720).unwrap();
            assert_eq!(full.capacity.to_bits(), fast.capacity.to_bits(), "z {z}");
            assert_eq!(full.azimuth.to_bits(), fast.azimuth.to_bits(), "z {z}");
            for (f, b) in full.per_azimuth.iter().zip(&fast.per_azimuth) {
                assert_eq!(f.0, b.0);
                assert!(
                    f.1 == b.1 || (b.1 > fast.capacity && b.1 <= f.1),
                    "{f:?} {b:?}"
                );
            }
        }
    }
}

/// The trigonometry-free tilt kernel against the kernel at ψ = psi_of_tilt(t, a) (the
/// zero-torsion rotation is the rotation of Pose::new), and the tilt test against the
/// reference test, on seeded random tilts, azimuths and heights of two geometries.
#[test]
fn tilt_kernel_matches_the_pose_kernel_and_the_reference() {
    use rand::{Rng, SeedableRng};
    use rrs3::workspace::kernel::{pose_kernel, tilt_kernel, Kernel};
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0x5eed_0011);
    let mut compared = 0;
    for model in [Model::default(), b_ne_p()] {
        let ev = default_ev(&model);
        for _ in 0..20_000 {
            let z = rng.random_range(0.4..1.4);
            let t = rng.random_range(0.0..RAY_END);
            let a = rng.random_range(-std::f64::consts::PI..std::f64::consts::PI);
            let (px, py) = psi_of_tilt(t, a);
            assert_eq!(
                ev.usable_tilt(z, t, a),
                ev.usable_reference(z, px, py),
                "{z} {t} {a}"
            );
            let fast = tilt_kernel(&model, z, t.sin_cos(), a.sin_cos(), WorkingMode::OOO);
            let slow = pose_kernel(&model, z, px, py, WorkingMode::OOO);
            match (fast, slow) {
                (
                    Some(Kernel::Measures { serial, a_hat }),
                    Some(Kernel::Measures {
                        serial: s0,
                        a_hat: a0,
                    }),
                ) => {
                    compared += 1;
                    assert!((serial - s0).abs() <= 1e-13, "{serial} {s0}");
                    assert!((a_hat - a0).abs().max() <= 1e-12, "{a_hat} {a0}");
                }
                (Some(f), Some(s)) => assert_eq!(
                    std::mem::discriminant(&f),
                    std::mem::discriminant(&s),
                    "{z} {t} {a}"
                ),
                (None, _) => {}
                (Some(f), None) => panic!("{f:?} where the pose does not exist"),
            }
        }
    }
    assert!(compared > 5_000, "{compared}");
}

/// The default model with a platform centre of mass off the w axis and a general inertia.
fn general_platform() -> Model {
    let text = DEFAULT_MODEL_TOML.replace(
        "com_offset = 0.150\ninertia = [0.27, 0.27, 0.54]",
        "com = [0.03, -0.02, 0.15]\ninertia_full = [0.27, 0.29, 0.54, 0.01, -0.02, 0.015]",
    );
    assert!(text.contains("inertia_full"));
    Model::from_toml_str(&text, "general").unwrap()
}

/// Bits of every number of a cell (NaN as one value), for exact comparisons.
fn cell_bits(c: &rrs3::workspace::PoseMeasures) -> Vec<u64> {
    let mut v = vec![
        c.z, c.psi_x, c.psi_y, c.tilt, c.azimuth, c.serial, c.parallel,
    ];
    v.extend([
        c.conditioning,
        c.speed_ratio_max,
        c.speed_ratio_min,
        c.det_a,
    ]);
    v.extend(c.margins);
    v.extend(c.tau_static);
    v.extend(c.leg_reach);
    let mut bits: Vec<u64> = v
        .iter()
        .map(|x| if x.is_nan() { u64::MAX } else { x.to_bits() })
        .collect();
    bits.extend([
        u64::from(c.reachable),
        u64::from(c.usable),
        c.unreachable_leg as u64,
    ]);
    bits.extend(c.margin_legs.iter().map(|&l| l as u64));
    bits
}

#[test]
fn map_cells_equal_the_pose_measures_bit_for_bit() {
    // The map's one-pass cell against `Evaluator::measure` (the kinematic state, the
    // generalized loads): on the default model, on b ≠ p, with every limit and with a
    // platform centre of mass off the w axis, at heights
    // where the legs stretch, fold and lose their reach within the map, and after a
    // recompute at another height.
    let mut kinds = [0usize; 3];
    for (model, zs) in [
        (Model::default(), vec![0.9, 0.62, 1.36, 1.5]),
        (b_ne_p(), vec![0.95, 0.7, 1.3]),
        (limited(SphereAxis::Home), vec![0.9, 0.8]),
        (general_platform(), vec![0.9, 1.3]),
    ] {
        let ev = default_ev(&model);
        let mut map = WorkspaceMap::compute(&ev, zs[0], 40f64.to_radians(), 51).unwrap();
        for &z in &zs {
            map.recompute(&ev, z);
            for c in &map.cells {
                let want = ev.measure(z, c.psi_x, c.psi_y);
                assert_eq!(cell_bits(c), cell_bits(&want), "z = {z}: {c:?} vs {want:?}");
                kinds[usize::from(c.reachable) + usize::from(c.usable)] += 1;
            }
        }
    }
    // Unreachable, reachable and usable cells all occur.
    assert!(kinds.iter().all(|&k| k > 0), "{kinds:?}");
}
