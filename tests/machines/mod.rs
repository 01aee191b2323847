//! The nominal and the "true" machine of the identification experiments (shared by
//! tests/identify_end_to_end.rs and tests/excite_identify.rs).

use rrs3::actuator::Actuator;
use rrs3::model::PlatformBody;
use rrs3::Model;

/// The default model with drives: N = 100, J_m = 1.2e-4 kg·m², b = 2 N·m·s/rad, f_c = 5 N·m.
pub fn nominal() -> Model {
    Model::default()
        .with_actuator(Some(Actuator {
            gear_ratio: 100.0,
            rotor_inertia: 1.2e-4,
            viscous: 2.0,
            coulomb: 5.0,
            ..Actuator::default()
        }))
        .unwrap()
}

/// The "true" machine: every mass and inertia changed by up to ±30 %, centres of mass moved,
/// products of inertia, other friction and rotor inertia.
pub fn truth() -> Model {
    let d = nominal();
    let mut lo = *d.lower_link();
    let mut up = *d.upper_link();
    lo.mass *= 1.3;
    lo.com_distance *= 0.8;
    lo.inertia *= 0.75;
    up.mass *= 0.7;
    up.com_distance *= 1.15;
    up.inertia *= 1.25;
    let platform = PlatformBody::general(
        35.87 * 1.2,
        [0.02, -0.015, 0.12],
        [0.33, 0.3, 0.58, 0.01, -0.02, 0.015],
    );
    let payload = PlatformBody::general(
        50.0 * 0.75,
        [-0.01, 0.02, 0.28],
        [0.8, 0.9, 1.1, -0.03, 0.0, 0.02],
    );
    Model::new(
        d.gravity(),
        *d.geometry(),
        lo,
        up,
        platform,
        Some(payload),
        d.external_load().copied(),
    )
    .unwrap()
    .with_actuator(Some(Actuator {
        gear_ratio: 100.0,
        rotor_inertia: 1.5e-4,
        viscous: 3.1,
        coulomb: 7.5,
        ..Actuator::default()
    }))
    .unwrap()
}
