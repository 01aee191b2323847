//! The `kind = "fourier"` trajectory: a finite Fourier series of the task coordinates in a
//! rest-to-rest path parameter (see the [module docs](super)).
//!
//! ```text
//!   x_j(t) = c_j + Σ_{k=1..K} [ a_jk sin(2πkσ) + b_jk cos(2πkσ) ],
//!   σ = s(τ),   τ = (t − t0)/S,   s(τ) = 35τ⁴ − 84τ⁵ + 70τ⁶ − 20τ⁷
//! ```
//!
//! The series is periodic in σ ∈ [0, 1], and σ runs from 0 to 1 along the septic rest-to-rest
//! blend of the waypoint kind, whose rate, acceleration and jerk are zero at both ends: so
//! ẋ = F′(σ) σ̇, ẍ = F″ σ̇² + F′ σ̈ and the jerk are exactly zero at t0 and t0 + S whatever the
//! coefficients (σ̇ = s′/S, σ̈ = s″/S², σ⃛ = s‴/S³ vanish there as products with a zero
//! factor), and the motion starts and ends at the same pose x(t0) = c + Σ_k b_k.

use nalgebra::Vector3;

use super::{septic, TrajectoryPoint};

/// Most harmonics of a Fourier trajectory.
pub const MAX_HARMONICS: usize = 64;

/// A Fourier trajectory: x(t) = c + Σ_k a_k sin(2πkσ) + b_k cos(2πkσ), σ = s((t − t0)/S).
/// Components are (O7z, ψx, ψy) in (m, rad, rad).
#[derive(Debug, Clone, PartialEq)]
pub struct FourierSeries {
    /// Start time t0 (s).
    pub start: f64,
    /// Duration S (s), > 0.
    pub duration: f64,
    /// Centre c (m, rad, rad).
    pub centre: Vector3<f64>,
    /// Sine coefficients a_k of harmonics k = 1..K (m, rad, rad).
    pub sin: Vec<Vector3<f64>>,
    /// Cosine coefficients b_k of harmonics k = 1..K (m, rad, rad).
    pub cos: Vec<Vector3<f64>>,
}

impl FourierSeries {
    /// The number K of harmonics.
    pub fn harmonics(&self) -> usize {
        self.sin.len()
    }

    /// F(σ) and its first three derivatives in σ.
    #[inline]
    fn series(&self, sigma: f64) -> [Vector3<f64>; 4] {
        let mut f = [
            self.centre,
            Vector3::zeros(),
            Vector3::zeros(),
            Vector3::zeros(),
        ];
        let two_pi = 2.0 * std::f64::consts::PI;
        for (k, (a, b)) in self.sin.iter().zip(&self.cos).enumerate() {
            let w = two_pi * (k + 1) as f64;
            let (s, c) = (w * sigma).sin_cos();
            f[0] += a * s + b * c;
            f[1] += (a * c - b * s) * w;
            f[2] -= (a * s + b * c) * (w * w);
            f[3] -= (a * c - b * s) * (w * w * w);
        }
        f
    }

    /// The pose at rest at both ends, x(t0) = x(t0 + S) = c + Σ_k b_k (m, rad, rad).
    pub fn rest_pose(&self) -> Vector3<f64> {
        self.series(0.0)[0]
    }

    /// x and its first three time derivatives at time `t` (s), τ = (t − t0)/S clamped to
    /// [0, 1] (at rest outside). No allocation.
    #[inline]
    pub fn eval(&self, t: f64) -> TrajectoryPoint {
        let inv = 1.0 / self.duration;
        let tau = ((t - self.start) * inv).clamp(0.0, 1.0);
        let [s, v, a, j] = septic(tau);
        // σ = 1 is σ = 0 of the periodic series: the end pose is exactly the start pose.
        let s = if s >= 1.0 { 0.0 } else { s };
        let (sd, sdd, sddd) = (v * inv, a * inv * inv, j * inv * inv * inv);
        let [f, f1, f2, f3] = self.series(s);
        TrajectoryPoint {
            t,
            x: f,
            x_dot: f1 * sd,
            x_ddot: f2 * (sd * sd) + f1 * sdd,
            x_jerk: f3 * (sd * sd * sd) + f2 * (3.0 * sd * sdd) + f1 * sddd,
        }
    }

    /// An upper bound of |ẋ_j| over the motion (m/s, rad/s): max s′ = 2.1875 at τ = ½ times
    /// Σ_k 2πk (|a_jk| + |b_jk|) / S.
    pub fn speed_bound(&self) -> Vector3<f64> {
        let mut b = Vector3::zeros();
        for (k, (a, c)) in self.sin.iter().zip(&self.cos).enumerate() {
            let w = 2.0 * std::f64::consts::PI * (k + 1) as f64;
            b += (a.abs() + c.abs()) * w;
        }
        b * (2.1875 / self.duration)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn series() -> FourierSeries {
        FourierSeries {
            start: 0.5,
            duration: 4.0,
            centre: Vector3::new(0.9, 0.01, -0.02),
            sin: vec![
                Vector3::new(0.02, 0.1, -0.05),
                Vector3::new(-0.01, 0.03, 0.07),
            ],
            cos: vec![
                Vector3::new(0.01, -0.04, 0.02),
                Vector3::new(0.005, 0.02, -0.03),
            ],
        }
    }

    /// The derivatives against central differences of the lower derivative.
    #[test]
    fn derivatives_match_finite_differences() {
        let f = series();
        let h = 1e-5;
        for &t in &[0.6, 1.3, 2.5, 3.9, 4.4] {
            let (m, p, c) = (f.eval(t - h), f.eval(t + h), f.eval(t));
            let rel = |a: Vector3<f64>, b: Vector3<f64>| (a - b).norm() / b.norm().max(1e-3);
            assert!(rel((p.x - m.x) / (2.0 * h), c.x_dot) < 1e-8, "t = {t}");
            assert!(
                rel((p.x_dot - m.x_dot) / (2.0 * h), c.x_ddot) < 1e-7,
                "t = {t}"
            );
            assert!(
                rel((p.x_ddot - m.x_ddot) / (2.0 * h), c.x_jerk) < 1e-6,
                "t = {t}"
            );
        }
    }

    #[test]
    fn rest_at_both_ends_exactly_and_the_speed_bound_holds() {
        let f = series();
        for t in [f.start, f.start + f.duration] {
            let p = f.eval(t);
            assert_eq!(p.x_dot, Vector3::zeros(), "t = {t}");
            assert_eq!(p.x_ddot, Vector3::zeros(), "t = {t}");
            assert_eq!(p.x_jerk, Vector3::zeros(), "t = {t}");
            assert_eq!(p.x, f.rest_pose());
        }
        let bound = f.speed_bound();
        let mut seen = Vector3::<f64>::zeros();
        for k in 0..=4000 {
            let v = f.eval(f.start + f.duration * k as f64 / 4000.0).x_dot;
            seen = seen.sup(&v.abs());
        }
        assert!((0..3).all(|j| seen[j] <= bound[j]) && seen.norm() > 0.1 * bound.norm());
    }
}
