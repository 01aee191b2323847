//! The CSV reader of every numeric table the crate reads (states files, torque tables): a
//! header row, then rows of numbers; fields are trimmed, rows are counted from 1 after the
//! header, and every error names the source, the row and the column.

use std::io::Read;

use thiserror::Error;

/// A CSV table that cannot be read.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum CsvError {
    /// The header row cannot be read.
    #[error("{source_name}: cannot read the header: {message}")]
    Header {
        /// File name.
        source_name: String,
        /// The parser's message.
        message: String,
    },
    /// A row is malformed (e.g. a different number of fields than the header).
    #[error("{source_name}, row {row}: malformed CSV: {message}")]
    Malformed {
        /// File name.
        source_name: String,
        /// Row (1-based after the header).
        row: usize,
        /// The parser's message.
        message: String,
    },
    /// A field is not a finite number.
    #[error("{source_name}, row {row}, column {column}: '{text}' is not a finite number")]
    BadNumber {
        /// File name.
        source_name: String,
        /// Row (1-based after the header).
        row: usize,
        /// Column name.
        column: String,
        /// The field.
        text: String,
    },
}

/// A CSV table being read: its header is read, its rows follow.
pub struct CsvTable<R: Read> {
    reader: csv::Reader<R>,
    headers: csv::StringRecord,
    source: String,
}

/// One row of a [`CsvTable`].
pub struct CsvRow<'a> {
    record: &'a csv::StringRecord,
    row: usize,
    source: &'a str,
}

impl CsvRow<'_> {
    /// The row number (1-based after the header).
    pub fn row(&self) -> usize {
        self.row
    }

    /// The field at index `col` as a finite number; `column` names it in the error.
    pub fn number(&self, col: usize, column: &str) -> Result<f64, CsvError> {
        let text = self.record.get(col).unwrap_or("");
        text.parse::<f64>()
            .ok()
            .filter(|v| v.is_finite())
            .ok_or_else(|| CsvError::BadNumber {
                source_name: self.source.to_string(),
                row: self.row,
                column: column.to_string(),
                text: text.to_string(),
            })
    }
}

impl<R: Read> CsvTable<R> {
    /// Reads the header of the CSV from `input`; `source` names it in errors.
    pub fn new(input: R, source: &str) -> Result<CsvTable<R>, CsvError> {
        let mut reader = csv::ReaderBuilder::new()
            .trim(csv::Trim::All)
            .from_reader(input);
        let headers = reader
            .headers()
            .map_err(|e| CsvError::Header {
                source_name: source.to_string(),
                message: e.to_string(),
            })?
            .clone();
        Ok(CsvTable {
            reader,
            headers,
            source: source.to_string(),
        })
    }

    /// The column names of the header, in order.
    pub fn headers(&self) -> impl Iterator<Item = &str> {
        self.headers.iter()
    }

    /// The index of the first column called `name`.
    pub fn column(&self, name: &str) -> Option<usize> {
        self.headers.iter().position(|h| h == name)
    }

    /// Calls `f` on every row in order; stops at the first error (of the CSV or of `f`).
    pub fn for_each_row<E: From<CsvError>>(
        &mut self,
        mut f: impl FnMut(&CsvRow<'_>) -> Result<(), E>,
    ) -> Result<(), E> {
        let mut record = csv::StringRecord::new();
        let mut row = 0;
        loop {
            row += 1;
            match self.reader.read_record(&mut record) {
                Ok(true) => {}
                Ok(false) => return Ok(()),
                Err(e) => {
                    return Err(CsvError::Malformed {
                        source_name: self.source.clone(),
                        row,
                        message: e.to_string(),
                    }
                    .into())
                }
            }
            f(&CsvRow {
                record: &record,
                row,
                source: &self.source,
            })?;
        }
    }
}
