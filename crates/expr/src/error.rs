//! Errors, each with the byte span of the source it is about.

use std::fmt;

use serde::{Deserialize, Serialize};

/// Byte offsets into the expression source string.
pub type Span = std::ops::Range<usize>;

/// What went wrong, for callers that react differently (a caller may, for example, report an
/// `UnknownName` together with the names that are defined).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum ErrorKind {
    /// The text does not follow the grammar, or a function got the wrong number of arguments.
    Syntax,
    /// A name (or function) that the lookup does not know.
    UnknownName,
    /// A unit name that is not in the unit table (only from [`crate::unit_factor`]).
    UnknownUnit,
    /// Quantities of different dimensions added, a dimensionful function argument or exponent,
    /// or a unit exponent that is not an integer.
    DimensionMismatch,
    /// Division by an exact zero.
    DivisionByZero,
    /// A result that is infinite or NaN (`log(0)`, `sqrt(-1)`, `1e400`).
    NonFinite,
    /// Input beyond the limits that protect against hostile input (size, nesting depth).
    TooComplex,
}

/// An error in an expression.
///
/// `message` is a complete sentence fragment for the user ("expected a number, a name or `(`,
/// found end of input"); `expected`, when present, repeats in plain words what would have been
/// valid at `span`, for callers that lay out their own message.
#[derive(Clone, Debug, PartialEq)]
pub struct ExprError {
    /// The bytes of the source the error is about.
    pub span: Span,
    /// What went wrong, for the user.
    pub message: String,
    /// What would have been valid at `span`, in plain words.
    pub expected: Option<String>,
    /// The class of error.
    pub kind: ErrorKind,
}

impl ExprError {
    /// An error of `kind` at `span`, without an `expected` text.
    pub fn new(kind: ErrorKind, span: Span, message: impl Into<String>) -> ExprError {
        ExprError { span, message: message.into(), expected: None, kind }
    }

    /// Shift the span by `offset` bytes: for callers whose expression is a slice of a larger
    /// text (a YAML file), so that the span points into that text.
    pub fn offset(mut self, offset: usize) -> ExprError {
        self.span = self.span.start + offset..self.span.end + offset;
        self
    }
}

impl fmt::Display for ExprError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.message)
    }
}

impl std::error::Error for ExprError {}
