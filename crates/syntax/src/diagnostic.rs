//! Errors that point at the place in the user's file that caused them.

use crate::source::Span;
use std::fmt;

/// A located error: what went wrong, where, what was expected there, and a hint.
#[derive(Clone, Debug)]
pub struct Diagnostic {
    /// What went wrong, one line ("unknown element kind `resistr`").
    pub message: String,
    /// Primary location; `None` for errors with no place in a file (a missing file).
    pub span: Option<Span>,
    /// Short text under the underlined snippet, usually "expected ...".
    pub label: Option<String>,
    /// Other places that explain the error (the first definition of a duplicate name).
    pub related: Vec<(Span, String)>,
    /// A hint after the snippet, such as a suggested spelling.
    pub help: Option<String>,
}

impl Diagnostic {
    /// An error without a place in a file.
    pub fn new(message: impl Into<String>) -> Self {
        Diagnostic { message: message.into(), span: None, label: None, related: Vec::new(), help: None }
    }

    /// An error at `span`.
    pub fn at(span: &Span, message: impl Into<String>) -> Self {
        Diagnostic { span: Some(span.clone()), ..Diagnostic::new(message) }
    }

    /// Set the text under the snippet ("expected ...").
    pub fn label(mut self, label: impl Into<String>) -> Self {
        self.label = Some(label.into());
        self
    }

    /// Set the hint printed after the snippet.
    pub fn help(mut self, help: impl Into<String>) -> Self {
        self.help = Some(help.into());
        self
    }

    /// Add another place that explains the error, with a note.
    pub fn related(mut self, span: &Span, note: impl Into<String>) -> Self {
        self.related.push((span.clone(), note.into()));
        self
    }

    /// `help: did you mean ...?` when a candidate is close to what was written.
    pub fn suggest<'a>(self, written: &str, candidates: impl IntoIterator<Item = &'a str>) -> Self {
        match closest(written, candidates) {
            Some(best) => self.help(format!("did you mean `{best}`?")),
            None => self,
        }
    }

    /// The diagnostic as the command line prints it (rustc style).
    pub fn render(&self) -> String {
        let mut out = format!("error: {}\n", self.message);
        if let Some(span) = &self.span {
            snippet(&mut out, span, self.label.as_deref().unwrap_or(""));
        } else if let Some(label) = &self.label {
            out.push_str(&format!("  = {label}\n"));
        }
        for (span, note) in &self.related {
            snippet(&mut out, span, note);
        }
        if let Some(help) = &self.help {
            out.push_str(&format!("  = help: {help}\n"));
        }
        out
    }
}

fn snippet(out: &mut String, span: &Span, label: &str) {
    let (line, col) = span.line_col();
    let (end_line, end_col) = span.file.line_col(span.end);
    let text = span.file.line_text(line);
    let gutter = line.to_string().len();
    let pad = " ".repeat(gutter);
    let width = if end_line == line { end_col.saturating_sub(col).max(1) } else { text.chars().count().saturating_sub(col - 1).max(1) };
    out.push_str(&format!("{pad}--> {}:{}:{}\n", span.file.name, line, col));
    out.push_str(&format!("{pad} |\n{line} | {text}\n"));
    out.push_str(&format!("{pad} | {}{} {label}\n", " ".repeat(col - 1), "^".repeat(width)));
}

impl fmt::Display for Diagnostic {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.render().trim_end())
    }
}

impl std::error::Error for Diagnostic {}

/// Several diagnostics at once (the compiler reports every structural error it finds).
#[derive(Clone, Debug)]
pub struct Diagnostics(pub Vec<Diagnostic>);

impl fmt::Display for Diagnostics {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for (i, d) in self.0.iter().enumerate() {
            if i > 0 {
                writeln!(f)?;
            }
            write!(f, "{d}")?;
        }
        Ok(())
    }
}

impl std::error::Error for Diagnostics {}

impl From<Diagnostic> for Diagnostics {
    fn from(d: Diagnostic) -> Self {
        Diagnostics(vec![d])
    }
}

/// Levenshtein distance, for "did you mean" suggestions.
pub fn edit_distance(a: &str, b: &str) -> usize {
    let a: Vec<char> = a.to_lowercase().chars().collect();
    let b: Vec<char> = b.to_lowercase().chars().collect();
    let mut prev: Vec<usize> = (0..=b.len()).collect();
    for (i, ca) in a.iter().enumerate() {
        let mut cur = vec![i + 1; b.len() + 1];
        for (j, cb) in b.iter().enumerate() {
            cur[j + 1] = (prev[j] + usize::from(ca != cb)).min(prev[j + 1] + 1).min(cur[j] + 1);
        }
        prev = cur;
    }
    prev[b.len()]
}

/// The candidate nearest to `written`, if it is near enough to be a plausible typo.
pub fn closest<'a>(written: &str, candidates: impl IntoIterator<Item = &'a str>) -> Option<&'a str> {
    let limit = (written.chars().count() / 3).max(1) + 1;
    candidates.into_iter().map(|c| (edit_distance(written, c), c)).filter(|&(d, _)| d <= limit).min_by_key(|&(d, _)| d).map(|(_, c)| c)
}
