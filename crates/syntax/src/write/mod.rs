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
//!
//! `layout` places comments and wraps lines for both formats; `yaml` and `cir` write
//! each format; this module checks that what they wrote reads back as what was meant.

mod cir;
mod layout;
mod yaml;

pub use cir::{cir_fits, format_document, statements_of, to_cir, to_cir_study};
pub use layout::LINE_WIDTH;
pub use yaml::{to_yaml, to_yaml_study, yaml_scalar};

use crate::circuit::{parse_circuit_yaml, CircuitAst};
use crate::diagnostic::Diagnostic;
use crate::dsl;
use crate::read::{circuit_eq, parse_study_parts, Format};
use crate::source::{SourceFile, Spanned};
use crate::tree::{parse_yaml, Tree};
use std::sync::Arc;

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
