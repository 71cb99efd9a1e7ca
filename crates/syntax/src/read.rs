//! Reading circuit and study files of either format, chosen by the file name: the front end for
//! whole files (the YAML and `.cir` parsers themselves are [`crate::circuit`] and [`crate::dsl`]),
//! where each file's comments are, and when two circuits say the same thing.

use crate::circuit::{circuit_from_tree, expect_map, expect_scalar, STUDY_KEYS};
use crate::circuit::{parse_circuit_yaml, CircuitAst, ElementAst};
use crate::diagnostic::Diagnostic;
use crate::dsl;
use crate::source::{SourceFile, Span, Spanned};
use crate::tree::{parse_yaml, Tree};
use std::sync::Arc;

/// A study file's entries: study names and their bodies, as in YAML's `studies:` mapping.
pub type Studies = Vec<(Spanned<String>, Spanned<Tree>)>;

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

/// Read a circuit file of either format, chosen by its name's extension (`.cir` for the text
/// language, anything else as YAML). Includes in `.cir` files are followed on disk.
pub fn parse_circuit_file(file: &Arc<SourceFile>) -> Result<CircuitAst, Diagnostic> {
    match Format::of(&file.name) {
        Format::Cir => dsl::parse_circuit_cir(file),
        Format::Yaml => parse_circuit_yaml(file),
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

/// The comments of a file, by its format.
pub fn comments_of(file: &Arc<SourceFile>) -> Vec<Span> {
    match Format::of(&file.name) {
        Format::Cir => dsl::comments(file),
        Format::Yaml => yaml_comments(file),
    }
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
        // Whether a quote here would start a quoted scalar: at the line's start, after an
        // indicator that starts a value (`: `, `- `, `? `, `,`, and `[` or `{` where a value
        // may start). A quote inside a plain scalar (`A{"`) is just a character.
        let mut opens = true;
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
                        opens = false;
                    }
                }
                Some(_) => {
                    if c == '\'' {
                        if chars.get(k + 1).map(|x| x.1) == Some('\'') {
                            k += 1;
                        } else {
                            quote = None;
                            opens = false;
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
                    if (c == '"' || c == '\'') && opens {
                        quote = Some(c);
                    } else if !c.is_whitespace() {
                        let spaced = chars.get(k + 1).is_none_or(|x| x.1.is_whitespace());
                        let after_quote = k > 0 && matches!(chars[k - 1].1, '"' | '\'');
                        opens = match c {
                            ':' => spaced || after_quote,
                            '-' | '?' => spaced,
                            ',' => true,
                            '[' | '{' => opens,
                            _ => false,
                        };
                    }
                }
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
