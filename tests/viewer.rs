//! `rrs3 view`: one offline HTML page with the data and the renderer inline, and the same
//! viewer in the report. (What the page draws and does in a browser is checked by
//! tests/browser_check.py, run from scripts/test.sh.)

mod common;
use common::cli::{fails, rrs3};

/// The JSON the viewer carries.
fn viewer_data(html: &str) -> serde_json::Value {
    let start = html
        .find("<script type=\"application/json\" class=\"rrs3-data\">")
        .expect("data block");
    let rest = &html[start..];
    let body = &rest[rest.find('>').unwrap() + 1..rest.find("</script>").unwrap()];
    serde_json::from_str(body).unwrap()
}

#[test]
fn view_writes_one_self_contained_page() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("sub/view.html");
    let out = rrs3()
        .args(["view", "--out", path.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let stdout = String::from_utf8(out.stdout).unwrap();
    assert!(stdout.contains("451 frames at 50 Hz"), "{stdout}");
    let html = std::fs::read_to_string(&path).unwrap();
    for bad in [
        "src=",
        "href=\"http",
        "url(",
        "<link",
        "@import",
        "fetch(",
        "XMLHttpRequest",
    ] {
        assert!(!html.contains(bad), "the page may fetch something: {bad}");
    }
    assert!(html.contains("<canvas") && html.contains("input type=\"range\""));
    let v = viewer_data(&html);
    let m = rrs3::Model::default();
    assert_eq!(v["model"]["b"].as_f64().unwrap(), m.b());
    assert_eq!(v["model"]["l2"].as_f64().unwrap(), m.l2());
    let frames = v["motion"]["frames"].as_array().unwrap();
    assert_eq!(frames.len(), 451);
    // The first frame is the trajectory's first sample: the analysis agrees to the digits kept.
    let traj = rrs3::trajectory::Trajectory::default();
    let s = rrs3::trajectory::samples::analyse(
        &m,
        0.0,
        &traj.state(0.0, rrs3::kinematics::inverse::WorkingMode::OOO),
    )
    .unwrap();
    let f: Vec<f64> = frames[0]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect();
    assert!((f[3] - s.x[0].x).abs() < 1e-5);
    for i in 0..3 {
        assert!((f[7 + i] - s.theta[0][i].to_degrees()).abs() < 1e-3);
        assert!((f[13 + i] - s.tau_virtual_work[i]).abs() < 0.051);
    }
    // A compact page: about 70 kB for 9 s of motion.
    assert!(html.len() < 100_000, "{} bytes", html.len());
    assert_eq!(v["working"]["labels"].as_array().unwrap().len(), 8);
}

#[test]
fn view_takes_file_as_an_alias_and_refuses_bad_input() {
    let dir = tempfile::tempdir().unwrap();
    let traj = dir.path().join("t.toml");
    std::fs::write(&traj, rrs3::trajectory::Trajectory::default().to_toml()).unwrap();
    let out_path = dir.path().join("v.html");
    let out = rrs3()
        .args(["view", "--file", traj.to_str().unwrap(), "--rate", "10"])
        .args(["--out", out_path.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(String::from_utf8(out.stdout)
        .unwrap()
        .contains("91 frames at 10 Hz"));

    let pdf = dir.path().join("v.pdf");
    let err = fails(&["view", "--out", pdf.to_str().unwrap()]);
    assert!(err.contains("ending in .html"), "{err}");
    assert!(!pdf.exists());
    let err = fails(&["view", "--rate", "0", "--out", out_path.to_str().unwrap()]);
    assert!(err.contains("--rate"), "{err}");
    let err = fails(&[
        "view",
        "--trajectory",
        "/nonexistent.toml",
        "--out",
        "x.html",
    ]);
    assert!(err.contains("nonexistent"), "{err}");
}
