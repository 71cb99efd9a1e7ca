//! The layout both writers share: the output buffer that keeps the source file's comments and
//! blank lines around the entries written from it, runs of entries aligned together, lines
//! packed to the width, and quoting.

use crate::read::comments_of;
use crate::source::{SourceFile, Span};
use std::sync::Arc;

/// Lines are wrapped before this many columns where they can be.
pub const LINE_WIDTH: usize = 100;

/// The output buffer, which places the source file's comments and blank lines around the
/// entries written from it.
pub(super) struct Out<'a> {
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
    pub(super) fn new(src: &'a Arc<SourceFile>, yaml: bool) -> Out<'a> {
        let mut comments = comments_of(src);
        comments.sort_by_key(|c| c.start);
        Out { buf: String::new(), yaml, src, comments, next: 0, cursor: 0 }
    }

    pub(super) fn in_src<'s>(&self, span: Option<&'s Span>) -> Option<&'s Span> {
        span.filter(|s| Arc::ptr_eq(&s.file, self.src))
    }

    /// Whether the source has an empty line between offsets `a` and `b`.
    pub(super) fn blank_between(&self, a: usize, b: usize) -> bool {
        let Some(region) = self.src.text.get(a..b) else {
            return false;
        };
        let parts: Vec<&str> = region.split('\n').collect();
        parts.len() >= 3 && parts[1..parts.len() - 1].iter().any(|l| l.trim().is_empty())
    }

    /// The offset of the line break ending the line that holds `offset`.
    pub(super) fn eol(&self, offset: usize) -> usize {
        let text = &self.src.text;
        let offset = offset.min(text.len());
        text.get(offset..).and_then(|t| t.find('\n')).map_or(text.len(), |n| offset + n)
    }

    pub(super) fn blank(&mut self) {
        if !self.buf.is_empty() && !self.buf.ends_with("\n\n") {
            self.buf.push('\n');
        }
    }

    /// A comment's text as it will be written.
    pub(super) fn comment(&self, i: usize) -> String {
        let text = self.comments[i].text().trim_end();
        if self.yaml {
            text.chars().map(|c| if needs_escape(c) && c != '\t' { '\u{fffd}' } else { c }).collect()
        } else {
            text.to_string()
        }
    }

    pub(super) fn comment_line(&mut self, indent: &str, i: usize) {
        let c = self.comment(i);
        self.buf.push_str(indent);
        self.buf.push_str(&c);
        self.buf.push('\n');
    }

    /// Write the comments that come before `start`, each on its own line. Returns whether a
    /// requested blank line is still to be written.
    pub(super) fn leading(&mut self, start: usize, indent: &str, mut blank: bool) -> bool {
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
    pub(super) fn header(&mut self, line: &str, first: Option<&Span>) {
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
    pub(super) fn item(&mut self, span: Option<&Span>, indent: &str, lines: &[String], blank: bool) {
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

    pub(super) fn finish(mut self) -> String {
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
    pub(super) fn separated(&self, prev: Option<&Span>, next: Option<&Span>) -> bool {
        match (self.in_src(prev), self.in_src(next)) {
            (Some(a), Some(b)) => self.blank_between(self.eol(a.end), b.start),
            _ => false,
        }
    }
}

pub(super) fn join_span(a: &Span, b: &Span) -> Span {
    if Arc::ptr_eq(&a.file, &b.file) {
        Span::new(&a.file, a.start.min(b.start), a.end.max(b.end))
    } else {
        a.clone()
    }
}

/// For each entry, the range of the run of entries (not separated by a blank line in the
/// source) it belongs to; runs are aligned together.
pub(super) fn runs<'s>(out: &Out, spans: impl Iterator<Item = Option<&'s Span>>) -> Vec<std::ops::Range<usize>> {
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
pub(super) fn run_max(runs: &[std::ops::Range<usize>], values: impl Iterator<Item = Option<usize>>) -> Vec<usize> {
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
pub(super) fn pack(first: String, tokens: &[String], sep: &str, cont: &str) -> Vec<String> {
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

/// `s` in double quotes, with `"`, `\`, newline, tab and carriage return backslash-escaped
/// and every other character of [`needs_escape`] written as `code(its code point)` (YAML and
/// `.cir` spell a code point differently).
pub(super) fn quoted(s: &str, code: fn(u32) -> String) -> String {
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
pub(super) fn needs_escape(c: char) -> bool {
    let n = c as u32;
    n < 0x20 || (0x7F..=0x9F).contains(&n) || matches!(n, 0x2028 | 0x2029 | 0xFEFF | 0xFFFE | 0xFFFF)
}
