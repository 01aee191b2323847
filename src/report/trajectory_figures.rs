//! The standard figures and tables of an analysed trajectory: platform pose, joint
//! displacements, actuator torques by both methods with their difference, the power
//! balance, and the actuator summary. Angles are plotted in degrees, everything else in SI.

use nalgebra::Vector3;

use super::html::Table;
use super::plot::{Figure, Panel, Series};
use crate::actuator::Actuator;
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

/// The torque–speed plane of each drive (joint side): the operating points (θ̇_i, τ_i) of the
/// trajectory over the drive's envelope — the peak-torque and maximum-speed box (solid) and
/// the rated (continuous) torque (dashed), where the section gives them.
pub fn torque_speed_figure(actuator: &Actuator, samples: &[Sample]) -> Figure {
    let mut fig = Figure::new("Drive operating points over the torque–speed envelope").columns(3);
    for i in 0..3 {
        let speed = column(samples, |s| s.theta[1][i]);
        let tau = column(samples, |s| s.tau_virtual_work[i]);
        let mut panel = Panel::new(&format!("drive {}", i + 1), "θ̇ (rad/s)", "τ (N·m)").with(
            Series::from_xy("operating points", &speed, &tau)
                .markers()
                .colour(0),
        );
        let peak_speed = speed.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        let peak_tau = tau.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        // The envelope box: ±peak torque by ±max speed; a missing side drawn just beyond the
        // operating points and not named.
        let w = actuator.max_speed.unwrap_or(1.1 * peak_speed);
        let h = actuator.peak_torque.unwrap_or(1.1 * peak_tau);
        let label = match (actuator.peak_torque, actuator.max_speed) {
            (Some(_), Some(_)) => Some("peak torque, max speed"),
            (Some(_), None) => Some("peak torque"),
            (None, Some(_)) => Some("max speed"),
            (None, None) => None,
        };
        if let Some(label) = label {
            let corners = vec![(-w, -h), (w, -h), (w, h), (-w, h), (-w, -h)];
            panel = panel.with(Series::new(label, corners).colour(3));
        }
        if let Some(r) = actuator.rated_torque {
            // ±rated torque as one dashed line: across at +r, down the speed edge, back at −r.
            let rated = vec![(-w, r), (w, r), (w, -r), (-w, -r)];
            panel = panel.with(Series::new("rated torque", rated).dashed().colour(2));
        }
        fig = fig.panel(panel);
    }
    fig
}

/// `drives.csv`: every sample's drive torques (joint side, N·m) and the motor side — torque
/// τ/N (N·m) and speed N θ̇ (rad/s): `t,tau1..3,motor_torque1..3,motor_speed1..3`.
pub fn drives_csv(actuator: &Actuator, samples: &[Sample]) -> String {
    let mut out = String::from(
        "t,tau1,tau2,tau3,motor_torque1,motor_torque2,motor_torque3,motor_speed1,motor_speed2,motor_speed3\n",
    );
    for s in samples {
        let tau = s.tau_virtual_work;
        let w = s.theta[1];
        out.push_str(&format!(
            "{},{},{},{},{},{},{},{},{},{}\n",
            s.t,
            tau[0],
            tau[1],
            tau[2],
            actuator.motor_torque(tau[0]),
            actuator.motor_torque(tau[1]),
            actuator.motor_torque(tau[2]),
            actuator.motor_speed(w[0]),
            actuator.motor_speed(w[1]),
            actuator.motor_speed(w[2])
        ));
    }
    out
}

/// The power balance Σ τ θ̇ + F·Ȯ7 = d/dt(T + V) along the trajectory: every term (the
/// actuators' power, the power F·Ȯ7 of the constant external force `force` (N, base frame)
/// at the platform centre, their sum, and the rate of change of the mechanical energy) and
/// the residual. With drives (`actuator`) the friction's dissipation
/// Σ (b θ̇_i + f_c sign(θ̇_i)) θ̇_i (W, ≥ 0) is a term of its own, and the supply balances
/// d/dt(T + V) (rotors included) plus the dissipation.
pub fn power_figure(
    samples: &[Sample],
    force: Vector3<f64>,
    actuator: Option<&Actuator>,
) -> Figure {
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
        .series("Σ τ·θ̇ + F·Ȯ7", &t, &supplied);
    let (power, residual_title) = match actuator {
        None => (
            power.dashed("d(T+V)/dt", &t, &column(samples, |s| s.energy_rate)),
            "Power-balance residual Σ τ·θ̇ + F·Ȯ7 − d(T+V)/dt",
        ),
        Some(drive) => {
            let friction = column(samples, |s| friction_power(drive, &s.theta[1]));
            let demand: Vec<f64> = samples
                .iter()
                .zip(&friction)
                .map(|(s, f)| s.energy_rate + f)
                .collect();
            (
                power
                    .series("Σ f(θ̇)·θ̇ (friction, dissipated)", &t, &friction)
                    .dashed("d(T+V)/dt + Σ f(θ̇)·θ̇", &t, &demand),
                "Power-balance residual Σ τ·θ̇ + F·Ȯ7 − d(T+V)/dt − Σ f(θ̇)·θ̇",
            )
        }
    };
    let residual = Panel::new(residual_title, "t (s)", "residual (W)").series(
        "residual",
        &t,
        &column(samples, |s| s.power_residual),
    );
    Figure::new("Power balance").panel(power).panel(residual)
}

/// Σ f(θ̇_i) θ̇_i (W): the power the drives' friction f(θ̇) = b θ̇ + f_c sign(θ̇) dissipates
/// at joint rates θ̇ (rad/s).
pub fn friction_power(drive: &Actuator, theta_dot: &Vector3<f64>) -> f64 {
    theta_dot
        .iter()
        .map(|&w| drive.friction_torque(w) * w)
        .sum()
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

    /// The default trajectory of `model` sampled at 50 Hz in mode ooo, its power figure with
    /// the model's drives, and the names of the power panel's curves.
    fn power_of(model: &Model) -> (Vec<Sample>, Figure, Vec<String>) {
        let samples =
            sample_trajectory(model, &Trajectory::default(), WorkingMode::OOO, 50.0).unwrap();
        let fig = power_figure(&samples, model.external_force(), model.actuator());
        let names = fig.panels()[0]
            .series_list()
            .iter()
            .map(|s| s.name().to_string())
            .collect();
        (samples, fig, names)
    }

    #[test]
    fn power_figure_plots_every_term_and_they_balance() {
        let (samples, fig, names) = power_of(&Model::default());
        let series = fig.panels()[0].series_list();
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

    /// With drives the friction's dissipation is its own curve, computed here independently
    /// from b θ̇ + f_c sign(θ̇) of the joint rates (peak 9.2 W), and the supply equals the
    /// energy rate plus the dissipation to 1e-9 of max(|d(T+V)/dt|, 1 W) at every sample.
    #[test]
    fn power_figure_with_drives_shows_the_friction_and_balances() {
        let drive = Actuator {
            gear_ratio: 100.0,
            rotor_inertia: 1.2e-4,
            viscous: 2.0,
            coulomb: 5.0,
            ..Actuator::default()
        };
        let model = Model::default().with_actuator(Some(drive)).unwrap();
        let (samples, fig, names) = power_of(&model);
        let series = fig.panels()[0].series_list();
        assert_eq!(
            names,
            [
                "Σ τ·θ̇ (actuators)",
                "F·Ȯ7 (external force)",
                "Σ τ·θ̇ + F·Ȯ7",
                "Σ f(θ̇)·θ̇ (friction, dissipated)",
                "d(T+V)/dt + Σ f(θ̇)·θ̇"
            ]
        );
        let mut worst = 0.0f64;
        let mut peak_friction = 0.0f64;
        for (k, s) in samples.iter().enumerate() {
            let w = s.theta[1];
            // b θ̇² + f_c |θ̇| per joint.
            let by_hand: f64 = w.iter().map(|&v| 2.0 * v * v + 5.0 * v.abs()).sum();
            let friction = series[3].points()[k].1;
            assert!((friction - by_hand).abs() <= 1e-12 * by_hand.abs().max(1.0));
            assert!(friction >= 0.0, "{friction}");
            peak_friction = peak_friction.max(friction);
            let (supplied, demand) = (series[2].points()[k].1, series[4].points()[k].1);
            worst = worst.max((supplied - demand).abs() / s.energy_rate.abs().max(1.0));
        }
        assert!(worst < 1e-9, "{worst}");
        assert!(peak_friction > 5.0, "{peak_friction}");
        // Without friction the curve is absent and the figure is the one above.
        let rigid = Model::default();
        let plain = power_figure(&samples, rigid.external_force(), rigid.actuator());
        assert_eq!(plain.panels()[0].series_list().len(), 4);
    }
}
