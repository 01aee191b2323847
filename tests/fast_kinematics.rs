//! The trigonometry-free inverse kinematics (`solve_leg_cos_sin`, `inverse_kinematics_cos_sin`)
//! against the reference angle solver (`solve_leg`, `inverse_kinematics`), which is kept as it
//! is: seeded random leg configurations and poses in every mode, on several geometries, near
//! serial singularities and with φ near ±180°. Agreement: 1e-13 divided by the leg's
//! singularity measure |sin(φ − θ)| (capped at 1) for cosines and sines; the angles formed on
//! demand are the reference angles bit for bit.
//!
//! The same for the maps of `KinematicState::from_task` (against `KinematicState::new` of the
//! reference angles and against `KinematicState::from_task_reference`, whose general leg maps
//! are kept as they were) and the virtual-work torques (against the generalized loads solved
//! by LU, `rigid_torques_reference`, of both), to 1e-13 relative divided by the serial measure (maps) or by the
//! smaller of the serial and parallel measures (torques), over states in every mode, near both
//! singularities and on geometries with b ≠ p and other link lengths.

mod common;

use nalgebra::Vector3;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::f64::consts::PI;

use rrs3::dynamics::virtual_work::{self, rigid_torques_reference};
use rrs3::dynamics::TaskState;
use rrs3::kinematics::inverse::{
    inverse_kinematics, inverse_kinematics_cos_sin, inverse_kinematics_mode,
    inverse_kinematics_reference, solve_leg, solve_leg_cos_sin, wrap_angle, LegCosSin,
    LegSolutions, WorkingMode,
};
use rrs3::kinematics::singularity::singularity_measures;
use rrs3::kinematics::velocity::{KinematicState, LegConstraints, TaskMap};
use rrs3::{Model, Pose};

/// The models of the physics checks plus geometries with l1 < l2, l1 = l2 and l1 > l2.
fn geometries() -> Vec<(String, Model)> {
    let mut out: Vec<(String, Model)> = common::models()
        .into_iter()
        .map(|(n, m)| (n.to_string(), m))
        .collect();
    let d = Model::default();
    out.extend(common::leg_length_variants(&d));
    out
}

/// The sphere centre of leg `i` at angles θ, φ: B_i + l1 e(θ) + l2 e(φ), e(β) = cos β u − sin β ẑ.
fn sphere_of(m: &Model, i: usize, theta: f64, phi: f64) -> Vector3<f64> {
    let u = m.radial(i);
    m.base_joint(i)
        + u * (m.l1() * theta.cos() + m.l2() * phi.cos())
        + Vector3::z() * (-m.l1() * theta.sin() - m.l2() * phi.sin())
}

/// Both solutions of the fast leg agree with the reference ones (cos, sin and the angles), and
/// the fast cosines and sines close the leg.
fn check_leg(m: &Model, i: usize, s: &Vector3<f64>, what: &str) -> bool {
    let Ok(reference) = solve_leg(m, i, s) else {
        let fast = solve_leg_cos_sin(m, i, s).unwrap_err();
        assert_eq!(
            fast.to_string(),
            solve_leg(m, i, s).unwrap_err().to_string()
        );
        return false;
    };
    let fast: LegCosSin = solve_leg_cos_sin(m, i, s).unwrap();
    let tol = 1e-13 / reference.elbow_sine.min(1.0);
    assert!(
        (fast.elbow_sine - reference.elbow_sine).abs() <= tol,
        "{what}: elbow sine {} vs {}",
        fast.elbow_sine,
        reference.elbow_sine
    );
    assert_eq!(fast.singular(), reference.singular(), "{what}");
    for k in 0..2 {
        let (st, ct) = reference.theta[k].sin_cos();
        let (sp, cp) = reference.phi[k].sin_cos();
        for (name, got, want) in [
            ("cos theta", fast.cos_theta[k], ct),
            ("sin theta", fast.sin_theta[k], st),
            ("cos phi", fast.cos_phi[k], cp),
            ("sin phi", fast.sin_phi[k], sp),
        ] {
            assert!(
                (got - want).abs() <= tol,
                "{what}, solution {k}: {name} {got} vs {want} (tol {tol:e})"
            );
        }
        // The closure from the fast cosines and sines alone.
        let u = m.radial(i);
        let closed = m.base_joint(i)
            + u * (m.l1() * fast.cos_theta[k] + m.l2() * fast.cos_phi[k])
            + Vector3::z() * (-m.l1() * fast.sin_theta[k] - m.l2() * fast.sin_phi[k]);
        assert!(
            (closed - s).norm() < 1e-14 * 4.0,
            "{what}: closure {}",
            (closed - s).norm()
        );
    }
    // The angles on demand are the reference angles, bit for bit.
    let angles: LegSolutions = fast.angles();
    assert_eq!(angles, reference, "{what}");
    for k in 0..2 {
        for a in [angles.theta[k], angles.phi[k]] {
            assert!(a > -PI && a <= PI, "{what}: {a} not in (-pi, pi]");
        }
    }
    true
}

#[test]
fn legs_agree_with_the_reference_over_random_configurations() {
    let mut rng = ChaCha8Rng::seed_from_u64(15);
    for (name, m) in geometries() {
        let mut n = 0;
        for _ in 0..20_000 {
            let i = rng.random_range(0..3);
            let theta = rng.random_range(-PI..PI);
            let phi = rng.random_range(-PI..PI);
            let s = sphere_of(&m, i, theta, phi);
            n += usize::from(check_leg(
                &m,
                i,
                &s,
                &format!("{name}, leg {i}, θ {theta}, φ {phi}"),
            ));
        }
        assert!(n > 19_000, "{name}: only {n} legs compared");
    }
}

#[test]
fn legs_agree_near_serial_singularities_and_at_phi_near_180_degrees() {
    let mut rng = ChaCha8Rng::seed_from_u64(150);
    for (name, m) in geometries() {
        let mut n = 0;
        for _ in 0..5_000 {
            let i = rng.random_range(0..3);
            let theta = rng.random_range(-PI..PI);
            // |ε| from 1e-12 to 1e-1, log-uniform.
            let eps = 10f64.powf(rng.random_range(-12.0..-1.0))
                * if rng.random_bool(0.5) { 1.0 } else { -1.0 };
            for phi in [
                theta + eps,      // stretched
                theta + PI + eps, // folded
                PI + eps,         // φ near +180°
                -PI + eps,        // φ near −180°
            ] {
                let s = sphere_of(&m, i, theta, wrap_angle(phi));
                let what = format!("{name}, leg {i}, θ {theta}, φ {phi}, ε {eps:e}");
                n += usize::from(check_leg(&m, i, &s, &what));
            }
        }
        assert!(n > 15_000, "{name}: only {n} legs compared");
    }
}

#[test]
fn poses_agree_with_the_reference_in_every_mode() {
    let mut rng = ChaCha8Rng::seed_from_u64(1515);
    for (name, m) in geometries() {
        let lim = 35f64.to_radians();
        let reach = m.l1() + m.l2();
        let mut n = 0;
        for _ in 0..4_000 {
            let z = rng.random_range(0.1 * reach..1.05 * reach);
            let (a, b) = (rng.random_range(-lim..lim), rng.random_range(-lim..lim));
            let Ok(pose) = Pose::new(&m, z, a, b) else {
                continue;
            };
            let reference = inverse_kinematics_reference(&m, &pose);
            let fast = inverse_kinematics_cos_sin(&m, &pose);
            let (reference, fast) = match (reference, fast) {
                (Ok(r), Ok(f)) => (r, f),
                (Err(r), Err(f)) => {
                    assert_eq!(r.to_string(), f.to_string(), "{name}");
                    assert_eq!(
                        inverse_kinematics(&m, &pose).unwrap_err().to_string(),
                        r.to_string()
                    );
                    continue;
                }
                (r, f) => panic!("{name}: {r:?} vs {f:?}"),
            };
            // The angles on demand: every route gives the reference angles bit for bit.
            let ik = inverse_kinematics(&m, &pose).unwrap();
            assert_eq!(ik.configurations(), reference, "{name}");
            assert_eq!(ik.iter().collect::<Vec<_>>(), reference.to_vec());
            for (k, r) in reference.iter().enumerate() {
                assert_eq!(ik.get(k), *r);
                assert_eq!(ik.configuration(r.mode), *r);
                assert_eq!(inverse_kinematics_mode(&m, &pose, r.mode).unwrap(), *r);
                assert_eq!(ik.cos_sin(r.mode), fast[k]);
            }
            for (r, f) in reference.iter().zip(&fast) {
                let c = f.configuration();
                assert_eq!(c.mode, r.mode);
                assert_eq!(c.leg_singular, r.leg_singular);
                for i in 0..3 {
                    let measure = (r.phi[i] - r.theta[i]).sin().abs().min(1.0);
                    let tol = 1e-13 / measure;
                    for (got, want) in [(c.theta[i], r.theta[i]), (c.phi[i], r.phi[i])] {
                        assert!(
                            wrap_angle(got - want).abs() <= tol,
                            "{name}, z {z} ψ ({a}, {b}), mode {}: {got} vs {want}",
                            r.mode
                        );
                    }
                    for (got, want) in [
                        (f.cos_theta[i], r.theta[i].cos()),
                        (f.sin_theta[i], r.theta[i].sin()),
                        (f.cos_phi[i], r.phi[i].cos()),
                        (f.sin_phi[i], r.phi[i].sin()),
                    ] {
                        assert!((got - want).abs() <= tol, "{name}: {got} vs {want}");
                    }
                }
            }
            n += 1;
        }
        assert!(n > 500, "{name}: only {n} poses compared");
    }
}

/// [`geometries`] and the default model with drives (an `[actuator]` section).
fn dynamic_models() -> Vec<(String, Model)> {
    let mut out = geometries();
    let text = rrs3::model::DEFAULT_MODEL_TOML.to_string()
        + "\n[actuator]\ngear_ratio = 100.0\nrotor_inertia = 1.2e-4\nviscous = 2.0\ncoulomb = 5.0\n";
    out.push((
        "drives".to_string(),
        Model::from_toml_str(&text, "drives").unwrap(),
    ));
    out
}

/// The largest |a − b| over the largest |b| (or 1e-300 for a zero b).
fn rel(a: &[f64], b: &[f64]) -> f64 {
    let scale = b.iter().fold(0.0f64, |m, x| m.max(x.abs())).max(1e-300);
    a.iter()
        .zip(b)
        .fold(0.0f64, |m, (x, y)| m.max((x - y).abs()))
        / scale
}

/// J and J̇ẋ of a map, as one slice of numbers.
fn entries(m: &TaskMap) -> Vec<f64> {
    m.j.iter().chain(m.jdot_xdot.iter()).copied().collect()
}

/// Every map of a state with its name.
fn maps(s: &KinematicState) -> Vec<(String, TaskMap)> {
    let mut out = vec![
        ("dependent".to_string(), s.dependent),
        ("o7".to_string(), s.o7),
        ("omega".to_string(), s.omega),
        ("theta".to_string(), s.theta),
        ("phi".to_string(), s.phi),
    ];
    for i in 0..3 {
        out.push((format!("sphere {i}"), s.spheres[i]));
        out.push((format!("lower {i} v"), s.lower[i].v));
        out.push((format!("lower {i} omega"), s.lower[i].omega));
        out.push((format!("upper {i} v"), s.upper[i].v));
        out.push((format!("upper {i} omega"), s.upper[i].omega));
    }
    for (k, b) in s.platform_bodies().enumerate() {
        out.push((format!("platform body {k} v"), b.v));
        out.push((format!("platform body {k} omega"), b.omega));
    }
    // A and the diagonal of B.
    out.push((
        "constraints".to_string(),
        TaskMap {
            j: s.constraints.a,
            jdot_xdot: s.constraints.b,
        },
    ));
    out
}

/// The reference torques of a state: `KinematicState::new` of the reference angles, the
/// generalized loads solved by LU, plus the drives.
fn reference_torques(m: &Model, state: &TaskState) -> Result<Vector3<f64>, String> {
    let pose = Pose::new(m, state.x.x, state.x.y, state.x.z).map_err(|e| e.to_string())?;
    let joints =
        inverse_kinematics_reference(m, &pose).map_err(|e| e.to_string())?[state.mode.index()];
    let ks = KinematicState::new(m, &pose, &joints, &state.x_dot).map_err(|e| e.to_string())?;
    let tau = rigid_torques_reference(m, &ks, &state.x_ddot).map_err(|e| e.to_string())?;
    Ok(match m.actuator() {
        None => tau,
        Some(a) => {
            tau + a.drive_torques(
                &ks.theta.rate(&ks.x_dot),
                &ks.theta.acceleration(&state.x_ddot),
            )
        }
    })
}

/// Which kind of state [`random_states`] draws.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Near {
    /// Anywhere in a wide box of poses.
    Anywhere,
    /// Within 1e-12 to 1e-2 (relative to l1 + l2) of the edge of a leg's reach, found by
    /// bisection in z: a leg nearly stretched or folded.
    SerialSingularity,
    /// Within 1e-12 to 1e-2 rad of a sign change of det A along a tilt ray, found by
    /// bisection: near a parallel singularity.
    ParallelSingularity,
}

/// det A of `mode` at (z, ψx, ψy), if reachable.
fn det_a(m: &Model, mode: WorkingMode, z: f64, a: f64, b: f64) -> Option<f64> {
    let pose = Pose::new(m, z, a, b).ok()?;
    let joints = inverse_kinematics_reference(m, &pose).ok()?[mode.index()];
    Some(LegConstraints::new(m, &pose, &joints).a.determinant())
}

/// Random moving states of `mode` on `m` with their reference maps' measures: (state, serial
/// measure, parallel measure). Unreachable poses are skipped.
fn random_states(
    m: &Model,
    mode: WorkingMode,
    near: Near,
    rng: &mut ChaCha8Rng,
    n: usize,
) -> Vec<(TaskState, f64, f64)> {
    let reach = m.l1() + m.l2();
    let lim = 35f64.to_radians();
    let mut out = Vec::new();
    for _ in 0..50 * n {
        if out.len() == n {
            break;
        }
        let (mut a, mut b) = (rng.random_range(-lim..lim), rng.random_range(-lim..lim));
        let z = match near {
            Near::Anywhere => rng.random_range(0.05 * reach..1.05 * reach),
            Near::SerialSingularity => {
                // Bisect between a reachable and an unreachable height.
                let reachable = |z: f64| {
                    Pose::new(m, z, a, b)
                        .map(|p| inverse_kinematics_reference(m, &p).is_ok())
                        .unwrap_or(false)
                };
                let mut lo = rng.random_range(0.3 * reach..0.9 * reach);
                let mut hi = 2.0 * reach;
                if !reachable(lo) {
                    continue;
                }
                while hi - lo > 1e-15 * reach {
                    let mid = 0.5 * (lo + hi);
                    if reachable(mid) {
                        lo = mid;
                    } else {
                        hi = mid;
                    }
                }
                lo - reach * 10f64.powf(rng.random_range(-12.0..-2.0))
            }
            Near::ParallelSingularity => {
                // A sign change of det A along the ray ψ = t (cos μ, sin μ), t up to 80°.
                let z = rng.random_range(0.3 * reach..1.0 * reach);
                let mu = rng.random_range(-PI..PI);
                let det = |t: f64| det_a(m, mode, z, t * mu.cos(), t * mu.sin());
                let step = 2f64.to_radians();
                let Some((mut lo, mut hi)) = (0..40).find_map(|k| {
                    let (t0, t1) = (k as f64 * step, (k + 1) as f64 * step);
                    let (d0, d1) = (det(t0)?, det(t1)?);
                    (d0.signum() != d1.signum()).then_some((t0, t1))
                }) else {
                    continue;
                };
                let d_lo = det(lo).unwrap().signum();
                while hi - lo > 1e-15 {
                    let mid = 0.5 * (lo + hi);
                    match det(mid) {
                        Some(d) if d.signum() == d_lo => lo = mid,
                        Some(_) => hi = mid,
                        None => break,
                    }
                }
                let t = lo - 10f64.powf(rng.random_range(-12.0..-2.0));
                (a, b) = (t * mu.cos(), t * mu.sin());
                z
            }
        };
        let Ok(pose) = Pose::new(m, z, a, b) else {
            continue;
        };
        let Ok(ik) = inverse_kinematics_reference(m, &pose) else {
            continue;
        };
        let joints = ik[mode.index()];
        let sm = singularity_measures(m, &pose, &joints);
        let state = TaskState {
            x: Vector3::new(z, a, b),
            x_dot: Vector3::new(
                rng.random_range(-0.5..0.5),
                rng.random_range(-2.0..2.0),
                rng.random_range(-2.0..2.0),
            ),
            x_ddot: Vector3::new(
                rng.random_range(-3.0..3.0),
                rng.random_range(-10.0..10.0),
                rng.random_range(-10.0..10.0),
            ),
            mode,
        };
        out.push((state, sm.serial, sm.parallel));
    }
    out
}

/// `from_task` against `KinematicState::new` of the reference angles: the same joints bit for
/// bit, every map within 1e-13 relative of the reference's divided by the serial measure, and
/// the same error where the reference fails.
fn check_state(m: &Model, name: &str, state: &TaskState, serial: f64) -> bool {
    let pose = Pose::new(m, state.x.x, state.x.y, state.x.z).unwrap();
    let joints = inverse_kinematics_reference(m, &pose).unwrap()[state.mode.index()];
    let fast = KinematicState::from_task(m, &state.x, &state.x_dot, state.mode);
    let reference = KinematicState::new(m, &pose, &joints, &state.x_dot);
    let (fast, reference) = match (fast, reference) {
        (Ok(f), Ok(r)) => (f, r),
        (Err(f), Err(r)) => {
            assert_eq!(f.to_string(), r.to_string(), "{name}");
            return false;
        }
        (f, r) => panic!("{name} at {:?}: {f:?} vs {r:?}", state.x),
    };
    assert_eq!(fast.joints(), joints, "{name}");
    assert_eq!(reference.joints(), joints, "{name}");
    assert_eq!(fast.cos_sin.mode, state.mode, "{name}");
    assert_eq!(fast.pose, pose, "{name}");
    let tol = 1e-13 / serial.min(1.0);
    // Every map of `fast` within `tol` of those of `other`.
    let close_to = |other: &KinematicState, against: &str| {
        for ((what, f), (_, r)) in maps(&fast).iter().zip(&maps(other)) {
            let e = rel(&entries(f), &entries(r));
            assert!(
                e <= tol,
                "{name}, mode {} at {:?}: {what} differs from {against} by {e:.3e} (serial {serial:.3e})",
                state.mode,
                state.x
            );
        }
    };
    close_to(&reference, "`KinematicState::new`");
    // The reference route's maps (`from_task_reference`, the general leg maps).
    let by_reference =
        KinematicState::from_task_reference(m, &state.x, &state.x_dot, state.mode).unwrap();
    close_to(&by_reference, "the reference route");
    let (mf, mr) = (fast.motion(&state.x_ddot), reference.motion(&state.x_ddot));
    for (f, r) in [
        (mf.theta_dot, mr.theta_dot),
        (mf.theta_ddot, mr.theta_ddot),
        (mf.phi_dot, mr.phi_dot),
        (mf.phi_ddot, mr.phi_ddot),
        (mf.alpha, mr.alpha),
    ] {
        assert!(rel(f.as_slice(), r.as_slice()) <= tol, "{name}: {f} vs {r}");
    }
    true
}

/// The fast torques (`inverse_dynamics`, and `torques` of a prepared state) against
/// [`reference_torques`]: within 1e-13 relative divided by the smaller singularity measure, or
/// the same error.
fn check_torques(m: &Model, name: &str, state: &TaskState, serial: f64, parallel: f64) -> bool {
    let fast = virtual_work::inverse_dynamics(m, state);
    let reference = reference_torques(m, state);
    let (fast, reference) = match (fast, reference) {
        (Ok(f), Ok(r)) => (f, r),
        (Err(f), Err(r)) => {
            assert_eq!(f.to_string(), r, "{name}");
            return false;
        }
        (f, r) => panic!("{name} at {:?}: {f:?} vs {r:?}", state.x),
    };
    let tol = 1e-13 / serial.min(parallel).min(1.0);
    let agree = |what: &str, a: &Vector3<f64>, b: &Vector3<f64>| {
        let e = rel(a.as_slice(), b.as_slice());
        assert!(
            e <= tol,
            "{name}, mode {} at {:?}: {what} {a} vs {b}: {e:.3e} (serial {serial:.3e}, parallel {parallel:.3e})",
            state.mode,
            state.x
        );
    };
    agree("torques", &fast, &reference);
    // `torques` of the prepared state and of the reference state agree too.
    let ks = KinematicState::from_task(m, &state.x, &state.x_dot, state.mode).unwrap();
    let prepared = virtual_work::torques(m, &ks, &state.x_ddot).unwrap();
    agree("prepared-state torques", &prepared, &reference);
    // And the loads of the reference route's maps (`from_task_reference`, the general leg
    // maps) solved by LU.
    let rs = KinematicState::from_task_reference(m, &state.x, &state.x_dot, state.mode).unwrap();
    let mut by_reference_maps = rigid_torques_reference(m, &rs, &state.x_ddot).unwrap();
    if let Some(a) = m.actuator() {
        by_reference_maps += a.drive_torques(
            &rs.theta.rate(&rs.x_dot),
            &rs.theta.acceleration(&state.x_ddot),
        );
    }
    agree("torques on the reference maps", &fast, &by_reference_maps);
    true
}

#[test]
fn states_agree_with_the_reference_maps_in_every_mode() {
    let mut rng = ChaCha8Rng::seed_from_u64(0x15_0001);
    let mut wide_phi = 0;
    for (name, m) in geometries() {
        for mode in WorkingMode::all() {
            let mut n = 0;
            for (state, serial, _) in random_states(&m, mode, Near::Anywhere, &mut rng, 60) {
                n += usize::from(check_state(&m, &name, &state, serial));
                let pose = Pose::new(&m, state.x.x, state.x.y, state.x.z).unwrap();
                let j = inverse_kinematics_reference(&m, &pose).unwrap()[mode.index()];
                wide_phi += j
                    .phi
                    .iter()
                    .filter(|p| p.abs() > 170f64.to_radians())
                    .count();
            }
            assert!(n >= 20, "{name}, mode {mode}: only {n} states compared");
        }
    }
    assert!(wide_phi > 50, "only {wide_phi} legs with |φ| > 170°");
}

#[test]
fn states_agree_with_the_reference_maps_near_serial_singularities() {
    let mut rng = ChaCha8Rng::seed_from_u64(0x15_0002);
    for (name, m) in geometries() {
        for mode in WorkingMode::all() {
            let (mut n, mut close) = (0, 0);
            for (state, serial, _) in random_states(&m, mode, Near::SerialSingularity, &mut rng, 25)
            {
                n += usize::from(check_state(&m, &name, &state, serial));
                close += usize::from(serial < 1e-3);
            }
            assert!(
                n >= 10 && close >= 3,
                "{name}, mode {mode}: {n} states, {close} close"
            );
        }
    }
}

/// Every number of a state (maps, pose, cosines and sines, ẋ), as bits.
fn state_bits(s: &KinematicState) -> Vec<u64> {
    let mut out: Vec<f64> = maps(s).iter().flat_map(|(_, m)| entries(m)).collect();
    out.extend(s.pose.o7.iter().chain(s.pose.rotation.iter()));
    out.extend([s.pose.psi_x, s.pose.psi_y, s.pose.psi_z()]);
    let cs = &s.cos_sin;
    out.extend(cs.cos_theta.iter().chain(&cs.sin_theta));
    out.extend(cs.cos_phi.iter().chain(&cs.sin_phi));
    out.extend(s.x_dot.iter());
    out.into_iter().map(f64::to_bits).collect()
}

/// Every number of a state but its maps (pose, cosines and sines, ẋ), as bits.
fn solution_bits(s: &KinematicState) -> Vec<u64> {
    let mut out: Vec<f64> = s
        .pose
        .o7
        .iter()
        .chain(s.pose.rotation.iter())
        .copied()
        .collect();
    out.extend([s.pose.psi_x, s.pose.psi_y, s.pose.psi_z()]);
    let cs = &s.cos_sin;
    out.extend(cs.cos_theta.iter().chain(&cs.sin_theta));
    out.extend(cs.cos_phi.iter().chain(&cs.sin_phi));
    out.extend(s.x_dot.iter());
    out.into_iter().map(f64::to_bits).collect()
}

/// The serial measure of the reference joints of a state (1 where it is out of reach).
fn serial_measure(m: &Model, s: &TaskState) -> f64 {
    Pose::new(m, s.x.x, s.x.y, s.x.z)
        .ok()
        .and_then(|pose| {
            let joints = inverse_kinematics_reference(m, &pose).ok()?[s.mode.index()];
            Some(singularity_measures(m, &pose, &joints).serial)
        })
        .unwrap_or(1.0)
}

/// `from_task` (the legs solved for the one mode, the maps written in place by the leg maps
/// on the structure of the platform's maps) equals `from_task_reference` (every solution, the
/// maps assembled from their parts by the general leg maps): the pose, the cosines and sines,
/// ẋ, the joint angles and the errors bit for bit, every map within 1e-13 relative divided
/// by the serial measure (the reciprocals of the fast leg maps move the last bits).
/// `update_from_task` equals `from_task` bit for bit. Seeded random states in every mode on
/// every geometry, anywhere, near serial and near parallel singularities, and a grid of
/// heights through the edge of the reach and beyond it.
#[test]
fn from_task_equals_its_reference() {
    let mut rng = ChaCha8Rng::seed_from_u64(0x15_0007);
    let (mut same, mut errors, mut close) = (0, 0, 0);
    for (name, m) in dynamic_models() {
        let mut work = KinematicState::from_task(
            &m,
            &Vector3::new(0.8 * (m.l1() + m.l2()), 0.0, 0.0),
            &Vector3::zeros(),
            WorkingMode::OOO,
        )
        .unwrap();
        let reach = m.l1() + m.l2();
        for mode in WorkingMode::all() {
            let mut states: Vec<(TaskState, f64)> = Vec::new();
            for near in [
                Near::Anywhere,
                Near::SerialSingularity,
                Near::ParallelSingularity,
            ] {
                for (state, serial, _) in random_states(&m, mode, near, &mut rng, 12) {
                    close += usize::from(serial < 1e-3);
                    states.push((state, serial));
                }
            }
            for iz in 0..=60 {
                let z = reach * (0.2 + iz as f64 / 60.0);
                let state = TaskState {
                    x: Vector3::new(z, 0.2, -0.3),
                    x_dot: Vector3::new(0.1, -0.4, 0.3),
                    x_ddot: Vector3::zeros(),
                    mode,
                };
                states.push((state, serial_measure(&m, &state)));
            }
            for (s, serial) in &states {
                let fast = KinematicState::from_task(&m, &s.x, &s.x_dot, mode);
                let reference = KinematicState::from_task_reference(&m, &s.x, &s.x_dot, mode);
                let before = work;
                let updated = work.update_from_task(&m, &s.x, &s.x_dot, mode);
                match (fast, reference) {
                    (Ok(f), Ok(r)) => {
                        assert_eq!(state_bits(&work), state_bits(&f), "{name}, {mode}");
                        assert_eq!(solution_bits(&f), solution_bits(&r), "{name}, {mode}");
                        assert!(updated.is_ok());
                        assert_eq!(f.joints(), r.joints(), "{name}, {mode} at {:?}", s.x);
                        assert_eq!(work.joints(), r.joints());
                        let tol = 1e-13 / serial.min(1.0);
                        for ((what, a), (_, b)) in maps(&f).iter().zip(&maps(&r)) {
                            let e = rel(&entries(a), &entries(b));
                            assert!(
                                e <= tol,
                                "{name}, {mode} at {:?}: {what} differs by {e:.3e} (serial {serial:.3e})",
                                s.x
                            );
                        }
                        same += 1;
                    }
                    (Err(f), Err(r)) => {
                        assert_eq!(f, r, "{name}, {mode} at {:?}", s.x);
                        assert_eq!(updated, Err(r));
                        // On error the workspace is left as it was.
                        assert_eq!(state_bits(&work), state_bits(&before));
                        errors += 1;
                    }
                    (f, r) => panic!("{name}, {mode} at {:?}: {f:?} vs {r:?}", s.x),
                }
            }
        }
    }
    assert!(
        same > 2000 && errors > 300 && close > 50,
        "{same} states equal, {errors} errors equal, {close} near a serial singularity"
    );
}

/// `inverse_kinematics_cos_sin` (which skips the elbow angles) equals the selections of
/// `inverse_kinematics` bit for bit and the cosines and sines of the reference angles within
/// 1e-13 divided by the leg's measure, anywhere and near both singularities, every mode.
#[test]
fn cos_sin_solutions_agree_near_singularities() {
    let mut rng = ChaCha8Rng::seed_from_u64(0x15_0005);
    for (name, m) in geometries() {
        for near in [
            Near::Anywhere,
            Near::SerialSingularity,
            Near::ParallelSingularity,
        ] {
            let (mut n, mut close) = (0, 0);
            for (state, serial, _) in random_states(&m, WorkingMode::OOO, near, &mut rng, 20) {
                let pose = Pose::new(&m, state.x.x, state.x.y, state.x.z).unwrap();
                let (Ok(reference), Ok(fast)) = (
                    inverse_kinematics_reference(&m, &pose),
                    inverse_kinematics_cos_sin(&m, &pose),
                ) else {
                    panic!("{name}: a state of `random_states` out of reach");
                };
                let ik = inverse_kinematics(&m, &pose).unwrap();
                assert_eq!(ik.all_cos_sin(), fast, "{name}");
                for (r, f) in reference.iter().zip(&fast) {
                    assert_eq!((f.mode, f.leg_singular), (r.mode, r.leg_singular));
                    for i in 0..3 {
                        let tol = 1e-13 / (r.phi[i] - r.theta[i]).sin().abs().min(1.0);
                        let (st, ct) = r.theta[i].sin_cos();
                        let (sp, cp) = r.phi[i].sin_cos();
                        for (got, want) in [
                            (f.cos_theta[i], ct),
                            (f.sin_theta[i], st),
                            (f.cos_phi[i], cp),
                            (f.sin_phi[i], sp),
                        ] {
                            assert!((got - want).abs() <= tol, "{name}: {got} vs {want}");
                        }
                    }
                }
                n += 1;
                close += usize::from(serial < 1e-3);
            }
            assert!(n >= 10, "{name}: only {n} poses compared");
            if matches!(near, Near::SerialSingularity) {
                assert!(
                    close >= 3,
                    "{name}: only {close} poses near a serial singularity"
                );
            }
        }
    }
}

#[test]
fn torques_agree_with_the_reference_in_every_mode_and_near_singularities() {
    let mut rng = ChaCha8Rng::seed_from_u64(0x15_0003);
    let mut near_parallel = 0;
    for (name, m) in dynamic_models() {
        for mode in WorkingMode::all() {
            let mut n = 0;
            for near in [
                Near::Anywhere,
                Near::SerialSingularity,
                Near::ParallelSingularity,
            ] {
                for (state, serial, parallel) in random_states(&m, mode, near, &mut rng, 25) {
                    n += usize::from(check_torques(&m, &name, &state, serial, parallel));
                    near_parallel += usize::from(parallel < 1e-3);
                }
            }
            assert!(n >= 20, "{name}, mode {mode}: only {n} states compared");
        }
    }
    assert!(
        near_parallel > 10,
        "only {near_parallel} states near a parallel singularity"
    );
}

/// Out of reach, at a leg singularity and with a non-finite input, the fast routes fail with
/// the reference's errors.
#[test]
fn fast_routes_fail_as_the_reference() {
    let m = Model::default();
    let reach = m.l1() + m.l2();
    let cases = [
        Vector3::new(3.0, 0.0, 0.0),
        Vector3::new(0.9, 0.1, f64::NAN),
        Vector3::new(0.9, 3.0, 3.0),
    ];
    for x in cases {
        let state = TaskState::at_rest(x, WorkingMode::OOO);
        let fast = virtual_work::inverse_dynamics(&m, &state)
            .unwrap_err()
            .to_string();
        assert_eq!(fast, reference_torques(&m, &state).unwrap_err());
        let ks = KinematicState::from_task(&m, &x, &state.x_dot, state.mode).unwrap_err();
        assert_eq!(ks.to_string(), fast);
    }
    // A stretched leg: the height where the first leg leaves the reach.
    let (a, b) = (0.1, -0.05);
    let (mut lo, mut hi) = (0.5 * reach, 2.0 * reach);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        let ok = Pose::new(&m, mid, a, b)
            .map(|p| inverse_kinematics_reference(&m, &p).is_ok())
            .unwrap();
        if ok {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    let state = TaskState::at_rest(Vector3::new(lo, a, b), WorkingMode::OOO);
    let pose = Pose::new(&m, lo, a, b).unwrap();
    let j = inverse_kinematics_reference(&m, &pose).unwrap()[0];
    assert!(j.any_leg_singular(), "{j:?}");
    let fast = virtual_work::inverse_dynamics(&m, &state)
        .unwrap_err()
        .to_string();
    assert_eq!(fast, reference_torques(&m, &state).unwrap_err());
    assert!(fast.contains("serial"), "{fast}");
}
