//! Measured joint angles and torques: the CSV `t,theta1,theta2,theta3,tau1,tau2,tau3` (s, rad,
//! N·m; columns in any order, each once, no other column; times strictly increasing, uniform or
//! not; torques within ±[`MAX_DRIVE_TORQUE`]; blank lines skipped), a regular file of at most
//! [`TABLE_LIMIT`] bytes, read by the crate's CSV reader ([`crate::csv_table`]) and checked row
//! by row.

use thiserror::Error;

use crate::actuator::MAX_DRIVE_TORQUE;
use crate::csv_table::{CsvError, CsvTable};
use crate::error::num;
use crate::input_file::{read_text, TABLE_LIMIT};

/// Why identification cannot use its input or cannot finish. `Display` is one line.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum IdentifyError {
    /// The file could not be read.
    #[error("{source_name}: cannot read: {message}")]
    Io {
        /// File name.
        source_name: String,
        /// Operating-system message.
        message: String,
    },
    /// A row of the file is unusable (1-based line number, header = line 1).
    #[error("{source_name} row {row}: {why}")]
    BadRow {
        /// File name.
        source_name: String,
        /// Line number in the file.
        row: usize,
        /// What is wrong with it.
        why: String,
    },
    /// The data as a whole cannot be used (header, count, excitation, options).
    #[error("{source_name}: {why}")]
    BadData {
        /// File name.
        source_name: String,
        /// Why.
        why: String,
    },
    /// The CSV text itself cannot be read.
    #[error(transparent)]
    Csv(#[from] CsvError),
    /// No physically consistent model reproduces the identified base parameters.
    #[error("no physically consistent model reproduces the identified base parameters: {why}")]
    Inconsistent {
        /// The broken condition.
        why: String,
    },
}

/// The measured samples, in file order.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Measurements {
    /// Times (s), strictly increasing.
    pub t: Vec<f64>,
    /// Active joint angles θ (rad).
    pub theta: Vec<[f64; 3]>,
    /// Actuator torques τ (N·m).
    pub tau: Vec<[f64; 3]>,
    /// The file line of each sample (for messages).
    pub line: Vec<usize>,
}

/// The columns MEAS.csv must have.
pub const COLUMNS: [&str; 7] = ["t", "theta1", "theta2", "theta3", "tau1", "tau2", "tau3"];

impl Measurements {
    /// Parses and checks CSV text ([`CsvTable::lenient`]: blank lines are skipped, rows are
    /// named by their line in the file); `source` names it in messages.
    pub fn from_csv(text: &str, source: &str) -> Result<Measurements, IdentifyError> {
        let bad = |why: String| IdentifyError::BadData {
            source_name: source.to_string(),
            why,
        };
        let mut table = CsvTable::lenient(text.as_bytes(), source)?;
        if table.width() == 0 {
            return Err(bad(
                "empty file: expected the header t,theta1,theta2,theta3,tau1,tau2,tau3".into(),
            ));
        }
        let mut index = [0usize; 7];
        for (k, c) in COLUMNS.iter().enumerate() {
            index[k] = table.column(c).ok_or_else(|| {
                bad(format!(
                    "the header has no column '{c}' (expected t,theta1,theta2,theta3,tau1,tau2,tau3)"
                ))
            })?;
        }
        if let Some(extra) = table.unknown_column(&COLUMNS) {
            return Err(bad(format!(
                "unknown column '{extra}' in the header (expected {})",
                COLUMNS.join(",")
            )));
        }
        if let Some(twice) = table.duplicate_column(&COLUMNS) {
            return Err(bad(format!(
                "column '{twice}' appears more than once in the header"
            )));
        }
        let width = table.width();
        let mut m = Measurements::default();
        table.for_each_row(|r| {
            let row = r.line();
            let bad_row = |why: String| IdentifyError::BadRow {
                source_name: source.to_string(),
                row,
                why,
            };
            if r.len() != width {
                return Err(bad_row(format!(
                    "{} fields, the header has {width}",
                    r.len()
                )));
            }
            let mut v = [0.0; 7];
            for k in 0..7 {
                let f = r.text(index[k]);
                v[k] = f
                    .parse::<f64>()
                    .map_err(|_| bad_row(format!("{} = '{f}' is not a number", COLUMNS[k])))?;
                if !v[k].is_finite() {
                    return Err(bad_row(format!(
                        "{} = {f} is not a finite number",
                        COLUMNS[k]
                    )));
                }
            }
            for k in 4..7 {
                if v[k].abs() > MAX_DRIVE_TORQUE {
                    return Err(bad_row(format!(
                        "{} = {} N m is outside [-{MAX_DRIVE_TORQUE:e}, {MAX_DRIVE_TORQUE:e}] N m",
                        COLUMNS[k],
                        num(v[k])
                    )));
                }
            }
            if let Some(&prev) = m.t.last() {
                if v[0] <= prev {
                    return Err(bad_row(format!(
                        "t = {} does not increase (previous sample at {prev})",
                        v[0]
                    )));
                }
            }
            m.t.push(v[0]);
            m.theta.push([v[1], v[2], v[3]]);
            m.tau.push([v[4], v[5], v[6]]);
            m.line.push(row);
            Ok(())
        })?;
        Ok(m)
    }

    /// Reads and checks a CSV file: a regular file of at most [`TABLE_LIMIT`] bytes (a
    /// device, a FIFO or a directory is refused before anything is read).
    pub fn from_file(path: &std::path::Path) -> Result<Measurements, IdentifyError> {
        let name = path.display().to_string();
        let text =
            read_text(path, TABLE_LIMIT, "measurement file").map_err(|e| IdentifyError::Io {
                source_name: name.clone(),
                message: e.reason(),
            })?;
        Measurements::from_csv(&text, &name)
    }

    /// The number of samples.
    pub fn len(&self) -> usize {
        self.t.len()
    }

    /// Whether there is no sample.
    pub fn is_empty(&self) -> bool {
        self.t.is_empty()
    }

    /// The CSV text of these measurements (17 significant digits).
    pub fn to_csv(&self) -> String {
        let mut s = String::from("t,theta1,theta2,theta3,tau1,tau2,tau3\n");
        for k in 0..self.len() {
            let th = self.theta[k];
            let ta = self.tau[k];
            s.push_str(&format!(
                "{:e},{:e},{:e},{:e},{:e},{:e},{:e}\n",
                self.t[k], th[0], th[1], th[2], ta[0], ta[1], ta[2]
            ));
        }
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bad_rows_are_named() {
        let h = "t,theta1,theta2,theta3,tau1,tau2,tau3\n";
        let ok = format!("{h}0,0,0,0,1,2,3\n0.1,0,0,0,1,2,3\n");
        assert_eq!(Measurements::from_csv(&ok, "m.csv").unwrap().len(), 2);
        let at_limit = format!("{h}0,0,0,0,1e7,-1e7,3\n");
        assert_eq!(Measurements::from_csv(&at_limit, "m.csv").unwrap().len(), 1);
        for (text, what) in [
            (
                format!("{h}0,0,0,0,1,2,3\n0,0,0,0,1,2,3\n"),
                "row 3: t = 0 does not increase",
            ),
            (
                format!("{h}0,0,0,0,1,NaN,3\n"),
                "row 2: tau2 = NaN is not a finite",
            ),
            (
                format!("{h}0,0,x,0,1,2,3\n"),
                "row 2: theta2 = 'x' is not a number",
            ),
            (
                "t,theta1,theta2,tau1,tau2,tau3\n".to_string(),
                "no column 'theta3'",
            ),
            (
                format!("{h}0,0,0,0,1,2,-1.5e7\n"),
                "row 2: tau3 = -15000000 N m is outside [-1e7, 1e7] N m",
            ),
            (
                "t,theta1,theta1,theta2,theta3,tau1,tau2,tau3\n0,0,0,0,0,1,2,3\n".to_string(),
                "m.csv: column 'theta1' appears more than once in the header",
            ),
            (
                "t,theta1,theta2,theta3,tau1,tau2,tau3,extra\n0,0,0,0,1,2,3,4\n".to_string(),
                "m.csv: unknown column 'extra' in the header",
            ),
        ] {
            let e = Measurements::from_csv(&text, "m.csv")
                .unwrap_err()
                .to_string();
            assert!(e.contains(what) && e.starts_with("m.csv"), "{e}");
        }
        let m = Measurements::from_csv(&ok, "m.csv").unwrap();
        assert_eq!(Measurements::from_csv(&m.to_csv(), "again").unwrap().t, m.t);
        // Blank lines are skipped and counted, CRLF too: rows are named by their file line.
        let crlf = format!(
            "\r\n{}  \r\n0,0,0,0,1,2,3\r\n\r\n0,0,0,0,1,2\r\n",
            h.trim_end()
        );
        let e = Measurements::from_csv(&crlf, "c.csv").unwrap_err();
        assert_eq!(e.to_string(), "c.csv row 5: 6 fields, the header has 7");
        assert_eq!(
            Measurements::from_csv("\n \n", "e.csv")
                .unwrap_err()
                .to_string(),
            "e.csv: empty file: expected the header t,theta1,theta2,theta3,tau1,tau2,tau3"
        );
    }
}
