//! The compact circuit language: `.cir` files, read into the same [`CircuitAst`] as YAML.
//!
//! ```text
//! # heart_lung.cir
//! circuit heart_lung "Closed-loop heart and lungs"
//!
//! param T = 0.8 s            # cardiac period
//! param rho = 1.06 g/cm^3
//!
//! node la lv ao ra rv pa
//!
//! chamber LV lv  Emax=3 mmHg/ml  Emin=0.08 mmHg/ml  V0=10 ml  tau1=0.269*T  tau2=0.452*T
//!     m1=1.32  m2=27.4  Td=0  init V=135 ml
//! valve   MV la -> lv  leff=1.25 cm  Aann=5 cm^2  Kvo=399.9  Kvc=533.3  rho=rho
//!     init q=10 ml/s  xi=0.5
//! rcr     systemic ao -> ra  Za=0.0776  R=1.1032  C=0.8131  init Pc=5 mmHg
//!
//! simulation period=T  rtol=1e-6  atol=1e-8  output_step=0.0005 s
//! metrics pressures=[pa, ao]  cardiac_output=LV
//! include "lungs.cir"
//! ```
//!
//! # Lines, comments, continuation
//!
//! One statement per line. A line that starts with a space or a tab **continues** the statement
//! above it (blank and comment lines may come between), so long elements can be wrapped; a
//! statement itself starts at the beginning of a line. `#` starts a comment that runs to the
//! end of the line.
//!
//! # Statements
//!
//! | statement | meaning (YAML equivalent) |
//! | --- | --- |
//! | `circuit NAME ["description"]` | `name:` and `description:` |
//! | `description "text"` | `description:` alone |
//! | `param NAME = VALUE ...` | entries of `parameters:` (several per line are allowed) |
//! | `node NAME ...` | `nodes:` (several statements add up) |
//! | `KIND NAME [node \| from -> to] key=VALUE ... [init state=VALUE ...]` | one entry of `elements:` |
//! | `simulation key=VALUE ...` | `simulation:` |
//! | `metrics key=VALUE ...` | `metrics:` |
//! | `roles role=NAME ...` | `roles:` (`roles left_ventricle=LV systemic_artery=ao`) |
//! | `transform NAME key=VALUE ...` | one `transforms:` entry `{NAME: {key: VALUE, ...}}`; `transform [..]`, `transform {..}` or `transform "text"` for any other shape |
//! | `include "file"` | splice another `.cir` (or YAML) circuit file in here |
//! | `study NAME ["description"] key=VALUE ...` | one entry of a study file's `studies:` (below) |
//! | `kind NAME ["description"] key=VALUE ...` | one entry of `kinds:`, a user-defined element kind (below) |
//!
//! `param` may be written `params`, and `node` `nodes`. These words (and `description`,
//! `study`, `kind`) are reserved at the start of a line: an element kind spelled like one must be
//! quoted (`"node" X ...`).
//!
//! **Elements.** Any line that does not start with a statement keyword is an element: its kind,
//! its name, then its nodes. One node (`chamber LA la`) is the field `node`; two nodes
//! (`valve MV la -> lv`) are the fields `from` and `to`. Nodes can also be written as fields
//! (`node=la`, `from=la to=lv`), which is the only way for kinds with other port names. Which
//! kinds exist and what they take comes from the element registry, which checks the circuit
//! after it is read, with errors pointing into this file. After the word `init`, every
//! `key=value` is an initial value of a state (the YAML `init: {V: 27 ml}`).
//!
//! # Values
//!
//! A value written without quotes is the text up to the next `key=` (a name followed by `=`;
//! spaces around `=` are allowed), up to `init`, or up to the end of the statement, with the
//! spaces inside it: in `Emax=0.17 mmHg/ml Emin=0.08 mmHg/ml` the value of `Emax` is
//! `0.17 mmHg/ml`. Values are expressions with units (see `circuitc-expr`); they cannot contain
//! `=`, `#`, quotes or brackets. Anything else is written in double quotes, with the escapes
//! `\"`, `\\`, `\n`, `\t`, `\r` and `\u{hex}`. `[a, b]` is a list and `{k=v, k=v}` a mapping
//! (they may span lines; inside them a value without quotes ends at `,`, `]` or `}`, but not at
//! a comma inside parentheses, as in `min(a, b)`). The bare word `null` is YAML's null
//! (nothing); `"null"` is the text.
//!
//! Names (kinds, elements, nodes, keys) are identifiers (`[A-Za-z_][A-Za-z0-9_]*`) or quoted;
//! a key inside braces may also be a dotted parameter path (`{RV.Emax=0.8}`) without quotes.
//!
//! # Studies
//!
//! A `.cir` file with `study` statements is a study file: its circuit (usually brought in
//! with `include "heart_lung.cir"`) plus the studies run on it, wherever a YAML study file is
//! accepted (`circuitc run`, `check`, `--study NAME`, `convert`). Each statement is one entry
//! of the YAML file's `studies:` mapping, the quoted text after the name its `description`,
//! every `key=value` one study field with the value written as above; the study reader
//! (circuitc-analysis) reads the two formats from the same tree, so every study kind (`sweep`,
//! `grid`, `scenarios`, `attribution`, `search`, `local`, `sobol`) and every check works in
//! both, with errors pointing into the `.cir` file:
//!
//! ```text
//! include "heart_lung.cir"
//!
//! study afterload "Resection of a fraction alpha of 20 segments"
//!     transforms=[{resect=pulmonary, segments=20}]
//!     sweep={pulmonary.alpha={from=0, to=0.5, step=0.05}}
//! study contractility sweep={RV.Emax={from=100 %, to=50 %, step=-1 %, relative=true}}
//! ```
//!
//! is the YAML
//!
//! ```yaml
//! studies:
//!   afterload:
//!     description: Resection of a fraction alpha of 20 segments
//!     transforms: [{resect: pulmonary, segments: 20}]
//!     sweep: {pulmonary.alpha: {from: 0, to: 0.5, step: 0.05}}
//!   contractility:
//!     sweep: {RV.Emax: {from: 100 %, to: 50 %, step: -1 %, relative: true}}
//! ```
//!
//! Study statements belong in the main file (not in an included one); a YAML study file's
//! `set:` has no statement (write the values into the circuit). A file without a `circuit`
//! statement takes the name and description of the first included file that has one, so a
//! study file around `include "heart_lung.cir"` runs the circuit `heart_lung`.
//!
//! # User-defined kinds
//!
//! `kind NAME` declares an element kind in the file, as the YAML `kinds:` entry with the same
//! fields (the quoted text after the name is its `description`); the model crate reads the
//! definition (see `circuitc_model::user`), and elements use it like a built-in kind. A kind
//! declared in an included file is available to the including one.
//!
//! ```text
//! kind narrowing "R q + K |q| q, solved for q" terminals=[from, to]
//!     parameters={R={unit=mmHg*s/ml, above=0}, K={unit=mmHg*s^2/ml^2, min=0}}
//!     flow=2*dP/(R + sqrt(R*R + 4*K*abs(dP)))
//! narrowing AS ao -> ao2  R=0.01  K=0.0004
//! ```
//!
//! `kind` is reserved at the start of a line like the other statement words.
//!
//! # Includes
//!
//! `include "path"` is resolved relative to the including file. The included file's
//! parameters, nodes, elements, settings and transforms are spliced in at that point and keep
//! their spans, so errors point into the included file; its `circuit` name and description are
//! used only when the main file has none. A `.yaml`/`.yml` file can be included too. Including a file twice, an include
//! cycle, more than [`MAX_INCLUDE_DEPTH`] levels or more than [`MAX_INCLUDED_FILES`] files are
//! errors.
//!
//! # Limits
//!
//! Against hostile input: files over [`MAX_FILE_BYTES`] (and [`MAX_TOTAL_BYTES`] with
//! includes), lines over [`MAX_LINE_BYTES`], brackets nested deeper than [`MAX_DEPTH`],
//! parentheses deeper than [`MAX_PAREN_DEPTH`] and more than [`MAX_ELEMENTS`] elements are
//! refused with a located error before they can exhaust the stack or memory. Nesting is also
//! counted the way the YAML reader counts it (the file itself is level 0, an element's fields
//! level 3), so that every circuit this reader accepts can be written as YAML; for the same
//! reason an element cannot have a setting named `kind`.

use crate::circuit::{check_unique_keys, check_unique_names, check_unique_nodes, expect_scalar, CircuitAst, ElementAst};
use crate::diagnostic::{closest, Diagnostic};
use crate::source::{SourceFile, Span, Spanned};
use crate::tree::Tree;
pub use crate::tree::{MAX_DEPTH, MAX_FILE_BYTES};
use pest::error::{ErrorVariant, InputLocation};
use pest::iterators::Pair;
use pest::Parser;
use std::collections::HashMap;
use std::path::{Component, Path, PathBuf};
use std::sync::Arc;

/// The parser of grammar/circuit.pest, in a module of its own so that the `Rule` enum pest
/// generates stays inside the crate.
mod grammar {
    #[derive(pest_derive::Parser)]
    #[grammar = "../../grammar/circuit.pest"]
    pub(crate) struct CirParser;
}
pub(crate) use grammar::{CirParser, Rule};

/// Longest line accepted, in bytes. The writer wraps at 100 columns; anything this long is a
/// mistake or an attack, and diagnostics quote whole lines.
pub const MAX_LINE_BYTES: usize = 10_000;
/// Deepest nesting of parentheses accepted (the expression language allows the same).
pub const MAX_PAREN_DEPTH: usize = 64;
/// Deepest chain of includes.
pub const MAX_INCLUDE_DEPTH: usize = 16;
/// Most files one circuit may be made of, the main file included.
pub const MAX_INCLUDED_FILES: usize = 256;
/// Most source bytes one circuit may be made of, over all its files.
pub const MAX_TOTAL_BYTES: usize = 32 << 20;
/// Most elements in one circuit (the model crate has the same limit).
pub const MAX_ELEMENTS: usize = 100_000;

/// Words that start a statement rather than an element (an element kind spelled like one is
/// quoted).
pub const KEYWORDS: &[&str] = &[
    "circuit",
    "description",
    "param",
    "params",
    "node",
    "nodes",
    "simulation",
    "metrics",
    "roles",
    "transform",
    "include",
    "study",
    "kind",
];

/// A `key=value` setting; the value is any tree (a scalar, a list, a mapping).
pub type Field = (Spanned<String>, Spanned<Tree>);

/// A `.cir` file as written: its statements in order, includes not yet followed. `circuitc
/// fmt` rewrites this; [`parse_circuit_cir`] turns it into a [`CircuitAst`].
#[derive(Clone, Debug)]
pub struct Document {
    /// The file read.
    pub file: Arc<SourceFile>,
    /// Its statements, in order.
    pub statements: Vec<Statement>,
    /// Every comment (`#` to the end of the line), for formatters that keep them.
    pub comments: Vec<Span>,
}

/// One statement of a `.cir` file.
#[derive(Clone, Debug)]
pub struct Statement {
    /// What the statement says.
    pub kind: StatementKind,
    /// The whole statement, continuation lines included.
    pub span: Span,
}

impl PartialEq for Statement {
    /// Equal when they say the same thing, wherever they were written.
    fn eq(&self, other: &Self) -> bool {
        self.kind == other.kind
    }
}

/// The statements of the `.cir` language (see the table in the module docs).
#[derive(Clone, Debug, PartialEq)]
pub enum StatementKind {
    /// `circuit NAME ["description"]`.
    Circuit {
        /// The circuit's name.
        name: Spanned<String>,
        /// Its description, if given.
        description: Option<Spanned<String>>,
    },
    /// `description "text"`.
    Description(Spanned<String>),
    /// `param NAME = VALUE ...`.
    Params(Vec<Field>),
    /// `node NAME ...`.
    Nodes(Vec<Spanned<String>>),
    /// An element line.
    Element(ElementStmt),
    /// `simulation key=VALUE ...`.
    Simulation(Vec<Field>),
    /// `metrics key=VALUE ...`.
    Metrics(Vec<Field>),
    /// `roles ROLE=NAME ...`: which chambers and nodes play which part.
    Roles(Vec<Field>),
    /// `transform ...`: one entry of `transforms:`.
    Transform(Spanned<Tree>),
    /// `include "file"`.
    Include(Spanned<String>),
    /// `study NAME ["description"] key=value ...`: one study of a study file.
    Study(StudyStmt),
    /// `kind NAME ["description"] key=value ...`: one user-defined element kind, the entry
    /// `NAME: {description: ..., key: value, ...}` of `kinds:`.
    Kind(StudyStmt),
}

/// A study declaration: the entry `NAME: {description: ..., key: value, ...}` of a study
/// file's `studies:` mapping, which the study reader (circuitc-analysis) reads from the tree.
#[derive(Clone, Debug, PartialEq)]
pub struct StudyStmt {
    /// The study's name.
    pub name: Spanned<String>,
    /// The quoted text after the name.
    pub description: Option<Spanned<String>>,
    /// The study's fields (`sweep=...`, `transforms=...`).
    pub fields: Vec<Field>,
}

impl StudyStmt {
    /// The study's body as the YAML study reader sees it: a mapping, the description first.
    pub fn body(&self, span: &Span) -> Spanned<Tree> {
        let mut entries = Vec::with_capacity(self.fields.len() + 1);
        if let Some(d) = &self.description {
            entries.push((
                Spanned::new("description".to_string(), d.span.clone()),
                Spanned::new(Tree::Scalar(d.value.clone()), d.span.clone()),
            ));
        }
        entries.extend(self.fields.iter().cloned());
        Spanned::new(Tree::Map(entries), span.clone())
    }

    /// The statement form of a study entry: a scalar `description` first becomes the quoted
    /// text after the name. Reading the result back gives the same entry.
    pub fn from_tree(name: &Spanned<String>, body: &Spanned<Tree>) -> Option<StudyStmt> {
        let Tree::Map(entries) = &body.value else { return None };
        let (description, rest) = match entries.split_first() {
            Some(((k, v), rest)) if k.value == "description" => match &v.value {
                Tree::Scalar(d) => (Some(Spanned::new(d.clone(), v.span.clone())), rest),
                _ => (None, &entries[..]),
            },
            _ => (None, &entries[..]),
        };
        Some(StudyStmt { name: name.clone(), description, fields: rest.to_vec() })
    }
}

/// An element line: `KIND NAME [nodes] key=VALUE ... [init state=VALUE ...]`.
#[derive(Clone, Debug, PartialEq)]
pub struct ElementStmt {
    /// The element kind, as written.
    pub kind: Spanned<String>,
    /// The element's name.
    pub name: Spanned<String>,
    /// Nodes written by position.
    pub ports: Ports,
    /// The `key=value` fields before `init`.
    pub fields: Vec<Field>,
    /// The initial values after `init`, if any.
    pub init: Option<InitSection>,
}

/// Nodes written by position after the element's name.
#[derive(Clone, Debug, PartialEq)]
pub enum Ports {
    /// No positional nodes (nodes given as fields, if at all).
    None,
    /// `chamber LA la`: the field `node`.
    One(Spanned<String>),
    /// `valve MV la -> lv`: the fields `from` and `to`.
    Two(Spanned<String>, Spanned<String>),
}

/// `init V=27 ml`: the element's `init` field.
#[derive(Clone, Debug)]
pub struct InitSection {
    /// The word `init`.
    pub keyword: Span,
    /// The `state=value` fields.
    pub fields: Vec<Field>,
    /// From `init` to the last value.
    pub span: Span,
}

impl PartialEq for InitSection {
    fn eq(&self, other: &Self) -> bool {
        self.fields == other.fields
    }
}

impl ElementStmt {
    /// The element as the rest of the compiler sees it: positional nodes become the fields
    /// `node` or `from`/`to` (spanned at the node names), `init` a mapping field.
    pub fn to_ast(&self, span: &Span) -> ElementAst {
        let mut fields = Vec::with_capacity(self.fields.len() + 3);
        let port = |key: &str, node: &Spanned<String>| {
            (Spanned::new(key.to_string(), node.span.clone()), Spanned::new(Tree::Scalar(node.value.clone()), node.span.clone()))
        };
        match &self.ports {
            Ports::None => {}
            Ports::One(n) => fields.push(port("node", n)),
            Ports::Two(a, b) => {
                fields.push(port("from", a));
                fields.push(port("to", b));
            }
        }
        fields.extend(self.fields.iter().cloned());
        if let Some(init) = &self.init {
            fields.push((
                Spanned::new("init".to_string(), init.keyword.clone()),
                Spanned::new(Tree::Map(init.fields.clone()), init.span.clone()),
            ));
        }
        ElementAst { name: self.name.clone(), kind: self.kind.clone(), fields, span: span.clone() }
    }

    /// The statement form of an element: nodes by position when its first fields are `node`
    /// or `from`, `to`, and a trailing `init` mapping as an `init` section. Reading the result
    /// back gives the same fields in the same order.
    pub fn from_ast(el: &ElementAst) -> ElementStmt {
        let scalar = |i: usize, key: &str| -> Option<Spanned<String>> {
            let (k, v) = el.fields.get(i)?;
            match &v.value {
                Tree::Scalar(s) if k.value == key => Some(Spanned::new(s.clone(), v.span.clone())),
                _ => None,
            }
        };
        let (ports, skip) = if let Some(n) = scalar(0, "node") {
            (Ports::One(n), 1)
        } else if let (Some(a), Some(b)) = (scalar(0, "from"), scalar(1, "to")) {
            (Ports::Two(a, b), 2)
        } else {
            (Ports::None, 0)
        };
        let mut fields: Vec<Field> = el.fields[skip..].to_vec();
        let mut init = None;
        if let Some((k, v)) = fields.last() {
            if let (true, Tree::Map(m)) = (k.value == "init", &v.value) {
                if !m.is_empty() {
                    init = Some(InitSection { keyword: k.span.clone(), fields: m.clone(), span: v.span.clone() });
                }
            }
        }
        if init.is_some() {
            fields.pop();
        }
        ElementStmt { kind: el.kind.clone(), name: el.name.clone(), ports, fields, init }
    }
}

// ---- reading a document ----------------------------------------------------------------------

/// Parse `.cir` text into its statements (includes are not followed).
pub fn parse_document(file: &Arc<SourceFile>) -> Result<Document, Diagnostic> {
    if file.text.len() > MAX_FILE_BYTES {
        return Err(Diagnostic::at(&Span::new(file, 0, 0), format!("file is larger than {} MiB", MAX_FILE_BYTES >> 20))
            .label("a circuit file is a few kilobytes"));
    }
    let scan = prescan(file)?;
    // Each nesting level costs pest a few frames; make sure the stack has room (pest also
    // checks the stack itself and fails cleanly rather than overflowing).
    let needed = (scan.depth + 4) * 32 * 1024;
    let parsed = stacker::maybe_grow(needed, needed.max(1 << 20), || CirParser::parse(Rule::file, &file.text));
    let mut pairs = parsed.map_err(|e| syntax_error(file, &e))?;
    let top = pairs.next().expect("a successful parse has its `file` pair");
    let mut statements = Vec::new();
    for p in top.into_inner() {
        if p.as_rule() == Rule::statement {
            statements.push(statement(file, p)?);
        }
    }
    Ok(Document { file: file.clone(), statements, comments: scan.comments })
}

struct Scan {
    comments: Vec<Span>,
    /// Deepest nesting of brackets and parentheses together.
    depth: usize,
}

/// The comments of a `.cir` file (none if the file is beyond the limits).
pub(crate) fn comments(file: &Arc<SourceFile>) -> Vec<Span> {
    prescan(file).map(|s| s.comments).unwrap_or_default()
}

/// One pass over the bytes before pest runs: line lengths, nesting depth, comments.
fn prescan(file: &Arc<SourceFile>) -> Result<Scan, Diagnostic> {
    let text = file.text.as_bytes();
    let mut comments = Vec::new();
    let (mut brackets, mut parens, mut deepest) = (0usize, 0usize, 0usize);
    let mut line_start = 0usize;
    let mut i = 0usize;
    let mut in_string = false;
    while i < text.len() {
        let b = text[i];
        if b == b'\n' || b == b'\r' {
            in_string = false; // an unterminated string; the grammar reports it
            line_start = i + 1;
            i += 1;
            continue;
        }
        if i - line_start >= MAX_LINE_BYTES {
            let (line, _) = file.line_col(line_start);
            let end = floor_char_boundary(&file.text, line_start + 80);
            return Err(Diagnostic::at(&Span::new(file, line_start, end), format!("line {line} is longer than {MAX_LINE_BYTES} bytes"))
                .label("this line")
                .help("wrap long statements: an indented line continues the statement above it"));
        }
        if in_string {
            match b {
                b'\\' => i += 1,
                b'"' => in_string = false,
                _ => {}
            }
            i += 1;
            continue;
        }
        match b {
            b'"' => in_string = true,
            b'#' => {
                let end = text[i..].iter().position(|&c| c == b'\n' || c == b'\r').map_or(text.len(), |n| i + n);
                if end - line_start > MAX_LINE_BYTES {
                    i = line_start + MAX_LINE_BYTES; // reported on the next turn
                    continue;
                }
                comments.push(Span::new(file, i, end));
                i = end;
                continue;
            }
            b'[' | b'{' => {
                brackets += 1;
                if brackets > MAX_DEPTH {
                    return Err(Diagnostic::at(&Span::new(file, i, i + 1), format!("brackets nested deeper than {MAX_DEPTH} levels"))
                        .label("a circuit file needs only a few levels"));
                }
            }
            b']' | b'}' => brackets = brackets.saturating_sub(1),
            b'(' => {
                parens += 1;
                if parens > MAX_PAREN_DEPTH {
                    return Err(Diagnostic::at(
                        &Span::new(file, i, i + 1),
                        format!("parentheses nested deeper than {MAX_PAREN_DEPTH} levels"),
                    )
                    .label("expressions need only a few levels"));
                }
            }
            b')' => parens = parens.saturating_sub(1),
            _ => {}
        }
        deepest = deepest.max(brackets + parens);
        i += 1;
    }
    Ok(Scan { comments, depth: deepest })
}

fn floor_char_boundary(s: &str, mut i: usize) -> usize {
    i = i.min(s.len());
    while !s.is_char_boundary(i) {
        i -= 1;
    }
    i
}

fn span_of(file: &Arc<SourceFile>, p: &Pair<Rule>) -> Span {
    let s = p.as_span();
    Span::new(file, s.start(), s.end())
}

fn statement(file: &Arc<SourceFile>, p: Pair<Rule>) -> Result<Statement, Diagnostic> {
    let span = span_of(file, &p);
    let inner = p.into_inner().next().expect("a statement holds one kind");
    let rule = inner.as_rule();
    let mut parts = inner.into_inner();
    let kind = match rule {
        Rule::circuit_stmt => {
            parts.next(); // keyword
            let name = name(file, parts.next().expect("circuit name"))?;
            let description = match parts.next() {
                Some(d) => Some(self::name(file, d)?),
                None => None,
            };
            StatementKind::Circuit { name, description }
        }
        Rule::description_stmt => {
            parts.next();
            StatementKind::Description(name(file, parts.next().expect("description"))?)
        }
        Rule::param_stmt => StatementKind::Params(fields(file, parts)?),
        Rule::simulation_stmt => StatementKind::Simulation(fields(file, parts)?),
        Rule::metrics_stmt => StatementKind::Metrics(fields(file, parts)?),
        Rule::roles_stmt => StatementKind::Roles(fields(file, parts)?),
        Rule::node_stmt => {
            StatementKind::Nodes(parts.filter(|n| n.as_rule() == Rule::node_name).map(|n| name(file, n)).collect::<Result<_, _>>()?)
        }
        Rule::transform_stmt => {
            parts.next();
            let body = parts.next().expect("transform body");
            let body = body.into_inner().next().expect("a transform");
            if body.as_rule() == Rule::transform_named {
                let tspan = span_of(file, &body);
                let mut bp = body.into_inner();
                let tname = name(file, bp.next().expect("transform name"))?;
                let rest = fields(file, bp)?;
                let rest_span = match (rest.first(), rest.last()) {
                    (Some(a), Some(b)) => Span::new(file, a.0.span.start, b.1.span.end),
                    _ => Span::new(file, tname.span.end, tname.span.end),
                };
                StatementKind::Transform(Spanned::new(Tree::Map(vec![(tname, Spanned::new(Tree::Map(rest), rest_span))]), tspan))
            } else {
                StatementKind::Transform(item(file, body)?)
            }
        }
        Rule::include_stmt => {
            parts.next();
            StatementKind::Include(name(file, parts.next().expect("include path"))?)
        }
        Rule::study_stmt | Rule::kinddef_stmt => {
            parts.next(); // keyword
            let sname = name(file, parts.next().expect("study or kind name"))?;
            let mut description = None;
            let mut flds = Vec::new();
            for p in parts {
                match p.as_rule() {
                    Rule::description => description = Some(name(file, p)?),
                    Rule::field => flds.push(field(file, p)?),
                    other => unreachable!("study part {other:?}"),
                }
            }
            let st = StudyStmt { name: sname, description, fields: flds };
            if rule == Rule::study_stmt {
                StatementKind::Study(st)
            } else {
                StatementKind::Kind(st)
            }
        }
        Rule::element => StatementKind::Element(element(file, parts)?),
        other => unreachable!("statement kind {other:?}"),
    };
    Ok(Statement { kind, span })
}

fn element(file: &Arc<SourceFile>, mut parts: pest::iterators::Pairs<Rule>) -> Result<ElementStmt, Diagnostic> {
    let kind = name(file, parts.next().expect("kind"))?;
    let ename = name(file, parts.next().expect("element name"))?;
    let mut ports = Ports::None;
    let mut flds = Vec::new();
    let mut init = None;
    for p in parts {
        match p.as_rule() {
            Rule::ports => {
                let nodes: Vec<Spanned<String>> =
                    p.into_inner().filter(|q| q.as_rule() == Rule::port).map(|q| name(file, q)).collect::<Result<_, _>>()?;
                let mut it = nodes.into_iter();
                ports = match (it.next(), it.next()) {
                    (Some(a), Some(b)) => Ports::Two(a, b),
                    (Some(a), None) => Ports::One(a),
                    _ => Ports::None,
                };
            }
            Rule::field => flds.push(field(file, p)?),
            Rule::init_section => {
                let end = p.as_span().end();
                let mut ip = p.into_inner();
                let keyword = span_of(file, &ip.next().expect("init keyword"));
                let span = Span::new(file, keyword.start, end);
                init = Some(InitSection { keyword, fields: fields(file, ip)?, span });
            }
            other => unreachable!("element part {other:?}"),
        }
    }
    Ok(ElementStmt { kind, name: ename, ports, fields: flds, init })
}

fn fields<'a>(file: &Arc<SourceFile>, parts: impl Iterator<Item = Pair<'a, Rule>>) -> Result<Vec<Field>, Diagnostic> {
    parts.filter(|p| p.as_rule() == Rule::field).map(|p| field(file, p)).collect()
}

/// `key = value` (a `field`, or an `entry` inside braces).
fn field(file: &Arc<SourceFile>, p: Pair<Rule>) -> Result<Field, Diagnostic> {
    let mut parts = p.into_inner().filter(|q| q.as_rule() != Rule::eq);
    let key = name(file, parts.next().expect("key"))?;
    let value = item(file, parts.next().expect("value"))?;
    Ok((key, value))
}

/// The text of a name-like pair (`key`, `kind`, `port`, ...): an identifier or a string,
/// found by descending into the pair.
fn name(file: &Arc<SourceFile>, p: Pair<Rule>) -> Result<Spanned<String>, Diagnostic> {
    let mut p = p;
    loop {
        match p.as_rule() {
            Rule::ident | Rule::path_name => return Ok(Spanned::new(p.as_str().to_string(), span_of(file, &p))),
            Rule::string | Rule::desc_string | Rule::path_string => return string(file, p),
            _ => p = p.into_inner().next().expect("a name holds an identifier or a string"),
        }
    }
}

fn string(file: &Arc<SourceFile>, p: Pair<Rule>) -> Result<Spanned<String>, Diagnostic> {
    let body = p.into_inner().find(|q| q.as_rule() == Rule::string_body).expect("a string has a body");
    let span = span_of(file, &body);
    Ok(Spanned::new(unescape(file, body.as_str(), span.start)?, span))
}

fn unescape(file: &Arc<SourceFile>, s: &str, offset: usize) -> Result<String, Diagnostic> {
    if !s.contains('\\') {
        return Ok(s.to_string());
    }
    let mut out = String::with_capacity(s.len());
    let mut chars = s.char_indices();
    while let Some((i, c)) = chars.next() {
        if c != '\\' {
            out.push(c);
            continue;
        }
        match chars.next() {
            Some((_, 'n')) => out.push('\n'),
            Some((_, 't')) => out.push('\t'),
            Some((_, 'r')) => out.push('\r'),
            Some((_, '"')) => out.push('"'),
            Some((_, '\\')) => out.push('\\'),
            Some((_, 'u')) => {
                // The grammar guarantees `{hex}` follows.
                let rest = &s[i + 2..];
                let close = rest.find('}').expect("grammar: \\u{...} is closed");
                let hex = &rest[1..close];
                let span = Span::new(file, offset + i, offset + i + 3 + close);
                let ch = u32::from_str_radix(hex, 16).ok().and_then(char::from_u32).ok_or_else(|| {
                    Diagnostic::at(&span, format!("`\\u{{{hex}}}` is not a Unicode character"))
                        .label("expected the hexadecimal code of a character")
                })?;
                out.push(ch);
                for _ in 0..close + 1 {
                    chars.next();
                }
            }
            _ => unreachable!("grammar admits only known escapes"),
        }
    }
    Ok(out)
}

/// A value (`value` or `item` pair, or one of their alternatives) as a tree.
fn item(file: &Arc<SourceFile>, p: Pair<Rule>) -> Result<Spanned<Tree>, Diagnostic> {
    let span = span_of(file, &p);
    match p.as_rule() {
        Rule::value | Rule::item => item(file, p.into_inner().next().expect("a value")),
        Rule::text | Rule::btext => {
            let text = p.as_str();
            let tree = if text == "null" { Tree::Null } else { Tree::Scalar(text.to_string()) };
            Ok(Spanned::new(tree, span))
        }
        Rule::string => {
            let s = string(file, p)?;
            Ok(Spanned::new(Tree::Scalar(s.value), s.span))
        }
        Rule::list => Ok(Spanned::new(
            Tree::List(p.into_inner().filter(|q| q.as_rule() == Rule::item).map(|q| item(file, q)).collect::<Result<_, _>>()?),
            span,
        )),
        Rule::map => Ok(Spanned::new(
            Tree::Map(p.into_inner().filter(|q| q.as_rule() == Rule::entry).map(|q| field(file, q)).collect::<Result<_, _>>()?),
            span,
        )),
        other => unreachable!("value kind {other:?}"),
    }
}

// ---- syntax errors ---------------------------------------------------------------------------

/// What the parser could have accepted, in the order a message lists them.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
enum Expected {
    Statement,
    CircuitName,
    ElementName,
    Node,
    Arrow,
    Setting,
    Init,
    Eq,
    Value,
    Entry,
    Comma,
    CloseBracket,
    CloseBrace,
    Transform,
    StudyName,
    KindName,
    Description,
    FileName,
    QuoteEnd,
    EndOfLine,
}

impl Expected {
    fn words(self) -> &'static str {
        match self {
            Expected::Statement => "a statement",
            Expected::CircuitName => "the circuit's name",
            Expected::ElementName => "the element's name",
            Expected::Node => "a node name",
            Expected::Arrow => "`->`",
            Expected::Setting => "a `key=value` setting",
            Expected::Init => "`init`",
            Expected::Eq => "`=`",
            Expected::Value => "a value",
            Expected::Entry => "a `key=value` entry",
            Expected::Comma => "`,`",
            Expected::CloseBracket => "`]`",
            Expected::CloseBrace => "`}`",
            Expected::Transform => "a transform (`NAME key=value ...`)",
            Expected::StudyName => "the study's name",
            Expected::KindName => "the kind's name",
            Expected::Description => "a description in double quotes",
            Expected::FileName => "a file name in double quotes",
            Expected::QuoteEnd => "a closing `\"`",
            Expected::EndOfLine => "the end of the line",
        }
    }
}

fn classify(rule: Rule) -> Option<Expected> {
    use Rule::*;
    Some(match rule {
        statement | kind | keyword | circuit_kw | description_kw | param_kw | node_kw | simulation_kw | metrics_kw | roles_kw
        | transform_kw | include_kw | study_kw | kinddef_kw | element | circuit_stmt | description_stmt | param_stmt | node_stmt
        | simulation_stmt | metrics_stmt | roles_stmt | transform_stmt | include_stmt | study_stmt | kinddef_stmt => Expected::Statement,
        circuit_name | circuit_tok => Expected::CircuitName,
        element_name | element_tok => Expected::ElementName,
        node_name | node_tok | port | ports => Expected::Node,
        arrow => Expected::Arrow,
        field | key => Expected::Setting,
        init_section | init_kw => Expected::Init,
        eq => Expected::Eq,
        value | item | list | map | text | btext => Expected::Value,
        entry | entry_key | path_name => Expected::Entry,
        study_name | study_tok => Expected::StudyName,
        kinddef_name | kinddef_tok => Expected::KindName,
        comma => Expected::Comma,
        close_bracket => Expected::CloseBracket,
        close_brace => Expected::CloseBrace,
        transform_body | transform_named | transform_name => Expected::Transform,
        description | desc_string => Expected::Description,
        include_path | path_string => Expected::FileName,
        quote_end => Expected::QuoteEnd,
        line_end | EOI => Expected::EndOfLine,
        string | string_body | ident => Expected::Value,
        _ => return None,
    })
}

/// Join phrases as "a, b or c".
fn join_or(words: &[&str]) -> String {
    match words {
        [] => String::new(),
        [one] => one.to_string(),
        [init @ .., last] => format!("{} or {last}", init.join(", ")),
    }
}

fn syntax_error(file: &Arc<SourceFile>, e: &pest::error::Error<Rule>) -> Diagnostic {
    let text = file.text.as_str();
    let pos = match e.location {
        InputLocation::Pos(p) => p,
        InputLocation::Span((s, _)) => s,
    }
    .min(text.len());
    let positives = match &e.variant {
        ErrorVariant::ParsingError { positives, .. } => positives.clone(),
        // pest's own limits (call depth, stack) end up here.
        ErrorVariant::CustomError { message } => {
            return Diagnostic::at(&Span::new(file, pos, pos), format!("the file is too complex to read ({message})"))
        }
    };
    let mut expected: Vec<Expected> = positives.into_iter().filter_map(classify).collect();
    expected.sort();
    expected.dedup();
    if expected.is_empty() {
        expected.push(Expected::Statement);
    }
    let words: Vec<&str> = expected.iter().map(|x| x.words()).collect();
    let expected_text = join_or(&words);

    // Rules that begin with a separator are reported where the separator starts.
    let pos = pos + text[pos..].len() - text[pos..].trim_start_matches([' ', '\t']).len();
    let rest = &text[pos..];
    let (len, found) = match rest.chars().next() {
        None => (0, "the end of the file".to_string()),
        Some('\n' | '\r') => (0, "the end of the line".to_string()),
        Some(c) if c.is_ascii_alphabetic() || c == '_' => {
            let n = rest.find(|c: char| !(c.is_ascii_alphanumeric() || c == '_')).unwrap_or(rest.len());
            (n, format!("`{}`", &rest[..n]))
        }
        Some(c) if c.is_control() || c == '\u{feff}' => (c.len_utf8(), format!("{c:?}")),
        Some(c) => (c.len_utf8(), format!("`{c}`")),
    };
    let span = Span::new(file, pos, pos + len);

    // Strings: an unknown escape or a missing closing quote.
    if expected.contains(&Expected::QuoteEnd) {
        if rest.starts_with('\\') {
            let esc: String = rest.chars().take(2).collect();
            let esc_span = Span::new(file, pos, pos + esc.len());
            return Diagnostic::at(&esc_span, format!("unknown escape `{esc}` in a string"))
                .label("expected one of \\\" \\\\ \\n \\t \\r \\u{hex}");
        }
        if rest.is_empty() || rest.starts_with(['\n', '\r']) {
            // Underline the string from its opening quote.
            let line_start = text[..pos].rfind(['\n', '\r']).map_or(0, |i| i + 1);
            let open = text[line_start..pos].find('"').map_or(pos, |i| line_start + i);
            return Diagnostic::at(&Span::new(file, open, pos), "unterminated string")
                .label("expected a closing `\"` before the end of the line");
        }
    }

    // `init` at the end of an element, with nothing after it.
    let before = text[..pos].trim_end_matches([' ', '\t']);
    if expected.contains(&Expected::Eq)
        && before.ends_with("init")
        && !before[..before.len() - 4].ends_with(|c: char| c.is_ascii_alphanumeric() || c == '_')
    {
        return Diagnostic::at(&span, format!("expected initial values after `init`, found {found}"))
            .label("expected `state=value` settings, e.g. `init V=27 ml`");
    }

    let d = Diagnostic::at(&span, format!("expected {expected_text}, found {found}")).label(format!("expected {expected_text}"));
    match statement_help(file, pos, &found) {
        Some(h) => d.help(h),
        None if expected.contains(&Expected::ElementName) => {
            d.help("an element is written `KIND NAME [node | from -> to] key=value ... [init ...]`")
        }
        None => d,
    }
}

/// A hint from the statement the error is in: a misspelt keyword, a stray indentation.
fn statement_help(file: &Arc<SourceFile>, pos: usize, found: &str) -> Option<String> {
    let (err_line, _) = file.line_col(pos);
    // The statement starts at the nearest line above (or at) the error that has content and
    // is not indented.
    let mut start_line = err_line;
    loop {
        let t = file.line_text(start_line);
        let content = !t.trim().is_empty() && !t.trim_start().starts_with('#');
        let indented = t.starts_with([' ', '\t']);
        if (content && !indented) || start_line == 1 {
            break;
        }
        start_line -= 1;
    }
    let first_text = file.line_text(start_line);
    let first_word: String = first_text.trim_start().chars().take_while(|c| c.is_ascii_alphanumeric() || *c == '_').collect();
    if !first_word.is_empty() && !KEYWORDS.contains(&first_word.as_str()) {
        if let Some(k) = closest(&first_word, KEYWORDS.iter().copied()) {
            return Some(format!("`{first_word}` is read as an element kind; did you mean the statement `{k}`?"));
        }
    }
    let line_text = file.line_text(err_line);
    if err_line != start_line && line_text.starts_with([' ', '\t']) {
        return Some(format!(
            "an indented line continues the statement on line {start_line}; start a new \
             statement at the beginning of a line"
        ));
    }
    if found == "`,`" {
        return Some("separate names and settings with spaces; commas belong inside `[...]` and `{...}`".to_string());
    }
    if found == "`:`" {
        return Some("settings are written `key=value` in `.cir` files".to_string());
    }
    None
}

// ---- from statements to a circuit -----------------------------------------------------------

/// Read a `.cir` circuit, following includes on the file system (relative to the file's name
/// as a path).
pub fn parse_circuit_cir(file: &Arc<SourceFile>) -> Result<CircuitAst, Diagnostic> {
    parse_circuit_cir_with(file, &mut |path: &Path| std::fs::read_to_string(path))
}

/// Read a `.cir` circuit, loading included files through `load` (tests and fuzzers pass one
/// that never touches the disk). A file that declares studies is a study file and refused
/// here (read it with [`parse_cir_file_with`]).
pub fn parse_circuit_cir_with(
    file: &Arc<SourceFile>,
    load: &mut dyn FnMut(&Path) -> std::io::Result<String>,
) -> Result<CircuitAst, Diagnostic> {
    let cf = parse_cir_file_with(file, load)?;
    if let Some((name, _)) = cf.studies.first() {
        return Err(Diagnostic::at(&name.span, format!("`{}` declares studies: it is a study file, not a circuit", file.name))
            .label("a study declaration")
            .help("run or check the study file itself (`circuitc run FILE`), or keep the circuit in a file of its own"));
    }
    Ok(cf.circuit)
}

/// A `.cir` file read whole: its circuit (includes followed) and its study declarations.
#[derive(Clone, Debug)]
pub struct CirFile {
    /// The circuit, includes followed.
    pub circuit: CircuitAst,
    /// `study` statements as the entries of a YAML study file's `studies:` mapping, in file
    /// order, spanned into the `.cir` file.
    pub studies: Vec<(Spanned<String>, Spanned<Tree>)>,
}

impl CirFile {
    /// The `studies:` mapping the study reader takes, if the file declares any.
    pub fn studies_tree(&self) -> Option<Spanned<Tree>> {
        let (first, last) = (self.studies.first()?, self.studies.last()?);
        let span = Span::new(&first.0.span.file, first.0.span.start, last.1.span.end);
        Some(Spanned::new(Tree::Map(self.studies.clone()), span))
    }
}

/// Read a `.cir` file that may declare studies (a study file) as well as a circuit, following
/// includes on the file system.
pub fn parse_cir_file(file: &Arc<SourceFile>) -> Result<CirFile, Diagnostic> {
    parse_cir_file_with(file, &mut |path: &Path| std::fs::read_to_string(path))
}

/// [`parse_cir_file`], loading included files through `load`.
pub fn parse_cir_file_with(file: &Arc<SourceFile>, load: &mut dyn FnMut(&Path) -> std::io::Result<String>) -> Result<CirFile, Diagnostic> {
    let doc = parse_document(file)?;
    if doc.statements.is_empty() {
        return Err(Diagnostic::at(&Span::new(file, 0, file.text.len()), "the file is empty")
            .label("expected a circuit: `param`, `node`, element lines (`KIND NAME node ...`), `simulation`"));
    }
    let mut ast = CircuitAst::empty(file);
    let key = path_key(Path::new(&file.name));
    let mut ctx = Includes {
        load,
        stack: vec![(key.clone(), file.name.clone())],
        seen: HashMap::from([(key, None)]),
        total_bytes: file.text.len(),
        included_name: None,
    };
    let mut header = Header::default();
    add_document(&doc, &mut ctx, &mut ast, Some(&mut header))?;
    // A file that only includes its circuit (a study file around `include "heart.cir"`) is
    // that circuit: it takes the name of the first included file that names one.
    if ast.name.is_none() && ast.description.is_none() {
        if let Some((name, description)) = ctx.included_name.take() {
            ast.name = Some(name);
            ast.description = description;
        }
    }
    check_circuit(&ast)?;
    // A study's body is level 2 of a YAML study file (`studies:` is level 1).
    for (_, body) in &header.studies {
        check_depth(body, 2)?;
    }
    Ok(CirFile { circuit: ast, studies: header.studies })
}

struct Includes<'a> {
    load: &'a mut dyn FnMut(&Path) -> std::io::Result<String>,
    /// The chain of files being read, main file first: (key, name).
    stack: Vec<(PathBuf, String)>,
    /// Every file read so far, with the include statement that brought it in.
    seen: HashMap<PathBuf, Option<Span>>,
    total_bytes: usize,
    /// Name and description of the first included file that names its circuit.
    included_name: Option<(Spanned<String>, Option<Spanned<String>>)>,
}

/// What only the main file says: the circuit's name and description, and the studies.
#[derive(Default)]
struct Header {
    name: Option<Span>,
    description: Option<Span>,
    studies: Vec<(Spanned<String>, Spanned<Tree>)>,
}

/// The identity of a file for cycle detection: its canonical path when it exists, else the
/// path with `.` and `..` folded.
fn path_key(path: &Path) -> PathBuf {
    if let Ok(p) = std::fs::canonicalize(path) {
        return p;
    }
    let mut out = PathBuf::new();
    for c in path.components() {
        match c {
            Component::CurDir => {}
            Component::ParentDir => {
                if !out.pop() {
                    out.push("..");
                }
            }
            other => out.push(other.as_os_str()),
        }
    }
    out
}

/// Add one document's statements to the circuit. `header` is `Some` for the main file, whose
/// `circuit` and `description` statements name the circuit; included files' are ignored.
fn add_document(doc: &Document, ctx: &mut Includes, ast: &mut CircuitAst, mut header: Option<&mut Header>) -> Result<(), Diagnostic> {
    for st in &doc.statements {
        match &st.kind {
            StatementKind::Circuit { name, description } => {
                if let Some(h) = header.as_deref_mut() {
                    if let Some(first) = &h.name {
                        return Err(Diagnostic::at(&st.span, "the circuit is named twice")
                            .label("second `circuit` statement")
                            .related(first, "first named here"));
                    }
                    h.name = Some(st.span.clone());
                    ast.name = Some(name.clone());
                    if let Some(d) = description {
                        set_description(h, ast, d, &st.span)?;
                    }
                } else if ctx.included_name.is_none() {
                    ctx.included_name = Some((name.clone(), description.clone()));
                }
            }
            StatementKind::Description(d) => {
                if let Some(h) = header.as_deref_mut() {
                    set_description(h, ast, d, &st.span)?;
                }
            }
            StatementKind::Params(fs) => {
                for (k, v) in fs {
                    ast.parameters.push((k.clone(), expect_scalar(v, &format!("parameter `{}`", k.value))?));
                }
            }
            StatementKind::Nodes(ns) => ast.nodes.extend(ns.iter().cloned()),
            StatementKind::Element(el) => {
                if ast.elements.len() >= MAX_ELEMENTS {
                    return Err(Diagnostic::at(&el.name.span, format!("more than {MAX_ELEMENTS} elements"))
                        .label(format!("a circuit may hold at most {MAX_ELEMENTS} elements")));
                }
                ast.elements.push(el.to_ast(&st.span));
            }
            StatementKind::Simulation(fs) => {
                for (k, v) in fs {
                    ast.simulation.push((k.clone(), expect_scalar(v, &format!("simulation setting `{}`", k.value))?));
                }
            }
            StatementKind::Metrics(fs) => ast.metrics.extend(fs.iter().cloned()),
            StatementKind::Roles(fs) => {
                for (k, v) in fs {
                    ast.roles.push((k.clone(), expect_scalar(v, &format!("role `{}`", k.value))?));
                }
            }
            StatementKind::Transform(t) => ast.transforms.push(t.clone()),
            StatementKind::Include(path) => include(doc, ctx, ast, path)?,
            StatementKind::Kind(k) => ast.kinds.push((k.name.clone(), k.body(&st.span))),
            StatementKind::Study(study) => match header.as_deref_mut() {
                Some(h) => h.studies.push((study.name.clone(), study.body(&st.span))),
                None => {
                    return Err(Diagnostic::at(&study.name.span, "a study declared in an included file")
                        .label("studies are read only from the file that is run")
                        .help("move the `study` statement into the main file"))
                }
            },
        }
    }
    Ok(())
}

fn set_description(h: &mut Header, ast: &mut CircuitAst, d: &Spanned<String>, at: &Span) -> Result<(), Diagnostic> {
    if let Some(first) = &h.description {
        return Err(Diagnostic::at(&d.span, "the circuit's description is given twice")
            .label("second description")
            .related(first, "first given here"));
    }
    h.description = Some(at.clone());
    ast.description = Some(d.clone());
    Ok(())
}

fn include(doc: &Document, ctx: &mut Includes, ast: &mut CircuitAst, path: &Spanned<String>) -> Result<(), Diagnostic> {
    let base = Path::new(&doc.file.name).parent().unwrap_or_else(|| Path::new(""));
    let target = base.join(&path.value);
    let key = path_key(&target);
    if let Some(i) = ctx.stack.iter().position(|(k, _)| *k == key) {
        let shown = target.display().to_string();
        let chain: Vec<&str> = ctx.stack[i..].iter().map(|(_, n)| n.as_str()).chain([shown.as_str()]).collect();
        return Err(Diagnostic::at(&path.span, format!("include cycle: `{}`", path.value)).label(format!("cycle: {}", chain.join(" -> "))));
    }
    if let Some(first) = ctx.seen.get(&key) {
        let d = Diagnostic::at(&path.span, format!("`{}` is included twice", path.value))
            .label("its elements and parameters are already in the circuit");
        return Err(match first {
            Some(span) => d.related(span, "first included here"),
            None => d,
        });
    }
    if ctx.stack.len() > MAX_INCLUDE_DEPTH {
        return Err(Diagnostic::at(&path.span, format!("includes nested deeper than {MAX_INCLUDE_DEPTH} levels"))
            .label("a circuit needs only a few levels of includes"));
    }
    if ctx.seen.len() >= MAX_INCLUDED_FILES {
        return Err(Diagnostic::at(&path.span, format!("more than {MAX_INCLUDED_FILES} files in one circuit"))
            .label("this include is one too many"));
    }
    let text = (ctx.load)(&target).map_err(|e| {
        Diagnostic::at(&path.span, format!("cannot read included file `{}`: {e}", target.display()))
            .label("expected a readable circuit file, relative to the including file")
    })?;
    ctx.total_bytes += text.len();
    if ctx.total_bytes > MAX_TOTAL_BYTES {
        return Err(Diagnostic::at(&path.span, format!("the circuit's files add up to more than {} MiB", MAX_TOTAL_BYTES >> 20))
            .label("this include is too much"));
    }
    let file = SourceFile::new(target.display().to_string(), text);
    ctx.seen.insert(key.clone(), Some(path.span.clone()));
    let ext = target.extension().and_then(|e| e.to_str()).unwrap_or("").to_ascii_lowercase();
    if ext == "yaml" || ext == "yml" {
        let sub = crate::circuit::parse_circuit_yaml(&file)?;
        if ctx.included_name.is_none() {
            ctx.included_name = sub.name.clone().map(|n| (n, sub.description.clone()));
        }
        if ast.elements.len() + sub.elements.len() > MAX_ELEMENTS {
            let el = &sub.elements[MAX_ELEMENTS.saturating_sub(ast.elements.len())];
            return Err(Diagnostic::at(&el.name.span, format!("more than {MAX_ELEMENTS} elements")));
        }
        ast.parameters.extend(sub.parameters);
        ast.nodes.extend(sub.nodes);
        ast.kinds.extend(sub.kinds);
        ast.elements.extend(sub.elements);
        ast.simulation.extend(sub.simulation);
        ast.metrics.extend(sub.metrics);
        ast.roles.extend(sub.roles);
        ast.transforms.extend(sub.transforms);
        return Ok(());
    }
    let sub = parse_document(&file)?;
    ctx.stack.push((key, file.name.clone()));
    let result = add_document(&sub, ctx, ast, None);
    ctx.stack.pop();
    result
}

/// The checks the YAML reader makes by the shape of its mappings: no name defined twice.
fn check_circuit(ast: &CircuitAst) -> Result<(), Diagnostic> {
    check_unique_names(ast.parameters.iter().map(|(k, _)| k), "parameter")?;
    check_unique_nodes(&ast.nodes)?;
    check_unique_names(ast.elements.iter().map(|e| &e.name), "element")?;
    check_unique_names(ast.kinds.iter().map(|(k, _)| k), "element kind")?;
    // A kind's definition is level 2 of a YAML circuit file (`kinds:` is level 1).
    for (_, body) in &ast.kinds {
        check_depth(body, 2)?;
    }
    for el in &ast.elements {
        check_unique_keys(&el.fields, "field")?;
        // As in YAML, where `kind:` says what the element is and so cannot be a setting too.
        if let Some((k, _)) = el.fields.iter().find(|(k, _)| k.value == "kind") {
            return Err(Diagnostic::at(&k.span, format!("element `{}` has a setting named `kind`", el.name.value))
                .label("an element's kind is the first word of its line")
                .related(&el.kind.span, "its kind"));
        }
    }
    // Nesting as YAML counts it (the file's mapping is level 0), so that every circuit read
    // here can be written as YAML: metrics values and transforms at level 2, element fields at 3.
    for (_, v) in &ast.metrics {
        check_depth(v, 2)?;
    }
    for t in &ast.transforms {
        check_depth(t, 2)?;
    }
    for el in &ast.elements {
        for (_, v) in &el.fields {
            check_depth(v, 3)?;
        }
    }
    check_unique_names(ast.simulation.iter().map(|(k, _)| k), "simulation setting")?;
    check_unique_keys(&ast.metrics, "metrics setting")?;
    check_unique_names(ast.roles.iter().map(|(k, _)| k), "role")?;
    Ok(())
}

fn check_depth(t: &Spanned<Tree>, depth: usize) -> Result<(), Diagnostic> {
    if depth > MAX_DEPTH {
        return Err(
            Diagnostic::at(&t.span, format!("nesting deeper than {MAX_DEPTH} levels")).label("a circuit file needs only a few levels")
        );
    }
    match &t.value {
        Tree::List(items) => items.iter().try_for_each(|i| check_depth(i, depth + 1)),
        Tree::Map(entries) => entries.iter().try_for_each(|(_, v)| check_depth(v, depth + 1)),
        Tree::Null | Tree::Scalar(_) => Ok(()),
    }
}

/// Whether `s` as a whole matches `rule` (one of the `*_main` rules): for the writer, to
/// check that a value can be written without quotes.
pub(crate) fn parses_whole(rule: Rule, s: &str) -> bool {
    CirParser::parse(rule, s).is_ok()
}
