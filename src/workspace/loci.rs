//! Singularity loci over a map: curves in the (ψx, ψy) plane at one height.
//!
//! - **Parallel**: det A = 0. The sign of the normalised det Â (see
//!   [`PoseMeasures::det_a`](super::PoseMeasures::det_a)) is compared between neighbouring
//!   nodes where the pose is reachable (usable or not); each sign change is refined by
//!   bisection along the grid edge onto the zero set, until |det Â| ≤ 1e-9 of its scale
//!   ‖Â₁‖‖Â₂‖‖Â₃‖ (points that cannot reach it are dropped).
//! - **Serial**: a leg stretched or folded, sin(φ − θ) = 0. Within one working mode this is
//!   the boundary of the leg's reach, where its IK discriminant vanishes; its sign changes are
//!   taken where the other two legs reach, and refined the same way (|disc| ≤ 1e-12).
//!
//! Crossings are joined into ordered polylines by marching squares (a saddle cell is split by
//! the sign of its centre, the mean of its corners).

use std::collections::HashMap;

use rayon::prelude::*;

use super::map::WorkspaceMap;
use super::measures::Evaluator;

/// Relative tolerance of a parallel locus point: |det Â| / (‖Â₁‖‖Â₂‖‖Â₃‖).
pub(crate) const PARALLEL_LOCUS_TOL: f64 = 1e-9;
/// Tolerance of a serial locus point on the normalised discriminant.
pub(crate) const SERIAL_LOCUS_TOL: f64 = 1e-12;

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
    /// Serial singularity curves (every leg).
    pub serial: Vec<Vec<[f64; 2]>>,
}

/// The loci of `map` (computed by `ev`).
#[must_use]
pub fn extract_loci(ev: &Evaluator, map: &WorkspaceMap) -> Loci {
    let n = map.n;
    let z = map.z;
    let det: Vec<f64> = map
        .cells
        .iter()
        .map(|c| if c.reachable { c.det_a } else { f64::NAN })
        .collect();
    let node = |k: usize| [map.psi[k / n], map.psi[k % n]];
    let parallel = contour(n, &det, |a, b| {
        refine(
            node(a),
            node(b),
            |p| ev.det_a(z, p[0], p[1]),
            |v, _| v.abs() <= PARALLEL_LOCUS_TOL,
        )
    });
    let mut serial = Vec::new();
    for leg in 0..3 {
        let values: Vec<f64> = map
            .cells
            .iter()
            .map(|c| {
                let others = (0..3).filter(|&k| k != leg).all(|k| c.leg_reach[k] >= 0.0);
                if others {
                    c.leg_reach[leg]
                } else {
                    f64::NAN
                }
            })
            .collect();
        serial.extend(contour(n, &values, |a, b| {
            refine(
                node(a),
                node(b),
                |p| ev.leg_reach(z, p[0], p[1])[leg],
                |v, _| v.abs() <= SERIAL_LOCUS_TOL,
            )
        }));
    }
    Loci { parallel, serial }
}

/// The zero curves of a field on the N×N grid `psi`² (row-major, NaN = undefined), crossings
/// placed by linear interpolation between nodes: for drawing limit boundaries and outlines.
#[must_use]
pub fn zero_curves(psi: &[f64], values: &[f64]) -> Vec<Vec<[f64; 2]>> {
    let n = psi.len();
    contour(n, values, |a, b| {
        let (va, vb) = (values[a], values[b]);
        let t = va / (va - vb);
        let (pa, pb) = ([psi[a / n], psi[a % n]], [psi[b / n], psi[b % n]]);
        Some([pa[0] + t * (pb[0] - pa[0]), pa[1] + t * (pb[1] - pa[1])])
    })
}

/// Bisection along the segment a → b (values of opposite sign at the ends) onto f = 0.
fn refine(
    a: [f64; 2],
    b: [f64; 2],
    f: impl Fn([f64; 2]) -> f64,
    done: impl Fn(f64, [f64; 2]) -> bool,
) -> Option<[f64; 2]> {
    let at = |s: f64| [a[0] + s * (b[0] - a[0]), a[1] + s * (b[1] - a[1])];
    let (mut lo, mut hi) = (0.0f64, 1.0f64);
    let f_lo = f(a);
    if !f_lo.is_finite() {
        return None;
    }
    let neg = f_lo < 0.0;
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        let p = at(mid);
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
    let (pl, ph) = (at(lo), at(hi));
    let (vl, vh) = (f(pl).abs(), f(ph).abs());
    let (p, v) = if vl <= vh { (pl, vl) } else { (ph, vh) };
    done(v, p).then_some(p)
}

/// Marching squares on an N×N field (NaN = not defined): the zero curves, refined by
/// `refine(node_a, node_b)`, each ordered along its curve.
fn contour(
    n: usize,
    values: &[f64],
    refine: impl Fn(usize, usize) -> Option<[f64; 2]> + Sync,
) -> Vec<Vec<[f64; 2]>> {
    let nh = n * (n - 1);
    // Edge e: horizontal (i, j)–(i, j+1) for e < nh, vertical (i, j)–(i+1, j) after.
    let ends = |e: usize| -> (usize, usize) {
        if e < nh {
            let (i, j) = (e / (n - 1), e % (n - 1));
            (i * n + j, i * n + j + 1)
        } else {
            let k = e - nh;
            let (i, j) = (k / n, k % n);
            (i * n + j, (i + 1) * n + j)
        }
    };
    let crosses = |e: usize| {
        let (a, b) = ends(e);
        let (va, vb) = (values[a], values[b]);
        va.is_finite() && vb.is_finite() && ((va < 0.0) != (vb < 0.0))
    };
    let crossing: Vec<usize> = (0..2 * nh).filter(|&e| crosses(e)).collect();
    let points: HashMap<usize, [f64; 2]> = crossing
        .par_iter()
        .filter_map(|&e| {
            let (a, b) = ends(e);
            refine(a, b).map(|p| (e, p))
        })
        .collect();
    // Links between the crossing edges of each cell.
    let mut links: HashMap<usize, Vec<usize>> = HashMap::new();
    let mut link = |a: usize, b: usize| {
        links.entry(a).or_default().push(b);
        links.entry(b).or_default().push(a);
    };
    for i in 0..n - 1 {
        for j in 0..n - 1 {
            let bottom = i * (n - 1) + j;
            let top = (i + 1) * (n - 1) + j;
            let left = nh + i * n + j;
            let right = nh + i * n + j + 1;
            let cyc = [bottom, right, top, left];
            let hit: Vec<usize> = cyc.into_iter().filter(|&e| crosses(e)).collect();
            match hit.len() {
                2 | 3 => link(hit[0], hit[1]),
                4 => {
                    let c = [
                        i * n + j,
                        i * n + j + 1,
                        (i + 1) * n + j + 1,
                        (i + 1) * n + j,
                    ];
                    let centre = c.iter().map(|&k| values[k]).sum::<f64>() / 4.0;
                    if (centre < 0.0) == (values[c[0]] < 0.0) {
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
    let mut used: HashMap<usize, bool> = HashMap::new();
    let mut curves = Vec::new();
    let mut starts: Vec<usize> = crossing
        .iter()
        .copied()
        .filter(|e| links.get(e).map_or(0, Vec::len) <= 1)
        .collect();
    starts.extend(crossing.iter().copied());
    for s in starts {
        if used.contains_key(&s) {
            continue;
        }
        let mut chain = vec![s];
        used.insert(s, true);
        let mut cur = s;
        loop {
            let next = links
                .get(&cur)
                .and_then(|l| l.iter().copied().find(|e| !used.contains_key(e)));
            match next {
                Some(e) => {
                    used.insert(e, true);
                    chain.push(e);
                    cur = e;
                }
                None => break,
            }
        }
        let closed = chain.len() > 2 && links.get(&cur).is_some_and(|l| l.contains(&s));
        let mut curve: Vec<[f64; 2]> = chain
            .iter()
            .filter_map(|e| points.get(e).copied())
            .collect();
        if closed {
            if let Some(&first) = curve.first() {
                curve.push(first);
            }
        }
        if !curve.is_empty() {
            curves.push(curve);
        }
    }
    curves
}
