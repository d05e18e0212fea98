//! The data rows of an oscilloscope's file: times in µs and calibrated forces.

use super::columns::{Header, Layout};
use super::source::{blank, shifted, Source};
use super::spec::{ScopeFormat, TimeParam, ROW_INDEX};
use crate::io::error::{quote, LoadError, LoadErrorKind};
use crate::io::traces::Traces;

/// What the data rows turn into.
pub(super) struct Rows<'a> {
    src: &'a Source<'a>,
    format: &'a ScopeFormat,
    header: &'a Header,
    layout: Layout,
    time_name: String,
    time_us: Vec<f64>,
    forces: Vec<Vec<f64>>,
    previous: Option<(f64, usize)>,
}

impl<'a> Rows<'a> {
    /// No rows yet.
    pub fn new(
        src: &'a Source<'a>,
        format: &'a ScopeFormat,
        header: &'a Header,
        layout: Layout,
    ) -> Self {
        let time_name = match layout.time_col {
            Some(c) => header.name(c),
            None => ROW_INDEX.to_string(),
        };
        Rows {
            src,
            format,
            header,
            time_name,
            time_us: Vec::new(),
            forces: vec![Vec::new(); layout.sensors.len()],
            previous: None,
            layout,
        }
    }

    /// The traces the rows make; an error without any.
    pub fn into_traces(self) -> Result<Traces, LoadError> {
        if self.time_us.is_empty() {
            return Err(self.src.error(LoadErrorKind::NoData));
        }
        Ok(Traces {
            time_us: self.time_us,
            beads: self.layout.sensors.iter().map(|s| s.bead).collect(),
            forces: self.forces,
        })
    }

    /// The mapped columns: time and sensors.
    fn needed(&self) -> impl Iterator<Item = usize> + '_ {
        self.layout
            .time_col
            .into_iter()
            .chain(self.layout.sensors.iter().map(|s| s.col))
    }

    /// Cell `col` of `r` as a finite number, and its text.
    fn value(
        &self,
        r: &csv::ByteRecord,
        col: usize,
        expected: &'static str,
    ) -> Result<(f64, String), LoadError> {
        let text = self.src.text(r, col)?;
        let at = |kind| {
            self.src
                .error(kind)
                .at(Some(self.src.line(r)), Some(col + 1))
                .in_column(self.header.name(col))
        };
        let v = self.src.number(text).ok_or_else(|| {
            at(LoadErrorKind::NotANumber {
                cell: quote(text),
                expected,
            })
        })?;
        if !v.is_finite() {
            return Err(at(LoadErrorKind::NonFinite {
                cell: quote(text),
                expected,
            }));
        }
        Ok((v, text.to_string()))
    }

    /// Reads one record: a blank or units row is skipped, a data row adds a sample.
    pub fn row(&mut self, r: &csv::ByteRecord) -> Result<(), LoadError> {
        if blank(r) {
            return Ok(());
        }
        if self.time_us.is_empty() && !self.before_data(r)? {
            return Ok(());
        }
        if let Some(missing) = self.needed().filter(|&c| c >= r.len()).min() {
            return Err(self
                .src
                .error(LoadErrorKind::ShortRow {
                    found: r.len(),
                    needed: missing + 1,
                    column: self.header.name(missing),
                })
                .at(Some(self.src.line(r)), Some(r.len() + 1)));
        }
        let line = self.src.line(r);
        let t_us = self.time(r, line)?;
        self.previous = Some((t_us, line));
        for k in 0..self.layout.sensors.len() {
            let force = self.force(r, line, k)?;
            self.forces[k].push(force);
        }
        self.time_us.push(t_us);
        Ok(())
    }

    /// Before the first data row: takes the time parameters' values from `r`'s cells, and
    /// says whether `r` is data (some mapped cell is a number; else a units row). Data before
    /// every time parameter has its value is an error.
    fn before_data(&mut self, r: &csv::ByteRecord) -> Result<bool, LoadError> {
        let (src, pending) = (self.src, &mut self.layout.pending);
        for p in pending.iter_mut().filter(|p| p.value.is_none()) {
            let v = src.text(r, p.col).ok().and_then(|t| src.number(t));
            p.value = v.filter(|v| v.is_finite());
        }
        let any_number = self.needed().any(|c| {
            r.get(c)
                .and_then(|f| std::str::from_utf8(f).ok())
                .and_then(|t| self.src.number(t))
                .is_some()
        });
        if !any_number {
            return Ok(false);
        }
        if let Some(p) = self.layout.pending.iter().find(|p| p.value.is_none()) {
            return Err(self
                .src
                .error(LoadErrorKind::MissingTimeParameter {
                    key: format!("traces.{}", p.key),
                    column: p.name.clone(),
                })
                .at_line(Some(self.src.line(r))));
        }
        Ok(true)
    }

    /// `time_start` or `time_increment` (`key`): its value, or its column's, or `default`.
    fn param(&self, p: &Option<TimeParam>, key: &str, default: f64) -> f64 {
        match p {
            None => default,
            Some(TimeParam::Value(v)) => *v,
            Some(TimeParam::Column(_)) => self
                .layout
                .pending
                .iter()
                .find(|q| q.key == key)
                .and_then(|q| q.value)
                .unwrap_or(default),
        }
    }

    /// The time of data row `r` (at `line`) in µs: finite, after the previous row's.
    fn time(&self, r: &csv::ByteRecord, line: usize) -> Result<f64, LoadError> {
        let unit = self.format.unit();
        let exp = unit.exponent_to_us();
        let increment = self
            .format
            .time_increment
            .as_ref()
            .map(|_| self.param(&self.format.time_increment, "time_increment", 1.0));
        let start = self.param(&self.format.time_start, "time_start", 0.0);
        let (t_us, cell) = match (self.layout.time_col, increment) {
            (Some(c), None) => {
                let (v, text) = self.value(r, c, unit.expected())?;
                (shifted(&text, v, exp, self.src.comma), text)
            }
            (Some(c), Some(inc)) => {
                let (k, text) = self.value(r, c, "a sample number")?;
                ((start + k * inc) * 10f64.powi(exp), text)
            }
            (None, inc) => {
                let k = self.time_us.len() as f64;
                let t = (start + k * inc.unwrap_or(1.0)) * 10f64.powi(exp);
                (t, k.to_string())
            }
        };
        let t_us = match self.format.time_offset_us {
            Some(o) => t_us + o,
            None => t_us,
        };
        let at = |kind| {
            self.src
                .error(kind)
                .at(Some(line), self.layout.time_col.map(|c| c + 1))
                .in_column(self.time_name.clone())
        };
        if !t_us.is_finite() {
            return Err(at(LoadErrorKind::NonFinite {
                cell: quote(&cell),
                expected: "a finite time in µs after conversion",
            }));
        }
        if let Some((prev, prev_line)) = self.previous {
            if t_us <= prev {
                return Err(at(LoadErrorKind::TimeNotIncreasing {
                    time: t_us,
                    previous: prev,
                    previous_line: prev_line,
                }));
            }
        }
        Ok(t_us)
    }

    /// The force at sensor `k` in data row `r` (at `line`), in N.
    fn force(&self, r: &csv::ByteRecord, line: usize, k: usize) -> Result<f64, LoadError> {
        let s = &self.layout.sensors[k];
        let expected = if s.scale.is_some() || s.offset.is_some() {
            "a number (the column's unit, e.g. V)"
        } else {
            "a force in N"
        };
        let (v, text) = self.value(r, s.col, expected)?;
        let force = match (s.scale, s.offset) {
            (None, None) => v,
            (scale, offset) => (v - offset.unwrap_or(0.0)) * scale.unwrap_or(1.0),
        };
        if !force.is_finite() {
            return Err(self
                .src
                .error(LoadErrorKind::NonFinite {
                    cell: quote(&text),
                    expected: "a finite force in N after calibration",
                })
                .at(Some(line), Some(s.col + 1))
                .in_column(s.name.clone()));
        }
        Ok(force)
    }
}
