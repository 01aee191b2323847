//! The copies of the virtual-work torques compiled for AVX2 and for the build's target
//! (chosen at run time by `virtual_work::inverse_dynamics`) give the same bits, errors included: over seeded random
//! states of every working mode and several geometries, over a wider box that reaches past
//! the workspace, and at the edge of a leg's reach (a leg stretched or folded, found by
//! bisection in z). On a processor without AVX2 there is one copy and nothing to compare.

mod common;

use nalgebra::Vector3;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use rrs3::dynamics::virtual_work;
use rrs3::dynamics::TaskState;
use rrs3::kinematics::inverse::WorkingMode;
use rrs3::{Model, Pose};

/// The models compared: those of every physics check and three other leg geometries.
fn models() -> Vec<(String, Model)> {
    let mut all: Vec<(String, Model)> = common::models()
        .into_iter()
        .map(|(n, m)| (n.to_string(), m))
        .collect();
    all.extend(common::leg_length_variants(&Model::default()));
    all
}

/// Both copies of the torques at `s`, compared bit for bit (the debug form prints every f64 exactly, signs
/// of zeros included). False if the processor has no AVX2.
fn same_bits(model: &Model, s: &TaskState, what: &str) -> bool {
    let t_portable = virtual_work::inverse_dynamics_copy(model, s, false)
        .expect("the portable copy always runs");
    let Some(t_avx2) = virtual_work::inverse_dynamics_copy(model, s, true) else {
        return false;
    };
    assert_eq!(
        format!("{t_portable:?}"),
        format!("{t_avx2:?}"),
        "{what}: torques at {s:?}"
    );
    let t_chosen = virtual_work::inverse_dynamics(model, s);
    assert_eq!(
        format!("{t_chosen:?}"),
        format!("{t_avx2:?}"),
        "{what}: {s:?}"
    );
    true
}

fn rates(rng: &mut ChaCha8Rng) -> (Vector3<f64>, Vector3<f64>) {
    (
        Vector3::new(
            rng.random_range(-0.5..0.5),
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
        ),
        Vector3::new(
            rng.random_range(-2.0..2.0),
            rng.random_range(-4.0..4.0),
            rng.random_range(-4.0..4.0),
        ),
    )
}

#[test]
fn copies_agree_bit_for_bit_on_random_states() {
    let mut rng = ChaCha8Rng::seed_from_u64(0x5eed_a0c2);
    let mut compared = 0;
    for (name, model) in models() {
        for mode in WorkingMode::all() {
            for _ in 0..40 {
                let s = common::random_state(&mut rng, &model, mode);
                compared += usize::from(same_bits(&model, &s, &name));
            }
            // A wider box, past the workspace and the legs' reach: errors compared too.
            let lim = 45f64.to_radians();
            for _ in 0..40 {
                let (x_dot, x_ddot) = rates(&mut rng);
                let s = TaskState {
                    x: Vector3::new(
                        rng.random_range(0.2..2.0),
                        rng.random_range(-lim..lim),
                        rng.random_range(-lim..lim),
                    ),
                    x_dot,
                    x_ddot,
                    mode,
                };
                compared += usize::from(same_bits(&model, &s, &name));
            }
        }
    }
    if std::arch::is_x86_feature_detected!("avx2") {
        assert!(compared > 5000, "{compared} states compared");
    } else {
        eprintln!("no AVX2: one copy, nothing compared");
    }
}

#[test]
fn copies_agree_bit_for_bit_at_the_edge_of_reach() {
    let mut rng = ChaCha8Rng::seed_from_u64(0xed9e);
    let mut near = 0;
    for (name, model) in models() {
        let reaches = |z: f64, a: f64, b: f64| {
            Pose::new(&model, z, a, b)
                .is_ok_and(|p| rrs3::kinematics::inverse::inverse_kinematics(&model, &p).is_ok())
        };
        let lim = 20f64.to_radians();
        for _ in 0..12 {
            let (a, b) = (rng.random_range(-lim..lim), rng.random_range(-lim..lim));
            // Bisect z between a reachable height and one past the reach (legs stretched).
            let (mut lo, mut hi) = (0.9, 3.0);
            if !reaches(lo, a, b) || reaches(hi, a, b) {
                continue;
            }
            for _ in 0..60 {
                let mid = 0.5 * (lo + hi);
                if reaches(mid, a, b) {
                    lo = mid;
                } else {
                    hi = mid;
                }
            }
            for d in [1e-2, 1e-4, 1e-6, 1e-8, 1e-10, 1e-12, 0.0] {
                for mode in WorkingMode::all() {
                    let (x_dot, x_ddot) = rates(&mut rng);
                    let s = TaskState {
                        x: Vector3::new(lo - d, a, b),
                        x_dot,
                        x_ddot,
                        mode,
                    };
                    near += usize::from(same_bits(&model, &s, &name));
                }
            }
        }
    }
    if std::arch::is_x86_feature_detected!("avx2") {
        assert!(near > 1000, "{near} states compared");
    }
}
