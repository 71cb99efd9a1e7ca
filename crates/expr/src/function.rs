//! Compiled functions of several variables with exact derivatives: the laws of user-defined
//! element kinds (a branch flow, each state's derivative) as fast code for an ODE right-hand
//! side and its Jacobian.
//!
//! A [`FunctionBuilder`] takes named inputs of two sorts, *variables* (differentiated: a state,
//! a pressure drop) and *parameters* (constant within one element, not differentiated), then
//! local definitions and outputs as parsed [`Expr`]s. Each is dimension-checked when added,
//! with the same rules and messages as [`Expr::eval`], and errors carry the span of the
//! offending source. The result, a [`Function`], evaluates every output, or every output with
//! its gradient over the variables by forward-mode dual numbers: exact derivatives (to
//! rounding) without building derivative trees.
//!
//! Arithmetic is done in the order written, left to right, without reordering or folding
//! constants into one another, so a law written as in a hand-coded element gives the same
//! numbers to the last bit. Derivatives of the non-smooth functions are one-sided, with fixed
//! rules at ties: `max(a, b)` is `a` (value and derivative) when `a >= b`, else `b`; `min(a, b)`
//! is `a` when `a <= b`, else `b`; `abs'(0) = 0`. So `max(Amin, A)` has derivative 0 where the
//! two meet, and `max(dP, 0)` has derivative 1 at `dP = 0`.
//!
//! ```
//! use circuitc_expr::{parse, Dim, FunctionBuilder};
//!
//! let mut b = FunctionBuilder::new();
//! b.variable("dP", Some(Dim::PRESSURE)).unwrap();
//! b.parameter("R", Some(Dim::RESISTANCE)).unwrap();
//! b.parameter("K", Some(Dim::new(1, -7, 0))).unwrap();
//! let q = parse("2*dP/(R + sqrt(R^2 + 4*K*abs(dP)))").unwrap();
//! assert_eq!(b.output(&q).unwrap(), Some(Dim::FLOW));
//! let f = b.finish();
//! let (mut out, mut jac) = ([0.0], [0.0]);
//! f.eval_gradient(&[0.05, 0.002], &[1.8], &mut out, &mut jac);
//! // dP = R q + K q^2 at q = 20 ml/s, and dq/ddP = 1 / (R + 2 K q).
//! let (r, k) = (0.05, 0.002);
//! assert!((out[0] - 20.0).abs() < 1e-12);
//! assert!((jac[0] - 1.0 / (r + 2.0 * k * 20.0)).abs() < 1e-12);
//! ```

use crate::ast::{BinOp, Func, Node, NodeKind};
use crate::dim::{describe, Dim};
use crate::error::{ErrorKind, ExprError, Span};
use crate::Expr;

/// Most variables (differentiated inputs) a function may have.
pub const MAX_VARIABLES: usize = 8;
/// Most local definitions a function may have.
pub const MAX_LOCALS: usize = 32;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Slot {
    Var(usize),
    Param(usize),
    Local(usize),
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum F1 {
    Sin,
    Cos,
    Tan,
    Exp,
    Log,
    Sqrt,
    Abs,
}

/// Compiled code: the syntax tree with names resolved to slots.
#[derive(Clone, Debug, PartialEq)]
enum Code {
    Const(f64),
    Load(Slot),
    Neg(Box<Code>),
    /// Terms with a "subtract" flag, added left to right from the first.
    Sum(Box<Code>, Box<[(bool, Code)]>),
    /// Factors with a "divide" flag, multiplied left to right from the first.
    Prod(Box<Code>, Box<[(bool, Code)]>),
    Powi(Box<Code>, i32),
    Pow(Box<Code>, Box<Code>),
    F1(F1, Box<Code>),
    Min(Box<Code>, Box<Code>),
    Max(Box<Code>, Box<Code>),
}

/// A value with its gradient over the variables.
#[derive(Clone, Copy)]
struct Dual {
    v: f64,
    g: [f64; MAX_VARIABLES],
}

impl Dual {
    const fn constant(v: f64) -> Dual {
        Dual { v, g: [0.0; MAX_VARIABLES] }
    }
}

/// `x^n` for a small integer exponent, `powf` otherwise, as in [`crate::TimeFn`].
fn small_int(y: f64) -> Option<i32> {
    (y.fract() == 0.0 && y.abs() <= 16.0).then_some(y as i32)
}

struct Ctx<'a> {
    params: &'a [f64],
    vars: &'a [f64],
    locals: &'a [f64],
}

struct DualCtx<'a> {
    n: usize,
    params: &'a [f64],
    vars: &'a [f64],
    locals: &'a [Dual],
}

impl Code {
    fn eval(&self, c: &Ctx) -> f64 {
        match self {
            Code::Const(v) => *v,
            Code::Load(Slot::Var(i)) => c.vars[*i],
            Code::Load(Slot::Param(i)) => c.params[*i],
            Code::Load(Slot::Local(i)) => c.locals[*i],
            Code::Neg(x) => -x.eval(c),
            Code::Sum(first, rest) => {
                let mut acc = first.eval(c);
                for (sub, x) in rest.iter() {
                    let v = x.eval(c);
                    if *sub {
                        acc -= v
                    } else {
                        acc += v
                    }
                }
                acc
            }
            Code::Prod(first, rest) => {
                let mut acc = first.eval(c);
                for (div, x) in rest.iter() {
                    let v = x.eval(c);
                    if *div {
                        acc /= v
                    } else {
                        acc *= v
                    }
                }
                acc
            }
            Code::Powi(x, n) => x.eval(c).powi(*n),
            Code::Pow(x, y) => {
                let y = y.eval(c);
                match small_int(y) {
                    Some(n) => x.eval(c).powi(n),
                    None => x.eval(c).powf(y),
                }
            }
            Code::F1(f, x) => {
                let x = x.eval(c);
                match f {
                    F1::Sin => x.sin(),
                    F1::Cos => x.cos(),
                    F1::Tan => x.tan(),
                    F1::Exp => x.exp(),
                    F1::Log => x.ln(),
                    F1::Sqrt => x.sqrt(),
                    F1::Abs => x.abs(),
                }
            }
            Code::Min(a, b) => {
                let (a, b) = (a.eval(c), b.eval(c));
                if a <= b {
                    a
                } else {
                    b
                }
            }
            Code::Max(a, b) => {
                let (a, b) = (a.eval(c), b.eval(c));
                if a >= b {
                    a
                } else {
                    b
                }
            }
        }
    }

    /// Value and gradient. The values are computed exactly as [`Code::eval`] computes them.
    fn dual(&self, c: &DualCtx) -> Dual {
        let n = c.n;
        match self {
            Code::Const(v) => Dual::constant(*v),
            Code::Load(Slot::Var(i)) => {
                let mut d = Dual::constant(c.vars[*i]);
                d.g[*i] = 1.0;
                d
            }
            Code::Load(Slot::Param(i)) => Dual::constant(c.params[*i]),
            Code::Load(Slot::Local(i)) => c.locals[*i],
            Code::Neg(x) => {
                let mut d = x.dual(c);
                d.v = -d.v;
                for g in &mut d.g[..n] {
                    *g = -*g;
                }
                d
            }
            Code::Sum(first, rest) => {
                let mut acc = first.dual(c);
                for (sub, x) in rest.iter() {
                    let d = x.dual(c);
                    if *sub {
                        acc.v -= d.v;
                        for j in 0..n {
                            acc.g[j] -= d.g[j];
                        }
                    } else {
                        acc.v += d.v;
                        for j in 0..n {
                            acc.g[j] += d.g[j];
                        }
                    }
                }
                acc
            }
            Code::Prod(first, rest) => {
                let mut acc = first.dual(c);
                for (div, x) in rest.iter() {
                    let d = x.dual(c);
                    if *div {
                        // (a/b)' = (a' - (a/b) b') / b
                        let v = acc.v / d.v;
                        for j in 0..n {
                            acc.g[j] = (acc.g[j] - v * d.g[j]) / d.v;
                        }
                        acc.v = v;
                    } else {
                        for j in 0..n {
                            acc.g[j] = acc.g[j] * d.v + acc.v * d.g[j];
                        }
                        acc.v *= d.v;
                    }
                }
                acc
            }
            Code::Powi(x, p) => {
                let d = x.dual(c);
                let slope = if *p == 0 { 0.0 } else { *p as f64 * d.v.powi(*p - 1) };
                chain(d.v.powi(*p), slope, &d, n)
            }
            Code::Pow(x, y) => {
                let (b, e) = (x.dual(c), y.dual(c));
                let v = match small_int(e.v) {
                    Some(p) => b.v.powi(p),
                    None => b.v.powf(e.v),
                };
                let mut out = Dual::constant(v);
                // d(b^e) = e b^(e-1) db + ln(b) b^e de; the second term only where e varies,
                // so that a negative base with a constant exponent stays finite.
                let base_slope = if e.v == 0.0 { 0.0 } else { e.v * b.v.powf(e.v - 1.0) };
                let exp_varies = e.g[..n].iter().any(|&g| g != 0.0);
                let exp_slope = if exp_varies { b.v.ln() * v } else { 0.0 };
                for j in 0..n {
                    out.g[j] = base_slope * b.g[j] + if exp_varies { exp_slope * e.g[j] } else { 0.0 };
                }
                out
            }
            Code::F1(f, x) => {
                let d = x.dual(c);
                let (v, slope) = match f {
                    F1::Sin => (d.v.sin(), d.v.cos()),
                    F1::Cos => (d.v.cos(), -d.v.sin()),
                    F1::Tan => {
                        let t = d.v.tan();
                        (t, 1.0 + t * t)
                    }
                    F1::Exp => {
                        let e = d.v.exp();
                        (e, e)
                    }
                    F1::Log => (d.v.ln(), 1.0 / d.v),
                    F1::Sqrt => {
                        let s = d.v.sqrt();
                        (s, 0.5 / s)
                    }
                    F1::Abs => (
                        d.v.abs(),
                        if d.v > 0.0 {
                            1.0
                        } else if d.v < 0.0 {
                            -1.0
                        } else {
                            0.0
                        },
                    ),
                };
                chain(v, slope, &d, n)
            }
            Code::Min(a, b) => {
                let (a, b) = (a.dual(c), b.dual(c));
                if a.v <= b.v {
                    a
                } else {
                    b
                }
            }
            Code::Max(a, b) => {
                let (a, b) = (a.dual(c), b.dual(c));
                if a.v >= b.v {
                    a
                } else {
                    b
                }
            }
        }
    }

    /// Whether the code reads anything but constants.
    fn is_constant(&self) -> bool {
        match self {
            Code::Const(_) => true,
            Code::Load(_) => false,
            Code::Neg(x) | Code::Powi(x, _) | Code::F1(_, x) => x.is_constant(),
            Code::Sum(a, rest) | Code::Prod(a, rest) => a.is_constant() && rest.iter().all(|(_, x)| x.is_constant()),
            Code::Pow(a, b) | Code::Min(a, b) | Code::Max(a, b) => a.is_constant() && b.is_constant(),
        }
    }

    /// The variables this code reads, directly or through locals (`local_deps`), as a bit set.
    fn var_deps(&self, local_deps: &[u32]) -> u32 {
        match self {
            Code::Const(_) | Code::Load(Slot::Param(_)) => 0,
            Code::Load(Slot::Var(i)) => 1 << i,
            Code::Load(Slot::Local(i)) => local_deps[*i],
            Code::Neg(x) | Code::Powi(x, _) | Code::F1(_, x) => x.var_deps(local_deps),
            Code::Sum(a, rest) | Code::Prod(a, rest) => {
                rest.iter().fold(a.var_deps(local_deps), |acc, (_, x)| acc | x.var_deps(local_deps))
            }
            Code::Pow(a, b) | Code::Min(a, b) | Code::Max(a, b) => a.var_deps(local_deps) | b.var_deps(local_deps),
        }
    }
}

fn chain(v: f64, slope: f64, d: &Dual, n: usize) -> Dual {
    let mut out = Dual::constant(v);
    for j in 0..n {
        out.g[j] = slope * d.g[j];
    }
    out
}

#[derive(Clone, Debug)]
struct Input {
    name: String,
    slot: Slot,
    dim: Option<Dim>,
}

/// Builds a [`Function`] from inputs, local definitions and outputs; see the module docs.
#[derive(Clone, Debug, Default)]
pub struct FunctionBuilder {
    inputs: Vec<Input>,
    n_vars: usize,
    n_params: usize,
    locals: Vec<Code>,
    local_deps: Vec<u32>,
    outputs: Vec<Code>,
    output_deps: Vec<u32>,
}

/// A compiled function: outputs (and their gradients over the variables) from parameter and
/// variable values in internal units.
#[derive(Clone, Debug, PartialEq)]
pub struct Function {
    n_vars: usize,
    n_params: usize,
    locals: Vec<Code>,
    outputs: Vec<Code>,
    output_deps: Vec<u32>,
}

impl FunctionBuilder {
    /// A builder without inputs, definitions or outputs.
    pub fn new() -> FunctionBuilder {
        FunctionBuilder::default()
    }

    fn add_input(&mut self, name: &str, slot: Slot, dim: Option<Dim>) -> Result<(), String> {
        if self.inputs.iter().any(|i| i.name == name) {
            return Err(format!("`{name}` is defined twice"));
        }
        self.inputs.push(Input { name: name.to_string(), slot, dim });
        Ok(())
    }

    /// A differentiated input; returns its index among the variables. Errors (a repeated
    /// name, more than [`MAX_VARIABLES`]) are messages for the caller to locate.
    pub fn variable(&mut self, name: &str, dim: Option<Dim>) -> Result<usize, String> {
        if self.n_vars == MAX_VARIABLES {
            return Err(format!("more than {MAX_VARIABLES} variables"));
        }
        self.add_input(name, Slot::Var(self.n_vars), dim)?;
        self.n_vars += 1;
        Ok(self.n_vars - 1)
    }

    /// An input that is constant for the function (an element's parameter value); returns its
    /// index among the parameters.
    pub fn parameter(&mut self, name: &str, dim: Option<Dim>) -> Result<usize, String> {
        self.add_input(name, Slot::Param(self.n_params), dim)?;
        self.n_params += 1;
        Ok(self.n_params - 1)
    }

    /// Whether a name is already an input or a definition.
    pub fn is_defined(&self, name: &str) -> bool {
        self.inputs.iter().any(|i| i.name == name)
    }

    /// A local definition `name = expr`, usable by later definitions and outputs. Returns its
    /// dimension. The error's span is in `expr`'s source; a repeated name is reported over the
    /// whole expression (the caller knows where the name itself is).
    pub fn define(&mut self, name: &str, expr: &Expr) -> Result<Option<Dim>, ExprError> {
        if self.locals.len() == MAX_LOCALS {
            return Err(ExprError::new(ErrorKind::TooComplex, 0..expr.source().len(), format!("more than {MAX_LOCALS} definitions")));
        }
        let (code, dim) = self.compile(expr)?;
        let slot = Slot::Local(self.locals.len());
        self.add_input(name, slot, dim).map_err(|m| ExprError::new(ErrorKind::Syntax, 0..expr.source().len(), m))?;
        self.local_deps.push(code.var_deps(&self.local_deps));
        self.locals.push(code);
        Ok(dim)
    }

    /// An output; returns its dimension (`None` for a bare number).
    pub fn output(&mut self, expr: &Expr) -> Result<Option<Dim>, ExprError> {
        let (code, dim) = self.compile(expr)?;
        self.output_deps.push(code.var_deps(&self.local_deps));
        self.outputs.push(code);
        Ok(dim)
    }

    /// Whether output `i` (in the order added) depends on variable `var`, directly or
    /// through definitions.
    pub fn depends_on(&self, output: usize, var: usize) -> bool {
        self.output_deps[output] & (1 << var) != 0
    }

    /// The compiled function, ready to evaluate.
    pub fn finish(self) -> Function {
        Function { n_vars: self.n_vars, n_params: self.n_params, locals: self.locals, outputs: self.outputs, output_deps: self.output_deps }
    }

    fn compile(&self, expr: &Expr) -> Result<(Code, Option<Dim>), ExprError> {
        Compiler { inputs: &self.inputs, src: expr.source() }.node(&expr.root)
    }
}

impl Function {
    /// Number of outputs.
    pub fn outputs(&self) -> usize {
        self.outputs.len()
    }
    /// Number of variables (the inputs it is differentiated by).
    pub fn variables(&self) -> usize {
        self.n_vars
    }
    /// Number of parameters (inputs held constant).
    pub fn parameters(&self) -> usize {
        self.n_params
    }

    /// Whether output `i` depends on variable `var`.
    pub fn depends_on(&self, output: usize, var: usize) -> bool {
        self.output_deps[output] & (1 << var) != 0
    }

    /// Every output at `params` and `vars` (lengths as declared) into `out`.
    pub fn eval(&self, params: &[f64], vars: &[f64], out: &mut [f64]) {
        debug_assert_eq!((params.len(), vars.len(), out.len()), (self.n_params, self.n_vars, self.outputs.len()));
        let mut locals = [0.0; MAX_LOCALS];
        for (i, code) in self.locals.iter().enumerate() {
            locals[i] = code.eval(&Ctx { params, vars, locals: &locals[..i] });
        }
        let ctx = Ctx { params, vars, locals: &locals[..self.locals.len()] };
        for (o, code) in out.iter_mut().zip(&self.outputs) {
            *o = code.eval(&ctx);
        }
    }

    /// Every output into `out` (the same values as [`Function::eval`]) and its gradient into
    /// `jac`, row-major: `jac[i * variables + j]` = d out_i / d vars_j.
    pub fn eval_gradient(&self, params: &[f64], vars: &[f64], out: &mut [f64], jac: &mut [f64]) {
        let n = self.n_vars;
        debug_assert_eq!(jac.len(), self.outputs.len() * n);
        let mut locals = [Dual::constant(0.0); MAX_LOCALS];
        for (i, code) in self.locals.iter().enumerate() {
            locals[i] = code.dual(&DualCtx { n, params, vars, locals: &locals[..i] });
        }
        let ctx = DualCtx { n, params, vars, locals: &locals[..self.locals.len()] };
        for (i, code) in self.outputs.iter().enumerate() {
            let d = code.dual(&ctx);
            out[i] = d.v;
            jac[i * n..(i + 1) * n].copy_from_slice(&d.g[..n]);
        }
    }
}

struct Compiler<'a> {
    inputs: &'a [Input],
    src: &'a str,
}

impl Compiler<'_> {
    fn text(&self, span: &Span) -> String {
        let text = self.src.get(span.clone()).unwrap_or("?");
        if text.len() <= 60 {
            return text.to_string();
        }
        let mut cut = 57;
        while !text.is_char_boundary(cut) {
            cut -= 1;
        }
        format!("{}...", &text[..cut])
    }

    fn mismatch(&self, span: &Span, message: String) -> ExprError {
        ExprError::new(ErrorKind::DimensionMismatch, span.clone(), message)
    }

    fn dimensionless(&self, dim: Option<Dim>, span: &Span, what: &str) -> Result<(), ExprError> {
        match dim {
            Some(d) if !d.is_dimensionless() => {
                Err(self.mismatch(span, format!("{what} must be dimensionless, but `{}` is {}", self.text(span), describe(dim))))
            }
            _ => Ok(()),
        }
    }

    fn same(
        &self,
        a: Option<Dim>,
        b: Option<Dim>,
        span: &Span,
        what: impl FnOnce(String, String) -> String,
    ) -> Result<Option<Dim>, ExprError> {
        match (a, b) {
            (None, x) | (x, None) => Ok(x),
            (Some(x), Some(y)) if x == y => Ok(Some(x)),
            _ => Err(self.mismatch(span, format!("{} in `{}`", what(describe(a), describe(b)), self.text(span)))),
        }
    }

    fn overflow(&self, span: &Span) -> ExprError {
        ExprError::new(ErrorKind::TooComplex, span.clone(), format!("the units of `{}` have exponents beyond 127", self.text(span)))
    }

    fn node(&self, n: &Node) -> Result<(Code, Option<Dim>), ExprError> {
        crate::stack::guard(|| self.node_inner(n))
    }

    fn node_inner(&self, n: &Node) -> Result<(Code, Option<Dim>), ExprError> {
        Ok(match &n.kind {
            NodeKind::Number(num) => (Code::Const(num.value), num.dim),
            NodeKind::Pi => (Code::Const(std::f64::consts::PI), None),
            // Time is an input like any other when the builder declares one named `t`.
            NodeKind::Time => match self.inputs.iter().find(|i| i.name == "t") {
                Some(i) => (Code::Load(i.slot), i.dim),
                None => return Err(self.unknown("t", &n.span)),
            },
            NodeKind::Name(name) => match self.inputs.iter().find(|i| i.name == *name) {
                Some(i) => (Code::Load(i.slot), i.dim),
                None => return Err(self.unknown(name, &n.span)),
            },
            NodeKind::Neg(x) => {
                let (x, d) = self.node(x)?;
                let code = match x {
                    Code::Const(c) => Code::Const(-c),
                    other => Code::Neg(Box::new(other)),
                };
                (code, d)
            }
            NodeKind::Chain { first, rest } => {
                let (head, mut dim) = self.node(first)?;
                let additive = matches!(rest[0].0, BinOp::Add | BinOp::Sub);
                let mut items = Vec::with_capacity(rest.len());
                for (op, item) in rest {
                    let (x, d) = self.node(item)?;
                    let span = first.span.start..item.span.end;
                    let flag = matches!(op, BinOp::Sub | BinOp::Div);
                    dim = if additive {
                        self.same(dim, d, &span, |a, b| {
                            if flag {
                                format!("cannot subtract {b} from {a}")
                            } else {
                                format!("cannot add {a} and {b}")
                            }
                        })?
                    } else {
                        match (dim, d) {
                            (None, None) => None,
                            (a, b) => {
                                let (a, b) = (a.unwrap_or(Dim::DIMENSIONLESS), b.unwrap_or(Dim::DIMENSIONLESS));
                                Some(if flag { a.checked_div(b) } else { a.checked_mul(b) }.ok_or_else(|| self.overflow(&span))?)
                            }
                        }
                    };
                    items.push((flag, x));
                }
                let items = items.into_boxed_slice();
                (if additive { Code::Sum(Box::new(head), items) } else { Code::Prod(Box::new(head), items) }, dim)
            }
            NodeKind::Pow(base, exp) => self.power(base, exp, &n.span)?,
            NodeKind::Call(func, args) => self.call(*func, args, &n.span)?,
            // A table is a waveform of t, which element laws cannot read yet.
            NodeKind::Table(_) => return Err(self.unknown("t", &n.span)),
        })
    }

    fn unknown(&self, name: &str, span: &Span) -> ExprError {
        let known: Vec<&str> = self.inputs.iter().map(|i| i.name.as_str()).collect();
        let message =
            if name == "t" { "time `t` is not available in this expression".to_string() } else { format!("unknown name `{name}`") };
        ExprError { kind: ErrorKind::UnknownName, span: span.clone(), message, expected: Some(format!("one of: {}", known.join(", "))) }
    }

    fn power(&self, base: &Node, exp: &Node, span: &Span) -> Result<(Code, Option<Dim>), ExprError> {
        let (b, bd) = self.node(base)?;
        let (e, ed) = self.node(exp)?;
        self.dimensionless(ed, &exp.span, "an exponent")?;
        let konst = e.is_constant().then(|| e.eval(&Ctx { params: &[], vars: &[], locals: &[] }));
        let dim = match bd {
            None => None,
            Some(d) if d.is_dimensionless() => Some(d),
            Some(d) => {
                let Some(p) = konst else {
                    return Err(
                        self.mismatch(&exp.span, format!("the exponent of a quantity with units ({}) must be a constant", describe(bd)))
                    );
                };
                Some(d.checked_powf(p).ok_or_else(|| {
                    self.mismatch(
                        span,
                        format!(
                            "`{}` would have units {d} to the power {p}, which is not a whole power of the base units",
                            self.text(span)
                        ),
                    )
                })?)
            }
        };
        let code = match konst.and_then(small_int) {
            Some(1) => b,
            Some(n) => Code::Powi(Box::new(b), n),
            None => Code::Pow(Box::new(b), Box::new(e)),
        };
        Ok((code, dim))
    }

    fn call(&self, func: Func, args: &[Node], span: &Span) -> Result<(Code, Option<Dim>), ExprError> {
        let name = func.name();
        Ok(match func {
            Func::Sin | Func::Cos | Func::Tan | Func::Exp | Func::Log => {
                let (x, d) = self.node(&args[0])?;
                self.dimensionless(d, &args[0].span, &format!("the argument of `{name}`"))?;
                let f = match func {
                    Func::Sin => F1::Sin,
                    Func::Cos => F1::Cos,
                    Func::Tan => F1::Tan,
                    Func::Exp => F1::Exp,
                    _ => F1::Log,
                };
                (Code::F1(f, Box::new(x)), None)
            }
            Func::Sqrt => {
                let (x, d) = self.node(&args[0])?;
                let dim = match d {
                    None => None,
                    Some(d) => Some(d.checked_powf(0.5).ok_or_else(|| {
                        self.mismatch(span, format!("the square root of {} is not a whole power of the base units", describe(Some(d))))
                    })?),
                };
                (Code::F1(F1::Sqrt, Box::new(x)), dim)
            }
            Func::Abs => {
                let (x, d) = self.node(&args[0])?;
                (Code::F1(F1::Abs, Box::new(x)), d)
            }
            Func::Min | Func::Max => {
                let (a, ad) = self.node(&args[0])?;
                let (b, bd) = self.node(&args[1])?;
                let dim = self.same(ad, bd, span, |x, y| format!("`{name}` of {x} and {y} compares different dimensions"))?;
                let (a, b) = (Box::new(a), Box::new(b));
                (if func == Func::Min { Code::Min(a, b) } else { Code::Max(a, b) }, dim)
            }
            Func::Pow => self.power(&args[0], &args[1], span)?,
            #[allow(unreachable_patterns)]
            _ => return Err(ExprError::new(ErrorKind::UnknownName, span.clone(), format!("`{name}` cannot be used in an element law"))),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::parse;

    fn builder(vars: &[(&str, Option<Dim>)], params: &[(&str, Option<Dim>)]) -> FunctionBuilder {
        let mut b = FunctionBuilder::new();
        for (n, d) in vars {
            b.variable(n, *d).unwrap();
        }
        for (n, d) in params {
            b.parameter(n, *d).unwrap();
        }
        b
    }

    /// Every derivative against a central difference, on a law with every kind of operation.
    #[test]
    fn gradients_match_finite_differences() {
        let mut b = builder(&[("x", None), ("y", None)], &[("a", None)]);
        b.define("u", &parse("a*x^2 - y/x + exp(-y)*sin(x)").unwrap()).unwrap();
        b.output(&parse("u*sqrt(1 + y^2) + pow(x, y) + log(x)*cos(y) - tan(x/3) + abs(y)*x").unwrap()).unwrap();
        b.output(&parse("max(x, y)*min(x, 2*y) - u/(x*y) + (x + y)^-2 - -x").unwrap()).unwrap();
        let f = b.finish();
        for (x, y) in [(0.7, 0.3), (1.9, -0.8), (2.5, 1.7)] {
            let (mut out, mut jac) = ([0.0; 2], [0.0; 4]);
            f.eval_gradient(&[1.3], &[x, y], &mut out, &mut jac);
            let mut plain = [0.0; 2];
            f.eval(&[1.3], &[x, y], &mut plain);
            assert_eq!(out, plain, "the dual values are the plain values");
            for j in 0..2 {
                let h = 1e-6;
                let (mut up, mut down) = ([0.0; 2], [0.0; 2]);
                let mut v = [x, y];
                v[j] += h;
                f.eval(&[1.3], &v, &mut up);
                v[j] -= 2.0 * h;
                f.eval(&[1.3], &v, &mut down);
                for i in 0..2 {
                    let fd = (up[i] - down[i]) / (2.0 * h);
                    assert!((jac[i * 2 + j] - fd).abs() < 1e-6 * fd.abs().max(1.0), "d{i}/d{j} at ({x}, {y}): {} vs {fd}", jac[i * 2 + j]);
                }
            }
        }
    }

    #[test]
    fn ties_follow_the_documented_side() {
        let mut b = builder(&[("x", None)], &[]);
        b.output(&parse("max(x, 0)").unwrap()).unwrap();
        b.output(&parse("max(0, x)").unwrap()).unwrap();
        b.output(&parse("min(x, 0)").unwrap()).unwrap();
        b.output(&parse("abs(x)").unwrap()).unwrap();
        let f = b.finish();
        let (mut out, mut jac) = ([0.0; 4], [0.0; 4]);
        f.eval_gradient(&[], &[0.0], &mut out, &mut jac);
        assert_eq!(jac, [1.0, 0.0, 1.0, 0.0]);
    }

    #[test]
    fn dimensions_are_checked_with_spans() {
        let b = builder(&[("dP", Some(Dim::PRESSURE)), ("q", Some(Dim::FLOW))], &[("R", Some(Dim::RESISTANCE))]);
        let mut b2 = b.clone();
        assert_eq!(b2.output(&parse("dP/R - q").unwrap()).unwrap(), Some(Dim::FLOW));
        let e = b2.output(&parse("dP - q").unwrap()).unwrap_err();
        assert_eq!((e.kind, e.span), (ErrorKind::DimensionMismatch, 0..6));
        let e = b2.output(&parse("exp(q)").unwrap()).unwrap_err();
        assert_eq!((e.kind, e.span), (ErrorKind::DimensionMismatch, 4..5));
        let e = b2.output(&parse("2*Q").unwrap()).unwrap_err();
        assert_eq!((e.kind, e.span), (ErrorKind::UnknownName, 2..3));
        let e = b2.output(&parse("q + t").unwrap()).unwrap_err();
        assert_eq!((e.kind, e.span), (ErrorKind::UnknownName, 4..5));
        let e = b2.output(&parse("q^dP").unwrap()).unwrap_err();
        assert_eq!(e.kind, ErrorKind::DimensionMismatch);
        assert_eq!(b2.output(&parse("sqrt(R*R) + 1").unwrap()).unwrap(), Some(Dim::RESISTANCE));
        // Failed outputs are not added: the square root is output 1.
        assert!(b2.depends_on(0, 0) && b2.depends_on(0, 1) && !b2.depends_on(1, 0));
    }

    /// Written in the same order, a law gives the same bits as the same arithmetic in Rust.
    #[test]
    fn arithmetic_in_the_order_written() {
        let mut b = builder(&[("dP", None), ("q", None)], &[("rho", None), ("leff", None), ("A", None)]);
        b.output(&parse("A*dP/(rho*leff) - q*abs(q)/(2*leff*A)").unwrap()).unwrap();
        let f = b.finish();
        let (rho, leff, a, dp, q) = (1.06 / 1333.22, 2.2, 5.3, 7.1, -131.7);
        let mut out = [0.0];
        f.eval(&[rho, leff, a], &[dp, q], &mut out);
        assert_eq!(out[0], a * dp / (rho * leff) - q * q.abs() / (2.0 * leff * a));
    }
}
