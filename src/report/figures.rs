//! The standard figures and tables of an analysed trajectory: platform pose, joint
//! displacements, actuator torques by both methods with their difference, the power
//! balance, and the actuator summary. Angles are plotted in degrees, everything else in SI.

use nalgebra::Vector3;

use super::html::Table;
use super::plot::{Figure, Panel, Series};
use crate::trajectory::samples::{actuator_summary, Sample};

fn column(samples: &[Sample], f: impl Fn(&Sample) -> f64) -> Vec<f64> {
    samples.iter().map(f).collect()
}

fn times(samples: &[Sample]) -> Vec<f64> {
    column(samples, |s| s.t)
}

/// The platform trajectory: all six pose coordinates (positions in m, angles in degrees).
pub fn platform_figure(samples: &[Sample]) -> Figure {
    let t = times(samples);
    let pos = Panel::new("Platform centre O7", "t (s)", "position (m)")
        .series("O7x", &t, &column(samples, |s| s.dependent[0].x))
        .series("O7y", &t, &column(samples, |s| s.dependent[0].y))
        .series("O7z", &t, &column(samples, |s| s.x[0].x));
    let ang = Panel::new(
        "Platform orientation R = X(ψx)·Y(ψy)·Z(ψz)",
        "t (s)",
        "angle (°)",
    )
    .series("ψx", &t, &column(samples, |s| s.x[0].y.to_degrees()))
    .series("ψy", &t, &column(samples, |s| s.x[0].z.to_degrees()))
    .series(
        "ψz",
        &t,
        &column(samples, |s| s.dependent[0].z.to_degrees()),
    );
    Figure::new("Platform trajectory").panel(pos).panel(ang)
}

/// Active joint displacements θ_i and rates θ̇_i (degrees, degrees per second).
pub fn joints_figure(samples: &[Sample]) -> Figure {
    let t = times(samples);
    let mut angle = Panel::new("Active joint angles", "t (s)", "θ (°)");
    let mut rate = Panel::new("Active joint rates", "t (s)", "dθ/dt (°/s)");
    for i in 0..3 {
        angle = angle.series(
            &format!("θ{}", i + 1),
            &t,
            &column(samples, |s| s.theta[0][i].to_degrees()),
        );
        rate = rate.series(
            &format!("θ̇{}", i + 1),
            &t,
            &column(samples, |s| s.theta[1][i].to_degrees()),
        );
    }
    Figure::new("Active joint displacements")
        .panel(angle)
        .panel(rate)
}

/// Actuator torques by virtual work (solid) and Lagrange (dashed, overlaid), and their
/// difference on its own axis.
pub fn torques_figure(samples: &[Sample]) -> Figure {
    let t = times(samples);
    let mut tau = Panel::new("Actuator torques", "t (s)", "τ (N·m)");
    let mut diff = Panel::new("Lagrange − virtual work", "t (s)", "Δτ (N·m)");
    for i in 0..3 {
        let vw = column(samples, |s| s.tau_virtual_work[i]);
        let lg = column(samples, |s| s.tau_lagrange[i]);
        let d: Vec<f64> = vw.iter().zip(&lg).map(|(a, b)| b - a).collect();
        tau = tau
            .with(Series::from_xy(&format!("τ{} virtual work", i + 1), &t, &vw).colour(i))
            .with(
                Series::from_xy(&format!("τ{} Lagrange", i + 1), &t, &lg)
                    .colour(i)
                    .dashed(),
            );
        diff = diff.with(Series::from_xy(&format!("Δτ{}", i + 1), &t, &d).colour(i));
    }
    Figure::new("Actuator torques by two methods")
        .panel(tau)
        .panel(diff)
}

/// The power balance Σ τ θ̇ + F·Ȯ7 = d/dt(T + V) along the trajectory: every term (the
/// actuators' power, the power F·Ȯ7 of the constant external force `force` (N, base frame)
/// at the platform centre, their sum, and the rate of change of the mechanical energy) and
/// the residual.
pub fn power_figure(samples: &[Sample], force: Vector3<f64>) -> Figure {
    let t = times(samples);
    // F·Ȯ7 from the platform centre's velocity (Ȯ7x, Ȯ7y from the dependent rates, Ȯ7z
    // the task rate), independently of the residual.
    let external = column(samples, |s| {
        force.dot(&Vector3::new(s.dependent[1].x, s.dependent[1].y, s.x[1].x))
    });
    let actuators = column(samples, |s| s.actuator_power);
    let supplied: Vec<f64> = actuators
        .iter()
        .zip(&external)
        .map(|(a, e)| a + e)
        .collect();
    let power = Panel::new("Power", "t (s)", "P (W)")
        .series("Σ τ·θ̇ (actuators)", &t, &actuators)
        .series("F·Ȯ7 (external force)", &t, &external)
        .series("Σ τ·θ̇ + F·Ȯ7", &t, &supplied)
        .dashed("d(T+V)/dt", &t, &column(samples, |s| s.energy_rate));
    let residual = Panel::new(
        "Power-balance residual Σ τ·θ̇ + F·Ȯ7 − d(T+V)/dt",
        "t (s)",
        "residual (W)",
    )
    .series("residual", &t, &column(samples, |s| s.power_residual));
    Figure::new("Power balance").panel(power).panel(residual)
}

/// The singularity measures along the trajectory (1 = far, 0 = singular).
pub fn singularity_figure(samples: &[Sample]) -> Figure {
    let t = times(samples);
    let p = Panel::new(
        "Closeness to singularities (1 far, 0 singular)",
        "t (s)",
        "measure (–)",
    )
    .series(
        "serial (legs)",
        &t,
        &column(samples, |s| s.singularity.serial),
    )
    .series(
        "parallel (platform)",
        &t,
        &column(samples, |s| s.singularity.parallel),
    )
    .y_range(0.0, 1.0);
    Figure::new("Singularity measures").panel(p)
}

/// The actuator summary: peak and RMS torque, peak speed and peak power per actuator.
pub fn actuator_table(samples: &[Sample]) -> Table {
    let mut table = Table::new(&[
        "actuator",
        "peak |τ| (N·m)",
        "RMS τ (N·m)",
        "peak |θ̇| (°/s)",
        "peak |τ·θ̇| (W)",
    ])
    .caption("Actuator summary over the trajectory (virtual-work torques)");
    for (i, a) in actuator_summary(samples).iter().enumerate() {
        table.push_row(&[
            format!("{}", i + 1),
            format!("{:.2}", a.peak_torque),
            format!("{:.2}", a.rms_torque),
            format!("{:.2}", a.peak_speed.to_degrees()),
            format!("{:.2}", a.peak_power),
        ]);
    }
    table
}

/// The actuator summary as CSV text (SI: N·m, rad/s, W).
pub fn actuator_csv(samples: &[Sample]) -> String {
    let mut out = String::from("actuator,peak_torque,rms_torque,peak_speed,peak_power\n");
    for (i, a) in actuator_summary(samples).iter().enumerate() {
        out.push_str(&format!(
            "{},{},{},{},{}\n",
            i + 1,
            a.peak_torque,
            a.rms_torque,
            a.peak_speed,
            a.peak_power
        ));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kinematics::inverse::WorkingMode;
    use crate::trajectory::samples::sample_trajectory;
    use crate::trajectory::Trajectory;
    use crate::Model;

    #[test]
    fn power_figure_plots_every_term_and_they_balance() {
        let model = Model::default();
        let samples =
            sample_trajectory(&model, &Trajectory::default(), WorkingMode::OOO, 50.0).unwrap();
        let fig = power_figure(&samples, model.external_force());
        let series = fig.panels()[0].series_list();
        let names: Vec<&str> = series.iter().map(|s| s.name()).collect();
        assert_eq!(
            names,
            [
                "Σ τ·θ̇ (actuators)",
                "F·Ȯ7 (external force)",
                "Σ τ·θ̇ + F·Ȯ7",
                "d(T+V)/dt"
            ]
        );
        // The plotted supply equals the energy rate (the residual is round-off), and the
        // external force's power is not negligible (it is what made the old figure look off).
        let mut worst = 0.0f64;
        let mut peak_external = 0.0f64;
        for k in 0..samples.len() {
            let supplied = series[2].points()[k].1;
            let energy = series[3].points()[k].1;
            worst = worst.max((supplied - energy).abs());
            peak_external = peak_external.max(series[1].points()[k].1.abs());
        }
        assert!(worst < 1e-9, "{worst}");
        assert!(peak_external > 10.0, "{peak_external}");
        assert_eq!(fig.panels()[1].series_list()[0].name(), "residual");
    }
}
