//! The four-lane virtual-work kernel (`rrs3::dynamics::batch_simd`, behind
//! `dynamics::batch`) against the scalar method `virtual_work::inverse_dynamics`, kept as the
//! reference: seeded random states in all eight working modes on several geometries (b ≠ p,
//! drives with Coulomb friction, general centres of mass and inertias, l1 ≶ l2), states
//! walked towards the edge of the reach (serial singularities), φ near ±180°, non-finite and
//! unreachable lanes mixed into groups, and batch lengths that are not multiples of four.
//!
//! Agreement: |τ − τ_ref|∞ ≤ 1e-13 |τ_ref|∞ / min(1, μ), μ = min(serial, parallel) measure of
//! the state; every lane the kernel leaves to the scalar method, and every error, is the
//! scalar result itself (compared with `==`).

mod common;

use nalgebra::Vector3;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use rrs3::actuator::Actuator;
use rrs3::dynamics::batch::{virtual_work_parallel, virtual_work_serial};
use rrs3::dynamics::batch_simd::VirtualWorkLanes;
use rrs3::dynamics::{virtual_work, TaskState};
use rrs3::kinematics::inverse::WorkingMode;
use rrs3::kinematics::singularity::SingularityMeasures;
use rrs3::kinematics::velocity::KinematicState;
use rrs3::{DynamicsError, KinematicsError, Model};

/// The models of the physics checks, zero gravity, drives with and without Coulomb friction,
/// and three more geometries (l1 < l2, l1 = l2, l1 > l2 with b ≫ p).
fn models() -> Vec<(String, Model)> {
    let mut out: Vec<(String, Model)> = common::models_with_zero_gravity()
        .into_iter()
        .map(|(n, m)| (n.to_string(), m))
        .collect();
    let d = Model::default();
    for coulomb in [0.0, 1.5] {
        let drive = Actuator {
            gear_ratio: 50.0,
            rotor_inertia: 2e-4,
            viscous: 0.3,
            coulomb,
            ..Actuator::default()
        };
        out.push((
            format!("drives, coulomb {coulomb}"),
            d.with_actuator(Some(drive)).unwrap(),
        ));
    }
    out.extend(common::leg_length_variants(&d));
    out
}

/// A random state of `mode` with z over the model's whole reach, |ψ| ≤ 50°, rates up to
/// 2 m/s and 5 rad/s, accelerations up to 20 m/s² and 50 rad/s² (unreachable ones included).
fn random_state(rng: &mut ChaCha8Rng, model: &Model, mode: WorkingMode) -> TaskState {
    let reach = model.l1() + model.l2();
    let lim = 50f64.to_radians();
    TaskState {
        x: Vector3::new(
            rng.random_range(-0.2 * reach..1.05 * reach),
            rng.random_range(-lim..lim),
            rng.random_range(-lim..lim),
        ),
        x_dot: Vector3::new(
            rng.random_range(-2.0..2.0),
            rng.random_range(-5.0..5.0),
            rng.random_range(-5.0..5.0),
        ),
        x_ddot: Vector3::new(
            rng.random_range(-20.0..20.0),
            rng.random_range(-50.0..50.0),
            rng.random_range(-50.0..50.0),
        ),
        mode,
    }
}

/// min(serial, parallel) singularity measure of a state the scalar method solves.
fn measure(model: &Model, s: &TaskState) -> f64 {
    let ks = KinematicState::from_task(model, &s.x, &s.x_dot, s.mode).unwrap();
    let m = SingularityMeasures::from_constraints(model, &ks.constraints);
    m.serial.min(m.parallel)
}

/// The largest |φ_i| (rad) of a state the scalar method solves.
fn max_abs_phi(model: &Model, s: &TaskState) -> f64 {
    let ks = KinematicState::from_task(model, &s.x, &s.x_dot, s.mode).unwrap();
    ks.joints().phi.iter().fold(0.0, |a, p| a.max(p.abs()))
}

/// Counts of what a comparison saw.
#[derive(Default, Debug)]
struct Seen {
    kernel: usize,
    scalar_ok: usize,
    errors: usize,
    near_singular: usize,
    phi_near_pi: usize,
    worst: f64,
}

/// Checks one kernel result against the reference.
fn check(
    model: &Model,
    s: &TaskState,
    got: &Result<Vector3<f64>, DynamicsError>,
    seen: &mut Seen,
    what: &str,
) {
    let want = virtual_work::inverse_dynamics(model, s);
    match (&want, got) {
        (Ok(w), Ok(g)) => {
            // Equal, or the same non-finite values of the scalar path.
            if format!("{g:?}") == format!("{w:?}") {
                return;
            }
            let mu = measure(model, s).min(1.0);
            let err = (g - w).amax() / w.amax() * mu;
            seen.worst = seen.worst.max(err);
            assert!(
                err <= 1e-13,
                "{what}: {s:?}: kernel {g:?} vs scalar {w:?} (relative {err:.2e} × measure {mu:.2e})"
            );
        }
        // Debug strings, so that a NaN in an error equals itself.
        _ => assert_eq!(format!("{got:?}"), format!("{want:?}"), "{what}: {s:?}"),
    }
}

/// Checks the kernel's own lanes of one group and the batch results of its states.
fn check_group(
    model: &Model,
    lanes: &VirtualWorkLanes,
    group: &[TaskState; 4],
    seen: &mut Seen,
    what: &str,
) {
    let refs = [&group[0], &group[1], &group[2], &group[3]];
    let own = lanes.group(&refs);
    let mut out = vec![Ok(Vector3::zeros()); 4];
    virtual_work_serial(model, group, &mut out);
    for k in 0..4 {
        let s = &group[k];
        let want = virtual_work::inverse_dynamics(model, s);
        if let Some(t) = own[k] {
            seen.kernel += 1;
            assert!(
                want.is_ok(),
                "{what}: kernel solved a state the scalar method rejects: {s:?}: {want:?}"
            );
            assert_eq!(out[k], Ok(t), "{what}: batch and kernel differ");
            if measure(model, s) < 0.1 {
                seen.near_singular += 1;
            }
            if max_abs_phi(model, s) > 170f64.to_radians() {
                seen.phi_near_pi += 1;
            }
        } else if want.is_ok() {
            seen.scalar_ok += 1;
        } else {
            seen.errors += 1;
        }
        if let Some(t) = own[k] {
            check(model, s, &Ok(t), seen, what);
        }
        check(model, s, &out[k], seen, what);
    }
}

#[test]
fn random_states_in_every_mode_and_geometry() {
    let mut rng = ChaCha8Rng::seed_from_u64(0x51_3d);
    let mut total = Seen::default();
    for (name, model) in models() {
        let lanes = VirtualWorkLanes::new(&model);
        let mut seen = Seen::default();
        for mode in WorkingMode::all() {
            for _ in 0..250 {
                // Lanes of different modes in one group, as in a states file.
                let group = std::array::from_fn(|k| {
                    let m = if k == 0 {
                        mode
                    } else {
                        WorkingMode::from_index(rng.random_range(0..8))
                    };
                    random_state(&mut rng, &model, m)
                });
                check_group(
                    &model,
                    &lanes,
                    &group,
                    &mut seen,
                    &format!("{name}, {mode}"),
                );
            }
        }
        assert!(
            seen.kernel > 1000,
            "{name}: only {} lanes in the kernel: {seen:?}",
            seen.kernel
        );
        assert!(
            seen.errors > 100,
            "{name}: only {} failing lanes: {seen:?}",
            seen.errors
        );
        total.kernel += seen.kernel;
        total.phi_near_pi += seen.phi_near_pi;
        total.worst = total.worst.max(seen.worst);
        eprintln!("{name}: {seen:?}");
    }
    assert!(
        total.phi_near_pi > 50,
        "φ near ±180° only {} times",
        total.phi_near_pi
    );
    eprintln!("worst relative difference × measure: {:.2e}", total.worst);
}

/// States walked towards the edge of the reach along z (a leg stretching or folding: the
/// serial measure goes to 0), through the kernel's margins to the scalar method's errors.
#[test]
fn towards_the_edge_of_the_reach() {
    let mut rng = ChaCha8Rng::seed_from_u64(0xed9e);
    for (name, model) in models() {
        let lanes = VirtualWorkLanes::new(&model);
        let mut seen = Seen::default();
        for mode in WorkingMode::all() {
            for _ in 0..12 {
                let mut s = random_state(&mut rng, &model, mode);
                s.x.x = 0.5 * (model.l1() + model.l2());
                if virtual_work::inverse_dynamics(&model, &s).is_err() {
                    continue;
                }
                // Bisect z up to the edge of the reach (or of the solved set).
                let (mut lo, mut hi) = (s.x.x, 2.0 * (model.l1() + model.l2()));
                for _ in 0..60 {
                    let mid = 0.5 * (lo + hi);
                    let t = TaskState {
                        x: Vector3::new(mid, s.x.y, s.x.z),
                        ..s
                    };
                    if virtual_work::inverse_dynamics(&model, &t).is_ok() {
                        lo = mid;
                    } else {
                        hi = mid;
                    }
                }
                let walk: Vec<TaskState> = (1..=12)
                    .flat_map(|k| {
                        let h = 10f64.powi(-k);
                        [lo - h, hi + h, lo - 0.5 * h, lo - 3.0 * h]
                    })
                    .map(|z| TaskState {
                        x: Vector3::new(z, s.x.y, s.x.z),
                        ..s
                    })
                    .collect();
                for g in walk.chunks_exact(4) {
                    check_group(
                        &model,
                        &lanes,
                        &[g[0], g[1], g[2], g[3]],
                        &mut seen,
                        &format!("{name}, {mode}, edge"),
                    );
                }
            }
        }
        // Kernel lanes close to the margin, scalar lanes inside it, and the errors beyond.
        assert!(seen.near_singular > 20, "{name}: {seen:?}");
        assert!(seen.scalar_ok > 20, "{name}: {seen:?}");
        assert!(seen.errors > 20, "{name}: {seen:?}");
        eprintln!("{name} (edge): {seen:?}");
    }
}

/// Non-finite and out-of-range inputs in every field, mixed with good lanes: the same
/// errors as the scalar method, on the same rows.
#[test]
fn non_finite_lanes_are_the_scalar_errors() {
    let model = Model::default();
    let lanes = VirtualWorkLanes::new(&model);
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let mut seen = Seen::default();
    let good = TaskState {
        x: Vector3::new(0.9, 0.1, -0.2),
        x_dot: Vector3::new(0.1, 0.3, -0.2),
        x_ddot: Vector3::new(0.5, -1.0, 0.8),
        mode: WorkingMode::OOO,
    };
    for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY, 1e300, 3.5] {
        for field in 0..9 {
            for slot in 0..4 {
                let mut group = [good; 4];
                for (k, g) in group.iter_mut().enumerate() {
                    g.mode = WorkingMode::from_index(rng.random_range(0..8));
                    g.x.y += 0.01 * k as f64;
                }
                let s = &mut group[slot];
                match field / 3 {
                    0 => s.x[field % 3] = bad,
                    1 => s.x_dot[field % 3] = bad,
                    _ => s.x_ddot[field % 3] = bad,
                }
                check_group(
                    &model,
                    &lanes,
                    &group,
                    &mut seen,
                    &format!("{bad} in field {field}"),
                );
            }
        }
    }
    assert!(seen.errors >= 9 * 3 * 4, "{seen:?}");
    assert!(seen.kernel > 300, "{seen:?}");
}

/// Lengths 0–13 and a long batch: every row is the row of the same state alone, the
/// parallel batch equals the serial one bit for bit.
#[test]
fn tails_and_parallel_batches() {
    let model = Model::default();
    let mut rng = ChaCha8Rng::seed_from_u64(99);
    let states: Vec<TaskState> = (0..5003)
        .map(|_| {
            let mode = WorkingMode::from_index(rng.random_range(0..8));
            let mut s = random_state(&mut rng, &model, mode);
            s.x.x = rng.random_range(0.7..1.2);
            s
        })
        .collect();
    let mut seen = Seen::default();
    for n in 0..=13 {
        for start in [0, 1, 2, 3] {
            let slice = &states[start..start + n];
            let mut out = vec![
                Err(DynamicsError::from(KinematicsError::NotFinite {
                    name: "unset",
                    value: 0.0
                }));
                n
            ];
            virtual_work_serial(&model, slice, &mut out);
            for (s, o) in slice.iter().zip(&out) {
                check(&model, s, o, &mut seen, &format!("length {n}"));
            }
        }
    }
    let mut serial = vec![Ok(Vector3::zeros()); states.len()];
    let mut parallel = serial.clone();
    virtual_work_serial(&model, &states, &mut serial);
    virtual_work_parallel(&model, &states, &mut parallel);
    assert_eq!(serial, parallel);
    for (s, o) in states.iter().zip(&serial) {
        check(&model, s, o, &mut seen, "long batch");
    }
    assert!(serial.iter().filter(|r| r.is_ok()).count() > 2000);
}
