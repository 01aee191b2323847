//! Actuator torques as a table of time samples, linearly interpolated: the input of an
//! open-loop simulation (`rrs3 simulate --torques FILE`).
//!
//! The CSV has a header row and one row per time sample, SI units (s, N·m). Columns:
//! `t` and either `tau1,tau2,tau3` or, as in the `trajectory.csv` that `rrs3 trajectory`
//! writes, `tau1_virtual_work,tau2_virtual_work,tau3_virtual_work`, each once. Other columns are
//! ignored.
//! Times must increase strictly. Between rows τ(t) is interpolated linearly; outside the
//! table it is held at the first or last row.

use nalgebra::Vector3;
use thiserror::Error;

use crate::actuator::MAX_DRIVE_TORQUE;
use crate::csv_table::{CsvError, CsvTable};
use crate::error::num;

/// A torque table that cannot be used. Rows are counted from 1 after the header.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum TorqueTableError {
    /// The CSV is malformed or a field is not a finite number.
    #[error(transparent)]
    Csv(#[from] CsvError),
    /// The header lacks the needed columns.
    #[error("{source_name}: header lacks {missing} (need t and tau1,tau2,tau3, or the tau1_virtual_work.. columns of rrs3 trajectory)")]
    MissingColumns {
        /// File name.
        source_name: String,
        /// What is missing.
        missing: String,
    },
    /// A column that is read appears more than once in the header.
    #[error("{source_name}: column '{column}' appears more than once in the header")]
    Duplicate {
        /// File name.
        source_name: String,
        /// The column.
        column: String,
    },
    /// Times do not increase.
    #[error("{source_name}, row {row}: t = {t} s is not after the previous row (t = {previous} s); times must increase strictly")]
    NotIncreasing {
        /// File name.
        source_name: String,
        /// Row (1-based after the header).
        row: usize,
        /// Its time (s).
        t: f64,
        /// The previous row's time (s).
        previous: f64,
    },
    /// A torque beyond the largest a drive can be given ([`MAX_DRIVE_TORQUE`]).
    #[error("{source_name}, row {row}, column {column}: {} N m is outside [-{max:e}, {max:e}] N m", num(*value))]
    OutOfRange {
        /// File name.
        source_name: String,
        /// Row (1-based after the header).
        row: usize,
        /// Column name.
        column: String,
        /// The torque (N·m).
        value: f64,
        /// The largest magnitude allowed (N·m).
        max: f64,
    },
    /// Fewer than two rows.
    #[error("{source_name}: need at least 2 rows of torques, found {rows}")]
    TooFewRows {
        /// File name.
        source_name: String,
        /// Rows found.
        rows: usize,
    },
}

/// Torques τ(t) (N·m) at increasing times t (s), linearly interpolated.
#[derive(Debug, Clone, PartialEq)]
pub struct TorqueTable {
    t: Vec<f64>,
    tau: Vec<Vector3<f64>>,
}

impl TorqueTable {
    /// A table from times (s, strictly increasing, at least two) and torques (N·m).
    pub fn new(t: Vec<f64>, tau: Vec<Vector3<f64>>) -> Result<TorqueTable, TorqueTableError> {
        let source_name = "<torque table>".to_string();
        if t.len() < 2 || t.len() != tau.len() {
            return Err(TorqueTableError::TooFewRows {
                source_name,
                rows: t.len().min(tau.len()),
            });
        }
        for (k, w) in t.windows(2).enumerate() {
            if !(w[0].is_finite() && w[1].is_finite() && w[1] > w[0]) {
                return Err(TorqueTableError::NotIncreasing {
                    source_name,
                    row: k + 2,
                    t: w[1],
                    previous: w[0],
                });
            }
        }
        Ok(TorqueTable { t, tau })
    }

    /// Parses CSV text (module docs); `source` names it in errors.
    pub fn from_csv_str(text: &str, source: &str) -> Result<TorqueTable, TorqueTableError> {
        let name = || source.to_string();
        let mut table = CsvTable::new(text.as_bytes(), source)?;
        let t_col = table
            .column("t")
            .ok_or_else(|| TorqueTableError::MissingColumns {
                source_name: name(),
                missing: "column 't'".to_string(),
            })?;
        let plain = ["tau1", "tau2", "tau3"];
        let vw = [
            "tau1_virtual_work",
            "tau2_virtual_work",
            "tau3_virtual_work",
        ];
        let find = |c: &str| table.column(c);
        let (names, cols) = if let [Some(a), Some(b), Some(c)] = plain.map(find) {
            (plain, [a, b, c])
        } else if let [Some(a), Some(b), Some(c)] = vw.map(find) {
            (vw, [a, b, c])
        } else {
            return Err(TorqueTableError::MissingColumns {
                source_name: name(),
                missing: "torque columns".to_string(),
            });
        };
        if let Some(twice) = table.duplicate_column(&["t", names[0], names[1], names[2]]) {
            return Err(TorqueTableError::Duplicate {
                source_name: name(),
                column: twice.to_string(),
            });
        }
        let mut t = Vec::new();
        let mut tau = Vec::new();
        table.for_each_row(|r| {
            let time = r.number(t_col, "t")?;
            if let Some(&previous) = t.last() {
                if time <= previous {
                    return Err(TorqueTableError::NotIncreasing {
                        source_name: name(),
                        row: r.row(),
                        t: time,
                        previous,
                    });
                }
            }
            t.push(time);
            let mut v = Vector3::zeros();
            for i in 0..3 {
                v[i] = r.number(cols[i], names[i])?;
                if v[i].abs() > MAX_DRIVE_TORQUE {
                    return Err(TorqueTableError::OutOfRange {
                        source_name: name(),
                        row: r.row(),
                        column: names[i].to_string(),
                        value: v[i],
                        max: MAX_DRIVE_TORQUE,
                    });
                }
            }
            tau.push(v);
            Ok(())
        })?;
        if t.len() < 2 {
            return Err(TorqueTableError::TooFewRows {
                source_name: name(),
                rows: t.len(),
            });
        }
        Ok(TorqueTable { t, tau })
    }

    /// First and last time (s).
    pub fn span(&self) -> (f64, f64) {
        (self.t[0], self.t[self.t.len() - 1])
    }

    /// Whether the table covers the times [`start`, `end`] (s), within a round-off of 1e-9
    /// of max(|end|, 1) s at either end.
    pub fn covers(&self, start: f64, end: f64) -> bool {
        let (t0, t1) = self.span();
        let tol = 1e-9 * end.abs().max(1.0);
        t0 <= start + tol && t1 >= end - tol
    }

    /// Number of rows.
    pub fn len(&self) -> usize {
        self.t.len()
    }

    /// Always false: a table has at least two rows.
    pub fn is_empty(&self) -> bool {
        false
    }

    /// τ(t) (N·m): linear interpolation between the rows around t, held outside the table
    /// (and the first row for a NaN time).
    pub fn at(&self, t: f64) -> Vector3<f64> {
        let n = self.t.len();
        if t.is_nan() || t <= self.t[0] {
            return self.tau[0];
        }
        if t >= self.t[n - 1] {
            return self.tau[n - 1];
        }
        // k: the last row with t_k ≤ t (1 ≤ k + 1 ≤ n − 1 here).
        let k = self.t.partition_point(|&tk| tk <= t) - 1;
        let s = (t - self.t[k]) / (self.t[k + 1] - self.t[k]);
        self.tau[k] * (1.0 - s) + self.tau[k + 1] * s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn interpolates_and_holds() {
        let csv = "t, tau1, tau2, tau3, other\n0, 0, 10, -2, x\n1, 1, 20, -4, y\n3, 5, 0, 0, z\n";
        let tt = TorqueTable::from_csv_str(csv, "a.csv").unwrap();
        assert_eq!(tt.span(), (0.0, 3.0));
        assert_eq!(tt.at(-1.0), Vector3::new(0.0, 10.0, -2.0));
        assert_eq!(tt.at(0.5), Vector3::new(0.5, 15.0, -3.0));
        assert_eq!(tt.at(1.0), Vector3::new(1.0, 20.0, -4.0));
        assert_eq!(tt.at(2.0), Vector3::new(3.0, 10.0, -2.0));
        assert_eq!(tt.at(9.0), Vector3::new(5.0, 0.0, 0.0));
    }

    #[test]
    fn reads_trajectory_csv_columns() {
        let csv = "t,tau1_virtual_work,tau2_virtual_work,tau3_virtual_work,tau1_lagrange\n0,1,2,3,9\n1,2,3,4,9\n";
        let tt = TorqueTable::from_csv_str(csv, "trajectory.csv").unwrap();
        assert_eq!(tt.at(0.5), Vector3::new(1.5, 2.5, 3.5));
    }

    #[test]
    fn torques_beyond_the_drive_limit_are_rejected() {
        let e = TorqueTable::from_csv_str("t,tau1,tau2,tau3\n0,1,2,3\n0.1,1,2,6.27e213\n", "f.csv")
            .unwrap_err()
            .to_string();
        assert_eq!(
            e,
            "f.csv, row 2, column tau3: 6.27e213 N m is outside [-1e7, 1e7] N m"
        );
        assert!(
            TorqueTable::from_csv_str("t,tau1,tau2,tau3\n0,1,2,-1e7\n0.1,1,2,1e7\n", "f.csv")
                .is_ok()
        );
    }

    #[test]
    fn errors_name_the_row() {
        let e = TorqueTable::from_csv_str("t,tau1,tau2,tau3\n0,1,2,3\n1,1,nan,3\n", "f.csv")
            .unwrap_err()
            .to_string();
        assert_eq!(e, "f.csv, row 2, column tau2: 'nan' is not a finite number");
        let e = TorqueTable::from_csv_str("t,tau1,tau2,tau3\n0,1,2,3\n0,1,2,3\n", "f.csv")
            .unwrap_err()
            .to_string();
        assert!(e.starts_with("f.csv, row 2: t = 0 s is not after"), "{e}");
        let e = TorqueTable::from_csv_str("time,tau1,tau2,tau3\n0,1,2,3\n", "f.csv")
            .unwrap_err()
            .to_string();
        assert!(e.contains("lacks column 't'"), "{e}");
        for header in ["t,tau1,tau2,tau3,t", "t,tau1,tau2,tau2,tau3"] {
            let text = format!("{header}\n0,1,2,3,4\n1,1,2,3,4\n");
            let e = TorqueTable::from_csv_str(&text, "f.csv")
                .unwrap_err()
                .to_string();
            let column = if header.ends_with(",t") { "t" } else { "tau2" };
            assert_eq!(
                e,
                format!("f.csv: column '{column}' appears more than once in the header")
            );
        }
        let e = TorqueTable::from_csv_str("t,tau1,tau2\n0,1,2\n", "f.csv")
            .unwrap_err()
            .to_string();
        assert!(e.contains("torque columns"), "{e}");
        let e = TorqueTable::from_csv_str("t,tau1,tau2,tau3\n0,1,2,3\n", "f.csv")
            .unwrap_err()
            .to_string();
        assert!(e.contains("at least 2 rows"), "{e}");
        let e = TorqueTable::from_csv_str("t,tau1,tau2,tau3\n0,1,2,3\n1,2,3\n", "f.csv")
            .unwrap_err()
            .to_string();
        assert!(e.starts_with("f.csv, row 2: malformed CSV"), "{e}");
    }
}
