//! A YAML document as a plain tree of maps, lists and scalars, every node with its span.
//!
//! The circuit and study readers walk this tree themselves (rather than letting serde map
//! YAML onto structs) so that every mistake gets a message in the project's own words:
//! "unknown key `elemnts` in the circuit (expected one of ...)", with a suggestion.

use crate::diagnostic::Diagnostic;
use crate::source::{SourceFile, Span, Spanned};
use serde::de::{self, Deserialize, Deserializer, MapAccess, SeqAccess, Visitor};
use std::fmt;
use std::sync::Arc;

/// Hostile-input limits: deeper or larger documents are refused before they can exhaust the
/// machine. The deepest nesting of mappings and lists accepted.
pub const MAX_DEPTH: usize = 32;
/// The largest file accepted, in bytes.
pub const MAX_FILE_BYTES: usize = 8 << 20;

/// A YAML (or `.cir`) document as nested values, every node with its span.
#[derive(Clone, Debug, PartialEq)]
pub enum Tree {
    /// Nothing (`~`, `null` or an empty value).
    Null,
    /// A scalar as written: numbers and booleans keep their source text, because values are
    /// expressions that the model crate parses (`0.8`, `0.269*T`, `5 cm^2`).
    Scalar(String),
    /// A mapping, keys in file order.
    Map(Vec<(Spanned<String>, Spanned<Tree>)>),
    /// A list.
    List(Vec<Spanned<Tree>>),
}

impl Tree {
    /// What kind of value this is, for messages ("a mapping", "a list", ...).
    pub fn kind_name(&self) -> &'static str {
        match self {
            Tree::Null => "nothing",
            Tree::Scalar(_) => "a value",
            Tree::Map(_) => "a mapping",
            Tree::List(_) => "a list",
        }
    }
}

/// Parse YAML text into a spanned tree.
pub fn parse_yaml(file: &Arc<SourceFile>) -> Result<Spanned<Tree>, Diagnostic> {
    let whole = Span::new(file, 0, file.text.len());
    if file.text.len() > MAX_FILE_BYTES {
        return Err(Diagnostic::at(&Span::new(file, 0, 0), format!("file is larger than {} MiB", MAX_FILE_BYTES >> 20)));
    }
    if file.text.lines().all(|l| l.trim().is_empty() || l.trim_start().starts_with('#')) {
        return Err(
            Diagnostic::at(&whole, "the file is empty").label("expected a circuit: `parameters`, `nodes`, `elements`, `simulation`")
        );
    }
    // Duplicate keys are passed through so the readers can report both places by name.
    let mut options = serde_saphyr::options::Options::default();
    options.duplicate_keys = serde_saphyr::options::DuplicateKeyPolicy::PassThrough;
    // Refuse deep nesting inside the parser, before its recursion can exhaust the stack.
    let mut budget = serde_saphyr::budget::Budget::default();
    budget.max_depth = MAX_DEPTH + 2;
    options.budget = Some(budget);
    let raw: serde_saphyr::Spanned<Raw> = serde_saphyr::from_str_with_options(&file.text, options).map_err(|e| yaml_error(file, &e))?;
    let tree = convert(file, raw, 0)?;
    Ok(tree)
}

fn yaml_error(file: &Arc<SourceFile>, e: &serde_saphyr::Error) -> Diagnostic {
    let message = e.without_snippet().to_string();
    // The library's message may end with its own " at line X column Y"; our snippet shows that.
    let message = message.lines().next().unwrap_or("invalid YAML").to_string();
    if message.contains("budget breached: Depth") {
        let span = e.location().map_or_else(|| Span::new(file, 0, 0), |l| location_span(file, &l));
        return Diagnostic::at(&span, format!("nesting deeper than {MAX_DEPTH} levels")).label("a circuit file needs only a few levels");
    }
    match e.location() {
        Some(loc) => {
            let span = location_span(file, &loc);
            Diagnostic::at(&span, format!("invalid YAML: {message}")).label("the YAML syntax is broken here")
        }
        None => Diagnostic::at(&Span::new(file, 0, 0), format!("invalid YAML: {message}")),
    }
}

fn location_span(file: &Arc<SourceFile>, loc: &serde_saphyr::Location) -> Span {
    let span = loc.span();
    match (span.byte_offset(), span.byte_len()) {
        (Some(start), Some(len)) => Span::new(file, start as usize, (start + len) as usize),
        _ => {
            let start = file.offset_of(loc.line() as usize, loc.column() as usize);
            Span::new(file, start, start + 1)
        }
    }
}

/// The serde-facing mirror of `Tree`, before spans are converted to ours.
enum Raw {
    Null,
    Scalar(String),
    Map(Vec<(serde_saphyr::Spanned<String>, serde_saphyr::Spanned<Raw>)>),
    List(Vec<serde_saphyr::Spanned<Raw>>),
}

fn convert(file: &Arc<SourceFile>, raw: serde_saphyr::Spanned<Raw>, depth: usize) -> Result<Spanned<Tree>, Diagnostic> {
    let mut span = location_span(file, &raw.referenced);
    if depth > MAX_DEPTH {
        return Err(
            Diagnostic::at(&span, format!("nesting deeper than {MAX_DEPTH} levels")).label("a circuit file needs only a few levels")
        );
    }
    let tree = match raw.value {
        Raw::Null => Tree::Null,
        Raw::Scalar(s) => {
            // Quoted scalars: the span covers the quotes; point at the text inside.
            let t = span.text();
            if t.len() >= 2 && (t.starts_with('"') || t.starts_with('\'')) {
                span = Span::new(file, span.start + 1, span.end - 1);
            }
            // Numbers keep their source spelling (`1e-6`, not a re-printed float).
            let written = span.text().trim();
            if s.parse::<f64>().is_ok() && written.parse::<f64>().is_ok() {
                Tree::Scalar(written.to_string())
            } else {
                Tree::Scalar(s)
            }
        }
        Raw::Map(entries) => {
            let mut out = Vec::with_capacity(entries.len());
            for (k, v) in entries {
                let ks = location_span(file, &k.referenced);
                out.push((Spanned::new(k.value, ks), convert(file, v, depth + 1)?));
            }
            Tree::Map(out)
        }
        Raw::List(items) => Tree::List(items.into_iter().map(|v| convert(file, v, depth + 1)).collect::<Result<_, _>>()?),
    };
    Ok(Spanned::new(tree, span))
}

impl<'de> Deserialize<'de> for Raw {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        d.deserialize_any(RawVisitor)
    }
}

struct RawVisitor;

impl<'de> Visitor<'de> for RawVisitor {
    type Value = Raw;
    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        f.write_str("a YAML value")
    }
    fn visit_bool<E: de::Error>(self, v: bool) -> Result<Raw, E> {
        Ok(Raw::Scalar(v.to_string()))
    }
    fn visit_i64<E: de::Error>(self, v: i64) -> Result<Raw, E> {
        Ok(Raw::Scalar(v.to_string()))
    }
    fn visit_u64<E: de::Error>(self, v: u64) -> Result<Raw, E> {
        Ok(Raw::Scalar(v.to_string()))
    }
    fn visit_f64<E: de::Error>(self, v: f64) -> Result<Raw, E> {
        Ok(Raw::Scalar(format!("{v:?}")))
    }
    fn visit_str<E: de::Error>(self, v: &str) -> Result<Raw, E> {
        Ok(Raw::Scalar(v.to_string()))
    }
    fn visit_string<E: de::Error>(self, v: String) -> Result<Raw, E> {
        Ok(Raw::Scalar(v))
    }
    fn visit_unit<E: de::Error>(self) -> Result<Raw, E> {
        Ok(Raw::Null)
    }
    fn visit_none<E: de::Error>(self) -> Result<Raw, E> {
        Ok(Raw::Null)
    }
    fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Raw, A::Error> {
        let mut items = Vec::new();
        while let Some(v) = seq.next_element()? {
            items.push(v);
        }
        Ok(Raw::List(items))
    }
    fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<Raw, A::Error> {
        let mut entries = Vec::new();
        while let Some(k) = map.next_key()? {
            entries.push((k, map.next_value()?));
        }
        Ok(Raw::Map(entries))
    }
}
