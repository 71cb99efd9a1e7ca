//! Writing circuits back out: a [`CircuitAst`] as YAML or as `.cir` text, in one canonical
//! layout, and `circuitc fmt` for both formats.
//!
//! The layout is fixed so that formatting is stable (formatting a formatted file changes
//! nothing): sections in the order name, description, parameters, nodes, elements,
//! simulation, metrics, transforms; entries in file order; lines wrapped before
//! [`LINE_WIDTH`] columns. Comments of the file being written are kept: a comment above an
//! entry stays above it, a comment at the end of an entry's line stays at the end of its
//! (last) line, and single blank lines between entries are kept. Reading the output back gives
//! the same syntax tree ([`circuit_eq`]).

use crate::circuit::{circuit_from_tree, expect_map, expect_scalar, STUDY_KEYS};
use crate::circuit::{parse_circuit_yaml, CircuitAst, ElementAst};
use crate::diagnostic::Diagnostic;
use crate::dsl::{
    self, parses_whole, Document, ElementStmt, Field, Ports, Rule, Statement, StatementKind, StudyStmt, KEYWORDS, MAX_PAREN_DEPTH,
};
use crate::source::{SourceFile, Span, Spanned};
use crate::tree::{parse_yaml, Tree};
use std::sync::Arc;

/// A study file's entries: study names and their bodies, as in YAML's `studies:` mapping.
pub type Studies = Vec<(Spanned<String>, Spanned<Tree>)>;

/// Lines are wrapped before this many columns where they can be.
pub const LINE_WIDTH: usize = 100;

/// Which front end a file name asks for.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Format {
    /// YAML (`.yaml`, `.yml`).
    Yaml,
    /// The compact text language (`.cir`).
    Cir,
}

impl Format {
    /// `.cir` is the text language; everything else (`.yaml`, `.yml`, no extension) is YAML.
    pub fn of(name: &str) -> Format {
        let ext = std::path::Path::new(name).extension().and_then(|e| e.to_str()).unwrap_or("");
        if ext.eq_ignore_ascii_case("cir") {
            Format::Cir
        } else {
            Format::Yaml
        }
    }

    /// The format an output file's name asks for: only `.cir`, `.yaml` and `.yml` count.
    pub fn of_output(name: &str) -> Option<Format> {
        let ext = std::path::Path::new(name).extension().and_then(|e| e.to_str()).unwrap_or("").to_ascii_lowercase();
        match ext.as_str() {
            "cir" => Some(Format::Cir),
            "yaml" | "yml" => Some(Format::Yaml),
            _ => None,
        }
    }
}

/// A circuit written in `format`, checked to read back as the same circuit (a file named
/// `name` is what the text is for; includes were followed when the circuit was read, so the
/// text has none).
pub fn write_checked(ast: &CircuitAst, format: Format, name: &str) -> Result<String, Diagnostic> {
    let (text, again) = match format {
        Format::Cir => {
            let text = to_cir(ast);
            if text.lines().all(|l| l.trim().is_empty() || l.trim_start().starts_with('#')) {
                return Err(Diagnostic::new("the circuit is empty").label("a `.cir` file needs at least one statement"));
            }
            if !cir_fits(&text) {
                return Err(Diagnostic::new("the circuit cannot be written as `.cir`: a name or value is too long")
                    .label(format!("a line of a `.cir` file holds at most {} bytes", dsl::MAX_LINE_BYTES)));
            }
            let file = SourceFile::new(name, text.clone());
            let again = dsl::parse_circuit_cir_with(&file, &mut |p: &std::path::Path| {
                Err(std::io::Error::other(format!("unexpected include of {}", p.display())))
            });
            (text, again)
        }
        Format::Yaml => {
            let text = to_yaml(ast);
            let again = parse_circuit_yaml(&SourceFile::new(name, text.clone()));
            (text, again)
        }
    };
    match again {
        Ok(a) if circuit_eq(ast, &a) => Ok(text),
        Ok(_) => Err(internal(name, "the written text reads back as a different circuit")),
        Err(d) => Err(internal(name, &format!("the written text does not read back: {}", d.message))),
    }
}

/// A study file (circuit and studies) written in `format`, checked to read back as the same
/// circuit and studies. The circuit is embedded: a YAML file's `circuit: FILE` is read and
/// written out in full, as `convert` follows a `.cir` file's includes.
pub fn write_study_checked(
    ast: &CircuitAst,
    studies: &[(Spanned<String>, Spanned<Tree>)],
    format: Format,
    name: &str,
) -> Result<String, Diagnostic> {
    let text = match format {
        Format::Cir => {
            let text = to_cir_study(ast, studies)
                .ok_or_else(|| Diagnostic::new("a study is not a mapping").label("expected `NAME: {sweep: ..., ...}` for every study"))?;
            if !cir_fits(&text) {
                return Err(Diagnostic::new("the study file cannot be written as `.cir`: a name or value is too long")
                    .label(format!("a line of a `.cir` file holds at most {} bytes", dsl::MAX_LINE_BYTES)));
            }
            text
        }
        Format::Yaml => to_yaml_study(ast, studies),
    };
    let file = SourceFile::new(name, text.clone());
    let again = match format {
        Format::Cir => dsl::parse_cir_file_with(&file, &mut |p: &std::path::Path| {
            Err(std::io::Error::other(format!("unexpected include of {}", p.display())))
        })
        .map(|c| Some((c.circuit, c.studies))),
        Format::Yaml => parse_study_parts(&file),
    };
    match again {
        Ok(Some((a, s))) if circuit_eq(ast, &a) && s.as_slice() == studies => Ok(text),
        Ok(_) => Err(internal(name, "the written text reads back as a different study file")),
        Err(d) => Err(internal(name, &format!("the written text does not read back: {}", d.message))),
    }
}

/// A study file's circuit and studies, read from either format (a YAML file's `circuit: FILE`
/// is read from disk, and its top-level `transforms` join the circuit's, as the study reader
/// applies them); `None` for a circuit file. Only the syntax is checked here.
pub fn parse_study_parts(file: &Arc<SourceFile>) -> Result<Option<(CircuitAst, Studies)>, Diagnostic> {
    if Format::of(&file.name) == Format::Cir {
        let cf = dsl::parse_cir_file(file)?;
        return Ok((!cf.studies.is_empty()).then_some((cf.circuit, cf.studies)));
    }
    let tree = parse_yaml(file)?;
    let Tree::Map(top) = &tree.value else { return Ok(None) };
    let Some((_, studies)) = top.iter().find(|(k, _)| k.value == "studies") else { return Ok(None) };
    if let Some((k, _)) = top.iter().find(|(k, _)| k.value == "set") {
        // `set` overrides values of the named circuit; the text language has no statement for it.
        return Err(Diagnostic::at(&k.span, "a study file with `set:` cannot be converted")
            .label("the compact language has no `set` statement")
            .help("write the values into the circuit file (or a copy of it) instead"));
    }
    let studies = expect_map(studies, "`studies`", "study names mapped to their definitions")?.to_vec();
    let ast = match top.iter().find(|(k, _)| k.value == "circuit") {
        Some((_, v)) => {
            let rel = expect_scalar(v, "`circuit`")?;
            let path = std::path::Path::new(&file.name).parent().unwrap_or(std::path::Path::new(".")).join(&rel.value);
            let circuit = crate::read_source(&path).map_err(|d| {
                Diagnostic::at(&rel.span, d.message).label("expected a path to a circuit file, relative to this study file")
            })?;
            let mut ast = parse_circuit_file(&circuit)?;
            for (k, v) in top {
                if k.value == "transforms" {
                    ast.transforms.extend(crate::circuit::expect_list(v, "`transforms`")?.iter().cloned());
                }
            }
            ast
        }
        None => circuit_from_tree(file, &tree, STUDY_KEYS)?,
    };
    Ok(Some((ast, studies)))
}

/// [`format_file`], checked to say the same as the original.
pub fn format_checked(file: &Arc<SourceFile>) -> Result<String, Diagnostic> {
    let text = format_file(file)?;
    let again = SourceFile::new(file.name.clone(), text.clone());
    let same = match Format::of(&file.name) {
        Format::Cir => {
            let before = dsl::parse_document(file)?;
            match dsl::parse_document(&again) {
                Ok(after) => before.statements == after.statements,
                Err(d) => return Err(internal(&file.name, &d.message)),
            }
        }
        Format::Yaml => {
            let before = parse_circuit_yaml(file)?;
            match parse_circuit_yaml(&again) {
                Ok(after) => circuit_eq(&before, &after),
                Err(d) => return Err(internal(&file.name, &d.message)),
            }
        }
    };
    if same {
        Ok(text)
    } else {
        Err(internal(&file.name, "formatting would change what the file says"))
    }
}

/// A bug in a writer: refuse to write rather than write something wrong.
fn internal(name: &str, what: &str) -> Diagnostic {
    Diagnostic::new(format!("internal error writing `{name}`: {what}")).label("nothing was written; please report this with the input file")
}

/// Read a circuit file of either format, chosen by its name's extension (`.cir` for the text
/// language, anything else as YAML). Includes in `.cir` files are followed on disk.
pub fn parse_circuit_file(file: &Arc<SourceFile>) -> Result<CircuitAst, Diagnostic> {
    match Format::of(&file.name) {
        Format::Cir => dsl::parse_circuit_cir(file),
        Format::Yaml => parse_circuit_yaml(file),
    }
}

/// Whether two circuits say the same thing: same names, values, fields and order, wherever
/// (in whichever file and format) they were written.
pub fn circuit_eq(a: &CircuitAst, b: &CircuitAst) -> bool {
    a.name == b.name
        && a.description == b.description
        && a.parameters == b.parameters
        && a.nodes == b.nodes
        && a.kinds == b.kinds
        && a.elements.len() == b.elements.len()
        && a.elements.iter().zip(&b.elements).all(|(x, y)| element_eq(x, y))
        && a.simulation == b.simulation
        && a.metrics == b.metrics
        && a.roles == b.roles
        && a.transforms == b.transforms
}

fn element_eq(a: &ElementAst, b: &ElementAst) -> bool {
    a.name == b.name && a.kind == b.kind && a.fields == b.fields
}

/// The formatted text of a circuit file, in its own format (`circuitc fmt`). A `.cir` file is
/// formatted statement by statement (includes stay includes); a YAML file is rewritten from
/// its syntax tree.
pub fn format_file(file: &Arc<SourceFile>) -> Result<String, Diagnostic> {
    match Format::of(&file.name) {
        Format::Cir => Ok(format_document(&dsl::parse_document(file)?)),
        Format::Yaml => {
            let tree = parse_yaml(file)?;
            if let Tree::Map(top) = &tree.value {
                if let Some((k, _)) = top.iter().find(|(k, _)| k.value == "studies") {
                    return Err(Diagnostic::at(&k.span, "YAML study files cannot be formatted yet")
                        .label("only circuit files (and `.cir` study files) are formatted"));
                }
            }
            Ok(to_yaml(&parse_circuit_yaml(file)?))
        }
    }
}

/// The comments of a file, by its format.
pub fn comments_of(file: &Arc<SourceFile>) -> Vec<Span> {
    match Format::of(&file.name) {
        Format::Cir => dsl::comments(file),
        Format::Yaml => yaml_comments(file),
    }
}

// ---- placing comments ------------------------------------------------------------------------

/// The output buffer, which places the source file's comments and blank lines around the
/// entries written from it.
struct Out<'a> {
    buf: String,
    /// Whether the output is YAML, whose comments may hold only printable characters.
    yaml: bool,
    src: &'a Arc<SourceFile>,
    comments: Vec<Span>,
    next: usize,
    /// Source offset up to which comments and blank lines have been accounted for.
    cursor: usize,
}

impl<'a> Out<'a> {
    fn new(src: &'a Arc<SourceFile>, yaml: bool) -> Out<'a> {
        let mut comments = comments_of(src);
        comments.sort_by_key(|c| c.start);
        Out { buf: String::new(), yaml, src, comments, next: 0, cursor: 0 }
    }

    fn in_src<'s>(&self, span: Option<&'s Span>) -> Option<&'s Span> {
        span.filter(|s| Arc::ptr_eq(&s.file, self.src))
    }

    /// Whether the source has an empty line between offsets `a` and `b`.
    fn blank_between(&self, a: usize, b: usize) -> bool {
        let Some(region) = self.src.text.get(a..b) else {
            return false;
        };
        let parts: Vec<&str> = region.split('\n').collect();
        parts.len() >= 3 && parts[1..parts.len() - 1].iter().any(|l| l.trim().is_empty())
    }

    /// The offset of the line break ending the line that holds `offset`.
    fn eol(&self, offset: usize) -> usize {
        let text = &self.src.text;
        let offset = offset.min(text.len());
        text.get(offset..).and_then(|t| t.find('\n')).map_or(text.len(), |n| offset + n)
    }

    fn blank(&mut self) {
        if !self.buf.is_empty() && !self.buf.ends_with("\n\n") {
            self.buf.push('\n');
        }
    }

    /// A comment's text as it will be written.
    fn comment(&self, i: usize) -> String {
        let text = self.comments[i].text().trim_end();
        if self.yaml {
            text.chars().map(|c| if needs_escape(c) && c != '\t' { '\u{fffd}' } else { c }).collect()
        } else {
            text.to_string()
        }
    }

    fn comment_line(&mut self, indent: &str, i: usize) {
        let c = self.comment(i);
        self.buf.push_str(indent);
        self.buf.push_str(&c);
        self.buf.push('\n');
    }

    /// Write the comments that come before `start`, each on its own line. Returns whether a
    /// requested blank line is still to be written.
    fn leading(&mut self, start: usize, indent: &str, mut blank: bool) -> bool {
        while self.next < self.comments.len() && self.comments[self.next].start < start {
            let c = self.comments[self.next].clone();
            if blank || self.blank_between(self.cursor, c.start) {
                self.blank();
            }
            blank = false;
            self.comment_line(indent, self.next);
            self.cursor = self.cursor.max(c.end);
            self.next += 1;
        }
        blank
    }

    /// A section header (`parameters:`) before the entry at `first`: the entry's leading
    /// comments go above the header.
    fn header(&mut self, line: &str, first: Option<&Span>) {
        let mut blank = true;
        if let Some(s) = self.in_src(first) {
            blank = self.leading(s.start, "", blank);
            let start = s.start.min(self.src.text.len());
            let line_start = self.src.text[..start].rfind('\n').unwrap_or(0);
            if self.blank_between(self.cursor, line_start) {
                blank = true;
            }
            self.cursor = self.cursor.max(line_start);
        }
        if blank {
            self.blank();
        }
        self.buf.push_str(line);
        self.buf.push('\n');
    }

    /// One entry, already laid out as lines (without indentation).
    fn item(&mut self, span: Option<&Span>, indent: &str, lines: &[String], blank: bool) {
        let mut blank = blank;
        let mut trailing = None;
        if let Some(s) = self.in_src(span) {
            blank = self.leading(s.start, indent, blank);
            if self.blank_between(self.cursor, s.start) {
                blank = true;
            }
            let eol = self.eol(s.end.max(s.start));
            let first = self.next;
            while self.next < self.comments.len() && self.comments[self.next].start < eol {
                self.next += 1;
            }
            if blank {
                self.blank();
                blank = false;
            }
            match self.next - first {
                0 => {}
                1 => trailing = Some(self.comment(first)),
                _ => {
                    for i in first..self.next {
                        self.comment_line(indent, i);
                    }
                }
            }
            self.cursor = self.cursor.max(eol);
        }
        if blank {
            self.blank();
        }
        for (i, line) in lines.iter().enumerate() {
            self.buf.push_str(indent);
            self.buf.push_str(line);
            if i + 1 == lines.len() {
                if let Some(t) = &trailing {
                    self.buf.push_str("  ");
                    self.buf.push_str(t);
                }
            }
            self.buf.push('\n');
        }
    }

    fn finish(mut self) -> String {
        while self.next < self.comments.len() {
            let c = self.comments[self.next].clone();
            if self.blank_between(self.cursor, c.start) {
                self.blank();
            }
            self.comment_line("", self.next);
            self.cursor = self.cursor.max(c.end);
            self.next += 1;
        }
        self.buf
    }

    /// Whether the source had a blank line between two entries (for aligning runs).
    fn separated(&self, prev: Option<&Span>, next: Option<&Span>) -> bool {
        match (self.in_src(prev), self.in_src(next)) {
            (Some(a), Some(b)) => self.blank_between(self.eol(a.end), b.start),
            _ => false,
        }
    }
}

fn join_span(a: &Span, b: &Span) -> Span {
    if Arc::ptr_eq(&a.file, &b.file) {
        Span::new(&a.file, a.start.min(b.start), a.end.max(b.end))
    } else {
        a.clone()
    }
}

/// For each entry, the range of the run of entries (not separated by a blank line in the
/// source) it belongs to; runs are aligned together.
fn runs<'s>(out: &Out, spans: impl Iterator<Item = Option<&'s Span>>) -> Vec<std::ops::Range<usize>> {
    let spans: Vec<Option<&Span>> = spans.collect();
    let mut starts = vec![0usize];
    for i in 1..spans.len() {
        if out.separated(spans[i - 1], spans[i]) {
            starts.push(i);
        }
    }
    starts.push(spans.len());
    let mut result = Vec::with_capacity(spans.len());
    for w in starts.windows(2) {
        for _ in w[0]..w[1] {
            result.push(w[0]..w[1]);
        }
    }
    result
}

/// For each entry, the largest of `values` over its run (in one pass: runs can be long).
fn run_max(runs: &[std::ops::Range<usize>], values: impl Iterator<Item = Option<usize>>) -> Vec<usize> {
    let values: Vec<Option<usize>> = values.collect();
    let mut best = vec![0usize; values.len()];
    for (i, v) in values.iter().enumerate() {
        let start = runs[i].start;
        best[start] = best[start].max(v.unwrap_or(0));
    }
    (0..values.len()).map(|i| best[runs[i].start]).collect()
}

/// Pack tokens into lines: `first` then each token after `sep`, breaking before a token that
/// would pass the line width; continuation lines start with `cont`.
fn pack(first: String, tokens: &[String], sep: &str, cont: &str) -> Vec<String> {
    let mut lines = vec![first];
    for t in tokens {
        let line = lines.last_mut().expect("at least one line");
        let fits = line.chars().count() + sep.len() + t.chars().count() <= LINE_WIDTH;
        if fits {
            line.push_str(sep);
            line.push_str(t);
        } else {
            lines.push(format!("{cont}{t}"));
        }
    }
    lines
}

// ---- YAML ------------------------------------------------------------------------------------

/// The circuit as YAML, in the canonical layout, with the comments of its file.
pub fn to_yaml(ast: &CircuitAst) -> String {
    to_yaml_study(ast, &[])
}

/// A study file as YAML: the circuit embedded, then `studies:` (one block entry per study,
/// its fields in flow style where they fit on a line).
pub fn to_yaml_study(ast: &CircuitAst, studies: &[(Spanned<String>, Spanned<Tree>)]) -> String {
    let mut out = Out::new(&ast.file, true);
    if let Some(n) = &ast.name {
        let line = format!("name: {}", yaml_block_scalar(&n.value));
        out.item(Some(&n.span), "", &[line], false);
    }
    if let Some(d) = &ast.description {
        let line = format!("description: {}", yaml_block_scalar(&d.value));
        out.item(Some(&d.span), "", &[line], false);
    }
    if let Some((k, _)) = ast.parameters.first() {
        out.header("parameters:", Some(&k.span));
        for (k, v) in &ast.parameters {
            let lines = block_entry(&k.value, yaml_block_scalar(&v.value));
            out.item(Some(&join_span(&k.span, &v.span)), "  ", &lines, false);
        }
    }
    if let (Some(first), Some(last)) = (ast.nodes.first(), ast.nodes.last()) {
        let items: Vec<String> = ast.nodes.iter().map(|n| yaml_scalar(&n.value)).collect();
        let lines = flow_lines("nodes: [", &items, "]", 0);
        out.item(Some(&join_span(&first.span, &last.span)), "", &lines, true);
    }
    if let Some((k, _)) = ast.kinds.first() {
        out.header("kinds:", Some(&k.span));
        for (i, (name, body)) in ast.kinds.iter().enumerate() {
            let lines = yaml_block_lines(&yaml_scalar(&name.value), &body.value, 2);
            out.item(Some(&join_span(&name.span, &body.span)), "  ", &lines, i > 0);
        }
    }
    if let Some(first) = ast.elements.first() {
        out.header("elements:", Some(&first.span));
        let runs = runs(&out, ast.elements.iter().map(|e| Some(&e.span)));
        // `{` lines up within a run of elements.
        let widths = run_max(
            &runs,
            ast.elements.iter().map(|e| {
                let key = yaml_scalar(&e.name.value);
                (!long_key(&key)).then(|| key.chars().count() + 1)
            }),
        );
        for (i, (el, run)) in ast.elements.iter().zip(runs).enumerate() {
            let width = widths[i];
            let key = yaml_scalar(&el.name.value);
            let mut items = vec![format!("kind: {}", yaml_scalar(&el.kind.value))];
            items.extend(el.fields.iter().map(|(k, v)| flow_entry(&k.value, &yaml_flow(&v.value))));
            // Continuation lines line up after the `{` (the entry is indented by two).
            let lines = if long_key(&key) {
                let mut lines = vec![format!("? {key}")];
                lines.extend(flow_lines(": {", &items, "}", 2));
                lines
            } else {
                let key = format!("{key}:");
                flow_lines(&format!("{key:<width$} {{"), &items, "}", 2)
            };
            let blank = run.start == i && i != 0;
            out.item(Some(&el.span), "  ", &lines, blank);
        }
    }
    if let Some((k, _)) = ast.simulation.first() {
        out.header("simulation:", Some(&k.span));
        for (k, v) in &ast.simulation {
            let lines = block_entry(&k.value, yaml_block_scalar(&v.value));
            out.item(Some(&join_span(&k.span, &v.span)), "  ", &lines, false);
        }
    }
    if let Some((k, _)) = ast.metrics.first() {
        out.header("metrics:", Some(&k.span));
        for (k, v) in &ast.metrics {
            let lines = block_entry(&k.value, yaml_flow(&v.value));
            out.item(Some(&join_span(&k.span, &v.span)), "  ", &lines, false);
        }
    }
    if let Some((k, _)) = ast.roles.first() {
        out.header("roles:", Some(&k.span));
        for (k, v) in &ast.roles {
            let lines = block_entry(&k.value, yaml_block_scalar(&v.value));
            out.item(Some(&join_span(&k.span, &v.span)), "  ", &lines, false);
        }
    }
    if let Some(t) = ast.transforms.first() {
        out.header("transforms:", Some(&t.span));
        for t in &ast.transforms {
            let line = match &t.value {
                Tree::Map(m) if m.len() == 1 && !long_key(&yaml_scalar(&m[0].0.value)) => {
                    format!("- {}: {}", yaml_scalar(&m[0].0.value), yaml_flow(&m[0].1.value))
                }
                other => format!("- {}", yaml_flow(other)),
            };
            out.item(Some(&t.span), "  ", &[line], false);
        }
    }
    if let Some((k, _)) = studies.first() {
        out.header("studies:", Some(&k.span));
        for (i, (name, body)) in studies.iter().enumerate() {
            let lines = yaml_block_lines(&yaml_scalar(&name.value), &body.value, 2);
            out.item(Some(&join_span(&name.span, &body.span)), "  ", &lines, i > 0);
        }
    }
    let mut text = out.finish();
    if text.lines().all(|l| l.trim().is_empty() || l.trim_start().starts_with('#')) {
        // An empty file is refused as a mistake; an empty circuit is an empty mapping.
        text.push_str("{}\n");
    }
    text
}

/// `key: value` in block style, for a line indented by `indent` columns: a mapping that does
/// not fit on the line in flow style gets one line per entry.
fn yaml_block_lines(key: &str, value: &Tree, indent: usize) -> Vec<String> {
    let flow = match value {
        Tree::Scalar(s) => yaml_block_scalar(s),
        other => yaml_flow(other),
    };
    let one = format!("{key}: {flow}");
    match value {
        Tree::Map(entries) if !entries.is_empty() && indent + one.chars().count() > LINE_WIDTH => {
            let mut lines = vec![format!("{key}:")];
            for (k, v) in entries {
                lines.extend(yaml_block_lines(&yaml_scalar(&k.value), &v.value, indent + 2).into_iter().map(|l| format!("  {l}")));
            }
            lines
        }
        _ => vec![one],
    }
}

/// `prefix` + items joined by `, ` + `close`, wrapped with continuation lines aligned after
/// the prefix, for a line that will be indented by `indent` columns.
fn flow_lines(prefix: &str, items: &[String], close: &str, indent: usize) -> Vec<String> {
    let cont = " ".repeat(prefix.chars().count());
    let mut lines = vec![prefix.to_string()];
    for (i, item) in items.iter().enumerate() {
        let tail = if i + 1 == items.len() { close } else { "," };
        let line = lines.last_mut().expect("a line");
        let add = usize::from(i > 0) + item.chars().count() + tail.len();
        if i > 0 && indent + line.chars().count() + add > LINE_WIDTH {
            lines.push(format!("{cont}{item}{tail}"));
        } else {
            if i > 0 {
                line.push(' ');
            }
            line.push_str(item);
            line.push_str(tail);
        }
    }
    if items.is_empty() {
        lines[0].push_str(close);
    }
    lines
}

/// YAML allows an implicit key of at most 1024 characters; longer ones are written as
/// explicit keys (`? key`).
fn long_key(written: &str) -> bool {
    written.chars().count() > 1000
}

/// `key: value` in a block mapping.
fn block_entry(key: &str, value: String) -> Vec<String> {
    let key = yaml_scalar(key);
    if long_key(&key) {
        vec![format!("? {key}"), format!(": {value}")]
    } else {
        vec![format!("{key}: {value}")]
    }
}

/// `key: value` in a flow mapping.
fn flow_entry(key: &str, value: &str) -> String {
    let key = yaml_scalar(key);
    if long_key(&key) {
        format!("? {key} : {value}")
    } else {
        format!("{key}: {value}")
    }
}

/// A tree in YAML flow style.
fn yaml_flow(t: &Tree) -> String {
    match t {
        Tree::Null => "null".to_string(),
        Tree::Scalar(s) => yaml_scalar(s),
        Tree::List(items) => format!("[{}]", items.iter().map(|i| yaml_flow(&i.value)).collect::<Vec<_>>().join(", ")),
        Tree::Map(entries) => {
            format!("{{{}}}", entries.iter().map(|(k, v)| flow_entry(&k.value, &yaml_flow(&v.value))).collect::<Vec<_>>().join(", "))
        }
    }
}

/// A scalar as YAML inside a flow collection (`{...}`, `[...]`): plain where the YAML reader
/// gives back exactly this text, double-quoted otherwise.
pub fn yaml_scalar(s: &str) -> String {
    if yaml_plain_ok(s) {
        s.to_string()
    } else {
        yaml_quoted(s)
    }
}

/// A scalar as the value of a block mapping entry (`description: ...`), where plain text may
/// also hold commas, brackets and colons that are not followed by a space.
fn yaml_block_scalar(s: &str) -> String {
    let extra = |c: char| ",;=<>'\"[]{}:#!&?@`|".contains(c);
    let first_ok = s.chars().next().is_some_and(|c| c.is_ascii_alphanumeric() || c == '_' || c == '(');
    let looks_plain = first_ok
        && !s.ends_with([' ', ':'])
        && !s.contains("  ")
        && !s.contains(": ")
        && !s.contains(" #")
        && s.chars().all(|c| c.is_ascii_alphanumeric() || " _.*/^()+-%".contains(c) || extra(c));
    if yaml_plain_ok(s) || (looks_plain && s.contains(extra) && yaml_probe(s)) {
        s.to_string()
    } else {
        yaml_quoted(s)
    }
}

/// Whether the YAML reader reads `v: s` back as the scalar `s`.
fn yaml_probe(s: &str) -> bool {
    let probe = SourceFile::new("<probe>", format!("v: {s}\n"));
    match crate::tree::parse_yaml(&probe) {
        Ok(t) => matches!(&t.value, Tree::Map(m) if m.len() == 1
            && matches!(&m[0].1.value, Tree::Scalar(v) if v == s)),
        Err(_) => false,
    }
}

fn yaml_plain_ok(s: &str) -> bool {
    let Some(first) = s.chars().next() else {
        return false;
    };
    let safe = |c: char| c.is_ascii_alphanumeric() || " _.*/^()+-%".contains(c);
    if !s.chars().all(safe) || s.ends_with(' ') || s.contains("  ") {
        return false;
    }
    if !(first.is_ascii_alphanumeric() || "_(.+-".contains(first)) {
        return false;
    }
    if s == "-" || s.starts_with("- ") || s.starts_with("---") || s.starts_with("...") {
        return false;
    }
    let ident = (first.is_ascii_alphabetic() || first == '_') && s.chars().all(|c| c.is_ascii_alphanumeric() || c == '_');
    if ident {
        // Words YAML reads as booleans or null.
        let lower = s.to_ascii_lowercase();
        return !matches!(lower.as_str(), "y" | "n" | "yes" | "no" | "true" | "false" | "on" | "off" | "null");
    }
    // Something with an operator or a space cannot be a YAML number, boolean or null.
    if s.contains([' ', '*', '/', '^', '(', ')', '%']) {
        return true;
    }
    // A number-like token: ask the YAML reader itself what it makes of it.
    yaml_probe(s)
}

fn yaml_quoted(s: &str) -> String {
    quoted(s, |n| if n <= 0xFFFF { format!("\\u{n:04X}") } else { format!("\\U{n:08X}") })
}

/// `s` in double quotes, with `"`, `\`, newline, tab and carriage return backslash-escaped
/// and every other character of [`needs_escape`] written as `code(its code point)` (YAML and
/// `.cir` spell a code point differently).
fn quoted(s: &str, code: fn(u32) -> String) -> String {
    let mut out = String::with_capacity(s.len() + 2);
    out.push('"');
    for c in s.chars() {
        match c {
            '"' => out.push_str("\\\""),
            '\\' => out.push_str("\\\\"),
            '\n' => out.push_str("\\n"),
            '\t' => out.push_str("\\t"),
            '\r' => out.push_str("\\r"),
            c if needs_escape(c) => out.push_str(&code(c as u32)),
            c => out.push(c),
        }
    }
    out.push('"');
    out
}

/// Characters YAML does not allow raw (outside its printable set) or reads as line breaks.
fn needs_escape(c: char) -> bool {
    let n = c as u32;
    n < 0x20 || (0x7F..=0x9F).contains(&n) || matches!(n, 0x2028 | 0x2029 | 0xFEFF | 0xFFFE | 0xFFFF)
}

/// Where the comments of a YAML file are: `#` at the start of a line or after a space,
/// outside quoted and block scalars.
pub fn yaml_comments(file: &Arc<SourceFile>) -> Vec<Span> {
    let text = file.text.as_str();
    let mut out = Vec::new();
    let mut quote: Option<char> = None;
    // Indentation of the line that opened a block scalar (`key: |`).
    let mut block: Option<usize> = None;
    let mut offset = 0;
    for line in text.split_inclusive('\n') {
        let start = offset;
        offset += line.len();
        let body = line.trim_end_matches(['\n', '\r']);
        let indent = body.len() - body.trim_start().len();
        if let Some(parent) = block {
            if body.trim().is_empty() || indent > parent {
                continue;
            }
            block = None;
        }
        let chars: Vec<(usize, char)> = body.char_indices().collect();
        let mut prev_content: Option<char> = None;
        let mut k = 0;
        let mut code_end = body.len();
        while k < chars.len() {
            let (i, c) = chars[k];
            match quote {
                Some('"') => {
                    if c == '\\' {
                        k += 1;
                    } else if c == '"' {
                        quote = None;
                    }
                }
                Some(_) => {
                    if c == '\'' {
                        if chars.get(k + 1).map(|x| x.1) == Some('\'') {
                            k += 1;
                        } else {
                            quote = None;
                        }
                    }
                }
                None => {
                    let after_space = k == 0 || matches!(chars[k - 1].1, ' ' | '\t');
                    if c == '#' && after_space {
                        out.push(Span::new(file, start + i, start + body.len()));
                        code_end = i;
                        break;
                    }
                    if (c == '"' || c == '\'') && prev_content.is_none_or(|p| ":[{,-?".contains(p)) {
                        quote = Some(c);
                    }
                }
            }
            if !c.is_whitespace() {
                prev_content = Some(c);
            }
            k += 1;
        }
        if quote.is_none() {
            let code = body[..code_end].trim_end();
            let tail = code.trim_end_matches(|c: char| c.is_ascii_digit() || c == '+' || c == '-');
            let opens_block = tail.ends_with(": |")
                || tail.ends_with(": >")
                || tail.ends_with("- |")
                || tail.ends_with("- >")
                || tail == "|"
                || tail == ">";
            if opens_block && code.len() - tail.len() <= 2 {
                block = Some(indent);
            }
        }
    }
    out
}

// ---- the text language -----------------------------------------------------------------------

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
