//! The YAML writer: a circuit or study file in the canonical layout, scalars plain where the
//! YAML reader gives them back unchanged and quoted otherwise.

use super::layout::{join_span, quoted, run_max, runs, Out, LINE_WIDTH};
use crate::circuit::CircuitAst;
use crate::source::{SourceFile, Spanned};
use crate::tree::Tree;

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
