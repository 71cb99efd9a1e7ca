//! The end-to-end tests: every test file under the repository's `tests/` directory, each as a
//! module of this one test binary (`tests/analytic.rs` is module `analytic`,
//! `tests/corpus/model.rs` is `corpus_model`). `build.rs` finds them, so a new file needs no
//! registration. Run one file's tests with `cargo test -p circuitc --test e2e analytic::`.

include!(concat!(env!("OUT_DIR"), "/e2e_tests.rs"));
