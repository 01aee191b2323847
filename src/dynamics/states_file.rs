//! The states file of `rrs3 dynamics --states` (SPEC §6): a CSV with the header
//! [`STATE_COLUMNS`] (any order, each once, no other column) and one task state per row, SI
//! units (m, rad; m/s, rad/s; m/s², rad/s²).

use std::io::Read;
use std::path::Path;

use nalgebra::Vector3;
use thiserror::Error;

use crate::csv_table::{CsvError, CsvTable};
use crate::input_file::{open_limited, InputError, TABLE_LIMIT};
use crate::state::{TaskState, WorkingMode};

/// The input columns of a states file, SI units.
pub const STATE_COLUMNS: [&str; 9] = [
    "z",
    "psi_x",
    "psi_y",
    "z_dot",
    "psi_x_dot",
    "psi_y_dot",
    "z_ddot",
    "psi_x_ddot",
    "psi_y_ddot",
];

/// A states file that cannot be used; every message names the file (and the row and column).
#[derive(Debug, Error)]
pub enum StatesFileError {
    /// The file is not read (missing, not a regular file, too large).
    #[error("{source_name}: cannot open states file: {}", .error.reason())]
    Open {
        /// File name.
        source_name: String,
        /// Why it is not read.
        error: InputError,
    },
    /// The CSV is malformed or a field is not a finite number.
    #[error(transparent)]
    Csv(#[from] CsvError),
    /// The file has no header.
    #[error("{source_name}: empty file (expected the header {})", STATE_COLUMNS.join(","))]
    Empty {
        /// File name.
        source_name: String,
    },
    /// A column of [`STATE_COLUMNS`] is missing.
    #[error("{source_name}: header lacks column '{column}' (expected {})", STATE_COLUMNS.join(","))]
    MissingColumn {
        /// File name.
        source_name: String,
        /// The column.
        column: &'static str,
    },
    /// A column not in [`STATE_COLUMNS`].
    #[error("{source_name}: unknown column '{column}' (expected {})", STATE_COLUMNS.join(","))]
    UnknownColumn {
        /// File name.
        source_name: String,
        /// The column as written.
        column: String,
    },
    /// A column appears twice.
    #[error("{source_name}: column '{column}' appears more than once in the header")]
    Duplicate {
        /// File name.
        source_name: String,
        /// The column.
        column: &'static str,
    },
    /// No row after the header.
    #[error("{source_name}: no states after the header")]
    NoStates {
        /// File name.
        source_name: String,
    },
}

/// Reads the states file at `path` (at most [`TABLE_LIMIT`] bytes), every state in working
/// mode `mode`.
pub fn read_states_file(path: &Path, mode: WorkingMode) -> Result<Vec<TaskState>, StatesFileError> {
    let name = path.display().to_string();
    let (file, _) =
        open_limited(path, TABLE_LIMIT, "states file").map_err(|error| StatesFileError::Open {
            source_name: name.clone(),
            error,
        })?;
    read_states(std::io::BufReader::new(file), &name, mode)
}

/// Reads a states CSV from `input`; `source` names it in errors.
pub fn read_states(
    input: impl Read,
    source: &str,
    mode: WorkingMode,
) -> Result<Vec<TaskState>, StatesFileError> {
    let name = || source.to_string();
    let mut table = CsvTable::new(input, source)?;
    if table.headers().next().is_none() {
        return Err(StatesFileError::Empty {
            source_name: name(),
        });
    }
    let mut index = [0usize; 9];
    for (k, col) in STATE_COLUMNS.iter().enumerate() {
        index[k] = table
            .column(col)
            .ok_or_else(|| StatesFileError::MissingColumn {
                source_name: name(),
                column: col,
            })?;
    }
    if let Some(extra) = table.unknown_column(&STATE_COLUMNS) {
        return Err(StatesFileError::UnknownColumn {
            source_name: name(),
            column: extra.to_string(),
        });
    }
    if let Some(twice) = table.duplicate_column(&STATE_COLUMNS) {
        return Err(StatesFileError::Duplicate {
            source_name: name(),
            column: twice,
        });
    }
    let mut states = Vec::new();
    table.for_each_row(|r| -> Result<(), StatesFileError> {
        let mut v = [0.0; 9];
        for (k, col) in STATE_COLUMNS.iter().enumerate() {
            v[k] = r.number(index[k], col)?;
        }
        states.push(TaskState {
            x: Vector3::new(v[0], v[1], v[2]),
            x_dot: Vector3::new(v[3], v[4], v[5]),
            x_ddot: Vector3::new(v[6], v[7], v[8]),
            mode,
        });
        Ok(())
    })?;
    if states.is_empty() {
        return Err(StatesFileError::NoStates {
            source_name: name(),
        });
    }
    Ok(states)
}

#[cfg(test)]
mod tests {
    use super::*;

    const HEADER: &str = "z,psi_x,psi_y,z_dot,psi_x_dot,psi_y_dot,z_ddot,psi_x_ddot,psi_y_ddot\n";

    #[test]
    fn reads_states_in_any_column_order_and_names_bad_fields() {
        let text = format!("{HEADER}0.9,0.1,0.2,1,2,3,4,5,6\n");
        let s = read_states(text.as_bytes(), "s.csv", WorkingMode::OOO).unwrap();
        assert_eq!(s.len(), 1);
        assert_eq!(s[0].x, Vector3::new(0.9, 0.1, 0.2));
        assert_eq!(s[0].x_ddot, Vector3::new(4.0, 5.0, 6.0));
        let swapped = "psi_x,z,psi_y,z_dot,psi_x_dot,psi_y_dot,z_ddot,psi_x_ddot,psi_y_ddot\n0.1,0.9,0.2,1,2,3,4,5,6\n";
        let t = read_states(swapped.as_bytes(), "s.csv", WorkingMode::OOO).unwrap();
        assert_eq!(t, s);
        let bad = format!("{HEADER}0.9,0.1,0.2,1,2,3,4,nan,6\n");
        let e = read_states(bad.as_bytes(), "s.csv", WorkingMode::OOO).unwrap_err();
        assert_eq!(
            e.to_string(),
            "s.csv, row 1, column psi_x_ddot: 'nan' is not a finite number"
        );
        let e = read_states(HEADER.as_bytes(), "s.csv", WorkingMode::OOO).unwrap_err();
        assert!(matches!(e, StatesFileError::NoStates { .. }), "{e}");
        let e = read_states("".as_bytes(), "s.csv", WorkingMode::OOO).unwrap_err();
        assert!(matches!(e, StatesFileError::Empty { .. }), "{e}");
        let twice = format!("z,{}", &HEADER[..HEADER.len() - 1]);
        let e =
            read_states(format!("{twice}\n").as_bytes(), "s.csv", WorkingMode::OOO).unwrap_err();
        assert!(
            matches!(e, StatesFileError::Duplicate { column: "z", .. }),
            "{e}"
        );
    }
}
