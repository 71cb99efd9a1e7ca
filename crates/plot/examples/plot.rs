//! Redraws the figures (and optionally the report) of a results directory:
//! `cargo run -p circuitc-plot --example plot -- DIR [--report]`.

fn main() {
    let mut args = std::env::args().skip(1);
    let Some(dir) = args.next() else {
        eprintln!("usage: plot DIR [--report]");
        std::process::exit(2);
    };
    let report = args.any(|a| a == "--report");
    let dir = std::path::Path::new(&dir);
    let result = if report {
        circuitc_plot::write_report(dir, env!("CARGO_PKG_VERSION")).map(|p| vec![p])
    } else {
        circuitc_plot::plot_dir(dir).map(|s| s.files)
    };
    match result {
        Ok(files) => files.iter().for_each(|f| println!("{}", f.display())),
        Err(e) => {
            eprintln!("error: {e}");
            std::process::exit(1);
        }
    }
}
