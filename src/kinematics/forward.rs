//! Forward position kinematics: every real assembly mode of the platform for given active
//! joint angles θ (SPEC §3.2).
//!
//! # The three distance equations
//!
//! With θ known, sphere centre i moves on a circle in the plane of leg i. In that plane it has
//! radial coordinate r_i = R_i + l2 cos φ_i and height z_i = H_i − l2 sin φ_i, where
//! R_i = b + l1 cos θ_i and H_i = −l1 sin θ_i. The leg planes are 120° apart, so
//!
//! ```text
//!   |S_i − S_k|² = r_i² + r_k² − 2 r_i r_k cos 120° + (z_i − z_k)² = r_i² + r_k² + r_i r_k + (z_i − z_k)².
//! ```
//!
//! Expanding with c = cos φ, s = sin φ and c² + s² = 1, the condition |S_i − S_k|² = 3p² is
//! bilinear in v_i = (1, c_i, s_i) and v_k = (1, c_k, s_k):
//!
//! ```text
//!   E_ik = v_iᵀ G_ik v_k = 0,   G_ik = | K    a_k  b_k   |
//!                                      | a_i  l2²  0     |
//!                                      | b_i  0    −2l2² |
//!   K   = R_i² + H_i² + R_k² + H_k² + 2 l2² + R_i R_k − 2 H_i H_k − 3p²
//!   a_i = l2 (2R_i + R_k),  b_i = 2 l2 (H_k − H_i),  a_k = l2 (2R_k + R_i),  b_k = 2 l2 (H_i − H_k)
//! ```
//!
//! (r_i² + z_i² gives R_i² + H_i² + l2² + 2 l2 (R_i c_i − H_i s_i); r_i r_k gives
//! R_i R_k + l2 (R_i c_k + R_k c_i) + l2² c_i c_k; −2 z_i z_k gives
//! −2 H_i H_k + 2 l2 (H_i s_k + H_k s_i) − 2 l2² s_i s_k.) The three equations are E12, E23, E31.
//!
//! # Elimination to one polynomial of degree 16
//!
//! With t = tan(φ/2), (1 + t²)·v = T·(1, t, t²) where T has rows (1, 0, 1), (1, 0, −1),
//! (0, 2, 0), so (1 + t_i²)(1 + t_k²)·E_ik = Σ M_ik(m, n) t_i^m t_k^n with M = Tᵀ G T: a
//! biquadratic. Write E12 = A t1² + B t1 + C with A, B, C quadratics in t2, and
//! E31 = A′ t1² + B′ t1 + C′ with A′, B′, C′ quadratics in t3. Their resultant in t1 (the
//! Bézout form for two quadratics, exact also for roots at t1 = ∞) is
//!
//! ```text
//!   Q(t2, t3) = (A C′ − A′ C)² − (A B′ − A′ B)(B C′ − B′ C),   degree 4 in t2 and 4 in t3.
//! ```
//!
//! Write Q = Σ_j q_j(t3) t2^j and E23 = a t2² + b t2 + c (a, b, c quadratics in t3). With r1, r2
//! the roots of E23 in t2, e2 = r1 r2 = c/a and the power sums P_m = a^m (r1^m + r2^m):
//!
//! ```text
//!   P1 = −b,  P2 = b² − 2ac,  P3 = −b³ + 3abc,  P4 = b⁴ − 4ab²c + 2a²c²
//!   Res(t3) = a⁴ Q(r1) Q(r2) = Σ_j q_j² a^(4−j) c^j + Σ_{j<k} q_j q_k a^(4−k) c^j P_(k−j)
//! ```
//!
//! a polynomial of degree 16 in t3 built from fixed-size products without division
//! ([`elimination_polynomial`]). It equals the 6×6 Sylvester determinant of Q and E23 in t2 (a
//! unit test checks this), so each of its real roots is the φ3 of a (real or complex) solution
//! of the three equations.
//!
//! # Real roots without t3 → ∞
//!
//! φ3 near ±180° sends t3 to infinity, so two charts are used, each on [−1 − δ, 1 + δ] with
//! a small overlap δ: the polynomial in t3 (|φ3| ≤ 90°) and its coefficient reversal
//! s^16·Res(1/s) in s = cot(φ3/2) (|φ3| ≥ 90°). Reversal is exact, so both charts are equally
//! well conditioned. Real roots are isolated by Bernstein subdivision
//! ([`crate::kinematics::poly::real_roots`]: convex-hull and Descartes certificates, no
//! eigenvalues); a near-double root or an unresolved cluster comes back as a *touching*
//! candidate.
//!
//! # Back substitution and refinement on the original equations
//!
//! For each candidate φ3, E31 reads α c1 + β s1 + γ = 0 in φ1 and E23 the same in φ2 (chart
//! free): with ρ² = α² + β², (c, s) = (−γ (α, β) ± √(ρ² − γ²) (−β, α)) / ρ². Of the 2 × 2
//! pairs the one with the smallest |E12| is refined (and any other with |E12| small too), by
//! Newton's method on (E12, E23, E31) in (φ1, φ2, φ3) with the analytic Jacobian
//! ∂E_ik/∂φ_i = (0, −s_i, c_i)·G_ik v_k. A solution is accepted when
//! max|(|S_i − S_k|² − 3p²)|, evaluated on the sphere centres in the base frame, is at most
//! `ACCEPT_RESIDUAL`·3p². Duplicates (from the chart overlap, or two candidates refining to
//! the same mode) are merged.
//!
//! # Where the polynomial is not enough
//!
//! The polynomial is exact in principle, but in double precision it cannot separate roots
//! that are too close: several modes whose φ3 lie within ~0.02 rad make its values there as
//! small as the rounding of its coefficients (they differ in φ1, φ2 and are well separated
//! as solutions of the original equations). Symmetric inputs (θ1 = θ2 = θ3, or two equal
//! angles) give exact multiple roots, modes that share one φ3. The random and symmetric
//! tests found each of these; they are handled by checks that cost nothing in the generic
//! case:
//! - a pair that refines to a mode already found (or fails) makes the next pairs, in order of
//!   |E12|, be tried (up to |E12| = 1e-3): two modes on different branches with nearly equal φ3;
//! - a root whose refined φ3 moved by more than 1e-7 rad was poorly located (a multiple
//!   root or a cluster): every pair is refined again from the refined φ3;
//! - a touching candidate, a root that refines to nothing, or a poorly located root not
//!   explained by two modes sharing its φ3 starts a *sweep* on the original equations over
//!   φ3 ± 0.03 rad: the four branch functions E12(φ1(φ3), φ2(φ3)) are sampled and every sign
//!   change (and every turn of a branch where φ1 or φ2 stops being real) is refined;
//! - real roots of the polynomial come in even number with multiplicity, so an odd count of
//!   modes (other than at an exact double root) triggers a sweep of the whole circle.
//!
//! The residual test accepts only true solutions whichever way they were found.
//!
//! # Proof of each mode, multiple roots and folds
//!
//! A small residual is not a proof: within ~1e-10° of a fold a pair of complex modes passes so
//! close to the real torus that Newton stalls at |F| below the tolerance with no real root
//! nearby, and at an exact multiple root several candidates refine to scattered copies of one
//! pose. So every accepted mode is proven: by a gate on its last Newton step ([`Legs::gate`],
//! about 40 flops, deciding every mode whose closure Jacobian is well-conditioned), otherwise by
//! the full Newton–Kantorovich test at the refined point ([`Legs::kantorovich`]); either proves
//! an exact real root next to it. What fails (only possible where the closure
//! Jacobian is nearly singular) is merged with the modes around it into one mode, flagged
//! singular, with the multiplicity of the root from its local structure
//! ([`Legs::multiplicity`]): one row per distinct pose, never a ghost pair, nothing dropped.
//!
//! All of the above is done in lengths divided by L = max(b, p, l1, l2), so thresholds do not
//! depend on the size of the machine.

use std::f64::consts::PI;
use std::mem::MaybeUninit;

use nalgebra::{Matrix3, Vector3};
use wide::f64x2;

use crate::error::KinematicsError;
use crate::error::SingularCause;
use crate::kinematics::inverse::{wrap_angle, WorkingMode};
use crate::kinematics::poly::{mul, mul_add_lanes, mul_sub, real_roots};
use crate::model::Model;
use crate::pose::Pose;
use crate::state::{JointConfiguration, LegMode, LEG_SINGULAR_TOL};

/// The most assembly modes a θ can have: the degree of the elimination polynomial.
pub const MAX_ASSEMBLY_MODES: usize = 16;

/// A solution is accepted when its residual max|(|S_i − S_k|² − 3p²)| ≤ `ACCEPT_RESIDUAL`·3p²
/// (relative; 8.9e-13 m² for the default machine). Refined solutions are typically at 1e-16.
pub(crate) const ACCEPT_RESIDUAL: f64 = 1e-12;

/// Two solutions whose upper-link angles all agree within this (rad) are the same mode.
pub(crate) const DUPLICATE_TOL: f64 = 1e-7;

/// Overlap of the two charts beyond |t| = 1 (t = tan(φ3/2) and s = cot(φ3/2)).
const CHART_OVERLAP: f64 = 1e-3;

/// Pairs (φ1, φ2) other than the best are refined too when |E12| (non-dimensional) is below this.
const PAIR_TOL: f64 = 1e-4;

/// When the best pair fails or repeats a known mode, other pairs with |E12| (non-dimensional)
/// below this are tried.
const RETRY_TOL: f64 = 1e-3;

/// Half-width (rad) of the window of φ3 searched on the original equations around a touching
/// candidate or an unexplained root, and its number of steps (a step of 4.7e-4 rad).
const LOCAL_SWEEP_HALF_WIDTH: f64 = 0.03;
const LOCAL_SWEEP: usize = 128;
/// A refined φ3 farther than this (rad) from its polynomial root marks a poorly located root.
const MOVED_TOL: f64 = 1e-7;
/// Two refined modes whose φ3 agree within this (rad) explain a multiple root of the
/// polynomial within [`NEAR_PHI3`] (rad) of them.
const SHARED_PHI3_TOL: f64 = 1e-9;
const NEAR_PHI3: f64 = 1e-4;
/// Steps of the whole-circle search after a parity failure (3.1e-3 rad).
const GLOBAL_SWEEP: usize = 2048;

/// A mode is flagged singular when 1/(‖J‖_F ‖J⁻¹‖_F) of its closure Jacobian (a reciprocal
/// condition number, within a factor 3 of σ_min/σ_max) is below this.
pub(crate) const SINGULAR_TOL: f64 = 1e-2;

/// An unproven mode is merged with every mode within this many times its own reciprocal
/// condition number (rad): near a fold the two merging roots lie about 2σ_min/|J′| apart.
const FOLD_MERGE_FACTOR: f64 = 10.0;
/// ... and at least this distance (rad).
const FOLD_MERGE_MIN: f64 = 1e-5;

/// Singular values of the closure Jacobian below this fraction of the largest count towards
/// the corank of a singular root ([`Legs::multiplicity`]).
const CORANK_TOL: f64 = 1e-4;
/// A singular root is triple (a cusp) when the second derivative of its reduced equation is
/// below this fraction of the largest singular value of the Jacobian.
const CUSP_TOL: f64 = 1e-6;

/// [`Legs::refine`] (fast path) stops once βKδ² of its last step is below this (rad): the
/// root then lies within about 5e-18 rad of the refined point, below the rounding of its
/// unit vectors (1.1e-16).
const CONVERGED: f64 = 1e-17;

/// Newton iterations allowed (they converge in 1–3 except next to a double root).
const MAX_NEWTON: usize = 60;

/// The pairs (i, k) of the distance equations E12, E23, E31 (0-based legs).
const PAIRS: [(usize, usize); 3] = [(0, 1), (1, 2), (2, 0)];

/// One assembly mode of the platform.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FkSolution {
    /// The platform pose: O7 is the centroid of the three sphere centres, u points from O7 to
    /// S_1, w = (S_2 − S_1) × (S_3 − S_1) normalised (base frame, m and rad).
    pub pose: Pose,
    /// The joints: the given θ and the upper link angles φ_i (rad), wrapped to (−π, π], with
    /// each leg's mode and serial-singularity flag ([`JointConfiguration::from_angles`]).
    pub joints: JointConfiguration,
    /// max over the three pairs of |(|S_i − S_k|² − 3p²)| (m²), on the refined sphere centres.
    pub residual: f64,
    /// The working mode of the legs by the sign of sin(φ_i − θ_i) formed from unit vectors;
    /// `None` only if a leg is exactly stretched or folded.
    pub mode: Option<WorkingMode>,
    /// How many assembly modes coincide in this pose: 1 for a simple root of the distance
    /// equations (its existence proven by the Newton–Kantorovich test), k ≥ 2 for a multiple
    /// root (k approximate roots of the elimination polynomial refined into one pose) or for a
    /// near-fold double root that could not be proven real (reported as 2). The sum over the
    /// solutions is the number of real roots, with multiplicity, that were found.
    pub multiplicity: usize,
    /// Whether the closure Jacobian ∂(E12, E23, E31)/∂(φ1, φ2, φ3) is ill-conditioned here
    /// (reciprocal condition number below `SINGULAR_TOL`): a fold of the assembly
    /// (parallel singularity) at or near this pose. Always true when `multiplicity` > 1.
    pub singular: bool,
}

/// The assembly modes of one θ: a fixed-capacity, allocation-free list, sorted by O7z
/// descending, then ψx, ψy, ψz ascending. Two lists are equal when their solutions are.
#[derive(Clone, Copy)]
pub struct FkSolutions {
    /// `items[..len]` are initialised; the slots past them are never written (nor read).
    items: [MaybeUninit<FkSolution>; MAX_ASSEMBLY_MODES],
    len: usize,
}

impl FkSolutions {
    /// The first `len` of `items`, which must all be initialised.
    fn from_parts(items: [MaybeUninit<FkSolution>; MAX_ASSEMBLY_MODES], len: usize) -> Self {
        assert!(len <= MAX_ASSEMBLY_MODES);
        FkSolutions { items, len }
    }
    /// The solutions as a slice.
    pub fn as_slice(&self) -> &[FkSolution] {
        let init = &self.items[..self.len];
        // SAFETY: every constructor (`from_parts`, from `assemble` and `assemble_reference`)
        // initialises `items[..len]`, and nothing changes them afterwards; MaybeUninit<T> has
        // the layout of T, so the initialised prefix is a valid [FkSolution].
        unsafe { std::slice::from_raw_parts(init.as_ptr().cast::<FkSolution>(), init.len()) }
    }
    /// Number of real assembly modes.
    pub fn len(&self) -> usize {
        self.len
    }
    /// Whether there is none (never the case for a successful [`forward_kinematics`]).
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }
    /// Iterates over the solutions.
    pub fn iter(&self) -> std::slice::Iter<'_, FkSolution> {
        self.as_slice().iter()
    }
}

impl PartialEq for FkSolutions {
    fn eq(&self, other: &Self) -> bool {
        self.as_slice() == other.as_slice()
    }
}

impl std::fmt::Debug for FkSolutions {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_list().entries(self.as_slice()).finish()
    }
}

impl std::ops::Deref for FkSolutions {
    type Target = [FkSolution];
    fn deref(&self) -> &[FkSolution] {
        self.as_slice()
    }
}

impl<'a> IntoIterator for &'a FkSolutions {
    type Item = &'a FkSolution;
    type IntoIter = std::slice::Iter<'a, FkSolution>;
    fn into_iter(self) -> Self::IntoIter {
        self.iter()
    }
}

/// The three distance equations of one θ in non-dimensional form (lengths / L).
#[derive(Debug, Clone, Copy)]
struct DistanceEquations {
    /// G_12, G_23, G_31 (see the module documentation).
    g: [[[f64; 3]; 3]; 3],
}

/// (1, c, s) of a unit vector (c, s).
#[inline]
fn v3(cs: [f64; 2]) -> [f64; 3] {
    [1.0, cs[0], cs[1]]
}

/// d(1, c, s)/dφ = (0, −s, c).
#[inline]
fn dv3(cs: [f64; 2]) -> [f64; 3] {
    [0.0, -cs[1], cs[0]]
}

/// xᵀ G y.
#[inline]
fn bilinear(x: &[f64; 3], g: &[[f64; 3]; 3], y: &[f64; 3]) -> f64 {
    let mut acc = 0.0;
    for p in 0..3 {
        acc += x[p] * (g[p][0] * y[0] + g[p][1] * y[1] + g[p][2] * y[2]);
    }
    acc
}

// The forms of the refinement, written for the pattern of G_ik (G[1][2] = G[2][1] = 0) and
// of their arguments (1, c, s) and (0, −s, c): the sums of [`bilinear`] in the same order
// with the products by an exact 0 or 1 left out, so the values are those of [`bilinear`]
// (up to the sign of an exact zero; a unit test compares them).

/// v_iᵀ G v_k with v = (1, c, s): [`bilinear`]`(&v3(i), g, &v3(k))`.
#[inline(always)]
fn form_vv(g: &[[f64; 3]; 3], i: [f64; 2], k: [f64; 2]) -> f64 {
    let r0 = (g[0][0] + g[0][1] * k[0]) + g[0][2] * k[1];
    let r1 = g[1][0] + g[1][1] * k[0];
    let r2 = g[2][0] + g[2][2] * k[1];
    (r0 + i[0] * r1) + i[1] * r2
}

/// v_i′ᵀ G v_k: [`bilinear`]`(&dv3(i), g, &v3(k))`, the derivative of [`form_vv`] in φ_i.
#[inline(always)]
fn form_dv_v(g: &[[f64; 3]; 3], i: [f64; 2], k: [f64; 2]) -> f64 {
    let r1 = g[1][0] + g[1][1] * k[0];
    let r2 = g[2][0] + g[2][2] * k[1];
    -i[1] * r1 + i[0] * r2
}

/// v_iᵀ G v_k′: [`bilinear`]`(&v3(i), g, &dv3(k))`, the derivative of [`form_vv`] in φ_k.
#[inline(always)]
fn form_v_dv(g: &[[f64; 3]; 3], i: [f64; 2], k: [f64; 2]) -> f64 {
    let r0 = g[0][1] * -k[1] + g[0][2] * k[0];
    let r1 = g[1][1] * -k[1];
    let r2 = g[2][2] * k[0];
    (r0 + i[0] * r1) + i[1] * r2
}

/// x·y for the polynomials x of 2(4 − m) + 1 and y of 2m + 1 coefficients (m ≤ 4), both
/// padded to 9: the product has 9. Dispatched to fixed sizes so that each product is
/// unrolled; the sums are those of [`mul`].
#[inline]
fn mul_padded(x: &[f64; 9], y: &[f64; 9], m: usize) -> [f64; 9] {
    #[inline(always)]
    fn fixed<const A: usize, const B: usize>(x: &[f64; 9], y: &[f64; 9]) -> [f64; 9] {
        let (xa, yb) = (x.first_chunk::<A>(), y.first_chunk::<B>());
        match (xa, yb) {
            (Some(xa), Some(yb)) => mul(xa, yb),
            _ => [0.0; 9],
        }
    }
    match m {
        0 => fixed::<9, 1>(x, y),
        1 => fixed::<7, 3>(x, y),
        2 => fixed::<5, 5>(x, y),
        3 => fixed::<3, 7>(x, y),
        _ => fixed::<1, 9>(x, y),
    }
}

/// x·q for a quadratic q, x padded to 9 coefficients of which the first `N` (at most 7) may
/// be non-zero: the sums of the product with all 7 leading coefficients of x, without the
/// products by its zero padding (the same values; a unit test compares them).
#[inline(always)]
fn mul_quadratic<const N: usize>(x: &[f64; 9], q: &[f64; 3]) -> [f64; 9] {
    let mut out = [0.0; 9];
    for i in 0..N {
        out[i] += x[i] * q[0];
        out[i + 1] += x[i] * q[1];
        out[i + 2] += x[i] * q[2];
    }
    out
}

/// acc += a·b with the coefficients of the product in pairs: acc[p] holds those of t^(2p) and
/// t^(2p+1). b is given padded, b_pad[x + 1] = b[x] with one zero before it and zeros after
/// (so that a pair whose lanes straddle an end of the product of a_i adds a_i·0 there, for
/// finite a_i leaving a lane unchanged: an accumulator that starts at +0.0 never holds
/// −0.0), as its even pairs `b_even[k]` = (b_pad[2k], b_pad[2k + 1]); the odd pairs
/// (b_pad[2k + 1], b_pad[2k + 2]) are formed from two even ones in registers, so that no
/// pair is read from memory across two scalar stores. Each coefficient receives the products
/// a_i·b_(t−i) in ascending i, as in [`mul_add_lanes`], so the same sums.
// The pair index p also places the pairs of b it multiplies: a range loop says so.
#[allow(clippy::needless_range_loop)]
#[inline(always)]
fn mul_add_pairs<const A: usize, const B: usize, const K: usize, const P: usize>(
    acc: &mut [f64x2; P],
    a: &[f64; A],
    b_even: &[f64x2; K],
) {
    const {
        assert!(
            2 * K >= B + 3 && 2 * P >= A + B - 1,
            "padding and pairs must cover the product"
        )
    };
    for (i, &ai) in a.iter().enumerate() {
        let s = f64x2::splat(ai);
        for p in i / 2..=(i + B - 1) / 2 {
            // (b_pad[x], b_pad[x + 1]) = (b[2p − i], b[2p + 1 − i]).
            let x = 2 * p + 1 - i;
            let pair = if x % 2 == 0 {
                b_even[x / 2]
            } else {
                let (lo, hi) = (b_even[x / 2].to_array(), b_even[x / 2 + 1].to_array());
                f64x2::new([lo[1], hi[0]])
            };
            acc[p] += s * pair;
        }
    }
}

impl DistanceEquations {
    /// `cs_theta[i]` = (cos θ_i, sin θ_i); `length` = L.
    fn new(model: &Model, cs_theta: &[[f64; 2]; 3], length: f64) -> DistanceEquations {
        let b = model.b() / length;
        let p = model.p() / length;
        let l1 = model.l1() / length;
        let l2 = model.l2() / length;
        // R_i = b + l1 cos θ_i, H_i = −l1 sin θ_i: elbow position in the plane of leg i.
        let rr = cs_theta.map(|[c, _]| b + l1 * c);
        let hh = cs_theta.map(|[_, s]| -l1 * s);
        let l22 = l2 * l2;
        let g = PAIRS.map(|(i, k)| {
            let (ri, hi, rk, hk) = (rr[i], hh[i], rr[k], hh[k]);
            let kk = ri * ri + hi * hi + rk * rk + hk * hk + 2.0 * l22 + ri * rk
                - 2.0 * hi * hk
                - 3.0 * p * p;
            let a_i = l2 * (2.0 * ri + rk);
            let b_i = 2.0 * l2 * (hk - hi);
            let a_k = l2 * (2.0 * rk + ri);
            let b_k = 2.0 * l2 * (hi - hk);
            [[kk, a_k, b_k], [a_i, l22, 0.0], [b_i, 0.0, -2.0 * l22]]
        });
        DistanceEquations { g }
    }

    /// (E12, E23, E31) at unit vectors (c_i, s_i).
    #[inline]
    fn residuals(&self, cs: &[[f64; 2]; 3]) -> [f64; 3] {
        std::array::from_fn(|q| {
            let (i, k) = PAIRS[q];
            form_vv(&self.g[q], cs[i], cs[k])
        })
    }

    /// [`DistanceEquations::residuals`] by the general [`bilinear`] form (the reference).
    #[cfg(test)]
    fn residuals_reference(&self, cs: &[[f64; 2]; 3]) -> [f64; 3] {
        let v = cs.map(v3);
        std::array::from_fn(|q| {
            let (i, k) = PAIRS[q];
            bilinear(&v[i], &self.g[q], &v[k])
        })
    }

    /// M = Tᵀ G T for pair q: (1 + t_i²)(1 + t_k²) E_ik = Σ M[m][n] t_i^m t_k^n, written for
    /// the pattern of T (rows (1, 0, 1), (1, 0, −1), (0, 2, 0)) and of G (G[1][2] = G[2][1] =
    /// 0): the sums of [`DistanceEquations::half_angle_reference`] in the same order, with the
    /// products by 0 left out and those by ±1, 2 (exact) written as such, so the values are
    /// the same (up to the sign of an exact zero; a unit test compares them).
    #[inline]
    fn half_angle(&self, q: usize) -> [[f64; 3]; 3] {
        let g = &self.g[q];
        let (g00, g01, g02) = (g[0][0], g[0][1], g[0][2]);
        let (g10, g11, g20, g22) = (g[1][0], g[1][1], g[2][0], g[2][2]);
        [
            [
                ((g00 + g01) + g10) + g11,
                2.0 * g02,
                ((g00 - g01) + g10) - g11,
            ],
            [2.0 * g20, 4.0 * g22, 2.0 * g20],
            [
                ((g00 + g01) - g10) - g11,
                2.0 * g02,
                ((g00 - g01) - g10) + g11,
            ],
        ]
    }

    /// [`DistanceEquations::half_angle`] by the general triple product (the reference).
    #[cfg(test)]
    fn half_angle_reference(&self, q: usize) -> [[f64; 3]; 3] {
        // Rows of T: coefficients of (1 + t²), (1 − t²), 2t over (1, t, t²).
        const T: [[f64; 3]; 3] = [[1.0, 0.0, 1.0], [1.0, 0.0, -1.0], [0.0, 2.0, 0.0]];
        let g = &self.g[q];
        let mut m = [[0.0; 3]; 3];
        for (mi, row) in m.iter_mut().enumerate() {
            for (ni, out) in row.iter_mut().enumerate() {
                let mut acc = 0.0;
                for p in 0..3 {
                    for r in 0..3 {
                        acc += T[p][mi] * g[p][r] * T[r][ni];
                    }
                }
                *out = acc;
            }
        }
        m
    }

    /// Res(t3), ascending coefficients (module documentation, "Elimination"): the sums of
    /// [`DistanceEquations::polynomial_reference`] in the same order, each coefficient pair
    /// (2p, 2p + 1) of `inner` and of `res` held in one `f64x2` across all its terms instead of
    /// loaded and stored for each product ([`mul_add_pairs`], its second factor passed as
    /// pairs formed in registers), so the same bits (a unit test compares the two).
    fn polynomial(&self) -> [f64; 17] {
        let (q, pw, acp) = self.elimination_factors();
        let mut res = [f64x2::ZERO; 9];
        for k in 0..5 {
            let mut inner = [f64x2::ZERO; 7];
            for j in 0..=k {
                let m = k - j;
                let w = mul_padded(&acp[4 - k][j], &pw[m], m);
                // The even pairs of (0, w_0, …, w_8, 0, 0).
                let w_even: [f64x2; 6] = std::array::from_fn(|k| match k {
                    0 => f64x2::new([0.0, w[0]]),
                    5 => f64x2::ZERO,
                    _ => f64x2::new([w[2 * k - 1], w[2 * k]]),
                });
                mul_add_pairs::<5, 9, 6, 7>(&mut inner, &q[j], &w_even);
            }
            // The even pairs of (0, c_0, …, c_12, 0, 0) for the 13 coefficients c of `inner`
            // (its 14th lane, a zero, left out): (c_(2k−1), c_2k) from two of its pairs.
            let inner_even: [f64x2; 8] = std::array::from_fn(|k| match k {
                0 => f64x2::new([0.0, inner[0].to_array()[0]]),
                7 => f64x2::ZERO,
                _ => f64x2::new([inner[k - 1].to_array()[1], inner[k].to_array()[0]]),
            });
            mul_add_pairs::<5, 13, 8, 9>(&mut res, &q[k], &inner_even);
        }
        let mut out = [0.0; 17];
        for (p, pair) in res.iter().enumerate() {
            let [lo, hi] = pair.to_array();
            out[2 * p] = lo;
            if p < 8 {
                out[2 * p + 1] = hi;
            }
        }
        out
    }

    /// [`DistanceEquations::polynomial`] by products loaded and stored coefficient by
    /// coefficient (the reference of the tests).
    #[cfg(test)]
    fn polynomial_reference(&self) -> [f64; 17] {
        let (q, pw, acp) = self.elimination_factors();
        // Res = Σ_k q_k · Σ_{j≤k} q_j W_jk with W_jk = a^(4−k) c^j P_(k−j) (degree 8):
        // Σ_j q_j² a^(4−j) c^j + Σ_{j<k} q_j q_k a^(4−k) c^j P_(k−j).
        let mut res = [0.0; 17];
        for k in 0..5 {
            let mut inner = [0.0; 13];
            for j in 0..=k {
                let m = k - j;
                let w = mul_padded(&acp[4 - k][j], &pw[m], m);
                mul_add_lanes(&mut inner, &q[j], &w);
            }
            mul_add_lanes(&mut res, &q[k], &inner);
        }
        res
    }

    /// The factors of Res(t3): q_j(t3) (Q = Σ_j q_j t2^j), the power sums P_m and the products
    /// a^i c^j (module documentation, "Elimination"); Res = Σ_k q_k · Σ_{j≤k} q_j W_jk with
    /// W_jk = a^(4−k) c^j P_(k−j) (degree 8).
    #[allow(clippy::type_complexity)]
    #[inline(always)]
    fn elimination_factors(&self) -> ([[f64; 5]; 5], [[f64; 9]; 5], [[[f64; 9]; 5]; 5]) {
        let m12 = self.half_angle(0);
        let m23 = self.half_angle(1);
        let m31 = self.half_angle(2);
        // E12 = A t1² + B t1 + C, coefficients over t2.
        let (ca, cb, cc) = (m12[2], m12[1], m12[0]);
        // E31 = A′ t1² + B′ t1 + C′, coefficients over t3 (t1 is the second index of M31).
        let col = |n: usize| [m31[0][n], m31[1][n], m31[2][n]];
        let (pa, pb, pc) = (col(2), col(1), col(0));
        // X = A C′ − A′ C, Y = A B′ − A′ B, Z = B C′ − B′ C as [t2 power][t3 power].
        let outer = |f: &[f64; 3], g: &[f64; 3], h: &[f64; 3], k: &[f64; 3]| {
            let mut o = [[0.0; 3]; 3];
            for j in 0..3 {
                for l in 0..3 {
                    o[j][l] = f[j] * g[l] - h[j] * k[l];
                }
            }
            o
        };
        let x = outer(&ca, &pc, &cc, &pa);
        let y = outer(&ca, &pb, &cb, &pa);
        let z = outer(&cb, &pc, &cc, &pb);
        // Q = X² − Y Z, bivariate of degree 4 × 4: q[j] is the coefficient of t2^j over t3.
        let mut q = [[0.0; 5]; 5];
        for j1 in 0..3 {
            for j2 in 0..3 {
                mul_add_lanes(&mut q[j1 + j2], &x[j1], &x[j2]);
                mul_sub(&mut q[j1 + j2], &y[j1], &z[j2]);
            }
        }
        // E23 = a t2² + b t2 + c, coefficients over t3.
        let (a, b, c) = (m23[2], m23[1], m23[0]);
        // Power sums P_m = a^m (r1^m + r2^m), with P_0 := 1 for the diagonal terms below.
        let b2: [f64; 5] = mul(&b, &b);
        let ac: [f64; 5] = mul(&a, &c);
        let mut pw = [[0.0; 9]; 5];
        pw[0][0] = 1.0;
        for k in 0..3 {
            pw[1][k] = -b[k];
        }
        for k in 0..5 {
            pw[2][k] = b2[k] - 2.0 * ac[k];
        }
        // P3 = −b³ + 3abc = b (3ac − b²)
        let mut t5 = [0.0; 5];
        for k in 0..5 {
            t5[k] = 3.0 * ac[k] - b2[k];
        }
        let p3: [f64; 7] = mul(&b, &t5);
        pw[3][..7].copy_from_slice(&p3);
        // P4 = b⁴ − 4ab²c + 2a²c² = (b²)² − 4 (ac) b² + 2 (ac)²
        let mut p4: [f64; 9] = mul(&b2, &b2);
        let acb2: [f64; 9] = mul(&ac, &b2);
        let ac2: [f64; 9] = mul(&ac, &ac);
        for k in 0..9 {
            p4[k] += -4.0 * acb2[k] + 2.0 * ac2[k];
        }
        pw[4] = p4;
        // a^i c^j for i + j = 4 − m, padded to degree 8: acp[i][j] = acp[i][j − 1]·c
        // (j > 0) or acp[i − 1][0]·a, whose factor has 2(i + j) − 1 coefficients.
        let mut acp = [[[0.0; 9]; 5]; 5];
        acp[0][0][0] = 1.0;
        acp[0][1] = mul_quadratic::<1>(&acp[0][0], &c);
        acp[0][2] = mul_quadratic::<3>(&acp[0][1], &c);
        acp[0][3] = mul_quadratic::<5>(&acp[0][2], &c);
        acp[0][4] = mul_quadratic::<7>(&acp[0][3], &c);
        acp[1][0] = mul_quadratic::<1>(&acp[0][0], &a);
        acp[1][1] = mul_quadratic::<3>(&acp[1][0], &c);
        acp[1][2] = mul_quadratic::<5>(&acp[1][1], &c);
        acp[1][3] = mul_quadratic::<7>(&acp[1][2], &c);
        acp[2][0] = mul_quadratic::<3>(&acp[1][0], &a);
        acp[2][1] = mul_quadratic::<5>(&acp[2][0], &c);
        acp[2][2] = mul_quadratic::<7>(&acp[2][1], &c);
        acp[3][0] = mul_quadratic::<5>(&acp[2][0], &a);
        acp[3][1] = mul_quadratic::<7>(&acp[3][0], &c);
        acp[4][0] = mul_quadratic::<7>(&acp[3][0], &a);
        (q, pw, acp)
    }
}

/// The characteristic length L = max(b, p, l1, l2) (m) used to make the equations dimensionless.
fn characteristic_length(model: &Model) -> f64 {
    model.b().max(model.p()).max(model.l1()).max(model.l2())
}

/// The elimination polynomial of θ: ascending coefficients in t3 = tan(φ3/2) of the degree-16
/// resultant whose real roots are the φ3 of the assembly modes (module documentation). Its
/// scale is arbitrary (lengths are divided by L = max(b, p, l1, l2)); a root at φ3 = 180° shows
/// as a vanishing leading coefficient. Exposed for cross-checks (e.g. a companion eigen-solve).
pub fn elimination_polynomial(model: &Model, theta: &[f64; 3]) -> [f64; 17] {
    let cs_theta = theta.map(|t| [t.cos(), t.sin()]);
    DistanceEquations::new(model, &cs_theta, characteristic_length(model)).polynomial()
}

/// Unit vector (c, s) solving h0 + h1 c + h2 s = 0, both solutions; `None` if there is no
/// real one (beyond a round-off margin at tangency). The scalar form of [`solve_angle2`], for
/// the references of the tests.
#[cfg(test)]
fn solve_angle(h: &[f64; 3]) -> Option<[[f64; 2]; 2]> {
    let rho2 = h[1] * h[1] + h[2] * h[2];
    if rho2 == 0.0 {
        return None;
    }
    let mut disc = rho2 - h[0] * h[0];
    if disc < 0.0 {
        if disc < -1e-8 * rho2 {
            return None;
        }
        disc = 0.0;
    }
    let sq = disc.sqrt();
    let (c0, s0) = (-h[0] * h[1] / rho2, -h[0] * h[2] / rho2);
    let (dc, ds) = (-h[2] * sq / rho2, h[1] * sq / rho2);
    Some([[c0 + dc, s0 + ds], [c0 - dc, s0 - ds]])
}

/// One θ: the distance equations and the base-frame geometry of the legs.
struct Legs<'a> {
    model: &'a Model,
    /// (cos θ_i, sin θ_i).
    cs_theta: [[f64; 2]; 3],
    eq: DistanceEquations,
    /// Elbows E_i in the base frame (m).
    elbow: [Vector3<f64>; 3],
    /// Acceptance threshold on the residual (m²).
    accept: f64,
    /// max_q Σ|G_q| (non-dimensional): the scale of the distance equations and of their
    /// derivatives ([`Legs::kantorovich`]).
    g_size: f64,
    /// [`Path::Fast`]: [`Legs::refine`] stops after a step that leaves the root closer than
    /// [`CONVERGED`] allows; [`Path::Reference`]: it runs to its plain stopping tests.
    path: Path,
}

impl<'a> Legs<'a> {
    fn new(model: &'a Model, theta: &[f64; 3], path: Path) -> Legs<'a> {
        let cs_theta = theta.map(|t| [t.cos(), t.sin()]);
        let elbow = std::array::from_fn(|i| {
            let [c, s] = cs_theta[i];
            model.radial(i) * (model.b() + model.l1() * c) - Vector3::z() * (model.l1() * s)
        });
        let eq = DistanceEquations::new(model, &cs_theta, characteristic_length(model));
        let g_size =
            eq.g.map(|g| g.iter().flatten().map(|x| x.abs()).sum::<f64>())
                .into_iter()
                .fold(0.0, f64::max);
        Legs {
            model,
            cs_theta,
            eq,
            elbow,
            accept: ACCEPT_RESIDUAL * 3.0 * model.p() * model.p(),
            g_size,
            path,
        }
    }

    /// Base-frame sphere centres S_i = E_i + Z(α_i)·(l2 cos φ_i, 0, −l2 sin φ_i) (m).
    fn sphere_centres(&self, cs: &[[f64; 2]; 3]) -> [Vector3<f64>; 3] {
        let l2 = self.model.l2();
        std::array::from_fn(|i| {
            self.elbow[i] + self.model.radial(i) * (l2 * cs[i][0]) - Vector3::z() * (l2 * cs[i][1])
        })
    }

    /// max over pairs of |(|S_i − S_k|² − 3p²)| (m²).
    fn residual(&self, s: &[Vector3<f64>; 3]) -> f64 {
        let side2 = 3.0 * self.model.p() * self.model.p();
        PAIRS
            .iter()
            .map(|&(i, k)| ((s[i] - s[k]).norm_squared() - side2).abs())
            .fold(0.0, f64::max)
    }

    /// Newton's method on (E12, E23, E31) in (φ1, φ2, φ3), with the analytic Jacobian
    /// ∂E_ik/∂φ_i = (0, −s_i, c_i)·G_ik v_k, ∂E_ik/∂φ_k = v_iᵀ G_ik (0, −s_k, c_k). Its pattern
    /// is cyclic,
    ///
    /// ```text
    ///   J = | j11 j12  0  |     det J = j11 j22 j33 + j12 j23 j31,
    ///       |  0  j22 j23 |     δ = adj(J)·(−E) / det J (written out below).
    ///       | j31  0  j33 |
    /// ```
    ///
    /// Each step turns (c_i, s_i) by δ_i along the tangent and renormalises (the angle moves
    /// by atan δ_i, which keeps the quadratic rate).
    ///
    /// Returns the last step taken ([`LastStep`]), from which [`Legs::gate`] proves a
    /// well-conditioned root without the full test; `None` if no finite step was taken.
    fn refine(&self, cs: &mut [[f64; 2]; 3]) -> Option<LastStep> {
        let g = &self.eq.g;
        let mut last = None;
        for _ in 0..MAX_NEWTON {
            let f = self.eq.residuals(cs);
            if f[0].abs().max(f[1].abs()).max(f[2].abs()) <= 1e-16 {
                return last;
            }
            let j11 = form_dv_v(&g[0], cs[0], cs[1]);
            let j12 = form_v_dv(&g[0], cs[0], cs[1]);
            let j22 = form_dv_v(&g[1], cs[1], cs[2]);
            let j23 = form_v_dv(&g[1], cs[1], cs[2]);
            let j33 = form_dv_v(&g[2], cs[2], cs[0]);
            let j31 = form_v_dv(&g[2], cs[2], cs[0]);
            let det = j11 * j22 * j33 + j12 * j23 * j31;
            let r = [-f[0], -f[1], -f[2]];
            let d = [
                (j22 * j33 * r[0] - j12 * j33 * r[1] + j12 * j23 * r[2]) / det,
                (j23 * j31 * r[0] + j11 * j33 * r[1] - j11 * j23 * r[2]) / det,
                (-j22 * j31 * r[0] + j12 * j31 * r[1] + j11 * j22 * r[2]) / det,
            ];
            if !d.iter().all(|x| x.is_finite()) {
                return None;
            }
            for i in 0..3 {
                let (c, s) = (cs[i][0] - d[i] * cs[i][1], cs[i][1] + d[i] * cs[i][0]);
                let n = (c * c + s * s).sqrt();
                cs[i] = [c / n, s / n];
            }
            let step = d[0].abs().max(d[1].abs()).max(d[2].abs());
            last = Some(LastStep {
                j: [j11, j12, j22, j23, j33, j31],
                det,
                step,
                gated: false,
            });
            if step <= 1e-15 {
                return last;
            }
            if self.path == Path::Fast {
                // The step just taken proves its own convergence (Newton–Kantorovich at the
                // point it started from, [`Legs::gate`]): with β = ‖J⁻¹‖∞ (the rows of adj J
                // over |det J|) and K = 4 max_q Σ|G_q|, the root lies within βKδ²/2 (to first
                // order in h = βKδ) of the new point. Below [`CONVERGED`] another step would
                // only move it by its rounding. Only at a root that the gate proves (a
                // well-conditioned one): elsewhere the refinement is the reference's.
                let row0 = (j22 * j33).abs() + (j12 * j33).abs() + (j12 * j23).abs();
                let row1 = (j23 * j31).abs() + (j11 * j33).abs() + (j11 * j23).abs();
                let row2 = (j22 * j31).abs() + (j12 * j31).abs() + (j11 * j22).abs();
                let beta = row0.max(row1).max(row2) / det.abs();
                if let Some(l) = last.as_mut() {
                    if beta * 4.0 * self.g_size * step * step <= CONVERGED && self.gate(l) {
                        l.gated = true;
                        return last;
                    }
                }
            }
        }
        last
    }
}

/// The last Newton step of [`Legs::refine`]: the closure Jacobian at the point x_k it started
/// from (its six non-zero entries j11, j12, j22, j23, j33, j31 and its determinant) and the
/// max-norm of the step δ = −J(x_k)⁻¹ F(x_k) (rad). The refined point x_f is x_k turned by
/// atan δ_i, so |x_f − x_k|∞ ≤ `step`.
#[derive(Debug, Clone, Copy)]
struct LastStep {
    j: [f64; 6],
    det: f64,
    step: f64,
    /// Whether [`Legs::refine`] already found that [`Legs::gate`] passes on this step.
    gated: bool,
}

/// The gate ([`Legs::gate`]) proves a root only when its Kantorovich quantity at x_k is below
/// this (the full test needs ½): a margin, so that the gate never accepts a root the full test
/// at x_f would reject (at a regular root both are about 1e-15).
const GATE_H: f64 = 1e-3;
/// ... and when its lower bound on the reciprocal condition number at x_f is at least this
/// many times [`SINGULAR_TOL`], so that `singular` is certainly false there.
const GATE_RCOND_FACTOR: f64 = 2.0;

/// The outcome of the Newton–Kantorovich test at one approximate root.
#[derive(Debug, Clone, Copy)]
struct Kantorovich {
    /// An exact real root provably lies within `radius` (rad, max-norm) of the point.
    proven: bool,
    /// 1/(‖J‖_F ‖J⁻¹‖_F): a reciprocal condition number of the closure Jacobian (0 if singular).
    rcond: f64,
}

impl Legs<'_> {
    /// The closure Jacobian ∂(E12, E23, E31)/∂(φ1, φ2, φ3) (non-dimensional, per rad): row q
    /// has ∂E_ik/∂φ_i = (0, −s_i, c_i)·G_ik v_k and ∂E_ik/∂φ_k = v_iᵀ G_ik (0, −s_k, c_k).
    fn jacobian(&self, cs: &[[f64; 2]; 3]) -> Matrix3<f64> {
        let g = &self.eq.g;
        let mut j = Matrix3::zeros();
        for (q, &(i, k)) in PAIRS.iter().enumerate() {
            j[(q, i)] = form_dv_v(&g[q], cs[i], cs[k]);
            j[(q, k)] = form_v_dv(&g[q], cs[i], cs[k]);
        }
        j
    }

    /// The multiplicity of a singular root at (c_i, s_i), from the local structure of the
    /// distance equations. With J = U Σ Vᵀ, the corank c is 1 plus the number of the other
    /// singular values below [`CORANK_TOL`]·σ_max. For c = 1 the equations reduce
    /// (Lyapunov–Schmidt) to one equation g(s) = u3ᵀ F(x0 + s v3 + …) whose second derivative
    /// at the root is κ = u3ᵀ D²F[v3, v3]: the root is double (a fold, g ≈ κ s²/2) when κ is
    /// not negligible, triple (a cusp) when it is. For c ≥ 2 the reduced equations have no
    /// linear part, and 2^c (Bézout's bound for quadratics, the generic value) is reported.
    fn multiplicity(&self, cs: &[[f64; 2]; 3]) -> usize {
        let svd = self.jacobian(cs).svd(true, true);
        let (Some(u), Some(vt)) = (svd.u, svd.v_t) else {
            return 2;
        };
        let sv = svd.singular_values;
        let k = sv.imin();
        let smax = sv.max();
        let corank = 1
            + (0..3)
                .filter(|&i| i != k && sv[i] < CORANK_TOL * smax)
                .count();
        if corank >= 2 {
            return 1 << corank;
        }
        // D²F[w, w] for E_q = v_iᵀ G_q v_k with v″ = (0, −c, −s).
        let w = vt.row(k);
        let g = &self.eq.g;
        let v = cs.map(v3);
        let dv = cs.map(dv3);
        let ddv = cs.map(|[c, s]| [0.0, -c, -s]);
        let d2: [f64; 3] = std::array::from_fn(|q| {
            let (i, kk) = PAIRS[q];
            w[i] * w[i] * bilinear(&ddv[i], &g[q], &v[kk])
                + 2.0 * w[i] * w[kk] * bilinear(&dv[i], &g[q], &dv[kk])
                + w[kk] * w[kk] * bilinear(&v[i], &g[q], &ddv[kk])
        });
        let kappa = u[(0, k)] * d2[0] + u[(1, k)] * d2[1] + u[(2, k)] * d2[2];
        if kappa.abs() < CUSP_TOL * smax {
            3
        } else {
            2
        }
    }

    /// The Newton–Kantorovich test at (c_i, s_i), in the max-norm on (φ1, φ2, φ3). With
    /// β = ‖J(x0)⁻¹‖, η ≥ ‖J(x0)⁻¹ F(x0)‖ and K a Lipschitz constant of J on the whole torus,
    /// h = β K η ≤ ½ proves that F has a root within (1 − √(1 − 2h))/(βK) of x0, unique within
    /// (1 + √(1 − 2h))/(βK); F is real, so is that root. Bounds used:
    /// - K = 4 max_q Σ|G_q| (each entry of row q is (x)ᵀG_q(y) with x, y among v, v′, v″,
    ///   whose components are at most 1, and depends on two angles);
    /// - F(x0) is inflated by its rounding bound 32ε Σ|G_q|, and β, η by 1 + 100 κ ε
    ///   (κ = ‖J‖ ‖J⁻¹‖) for the rounding of the computed inverse.
    ///
    /// At a regular root h is about 1e-15; near a fold β grows like 1/σ_min, and a point left by
    /// Newton at the bottom of a complex pair's valley (|F| small but no root nearby) fails.
    fn kantorovich(&self, cs: &[[f64; 2]; 3]) -> Kantorovich {
        let j = self.jacobian(cs);
        let f = self.eq.residuals(cs);
        let size = self.g_size;
        let Some(inv) = j.try_inverse() else {
            return Kantorovich {
                proven: false,
                rcond: 0.0,
            };
        };
        let kappa = j.norm() * inv.norm();
        let rcond = 1.0 / kappa;
        if !rcond.is_finite() {
            return Kantorovich {
                proven: false,
                rcond: 0.0,
            };
        }
        let inflate = 1.0 + 100.0 * kappa * f64::EPSILON;
        let row_norm = |m: &Matrix3<f64>| {
            (0..3)
                .map(|r| m.row(r).iter().map(|x| x.abs()).sum::<f64>())
                .fold(0.0, f64::max)
        };
        let beta = row_norm(&inv) * inflate;
        let ferr = 32.0 * f64::EPSILON * size;
        let step = inv * Vector3::new(f[0], f[1], f[2]);
        let eta = (step.amax() + row_norm(&inv) * ferr) * inflate;
        let lipschitz = 4.0 * size;
        let h = beta * lipschitz * eta;
        Kantorovich {
            proven: h <= 0.5,
            rcond,
        }
    }

    /// The cheap test that stands in for [`Legs::kantorovich`] at a well-conditioned root: it
    /// works from the last Newton step of the refinement ([`LastStep`]) and costs about 40 flops
    /// and two square roots, where the full test re-evaluates the residuals and the Jacobian at
    /// the refined point and inverts it (about 300). `true` means the refined point x_f is
    /// certainly an isolated simple root, not flagged singular: exactly what the full test
    /// would conclude there. `false` decides nothing; the full test then runs.
    ///
    /// Why skipping the full test is sound:
    /// - *Existence and uniqueness.* Newton–Kantorovich at x_k, the point the last step started
    ///   from, with the bounds of [`Legs::kantorovich`]: the cyclic pattern of J gives adj J in
    ///   closed form (the products the step itself used), so β = max row sum of |adj J|/|det J|
    ///   = ‖J(x_k)⁻¹‖∞; η = |δ|∞ + β·32ε max_q Σ|G_q| bounds ‖J(x_k)⁻¹F(x_k)‖∞ with the rounding
    ///   of F; both are inflated by 1 + 100κε (κ = ‖J‖_F ‖J⁻¹‖_F) for the rounding of the
    ///   inverse; K = 4 max_q Σ|G_q| on the whole torus. Then h = βKη ≤ [`GATE_H`] (< ½)
    ///   proves an exact real root x* with |x* − x_k|∞ ≤ 2η, unique within 1/(βK) of x_k; and
    ///   |x_f − x_k|∞ ≤ |δ|∞ ≤ η, so x* lies within 3η of the reported point.
    /// - *Not singular.* Each of the six entries of J is (x)ᵀG_q(y) in two angles with x, y
    ///   among v, v′ (components at most 1, derivatives v′, v″ too), so it moves by at most
    ///   2 max_q Σ|G_q| per rad: ‖J(x_f) − J(x_k)‖_F ≤ Δ = 2√6 max_q Σ|G_q|·|δ|∞. With
    ///   a = ‖J(x_k)‖_F and b = ‖J(x_k)⁻¹‖_F = ‖adj J‖_F/|det J|, ‖J(x_f)‖_F ≤ a + Δ and
    ///   ‖J(x_f)⁻¹‖_F ≤ b/(1 − bΔ) when bΔ < 1, so the full test's reciprocal condition number
    ///   at x_f is at least (1 − bΔ)/((a + Δ)b). The gate asks this to be at least
    ///   [`GATE_RCOND_FACTOR`]·[`SINGULAR_TOL`], far beyond the rounding of either computation.
    /// - *Same answer as the full test.* With h at x_k below [`GATE_H`], the full test's h at
    ///   x_f is smaller still (the step converged: F(x_f) = O(Kδ²) or at its rounding floor),
    ///   so it passes too; proven modes with `singular` false are the only modes the gate
    ///   decides, and [`Found::certify`] then treats them exactly as after the full test.
    ///
    /// The gate fails (and the full test runs) only where J is ill-conditioned, the last step
    /// was large, or the refinement took no finite step.
    fn gate(&self, last: &LastStep) -> bool {
        let [j11, j12, j22, j23, j33, j31] = last.j;
        let det = last.det.abs();
        let adj = [
            j22 * j33,
            j12 * j33,
            j12 * j23,
            j23 * j31,
            j11 * j33,
            j11 * j23,
            j22 * j31,
            j12 * j31,
            j11 * j22,
        ];
        let row = |r: usize| adj[3 * r].abs() + adj[3 * r + 1].abs() + adj[3 * r + 2].abs();
        let beta0 = row(0).max(row(1)).max(row(2)) / det;
        let a = last.j.iter().map(|x| x * x).sum::<f64>().sqrt();
        let b = adj.iter().map(|x| x * x).sum::<f64>().sqrt() / det;
        let inflate = 1.0 + 100.0 * a * b * f64::EPSILON;
        let size = self.g_size;
        let beta = beta0 * inflate;
        let eta = (last.step + beta0 * 32.0 * f64::EPSILON * size) * inflate;
        let h = beta * 4.0 * size * eta;
        let delta = 2.0 * 6f64.sqrt() * size * last.step;
        let bd = b * delta;
        h <= GATE_H && bd < 1.0 && 1.0 - bd >= GATE_RCOND_FACTOR * SINGULAR_TOL * (a + delta) * b
    }
}

/// Accepted, refined (c_i, s_i) of the distinct assembly modes found so far.
struct Found {
    cs: [[[f64; 2]; 3]; MAX_ASSEMBLY_MODES],
    /// The base-frame sphere centres of each `cs` ([`Legs::sphere_centres`], m), kept from the
    /// residual test for the output stage.
    centres: [[Vector3<f64>; 3]; MAX_ASSEMBLY_MODES],
    residual: [f64; MAX_ASSEMBLY_MODES],
    /// Set by [`Found::certify`].
    multiplicity: [usize; MAX_ASSEMBLY_MODES],
    /// Set by [`Found::certify`].
    singular: [bool; MAX_ASSEMBLY_MODES],
    /// The last Newton step that produced each mode, for [`Legs::gate`].
    last: [Option<LastStep>; MAX_ASSEMBLY_MODES],
    len: usize,
}

impl Found {
    /// Refines a start and keeps it if it converges to a new mode.
    fn try_add(&mut self, legs: &Legs, cs: [[f64; 2]; 3]) -> Outcome {
        self.try_add_refined(legs, cs).0
    }

    /// [`Found::try_add`], also returning the refined (c_i, s_i).
    fn try_add_refined(&mut self, legs: &Legs, mut cs: [[f64; 2]; 3]) -> (Outcome, [[f64; 2]; 3]) {
        let last = legs.refine(&mut cs);
        (self.add_refined(legs, cs, last), cs)
    }

    fn add_refined(&mut self, legs: &Legs, cs: [[f64; 2]; 3], last: Option<LastStep>) -> Outcome {
        let centres = legs.sphere_centres(&cs);
        let residual = legs.residual(&centres);
        if residual.is_nan() || residual > legs.accept {
            return Outcome::Rejected;
        }
        for m in 0..self.len {
            let same = (0..3).all(|i| {
                let d = [cs[i][0] - self.cs[m][i][0], cs[i][1] - self.cs[m][i][1]];
                d[0] * d[0] + d[1] * d[1] < DUPLICATE_TOL * DUPLICATE_TOL
            });
            if same {
                if residual < self.residual[m] {
                    self.cs[m] = cs;
                    self.centres[m] = centres;
                    self.residual[m] = residual;
                    self.last[m] = last;
                }
                return Outcome::Duplicate;
            }
        }
        if self.len < MAX_ASSEMBLY_MODES {
            self.cs[self.len] = cs;
            self.centres[self.len] = centres;
            self.residual[self.len] = residual;
            self.last[self.len] = last;
            self.len += 1;
        } else if let Some(worst) =
            (0..self.len).max_by(|&a, &b| self.residual[a].total_cmp(&self.residual[b]))
        {
            // More than 16 distinct modes can only be round-off near a continuum: keep the
            // 16 with the smallest residuals.
            if residual < self.residual[worst] {
                self.cs[worst] = cs;
                self.centres[worst] = centres;
                self.residual[worst] = residual;
                self.last[worst] = last;
            }
        }
        Outcome::New
    }

    /// Back substitution from a candidate (c3, s3): φ1 from E31 and φ2 from E23 (two each),
    /// then refinement of the pair with the smallest |E12|, and of any other with |E12| below
    /// [`PAIR_TOL`]. When the best pair refines to a mode already found (or fails), the next
    /// pairs are tried as long as |E12| ≤ [`RETRY_TOL`]: two modes on different branches can
    /// have φ3 closer than the polynomial separates them (seen: 4e-7 rad), and then both
    /// candidates would otherwise pick the same branch. With `exhaustive` (a multiple root,
    /// located only to about ε^(1/m)), every pair with |E12| ≤ [`RETRY_TOL`] is refined.
    fn try_phi3(&mut self, legs: &Legs, cs3: [f64; 2], exhaustive: bool) -> Attempt {
        let mut attempt = Attempt {
            explained: false,
            near: false,
            moved: None,
        };
        let Some(bs) = back_substitute(legs, cs3) else {
            return attempt;
        };
        // The four pairs sorted by |E12|.
        let mut pairs: [(usize, f64); 4] = std::array::from_fn(|k| (k, bs.e12[k].abs()));
        for i in 1..4 {
            let mut j = i;
            while j > 0 && pairs[j].1 < pairs[j - 1].1 {
                pairs.swap(j, j - 1);
                j -= 1;
            }
        }
        let mut found_new = false;
        for (rank, &(k, e)) in pairs.iter().enumerate() {
            if rank == 0 || e <= PAIR_TOL || ((exhaustive || !found_new) && e <= RETRY_TOL) {
                let (outcome, refined) = self.try_add_refined(legs, bs.start(k, cs3));
                found_new |= outcome == Outcome::New;
                if outcome != Outcome::Rejected {
                    attempt.explained = true;
                    let d = [refined[2][0] - cs3[0], refined[2][1] - cs3[1]];
                    let d2 = d[0] * d[0] + d[1] * d[1];
                    if rank == 0 && d2 > MOVED_TOL * MOVED_TOL {
                        attempt.moved = Some(refined[2]);
                    }
                    attempt.near |= d2 < LOCAL_SWEEP_HALF_WIDTH * LOCAL_SWEEP_HALF_WIDTH;
                }
            }
        }
        attempt
    }

    /// Sweep of the four branch functions E12(φ1(φ3), φ2(φ3)) over φ3 ∈ [lo, hi] (rad) with
    /// `n` steps: every sign change between two samples where the branch exists is a root of
    /// the original equations, refined by Newton from the interpolated crossing. This works on
    /// the distance equations directly, without the polynomial, and is the fallback where the
    /// polynomial cannot separate its roots (below).
    fn sweep(&mut self, legs: &Legs, lo: f64, hi: f64, n: usize) {
        let at = |x: f64| {
            let cs3 = [x.cos(), x.sin()];
            back_substitute(legs, cs3).map(|b| (x, cs3, b))
        };
        let mut prev = at(lo);
        for k in 1..=n {
            let cur = at(lo + (hi - lo) * k as f64 / n as f64);
            match (&prev, &cur) {
                (Some((x0, _, b0)), Some((x1, _, b1))) => {
                    for br in 0..4 {
                        let (e0, e1) = (b0.e12[br], b1.e12[br]);
                        if e0 * e1 <= 0.0 && e0 != e1 {
                            let xm = x0 + (x1 - x0) * e0 / (e0 - e1);
                            if let Some((_, cs3, bm)) = at(xm) {
                                self.try_add(legs, bm.start(br, cs3));
                            }
                        }
                    }
                }
                // A branch pair ends between the samples (φ1 or φ2 loses its real solutions):
                // there the two solutions of φ1 (or φ2) merge and the curve E31 = 0 (or
                // E23 = 0) turns back, so E12 on one branch continues as E12 on the other.
                // Opposite signs on the two branches at the last sample bracket a root on
                // that turn.
                (Some((_, cs3, b)), None) | (None, Some((_, cs3, b))) => {
                    for (k0, k1) in [(0, 2), (1, 3), (0, 1), (2, 3)] {
                        if b.e12[k0] * b.e12[k1] <= 0.0 {
                            self.try_add(legs, b.start(k0, *cs3));
                            self.try_add(legs, b.start(k1, *cs3));
                        }
                    }
                }
                (None, None) => {}
            }
            prev = cur;
        }
    }
}

/// φ1 and φ2 from a given φ3 (module documentation, "Back substitution"), with E12 signed on
/// the four branches k = 2a + b (a: solution of φ1, b: solution of φ2).
struct BackSubstitution {
    phi1: [[f64; 2]; 2],
    phi2: [[f64; 2]; 2],
    e12: [f64; 4],
}

impl BackSubstitution {
    /// The start (c_i, s_i) of branch k.
    fn start(&self, k: usize, cs3: [f64; 2]) -> [[f64; 2]; 3] {
        [self.phi1[k / 2], self.phi2[k % 2], cs3]
    }
}

fn back_substitute(legs: &Legs, cs3: [f64; 2]) -> Option<BackSubstitution> {
    let g = &legs.eq.g;
    let [c3, s3] = cs3;
    let lanes = |a: f64, b: f64| f64x2::new([a, b]);
    let (c3, s3) = (f64x2::splat(c3), f64x2::splat(s3));
    // Lane 0: E31 = v3ᵀ G31 v1, the coefficients h1 of (1, c1, s1) are G31ᵀ v3; lane 1: E23 =
    // v2ᵀ G23 v3, the coefficients h2 of (1, c2, s2) are G23 v3 (G[1][2] = G[2][1] = 0: the
    // sums of `back_substitute_reference` without the products by 0 and 1).
    let h = [
        (lanes(g[2][0][0], g[1][0][0]) + c3 * lanes(g[2][1][0], g[1][0][1]))
            + s3 * lanes(g[2][2][0], g[1][0][2]),
        lanes(g[2][0][1], g[1][1][0]) + c3 * lanes(g[2][1][1], g[1][1][1]),
        lanes(g[2][0][2], g[1][2][0]) + s3 * lanes(g[2][2][2], g[1][2][2]),
    ];
    let [phi1, phi2] = solve_angle2(&h)?;
    // E12 on the branches (a, 0) and (a, 1) in the lanes: [`form_vv`] with k = φ2's two
    // solutions side by side.
    let g0 = &g[0];
    let (k0, k1) = (lanes(phi2[0][0], phi2[1][0]), lanes(phi2[0][1], phi2[1][1]));
    let r0 = (f64x2::splat(g0[0][0]) + f64x2::splat(g0[0][1]) * k0) + f64x2::splat(g0[0][2]) * k1;
    let r1 = f64x2::splat(g0[1][0]) + f64x2::splat(g0[1][1]) * k0;
    let r2 = f64x2::splat(g0[2][0]) + f64x2::splat(g0[2][2]) * k1;
    let e = phi1.map(|i| ((r0 + f64x2::splat(i[0]) * r1) + f64x2::splat(i[1]) * r2).to_array());
    let e12 = [e[0][0], e[0][1], e[1][0], e[1][1]];
    Some(BackSubstitution { phi1, phi2, e12 })
}

/// [`solve_angle`] of two equations at once, lane l of `h` holding h_l = (h0, h1, h2): the same
/// operations in each lane, so the same bits; `None` if either has no real solution.
#[inline]
fn solve_angle2(h: &[f64x2; 3]) -> Option<[[[f64; 2]; 2]; 2]> {
    let zero = f64x2::ZERO;
    let rho2 = h[1] * h[1] + h[2] * h[2];
    let disc = rho2 - h[0] * h[0];
    let negative = disc.simd_lt(zero);
    if (rho2.simd_eq(zero) | (negative & disc.simd_lt(f64x2::splat(-1e-8) * rho2))).any() {
        return None;
    }
    let sq = negative.bitselect(zero, disc).sqrt();
    let c0 = -h[0] * h[1] / rho2;
    let s0 = -h[0] * h[2] / rho2;
    let dc = -h[2] * sq / rho2;
    let ds = h[1] * sq / rho2;
    let [c0, s0, dc, ds] = [c0, s0, dc, ds].map(|x| x.to_array());
    Some(std::array::from_fn(|l| {
        [
            [c0[l] + dc[l], s0[l] + ds[l]],
            [c0[l] - dc[l], s0[l] - ds[l]],
        ]
    }))
}

/// [`back_substitute`] by the general forms (the reference of the tests).
#[cfg(test)]
fn back_substitute_reference(legs: &Legs, cs3: [f64; 2]) -> Option<BackSubstitution> {
    let g = &legs.eq.g;
    let v = v3(cs3);
    let h1: [f64; 3] =
        std::array::from_fn(|q| v[0] * g[2][0][q] + v[1] * g[2][1][q] + v[2] * g[2][2][q]);
    let h2: [f64; 3] =
        std::array::from_fn(|p| g[1][p][0] * v[0] + g[1][p][1] * v[1] + g[1][p][2] * v[2]);
    let phi1 = solve_angle(&h1)?;
    let phi2 = solve_angle(&h2)?;
    let e12 = std::array::from_fn(|k| bilinear(&v3(phi1[k / 2]), &g[0], &v3(phi2[k % 2])));
    Some(BackSubstitution { phi1, phi2, e12 })
}

/// What became of a candidate φ3.
#[derive(Debug, Clone, Copy)]
struct Attempt {
    /// Some pair refined to a mode (new or known).
    explained: bool,
    /// Some pair refined to a mode whose φ3 lies within the local sweep window.
    near: bool,
    /// The refined φ3 of the best pair, when it lies farther than [`MOVED_TOL`] from the
    /// candidate: the polynomial located that root poorly (a multiple root or a cluster).
    moved: Option<[f64; 2]>,
}

/// What became of a refined start.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Outcome {
    /// A new assembly mode.
    New,
    /// A mode already found.
    Duplicate,
    /// No convergence to a residual within tolerance.
    Rejected,
}

/// φ3 (rad) of a root of chart `reversed` (false: t = tan(φ3/2); true: s = cot(φ3/2)).
#[inline]
fn chart_angle(x: f64, reversed: bool) -> f64 {
    if reversed {
        wrap_angle(PI - 2.0 * x.atan())
    } else {
        2.0 * x.atan()
    }
}

impl Found {
    /// Whether two modes found near (c3, s3) (within [`NEAR_PHI3`]) have the same φ3 to
    /// [`SHARED_PHI3_TOL`]: then the polynomial has a multiple root there because distinct
    /// modes project onto one φ3 (refined modes share it to round-off), not because it fails
    /// to separate roots.
    fn explains_multiple_root(&self, cs3: [f64; 2]) -> bool {
        let d2 = |a: [f64; 2], b: [f64; 2]| (a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2);
        let near = |m: usize| d2(self.cs[m][2], cs3) < NEAR_PHI3 * NEAR_PHI3;
        (0..self.len).any(|a| {
            near(a)
                && (0..a).any(|b| {
                    near(b) && d2(self.cs[a][2], self.cs[b][2]) < SHARED_PHI3_TOL * SHARED_PHI3_TOL
                })
        })
    }

    /// Proves each mode, flags the ill-conditioned ones and collapses what cannot be proven.
    ///
    /// A mode whose last Newton step passes the gate ([`Legs::gate`], about 40 flops) is a
    /// proven simple root, not singular; with `gated` false, or where the gate fails (only
    /// where the closure Jacobian is ill-conditioned), the mode gets the full
    /// Newton–Kantorovich test ([`Legs::kantorovich`]). Returns how many full tests ran.
    /// A mode that fails the full test lies where the closure Jacobian is (nearly) singular: an exact
    /// multiple root, which the refinement reaches only to about ε^(1/m) and may have reached
    /// from several roots of the polynomial, or a point next to a fold where a pair of complex
    /// modes passes close to the real torus and Newton stalls at a tiny residual. Such a mode
    /// is merged with every mode within [`FOLD_MERGE_FACTOR`] times its reciprocal condition
    /// number (at least [`FOLD_MERGE_MIN`]), and each merged group is reported once, as a
    /// singular mode (its multiplicity from [`Legs::multiplicity`]): never as several modes,
    /// never dropped. Its pose is that of a proven member if there is one, else of the member with
    /// the smallest residual. Groups holding two or more proven roots keep just those (proven
    /// roots are distinct exact solutions).
    fn certify(&mut self, legs: &Legs, gated: bool) -> usize {
        let n = self.len;
        let mut proven = [true; MAX_ASSEMBLY_MODES];
        let mut radius = [0.0; MAX_ASSEMBLY_MODES];
        let mut full_tests = 0;
        for m in 0..n {
            self.multiplicity[m] = 1;
            if gated && self.last[m].is_some_and(|last| last.gated || legs.gate(&last)) {
                self.singular[m] = false;
                continue;
            }
            full_tests += 1;
            let k = legs.kantorovich(&self.cs[m]);
            proven[m] = k.proven;
            self.singular[m] = k.rcond < SINGULAR_TOL;
            radius[m] = (FOLD_MERGE_FACTOR * k.rcond).max(FOLD_MERGE_MIN);
        }
        if proven[..n].iter().all(|&p| p) {
            return full_tests;
        }
        // Union–find over links (unproven u, any m) with |x_u − x_m| ≤ radius[u].
        let mut parent: [usize; MAX_ASSEMBLY_MODES] = std::array::from_fn(|m| m);
        fn root(parent: &[usize; MAX_ASSEMBLY_MODES], mut m: usize) -> usize {
            while parent[m] != m {
                m = parent[m];
            }
            m
        }
        let dist = |a: &[[f64; 2]; 3], b: &[[f64; 2]; 3]| {
            (0..3)
                .map(|i| (a[i][0] - b[i][0]).hypot(a[i][1] - b[i][1]))
                .fold(0.0, f64::max)
        };
        for u in (0..n).filter(|&u| !proven[u]) {
            for m in 0..n {
                if m != u && dist(&self.cs[u], &self.cs[m]) <= radius[u] {
                    let (ru, rm) = (root(&parent, u), root(&parent, m));
                    if ru != rm {
                        parent[ru.max(rm)] = ru.min(rm);
                    }
                }
            }
        }
        let mut out = Found {
            cs: self.cs,
            centres: self.centres,
            residual: self.residual,
            multiplicity: self.multiplicity,
            singular: self.singular,
            last: self.last,
            len: 0,
        };
        let push = |out: &mut Found, m: usize, multiplicity: usize, singular: bool| {
            let k = out.len;
            out.cs[k] = self.cs[m];
            out.centres[k] = self.centres[m];
            out.residual[k] = self.residual[m];
            out.multiplicity[k] = multiplicity;
            out.singular[k] = singular;
            out.last[k] = self.last[m];
            out.len += 1;
        };
        for g in 0..n {
            if root(&parent, g) != g {
                continue;
            }
            let members = || (0..n).filter(move |&m| root(&parent, m) == g);
            let size = members().count();
            let n_proven = members().filter(|&m| proven[m]).count();
            if size == 1 && proven[g] {
                push(&mut out, g, 1, self.singular[g]);
            } else if n_proven >= 2 {
                for m in members().filter(|&m| proven[m]) {
                    push(&mut out, m, 1, true);
                }
            } else {
                let best = members()
                    .min_by(|&a, &b| {
                        (!proven[a], self.residual[a])
                            .partial_cmp(&(!proven[b], self.residual[b]))
                            .unwrap_or(std::cmp::Ordering::Equal)
                    })
                    .unwrap_or(g);
                push(&mut out, best, legs.multiplicity(&self.cs[best]), true);
            }
        }
        *self = out;
        full_tests
    }

    /// [`Found::sweep`] over φ3 ± [`LOCAL_SWEEP_HALF_WIDTH`].
    fn sweep_around(&mut self, legs: &Legs, phi3: f64) {
        let w = LOCAL_SWEEP_HALF_WIDTH;
        self.sweep(legs, phi3 - w, phi3 + w, LOCAL_SWEEP);
    }
}

/// (c3, s3) of a root of chart `reversed` (false: t = tan(φ3/2); true: s = cot(φ3/2)).
#[inline]
fn chart_point(x: f64, reversed: bool) -> [f64; 2] {
    let d = 1.0 + x * x;
    let c = (1.0 - x * x) / d;
    let s = 2.0 * x / d;
    if reversed {
        [-c, s]
    } else {
        [c, s]
    }
}

/// Every real assembly mode of the platform for active joint angles θ (rad), refined on the
/// distance equations; sorted by O7z descending, then ψx, ψy, ψz ascending. Allocation-free.
/// Each solution is one distinct pose: a proven simple root (`multiplicity` 1), or a multiple
/// or near-fold double root reported once with its multiplicity and `singular` set.
///
/// Errors: [`KinematicsError::NotFinite`] for a NaN/infinite θ,
/// [`KinematicsError::NoAssembly`] when no real mode exists, and
/// [`KinematicsError::Singular`] in the degenerate case where the elimination polynomial
/// vanishes identically (a continuum of assembly modes).
///
/// ```
/// use rrs3::{Model, Pose};
/// use rrs3::kinematics::{forward::forward_kinematics, inverse::{inverse_kinematics_mode, WorkingMode}};
/// let model = Model::default();
/// let pose = Pose::new(&model, 0.9, (-10f64).to_radians(), 15f64.to_radians()).unwrap();
/// let ik = inverse_kinematics_mode(&model, &pose, WorkingMode::OOO).unwrap();
/// let fk = forward_kinematics(&model, &ik.theta).unwrap();
/// assert!(fk.iter().any(|s| (s.pose.o7 - pose.o7).norm() < 1e-9 && s.mode == Some(WorkingMode::OOO)));
/// assert!(fk.iter().all(|s| s.residual <= 1e-12));
/// ```
pub fn forward_kinematics(model: &Model, theta: &[f64; 3]) -> Result<FkSolutions, KinematicsError> {
    solve(model, theta, true, Path::Fast, &mut 0)
}

/// [`forward_kinematics`] with the kept reference refinement and output stage: Newton's
/// method runs to its plain stopping tests (no stop on the proof of its last step, see
/// [`CONVERGED`]), the upper-link angles φ_i are the C library's `atan2` instead of
/// [`unit_angle`], and the pose is [`Pose::from_placement`] (atan2, asin, sin_cos) instead of
/// [`pose_of_placement`]. Everything else is shared. The modes, counts, flags and
/// multiplicities are the same, poses, angles and residuals agree to 1e-13 divided by the
/// conditioning of the root (the tests compare the two; modes whose O7z ties, as for
/// symmetric θ, may come in either order within the tie). Not part of the stable interface.
#[doc(hidden)]
pub fn forward_kinematics_reference(
    model: &Model,
    theta: &[f64; 3],
) -> Result<FkSolutions, KinematicsError> {
    solve(model, theta, true, Path::Reference, &mut 0)
}

/// Which implementation of the refinement and of the output stage [`solve`] uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Path {
    /// Newton stopped on the proof of its last step, φ_i by [`unit_angle`], the pose by
    /// [`pose_of_placement`].
    Fast,
    /// Newton to its plain stopping tests, φ_i by `atan2`, the pose by
    /// [`Pose::from_placement`] (the kept reference).
    Reference,
}

/// [`forward_kinematics`] with the gate of the proof ([`Legs::gate`]) on (`gated`, as
/// [`forward_kinematics`] runs) or off (every mode gets the full Newton–Kantorovich test), and
/// the number of modes that got the full test: for the tests that the gate changes no result.
/// The refinement is the same either way (it also stops on the gate, see [`CONVERGED`]); only
/// the proof of the refined modes differs. Not part of the stable interface.
#[doc(hidden)]
pub fn forward_kinematics_gated(
    model: &Model,
    theta: &[f64; 3],
    gated: bool,
) -> Result<(FkSolutions, usize), KinematicsError> {
    let mut full_tests = 0;
    solve(model, theta, gated, Path::Fast, &mut full_tests).map(|solutions| (solutions, full_tests))
}

/// [`forward_kinematics`], counting the full Newton–Kantorovich tests into `full_tests`.
#[inline(always)]
fn solve(
    model: &Model,
    theta: &[f64; 3],
    gated: bool,
    path: Path,
    full_tests: &mut usize,
) -> Result<FkSolutions, KinematicsError> {
    solve_with(model, theta, gated, path, full_tests, assemble)
}

/// [`solve`] with the output stage `finish` ([`assemble`], or its reference in the tests).
#[inline(always)]
fn solve_with(
    model: &Model,
    theta: &[f64; 3],
    gated: bool,
    path: Path,
    full_tests: &mut usize,
    finish: impl Fn(&Legs, &Found, &[f64; 3], Path) -> FkSolutions,
) -> Result<FkSolutions, KinematicsError> {
    const NAMES: [&str; 3] = ["theta_1", "theta_2", "theta_3"];
    for (name, &value) in NAMES.iter().zip(theta) {
        if !value.is_finite() {
            return Err(KinematicsError::NotFinite { name, value });
        }
    }
    let legs = Legs::new(model, theta, path);
    let res = legs.eq.polynomial();
    let mut found = Found {
        cs: [[[0.0; 2]; 3]; MAX_ASSEMBLY_MODES],
        centres: [[Vector3::zeros(); 3]; MAX_ASSEMBLY_MODES],
        residual: [0.0; MAX_ASSEMBLY_MODES],
        multiplicity: [1; MAX_ASSEMBLY_MODES],
        singular: [false; MAX_ASSEMBLY_MODES],
        last: [None; MAX_ASSEMBLY_MODES],
        len: 0,
    };
    let mut reversed_res = res;
    reversed_res.reverse();
    let lim = 1.0 + CHART_OVERLAP;
    for (coeffs, reversed) in [(&res, false), (&reversed_res, true)] {
        let iso = real_roots(coeffs, -lim, lim);
        if iso.identically_zero {
            return Err(KinematicsError::singular(
                SingularCause::ForwardEliminationDegenerate,
            ));
        }
        for &x in iso.roots.as_slice() {
            let attempt = found.try_phi3(&legs, chart_point(x, reversed), false);
            if !attempt.explained {
                // A root with no solution near it: the polynomial is unreliable here.
                found.sweep_around(&legs, chart_angle(x, reversed));
            } else if let Some(cs3) = attempt.moved {
                // A poorly located root: a multiple root (several modes sharing φ3, found
                // from the refined φ3 on all branches) or a cluster (searched around).
                found.try_phi3(&legs, cs3, true);
                if !found.explains_multiple_root(cs3) {
                    found.sweep_around(&legs, cs3[1].atan2(cs3[0]));
                }
            }
        }
        for &x in iso.touching.as_slice() {
            // |P| nearly touches zero: a root of even multiplicity, or real roots that the
            // polynomial cannot separate. A multiple root is explained when at least two
            // modes share its φ3 (as for θ1 = θ2 = θ3, where the 120° symmetry maps modes
            // onto modes with equal φ3); otherwise search around it on the original equations.
            let mut cs3 = chart_point(x, reversed);
            let attempt = found.try_phi3(&legs, cs3, true);
            if let Some(refined) = attempt.moved {
                cs3 = refined;
                found.try_phi3(&legs, cs3, true);
            }
            // Nothing real refines to a mode near here (typically φ1 or φ2 is not even real at
            // this φ3): the dip is a pair of complex modes sharing a real φ3, not hidden roots.
            if attempt.near && !found.explains_multiple_root(cs3) {
                found.sweep_around(&legs, chart_angle(x, reversed));
            }
        }
    }
    if found.len % 2 == 1 {
        // Real roots of the degree-16 polynomial come in even number (with multiplicity):
        // an odd count of distinct modes means one was missed, unless exactly at a double
        // root. Search the whole circle on the original equations.
        found.sweep(&legs, -PI, PI, GLOBAL_SWEEP);
    }
    *full_tests = found.certify(&legs, gated);
    if found.len == 0 {
        return Err(KinematicsError::NoAssembly { theta: *theta });
    }
    Ok(finish(&legs, &found, theta, path))
}

/// Builds the reported solutions from the refined (c_i, s_i), sorted by O7z descending, then
/// ψx, ψy, ψz ascending: where the heights are distinct ([`height_order`]) each row is built
/// in its sorted slot; otherwise (a stable insertion sort of u8 indices on the keys of the
/// poses) each row is built once, then copied once into its sorted slot. The slots past the
/// last row are left unwritten. The rows are those of `assemble_reference`, bit for bit (a
/// unit test compares the two).
/// Each leg's mode and serial-singularity flag come from its elbow sine
/// sin(φ_i − θ_i) = sin φ_i cos θ_i − cos φ_i sin θ_i formed from the unit vectors
/// ([`elbow_sines`]) wherever every leg is clear of a serial singularity, and from
/// [`JointConfiguration::from_angles`] (two sines per leg) otherwise: the same result (the
/// tests compare the two on every solution).
#[inline(always)]
fn assemble(legs: &Legs, found: &Found, theta: &[f64; 3], path: Path) -> FkSolutions {
    let n = found.len;
    let phi = unit_angles(found, path);
    if let Some(order) = height_order(found) {
        // Distinct heights decide the order alone: each row is built in its sorted slot.
        let mut out = FkSolutions::from_parts([MaybeUninit::uninit(); MAX_ASSEMBLY_MODES], n);
        for (slot, &m) in out.items.iter_mut().zip(&order).take(n) {
            let m = m as usize;
            slot.write(solution_row(legs, found, theta, path, m, &phi[m]));
        }
        return out;
    }
    let mut rows = [MaybeUninit::<FkSolution>::uninit(); MAX_ASSEMBLY_MODES];
    let mut keys = [(0.0, 0.0, 0.0, 0.0); MAX_ASSEMBLY_MODES];
    for m in 0..n {
        let row = rows[m].write(solution_row(legs, found, theta, path, m, &phi[m]));
        let p = &row.pose;
        keys[m] = (-p.o7.z, p.psi_x, p.psi_y, p.psi_z());
    }
    let order = stable_order(n, |a, b| cmp_key(keys[a], keys[b]).is_lt());
    let mut out = FkSolutions::from_parts([MaybeUninit::uninit(); MAX_ASSEMBLY_MODES], n);
    for (slot, &m) in out.items.iter_mut().zip(&order).take(n) {
        *slot = rows[m as usize];
    }
    out
}

/// The order of [`assemble`] when it is decided by O7z alone: the modes sorted by O7z
/// descending (`total_cmp` of −O7z, as the first key of [`cmp_key`]), O7z formed from the
/// sphere centres by [`mean3`] as in [`solution_row`] (so the same bits). `None` when two
/// heights compare equal, where the angles decide.
#[inline(always)]
fn height_order(found: &Found) -> Option<[u8; MAX_ASSEMBLY_MODES]> {
    let n = found.len;
    let mut key = [0.0; MAX_ASSEMBLY_MODES];
    for (k, s) in key.iter_mut().zip(&found.centres).take(n) {
        *k = -mean3(s[0].z, s[1].z, s[2].z);
    }
    let order = stable_order(n, |a, b| key[a].total_cmp(&key[b]).is_lt());
    let tie = (1..n).any(|k| {
        key[order[k] as usize]
            .total_cmp(&key[order[k - 1] as usize])
            .is_eq()
    });
    (!tie).then_some(order)
}

/// The indices 0..n in the order of a stable insertion sort by `less` (on indices); the
/// entries past n are left as they are.
#[inline(always)]
fn stable_order(n: usize, less: impl Fn(usize, usize) -> bool) -> [u8; MAX_ASSEMBLY_MODES] {
    let mut order: [u8; MAX_ASSEMBLY_MODES] = std::array::from_fn(|m| m as u8);
    for i in 1..n {
        let mut j = i;
        while j > 0 && less(order[j] as usize, order[j - 1] as usize) {
            order.swap(j, j - 1);
            j -= 1;
        }
    }
    order
}

/// (a + b + c)/3 summed left to right: the centroid O7 of the sphere centres, as a vector in
/// [`solution_row`] and by its height alone in [`height_order`], with the same bits.
#[inline(always)]
fn mean3<T>(a: T, b: T, c: T) -> T
where
    T: std::ops::Add<Output = T> + std::ops::Div<f64, Output = T>,
{
    ((a + b) + c) / 3.0
}

/// [`unit_angle`] of every (c_i, s_i) of `found` (rad), for [`Path::Fast`] (else zeros): the
/// unit vectors of two modes at a time in three pairs ([`unit_angle2`], the same bits), those
/// of an odd last mode as a pair and one alone.
#[inline(always)]
fn unit_angles(found: &Found, path: Path) -> [[f64; 3]; MAX_ASSEMBLY_MODES] {
    let mut phi = [[0.0; 3]; MAX_ASSEMBLY_MODES];
    if path != Path::Fast {
        return phi;
    }
    let n = found.len;
    let cs = &found.cs;
    let mut m = 0;
    while m + 1 < n {
        let (x, y) = (&cs[m], &cs[m + 1]);
        let [a0, a1] = unit_angle2([x[0], x[1]]);
        let [a2, b0] = unit_angle2([x[2], y[0]]);
        let [b1, b2] = unit_angle2([y[1], y[2]]);
        phi[m] = [a0, a1, a2];
        phi[m + 1] = [b0, b1, b2];
        m += 2;
    }
    if m < n {
        let [a0, a1] = unit_angle2([cs[m][0], cs[m][1]]);
        phi[m] = [a0, a1, unit_angle(cs[m][2])];
    }
    phi
}

/// Row `m` of [`assemble`]: the pose of the sphere centres, the joints and the flags;
/// `phi_unit` is [`unit_angle`] of the three (c_i, s_i) of mode m (used on [`Path::Fast`]).
#[inline(always)]
fn solution_row(
    legs: &Legs,
    found: &Found,
    theta: &[f64; 3],
    path: Path,
    m: usize,
    phi_unit: &[f64; 3],
) -> FkSolution {
    let model = legs.model;
    let s = &found.centres[m];
    // O7 = centroid, u = (S1 − O7)/|.|, w = (S2 − S1) × (S3 − S1) normalised, v = w × u.
    let o7 = mean3(s[0], s[1], s[2]);
    let u = (s[0] - o7).normalize();
    let w = (s[1] - s[0]).cross(&(s[2] - s[0])).normalize();
    let v = w.cross(&u);
    let rotation = Matrix3::from_columns(&[u, v, w]);
    let cs = &found.cs[m];
    let sines = elbow_sines(&legs.cs_theta, cs);
    // Away from a serial singularity (every |sine| ≥ 2·LEG_SINGULAR_TOL) the signs and the
    // flags equal those of `from_angles` (the two sines differ by rounding, < 1e-14), and
    // φ may be off by a few ulps ([`unit_angle`]); closer, `from_angles` decides on the
    // angles of the C library, so that an exactly folded leg gets its label.
    let clear = sines.iter().all(|e| e.abs() >= 2.0 * LEG_SINGULAR_TOL);
    let phi = if clear && path == Path::Fast {
        *phi_unit
    } else {
        [0, 1, 2].map(|i| wrap_angle(cs[i][1].atan2(cs[i][0])))
    };
    let joints = if clear {
        JointConfiguration::solved(
            WorkingMode(sines.map(|e| LegMode::of_elbow_sine(e).unwrap_or(LegMode::Out))),
            *theta,
            phi,
            [false; 3],
        )
    } else {
        JointConfiguration::from_angles(*theta, phi)
    };
    let pose = match path {
        Path::Fast => pose_of_placement(model, o7, rotation),
        Path::Reference => Pose::from_placement(model, o7, rotation),
    };
    FkSolution {
        pose,
        joints,
        residual: found.residual[m],
        mode: WorkingMode::of_elbow_sines(sines),
        multiplicity: found.multiplicity[m],
        singular: found.singular[m],
    }
}

#[cfg(test)]
/// [`assemble`] as it was first written (the reference of the tests): each row built in slot
/// m, then sorted by O7z descending, then ψx, ψy, ψz ascending (a stable insertion sort of
/// indices, applied in place by following the cycles of the permutation), the rows by
/// [`solution_row`].
fn assemble_reference(legs: &Legs, found: &Found, theta: &[f64; 3], path: Path) -> FkSolutions {
    // The rows themselves are those of `solution_row`: what is compared is the output stage.
    let build = |m: usize| solution_row(legs, found, theta, path, m, &found.cs[m].map(unit_angle));
    let n = found.len;
    let mut items = [build(0); MAX_ASSEMBLY_MODES];
    for (m, slot) in items.iter_mut().enumerate().take(n).skip(1) {
        *slot = build(m);
    }
    let keys: [(f64, f64, f64, f64); MAX_ASSEMBLY_MODES] = std::array::from_fn(|m| {
        let s = &items[m];
        (-s.pose.o7.z, s.pose.psi_x, s.pose.psi_y, s.pose.psi_z())
    });
    let mut order: [usize; MAX_ASSEMBLY_MODES] = std::array::from_fn(|m| m);
    for i in 1..n {
        let mut j = i;
        while j > 0 && cmp_key(keys[order[j]], keys[order[j - 1]]) == std::cmp::Ordering::Less {
            order.swap(j, j - 1);
            j -= 1;
        }
    }
    // Slot k receives solution order[k]: follow each cycle of the permutation in place (each
    // solution is copied once, plus one per cycle).
    let mut placed = [false; MAX_ASSEMBLY_MODES];
    for start in 0..n {
        if placed[start] || order[start] == start {
            continue;
        }
        let moved = items[start];
        let mut k = start;
        loop {
            placed[k] = true;
            let from = order[k];
            if from == start {
                items[k] = moved;
                break;
            }
            items[k] = items[from];
            k = from;
        }
    }
    FkSolutions::from_parts(items.map(MaybeUninit::new), n)
}

/// Below this cos²ψy (ψy within 0.06° of ±90°, near gimbal lock), [`pose_of_placement`]
/// leaves the pose to [`Pose::from_placement`].
const GIMBAL_COS2: f64 = 1e-6;

/// [`Pose::from_placement`] without the C library's atan2 and sin_cos: with R = X(ψx)·Y(ψy)·Z(ψz),
/// sin ψy = r02 and ψy = asin r02 as there; cos ψy = √((1 − r02)(1 + r02)); ψx and ψz by
/// [`unit_angle`] of (r22, −r12) and (r00, −r01) (within 2ε|ψ| of atan2: only their ratios
/// matter; atan2 itself within 1e-12 rad of ±π, where it is not wrapped); (sin ψx, cos ψx) = (−r12, r22)/√(r12² + r22²). Each within a few ulps of
/// [`Pose::from_placement`], which decides within [`GIMBAL_COS2`] of gimbal lock.
#[inline]
fn pose_of_placement(model: &Model, o7: Vector3<f64>, rotation: Matrix3<f64>) -> Pose {
    let r = &rotation;
    let (r02, r12, r22) = (r[(0, 2)], r[(1, 2)], r[(2, 2)]);
    let n2 = r12 * r12 + r22 * r22;
    // (A NaN placement goes there too.)
    if n2.is_nan() || n2 < GIMBAL_COS2 {
        return Pose::from_placement(model, o7, rotation);
    }
    let sy = r02.clamp(-1.0, 1.0);
    let psi_y = sy.asin();
    let cy = ((1.0 - sy) * (1.0 + sy)).sqrt();
    let n = n2.sqrt();
    let sin_cos = [(-r12 / n, r22 / n), (sy, cy)];
    // Within ~1e-12 rad of ±π the extraction it replaces (atan2, not wrapped) decides, so
    // that a last-bit difference cannot move ψ across the branch cut.
    let near_pi = |c: f64, s: f64| c < 0.0 && s.abs() < NEAR_PI_RATIO * -c;
    let (x, z) = ([r22, -r12], [r[(0, 0)], -r[(0, 1)]]);
    let [mut psi_x, mut psi_z] = unit_angle2([x, z]);
    if near_pi(x[0], x[1]) {
        psi_x = x[1].atan2(x[0]);
    }
    if near_pi(z[0], z[1]) {
        psi_z = z[1].atan2(z[0]);
    }
    Pose::from_placement_parts(model, o7, rotation, [psi_x, psi_y, psi_z], sin_cos)
}

/// atan(√u)/√u = 1 + u·Σ_j `ATAN_COEFFS[j]` u^j on u ∈ [0, (√2 − 1)²] (Chebyshev
/// interpolation at 12 nodes, computed in 50-digit arithmetic and rounded: relative error
/// below 5e-18).
const ATAN_COEFFS: [f64; 11] = [
    -0.3333333333333312,
    0.19999999999940893,
    -0.14285714279250245,
    0.11111110744919658,
    -0.09090896809064027,
    0.07692045330902225,
    -0.06662951813629191,
    0.05846878297330872,
    -0.05035102456601552,
    0.03796525745386593,
    -0.017805397205419446,
];

/// tan(π/8) = √2 − 1.
const TAN_PI_8: f64 = std::f64::consts::SQRT_2 - 1.0;

/// Below this ratio |s|/|c| with c < 0, [`unit_angle`] leaves φ to `atan2`.
const NEAR_PI_RATIO: f64 = 1e-12;

/// π/4, π/2 and π as the doubles `FRAC_PI_4`, `FRAC_PI_2`, `PI` plus these remainders.
const FRAC_PI_4_LO: f64 = 3.061616997868383e-17;
const FRAC_PI_2_LO: f64 = 6.123233995736766e-17;
const PI_LO: f64 = 1.2246467991473532e-16;

/// base + atan t for the reduced argument t (|t| ≤ tan(π/8)): t + t·u·Q(u), u = t², Q of the
/// coefficients `k` ([`ATAN_COEFFS`]) by Estrin's scheme, with `base_lo` the remainder of
/// `base`. One sequence of operations for a scalar and for each lane of [`f64x2`] (the two
/// copies of [`unit_angle`] share its bits).
#[inline(always)]
fn atan_reduced<T>(t: T, base: T, base_lo: T, k: &[T; 11]) -> T
where
    T: Copy + std::ops::Add<Output = T> + std::ops::Mul<Output = T>,
{
    let u = t * t;
    let u2 = u * u;
    let u4 = u2 * u2;
    let u8 = u4 * u4;
    let q0 = (k[0] + k[1] * u) + (k[2] + k[3] * u) * u2;
    let q1 = (k[4] + k[5] * u) + (k[6] + k[7] * u) * u2;
    let q2 = (k[8] + k[9] * u) + k[10] * u2;
    let q = (q0 + q1 * u4) + q2 * u8;
    base + (t + (t * (u * q) + base_lo))
}

/// The angle φ ∈ (−π, π] (rad) of a unit vector (cos φ, sin φ): `wrap_angle(s.atan2(c))` to
/// within 2ε|φ| (the tests compare the two), without a call into the C library. With
/// r = min(|c|, |s|)/max(|c|, |s|) ∈ [0, 1], atan r = π/4 + atan((r − 1)/(r + 1)) for
/// r > tan(π/8), so that the series argument t has |t| ≤ tan(π/8), where
/// atan t = t + t·u·Q(u), u = t² ([`ATAN_COEFFS`]); then the octant is restored from the order
/// and the signs of c and s, each constant added with its remainder.
#[inline]
fn unit_angle([c, s]: [f64; 2]) -> f64 {
    use std::f64::consts::{FRAC_PI_2, FRAC_PI_4};
    let (ac, as_) = (c.abs(), s.abs());
    let swap = as_ > ac;
    let (num, den) = if swap { (ac, as_) } else { (as_, ac) };
    if den.is_nan() || den == 0.0 || den.is_infinite() {
        return wrap_angle(s.atan2(c));
    }
    let r = num / den;
    if r < NEAR_PI_RATIO && c < 0.0 {
        // Within ~1e-12 rad of ±π, where a last-bit difference would move φ across the
        // branch cut (−π wraps to π): the C library decides.
        return wrap_angle(s.atan2(c));
    }
    let (t, base, base_lo) = if r > TAN_PI_8 {
        ((r - 1.0) / (r + 1.0), FRAC_PI_4, FRAC_PI_4_LO)
    } else {
        (r, 0.0, 0.0)
    };
    let mut a = atan_reduced(t, base, base_lo, &ATAN_COEFFS);
    if swap {
        a = FRAC_PI_2 + (FRAC_PI_2_LO - a);
    }
    if c.is_sign_negative() {
        a = PI + (PI_LO - a);
    }
    if s.is_sign_negative() {
        a = -a;
    }
    // atan2 gives −π for s = −0, c < 0; wrapped, that is π.
    if a <= -PI {
        PI
    } else {
        a
    }
}

/// [`unit_angle`] of two unit vectors at once, in the two lanes of an `f64x2`: the same
/// operations on each lane (the branches become selects of values both computed), so the same
/// bits as two calls of [`unit_angle`] (a unit test compares them). A lane that would leave
/// φ to `atan2` (a zero, infinite or NaN vector, or within ~1e-12 rad of ±π) sends both to
/// [`unit_angle`].
#[inline]
fn unit_angle2(x: [[f64; 2]; 2]) -> [f64; 2] {
    use std::f64::consts::{FRAC_PI_2, FRAC_PI_4};
    let c = f64x2::new([x[0][0], x[1][0]]);
    let s = f64x2::new([x[0][1], x[1][1]]);
    let (ac, as_) = (c.abs(), s.abs());
    let swap = as_.simd_gt(ac);
    let num = swap.bitselect(ac, as_);
    let den = swap.bitselect(as_, ac);
    let r = num / den;
    let zero = f64x2::ZERO;
    let fallback = den.is_nan()
        | den.simd_eq(zero)
        | den.is_inf()
        | (r.simd_lt(f64x2::splat(NEAR_PI_RATIO)) & c.simd_lt(zero));
    if fallback.any() {
        return [unit_angle(x[0]), unit_angle(x[1])];
    }
    let one = f64x2::splat(1.0);
    let far = r.simd_gt(f64x2::splat(TAN_PI_8));
    let t = far.bitselect((r - one) / (r + one), r);
    // A cleared lane of the mask gives +0.0, the scalar path's base.
    let base = far & f64x2::splat(FRAC_PI_4);
    let base_lo = far & f64x2::splat(FRAC_PI_4_LO);
    let mut a = atan_reduced(t, base, base_lo, &ATAN_COEFFS.map(f64x2::splat));
    a = swap.bitselect(
        f64x2::splat(FRAC_PI_2) + (f64x2::splat(FRAC_PI_2_LO) - a),
        a,
    );
    a = c
        .is_sign_negative()
        .bitselect(f64x2::splat(PI) + (f64x2::splat(PI_LO) - a), a);
    a = s.is_sign_negative().bitselect(-a, a);
    let pi = f64x2::splat(PI);
    a = a.simd_le(-pi).bitselect(pi, a);
    a.to_array()
}

/// The elbow sines sin(φ_i − θ_i) = sin φ_i cos θ_i − cos φ_i sin θ_i from unit vectors: leg i
/// is elbow-out when negative, elbow-in when positive (SPEC §3.1).
#[inline]
fn elbow_sines(cs_theta: &[[f64; 2]; 3], cs_phi: &[[f64; 2]; 3]) -> [f64; 3] {
    std::array::from_fn(|i| cs_phi[i][1] * cs_theta[i][0] - cs_phi[i][0] * cs_theta[i][1])
}

fn cmp_key(a: (f64, f64, f64, f64), b: (f64, f64, f64, f64)) -> std::cmp::Ordering {
    a.0.total_cmp(&b.0)
        .then_with(|| a.1.total_cmp(&b.1))
        .then_with(|| a.2.total_cmp(&b.2))
        .then_with(|| a.3.total_cmp(&b.3))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kinematics::inverse::inverse_kinematics;
    use crate::kinematics::poly;
    use nalgebra::DMatrix;

    /// Resultant of f (degree 4) and g (degree 2) as the 6×6 Sylvester determinant.
    fn sylvester_4_2(f: &[f64; 5], g: &[f64; 3]) -> f64 {
        let mut m = DMatrix::zeros(6, 6);
        // Rows 0..2: shifts of f (descending coefficients); rows 2..6: shifts of g.
        for r in 0..2 {
            for j in 0..5 {
                m[(r, r + j)] = f[4 - j];
            }
        }
        for r in 0..4 {
            for j in 0..3 {
                m[(2 + r, r + j)] = g[2 - j];
            }
        }
        m.determinant()
    }

    /// Resultant of two quadratics as the 4×4 Sylvester determinant.
    fn sylvester_2_2(f: &[f64; 3], g: &[f64; 3]) -> f64 {
        let mut m = DMatrix::zeros(4, 4);
        for r in 0..2 {
            for j in 0..3 {
                m[(r, r + j)] = f[2 - j];
                m[(2 + r, r + j)] = g[2 - j];
            }
        }
        m.determinant()
    }

    fn eval2(m: &[[f64; 3]; 3], x: f64, y: f64) -> f64 {
        let mut acc = 0.0;
        for (i, row) in m.iter().enumerate() {
            for (j, v) in row.iter().enumerate() {
                acc += v * x.powi(i as i32) * y.powi(j as i32);
            }
        }
        acc
    }

    #[test]
    fn bilinear_form_is_the_squared_distance() {
        // E_ik + 3p² (in L units) must equal |S_i − S_k|² / L² for arbitrary angles.
        let m = Model::default();
        let theta = [0.3, -0.7, 1.1];
        let l = characteristic_length(&m);
        let legs = Legs::new(&m, &theta, Path::Fast);
        let eq = legs.eq;
        for phi in [[0.1, 2.0, -1.0], [3.0, -3.0, 0.5], [-1.2, 0.4, 2.9]] {
            let cs = phi.map(|p: f64| [p.cos(), p.sin()]);
            let s = legs.sphere_centres(&cs);
            let e = eq.residuals(&cs);
            for (q, &(i, k)) in PAIRS.iter().enumerate() {
                let want = ((s[i] - s[k]).norm_squared() - 3.0 * m.p() * m.p()) / (l * l);
                assert!((e[q] - want).abs() < 1e-14, "{} {}", e[q], want);
            }
            // Half-angle form: (1 + t_i²)(1 + t_k²) E_ik.
            let t = phi.map(|p: f64| (p / 2.0).tan());
            for (q, &(i, k)) in PAIRS.iter().enumerate() {
                let mm = eq.half_angle(q);
                let want = (1.0 + t[i] * t[i]) * (1.0 + t[k] * t[k]) * e[q];
                assert!((eval2(&mm, t[i], t[k]) - want).abs() < 1e-12 * (1.0 + want.abs()));
            }
        }
    }

    #[test]
    fn polynomial_equals_the_sylvester_resultants() {
        let m = Model::default();
        for theta in [[0.3, -0.7, 1.1], [-0.49, -0.57, -0.77], [1.5, 0.1, -2.0]] {
            let eq = Legs::new(&m, &theta, Path::Fast).eq;
            let res = eq.polynomial();
            let m12 = eq.half_angle(0);
            let m23 = eq.half_angle(1);
            let m31 = eq.half_angle(2);
            for &t3 in &[-1.7f64, -0.4, 0.0, 0.35, 1.2, 3.0] {
                // Q(t2, t3) at five t2 → its t2 coefficients by interpolation would be another
                // route; instead compare the nested resultant directly: for fixed t3, Q(·, t3)
                // is the Sylvester resultant in t1 of E12(·, t2) and E31(t3, ·).
                let q_at = |t2: f64| {
                    let f = [0, 1, 2]
                        .map(|mi| (0..3).map(|n| m12[mi][n] * t2.powi(n as i32)).sum::<f64>());
                    let g = [0, 1, 2].map(|n| {
                        (0..3)
                            .map(|mi| m31[mi][n] * t3.powi(mi as i32))
                            .sum::<f64>()
                    });
                    sylvester_2_2(&f, &g)
                };
                // Q(t2) is a quartic in t2: recover its coefficients from 5 samples (Vandermonde).
                let nodes = [-2.0f64, -1.0, 0.0, 1.0, 2.0];
                let v = DMatrix::from_fn(5, 5, |r, c| nodes[r].powi(c as i32));
                let rhs = nalgebra::DVector::from_fn(5, |r, _| q_at(nodes[r]));
                let qc = v.lu().solve(&rhs).unwrap();
                let qc = [qc[0], qc[1], qc[2], qc[3], qc[4]];
                let e23 =
                    [0, 1, 2].map(|mi| (0..3).map(|n| m23[mi][n] * t3.powi(n as i32)).sum::<f64>());
                let want = sylvester_4_2(&qc, &e23);
                let got = poly::eval(&res, t3);
                let scale = poly::eval_abs(&res, t3);
                assert!(
                    (got - want).abs() <= 1e-10 * scale,
                    "theta {theta:?} t3 {t3}: {got} vs {want} (scale {scale})"
                );
            }
        }
    }

    #[test]
    fn fixed_size_products_equal_the_slice_products_bit_for_bit() {
        // The products of `DistanceEquations::polynomial` against the loop they replace (over
        // slices of the exact lengths 2(4 − m) + 1 and 2m + 1): the same sums in the same
        // order, so the polynomial is unchanged to the bit.
        use rand::{Rng, SeedableRng};
        fn mul_into(out: &mut [f64], x: &[f64], y: &[f64]) {
            for (i, &xi) in x.iter().enumerate() {
                for (o, &yj) in out[i..].iter_mut().zip(y) {
                    *o += xi * yj;
                }
            }
        }
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(19);
        for _ in 0..20000 {
            let m = rng.random_range(0..5usize);
            let (la, lb) = (2 * (4 - m) + 1, 2 * m + 1);
            let scale = rng.random_range(-30.0..30.0f64).exp();
            let mut x = [0.0; 9];
            let mut y = [0.0; 9];
            for v in &mut x[..la] {
                *v = scale * rng.random_range(-1.0..1.0);
            }
            for v in &mut y[..lb] {
                *v = rng.random_range(-1.0..1.0);
            }
            let mut want = [0.0; 9];
            mul_into(&mut want, &x[..la], &y[..lb]);
            let got = mul_padded(&x, &y, m);
            assert_eq!(got.map(f64::to_bits), want.map(f64::to_bits), "m {m}");
        }
    }

    #[test]
    fn polynomial_vanishes_at_known_assembly_modes() {
        let m = Model::default();
        let pose = Pose::new(&m, 0.9, -0.17, 0.26).unwrap();
        for sol in inverse_kinematics(&m, &pose).unwrap() {
            let res = elimination_polynomial(&m, &sol.theta);
            let t3 = (sol.phi[2] / 2.0).tan();
            let v = poly::eval(&res, t3);
            assert!(v.abs() < 1e-11 * poly::eval_abs(&res, t3), "{v}");
        }
    }

    /// `base` itself when `keep`, else a random geometry (radii 0.2–1.0 and 0.1–0.8 m, links
    /// 0.2–1.2 m) with the bodies of `base`; `None` for a geometry that no pose can assemble
    /// (refused by `Model::new`).
    fn model_of_trial(
        rng: &mut rand_chacha::ChaCha8Rng,
        base: &Model,
        keep: bool,
    ) -> Option<Model> {
        use crate::model::Geometry;
        use rand::Rng;
        if keep {
            return Some(base.clone());
        }
        let geometry = Geometry {
            base_radius: rng.random_range(0.2..1.0),
            platform_radius: rng.random_range(0.1..0.8),
            lower_link_length: rng.random_range(0.2..1.2),
            upper_link_length: rng.random_range(0.2..1.2),
        };
        Model::new(
            base.gravity(),
            geometry,
            *base.lower_link(),
            *base.upper_link(),
            *base.platform(),
            base.payload().copied(),
            base.external_load().copied(),
        )
        .ok()
    }

    #[test]
    fn assemble_equals_its_reference_bit_for_bit() {
        // The output stage building each row once into its sorted slot against the one that
        // fills every slot and permutes in place: the same rows in the same order, bit for bit,
        // on both paths, over random θ (with two or three equal angles, which give ties in
        // O7z and multiple roots), random geometries, and θ near ±180°.
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(29);
        let d = Model::default();
        let (mut rows, mut ties) = (0, 0);
        for trial in 0..3000 {
            let Some(model) = model_of_trial(&mut rng, &d, trial % 3 == 0) else {
                continue;
            };
            let t = rng.random_range(-PI..PI);
            let mut theta: [f64; 3] = std::array::from_fn(|_| rng.random_range(-PI..PI));
            match trial % 5 {
                0 => theta = [t; 3],
                1 => theta[1] = theta[0],
                2 => theta[2] = PI - 1e-9 * rng.random_range(0.0..1.0),
                _ => {}
            }
            for path in [Path::Fast, Path::Reference] {
                let fast = solve_with(&model, &theta, true, path, &mut 0, assemble);
                let reference = solve_with(&model, &theta, true, path, &mut 0, assemble_reference);
                match (fast, reference) {
                    (Ok(a), Ok(b)) => {
                        assert_eq!(a.len(), b.len());
                        for (x, y) in a.iter().zip(b.iter()) {
                            assert_eq!(format!("{x:?}"), format!("{y:?}"), "theta {theta:?}");
                            assert_eq!(x.residual.to_bits(), y.residual.to_bits());
                        }
                        rows += a.len();
                        // Equal heights: the order that the angles decide.
                        let z = |s: &FkSolution| s.pose.o7.z.to_bits();
                        ties += a.windows(2).filter(|w| z(&w[0]) == z(&w[1])).count();
                    }
                    (Err(a), Err(b)) => assert_eq!(format!("{a:?}"), format!("{b:?}")),
                    (a, b) => panic!("theta {theta:?}: {a:?} against {b:?}"),
                }
            }
        }
        assert!(rows > 10_000, "{rows}");
        assert!(ties > 100, "{ties}");
    }

    #[test]
    fn structured_forms_equal_the_general_forms() {
        // The forms written for the pattern of G and of (1, c, s), (0, −s, c) against the
        // general bilinear form they replace, on random θ (with equal angles, which make
        // entries of G exactly zero), random geometries and random angles, including the axes
        // (c or s exactly 0 or ±1). Equal as numbers (a zero may differ in sign).
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(23);
        let d = Model::default();
        let mut cases = 0;
        for trial in 0..4000 {
            let Some(model) = model_of_trial(&mut rng, &d, trial % 4 == 0) else {
                continue;
            };
            let t = rng.random_range(-PI..PI);
            let mut theta: [f64; 3] = std::array::from_fn(|_| rng.random_range(-PI..PI));
            match trial % 3 {
                0 => theta = [t; 3],
                1 => theta[1] = theta[0],
                _ => {}
            }
            let legs = Legs::new(&model, &theta, Path::Fast);
            let g = &legs.eq.g;
            let axes = [[1.0, 0.0], [0.0, 1.0], [-1.0, 0.0], [0.0, -1.0]];
            let angle = |rng: &mut rand_chacha::ChaCha8Rng| {
                if rng.random_range(0..5) == 0 {
                    axes[rng.random_range(0..4)]
                } else {
                    let a: f64 = rng.random_range(-PI..PI);
                    [a.cos(), a.sin()]
                }
            };
            for _ in 0..8 {
                let cs: [[f64; 2]; 3] = std::array::from_fn(|_| angle(&mut rng));
                assert_eq!(legs.eq.residuals(&cs), legs.eq.residuals_reference(&cs));
                for q in 0..3 {
                    assert_eq!(legs.eq.half_angle(q), legs.eq.half_angle_reference(q));
                }
                // x·q without the products by the padding of x against the full loop.
                let quad = [cs[0][0], cs[1][1], -cs[2][0]];
                let padded = |n: usize| -> [f64; 9] {
                    std::array::from_fn(|i| {
                        if i < n {
                            g[i % 3][i / 3][(i + 1) % 3]
                        } else {
                            0.0
                        }
                    })
                };
                let full = |x: &[f64; 9]| {
                    let mut out = [0.0; 9];
                    for i in 0..7 {
                        out[i] += x[i] * quad[0];
                        out[i + 1] += x[i] * quad[1];
                        out[i + 2] += x[i] * quad[2];
                    }
                    out
                };
                let (x1, x3, x5, x7) = (padded(1), padded(3), padded(5), padded(7));
                assert_eq!(mul_quadratic::<1>(&x1, &quad), full(&x1));
                assert_eq!(mul_quadratic::<3>(&x3, &quad), full(&x3));
                assert_eq!(mul_quadratic::<5>(&x5, &quad), full(&x5));
                assert_eq!(mul_quadratic::<7>(&x7, &quad), full(&x7));
                for (q, &(i, k)) in PAIRS.iter().enumerate() {
                    let (vi, vk) = (v3(cs[i]), v3(cs[k]));
                    let (di, dk) = (dv3(cs[i]), dv3(cs[k]));
                    assert_eq!(form_vv(&g[q], cs[i], cs[k]), bilinear(&vi, &g[q], &vk));
                    assert_eq!(form_dv_v(&g[q], cs[i], cs[k]), bilinear(&di, &g[q], &vk));
                    assert_eq!(form_v_dv(&g[q], cs[i], cs[k]), bilinear(&vi, &g[q], &dk));
                }
                let (fast, reference) = (
                    back_substitute(&legs, cs[2]),
                    back_substitute_reference(&legs, cs[2]),
                );
                assert_eq!(fast.is_some(), reference.is_some());
                if let (Some(a), Some(b)) = (fast, reference) {
                    assert_eq!((a.phi1, a.phi2, a.e12), (b.phi1, b.phi2, b.e12));
                    cases += 1;
                }
            }
        }
        assert!(cases > 5000, "{cases}");
    }

    #[test]
    fn unit_angle_equals_the_library_atan2_to_a_few_ulps() {
        // Random angles over the circle (and their unit vectors as cos/sin give them), the
        // octant boundaries and their neighbours, the axes with zeros of both signs, and
        // vectors not exactly of unit length: within 2 ulps of the wrapped atan2 (relative for
        // small angles), and always in (−π, π] as `wrap_angle` leaves it.
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(29);
        let mut worst: f64 = 0.0;
        let mut check = |c: f64, s: f64| {
            let got = unit_angle([c, s]);
            let want = wrap_angle(s.atan2(c));
            let ulp = f64::EPSILON * want.abs();
            assert!(
                (got - want).abs() <= 2.0 * ulp.max(f64::MIN_POSITIVE),
                "({c}, {s}): {got} vs {want}"
            );
            assert_eq!(got.to_bits(), wrap_angle(got).to_bits(), "({c}, {s})");
            if want != 0.0 {
                worst = worst.max((got - want).abs() / ulp);
            }
        };
        for _ in 0..400_000 {
            let a: f64 = rng.random_range(-PI..PI);
            let (s, c) = a.sin_cos();
            check(c, s);
            let r = rng.random_range(0.5..2.0);
            check(r * c, r * s);
        }
        for k in -8..=8 {
            let a = k as f64 * PI / 8.0;
            for d in [-1e-12, -1e-15, 0.0, 1e-15, 1e-12] {
                let (s, c) = (a + d).sin_cos();
                check(c, s);
            }
        }
        for e in [1e-300, 1e-20, 1e-9, 1e-3] {
            for (c, s) in [
                (1.0, e),
                (1.0, -e),
                (-1.0, e),
                (-1.0, -e),
                (e, 1.0),
                (-e, -1.0),
            ] {
                check(c, s);
            }
        }
        for (c, s) in [
            (1.0, 0.0),
            (1.0, -0.0),
            (-1.0, 0.0),
            (-1.0, -0.0),
            (0.0, 1.0),
        ] {
            check(c, s);
        }
        for (c, s) in [
            (-0.0, 1.0),
            (0.0, -1.0),
            (-0.0, -1.0),
            (0.5, 0.5),
            (-0.5, -0.5),
        ] {
            check(c, s);
        }
        assert!(worst <= 2.0, "{worst}");
        assert_eq!(unit_angle([-1.0, -0.0]), PI);
        assert_eq!(unit_angle([0.0, 0.0]), 0.0);
    }

    #[test]
    fn unit_angle_in_two_lanes_equals_unit_angle_bit_for_bit() {
        // Random vectors over the circle (unit and not), the octant boundaries and their
        // neighbours, the axes with zeros of both signs, near ±π, and vectors that fall back to
        // atan2 (zero, infinite, NaN), paired at random and with each other.
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(31);
        let mut v: Vec<[f64; 2]> = Vec::new();
        for _ in 0..20_000 {
            let a: f64 = rng.random_range(-PI..PI);
            let (s, c) = a.sin_cos();
            v.push([c, s]);
            let r = rng.random_range(0.5..2.0);
            v.push([r * c, r * s]);
        }
        for k in -8..=8 {
            let a = k as f64 * PI / 8.0;
            for d in [
                -1e-11, -1e-12, -1e-13, -1e-15, 0.0, 1e-15, 1e-13, 1e-12, 1e-11,
            ] {
                let (s, c) = (a + d).sin_cos();
                v.push([c, s]);
            }
        }
        for e in [1e-300, 1e-20, 1e-12, 1e-9, 1e-3] {
            v.extend([
                [1.0, e],
                [1.0, -e],
                [-1.0, e],
                [-1.0, -e],
                [e, 1.0],
                [-e, -1.0],
            ]);
        }
        v.extend([
            [1.0, 0.0],
            [1.0, -0.0],
            [-1.0, 0.0],
            [-1.0, -0.0],
            [0.0, 1.0],
            [-0.0, 1.0],
            [0.0, -1.0],
            [-0.0, -1.0],
            [0.5, 0.5],
            [-0.5, -0.5],
            [0.0, 0.0],
            [f64::INFINITY, 1.0],
            [1.0, f64::NEG_INFINITY],
            [f64::NAN, 1.0],
            [1.0, f64::NAN],
        ]);
        let bits = |x: f64| if x.is_nan() { u64::MAX } else { x.to_bits() };
        let n = v.len();
        for k in 0..4 * n {
            let (a, b) = if k < n {
                (v[k], v[(k + 1) % n])
            } else {
                (v[rng.random_range(0..n)], v[rng.random_range(0..n)])
            };
            let got = unit_angle2([a, b]);
            let want = [unit_angle(a), unit_angle(b)];
            assert_eq!(
                got.map(bits),
                want.map(bits),
                "{a:?} {b:?}: {got:?} vs {want:?}"
            );
        }
    }

    #[test]
    fn polynomial_in_coefficient_pairs_equals_its_reference_bit_for_bit() {
        // Random θ on random geometries, equal angles (exact multiple roots), and angles
        // near ±180°: every coefficient with the same bits.
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(37);
        let base = Model::default();
        for trial in 0..400 {
            let Some(model) = model_of_trial(&mut rng, &base, trial % 4 == 0) else {
                continue;
            };
            let a: f64 = rng.random_range(-PI..PI);
            let random: [f64; 3] = std::array::from_fn(|_| rng.random_range(-PI..PI));
            for theta in [random, [a; 3], [a, a, random[2]], [PI, -PI, PI - 1e-9]] {
                let cs_theta = theta.map(|t| [t.cos(), t.sin()]);
                let eq = DistanceEquations::new(&model, &cs_theta, characteristic_length(&model));
                let (got, want) = (eq.polynomial(), eq.polynomial_reference());
                assert_eq!(
                    got.map(f64::to_bits),
                    want.map(f64::to_bits),
                    "{theta:?}: {got:?} vs {want:?}"
                );
            }
        }
    }

    #[test]
    fn angle_solutions_in_two_lanes_equal_the_scalar_ones_bit_for_bit() {
        // Random equations, near tangency on both sides of the round-off margin, exactly
        // tangent, and degenerate (ρ = 0): both lanes as two scalar calls, None when either is.
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(41);
        let mut hs: Vec<[f64; 3]> = Vec::new();
        for _ in 0..20_000 {
            let h: [f64; 3] = std::array::from_fn(|_| rng.random_range(-2.0..2.0));
            hs.push(h);
            let rho = h[1].hypot(h[2]);
            for f in [1.0, 1.0 + 1e-9, 1.0 + 1e-8, 1.0 - 1e-12, -1.0] {
                hs.push([f * rho, h[1], h[2]]);
            }
        }
        hs.extend([
            [0.0, 0.0, 0.0],
            [1.0, 0.0, 0.0],
            [0.0, 1.0, 0.0],
            [-0.0, 0.0, -1.0],
        ]);
        let bits = |x: Option<[[f64; 2]; 2]>| x.map(|v| v.map(|c| c.map(f64::to_bits)));
        for k in 0..hs.len() {
            let (a, b) = (hs[k], hs[rng.random_range(0..hs.len())]);
            let lanes = std::array::from_fn(|i| f64x2::new([a[i], b[i]]));
            let got = solve_angle2(&lanes);
            let want = solve_angle(&a).zip(solve_angle(&b));
            assert_eq!(
                got.map(|[x, y]| (bits(Some(x)), bits(Some(y)))),
                want.map(|(x, y)| (bits(Some(x)), bits(Some(y)))),
                "{a:?} {b:?}"
            );
        }
    }

    #[test]
    fn angle_solutions_satisfy_their_equation() {
        for h in [[0.3, 1.0, -0.5], [-0.9, 0.2, 1.0], [0.0, 0.0, 2.0]] {
            for cs in solve_angle(&h).unwrap() {
                assert!((cs[0].hypot(cs[1]) - 1.0).abs() < 1e-15);
                assert!((h[0] + h[1] * cs[0] + h[2] * cs[1]).abs() < 1e-15);
            }
        }
        assert!(solve_angle(&[2.0, 1.0, 1.0]).is_none());
    }
}
