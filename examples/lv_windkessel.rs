//! A left ventricle ejecting into a Windkessel, built in code (no circuit file), simulated
//! to periodic steady state, with its aortic pressure waveform read back.
//!
//!     cargo run --release --example lv_windkessel
//!
//! The venous side is a reservoir held at 8 mmHg by a prescribed pressure source.

use circuitc_analysis::{RunOptions, Simulator};
use circuitc_model::{element, CircuitBuilder};

fn main() {
    let circuit = CircuitBuilder::new("lv_windkessel")
        .parameter("T", "0.8 s")
        .nodes(&["veins", "lv", "ao"])
        .element(element("reservoir", "pressure_source").set("node", "veins").set("P", "8 mmHg"))
        .element(
            element("MV", "valve")
                .set("from", "veins")
                .set("to", "lv")
                .set("leff", "1.25 cm")
                .set("Aann", "5 cm^2")
                .set("Kvo", 40)
                .set("Kvc", 53.3),
        )
        .element(
            element("LV", "chamber")
                .set("node", "lv")
                .set("Emax", "3 mmHg/ml")
                .set("Emin", "0.08 mmHg/ml")
                .set("V0", "10 ml")
                .set("tau1", "0.269*T")
                .set("tau2", "0.452*T")
                .set("m1", 1.32)
                .set("m2", 27.4)
                .init("V", "120 ml"),
        )
        .element(
            element("AV", "valve")
                .set("from", "lv")
                .set("to", "ao")
                .set("leff", "2.2 cm")
                .set("Aann", "5 cm^2")
                .set("Kvo", 16)
                .set("Kvc", 20),
        )
        .element(
            element("systemic", "rcr")
                .set("from", "ao")
                .set("to", "veins")
                .set("Za", 0.0776)
                .set("R", 1.1032)
                .set("C", 0.8131)
                .init("Pc", "80 mmHg"),
        )
        .simulation("output_step", "0.01 s");

    // Errors from a built circuit are located in its generated YAML, like a file's.
    let netlist = circuit.build().unwrap_or_else(|d| panic!("{d}"));
    let (mut sim, _) = Simulator::from_netlist(&netlist).unwrap_or_else(|_| panic!("cannot set up the simulation"));
    let out = sim.run(&RunOptions { waveforms: true, ..Default::default() }, None).unwrap_or_else(|e| panic!("{e}"));

    println!("{} cycles to periodic steady state (converged: {:?})", out.cycles, out.converged);
    for name in ["LVEDV", "LVESV", "LVEF", "LVSP", "AOSP", "AODP", "CO"] {
        println!("  {name:<6} {:8.2}", out.metrics.get(name).unwrap_or(f64::NAN));
    }
    let w = out.waveforms.expect("waveforms were requested");
    let ao = w.columns.iter().position(|c| c == "P[ao]").expect("aortic pressure column");
    println!("aortic pressure over the final cycle (every 0.1 s):");
    for row in w.rows.iter().step_by(10) {
        println!("  t = {:5.2} s   P_ao = {:6.1} mmHg", row[0], row[ao]);
    }
}
