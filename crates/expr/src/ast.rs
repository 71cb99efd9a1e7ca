//! The syntax tree, built from pest's parse tree, and its canonical printing.

use std::fmt;

use pest::iterators::Pair;

use crate::dim::Dim;
use crate::error::{ErrorKind, ExprError, Span};
use crate::parser::Rule;
use crate::table::Interp;
use crate::units::{find_unit, known_units};

/// Deepest syntax tree accepted. Parentheses are limited to 64 levels before parsing; each level
/// adds at most four tree levels (sum, product, minus, power), and a chain of `^` adds one level
/// per operator. The bound keeps every recursive pass over the tree (evaluation, printing,
/// dropping) far from the end of a 2 MiB thread stack.
pub(crate) const MAX_TREE_DEPTH: u32 = 320;

#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Node {
    pub kind: NodeKind,
    /// Source bytes of this node; for a parenthesised expression, including the parentheses.
    pub span: Span,
    /// Height of this subtree (a leaf is 1).
    pub depth: u32,
}

#[derive(Clone, Debug, PartialEq)]
pub(crate) enum NodeKind {
    /// A number literal with its unit, if any.
    Number(Number),
    /// A parameter name, possibly dotted (`RV.Emax`).
    Name(String),
    Pi,
    /// The time variable `t`.
    Time,
    Neg(Box<Node>),
    /// `first op rest[0].1 op ...`, folded from the left; all operators of one precedence level
    /// (`+ -` or `* /`). Flat rather than nested so that `1+1+...+1` does not make a deep tree.
    Chain {
        first: Box<Node>,
        rest: Vec<(BinOp, Node)>,
    },
    Pow(Box<Node>, Box<Node>),
    Call(Func, Vec<Node>),
    /// `table(...)`: a tabulated function of `t`.
    Table(Box<TableCall>),
}

/// The arguments of a `table(...)` call, checked for shape but not yet evaluated.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct TableCall {
    pub source: TableSource,
    pub period: Option<Node>,
    pub interp: Interp,
    /// The value column of a file (1-based; the time is column 1).
    pub column: Option<Node>,
}

#[derive(Clone, Debug, PartialEq)]
pub(crate) enum TableSource {
    /// A CSV file, relative to the file the expression was written in.
    File {
        path: String,
        span: Span,
    },
    Inline {
        times: List,
        values: List,
    },
}

/// `[a, b, c] unit`.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct List {
    pub items: Vec<Node>,
    /// The unit as written, its factor to internal units and its dimension.
    pub unit: Option<(String, f64, Dim)>,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Number {
    /// The number as written.
    pub literal: f64,
    /// The unit as written, without whitespace (`dyn*s/cm^5`, `/s`).
    pub unit: Option<String>,
    /// The literal times the unit's factor: the value in internal units.
    pub value: f64,
    /// `None` without a unit.
    pub dim: Option<Dim>,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum BinOp {
    Add,
    Sub,
    Mul,
    Div,
}

impl BinOp {
    fn symbol(self) -> &'static str {
        match self {
            BinOp::Add => "+",
            BinOp::Sub => "-",
            BinOp::Mul => "*",
            BinOp::Div => "/",
        }
    }
}

/// The built-in functions.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Func {
    Sin,
    Cos,
    Tan,
    Exp,
    Log,
    Sqrt,
    Abs,
    Min,
    Max,
    Pow,
}

pub(crate) const FUNCS: &[(Func, &str, usize)] = &[
    (Func::Sin, "sin", 1),
    (Func::Cos, "cos", 1),
    (Func::Tan, "tan", 1),
    (Func::Exp, "exp", 1),
    (Func::Log, "log", 1),
    (Func::Sqrt, "sqrt", 1),
    (Func::Abs, "abs", 1),
    (Func::Min, "min", 2),
    (Func::Max, "max", 2),
    (Func::Pow, "pow", 2),
];

impl Func {
    pub fn name(self) -> &'static str {
        FUNCS.iter().find(|(f, _, _)| *f == self).unwrap().1
    }

    fn arity(self) -> usize {
        FUNCS.iter().find(|(f, _, _)| *f == self).unwrap().2
    }
}

/// The span of a pair without trailing whitespace: pest includes the implicit whitespace that
/// a rule skipped while looking for more repetitions.
fn span_of(pair: &Pair<'_, Rule>) -> Span {
    let s = pair.as_span();
    s.start()..s.start() + s.as_str().trim_end().len()
}

fn node(kind: NodeKind, span: Span, depth: u32) -> Result<Node, ExprError> {
    if depth > MAX_TREE_DEPTH {
        return Err(ExprError::new(
            ErrorKind::TooComplex,
            span,
            format!("expression is too complex: it nests more than {MAX_TREE_DEPTH} operations"),
        ));
    }
    Ok(Node { kind, span, depth })
}

/// Build the syntax tree from an `expr` pair.
pub(crate) fn build_expr(pair: Pair<'_, Rule>) -> Result<Node, ExprError> {
    debug_assert_eq!(pair.as_rule(), Rule::expr);
    build_chain(pair, Rule::product)
}

/// `expr` and `product`: an item, then (operator, item) pairs.
fn build_chain(pair: Pair<'_, Rule>, item_rule: Rule) -> Result<Node, ExprError> {
    let span = span_of(&pair);
    let mut inner = pair.into_inner();
    let first = build_item(inner.next().expect("chain has a first item"), item_rule)?;
    let mut depth = first.depth;
    let mut rest = Vec::new();
    while let Some(op) = inner.next() {
        let op = match op.as_str() {
            "+" => BinOp::Add,
            "-" => BinOp::Sub,
            "*" => BinOp::Mul,
            _ => BinOp::Div,
        };
        let item = build_item(inner.next().expect("operator has an operand"), item_rule)?;
        depth = depth.max(item.depth);
        rest.push((op, item));
    }
    if rest.is_empty() {
        return Ok(first);
    }
    node(NodeKind::Chain { first: Box::new(first), rest }, span, depth + 1)
}

fn build_item(pair: Pair<'_, Rule>, item_rule: Rule) -> Result<Node, ExprError> {
    debug_assert_eq!(pair.as_rule(), item_rule);
    match item_rule {
        Rule::product => build_chain(pair, Rule::factor),
        _ => build_factor(pair),
    }
}

/// `factor = neg* power`: an odd number of minus signs negates, an even number cancels.
fn build_factor(pair: Pair<'_, Rule>) -> Result<Node, ExprError> {
    let span = span_of(&pair);
    let mut negs = 0usize;
    let mut power = None;
    for p in pair.into_inner() {
        match p.as_rule() {
            Rule::neg => negs += 1,
            _ => power = Some(p),
        }
    }
    let mut n = build_power(power.expect("factor has a power"))?;
    if negs % 2 == 1 {
        let depth = n.depth + 1;
        n = node(NodeKind::Neg(Box::new(n)), span, depth)?;
    } else {
        n.span = span;
    }
    Ok(n)
}

/// `power = operand (^ neg* operand)*`, folded from the right, each exponent's minus signs
/// applying to everything to their right: `2^-3^2` is `2^(-(3^2))`.
fn build_power(pair: Pair<'_, Rule>) -> Result<Node, ExprError> {
    let span_end = span_of(&pair).end;
    // (start of the item including its minus signs, number of minus signs, operand)
    let mut items: Vec<(usize, usize, Node)> = Vec::new();
    let mut pending_start = None;
    let mut pending_negs = 0;
    for p in pair.into_inner() {
        match p.as_rule() {
            Rule::pow_op => {}
            Rule::neg => {
                pending_start.get_or_insert(p.as_span().start());
                pending_negs += 1;
            }
            _ => {
                let operand = build_operand(p)?;
                let start = pending_start.take().unwrap_or(operand.span.start);
                items.push((start, pending_negs, operand));
                pending_negs = 0;
            }
        }
    }
    // Fold from the right without recursion: the chain can be long even if it is shallow in the
    // source.
    let (start, negs, mut acc) = items.pop().expect("power has an operand");
    acc = apply_negs(acc, start, negs)?;
    while let Some((start, negs, base)) = items.pop() {
        let depth = base.depth.max(acc.depth) + 1;
        let span = base.span.start..span_end;
        acc = node(NodeKind::Pow(Box::new(base), Box::new(acc)), span, depth)?;
        acc = apply_negs(acc, start, negs)?;
    }
    Ok(acc)
}

fn apply_negs(n: Node, start: usize, negs: usize) -> Result<Node, ExprError> {
    if negs.is_multiple_of(2) {
        return Ok(n);
    }
    let span = start..n.span.end;
    let depth = n.depth + 1;
    node(NodeKind::Neg(Box::new(n)), span, depth)
}

fn build_operand(pair: Pair<'_, Rule>) -> Result<Node, ExprError> {
    crate::stack::guard(|| build_operand_inner(pair))
}

fn build_operand_inner(pair: Pair<'_, Rule>) -> Result<Node, ExprError> {
    let span = span_of(&pair);
    match pair.as_rule() {
        Rule::quantity => build_quantity(pair),
        Rule::paren => {
            let inner = pair.into_inner().next().expect("paren has an expr");
            let mut n = build_expr(inner)?;
            // The parentheses belong to the node, so that `1/(T-T)` reports `(T-T)`.
            n.span = span;
            Ok(n)
        }
        Rule::call => build_call(pair),
        Rule::bare_unit => {
            let name = pair.as_str();
            Err(ExprError {
                span,
                message: format!(
                    "expected a number before the unit `{name}`: a unit follows a number \
                     literal, as in `1 {name}`, and a unit name cannot name a parameter"
                ),
                expected: Some("a number".to_string()),
                kind: ErrorKind::Syntax,
            })
        }
        Rule::name => {
            let kind = match pair.as_str() {
                "pi" => NodeKind::Pi,
                "t" => NodeKind::Time,
                other => NodeKind::Name(other.to_string()),
            };
            node(kind, span, 1)
        }
        r => unreachable!("unexpected operand rule {r:?}"),
    }
}

/// A call argument as written.
enum Arg {
    Expr(Node),
    Str(String, Span),
    List(List),
    Keyword(String, Span, Node),
}

impl Arg {
    fn span(&self) -> Span {
        match self {
            Arg::Expr(n) => n.span.clone(),
            Arg::Str(_, s) => s.clone(),
            Arg::List(l) => l.span.clone(),
            Arg::Keyword(_, s, n) => s.start..n.span.end,
        }
    }
}

fn build_arg(p: Pair<'_, Rule>) -> Result<Arg, ExprError> {
    let span = span_of(&p);
    match p.as_rule() {
        Rule::expr => Ok(Arg::Expr(build_expr(p)?)),
        Rule::string => {
            let inner = p.into_inner().find(|q| q.as_rule() == Rule::string_inner).map_or("", |q| q.as_str());
            Ok(Arg::Str(inner.to_string(), span))
        }
        Rule::list => {
            let mut items = Vec::new();
            let mut unit = None;
            for q in p.into_inner() {
                match q.as_rule() {
                    Rule::expr => items.push(build_expr(q)?),
                    Rule::unit_tail => {
                        let text: String = q.as_str().chars().filter(|c| !c.is_whitespace()).collect();
                        let (factor, dim) = unit_tail(q)?;
                        unit = Some((text, factor, dim));
                    }
                    _ => {}
                }
            }
            Ok(Arg::List(List { items, unit, span }))
        }
        Rule::kwarg => {
            let mut inner = p.into_inner();
            let name = inner.next().expect("kwarg has a name");
            let value = inner.find(|q| q.as_rule() == Rule::expr).expect("kwarg has a value");
            Ok(Arg::Keyword(name.as_str().to_string(), span_of(&name), build_expr(value)?))
        }
        r => unreachable!("unexpected argument rule {r:?}"),
    }
}

fn depth_of(n: &Node) -> u32 {
    n.depth
}

/// `table(FILE, ...)` or `table(TIMES, VALUES, ...)` with the keywords `period`, `interp`
/// (`linear` or `spline`) and, for a file, `column`.
fn build_table(args: Vec<Arg>, span: Span) -> Result<Node, ExprError> {
    let usage = "`table(\"file.csv\", period = T)` or `table([t1, t2, ...] s, [v1, v2, ...] unit)`";
    let err = |span: Span, message: String| ExprError { span, message, expected: Some(usage.to_string()), kind: ErrorKind::Syntax };
    let mut positional = Vec::new();
    let (mut period, mut interp, mut column) = (None, None, None);
    for a in args {
        match a {
            Arg::Keyword(name, name_span, value) => {
                let slot = match name.as_str() {
                    "period" => &mut period,
                    "interp" => &mut interp,
                    "column" => &mut column,
                    _ => {
                        return Err(err(name_span, format!("`table` has no keyword `{name}` (it takes `period`, `interp` and `column`)")));
                    }
                };
                if slot.is_some() {
                    return Err(err(name_span, format!("`{name}` is given twice")));
                }
                *slot = Some(value);
            }
            other => positional.push(other),
        }
    }
    let interp = match interp {
        None => Interp::Linear,
        Some(n) => match &n.kind {
            NodeKind::Name(x) if x == "linear" => Interp::Linear,
            NodeKind::Name(x) if x == "spline" => Interp::Spline,
            _ => return Err(err(n.span.clone(), "`interp` is `linear` or `spline`".to_string())),
        },
    };
    let mut positional = positional.into_iter();
    let source = match (positional.next(), positional.next()) {
        (Some(Arg::Str(path, span)), None) => TableSource::File { path, span },
        (Some(Arg::List(times)), Some(Arg::List(values))) => {
            if let Some(c) = &column {
                return Err(err(c.span.clone(), "`column` picks a column of a file; an inline table has one value list".to_string()));
            }
            TableSource::Inline { times, values }
        }
        (Some(Arg::Str(_, _)), Some(a)) => return Err(err(a.span(), "a table from a file takes no other data".to_string())),
        (Some(Arg::List(_)), None) => return Err(err(span, "an inline table needs a list of times and a list of values".to_string())),
        (Some(a), _) | (None, Some(a)) => return Err(err(a.span(), "expected a file name in quotes or a list of times".to_string())),
        (None, None) => return Err(err(span, "`table` needs data".to_string())),
    };
    if let Some(a) = positional.next() {
        return Err(err(a.span(), "too many arguments to `table`".to_string()));
    }
    let mut depth = [&period, &column].into_iter().flatten().map(depth_of).max().unwrap_or(0);
    if let TableSource::Inline { times, values } = &source {
        depth = depth.max(times.items.iter().chain(&values.items).map(depth_of).max().unwrap_or(0));
    }
    node(NodeKind::Table(Box::new(TableCall { source, period, interp, column })), span, depth + 1)
}

fn build_call(pair: Pair<'_, Rule>) -> Result<Node, ExprError> {
    let span = span_of(&pair);
    let mut inner = pair.into_inner();
    let ident = inner.next().expect("call has a name");
    let fname = ident.as_str();
    let mut raw = Vec::new();
    for p in inner {
        if matches!(p.as_rule(), Rule::expr | Rule::string | Rule::list | Rule::kwarg) {
            raw.push(build_arg(p)?);
        }
    }
    if fname == "table" {
        return build_table(raw, span);
    }
    let Some(&(func, _, arity)) = FUNCS.iter().find(|(_, n, _)| *n == fname) else {
        let known: Vec<&str> = FUNCS.iter().map(|(_, n, _)| *n).chain(["table"]).collect();
        return Err(ExprError::new(
            ErrorKind::UnknownName,
            span_of(&ident),
            format!("unknown function `{fname}` (known functions: {})", known.join(", ")),
        ));
    };
    let mut args = Vec::new();
    let mut depth = 0;
    for a in raw {
        match a {
            Arg::Expr(n) => {
                depth = depth.max(n.depth);
                args.push(n);
            }
            other => {
                return Err(ExprError {
                    span: other.span(),
                    message: format!("`{fname}` takes plain values; strings, lists and keywords are for `table(...)`"),
                    expected: Some("a number, a name or `(`".to_string()),
                    kind: ErrorKind::Syntax,
                })
            }
        }
    }
    if args.len() != arity {
        let plural = if arity == 1 { "" } else { "s" };
        return Err(ExprError {
            span,
            message: format!(
                "`{fname}` takes {arity} argument{plural}, but {} {} given",
                args.len(),
                if args.len() == 1 { "was" } else { "were" }
            ),
            expected: Some(format!("{arity} argument{plural}")),
            kind: ErrorKind::Syntax,
        });
    }
    debug_assert_eq!(func.arity(), arity);
    node(NodeKind::Call(func, args), span, depth + 1)
}

fn build_quantity(pair: Pair<'_, Rule>) -> Result<Node, ExprError> {
    let span = span_of(&pair);
    let mut inner = pair.into_inner();
    let num = inner.next().expect("quantity has a number");
    let literal: f64 = num.as_str().parse().map_err(|_| {
        // The grammar only admits what Rust's float parser reads; keep a message anyway.
        ExprError::new(ErrorKind::Syntax, span_of(&num), format!("`{}` is not a number", num.as_str()))
    })?;
    if !literal.is_finite() {
        return Err(ExprError::new(ErrorKind::NonFinite, span_of(&num), format!("the number `{}` is too large", num.as_str())));
    }
    let Some(tail) = inner.next() else {
        return node(NodeKind::Number(Number { literal, unit: None, value: literal, dim: None }), span, 1);
    };
    let (factor, dim) = unit_tail(tail.clone())?;
    let value = literal * factor;
    if !value.is_finite() {
        return Err(ExprError::new(
            ErrorKind::NonFinite,
            span.clone(),
            format!("`{}` is too large in internal units", span_text(&tail, span)),
        ));
    }
    let unit: String = tail.as_str().chars().filter(|c| !c.is_whitespace()).collect();
    node(NodeKind::Number(Number { literal, unit: Some(unit), value, dim: Some(dim) }), span, 1)
}

fn span_text(pair: &Pair<'_, Rule>, span: Span) -> String {
    let input = pair.get_input();
    input.get(span).unwrap_or("").to_string()
}

/// `unit_tail = "/"? unit_expr`: the factor to internal units and the dimension.
pub(crate) fn unit_tail(pair: Pair<'_, Rule>) -> Result<(f64, Dim), ExprError> {
    let span = span_of(&pair);
    let mut factor = 1.0;
    let mut dim = Dim::DIMENSIONLESS;
    let mut recip = false;
    for p in pair.into_inner() {
        match p.as_rule() {
            Rule::unit_recip => recip = true,
            Rule::unit_expr => {
                let (f, d) = unit_expr(p)?;
                if recip {
                    factor /= f;
                    dim = dim.checked_div(d).ok_or_else(|| too_big(span.clone()))?;
                } else {
                    factor *= f;
                    dim = dim.checked_mul(d).ok_or_else(|| too_big(span.clone()))?;
                }
            }
            r => unreachable!("unexpected unit rule {r:?}"),
        }
    }
    Ok((factor, dim))
}

fn too_big(span: Span) -> ExprError {
    ExprError::new(ErrorKind::TooComplex, span, "unit exponents beyond 127 are not supported")
}

fn unit_expr(pair: Pair<'_, Rule>) -> Result<(f64, Dim), ExprError> {
    let span = span_of(&pair);
    let mut factor = 1.0;
    let mut dim = Dim::DIMENSIONLESS;
    let mut divide = false;
    for p in pair.into_inner() {
        match p.as_rule() {
            Rule::unit_op => divide = p.as_str() == "/",
            Rule::unit_factor => {
                let (f, d) = unit_factor_pair(p)?;
                if divide {
                    factor /= f;
                    dim = dim.checked_div(d).ok_or_else(|| too_big(span.clone()))?;
                } else {
                    factor *= f;
                    dim = dim.checked_mul(d).ok_or_else(|| too_big(span.clone()))?;
                }
            }
            r => unreachable!("unexpected unit rule {r:?}"),
        }
    }
    Ok((factor, dim))
}

fn unit_factor_pair(pair: Pair<'_, Rule>) -> Result<(f64, Dim), ExprError> {
    let span = span_of(&pair);
    let mut inner = pair.into_inner();
    let first = inner.next().expect("unit factor has content");
    match first.as_rule() {
        Rule::unit_name => {
            let name = first.as_str();
            let def = find_unit(name).ok_or_else(|| {
                // Only reachable if the grammar and the unit table disagree.
                let known: Vec<&str> = known_units().iter().map(|u| u.name).collect();
                ExprError::new(
                    ErrorKind::UnknownUnit,
                    span_of(&first),
                    format!("unknown unit `{name}` (known units: {})", known.join(", ")),
                )
            })?;
            match inner.next() {
                None => Ok((def.factor, def.dim)),
                Some(pow) => {
                    let n: i32 = pow.as_str().trim_start_matches('+').parse().map_err(|_| too_big(span.clone()))?;
                    let dim = def.dim.checked_powi(n).ok_or_else(|| too_big(span.clone()))?;
                    Ok((def.factor.powi(n), dim))
                }
            }
        }
        Rule::unit_expr => unit_expr(first),
        r => unreachable!("unexpected unit rule {r:?}"),
    }
}

// ---------------------------------------------------------------------------------------------
// Printing

/// Binding strength of a node when printed, loosest first; a child that binds more loosely
/// than its position requires gets parentheses.
fn level(n: &Node) -> u8 {
    match &n.kind {
        NodeKind::Chain { rest, .. } => match rest[0].0 {
            BinOp::Add | BinOp::Sub => 1,
            BinOp::Mul | BinOp::Div => 2,
        },
        NodeKind::Neg(_) => 3,
        NodeKind::Pow(..) => 4,
        // `2 ms^2` would read as 2 (ms^2), so a number with a unit cannot be a bare base.
        NodeKind::Number(Number { unit: Some(_), .. }) => 4,
        _ => 5,
    }
}

fn write_child(f: &mut fmt::Formatter<'_>, n: &Node, min_level: u8) -> fmt::Result {
    if level(n) < min_level {
        f.write_str("(")?;
        write_node(f, n)?;
        f.write_str(")")
    } else {
        write_node(f, n)
    }
}

fn write_number(f: &mut fmt::Formatter<'_>, x: f64) -> fmt::Result {
    // Shortest round-trip form, with an exponent only for very large or small magnitudes so
    // that printing never produces hundreds of digits.
    if x != 0.0 && !(1e-5..1e15).contains(&x.abs()) {
        write!(f, "{x:e}")
    } else {
        write!(f, "{x}")
    }
}

pub(crate) fn write_node(f: &mut fmt::Formatter<'_>, n: &Node) -> fmt::Result {
    crate::stack::guard(|| write_node_inner(f, n))
}

fn write_node_inner(f: &mut fmt::Formatter<'_>, n: &Node) -> fmt::Result {
    match &n.kind {
        NodeKind::Number(num) => {
            write_number(f, num.literal)?;
            if let Some(u) = &num.unit {
                write!(f, " {u}")?;
            }
            Ok(())
        }
        NodeKind::Name(name) => f.write_str(name),
        NodeKind::Pi => f.write_str("pi"),
        NodeKind::Time => f.write_str("t"),
        NodeKind::Neg(x) => {
            f.write_str("-")?;
            write_child(f, x, 4)
        }
        NodeKind::Chain { first, rest } => {
            let lvl = level(n);
            write_child(f, first, lvl)?;
            for (op, item) in rest {
                if lvl == 1 {
                    write!(f, " {} ", op.symbol())?;
                } else {
                    f.write_str(op.symbol())?;
                }
                // Left-associative: a right operand of the same level needs parentheses.
                write_child(f, item, lvl + 1)?;
            }
            Ok(())
        }
        NodeKind::Pow(base, exp) => {
            write_child(f, base, 5)?;
            f.write_str("^")?;
            // Right-associative, and `2^-x` is valid.
            write_child(f, exp, 3)
        }
        NodeKind::Table(call) => write_table(f, call),
        NodeKind::Call(func, args) => {
            write!(f, "{}(", func.name())?;
            for (i, a) in args.iter().enumerate() {
                if i > 0 {
                    f.write_str(", ")?;
                }
                write_node(f, a)?;
            }
            f.write_str(")")
        }
    }
}

fn write_list(f: &mut fmt::Formatter<'_>, l: &List) -> fmt::Result {
    f.write_str("[")?;
    for (i, x) in l.items.iter().enumerate() {
        if i > 0 {
            f.write_str(", ")?;
        }
        write_node(f, x)?;
    }
    f.write_str("]")?;
    if let Some((unit, _, _)) = &l.unit {
        write!(f, " {unit}")?;
    }
    Ok(())
}

fn write_table(f: &mut fmt::Formatter<'_>, call: &TableCall) -> fmt::Result {
    f.write_str("table(")?;
    match &call.source {
        TableSource::File { path, .. } => write!(f, "\"{path}\"")?,
        TableSource::Inline { times, values } => {
            write_list(f, times)?;
            f.write_str(", ")?;
            write_list(f, values)?;
        }
    }
    if let Some(c) = &call.column {
        f.write_str(", column = ")?;
        write_node(f, c)?;
    }
    if let Some(p) = &call.period {
        f.write_str(", period = ")?;
        write_node(f, p)?;
    }
    if call.interp != Interp::Linear {
        write!(f, ", interp = {}", call.interp.name())?;
    }
    f.write_str(")")
}
