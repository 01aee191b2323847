//! Tilt capacity, heave range, the computed home pose and the usable volume.
//!
//! - **Tilt capacity** at height z: the largest tilt t such that every orientation with tilt
//!   ≤ t, at every azimuth, is usable all along the ray from zero tilt. Per azimuth a, the
//!   ray ψ(t) = [`psi_of_tilt`](crate::orientation::psi_of_tilt)(t, a) is stepped outward from
//!   t = 0 in steps of `RAY_STEP` (0.25°) to the first unusable step, and that bracket is
//!   bisected to `TILT_TOL` (1e-7 rad); the reported tilt is the bracket's usable end. Rays
//!   end at [`RAY_END`] (89°). At least 720 azimuths a_k = −π + 2πk/n, then the worst one is
//!   refined by golden-section search between its neighbours. 0 when the zero-tilt pose is not
//!   usable. The stepping is exact up to features narrower than one step along the ray.
//!   Each pose check of a model without joint limits runs the trigonometry-free kernel of
//!   [`super::kernel`] (equal decisions to the reference test), and a usable check also
//!   yields a cell of the ray certified usable by bounds on how fast the measures can change
//!   ([`super::kernel::RayCertificate`]): steps and bisection points inside it are usable
//!   without being evaluated, so the answer is the plain scan's, bit for bit (tested against
//!   [`ray_capacity_stepped`]). The 3-D study uses
//!   [`tilt_capacity_min`]: rays stepped only up to the smallest capacity found so far, which
//!   leaves the capacity and its azimuth unchanged.
//! - **Heave range**: from the home height, the zero-tilt pose is stepped up and down in 1 mm
//!   steps to the first unusable height and each end bisected to `HEAVE_TOL` (1e-7 m).
//! - **Home** (for a model without the `home` key): zero-tilt heights from 0 to l1 + l2 in
//!   steps of at most 1 mm, the widest run of usable ones (ends bisected to 1e-7 m), its
//!   midpoint.
//! - **Volume**: ∫ area(z) dz over the heave range by the trapezoidal rule on 41 equally
//!   spaced heights, each area from a 101×101 map (see [`super::map`]).

use std::sync::atomic::{AtomicU64, Ordering};

use rayon::prelude::*;

use super::kernel::RayCertificate;
use super::map::{grid, usable_area, usable_grid};
use super::measures::Evaluator;
use super::WorkspaceError;

/// Largest step along a tilt ray (rad): 0.25°.
pub(crate) const RAY_STEP: f64 = 0.25 * std::f64::consts::PI / 180.0;
/// End of every tilt ray (rad): 89°.
pub const RAY_END: f64 = 89.0 * std::f64::consts::PI / 180.0;
/// Steps of a ray: k·`RAY_STEP` for k = 1..=`ray_steps()`, the last one cut at [`RAY_END`].
#[inline(always)]
pub(crate) fn ray_steps() -> usize {
    (RAY_END / RAY_STEP).ceil() as usize
}

/// Tilt of step k of a ray (rad): k·`RAY_STEP`, at most [`RAY_END`].
#[inline(always)]
pub(crate) fn ray_step(k: usize) -> f64 {
    (k as f64 * RAY_STEP).min(RAY_END)
}
/// Bisection tolerance of a ray's first unusable tilt (rad).
pub(crate) const TILT_TOL: f64 = 1e-7;
/// The azimuths scanned first by the bounded scans (every `COARSE`-th one).
pub(crate) const COARSE: usize = 16;
/// Bisection tolerance of the heave range's ends (m).
pub(crate) const HEAVE_TOL: f64 = 1e-7;
/// Step of the heave and home scans (m).
pub(crate) const HEIGHT_STEP: f64 = 1e-3;

/// Bisects [lo, hi] (f(lo) true, f(hi) false) to a width ≤ tol; returns (lo, hi).
fn bisect(mut lo: f64, mut hi: f64, tol: f64, f: impl Fn(f64) -> bool) -> (f64, f64) {
    while (hi - lo).abs() > tol {
        let mid = 0.5 * (lo + hi);
        if mid == lo || mid == hi {
            break;
        }
        if f(mid) {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    (lo, hi)
}

/// The ray scan of the definition (module documentation) with certified skips:
/// `check(t, certify)` returns whether tilt t is usable and a length h ≥ 0 such that every
/// tilt in [t, t + h] is usable as well (asked for with `certify`; 0 otherwise). Certificates
/// are asked for while they cover at least one step (not within a bisection, whose cells are
/// far shorter than its bracket). A step or bisection point inside a certified cell is usable without being
/// evaluated, so the bracket, the bisection and the answer are those of the plain scan
/// (`check` with h = 0 everywhere). With a finite `bound` (rad) the scan stops at its first
/// step beyond `bound` and returns that (usable) step, or, within the bisection, at its first
/// usable point beyond `bound`.
pub(crate) fn scan_ray(check: impl FnMut(f64, bool) -> (bool, f64), bound: f64) -> f64 {
    scan_ray_covered(check, bound, None)
}

/// [`scan_ray`] on the ray at azimuth a (rad) that also skips the tilts certified usable by
/// the cells of earlier rays in `cover` (see [`RayCover`]) and adds its own cells to it. The
/// answer is that of [`scan_ray`].
pub(crate) fn scan_ray_covered(
    mut check: impl FnMut(f64, bool) -> (bool, f64),
    bound: f64,
    cover: Option<(&mut RayCover, f64)>,
) -> f64 {
    match cover {
        None => scan(&mut check, bound, &mut NoCover),
        Some((cover, azimuth)) => {
            cover.begin(azimuth);
            let out = scan(&mut check, bound, cover);
            cover.finish();
            out
        }
    }
}

/// Cells of other rays for [`scan`].
trait Cells {
    /// The end of a cell that contains tilt t (rad), −∞ if none.
    fn covered(&mut self, t: f64) -> f64;
    /// [`Cells::covered`] for the steps of a ray, asked in increasing order of t.
    fn covered_ascending(&mut self, t: f64) -> f64 {
        self.covered(t)
    }
    /// Takes note of the cell [t, t + h] (rad) of the present ray.
    fn record(&mut self, t: f64, h: f64);
}

/// No cells.
struct NoCover;

impl Cells for NoCover {
    #[inline(always)]
    fn covered(&mut self, _: f64) -> f64 {
        f64::NEG_INFINITY
    }
    #[inline(always)]
    fn record(&mut self, _: f64, _: f64) {}
}

/// The scan of [`scan_ray_covered`].
#[inline(always)]
fn scan(
    check: &mut impl FnMut(f64, bool) -> (bool, f64),
    bound: f64,
    cells: &mut impl Cells,
) -> f64 {
    let mut reach = cells.covered(0.0);
    if reach < 0.0 {
        let (ok, h) = check(0.0, true);
        if !ok {
            return 0.0;
        }
        if h > 0.0 {
            cells.record(0.0, h);
        }
        reach = h;
    }
    let mut certify = reach >= RAY_STEP;
    let mut prev = 0.0;
    for k in 1..=ray_steps() {
        let t = ray_step(k);
        if t > reach {
            let end = cells.covered_ascending(t);
            if end >= t {
                reach = end;
            } else {
                let (ok, h) = check(t, certify);
                if !ok {
                    // The bisection of `bisect`, with the certified cells.
                    let (mut lo, mut hi) = (prev, t);
                    while (hi - lo).abs() > TILT_TOL {
                        let mid = 0.5 * (lo + hi);
                        if mid == lo || mid == hi {
                            break;
                        }
                        if mid <= reach || cells.covered(mid) >= mid || check(mid, false).0 {
                            lo = mid;
                            if lo > bound {
                                return lo;
                            }
                        } else {
                            hi = mid;
                        }
                    }
                    return lo;
                }
                if h > 0.0 {
                    cells.record(t, h);
                }
                reach = t + h;
                certify &= h >= RAY_STEP;
            }
        }
        prev = t;
        if prev > bound {
            return prev;
        }
    }
    RAY_END
}

/// Most cells a [`RayCover`] keeps.
const COVER_CAP: usize = 512;

/// A cell certified usable on one ray: tilt t0 (rad), length h (rad), azimuth a0 (rad) and
/// the rate λ (1/rad) at which it shrinks per radian of azimuth.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
struct CoverCell {
    t0: f64,
    h: f64,
    a0: f64,
    lambda: f64,
}

/// The cells certified usable on earlier rays of one height, reused on the rays beside them.
///
/// A [`super::kernel::RayCertificate`] cell [t0, t0 + h] of the ray at azimuth a0 certifies
/// more than its own ray. Its bounds hold along any path through orientations of tilt in
/// [0, t0 + H] on which the platform's angular velocity is at most 1, the sphere centres move
/// at most at v = p (1 + ½ σ) and k_ψ = 1 + cos t changes at most at σ, per unit of path
/// length, for a path of length at most h from (t0, a0) (the type's documentation uses
/// nothing else of the ray: the lengths of the ψ columns of J_S at t0 that it starts from are
/// carried along the path by the same derivative bounds). At fixed tilt t0 the rotation R(a) = Z(a) Y(t0) Z(−a) turns with angular
/// velocity e_z − w (dR/da Rᵀ = [e_z]× − [R e_z]×), of length f = 2 sin(t0/2), O7 moves at
/// p (1 − cos t0) = p f²/2, the sphere centres at most at p f (1 + f/2), and k_ψ is
/// constant; so with u = λ a, λ = t0 (1 + t0/2) ≥ f (1 + f/2) (f ≤ t0; no trigonometry), the
/// azimuth at fixed tilt is such a path (angular velocity f/λ ≤ 1, sphere centres at most at
/// p ≤ v). Going from (t0, a0) first
/// along the azimuth to a and then along the ray at a to t, every orientation (t, a) with
/// t ≥ 0 and |t − t0| + λ |a − a0| ≤ h is usable, in exact arithmetic with the certificate's
/// margin to spare (λ is taken a relative 1e-9 larger for round-off). On the ray at a the
/// cell covers [t0 − r, t0 + r], r = h − λ |a − a0|.
///
/// A cover keeps the cells of the last ray it was used on (those it made and those of earlier
/// rays it used), sorted by t0, in fixed-size arrays: no allocation. On a ray, the cells that
/// reach it are sorted by the start t0 − r of their interval, with the running maximum of the
/// ends t0 + r: the largest end among the intervals that start at or before t is at least t
/// exactly when some interval contains t, and it is then the farthest certified tilt.
#[derive(Debug, Clone)]
pub(crate) struct RayCover {
    /// Two buffers of cells sorted by t0: `cells[cur][..len]` are the last ray's.
    cells: [[CoverCell; COVER_CAP]; 2],
    cur: usize,
    len: usize,
    /// Whether cell j of `cells[cur]` was used on the present ray.
    used: [bool; COVER_CAP],
    /// The intervals (start, end, cell) on the present ray, sorted by start, and how many.
    live: [(f64, f64, u32); COVER_CAP],
    live_len: usize,
    /// The number of intervals of `live` that start at or before the last step asked for.
    cursor: usize,
    /// The running maximum of the ends of `live` and the cell attaining it.
    reach: [(f64, u32); COVER_CAP],
    /// The cells made on the present ray, in increasing t0, and how many.
    fresh: [CoverCell; COVER_CAP],
    fresh_len: usize,
    /// The present ray's azimuth (rad).
    azimuth: f64,
}

impl RayCover {
    /// An empty cover on the heap (for the workspace layer's threads; the design's scan
    /// keeps one on its stack).
    pub(crate) fn boxed() -> Box<RayCover> {
        Box::new(RayCover::new())
    }

    /// An empty cover.
    pub(crate) fn new() -> RayCover {
        RayCover {
            cells: [[CoverCell::default(); COVER_CAP]; 2],
            cur: 0,
            len: 0,
            used: [false; COVER_CAP],
            live: [(0.0, 0.0, 0); COVER_CAP],
            live_len: 0,
            cursor: 0,
            reach: [(0.0, 0); COVER_CAP],
            fresh: [CoverCell::default(); COVER_CAP],
            fresh_len: 0,
            azimuth: 0.0,
        }
    }

    /// Starts the ray at `azimuth` (rad).
    fn begin(&mut self, azimuth: f64) {
        self.azimuth = azimuth;
        self.live_len = 0;
        self.fresh_len = 0;
        let mut n = 0;
        for (j, c) in self.cells[self.cur][..self.len].iter().enumerate() {
            self.used[j] = false;
            let r = c.h - c.lambda * (azimuth - c.a0).abs();
            if r > 0.0 {
                // Insertion by start (the cells come nearly in that order).
                let item = (c.t0 - r, c.t0 + r, j as u32);
                let mut k = n;
                while k > 0 && self.live[k - 1].0 > item.0 {
                    self.live[k] = self.live[k - 1];
                    k -= 1;
                }
                self.live[k] = item;
                n += 1;
            }
        }
        let mut best = (f64::NEG_INFINITY, 0);
        for (m, &(_, end, j)) in self.live[..n].iter().enumerate() {
            if end > best.0 {
                best = (end, j);
            }
            self.reach[m] = best;
        }
        self.live_len = n;
        self.cursor = 0;
    }

    /// Ends the ray: the cells kept are the used ones and the fresh ones, merged by t0.
    fn finish(&mut self) {
        let (cells, out) = {
            let [a, b] = &mut self.cells;
            if self.cur == 0 {
                (&*a, b)
            } else {
                (&*b, a)
            }
        };
        let used = &self.used;
        let mut old = cells[..self.len]
            .iter()
            .enumerate()
            .filter(|(j, _)| used[*j])
            .map(|(_, c)| c)
            .peekable();
        let mut fresh = self.fresh[..self.fresh_len].iter().peekable();
        let mut n = 0;
        while n < COVER_CAP {
            let next = match (old.peek(), fresh.peek()) {
                (None, None) => break,
                (Some(o), Some(f)) if o.t0 <= f.t0 => old.next(),
                (Some(_), None) => old.next(),
                (_, Some(_)) => fresh.next(),
            };
            out[n] = *next.expect("peeked");
            n += 1;
        }
        self.len = n;
        self.cur = 1 - self.cur;
    }

    /// The answer of [`Cells::covered`] at tilt t given the number m of intervals of `live`
    /// that start at or before t.
    #[inline(always)]
    fn covered_at(&mut self, t: f64, m: usize) -> f64 {
        if m == 0 {
            return f64::NEG_INFINITY;
        }
        let (end, j) = self.reach[m - 1];
        if end >= t {
            self.used[j as usize] = true;
            end
        } else {
            f64::NEG_INFINITY
        }
    }
}

impl Cells for RayCover {
    /// The largest end t0 + r of the intervals that contain tilt t (rad), −∞ if none.
    #[inline]
    fn covered(&mut self, t: f64) -> f64 {
        let m = self.live[..self.live_len].partition_point(|c| c.0 <= t);
        self.covered_at(t, m)
    }

    /// [`Cells::covered`], the intervals that start at or before t found from those of the
    /// last step (the same count as the binary search of `covered`).
    #[inline]
    fn covered_ascending(&mut self, t: f64) -> f64 {
        let mut m = self.cursor;
        while m < self.live_len && self.live[m].0 <= t {
            m += 1;
        }
        self.cursor = m;
        self.covered_at(t, m)
    }

    /// Adds the cell [t0, t0 + h] of the present ray.
    fn record(&mut self, t0: f64, h: f64) {
        if self.fresh_len == COVER_CAP {
            return;
        }
        // t0 ≥ 2 sin(t0/2) (type documentation).
        self.fresh[self.fresh_len] = CoverCell {
            t0,
            h,
            a0: self.azimuth,
            lambda: t0 * (1.0 + 0.5 * t0) * (1.0 + 1e-9),
        };
        self.fresh_len += 1;
    }
}

/// The capacity of one ray: the usable end of the bracketed first unusable tilt (rad), or
/// [`RAY_END`] when the whole ray is usable; 0 when the zero-tilt pose is not usable.
#[must_use]
pub fn ray_capacity(ev: &Evaluator, z: f64, azimuth: f64) -> f64 {
    ray_capacity_below(ev, z, azimuth, f64::INFINITY)
}

/// [`ray_capacity`] when it is at most `bound` (rad); otherwise some tilt > `bound` at which
/// the ray is still usable (the ray is stepped only to its first step beyond `bound`). The
/// smallest capacity over rays, and the first ray attaining it, are therefore the same
/// whether each ray is given the smallest capacity found so far as its bound or none.
///
/// For a model without joint limits, steps inside a cell certified usable by
/// [`super::kernel::RayCertificate`] are not evaluated (the answer is unchanged).
#[must_use]
pub fn ray_capacity_below(ev: &Evaluator, z: f64, azimuth: f64, bound: f64) -> f64 {
    ray_scan(ev, z, azimuth, bound, ev.ray_certificate().as_ref(), None)
}

/// [`ray_capacity_below`] with the ray certificate `cert` of `ev` and the cells of earlier
/// rays of height `z` in `cover` (same answer).
fn ray_scan(
    ev: &Evaluator,
    z: f64,
    azimuth: f64,
    bound: f64,
    cert: Option<&RayCertificate>,
    cover: Option<&mut RayCover>,
) -> f64 {
    let sc = azimuth.sin_cos();
    scan_ray_covered(
        |t, certify| ev.usable_tilt_ahead(z, t, azimuth, sc, cert.filter(|_| certify)),
        bound,
        cover.map(|c| (c, azimuth)),
    )
}

/// [`ray_capacity_below`] without the certified skips: every step evaluated (the reference
/// of the certified scan, for tests).
#[must_use]
pub fn ray_capacity_stepped(ev: &Evaluator, z: f64, azimuth: f64, bound: f64) -> f64 {
    let sc = azimuth.sin_cos();
    scan_ray(|t, _| (ev.usable_tilt_with(z, t, azimuth, sc), 0.0), bound)
}

/// The tilt capacity at one height.
#[derive(Debug, Clone, PartialEq)]
pub struct TiltCapacity {
    /// O7z (m).
    pub z: f64,
    /// The tilt capacity: the smallest ray capacity (rad).
    pub capacity: f64,
    /// The azimuth where it is attained (rad).
    pub azimuth: f64,
    /// (azimuth, ray capacity) of every azimuth of the scan (rad), before the refinement.
    pub per_azimuth: Vec<(f64, f64)>,
}

/// The tilt capacity at height z (m) over `n_azimuth` (≥ 720) azimuths, in parallel, refined
/// at the worst azimuth.
pub fn tilt_capacity(
    ev: &Evaluator,
    z: f64,
    n_azimuth: usize,
) -> Result<TiltCapacity, WorkspaceError> {
    scan_azimuths(ev, z, n_azimuth, false)
}

/// The smallest capacity over `n_azimuth` (≥ 720) azimuths at height z, refined at the worst
/// azimuth: the same capacity and azimuth as [`tilt_capacity`], faster, since every ray is
/// stepped only to the smallest capacity found so far (shared between the threads). Each
/// entry of `per_azimuth` is the ray's capacity or, where that exceeds the tilt capacity, a
/// usable tilt above the tilt capacity.
pub fn tilt_capacity_min(
    ev: &Evaluator,
    z: f64,
    n_azimuth: usize,
) -> Result<TiltCapacity, WorkspaceError> {
    scan_azimuths(ev, z, n_azimuth, true)
}

/// The scan of [`tilt_capacity`] (`bounded` false: every ray to its capacity) or of
/// [`tilt_capacity_min`] (`bounded`: every ray to the smallest capacity found so far).
fn scan_azimuths(
    ev: &Evaluator,
    z: f64,
    n_azimuth: usize,
    bounded: bool,
) -> Result<TiltCapacity, WorkspaceError> {
    if n_azimuth < 720 {
        return Err(WorkspaceError::BadInput {
            what: "azimuths",
            value: n_azimuth as f64,
            why: "must be at least 720",
        });
    }
    let az =
        |k: usize| -std::f64::consts::PI + 2.0 * std::f64::consts::PI * k as f64 / n_azimuth as f64;
    if !ev.usable(z, 0.0, 0.0) {
        return Ok(TiltCapacity {
            z,
            capacity: 0.0,
            azimuth: 0.0,
            per_azimuth: (0..n_azimuth).map(|k| (az(k), 0.0)).collect(),
        });
    }
    let best = AtomicU64::new(f64::INFINITY.to_bits());
    let mut per_azimuth = vec![(0.0, 0.0); n_azimuth];
    let cert = ev.ray_certificate();
    // Each thread's run of consecutive azimuths shares one cover (same answers).
    let ray = |cover: &mut Box<RayCover>, (k, out): (usize, &mut (f64, f64))| {
        let a = az(k);
        let bound = if bounded {
            f64::from_bits(best.load(Ordering::Relaxed))
        } else {
            f64::INFINITY
        };
        let c = ray_scan(ev, z, a, bound, cert.as_ref(), Some(&mut **cover));
        if bounded {
            // Capacities are ≥ 0, so their bit patterns order as the numbers do.
            best.fetch_min(c.to_bits(), Ordering::Relaxed);
        }
        *out = (a, c);
    };
    if bounded {
        // Every `COARSE`-th azimuth first: a bound near the minimum early, so that fewer rays
        // are bisected (the minimum and its first azimuth do not depend on the order).
        for pass in [true, false] {
            per_azimuth
                .par_iter_mut()
                .with_min_len(8)
                .enumerate()
                .filter(|(k, _)| (k % COARSE == 0) == pass)
                .for_each_init(RayCover::boxed, ray);
        }
    } else {
        per_azimuth
            .par_iter_mut()
            .with_min_len(8)
            .enumerate()
            .for_each_init(RayCover::boxed, ray);
    }
    Ok(refine(ev, z, n_azimuth, per_azimuth))
}

/// The golden-section refinement between the neighbours of the worst azimuth of a scan.
fn refine(ev: &Evaluator, z: f64, n_azimuth: usize, per_azimuth: Vec<(f64, f64)>) -> TiltCapacity {
    let az =
        |k: usize| -std::f64::consts::PI + 2.0 * std::f64::consts::PI * k as f64 / n_azimuth as f64;
    let (k_min, &(mut best_a, mut best_t)) = per_azimuth
        .iter()
        .enumerate()
        .min_by(|x, y| x.1 .1.total_cmp(&y.1 .1))
        .expect("at least 720 azimuths");
    // Golden-section refinement between the neighbours of the worst azimuth.
    let step = 2.0 * std::f64::consts::PI / n_azimuth as f64;
    let (mut lo, mut hi) = (az(k_min) - step, az(k_min) + step);
    let g = 0.5 * (5f64.sqrt() - 1.0);
    let cert = ev.ray_certificate();
    let mut cover = RayCover::boxed();
    let mut ray = |a: f64| ray_scan(ev, z, a, f64::INFINITY, cert.as_ref(), Some(&mut cover));
    let mut x1 = hi - g * (hi - lo);
    let mut x2 = lo + g * (hi - lo);
    let mut f1 = ray(x1);
    let mut f2 = ray(x2);
    for _ in 0..30 {
        for (x, f) in [(x1, f1), (x2, f2)] {
            if f < best_t {
                (best_a, best_t) = (x, f);
            }
        }
        if f1 < f2 {
            hi = x2;
            (x2, f2) = (x1, f1);
            x1 = hi - g * (hi - lo);
            f1 = ray(x1);
        } else {
            lo = x1;
            (x1, f1) = (x2, f2);
            x2 = lo + g * (hi - lo);
            f2 = ray(x2);
        }
    }
    for (x, f) in [(x1, f1), (x2, f2)] {
        if f < best_t {
            (best_a, best_t) = (x, f);
        }
    }
    TiltCapacity {
        z,
        capacity: best_t,
        azimuth: crate::kinematics::inverse::wrap_angle(best_a),
        per_azimuth,
    }
}

/// The zero-tilt heave range [lo, hi] (m) around the home height: both ends usable, the
/// heights just beyond them (within `HEAVE_TOL`) not.
pub fn heave_range(ev: &Evaluator) -> Result<[f64; 2], WorkspaceError> {
    let z0 = ev.home()[0];
    let ok = |z: f64| ev.usable(z, 0.0, 0.0);
    if !ok(z0) {
        return Err(WorkspaceError::HomeNotUsable {
            z: z0,
            psi_x: 0.0,
            psi_y: 0.0,
            mode: ev.mode().to_string(),
            why: ev.why_not_usable(&ev.measure(z0, 0.0, 0.0)),
        });
    }
    let m = ev.model();
    let reach = m.l1() + m.l2();
    let mut ends = [z0; 2];
    for (k, dir) in [-1.0, 1.0].into_iter().enumerate() {
        let mut prev = z0;
        let mut found = None;
        let steps = ((reach + z0.abs()) / HEIGHT_STEP).ceil() as usize + 2;
        for s in 1..=steps {
            let z = z0 + dir * s as f64 * HEIGHT_STEP;
            if !ok(z) {
                found = Some(z);
                break;
            }
            prev = z;
        }
        ends[k] = match found {
            Some(bad) => bisect(prev, bad, HEAVE_TOL, ok).0,
            None => prev,
        };
    }
    Ok(ends)
}

/// The computed home pose [z, 0, 0] of a model without the `home` key (see the module
/// documentation).
pub fn home_pose(ev: &Evaluator) -> Result<[f64; 3], WorkspaceError> {
    let m = ev.model();
    let top = m.l1() + m.l2();
    let n = (top / HEIGHT_STEP).ceil() as usize;
    let zs: Vec<f64> = (0..=n).map(|k| top * k as f64 / n as f64).collect();
    let flags: Vec<bool> = zs.par_iter().map(|&z| ev.usable(z, 0.0, 0.0)).collect();
    let ok = |z: f64| ev.usable(z, 0.0, 0.0);
    let mut best: Option<(f64, f64)> = None;
    let mut k = 0;
    while k <= n {
        if !flags[k] {
            k += 1;
            continue;
        }
        let start = k;
        while k < n && flags[k + 1] {
            k += 1;
        }
        let lo = if start == 0 {
            zs[0]
        } else {
            bisect(zs[start], zs[start - 1], HEAVE_TOL, ok).0
        };
        let hi = if k == n {
            zs[n]
        } else {
            bisect(zs[k], zs[k + 1], HEAVE_TOL, ok).0
        };
        if best.is_none_or(|(a, b)| hi - lo > b - a) {
            best = Some((lo, hi));
        }
        k += 1;
    }
    match best {
        Some((lo, hi)) => Ok([0.5 * (lo + hi), 0.0, 0.0]),
        None => Err(WorkspaceError::NoHome {
            height: top,
            mode: ev.mode().to_string(),
        }),
    }
}

/// The whole 3-D workspace of one mode.
#[derive(Debug, Clone, PartialEq)]
pub struct VolumeStudy {
    /// The zero-tilt heave range [lo, hi] (m).
    pub heave_range: [f64; 2],
    /// The heights of the study, equally spaced over the heave range (m).
    pub heights: Vec<f64>,
    /// The usable area connected to (0, 0) at each height (rad²).
    pub areas: Vec<f64>,
    /// The tilt capacity at each height.
    pub capacities: Vec<TiltCapacity>,
    /// ∫ area dz over the heave range (m·rad²).
    pub volume: f64,
    /// The height of the largest tilt capacity (m).
    pub best_z: f64,
    /// The largest tilt capacity (rad).
    pub best_capacity: f64,
}

/// The 3-D study: heave range, then at `n_heights` heights over it the usable area of an
/// `n_map`×`n_map` map over [−T, T]² and the tilt capacity over `n_azimuth` azimuths, and
/// the volume. `rrs3 workspace` uses 41 heights, 101×101 maps and 720 azimuths.
pub fn volume_study(
    ev: &Evaluator,
    tilt_max: f64,
    n_heights: usize,
    n_map: usize,
    n_azimuth: usize,
) -> Result<VolumeStudy, WorkspaceError> {
    super::map::check_grid(tilt_max, n_map)?;
    if n_heights < 2 {
        return Err(WorkspaceError::BadInput {
            what: "heights",
            value: n_heights as f64,
            why: "must be at least 2",
        });
    }
    let heave = heave_range(ev)?;
    let (heights, areas, volume) = usable_volume(ev, tilt_max, heave, n_heights, n_map);
    let capacities = heights
        .iter()
        .map(|&z| tilt_capacity_min(ev, z, n_azimuth))
        .collect::<Result<Vec<_>, _>>()?;
    let best = capacities
        .iter()
        .max_by(|a, b| a.capacity.total_cmp(&b.capacity))
        .expect("at least two heights");
    Ok(VolumeStudy {
        heave_range: heave,
        best_z: best.z,
        best_capacity: best.capacity,
        heights,
        areas,
        capacities,
        volume,
    })
}

/// The usable volume ∫ area(z) dz over [heave[0], heave[1]] (m·rad²) by the trapezoidal rule on
/// `n_heights` (≥ 2) equally spaced heights, each area from an `n_map`×`n_map` usable mask over
/// [−T, T]²; returns (heights, areas, volume).
#[must_use]
pub fn usable_volume(
    ev: &Evaluator,
    tilt_max: f64,
    heave: [f64; 2],
    n_heights: usize,
    n_map: usize,
) -> (Vec<f64>, Vec<f64>, f64) {
    let n_heights = n_heights.max(2);
    let heights: Vec<f64> = (0..n_heights)
        .map(|k| heave[0] + (heave[1] - heave[0]) * k as f64 / (n_heights - 1) as f64)
        .collect();
    let psi = grid(tilt_max, n_map);
    let mut mask = vec![false; n_map * n_map];
    let areas: Vec<f64> = heights
        .iter()
        .map(|&z| {
            usable_grid(ev, z, &psi, &mut mask);
            usable_area(&mask, n_map, tilt_max)
        })
        .collect();
    let dz = (heave[1] - heave[0]) / (n_heights - 1) as f64;
    let volume = dz * (areas.iter().sum::<f64>() - 0.5 * (areas[0] + areas[n_heights - 1]));
    (heights, areas, volume)
}
