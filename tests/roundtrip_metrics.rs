//! Property test: any valid circuit converted YAML -> text -> YAML is the same netlist and
//! simulates to the same metrics.
//!
//! The circuits are random but simulatable: a closed loop of nodes (each with a compliance or
//! a chamber to ground) joined by resistors, inertances, valves and RCRs, optionally driven by
//! a flow source; or an open chain from a pressure source through such elements to ground.
//! Parameters are physically sane and positive, sometimes written with units. The YAML text is
//! written here by hand (not by the writer under test). Each case runs the original YAML, the
//! `.cir` conversion and the YAML converted back: all three must give bit-identical metrics,
//! or fail with the same messages; nothing may panic. Few cases, so this stays fast.

use circuitc_analysis::{RunOptions, SetupError, Simulator};
use circuitc_model::Netlist;
use circuitc_syntax::{circuit_eq, parse_circuit_cir_with, parse_circuit_yaml, to_cir, to_yaml, CircuitAst, SourceFile};
use proptest::prelude::*;
use proptest::strategy::ValueTree;

#[derive(Clone, Debug)]
enum Edge {
    Resistor(f64),
    Inertance(f64),
    /// Annulus area (cm^2), effective length (cm), opening and closing rates.
    Valve(f64, f64, f64, f64),
    /// Za, R, C.
    Rcr(f64, f64, f64),
}

#[derive(Clone, Debug)]
enum Store {
    Compliance(f64, f64),
    /// Emax, Emin, V0, initial volume.
    Chamber(f64, f64, f64, f64),
}

#[derive(Clone, Debug)]
struct Gen {
    closed: bool,
    /// Per node (the first node of an open chain is the pressure source's instead).
    stores: Vec<Store>,
    /// Edge i joins node i to node i + 1 (and, in a loop, the last node to the first).
    edges: Vec<Edge>,
    /// Flow source amplitude (ml/s) in a loop, source mean pressure (mmHg) in a chain.
    drive: Option<f64>,
    period: f64,
    units: bool,
}

fn edge() -> impl Strategy<Value = Edge> {
    prop_oneof![
        (0.02..2.0f64).prop_map(Edge::Resistor),
        (0.001..0.05f64).prop_map(Edge::Inertance),
        (2.0..6.0f64, 1.0..2.5f64, 100.0..400.0f64, 100.0..500.0f64).prop_map(|(a, l, o, c)| Edge::Valve(a, l, o, c)),
        (0.01..0.2f64, 0.1..1.5f64, 0.5..4.0f64).prop_map(|(za, r, c)| Edge::Rcr(za, r, c)),
    ]
}

fn store() -> impl Strategy<Value = Store> {
    prop_oneof![
        (0.5..5.0f64, 0.0..20.0f64).prop_map(|(c, p)| Store::Compliance(c, p)),
        (0.5..3.0f64, 0.03..0.1f64, 0.0..15.0f64, 60.0..160.0f64).prop_map(|(a, b, v0, v)| Store::Chamber(a, b, v0, v)),
    ]
}

fn circuit() -> impl Strategy<Value = Gen> {
    (any::<bool>(), 2usize..5, any::<bool>(), 0.6..1.0f64, any::<bool>()).prop_flat_map(|(closed, n, driven, period, units)| {
        let edges = if closed { n } else { n - 1 };
        (
            prop::collection::vec(store(), n),
            prop::collection::vec(edge(), edges),
            if driven || !closed { prop::option::of(5.0..60.0f64).boxed() } else { Just(None).boxed() },
        )
            .prop_map(move |(stores, edges, drive)| Gen { closed, stores, edges, drive, period, units })
    })
}

/// A number with a unit when `units` says so (converted back to the internal unit).
fn q(x: f64, internal: &str, units: bool) -> String {
    match (units, internal) {
        (true, "ml/mmHg") => format!("{} ml/mmHg", x),
        (true, "mmHg") => format!("{} kPa", x * 0.133322387415),
        (true, "ml") => format!("{} ml", x),
        (true, "s") => format!("{} ms", x * 1000.0),
        // The period always has its unit: `t/T` must be dimensionless.
        (false, "s") => format!("{x} s"),
        _ => format!("{x}"),
    }
}

/// The circuit as YAML text.
fn yaml(g: &Gen) -> String {
    let n = g.stores.len();
    let u = g.units;
    let node = |i: usize| format!("n{}", i % n);
    let mut els = Vec::new();
    let mut chambers = Vec::new();
    for (i, s) in g.stores.iter().enumerate() {
        if !g.closed && i == 0 {
            // The chain's first node is held by the pressure source.
            let p0 = g.drive.unwrap_or(20.0);
            els.push(format!("  P0: {{kind: pressure_source, node: n0, P: \"{p0} + 5*sin(2*pi*t/T)\"}}"));
            continue;
        }
        els.push(match s {
            Store::Compliance(c, p) => {
                format!("  S{i}: {{kind: compliance, node: {}, C: {}, init: {{P: {}}}}}", node(i), q(*c, "ml/mmHg", u), q(*p, "mmHg", u))
            }
            Store::Chamber(emax, emin, v0, v) => {
                chambers.push(format!("S{i}"));
                format!(
                    "  S{i}: {{kind: chamber, node: {}, Emax: {emax}, Emin: {emin}, V0: {}, tau1: 0.269*T, tau2: 0.452*T, \
                     m1: 1.32, m2: 27.4, Td: {}, init: {{V: {}}}}}",
                    node(i),
                    q(*v0, "ml", u),
                    q(0.1 * i as f64 * g.period, "s", u),
                    q(*v, "ml", u)
                )
            }
        });
    }
    for (i, e) in g.edges.iter().enumerate() {
        let (a, b) = (node(i), node(i + 1));
        els.push(match e {
            Edge::Resistor(r) => format!("  E{i}: {{kind: resistor, from: {a}, to: {b}, R: {r}}}"),
            Edge::Inertance(l) => format!("  E{i}: {{kind: inertance, from: {a}, to: {b}, L: {l}}}"),
            Edge::Valve(area, len, o, c) => format!(
                "  E{i}: {{kind: valve, from: {a}, to: {b}, leff: {len} cm, Aann: {area} cm^2, Kvo: {o}, Kvc: {c}, \
                 init: {{q: 10 ml/s, xi: 0.5}}}}"
            ),
            Edge::Rcr(za, r, c) => format!("  E{i}: {{kind: rcr, from: {a}, to: {b}, Za: {za}, R: {r}, C: {c}, init: {{Pc: 5}}}}"),
        });
    }
    if g.closed {
        if let Some(amp) = g.drive {
            let amp = if g.units { format!("({amp} ml/s)") } else { format!("{amp}") };
            els.push(format!("  Q: {{kind: flow_source, from: n0, to: n1, Q: \"{amp}*sin(2*pi*t/T)\"}}"));
        }
    } else {
        els.push(format!("  Rout: {{kind: resistor, from: {}, to: ground, R: 1.0}}", node(n - 1)));
    }
    let nodes: Vec<String> = (0..n).map(node).collect();
    let mut metrics = format!("metrics: {{pressures: [{}]", nodes.join(", "));
    if let Some(c) = chambers.first() {
        metrics.push_str(&format!(", cardiac_output: {c}"));
    }
    metrics.push('}');
    format!(
        "name: generated\nparameters:\n  T: {}\nnodes: [{}]\nelements:\n{}\n\
         simulation: {{period: T, cycles: 3, output_step: 2 ms, rtol: 1e-6, atol: 1e-8}}\n{metrics}\n",
        q(g.period, "s", u),
        nodes.join(", "),
        els.join("\n")
    )
}

/// Metrics of a circuit, or the messages of why it could not be run (without locations,
/// which differ between the two files by design).
fn simulate(ast: &CircuitAst) -> Result<Vec<(String, u64)>, Vec<String>> {
    let netlist = Netlist::from_ast(ast).map_err(|d| d.0.iter().map(|d| d.message.clone()).collect::<Vec<_>>())?;
    let (mut sim, _) = Simulator::from_netlist(&netlist).map_err(|e| match e {
        SetupError::Input(d) => d.0.iter().map(|d| d.message.clone()).collect(),
        SetupError::Run(r) => vec![r.to_string()],
    })?;
    let out = sim.run(&RunOptions { cycles: None, waveforms: false, whole_run: false }, None).map_err(|e| vec![e.to_string()])?;
    // Bits, so that "the same" means identical, not close.
    Ok(out.metrics.0.iter().map(|(k, v)| (k.clone(), v.to_bits())).collect())
}

fn no_files(_: &std::path::Path) -> std::io::Result<String> {
    Err(std::io::Error::new(std::io::ErrorKind::NotFound, "no includes here"))
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 20, max_shrink_iters: 32, ..ProptestConfig::default() })]

    #[test]
    fn yaml_to_text_to_yaml_keeps_netlist_and_metrics(g in circuit()) {
        let text = yaml(&g);
        let original = parse_circuit_yaml(&SourceFile::new("g.yaml", text.clone()))
            .unwrap_or_else(|d| panic!("generated YAML does not read: {}\n{text}", d.render()));
        let cir = to_cir(&original);
        let as_cir = parse_circuit_cir_with(&SourceFile::new("g.cir", cir.clone()), &mut no_files)
            .unwrap_or_else(|d| panic!("{}\n--- .cir ---\n{cir}", d.render()));
        let yaml_again = to_yaml(&as_cir);
        let back = parse_circuit_yaml(&SourceFile::new("back.yaml", yaml_again.clone()))
            .unwrap_or_else(|d| panic!("{}\n--- yaml ---\n{yaml_again}", d.render()));
        prop_assert!(circuit_eq(&original, &as_cir), "YAML -> text changed the circuit:\n{cir}");
        prop_assert!(circuit_eq(&original, &back), "text -> YAML changed the circuit:\n{yaml_again}");

        let a = simulate(&original);
        // The generator aims at circuits that run; most must, or the metric check proves little.
        if let Err(e) = &a {
            eprintln!("generated circuit did not run ({e:?}):\n{text}");
        }
        prop_assert_eq!(&a, &simulate(&as_cir), "the .cir form simulates differently:\n{}", cir);
        prop_assert_eq!(&a, &simulate(&back), "the YAML round trip simulates differently:\n{}", yaml_again);
    }
}

#[test]
fn most_generated_circuits_run() {
    // The property above compares failures as well as metrics; this keeps the generator honest:
    // a generator whose circuits fail would make the metrics comparison vacuous.
    let mut runner = proptest::test_runner::TestRunner::deterministic();
    let (mut ok, mut total) = (0, 0);
    for _ in 0..12 {
        let g = circuit().new_tree(&mut runner).unwrap().current();
        let text = yaml(&g);
        let ast = parse_circuit_yaml(&SourceFile::new("g.yaml", text.clone())).unwrap_or_else(|d| panic!("{}\n{text}", d.render()));
        total += 1;
        match simulate(&ast) {
            Ok(m) => {
                ok += 1;
                assert!(!m.is_empty() && m.iter().all(|(_, bits)| f64::from_bits(*bits).is_finite()), "{m:?}\n{text}");
            }
            Err(e) => eprintln!("did not run: {e:?}\n{text}"),
        }
    }
    assert_eq!(ok, total, "only {ok} of {total} generated circuits ran");
}
