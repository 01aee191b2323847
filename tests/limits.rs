//! The `[limits]` section and the `home` key of the model file: parsed, validated with one-line
//! errors naming file, line and key, and printed back by `rrs3 model`.

use rrs3::limits::{Limits, SphereAxis};
use rrs3::model::DEFAULT_MODEL_TOML;
use rrs3::Model;

const LIMITS: &str = "\n[limits]\ntheta = [-1.4, 0.6]\nelbow = [-2.9, -0.3]\nsphere_cone = 0.6\nsphere_axis = [0.0, 0.0, 2.0]\n";

fn with_limits(section: &str) -> String {
    format!("{DEFAULT_MODEL_TOML}\n{section}")
}

#[test]
fn limits_parse_and_round_trip() {
    let m = Model::from_toml_str(&with_limits(LIMITS), "m.toml").unwrap();
    let l = m.limits();
    assert_eq!(l.theta, Some([-1.4, 0.6]));
    assert_eq!(l.elbow, Some([-2.9, -0.3]));
    assert_eq!(l.sphere_cone, Some(0.6));
    assert_eq!(l.sphere_axis, Some(SphereAxis::Corner([0.0, 0.0, 1.0])));
    assert_eq!(m.home(), Some([0.9, 0.0, 0.0]));
    let again = Model::from_toml_str(&m.to_toml(), "again").unwrap();
    assert_eq!(m, again);
    // The default model has no limits; its printed form has the keys as comments.
    let d = Model::default();
    assert!(d.limits().is_empty());
    let text = d.to_toml();
    assert!(text.contains("home = [0.9, 0.0, 0.0]"), "{text}");
    for key in ["# theta", "# elbow", "# sphere_cone", "# sphere_axis"] {
        assert!(text.contains(key), "{text}");
    }
    assert_eq!(Model::from_toml_str(&text, "d").unwrap(), d);
    // Without a home key, the printed form says so in a comment and parses back.
    let no_home = d.with_home(None).unwrap();
    let text = no_home.to_toml();
    assert!(text.contains("# home = "), "{text}");
    assert_eq!(Model::from_toml_str(&text, "n").unwrap().home(), None);
}

#[test]
fn bad_limits_name_file_line_and_key() {
    let base_lines = DEFAULT_MODEL_TOML.lines().count() + 2;
    for (section, key, line_offset) in [
        ("[limits]\ntheta = [0.6, -1.4]\n", "limits.theta", 1),
        ("[limits]\nelbow = [0.0, -0.3]\n", "limits.elbow", 1),
        (
            "[limits]\nsphere_cone = 0.6\nsphere_axis = [0.0, 0.0, 0.0]\n",
            "sphere_axis",
            2,
        ),
        ("[limits]\nsphere_axis = \"up\"\n", "sphere_axis", 1),
        ("[limits]\nsphere_cone = -0.1\n", "sphere_cone", 1),
        ("[limits]\nsphere_cone = nan\n", "sphere_cone", 1),
        ("[limits]\ntheta = [-inf, 0.6]\n", "limits.theta", 1),
        ("[limits]\ncolour = 1\n", "colour", 1),
    ] {
        let e = Model::from_toml_str(&with_limits(section), "m.toml")
            .unwrap_err()
            .to_string();
        assert!(e.contains("m.toml") && e.contains(key), "{e}");
        let want = format!("line {}", base_lines + line_offset);
        assert!(e.contains(&want), "{e} (want {want})");
        assert!(!e.contains('\n'), "{e}");
    }
    let e = Model::from_toml_str(
        &DEFAULT_MODEL_TOML.replace("home = [0.9, 0.0, 0.0]", "home = [0.9, 2.0, 0.0]"),
        "m.toml",
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("home") && e.contains("line 4"), "{e}");
}

#[test]
fn limits_built_in_code_are_validated() {
    let d = Model::default();
    let bad = Limits {
        theta: Some([1.0, -1.0]),
        ..Limits::default()
    };
    let e = d.with_limits(bad).unwrap_err().to_string();
    assert!(e.contains("limits.theta"), "{e}");
    let bad = Limits {
        sphere_axis: Some(SphereAxis::Corner([0.0, f64::NAN, 0.0])),
        ..Limits::default()
    };
    assert!(d.with_limits(bad).is_err());
    assert!(d.with_home(Some([f64::NAN, 0.0, 0.0])).is_err());
}

/// The trajectory check names the first time, leg and limit broken, with the angle; just
/// before that time every limit holds.
#[test]
fn trajectory_check_names_the_broken_limit() {
    use rrs3::kinematics::inverse::{inverse_kinematics_mode, WorkingMode};
    use rrs3::trajectory::{validate, Trajectory, TrajectoryError};
    let traj = Trajectory::default();
    let mode = WorkingMode::OOO;
    let free = validate(&Model::default(), &traj, mode, 1e-3).unwrap();
    // A theta range that cuts off the top 20 % of leg 2's travel.
    let [lo, hi] = free.theta_range[1];
    let cut = hi - 0.2 * (hi - lo);
    let limits = Limits {
        theta: Some([-3.0, cut]),
        ..Limits::default()
    };
    let m = Model::default().with_limits(limits).unwrap();
    let e = validate(&m, &traj, mode, 1e-3).unwrap_err();
    let TrajectoryError::LimitBroken {
        t,
        leg,
        limit,
        value,
        range,
        ..
    } = e.clone()
    else {
        panic!("{e}");
    };
    assert_eq!(limit, "theta");
    assert!(value > cut && range == [-3.0, cut], "{e}");
    let text = e.to_string();
    assert!(
        text.contains("theta") && text.contains(&format!("leg {leg}")) && text.contains("t = "),
        "{text}"
    );
    let theta_at = |t: f64| {
        let x = traj.eval(t).x;
        let pose = rrs3::Pose::new(&m, x[0], x[1], x[2]).unwrap();
        inverse_kinematics_mode(&m, &pose, mode).unwrap().theta
    };
    assert!(theta_at(t)[leg - 1] > cut);
    let before = theta_at(t - 1e-3);
    assert!(before.iter().all(|&th| th <= cut), "{before:?}");
    // A cone limit with an explicit axis is checked too.
    let m = Model::default()
        .with_limits(Limits {
            sphere_cone: Some(0.05),
            sphere_axis: Some(SphereAxis::Corner([0.0, 0.0, -1.0])),
            ..Limits::default()
        })
        .unwrap();
    let e = validate(&m, &traj, mode, 1e-3).unwrap_err().to_string();
    assert!(e.contains("sphere_cone"), "{e}");
}
