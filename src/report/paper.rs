//! `rrs3 paper`: the whole analysis of a model in one run, written as a self-contained HTML
//! report with its CSV and image files.
//!
//! Sections: the model; inverse kinematics of the worked example (all eight working modes,
//! drawn); forward kinematics of its "ooo" joint angles (every assembly mode, drawn); the
//! default trajectory (key frames, platform, joints, torques by two methods, actuator
//! summary); the checks (method agreement, power balance, singularity margins); and the
//! verification against the independent multibody formulation (and MuJoCo, when its
//! cross-check has been run).

use std::path::{Path, PathBuf};
use std::time::Instant;

use super::drawing::{assembly_modes_sheet, Sheet};
use super::html::{HtmlDocument, Table};
use super::plot::{Figure, Panel, Series};
use super::trajectory_figures::actuator_table;
use super::trajectory_files::{ensure_dir, save_figure, write_trajectory_files};
use super::{write_atomic, ReportError};
use crate::analysis::checks::{MultibodyComparison, TrajectoryChecks};
pub use crate::analysis::paper::EXAMPLE_X;
use crate::analysis::paper::{AssemblyModes, SimulationStudies, WorkedExample};
use crate::atomic_file::OutputDir;
use crate::state::WorkingMode;
use crate::trajectory::samples::Sample;
use crate::trajectory::sizing::DriveSizing;
use crate::trajectory::Trajectory;
use crate::Model;

/// Options of a paper run.
#[derive(Debug, Clone)]
pub struct PaperOptions {
    /// Output directory.
    pub out: PathBuf,
    /// Sampling rate of the trajectory analysis (Hz).
    pub rate_hz: f64,
    /// Sampling rate of the multibody verification along the trajectory (Hz).
    pub multibody_rate_hz: f64,
    /// The MuJoCo cross-check summary (JSON written by scripts/mujoco_check.py); `None`:
    /// [`super::mujoco::default_summary_path`], which may be absent. Shown only when it is
    /// of this model. A file named here must exist and be readable JSON: otherwise
    /// [`write_paper`] fails before it writes anything.
    pub mujoco_summary: Option<PathBuf>,
    /// The trajectory to analyse (default: the embedded one, made for the default model).
    pub trajectory: Option<Trajectory>,
}

impl PaperOptions {
    /// Defaults for an output directory: 1 kHz analysis, 100 Hz multibody check, and the
    /// MuJoCo summary at its documented place ([`super::mujoco::default_summary_path`]).
    pub fn new(out: &Path) -> PaperOptions {
        PaperOptions {
            out: out.to_path_buf(),
            rate_hz: 1000.0,
            multibody_rate_hz: 100.0,
            mujoco_summary: None,
            trajectory: None,
        }
    }
}

/// What a paper run wrote.
#[derive(Debug, Clone)]
pub struct PaperOutputs {
    /// The HTML report.
    pub report: PathBuf,
    /// Every file written (report included).
    pub files: Vec<PathBuf>,
    /// Headline figures, one line each, for the terminal.
    pub headlines: Vec<String>,
}

fn err(e: impl std::fmt::Display) -> ReportError {
    ReportError::Analysis(e.to_string())
}

fn deg(v: f64) -> String {
    format!("{:.4}", v.to_degrees())
}

/// Runs the whole analysis of `model` and writes the report into `opts.out`.
/// The folder is written as a whole ([`OutputDir`]): an earlier rrs3 result there is
/// replaced, a folder holding anything else refused.
/// A MuJoCo summary named in `opts` that is absent or unreadable is an error (the default
/// place may be empty).
pub fn write_paper(model: &Model, opts: &PaperOptions) -> Result<PaperOutputs, ReportError> {
    let mujoco = mujoco_summary(model, opts)?;
    let out = OutputDir::begin(&opts.out)?;
    let mut outputs = write_paper_into(model, opts, &mujoco, out.path())?;
    for f in &mut outputs.files {
        *f = out.final_name(f);
    }
    outputs.report = out.final_name(&outputs.report);
    out.commit()?;
    Ok(outputs)
}

/// The MuJoCo summary of a run: the file named in `opts`, which must be there and be JSON,
/// else the one at the default place, which may be absent.
fn mujoco_summary(
    model: &Model,
    opts: &PaperOptions,
) -> Result<super::mujoco::MujocoSummary, ReportError> {
    use super::mujoco::MujocoSummary;
    let Some(path) = &opts.mujoco_summary else {
        return Ok(MujocoSummary::load(
            &super::mujoco::default_summary_path(),
            model,
        ));
    };
    let summary = MujocoSummary::load(path, model);
    let why = match &summary {
        MujocoSummary::Absent(_) => "no such file".to_string(),
        MujocoSummary::Unreadable(_, why) => why.clone(),
        _ => return Ok(summary),
    };
    Err(ReportError::Input(format!(
        "{}: cannot read the MuJoCo summary: {why}",
        path.display()
    )))
}

fn write_paper_into(
    model: &Model,
    opts: &PaperOptions,
    mujoco: &super::mujoco::MujocoSummary,
    dir: &Path,
) -> Result<PaperOutputs, ReportError> {
    let started = Instant::now();
    ensure_dir(dir)?;
    let mut files = Vec::new();
    let mut headlines = Vec::new();
    let mut doc = HtmlDocument::new("3-RRS parallel manipulator: kinematic and dynamic analysis");
    doc.subtitle("Inverse and forward kinematics, inverse dynamics by virtual work and by Lagrange's equations, verification against an independent multibody formulation.");

    model_section(&mut doc, model);
    let ooo_theta = ik_section(&mut doc, model, dir, &mut files, &mut headlines)?;
    fk_section(&mut doc, model, &ooo_theta, dir, &mut files, &mut headlines)?;
    super::workspace_figures::workspace_section(&mut doc, model, dir, &mut files, &mut headlines)?;
    let traj = opts.trajectory.clone().unwrap_or_default();
    let mode = traj.mode().unwrap_or(WorkingMode::OOO);
    let outputs =
        write_trajectory_files(model, &traj, mode, opts.rate_hz, dir).map_err(|e| match e {
            ReportError::Analysis(m) if opts.trajectory.is_none() => {
                ReportError::Analysis(format!(
            "the embedded trajectory does not fit this model: {m} (give one with --trajectory FILE)"
        ))
            }
            e => e,
        })?;
    files.extend(outputs.files.iter().cloned());
    trajectory_section(&mut doc, &traj, mode, opts.rate_hz, &outputs.samples, dir)?;
    if let (Some(drive), Some(sizing)) = (model.actuator(), &outputs.sizing) {
        drives_section(&mut doc, drive, sizing, dir)?;
    }
    viewer_section(&mut doc, model, &traj, mode, &outputs.samples)?;
    checks_section(&mut doc, &outputs.samples, dir, &mut headlines)?;
    verification_section(
        &mut doc,
        model,
        &traj,
        mode,
        opts,
        mujoco,
        dir,
        &mut files,
        &mut headlines,
    )?;
    simulation_section(
        &mut doc,
        model,
        &traj,
        mode,
        dir,
        &mut files,
        &mut headlines,
    )?;

    doc.footer(&format!(
        "Generated by rrs3 {} in {:.2} s. SI units in every file; angles in degrees in tables and plots.",
        env!("CARGO_PKG_VERSION"),
        started.elapsed().as_secs_f64()
    ));
    let report = dir.join("report.html");
    doc.save(&report)?;
    files.push(report.clone());
    Ok(PaperOutputs {
        report,
        files,
        headlines,
    })
}

fn model_section(doc: &mut HtmlDocument, model: &Model) {
    doc.section("Model");
    doc.paragraph("Three legs at α = 0°, 120°, 240°: actuated revolute joint on the base, lower link, passive elbow, upper link, spherical joint on the platform. θ and φ are absolute link angles from the horizontal radial direction, positive pointing the link down; the platform orientation is R = X(ψx)·Y(ψy)·Z(ψz); the task coordinates are x = (O7z, ψx, ψy).");
    doc.pre(&model.to_toml());
}

fn ik_section(
    doc: &mut HtmlDocument,
    model: &Model,
    dir: &Path,
    files: &mut Vec<PathBuf>,
    headlines: &mut Vec<String>,
) -> Result<[f64; 3], ReportError> {
    let example = WorkedExample::of(model, EXAMPLE_X).map_err(err)?;
    let pose = example.pose;
    doc.section("Inverse kinematics");
    doc.paragraph(&format!(
        "Pose x = (O7z, ψx, ψy) = (0.900 m, −10°, 15°). The constraints give O7x = {:.6} m, O7y = {:.6} m, ψz = {:.4}°. Each leg has two solutions (elbow-out 'o': sin(φ − θ) < 0; elbow-in 'i'), so the pose has eight.",
        pose.o7.x, pose.o7.y, pose.psi_z().to_degrees()
    ));
    let mut table = Table::new(&[
        "mode", "θ1 (°)", "θ2 (°)", "θ3 (°)", "φ1 (°)", "φ2 (°)", "φ3 (°)", "serial", "parallel",
    ])
    .caption("All inverse-kinematics solutions; singularity measures: 1 far, 0 singular");
    let mut csv =
        String::from("mode,theta1,theta2,theta3,phi1,phi2,phi3,serial_measure,parallel_measure\n");
    let mut sheet = Sheet::new(
        model,
        "Inverse kinematics of x = (0.900 m, −10°, 15°): the eight working modes",
    )
    .columns(4);
    for (s, m) in &example.modes {
        table.push_row(&[
            s.mode.to_string(),
            deg(s.theta[0]),
            deg(s.theta[1]),
            deg(s.theta[2]),
            deg(s.phi[0]),
            deg(s.phi[1]),
            deg(s.phi[2]),
            format!("{:.3}", m.serial),
            format!("{:.3}", m.parallel),
        ]);
        csv.push_str(&format!(
            "{},{},{},{},{},{},{},{},{}\n",
            s.mode,
            s.theta[0],
            s.theta[1],
            s.theta[2],
            s.phi[0],
            s.phi[1],
            s.phi[2],
            m.serial,
            m.parallel
        ));
    }
    for c in example.configurations() {
        sheet = sheet.cell(&format!("mode {}", c.joints.mode), c);
    }
    let ooo = example.theta_of(WorkingMode::OOO);
    headlines.push(format!(
        "IK of x = (0.9 m, -10 deg, 15 deg), mode ooo: theta = ({:.4}, {:.4}, {:.4}) deg",
        ooo[0].to_degrees(),
        ooo[1].to_degrees(),
        ooo[2].to_degrees()
    ));
    doc.table(&table);
    let path = dir.join("ik.csv");
    write_atomic(&path, csv.as_bytes())?;
    files.push(path);
    let svg = sheet.to_svg_string()?;
    write_atomic(&dir.join("ik_modes.svg"), svg.as_bytes())?;
    sheet.save_png(&dir.join("ik_modes.png"))?;
    files.extend([dir.join("ik_modes.svg"), dir.join("ik_modes.png")]);
    doc.figure_svg(&svg, "The eight working modes of the worked example (orthographic sketch; lower links, upper links, platform).");
    Ok(ooo)
}

fn fk_section(
    doc: &mut HtmlDocument,
    model: &Model,
    theta: &[f64; 3],
    dir: &Path,
    files: &mut Vec<PathBuf>,
    headlines: &mut Vec<String>,
) -> Result<(), ReportError> {
    doc.section("Forward kinematics");
    doc.paragraph(&format!(
        "Active joint angles θ = ({:.4}°, {:.4}°, {:.4}°), those of mode ooo above. The three distance equations |S_i − S_k|² = 3p² reduce to a polynomial of degree 16 in tan(φ3/2); each real root is refined on the original equations.",
        theta[0].to_degrees(), theta[1].to_degrees(), theta[2].to_degrees()
    ));
    let modes = AssemblyModes::of(model, theta).map_err(err)?;
    let sols = &modes.solutions;
    let mut table = Table::new(&[
        "#",
        "mode",
        "O7x (m)",
        "O7y (m)",
        "O7z (m)",
        "ψx (°)",
        "ψy (°)",
        "ψz (°)",
        "residual (m²)",
    ])
    .caption("Every real assembly mode");
    let mut csv = String::from("mode,x,y,z,psi_x,psi_y,psi_z,phi1,phi2,phi3,residual\n");
    for (k, s) in sols.iter().enumerate() {
        let mode = s.mode.map_or("singular".to_string(), |m| m.to_string());
        let p = &s.pose;
        table.push_row(&[
            format!("{}", k + 1),
            mode.clone(),
            format!("{:.6}", p.o7.x),
            format!("{:.6}", p.o7.y),
            format!("{:.6}", p.o7.z),
            deg(p.psi_x),
            deg(p.psi_y),
            deg(p.psi_z()),
            format!("{:.1e}", s.residual),
        ]);
        csv.push_str(&format!(
            "{mode},{},{},{},{},{},{},{},{},{},{}\n",
            p.o7.x,
            p.o7.y,
            p.o7.z,
            p.psi_x,
            p.psi_y,
            p.psi_z(),
            s.joints.phi[0],
            s.joints.phi[1],
            s.joints.phi[2],
            s.residual
        ));
    }
    let sheet = assembly_modes_sheet(
        model,
        theta,
        sols,
        "Forward kinematics: every real assembly mode",
    );
    headlines.push(format!(
        "FK of that theta: {} real assembly modes, worst residual {:.1e} m^2",
        sols.len(),
        modes.worst_residual()
    ));
    doc.table(&table);
    let path = dir.join("fk.csv");
    write_atomic(&path, csv.as_bytes())?;
    files.push(path);
    let svg = sheet.to_svg_string()?;
    write_atomic(&dir.join("fk_modes.svg"), svg.as_bytes())?;
    sheet.save_png(&dir.join("fk_modes.png"))?;
    files.extend([dir.join("fk_modes.svg"), dir.join("fk_modes.png")]);
    doc.figure_svg(
        &svg,
        "Every real assembly mode of the same active joint angles.",
    );
    Ok(())
}

fn embed(doc: &mut HtmlDocument, dir: &Path, stem: &str, caption: &str) -> Result<(), ReportError> {
    let path = dir.join(format!("{stem}.svg"));
    let svg = std::fs::read_to_string(&path).map_err(|e| ReportError::Io {
        path: path.display().to_string(),
        message: e.to_string(),
    })?;
    doc.figure_svg(&svg, caption);
    Ok(())
}

fn trajectory_section(
    doc: &mut HtmlDocument,
    traj: &Trajectory,
    mode: WorkingMode,
    rate_hz: f64,
    samples: &[Sample],
    dir: &Path,
) -> Result<(), ReportError> {
    doc.section("Trajectory and inverse dynamics");
    doc.paragraph(&format!(
        "{} ({traj}), working mode {mode}, sampled at {rate_hz} Hz ({} samples). Between waypoints every task coordinate follows the 7th-order rest-to-rest polynomial, so position, velocity, acceleration and jerk are continuous. Load case: gravity, the payload and the external force of the model. Files: trajectory.csv (every sample), actuators.csv.",
        traj.description().unwrap_or("The default trajectory"),
        samples.len()
    ));
    let mut wp = Table::new(&["t (s)", "O7z (m)", "ψx (°)", "ψy (°)"]).caption("Waypoints");
    for w in traj.waypoints() {
        wp.push_row(&[
            format!("{:.2}", w.t),
            format!("{:.3}", w.x[0]),
            deg(w.x[1]),
            deg(w.x[2]),
        ]);
    }
    doc.table(&wp);
    embed(
        doc,
        dir,
        "keyframes",
        "Key frames: the mechanism at every waypoint.",
    )?;
    embed(
        doc,
        dir,
        "platform",
        "Platform trajectory: all six pose coordinates.",
    )?;
    embed(doc, dir, "joints", "Active joint displacements and rates.")?;
    embed(doc, dir, "torques", "Actuator torques by virtual work (solid) and Lagrange's equations (dashed), and their difference.")?;
    doc.table(&actuator_table(samples));
    Ok(())
}

/// The drives of an `[actuator]` section: the motor side, the sizing verdicts and the
/// torque–speed plane (the figure and CSV files come from the trajectory outputs).
fn drives_section(
    doc: &mut HtmlDocument,
    drive: &crate::actuator::Actuator,
    sizing: &[DriveSizing; 3],
    dir: &Path,
) -> Result<(), ReportError> {
    doc.section("Drives and actuator sizing");
    doc.paragraph(&format!(
        "The torques above are the drive torques at the joints, τ = τ_rigid + N² J_m θ̈ + b θ̇ + f_c sign(θ̇) with N = {}, N² J_m = {} kg·m², b = {} N·m·s/rad, f_c = {} N·m. Motor side: torque τ/N and speed N θ̇ (drives.csv); limits and operating points in sizing.csv.",
        drive.gear_ratio,
        drive.reflected_inertia(),
        drive.viscous,
        drive.coulomb
    ));
    let mut table = Table::new(&[
        "drive",
        "peak |τ| (N·m)",
        "RMS τ (N·m)",
        "peak |θ̇| (rad/s)",
        "peak |τ/N| (N·m)",
        "peak |N θ̇| (rpm)",
        "verdict",
    ])
    .caption("Drive operating points against the limits of the [actuator] section");
    for d in sizing {
        let [peak, rms, speed] = d.checks;
        table.push_row(&[
            d.actuator.to_string(),
            format!("{:.2}", peak.value),
            format!("{:.2}", rms.value),
            format!("{:.3}", speed.value),
            format!("{:.3}", drive.motor_torque(peak.value)),
            format!(
                "{:.1}",
                drive.motor_speed(speed.value) * 60.0 / std::f64::consts::TAU
            ),
            d.verdict(),
        ]);
    }
    doc.table(&table);
    embed(
        doc,
        dir,
        "torque_speed",
        "Operating points of each drive in the torque–speed plane over its envelope.",
    )
}

fn viewer_section(
    doc: &mut HtmlDocument,
    model: &Model,
    traj: &Trajectory,
    mode: WorkingMode,
    samples: &[Sample],
) -> Result<(), ReportError> {
    use super::viewer::{motion_title, viewer_fragment, ViewerData, VIEWER_FRAME_RATE_HZ};
    let title = motion_title(traj, mode);
    let data = ViewerData::from_samples(
        model,
        samples,
        &title,
        mode,
        EXAMPLE_X,
        VIEWER_FRAME_RATE_HZ,
    )?;
    doc.subsection("Interactive 3-D view");
    doc.paragraph(&format!(
        "The trajectory above played at real speed ({} frames per second of motion), the eight working modes of the worked example and the assembly modes of its joint angles. The same view is written on its own by rrs3 view --out FILE.html.",
        data.frame_rate_hz
    ));
    doc.raw_html(&viewer_fragment(model, &data));
    Ok(())
}

fn checks_section(
    doc: &mut HtmlDocument,
    samples: &[Sample],
    dir: &Path,
    headlines: &mut Vec<String>,
) -> Result<(), ReportError> {
    let TrajectoryChecks {
        method_agreement: agree,
        power_residual: power,
        peak_power: power_scale,
        min_serial,
        min_parallel,
    } = TrajectoryChecks::of(samples);
    doc.section("Checks");
    let mut t = Table::new(&["check", "worst over the trajectory"])
        .caption("Independent checks along the trajectory");
    t.push_row(&[
        "virtual work vs Lagrange, |Δτ| / |τ|".to_string(),
        format!("{agree:.2e}"),
    ]);
    t.push_row(&[
        "power balance |Σ τ·θ̇ + F·Ȯ7 − d(T+V)/dt| (W)".to_string(),
        format!("{power:.2e} (peak power {power_scale:.1} W)"),
    ]);
    t.push_row(&[
        "smallest serial-singularity measure".to_string(),
        format!("{min_serial:.3}"),
    ]);
    t.push_row(&[
        "smallest parallel-singularity measure".to_string(),
        format!("{min_parallel:.3}"),
    ]);
    doc.table(&t);
    embed(doc, dir, "power", "Power balance Σ τ·θ̇ + F·Ȯ7 = d(T+V)/dt: the actuators' power, the power of the external force at the platform centre, their sum, the rate of change of the mechanical energy (dashed, on the sum), and the residual.")?;
    embed(
        doc,
        dir,
        "singularity",
        "Closeness to serial and parallel singularities along the trajectory.",
    )?;
    headlines.push(format!("trajectory: virtual work vs Lagrange worst relative difference {agree:.1e}; power-balance residual {power:.1e} W"));
    Ok(())
}

#[allow(clippy::too_many_arguments)]
fn verification_section(
    doc: &mut HtmlDocument,
    model: &Model,
    traj: &Trajectory,
    mode: WorkingMode,
    opts: &PaperOptions,
    summary: &super::mujoco::MujocoSummary,
    dir: &Path,
    files: &mut Vec<PathBuf>,
    headlines: &mut Vec<String>,
) -> Result<(), ReportError> {
    doc.section("Verification against the multibody formulation");
    doc.paragraph("The multibody module knows only bodies (centre of mass, mass, inertia), revolute, spherical and fixed joints, and drivers. It writes Newton–Euler equations in maximal coordinates with Lagrange multipliers and finds velocities and accelerations with its own constraint Jacobians; none of the analytic kinematics or dynamics is used. Driven by the trajectory, its driver multipliers are the actuator torques.");
    let cmp = MultibodyComparison::along(model, traj, mode, opts.multibody_rate_hz).map_err(err)?;
    let worst = cmp.worst;
    let csv = cmp.to_csv();
    let t_s = &cmp.times;
    let diffs: [Vec<f64>; 3] = std::array::from_fn(|i| {
        cmp.multibody
            .iter()
            .zip(&cmp.virtual_work)
            .map(|(mb, vw)| mb[i] - vw[i])
            .collect()
    });
    let path = dir.join("multibody_torques.csv");
    write_atomic(&path, csv.as_bytes())?;
    files.push(path);
    let mut panel = Panel::new("Multibody − virtual work", "t (s)", "Δτ (N·m)");
    for (i, d) in diffs.iter().enumerate() {
        panel = panel.with(Series::from_xy(&format!("Δτ{}", i + 1), t_s, d).colour(i));
    }
    let fig =
        Figure::new("Actuator torques: multibody formulation against virtual work").panel(panel);
    save_figure(&fig, dir, "multibody_difference", files)?;
    doc.paragraph(&format!(
        "Along the trajectory at {} Hz ({} states) the largest relative difference |τ_multibody − τ_virtual work| / |τ| is {worst:.2e}.",
        opts.multibody_rate_hz,
        cmp.times.len()
    ));
    doc.figure_svg(
        &fig.to_svg_string()?,
        "Difference of the multibody torques from the virtual-work torques along the trajectory.",
    );
    headlines.push(format!(
        "multibody vs virtual work along the trajectory: worst relative difference {worst:.1e}"
    ));

    super::mujoco::mujoco_section(doc, model, summary);
    headlines.push(summary.headline());
    Ok(())
}

fn simulation_section(
    doc: &mut HtmlDocument,
    model: &Model,
    traj: &Trajectory,
    mode: WorkingMode,
    dir: &Path,
    files: &mut Vec<PathBuf>,
    headlines: &mut Vec<String>,
) -> Result<(), ReportError> {
    use crate::report::simulation_figures::{control_figures, tracking_figure};
    doc.section("Forward dynamics and control");
    let study = SimulationStudies::open_loop(model, traj, mode).map_err(err)?;
    let e = study.reduced.max_abs_error();
    let fig = tracking_figure(&study);
    save_figure(&fig, dir, "open_loop", files)?;
    let mut t = Table::new(&[
        "run",
        "max |O7z error| (m)",
        "max |ψx error| (°)",
        "max |ψy error| (°)",
        "note",
    ])
    .caption(
        "Open-loop replay of the inverse-dynamics torques (RK4, torques evaluated at every stage)",
    );
    t.push_row(&[
        "reduced model, restarted at each waypoint".to_string(),
        format!("{:.2e}", e.x),
        format!("{:.2e}", e.y.to_degrees()),
        format!("{:.2e}", e.z.to_degrees()),
        format!("{} segments", study.segments.len()),
    ]);
    if let Some(mb) = &study.multibody {
        let m = mb.max_abs_error();
        let drift = mb.drift.map_or(String::new(), |d| {
            format!("constraint drift per step ≤ {:.1e} m", d.max_position_drift)
        });
        t.push_row(&[
            "multibody module, restarted at each waypoint".to_string(),
            format!("{:.2e}", m.x),
            format!("{:.2e}", m.y.to_degrees()),
            format!("{:.2e}", m.z.to_degrees()),
            drift,
        ]);
    }
    let c = study.continuous.max_abs_error();
    let reach = study.continuous.samples.last().map_or(0.0, |s| s.t);
    t.push_row(&[
        "reduced model, one run from t = 0".to_string(),
        format!("{:.2e}", c.x),
        format!("{:.2e}", c.y.to_degrees()),
        format!("{:.2e}", c.z.to_degrees()),
        format!("diverges (open loop is unstable); stopped at t = {reach:.2} s"),
    ]);
    doc.paragraph("Forward dynamics of the reduced model M_x(x) ẍ = J_θᵀ τ + L(x, ẋ) (from the virtual-work Jacobians) and of the multibody module (index-1 equations, RK4, projection onto the constraints). Feeding the inverse-dynamics torques back open-loop reproduces the trajectory to the integrator's accuracy over each waypoint-to-waypoint segment. Without feedback the machine is unstable (a perturbation grows by many orders of magnitude over the 9 s), so a single open-loop run from t = 0 must leave the trajectory however exact the torques: the last row shows where it does.");
    if model.actuator().is_some_and(|a| a.coulomb != 0.0) {
        doc.paragraph(&format!("With the drives' Coulomb friction the replayed torques carry the friction the plants integrate, f_c·sat(θ̇/ε) with ε = {} rad/s, instead of the inverse dynamics' f_c·sign(θ̇) (the two differ by at most f_c, only while a joint's reference rate is within ε of rest): the trajectory then solves the plants' equations, and the replay is consistent.", crate::actuator::COULOMB_SMOOTHING_SPEED));
    }
    doc.table(&t);
    doc.figure_svg(
        &fig.to_svg_string()?,
        "Open-loop tracking error of the replayed torques.",
    );
    headlines.push(format!(
        "open-loop replay (reduced, per segment): max error {:.1e} m, {:.1e} deg",
        e.x,
        e.y.max(e.z).to_degrees()
    ));

    let (nominal, mismatched) = SimulationStudies::control(model, traj, mode).map_err(err)?;
    let mut ct = Table::new(&[
        "controller",
        "controller's model",
        "max |O7z error| (m)",
        "max |ψx error| (°)",
        "max |ψy error| (°)",
        "peak |τ| (N·m)",
    ])
    .caption("Closed-loop tracking of the default trajectory at 1 kHz (reduced model as plant)");
    let mut row = |name: &str, model_note: &str, run: &crate::simulate::run::SimRun| {
        let e = run.max_abs_error();
        let p = run.peak_torque();
        ct.push_row(&[
            name.to_string(),
            model_note.to_string(),
            format!("{:.2e}", e.x),
            format!("{:.4}", e.y.to_degrees()),
            format!("{:.4}", e.z.to_degrees()),
            format!("{:.1}", p.max()),
        ]);
    };
    row("computed torque", "exact", &nominal.computed_torque);
    row("PD (joint space)", "exact", &nominal.pd);
    if let Some(m) = &mismatched {
        row("computed torque", "payload mass +20 %", &m.computed_torque);
        row("PD (joint space)", "payload mass +20 %", &m.pd);
    }
    doc.paragraph("Computed-torque control in task space and joint-space PD with the controller's static feed-forward; `rrs3 simulate` runs either with a payload-mass error, actuator torque limits and sensor noise.");
    doc.table(&ct);
    let study = mismatched.as_ref().unwrap_or(&nominal);
    for (k, fig) in control_figures(study).iter().enumerate() {
        save_figure(fig, dir, &format!("control_{}", k + 1), files)?;
        doc.figure_svg(&fig.to_svg_string()?, fig.title());
    }
    let e = nominal.computed_torque.max_abs_error();
    headlines.push(format!(
        "computed-torque control (exact model, 1 kHz): max error {:.1e} m, {:.4} deg",
        e.x,
        e.y.max(e.z).to_degrees()
    ));
    Ok(())
}
