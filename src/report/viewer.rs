//! An interactive 3-D view of the machine: one HTML fragment (or a whole page) with its data
//! and a small hand-written canvas renderer inline, fetching nothing.
//!
//! The viewer draws the base, the three legs (lower and upper links) and the platform from
//! the model's dimensions, animates a trajectory at real speed (time slider and play
//! button), switches to the eight working modes of a pose or to the assembly modes of the
//! active joint angles θ, and prints the current pose, joint angles and torques. The mouse
//! rotates (drag) and zooms (wheel) the view.
//!
//! The page gets only joint and pose coordinates; the renderer builds the points itself:
//! the elbow E_i = A_i + l1·(cos θ_i r_i − sin θ_i z), the leg's sphere centre
//! S_i = E_i + l2·(cos φ_i r_i − sin φ_i z), and the platform's sphere centres
//! O7 + R(ψ)·s_i. Its `closureError()` (the largest distance between the two sphere
//! centres over every frame, m) lets a test in the browser check those formulas against the
//! analysis.
//!
//! ```
//! use rrs3::report::viewer::{viewer_page, ViewerData};
//! let model = rrs3::Model::default();
//! let data = ViewerData::for_model(&model, &rrs3::trajectory::Trajectory::default(), None, 25.0)
//!     .unwrap();
//! let html = viewer_page(&model, &data);
//! assert!(html.contains("<canvas") && !html.contains("src=\"http"));
//! ```

use std::fmt::Write as _;

use super::html::{escape, HtmlDocument};
use super::ReportError;
use crate::analysis::paper::ModeSets;
use crate::analysis::trajectory::TrajectoryAnalysis;
use crate::state::WorkingMode;
use crate::trajectory::samples::Sample;
use crate::trajectory::Trajectory;
use crate::{Model, Pose};

/// The renderer (plain JavaScript, no library).
const SCRIPT: &str = include_str!("viewer.js");

/// The viewer's own styles, scoped to its container.
const STYLE: &str = "\
.rrs3-viewer{border:1px solid #d6d9dd;border-radius:6px;padding:10px;margin:18px 0;\
background:#fbfcfd;text-align:left}\
.rrs3-viewer canvas{display:block;width:100%;max-width:960px;height:auto;aspect-ratio:16/10;\
background:#fff;border:1px solid #eee;cursor:grab;touch-action:none}\
.rrs3-viewer .controls{display:flex;flex-wrap:wrap;gap:8px 14px;align-items:center;margin:8px 0}\
.rrs3-viewer .controls input[type=range]{flex:1 1 320px;min-width:200px}\
.rrs3-viewer button{min-width:70px}\
.rrs3-viewer pre.readout{margin:6px 0 0;white-space:pre;font-size:0.85em}\
.rrs3-viewer .hint{color:#666;font-size:0.85em}";

/// Frame rate of the report's viewer (Hz): smooth on screen, about 40 kB for 9 s of motion.
pub const VIEWER_FRAME_RATE_HZ: f64 = 50.0;

/// Most frames per second of trajectory the page carries (the rest are dropped).
pub const MAX_FRAME_RATE_HZ: f64 = 100.0;

/// One drawn configuration: SI units, base frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ViewerFrame {
    /// Time (s); 0 for a configuration that is not part of a motion.
    pub t: f64,
    /// Platform centre O7 (m).
    pub o7: [f64; 3],
    /// Platform rotation (ψx, ψy, ψz) (rad), R = X(ψx)·Y(ψy)·Z(ψz).
    pub psi: [f64; 3],
    /// Active joint angles θ_i (rad).
    pub theta: [f64; 3],
    /// Upper-link angles φ_i (rad).
    pub phi: [f64; 3],
    /// Actuator torques τ_i (N·m), when known.
    pub tau: Option<[f64; 3]>,
}

impl ViewerFrame {
    fn of_sample(s: &Sample) -> ViewerFrame {
        ViewerFrame {
            t: s.t,
            o7: [s.dependent[0].x, s.dependent[0].y, s.x[0].x],
            psi: [s.x[0].y, s.x[0].z, s.dependent[0].z],
            theta: s.theta[0].into(),
            phi: s.phi[0].into(),
            tau: Some(s.tau_virtual_work.into()),
        }
    }

    fn of_pose(pose: &Pose, theta: [f64; 3], phi: [f64; 3], tau: Option<[f64; 3]>) -> Self {
        ViewerFrame {
            t: 0.0,
            o7: pose.o7.into(),
            psi: [pose.psi_x, pose.psi_y, pose.psi_z()],
            theta,
            phi,
            tau,
        }
    }
}

/// A set of configurations the user switches between (working or assembly modes).
#[derive(Debug, Clone, PartialEq)]
pub struct ConfigurationSet {
    /// What the set is, e.g. "working modes of x = (0.900 m, −10°, 15°)".
    pub title: String,
    /// What the torques of the set are (e.g. "static torque, at rest").
    pub torque_note: String,
    /// Label and configuration of each member.
    pub members: Vec<(String, ViewerFrame)>,
}

/// Everything one viewer shows.
#[derive(Debug, Clone, PartialEq)]
pub struct ViewerData {
    /// The motion: frames in time order (equally spaced, last one at the end time).
    pub frames: Vec<ViewerFrame>,
    /// What the motion is (trajectory description and working mode).
    pub motion_title: String,
    /// Frame rate of `frames` (Hz).
    pub frame_rate_hz: f64,
    /// The eight working modes of a pose.
    pub working_modes: ConfigurationSet,
    /// The real assembly modes of the active joint angles of the pose's first working mode
    /// that the trajectory uses.
    pub assembly_modes: ConfigurationSet,
}

fn analysis(e: impl std::fmt::Display) -> ReportError {
    ReportError::Analysis(e.to_string())
}

/// Static torques (at rest) of a pose in a mode, if the state is not singular.
impl ViewerData {
    /// The viewer data from analysed trajectory samples (kept at most every
    /// 1/`frame_rate_hz` s, the last one always), the working modes of the pose `x`
    /// = (O7z, ψx, ψy) (m, rad, rad) and the assembly modes of the θ of its working mode
    /// `mode`.
    pub fn from_samples(
        model: &Model,
        samples: &[Sample],
        motion_title: &str,
        mode: WorkingMode,
        x: [f64; 3],
        frame_rate_hz: f64,
    ) -> Result<ViewerData, ReportError> {
        if samples.is_empty() {
            return Err(ReportError::BadInput {
                what: "the 3-D viewer".into(),
                why: "no trajectory samples".into(),
            });
        }
        if !(frame_rate_hz.is_finite() && frame_rate_hz > 0.0) {
            return Err(ReportError::BadInput {
                what: "the 3-D viewer".into(),
                why: format!("frame rate {frame_rate_hz} Hz is not positive"),
            });
        }
        let rate = frame_rate_hz.min(MAX_FRAME_RATE_HZ);
        let dt = if samples.len() > 1 {
            (samples[samples.len() - 1].t - samples[0].t) / (samples.len() - 1) as f64
        } else {
            1.0
        };
        let stride = ((1.0 / rate) / dt).round().max(1.0) as usize;
        let mut frames: Vec<ViewerFrame> = samples
            .iter()
            .step_by(stride)
            .map(ViewerFrame::of_sample)
            .collect();
        let last = ViewerFrame::of_sample(&samples[samples.len() - 1]);
        if frames.last().map(|f| f.t) != Some(last.t) {
            frames.push(last);
        }
        let sets = ModeSets::of(model, x, mode).map_err(analysis)?;
        let theta = sets.theta;
        let working_modes = ConfigurationSet {
            title: format!(
                "working modes of x = ({:.3} m, {:.1}°, {:.1}°)",
                x[0],
                x[1].to_degrees(),
                x[2].to_degrees()
            ),
            torque_note: "static torque (at rest)".into(),
            members: sets
                .working
                .iter()
                .map(|(s, tau)| {
                    (
                        format!("mode {}", s.mode),
                        ViewerFrame::of_pose(&sets.pose, s.theta, s.phi, *tau),
                    )
                })
                .collect(),
        };
        let assembly_modes = ConfigurationSet {
            title: format!(
                "assembly modes of θ = ({:.2}°, {:.2}°, {:.2}°)",
                theta[0].to_degrees(),
                theta[1].to_degrees(),
                theta[2].to_degrees()
            ),
            torque_note: "static torque (at rest)".into(),
            members: sets
                .assembly
                .iter()
                .enumerate()
                .map(|(k, (s, tau))| {
                    let label = match s.mode {
                        Some(m) => format!("#{} (legs {m}, z = {:.3} m)", k + 1, s.pose.o7.z),
                        None => format!("#{} (a leg singular, z = {:.3} m)", k + 1, s.pose.o7.z),
                    };
                    (
                        label,
                        ViewerFrame::of_pose(&s.pose, theta, s.joints.phi, *tau),
                    )
                })
                .collect(),
        };
        Ok(ViewerData {
            frames,
            motion_title: motion_title.to_string(),
            frame_rate_hz: rate,
            working_modes,
            assembly_modes,
        })
    }

    /// The viewer data of a trajectory, sampled at `frame_rate_hz`, in working mode `mode`
    /// (default: the trajectory's, else ooo); the configurations are those of the worked
    /// example pose x = (0.9 m, −10°, 15°) when it is reachable, else of the trajectory's
    /// first waypoint.
    pub fn for_model(
        model: &Model,
        trajectory: &Trajectory,
        mode: Option<WorkingMode>,
        frame_rate_hz: f64,
    ) -> Result<ViewerData, ReportError> {
        let mode = mode.or(trajectory.mode()).unwrap_or(WorkingMode::OOO);
        let rate = frame_rate_hz.min(MAX_FRAME_RATE_HZ);
        let samples =
            TrajectoryAnalysis::samples(model, trajectory, mode, rate).map_err(analysis)?;
        let title = motion_title(trajectory, mode);
        let x = ModeSets::pose_for(model, trajectory);
        ViewerData::from_samples(model, &samples, &title, mode, x, rate)
    }
}

/// A trajectory's title for the viewer: its description, its summary and the working mode
/// (when the trajectory does not name it already).
pub fn motion_title(trajectory: &Trajectory, mode: WorkingMode) -> String {
    let mut t = format!(
        "{} ({trajectory}",
        trajectory.description().unwrap_or("trajectory")
    );
    if trajectory.mode() != Some(mode) {
        let _ = write!(t, ", mode {mode}");
    }
    t.push(')');
    t
}

/// Appends `v` rounded to `decimals` (no "-0").
fn num(out: &mut String, v: f64, decimals: usize) {
    let s = format!("{v:.decimals$}");
    if s.trim_start_matches('-')
        .chars()
        .all(|c| c == '0' || c == '.')
    {
        out.push('0');
    } else {
        out.push_str(&s);
    }
}

/// A frame as a JSON array: t (s), O7 (m), ψ (deg), θ (deg), φ (deg), τ (N·m or null).
fn frame_json(out: &mut String, f: &ViewerFrame) {
    out.push('[');
    num(out, f.t, 3);
    for v in f.o7 {
        out.push(',');
        num(out, v, 5);
    }
    for v in f.psi.iter().chain(&f.theta).chain(&f.phi) {
        out.push(',');
        num(out, v.to_degrees(), 3);
    }
    for k in 0..3 {
        out.push(',');
        match f.tau {
            Some(t) => num(out, t[k], 1),
            None => out.push_str("null"),
        }
    }
    out.push(']');
}

/// A JSON string literal that is also safe inside a `<script>` element.
fn json_str(text: &str) -> String {
    serde_json::Value::String(text.to_string())
        .to_string()
        .replace('<', "\\u003c")
        .replace('>', "\\u003e")
}

fn set_json(out: &mut String, set: &ConfigurationSet) {
    let _ = write!(
        out,
        "{{\"title\":{},\"torque\":{},\"labels\":[",
        json_str(&set.title),
        json_str(&set.torque_note)
    );
    for (k, (label, _)) in set.members.iter().enumerate() {
        if k > 0 {
            out.push(',');
        }
        out.push_str(&json_str(label));
    }
    out.push_str("],\"frames\":[");
    for (k, (_, f)) in set.members.iter().enumerate() {
        if k > 0 {
            out.push(',');
        }
        frame_json(out, f);
    }
    out.push_str("]}");
}

/// The data the page carries, as compact JSON (safe inside a `<script>` element).
pub fn viewer_json(model: &Model, data: &ViewerData) -> String {
    let mut out = String::with_capacity(64 * data.frames.len() + 4096);
    out.push_str("{\"model\":{");
    let _ = write!(
        out,
        "\"b\":{},\"p\":{},\"l1\":{},\"l2\":{},\"alpha\":[",
        model.b(),
        model.p(),
        model.l1(),
        model.l2()
    );
    for i in 0..3 {
        let r = model.radial(i);
        if i > 0 {
            out.push(',');
        }
        num(&mut out, r.y.atan2(r.x).to_degrees(), 6);
    }
    let _ = write!(
        out,
        "]}},\"motion\":{{\"title\":{},\"rate\":{},\"frames\":[",
        json_str(&data.motion_title),
        data.frame_rate_hz
    );
    for (k, f) in data.frames.iter().enumerate() {
        if k > 0 {
            out.push(',');
        }
        frame_json(&mut out, f);
    }
    out.push_str("]},\"working\":");
    set_json(&mut out, &data.working_modes);
    out.push_str(",\"assembly\":");
    set_json(&mut out, &data.assembly_modes);
    out.push('}');
    out
}

/// The viewer as an HTML fragment (a `<div class="rrs3-viewer">` with its style, data and
/// script inline) for a report page. One viewer per page.
pub fn viewer_fragment(model: &Model, data: &ViewerData) -> String {
    let mut h = String::new();
    let _ = write!(
        h,
        "<div class=\"rrs3-viewer\" id=\"rrs3-viewer\">\n<style>{STYLE}</style>\n\
<canvas width=\"960\" height=\"600\" aria-label=\"3-D view of the mechanism\"></canvas>\n\
<div class=\"controls\">\
<label>show <select class=\"set\">\
<option value=\"motion\">the trajectory</option>\
<option value=\"working\">{}</option>\
<option value=\"assembly\">{}</option></select></label>\
<select class=\"member\" aria-label=\"configuration\" disabled></select></div>\n\
<div class=\"controls\"><button type=\"button\" class=\"play\">play</button>\
<input type=\"range\" class=\"time\" min=\"0\" max=\"{}\" step=\"1\" value=\"0\" \
aria-label=\"time\"><span class=\"clock\"></span></div>\n\
<pre class=\"readout\"></pre>\n\
<p class=\"hint\">Drag to rotate, wheel to zoom, double-click to reset the view. \
Lower links blue, upper links orange, platform green with its u (red), v (green) and \
w (blue) axes; the grey line is the path of the platform centre.</p>\n\
<script type=\"application/json\" class=\"rrs3-data\">{}</script>\n\
<script>{SCRIPT}</script>\n</div>",
        escape(&data.working_modes.title),
        escape(&data.assembly_modes.title),
        data.frames.len().saturating_sub(1),
        viewer_json(model, data)
    );
    h
}

/// The viewer as a whole self-contained HTML page.
pub fn viewer_page(model: &Model, data: &ViewerData) -> String {
    let mut doc = HtmlDocument::new("3-RRS parallel manipulator: 3-D view");
    doc.subtitle(&data.motion_title);
    doc.raw_html(&viewer_fragment(model, data));
    doc.footer(&format!(
        "Generated by rrs3 {}. Lengths in m, angles in degrees, torques in N·m.",
        env!("CARGO_PKG_VERSION")
    ));
    doc.to_html()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::analysis::paper::EXAMPLE_X;

    #[test]
    fn data_is_compact_and_complete() {
        let model = Model::default();
        let traj = Trajectory::default();
        let data = ViewerData::for_model(&model, &traj, None, 50.0).unwrap();
        // Equally spaced at 50 Hz from the start to the end time.
        let n = data.frames.len();
        assert!((data.frames[0].t - traj.start_time()).abs() < 1e-12);
        assert!((data.frames[n - 1].t - traj.end_time()).abs() < 1e-12);
        assert_eq!(n, (traj.duration() * 50.0).round() as usize + 1);
        assert_eq!(data.working_modes.members.len(), 8);
        assert!(!data.assembly_modes.members.is_empty());
        let json = viewer_json(&model, &data);
        let v: serde_json::Value = serde_json::from_str(&json).unwrap();
        assert_eq!(v["motion"]["frames"].as_array().unwrap().len(), n);
        assert_eq!(v["working"]["frames"][0].as_array().unwrap().len(), 16);
        // About 90 bytes a frame.
        assert!(json.len() < 120 * n + 8000, "{} bytes", json.len());
        assert!(!json.contains("-0,") && !json.contains('<'));
    }

    #[test]
    fn subsampling_keeps_the_last_sample() {
        let model = Model::default();
        let traj = Trajectory::default();
        let samples = TrajectoryAnalysis::samples(&model, &traj, WorkingMode::OOO, 1000.0).unwrap();
        let data =
            ViewerData::from_samples(&model, &samples, "t", WorkingMode::OOO, EXAMPLE_X, 30.0)
                .unwrap();
        let f = &data.frames;
        assert_eq!(f.last().unwrap().t, samples.last().unwrap().t);
        // Every step but the last is the stride of 33 samples (1/30 s rounded to 1 ms).
        for w in f.windows(2).take(f.len() - 2) {
            assert!((w[1].t - w[0].t - 0.033).abs() < 1e-9);
        }
        assert!(matches!(
            ViewerData::from_samples(&model, &[], "t", WorkingMode::OOO, EXAMPLE_X, 30.0),
            Err(ReportError::BadInput { .. })
        ));
    }
}
