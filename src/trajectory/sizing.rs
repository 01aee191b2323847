//! Actuator sizing: each drive's operating points along an analysed trajectory against the
//! limits of the model's `[actuator]` section.
//!
//! Per drive i, over the samples (joint side, the drive torques τ_i of virtual work):
//!
//! - peak torque max |τ_i| (and when) against `peak_torque`;
//! - RMS torque √(∫ τ_i² dt / T) (trapezoidal, over the whole trajectory) against
//!   `rated_torque` (the continuous limit);
//! - peak speed max |θ̇_i| (and when) against `max_speed`.
//!
//! A ratio above 1 exceeds the limit. The verdict names every limit exceeded, by how much and
//! when; with none exceeded, the tightest limit and its margin. A limit the section does not
//! give is not checked.

use super::samples::{actuator_summary, Sample};
use crate::actuator::Actuator;

/// One quantity of a drive against its limit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LimitCheck {
    /// What is checked: `peak torque`, `RMS torque` or `peak speed`.
    pub name: &'static str,
    /// The operating value (N·m, or rad/s for the speed).
    pub value: f64,
    /// The limit (same unit), if the section gives it.
    pub limit: Option<f64>,
    /// When the value occurs (s); none for the RMS torque, which is over the whole run.
    pub at: Option<f64>,
}

impl LimitCheck {
    /// value / limit, if there is a limit.
    pub fn ratio(&self) -> Option<f64> {
        self.limit.map(|l| self.value / l)
    }
    /// Whether the value exceeds its limit.
    pub fn exceeded(&self) -> bool {
        self.ratio().is_some_and(|r| r > 1.0)
    }
    fn unit(&self) -> &'static str {
        if self.name == "peak speed" {
            "rad/s"
        } else {
            "N m"
        }
    }
    fn when(&self) -> String {
        match self.at {
            Some(t) => format!(" at t = {t:.3} s"),
            None => " over the trajectory".to_string(),
        }
    }
}

/// The sizing of one drive along a trajectory.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DriveSizing {
    /// Actuator number (1-based).
    pub actuator: usize,
    /// Peak torque against `peak_torque`, RMS torque against `rated_torque`, peak speed
    /// against `max_speed`, in this order.
    pub checks: [LimitCheck; 3],
}

impl DriveSizing {
    /// Whether any limit is exceeded.
    pub fn exceeded(&self) -> bool {
        self.checks.iter().any(LimitCheck::exceeded)
    }

    /// The one-line verdict: every limit exceeded with by how much and when, or the tightest
    /// limit and its margin, or that no limit is given.
    pub fn verdict(&self) -> String {
        let i = self.actuator;
        let over: Vec<String> = self
            .checks
            .iter()
            .filter(|c| c.exceeded())
            .map(|c| {
                format!(
                    "{} {} {} exceeds {} {} by {:.1} %{}",
                    c.name,
                    figure(c.value),
                    c.unit(),
                    figure(c.limit.unwrap_or(f64::NAN)),
                    c.unit(),
                    100.0 * (c.ratio().unwrap_or(f64::NAN) - 1.0),
                    c.when()
                )
            })
            .collect();
        if !over.is_empty() {
            return format!("drive {i}: TOO SMALL: {}", over.join("; "));
        }
        let tightest = self
            .checks
            .iter()
            .filter(|c| c.limit.is_some())
            .max_by(|a, b| {
                a.ratio()
                    .unwrap_or(0.0)
                    .total_cmp(&b.ratio().unwrap_or(0.0))
            });
        match tightest {
            None => format!("drive {i}: no limits given (peak_torque, rated_torque, max_speed)"),
            Some(c) => format!(
                "drive {i}: ok, tightest {} {} of {} {} ({:.1} % of the limit{})",
                c.name,
                figure(c.value),
                figure(c.limit.unwrap_or(f64::NAN)),
                c.unit(),
                100.0 * c.ratio().unwrap_or(f64::NAN),
                c.when()
            ),
        }
    }
}

/// A value or limit of a verdict: two decimals, or three significant digits below 0.1 (a
/// limit of 0.001 rad/s is not printed as 0.00).
fn figure(x: f64) -> String {
    if !x.is_finite() || x == 0.0 || x.abs() >= 0.1 {
        format!("{x:.2}")
    } else {
        let decimals = (2.0 - x.abs().log10().floor()).clamp(2.0, 17.0) as usize;
        format!("{x:.decimals$}")
    }
}

/// The sizing of the three drives of `actuator` along `samples` (module documentation).
pub fn drive_sizing(actuator: &Actuator, samples: &[Sample]) -> [DriveSizing; 3] {
    let summary = actuator_summary(samples);
    std::array::from_fn(|i| {
        // The first instant of the largest |f|.
        let time_of_max = |f: &dyn Fn(&Sample) -> f64| {
            let mut best: Option<(f64, f64)> = None;
            for s in samples {
                let v = f(s).abs();
                if best.is_none_or(|(b, _)| v > b) {
                    best = Some((v, s.t));
                }
            }
            best.map(|(_, t)| t)
        };
        DriveSizing {
            actuator: i + 1,
            checks: [
                LimitCheck {
                    name: "peak torque",
                    value: summary[i].peak_torque,
                    limit: actuator.peak_torque,
                    at: time_of_max(&|s| s.tau_virtual_work[i]),
                },
                LimitCheck {
                    name: "RMS torque",
                    value: summary[i].rms_torque,
                    limit: actuator.rated_torque,
                    at: None,
                },
                LimitCheck {
                    name: "peak speed",
                    value: summary[i].peak_speed,
                    limit: actuator.max_speed,
                    at: time_of_max(&|s| s.theta[1][i]),
                },
            ],
        }
    })
}

/// `sizing.csv`: one row per drive and quantity,
/// `actuator,quantity,value,limit,ratio,t` (N·m or rad/s; limit, ratio and t empty when
/// absent).
pub fn sizing_csv(sizing: &[DriveSizing; 3]) -> String {
    let mut out = String::from("actuator,quantity,value,limit,ratio,t\n");
    let opt = |v: Option<f64>| v.map_or(String::new(), |v| v.to_string());
    for d in sizing {
        for c in &d.checks {
            out.push_str(&format!(
                "{},{},{},{},{},{}\n",
                d.actuator,
                c.name.replace(' ', "_"),
                c.value,
                opt(c.limit),
                opt(c.ratio()),
                opt(c.at)
            ));
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector3;

    fn samples() -> Vec<Sample> {
        // τ_1 = 10 sin(2π t), θ̇_1 = 2 cos(2π t) over one period: peak 10 at t = 0.25,
        // RMS 10/√2, peak speed 2 at t = 0.
        (0..=1000)
            .map(|k| {
                let t = k as f64 / 1000.0;
                let w = 2.0 * std::f64::consts::PI * t;
                let mut s = Sample {
                    t,
                    ..Sample::default()
                };
                s.tau_virtual_work = Vector3::new(10.0 * w.sin(), 1.0, 0.0);
                s.theta[1] = Vector3::new(2.0 * w.cos(), 0.5, 0.0);
                s
            })
            .collect()
    }

    /// Verdict figures keep three significant digits below 0.1.
    #[test]
    fn small_limits_keep_their_digits() {
        assert_eq!(figure(8.0), "8.00");
        assert_eq!(figure(0.1), "0.10");
        assert_eq!(figure(0.001), "0.00100");
        assert_eq!(figure(0.0123), "0.0123");
        assert_eq!(figure(-0.05), "-0.0500");
        assert_eq!(figure(0.0), "0.00");
        assert_eq!(figure(f64::NAN), "NaN");
        let a = Actuator {
            max_speed: Some(0.001),
            ..Actuator::default()
        };
        let verdict = drive_sizing(&a, &samples())[0].verdict();
        assert!(
            verdict.starts_with("drive 1: TOO SMALL: peak speed 2.00 rad/s exceeds 0.00100 rad/s"),
            "{verdict}"
        );
    }

    #[test]
    fn operating_points_against_the_limits_and_the_verdicts() {
        let a = Actuator {
            peak_torque: Some(8.0),
            rated_torque: Some(7.5),
            max_speed: Some(4.0),
            ..Actuator::default()
        };
        let s = drive_sizing(&a, &samples());
        let [peak, rms, speed] = s[0].checks;
        assert!((peak.value - 10.0).abs() < 1e-9 && peak.at == Some(0.25));
        assert!(
            (rms.value - 10.0 / 2f64.sqrt()).abs() < 1e-4,
            "{}",
            rms.value
        );
        assert!((speed.value - 2.0).abs() < 1e-12 && speed.at == Some(0.0));
        assert!(peak.exceeded() && !rms.exceeded() && !speed.exceeded());
        assert_eq!(
            s[0].verdict(),
            "drive 1: TOO SMALL: peak torque 10.00 N m exceeds 8.00 N m by 25.0 % at t = 0.250 s"
        );
        assert_eq!(
            s[1].verdict(),
            "drive 2: ok, tightest RMS torque 1.00 of 7.50 N m (13.3 % of the limit over the trajectory)"
        );
        let none = drive_sizing(&Actuator::default(), &samples());
        assert!(none[0].verdict().contains("no limits given"));
        let csv = sizing_csv(&s);
        assert_eq!(csv.lines().count(), 10);
        assert!(csv.contains("\n1,peak_torque,"));
    }
}
