//! The expression and unit language of circuitc parameter values.
//!
//! Every parameter value in a circuit file is an expression, written as a YAML number or string:
//!
//! ```text
//! R:      0.8                        a bare number: taken in the internal unit (mmHg*s/ml)
//! R:      103.4 dyn*s/cm^5           a number with a unit, converted to mmHg*s/ml
//! C:      0.00061 ml/(dyn/cm^2)      parenthesised units
//! Tmax:   0.269*T                    arithmetic on other parameters
//! HR:     60/T
//! Q:      10*sin(2*pi*t/T) + 5 ml/s  a function of the time variable `t`
//! A:      (Emax - Emin)/2
//! RV.E:   LV.Emax * 50 %             dotted names refer to other elements' parameters
//! ```
//!
//! # Syntax
//!
//! - Numbers: `2`, `0.8`, `.5`, `1e-6`, `2.5E3`.
//! - Names: `[A-Za-z_][A-Za-z0-9_]*`, and dotted paths such as `RV.Emax`, which are one name.
//!   `pi` is the constant π and `t` is the time variable.
//! - Operators, loosest first: `+ -`, then `* /`, then unary `-`, then `^`. `^` is
//!   right-associative and binds tighter than unary minus, as in mathematics: `2^3^2` is 512
//!   and `-2^2` is -4. Parentheses group.
//! - Functions: `sin cos tan exp log sqrt abs` (one argument; `log` is natural),
//!   `min max pow` (two arguments) and `table(...)` (below).
//! - Units follow a **number literal**, with or without a space: `800 ms`, `5cm^2`,
//!   `1.06 g/cm^3`, `0.5/s`, `2 /(mmHg*s)`. A unit is names from the table below joined by `*`
//!   and `/`, each with an optional integer power (`cm^-2`), with parentheses to group. A unit
//!   binds to its number, so `100 ml / 2 s` is 50 ml/s, and `0.8 mmHg/ml * T` multiplies the
//!   quantity 0.8 mmHg/ml by the parameter `T`. Unit names are reserved: `2*L` is an error
//!   ("expected a number before the unit `L`"), never a parameter named `L`.
//!
//! # Tables
//!
//! `table(...)` is a tabulated function of the time `t` (a measured inflow, an activation
//! curve), usable wherever a value may depend on `t`:
//!
//! ```text
//! Q: table([0, 0.1, 0.3] s, [0, 50, 0] ml/s, period = T)      inline: times, then values
//! Q: table([0, 100, 300] ms, [0, 3, 0] l/min)                  units after each list
//! Q: table("inflow.csv", period = T, interp = spline)           a CSV file
//! Q: table("mri.csv", column = 3, period = T) * 80 %            the third column, scaled
//! ```
//!
//! - Data: two lists of the same length, times then values (each entry an expression without
//!   `t`; a unit after a list applies to all its entries, which are then plain numbers), or a
//!   file in quotes, read relative to the file the expression was written in. A CSV file holds
//!   one point per row (comma, semicolon, tab or space separated; `#` starts a comment; blank
//!   lines are skipped), the time in column 1 and the value in column 2 or `column = N`. An
//!   optional first row names the columns with units in brackets, `time [ms], Q [ml/s]`; without
//!   it times are in s and values plain numbers (taken in the internal unit).
//! - `period = P`: the table repeats with period P. Its times must lie within one period; a last
//!   point exactly one period after the first must repeat the first value (it is then dropped),
//!   and between the last point and the next period's first the curve closes the loop. Without
//!   a period the first and last values hold beyond the ends.
//! - `interp = linear` (default) joins the points by straight lines; `interp = spline` by a cubic
//!   spline, periodic with a period (smooth across the wrap), natural (zero curvature at the
//!   ends) without one. Its error on smooth data falls as the fourth power of the spacing.
//! - Times must be strictly increasing; a repeated or decreasing time, lists of different
//!   lengths, an unreadable file, a bad row (reported as `file.csv:LINE:COLUMN`) or points that
//!   span more than the period are errors at the offending entry, list, file name or period.
//!
//! # Units and dimensions
//!
//! circuitc computes in one internal system: pressure in mmHg, volume in ml, time in s, so
//! length in cm and mass in mmHg*cm*s^2 (= 1333.22 g). Every unit converts to it on parsing (see
//! [`known_units`]); a [`Quantity`] is a value in internal units with its [`Dim`].
//!
//! A number written without a unit has **no** dimension (`dim: None`): it is taken in the
//! internal unit of whatever the parameter expects, so `R: 0.8` means 0.8 mmHg*s/ml. In
//! arithmetic a bare number adopts the dimension of what it is added to (`0.8 s + 1` is 1.8 s)
//! and counts as dimensionless in products. Adding two quantities that both have dimensions
//! requires the same dimension (`0.8 s + 1 ml` is an error). The arguments of
//! `sin cos tan exp log` and every exponent must be dimensionless; their results are bare
//! numbers again, so `10*sin(2*pi*t/T) + 5 ml/s` is a flow. `x^n` scales the unit exponents of
//! `x` by `n`, which must give whole powers (`(4 cm^2)^0.5` is 2 cm).
//!
//! # Use
//!
//! ```
//! use circuitc_expr::{parse, Dim, Quantity};
//!
//! let e = parse("0.269*T").unwrap();
//! assert_eq!(e.names()[0].0, "T");
//! let q = e
//!     .eval(&mut |name| (name == "T").then(|| Quantity::with_dim(0.8, Dim::TIME)))
//!     .unwrap();
//! assert!((q.value - 0.2152).abs() < 1e-12);
//! assert_eq!(q.dim, Some(Dim::TIME));
//!
//! let q = parse("103.4 dyn*s/cm^5").unwrap().eval(&mut |_| None).unwrap();
//! assert_eq!(q.dim, Some(Dim::RESISTANCE));
//! assert_eq!(Dim::RESISTANCE.to_string(), "mmHg*s/ml");
//!
//! // A function of time for an ODE right-hand side: `T` is folded in once.
//! let e = parse("10*sin(2*pi*t/T)").unwrap();
//! let (f, dim) = e
//!     .compile_time_fn(&mut |name| (name == "T").then(|| Quantity::with_dim(0.8, Dim::TIME)))
//!     .unwrap();
//! assert!((f.eval(0.2) - 10.0).abs() < 1e-12);
//! assert_eq!(dim, None);
//! ```
//!
//! # Errors and limits
//!
//! Every [`ExprError`] carries the byte span of the offending source and says in plain words
//! what was expected. Sources longer than 10,000 bytes, or nesting parentheses deeper than 64,
//! are rejected as [`ErrorKind::TooComplex`] before parsing, so hostile input cannot exhaust the
//! stack.

#![warn(missing_docs)]

mod ast;
mod dim;
mod error;
mod eval;
mod function;
mod parser;
mod stack;
mod table;
mod units;

use std::fmt;

pub use dim::{Dim, Quantity};
pub use error::{ErrorKind, ExprError, Span};
pub use eval::TimeFn;
pub use function::{Function, FunctionBuilder, MAX_LOCALS, MAX_VARIABLES};
pub use parser::{MAX_NESTING, MAX_SOURCE_LEN};
pub use table::table_file_reads;
pub use units::{find_unit, known_units, UnitDef, MMHG_IN_DYN_PER_CM2, MMHG_IN_PA};

use ast::{Node, NodeKind};
use eval::Lowering;
use parser::Rule;

/// The names of the built-in functions, for documentation.
pub fn function_names() -> impl Iterator<Item = &'static str> {
    ast::FUNCS.iter().map(|(_, name, _)| *name).chain(["table"])
}

/// A parsed expression: the syntax tree with the span of every node, and its source.
#[derive(Clone, Debug, PartialEq)]
pub struct Expr {
    src: String,
    root: Node,
}

/// Parse an expression.
pub fn parse(src: &str) -> Result<Expr, ExprError> {
    let main = parser::parse_rule(Rule::expr_main, src)?;
    let expr = main.into_inner().find(|p| p.as_rule() == Rule::expr).expect("expr_main holds an expr");
    let root = ast::build_expr(expr)?;
    Ok(Expr { src: src.to_string(), root })
}

impl Expr {
    /// The source text this expression was parsed from.
    pub fn source(&self) -> &str {
        &self.src
    }

    /// Free identifiers (excluding `pi` and the time variable `t`), with their spans, in order of
    /// appearance; for dependency ordering and cycle detection by the caller. A name used twice
    /// appears twice, with each span.
    pub fn names(&self) -> Vec<(String, Span)> {
        let mut out = Vec::new();
        visit(&self.root, &mut |n| {
            if let NodeKind::Name(name) = &n.kind {
                out.push((name.clone(), n.span.clone()));
            }
        });
        out
    }

    /// Whether the expression refers to the time variable `t`.
    pub fn uses_time(&self) -> bool {
        let mut found = false;
        visit(&self.root, &mut |n| found |= matches!(n.kind, NodeKind::Time));
        found
    }

    /// Evaluate. `lookup` resolves names; `None` gives an [`ErrorKind::UnknownName`] error at
    /// that name's span. `t` is resolved through `lookup("t")` too, so that evaluating a
    /// time-dependent expression as a constant fails cleanly. Division by an exact zero gives
    /// [`ErrorKind::DivisionByZero`] at the divisor's span, and an infinite or NaN intermediate
    /// result [`ErrorKind::NonFinite`] at the span of the operation that produced it.
    pub fn eval(&self, lookup: &mut dyn FnMut(&str) -> Option<Quantity>) -> Result<Quantity, ExprError> {
        let mut lowering = Lowering { lookup, time_is_variable: false, src: &self.src, base_dir: None };
        let (node, dim) = lowering.lower(&self.root)?;
        let value = TimeFn { root: node }.as_constant().expect("an expression without a time variable folds to a constant");
        Ok(Quantity { value, dim })
    }

    /// Fold every name except `t` through `lookup` into constants and return a fast function of
    /// time, giving the value in internal units, together with its dimension. `t` has dimension
    /// time and is never passed to `lookup`. The same errors as [`Expr::eval`] are reported for
    /// everything that does not depend on `t`; in addition, a quantity with units cannot be
    /// raised to a power that depends on `t`.
    pub fn compile_time_fn(&self, lookup: &mut dyn FnMut(&str) -> Option<Quantity>) -> Result<(TimeFn, Option<Dim>), ExprError> {
        self.compile_time_fn_in(lookup, None)
    }

    /// [`Expr::compile_time_fn`], reading the files of `table("...")` relative to `base_dir`
    /// (the directory of the file the expression was written in; `None`: the working directory).
    pub fn compile_time_fn_in(
        &self,
        lookup: &mut dyn FnMut(&str) -> Option<Quantity>,
        base_dir: Option<&std::path::Path>,
    ) -> Result<(TimeFn, Option<Dim>), ExprError> {
        let mut lowering = Lowering { lookup, time_is_variable: true, src: &self.src, base_dir };
        let (root, dim) = lowering.lower(&self.root)?;
        Ok((TimeFn { root }, dim))
    }
}

/// Pre-order walk, in source order.
fn visit(n: &Node, f: &mut dyn FnMut(&Node)) {
    stack::guard(|| visit_inner(n, f))
}

fn visit_inner(n: &Node, f: &mut dyn FnMut(&Node)) {
    f(n);
    match &n.kind {
        NodeKind::Number(_) | NodeKind::Name(_) | NodeKind::Pi | NodeKind::Time => {}
        NodeKind::Neg(x) => visit(x, f),
        NodeKind::Chain { first, rest } => {
            visit(first, f);
            for (_, x) in rest {
                visit(x, f);
            }
        }
        NodeKind::Pow(a, b) => {
            visit(a, f);
            visit(b, f);
        }
        NodeKind::Call(_, args) => {
            for a in args {
                visit(a, f);
            }
        }
        NodeKind::Table(call) => {
            if let ast::TableSource::Inline { times, values } = &call.source {
                for x in times.items.iter().chain(&values.items) {
                    visit(x, f);
                }
            }
            for x in [&call.column, &call.period].into_iter().flatten() {
                visit(x, f);
            }
        }
    }
}

impl fmt::Display for Expr {
    /// A canonical form of the expression, with only the parentheses it needs and normalised
    /// spacing: `(Emax-Emin) /2` prints as `(Emax - Emin)/2`. It parses back to the same tree
    /// (up to spans).
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        ast::write_node(f, &self.root)
    }
}

/// The factor and dimension of a unit expression such as `mmHg`, `dyn*s/cm^5`, `ml/s` or
/// `1/(mmHg*s)`: one of that unit is `factor` internal units. So a value `x` in internal units
/// is `x / factor` in that unit, and `y` of that unit is `y * factor` internal units. For output
/// and docs.
pub fn unit_factor(unit_expr: &str) -> Result<(f64, Dim), ExprError> {
    let main = parser::parse_rule(Rule::unit_main, unit_expr)?;
    let tail = main.into_inner().find(|p| p.as_rule() == Rule::unit_tail).expect("unit_main holds a unit_tail");
    ast::unit_tail(tail)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The grammar's `unit_name` rule and the unit table must list the same names: the grammar
    /// decides what parses as a unit, the table what it means.
    #[test]
    fn grammar_and_unit_table_agree() {
        let grammar = include_str!("../../../grammar/expr.pest");
        let start = grammar.find("unit_name = @{").expect("unit_name rule");
        let body = &grammar[start..];
        let body = &body[..body.find("~ !(").expect("end of the name list")];
        let mut in_grammar: Vec<&str> = body.split('"').skip(1).step_by(2).collect();
        let mut in_table: Vec<&str> = known_units().iter().map(|u| u.name).collect();
        in_grammar.sort();
        in_table.sort();
        assert_eq!(in_grammar, in_table);
    }
}
