//! Analytic evaluators and helpers shared by the integration tests.
#![allow(dead_code)]

use std::path::{Path, PathBuf};

use circuitc_batch::{read_manifest, Evaluator};

/// A fresh, empty directory for one test.
pub fn test_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join("circuitc-batch-tests").join(format!("{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

pub fn names(v: &[&str]) -> Vec<String> {
    v.iter().map(|s| s.to_string()).collect()
}

/// Evaluator from a closure.
pub struct FnEval<F> {
    pub names: Vec<String>,
    pub f: F,
}

impl<F: FnMut(&[f64]) -> Result<Vec<f64>, String> + Send> Evaluator for FnEval<F> {
    fn output_names(&self) -> &[String] {
        &self.names
    }
    fn evaluate(&mut self, x: &[f64]) -> Result<Vec<f64>, String> {
        (self.f)(x)
    }
}

pub fn boxed<F>(outputs: &[&str], f: F) -> Box<dyn Evaluator>
where
    F: FnMut(&[f64]) -> Result<Vec<f64>, String> + Send + 'static,
{
    Box::new(FnEval { names: names(outputs), f })
}

/// Ishigami: y = sin x1 + a sin^2 x2 + b x3^4 sin x1 on [-pi, pi]^3.
pub fn ishigami(x: &[f64]) -> f64 {
    let (a, b) = (7.0, 0.1);
    x[0].sin() + a * x[1].sin().powi(2) + b * x[2].powi(4) * x[0].sin()
}

/// Analytic (S1, ST) of the Ishigami function with a = 7, b = 0.1, and S13 (the only
/// nonzero second-order index).
pub fn ishigami_indices() -> ([f64; 3], [f64; 3], f64) {
    let (a, b) = (7.0f64, 0.1f64);
    let pi = std::f64::consts::PI;
    let v1 = 0.5 * (1.0 + b * pi.powi(4) / 5.0).powi(2);
    let v2 = a * a / 8.0;
    let v13 = b * b * pi.powi(8) * (1.0 / 18.0 - 1.0 / 50.0);
    let v = v1 + v2 + v13;
    ([v1 / v, v2 / v, 0.0], [(v1 + v13) / v, v2 / v, v13 / v], v13 / v)
}

/// Sobol G-function on [0, 1]^d.
pub fn g_function(x: &[f64], a: &[f64]) -> f64 {
    x.iter().zip(a).map(|(&xi, &ai)| ((4.0 * xi - 2.0).abs() + ai) / (1.0 + ai)).product()
}

/// Analytic (S1, ST) of the G-function.
pub fn g_indices(a: &[f64]) -> (Vec<f64>, Vec<f64>) {
    let vi: Vec<f64> = a.iter().map(|ai| 1.0 / (3.0 * (1.0 + ai).powi(2))).collect();
    let total: f64 = vi.iter().map(|v| 1.0 + v).product::<f64>() - 1.0;
    let s1 = vi.iter().map(|v| v / total).collect();
    let st = vi.iter().map(|v| v * (total + 1.0) / (1.0 + v) / total).collect();
    (s1, st)
}

/// Every column of a complete directory, as bits, for bit-for-bit comparisons; plus the
/// status messages.
pub fn table_bits(dir: &Path) -> Vec<(String, Vec<u64>)> {
    let m = read_manifest(dir).unwrap();
    let mut out = Vec::new();
    for name in std::iter::once(&"row".to_string()).chain(&m.input_names).chain(&m.output_names) {
        let col = circuitc_batch::read_column(dir, name).unwrap();
        out.push((name.clone(), col.iter().map(|v| v.to_bits()).collect()));
    }
    let st = circuitc_batch::read_status(dir).unwrap();
    out.push(("failed".into(), st.failed.iter().map(|f| f.row).collect()));
    out
}

/// The manifest and every chunk file's bytes.
pub fn dir_bytes(dir: &Path) -> Vec<(String, Vec<u8>)> {
    let mut files = vec![("manifest.json".to_string(), std::fs::read(dir.join("manifest.json")).unwrap())];
    let mut chunks: Vec<_> = std::fs::read_dir(dir.join("chunks")).unwrap().map(|e| e.unwrap().path()).collect();
    chunks.sort();
    for c in chunks {
        files.push((c.file_name().unwrap().to_string_lossy().into_owned(), std::fs::read(&c).unwrap()));
    }
    files
}
