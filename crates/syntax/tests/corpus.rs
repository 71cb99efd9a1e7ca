//! The broken-file corpus in `tests/corpus/`: every file there (both formats) is read by the
//! front end and must fail with the diagnostic its `.expected` file describes.
//!
//! An expected file holds lines `at: LINE:COL` (or `at: FILE:LINE:COL`, FILE a suffix of the
//! file the error points into) for where the error points, and `contains: TEXT` for text the
//! rendered message must hold; `#` lines are comments. Files named `*.model.*` hold mistakes
//! only the element registry can see; the circuitc crate runs them (tests/corpus/model.rs).
//! Files under `tests/corpus/include/` are only included by the others.

#[path = "../../../tests/corpus/expect.rs"]
mod expect;

use circuitc_syntax::{parse_circuit_file, read_source};
use expect::{corpus_files, mismatch, parse_expected};
use std::path::Path;

#[test]
fn broken_files_give_their_expected_diagnostics() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../tests/corpus");
    let files = corpus_files(&dir, false);
    assert!(files.len() >= 30, "the corpus is missing: {}", dir.display());
    let mut failures = Vec::new();
    for path in &files {
        let expected = parse_expected(&expect::expected_path(path));
        // A thread with a main thread's stack, as the command line has.
        let p = path.clone();
        let result = std::thread::Builder::new()
            .stack_size(8 << 20)
            .spawn(move || read_source(&p).and_then(|f| parse_circuit_file(&f)).err())
            .unwrap()
            .join()
            .unwrap_or_else(|_| panic!("{} made the front end panic", path.display()));
        match result {
            None => failures.push(format!("{}: read without error", path.display())),
            Some(d) => {
                if let Some(why) = mismatch(&d, &expected) {
                    failures.push(format!("{}: {why}", path.display()));
                }
            }
        }
    }
    assert!(failures.is_empty(), "\n{}", failures.join("\n\n"));
}
