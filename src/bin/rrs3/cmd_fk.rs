//! `rrs3 fk`: forward kinematics, every real assembly mode of the active joint angles.

use anyhow::Result;
use rrs3::kinematics::forward::forward_kinematics;
use rrs3::report::drawing::assembly_modes_sheet;
use rrs3::Model;
use serde_json::json;

use crate::common::{cols, deg3, parse_triple, pose_json, print_json};

/// Arguments of `rrs3 fk`.
#[derive(clap::Args)]
#[command(
    after_help = "Examples:\n  rrs3 fk --theta -27.83,-32.40,-43.99\n  rrs3 fk --theta -27.83,-32.40,-43.99 --draw modes.svg   (all assembly modes on one sheet; .png for a bitmap)"
)]
pub struct Args {
    /// Active joint angles theta_1,theta_2,theta_3 (deg), comma-separated.
    #[arg(long, allow_hyphen_values = true, value_name = "T1,T2,T3")]
    pub theta: String,
    /// Print JSON in SI units instead of a table.
    #[arg(long)]
    pub json: bool,
    /// Also draw every assembly mode on one sheet, labelled with its pose (SVG, or PNG when
    /// the name ends in .png).
    #[arg(long, value_name = "FILE.svg")]
    pub draw: Option<std::path::PathBuf>,
}

pub fn run(model: &Model, a: Args) -> Result<()> {
    let theta = parse_triple(&a.theta, "--theta")?.map(f64::to_radians);
    if let Some(path) = &a.draw {
        let ext = path.extension().map(|e| e.to_string_lossy().to_lowercase());
        if !matches!(ext.as_deref(), Some("svg" | "png")) {
            anyhow::bail!(
                "--draw {}: the sheet is written as SVG or PNG; give a file name ending in .svg or .png",
                path.display()
            );
        }
    }
    let sols = forward_kinematics(model, &theta)?;
    if let Some(path) = &a.draw {
        let [t1, t2, t3] = deg3(theta);
        let title = format!("Assembly modes of theta = ({t1:.2}°, {t2:.2}°, {t3:.2}°)");
        let sheet = assembly_modes_sheet(model, &theta, &sols, &title);
        let png = path
            .extension()
            .is_some_and(|e| e.eq_ignore_ascii_case("png"));
        if png {
            sheet.save_png(path)?;
        } else {
            sheet.save_svg(path)?;
        }
        crate::say(&format!(
            "rrs3: drew {} assembly modes to {}",
            sols.len(),
            path.display()
        ));
    }
    if a.json {
        // A leg exactly stretched or folded has no mode: "mode" is then null.
        let list: Vec<_> = sols
            .iter()
            .map(|s| {
                json!({"pose": pose_json(&s.pose), "phi": s.joints.phi, "residual": s.residual,
                       "mode": s.mode.map(|m| m.to_string()),
                       "multiplicity": s.multiplicity, "singular": s.singular})
            })
            .collect();
        return print_json(&json!({"theta": theta, "solutions": list}));
    }
    let [t1, t2, t3] = deg3(theta);
    let multiple = sols.iter().filter(|s| s.multiplicity > 1).count();
    let note = if multiple > 0 {
        format!(
            " ({multiple} multiple, {} with multiplicity)",
            sols.iter().map(|s| s.multiplicity).sum::<usize>()
        )
    } else {
        String::new()
    };
    println!(
        "theta = ({t1:.4}, {t2:.4}, {t3:.4}) deg: {} assembly mode{}{note}",
        sols.len(),
        if sols.len() == 1 { "" } else { "s" }
    );
    // Multiplicity and the singular flag get their own columns only when some mode is
    // multiple or singular, so that the regular table stays as it was.
    let special = sols.iter().any(|s| s.multiplicity > 1 || s.singular);
    let extra = if special { "  mult  singular" } else { "" };
    println!(
        "{:>2} {:>32}   {:>29}   {:>29}  {:>9}  mode{extra}",
        "#", "O7 x, y, z (m)", "psi_x, psi_y, psi_z (deg)", "phi_1..3 (deg)", "residual"
    );
    for (k, s) in sols.iter().enumerate() {
        let psi = [s.pose.psi_x, s.pose.psi_y, s.pose.psi_z()];
        let mode = s.mode.map_or_else(|| "-".to_string(), |m| m.to_string());
        let last = if special {
            format!(
                "{mode:<4}  {:>4}  {}",
                s.multiplicity,
                if s.singular { "yes" } else { "no" }
            )
        } else {
            mode
        };
        println!(
            "{:>2} {}   {}   {}  {:>9.1e}  {last}",
            k + 1,
            cols(&[s.pose.o7.x, s.pose.o7.y, s.pose.o7.z], 10, 6),
            cols(&deg3(psi), 9, 4),
            cols(&deg3(s.joints.phi), 9, 4),
            s.residual,
        );
    }
    Ok(())
}
