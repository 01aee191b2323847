//! The CSV reader of every numeric table the crate reads (states files, torque tables,
//! identification measurements): a header row, then rows of numbers; fields are trimmed, rows
//! are counted from 1 after the header (and their file lines kept), and every error names the
//! source, the row and the column. [`CsvTable::new`] is strict (every row as wide as the
//! header); [`CsvTable::lenient`] skips blank lines and leaves the width check to the caller.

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
    /// Lines holding only white space are skipped ([`CsvTable::lenient`]).
    skip_blank: bool,
}

/// Whether a record is a line holding only white space (one field, empty once trimmed).
fn is_blank(record: &csv::StringRecord) -> bool {
    record.len() == 1 && record[0].is_empty()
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

    /// The line of the file the row starts on (1-based, the header's line and blank lines
    /// counted).
    pub fn line(&self) -> usize {
        self.record
            .position()
            .map_or(self.row + 1, |p| p.line() as usize)
    }

    /// The number of fields of the row.
    pub fn len(&self) -> usize {
        self.record.len()
    }

    /// Whether the row has no field.
    pub fn is_empty(&self) -> bool {
        self.record.is_empty()
    }

    /// The field at index `col`, trimmed ("" past the row's end).
    pub fn text(&self, col: usize) -> &str {
        self.record.get(col).unwrap_or("")
    }

    /// The field at index `col` as a finite number; `column` names it in the error.
    pub fn number(&self, col: usize, column: &str) -> Result<f64, CsvError> {
        let text = self.text(col);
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
            skip_blank: false,
        })
    }

    /// Reads the header of a hand-written CSV from `input`: lines end at `\n` (CRLF too),
    /// lines holding only white space are skipped wherever they are (the header is the first
    /// other line), a row may have any number of fields (compare [`CsvRow::len`] with
    /// [`CsvTable::width`]), and an input with no other line has an empty header (width 0).
    /// `source` names it in errors.
    pub fn lenient(input: R, source: &str) -> Result<CsvTable<R>, CsvError> {
        let mut reader = csv::ReaderBuilder::new()
            .trim(csv::Trim::All)
            .has_headers(false)
            .flexible(true)
            // Lines end at \n only (a \r before it goes with the trimmed white space), as
            // `str::lines` splits them: the file lines of the rows stay right with CRLF.
            .terminator(csv::Terminator::Any(b'\n'))
            .from_reader(input);
        let mut headers = csv::StringRecord::new();
        loop {
            match reader.read_record(&mut headers) {
                Ok(true) if is_blank(&headers) => {}
                Ok(true) => break,
                Ok(false) => {
                    headers.clear();
                    break;
                }
                Err(e) => {
                    return Err(CsvError::Header {
                        source_name: source.to_string(),
                        message: e.to_string(),
                    })
                }
            }
        }
        Ok(CsvTable {
            reader,
            headers,
            source: source.to_string(),
            skip_blank: true,
        })
    }

    /// The number of columns of the header.
    pub fn width(&self) -> usize {
        self.headers.len()
    }

    /// The column names of the header, in order.
    pub fn headers(&self) -> impl Iterator<Item = &str> {
        self.headers.iter()
    }

    /// The index of the first column called `name`.
    pub fn column(&self, name: &str) -> Option<usize> {
        self.headers.iter().position(|h| h == name)
    }

    /// The first column name of the header that is not in `allowed`.
    pub fn unknown_column(&self, allowed: &[&str]) -> Option<&str> {
        self.headers().find(|h| !allowed.contains(h))
    }

    /// The first of `columns` that appears more than once in the header.
    pub fn duplicate_column<'a>(&self, columns: &[&'a str]) -> Option<&'a str> {
        columns
            .iter()
            .copied()
            .find(|c| self.headers().filter(|h| h == c).count() > 1)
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
                Ok(true) if self.skip_blank && is_blank(&record) => {
                    row -= 1;
                    continue;
                }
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

#[cfg(test)]
mod tests {
    use super::*;

    /// Every row with its row number, file line, width and fields.
    fn rows(table: &mut CsvTable<&[u8]>) -> Vec<(usize, usize, usize, Vec<String>)> {
        let mut out = Vec::new();
        table
            .for_each_row(|r| {
                let fields = (0..r.len()).map(|c| r.text(c).to_string()).collect();
                out.push((r.row(), r.line(), r.len(), fields));
                Ok::<(), CsvError>(())
            })
            .unwrap();
        out
    }

    /// The lenient form skips lines of white space (before the header too) and passes rows of
    /// any width on, each with the line it is on; the strict form counts a blank line as a row
    /// and refuses it.
    #[test]
    fn lenient_tables_skip_blank_lines_and_keep_file_lines() {
        let text = "\n  \n a , b\n1, 2\n\n   \n3,4,5\r\n6\n";
        let mut t = CsvTable::lenient(text.as_bytes(), "x.csv").unwrap();
        assert_eq!(t.headers().collect::<Vec<_>>(), ["a", "b"]);
        assert_eq!((t.width(), t.column("b")), (2, Some(1)));
        let s = |v: &[&str]| v.iter().map(|f| f.to_string()).collect::<Vec<_>>();
        assert_eq!(
            rows(&mut t),
            [
                (1, 4, 2, s(&["1", "2"])),
                (2, 7, 3, s(&["3", "4", "5"])),
                (3, 8, 1, s(&["6"])),
            ]
        );
        for empty in ["", "\n \n\t\n"] {
            let mut t = CsvTable::lenient(empty.as_bytes(), "e.csv").unwrap();
            assert_eq!(t.width(), 0);
            assert!(rows(&mut t).is_empty());
        }
        let mut strict = CsvTable::new("a,b\n1,2\n  \n".as_bytes(), "s.csv").unwrap();
        let e = strict.for_each_row(|_| Ok::<(), CsvError>(())).unwrap_err();
        assert!(matches!(e, CsvError::Malformed { row: 2, .. }), "{e}");
    }

    /// A header column outside the allowed ones, and a column written twice, are found.
    #[test]
    fn unknown_and_duplicate_columns_are_found() {
        let t = CsvTable::new("a,b,a,c\n".as_bytes(), "h.csv").unwrap();
        assert_eq!(t.unknown_column(&["a", "b"]), Some("c"));
        assert_eq!(t.unknown_column(&["a", "b", "c"]), None);
        assert_eq!(t.duplicate_column(&["b", "c", "a"]), Some("a"));
        assert_eq!(t.duplicate_column(&["b", "c"]), None);
        let t = CsvTable::lenient("\n b , a \n".as_bytes(), "h.csv").unwrap();
        assert_eq!(t.unknown_column(&["a", "b"]), None);
        assert_eq!(t.duplicate_column(&["a", "b"]), None);
    }
}
