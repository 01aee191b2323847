//! Trajectory design: continuity, rest, derivatives against finite differences, the default
//! trajectory's workspace, file errors and the workspace check.

use nalgebra::Vector3;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rrs3::kinematics::inverse::{inverse_kinematics_mode, solve_leg, WorkingMode};
use rrs3::kinematics::singularity::singularity_measures;
use rrs3::trajectory::{
    validate, validate_with, Trajectory, TrajectoryError, Waypoint, WorkspaceLimits,
    MIN_ELBOW_SINE, MIN_PARALLEL_MEASURE,
};
use rrs3::{Model, Pose};

fn max_abs(v: Vector3<f64>) -> f64 {
    v.amax()
}

#[test]
fn continuous_through_every_waypoint_and_at_rest_there() {
    let traj = Trajectory::default();
    let eps = 1e-9;
    for w in traj.waypoints() {
        let at = traj.eval(w.t);
        assert_eq!(at.x, w.x, "position at waypoint t = {}", w.t);
        assert_eq!(
            max_abs(at.x_dot) + max_abs(at.x_ddot) + max_abs(at.x_jerk),
            0.0
        );
        for side in [-eps, eps] {
            let p = traj.eval(w.t + side);
            // Left and right limits: the septic leaves a waypoint as τ⁴, τ³, τ², τ for x, ẋ,
            // ẍ and jerk; with τ ≤ 1e-9 and |Δx|/T ≤ 1 every bound below has margin ≥ 10.
            assert!(max_abs(p.x - w.x) < 1e-14, "x jumps at t = {}", w.t);
            assert!(max_abs(p.x_dot) < 1e-14, "velocity jumps at t = {}", w.t);
            assert!(
                max_abs(p.x_ddot) < 1e-12,
                "acceleration jumps at t = {}",
                w.t
            );
            assert!(max_abs(p.x_jerk) < 1e-5, "jerk jumps at t = {}", w.t);
        }
    }
}

#[test]
fn rests_before_and_after() {
    let traj = Trajectory::default();
    let first = traj.waypoints()[0];
    let last = *traj.waypoints().last().unwrap();
    for t in [traj.start_time() - 5.0, f64::NEG_INFINITY, f64::NAN] {
        let p = traj.eval(t);
        assert_eq!(p.x, first.x);
        assert_eq!(p.x_dot + p.x_ddot + p.x_jerk, Vector3::zeros());
    }
    for t in [traj.end_time(), traj.end_time() + 3.0, f64::INFINITY] {
        let p = traj.eval(t);
        assert_eq!(p.x, last.x);
        assert_eq!(p.x_dot + p.x_ddot + p.x_jerk, Vector3::zeros());
    }
}

#[test]
fn derivatives_match_central_differences() {
    // The central difference (f(t+h) − f(t−h))/2h differs from f' by at most
    // h²/6·max|f‴|. On a segment of length T and step Δx the septic's 3rd, 4th and 5th
    // derivatives are bounded by 52.5, 840 and 10080 times |Δx|/Tⁿ, which gives the
    // truncation bounds below; round-off adds a few ulp of |f| divided by h: ≤ 2e-15/h for
    // |x| ≤ 1.1 and |ẋ|, |ẍ| ≤ 10 (times 10).
    let traj = Trajectory::default();
    let w = traj.waypoints();
    let bound = |c: f64, n: i32| {
        w.windows(2)
            .map(|p| c * (p[1].x - p[0].x).amax() / (p[1].t - p[0].t).powi(n))
            .fold(0.0, f64::max)
    };
    let h = 1e-5;
    let tol = [
        h * h / 6.0 * bound(52.5, 3) + 2e-15 / h,
        h * h / 6.0 * bound(840.0, 4) + 2e-14 / h,
        h * h / 6.0 * bound(10080.0, 5) + 2e-14 / h,
    ];
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let mut worst = [0.0f64; 3];
    for _ in 0..2000 {
        let t = rng.random_range(traj.start_time()..traj.end_time());
        let (m, p, c) = (traj.eval(t - h), traj.eval(t + h), traj.eval(t));
        let fd_v = (p.x - m.x) / (2.0 * h);
        let fd_a = (p.x_dot - m.x_dot) / (2.0 * h);
        let fd_j = (p.x_ddot - m.x_ddot) / (2.0 * h);
        worst[0] = worst[0].max(max_abs(fd_v - c.x_dot));
        worst[1] = worst[1].max(max_abs(fd_a - c.x_ddot));
        worst[2] = worst[2].max(max_abs(fd_j - c.x_jerk));
    }
    assert!(tol[2] < 1e-7, "tolerances stay tight: {tol:?}");
    assert!(
        worst[0] < tol[0],
        "velocity vs FD of position: {} > {}",
        worst[0],
        tol[0]
    );
    assert!(
        worst[1] < tol[1],
        "acceleration vs FD of velocity: {} > {}",
        worst[1],
        tol[1]
    );
    assert!(
        worst[2] < tol[2],
        "jerk vs FD of acceleration: {} > {}",
        worst[2],
        tol[2]
    );
}

#[test]
fn path_is_the_straight_line_between_waypoints() {
    // s' ≥ 0: every coordinate moves monotonically, collinear with the waypoint step.
    let traj = Trajectory::default();
    let w = traj.waypoints();
    for k in 0..w.len() - 1 {
        let dx = w[k + 1].x - w[k].x;
        for i in 1..50 {
            let t = w[k].t + (w[k + 1].t - w[k].t) * i as f64 / 50.0;
            let p = traj.eval(t);
            let s = (p.x - w[k].x).dot(&dx) / dx.norm_squared();
            assert!((0.0..=1.0).contains(&s));
            assert!(max_abs(p.x - (w[k].x + dx * s)) < 1e-15);
            assert!(p.x_dot.dot(&dx) >= 0.0);
        }
    }
}

#[test]
fn default_trajectory_exercises_all_coordinates_and_is_reachable() {
    let model = Model::default();
    let traj = Trajectory::default();
    assert_eq!(traj.mode(), Some(WorkingMode::OOO));
    assert!((8.0..=10.0).contains(&traj.duration()));
    assert!((6..=8).contains(&traj.waypoints().len()));
    let (mut lo, mut hi) = (
        Vector3::repeat(f64::INFINITY),
        Vector3::repeat(f64::NEG_INFINITY),
    );
    for t in traj.sample_times(1e-2).unwrap() {
        let x = traj.eval(t).x;
        lo = lo.inf(&x);
        hi = hi.sup(&x);
        // Independent reachability check: every pose has its "ooo" IK solution, and the legs
        // keep a margin from their serial singularities.
        let pose = Pose::new(&model, x[0], x[1], x[2]).unwrap();
        let sol = inverse_kinematics_mode(&model, &pose, WorkingMode::OOO).unwrap();
        assert_eq!(
            WorkingMode::of(&sol.theta, &sol.phi),
            Some(WorkingMode::OOO)
        );
        assert!(!sol.leg_singular.iter().any(|&s| s));
    }
    assert!(lo[0] <= 0.85 && hi[0] >= 1.05, "heave range {lo} {hi}");
    for i in 1..3 {
        assert!(lo[i] <= (-10f64).to_radians() && hi[i] >= 15f64.to_radians());
        assert!(lo[i] >= (-20f64).to_radians() && hi[i] <= 20f64.to_radians());
    }
    let report = validate(&model, &traj, WorkingMode::OOO).unwrap();
    // The path is checked in steps of at most 0.5 mm and 0.05°: at least that many poses.
    let wps = traj.waypoints();
    let least: f64 = wps
        .windows(2)
        .map(|w| {
            let d = w[1].x - w[0].x;
            (d[0].abs() / 5e-4)
                .max(d[1].abs() / 8.7e-4)
                .max(d[2].abs() / 8.7e-4)
        })
        .sum();
    assert!(
        report.samples as f64 >= least && least > 1000.0,
        "{} {least}",
        report.samples
    );
    assert!(report.min_elbow_sine.0 >= MIN_ELBOW_SINE);
    assert!(report.min_parallel.0 >= MIN_PARALLEL_MEASURE);
}

#[test]
fn sample_times_cover_the_interval() {
    let traj = Trajectory::default();
    let ts: Vec<f64> = traj.sample_times(1e-3).unwrap().collect();
    assert_eq!(ts.len(), 9001);
    assert_eq!(ts[0], traj.start_time());
    assert_eq!(*ts.last().unwrap(), traj.end_time());
    assert!(ts
        .windows(2)
        .all(|w| w[1] > w[0] && w[1] - w[0] <= 1e-3 + 1e-14));
    assert_eq!(traj.sample_times(0.7).unwrap().len(), 14); // 9 s / 0.7 → 13 steps
    assert!(matches!(
        traj.sample_times(0.0),
        Err(TrajectoryError::BadStep { .. })
    ));
}

#[test]
fn file_round_trip() {
    let traj = Trajectory::default();
    let again = Trajectory::from_toml_str(&traj.to_toml(), "again").unwrap();
    assert_eq!(again, traj);
}

fn parse_err(text: &str) -> String {
    let e = Trajectory::from_toml_str(text, "traj.toml").unwrap_err();
    let msg = e.to_string();
    assert!(!msg.contains('\n'), "one line: {msg}");
    assert!(msg.starts_with("traj.toml"), "names the file: {msg}");
    msg
}

const TWO: &str = "[[waypoint]]\nt = 0.0\nz = 0.9\npsi_x = 0.0\npsi_y = 0.0\n\n";

#[test]
fn bad_files_give_one_line_errors() {
    // Times not increasing: names the line and the waypoint.
    let text = format!(
        "{TWO}[[waypoint]]\nt = 2.0\nz = 1.0\npsi_x = 0.1\npsi_y = 0.0\n\n\
         [[waypoint]]\nt = 1.0\nz = 0.9\npsi_x = 0.0\npsi_y = 0.0\n"
    );
    let msg = parse_err(&text);
    assert_eq!(
        msg,
        "traj.toml, line 13: waypoint 3: t = 1 s is not after waypoint 2 (t = 2 s); times must increase strictly"
    );
    // Equal times.
    let text = format!("{TWO}{TWO}");
    assert!(parse_err(&text).contains("waypoint 2: t = 0 s is not after waypoint 1"));
    // Too few.
    assert_eq!(
        parse_err(TWO),
        "traj.toml: a trajectory needs at least 2 waypoints, found 1"
    );
    assert_eq!(
        parse_err("mode = \"ooo\"\n"),
        "traj.toml: a trajectory needs at least 2 waypoints, found 0"
    );
    // Not finite.
    let text = format!("{TWO}[[waypoint]]\nt = 1.0\nz = nan\npsi_x = 0.0\npsi_y = 0.0\n");
    assert_eq!(
        parse_err(&text),
        "traj.toml, line 7: waypoint 2: z = NaN is not a finite number"
    );
    let text = format!("{TWO}[[waypoint]]\nt = 1.0\nz = 1.0\npsi_x = inf\npsi_y = 0.0\n");
    assert!(parse_err(&text).contains("waypoint 2: psi_x = inf is not a finite number"));
    // Unknown key inside a waypoint and at the top.
    let text =
        format!("{TWO}[[waypoint]]\nt = 1.0\nz = 1.0\npsi_x = 0.0\npsi_y = 0.0\npsi_z = 0.1\n");
    let msg = parse_err(&text);
    assert!(
        msg.contains("line 12") && msg.contains("unknown field `psi_z`"),
        "{msg}"
    );
    let msg = parse_err(&format!("speed = 2\n{TWO}{TWO}"));
    assert!(
        msg.contains("line 1") && msg.contains("unknown field `speed`"),
        "{msg}"
    );
    // Missing key, wrong type, bad TOML.
    let msg = parse_err("[[waypoint]]\nt = 0.0\nz = 0.9\npsi_x = 0.0\n");
    assert!(msg.contains("missing field `psi_y`"), "{msg}");
    let msg = parse_err("[[waypoint]]\nt = \"zero\"\nz = 0.9\npsi_x = 0.0\npsi_y = 0.0\n");
    assert!(msg.contains("line 2"), "{msg}");
    let msg = parse_err("[[waypoint]\n");
    assert!(msg.contains("line 1"), "{msg}");
    // Bad mode.
    let msg = parse_err(&format!("mode = \"oox\"\n{TWO}"));
    assert!(
        msg.starts_with("traj.toml: mode: working mode 'oox'"),
        "{msg}"
    );
    // Unreadable file.
    let e = Trajectory::from_file(std::path::Path::new("/nonexistent/traj.toml")).unwrap_err();
    assert!(e
        .to_string()
        .starts_with("/nonexistent/traj.toml: cannot read trajectory file"));
}

/// From 1.0 m to 1.5 m while tilting to ψx = 0.25 rad in 2 s: it leaves the workspace on the
/// way.
/// The arrays of a Fourier file hold exactly three numbers: a longer array, even one with
/// elements that are not numbers, is refused with the line and the key, not truncated.
#[test]
fn fourier_arrays_hold_exactly_three_numbers() {
    let file = "kind = \"fourier\"\nduration = 8.0\ncentre = [0.9, 0.0, 0.0]\n\n\
                [[harmonic]]\nsin = [0.02, 0.05, -0.04]\ncos = [0.01, 0.0, 0.03]\n";
    assert!(Trajectory::from_toml_str(file, "traj.toml").is_ok());
    for (from, to, expect) in [
        (
            "centre = [0.9, 0.0, 0.0]",
            "centre = [0.9,0,0,1]",
            "traj.toml, line 3: centre: expected an array of exactly 3 numbers, found 4 elements",
        ),
        (
            "centre = [0.9, 0.0, 0.0]",
            "centre = [0.9, 0.0]",
            "traj.toml, line 3: centre: expected an array of exactly 3 numbers, found 2 elements",
        ),
        (
            "sin = [0.02, 0.05, -0.04]",
            "sin = [0.02,0.05,-0.04,\"garbage\",[1,2]]",
            "traj.toml, line 6: harmonic.sin[3] = \"garbage\" is not a number",
        ),
        (
            "cos = [0.01, 0.0, 0.03]",
            "cos = [0.01, 0.0, 0.03, 0.0]",
            "traj.toml, line 7: harmonic.cos: expected an array of exactly 3 numbers, found 4",
        ),
        (
            "cos = [0.01, 0.0, 0.03]",
            "cos = [0.01, \"x\", 0.03]",
            "traj.toml, line 7: harmonic.cos[1] = \"x\" is not a number",
        ),
    ] {
        assert!(file.contains(from), "{from}");
        let msg = parse_err(&file.replace(from, to));
        assert!(msg.starts_with(expect), "{to}: {msg}");
    }
}

fn rising_tilted() -> Trajectory {
    Trajectory::new(
        vec![
            Waypoint::new(0.0, 1.0, 0.0, 0.0),
            Waypoint::new(2.0, 1.5, 0.25, 0.0),
        ],
        None,
    )
    .unwrap()
}

#[test]
fn trajectory_out_of_the_workspace_is_rejected_with_time_and_leg() {
    let model = Model::default();
    // A tilt about x raises the spheres of legs 2 and 3 unequally; going high, one leg
    // runs out of reach first. Find it independently by a fine scan of IK.
    let traj = rising_tilted();
    let limits = WorkspaceLimits {
        min_elbow_sine: 0.0,
        min_parallel: 0.0,
    };
    let dt = 1e-3;
    let err = validate_with(&model, &traj, WorkingMode::OOO, &limits).unwrap_err();
    let msg = err.to_string();
    assert!(!msg.contains('\n'));
    let TrajectoryError::OutOfWorkspace {
        t, leg: Some(leg), ..
    } = err
    else {
        panic!("{msg}");
    };
    assert!(
        msg.contains(&format!("t = {t:.4} s")) && msg.contains(&format!("leg {leg}")),
        "{msg}"
    );
    // Independent check: at t the named leg cannot reach, one step earlier all legs can.
    let reach = |t: f64| -> [bool; 3] {
        let x = traj.eval(t).x;
        let pose = Pose::new(&model, x[0], x[1], x[2]).unwrap();
        let s = pose.sphere_centres();
        std::array::from_fn(|i| solve_leg(&model, i, &s[i]).is_ok())
    };
    assert!(!reach(t)[leg - 1]);
    assert!(
        reach(t - dt).iter().all(|&r| r),
        "t = {t}: not the first failure"
    );
    assert!(t > 0.5 && t < 2.0);

    // With the default limits the same motion is stopped earlier, at a leg nearly stretched.
    let err = validate(&model, &traj, WorkingMode::OOO).unwrap_err();
    let msg = err.to_string();
    let TrajectoryError::LegSingular {
        t: ts,
        leg,
        elbow_sine,
        stretched,
        ..
    } = err
    else {
        panic!("{msg}");
    };
    assert!(stretched && ts < t && elbow_sine < MIN_ELBOW_SINE, "{msg}");
    assert!(
        msg.contains(&format!("leg {leg} nearly stretched")),
        "{msg}"
    );
    let x = traj.eval(ts).x;
    let pose = Pose::new(&model, x[0], x[1], x[2]).unwrap();
    let l = solve_leg(&model, leg - 1, &pose.sphere_centres()[leg - 1]).unwrap();
    assert!(l.elbow_sine < MIN_ELBOW_SINE);
    let x = traj.eval(ts - dt).x;
    let pose = Pose::new(&model, x[0], x[1], x[2]).unwrap();
    for (i, s) in pose.sphere_centres().iter().enumerate() {
        assert!(solve_leg(&model, i, s).unwrap().elbow_sine >= MIN_ELBOW_SINE);
    }
}

#[test]
fn folded_leg_and_tilt_limit_are_rejected() {
    let model = Model::default();
    // Very low: the spheres come close to the active axes and the legs fold.
    let low = Trajectory::new(
        vec![
            Waypoint::new(0.0, 0.9, 0.0, 0.0),
            Waypoint::new(1.0, 0.05, 0.0, 0.0),
        ],
        None,
    )
    .unwrap();
    let msg = validate(&model, &low, WorkingMode::OOO)
        .unwrap_err()
        .to_string();
    assert!(msg.contains("nearly folded"), "{msg}");
    // Tilt beyond cos ψx + cos ψy > 0: no pose at all.
    let tilt = Trajectory::new(
        vec![
            Waypoint::new(0.0, 0.9, 0.0, 0.0),
            Waypoint::new(1.0, 0.9, 3.0, 3.0),
        ],
        None,
    )
    .unwrap();
    // (Its parallel measure drops below the default limit first, at ~24°: switch that off.)
    let limits = WorkspaceLimits {
        min_elbow_sine: 0.0,
        min_parallel: 0.0,
    };
    let err = validate_with(&model, &tilt, WorkingMode::OOO, &limits).unwrap_err();
    assert!(
        matches!(err, TrajectoryError::OutOfWorkspace { .. }),
        "{err}"
    );
}

#[test]
fn evaluation_is_exact_on_a_single_segment() {
    // One segment from 0 to 1 over T = 2 s: x(T/2) = ½, ẋ(T/2) = 140/64/T, ẍ(T/2) = 0.
    let traj = Trajectory::new(
        vec![
            Waypoint::new(1.0, 0.0, 0.0, 0.0),
            Waypoint::new(3.0, 1.0, 2.0, -1.0),
        ],
        Some(WorkingMode::OOO),
    )
    .unwrap();
    let p = traj.eval(2.0);
    assert!(max_abs(p.x - Vector3::new(0.5, 1.0, -0.5)) < 1e-15);
    assert!(max_abs(p.x_dot - Vector3::new(1.0, 2.0, -1.0) * (2.1875 / 2.0)) < 1e-15);
    assert!(max_abs(p.x_ddot) < 1e-15);
    let state = traj.state(2.0, WorkingMode::OOO);
    assert_eq!(state.x, p.x);
    assert_eq!(state.x_dot, p.x_dot);
    let s = traj.to_string();
    assert!(s.contains("2 waypoints over 2.000 s, mode ooo"), "{s}");
}

#[test]
fn trajectory_through_a_parallel_singularity_is_rejected() {
    // On the default model, mode "ooo", the parallel measure falls to ~0.01 near 30° of
    // combined tilt at z = 0.7 m. Tilt towards the worst of 16 directions.
    let model = Model::default();
    let parallel = |x: Vector3<f64>| {
        let pose = Pose::new(&model, x[0], x[1], x[2]).unwrap();
        let sol = inverse_kinematics_mode(&model, &pose, WorkingMode::OOO).unwrap();
        singularity_measures(&model, &pose, &sol).parallel
    };
    let tilt = 30f64.to_radians();
    let end = (0..16)
        .map(|k| {
            let a = k as f64 * std::f64::consts::PI / 8.0;
            Vector3::new(0.7, tilt * a.cos(), tilt * a.sin())
        })
        .min_by(|a, b| parallel(*a).total_cmp(&parallel(*b)))
        .unwrap();
    assert!(parallel(end) < 0.03, "{}", parallel(end));
    let traj = Trajectory::new(
        vec![
            Waypoint::new(0.0, 0.7, 0.0, 0.0),
            Waypoint::new(2.0, end[0], end[1], end[2]),
        ],
        None,
    )
    .unwrap();
    let err = validate(&model, &traj, WorkingMode::OOO).unwrap_err();
    let msg = err.to_string();
    assert!(!msg.contains('\n'));
    let TrajectoryError::ParallelSingular { t, measure, .. } = err else {
        panic!("{msg}");
    };
    assert!(
        msg.contains("parallel (platform) singularity") && msg.contains(&format!("t = {t:.4} s")),
        "{msg}"
    );
    assert!(measure < MIN_PARALLEL_MEASURE);
    assert!(parallel(traj.eval(t).x) < MIN_PARALLEL_MEASURE);
    // The check follows the path in steps of at most 0.05° of tilt: one step back along the
    // path the measure is still above the threshold.
    let start = traj.waypoints()[0].x;
    let d = end - start;
    let s_t = rrs3::trajectory::septic(t / 2.0)[0];
    let step = 8.7e-4 / d[1].abs().max(d[2].abs()).max(1e-300);
    assert!(
        parallel(start + d * (s_t - step)) >= MIN_PARALLEL_MEASURE,
        "not the first failure"
    );
    // With the check switched off the legs themselves are fine all the way.
    let limits = WorkspaceLimits {
        min_parallel: 0.0,
        ..WorkspaceLimits::default()
    };
    let report = validate_with(&model, &traj, WorkingMode::OOO, &limits).unwrap();
    assert!(report.min_parallel.0 < 0.03 && report.min_parallel.1 > 1.9);
}

#[test]
fn the_path_check_does_not_depend_on_the_duration() {
    // ψy from 0 to 50° in 3 ms, in 1 s and in 10⁴ s: the same path, refused at the same pose.
    let model = Model::default();
    let mut poses = Vec::new();
    for end in [0.003, 1.0, 1e4] {
        let traj = Trajectory::new(
            vec![
                Waypoint::new(0.0, 0.9, 0.0, 0.0),
                Waypoint::new(end, 0.9, 0.0, 0.8727),
            ],
            None,
        )
        .unwrap();
        let started = std::time::Instant::now();
        let err = validate(&model, &traj, WorkingMode::OOO).unwrap_err();
        assert!(started.elapsed().as_secs_f64() < 5.0);
        let TrajectoryError::ParallelSingular { x, t, .. } = err else {
            panic!("{err}");
        };
        assert!(t > 0.0 && t < end, "{t} {end}");
        poses.push(x);
    }
    assert_eq!(poses[0], poses[1]);
    assert_eq!(poses[1], poses[2]);
}

#[test]
fn sample_counts_are_checked_before_allocating() {
    let traj = Trajectory::new(
        vec![
            Waypoint::new(0.0, 0.9, 0.0, 0.0),
            Waypoint::new(1e6, 1.0, 0.0, 0.0),
        ],
        None,
    )
    .unwrap();
    let Err(TrajectoryError::TooManySamples { samples, limit, .. }) = traj.sample_times(1e-3)
    else {
        panic!("accepted");
    };
    assert!((samples - 1e9).abs() < 2.0 && limit == rrs3::trajectory::MAX_SAMPLES);
    let huge = Trajectory::new(
        vec![
            Waypoint::new(0.0, 0.9, 0.0, 0.0),
            Waypoint::new(1e308, 1.0, 0.0, 0.0),
        ],
        None,
    )
    .unwrap();
    assert!(huge.sample_times(1e-3).is_err());
    // Segments of 1 µs are allowed, of 1 ps not, with the rule in the message.
    assert!(Trajectory::new(
        vec![
            Waypoint::new(0.0, 0.9, 0.0, 0.0),
            Waypoint::new(1e-6, 0.9, 0.0, 0.0)
        ],
        None
    )
    .is_ok());
    let e = Trajectory::new(
        vec![
            Waypoint::new(0.0, 0.9, 0.0, 0.0),
            Waypoint::new(1e-12, 1.0, 0.0, 0.0),
        ],
        None,
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("at least 1e-9 s"), "{e}");
}

#[test]
fn sampling_reports_the_earliest_failing_instant() {
    use rrs3::trajectory::samples::{analyse, sample_trajectory};
    // The motion of the workspace test above, unvalidated: it leaves the workspace part way,
    // after thousands of samples spread over the worker threads.
    let model = Model::default();
    let traj = rising_tilted();
    let rate = 5_000.0;
    let err = sample_trajectory(&model, &traj, WorkingMode::OOO, rate).unwrap_err();
    // Independently: the first instant, in time order, that one sample alone cannot analyse.
    let first = traj
        .sample_times(1.0 / rate)
        .unwrap()
        .find(|&t| analyse(&model, t, &traj.state(t, WorkingMode::OOO)).is_err())
        .expect("the motion leaves the workspace");
    assert_eq!(err.t, first);
    assert!(first > 0.5 && first < 2.0, "{first}");
    // Every instant before it is analysed, and the successful sampling of the part before
    // it gives the same samples as one-by-one analysis.
    let ok = Trajectory::new(
        vec![
            Waypoint::new(0.0, 1.0, 0.0, 0.0),
            Waypoint::new(0.5, 1.1, 0.05, 0.0),
        ],
        None,
    )
    .unwrap();
    let samples = sample_trajectory(&model, &ok, WorkingMode::OOO, rate).unwrap();
    let times = ok.sample_times(1.0 / rate).unwrap();
    assert_eq!(samples.len(), times.len());
    for (s, t) in samples.iter().zip(times) {
        assert_eq!(
            *s,
            analyse(&model, t, &ok.state(t, WorkingMode::OOO)).unwrap()
        );
    }
}
