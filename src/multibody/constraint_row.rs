//! One scalar constraint equation with its first and second time derivatives.
//!
//! Every joint and driver of the module is built from a few scalar kinematic quantities of
//! two bodies, a *parent* p and a *child* c (either may be the ground, whose twist is zero).
//! For such a quantity Φ(q) a [`Row`] holds, at one configuration and velocity:
//!
//! ```text
//!   value  Φ
//!   jp, jc ∂Φ̇/∂(v_p, ω_p) and ∂Φ̇/∂(v_c, ω_c):   the row of the Jacobian J, so Φ̇ = jp·V_p + jc·V_c
//!   rate   Φ̇
//!   quad   Φ̈ − J·A  (the part of the second derivative that does not contain the accelerations:
//!          J̇ v; the acceleration equation is J a = −quad)
//! ```
//!
//! The building blocks (derived below) are the dot product of two body-fixed vectors and a
//! coordinate of a body-fixed point; [`Row::atan2`] and [`Row::asin`] compose rows by the chain
//! rule. All formulas are exact (not only on the constraint manifold).
//!
//! Kinematics of a body-fixed vector A = R s: Ȧ = ω × A, Ä = α × A + ω × (ω × A).
//! Of a body point P = r + A: Ṗ = v + ω × A, P̈ = a + α × A + ω × (ω × A).

use nalgebra::{Vector3, Vector6};

/// A scalar quantity of a parent/child pair with its derivative data (see the module docs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Row {
    /// Φ.
    pub value: f64,
    /// ∂Φ̇/∂(v_p, ω_p): coefficients of the parent's twist.
    pub jp: Vector6<f64>,
    /// ∂Φ̇/∂(v_c, ω_c): coefficients of the child's twist.
    pub jc: Vector6<f64>,
    /// Φ̇ at the current velocity.
    pub rate: f64,
    /// Φ̈ − (jp·A_p + jc·A_c): the velocity-dependent part of the second derivative.
    pub quad: f64,
}

/// The motion of one body at an instant, in the base frame: the ground has r = 0, R = 1 and
/// zero twist.
#[derive(Debug, Clone, Copy)]
pub struct BodyMotion {
    /// COM position (m).
    pub r: Vector3<f64>,
    /// Rotation body → base.
    pub rot: nalgebra::Matrix3<f64>,
    /// COM velocity (m/s).
    pub v: Vector3<f64>,
    /// Angular velocity (rad/s).
    pub w: Vector3<f64>,
}

impl BodyMotion {
    /// The ground: at rest in the base frame.
    pub fn ground() -> BodyMotion {
        BodyMotion {
            r: Vector3::zeros(),
            rot: nalgebra::Matrix3::identity(),
            v: Vector3::zeros(),
            w: Vector3::zeros(),
        }
    }
}

#[inline]
fn twist(lin: Vector3<f64>, ang: Vector3<f64>) -> Vector6<f64> {
    Vector6::new(lin.x, lin.y, lin.z, ang.x, ang.y, ang.z)
}

impl Row {
    /// Dot product Φ = A·B of a parent-fixed vector A and a child-fixed vector B (both given in
    /// the base frame at the current configuration).
    ///
    /// ```text
    ///   Φ̇ = (ω_p × A)·B + A·(ω_c × B) = ω_p·(A × B) − ω_c·(A × B)
    ///   Φ̈ = Ä·B + 2 Ȧ·Ḃ + A·B̈
    ///      = (α_p − α_c)·(A × B) + [ω_p×(ω_p×A)]·B + 2 (ω_p×A)·(ω_c×B) + A·[ω_c×(ω_c×B)]
    /// ```
    #[inline]
    pub fn dot(a: &Vector3<f64>, b: &Vector3<f64>, p: &BodyMotion, c: &BodyMotion) -> Row {
        let axb = a.cross(b);
        let wa = p.w.cross(a);
        let wb = c.w.cross(b);
        Row {
            value: a.dot(b),
            jp: twist(Vector3::zeros(), axb),
            jc: twist(Vector3::zeros(), -axb),
            rate: axb.dot(&(p.w - c.w)),
            quad: p.w.cross(&wa).dot(b) + 2.0 * wa.dot(&wb) + a.dot(&c.w.cross(&wb)),
        }
    }

    /// Component along a fixed unit direction e of the difference of two body points,
    /// Φ = e·(P_p − P_c), with P = r + A and A = R s the point's offset from the COM (base
    /// frame).
    ///
    /// ```text
    ///   Φ̇ = e·(v_p + ω_p × A_p) − e·(v_c + ω_c × A_c),   e·(ω × A) = ω·(A × e)
    ///   Φ̈ − J·acc = e·[ω_p×(ω_p×A_p)] − e·[ω_c×(ω_c×A_c)]
    /// ```
    #[inline]
    pub fn point_difference(
        e: &Vector3<f64>,
        a_p: &Vector3<f64>,
        p: &BodyMotion,
        a_c: &Vector3<f64>,
        c: &BodyMotion,
    ) -> Row {
        let pp = p.r + a_p;
        let pc = c.r + a_c;
        let vp = p.v + p.w.cross(a_p);
        let vc = c.v + c.w.cross(a_c);
        Row {
            value: e.dot(&(pp - pc)),
            jp: twist(*e, a_p.cross(e)),
            jc: twist(-e, -a_c.cross(e)),
            rate: e.dot(&(vp - vc)),
            quad: e.dot(&p.w.cross(&p.w.cross(a_p))) - e.dot(&c.w.cross(&c.w.cross(a_c))),
        }
    }

    /// θ = atan2(y, x) of two rows of the same parent/child pair, by the chain rule with
    /// ρ² = x² + y²:
    ///
    /// ```text
    ///   θ̇ = (x ẏ − y ẋ)/ρ²
    ///   θ̈ = (x ÿ − y ẍ)/ρ² − 2 (x ẏ − y ẋ)(x ẋ + y ẏ)/ρ⁴
    /// ```
    ///
    /// so the Jacobian row is (x J_y − y J_x)/ρ² and the quadratic part
    /// (x quad_y − y quad_x)/ρ² − 2 (x ẏ − y ẋ)(x ẋ + y ẏ)/ρ⁴.
    #[inline]
    pub fn atan2(y: &Row, x: &Row) -> Row {
        let rho2 = x.value * x.value + y.value * y.value;
        let (xv, yv) = (x.value / rho2, y.value / rho2);
        let cross = x.value * y.rate - y.value * x.rate;
        let along = x.value * x.rate + y.value * y.rate;
        Row {
            value: y.value.atan2(x.value),
            jp: y.jp * xv - x.jp * yv,
            jc: y.jc * xv - x.jc * yv,
            rate: cross / rho2,
            quad: y.quad * xv - x.quad * yv - 2.0 * cross * along / (rho2 * rho2),
        }
    }

    /// ψ = asin(d) of a row with |d| < 1, c = √(1 − d²):
    ///
    /// ```text
    ///   ψ̇ = ḋ / c,     ψ̈ = d̈ / c + d ḋ² / c³
    /// ```
    #[inline]
    pub fn asin(d: &Row) -> Row {
        let c = (1.0 - d.value * d.value).sqrt();
        Row {
            value: d.value.asin(),
            jp: d.jp / c,
            jc: d.jc / c,
            rate: d.rate / c,
            quad: d.quad / c + d.value * d.rate * d.rate / (c * c * c),
        }
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use nalgebra::{Matrix3, Rotation3};
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// A body moving with constant linear and "rotation-vector" acceleration from t = 0:
    /// r(t) = r + v t + ½ a t², R(t) = exp([ω t + ½ α t²]×) R. At t = 0 its angular velocity is
    /// ω and its angular acceleration α (d/dt of dexp(θ)θ̇ at θ = 0 is θ̈ + ½ θ̇ × θ̇ = θ̈).
    #[derive(Clone, Copy)]
    pub(crate) struct TestMotion {
        pub r: Vector3<f64>,
        pub rot: Matrix3<f64>,
        pub v: Vector3<f64>,
        pub w: Vector3<f64>,
        pub a: Vector3<f64>,
        pub alpha: Vector3<f64>,
    }

    impl TestMotion {
        pub fn random(rng: &mut ChaCha8Rng) -> TestMotion {
            let mut v3 = |s: f64| {
                Vector3::new(
                    rng.random_range(-s..s),
                    rng.random_range(-s..s),
                    rng.random_range(-s..s),
                )
            };
            let rot = Rotation3::from_scaled_axis(v3(3.0)).into_inner();
            TestMotion {
                r: v3(1.0),
                rot,
                v: v3(1.0),
                w: v3(2.0),
                a: v3(3.0),
                alpha: v3(3.0),
            }
        }
        /// Placement at time t (twist not needed for values).
        pub fn at(&self, t: f64) -> BodyMotion {
            let th = self.w * t + self.alpha * (0.5 * t * t);
            BodyMotion {
                r: self.r + self.v * t + self.a * (0.5 * t * t),
                rot: Rotation3::from_scaled_axis(th).into_inner() * self.rot,
                v: Vector3::zeros(),
                w: Vector3::zeros(),
            }
        }
        pub fn now(&self) -> BodyMotion {
            BodyMotion {
                r: self.r,
                rot: self.rot,
                v: self.v,
                w: self.w,
            }
        }
        pub fn acc(&self) -> Vector6<f64> {
            twist(self.a, self.alpha)
        }
        pub fn vel(&self) -> Vector6<f64> {
            twist(self.v, self.w)
        }
    }

    /// First and second derivatives at 0 by 8th-order central differences.
    pub(crate) fn derivatives(f: impl Fn(f64) -> f64, h: f64) -> (f64, f64) {
        let c1 = [4.0 / 5.0, -1.0 / 5.0, 4.0 / 105.0, -1.0 / 280.0];
        let c2 = [8.0 / 5.0, -1.0 / 5.0, 8.0 / 315.0, -1.0 / 560.0];
        let f0 = f(0.0);
        let (mut d1, mut d2) = (0.0, -205.0 / 72.0 * f0);
        for k in 0..4 {
            let t = (k + 1) as f64 * h;
            let (fp, fm) = (f(t), f(-t));
            d1 += c1[k] * (fp - fm);
            d2 += c2[k] * (fp + fm);
        }
        (d1 / h, d2 / (h * h))
    }

    fn check(row_at: impl Fn(&BodyMotion, &BodyMotion) -> Row, p: &TestMotion, c: &TestMotion) {
        let now = row_at(&p.now(), &c.now());
        let (d1, d2) = derivatives(|t| row_at(&p.at(t), &c.at(t)).value, 1e-3);
        let rate = now.jp.dot(&p.vel()) + now.jc.dot(&c.vel());
        let acc = now.jp.dot(&p.acc()) + now.jc.dot(&c.acc()) + now.quad;
        assert!((rate - now.rate).abs() < 1e-12 * (1.0 + rate.abs()));
        assert!((rate - d1).abs() < 1e-9 * (1.0 + d1.abs()), "{rate} {d1}");
        assert!((acc - d2).abs() < 1e-7 * (1.0 + d2.abs()), "{acc} {d2}");
    }

    #[test]
    fn rows_match_finite_differences() {
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        for _ in 0..50 {
            let p = TestMotion::random(&mut rng);
            let c = TestMotion::random(&mut rng);
            let sa = Vector3::new(0.3, -0.2, 0.5);
            let sb = Vector3::new(-0.1, 0.4, 0.2);
            let e = Vector3::new(0.36, 0.48, 0.8);
            check(|p, c| Row::dot(&(p.rot * sa), &(c.rot * sb), p, c), &p, &c);
            check(
                |p, c| Row::point_difference(&e, &(p.rot * sa), p, &(c.rot * sb), c),
                &p,
                &c,
            );
            // atan2 and asin of normalised-vector dot products (|d| < 1).
            check(
                |p, c| {
                    let y = Row::dot(&(p.rot * sa), &(c.rot * sb), p, c);
                    let x = Row::dot(&(p.rot * sb), &(c.rot * sa), p, c);
                    Row::atan2(&y, &x)
                },
                &p,
                &c,
            );
            check(
                |p, c| {
                    let d = Row::dot(&(p.rot * sa.normalize()), &(c.rot * sb.normalize()), p, c);
                    Row::asin(&d)
                },
                &p,
                &c,
            );
        }
    }
}
