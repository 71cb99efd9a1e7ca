//! Total blood volume in the closed seed loop (chamber volumes plus C x P of every
//! compliance) stays constant to 1e-8 relative over a 20-cycle run.

mod common;
use circuitc_analysis::{RunOptions, Simulator};
use common::*;

#[test]
fn blood_volume_is_conserved_over_20_cycles() {
    let netlist = load("models/heart_lung.yaml");
    let system = compile(&netlist);
    let (mut sim, _) = Simulator::from_netlist(&netlist).unwrap_or_else(|_| panic!("setup"));
    let out = sim.run(&RunOptions { cycles: Some(20), waveforms: true, whole_run: true }, None).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(out.cycles, 20);
    let w = out.waveforms.expect("waveforms");
    let nodes = system.node_names.len();
    let v0 = system.stored_volume(&system.y0);
    assert!(v0 > 300.0, "initial volume {v0}");
    let last_t = w.rows.last().map(|r| r[0]).unwrap_or(0.0);
    assert!((last_t - 16.0).abs() < 1e-9, "ran to {last_t}");
    for row in &w.rows {
        let v = system.stored_volume(&row[1 + nodes..]);
        assert!((v - v0).abs() <= 1e-8 * v0, "t = {}: volume {v} vs {v0}", row[0]);
    }
}
