//! The `.cir` writer: a circuit, study file or `.cir` document as statements of the text
//! language, in the canonical spacing and wrapping.

use super::layout::{join_span, needs_escape, pack, quoted, run_max, runs, Out, LINE_WIDTH};
use crate::circuit::CircuitAst;
use crate::dsl::{
    self, parses_whole, Document, ElementStmt, Field, Ports, Rule, Statement, StatementKind, StudyStmt, KEYWORDS, MAX_PAREN_DEPTH,
};
use crate::source::{SourceFile, Span, Spanned};
use crate::tree::Tree;
use std::sync::Arc;

/// The circuit as `.cir` text, in the canonical layout, with the comments of its file.
pub fn to_cir(ast: &CircuitAst) -> String {
    let statements = statements_of(ast);
    write_statements(&ast.file, &statements, true)
}

/// A study file as `.cir` text: the circuit's statements, then one `study` statement per
/// study. `None` when a study's body is not a mapping (the study reader refuses that anyway).
pub fn to_cir_study(ast: &CircuitAst, studies: &[(Spanned<String>, Spanned<Tree>)]) -> Option<String> {
    let mut statements = statements_of(ast);
    for (name, body) in studies {
        let st = StudyStmt::from_tree(name, body)?;
        statements.push(Statement { span: join_span(&name.span, &body.span), kind: StatementKind::Study(st) });
    }
    Some(write_statements(&ast.file, &statements, true))
}

/// Whether `.cir` text stays within the reader's line limit (a name or value longer than that
/// cannot be written as one line, and quoted text cannot be wrapped).
pub fn cir_fits(text: &str) -> bool {
    text.lines().all(|l| l.len() <= dsl::MAX_LINE_BYTES)
}

/// A `.cir` document reformatted: same statements in the same order (includes stay includes),
/// canonical spacing and wrapping, comments and single blank lines kept.
pub fn format_document(doc: &Document) -> String {
    write_statements(&doc.file, &doc.statements, false)
}

/// The statements that say what a circuit says: one per parameter and element, one for the
/// nodes, the simulation settings and the metrics.
pub fn statements_of(ast: &CircuitAst) -> Vec<Statement> {
    let file = &ast.file;
    let mut out = Vec::new();
    match (&ast.name, &ast.description) {
        (Some(n), d) => out.push(Statement {
            span: d.as_ref().map_or(n.span.clone(), |d| join_span(&n.span, &d.span)),
            kind: StatementKind::Circuit { name: n.clone(), description: d.clone() },
        }),
        (None, Some(d)) => out.push(Statement { span: d.span.clone(), kind: StatementKind::Description(d.clone()) }),
        (None, None) => {}
    }
    for (k, v) in &ast.parameters {
        out.push(Statement { span: join_span(&k.span, &v.span), kind: StatementKind::Params(vec![scalar_field(k, v)]) });
    }
    if let (Some(a), Some(b)) = (ast.nodes.first(), ast.nodes.last()) {
        out.push(Statement { span: join_span(&a.span, &b.span), kind: StatementKind::Nodes(ast.nodes.clone()) });
    }
    for (name, body) in &ast.kinds {
        // A definition that is not a mapping is refused by the model crate; written as an
        // empty one, the round-trip check of the writer reports the loss.
        let st = StudyStmt::from_tree(name, body).unwrap_or(StudyStmt { name: name.clone(), description: None, fields: Vec::new() });
        out.push(Statement { span: join_span(&name.span, &body.span), kind: StatementKind::Kind(st) });
    }
    for el in &ast.elements {
        out.push(Statement { span: el.span.clone(), kind: StatementKind::Element(ElementStmt::from_ast(el)) });
    }
    let fields_span = |fs: &[Field]| match (fs.first(), fs.last()) {
        (Some(a), Some(b)) => join_span(&a.0.span, &b.1.span),
        _ => Span::new(file, 0, 0),
    };
    if !ast.simulation.is_empty() {
        let fs: Vec<Field> = ast.simulation.iter().map(|(k, v)| scalar_field(k, v)).collect();
        out.push(Statement { span: fields_span(&fs), kind: StatementKind::Simulation(fs) });
    }
    if !ast.metrics.is_empty() {
        out.push(Statement { span: fields_span(&ast.metrics), kind: StatementKind::Metrics(ast.metrics.clone()) });
    }
    if !ast.roles.is_empty() {
        let fs: Vec<Field> = ast.roles.iter().map(|(k, v)| scalar_field(k, v)).collect();
        out.push(Statement { span: fields_span(&fs), kind: StatementKind::Roles(fs) });
    }
    for t in &ast.transforms {
        out.push(Statement { span: t.span.clone(), kind: StatementKind::Transform(t.clone()) });
    }
    out
}

fn scalar_field(k: &Spanned<String>, v: &Spanned<String>) -> Field {
    (k.clone(), Spanned::new(Tree::Scalar(v.value.clone()), v.span.clone()))
}

/// Which group a statement belongs to; when writing a syntax tree, a blank line separates
/// groups.
fn group(kind: &StatementKind) -> u8 {
    match kind {
        StatementKind::Circuit { .. } | StatementKind::Description(_) => 0,
        StatementKind::Params(_) => 1,
        StatementKind::Nodes(_) => 2,
        StatementKind::Element(_) => 3,
        StatementKind::Simulation(_) | StatementKind::Metrics(_) | StatementKind::Roles(_) => 4,
        StatementKind::Transform(_) => 5,
        StatementKind::Include(_) => 6,
        StatementKind::Study(_) => 7,
        StatementKind::Kind(_) => 8,
    }
}

fn write_statements(file: &Arc<SourceFile>, statements: &[Statement], groups: bool) -> String {
    let mut out = Out::new(file, false);
    let runs = runs(&out, statements.iter().map(|s| Some(&s.span)));
    // Kinds line up within a run of elements.
    let widths = run_max(
        &runs,
        statements.iter().map(|s| match &s.kind {
            StatementKind::Element(e) => Some(cir_kind(&e.kind.value).chars().count()),
            _ => None,
        }),
    );
    for (i, st) in statements.iter().enumerate() {
        // Studies are long statements: a blank line between any two.
        let study = matches!(st.kind, StatementKind::Study(_) | StatementKind::Kind(_));
        let blank = groups && i > 0 && (group(&st.kind) != group(&statements[i - 1].kind) || study);
        let lines = match &st.kind {
            StatementKind::Element(el) => element_lines(el, widths[i]),
            other => statement_lines(other),
        };
        out.item(Some(&st.span), "", &lines, blank);
    }
    out.finish()
}

/// Continuation lines are indented by four spaces.
const CONT: &str = "    ";

fn element_lines(el: &ElementStmt, kind_width: usize) -> Vec<String> {
    let kind = cir_kind(&el.kind.value);
    let mut head = format!("{kind:<kind_width$} {}", cir_name(&el.name.value));
    match &el.ports {
        Ports::None => {}
        Ports::One(n) => {
            head.push(' ');
            head.push_str(&cir_port(&n.value));
        }
        Ports::Two(a, b) => {
            head.push_str(&format!(" {} -> {}", cir_port(&a.value), cir_port(&b.value)));
        }
    }
    let mut tokens: Vec<String> = el.fields.iter().map(cir_field).collect();
    if let Some(init) = &el.init {
        // The initial values stay together on one line when they fit on one.
        let values: Vec<String> = init.fields.iter().map(cir_field).collect();
        let whole = format!("init {}", values.join("  "));
        if CONT.len() + whole.chars().count() <= LINE_WIDTH {
            tokens.push(whole);
        } else {
            for (i, v) in values.into_iter().enumerate() {
                tokens.push(if i == 0 { format!("init {v}") } else { v });
            }
        }
    }
    pack(head, &tokens, "  ", CONT)
}

fn statement_lines(kind: &StatementKind) -> Vec<String> {
    match kind {
        StatementKind::Circuit { name, description } => {
            let mut line = format!("circuit {}", cir_name(&name.value));
            if let Some(d) = description {
                line.push(' ');
                line.push_str(&cir_quoted(&d.value));
            }
            vec![line]
        }
        StatementKind::Description(d) => vec![format!("description {}", cir_quoted(&d.value))],
        StatementKind::Params(fs) => {
            // `param a = 1  b = 2`: settings two spaces apart, like an element's.
            let tokens: Vec<String> = fs.iter().map(|(k, v)| format!("{} = {}", cir_name(&k.value), cir_value(&v.value))).collect();
            pack_fields("param", &tokens)
        }
        StatementKind::Nodes(ns) => {
            let tokens: Vec<String> = ns.iter().map(|n| cir_name(&n.value)).collect();
            pack("node".to_string(), &tokens, " ", CONT)
        }
        StatementKind::Simulation(fs) => {
            let tokens: Vec<String> = fs.iter().map(cir_field).collect();
            pack_fields("simulation", &tokens)
        }
        StatementKind::Metrics(fs) => {
            let tokens: Vec<String> = fs.iter().map(cir_field).collect();
            pack_fields("metrics", &tokens)
        }
        StatementKind::Roles(fs) => {
            let tokens: Vec<String> = fs.iter().map(cir_field).collect();
            pack_fields("roles", &tokens)
        }
        StatementKind::Transform(t) => match &t.value {
            Tree::Map(m) if m.len() == 1 && m[0].0.value != "null" && is_ident(&m[0].0.value) && matches!(m[0].1.value, Tree::Map(_)) => {
                let fs = match &m[0].1.value {
                    Tree::Map(fs) => fs,
                    _ => unreachable!("checked above"),
                };
                let tokens: Vec<String> = fs.iter().map(cir_field).collect();
                pack_fields(&format!("transform {}", m[0].0.value), &tokens)
            }
            // A bare word after `transform` would be read as a transform's name.
            Tree::Scalar(s) => vec![format!("transform {}", cir_quoted(s))],
            other => vec![format!("transform {}", cir_item(other))],
        },
        StatementKind::Include(p) => vec![format!("include {}", cir_quoted(&p.value))],
        StatementKind::Study(st) => study_lines("study", st),
        StatementKind::Kind(st) => study_lines("kind", st),
        StatementKind::Element(el) => element_lines(el, 0),
    }
}

/// `study NAME "description"` and its settings, packed like an element's; a mapping or list
/// too long for a line of its own is written one entry per line.
fn study_lines(keyword: &str, st: &StudyStmt) -> Vec<String> {
    let mut lines = vec![format!("{keyword} {}", cir_name(&st.name.value))];
    if let Some(d) = &st.description {
        lines[0].push(' ');
        lines[0].push_str(&cir_quoted(&d.value));
    }
    for f in &st.fields {
        let one = cir_field(f);
        let last = lines.last_mut().expect("a line");
        if last.chars().count() + 2 + one.chars().count() <= LINE_WIDTH {
            last.push_str("  ");
            last.push_str(&one);
        } else if CONT.len() + one.chars().count() <= LINE_WIDTH || !matches!(f.1.value, Tree::Map(_) | Tree::List(_)) {
            lines.push(format!("{CONT}{one}"));
        } else {
            lines.extend(cir_block_lines(&format!("{CONT}{}=", cir_name(&f.0.value)), &f.1.value, CONT));
        }
    }
    lines
}

/// A list or mapping over several lines: `prefix{` (or `[`), an entry per line indented
/// under `indent`, then the closing bracket at `indent`. Entries that fit stay on one line; a
/// collection of scalars is packed into as few lines as fit instead.
fn cir_block_lines(prefix: &str, t: &Tree, indent: &str) -> Vec<String> {
    let inner = format!("{indent}    ");
    let (open, close, items): (&str, &str, Vec<(String, &Tree)>) = match t {
        Tree::Map(entries) => ("{", "}", entries.iter().map(|(k, v)| (format!("{}=", cir_key(&k.value)), &v.value)).collect()),
        Tree::List(items) => ("[", "]", items.iter().map(|i| (String::new(), &i.value)).collect()),
        other => return vec![format!("{prefix}{}", cir_item(other))],
    };
    let n = items.len();
    if items.iter().all(|(_, v)| !matches!(v, Tree::Map(_) | Tree::List(_))) {
        // Scalars only (a cohort's observations): packed, continuation lines under `indent`.
        let tokens: Vec<String> =
            items.iter().enumerate().map(|(i, (key, v))| format!("{key}{}{}", cir_item(v), if i + 1 < n { "," } else { close })).collect();
        let Some((first, rest)) = tokens.split_first() else { return vec![format!("{prefix}{open}{close}")] };
        return pack(format!("{prefix}{open}{first}"), rest, " ", &inner);
    }
    let mut lines = vec![format!("{prefix}{open}")];
    for (i, (key, v)) in items.into_iter().enumerate() {
        let comma = if i + 1 < n { "," } else { "" };
        let one = format!("{inner}{key}{}{comma}", cir_item(v));
        if one.chars().count() <= LINE_WIDTH || !matches!(v, Tree::Map(_) | Tree::List(_)) {
            lines.push(one);
        } else {
            let mut block = cir_block_lines(&format!("{inner}{key}"), v, &inner);
            if let Some(l) = block.last_mut() {
                l.push_str(comma);
            }
            lines.extend(block);
        }
    }
    lines.push(format!("{indent}{close}"));
    lines
}

fn pack_fields(head: &str, tokens: &[String]) -> Vec<String> {
    match tokens.split_first() {
        Some((first, rest)) => pack(format!("{head} {first}"), rest, "  ", CONT),
        None => vec![head.to_string()],
    }
}

fn cir_field((k, v): &Field) -> String {
    format!("{}={}", cir_name(&k.value), cir_value(&v.value))
}

fn is_ident(s: &str) -> bool {
    parses_whole(Rule::ident_main, s)
}

/// A name: bare when it is an identifier, quoted otherwise.
fn cir_name(s: &str) -> String {
    if is_ident(s) {
        s.to_string()
    } else {
        cir_quoted(s)
    }
}

/// An element kind: statement keywords must be quoted.
fn cir_kind(s: &str) -> String {
    if is_ident(s) && !KEYWORDS.contains(&s) {
        s.to_string()
    } else {
        cir_quoted(s)
    }
}

/// A node by position: the word `init` would start the initial values.
fn cir_port(s: &str) -> String {
    if is_ident(s) && s != "init" {
        s.to_string()
    } else {
        cir_quoted(s)
    }
}

/// Deepest nesting of parentheses in `s` (past the limit the reader refuses it unquoted).
fn paren_depth(s: &str) -> usize {
    let (mut d, mut max) = (0usize, 0usize);
    for b in s.bytes() {
        match b {
            b'(' => {
                d += 1;
                max = max.max(d);
            }
            b')' => d = d.saturating_sub(1),
            _ => {}
        }
    }
    max
}

/// Whether a scalar may be written without quotes, before asking the grammar: no line breaks
/// or other control characters (they would be invisible or break the line), not the word `null`,
/// not nested deeper than the reader accepts.
fn bare_ok(s: &str) -> bool {
    s != "null" && !s.chars().any(|c| c.is_control() || needs_escape(c)) && paren_depth(s) <= MAX_PAREN_DEPTH
}

/// A value after `key=`: bare when it reads back as itself.
fn cir_value(t: &Tree) -> String {
    match t {
        Tree::Scalar(s) if bare_ok(s) && parses_whole(Rule::text_main, s) => s.clone(),
        Tree::Scalar(s) => cir_quoted(s),
        other => cir_item(other),
    }
}

/// A value inside brackets.
fn cir_item(t: &Tree) -> String {
    match t {
        Tree::Null => "null".to_string(),
        Tree::Scalar(s) if bare_ok(s) && parses_whole(Rule::btext_main, s) => s.clone(),
        Tree::Scalar(s) => cir_quoted(s),
        Tree::List(items) => format!("[{}]", items.iter().map(|i| cir_item(&i.value)).collect::<Vec<_>>().join(", ")),
        Tree::Map(entries) => format!(
            "{{{}}}",
            entries.iter().map(|(k, v)| format!("{}={}", cir_key(&k.value), cir_item(&v.value))).collect::<Vec<_>>().join(", ")
        ),
    }
}

/// A key inside braces: a parameter path (`RV.Emax`) may stay bare there.
fn cir_key(s: &str) -> String {
    if parses_whole(Rule::path_main, s) {
        s.to_string()
    } else {
        cir_name(s)
    }
}

fn cir_quoted(s: &str) -> String {
    quoted(s, |n| format!("\\u{{{n:x}}}"))
}
