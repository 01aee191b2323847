//! Plots, mechanism drawings and HTML reports: every kind renders to valid, non-trivial SVG
//! and PNG files, errors leave no files behind, and reports fetch nothing.

use std::collections::HashSet;
use std::path::Path;

use rrs3::kinematics::inverse::inverse_kinematics;
use rrs3::report::drawing::{pose_label, Sheet, View};
use rrs3::report::html::{HtmlDocument, Table};
use rrs3::report::plot::{Figure, Panel, Series, PALETTE};
use rrs3::report::ReportError;
use rrs3::state::{Configuration, JointConfiguration};
use rrs3::trajectory::Trajectory;
use rrs3::{Model, Pose};

/// Checks an SVG file: root element, closing tag, text elements with the given strings.
fn check_svg(path: &Path, texts: &[&str], min_bytes: usize) -> String {
    let svg = std::fs::read_to_string(path).unwrap();
    assert!(svg.starts_with("<svg "), "{}", &svg[..80.min(svg.len())]);
    assert!(svg.trim_end().ends_with("</svg>"));
    assert!(svg.len() >= min_bytes, "{} bytes only", svg.len());
    assert!(svg.matches("<text").count() >= texts.len());
    for t in texts {
        assert!(svg.contains(t), "SVG lacks text '{t}'");
    }
    // Balanced text elements: a cheap well-formedness check.
    assert_eq!(svg.matches("<text").count(), svg.matches("</text>").count());
    svg
}

/// Checks a PNG file: signature, size, and a picture that is neither blank nor noise:
/// some but not most pixels differ from the white background, in many distinct colours.
/// Returns the decoded image.
fn check_png(path: &Path, dims: (u32, u32)) -> image::RgbImage {
    let bytes = std::fs::read(path).unwrap();
    assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n", "PNG signature");
    assert!(bytes.len() > 20_000, "{} bytes only", bytes.len());
    let img = image::load_from_memory(&bytes).unwrap().to_rgb8();
    assert_eq!(img.dimensions(), dims);
    let total = (dims.0 * dims.1) as f64;
    let inked = img.pixels().filter(|p| p.0 != [255, 255, 255]).count() as f64;
    let colours: HashSet<[u8; 3]> = img.pixels().map(|p| p.0).collect();
    assert!(inked / total > 0.02, "almost blank: {:.4}", inked / total);
    assert!(inked / total < 0.6, "mostly ink: {:.4}", inked / total);
    assert!(colours.len() > 100, "{} colours", colours.len());
    img
}

/// Whether some pixel is within `tol` of `colour` in every channel.
fn has_colour(img: &image::RgbImage, colour: [u8; 3], tol: u8) -> bool {
    img.pixels()
        .any(|p| (0..3).all(|c| p.0[c].abs_diff(colour[c]) <= tol))
}

fn trajectory_figure() -> Figure {
    let traj = Trajectory::default();
    let ts: Vec<f64> = traj.sample_times(1e-3).unwrap().collect();
    let pts: Vec<_> = ts.iter().map(|&t| traj.eval(t)).collect();
    let z: Vec<f64> = pts.iter().map(|p| p.x[0]).collect();
    let px: Vec<f64> = pts.iter().map(|p| p.x[1].to_degrees()).collect();
    let py: Vec<f64> = pts.iter().map(|p| p.x[2].to_degrees()).collect();
    let jerk: Vec<(f64, f64)> = pts.iter().map(|p| (p.t, p.x_jerk.norm())).collect();
    let waypoints: Vec<(f64, f64)> = traj.waypoints().iter().map(|w| (w.t, w.x[0])).collect();
    Figure::new("Default trajectory")
        .panel(
            Panel::new("Platform height", "t (s)", "O7z (m)")
                .series("O7z", &ts, &z)
                .with(Series::new("waypoints", waypoints).markers()),
        )
        .panel(
            Panel::new("Tilt", "t (s)", "angle (°)")
                .series("ψx", &ts, &px)
                .dashed("ψy", &ts, &py),
        )
        .panel(
            Panel::new("Jerk", "t (s)", "|jerk| (SI)")
                .log_y()
                .series_points("|d³x/dt³|", jerk),
        )
}

#[test]
fn time_series_figure_renders_to_svg_and_png() {
    let dir = tempfile::tempdir().unwrap();
    let fig = trajectory_figure();
    let (w, h) = fig.dimensions();
    assert_eq!((w, h), (1200, 46 + 3 * 330));
    let svg_path = dir.path().join("traj.svg");
    let png_path = dir.path().join("traj.png");
    fig.save_svg(&svg_path).unwrap();
    fig.save_png(&png_path).unwrap();
    let svg = check_svg(
        &svg_path,
        &[
            "Default trajectory",
            "Platform height",
            "O7z (m)",
            "t (s)",
            "waypoints",
            "ψx",
            "|d³x/dt³|",
        ],
        20_000,
    );
    assert!(svg.contains(&format!("width=\"{w}\" height=\"{h}\"")));
    // The figure string for HTML is the file's content.
    assert_eq!(fig.to_svg_string().unwrap(), svg);
    let img = check_png(&png_path, (w, h));
    // The first two palette colours are drawn (solid and dashed series).
    for c in &PALETTE[..2] {
        assert!(has_colour(&img, [c.0, c.1, c.2], 8), "colour {c:?} missing");
    }
    // Only the two files: temporary files were renamed away.
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 2);
}

#[test]
fn grid_layout_and_raw_buffer() {
    let xs: Vec<f64> = (0..200).map(|k| k as f64 * 0.05).collect();
    let mut fig = Figure::new("Grid").columns(2).size(900, 260);
    for k in 0..3 {
        let ys: Vec<f64> = xs
            .iter()
            .map(|x| (x * (k + 1) as f64).sin() * 1e6)
            .collect();
        fig =
            fig.panel(Panel::new(&format!("panel {k}"), "x (m)", "y (N)").series("sin", &xs, &ys));
    }
    assert_eq!(fig.dimensions(), (900, 46 + 2 * 260));
    let rgb = fig.render_rgb().unwrap();
    assert_eq!(rgb.len(), 3 * 900 * (46 + 2 * 260));
    let inked = rgb.chunks(3).filter(|p| p != &[255, 255, 255]).count();
    assert!(inked > 10_000, "{inked}");
    // Large values get scientific tick labels.
    let svg = fig.to_svg_string().unwrap();
    assert!(svg.contains("e5") || svg.contains("e6"), "scientific ticks");
}

#[test]
fn bad_figures_are_errors_and_leave_no_files() {
    let dir = tempfile::tempdir().unwrap();
    let empty = Figure::new("empty");
    let e = empty.save_png(&dir.path().join("e.png")).unwrap_err();
    assert!(matches!(e, ReportError::BadInput { .. }), "{e}");
    assert_eq!(
        e.to_string(),
        "cannot render figure 'empty': it has no panels"
    );
    let fig = trajectory_figure();
    let missing = dir.path().join("no/such/dir/f.svg");
    let e = fig.save_svg(&missing).unwrap_err();
    assert!(
        e.to_string().starts_with(&missing.display().to_string()),
        "{e}"
    );
    let e = Figure::new("huge")
        .size(50_000, 300)
        .panel(Panel::new("p", "x", "y"));
    assert!(e.to_svg_string().is_err());
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0);
    // A panel with no finite data still renders (empty axes).
    let nan = Figure::new("nan").panel(Panel::new("p", "x", "y").series(
        "s",
        &[0.0, 1.0],
        &[f64::NAN, f64::INFINITY],
    ));
    assert!(nan.to_svg_string().is_ok());
}

fn ik_sheet(model: &Model) -> Sheet<'_> {
    let pose = Pose::new(model, 0.9, (-10f64).to_radians(), 15f64.to_radians()).unwrap();
    let mut sheet = Sheet::new(model, "All 8 working modes of x = (0.900 m, −10°, 15°)");
    for s in inverse_kinematics(model, &pose).unwrap() {
        let c = Configuration::new(s, pose);
        assert!(c.closure_error(model) < 1e-12);
        sheet = sheet.cell(&pose_label(&c), c);
    }
    sheet
}

#[test]
fn the_eight_ik_solutions_on_one_sheet() {
    let model = Model::default();
    let dir = tempfile::tempdir().unwrap();
    let sheet = ik_sheet(&model);
    let (w, h) = sheet.dimensions();
    assert_eq!((w, h), (4 * 420, 46 + 34 + 2 * 400));
    sheet.save_svg(&dir.path().join("ik.svg")).unwrap();
    sheet.save_png(&dir.path().join("ik.png")).unwrap();
    let mut texts = vec!["lower link", "upper link", "normal w"];
    // Each label, wrapped to the cell width at the sheet's text size: mode and height, then ψ.
    let labels: Vec<String> = ["ooo", "ooi", "oio", "oii", "ioo", "ioi", "iio", "iii"]
        .iter()
        .map(|m| format!("mode {m}, z = 0.900 m,"))
        .collect();
    texts.extend(labels.iter().map(String::as_str));
    texts.push("ψ = (−10.0°, 15.0°, 1.3°)");
    check_svg(&dir.path().join("ik.svg"), &texts, 20_000);
    let img = check_png(&dir.path().join("ik.png"), (w, h));
    // Lower links, upper links and spheres are all drawn.
    for c in [[31, 119, 180], [230, 115, 0], [200, 30, 30]] {
        assert!(has_colour(&img, c, 6), "colour {c:?} missing");
    }
}

#[test]
fn common_scale_puts_the_base_in_the_same_place_in_every_cell() {
    // Cells of different poses share one scale and centring: the active joints B_i, fixed
    // to the base, fall on the same pixel of every cell, and the joint markers are drawn
    // there. A per-cell fit would move them, since the poses' extents differ.
    let model = Model::default();
    let config = |z: f64, a: f64, b: f64, k: usize| {
        let pose = Pose::new(&model, z, a, b).unwrap();
        let sol = inverse_kinematics(&model, &pose).unwrap().get(k);
        Configuration::new(sol, pose)
    };
    let sheet = Sheet::new(&model, "scale")
        .view(View {
            azimuth: 0.5,
            elevation: 0.3,
        })
        .columns(3)
        .cell("a", config(1.2, 0.1, -0.2, 0))
        .cell("b", config(0.7, 0.0, 0.0, 7))
        .cell("c", config(0.9, -0.3, 0.3, 3));
    let png = sheet.to_png_bytes().unwrap();
    let img = image::load_from_memory(&png).unwrap().to_rgb8();
    let (cw, ch) = (420.0, 400.0);
    for i in 0..3 {
        let b = model.base_joint(i);
        let (x0, y0) = sheet.project(0, &b).unwrap();
        for cell in 0..3 {
            let (x, y) = sheet.project(cell, &b).unwrap();
            assert!((x - x0 - cw * cell as f64).abs() < 1e-9 && (y - y0).abs() < 1e-9);
            assert!(
                x > cw * cell as f64 && x < cw * (cell + 1) as f64 && y > 46.0 && y < 46.0 + ch
            );
            // The joint's dark square marker is at that pixel.
            let p = img.get_pixel(x.round() as u32, y.round() as u32).0;
            assert!(
                p.iter().all(|&c| c < 90),
                "cell {cell} leg {i}: pixel {p:?}"
            );
        }
    }
    // The platforms differ: sphere 1 of the high pose is drawn well above that of the low one.
    let sphere = |cell: usize, z: f64, a: f64, b: f64| {
        let pose = Pose::new(&model, z, a, b).unwrap();
        sheet.project(cell, &pose.sphere_centres()[0]).unwrap().1
    };
    assert!(sphere(1, 0.7, 0.0, 0.0) - sphere(0, 1.2, 0.1, -0.2) > 50.0);
    assert!(sheet.project(3, &model.base_joint(0)).is_none());
}

#[test]
fn inconsistent_configuration_is_rejected() {
    let model = Model::default();
    let pose = Pose::new(&model, 0.9, 0.0, 0.0).unwrap();
    let sol = inverse_kinematics(&model, &pose).unwrap().get(0);
    let mut phi = sol.phi;
    phi[1] += 0.1;
    let bad = Configuration::new(JointConfiguration::from_angles(sol.theta, phi), pose);
    let e = Sheet::new(&model, "bad")
        .cell("fine", Configuration::new(sol, pose))
        .cell("broken", bad)
        .to_svg_string()
        .unwrap_err();
    let msg = e.to_string();
    assert!(
        msg.contains("cell 2 ('broken')") && msg.contains("do not close"),
        "{msg}"
    );
    assert!(Sheet::new(&model, "none").to_svg_string().is_err());
}

#[test]
fn html_report_is_self_contained() {
    let model = Model::default();
    let dir = tempfile::tempdir().unwrap();
    let fig = trajectory_figure();
    let sheet = ik_sheet(&model);
    let mut doc = HtmlDocument::new("rrs3 analysis <test>");
    doc.subtitle("IZTECH 3-RRS, default model")
        .section("Trajectory")
        .paragraph("Rest-to-rest septic blends & waypoints.")
        .figure_svg(&fig.to_svg_string().unwrap(), "Task coordinates.")
        .section("Kinematics")
        .figure_png(&sheet.to_png_bytes().unwrap(), "All working modes.")
        .table(
            &Table::new(&["actuator", "peak τ (N·m)", "mode"])
                .caption("Actuator summary")
                .row(&["1", "−412.30", "ooo"])
                .row(&["2", "398.05", "ooo"]),
        )
        .subsection("Model file")
        .pre(&model.to_toml())
        .list(&["one", "two"])
        .footer("made by rrs3");
    assert_eq!(doc.figure_count(), 2);
    let path = dir.path().join("report.html");
    doc.save(&path).unwrap();
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
    let html = std::fs::read_to_string(&path).unwrap();
    assert!(html.starts_with("<!DOCTYPE html>"));
    assert!(html.trim_end().ends_with("</html>"));
    for bad in [
        "src=\"http",
        "href=\"http",
        "src='http",
        "href='http",
        "url(http",
        "<script",
        "<link",
        "@import",
    ] {
        assert!(!html.contains(bad), "external reference: {bad}");
    }
    assert!(html.contains("<title>rrs3 analysis &lt;test&gt;</title>"));
    assert!(html.contains("<a href=\"#s1\">Trajectory</a>") && html.contains("id=\"s2\""));
    assert_eq!(html.matches("<svg ").count(), 1);
    assert!(
        html.contains("data:image/png;base64,iVBORw0KGgo"),
        "PNG data URI"
    );
    assert!(html.contains("<b>Figure 2.</b> All working modes."));
    assert!(html.contains("<td class=\"num\">−412.30</td><td>ooo</td>"));
    assert!(html.contains("Rest-to-rest septic blends &amp; waypoints."));
    assert!(html.contains("[geometry]"));
    assert!(html.len() > 100_000);
}

#[test]
fn trajectory_key_frames_sheet() {
    let model = Model::default();
    let traj = Trajectory::default();
    let frames = rrs3::analysis::trajectory::KeyFrames::of(
        &model,
        &traj,
        rrs3::kinematics::inverse::WorkingMode::OOO,
    )
    .unwrap();
    let sheet = rrs3::report::drawing::trajectory_sheet(
        &model,
        &frames,
        "Key frames of the default trajectory",
    );
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("frames.svg");
    sheet.save_svg(&path).unwrap();
    check_svg(
        &path,
        &[
            "t = 0.00 s",
            "t = 7.60 s",
            "t = 9.00 s",
            "mode ooo, z = 0.900 m,",
            "ψ = (−10.0°, 15.0°, 1.3°)",
        ],
        20_000,
    );
    sheet.save_png(&dir.path().join("frames.png")).unwrap();
    check_png(&dir.path().join("frames.png"), sheet.dimensions());
    assert_eq!(sheet.dimensions(), (4 * 420, 46 + 34 + 2 * 400));
}

/// A heat map's cells are one embedded PNG (small SVG whatever N is), its light overlay gets
/// a dark edge (a visible legend swatch), and the PNG rendering still works.
#[test]
fn heat_map_svg_embeds_one_raster_and_shows_a_light_overlay() {
    use rrs3::report::heatmap::{HeatMap, Overlay};
    let n = 401;
    let values: Vec<f64> = (0..n * n)
        .map(|k| {
            let (i, j) = ((k / n) as f64, (k % n) as f64);
            if i + j < 40.0 {
                f64::NAN
            } else {
                (0.05 * i).sin() * (0.03 * j).cos()
            }
        })
        .collect();
    let hm = HeatMap::new(
        "test map",
        ("x (deg)", "y (deg)", "v"),
        (-40.0, 40.0),
        n,
        values,
    )
    .overlay(Overlay {
        name: "outline".into(),
        colour: (255, 255, 255),
        dashed: false,
        curves: vec![vec![(-10.0, -10.0), (10.0, 10.0), (20.0, -5.0)]],
    });
    let svg = hm.to_svg_string().unwrap();
    assert_eq!(svg.matches("<image").count(), 1);
    assert!(svg.contains("href=\"data:image/png;base64,"));
    assert!(svg.len() < 600_000, "{} bytes", svg.len());
    // No per-cell rectangles: the few rects left are the frame and the colour bar.
    assert!(
        svg.matches("<rect").count() < 200,
        "{}",
        svg.matches("<rect").count()
    );
    // The white curve and its swatch are drawn over a dark edge.
    assert!(svg.contains("#3C3C3C") || svg.contains("rgb(60,60,60)") || svg.contains("#3c3c3c"));
    let png = hm.to_png_bytes().unwrap();
    assert!(png.starts_with(&[0x89, b'P', b'N', b'G']));
}
