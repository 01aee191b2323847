//! N×N maps over (ψx, ψy) ∈ [−T, T]² at one height, and the usable area.
//!
//! Grid node (i, j) has ψx = −T + 2T·i/(N − 1) and ψy = −T + 2T·j/(N − 1); cells are stored
//! row-major with ψy fastest (index i·N + j).
//!
//! **Area.** The usable region connected to the home orientation (0, 0) is the set of usable
//! nodes 4-connected to the node nearest (0, 0); its area is the trapezoidal-rule integral of
//! its indicator over the square (weights h², h²/2 on the square's edges, h²/4 at corners,
//! h = 2T/(N − 1)). The error is of the order of the boundary length times h (rad²): about
//! L·h/2 for a region of perimeter L, e.g. ≈ 1.4e-3 rad² for a 0.5 rad-radius disc at N = 201
//! and T = 40°; it shrinks linearly with N (the tests show the sequence).

use rayon::prelude::*;

use super::measures::{tilt_azimuth_of, Evaluator, GridAngle, PoseMeasures};
use super::WorkspaceError;
use crate::{Model, Pose};

/// Checks a tilt range T (rad) and a resolution N of a map.
pub fn check_grid(tilt_max: f64, n: usize) -> Result<(), WorkspaceError> {
    if !(tilt_max.is_finite() && tilt_max > 0.0 && tilt_max < std::f64::consts::FRAC_PI_2) {
        return Err(WorkspaceError::BadInput {
            what: "tilt_max",
            value: tilt_max,
            why: "must lie in (0, 90) degrees",
        });
    }
    if !(3..=4001).contains(&n) {
        return Err(WorkspaceError::BadInput {
            what: "resolution",
            value: n as f64,
            why: "must be an integer in 3..=4001",
        });
    }
    Ok(())
}

/// The grid values −T + 2T·k/(N − 1), k = 0..N (rad).
#[must_use]
pub fn grid(tilt_max: f64, n: usize) -> Vec<f64> {
    (0..n)
        .map(|k| {
            if 2 * k + 1 == n {
                0.0
            } else {
                -tilt_max + 2.0 * tilt_max * k as f64 / (n - 1) as f64
            }
        })
        .collect()
}

/// Every measure at every node of an N×N map at one height.
#[derive(Debug, Clone)]
pub struct WorkspaceMap {
    /// O7z (m).
    pub z: f64,
    /// T: the map spans [−T, T]² (rad).
    pub tilt_max: f64,
    /// N.
    pub n: usize,
    /// The grid values of ψx (rows) and ψy (columns) (rad).
    pub psi: Vec<f64>,
    /// The measures, row-major with ψy fastest.
    pub cells: Vec<PoseMeasures>,
    /// The grid values with their trigonometry.
    angles: Vec<GridAngle>,
    /// Tilt and azimuth (rad) of every node, row-major: they do not depend on the height.
    orientation: Vec<(f64, f64)>,
}

impl WorkspaceMap {
    /// The map of `ev` at height z (m) over [−T, T]² with N×N nodes, in parallel (rayon).
    pub fn compute(
        ev: &Evaluator,
        z: f64,
        tilt_max: f64,
        n: usize,
    ) -> Result<WorkspaceMap, WorkspaceError> {
        check_grid(tilt_max, n)?;
        let psi = grid(tilt_max, n);
        let angles: Vec<GridAngle> = psi.iter().map(|&v| GridAngle::new(v)).collect();
        let orientation = orientations(ev.model(), &angles);
        let mut map = WorkspaceMap {
            z,
            tilt_max,
            n,
            psi,
            cells: vec![PoseMeasures::UNDEFINED; n * n],
            angles,
            orientation,
        };
        map.recompute(ev, z);
        Ok(map)
    }

    /// Recomputes the map in place at height z (m), rows in parallel (rayon): every cell
    /// equal to [`Evaluator::measure`] there, bit for bit; no allocation beyond rayon's own.
    pub fn recompute(&mut self, ev: &Evaluator, z: f64) {
        self.z = z;
        let n = self.n;
        let mut cells = std::mem::take(&mut self.cells);
        cells
            .par_chunks_mut(n)
            .enumerate()
            .for_each(|(i, row)| self.row_into(ev, z, i, row));
        self.cells = cells;
    }

    /// Row i (ψx = `psi[i]`) of the map at height z (m) written into `row` (N cells, ψy
    /// ascending), each cell equal to [`Evaluator::measure`] bit for bit: four cells at a
    /// time in vector lanes (AVX2 where the processor has it), a cell the lanes do not decide
    /// by the scalar path. No allocation.
    pub fn row_into(&self, ev: &Evaluator, z: f64, i: usize, row: &mut [PoseMeasures]) {
        let n = self.n;
        super::lanes::measure_row(super::lanes::RowJob {
            ev,
            z,
            x: &self.angles[i],
            ys: &self.angles,
            orient: &self.orientation[i * n..(i + 1) * n],
            out: row,
        });
    }

    /// The cell at (i, j) (ψx index, ψy index).
    #[must_use]
    pub fn at(&self, i: usize, j: usize) -> &PoseMeasures {
        &self.cells[i * self.n + j]
    }

    /// The usable flags, row-major.
    #[must_use]
    pub fn usable_flags(&self) -> Vec<bool> {
        self.cells.iter().map(|c| c.usable).collect()
    }

    /// The usable area connected to (0, 0) (rad²); see the module documentation.
    #[must_use]
    pub fn area(&self) -> f64 {
        usable_area(&self.usable_flags(), self.n, self.tilt_max)
    }
}

/// Tilt and azimuth (rad) of every node of the grid `angles`², row-major (NaN where the
/// orientation has no pose).
fn orientations(model: &Model, angles: &[GridAngle]) -> Vec<(f64, f64)> {
    let mut out = Vec::with_capacity(angles.len() * angles.len());
    for x in angles {
        for y in angles {
            let sum = x.cos + y.cos;
            out.push(if sum > 1e-9 {
                tilt_azimuth_of(&Pose::from_sin_cos(
                    model,
                    0.0,
                    (x.psi, x.sin_cos),
                    (y.psi, y.sin_cos),
                    sum,
                ))
            } else {
                (f64::NAN, f64::NAN)
            });
        }
    }
    out
}

/// The usable flags of an N×N map at height z (the fast check), written into `out`
/// (row-major, ψy fastest), in parallel.
pub fn usable_grid(ev: &Evaluator, z: f64, psi: &[f64], out: &mut [bool]) {
    let n = psi.len();
    out.par_chunks_mut(n).enumerate().for_each(|(i, row)| {
        for (j, u) in row.iter_mut().enumerate() {
            *u = ev.usable(z, psi[i], psi[j]);
        }
    });
}

/// The index (i, j) of the node nearest (0, 0).
fn centre(n: usize) -> usize {
    (n - 1) / 2
}

/// The connected component of the node nearest (0, 0) in a row-major N×N usable mask.
#[must_use]
pub fn home_component(usable: &[bool], n: usize) -> Vec<bool> {
    let mut seen = vec![false; n * n];
    let c = centre(n);
    let start = c * n + c;
    if !usable[start] {
        return seen;
    }
    let mut stack = vec![start];
    seen[start] = true;
    while let Some(k) = stack.pop() {
        let (i, j) = (k / n, k % n);
        let mut push = |kk: usize| {
            if usable[kk] && !seen[kk] {
                seen[kk] = true;
                stack.push(kk);
            }
        };
        if i > 0 {
            push(k - n);
        }
        if i + 1 < n {
            push(k + n);
        }
        if j > 0 {
            push(k - 1);
        }
        if j + 1 < n {
            push(k + 1);
        }
    }
    seen
}

/// The area (rad²) of the usable region connected to (0, 0) of a row-major N×N usable mask
/// over [−T, T]², by the trapezoidal rule.
#[must_use]
pub fn usable_area(usable: &[bool], n: usize, tilt_max: f64) -> f64 {
    let comp = home_component(usable, n);
    let h = 2.0 * tilt_max / (n - 1) as f64;
    let w = |k: usize| if k == 0 || k == n - 1 { 0.5 } else { 1.0 };
    let mut sum = 0.0;
    for i in 0..n {
        for j in 0..n {
            if comp[i * n + j] {
                sum += w(i) * w(j);
            }
        }
    }
    sum * h * h
}
