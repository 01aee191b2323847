//! The hot paths allocate nothing: a counting global allocator (this test binary only) checks
//! that inverse and forward kinematics, the velocity maps, both analytic inverse-dynamics
//! methods, the prepared multibody solve, trajectory evaluation and the analysis of one
//! trajectory sample make no heap allocation once their inputs are prepared.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

use nalgebra::Vector3;
use rrs3::dynamics::batch::virtual_work_serial;
use rrs3::dynamics::{lagrange, virtual_work, TaskState};
use rrs3::kinematics::forward::forward_kinematics;
use rrs3::kinematics::inverse::{inverse_kinematics, inverse_kinematics_cos_sin, WorkingMode};
use rrs3::kinematics::velocity::KinematicState;
use rrs3::{Model, Pose};

thread_local! {
    static ALLOCATIONS: Cell<usize> = const { Cell::new(0) };
}

/// Counts the allocations of the current thread and forwards everything to the system
/// allocator.
struct Counting;

// SAFETY: every method forwards its arguments unchanged to `System`, which upholds the
// `GlobalAlloc` contract; the only addition is a thread-local counter, which never allocates.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.with(|c| c.set(c.get() + 1));
        // SAFETY: same contract as the caller's.
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: `ptr` was allocated by `System` through `alloc` above with this layout.
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        ALLOCATIONS.with(|c| c.set(c.get() + 1));
        // SAFETY: same contract as the caller's.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

/// Allocations made by `f` on this thread.
fn allocations<R>(f: impl FnOnce() -> R) -> usize {
    let before = ALLOCATIONS.with(Cell::get);
    std::hint::black_box(f());
    ALLOCATIONS.with(Cell::get) - before
}

/// The worked-example pose in motion (mode ooo) that every hot path here runs at.
fn moving_state() -> TaskState {
    TaskState {
        x: Vector3::new(0.9, (-10f64).to_radians(), 15f64.to_radians()),
        x_dot: Vector3::new(0.1, 0.35, -0.17),
        x_ddot: Vector3::new(0.5, -0.87, 1.4),
        mode: WorkingMode::OOO,
    }
}

#[test]
fn hot_paths_allocate_nothing() {
    let model = Model::default();
    let state = moving_state();
    let pose = Pose::new(&model, state.x.x, state.x.y, state.x.z).unwrap();
    let theta = inverse_kinematics(&model, &pose).unwrap().get(0).theta;
    let trajectory = rrs3::trajectory::Trajectory::default();
    let mb = rrs3::multibody::manipulator::Manipulator::new(&model).unwrap();
    let mut data = mb.data();
    // Warm up once (lazily initialised statics, if any, are not the hot path).
    mb.inverse_dynamics(
        &mut data,
        &state,
        &rrs3::analysis::method::assembly_guess(&model, &state).unwrap(),
    )
    .unwrap();

    let batch: Vec<TaskState> = (0..64)
        .map(|k| TaskState {
            mode: WorkingMode::from_index(k % 8),
            ..state
        })
        .collect();
    let mut torques = vec![Ok(Vector3::zeros()); batch.len()];
    let lanes = rrs3::dynamics::batch_simd::VirtualWorkLanes::new(&model);
    let group = [&batch[0], &batch[1], &batch[2], &batch[3]];
    let sample_state = trajectory.state(3.3, WorkingMode::OOO);
    let checks: &[(&str, usize)] = &[
        (
            "pose",
            allocations(|| Pose::new(&model, 0.95, 0.1, -0.2).unwrap()),
        ),
        (
            "inverse kinematics",
            allocations(|| inverse_kinematics(&model, &pose).unwrap()),
        ),
        (
            "inverse kinematics, cos/sin",
            allocations(|| inverse_kinematics_cos_sin(&model, &pose).unwrap()),
        ),
        (
            "virtual-work batch, one thread",
            allocations(|| virtual_work_serial(&model, &batch, &mut torques)),
        ),
        (
            "virtual-work batch, a tail of three lanes",
            allocations(|| virtual_work_serial(&model, &batch[..63], &mut torques[..63])),
        ),
        (
            "virtual-work kernel, one group of four lanes",
            allocations(|| lanes.group(&group)),
        ),
        (
            "forward kinematics",
            allocations(|| forward_kinematics(&model, &theta).unwrap()),
        ),
        (
            "velocity maps",
            allocations(|| {
                KinematicState::from_task(&model, &state.x, &state.x_dot, state.mode).unwrap()
            }),
        ),
        (
            "virtual work",
            allocations(|| virtual_work::inverse_dynamics(&model, &state).unwrap()),
        ),
        (
            "Lagrange",
            allocations(|| lagrange::inverse_dynamics(&model, &state).unwrap()),
        ),
        (
            "Lagrange, with multipliers",
            allocations(|| lagrange::solve(&model, &state).unwrap()),
        ),
        (
            "trajectory evaluation",
            allocations(|| trajectory.eval(3.3)),
        ),
        (
            "trajectory sample (kinematics, both methods, power balance)",
            allocations(|| rrs3::trajectory::samples::analyse(&model, 3.3, &sample_state).unwrap()),
        ),
        (
            "Lagrange reference",
            allocations(|| lagrange::reference::solve(&model, &state).unwrap()),
        ),
        (
            "multibody, prepared",
            allocations(|| {
                mb.inverse_dynamics(
                    &mut data,
                    &state,
                    &rrs3::analysis::method::assembly_guess(&model, &state).unwrap(),
                )
                .unwrap()
            }),
        ),
    ];
    // The counter itself works: a Vec allocates.
    // The design layer's usable-pose kernel and tilt capacity (its inner loops).
    let th = rrs3::workspace::Thresholds::default();
    assert_eq!(
        allocations(|| rrs3::design::tilt::pose_measures_fast(
            &model,
            0.95,
            0.1,
            -0.2,
            WorkingMode::OOO
        )),
        0
    );
    assert_eq!(
        allocations(|| rrs3::design::tilt::tilt_capacity_without_limits(
            &model,
            0.9,
            WorkingMode::OOO,
            &th
        )),
        0
    );
    assert!(allocations(|| vec![1u8; 16]) >= 1);
    for &(name, n) in checks {
        assert_eq!(n, 0, "{name} made {n} heap allocations");
    }
}

#[test]
fn workspace_pose_checks_allocate_nothing() {
    use rrs3::limits::{Limits, SphereAxis};
    use rrs3::workspace::capacity::ray_capacity;
    use rrs3::workspace::{Evaluator, PoseMeasures, Thresholds};
    let model = Model::default()
        .with_limits(Limits {
            theta: Some([-1.4, 0.6]),
            elbow: Some([-2.9, -0.3]),
            sphere_cone: Some(0.6),
            sphere_axis: Some(SphereAxis::Home),
        })
        .unwrap();
    let ev = Evaluator::new(&model, WorkingMode::OOO, Thresholds::default()).unwrap();
    let mut out = PoseMeasures::UNDEFINED;
    let checks = [
        (
            "measure",
            allocations(|| ev.measure_into(0.9, 0.2, -0.1, &mut out)),
        ),
        ("usable", allocations(|| ev.usable(0.9, 0.2, -0.1))),
        ("unreachable", allocations(|| ev.measure(3.0, 0.2, -0.1))),
        ("tilt ray", allocations(|| ray_capacity(&ev, 0.9, 0.7))),
    ];
    for (name, n) in checks {
        assert_eq!(n, 0, "{name} made {n} heap allocations");
    }
    // Without limits the fast kernel decides.
    let free = Model::default();
    let ev = Evaluator::new(&free, WorkingMode::OOO, Thresholds::default()).unwrap();
    let checks = [
        ("fast usable", allocations(|| ev.usable(0.9, 0.2, -0.1))),
        ("fast tilt", allocations(|| ev.usable_tilt(0.9, 0.3, 1.1))),
        ("fast tilt ray", allocations(|| ray_capacity(&ev, 0.9, 0.7))),
        ("map row", {
            let map = rrs3::workspace::WorkspaceMap::compute(&ev, 0.9, 0.7, 41).unwrap();
            let mut row = vec![PoseMeasures::UNDEFINED; 41];
            allocations(|| map.row_into(&ev, 1.0, 7, &mut row))
        }),
        (
            "kernel",
            allocations(|| {
                rrs3::workspace::kernel::pose_kernel(&free, 0.9, 0.2, -0.1, WorkingMode::OOO)
            }),
        ),
    ];
    for (name, n) in checks {
        assert_eq!(n, 0, "{name} made {n} heap allocations");
    }
}

#[test]
fn kinematics_kernels_allocate_nothing() {
    use rrs3::kinematics::inverse::inverse_kinematics_mode;
    let model = Model::default();
    let state = moving_state();
    let pose = Pose::new(&model, state.x.x, state.x.y, state.x.z).unwrap();
    let ik = inverse_kinematics(&model, &pose).unwrap();
    let joints = ik.get(0);
    let ks = KinematicState::from_task(&model, &state.x, &state.x_dot, state.mode).unwrap();
    let checks = [
        ("IK angles, all modes", allocations(|| ik.configurations())),
        ("IK angles, one mode", allocations(|| ik.get(5))),
        (
            "IK of one mode",
            allocations(|| inverse_kinematics_mode(&model, &pose, WorkingMode::OOO).unwrap()),
        ),
        (
            "state from angles",
            allocations(|| KinematicState::new(&model, &pose, &joints, &state.x_dot).unwrap()),
        ),
        ("motion", allocations(|| ks.motion(&state.x_ddot))),
        (
            "torques of a state",
            allocations(|| virtual_work::torques(&model, &ks, &state.x_ddot).unwrap()),
        ),
    ];
    for (name, n) in checks {
        assert_eq!(n, 0, "{name} made {n} heap allocations");
    }
}
