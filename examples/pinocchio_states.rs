//! The inputs of the Pinocchio cross-check and benchmark (bench/pinocchio): model parameters
//! and the joint states of seeded task states, with the torques rrs3 computes for them by
//! virtual work.
//!
//! ```text
//! cargo run --release --example pinocchio_states -- OUT.txt
//! cargo run --release --example pinocchio_states -- --time BATCHES BATCH_SECONDS
//! ```
//!
//! The second form times the virtual-work inverse dynamics of the bench state exactly as
//! `rrs3 bench` does (`id_virtual_work_ns`: the same call and the same median-of-batches
//! timer), with the given number and length of batches, and prints
//! `{"id_virtual_work_ns": ...}`. Many short batches (e.g. 2001 of 50 µs) fit inside one
//! scheduler time slice, so their median holds up on a loaded machine where `rrs3 bench`'s
//! 20 ms batches are preempted.
//!
//! Three models: the default one (SPEC §2.3, payload and external force included), one with
//! b ≠ p (p < b), other link data and g = 9.80665 m/s², and one with p > b, no gravity and a
//! general platform body (centre of mass off the w axis, inertia with products). The first
//! state of the default model is the moving state `rrs3 bench` times (`id_virtual_work_ns`):
//! x = (0.9 m, −10°, 15°), ẋ = (0.1 m/s, 20°/s, −10°/s), ẍ = (0.5 m/s², −50°/s², 80°/s²),
//! mode "ooo". Then, per model and working mode, seeded random states away from
//! singularities (serial measure > 0.1, parallel measure > 0.05).
//!
//! The file is plain text, one record per line, a keyword then numbers (SI, base frame;
//! angles in rad; every number printed so that it reads back exactly):
//!
//! ```text
//! model NAME
//! gravity g
//! geometry b p l1 l2
//! lower m d I                    (lower link: mass, centre of mass from the active axis, inertia)
//! upper m d I                    (upper link: centre of mass from the elbow)
//! body m cu cv cw Ixx Iyy Izz Ixy Ixz Iyz   (each body fixed to the platform, in uvw)
//! force Fx Fy Fz                 (applied at O7)
//! state LABEL MODE
//! q   θ1 θ2 θ3 φ1 φ2 φ3 O7x O7y O7z ψx ψy ψz   (φ absolute, R = X(ψx)·Y(ψy)·Z(ψz))
//! qd  the 12 rates
//! qdd the 12 accelerations
//! omega ωx ωy ωz                 (platform angular velocity)
//! alpha αx αy αz                 (platform angular acceleration)
//! tau τ1 τ2 τ3                   (rrs3 virtual-work torques, N·m)
//! end
//! ```

use std::fmt::Write as _;
use std::path::Path;

use nalgebra::Vector3;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rrs3::analysis::bench::{bench_state, time_per_call, BenchConfig};
use rrs3::dynamics::{virtual_work, TaskState};
use rrs3::kinematics::singularity::SingularityMeasures;
use rrs3::kinematics::velocity::KinematicState;
use rrs3::state::WorkingMode;
use rrs3::Model;

/// Seeded random states per model and working mode.
const STATES_PER_MODE: usize = 2;

/// p < b, other link data, standard gravity, no payload, another external force.
const SMALL_PLATFORM: &str = r#"
gravity = 9.80665
[geometry]
base_radius = 0.60
platform_radius = 0.30
lower_link_length = 0.55
upper_link_length = 0.80
[lower_link]
mass = 12.0
com_distance = 0.31
inertia = 0.45
[upper_link]
mass = 7.5
com_distance = 0.36
inertia = 0.52
[platform]
mass = 20.0
com_offset = -0.05
inertia = [0.4, 0.6, 0.9]
[external_load]
force = [-40.0, 25.0, -60.0]
"#;

/// p > b, no gravity (inertia and the external force alone), a general platform body.
const WIDE_PLATFORM: &str = r#"
gravity = 0.0
[geometry]
base_radius = 0.40
platform_radius = 0.55
lower_link_length = 0.65
upper_link_length = 0.70
[lower_link]
mass = 9.0
com_distance = 0.25
inertia = 0.30
[upper_link]
mass = 6.0
com_distance = 0.30
inertia = 0.25
[platform]
mass = 30.0
com = [0.03, -0.02, 0.11]
inertia_full = [0.50, 0.62, 0.95, 0.04, -0.03, 0.05]
[payload]
mass = 8.0
com_offset = 0.2
inertia = [0.1, 0.12, 0.15]
[external_load]
force = [15.0, -30.0, 45.0]
"#;

const USAGE: &str =
    "usage: pinocchio_states OUT.txt | pinocchio_states --time BATCHES BATCH_SECONDS";

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    if let [flag, batches, seconds] = args.as_slice() {
        if flag == "--time" {
            return time_bench_state(batches, seconds);
        }
    }
    let [out] = args.as_slice() else {
        eprintln!("{USAGE}");
        std::process::exit(2);
    };
    match states_file() {
        Ok(text) => {
            if let Err(e) = rrs3::atomic_file::write_atomic(Path::new(out), text.as_bytes()) {
                eprintln!("pinocchio_states: cannot write {out}: {e}");
                std::process::exit(1);
            }
        }
        Err(e) => {
            eprintln!("pinocchio_states: {e}");
            std::process::exit(1);
        }
    }
}

/// `--time BATCHES BATCH_SECONDS`: `id_virtual_work_ns` of the default model with another
/// batch configuration.
fn time_bench_state(batches: &str, seconds: &str) {
    let (Ok(batches), Ok(batch_seconds)) = (batches.parse::<usize>(), seconds.parse::<f64>())
    else {
        eprintln!("pinocchio_states: --time needs a count and a duration in s ({USAGE})");
        std::process::exit(2);
    };
    if batches == 0 || !(batch_seconds > 0.0 && batch_seconds < 10.0) {
        eprintln!("pinocchio_states: --time needs at least one batch and 0 < BATCH_SECONDS < 10");
        std::process::exit(2);
    }
    let model = Model::default();
    let state = bench_state();
    if let Err(e) = virtual_work::inverse_dynamics(&model, &state) {
        eprintln!("pinocchio_states: {e}");
        std::process::exit(1);
    }
    let cfg = BenchConfig {
        batches,
        batch_seconds,
    };
    let ns = 1e9
        * time_per_call(&cfg, || {
            virtual_work::inverse_dynamics(&model, std::hint::black_box(&state))
        });
    println!("{{\"id_virtual_work_ns\": {ns:.1}}}");
}

/// The whole file.
fn states_file() -> Result<String, String> {
    let mut text =
        String::from("# rrs3 joint states for bench/pinocchio (examples/pinocchio_states.rs)\n");
    let bench = bench_state();
    let models = [
        ("default", Model::default()),
        ("small_platform", parse(SMALL_PLATFORM, "small_platform")?),
        ("wide_platform", parse(WIDE_PLATFORM, "wide_platform")?),
    ];
    for (k, (name, model)) in models.iter().enumerate() {
        write_model(&mut text, name, model);
        if k == 0 {
            write_state(&mut text, model, "bench", &bench)?;
        }
        let mut rng = ChaCha8Rng::seed_from_u64(0x5eed_0000 + k as u64);
        for (m, mode) in WorkingMode::all().into_iter().enumerate() {
            for n in 0..STATES_PER_MODE {
                let state = random_state(model, mode, &mut rng)
                    .ok_or_else(|| format!("{name}: no regular state found in mode {mode}"))?;
                write_state(
                    &mut text,
                    model,
                    &format!("random{}", m * STATES_PER_MODE + n),
                    &state,
                )?;
            }
        }
    }
    Ok(text)
}

fn parse(toml: &str, name: &str) -> Result<Model, String> {
    Model::from_toml_str(toml, name).map_err(|e| e.to_string())
}

/// A state of `mode` with x drawn over a band of heights and tilts up to 25°, and ẋ, ẍ of the
/// size a fast trajectory has; redrawn until both singularity measures are comfortable.
fn random_state(model: &Model, mode: WorkingMode, rng: &mut ChaCha8Rng) -> Option<TaskState> {
    let reach = model.l1() + model.l2();
    let tilt = 25f64.to_radians();
    for _ in 0..100_000 {
        let state = TaskState {
            x: Vector3::new(
                rng.random_range(0.35 * reach..0.9 * reach),
                rng.random_range(-tilt..tilt),
                rng.random_range(-tilt..tilt),
            ),
            x_dot: Vector3::new(
                rng.random_range(-0.5..0.5),
                rng.random_range(-1.5..1.5),
                rng.random_range(-1.5..1.5),
            ),
            x_ddot: Vector3::new(
                rng.random_range(-3.0..3.0),
                rng.random_range(-10.0..10.0),
                rng.random_range(-10.0..10.0),
            ),
            mode,
        };
        let Ok(ks) = KinematicState::from_task(model, &state.x, &state.x_dot, mode) else {
            continue;
        };
        let s = SingularityMeasures::from_constraints(model, &ks.constraints);
        if s.serial > 0.1 && s.parallel > 0.05 {
            return Some(state);
        }
    }
    None
}

fn write_model(text: &mut String, name: &str, model: &Model) {
    let lo = model.lower_link();
    let up = model.upper_link();
    let _ = writeln!(text, "model {name}");
    line(text, "gravity", &[model.gravity()]);
    line(
        text,
        "geometry",
        &[model.b(), model.p(), model.l1(), model.l2()],
    );
    line(text, "lower", &[lo.mass, lo.com_distance, lo.inertia]);
    line(text, "upper", &[up.mass, up.com_distance, up.inertia]);
    for body in model.platform_bodies() {
        let c = body.com_uvw();
        let i = body.inertia_uvw();
        line(
            text,
            "body",
            &[
                body.mass,
                c.x,
                c.y,
                c.z,
                i[(0, 0)],
                i[(1, 1)],
                i[(2, 2)],
                i[(0, 1)],
                i[(0, 2)],
                i[(1, 2)],
            ],
        );
    }
    line(text, "force", model.external_force().as_slice());
}

fn write_state(text: &mut String, model: &Model, label: &str, s: &TaskState) -> Result<(), String> {
    let ks = KinematicState::from_task(model, &s.x, &s.x_dot, s.mode).map_err(|e| e.to_string())?;
    let tau = virtual_work::inverse_dynamics(model, s).map_err(|e| e.to_string())?;
    let m = ks.motion(&s.x_ddot);
    let o7 = ks.pose.o7;
    let o7_dot = ks.o7.rate(&s.x_dot);
    let o7_ddot = ks.o7.acceleration(&s.x_ddot);
    let coords = |theta: &[f64], phi: &[f64], o7: &Vector3<f64>, psi: [f64; 3]| {
        let mut v = Vec::with_capacity(12);
        v.extend_from_slice(theta);
        v.extend_from_slice(phi);
        v.extend_from_slice(o7.as_slice());
        v.extend_from_slice(&psi);
        v
    };
    let _ = writeln!(text, "state {label} {}", s.mode);
    let joints = ks.joints();
    let q = coords(
        &joints.theta,
        &joints.phi,
        &o7,
        [ks.pose.psi_x, ks.pose.psi_y, ks.pose.psi_z()],
    );
    line(text, "q", &q);
    let qd = coords(
        m.theta_dot.as_slice(),
        m.phi_dot.as_slice(),
        &o7_dot,
        [s.x_dot.y, s.x_dot.z, m.dependent_dot.z],
    );
    line(text, "qd", &qd);
    let qdd = coords(
        m.theta_ddot.as_slice(),
        m.phi_ddot.as_slice(),
        &o7_ddot,
        [s.x_ddot.y, s.x_ddot.z, m.dependent_ddot.z],
    );
    line(text, "qdd", &qdd);
    line(text, "omega", m.omega.as_slice());
    line(text, "alpha", m.alpha.as_slice());
    line(text, "tau", tau.as_slice());
    text.push_str("end\n");
    Ok(())
}

/// `key v1 v2 ...`, each number in the shortest form that reads back exactly.
fn line(text: &mut String, key: &str, values: &[f64]) {
    text.push_str(key);
    for v in values {
        let _ = write!(text, " {v:e}");
    }
    text.push('\n');
}
