use crate::SimError;
use std::io::Write;

/// A recorder of named signals with units, one row per sample, stored column
/// by column. Written as CSV with a header `name [unit]`.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Recorder {
    names: Vec<String>,
    units: Vec<String>,
    columns: Vec<Vec<f64>>,
}

impl Recorder {
    /// A recorder for the given `(name, unit)` signals.
    pub fn new(signals: &[(&str, &str)]) -> Self {
        Self {
            names: signals.iter().map(|s| s.0.to_string()).collect(),
            units: signals.iter().map(|s| s.1.to_string()).collect(),
            columns: vec![Vec::new(); signals.len()],
        }
    }

    /// Appends one row; `row[i]` is the value of the i-th declared signal.
    ///
    /// # Errors
    /// [`SimError::RowLength`] if the row length differs from the number of
    /// signals (nothing is recorded then).
    pub fn push(&mut self, row: &[f64]) -> Result<(), SimError> {
        if row.len() != self.columns.len() {
            return Err(SimError::RowLength { expected: self.columns.len(), got: row.len() });
        }
        for (c, v) in self.columns.iter_mut().zip(row) {
            c.push(*v);
        }
        Ok(())
    }

    /// Number of recorded rows.
    pub fn len(&self) -> usize {
        self.columns.first().map_or(0, Vec::len)
    }

    /// Whether no row has been recorded.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The signal names, in column order.
    pub fn names(&self) -> &[String] {
        &self.names
    }

    /// The unit of a signal, if declared.
    pub fn unit(&self, name: &str) -> Option<&str> {
        self.index(name).map(|i| self.units[i].as_str())
    }

    /// All samples of one signal, if declared.
    pub fn column(&self, name: &str) -> Option<&[f64]> {
        self.index(name).map(|i| self.columns[i].as_slice())
    }

    fn index(&self, name: &str) -> Option<usize> {
        self.names.iter().position(|n| n == name)
    }

    /// Writes the recording as CSV: a header of `name [unit]` fields, then one
    /// line per row, values in Rust's shortest round-trip float format.
    ///
    /// # Errors
    /// [`SimError::Io`] if the writer fails.
    pub fn write_csv(&self, mut w: impl Write) -> Result<(), SimError> {
        let io = |e: std::io::Error| SimError::Io(e.to_string());
        let header: Vec<String> = self.names.iter().zip(&self.units).map(|(n, u)| format!("{n} [{u}]")).collect();
        writeln!(w, "{}", header.join(",")).map_err(io)?;
        for k in 0..self.len() {
            let line: Vec<String> = self.columns.iter().map(|c| c[k].to_string()).collect();
            writeln!(w, "{}", line.join(",")).map_err(io)?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn records_and_writes_csv() {
        let mut r = Recorder::new(&[("t", "s"), ("x", "m")]);
        r.push(&[0.0, 1.5]).unwrap();
        r.push(&[0.1, -2.0]).unwrap();
        assert!(matches!(r.push(&[1.0]), Err(SimError::RowLength { expected: 2, got: 1 })));
        assert_eq!(r.len(), 2);
        assert_eq!(r.column("x"), Some(&[1.5, -2.0][..]));
        assert_eq!(r.unit("t"), Some("s"));
        assert_eq!(r.column("nope"), None);
        let mut out = Vec::new();
        r.write_csv(&mut out).unwrap();
        assert_eq!(String::from_utf8(out).unwrap(), "t [s],x [m]\n0,1.5\n0.1,-2\n");
    }
}
