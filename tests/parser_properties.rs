//! Property tests of the input parsers (proptest, fixed seed). Each parser, fed arbitrary
//! text or mutated valid text, returns a value or a one-line error naming the source, never
//! panics; a value it accepts is finite where used and round-trips through its writer.

use proptest::prelude::*;
use rrs3::simulate::torque_table::TorqueTable;
use rrs3::trajectory::Trajectory;
use rrs3::Model;

/// A valid model file with one numeric value replaced by `value`.
fn model_with(key_index: usize, value: &str) -> String {
    let text = Model::default().to_toml();
    let mut lines: Vec<String> = text.lines().map(str::to_string).collect();
    let numeric: Vec<usize> = lines
        .iter()
        .enumerate()
        .filter(|(_, l)| l.contains(" = "))
        .map(|(k, _)| k)
        .collect();
    let k = numeric[key_index % numeric.len()];
    let key = lines[k].split(" = ").next().unwrap().to_string();
    lines[k] = format!("{key} = {value}");
    lines.join("\n")
}

fn hostile_number() -> impl Strategy<Value = String> {
    prop_oneof![
        any::<f64>().prop_map(|v| format!("{v:e}")),
        (-1e3f64..1e3).prop_map(|v| v.to_string()),
        Just("nan".to_string()),
        Just("inf".to_string()),
        Just("-inf".to_string()),
        Just("1e308".to_string()),
        Just("-0.0".to_string()),
        Just("[]".to_string()),
        Just("[1.0, 2.0, 3.0, 4.0]".to_string()),
        Just("[1.0, 2.0]".to_string()),
        Just("\"text\"".to_string()),
        "[a-z\\x00-\\x1f]{0,20}",
    ]
}

fn one_line(msg: &str) -> bool {
    !msg.contains('\n') && !msg.is_empty()
}

proptest! {
    #![proptest_config(ProptestConfig {
        cases: 300,
        rng_seed: proptest::test_runner::RngSeed::Fixed(0x7262_7333),
        failure_persistence: None,
        ..ProptestConfig::default()
    })]

    #[test]
    fn model_parser_accepts_or_names_the_problem(k in 0usize..40, v in hostile_number()) {
        let text = model_with(k, &v);
        match Model::from_toml_str(&text, "m.toml") {
            Ok(m) => {
                let again = Model::from_toml_str(&m.to_toml(), "again").unwrap();
                prop_assert_eq!(again, m);
            }
            Err(e) => {
                let msg = e.to_string();
                prop_assert!(one_line(&msg), "{}", msg);
                prop_assert!(msg.starts_with("m.toml"), "{}", msg);
            }
        }
    }

    #[test]
    fn model_parser_survives_arbitrary_text(text in "\\PC{0,200}") {
        if let Err(e) = Model::from_toml_str(&text, "m.toml") {
            prop_assert!(one_line(&e.to_string()));
        }
    }

    #[test]
    fn trajectory_parser_accepts_or_names_the_problem(
        points in prop::collection::vec((hostile_number(), -2.0f64..2.0, -1.0f64..1.0), 0..12),
    ) {
        let mut text = String::from("mode = \"ooo\"\n");
        for (k, (t, z, a)) in points.iter().enumerate() {
            let t = if k % 3 == 0 { t.clone() } else { format!("{}", k as f64 * 0.5) };
            text.push_str(&format!("[[waypoint]]\nt = {t}\nz = {z}\npsi_x = {a}\npsi_y = 0.0\n"));
        }
        match Trajectory::from_toml_str(&text, "t.toml") {
            Ok(traj) => {
                prop_assert!(traj.waypoints().len() >= 2);
                prop_assert!(traj.duration().is_finite() && traj.duration() > 0.0);
                let again = Trajectory::from_toml_str(&traj.to_toml(), "again").unwrap();
                prop_assert_eq!(again.waypoints(), traj.waypoints());
                let p = traj.eval(traj.start_time() + 0.37 * traj.duration());
                prop_assert!(p.x.iter().chain(p.x_dot.iter()).all(|v| v.is_finite()));
            }
            Err(e) => {
                let msg = e.to_string();
                prop_assert!(one_line(&msg), "{}", msg);
                prop_assert!(msg.starts_with("t.toml"), "{}", msg);
            }
        }
    }

    #[test]
    fn torque_table_parser_accepts_or_names_the_problem(
        rows in prop::collection::vec((hostile_number(), hostile_number()), 0..10),
        header in prop_oneof![Just("t,tau1,tau2,tau3"), Just("t,tau1"), Just(""), Just("t,tau1,tau2,tau3,x")],
    ) {
        let mut text = format!("{header}\n");
        for (k, (a, b)) in rows.iter().enumerate() {
            text.push_str(&format!("{},{a},{b},0\n", k as f64 * 0.1));
        }
        match TorqueTable::from_csv_str(&text, "tau.csv") {
            Ok(table) => {
                let (t0, t1) = table.span();
                prop_assert!(t0.is_finite() && t1.is_finite() && t1 >= t0);
                let tau = table.at(0.5 * (t0 + t1));
                prop_assert!(tau.iter().all(|v| v.is_finite()));
            }
            Err(e) => {
                let msg = e.to_string();
                prop_assert!(one_line(&msg), "{}", msg);
            }
        }
    }
}
