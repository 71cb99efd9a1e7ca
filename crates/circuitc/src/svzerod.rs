//! `circuitc import CASE.json` and `circuitc run CASE.json`: svZeroDSolver files.

use crate::Failure;
use circuitc_svzerod::{Case, Units};
use circuitc_syntax::write::write_checked;
use circuitc_syntax::Diagnostic;
use circuitc_syntax::Format;
use std::path::Path;

pub use circuitc_input::is_svzerod;
use circuitc_input::{load_svzerod as load, svzerod_failure as failure, svzerod_with_initial_state as with_initial_state};

pub fn units(arg: &str) -> Result<Units, String> {
    Units::parse(arg).ok_or_else(|| format!("unknown unit system `{arg}`; expected cgs, si or mmhg"))
}

fn load_with(path: &Path, units: Units, options: circuitc_svzerod::Options) -> Result<Case, Failure> {
    let file = circuitc_syntax::read_source(path)?;
    Ok(circuitc_svzerod::import_with(&file, units, options)?)
}

/// `circuitc import CASE.json [-o OUT.yaml|OUT.cir] [--conserve-volume]`: the circuit on stdout or in OUT.
pub fn import(input: &Path, output: Option<&Path>, units: Units, options: circuitc_svzerod::Options) -> Result<(), Failure> {
    let mut case = load_with(input, units, options)?;
    let yaml = with_initial_state(&mut case)?;
    let Some(out) = output else {
        print!("{yaml}");
        return Ok(());
    };
    let name = out.display().to_string();
    let text = match Format::of_output(&name) {
        Some(Format::Yaml) => yaml,
        Some(Format::Cir) => {
            let file = circuitc_syntax::SourceFile::new(name.clone(), yaml);
            write_checked(&circuitc_syntax::parse_circuit_yaml(&file)?, Format::Cir, &name)?
        }
        None => {
            return Err(Diagnostic::new(format!("cannot tell the format of `{name}` from its name"))
                .label("expected an output file ending in `.cir`, `.yaml` or `.yml`")
                .into())
        }
    };
    std::fs::write(out, text).map_err(|e| Failure::Run(format!("cannot write `{name}`: {e}")))
}

/// `circuitc run CASE.json [--out DIR]`: run it as svZeroDSolver does; with DIR, write
/// DIR/svzerod.csv (svZeroDSolver's layout) and DIR/circuit.yaml (what ran).
pub fn run(input: &Path, out: Option<&Path>, units: Units) -> Result<(), Failure> {
    let mut case = load(input, units)?;
    let started = std::time::Instant::now();
    let output = circuitc_svzerod::run(&mut case).map_err(failure)?;
    let elapsed = started.elapsed().as_secs_f64();
    println!(
        "{}: {} cycles of {} s, {} variables at {} times ({elapsed:.2} s)",
        input.display(),
        case.cycles,
        case.period,
        output.table.names.len(),
        output.table.times.len()
    );
    if let Some(dir) = out {
        let write = |name: &str, text: &str| {
            std::fs::create_dir_all(dir)
                .and_then(|_| std::fs::write(dir.join(name), text))
                .map_err(|e| Failure::Run(format!("cannot write `{}`: {e}", dir.join(name).display())))
        };
        write("svzerod.csv", &output.csv)?;
        write("circuit.yaml", &output.yaml)?;
        println!("wrote {}", dir.join("svzerod.csv").display());
    }
    Ok(())
}

/// `circuitc export --format svzerod CIRCUIT [-o CASE.json]`.
pub fn export(circuit: &Path, format: &str, output: Option<&Path>, units: Units) -> Result<(), Failure> {
    if format != "svzerod" {
        return Err(Diagnostic::new(format!("unknown export format `{format}`")).label("expected `--format svzerod`").into());
    }
    let file = circuitc_syntax::read_source(circuit)?;
    let json = circuitc_svzerod::export(&circuitc_syntax::parse_circuit_file(&file)?, units)?;
    match output {
        Some(out) => std::fs::write(out, json).map_err(|e| Failure::Run(format!("cannot write `{}`: {e}", out.display()))),
        None => {
            print!("{json}");
            Ok(())
        }
    }
}
