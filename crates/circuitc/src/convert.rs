//! `circuitc convert A B` and `circuitc fmt FILE`: between the two circuit formats, and the
//! canonical layout of either.
//!
//! Both check their output before writing it: the converted text must read back as the same
//! circuit, the formatted text must say the same as the file did. A `.cir` file's includes are
//! followed by `convert` (the output is one self-contained file) and kept by `fmt`. Comments of
//! the input file are carried over by both. A study file converts to a self-contained study
//! file: the circuit it names (`circuit: FILE`) or includes is embedded.

use circuitc_syntax::write::{format_checked, write_checked, write_study_checked};
use circuitc_syntax::Format;
use circuitc_syntax::{parse_circuit_file, parse_study_parts, read_source, Diagnostic};
use std::path::Path;

/// Convert a circuit or study file to the format its output name asks for (`.cir`, `.yaml`,
/// `.yml`).
pub fn convert(input: &Path, output: &Path) -> Result<(), Diagnostic> {
    let name = output.display().to_string();
    let Some(format) = Format::of_output(&name) else {
        return Err(Diagnostic::new(format!("cannot tell the format of `{name}` from its name"))
            .label("expected an output file ending in `.cir`, `.yaml` or `.yml`"));
    };
    let file = read_source(input)?;
    // A study file (YAML with `studies:`, `.cir` with `study` statements) keeps its studies;
    // its circuit is written out in full.
    let text = match parse_study_parts(&file)? {
        Some((ast, studies)) => write_study_checked(&ast, &studies, format, &name)?,
        None => write_checked(&parse_circuit_file(&file)?, format, &name)?,
    };
    write(output, &text)
}

/// Format a circuit file in place (either format). The file is rewritten only if it changes.
pub fn fmt(file: &Path) -> Result<(), Diagnostic> {
    let source = read_source(file)?;
    let text = format_checked(&source)?;
    if text != source.text {
        write(file, &text)?;
    }
    Ok(())
}

/// Whether a circuit file is already formatted (for `circuitc fmt --check`).
pub fn is_formatted(file: &Path) -> Result<bool, Diagnostic> {
    let source = read_source(file)?;
    Ok(format_checked(&source)? == source.text)
}

fn write(path: &Path, text: &str) -> Result<(), Diagnostic> {
    std::fs::write(path, text)
        .map_err(|e| Diagnostic::new(format!("cannot write `{}`: {e}", path.display())).label("expected a writable file"))
}
