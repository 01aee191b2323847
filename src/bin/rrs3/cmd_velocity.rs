//! `rrs3 velocity`: velocity and acceleration analysis of one state, task → joint (from
//! --rates/--accels) or joint → task (from --theta-rates/--theta-accels at a given pose).

use anyhow::{bail, Result};
use nalgebra::Vector3;
use rrs3::analysis::velocity::{RatesGiven, VelocityAnalysis};
use rrs3::kinematics::forward::forward_kinematics;
use rrs3::kinematics::inverse::{inverse_kinematics_mode, JointConfiguration, WorkingMode};
use rrs3::kinematics::singularity::SingularityMeasures;
use rrs3::kinematics::velocity::Motion;
use rrs3::{Model, Pose};
use serde_json::json;

use crate::common::{cols, parse_triple, pose_json, pose_line, print_json};

/// What the two singularity measures mean, for the tables of `ik` and `velocity`.
pub const MEASURES_HELP: &str = "singularity measures (0 = singular, 1 = best): serial = min over legs of |sin(phi - theta)|; \
parallel = inverse condition number of the leg constraint Jacobian A (A x_dot = B theta_dot) with rotations scaled by the platform radius";

/// Arguments of `rrs3 velocity`.
#[derive(clap::Args)]
#[command(group(clap::ArgGroup::new("rates_in").required(true).args(["rates", "theta_rates"])))]
#[command(after_help = "Examples:\n  \
    rrs3 velocity --z 0.9 --psi-x -10 --psi-y 15 --rates 0.1,20,-10 --accels 0.5,-50,80\n  \
    rrs3 velocity --z 0.9 --psi-x -10 --psi-y 15 --theta-rates 5,-3,2 --theta-accels 10,0,-20\n\n\
    The second form gives the task rates and accelerations of actuator motions at a known pose and mode.\n\
    Singularity measures, 0 = singular, 1 = best: serial = min over legs of |sin(phi - theta)|\n\
    (a stretched or folded leg); parallel = inverse condition number of the leg constraint\n\
    Jacobian A (A x_dot = B theta_dot), rotations scaled by the platform radius (the platform\n\
    can move with the actuators locked when it is 0).")]
pub struct Args {
    /// Platform centre height O7z (m).
    #[arg(long, allow_hyphen_values = true, required_unless_present = "theta")]
    pub z: Option<f64>,
    /// Platform rotation psi_x about x (deg).
    #[arg(long = "psi-x", allow_hyphen_values = true)]
    pub psi_x: Option<f64>,
    /// Platform rotation psi_y about y (deg).
    #[arg(long = "psi-y", allow_hyphen_values = true)]
    pub psi_y: Option<f64>,
    /// Orientation by tilt instead of --psi-x/--psi-y: the platform normal's angle from the
    /// vertical (deg, in [0, 90)); needs --azimuth.
    #[arg(long, allow_hyphen_values = true, requires = "azimuth", conflicts_with_all = ["psi_x", "psi_y"])]
    pub tilt: Option<f64>,
    /// The direction the platform normal leans to, from the base x axis (deg); needs --tilt.
    #[arg(long, allow_hyphen_values = true, requires = "tilt")]
    pub azimuth: Option<f64>,
    /// Active joint angles theta_1..3 (deg) instead of a pose: forward kinematics finds every
    /// assembly mode and each is analysed (joint -> task; needs --theta-rates).
    #[arg(long, allow_hyphen_values = true, value_name = "T1,T2,T3", conflicts_with_all = ["z", "rates"], requires = "theta_rates")]
    pub theta: Option<String>,
    /// Task rates O7z_dot,psi_x_dot,psi_y_dot (m/s, deg/s, deg/s): task -> joint analysis.
    #[arg(long, allow_hyphen_values = true, value_name = "ZD,PXD,PYD")]
    pub rates: Option<String>,
    /// Task accelerations O7z_ddot,psi_x_ddot,psi_y_ddot (m/s², deg/s², deg/s²); default 0.
    #[arg(
        long,
        allow_hyphen_values = true,
        requires = "rates",
        value_name = "ZDD,PXDD,PYDD"
    )]
    pub accels: Option<String>,
    /// Actuator rates theta_dot_1..3 (deg/s): joint -> task analysis at the given pose.
    #[arg(
        long = "theta-rates",
        allow_hyphen_values = true,
        value_name = "T1,T2,T3"
    )]
    pub theta_rates: Option<String>,
    /// Actuator accelerations theta_ddot_1..3 (deg/s²); default 0.
    #[arg(
        long = "theta-accels",
        allow_hyphen_values = true,
        requires = "theta_rates",
        value_name = "T1,T2,T3"
    )]
    pub theta_accels: Option<String>,
    /// Working mode: three letters, one per leg, 'o' elbow-out (sin(phi - theta) < 0) or
    /// 'i' elbow-in, e.g. ooo [default: ooo; with --theta: every assembly mode].
    #[arg(long)]
    pub mode: Option<WorkingMode>,
    /// Print JSON in SI units (m, rad, s) instead of a table.
    #[arg(long)]
    pub json: bool,
}

pub fn run(model: &Model, a: Args) -> Result<()> {
    if let Some(theta) = &a.theta {
        return run_assembly_modes(model, &a, theta);
    }
    let (psi_x, psi_y) = crate::common::psi_or_tilt(a.psi_x, a.psi_y, a.tilt, a.azimuth)?;
    let (Some(z), Some(psi_x), Some(psi_y)) = (a.z, psi_x, psi_y) else {
        bail!("give a pose with --z, --psi-x and --psi-y, or active joint angles with --theta");
    };
    let pose = Pose::new(model, z, psi_x.to_radians(), psi_y.to_radians())?;
    let joints = inverse_kinematics_mode(model, &pose, a.mode.unwrap_or(WorkingMode::OOO))?;
    analyse(model, &a, &pose, &joints, a.json)
}

/// Joint → task for every assembly mode of --theta (or the one of --mode).
fn run_assembly_modes(model: &Model, a: &Args, theta: &str) -> Result<()> {
    let theta = parse_triple(theta, "--theta")?.map(f64::to_radians);
    let sols = forward_kinematics(model, &theta)?;
    let mut json_solutions = Vec::new();
    let mut shown = 0;
    for sol in sols.iter().filter(|s| a.mode.is_none() || s.mode == a.mode) {
        let joints = sol.joints;
        shown += 1;
        if a.json {
            let mut out = Vec::new();
            analyse_into(model, a, &sol.pose, &joints, &mut out)?;
            json_solutions.extend(out);
        } else {
            println!(
                "== assembly mode {shown}: working mode {}",
                sol.mode.map_or("singular".to_string(), |m| m.to_string())
            );
            analyse(model, a, &sol.pose, &joints, false)?;
            println!();
        }
    }
    if shown == 0 {
        bail!(
            "no assembly mode of theta = ({:.4}, {:.4}, {:.4}) deg is in working mode {}",
            theta[0].to_degrees(),
            theta[1].to_degrees(),
            theta[2].to_degrees(),
            a.mode.map_or(String::new(), |m| m.to_string())
        );
    }
    if a.json {
        print_json(&serde_json::json!({"theta": theta, "solutions": json_solutions}))?;
    }
    Ok(())
}

fn analyse_into(
    model: &Model,
    a: &Args,
    pose: &Pose,
    joints: &JointConfiguration,
    out: &mut Vec<serde_json::Value>,
) -> Result<()> {
    let (x_dot, x_ddot, motion, measures) = compute(model, a, pose, joints)?;
    out.push(to_json(
        pose,
        joints,
        &x_dot,
        &x_ddot,
        motion.as_ref(),
        &measures,
    ));
    Ok(())
}

type Computed = (
    Vector3<f64>,
    Vector3<f64>,
    Option<Motion>,
    SingularityMeasures,
);

fn analyse(
    model: &Model,
    a: &Args,
    pose: &Pose,
    joints: &JointConfiguration,
    json: bool,
) -> Result<()> {
    let (x_dot, x_ddot, motion, measures) = compute(model, a, pose, joints)?;
    if json {
        print_json(&to_json(
            pose,
            joints,
            &x_dot,
            &x_ddot,
            motion.as_ref(),
            &measures,
        ))
    } else {
        print_table(pose, joints, &x_dot, &x_ddot, motion.as_ref(), &measures);
        Ok(())
    }
}

fn compute(model: &Model, a: &Args, pose: &Pose, joints: &JointConfiguration) -> Result<Computed> {
    let given = match (&a.rates, &a.theta_rates) {
        (Some(r), _) => {
            let r = parse_triple(r, "--rates")?;
            let acc = match &a.accels {
                Some(s) => parse_triple(s, "--accels")?,
                None => [0.0; 3],
            };
            RatesGiven::Task {
                x_dot: task_si(r),
                x_ddot: task_si(acc),
            }
        }
        (None, Some(t)) => {
            let td = Vector3::from(parse_triple(t, "--theta-rates")?.map(f64::to_radians));
            let tdd = match &a.theta_accels {
                Some(s) => Vector3::from(parse_triple(s, "--theta-accels")?.map(f64::to_radians)),
                None => Vector3::zeros(),
            };
            RatesGiven::Joint {
                theta_dot: td,
                theta_ddot: tdd,
            }
        }
        (None, None) => {
            bail!("give the task rates with --rates or the actuator rates with --theta-rates")
        }
    };
    let v = VelocityAnalysis::new(model, pose, joints, &given)?;
    Ok((v.x_dot, v.x_ddot, v.motion, v.measures))
}

/// (m/s, deg/s, deg/s)-type triple → SI vector.
fn task_si(v: [f64; 3]) -> Vector3<f64> {
    Vector3::new(v[0], v[1].to_radians(), v[2].to_radians())
}

fn arr(v: &Vector3<f64>) -> [f64; 3] {
    [v.x, v.y, v.z]
}

fn to_json(
    pose: &Pose,
    joints: &JointConfiguration,
    x_dot: &Vector3<f64>,
    x_ddot: &Vector3<f64>,
    motion: Option<&Motion>,
    m: &SingularityMeasures,
) -> serde_json::Value {
    let field = |f: fn(&Motion) -> Vector3<f64>| motion.map(|mo| arr(&f(mo)));
    json!({
        "mode": joints.mode.to_string(),
        "pose": pose_json(pose),
        "theta": joints.theta,
        "phi": joints.phi,
        "x_dot": arr(x_dot),
        "x_ddot": arr(x_ddot),
        "theta_dot": field(|mo| mo.theta_dot),
        "theta_ddot": field(|mo| mo.theta_ddot),
        "phi_dot": field(|mo| mo.phi_dot),
        "phi_ddot": field(|mo| mo.phi_ddot),
        "dependent_dot": field(|mo| mo.dependent_dot),
        "dependent_ddot": field(|mo| mo.dependent_ddot),
        "omega": field(|mo| mo.omega),
        "alpha": field(|mo| mo.alpha),
        "singularity": {"serial": m.serial, "serial_leg": m.serial_leg, "parallel": m.parallel},
    })
}

fn print_table(
    pose: &Pose,
    joints: &JointConfiguration,
    x_dot: &Vector3<f64>,
    x_ddot: &Vector3<f64>,
    motion: Option<&Motion>,
    m: &SingularityMeasures,
) {
    let deg = |v: Vector3<f64>| [v.x.to_degrees(), v.y.to_degrees(), v.z.to_degrees()];
    let task = |v: &Vector3<f64>| [v.x, v.y.to_degrees(), v.z.to_degrees()];
    println!("pose: {}   mode {}", pose_line(pose), joints.mode);
    println!(
        "{:<20} {:>32}   {:>32}   unit",
        "", "rate 1..3", "acceleration 1..3"
    );
    let row = |name: &str, r: [f64; 3], acc: [f64; 3], unit: &str| {
        println!(
            "{name:<20} {}   {}   {unit}",
            cols(&r, 10, 5),
            cols(&acc, 10, 5)
        );
    };
    row(
        "O7z, psi_x, psi_y",
        task(x_dot),
        task(x_ddot),
        "m/s, deg/s; m/s², deg/s²",
    );
    match motion {
        Some(mo) => {
            let per = "deg/s; deg/s²";
            row("theta_1..3", deg(mo.theta_dot), deg(mo.theta_ddot), per);
            row("phi_1..3", deg(mo.phi_dot), deg(mo.phi_ddot), per);
            row(
                "O7x, O7y, psi_z",
                task_last(&mo.dependent_dot),
                task_last(&mo.dependent_ddot),
                "m/s, deg/s; m/s², deg/s²",
            );
            row("omega, alpha (base)", deg(mo.omega), deg(mo.alpha), per);
        }
        None => println!(
            "(a leg is at a serial singularity: the other rates are not functions of the task rates here)"
        ),
    }
    println!(
        "singularity: serial {:.4} (leg {}), parallel {:.4}",
        m.serial, m.serial_leg, m.parallel
    );
    println!("{MEASURES_HELP}");
}

/// (m, m, rad)-type vector → (m, m, deg).
fn task_last(v: &Vector3<f64>) -> [f64; 3] {
    [v.x, v.y, v.z.to_degrees()]
}
