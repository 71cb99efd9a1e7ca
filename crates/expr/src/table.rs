//! Tabulated waveforms: (t, value) points with linear or cubic-spline interpolation, periodic
//! or held constant beyond the ends, and the CSV reader for measured curves.

use std::collections::HashMap;
use std::fmt;
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex, OnceLock};

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Interp {
    Linear,
    Spline,
}

impl Interp {
    pub(crate) fn name(self) -> &'static str {
        match self {
            Interp::Linear => "linear",
            Interp::Spline => "spline",
        }
    }
}

/// Why a set of points is not a table.
#[derive(Debug, Clone, PartialEq)]
pub(crate) enum TableError {
    TooFew {
        needed: usize,
        found: usize,
    },
    /// Times `i - 1` and `i` are not increasing.
    NotIncreasing {
        index: usize,
        before: f64,
        after: f64,
    },
    NonFinite {
        index: usize,
    },
    /// The points span more than one period.
    LongerThanPeriod {
        span: f64,
        period: f64,
    },
    /// The last point lies one period after the first but has another value.
    OpenPeriod {
        first: f64,
        last: f64,
    },
}

impl fmt::Display for TableError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            TableError::TooFew { needed, found } => write!(f, "a table needs at least {needed} points, this one has {found}"),
            TableError::NotIncreasing { before, after, .. } if before == after => write!(f, "the time {after} is repeated"),
            TableError::NotIncreasing { before, after, .. } => write!(f, "the times are not increasing: {after} comes after {before}"),
            TableError::NonFinite { .. } => write!(f, "a value is not a finite number"),
            TableError::LongerThanPeriod { span, period } => {
                write!(f, "the times span {span} s, more than the period of {period} s")
            }
            TableError::OpenPeriod { first, last } => {
                write!(f, "the last point lies one period after the first, so it must repeat the first value ({first}), but it is {last}")
            }
        }
    }
}

/// A tabulated function of time, ready to evaluate.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Table {
    t: Vec<f64>,
    y: Vec<f64>,
    /// Second derivatives at the points (spline only).
    m: Vec<f64>,
    period: Option<f64>,
    interp: Interp,
}

impl Table {
    /// Check the points and build the interpolant. With a period, the points lie within one
    /// period (a last point exactly one period after the first repeats it and is dropped) and the
    /// curve joins the last point to the first of the next period; without one, it holds the end
    /// values beyond the ends (a natural spline in between).
    pub(crate) fn new(mut t: Vec<f64>, mut y: Vec<f64>, period: Option<f64>, interp: Interp) -> Result<Table, TableError> {
        debug_assert_eq!(t.len(), y.len());
        let needed = match interp {
            Interp::Linear => 2,
            Interp::Spline => 3,
        };
        if let Some(i) = t.iter().zip(&y).position(|(a, b)| !a.is_finite() || !b.is_finite()) {
            return Err(TableError::NonFinite { index: i });
        }
        if let Some(i) = (1..t.len()).find(|&i| t[i] <= t[i - 1]) {
            return Err(TableError::NotIncreasing { index: i, before: t[i - 1], after: t[i] });
        }
        if let (Some(p), Some(first), Some(last)) = (period, t.first(), t.last()) {
            let span = last - first;
            // A closing point one period on: equal up to rounding of the times' sum.
            let tol = 1e-9 * p;
            if span > p + tol {
                return Err(TableError::LongerThanPeriod { span, period: p });
            }
            if span >= p - tol {
                let (y0, yn) = (y[0], *y.last().unwrap());
                if (yn - y0).abs() > 1e-9 * y0.abs().max(yn.abs()).max(f64::MIN_POSITIVE) {
                    return Err(TableError::OpenPeriod { first: y0, last: yn });
                }
                t.pop();
                y.pop();
            }
        }
        if t.len() < needed {
            return Err(TableError::TooFew { needed, found: t.len() });
        }
        let m = match (interp, period) {
            (Interp::Linear, _) => Vec::new(),
            (Interp::Spline, None) => natural_spline(&t, &y),
            (Interp::Spline, Some(p)) => periodic_spline(&t, &y, p),
        };
        Ok(Table { t, y, m, period, interp })
    }

    pub(crate) fn eval(&self, t: f64) -> f64 {
        let n = self.t.len();
        let (t0, tn) = (self.t[0], self.t[n - 1]);
        let t = match self.period {
            Some(p) => t0 + (t - t0).rem_euclid(p),
            None if t <= t0 => return self.y[0],
            None if t >= tn => return self.y[n - 1],
            None => t,
        };
        // Interval [t_i, t_{i+1}], the last one wrapping to the first point one period on.
        let i = self.t.partition_point(|&x| x <= t).saturating_sub(1);
        let (ta, ya, ma) = (self.t[i], self.y[i], self.m.get(i).copied().unwrap_or(0.0));
        let (tb, yb, mb) = if i + 1 < n {
            (self.t[i + 1], self.y[i + 1], self.m.get(i + 1).copied().unwrap_or(0.0))
        } else {
            (
                t0 + self.period.expect("only a periodic table is read past its last point"),
                self.y[0],
                self.m.first().copied().unwrap_or(0.0),
            )
        };
        let h = tb - ta;
        let u = (t - ta) / h;
        match self.interp {
            Interp::Linear => ya + u * (yb - ya),
            Interp::Spline => {
                let v = 1.0 - u;
                v * ya + u * yb + h * h / 6.0 * ((v * v * v - v) * ma + (u * u * u - u) * mb)
            }
        }
    }

    #[cfg(test)]
    pub(crate) fn len(&self) -> usize {
        self.t.len()
    }
}

/// Second derivatives of the natural cubic spline (zero curvature at both ends): the
/// tridiagonal system solved by the Thomas algorithm.
fn natural_spline(t: &[f64], y: &[f64]) -> Vec<f64> {
    let n = t.len();
    let mut m = vec![0.0; n];
    if n < 3 {
        return m;
    }
    // Interior rows i = 1..n-1: h[i-1] m[i-1] + 2 (h[i-1] + h[i]) m[i] + h[i] m[i+1] = r[i].
    let h: Vec<f64> = t.windows(2).map(|w| w[1] - w[0]).collect();
    let mut diag = vec![0.0; n];
    let mut rhs = vec![0.0; n];
    for i in 1..n - 1 {
        diag[i] = 2.0 * (h[i - 1] + h[i]);
        rhs[i] = 6.0 * ((y[i + 1] - y[i]) / h[i] - (y[i] - y[i - 1]) / h[i - 1]);
    }
    for i in 2..n - 1 {
        let w = h[i - 1] / diag[i - 1];
        diag[i] -= w * h[i - 1];
        rhs[i] -= w * rhs[i - 1];
    }
    for i in (1..n - 1).rev() {
        m[i] = (rhs[i] - h[i] * m[i + 1]) / diag[i];
    }
    m
}

/// Second derivatives of the periodic cubic spline through n points plus the first again one
/// period on: a cyclic tridiagonal system, solved as a tridiagonal one with the
/// Sherman-Morrison correction for its two corner entries.
fn periodic_spline(t: &[f64], y: &[f64], period: f64) -> Vec<f64> {
    let n = t.len();
    // h[i] = t[i+1] - t[i], the last interval closing the period.
    let h: Vec<f64> = (0..n).map(|i| if i + 1 < n { t[i + 1] - t[i] } else { t[0] + period - t[n - 1] }).collect();
    let slope = |i: usize| (y[(i + 1) % n] - y[i]) / h[i];
    // Row i: h[i-1] m[i-1] + 2 (h[i-1] + h[i]) m[i] + h[i] m[i+1] = 6 (slope(i) - slope(i-1)),
    // indices mod n.
    let prev = |i: usize| (i + n - 1) % n;
    let sub: Vec<f64> = (0..n).map(|i| h[prev(i)]).collect();
    let sup: Vec<f64> = (0..n).map(|i| h[i]).collect();
    let diag: Vec<f64> = (0..n).map(|i| 2.0 * (h[prev(i)] + h[i])).collect();
    let rhs: Vec<f64> = (0..n).map(|i| 6.0 * (slope(i) - slope(prev(i)))).collect();
    // Corners: A[0][n-1] = sub[0] = alpha, A[n-1][0] = sup[n-1] = beta. A = T + u v^T with
    // u = (gamma, 0, ..., beta), v = (1, 0, ..., alpha / gamma), T's diagonal corrected.
    let (alpha, beta) = (sub[0], sup[n - 1]);
    let gamma = -diag[0];
    let mut d = diag.clone();
    d[0] -= gamma;
    d[n - 1] -= alpha * beta / gamma;
    let x = thomas(&sub, &d, &sup, &rhs);
    let mut u = vec![0.0; n];
    u[0] = gamma;
    u[n - 1] = beta;
    let z = thomas(&sub, &d, &sup, &u);
    let vx = x[0] + alpha / gamma * x[n - 1];
    let vz = z[0] + alpha / gamma * z[n - 1];
    let f = vx / (1.0 + vz);
    x.iter().zip(&z).map(|(xi, zi)| xi - f * zi).collect()
}

/// Solve a tridiagonal system (sub[0] and sup[n-1] are ignored).
fn thomas(sub: &[f64], diag: &[f64], sup: &[f64], rhs: &[f64]) -> Vec<f64> {
    let n = diag.len();
    let mut c = vec![0.0; n];
    let mut d = vec![0.0; n];
    c[0] = sup[0] / diag[0];
    d[0] = rhs[0] / diag[0];
    for i in 1..n {
        let den = diag[i] - sub[i] * c[i - 1];
        c[i] = if i + 1 < n { sup[i] / den } else { 0.0 };
        d[i] = (rhs[i] - sub[i] * d[i - 1]) / den;
    }
    let mut x = vec![0.0; n];
    x[n - 1] = d[n - 1];
    for i in (0..n - 1).rev() {
        x[i] = d[i] - c[i] * x[i + 1];
    }
    x
}

/// One row of a CSV table, with the 1-based line it came from.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct CsvTable {
    /// Units named in a header row as `t [ms], Q [ml/s]`, by column.
    pub units: Vec<Option<String>>,
    pub rows: Vec<(usize, Vec<f64>)>,
}

/// Read CSV text: numbers separated by commas (or semicolons, tabs, spaces), `#` comments,
/// blank lines skipped, and an optional first row of column names with units in brackets.
/// Errors give the 1-based line and column.
pub(crate) fn parse_csv(text: &str) -> Result<CsvTable, (usize, usize, String)> {
    let mut units = Vec::new();
    let mut rows = Vec::new();
    for (i, raw) in text.lines().enumerate() {
        let line_no = i + 1;
        let line = raw.split('#').next().unwrap_or("");
        if line.trim().is_empty() {
            continue;
        }
        let cells = split_cells(line);
        let numbers: Result<Vec<f64>, usize> =
            cells.iter().map(|(col, s)| s.parse::<f64>().ok().filter(|v| v.is_finite()).ok_or(*col)).collect();
        match numbers {
            Ok(v) => {
                if let Some((_, first)) = rows.first() {
                    let first: &Vec<f64> = first;
                    if first.len() != v.len() {
                        return Err((line_no, 1, format!("this row has {} columns, the first row {}", v.len(), first.len())));
                    }
                }
                rows.push((line_no, v));
            }
            // A header: only before the first row of numbers.
            Err(_) if rows.is_empty() && units.is_empty() => {
                units = cells.iter().map(|(_, s)| header_unit(s)).collect();
            }
            Err(col) => {
                let cell = cells.iter().find(|(c, _)| *c == col).map_or("", |(_, s)| s.as_str());
                return Err((line_no, col, format!("`{cell}` is not a number")));
            }
        }
    }
    Ok(CsvTable { units, rows })
}

/// CSV files read so far, by path, with the modification time and length they had. A study
/// resolves its circuit once per sample (thousands of times): each file is read and parsed
/// once per process and re-read only when it changes on disk (a new time or length).
struct CachedCsv {
    stamp: (Option<std::time::SystemTime>, u64),
    csv: Arc<CsvTable>,
    reads: usize,
}

fn csv_cache() -> &'static Mutex<HashMap<PathBuf, CachedCsv>> {
    static CACHE: OnceLock<Mutex<HashMap<PathBuf, CachedCsv>>> = OnceLock::new();
    CACHE.get_or_init(Default::default)
}

/// Why a CSV file could not be had: unreadable (the I/O error's text) or malformed (line,
/// column, message).
pub(crate) enum CsvError {
    Io(String),
    Parse(usize, usize, String),
}

/// The parsed CSV file at `path`, from the cache when the file has not changed since it was
/// read. Errors are not cached: a file fixed on disk is read again.
pub(crate) fn read_csv(path: &Path) -> Result<Arc<CsvTable>, CsvError> {
    let meta = std::fs::metadata(path).map_err(|e| CsvError::Io(e.to_string()))?;
    let stamp = (meta.modified().ok(), meta.len());
    let mut cache = csv_cache().lock().unwrap_or_else(|e| e.into_inner());
    if let Some(c) = cache.get(path).filter(|c| c.stamp == stamp) {
        return Ok(c.csv.clone());
    }
    let text = std::fs::read_to_string(path).map_err(|e| CsvError::Io(e.to_string()))?;
    let csv = Arc::new(parse_csv(&text).map_err(|(l, c, m)| CsvError::Parse(l, c, m))?);
    let reads = cache.get(path).map_or(0, |c| c.reads) + 1;
    cache.insert(path.to_path_buf(), CachedCsv { stamp, csv: csv.clone(), reads });
    Ok(csv)
}

/// How many times the table file at `path` (as the circuit names it, joined to the circuit's
/// directory) has been read from disk in this process: 1 after any number of resolves of an
/// unchanged file.
pub fn table_file_reads(path: &Path) -> usize {
    csv_cache().lock().unwrap_or_else(|e| e.into_inner()).get(path).map_or(0, |c| c.reads)
}

/// Cells with their 1-based columns (in characters).
fn split_cells(line: &str) -> Vec<(usize, String)> {
    let is_sep = |c: char| c == ',' || c == ';' || c == '\t';
    let mut out = Vec::new();
    let separated = line.contains(is_sep);
    let mut start = 0;
    let chars: Vec<(usize, char)> = line.char_indices().collect();
    let push = |from: usize, to: usize, out: &mut Vec<(usize, String)>| {
        let cell = &line[from..to];
        let lead = cell.len() - cell.trim_start().len();
        if !cell.trim().is_empty() || separated {
            out.push((line[..from + lead].chars().count() + 1, cell.trim().to_string()));
        }
    };
    for &(i, c) in &chars {
        if if separated { is_sep(c) } else { c.is_whitespace() } {
            push(start, i, &mut out);
            start = i + c.len_utf8();
        }
    }
    push(start, line.len(), &mut out);
    out
}

/// `Q [ml/s]` -> `ml/s`.
fn header_unit(cell: &str) -> Option<String> {
    let open = cell.find('[')?;
    let close = cell[open..].find(']')? + open;
    let unit = cell[open + 1..close].trim();
    (!unit.is_empty()).then(|| unit.to_string())
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    fn sine_table(n: usize, interp: Interp) -> Table {
        let t: Vec<f64> = (0..n).map(|i| i as f64 / n as f64).collect();
        let y: Vec<f64> = t.iter().map(|t| (2.0 * PI * t).sin()).collect();
        Table::new(t, y, Some(1.0), interp).unwrap()
    }

    fn max_error(table: &Table) -> f64 {
        (0..=10_000).map(|i| i as f64 / 10_000.0 * 3.0 - 1.0).map(|t| (table.eval(t) - (2.0 * PI * t).sin()).abs()).fold(0.0, f64::max)
    }

    #[test]
    fn periodic_spline_reproduces_a_sine_to_fourth_order() {
        // A cubic spline's error is O(h^4): doubling the points divides it by about 16.
        let e16 = max_error(&sine_table(16, Interp::Spline));
        let e32 = max_error(&sine_table(32, Interp::Spline));
        let e64 = max_error(&sine_table(64, Interp::Spline));
        // The known bound for a periodic spline, 5/384 h^4 max|f''''| with f'''' = (2 pi)^4.
        assert!(e32 < 5.0 / 384.0 * (1.0f64 / 32.0).powi(4) * (2.0 * PI).powi(4), "e32 {e32}");
        for (coarse, fine) in [(e16, e32), (e32, e64)] {
            let order = (coarse / fine).log2();
            assert!((3.8..4.2).contains(&order), "order {order} ({coarse} -> {fine})");
        }
    }

    #[test]
    fn linear_interpolation_is_exact_on_linear_data_and_second_order_on_a_sine() {
        let t = vec![0.0, 0.3, 0.35, 1.0, 2.5];
        let y: Vec<f64> = t.iter().map(|t| 3.0 * t - 1.0).collect();
        let table = Table::new(t, y, None, Interp::Linear).unwrap();
        for x in [0.0, 0.1, 0.31, 0.9, 2.4999, 2.5] {
            assert!((table.eval(x) - (3.0 * x - 1.0)).abs() < 1e-14, "t {x}");
        }
        // Held beyond the ends.
        assert_eq!(table.eval(-1.0), -1.0);
        assert_eq!(table.eval(9.0), 6.5);
        let order = (max_error(&sine_table(32, Interp::Linear)) / max_error(&sine_table(64, Interp::Linear))).log2();
        assert!((1.9..2.1).contains(&order), "order {order}");
    }

    #[test]
    fn natural_spline_is_exact_on_straight_lines() {
        let t = vec![0.0, 0.2, 0.5, 0.6, 1.0];
        let table = Table::new(t.clone(), t.iter().map(|x| 2.0 - x).collect(), None, Interp::Spline).unwrap();
        for x in [0.05, 0.3, 0.55, 0.99] {
            assert!((table.eval(x) - (2.0 - x)).abs() < 1e-14);
        }
    }

    #[test]
    fn periodic_wrap() {
        // Points at 0.1, 0.4, 0.7 of a period 1: between 0.7 and 1.1 the line joins the last
        // value to the first; the same one period on or before.
        let table = Table::new(vec![0.1, 0.4, 0.7], vec![1.0, 3.0, 2.0], Some(1.0), Interp::Linear).unwrap();
        assert!((table.eval(0.9) - 1.5).abs() < 1e-14);
        assert!((table.eval(0.05) - 1.125).abs() < 1e-14);
        for x in [0.05, 0.25, 0.8] {
            assert!((table.eval(x) - table.eval(x + 5.0)).abs() < 1e-12);
            assert!((table.eval(x) - table.eval(x - 2.0)).abs() < 1e-12);
        }
        // A closing point one period on must repeat the first value, and is then dropped.
        let closed = Table::new(vec![0.0, 0.5, 1.0], vec![1.0, 2.0, 1.0], Some(1.0), Interp::Linear).unwrap();
        assert_eq!(closed.len(), 2);
        assert!((closed.eval(0.75) - 1.5).abs() < 1e-14);
        let open = Table::new(vec![0.0, 0.5, 1.0], vec![1.0, 2.0, 1.5], Some(1.0), Interp::Linear);
        assert_eq!(open, Err(TableError::OpenPeriod { first: 1.0, last: 1.5 }));
    }

    #[test]
    fn bad_points() {
        let t = |v: &[f64]| v.to_vec();
        assert_eq!(
            Table::new(t(&[0.0, 0.2, 0.1]), t(&[1.0, 2.0, 3.0]), None, Interp::Linear),
            Err(TableError::NotIncreasing { index: 2, before: 0.2, after: 0.1 })
        );
        assert!(matches!(
            Table::new(t(&[0.0, 0.2, 0.2]), t(&[1.0, 2.0, 3.0]), None, Interp::Linear),
            Err(TableError::NotIncreasing { index: 2, .. })
        ));
        assert_eq!(
            Table::new(t(&[0.0, 0.5, 0.9]), t(&[1.0, 2.0, 3.0]), Some(0.8), Interp::Linear),
            Err(TableError::LongerThanPeriod { span: 0.9, period: 0.8 })
        );
        assert_eq!(Table::new(t(&[0.0, 0.5]), t(&[1.0, 2.0]), None, Interp::Spline), Err(TableError::TooFew { needed: 3, found: 2 }));
    }

    #[test]
    fn csv_with_header_comments_and_errors() {
        let csv = parse_csv("# MRI inflow\ntime [ms], Q [ml/s]\n0, 10\n100, 20 # systole\n\n200,15\n").unwrap();
        assert_eq!(csv.units, vec![Some("ms".to_string()), Some("ml/s".to_string())]);
        assert_eq!(csv.rows, vec![(3, vec![0.0, 10.0]), (4, vec![100.0, 20.0]), (6, vec![200.0, 15.0])]);
        assert_eq!(parse_csv("0 1\n0.5\t2\n").unwrap().rows.len(), 2);
        assert_eq!(parse_csv("t,q\n0,1\n0.1,x\n"), Err((3, 5, "`x` is not a number".to_string())));
        assert_eq!(parse_csv("0,1\n0.1,2,3\n").unwrap_err().0, 2);
    }
}
