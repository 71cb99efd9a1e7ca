//! Located access to an svZeroDSolver JSON file: every error names the file, line and column
//! of the block or field it is about.

use circuitc_syntax::{Diagnostic, SourceFile, Span};
use serde_json::{Map, Value};
use std::sync::Arc;

/// The parsed file with its text, to point errors at.
pub struct Doc {
    pub file: Arc<SourceFile>,
    pub root: Value,
}

impl Doc {
    pub fn parse(file: &Arc<SourceFile>) -> Result<Doc, Diagnostic> {
        let root: Value = serde_json::from_str(&file.text).map_err(|e| {
            let at = file.offset_of(e.line().max(1), e.column().max(1));
            let span = Span::new(file, at, at);
            Diagnostic::at(&span, format!("not a JSON document: {e}")).label("expected an svZeroDSolver input file (JSON)")
        })?;
        Ok(Doc { file: file.clone(), root })
    }

    /// The span of `"key"` written after `"anchor"` (a block's name) where the block is named,
    /// or of the anchor itself: serde_json keeps no positions, so a block's fields are found by
    /// text.
    pub fn span(&self, anchor: &str, key: &str) -> Span {
        let text = &self.file.text;
        let quoted = |s: &str| format!("\"{s}\"");
        let from = if anchor.is_empty() { None } else { naming(text, &quoted(anchor)) };
        let start = from.unwrap_or(0);
        let at = if key.is_empty() { from } else { text[start..].find(&quoted(key)).map(|k| start + k).or(from) };
        match at {
            Some(a) => {
                let len = if key.is_empty() || at == from { anchor.len() + 2 } else { key.len() + 2 };
                Span::new(&self.file, a, (a + len).min(text.len()))
            }
            None => Span::new(&self.file, 0, 0),
        }
    }

    pub fn error(&self, anchor: &str, key: &str, message: impl Into<String>) -> Diagnostic {
        Diagnostic::at(&self.span(anchor, key), message)
    }
}

/// Where `quoted` (a block's name, in quotes) is the value of a `..._name` or `name` key, the
/// block's own entry; else its first appearance. A name also appears earlier wherever another
/// block refers to it (a junction's `inlet_vessels`, a vessel's `boundary_conditions`).
fn naming(text: &str, quoted: &str) -> Option<usize> {
    let is_naming = |at: usize| {
        let before = text[..at].trim_end();
        let Some(before) = before.strip_suffix(':') else { return false };
        let key = before.trim_end();
        key.ends_with("name\"")
    };
    text.match_indices(quoted).map(|(i, _)| i).find(|&i| is_naming(i)).or_else(|| text.find(quoted))
}

/// A JSON object and the name its errors are anchored at.
pub struct Obj<'a> {
    pub doc: &'a Doc,
    pub map: &'a Map<String, Value>,
    pub anchor: String,
    pub what: String,
}

impl<'a> Obj<'a> {
    pub fn new(doc: &'a Doc, value: &'a Value, anchor: &str, what: &str) -> Result<Obj<'a>, Diagnostic> {
        match value.as_object() {
            Some(map) => Ok(Obj { doc, map, anchor: anchor.to_string(), what: what.to_string() }),
            None => Err(doc.error(anchor, "", format!("{what} is not a JSON object")).label("expected `{ \"key\": value, ... }`")),
        }
    }

    /// Refuse a field this block does not have (never ignore one silently); `_comment_` and
    /// `description` are notes.
    pub fn allow(&self, keys: &[&str]) -> Result<(), Diagnostic> {
        for k in self.map.keys() {
            if !keys.contains(&k.as_str()) && k != "_comment_" && k != "description" {
                return Err(self
                    .doc
                    .error(&self.anchor, k, format!("unknown field `{k}` in {}", self.what))
                    .label(format!("expected one of: {}", keys.join(", ")))
                    .suggest(k, keys.iter().copied()));
            }
        }
        Ok(())
    }

    pub fn get(&self, key: &str) -> Option<&'a Value> {
        self.map.get(key)
    }

    pub fn err(&self, key: &str, message: impl Into<String>) -> Diagnostic {
        self.doc.error(&self.anchor, key, message)
    }

    pub fn str(&self, key: &str) -> Result<&'a str, Diagnostic> {
        match self.get(key) {
            Some(Value::String(s)) => Ok(s),
            Some(_) => Err(self.err(key, format!("`{key}` of {} must be a string", self.what)).label("expected a name in quotes")),
            None => Err(self.err("", format!("{} has no `{key}`", self.what)).label(format!("expected a `\"{key}\"` field"))),
        }
    }

    pub fn num(&self, key: &str) -> Result<Option<f64>, Diagnostic> {
        match self.get(key) {
            None => Ok(None),
            Some(v) => v
                .as_f64()
                .map(Some)
                .ok_or_else(|| self.err(key, format!("`{key}` of {} must be a number", self.what)).label("expected a number")),
        }
    }

    pub fn num_or(&self, key: &str, default: f64) -> Result<f64, Diagnostic> {
        Ok(self.num(key)?.unwrap_or(default))
    }

    pub fn bool_or(&self, key: &str, default: bool) -> Result<bool, Diagnostic> {
        match self.get(key) {
            None => Ok(default),
            Some(Value::Bool(b)) => Ok(*b),
            Some(_) => Err(self.err(key, format!("`{key}` must be true or false")).label("expected a boolean")),
        }
    }

    /// A number, or a list of numbers (a tabulated value).
    pub fn nums(&self, key: &str) -> Result<Option<Vec<f64>>, Diagnostic> {
        match self.get(key) {
            None => Ok(None),
            Some(Value::Array(a)) => a
                .iter()
                .map(|x| {
                    x.as_f64()
                        .ok_or_else(|| self.err(key, format!("`{key}` of {} holds a non-number", self.what)).label("expected numbers"))
                })
                .collect::<Result<Vec<_>, _>>()
                .map(Some),
            Some(v) => {
                v.as_f64().map(|x| Some(vec![x])).ok_or_else(|| self.err(key, format!("`{key}` must be a number or a list of numbers")))
            }
        }
    }

    pub fn obj(&self, key: &str, what: &str) -> Result<Option<Obj<'a>>, Diagnostic> {
        self.get(key).map(|v| Obj::new(self.doc, v, &self.anchor, what)).transpose()
    }

    pub fn list(&self, key: &str) -> Result<&'a [Value], Diagnostic> {
        match self.get(key) {
            None => Ok(&[]),
            Some(Value::Array(a)) => Ok(a),
            Some(_) => Err(self.err(key, format!("`{key}` must be a list")).label("expected `[ ... ]`")),
        }
    }
}

#[cfg(test)]
mod naming_tests {
    use super::naming;

    #[test]
    fn a_block_is_found_where_it_is_named_not_where_it_is_referred_to() {
        let text = r#"{"junctions": [{"inlet_vessels": ["V1"]}], "vessels": [{"vessel_name" : "V1", "x": 1}]}"#;
        let at = naming(text, "\"V1\"").unwrap();
        assert!(text[..at].ends_with("\"vessel_name\" : "), "{}", &text[..at]);
        assert_eq!(naming(r#"{"a": ["V2"]}"#, "\"V2\""), Some(7));
    }
}
