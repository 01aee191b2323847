//! Base parameters: the combinations of standard parameters that the torques determine.
//!
//! The regressor Y of [`crate::identification::regressor`] has dependent columns (the lower
//! link's mass never acts, the rotor inertia acts like the lower link's, the upper link's mass
//! acts at the elbow like lower-link parameters, ...). They are found numerically: Y is stacked
//! over [`SAMPLE_STATES`] seeded random states of the working mode, its columns are scaled to
//! unit norm, and the columns are taken in the standard order, keeping a column when its
//! distance from the span of the kept ones exceeds [`RANK_TOL`] (Gram–Schmidt, orthogonalised
//! twice) — a column-pivoted QR whose pivot order is the fixed standard order, so that the names
//! are stable across models. With I the kept (independent) and D the other columns,
//! Y_D = Y_I β (β by least squares, exact up to rounding) and
//!
//! ```text
//!   τ = Y π + τ_F = Y_I (π_I + β π_D) + τ_F = Y_I b + τ_F,      b = K π.
//! ```
//!
//! Base parameter k is named `b00`, `b01`, ... in the order of its leading standard parameter
//! and printed as its expression, e.g. `b01 = J1 + 0.49 m2 + Ja`.

use nalgebra::{DMatrix, DVector, Vector3};

use super::regressor::{regressor_of_state, N_STANDARD, STANDARD_NAMES};
use super::sampling::random_states;
use crate::kinematics::inverse::WorkingMode;
use crate::Model;

/// The number of random states stacked to find the base parameters.
pub const SAMPLE_STATES: usize = 200;
/// Relative distance below which a scaled regressor column counts as dependent.
pub const RANK_TOL: f64 = 1e-7;
/// Coefficients of the expressions below this magnitude are rounding noise and set to zero.
const COEFF_TOL: f64 = 1e-9;

/// The base parameters of a model's geometry: b = K π.
#[derive(Debug, Clone, PartialEq)]
pub struct BaseParameters {
    /// Indices (into π) of the independent standard parameters, ascending; base parameter k
    /// leads with `independent[k]`.
    pub independent: Vec<usize>,
    /// K (r × 19): b = K π. Row k has 1 at `independent[k]`.
    pub k: DMatrix<f64>,
}

impl BaseParameters {
    /// The number r of base parameters.
    pub fn len(&self) -> usize {
        self.independent.len()
    }
    /// Whether there is none (never for a valid model).
    pub fn is_empty(&self) -> bool {
        self.independent.is_empty()
    }
    /// The stable name of base parameter k: `b00`, `b01`, ...
    pub fn name(k: usize) -> String {
        format!("b{k:02}")
    }
    /// The base parameters b = K π (r values) of standard parameters π.
    pub fn values(&self, pi: &super::regressor::StandardParameters) -> DVector<f64> {
        let pi = DVector::from_column_slice(pi.as_slice());
        &self.k * pi
    }
    /// Base parameter k as its combination of standard parameters, e.g. `J1 + 0.49 m2 + Ja`
    /// (coefficients printed to 6 significant digits).
    pub fn expression(&self, k: usize) -> String {
        let mut out = String::new();
        for (j, name) in STANDARD_NAMES.iter().enumerate() {
            let c = self.k[(k, j)];
            if c == 0.0 {
                continue;
            }
            let mag = c.abs();
            let sign = if c < 0.0 { "-" } else { "+" };
            if out.is_empty() {
                if c < 0.0 {
                    out.push('-');
                }
            } else {
                out.push_str(&format!(" {sign} "));
            }
            if (mag - 1.0).abs() > 1e-12 {
                out.push_str(&format!("{} ", sig6(mag)));
            }
            out.push_str(name);
        }
        out
    }
    /// The base regressor Y_I (3 × r) of a full regressor Y (3 × 19): the independent columns.
    pub fn base_columns(&self, y: &super::regressor::RegressorMatrix) -> DMatrix<f64> {
        DMatrix::from_fn(3, self.len(), |i, k| y[(i, self.independent[k])])
    }
}

/// A number to 6 significant digits, without trailing zeros.
fn sig6(v: f64) -> String {
    let s = format!("{:.5e}", v);
    let (m, e) = s.split_once('e').unwrap_or((&s, "0"));
    let e: i32 = e.parse().unwrap_or(0);
    if (-4..6).contains(&e) {
        let digits = (5 - e).max(0) as usize;
        let t = format!("{:.*}", digits, v);
        if t.contains('.') {
            t.trim_end_matches('0').trim_end_matches('.').to_string()
        } else {
            t
        }
    } else {
        let m = m.trim_end_matches('0').trim_end_matches('.');
        format!("{m}e{e}")
    }
}

/// The base parameters of `model`'s geometry in `mode`, from [`SAMPLE_STATES`] random states
/// (seeded: the result is the same on every run). `with_drive` keeps the drive columns
/// (N² J_m, b, f_c); without it they are treated as absent (zero).
pub fn base_parameters(model: &Model, mode: WorkingMode, with_drive: bool) -> BaseParameters {
    let states = random_states(model, mode, SAMPLE_STATES, 0x5eed_ba5e);
    let mut w = DMatrix::<f64>::zeros(3 * states.len(), N_STANDARD);
    for (s, state) in states.iter().enumerate() {
        let Ok(r) = regressor_of_state(model, state) else {
            continue;
        };
        for i in 0..3 {
            for j in 0..N_STANDARD {
                w[(3 * s + i, j)] = r.y[(i, j)];
            }
        }
    }
    if !with_drive {
        for j in super::regressor::DRIVE..N_STANDARD {
            w.column_mut(j).fill(0.0);
        }
    }
    from_stacked(&w)
}

/// The base parameters of a stacked regressor W (3N × 19) by the ordered Gram–Schmidt of the
/// module documentation.
pub fn from_stacked(w: &DMatrix<f64>) -> BaseParameters {
    let n = w.nrows();
    let mut basis: Vec<DVector<f64>> = Vec::new();
    let mut independent = Vec::new();
    for j in 0..N_STANDARD {
        let col = w.column(j).into_owned();
        let norm = col.norm();
        if norm == 0.0 || !norm.is_finite() {
            continue;
        }
        let mut v = col / norm;
        for _ in 0..2 {
            for q in &basis {
                let d = q.dot(&v);
                v -= q * d;
            }
        }
        let r = v.norm();
        if r > RANK_TOL {
            basis.push(v / r);
            independent.push(j);
        }
    }
    let wi = DMatrix::from_fn(n, independent.len(), |i, k| w[(i, independent[k])]);
    let svd = wi.clone().svd(true, true);
    let mut k = DMatrix::<f64>::zeros(independent.len(), N_STANDARD);
    for (row, &j) in independent.iter().enumerate() {
        k[(row, j)] = 1.0;
    }
    for j in 0..N_STANDARD {
        if independent.contains(&j) {
            continue;
        }
        let col = w.column(j).into_owned();
        if col.norm() == 0.0 {
            continue;
        }
        let beta = svd
            .solve(&col, 1e-14)
            .unwrap_or_else(|_| DVector::zeros(independent.len()));
        let scale = beta.amax().max(1.0);
        for (row, b) in beta.iter().enumerate() {
            if b.abs() > COEFF_TOL * scale {
                k[(row, j)] = *b;
            }
        }
    }
    BaseParameters { independent, k }
}

/// The condition number (ratio of extreme singular values) of a stacked base regressor whose
/// columns are scaled to unit norm (the scaling removes the parameters' units); infinite when
/// a column is zero or the matrix is rank deficient.
pub fn condition_number(w: &DMatrix<f64>) -> f64 {
    let mut scaled = w.clone();
    for mut c in scaled.column_iter_mut() {
        let n = c.norm();
        if n == 0.0 {
            return f64::INFINITY;
        }
        c /= n;
    }
    let s = scaled.singular_values();
    let (max, min) = (s.max(), s.min());
    if min <= 0.0 || !min.is_finite() {
        f64::INFINITY
    } else {
        max / min
    }
}

/// The torques τ = Y_I b + τ_F of a base regressor (3 × r), base parameters and known term.
pub fn base_torques(y_base: &DMatrix<f64>, b: &DVector<f64>, known: &Vector3<f64>) -> Vector3<f64> {
    let t = y_base * b;
    Vector3::new(t[0], t[1], t[2]) + known
}
