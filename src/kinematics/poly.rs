//! Real polynomials of low degree in fixed-size arrays, and real-root isolation on an
//! interval by the derivative cascade.
//!
//! Coefficients are stored in ascending order, `c[j]` multiplying x^j. Nothing here allocates:
//! products are written into arrays whose size the caller fixes at compile time, and root
//! lists have a fixed capacity of [`MAX_DEGREE`].
//!
//! # Root isolation (the derivative cascade)
//!
//! Between two consecutive real roots of P' the polynomial P is strictly monotone, so each such
//! interval holds at most one root of P, and exactly one when P changes sign across it. The
//! roots of P' follow in the same way from those of P'', and so on down from the constant
//! P^(n). Going from P^(n−1) (linear) up to P, every level needs only sign tests and one
//! safeguarded Newton/bisection solve per sign change: no deflation, no eigenvalues, and no
//! root can be lost between two sign tests, since each interval is monotone by construction.
//!
//! The only failure of sign tests is a root of even multiplicity (P touches zero without
//! crossing), or two roots closer than the rounding error of P can separate. Those show up as
//! a local extremum of P (a root of P') where |P| is tiny compared with the rounding scale
//! Σ|c_j||x|^j; they are returned as *touching* candidates, for the caller to confirm on the
//! equations the polynomial came from. At the inner levels such points are kept as extra
//! split points, which never hides a root (splitting a monotone interval is harmless).

/// The largest degree handled by [`real_roots`].
pub const MAX_DEGREE: usize = 16;

/// |P(x)| ≤ `TOUCH_TOL`·Σ|c_j||x|^j at a local extremum marks a touching (double) root candidate.
pub const TOUCH_TOL: f64 = 1e-9;

/// A fixed-capacity, sorted list of real numbers (roots), allocation-free.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RootList {
    xs: [f64; MAX_DEGREE],
    len: usize,
}

impl Default for RootList {
    fn default() -> Self {
        RootList::new()
    }
}

impl RootList {
    /// An empty list.
    pub const fn new() -> RootList {
        RootList {
            xs: [0.0; MAX_DEGREE],
            len: 0,
        }
    }
    /// Appends x; beyond the capacity the value is dropped (a polynomial of degree ≤ 16 never
    /// has more roots, and a split point is only an optimisation hint).
    #[inline]
    pub fn push(&mut self, x: f64) {
        if self.len < MAX_DEGREE {
            self.xs[self.len] = x;
            self.len += 1;
        }
    }
    /// The values, in the order pushed (ascending for [`real_roots`]).
    #[inline]
    pub fn as_slice(&self) -> &[f64] {
        &self.xs[..self.len]
    }
    /// Number of values.
    #[inline]
    pub fn len(&self) -> usize {
        self.len
    }
    /// Whether the list is empty.
    #[inline]
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }
}

/// The product of two polynomials, c = a·b, with the output size fixed by the caller;
/// `C = A + B − 1` is checked at compile time.
#[inline]
pub fn mul<const A: usize, const B: usize, const C: usize>(a: &[f64; A], b: &[f64; B]) -> [f64; C] {
    let mut c = [0.0; C];
    mul_add(&mut c, a, b);
    c
}

/// acc += a·b, with `C = A + B − 1` checked at compile time.
#[inline]
pub fn mul_add<const A: usize, const B: usize, const C: usize>(
    acc: &mut [f64; C],
    a: &[f64; A],
    b: &[f64; B],
) {
    const { assert!(A + B == C + 1, "product size must be A + B - 1") };
    for (i, &ai) in a.iter().enumerate() {
        for (j, &bj) in b.iter().enumerate() {
            acc[i + j] += ai * bj;
        }
    }
}

/// acc −= a·b, with `C = A + B − 1` checked at compile time.
#[inline]
pub fn mul_sub<const A: usize, const B: usize, const C: usize>(
    acc: &mut [f64; C],
    a: &[f64; A],
    b: &[f64; B],
) {
    const { assert!(A + B == C + 1, "product size must be A + B - 1") };
    for (i, &ai) in a.iter().enumerate() {
        for (j, &bj) in b.iter().enumerate() {
            acc[i + j] -= ai * bj;
        }
    }
}

/// P(x) by Horner's rule.
#[inline]
pub fn eval(c: &[f64], x: f64) -> f64 {
    c.iter().rev().fold(0.0, |acc, &cj| acc * x + cj)
}

/// (P(x), P'(x)) by Horner's rule.
#[inline]
pub fn eval_with_derivative(c: &[f64], x: f64) -> (f64, f64) {
    let mut p = 0.0;
    let mut dp = 0.0;
    for &cj in c.iter().rev() {
        dp = dp * x + p;
        p = p * x + cj;
    }
    (p, dp)
}

/// Σ|c_j||x|^j: the scale of the rounding error of [`eval`] at x (and of P's size there).
#[inline]
pub fn eval_abs(c: &[f64], x: f64) -> f64 {
    let ax = x.abs();
    c.iter().rev().fold(0.0, |acc, &cj| acc * ax + cj.abs())
}

/// The degree of P: the index of the last non-zero coefficient; `None` for P ≡ 0.
pub fn degree(c: &[f64]) -> Option<usize> {
    c.iter().rposition(|&v| v != 0.0)
}

/// Binomial coefficients C(n, k) for n ≤ 16.
const fn binomials() -> [[f64; MAX_DEGREE + 1]; MAX_DEGREE + 1] {
    let mut t = [[0.0; MAX_DEGREE + 1]; MAX_DEGREE + 1];
    let mut n = 0;
    while n <= MAX_DEGREE {
        t[n][0] = 1.0;
        let mut k = 1;
        while k <= n {
            t[n][k] = t[n - 1][k - 1] + if k < n { t[n - 1][k] } else { 0.0 };
            k += 1;
        }
        n += 1;
    }
    t
}
const BINOM: [[f64; MAX_DEGREE + 1]; MAX_DEGREE + 1] = binomials();

/// The real roots of a polynomial on a closed interval.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Isolation {
    /// Roots where P changes sign or vanishes exactly, ascending, each to near machine precision.
    pub roots: RootList,
    /// Local extrema of P where |P| ≤ [`TOUCH_TOL`]·Σ|c_j||x|^j without a sign change: possible
    /// double roots (or pairs too close to separate), to be confirmed by the caller.
    pub touching: RootList,
    /// True when P is identically zero (every x is a root; nothing is listed).
    pub identically_zero: bool,
}

/// Safeguarded Newton iteration for the single root of a monotone P on [a, b] with
/// P(a)·P(b) < 0: each step keeps the bracket; a Newton step that leaves it, or that does not
/// halve the previous step, is replaced by bisection (as in `rtsafe`).
fn bracketed_root(c: &[f64], mut a: f64, mut b: f64, fa: f64, tol: f64) -> f64 {
    // Orient so that P(lo) < 0 < P(hi).
    if fa > 0.0 {
        std::mem::swap(&mut a, &mut b);
    }
    let (mut lo, mut hi) = (a, b);
    let mut x = 0.5 * (lo + hi);
    let mut dx_old = (hi - lo).abs();
    let mut dx = dx_old;
    for _ in 0..100 {
        let (f, df) = eval_with_derivative(c, x);
        if f == 0.0 {
            return x;
        }
        if f < 0.0 {
            lo = x;
        } else {
            hi = x;
        }
        let newton_ok = df != 0.0 && {
            let xn = x - f / df;
            (xn - lo) * (xn - hi) < 0.0 && (2.0 * f).abs() <= (dx_old * df).abs()
        };
        dx_old = dx;
        let xn = if newton_ok {
            dx = f / df;
            x - dx
        } else {
            dx = 0.5 * (hi - lo);
            lo + dx
        };
        if (xn - x).abs() <= tol * (1.0 + x.abs()) || (hi - lo).abs() <= tol {
            return xn;
        }
        x = xn;
    }
    x
}

/// Every real root of P = Σ c_j x^j (degree ≤ [`MAX_DEGREE`]) in [lo, hi], by the derivative
/// cascade described in the module documentation. Roots are accurate to a few ulps of x
/// when simple; touching candidates are reported separately.
pub fn real_roots(c: &[f64], lo: f64, hi: f64) -> Isolation {
    let mut out = Isolation::default();
    let Some(n) = degree(c) else {
        out.identically_zero = true;
        return out;
    };
    let n = n.min(MAX_DEGREE);
    if n == 0 {
        return out;
    }
    // crit: roots (and touching split points) of P^(k+1) strictly inside (lo, hi).
    let mut crit = RootList::new();
    let mut d = [0.0; MAX_DEGREE + 1];
    for k in (0..n).rev() {
        // P^(k)/k! = Σ_j C(j+k, k) c_{j+k} x^j, degree n − k.
        let m = n - k;
        for j in 0..=m {
            d[j] = BINOM[j + k][k] * c[j + k];
        }
        let d = &d[..=m];
        let tol = if k == 0 { 4e-16 } else { 1e-12 };
        let mut next = RootList::new();
        let np = crit.len() + 2;
        let point = |i: usize| -> f64 {
            if i == 0 {
                lo
            } else if i == np - 1 {
                hi
            } else {
                crit.as_slice()[i - 1]
            }
        };
        let mut xs = [0.0; MAX_DEGREE + 2];
        let mut vs = [0.0; MAX_DEGREE + 2];
        for i in 0..np {
            xs[i] = point(i);
            vs[i] = eval(d, xs[i]);
        }
        for i in 0..np {
            let (x, v) = (xs[i], vs[i]);
            let interior = i > 0 && i < np - 1;
            if v == 0.0 {
                if k == 0 {
                    out.roots.push(x);
                } else if interior {
                    next.push(x);
                }
            } else if interior
                && vs[i - 1] * v > 0.0
                && v * vs[i + 1] > 0.0
                && v.abs() <= TOUCH_TOL * eval_abs(d, x)
            {
                // A local extremum of P^(k) that nearly touches zero.
                if k == 0 {
                    out.touching.push(x);
                } else {
                    next.push(x);
                }
            }
            if i + 1 < np && v * vs[i + 1] < 0.0 {
                let r = bracketed_root(d, x, xs[i + 1], v, tol);
                if k == 0 {
                    out.roots.push(r);
                } else if r > lo && r < hi {
                    next.push(r);
                }
            }
        }
        crit = next;
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// Coefficients of Π (x − r_k) · Π (x² − 2 u_k x + u_k² + v_k²) (ascending).
    fn from_roots(real: &[f64], complex: &[(f64, f64)]) -> Vec<f64> {
        let mut c = vec![1.0];
        let mul_by = |c: &Vec<f64>, f: &[f64]| {
            let mut out = vec![0.0; c.len() + f.len() - 1];
            for (i, a) in c.iter().enumerate() {
                for (j, b) in f.iter().enumerate() {
                    out[i + j] += a * b;
                }
            }
            out
        };
        for &r in real {
            c = mul_by(&c, &[-r, 1.0]);
        }
        for &(u, v) in complex {
            c = mul_by(&c, &[u * u + v * v, -2.0 * u, 1.0]);
        }
        c
    }

    #[test]
    fn products_and_horner() {
        let a = [1.0, 2.0, 3.0];
        let b = [-1.0, 0.5];
        let c: [f64; 4] = mul(&a, &b);
        assert_eq!(c, [-1.0, -1.5, -2.0, 1.5]);
        let mut acc = c;
        mul_sub(&mut acc, &a, &b);
        assert_eq!(acc, [0.0; 4]);
        for x in [-2.0, -0.3, 0.0, 1.7] {
            let want = eval(&a, x) * eval(&b, x);
            assert!((eval(&c, x) - want).abs() < 1e-14);
            let (p, dp) = eval_with_derivative(&c, x);
            assert_eq!(p, eval(&c, x));
            let h = 1e-6;
            let fd = (eval(&c, x + h) - eval(&c, x - h)) / (2.0 * h);
            assert!((dp - fd).abs() < 1e-8, "{dp} {fd}");
        }
        assert_eq!(degree(&[1.0, 0.0, 2.0, 0.0]), Some(2));
        assert_eq!(degree(&[0.0, 0.0]), None);
        assert_eq!(BINOM[16][8], 12870.0);
    }

    #[test]
    fn random_products_of_known_roots() {
        // Degree-16 products of r real roots in [−1.2, 1.2] and (16 − r)/2 complex pairs; every
        // real root inside [−1, 1] must be found exactly once, and nothing else.
        let mut rng = ChaCha8Rng::seed_from_u64(16);
        let mut cases = 0;
        for _ in 0..3000 {
            let nreal = 2 * rng.random_range(0..=8usize);
            let mut real: Vec<f64> = (0..nreal).map(|_| rng.random_range(-1.2..1.2)).collect();
            real.sort_by(f64::total_cmp);
            // Keep roots separated by at least 1e-3 and away from the interval ends by 1e-6,
            // so that the expected count is unambiguous.
            let sep_ok = real.windows(2).all(|w| w[1] - w[0] > 1e-3)
                && real.iter().all(|r| (r.abs() - 1.0).abs() > 1e-6);
            if !sep_ok {
                continue;
            }
            let complex: Vec<(f64, f64)> = (0..(16 - nreal) / 2)
                .map(|_| (rng.random_range(-1.5..1.5), rng.random_range(1e-2..1.0)))
                .collect();
            let scale = rng.random_range(-3.0..3.0f64).exp();
            let c: Vec<f64> = from_roots(&real, &complex)
                .iter()
                .map(|v| v * scale)
                .collect();
            let iso = real_roots(&c, -1.0, 1.0);
            let want: Vec<f64> = real.iter().copied().filter(|r| r.abs() <= 1.0).collect();
            assert_eq!(
                iso.roots.len(),
                want.len(),
                "roots {:?} want {want:?} complex {complex:?}",
                iso.roots.as_slice()
            );
            for (g, w) in iso.roots.as_slice().iter().zip(&want) {
                // Forward error (limited by the rounding of the product's coefficients for
                // clustered roots) and backward error (a root of the computed polynomial).
                // The condition number of a simple root bounds the forward error.
                let cond = eval_abs(&c, *w) / eval_with_derivative(&c, *w).1.abs();
                assert!((g - w).abs() < 1e-14 + 1e3 * f64::EPSILON * cond, "{g} vs {w}");
                assert!(eval(&c, *g).abs() <= 1e-13 * eval_abs(&c, *g), "{g}");
            }
            cases += 1;
        }
        assert!(cases > 1000, "{cases}");
    }

    #[test]
    fn double_and_close_roots() {
        // A double root at 0.3: found exactly (P vanishes there) or as a touching candidate.
        let c = from_roots(&[0.3, 0.3, -0.5], &[(0.1, 0.5), (2.0, 0.1)]);
        let iso = real_roots(&c, -1.0, 1.0);
        let near: Vec<f64> = iso
            .roots
            .as_slice()
            .iter()
            .chain(iso.touching.as_slice())
            .copied()
            .filter(|x| (x - 0.3).abs() < 1e-6)
            .collect();
        assert!(!near.is_empty(), "{iso:?}");
        assert!(iso.roots.as_slice().iter().any(|x| (x + 0.5).abs() < 1e-12));
        // Two roots 1e-6 apart are still separated.
        let c = from_roots(&[0.2, 0.2 + 1e-6, 0.9], &[(0.0, 1.0)]);
        let iso = real_roots(&c, -1.0, 1.0);
        assert_eq!(iso.roots.len(), 3, "{iso:?}");
        assert!((iso.roots.as_slice()[1] - (0.2 + 1e-6)).abs() < 1e-10);
        // A complex pair 1e-7 off the axis is a touching candidate, not a root.
        let c = from_roots(&[-0.7], &[(0.4, 1e-7), (0.0, 2.0)]);
        let iso = real_roots(&c, -1.0, 1.0);
        assert_eq!(iso.roots.len(), 1);
        assert_eq!(iso.touching.len(), 1);
        assert!((iso.touching.as_slice()[0] - 0.4).abs() < 1e-6);
    }

    #[test]
    fn roots_at_the_ends_and_degenerate_input() {
        let c = from_roots(&[-1.0, 1.0, 0.0], &[]);
        let iso = real_roots(&c, -1.0, 1.0);
        assert_eq!(iso.roots.as_slice(), &[-1.0, 0.0, 1.0]);
        assert!(real_roots(&[0.0; 5], -1.0, 1.0).identically_zero);
        assert!(real_roots(&[2.0, 0.0, 0.0], -1.0, 1.0).roots.is_empty());
        // Trailing zero coefficients (a degree drop) do not create roots.
        let iso = real_roots(&[0.5, 1.0, 0.0, 0.0], -1.0, 1.0);
        assert_eq!(iso.roots.as_slice(), &[-0.5]);
    }
}
