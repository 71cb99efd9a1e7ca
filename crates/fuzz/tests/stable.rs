//! The fuzz targets' checks on stable Rust: every seed file, and deterministic mutations of
//! them (byte flips, truncations, splices, repeated chunks), through every target.
//!
//! `cargo test -p circuitc-fuzz` (part of `cargo test --workspace`; add `--release` and set
//! `FUZZ_ROUNDS` for a longer run). Real coverage-guided fuzzing needs nightly: see
//! fuzz/README.md.

use std::path::{Path, PathBuf};

fn seeds() -> Vec<Vec<u8>> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let mut dirs: Vec<PathBuf> = vec![root.join("models"), root.join("tests/corpus"), root.join("tests/corpus/include")];
    for t in ["yaml", "dsl", "expr"] {
        dirs.push(root.join("fuzz/seeds").join(t));
    }
    let mut out = vec![Vec::new()];
    for dir in dirs {
        let Ok(entries) = std::fs::read_dir(&dir) else {
            continue;
        };
        let mut paths: Vec<PathBuf> = entries.flatten().map(|e| e.path()).collect();
        paths.sort();
        for p in paths {
            if p.is_file() {
                if let Ok(bytes) = std::fs::read(&p) {
                    out.push(bytes);
                }
            }
        }
    }
    out
}

/// xorshift64*: deterministic, no dependencies.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545F4914F6CDD1D)
    }
    fn below(&mut self, n: usize) -> usize {
        if n == 0 {
            0
        } else {
            (self.next() % n as u64) as usize
        }
    }
}

const INTERESTING: &[&[u8]] = &[
    b"\n",
    b" ",
    b"\t",
    b"=",
    b"->",
    b"[",
    b"]",
    b"{",
    b"}",
    b",",
    b"\"",
    b"\\",
    b"#",
    b":",
    b"init",
    b"null",
    b"include \"x.cir\"\n",
    b"param ",
    b"node ",
    b"(",
    b")",
    b"^",
    b"*",
    b"/",
    b"e",
    b"1e999",
    b"0.8 mmHg/ml",
    b"\xc3\xa9",
    b"- ",
    b"&a",
    b"*a",
    b"'",
];

fn mutate(rng: &mut Rng, seeds: &[Vec<u8>]) -> Vec<u8> {
    let mut v = seeds[rng.below(seeds.len())].clone();
    for _ in 0..1 + rng.below(4) {
        let at = rng.below(v.len() + 1);
        match rng.below(6) {
            0 if !v.is_empty() => {
                let i = rng.below(v.len());
                v[i] ^= 1 << rng.below(8);
            }
            1 => v.truncate(at),
            2 => {
                let tok = INTERESTING[rng.below(INTERESTING.len())];
                v.splice(at..at, tok.iter().copied());
            }
            3 if !v.is_empty() => {
                let end = (at + rng.below(16)).min(v.len());
                v.drain(at.min(end)..end);
            }
            4 => {
                let other = &seeds[rng.below(seeds.len())];
                let from = rng.below(other.len() + 1);
                let to = (from + rng.below(64)).min(other.len());
                v.splice(at..at, other[from..to].iter().copied());
            }
            _ => {
                let end = (at + 1 + rng.below(8)).min(v.len());
                let chunk: Vec<u8> = v[at.min(end)..end].to_vec();
                for _ in 0..rng.below(40) {
                    v.splice(at..at, chunk.iter().copied());
                }
            }
        }
    }
    v
}

fn rounds() -> usize {
    std::env::var("FUZZ_ROUNDS").ok().and_then(|s| s.parse().ok()).unwrap_or(3000)
}

/// Run on a thread with a main thread's stack (8 MiB): the command line parses in its main
/// thread, and test threads get only 2 MiB.
fn run(target: fn(&[u8]), seed: u64) {
    std::thread::Builder::new()
        .stack_size(8 << 20)
        .spawn(move || run_here(target, seed))
        .expect("spawn")
        .join()
        .expect("a target panicked");
}

fn run_here(target: fn(&[u8]), seed: u64) {
    let seeds = seeds();
    for s in &seeds {
        target(s);
    }
    let mut rng = Rng(seed);
    let dump = std::env::var_os("FUZZ_DUMP");
    for _ in 0..rounds() {
        let input = mutate(&mut rng, &seeds);
        if let Some(path) = &dump {
            // The input about to run, for finding what crashed the whole process.
            let _ = std::fs::write(path, &input);
        }
        target(&input);
    }
}

#[test]
fn yaml_target_on_stable() {
    run(circuitc_fuzz::yaml, 0x9E3779B97F4A7C15);
}

#[test]
fn dsl_target_on_stable() {
    run(circuitc_fuzz::dsl, 0xD1B54A32D192ED03);
}

#[test]
fn expr_target_on_stable() {
    run(circuitc_fuzz::expr, 0x8CB92BA72F3D8DD7);
}
