//! Singularity loci and region outlines over a map: curves in the (ψx, ψy) plane at one height.
//!
//! - **Parallel**: det A = 0, wherever the pose is reachable (usable or not). The sign of the
//!   normalised det Â (see [`PoseMeasures::det_a`](super::PoseMeasures::det_a)) is compared
//!   along every grid edge; each sign change is refined by bisection onto the zero set, until
//!   |det Â| ≤ 1e-9 of its scale ‖Â₁‖‖Â₂‖‖Â₃‖ (points that cannot reach it are dropped). On
//!   an edge with one unreachable end the reach boundary on the edge is found first (by
//!   bisection on the sign of the IK discriminant), and det Â is compared and bisected within
//!   the reachable part, so that a curve is followed up to the edge of the reachable region.
//! - **Serial**: a leg stretched or folded, sin(φ − θ) = 0. Within one working mode this is
//!   the boundary of the leg's reach, where its IK discriminant vanishes, and the boundary of
//!   the reachable region is where the smallest of the three discriminants does: its sign
//!   changes are refined by bisection on that sign (reachability) until the discriminant of
//!   the leg that attains it is within 1e-12 of zero. The curves run on through the corners
//!   where the limiting leg changes.
//! - **Outlines** ([`outline`]): the boundary of the usable region and of each joint limit,
//!   crossings refined by bisection on the usable test or on the limit's margin.
//!
//! Crossings are joined into ordered polylines by marching squares: the two crossings of a
//! cell are linked; a cell with four is split by the sign at its centre (evaluated there when
//! defined, else the mean of its corners); a cell with one ends its curve (the locus leaves
//! the region where it is defined inside that cell; a parallel curve that stops so next to the
//! reach boundary is ended on it, see [`BOUNDARY_LEVEL`]). Closed curves repeat their first
//! point.

use std::collections::HashMap;

use rayon::prelude::*;

use super::map::WorkspaceMap;
use super::measures::Evaluator;

/// Relative tolerance of a parallel locus point: |det Â| / (‖Â₁‖‖Â₂‖‖Â₃‖).
pub(crate) const PARALLEL_LOCUS_TOL: f64 = 1e-9;
/// Tolerance of a serial locus point on the normalised discriminant.
pub(crate) const SERIAL_LOCUS_TOL: f64 = 1e-12;
/// Length (rad) of the bracket at which an outline crossing stops its bisection.
pub(crate) const OUTLINE_TOL: f64 = 1e-9;

/// Which singularity a curve belongs to.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LocusKind {
    /// det A = 0.
    Parallel,
    /// A leg stretched or folded.
    Serial,
}

impl LocusKind {
    /// "parallel" or "serial".
    pub fn name(self) -> &'static str {
        match self {
            LocusKind::Parallel => "parallel",
            LocusKind::Serial => "serial",
        }
    }
}

/// The loci of one map: each curve a list of (ψx, ψy) points (rad) in order along it.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Loci {
    /// Parallel singularity curves.
    pub parallel: Vec<Vec<[f64; 2]>>,
    /// Serial singularity curves (the boundary of the reachable region, every leg).
    pub serial: Vec<Vec<[f64; 2]>>,
}

/// The outlines drawn over the heat maps of one map: (ψx, ψy) polylines (rad).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Outlines {
    /// The boundary of the usable region (every component).
    pub usable: Vec<Vec<[f64; 2]>>,
    /// The zero curves of the θ, elbow and sphere-cone margins (empty for an absent limit).
    pub limits: [Vec<Vec<[f64; 2]>>; 3],
}

/// The grid edges of an N×N map: edge e is horizontal (i, j)–(i, j+1) for e < N(N − 1),
/// vertical (i, j)–(i+1, j) after; nodes are row-major indices.
#[derive(Debug, Clone, Copy)]
struct Edges {
    n: usize,
}

impl Edges {
    fn count(self) -> usize {
        2 * self.n * (self.n - 1)
    }
    fn ends(self, e: usize) -> (usize, usize) {
        let n = self.n;
        let nh = n * (n - 1);
        if e < nh {
            let (i, j) = (e / (n - 1), e % (n - 1));
            (i * n + j, i * n + j + 1)
        } else {
            let k = e - nh;
            let (i, j) = (k / n, k % n);
            (i * n + j, (i + 1) * n + j)
        }
    }
    /// The cells (i, j) on either side of edge e (one or two).
    fn cells_of(self, e: usize) -> impl Iterator<Item = (usize, usize)> {
        let n = self.n;
        let nh = n * (n - 1);
        let (a, b) = if e < nh {
            let (i, j) = (e / (n - 1), e % (n - 1));
            // Horizontal (i, j)–(i, j+1): cells (i − 1, j) and (i, j).
            ((i > 0).then(|| (i - 1, j)), (i + 1 < n).then_some((i, j)))
        } else {
            let k = e - nh;
            let (i, j) = (k / n, k % n);
            // Vertical (i, j)–(i+1, j): cells (i, j − 1) and (i, j).
            ((j > 0).then(|| (i, j - 1)), (j + 1 < n).then_some((i, j)))
        };
        a.into_iter().chain(b)
    }

    /// The edges of cell (i, j) in cyclic order: bottom (ψy), right, top, left.
    fn of_cell(self, i: usize, j: usize) -> [usize; 4] {
        let n = self.n;
        let nh = n * (n - 1);
        [
            i * (n - 1) + j,
            nh + i * n + j + 1,
            (i + 1) * (n - 1) + j,
            nh + i * n + j,
        ]
    }
}

/// The point at parameter s of the segment a → b.
fn lerp(a: [f64; 2], b: [f64; 2], s: f64) -> [f64; 2] {
    [a[0] + s * (b[0] - a[0]), a[1] + s * (b[1] - a[1])]
}

/// The loci of `map` (computed by `ev`).
#[must_use]
pub fn extract_loci(ev: &Evaluator, map: &WorkspaceMap) -> Loci {
    let n = map.n;
    let z = map.z;
    let edges = Edges { n };
    let node = |k: usize| [map.psi[k / n], map.psi[k % n]];
    let det = |p: [f64; 2]| ev.det_a(z, p[0], p[1]);
    let reach = |p: [f64; 2]| min_reach(&ev.leg_reach(z, p[0], p[1]));
    let node_det: Vec<f64> = map
        .cells
        .iter()
        .map(|c| if c.reachable { c.det_a } else { f64::NAN })
        .collect();
    let node_reach: Vec<f64> = map.cells.iter().map(|c| min_reach(&c.leg_reach)).collect();
    let parallel_done = |v: f64, _: [f64; 2]| v.abs() <= PARALLEL_LOCUS_TOL;
    let parallel_points: Vec<Option<[f64; 2]>> = (0..edges.count())
        .into_par_iter()
        .map(|e| {
            let (a, b) = edges.ends(e);
            let (da, db) = (node_det[a], node_det[b]);
            match (da.is_finite(), db.is_finite()) {
                (true, true) => ((da < 0.0) != (db < 0.0))
                    .then(|| bisect(node(a), node(b), det, parallel_done))
                    .flatten(),
                (false, false) => None,
                // One end unreachable: det Â within the reachable part of the edge.
                (inside, _) => {
                    let (a, b) = if inside { (a, b) } else { (b, a) };
                    let edge = reach_bracket(node(a), node(b), reach, 0.0)?;
                    let d_end = det(edge);
                    if !d_end.is_finite() {
                        return None;
                    }
                    if parallel_done(d_end, edge) {
                        return Some(edge);
                    }
                    ((node_det[a] < 0.0) != (d_end < 0.0))
                        .then(|| bisect(node(a), edge, det, parallel_done))
                        .flatten()
                }
            }
        })
        .collect();
    let centre = |i: usize, j: usize, values: &[f64], f: &dyn Fn([f64; 2]) -> f64| {
        let p = [
            0.5 * (map.psi[i] + map.psi[i + 1]),
            0.5 * (map.psi[j] + map.psi[j + 1]),
        ];
        let v = f(p);
        if v.is_finite() {
            v
        } else {
            let c = [
                i * n + j,
                i * n + j + 1,
                (i + 1) * n + j + 1,
                (i + 1) * n + j,
            ];
            c.iter().map(|&k| values[k]).sum::<f64>() / 4.0
        }
    };
    let parallel_chains = chains(edges, &parallel_points, |i, j| {
        let c = centre(i, j, &node_det, &det);
        (c < 0.0) == (node_det[i * n + j] < 0.0)
    });
    let serial_done = |v: f64, _: [f64; 2]| v.abs() <= SERIAL_LOCUS_TOL;
    let serial_points: Vec<Option<[f64; 2]>> = (0..edges.count())
        .into_par_iter()
        .map(|e| {
            let (a, b) = edges.ends(e);
            let (ra, rb) = (node_reach[a], node_reach[b]);
            (ra.is_finite() && rb.is_finite() && ((ra < 0.0) != (rb < 0.0)))
                .then(|| bisect(node(a), node(b), reach, serial_done))
                .flatten()
        })
        .collect();
    let serial = join(edges, &serial_points, |i, j| {
        let c = centre(i, j, &node_reach, &reach);
        (c < 0.0) == (node_reach[i * n + j] < 0.0)
    });
    // A parallel curve that stops in a cell cut by the reach boundary runs on to the point
    // next to that boundary (within [`BOUNDARY_LEVEL`] of the discriminant) where det Â
    // vanishes.
    let parallel = parallel_chains
        .iter()
        .map(|chain| {
            let mut curve = to_curve(chain, &parallel_points);
            let closed = chain.len() > 2 && chain.first() == chain.last();
            if closed || curve.is_empty() {
                return curve;
            }
            let end = |e: usize, next: Option<usize>| {
                edges
                    .cells_of(e)
                    .filter(|&(i, j)| next.is_none_or(|x| !edges.of_cell(i, j).contains(&x)))
                    .find_map(|(i, j)| {
                        let corners = [
                            i * n + j,
                            i * n + j + 1,
                            (i + 1) * n + j + 1,
                            (i + 1) * n + j,
                        ];
                        if corners.iter().all(|&k| map.cells[k].reachable) {
                            return None;
                        }
                        let cut: Vec<[f64; 2]> = edges
                            .of_cell(i, j)
                            .iter()
                            .filter_map(|&x| serial_points[x])
                            .collect();
                        let [s1, s2] = cut[..] else { return None };
                        boundary_zero(parallel_points[e]?, s1, s2, &det, &reach)
                    })
            };
            let (first, last) = (chain[0], chain[chain.len() - 1]);
            if let Some(p) = end(last, (chain.len() > 1).then(|| chain[chain.len() - 2])) {
                curve.push(p);
            }
            if let Some(p) = end(first, chain.get(1).copied()) {
                curve.insert(0, p);
            }
            curve
        })
        .collect();
    Loci { parallel, serial }
}

/// Level of the smallest normalised IK discriminant at which a parallel curve that runs into
/// the reach boundary is ended: det Â is smooth there, while on the boundary itself the
/// elbow angle, and with it det Â, moves like the square root of the distance to it.
pub const BOUNDARY_LEVEL: f64 = 1e-6;

/// The point where det Â vanishes on the level curve [`BOUNDARY_LEVEL`] of the smallest
/// discriminant next to the reach boundary, inside a cell that the boundary crosses between
/// the serial locus points s1 and s2 and where a parallel curve stops at c: the level curve is
/// followed by b(t), its point on the ray from c through c + 2·(s(t) − c),
/// s(t) = s1 + t·(s2 − s1), and det Â(b(t)) is bisected on t.
fn boundary_zero(
    c: [f64; 2],
    s1: [f64; 2],
    s2: [f64; 2],
    det: &impl Fn([f64; 2]) -> f64,
    reach: &impl Fn([f64; 2]) -> f64,
) -> Option<[f64; 2]> {
    let r = reach(c);
    if r.is_nan() || r <= BOUNDARY_LEVEL {
        return None;
    }
    let on_boundary = |t: f64| {
        let s = lerp(s1, s2, t);
        let far = [c[0] + 2.0 * (s[0] - c[0]), c[1] + 2.0 * (s[1] - c[1])];
        let r = reach(far);
        if r.is_nan() || r >= BOUNDARY_LEVEL {
            return None;
        }
        reach_bracket(c, far, reach, BOUNDARY_LEVEL)
    };
    let (b0, b1) = (on_boundary(0.0)?, on_boundary(1.0)?);
    let (d0, d1) = (det(b0), det(b1));
    if !(d0.is_finite() && d1.is_finite()) || (d0 < 0.0) == (d1 < 0.0) {
        return None;
    }
    let (mut lo, mut hi) = (0.0f64, 1.0f64);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        let b = on_boundary(mid)?;
        let v = det(b);
        if !v.is_finite() {
            return None;
        }
        if v.abs() <= PARALLEL_LOCUS_TOL {
            return Some(b);
        }
        if mid == lo || mid == hi {
            return None;
        }
        if (v < 0.0) == (d0 < 0.0) {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    None
}

/// The smallest normalised IK discriminant of the three legs: ≥ 0 exactly where every leg
/// reaches (up to the solver's round-off allowance), NaN where the pose does not exist.
fn min_reach(leg_reach: &[f64; 3]) -> f64 {
    leg_reach
        .iter()
        .copied()
        .reduce(|a, b| {
            if a.is_nan() || b.is_nan() {
                f64::NAN
            } else {
                a.min(b)
            }
        })
        .unwrap_or(f64::NAN)
}

/// The point of the segment a → b where the smallest IK discriminant crosses `level` (above
/// it at a, below at b), by bisection on its sign to a bracket of a few ulps; the end of the
/// bracket on a's side. At level 0 this is the last reachable point (reachability is the sign
/// of the discriminant).
fn reach_bracket(
    a: [f64; 2],
    b: [f64; 2],
    reach: impl Fn([f64; 2]) -> f64,
    level: f64,
) -> Option<[f64; 2]> {
    let (mut lo, mut hi) = (0.0f64, 1.0f64);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if mid == lo || mid == hi {
            break;
        }
        let v = reach(lerp(a, b, mid));
        if v.is_nan() {
            return None;
        }
        if v >= level {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    Some(lerp(a, b, lo))
}

/// The outlines of `map`: the boundary of the usable region, crossings bisected on
/// [`Evaluator::usable`] to [`OUTLINE_TOL`], and the zero curves of each limit margin present,
/// bisected on the margin's sign.
#[must_use]
pub fn outline(ev: &Evaluator, map: &WorkspaceMap) -> Outlines {
    let n = map.n;
    let z = map.z;
    let edges = Edges { n };
    let node = |k: usize| [map.psi[k / n], map.psi[k % n]];
    let h = 2.0 * map.tilt_max / (n - 1) as f64;
    let steps = (h / OUTLINE_TOL).log2().ceil().max(1.0) as usize;
    // Bisection on a predicate, true at a; the midpoint of the final bracket.
    let split = |a: [f64; 2], b: [f64; 2], f: &(dyn Fn([f64; 2]) -> bool + Sync)| {
        let (mut lo, mut hi) = (0.0f64, 1.0f64);
        for _ in 0..steps {
            let mid = 0.5 * (lo + hi);
            if f(lerp(a, b, mid)) {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        lerp(a, b, 0.5 * (lo + hi))
    };
    let field = |inside: &(dyn Fn(usize) -> Option<bool> + Sync),
                 test: &(dyn Fn([f64; 2]) -> bool + Sync)| {
        let points: Vec<Option<[f64; 2]>> = (0..edges.count())
            .into_par_iter()
            .map(|e| {
                let (a, b) = edges.ends(e);
                match (inside(a)?, inside(b)?) {
                    (true, false) => Some(split(node(a), node(b), test)),
                    (false, true) => Some(split(node(b), node(a), test)),
                    _ => None,
                }
            })
            .collect();
        join(edges, &points, |i, j| {
            let p = [
                0.5 * (map.psi[i] + map.psi[i + 1]),
                0.5 * (map.psi[j] + map.psi[j + 1]),
            ];
            test(p) == inside(i * n + j).unwrap_or(false)
        })
    };
    let usable = field(&|k| Some(map.cells[k].usable), &|p| {
        ev.usable(z, p[0], p[1])
    });
    let has = ev.has_limits();
    let limits = std::array::from_fn(|k| {
        if !has[k] {
            return Vec::new();
        }
        let margin = |p: [f64; 2]| ev.measure(z, p[0], p[1]).margins[k];
        field(
            &|c| {
                let m = map.cells[c].margins[k];
                m.is_finite().then_some(m >= 0.0)
            },
            &|p| margin(p) >= 0.0,
        )
    });
    Outlines { usable, limits }
}

/// The zero curves of a field on the N×N grid `psi`² (row-major, NaN = undefined), crossings
/// placed by linear interpolation between nodes.
#[must_use]
pub fn zero_curves(psi: &[f64], values: &[f64]) -> Vec<Vec<[f64; 2]>> {
    let n = psi.len();
    let edges = Edges { n };
    let points: Vec<Option<[f64; 2]>> = (0..edges.count())
        .map(|e| {
            let (a, b) = edges.ends(e);
            let (va, vb) = (values[a], values[b]);
            if !(va.is_finite() && vb.is_finite() && ((va < 0.0) != (vb < 0.0))) {
                return None;
            }
            let t = va / (va - vb);
            let (pa, pb) = ([psi[a / n], psi[a % n]], [psi[b / n], psi[b % n]]);
            Some(lerp(pa, pb, t))
        })
        .collect();
    join(edges, &points, |i, j| {
        let c = [
            i * n + j,
            i * n + j + 1,
            (i + 1) * n + j + 1,
            (i + 1) * n + j,
        ];
        let centre = c.iter().map(|&k| values[k]).sum::<f64>() / 4.0;
        (centre < 0.0) == (values[c[0]] < 0.0)
    })
}

/// Bisection along the segment a → b (values of opposite sign at the ends) onto f = 0.
fn bisect(
    a: [f64; 2],
    b: [f64; 2],
    f: impl Fn([f64; 2]) -> f64,
    done: impl Fn(f64, [f64; 2]) -> bool,
) -> Option<[f64; 2]> {
    let (mut lo, mut hi) = (0.0f64, 1.0f64);
    let f_lo = f(a);
    if !f_lo.is_finite() {
        return None;
    }
    let neg = f_lo < 0.0;
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        let p = lerp(a, b, mid);
        let v = f(p);
        if !v.is_finite() {
            return None;
        }
        if done(v, p) {
            return Some(p);
        }
        if mid == lo || mid == hi {
            break;
        }
        if (v < 0.0) == neg {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    // The last interval is a few ulps wide: take the end with the smaller value.
    let (pl, ph) = (lerp(a, b, lo), lerp(a, b, hi));
    let (vl, vh) = (f(pl).abs(), f(ph).abs());
    let (p, v) = if vl <= vh { (pl, vl) } else { (ph, vh) };
    done(v, p).then_some(p)
}

/// Marching squares over crossing points given per grid edge (`None`: no crossing): the
/// curves, each ordered along itself. `cut_corners(i, j)` decides a cell with four crossings:
/// true links bottom–right and top–left (the centre has the sign of corner (i, j)), false
/// bottom–left and right–top.
fn join(
    edges: Edges,
    points: &[Option<[f64; 2]>],
    cut_corners: impl Fn(usize, usize) -> bool,
) -> Vec<Vec<[f64; 2]>> {
    chains(edges, points, cut_corners)
        .into_iter()
        .map(|c| to_curve(&c, points))
        .collect()
}

/// A chain of edges as its polyline; a closed chain (first edge repeated last) repeats its
/// first point.
fn to_curve(chain: &[usize], points: &[Option<[f64; 2]>]) -> Vec<[f64; 2]> {
    chain.iter().filter_map(|&e| points[e]).collect()
}

/// The chains of crossing edges of [`join`]; a closed chain ends with its first edge again.
fn chains(
    edges: Edges,
    points: &[Option<[f64; 2]>],
    cut_corners: impl Fn(usize, usize) -> bool,
) -> Vec<Vec<usize>> {
    let n = edges.n;
    let crossing: Vec<usize> = (0..edges.count())
        .filter(|&e| points[e].is_some())
        .collect();
    // Links between the crossing edges of each cell.
    let mut links: HashMap<usize, Vec<usize>> = HashMap::new();
    let mut link = |a: usize, b: usize| {
        links.entry(a).or_default().push(b);
        links.entry(b).or_default().push(a);
    };
    for i in 0..n - 1 {
        for j in 0..n - 1 {
            let cyc = edges.of_cell(i, j);
            let [bottom, right, top, left] = cyc;
            let hit: Vec<usize> = cyc.into_iter().filter(|&e| points[e].is_some()).collect();
            match hit.len() {
                2 | 3 => link(hit[0], hit[1]),
                4 => {
                    if cut_corners(i, j) {
                        link(bottom, right);
                        link(top, left);
                    } else {
                        link(bottom, left);
                        link(right, top);
                    }
                }
                _ => {}
            }
        }
    }
    // Walk the chains: open ones from an end first, then closed loops.
    let mut used = vec![false; edges.count()];
    let mut out = Vec::new();
    let mut starts: Vec<usize> = crossing
        .iter()
        .copied()
        .filter(|e| links.get(e).map_or(0, Vec::len) <= 1)
        .collect();
    starts.extend(crossing.iter().copied());
    for s in starts {
        if used[s] {
            continue;
        }
        let mut chain = vec![s];
        used[s] = true;
        let mut cur = s;
        while let Some(e) = links
            .get(&cur)
            .and_then(|l| l.iter().copied().find(|&e| !used[e]))
        {
            used[e] = true;
            chain.push(e);
            cur = e;
        }
        if chain.len() > 2 && links.get(&cur).is_some_and(|l| l.contains(&s)) {
            chain.push(s);
        }
        out.push(chain);
    }
    out
}
