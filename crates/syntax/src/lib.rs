//! Front end of circuitc: circuit files as a syntax tree with spans, and located diagnostics.
//!
//! Text goes in (YAML, or the compact text language of [`dsl`]), a [`CircuitAst`] comes out
//! whose every name and value remembers the file, line and column it came from, so later stages
//! can point at the user's mistake. [`read`] reads a file of either format by its name;
//! [`mod@write`] turns a circuit back into either format.

#![warn(missing_docs)]

pub mod circuit;
pub mod diagnostic;
pub mod dsl;
pub mod read;
pub mod source;
pub mod tree;
pub mod write;

pub use circuit::{circuit_from_tree, parse_circuit_yaml, CircuitAst, ElementAst, Entry};
pub use diagnostic::{closest, Diagnostic, Diagnostics};
pub use dsl::{parse_cir_file, parse_cir_file_with, parse_circuit_cir, parse_circuit_cir_with, CirFile};
pub use read::{circuit_eq, parse_circuit_file, parse_study_parts, Format};
pub use source::{SourceFile, Span, Spanned};
pub use tree::{parse_yaml, Tree};
pub use write::{format_file, to_cir, to_cir_study, to_yaml, to_yaml_study};

/// Read a circuit file from disk; the error for a missing file is a diagnostic like any other.
pub fn read_source(path: &std::path::Path) -> Result<std::sync::Arc<SourceFile>, Diagnostic> {
    match std::fs::read_to_string(path) {
        Ok(text) => Ok(SourceFile::new(path.display().to_string(), text)),
        Err(e) => Err(Diagnostic::new(format!("cannot read `{}`: {e}", path.display())).label("expected a readable circuit or study file")),
    }
}
