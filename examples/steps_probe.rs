use circuitc_model::Netlist;
use circuitc_solve::{Cvode, SolverOptions};
fn main() {
    let path = std::env::args().nth(1).unwrap();
    let text = std::fs::read_to_string(&path).unwrap();
    let netlist = Netlist::from_yaml_str(&path, &text).unwrap();
    let (_r, sys) = circuitc_compile::compile_netlist(&netlist).unwrap();
    let y0 = sys.y0.clone();
    let names = sys.state_names.clone();
    let mut cv = Cvode::new(
        sys,
        0.0,
        &y0,
        &SolverOptions {
            rtol: 1e-6,
            atol: 1e-8,
            ..Default::default()
        },
    )
    .unwrap();
    cv.advance_to(8.0).unwrap();
    let s0 = cv.stats().steps;
    let mut bins = vec![0u32; 80];
    while cv.t() < 8.8 {
        let t = cv.step(8.8).unwrap();
        let b = (((t - 8.0) / 0.01) as usize).min(79);
        if t < 8.012 {
            let y = cv.state();
            println!("t {:.6} h {:.2e} mv q {:.3e} xi {:.3e} av q {:.3e} xi {:.3e} tv q {:.3e} xi {:.3e} pv q {:.3e} xi {:.3e}", t, cv.last_step(), y[4], y[5], y[6], y[7], y[8], y[9], y[10], y[11]);
        }
        bins[b] += 1;
    }
    println!("steps in cycle 11: {}", cv.stats().steps - s0);
    for (i, b) in bins.iter().enumerate() {
        if *b > 20 {
            println!(
                "{:.2}-{:.2}: {}",
                8.0 + i as f64 * 0.01,
                8.01 + i as f64 * 0.01,
                b
            );
        }
    }
    let _ = names;
}
