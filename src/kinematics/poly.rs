//! Real polynomials of low degree in fixed-size arrays, and real-root isolation on an
//! interval by the derivative cascade.
//!
//! Coefficients are stored in ascending order, `c[j]` multiplying x^j. Nothing here allocates:
//! products are written into arrays whose size the caller fixes at compile time, and root
//! lists have a fixed capacity of [`MAX_DEGREE`].
//!
//! # Root isolation by Bernstein subdivision ([`real_roots`], the hot path)
//!
//! On an interval [a, a + w], P(a + w u) = Σ_i b_i B_i(u) with the Bernstein polynomials
//! B_i(u) = C(n, i) u^i (1 − u)^(n−i), u ∈ [0, 1]. Two facts make the coefficients b_i a
//! certificate:
//! - convex hull: P on the interval lies between min b_i and max b_i (the B_i are ≥ 0 and sum
//!   to 1), so if every b_i has the same sign and |b_i| exceeds the rounding scale, P has no
//!   root there and does not even come close to touching zero;
//! - Descartes' rule in the Bernstein basis: the number of roots in the open interval is at
//!   most the number V of sign changes of (b_0, …, b_n), and has its parity; V = 1 with
//!   P(a)·P(a + w) < 0 means exactly one root.
//!
//! Anything else is split at the midpoint by de Casteljau's algorithm (averages only, hence
//! numerically benign), until each piece is discarded, holds exactly one root (then found by
//! safeguarded Newton from the crossing of the control polygon), or is narrower than a
//! resolution limit: a near-double root, a cluster, or a near miss of the axis, returned as a
//! *touching* candidate for the caller to confirm on the equations the polynomial came from.
//! To start from exact Bernstein coefficients, an interval containing 0 is split there, so
//! that the conversion from the power basis on [0, w] is a scaling followed by a sum of
//! positive multiples (no Taylor shift, no cancellation beyond that of P itself).
//!
//! # The derivative cascade ([`real_roots_cascade`], a cross-check)
//!
//! Between two consecutive real roots of P' the polynomial P is strictly monotone, so each such
//! interval holds at most one root of P, and exactly one when P changes sign across it. The
//! roots of P' follow in the same way from those of P'', and so on down from the constant
//! P^(n). Going from P^(n−1) (linear) up to P, every level needs only sign tests and one
//! safeguarded Newton/bisection solve per sign change: no deflation, no eigenvalues, and no
//! root can be lost between two sign tests, since each interval is monotone by construction.
//! Local extrema of P where |P| is tiny compared with the rounding scale Σ|c_j||x|^j are
//! returned as touching candidates; at the inner levels such points are kept as extra split
//! points, which never hides a root (splitting a monotone interval is harmless). It is exact in
//! principle but solves O(n²) small root problems, several times slower than the subdivision,
//! and is kept as an independent cross-check.

use wide::f64x2;

/// The largest degree handled by [`real_roots`].
pub const MAX_DEGREE: usize = 16;

/// |P(x)| ≤ `TOUCH_TOL`·Σ|c_j||x|^j at a local extremum marks a touching (double) root candidate.
pub(crate) const TOUCH_TOL: f64 = 1e-9;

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
    /// Reverses the order of the values in place.
    #[inline]
    fn reverse(&mut self) {
        self.xs[..self.len].reverse();
    }
    /// Inserts x before position `at` ≤ len; at full capacity the last value is dropped (as
    /// [`RootList::push`] drops x).
    #[inline]
    fn insert(&mut self, at: usize, x: f64) {
        let end = (self.len + 1).min(MAX_DEGREE);
        if at >= end {
            return;
        }
        self.xs.copy_within(at..end - 1, at + 1);
        self.xs[at] = x;
        self.len = end;
    }
    /// Keeps each value x for which `distinct(x, last)` holds against the last value kept
    /// before it (the first value always), dropping the others.
    #[inline]
    fn keep_distinct(&mut self, distinct: impl Fn(f64, f64) -> bool) {
        let mut kept = 0;
        for i in 0..self.len {
            let x = self.xs[i];
            if kept == 0 || distinct(x, self.xs[kept - 1]) {
                self.xs[kept] = x;
                kept += 1;
            }
        }
        self.len = kept;
    }
}

/// The product of two polynomials, c = a·b, with the output size fixed by the caller;
/// `C = A + B − 1` is checked at compile time.
#[inline]
pub(crate) fn mul<const A: usize, const B: usize, const C: usize>(
    a: &[f64; A],
    b: &[f64; B],
) -> [f64; C] {
    let mut c = [0.0; C];
    mul_add(&mut c, a, b);
    c
}

/// acc += a·b, with `C = A + B − 1` checked at compile time.
#[inline]
pub(crate) fn mul_add<const A: usize, const B: usize, const C: usize>(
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

/// [`mul_add`] in two lanes: for each a_i in turn, acc[i + j] += a_i·b_j over pairs of j
/// (then the last j alone when B is odd). Each acc[k] receives the same products a_i·b_j
/// (rounded, then added) in the same order of i as in [`mul_add`], so its bits are the same
/// (a unit test compares them).
#[inline(always)]
pub(crate) fn mul_add_lanes<const A: usize, const B: usize, const C: usize>(
    acc: &mut [f64; C],
    a: &[f64; A],
    b: &[f64; B],
) {
    const { assert!(A + B == C + 1, "product size must be A + B - 1") };
    for (i, &ai) in a.iter().enumerate() {
        let s = f64x2::splat(ai);
        let mut j = 0;
        while j + 2 <= B {
            let x = f64x2::new([acc[i + j], acc[i + j + 1]]);
            let y = f64x2::new([b[j], b[j + 1]]);
            let [r0, r1] = (x + s * y).to_array();
            acc[i + j] = r0;
            acc[i + j + 1] = r1;
            j += 2;
        }
        if j < B {
            acc[i + j] += ai * b[j];
        }
    }
}

/// acc −= a·b, with `C = A + B − 1` checked at compile time.
#[inline]
pub(crate) fn mul_sub<const A: usize, const B: usize, const C: usize>(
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

/// P(x) for exactly 17 coefficients by Estrin's scheme: pairs c_2k + c_2k+1·x, then pairs of
/// those with x², x⁴, x⁸. Its dependency chain is 5 multiply-adds long instead of Horner's 16,
/// which is what the root polisher of [`real_roots`] waits on. The polisher runs it on P and P′
/// in the two lanes of [`eval17_with_derivative`]; this scalar form is its reference.
#[cfg(test)]
#[inline]
fn eval17(c: &[f64; 17], x: f64) -> f64 {
    let x2 = x * x;
    let x4 = x2 * x2;
    let x8 = x4 * x4;
    let q0 = (c[0] + c[1] * x) + (c[2] + c[3] * x) * x2;
    let q1 = (c[4] + c[5] * x) + (c[6] + c[7] * x) * x2;
    let q2 = (c[8] + c[9] * x) + (c[10] + c[11] * x) * x2;
    let q3 = (c[12] + c[13] * x) + (c[14] + c[15] * x) * x2;
    (q0 + q1 * x4) + ((q2 + q3 * x4) + c[16] * x8) * x8
}

/// P(x) for exactly 16 coefficients by Estrin's scheme (see [`eval17`]).
#[cfg(test)]
#[inline]
fn eval16(c: &[f64; 16], x: f64) -> f64 {
    let x2 = x * x;
    let x4 = x2 * x2;
    let x8 = x4 * x4;
    let q0 = (c[0] + c[1] * x) + (c[2] + c[3] * x) * x2;
    let q1 = (c[4] + c[5] * x) + (c[6] + c[7] * x) * x2;
    let q2 = (c[8] + c[9] * x) + (c[10] + c[11] * x) * x2;
    let q3 = (c[12] + c[13] * x) + (c[14] + c[15] * x) * x2;
    (q0 + q1 * x4) + (q2 + q3 * x4) * x8
}

/// The coefficients of P′ (same length, last one zero).
fn derivative(c: &Coeffs) -> Coeffs {
    let mut d = [0.0; MAX_DEGREE + 1];
    for j in 0..MAX_DEGREE {
        d[j] = (j + 1) as f64 * c[j + 1];
    }
    d
}

/// The degree of P: the index of the last non-zero coefficient; `None` for P ≡ 0.
pub(crate) fn degree(c: &[f64]) -> Option<usize> {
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
    /// Number of Bernstein pieces examined (a cost measure; 0 for the cascade).
    pub pieces: usize,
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
pub(crate) fn real_roots_cascade(c: &[f64], lo: f64, hi: f64) -> Isolation {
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

/// C(i, j) / C(n, j) for j ≤ i ≤ n = [`MAX_DEGREE`], stored by columns (`t[j][i]`, zero for
/// i < j): b_i = Σ_j C(i, j)/C(n, j) q_j converts the power coefficients q of P(w u) to its
/// Bernstein coefficients on u ∈ [0, 1].
const fn power_to_bernstein() -> [[f64; MAX_DEGREE + 1]; MAX_DEGREE + 1] {
    let mut t = [[0.0; MAX_DEGREE + 1]; MAX_DEGREE + 1];
    let mut i = 0;
    while i <= MAX_DEGREE {
        let mut j = 0;
        while j <= i {
            t[j][i] = BINOM[i][j] / BINOM[MAX_DEGREE][j];
            j += 1;
        }
        i += 1;
    }
    t
}
const P2B_COLUMNS: [[f64; MAX_DEGREE + 1]; MAX_DEGREE + 1] = power_to_bernstein();

/// Pieces narrower than this fraction of their domain that still hold V ≥ 2 sign changes are
/// clusters (roots closer than the double-precision resolution of the polynomial).
const CLUSTER_WIDTH: f64 = 1e-9;
/// Pieces narrower than this fraction of their domain whose coefficients have one sign but come
/// within the rounding scale of zero are reported as touching candidates.
const TOUCH_WIDTH: f64 = 1e-6;
/// Relative accuracy of the roots returned by [`real_roots`] (in the unit parameter of the
/// domain): they are starting points for a refinement on the original equations.
pub(crate) const ROOT_TOL: f64 = 1e-8;
/// Recursion depth limit of the subdivision (the width limits above stop it at about 40).
const STACK: usize = 64;
/// A bound on the pieces examined per domain, against pathological input (a polynomial that
/// is rounding noise over a wide range); beyond it every piece is terminal.
const MAX_NODES: usize = 4096;

type Coeffs = [f64; MAX_DEGREE + 1];

/// Powers 2^(−r), r = 0..=16.
const HALVES: [f64; MAX_DEGREE + 1] = {
    let mut s = [1.0; MAX_DEGREE + 1];
    let mut i = 1;
    while i <= MAX_DEGREE {
        s[i] = s[i - 1] * 0.5;
        i += 1;
    }
    s
};

/// Splits Bernstein coefficients on [0, 1] at u = 1/2 (de Casteljau). The averages
/// (t_i + t_(i+1))/2 are formed as plain sums and the power of two is applied when a
/// coefficient is read off (the same roundings, one operation fewer per step). Each of the 16
/// rounds is written out with a constant length so that every value stays in registers
/// (a loop with a shrinking bound ran four times slower).
#[inline]
fn de_casteljau_half(b: &Coeffs) -> (Coeffs, Coeffs) {
    let mut left = [0.0; MAX_DEGREE + 1];
    let mut right = [0.0; MAX_DEGREE + 1];
    let mut t = *b;
    left[0] = t[0];
    right[MAX_DEGREE] = t[MAX_DEGREE];
    macro_rules! round {
        ($($r:literal)*) => {$({
            let mut n = [0.0; MAX_DEGREE + 1];
            let mut i = 0;
            while i < MAX_DEGREE + 1 - $r {
                n[i] = t[i] + t[i + 1];
                i += 1;
            }
            t = n;
            left[$r] = t[0] * HALVES[$r];
            right[MAX_DEGREE - $r] = t[MAX_DEGREE - $r] * HALVES[$r];
        })*};
    }
    round!(1 2 3 4 5 6 7 8 9 10 11 12 13 14 15 16);
    (left, right)
}

/// Safeguarded Newton for the single root of P in [lo, hi], P(lo) having sign `s_lo` and
/// P(hi) the opposite, from the guess x0 ∈ [lo, hi]. A Newton step that leaves the bracket,
/// or that fails to halve |P| twice in a row, is replaced by bisection.
fn newton_in_bracket(c: &[f64], lo: f64, hi: f64, s_lo: f64, x0: f64, tol: f64) -> f64 {
    safeguarded_newton(|x| eval_with_derivative(c, x), lo, hi, s_lo, x0, tol)
}

/// [`newton_in_bracket`] for the fixed-size P and P′ of a subdivision domain, evaluated together
/// by [`eval17_with_derivative`].
fn newton17(pd: &[f64x2; 17], lo: f64, hi: f64, s_lo: f64, x0: f64, tol: f64) -> f64 {
    safeguarded_newton(|x| eval17_with_derivative(pd, x), lo, hi, s_lo, x0, tol)
}

/// (P(x), P′(x)) for the pairs `pd[j]` = (c_j, (j + 1)·c_(j+1)) (the second zero for j = 16):
/// `eval17` (kept as the scalar reference of the tests) in both lanes at once, the same
/// operations in the same order. In the second lane, Estrin's scheme for the 16 coefficients
/// of P′ (`eval16`) gains the term 0·x⁸ of the zero pad, which adds +0 and so changes no bit
/// of a non-zero value (a −0 becomes +0, which the Newton step treats alike).
#[inline(always)]
fn eval17_with_derivative(pd: &[f64x2; 17], x: f64) -> (f64, f64) {
    let c = pd;
    let x1 = f64x2::splat(x);
    let x2 = f64x2::splat(x * x);
    let x4 = f64x2::splat((x * x) * (x * x));
    let x8 = x4 * x4;
    let q0 = (c[0] + c[1] * x1) + (c[2] + c[3] * x1) * x2;
    let q1 = (c[4] + c[5] * x1) + (c[6] + c[7] * x1) * x2;
    let q2 = (c[8] + c[9] * x1) + (c[10] + c[11] * x1) * x2;
    let q3 = (c[12] + c[13] * x1) + (c[14] + c[15] * x1) * x2;
    let [p, dp] = ((q0 + q1 * x4) + ((q2 + q3 * x4) + c[16] * x8) * x8).to_array();
    (p, dp)
}

/// The iteration of [`newton_in_bracket`] for any evaluation x ↦ (P(x), P′(x)).
#[inline(always)]
fn safeguarded_newton(
    eval: impl Fn(f64) -> (f64, f64),
    mut lo: f64,
    mut hi: f64,
    s_lo: f64,
    x0: f64,
    tol: f64,
) -> f64 {
    let mut x = x0;
    let mut f_prev = f64::INFINITY;
    let mut slow = 0;
    for _ in 0..200 {
        let (f, df) = eval(x);
        if f == 0.0 {
            return x;
        }
        if f.signum() == s_lo {
            lo = x;
        } else {
            hi = x;
        }
        if f.abs() > 0.5 * f_prev {
            slow += 1;
        }
        f_prev = f.abs();
        let xn = x - f / df;
        let xn = if (xn - lo) * (xn - hi) < 0.0 && slow < 2 {
            xn
        } else {
            slow = 0;
            0.5 * (lo + hi)
        };
        if (xn - x).abs() <= tol || (hi - lo).abs() <= tol {
            return xn;
        }
        x = xn;
    }
    x
}

/// Subdivision on x = a0 + σ·w·u, u ∈ [0, 1]: `q` are the power coefficients of P(a0 + σ w u)
/// in u and `b` its Bernstein coefficients on [0, 1]. Found roots and candidates are pushed
/// as x.
///
/// The first test of [`piece`] (one sign, and farther from zero than the rounding scale: no
/// root, no dip) is made here on the whole domain before [`subdivide_tables`] builds the
/// tables that only the later tests use; the outcome is that of [`subdivide_tables`] alone,
/// bit for bit (a unit test compares the two).
fn subdivide(q: &Coeffs, b: &Coeffs, a0: f64, sigma: f64, w: f64, out: &mut Isolation) {
    let tau_max = TOUCH_TOL * eval_abs(q, 1.0);
    if sign_change_mask(b) == 0 && min_abs(b) > tau_max {
        out.pieces += 1;
        return;
    }
    subdivide_tables(q, b, tau_max, a0, sigma, w, out);
}

/// [`subdivide`] from the tables of P′ on: `tau_max` = [`TOUCH_TOL`]·Σ|q_j|.
fn subdivide_tables(
    q: &Coeffs,
    b: &Coeffs,
    tau_max: f64,
    a0: f64,
    sigma: f64,
    w: f64,
    out: &mut Isolation,
) {
    // P′(u) = Σ dq_j u^j, to locate the bottom of a dip.
    let mut dq = [0.0; MAX_DEGREE];
    for j in 0..MAX_DEGREE {
        dq[j] = (j + 1) as f64 * q[j + 1];
    }
    let pd: [f64x2; 17] =
        std::array::from_fn(|j| f64x2::new([q[j], if j < MAX_DEGREE { dq[j] } else { 0.0 }]));
    let domain = Domain {
        q,
        dq: &dq,
        pd: &pd,
        tau_max,
        a0,
        sigma,
        w,
    };
    let start = out.pieces;
    piece(&domain, b, 0.0, 1.0, 0, start, out);
}

/// One domain of [`subdivide`]: x = a0 + σ·w·u, u ∈ [0, 1], with P(x) = Σ q_j u^j.
struct Domain<'a> {
    q: &'a Coeffs,
    dq: &'a [f64; MAX_DEGREE],
    /// The pairs (q_j, coefficient j of P′) of [`eval17_with_derivative`].
    pd: &'a [f64x2; 17],
    /// TOUCH_TOL·Σ|q_j|: the largest rounding threshold on the domain.
    tau_max: f64,
    a0: f64,
    sigma: f64,
    w: f64,
}

/// The sign bits of 17 values as a mask (bit i set when x_i has its sign bit set).
#[inline]
fn sign_mask(x: &[f64; MAX_DEGREE + 1]) -> u32 {
    // Four lanes at a time (one movmskpd per two), the last value alone.
    let quad = |k: usize| wide::f64x4::from([x[k], x[k + 1], x[k + 2], x[k + 3]]).to_bitmask();
    quad(0)
        | quad(4) << 4
        | quad(8) << 8
        | quad(12) << 12
        | u32::from(x[16].is_sign_negative()) << 16
}

/// The sign changes of (b_0, …, b_n) as a mask: bit i set when b_i and b_(i+1) differ in sign,
/// a zero counting with the sign of its sign bit.
#[inline]
fn sign_change_mask(b: &Coeffs) -> u32 {
    let m = sign_mask(b);
    (m ^ (m >> 1)) & ((1 << MAX_DEGREE) - 1)
}

/// V: the sign changes of (b_0, …, b_n), a zero counting with the sign of its sign bit.
#[cfg(test)]
#[inline]
fn sign_changes(b: &Coeffs) -> u32 {
    sign_change_mask(b).count_ones()
}

/// V′: the sign changes of the differences b_(i+1) − b_i (the Bernstein coefficients of P′
/// up to a positive factor), a zero counting with the sign of its sign bit.
#[inline]
fn difference_sign_changes(b: &Coeffs) -> u32 {
    let mut d = [0.0; MAX_DEGREE + 1];
    for i in 0..MAX_DEGREE {
        d[i] = b[i + 1] - b[i];
    }
    let m = sign_mask(&d);
    ((m ^ (m >> 1)) & ((1 << (MAX_DEGREE - 1)) - 1)).count_ones()
}

/// min_i |b_i|, branch-free in four lanes: the value of the minimum that [`piece`] also
/// locates (NaN never taken, as there).
#[inline(always)]
fn min_abs(b: &Coeffs) -> f64 {
    let less = |a: f64, m: f64| if a < m { a } else { m };
    let mut m = [f64::INFINITY; 4];
    for k in 0..4 {
        for (l, ml) in m.iter_mut().enumerate() {
            *ml = less(b[4 * k + l].abs(), *ml);
        }
    }
    less(
        b[MAX_DEGREE].abs(),
        less(less(m[1], m[0]), less(m[3], m[2])),
    )
}

/// Examines the piece [u0, u0 + du] with Bernstein coefficients b; recursion depth ≤ `STACK`.
fn piece(
    d: &Domain,
    b: &Coeffs,
    u0: f64,
    du: f64,
    depth: usize,
    start: usize,
    out: &mut Isolation,
) {
    let to_x = |u: f64| d.a0 + d.sigma * d.w * u;
    let q = d.q;
    out.pieces += 1;
    // V: sign changes of b (bounds the roots); V′: of the differences b_(i+1) − b_i, the
    // Bernstein coefficients of P′ up to a positive factor (bounds the extrema). A zero
    // counts with the sign of its sign bit, which can only over-count (split more).
    let neg = |x: f64| x.is_sign_negative();
    let changes = sign_change_mask(b);
    let v = changes.count_ones();
    let (s0, s1) = (neg(b[0]), neg(b[MAX_DEGREE]));
    // The smallest |b_i| and where: P stays farther than it from zero on the piece.
    let min_of = || {
        b.iter().enumerate().fold((0, f64::INFINITY), |m, (i, x)| {
            if x.abs() < m.1 {
                (i, x.abs())
            } else {
                m
            }
        })
    };
    if v == 0 && min_abs(b) > d.tau_max {
        // One sign and far from zero: no root, no dip. (With V′ = 0 as well this is the
        // monotone case; either way nothing would be pushed below, even by the cascade.)
        return;
    }
    // V′ only where it decides something: for V ≥ 2 the piece is split (or is a cluster)
    // whatever V′ is.
    let vd = if v <= 1 {
        difference_sign_changes(b)
    } else {
        2
    };
    if v == 0 && vd == 0 {
        // One sign and monotone: no root, no dip.
        return;
    }
    if out.pieces - start > MAX_NODES || depth >= STACK {
        // Budget exhausted (pathological input): finish this piece by the cascade.
        let iso = real_roots_cascade(q, u0, u0 + du);
        for &u in iso.roots.as_slice() {
            out.roots.push(to_x(u));
        }
        for &u in iso.touching.as_slice() {
            out.touching.push(to_x(u));
        }
        return;
    }
    if v == 0 {
        // No root. A candidate only if |P| comes within the rounding scale of zero at an
        // interior minimum of |P|; the rounding scale Σ|q_j|u^j is largest at u = 1.
        let (min_at, min_abs) = min_of();
        if min_abs > d.tau_max || min_abs > TOUCH_TOL * eval_abs(q, u0 + du) {
            return;
        }
        if vd == 1 {
            let d0 = b[1] - b[0];
            let dn = b[MAX_DEGREE] - b[MAX_DEGREE - 1];
            if d0 != 0.0 && dn != 0.0 {
                let s = b[0].signum();
                if s * d0 < 0.0 && s * dn > 0.0 {
                    // One interior minimum of |P|: the root of P′ in the piece.
                    let guess = u0 + du * min_at as f64 / MAX_DEGREE as f64;
                    let um = newton_in_bracket(d.dq, u0, u0 + du, d0.signum(), guess, 1e-15);
                    if eval(q, um).abs() <= TOUCH_TOL * eval_abs(q, um) {
                        out.touching.push(to_x(um));
                    }
                }
                // Otherwise a maximum of |P|: no candidate.
                return;
            }
        }
        if du < TOUCH_WIDTH {
            out.touching
                .push(to_x(u0 + du * min_at as f64 / MAX_DEGREE as f64));
            return;
        }
    } else if v == 1 && s0 != s1 && (vd <= 1 || du < TOUCH_WIDTH) {
        // Exactly one root, and at most one extremum, which then cannot be a dip towards
        // zero (module documentation). Start Newton at the zero of the control polygon.
        // The first (here the only) sign change of the control polygon.
        let i = changes.trailing_zeros() as usize;
        let frac = if b[i + 1] != b[i] {
            (b[i] / (b[i] - b[i + 1])).clamp(0.0, 1.0)
        } else {
            0.5
        };
        let guess = u0 + du * (i as f64 + frac) / MAX_DEGREE as f64;
        let sign_lo = if s0 { -1.0 } else { 1.0 };
        let u = newton17(d.pd, u0, u0 + du, sign_lo, guess, ROOT_TOL * (1.0 + u0));
        out.roots.push(to_x(u));
        return;
    } else if du < CLUSTER_WIDTH {
        // Roots closer than the resolution: an odd cluster still contains a sign change.
        let mid = u0 + 0.5 * du;
        if s0 != s1 {
            out.roots.push(to_x(mid));
        }
        out.touching.push(to_x(mid));
        return;
    }
    let (left, right) = de_casteljau_half(b);
    let half = 0.5 * du;
    piece(d, &left, u0, half, depth + 1, start, out);
    if left[MAX_DEGREE] == 0.0 {
        // An exact root at the split point.
        out.roots.push(to_x(u0 + half));
    }
    piece(d, &right, u0 + half, half, depth + 1, start, out);
}

/// Bernstein coefficients on u ∈ [0, 1] of P(σ w u) (σ = ±1), and its power coefficients q.
/// Inlined into its callers, so that the two arrays are built where they are used instead of
/// being returned through memory.
#[inline(always)]
fn bernstein_from_origin(c: &Coeffs, sigma: f64, w: f64) -> (Coeffs, Coeffs) {
    bernstein_lanes(c, sigma * w, |x| x)
}

/// [`bernstein_from_origin`] for two domains at once, domain k = (σ_k, w_k) in lane k: the
/// same operations in each lane ([`bernstein_lanes`]), so the same bits (a unit test compares
/// them), at the cost of one conversion. Returns (q, b) of both domains.
#[inline(always)]
fn bernstein_from_origin2(c: &Coeffs, sigma: [f64; 2], w: [f64; 2]) -> ([Coeffs; 2], [Coeffs; 2]) {
    let sw = f64x2::new([sigma[0] * w[0], sigma[1] * w[1]]);
    let (q, b) = bernstein_lanes(c, sw, f64x2::splat);
    let lane = |x: &[f64x2; MAX_DEGREE + 1], k: usize| -> Coeffs {
        std::array::from_fn(|j| x[j].to_array()[k])
    };
    ([lane(&q, 0), lane(&q, 1)], [lane(&b, 0), lane(&b, 1)])
}

/// The conversion of [`bernstein_from_origin`] with σw = `sw`, for a scalar or for each lane
/// of [`f64x2`] (`splat` makes a lane value of a number): q_j = c_j (σw)^j, then b = P2B·q,
/// column by column from the diagonal down (each column written out with its constant
/// length, a loop the compiler vectorises): the sums of `bernstein_from_origin_reference`,
/// which runs over the full width, less the products by the zeros above the diagonal. Those
/// add ±0 to a partial sum that started at +0 and so is never −0: leaving them out changes
/// no bit.
#[inline(always)]
fn bernstein_lanes<T>(
    c: &Coeffs,
    sw: T,
    splat: impl Fn(f64) -> T,
) -> ([T; MAX_DEGREE + 1], [T; MAX_DEGREE + 1])
where
    T: Copy + std::ops::Mul<Output = T> + std::ops::AddAssign + std::ops::MulAssign,
{
    let mut q = [splat(0.0); MAX_DEGREE + 1];
    let mut f = splat(1.0);
    for j in 0..=MAX_DEGREE {
        q[j] = splat(c[j]) * f;
        f *= sw;
    }
    let mut b = [splat(0.0); MAX_DEGREE + 1];
    macro_rules! columns {
        ($($j:literal)*) => {$({
            let (col, qj) = (&P2B_COLUMNS[$j], q[$j]);
            let mut i = $j;
            while i < MAX_DEGREE + 1 {
                b[i] += splat(col[i]) * qj;
                i += 1;
            }
        })*};
    }
    columns!(0 1 2 3 4 5 6 7 8 9 10 11 12 13 14 15 16);
    (q, b)
}

/// [`bernstein_from_origin`] over the full width of the table (the reference of the tests).
#[cfg(test)]
fn bernstein_from_origin_reference(c: &Coeffs, sigma: f64, w: f64) -> (Coeffs, Coeffs) {
    let mut q = [0.0; MAX_DEGREE + 1];
    let mut f = 1.0;
    for j in 0..=MAX_DEGREE {
        q[j] = c[j] * f;
        f *= sigma * w;
    }
    let mut b = [0.0; MAX_DEGREE + 1];
    for (j, &qj) in q.iter().enumerate() {
        for (i, bi) in b.iter_mut().enumerate() {
            *bi += P2B_COLUMNS[j][i] * qj;
        }
    }
    (q, b)
}

/// The power coefficients of P(x + a) (Taylor shift by repeated synthetic division).
fn taylor_shift(c: &Coeffs, a: f64) -> Coeffs {
    let mut d = *c;
    for k in 0..MAX_DEGREE {
        for j in (k..MAX_DEGREE).rev() {
            d[j] += a * d[j + 1];
        }
    }
    d
}

/// Every real root of P = Σ c_j x^j (degree ≤ [`MAX_DEGREE`]) in [lo, hi], by Bernstein
/// subdivision (module documentation). Simple roots are refined by Newton to steps below
/// [`ROOT_TOL`] (so to near machine precision, Newton being quadratic)
/// in the polynomial's own rounding; near-double roots and clusters come back as touching
/// candidates (a sign-changing cluster also as one root). Roots are ascending and distinct.
///
/// Both domains of an interval around 0 push into the one output, which is reversed,
/// extended and deduplicated in place: the lists of [`real_roots_reference`], bit for bit,
/// without its copies.
pub fn real_roots(c: &[f64], lo: f64, hi: f64) -> Isolation {
    let mut out = Isolation::default();
    let n = c.len().min(MAX_DEGREE + 1);
    let mut p = [0.0; MAX_DEGREE + 1];
    p[..n].copy_from_slice(&c[..n]);
    if degree(&p).is_none() {
        out.identically_zero = true;
        return out;
    }
    if lo.is_nan() || hi.is_nan() || lo >= hi {
        return out;
    }
    if lo < 0.0 && hi > 0.0 {
        // [lo, 0] as P(−|lo| u) and [0, hi] as P(hi u): exact conversions, both at once. The
        // left domain is walked from 0 outwards: reversed to ascending order before the right
        // one follows.
        let ([q, q_right], [b, b_right]) = bernstein_from_origin2(&p, [-1.0, 1.0], [-lo, hi]);
        subdivide(&q, &b, 0.0, -1.0, -lo, &mut out);
        out.roots.reverse();
        out.touching.reverse();
        if p[0] == 0.0 {
            out.roots.push(0.0);
        }
        let left_touching = out.touching.len();
        subdivide(&q_right, &b_right, 0.0, 1.0, hi, &mut out);
        // A double root on the split point 0 (see `real_roots_reference`).
        let size = p.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        if p[0] != 0.0 && p[0].abs() <= 1e-5 * size {
            let dp = derivative(&p);
            let mut x = 0.0;
            for _ in 0..3 {
                let (d1, d2) = eval_with_derivative(&dp, x);
                if d2 != 0.0 {
                    x -= d1 / d2;
                }
            }
            let near = x.abs() <= 1e-3 * (hi - lo);
            if near
                && eval(&p, x).abs() <= TOUCH_TOL * size
                && !out.touching.as_slice()[left_touching..].contains(&x)
            {
                out.touching.insert(left_touching, x);
            }
        }
    } else {
        // Shift to the end nearer 0 and walk away from it.
        let (a0, sigma) = if lo >= 0.0 { (lo, 1.0) } else { (hi, -1.0) };
        let shifted = taylor_shift(&p, a0);
        let (q, b) = bernstein_from_origin(&shifted, sigma, hi - lo);
        subdivide(&q, &b, a0, sigma, hi - lo, &mut out);
        if sigma < 0.0 {
            out.roots.reverse();
            out.touching.reverse();
        }
    }
    // The ends of the interval (see `real_roots_reference`), then exact zeros reported twice.
    if eval(&p, hi) == 0.0 {
        out.roots.push(hi);
    }
    if eval(&p, lo) == 0.0 {
        out.roots.insert(0, lo);
    }
    out.roots
        .keep_distinct(|x, y| (x - y).abs() > 1e-13 * (1.0 + x.abs()));
    out
}

/// [`real_roots`] as it was first written, with the roots and candidates of each domain
/// gathered in lists of their own and merged, reversed and deduplicated by copies: the kept
/// reference that the tests hold [`real_roots`] to, bit for bit.
#[doc(hidden)]
pub fn real_roots_reference(c: &[f64], lo: f64, hi: f64) -> Isolation {
    let mut out = Isolation::default();
    let n = c.len().min(MAX_DEGREE + 1);
    let mut p = [0.0; MAX_DEGREE + 1];
    p[..n].copy_from_slice(&c[..n]);
    if degree(&p).is_none() {
        out.identically_zero = true;
        return out;
    }
    if lo.is_nan() || hi.is_nan() || lo >= hi {
        return out;
    }
    if lo < 0.0 && hi > 0.0 {
        // [lo, 0] as P(−|lo| u) and [0, hi] as P(hi u): exact conversions.
        let (q, b) = bernstein_from_origin(&p, -1.0, -lo);
        let mut left = Isolation::default();
        subdivide(&q, &b, 0.0, -1.0, -lo, &mut left);
        if p[0] == 0.0 {
            out.roots.push(0.0);
        }
        let (q, b) = bernstein_from_origin(&p, 1.0, hi);
        let mut right = Isolation::default();
        subdivide(&q, &b, 0.0, 1.0, hi, &mut right);
        out.pieces = left.pieces + right.pieces;
        // The split point 0 is a piece boundary, where the tests inside `subdivide` cannot
        // see a minimum of |P| (both neighbours are monotone). Symmetric inputs put double
        // roots exactly there, so look for a nearby minimum of |P| directly: Newton on P′
        // from 0, and a candidate if |P| there is tiny against the size of P.
        // Near 0, P ≈ c0 + c1 x + c2 x², whose extremum value c0 − c1²/(4 c2) can only be
        // tiny with |x| ≤ 2e-3 if |c0| ≤ 1e-5 max|c_j|: a test that screens out nearly every
        // input at once.
        let size = p.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        if p[0] != 0.0 && p[0].abs() <= 1e-5 * size {
            let dp = derivative(&p);
            let mut x = 0.0;
            for _ in 0..3 {
                let (d1, d2) = eval_with_derivative(&dp, x);
                if d2 != 0.0 {
                    x -= d1 / d2;
                }
            }
            let near = x.abs() <= 1e-3 * (hi - lo);
            if near
                && eval(&p, x).abs() <= TOUCH_TOL * size
                && !right.touching.as_slice().contains(&x)
            {
                out.touching.push(x);
            }
        }
        // The left piece was walked from 0 outwards: reverse it to ascending order.
        for list in [
            (&left.roots, &right.roots, &mut out.roots),
            (&left.touching, &right.touching, &mut out.touching),
        ] {
            let (l, r, o) = list;
            let mut merged = RootList::new();
            for &x in l.as_slice().iter().rev() {
                merged.push(x);
            }
            for &x in o.as_slice() {
                merged.push(x);
            }
            for &x in r.as_slice() {
                merged.push(x);
            }
            *o = merged;
        }
    } else {
        // Shift to the end nearer 0 and walk away from it.
        let (a0, sigma) = if lo >= 0.0 { (lo, 1.0) } else { (hi, -1.0) };
        let shifted = taylor_shift(&p, a0);
        let (q, b) = bernstein_from_origin(&shifted, sigma, hi - lo);
        subdivide(&q, &b, a0, sigma, hi - lo, &mut out);
        if sigma < 0.0 {
            for list in [&mut out.roots, &mut out.touching] {
                let mut rev = RootList::new();
                for &x in list.as_slice().iter().rev() {
                    rev.push(x);
                }
                *list = rev;
            }
        }
    }
    // The right end of a domain is a root when b_n = 0; subdivide sees it only as a zero
    // end coefficient, so add it here.
    if eval(&p, hi) == 0.0 {
        out.roots.push(hi);
    }
    if eval(&p, lo) == 0.0 {
        let mut with = RootList::new();
        with.push(lo);
        for &x in out.roots.as_slice() {
            with.push(x);
        }
        out.roots = with;
    }
    // An exact zero on a split point or an end can be reported twice.
    let mut unique = RootList::new();
    for &x in out.roots.as_slice() {
        if unique
            .as_slice()
            .last()
            .is_none_or(|&y| (x - y).abs() > 1e-13 * (1.0 + x.abs()))
        {
            unique.push(x);
        }
    }
    out.roots = unique;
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
    fn products_in_lanes_equal_the_scalar_products_bit_for_bit() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(37);
        fn check<const A: usize, const B: usize, const C: usize>(
            rng: &mut rand_chacha::ChaCha8Rng,
        ) {
            let scale = rng.random_range(-30.0..30.0f64).exp();
            let mut draw = |zero: bool| {
                if zero && rng.random_range(0..4) == 0 {
                    if rng.random_range(0..2) == 0 {
                        0.0
                    } else {
                        -0.0
                    }
                } else {
                    scale * rng.random_range(-1.0..1.0)
                }
            };
            let a: [f64; A] = std::array::from_fn(|_| draw(true));
            let b: [f64; B] = std::array::from_fn(|_| draw(true));
            let start: [f64; C] = std::array::from_fn(|_| draw(true));
            let (mut want, mut got) = (start, start);
            mul_add(&mut want, &a, &b);
            mul_add_lanes(&mut got, &a, &b);
            assert_eq!(got.map(f64::to_bits), want.map(f64::to_bits));
        }
        for _ in 0..20000 {
            check::<5, 9, 13>(&mut rng);
            check::<5, 13, 17>(&mut rng);
            check::<3, 3, 5>(&mut rng);
            check::<4, 3, 6>(&mut rng);
        }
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
                // Forward error (the Newton stopping step, or the rounding of the product's
                // coefficients for clustered roots) and backward error (a root of the
                // computed polynomial).
                // The condition number of a simple root bounds the forward error.
                let cond = eval_abs(&c, *w) / eval_with_derivative(&c, *w).1.abs();
                assert!(
                    (g - w).abs() < 2.0 * ROOT_TOL + 1e3 * f64::EPSILON * cond,
                    "{g} vs {w}"
                );
                let slope = eval_with_derivative(&c, *g).1.abs();
                assert!(
                    eval(&c, *g).abs() <= 1e-13 * eval_abs(&c, *g) + 2.0 * ROOT_TOL * slope,
                    "{g}"
                );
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
    fn subdivision_and_cascade_agree() {
        // Two independent isolation methods on random degree-16 polynomials with random
        // coefficients (not built from roots): the same roots, to the Newton tolerance.
        let mut rng = ChaCha8Rng::seed_from_u64(17);
        let mut total = 0;
        for _ in 0..2000 {
            let c: Vec<f64> = (0..17).map(|_| rng.random_range(-1.0..1.0)).collect();
            let a = real_roots(&c, -1.0, 1.0);
            let b = real_roots_cascade(&c, -1.0, 1.0);
            if !a.touching.is_empty() || !b.touching.is_empty() {
                continue;
            }
            assert_eq!(a.roots.len(), b.roots.len(), "{c:?}: {a:?} vs {b:?}");
            for (x, y) in a.roots.as_slice().iter().zip(b.roots.as_slice()) {
                assert!((x - y).abs() < 1e-7, "{x} vs {y}");
            }
            total += a.roots.len();
        }
        assert!(total > 1000, "{total}");
    }

    #[test]
    fn sign_change_counts_equal_the_plain_counts() {
        // The mask counts against the pairwise definition, with zeros of both signs.
        let naive = |x: &[f64]| {
            x.windows(2)
                .filter(|w| w[0].is_sign_negative() != w[1].is_sign_negative())
                .count() as u32
        };
        let mut rng = ChaCha8Rng::seed_from_u64(18);
        for _ in 0..20000 {
            let b: Coeffs = std::array::from_fn(|_| match rng.random_range(0..6) {
                0 => 0.0,
                1 => -0.0,
                _ => rng.random_range(-1.0..1.0),
            });
            assert_eq!(sign_changes(&b), naive(&b), "{b:?}");
            let d: Vec<f64> = b.windows(2).map(|w| w[1] - w[0]).collect();
            assert_eq!(difference_sign_changes(&b), naive(&d), "{b:?}");
        }
    }

    #[test]
    fn triangular_conversion_and_minimum_equal_their_references() {
        // The conversion from the diagonal down against the full-width sums, bit for bit (alone
        // and for two domains in lanes), and
        // the branch-free minimum against the located one, on coefficients of every scale with
        // zeros of both signs (and the worked example's kind: 17 coefficients, both signs of σ).
        let mut rng = ChaCha8Rng::seed_from_u64(21);
        for _ in 0..20000 {
            let scale = rng.random_range(-40.0..40.0f64).exp();
            let c: Coeffs = std::array::from_fn(|_| match rng.random_range(0..8) {
                0 => 0.0,
                1 => -0.0,
                _ => scale * rng.random_range(-1.0..1.0),
            });
            let sigma = if rng.random_bool(0.5) { 1.0 } else { -1.0 };
            let w = rng.random_range(1e-3..2.0);
            let (q, b) = bernstein_from_origin(&c, sigma, w);
            let (q_ref, b_ref) = bernstein_from_origin_reference(&c, sigma, w);
            assert_eq!(q.map(f64::to_bits), q_ref.map(f64::to_bits));
            assert_eq!(b.map(f64::to_bits), b_ref.map(f64::to_bits), "{c:?}");
            // Two domains in lanes, this one in either lane.
            let other = (-sigma, rng.random_range(1e-3..2.0));
            let swap = rng.random_bool(0.5);
            let (k, sigmas, ws) = if swap {
                (1, [other.0, sigma], [other.1, w])
            } else {
                (0, [sigma, other.0], [w, other.1])
            };
            let (q2, b2) = bernstein_from_origin2(&c, sigmas, ws);
            assert_eq!(q2[k].map(f64::to_bits), q.map(f64::to_bits));
            assert_eq!(b2[k].map(f64::to_bits), b.map(f64::to_bits), "{c:?}");
            let (q_other, b_other) = bernstein_from_origin(&c, sigmas[1 - k], ws[1 - k]);
            assert_eq!(q2[1 - k].map(f64::to_bits), q_other.map(f64::to_bits));
            assert_eq!(b2[1 - k].map(f64::to_bits), b_other.map(f64::to_bits));
            let located = b
                .iter()
                .fold(f64::INFINITY, |m, x| if x.abs() < m { x.abs() } else { m });
            assert_eq!(min_abs(&b).to_bits(), located.to_bits());
        }
    }

    #[test]
    fn in_place_lists_equal_the_reference_bit_for_bit() {
        // The in-place gathering of `real_roots` against the copies of `real_roots_reference`:
        // random coefficients of every scale, products of clustered, double and exact roots
        // (0 and the interval ends among them), a nearly vanishing constant term (the double
        // root test at 0), on intervals around 0, on either side of it and touching it.
        let bits = |l: &RootList| l.as_slice().iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        let mut rng = ChaCha8Rng::seed_from_u64(22);
        let mut with_roots = 0;
        let mut with_touching = 0;
        for case in 0..6000 {
            let mut c: Vec<f64> = match case % 3 {
                0 => {
                    let scale = rng.random_range(-20.0..20.0f64).exp();
                    (0..17)
                        .map(|_| scale * rng.random_range(-1.0..1.0))
                        .collect()
                }
                1 => {
                    let nreal = rng.random_range(0..=8usize);
                    let mut real = Vec::new();
                    for _ in 0..nreal {
                        let r = match rng.random_range(0..6) {
                            0 => 0.0,
                            1 => 1.0,
                            2 => -1.0,
                            _ => rng.random_range(-1.2..1.2),
                        };
                        real.push(r);
                        if rng.random_bool(0.3) {
                            real.push(r + rng.random_range(-1e-3..1e-3) * rng.random::<f64>());
                        }
                    }
                    let complex: Vec<(f64, f64)> = (0..(16 - real.len().min(16)) / 2)
                        .map(|_| (rng.random_range(-1.5..1.5), rng.random_range(1e-8..1.0)))
                        .collect();
                    from_roots(&real, &complex)
                }
                _ => {
                    // Symmetric products put double roots at 0 nearly exactly.
                    let u = rng.random_range(1e-9..1e-3);
                    from_roots(&[-0.5, 0.5], &[(0.0, u), (0.3, 0.2), (-0.3, 0.2)])
                }
            };
            c.truncate(17);
            let (lo, hi) = match rng.random_range(0..5) {
                0 => (-1.0, 1.0),
                1 => (-1.001, 1.001),
                2 => (0.0, rng.random_range(0.1..1.5)),
                3 => (-rng.random_range(0.1..1.5), 0.0),
                _ => {
                    let a = rng.random_range(-1.5..1.5);
                    (a, a + rng.random_range(0.01..1.0))
                }
            };
            let fast = real_roots(&c, lo, hi);
            let reference = real_roots_reference(&c, lo, hi);
            assert_eq!(
                bits(&fast.roots),
                bits(&reference.roots),
                "{c:?} on [{lo}, {hi}]"
            );
            assert_eq!(bits(&fast.touching), bits(&reference.touching), "{c:?}");
            assert_eq!(fast.pieces, reference.pieces);
            assert_eq!(fast.identically_zero, reference.identically_zero);
            with_roots += usize::from(!fast.roots.is_empty());
            with_touching += usize::from(!fast.touching.is_empty());
        }
        assert!(
            with_roots > 3000 && with_touching > 100,
            "{with_roots} {with_touching}"
        );
    }

    #[test]
    fn paired_estrin_equals_the_two_scalar_evaluations() {
        // Both lanes of `eval17_with_derivative` against `eval17` on P and `eval16` on P′, bit
        // for bit (a zero compared by value: the pad may turn −0 into +0), with zero
        // coefficients of both signs and x across the domain and beyond.
        let mut rng = ChaCha8Rng::seed_from_u64(23);
        for _ in 0..20000 {
            let scale = rng.random_range(-30.0..30.0f64).exp();
            let q: Coeffs = std::array::from_fn(|_| match rng.random_range(0..8) {
                0 => 0.0,
                1 => -0.0,
                _ => scale * rng.random_range(-1.0..1.0),
            });
            let dq: [f64; MAX_DEGREE] = std::array::from_fn(|j| (j + 1) as f64 * q[j + 1]);
            let pd: [f64x2; 17] = std::array::from_fn(|j| {
                f64x2::new([q[j], if j < MAX_DEGREE { dq[j] } else { 0.0 }])
            });
            let x = match rng.random_range(0..4) {
                0 => 0.0,
                1 => rng.random_range(0.0..1.0),
                2 => rng.random_range(-1.0..0.0),
                _ => rng.random_range(-3.0..3.0),
            };
            let (p, dp) = eval17_with_derivative(&pd, x);
            assert_eq!(p.to_bits(), eval17(&q, x).to_bits(), "{q:?} {x}");
            let want = eval16(&dq, x);
            if want == 0.0 {
                assert_eq!(dp, 0.0);
            } else {
                assert_eq!(dp.to_bits(), want.to_bits(), "{q:?} {x}");
            }
        }
    }

    #[test]
    fn the_early_discard_of_a_domain_equals_the_full_subdivision() {
        // `subdivide` (the first test on the whole domain before the tables) against
        // `subdivide_tables` alone: the same lists bit for bit and the same piece count, on
        // coefficients of one sign far from zero (discarded at once), of one sign with a tiny
        // coefficient (a possible dip), and of both signs, with zeros of both signs.
        let bits = |l: &RootList| l.as_slice().iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        let mut rng = ChaCha8Rng::seed_from_u64(24);
        let mut discarded = 0;
        for case in 0..6000 {
            let scale = rng.random_range(-20.0..20.0f64).exp();
            let mut c: Coeffs = std::array::from_fn(|_| match rng.random_range(0..10) {
                0 => 0.0,
                1 => -0.0,
                _ => scale * rng.random_range(-1.0..1.0),
            });
            if case % 3 != 2 {
                // P = c0 + (terms small against c0 on the domain): one sign on [0, w].
                let tail: f64 = c[1..].iter().map(|x| x.abs()).sum();
                let c0 = tail * rng.random_range(1.0..3.0) + scale;
                c[0] = if rng.random_bool(0.5) { c0 } else { -c0 };
                if case % 3 == 1 {
                    c[0] *= 1e-12;
                }
            }
            let sigma = if rng.random_bool(0.5) { 1.0 } else { -1.0 };
            let w = rng.random_range(0.1..1.5);
            let (q, b) = bernstein_from_origin(&c, sigma, w);
            let (mut fast, mut full) = (Isolation::default(), Isolation::default());
            subdivide(&q, &b, 0.0, sigma, w, &mut fast);
            subdivide_tables(
                &q,
                &b,
                TOUCH_TOL * eval_abs(&q, 1.0),
                0.0,
                sigma,
                w,
                &mut full,
            );
            assert_eq!(bits(&fast.roots), bits(&full.roots), "{c:?}");
            assert_eq!(bits(&fast.touching), bits(&full.touching), "{c:?}");
            assert_eq!(fast.pieces, full.pieces, "{c:?}");
            discarded += usize::from(fast.pieces == 1 && fast.roots.is_empty());
        }
        assert!(discarded > 1000 && discarded < 5000, "{discarded}");
    }

    #[test]
    fn list_edits_in_place() {
        let mut l = RootList::new();
        for x in [3.0, 1.0, 2.0] {
            l.push(x);
        }
        l.reverse();
        assert_eq!(l.as_slice(), &[2.0, 1.0, 3.0]);
        l.insert(0, 0.5);
        l.insert(4, 9.0);
        l.insert(2, 1.5);
        assert_eq!(l.as_slice(), &[0.5, 2.0, 1.5, 1.0, 3.0, 9.0]);
        l.keep_distinct(|x, y| (x - y).abs() >= 0.6);
        assert_eq!(l.as_slice(), &[0.5, 2.0, 1.0, 3.0, 9.0]);
        // At capacity an insertion drops the last value, and one at the end is dropped.
        let mut full = RootList::new();
        for i in 0..MAX_DEGREE {
            full.push(i as f64);
        }
        full.insert(1, -1.0);
        assert_eq!(full.len(), MAX_DEGREE);
        assert_eq!(full.as_slice()[..3], [0.0, -1.0, 1.0]);
        assert_eq!(full.as_slice()[MAX_DEGREE - 1], (MAX_DEGREE - 2) as f64);
        full.insert(MAX_DEGREE, 99.0);
        assert!(!full.as_slice().contains(&99.0));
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
