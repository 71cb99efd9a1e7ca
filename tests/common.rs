//! Shared helpers for the end-to-end tests.
#![allow(dead_code)]

use circuitc_compile::System;
use circuitc_model::Netlist;
use std::path::PathBuf;
use std::process::Command;

pub fn repo_path(rel: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..").join(rel)
}

/// What one run of the `circuitc` binary printed, and its exit code.
pub struct Cli {
    pub code: i32,
    pub stdout: String,
    pub stderr: String,
}

/// Run the `circuitc` binary; whatever the input, it must not panic.
pub fn circuitc(args: &[&str]) -> Cli {
    let out = Command::new(env!("CARGO_BIN_EXE_circuitc")).args(args).output().expect("run circuitc");
    let r = Cli {
        code: out.status.code().unwrap_or(-1),
        stdout: String::from_utf8_lossy(&out.stdout).into_owned(),
        stderr: String::from_utf8_lossy(&out.stderr).into_owned(),
    };
    assert!(!r.stderr.contains("panicked"), "{}", r.stderr);
    r
}

/// A per-process scratch directory for one test file's inputs (`tag` names the file).
pub fn temp_dir(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("circuitc-{tag}-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// `text` written to `name` in `tag`'s scratch directory.
pub fn write_temp(tag: &str, name: &str, text: &str) -> PathBuf {
    let path = temp_dir(tag).join(name);
    std::fs::write(&path, text).unwrap();
    path
}

/// `circuitc run` on `text`, written to `name` in `tag`'s scratch directory, with `extra` args.
pub fn run_temp(tag: &str, name: &str, text: &str, extra: &[&str]) -> Cli {
    let path = write_temp(tag, name, text);
    let mut args = vec!["run", path.to_str().unwrap()];
    args.extend_from_slice(extra);
    circuitc(&args)
}

/// The JSON document a successful run printed.
pub fn json(o: &Cli) -> serde_json::Value {
    assert_eq!(o.code, 0, "stderr:\n{}", o.stderr);
    serde_json::from_str(&o.stdout).unwrap_or_else(|e| panic!("not JSON ({e}):\n{}", o.stdout))
}

pub fn load(rel: &str) -> Netlist {
    let path = repo_path(rel);
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    Netlist::from_yaml_str(rel, &text).unwrap_or_else(|d| panic!("{d}"))
}

pub fn compile(netlist: &Netlist) -> System {
    circuitc_compile::compile_netlist(netlist).unwrap_or_else(|d| panic!("{d}")).1
}

/// Small deterministic generator (xorshift64*), so the tests need no RNG crate.
pub struct Rng(pub u64);

impl Rng {
    pub fn next(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        (self.0.wrapping_mul(0x2545F4914F6CDD1D) >> 11) as f64 / (1u64 << 53) as f64
    }
    pub fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.next()
    }
}

/// A random but physiological state of the seed model, by state name.
pub fn random_seed_state(system: &System, rng: &mut Rng) -> Vec<f64> {
    system
        .state_names
        .iter()
        .map(|name| {
            if name.ends_with(".V") {
                rng.range(15.0, 200.0)
            } else if name.ends_with(".q") {
                rng.range(-50.0, 500.0)
            } else if name.ends_with(".xi") {
                rng.range(0.01, 0.99)
            } else if name.ends_with(".theta") {
                // Leaflet angles, rad. Nearly closed (theta -> theta_min) the valve's dq/dt
                // reaches 1e13 and round-off swamps central differences; the unit test in
                // leaflet_valve.rs checks that region by itself.
                rng.range(0.4, 1.3)
            } else if name.ends_with(".omega") {
                rng.range(-200.0, 200.0)
            } else {
                rng.range(0.0, 120.0)
            }
        })
        .collect()
}
