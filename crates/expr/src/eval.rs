//! Evaluation: dimension checking, constant folding, and compiled functions of time.
//!
//! One pass serves both [`Expr::eval`](crate::Expr::eval) and
//! [`Expr::compile_time_fn`](crate::Expr::compile_time_fn): it lowers the syntax tree to a
//! [`TNode`] tree, folding every subtree that does not depend on `t` into a constant and checking
//! dimensions on the way. When `t` is looked up like any other name (evaluation) the result is
//! always a single constant; when `t` stays a variable the result is a small tree whose
//! evaluation is a few arithmetic operations, without allocation or name lookups.

use std::path::Path;
use std::sync::Arc;

use crate::ast::{BinOp, Func, List, Node, NodeKind, TableCall, TableSource};
use crate::dim::{describe, Dim};
use crate::error::{ErrorKind, ExprError, Span};
use crate::table::{read_csv, CsvError, Table, TableError};
use crate::Quantity;

/// Compiled expression tree. Subtrees without `t` are folded into `Const`, so in practice these
/// trees are tiny: `10*sin(2*pi*t/T)` is `Prod[10, Sin(Prod[2*pi/T, T])]`.
#[derive(Clone, Debug, PartialEq)]
pub(crate) enum TNode {
    Const(f64),
    T,
    Neg(Box<TNode>),
    /// Terms with a "subtract" flag (false for the first).
    Sum(Box<[(bool, TNode)]>),
    /// Factors with a "divide" flag (false for the first).
    Prod(Box<[(bool, TNode)]>),
    /// Small integer powers, faster and more accurate than `powf`.
    Powi(Box<TNode>, i32),
    Pow(Box<TNode>, Box<TNode>),
    F1(F1, Box<TNode>),
    Min(Box<TNode>, Box<TNode>),
    Max(Box<TNode>, Box<TNode>),
    /// A tabulated waveform at `t`.
    Table(Arc<Table>),
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum F1 {
    Sin,
    Cos,
    Tan,
    Exp,
    Log,
    Sqrt,
    Abs,
}

impl F1 {
    fn apply(self, x: f64) -> f64 {
        match self {
            F1::Sin => x.sin(),
            F1::Cos => x.cos(),
            F1::Tan => x.tan(),
            F1::Exp => x.exp(),
            F1::Log => x.ln(),
            F1::Sqrt => x.sqrt(),
            F1::Abs => x.abs(),
        }
    }
}

/// `x^y`, the same way whether folded now or computed per call: `powi` for small integer
/// exponents (exact for squares and cubes, and faster), `powf` otherwise.
fn pow(x: f64, y: f64) -> f64 {
    match small_int(y) {
        Some(n) => x.powi(n),
        None => x.powf(y),
    }
}

fn small_int(y: f64) -> Option<i32> {
    if y.fract() == 0.0 && y.abs() <= 16.0 {
        Some(y as i32)
    } else {
        None
    }
}

impl TNode {
    pub(crate) fn eval(&self, t: f64) -> f64 {
        match self {
            TNode::Const(c) => *c,
            TNode::T => t,
            TNode::Neg(x) => -x.eval(t),
            TNode::Sum(terms) => {
                let mut acc = 0.0;
                for (sub, x) in terms.iter() {
                    let v = x.eval(t);
                    if *sub {
                        acc -= v
                    } else {
                        acc += v
                    }
                }
                acc
            }
            TNode::Prod(factors) => {
                let mut acc = 1.0;
                for (div, x) in factors.iter() {
                    let v = x.eval(t);
                    if *div {
                        acc /= v
                    } else {
                        acc *= v
                    }
                }
                acc
            }
            TNode::Powi(x, n) => x.eval(t).powi(*n),
            TNode::Pow(x, y) => pow(x.eval(t), y.eval(t)),
            TNode::F1(f, x) => f.apply(x.eval(t)),
            TNode::Min(a, b) => a.eval(t).min(b.eval(t)),
            TNode::Max(a, b) => a.eval(t).max(b.eval(t)),
            TNode::Table(table) => table.eval(t),
        }
    }

    fn as_const(&self) -> Option<f64> {
        match self {
            TNode::Const(c) => Some(*c),
            _ => None,
        }
    }
}

/// A lowered subtree: compiled node and dimension (`None` for a bare number).
struct Low {
    node: TNode,
    dim: Option<Dim>,
}

pub(crate) struct Lowering<'a, 'src> {
    pub lookup: &'a mut dyn FnMut(&str) -> Option<Quantity>,
    /// True for `compile_time_fn`: `t` stays a variable of dimension time. False for `eval`:
    /// `t` is looked up like any name.
    pub time_is_variable: bool,
    pub src: &'src str,
    /// Where a table's relative file name is read from (`None`: the working directory).
    pub base_dir: Option<&'a Path>,
}

impl Lowering<'_, '_> {
    /// The source of `span` for a message, shortened if long so that a message stays readable.
    fn text(&self, span: &Span) -> String {
        let text = self.src.get(span.clone()).unwrap_or("?");
        const MAX: usize = 60;
        if text.len() <= MAX {
            return text.to_string();
        }
        let mut cut = MAX - 3;
        while !text.is_char_boundary(cut) {
            cut -= 1;
        }
        format!("{}...", &text[..cut])
    }

    /// Fail with `NonFinite` if a folded constant is infinite or NaN.
    fn finite(&self, v: f64, span: &Span) -> Result<TNode, ExprError> {
        if v.is_finite() {
            Ok(TNode::Const(v))
        } else {
            Err(ExprError::new(ErrorKind::NonFinite, span.clone(), format!("`{}` is not a finite number (it is {v})", self.text(span))))
        }
    }

    fn dim_overflow(&self, span: &Span) -> ExprError {
        ExprError::new(
            ErrorKind::TooComplex,
            span.clone(),
            format!("the units of `{}` have exponents beyond 127, which is not supported", self.text(span)),
        )
    }

    fn require_dimensionless(&self, dim: Option<Dim>, span: &Span, what: &str) -> Result<(), ExprError> {
        match dim {
            Some(d) if !d.is_dimensionless() => Err(ExprError::new(
                ErrorKind::DimensionMismatch,
                span.clone(),
                format!("{what} must be dimensionless, but `{}` is {}", self.text(span), describe(dim)),
            )),
            _ => Ok(()),
        }
    }

    pub(crate) fn lower(&mut self, n: &Node) -> Result<(TNode, Option<Dim>), ExprError> {
        let low = self.lower_node(n)?;
        Ok((low.node, low.dim))
    }

    fn lower_node(&mut self, n: &Node) -> Result<Low, ExprError> {
        crate::stack::guard(|| self.lower_node_inner(n))
    }

    fn lower_node_inner(&mut self, n: &Node) -> Result<Low, ExprError> {
        match &n.kind {
            NodeKind::Number(num) => Ok(Low { node: TNode::Const(num.value), dim: num.dim }),
            NodeKind::Pi => Ok(Low { node: TNode::Const(std::f64::consts::PI), dim: None }),
            NodeKind::Time if self.time_is_variable => Ok(Low { node: TNode::T, dim: Some(Dim::TIME) }),
            NodeKind::Time => self.lookup_name("t", &n.span),
            NodeKind::Name(name) => self.lookup_name(name, &n.span),
            NodeKind::Neg(x) => {
                let x = self.lower_node(x)?;
                let node = match x.node.as_const() {
                    Some(c) => TNode::Const(-c),
                    None => TNode::Neg(Box::new(x.node)),
                };
                Ok(Low { node, dim: x.dim })
            }
            NodeKind::Chain { first, rest } => match rest[0].0 {
                BinOp::Add | BinOp::Sub => self.lower_sum(first, rest),
                BinOp::Mul | BinOp::Div => self.lower_product(first, rest),
            },
            NodeKind::Pow(base, exp) => {
                let b = self.lower_node(base)?;
                let e = self.lower_node(exp)?;
                self.power(b, e, &exp.span, &n.span)
            }
            NodeKind::Call(func, args) => self.lower_call(*func, args, &n.span),
            NodeKind::Table(call) => self.lower_table(call, &n.span),
        }
    }

    /// A table's time argument is always `t`: folded at once when `t` is a known constant.
    fn lower_table(&mut self, call: &TableCall, span: &Span) -> Result<Low, ExprError> {
        let at = if self.time_is_variable {
            None
        } else {
            match (self.lookup)("t") {
                Some(q) => Some(q.value),
                None => {
                    return Err(ExprError::new(
                        ErrorKind::UnknownName,
                        span.clone(),
                        "`table(...)` is a function of the time `t`, which is not available here: the value must be a constant",
                    ))
                }
            }
        };
        let period = match &call.period {
            None => None,
            Some(p) => {
                let v = self.constant(p, "the period of a table")?;
                if v.dim.is_some_and(|d| d != Dim::TIME) {
                    return Err(self.dim_error(&p.span, "the period of a table", Dim::TIME, v.dim));
                }
                if v.value <= 0.0 {
                    return Err(ExprError::new(
                        ErrorKind::NonFinite,
                        p.span.clone(),
                        format!("the period of a table must be > 0, not {}", v.value),
                    ));
                }
                Some(v.value)
            }
        };
        // Points, and where to point at the i-th point's time.
        let (t, y, dim, point_span): (Vec<f64>, Vec<f64>, Option<Dim>, Box<dyn Fn(usize) -> (Span, String)>) = match &call.source {
            TableSource::Inline { times, values } => {
                let (t, tdim) = self.list(times, "a table's times")?;
                if tdim.is_some_and(|d| d != Dim::TIME) {
                    return Err(self.dim_error(&times.span, "a table's times", Dim::TIME, tdim));
                }
                let (y, dim) = self.list(values, "a table's values")?;
                if t.len() != y.len() {
                    return Err(ExprError::new(
                        ErrorKind::Syntax,
                        values.span.clone(),
                        format!("a table needs one value per time: {} times but {} values", t.len(), y.len()),
                    ));
                }
                let spans: Vec<Span> = times.items.iter().map(|x| x.span.clone()).collect();
                (t, y, dim, Box::new(move |i| (spans[i.min(spans.len() - 1)].clone(), String::new())))
            }
            TableSource::File { path, span: path_span } => {
                let column = match &call.column {
                    None => 2,
                    Some(c) => {
                        let v = self.constant(c, "a table's column")?.value;
                        if v.fract() != 0.0 || v < 2.0 || v > 1000.0 {
                            return Err(ExprError::new(
                                ErrorKind::Syntax,
                                c.span.clone(),
                                format!("`column` is the number of the value column, 2 or more (column 1 holds the times), not {v}"),
                            ));
                        }
                        v as usize
                    }
                };
                let (t, y, dim, lines) = self.read_table_file(path, path_span, column)?;
                let path = path.clone();
                let path_span = path_span.clone();
                (t, y, dim, Box::new(move |i| (path_span.clone(), format!("{path}:{}: ", lines[i.min(lines.len() - 1)]))))
            }
        };
        let table = Table::new(t, y, period, call.interp).map_err(|e| {
            let (at_span, prefix) = match &e {
                TableError::NotIncreasing { index, .. } | TableError::NonFinite { index } => point_span(*index),
                TableError::LongerThanPeriod { .. } | TableError::OpenPeriod { .. } => {
                    (call.period.as_ref().map_or_else(|| span.clone(), |p| p.span.clone()), String::new())
                }
                TableError::TooFew { .. } => (span.clone(), String::new()),
            };
            ExprError::new(ErrorKind::Syntax, at_span, format!("{prefix}{e}"))
        })?;
        let node = match at {
            Some(t) => self.finite(table.eval(t), span)?,
            None => TNode::Table(Arc::new(table)),
        };
        Ok(Low { node, dim })
    }

    fn dim_error(&self, span: &Span, what: &str, expected: Dim, found: Option<Dim>) -> ExprError {
        ExprError::new(
            ErrorKind::DimensionMismatch,
            span.clone(),
            format!("{what} must be {}, but `{}` is {}", describe(Some(expected)), self.text(span), describe(found)),
        )
    }

    /// A subexpression that must not depend on `t`.
    fn constant(&mut self, n: &Node, what: &str) -> Result<Quantity, ExprError> {
        let low = self.lower_node(n)?;
        match low.node.as_const() {
            Some(value) => Ok(Quantity { value, dim: low.dim }),
            None => Err(ExprError::new(ErrorKind::Syntax, n.span.clone(), format!("{what} must not depend on `t`"))),
        }
    }

    /// A list's values in internal units and their common dimension. A unit after the list
    /// applies to every entry, which must then be plain numbers.
    fn list(&mut self, l: &List, what: &str) -> Result<(Vec<f64>, Option<Dim>), ExprError> {
        let mut out = Vec::with_capacity(l.items.len());
        let mut dim: Option<Dim> = l.unit.as_ref().map(|u| u.2);
        let mut first_dim: Option<(Dim, Span)> = None;
        for x in &l.items {
            let q = self.constant(x, &format!("each of {what}"))?;
            match (&l.unit, q.dim) {
                (Some((_, factor, _)), None) => out.push(q.value * factor),
                (Some((unit, _, _)), Some(_)) => {
                    return Err(ExprError::new(
                        ErrorKind::DimensionMismatch,
                        x.span.clone(),
                        format!("the list's unit `{unit}` applies to every entry, so `{}` must be a plain number", self.text(&x.span)),
                    ))
                }
                (None, Some(d)) => {
                    match &first_dim {
                        Some((d0, s0)) if *d0 != d => {
                            return Err(ExprError::new(
                                ErrorKind::DimensionMismatch,
                                x.span.clone(),
                                format!(
                                    "{what} mix units: `{}` is {}, `{}` {}",
                                    self.text(s0),
                                    describe(Some(*d0)),
                                    self.text(&x.span),
                                    describe(Some(d))
                                ),
                            ))
                        }
                        Some(_) => {}
                        None => first_dim = Some((d, x.span.clone())),
                    }
                    dim = Some(d);
                    out.push(q.value);
                }
                (None, None) => out.push(q.value),
            }
        }
        Ok((out, dim))
    }

    /// Read a CSV table: times from column 1 and values from `column`, converted by the units
    /// of a `t [ms], Q [ml/s]` header. Returns the points, the values' dimension and each
    /// point's line.
    fn read_table_file(&self, path: &str, span: &Span, column: usize) -> Result<(Vec<f64>, Vec<f64>, Option<Dim>, Vec<usize>), ExprError> {
        let full = match self.base_dir {
            Some(dir) => dir.join(path),
            None => Path::new(path).to_path_buf(),
        };
        let at = |line: usize, col: usize, message: String| {
            ExprError::new(ErrorKind::Syntax, span.clone(), format!("{path}:{line}:{col}: {message}"))
        };
        let csv = read_csv(&full).map_err(|e| match e {
            CsvError::Io(e) => {
                ExprError::new(ErrorKind::UnknownName, span.clone(), format!("cannot read the table `{path}` ({}): {e}", full.display()))
            }
            CsvError::Parse(line, col, m) => at(line, col, m),
        })?;
        let Some((_, first)) = csv.rows.first() else {
            return Err(at(1, 1, "the file holds no rows of numbers".to_string()));
        };
        if first.len() < column {
            return Err(at(csv.rows[0].0, 1, format!("expected at least {column} columns (time, then values), found {}", first.len())));
        }
        let unit = |i: usize, expected: Option<Dim>| -> Result<(f64, Option<Dim>), ExprError> {
            match csv.units.get(i).and_then(|u| u.as_ref()) {
                None => Ok((1.0, None)),
                Some(u) => {
                    let (factor, dim) = crate::unit_factor(u).map_err(|e| at(1, 1, format!("unit `{u}` in the header: {}", e.message)))?;
                    if expected.is_some_and(|d| d != dim) {
                        return Err(at(1, 1, format!("the time column's unit `{u}` is {}, not a time", describe(Some(dim)))));
                    }
                    Ok((factor, Some(dim)))
                }
            }
        };
        let (tf, _) = unit(0, Some(Dim::TIME))?;
        let (yf, dim) = unit(column - 1, None)?;
        let t = csv.rows.iter().map(|(_, r)| r[0] * tf).collect();
        let y = csv.rows.iter().map(|(_, r)| r[column - 1] * yf).collect();
        Ok((t, y, dim, csv.rows.iter().map(|(l, _)| *l).collect()))
    }

    fn lookup_name(&mut self, name: &str, span: &Span) -> Result<Low, ExprError> {
        let Some(q) = (self.lookup)(name) else {
            let message = if name == "t" {
                "unknown name `t`: time is not available here, the value must be a constant".to_string()
            } else {
                format!("unknown name `{name}`")
            };
            return Err(ExprError::new(ErrorKind::UnknownName, span.clone(), message));
        };
        let node = self.finite(q.value, span)?;
        Ok(Low { node, dim: q.dim })
    }

    /// Combine the dimensions of two operands that must agree (`+`, `-`, `min`, `max`): a bare
    /// number takes the dimension of the other side.
    fn same_dim(
        &self,
        a: Option<Dim>,
        b: Option<Dim>,
        span: &Span,
        what: impl FnOnce(String, String) -> String,
    ) -> Result<Option<Dim>, ExprError> {
        match (a, b) {
            (None, x) | (x, None) => Ok(x),
            (Some(x), Some(y)) if x == y => Ok(Some(x)),
            _ => Err(ExprError::new(
                ErrorKind::DimensionMismatch,
                span.clone(),
                format!("{} in `{}`", what(describe(a), describe(b)), self.text(span)),
            )),
        }
    }

    fn lower_sum(&mut self, first: &Node, rest: &[(BinOp, Node)]) -> Result<Low, ExprError> {
        let head = self.lower_node(first)?;
        let mut dim = head.dim;
        // Constants fold into one term; in evaluation everything is constant and the sum is
        // computed strictly left to right.
        let mut konst: Option<f64> = None;
        let mut terms: Vec<(bool, TNode)> = Vec::new();
        match head.node {
            TNode::Const(c) => konst = Some(c),
            other => terms.push((false, other)),
        }
        for (op, item) in rest {
            let x = self.lower_node(item)?;
            let span = first.span.start..item.span.end;
            let sub = *op == BinOp::Sub;
            dim = self.same_dim(dim, x.dim, &span, |a, b| {
                if sub {
                    format!("cannot subtract {b} from {a}")
                } else {
                    format!("cannot add {a} and {b}")
                }
            })?;
            match x.node {
                TNode::Const(c) => {
                    let v = match konst {
                        None if sub => -c,
                        None => c,
                        Some(k) if sub => k - c,
                        Some(k) => k + c,
                    };
                    self.finite(v, &span)?;
                    konst = Some(v);
                }
                other => terms.push((sub, other)),
            }
        }
        let node = if terms.is_empty() {
            TNode::Const(konst.expect("a sum has terms"))
        } else {
            if let Some(k) = konst {
                terms.insert(0, (false, TNode::Const(k)));
            }
            // The first term must be added: rewrite `-x + ...` as `0 - x + ...`.
            if terms[0].0 {
                terms.insert(0, (false, TNode::Const(0.0)));
            }
            TNode::Sum(terms.into_boxed_slice())
        };
        Ok(Low { node, dim })
    }

    fn lower_product(&mut self, first: &Node, rest: &[(BinOp, Node)]) -> Result<Low, ExprError> {
        let head = self.lower_node(first)?;
        let mut dim = head.dim;
        let mut konst: Option<f64> = None;
        let mut factors: Vec<(bool, TNode)> = Vec::new();
        match head.node {
            TNode::Const(c) => konst = Some(c),
            other => factors.push((false, other)),
        }
        for (op, item) in rest {
            let x = self.lower_node(item)?;
            let span = first.span.start..item.span.end;
            let div = *op == BinOp::Div;
            // A bare number counts as dimensionless here; the product has a dimension as soon
            // as one factor has one.
            dim = match (dim, x.dim) {
                (None, None) => None,
                (a, b) => {
                    let a = a.unwrap_or(Dim::DIMENSIONLESS);
                    let b = b.unwrap_or(Dim::DIMENSIONLESS);
                    let d = if div { a.checked_div(b) } else { a.checked_mul(b) };
                    Some(d.ok_or_else(|| self.dim_overflow(&span))?)
                }
            };
            match x.node {
                TNode::Const(c) => {
                    if div && c == 0.0 {
                        return Err(ExprError::new(
                            ErrorKind::DivisionByZero,
                            item.span.clone(),
                            format!("division by zero: `{}` is 0", self.text(&item.span)),
                        ));
                    }
                    let v = match konst {
                        None if div => 1.0 / c,
                        None => c,
                        Some(k) if div => k / c,
                        Some(k) => k * c,
                    };
                    self.finite(v, &span)?;
                    konst = Some(v);
                }
                other => factors.push((div, other)),
            }
        }
        let node = if factors.is_empty() {
            TNode::Const(konst.expect("a product has factors"))
        } else {
            if let Some(k) = konst {
                if k != 1.0 {
                    factors.insert(0, (false, TNode::Const(k)));
                }
            }
            if factors[0].0 {
                factors.insert(0, (false, TNode::Const(1.0)));
            }
            if factors.len() == 1 {
                factors.pop().unwrap().1
            } else {
                TNode::Prod(factors.into_boxed_slice())
            }
        };
        Ok(Low { node, dim })
    }

    /// `b^e`; also `pow(b, e)`.
    fn power(&self, b: Low, e: Low, exp_span: &Span, span: &Span) -> Result<Low, ExprError> {
        self.require_dimensionless(e.dim, exp_span, "an exponent")?;
        let dim = match b.dim {
            None => None,
            Some(d) if d.is_dimensionless() => Some(d),
            Some(d) => {
                let Some(p) = e.node.as_const() else {
                    return Err(ExprError::new(
                        ErrorKind::DimensionMismatch,
                        exp_span.clone(),
                        format!("the exponent of a quantity with units ({}) must not depend on `t`", describe(b.dim)),
                    ));
                };
                let scaled = d.checked_powf(p).ok_or_else(|| {
                    ExprError::new(
                        ErrorKind::DimensionMismatch,
                        span.clone(),
                        format!(
                            "`{}` would have units {d} to the power {p}, which is not a whole \
                             power of the base units",
                            self.text(span)
                        ),
                    )
                })?;
                Some(scaled)
            }
        };
        let node = match (b.node.as_const(), e.node.as_const()) {
            (Some(x), Some(y)) => self.finite(pow(x, y), span)?,
            (_, Some(y)) => match small_int(y) {
                Some(1) => b.node,
                Some(n) => TNode::Powi(Box::new(b.node), n),
                None => TNode::Pow(Box::new(b.node), Box::new(TNode::Const(y))),
            },
            _ => TNode::Pow(Box::new(b.node), Box::new(e.node)),
        };
        Ok(Low { node, dim })
    }

    fn lower_call(&mut self, func: Func, args: &[Node], span: &Span) -> Result<Low, ExprError> {
        let name = func.name();
        match func {
            Func::Sin | Func::Cos | Func::Tan | Func::Exp | Func::Log => {
                let x = self.lower_node(&args[0])?;
                self.require_dimensionless(x.dim, &args[0].span, &format!("the argument of `{name}`"))?;
                let f = match func {
                    Func::Sin => F1::Sin,
                    Func::Cos => F1::Cos,
                    Func::Tan => F1::Tan,
                    Func::Exp => F1::Exp,
                    _ => F1::Log,
                };
                // The result is a pure number, not "dimensionless": in `10*sin(2*pi*t/T) +
                // 5 ml/s` the 10 is a bare number taken in ml/s, as it would be without the sine.
                self.apply1(f, x.node, None, span)
            }
            Func::Sqrt => {
                let x = self.lower_node(&args[0])?;
                let dim = match x.dim {
                    None => None,
                    Some(d) => Some(d.checked_powf(0.5).ok_or_else(|| {
                        ExprError::new(
                            ErrorKind::DimensionMismatch,
                            span.clone(),
                            format!("the square root of {} is not a whole power of the base units", describe(x.dim)),
                        )
                    })?),
                };
                self.apply1(F1::Sqrt, x.node, dim, span)
            }
            Func::Abs => {
                let x = self.lower_node(&args[0])?;
                self.apply1(F1::Abs, x.node, x.dim, span)
            }
            Func::Min | Func::Max => {
                let a = self.lower_node(&args[0])?;
                let b = self.lower_node(&args[1])?;
                let dim = self.same_dim(a.dim, b.dim, span, |x, y| format!("`{name}` of {x} and {y} compares different dimensions"))?;
                let is_min = func == Func::Min;
                let node = match (a.node.as_const(), b.node.as_const()) {
                    (Some(x), Some(y)) => TNode::Const(if is_min { x.min(y) } else { x.max(y) }),
                    _ if is_min => TNode::Min(Box::new(a.node), Box::new(b.node)),
                    _ => TNode::Max(Box::new(a.node), Box::new(b.node)),
                };
                Ok(Low { node, dim })
            }
            Func::Pow => {
                let b = self.lower_node(&args[0])?;
                let e = self.lower_node(&args[1])?;
                self.power(b, e, &args[1].span, span)
            }
        }
    }

    fn apply1(&self, f: F1, x: TNode, dim: Option<Dim>, span: &Span) -> Result<Low, ExprError> {
        let node = match x.as_const() {
            Some(c) => self.finite(f.apply(c), span)?,
            None => TNode::F1(f, Box::new(x)),
        };
        Ok(Low { node, dim })
    }
}

/// A compiled function of time: the value of an expression in internal units at time `t`.
///
/// Everything but `t` was folded into constants when it was compiled, so a call is a handful of
/// floating-point operations with no allocation and no name lookups. A value that becomes
/// infinite or NaN at some `t` (`1/(t-1)` at `t = 1`) is returned as such: checking is left to
/// the caller, whose solver notices anyway.
#[derive(Clone, Debug, PartialEq)]
pub struct TimeFn {
    pub(crate) root: TNode,
}

impl TimeFn {
    /// The value at time `t` (s).
    #[inline]
    pub fn eval(&self, t: f64) -> f64 {
        self.root.eval(t)
    }

    /// A function that is `v` at all times.
    pub fn constant(v: f64) -> TimeFn {
        TimeFn { root: TNode::Const(v) }
    }

    /// The value, if it does not depend on time.
    pub fn as_constant(&self) -> Option<f64> {
        self.root.as_const()
    }
}
