//! `circuitc`: simulate a circuit file, check it, draw it, or list the element catalog.
//!
//! Exit codes: 0 success, 1 a run failed (solver error, no steady state), 2 bad input or usage.

mod catalog;
mod run;

use circuitc_model::Netlist;
use circuitc_syntax::{Diagnostic, Diagnostics};
use clap::{Parser, Subcommand};
use std::path::{Path, PathBuf};
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    name = "circuitc",
    version,
    about = "Declarative 0D cardiovascular circuit models, compiled and integrated with CVODE"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Simulate a circuit to periodic steady state and print its metrics
    Run {
        file: PathBuf,
        /// Override a parameter: `T=0.9 s`, `RV.Emax=0.4`, `pulmonary.R=0.2` (repeatable)
        #[arg(long = "set", value_name = "PATH=VALUE")]
        set: Vec<String>,
        /// Print one JSON document on stdout instead of tables
        #[arg(long)]
        json: bool,
        /// Write metrics.json and waveforms.csv into this directory
        #[arg(long, value_name = "DIR")]
        out: Option<PathBuf>,
        /// Run exactly N cycles from the initial state and read the last (the paper reads cycle 11)
        #[arg(long, value_name = "N")]
        cycles: Option<u32>,
        /// Write waveforms of the whole run, not only the final cycle
        #[arg(long)]
        whole_run: bool,
    },
    /// Validate a circuit; print its nodes, elements and state vector
    Check { file: PathBuf },
    /// Print the circuit as Graphviz DOT (after expansion into primitives)
    Graph { file: PathBuf },
    /// Print the element catalog: equations, parameters, units
    Elements,
}

/// What went wrong, mapped to an exit code.
pub enum Failure {
    /// Bad input or usage: exit 2.
    Input(Diagnostics),
    /// A run failed: exit 1.
    Run(String),
}

impl From<Diagnostic> for Failure {
    fn from(d: Diagnostic) -> Self {
        Failure::Input(d.into())
    }
}

impl From<Diagnostics> for Failure {
    fn from(d: Diagnostics) -> Self {
        Failure::Input(d)
    }
}

/// Read and check a circuit file, applying `--set` overrides.
pub fn load_circuit(path: &Path, sets: &[String]) -> Result<Netlist, Failure> {
    let file = circuitc_syntax::read_source(path)?;
    let ast = circuitc_syntax::parse_circuit_yaml(&file)?;
    let mut netlist = Netlist::from_ast(&ast)?;
    for s in sets {
        netlist.set_from_arg(s)?;
    }
    Ok(netlist)
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Run {
            file,
            set,
            json,
            out,
            cycles,
            whole_run,
        } => run::run(&file, &set, json, out.as_deref(), cycles, whole_run),
        Command::Check { file } => run::check(&file),
        Command::Graph { file } => run::graph(&file),
        Command::Elements => {
            print!("{}", catalog::render());
            Ok(())
        }
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(Failure::Input(d)) => {
            eprintln!("{d}");
            ExitCode::from(2)
        }
        Err(Failure::Run(msg)) => {
            eprintln!("error: {msg}");
            ExitCode::from(1)
        }
    }
}
