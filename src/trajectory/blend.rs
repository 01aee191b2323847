//! The septic rest-to-rest blend between two waypoints (see the [module docs](super)).

/// s(τ), s'(τ), s''(τ), s'''(τ) of the septic rest-to-rest blend (module docs), τ clamped
/// to [0, 1]. Factored forms: s' = 140 τ³(1−τ)³, s'' = 420 τ²(1−τ)²(1−2τ),
/// s''' = 840 τ(1−τ)(1 − 5τ + 5τ²).
#[inline]
pub fn septic(tau: f64) -> [f64; 4] {
    let t = tau.clamp(0.0, 1.0);
    let u = 1.0 - t;
    let t2 = t * t;
    let tu = t * u;
    // s(τ) = 1 − s(1 − τ): evaluate the polynomial on τ ≤ ½ only, where its terms do not
    // cancel (at τ = 1 the expanded form sums 35 − 84 + 70 − 20 and loses ~6 bits).
    let s = if t <= 0.5 {
        t2 * t2 * (35.0 + t * (-84.0 + t * (70.0 - 20.0 * t)))
    } else {
        let u2 = u * u;
        1.0 - u2 * u2 * (35.0 + u * (-84.0 + u * (70.0 - 20.0 * u)))
    };
    let v = 140.0 * tu * tu * tu;
    let a = 420.0 * tu * tu * (1.0 - 2.0 * t);
    let j = 840.0 * tu * (1.0 - 5.0 * t + 5.0 * t2);
    [s, v, a, j]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn septic_boundary_values() {
        assert_eq!(septic(0.0), [0.0; 4]);
        let [s, v, a, j] = septic(1.0);
        assert!((s - 1.0).abs() < 1e-15 && v == 0.0 && a == 0.0 && j == 0.0);
        // Expanded polynomial against the factored derivatives at an interior point.
        let t: f64 = 0.3;
        let s_exp = 35.0 * t.powi(4) - 84.0 * t.powi(5) + 70.0 * t.powi(6) - 20.0 * t.powi(7);
        let j_exp = 840.0 * t - 5040.0 * t * t + 8400.0 * t.powi(3) - 4200.0 * t.powi(4);
        let [s, _, _, j] = septic(t);
        assert!((s - s_exp).abs() < 1e-15 && (j - j_exp).abs() < 1e-12);
        // Symmetry s(1 − τ) = 1 − s(τ).
        assert!((septic(0.7)[0] - (1.0 - septic(0.3)[0])).abs() < 1e-15);
    }
}
