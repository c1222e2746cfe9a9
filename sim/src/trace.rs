//! Time series of a run: named columns with units, written as CSV.

use std::fmt::Write as _;
use std::io;
use std::path::Path;

/// One column of a [`Trace`]: a signal name and its unit.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Column {
    /// Signal name, e.g. `q1`.
    pub name: String,
    /// Unit, e.g. `m`, `N`, `J`, `1` for dimensionless.
    pub unit: String,
}

/// A table of samples, one row per recording instant, one column per signal.
///
/// The CSV header is `name [unit]` per column; numbers are written with
/// Rust's shortest round-trip formatting, so the same run gives the same
/// bytes on every platform (the determinism contract).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Trace {
    columns: Vec<Column>,
    data: Vec<f64>,
}

impl Trace {
    /// An empty trace with the given `(name, unit)` columns.
    pub fn new(columns: &[(&str, &str)]) -> Self {
        Self {
            columns: columns
                .iter()
                .map(|(n, u)| Column {
                    name: (*n).into(),
                    unit: (*u).into(),
                })
                .collect(),
            data: Vec::new(),
        }
    }

    /// Append a row; `row.len()` must equal the number of columns.
    pub fn push(&mut self, row: &[f64]) {
        assert_eq!(row.len(), self.columns.len(), "trace row width");
        self.data.extend_from_slice(row);
    }

    /// Keep the first `rows` rows (all if there are fewer).
    pub fn truncate(&mut self, rows: usize) {
        self.data.truncate(rows * self.columns.len());
    }

    /// Number of rows.
    pub fn len(&self) -> usize {
        if self.columns.is_empty() {
            0
        } else {
            self.data.len() / self.columns.len()
        }
    }

    /// `true` if no row was pushed.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The columns.
    pub fn columns(&self) -> &[Column] {
        &self.columns
    }

    /// The values of column `name`, or `None` if there is no such column.
    pub fn column(&self, name: &str) -> Option<Vec<f64>> {
        let w = self.columns.len();
        let i = self.columns.iter().position(|c| c.name == name)?;
        Some(self.data.iter().skip(i).step_by(w).copied().collect())
    }

    /// The unit of column `name`.
    pub fn unit(&self, name: &str) -> Option<&str> {
        self.columns
            .iter()
            .find(|c| c.name == name)
            .map(|c| c.unit.as_str())
    }

    /// The CSV text.
    pub fn to_csv(&self) -> String {
        let mut s = String::with_capacity(self.data.len() * 12);
        for (i, c) in self.columns.iter().enumerate() {
            if i > 0 {
                s.push(',');
            }
            let _ = write!(s, "{} [{}]", c.name, c.unit);
        }
        s.push('\n');
        let w = self.columns.len().max(1);
        for row in self.data.chunks(w) {
            for (i, v) in row.iter().enumerate() {
                if i > 0 {
                    s.push(',');
                }
                let _ = write!(s, "{v}");
            }
            s.push('\n');
        }
        s
    }

    /// Write the CSV to `path`.
    pub fn write_csv(&self, path: &Path) -> io::Result<()> {
        std::fs::write(path, self.to_csv())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn csv_has_units_and_columns() {
        let mut t = Trace::new(&[("t", "s"), ("q1", "m")]);
        t.push(&[0.0, 0.1]);
        t.push(&[0.001, -2.5e-7]);
        assert_eq!(t.len(), 2);
        assert_eq!(t.to_csv(), "t [s],q1 [m]\n0,0.1\n0.001,-0.00000025\n");
        assert_eq!(t.column("q1").unwrap(), vec![0.1, -2.5e-7]);
        assert!(t.column("nope").is_none());
        t.truncate(1);
        assert_eq!(t.len(), 1);
        assert_eq!(t.column("t").unwrap(), vec![0.0]);
    }
}
