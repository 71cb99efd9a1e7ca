//! User-defined element kinds (`kinds:`) against the built-in kinds they restate: the seed
//! circuit with its four Mynard valves written as a user kind, and with an aortic stenosis
//! (between two non-state nodes, so the network's Newton solve runs through the user law),
//! have the built-in right-hand side and Jacobian to 1e-10 at states along the run, and
//! follow the built-in waveforms over three cycles to 1e-6 of each column's range.

use circuitc_analysis::{RunOptions, Simulator};
use circuitc_model::Netlist;

const MYNARD: &str = "
kinds:
  mynard:
    description: Mynard valve as a user kind
    terminals: [from, to]
    parameters:
      leff: {unit: cm, above: 0}
      Aann: {unit: cm^2, above: 0}
      Kvo: {unit: 1/(mmHg*s), above: 0}
      Kvc: {unit: 1/(mmHg*s), above: 0}
      Mst: {default: 1, above: 0, max: 1}
      Mrg: {default: 1e-6, above: 0, max: 1}
      rho: {unit: g/cm^3, default: 1.06 g/cm^3, above: 0}
    states:
      q: {unit: ml/s, doc: flow from -> to}
      xi: {init: 0, doc: opening state}
    let:
      Amax: Mst*Aann
      Amin: Mrg*Aann
      A: max(Amin, (Amax - Amin)*xi + Amin)
    flow: q
    derivatives:
      q: A*dP/(rho*leff) - q*abs(q)/(2*leff*A)
      xi: (1 - xi)*Kvo*max(dP, 0) + xi*Kvc*(dP - max(dP, 0))
  narrowing:
    terminals: [from, to]
    parameters:
      R: {unit: mmHg*s/ml, above: 0}
      K: {unit: mmHg*s^2/ml^2, min: 0}
    flow: 2*dP/(R + sqrt(R*R + 4*K*abs(dP)))
";

fn seed() -> String {
    std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../../models/heart_lung.yaml")).expect("the seed model")
}

/// The seed at tight tolerances, with `edit` applied to its text.
fn variant(edit: impl Fn(String) -> String) -> String {
    let text = edit(seed())
        .replace("rtol: 1e-6", "rtol: 1e-9")
        // Tight uniform tolerances, and closed valves integrated: a user kind has no frozen mode.
        .replace("rtol: 1e-9", "rtol: 1e-9\n  atol: 1e-10\n  freeze_valves: 0")
        .replace("steady_tol: 1e-5", "steady_tol: 1e-9");
    assert!(text.contains("rtol: 1e-9"), "the seed's settings moved");
    text
}

fn run(name: &str, yaml: &str) -> (Vec<String>, Vec<Vec<f64>>, u32) {
    let netlist = Netlist::from_yaml_str(name, yaml).unwrap_or_else(|d| panic!("{d}"));
    let (mut sim, _) = Simulator::from_netlist(&netlist).unwrap_or_else(|_| panic!("setup failed"));
    // A fixed number of cycles: the steady-state search stops at a tolerance, so rounding can
    // move its stopping cycle by one; the laws are compared on the same trajectory span.
    let out = sim.run(&RunOptions { waveforms: true, cycles: Some(3), ..Default::default() }, None).unwrap_or_else(|e| panic!("{e}"));
    let w = out.waveforms.expect("waveforms");
    (w.columns, w.rows, out.cycles)
}

/// The two circuits' right-hand sides and Jacobians at states along the built-in run: the
/// laws themselves agree to rounding, whatever the integrator does with them.
fn same_laws(builtin_yaml: &str, user_yaml: &str) -> f64 {
    let compile = |name: &str, yaml: &str| {
        let netlist = Netlist::from_yaml_str(name, yaml).unwrap_or_else(|d| panic!("{d}"));
        circuitc_compile::compile_netlist(&netlist).unwrap_or_else(|d| panic!("{d}")).1
    };
    let (mut a, mut b) = (compile("builtin.yaml", builtin_yaml), compile("user.yaml", user_yaml));
    assert_eq!(a.state_names, b.state_names, "same states");
    let (cols, rows, _) = run("builtin.yaml", builtin_yaml);
    let idx: Vec<usize> = a.state_names.iter().map(|s| cols.iter().position(|c| c == s).expect("state column")).collect();
    let n = a.len();
    let mut worst: f64 = 0.0;
    for row in rows.iter().step_by(7) {
        let y: Vec<f64> = idx.iter().map(|&i| row[i]).collect();
        let (mut fa, mut fb) = (vec![0.0; n], vec![0.0; n]);
        a.rhs(row[0], &y, &mut fa).unwrap();
        b.rhs(row[0], &y, &mut fb).unwrap();
        let (mut ja, mut jb) = (vec![0.0; n * n], vec![0.0; n * n]);
        a.jacobian(row[0], &y, &mut ja).unwrap();
        b.jacobian(row[0], &y, &mut jb).unwrap();
        for (x, z) in fa.iter().zip(&fb).chain(ja.iter().zip(&jb)) {
            worst = worst.max((x - z).abs() / x.abs().max(1e-3));
        }
    }
    worst
}

/// Largest difference of any column, relative to that column's range over the cycle.
fn compare(a: &(Vec<String>, Vec<Vec<f64>>, u32), b: &(Vec<String>, Vec<Vec<f64>>, u32)) -> f64 {
    assert_eq!(a.0, b.0, "same columns");
    assert_eq!(a.1.len(), b.1.len(), "same grid");
    assert_eq!(a.2, b.2, "same number of cycles");
    let mut worst: f64 = 0.0;
    for c in 0..a.0.len() {
        let (lo, hi) = a.1.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), r| (lo.min(r[c]), hi.max(r[c])));
        let scale = (hi - lo).max(hi.abs()).max(1e-300);
        for (ra, rb) in a.1.iter().zip(&b.1) {
            worst = worst.max((ra[c] - rb[c]).abs() / scale);
        }
    }
    worst
}

#[test]
fn mynard_valve_as_a_user_kind_gives_the_builtin_waveforms() {
    let builtin = run("builtin.yaml", &variant(|s| s));
    let user = run(
        "user.yaml",
        &variant(|s| {
            let s = s.replace("kind: valve", "kind: mynard");
            assert_eq!(s.matches("kind: mynard").count(), 4);
            format!("{s}\n{MYNARD}")
        }),
    );
    let worst = compare(&builtin, &user);
    eprintln!("Mynard valves: worst relative difference {worst:e} over {} columns", builtin.0.len());
    // Three cycles at rtol 1e-9: rounding differences in the law move CVODE's steps, and the
    // stiff closed valves amplify that to ~1e-7 of a column's range.
    assert!(worst <= 1e-6, "{worst:e}");
    let laws = same_laws(&variant(|s| s), &variant(|s| format!("{}\n{MYNARD}", s.replace("kind: valve", "kind: mynard"))));
    eprintln!("Mynard valves: right-hand side and Jacobian agree to {laws:e}");
    assert!(laws <= 1e-10, "{laws:e}");
}

/// The seed with an aortic narrowing of `kind` between the aortic root and the systemic
/// Windkessel's input, and the user kinds appended.
fn with_stenosis(kind: &'static str) -> impl Fn(String) -> String {
    move |s: String| {
        let s = s.replace("nodes: [la, lv, ao, ra, rv, pa]", "nodes: [la, lv, ao, ao2, ra, rv, pa]").replace(
            "systemic:  {kind: rcr, from: ao,",
            &format!("AS: {{kind: {kind}, from: ao, to: ao2, R: 0.01, K: 0.00004}}\n  systemic:  {{kind: rcr, from: ao2,"),
        );
        assert!(s.contains("AS:"), "the seed's systemic line moved");
        format!("{s}\n{MYNARD}")
    }
}

#[test]
fn stenosis_as_a_user_kind_gives_the_builtin_waveforms() {
    // An aortic narrowing between the aortic root and the systemic Windkessel's input: both
    // nodes are non-state, so the flow balance is solved by Newton's method through the law.
    let builtin = run("builtin.yaml", &variant(with_stenosis("stenosis")));
    let user = run("user.yaml", &variant(with_stenosis("narrowing")));
    let worst = compare(&builtin, &user);
    eprintln!("stenosis: worst relative difference {worst:e} over {} columns", builtin.0.len());
    assert!(worst <= 1e-6, "{worst:e}");
    let laws = same_laws(&variant(with_stenosis("stenosis")), &variant(with_stenosis("narrowing")));
    eprintln!("stenosis: right-hand side and Jacobian agree to {laws:e}");
    assert!(laws <= 1e-10, "{laws:e}");
}

/// Every mistake in a definition is an error at its place in the file.
#[test]
fn bad_definitions_are_located() {
    let base = "nodes: [a, b]\nelements:\n  X: {kind: k, from: a, to: b, R: 1}\nsimulation: {duration: 1 s}\nkinds:\n  k:\n    terminals: [from, to]\n";
    let cases: &[(&str, &str, &str)] = &[
        ("    parameters: {R: mmHg*s/ml}\n    flow: dP - R\n", "cannot subtract", "dP - R"),
        ("    parameters: {R: mmHg*s/ml}\n    flow: dP/R*2 ml\n", "wrong unit", "dP/R*2 ml"),
        ("    parameters: {R: mmHg*s/ml}\n    flow: dP/Q\n", "unknown name `Q`", "Q"),
        ("    parameters: {R: mmHg*s/ml}\n    flow: dP/R*sin(t)\n", "must be dimensionless", "t"),
        (
            "    parameters: {R: mmHg*s/ml, T: s}\n    flow: dP/R\n    conductance: (2 + sin(t/T))/R\n",
            "depends on `dP` or `t`",
            "(2 + sin(t/T))/R",
        ),
        ("    parameters: {R: mmHg*s/ml}\n    flow: P_from/R\n", "`P_from` alone", "P_from"),
        ("    parameters: {R: mmHg*s/ml}\n    flow: R/R*1 ml/s\n", "does not depend on the pressure drop", "R/R*1 ml/s"),
        ("    parameters: {R: mmHg*s/ml}\n    states: {V: ml}\n    flow: dP/R\n    derivatives: {V: 0}\n", "not one of its states", "dP/R"),
        ("    parameters: {R: mmHg*s/ml}\n    states: {q: ml/s}\n    flow: q\n    derivatives: {q: dP/R}\n", "wrong unit", "dP/R"),
        ("    parameters: {R: {unit: mmHg*s/ml, above: 0, min: 1}}\n    flow: dP/R\n", "two lower", "min"),
        ("    parameters: {R: {unit: mmHg*s/ml, default: -1, above: 0}}\n    flow: dP/R\n", "outside its bounds", "-1"),
        ("    parameters: {L: mmHg*s/ml}\n    flow: dP/R\n", "unit name", "L"),
        ("    parameters: {R: mmHg*s/ml}\n    flow: dP/R\n    rate: 1\n", "no key `rate`", "rate"),
        ("    parameters: {R: mmHg*s/ml}\n    flow: dP/R\n  valve:\n    terminals: [a]\n    flow: dP\n", "built-in element kind", "valve"),
        ("    parameters: {R: {unit: mmHg*s/ml, above: 2}}\n    flow: dP/R\n", "outside the bounds", "1"),
        // An ideal diode: slope 0 at dP = 0 (the tie takes the first argument), so no default
        // reference conductance.
        ("    parameters: {R: mmHg*s/ml}\n    flow: max(0, dP)/R\n", "reference conductance", "X"),
    ];
    for (tail, message, at) in cases {
        let text = format!("{base}{tail}");
        let err = match Netlist::from_yaml_str("k.yaml", &text).and_then(|n| n.resolve().map(|_| ()).map_err(Into::into)) {
            Ok(()) => panic!("accepted:\n{text}"),
            Err(d) => d,
        };
        let d = err.0.iter().find(|d| d.message.contains(message)).unwrap_or_else(|| panic!("no `{message}` in\n{err}\nfor\n{text}"));
        let span = d.span.as_ref().expect("located");
        assert_eq!(span.text(), *at, "{message}: {}", err);
    }
}

/// The same definition read twice is one kind (interned, not leaked per read), and a
/// different one is another.
#[test]
fn equal_definitions_share_one_kind() {
    let text = format!(
        "nodes: [a]\nelements:\n  X: {{kind: narrowing, from: a, to: ground, R: 1, K: 0}}\nsimulation: {{duration: 1 s}}\n{MYNARD}"
    );
    let a = Netlist::from_yaml_str("a.yaml", &text).unwrap();
    let b = Netlist::from_yaml_str("b.yaml", &text).unwrap();
    assert!(std::ptr::eq(a.elements[0].kind, b.elements[0].kind));
    let c = Netlist::from_yaml_str("c.yaml", &text.replace("4*K", "4.0*K")).unwrap();
    assert!(!std::ptr::eq(a.elements[0].kind, c.elements[0].kind));
}

/// Laws of time: a resistance R(t) = R0 (1 + a sin(2 pi t/T)) (a stateless kind) and a branch
/// whose state's derivative is a function of t.
const TIME_KINDS: &str = "
parameters: {T: 0.8 s}
nodes: [a, b, d]
kinds:
  pulsing_resistor:
    terminals: [from, to]
    parameters:
      R0: {unit: mmHg*s/ml, above: 0}
      a: {default: 0.5, min: 0, below: 1}
      T: {unit: s, default: T, above: 0}
    flow: dP/(R0*(1 + a*sin(2*pi*t/T)))
  swinging_inertance:
    terminals: [from, to]
    parameters: {Lz: mmHg*s^2/ml, T: {unit: s, default: T}}
    states: {q: ml/s}
    flow: q
    derivatives: {q: dP/Lz*cos(2*pi*t/T)}
elements:
  Pa: {kind: pressure_source, node: a, P: 100}
  Pd: {kind: pressure_source, node: d, P: 20}
  X: {kind: pulsing_resistor, from: a, to: b, R0: 2, a: 0.6}
  C: {kind: compliance, node: b, C: 0.5, init: {P: 20}}
  Y: {kind: pulsing_resistor, from: a, to: d, R0: 1.5}
  Z: {kind: swinging_inertance, from: a, to: d, Lz: 0.01, init: {q: 5}}
simulation: {duration: 2 s, rtol: 1e-10, atol: 1e-10, output_step: 1 ms}
";

/// The exact waveforms. Between the fixed pressures 100 and 20 mmHg: Q_Y = 80/R_Y(t), and
/// q_Z = 5 + (80/L) (T/(2 pi)) sin(2 pi t/T). The compliance charged through R_X(t):
/// C dP_b/dt = (100 - P_b)/R_X(t), so 100 - P_b = 80 exp(-F(t)/(C R0)) with
/// F(t) = int_0^t ds/(1 + a sin(2 pi s/T)), integrated here by Simpson's rule (50 panels per
/// 1 ms output step: error far below 1e-12).
#[test]
fn laws_of_time_match_their_closed_forms() {
    let netlist = Netlist::from_yaml_str("time.yaml", TIME_KINDS).unwrap_or_else(|d| panic!("{d}"));
    let (mut sim, _) = Simulator::from_netlist(&netlist).unwrap_or_else(|_| panic!("setup failed"));
    let out = sim.run(&RunOptions { waveforms: true, whole_run: true, ..Default::default() }, None).unwrap_or_else(|e| panic!("{e}"));
    let w = out.waveforms.expect("waveforms");
    let col = |name: &str| w.columns.iter().position(|c| c == name).unwrap_or_else(|| panic!("no column {name} in {:?}", w.columns));
    let (pb, qy, qx, qz) = (col("P[b]"), col("Q[Y]"), col("Q[X]"), col("Z.q"));
    let period = 0.8;
    let w_t = 2.0 * std::f64::consts::PI / period;
    let g = |s: f64| 1.0 / (1.0 + 0.6 * (w_t * s).sin());
    let (mut f, mut t_prev) = (0.0, 0.0);
    let (mut worst_p, mut worst_qx, mut worst_qy, mut worst_qz): (f64, f64, f64, f64) = (0.0, 0.0, 0.0, 0.0);
    assert!(w.rows.len() > 1900, "{} rows", w.rows.len());
    for row in &w.rows {
        let t = row[0];
        let panels = 50;
        let h = (t - t_prev) / panels as f64;
        for k in 0..panels {
            let (s0, s1) = (t_prev + k as f64 * h, t_prev + (k + 1) as f64 * h);
            f += h / 6.0 * (g(s0) + 4.0 * g(0.5 * (s0 + s1)) + g(s1));
        }
        t_prev = t;
        let p_exact = 100.0 - 80.0 * (-f / (0.5 * 2.0)).exp();
        worst_p = worst_p.max((row[pb] - p_exact).abs());
        worst_qx = worst_qx.max((row[qx] - (100.0 - p_exact) / (2.0 * (1.0 + 0.6 * (w_t * t).sin()))).abs());
        worst_qy = worst_qy.max((row[qy] - 80.0 / (1.5 * (1.0 + 0.5 * (w_t * t).sin()))).abs());
        worst_qz = worst_qz.max((row[qz] - (5.0 + 80.0 / 0.01 / w_t * (w_t * t).sin())).abs());
    }
    eprintln!("laws of t: |P_b| {worst_p:e} mmHg, |Q_X| {worst_qx:e}, |Q_Y| {worst_qy:e}, |q_Z| {worst_qz:e} ml/s");
    // Q_Y is the law evaluated at the fixed drop (rounding only); P_b, Q_X and q_Z are
    // integrated at rtol = atol = 1e-10 over 2.5 periods, and their global error is measured
    // at 1.4e-9 of P_b (~100 mmHg) and 1.7e-8 of q_Z's amplitude (1019 ml/s): the bounds
    // are ten times that, far below what a law read at the wrong time would give (a shift
    // of one 1 ms output step moves q_Z by up to 8 ml/s).
    assert!(worst_qy <= 1e-10, "Q_Y off by {worst_qy:e}");
    assert!(worst_p <= 2e-6, "P_b off by {worst_p:e}");
    assert!(worst_qx <= 2e-6, "Q_X off by {worst_qx:e}");
    assert!(worst_qz <= 2e-4, "q_Z off by {worst_qz:e}");
}

/// The compiled right-hand side and Jacobian at a time t read the law at that t: for the
/// compliance charged through R_X(t), d(dP_b/dt)/dP_b = -1/(C R_X(t)), and dq_Z/dt =
/// (80/L) cos(2 pi t/T).
#[test]
fn laws_of_time_enter_the_rhs_and_the_exact_jacobian_at_their_time() {
    let netlist = Netlist::from_yaml_str("time.yaml", TIME_KINDS).unwrap_or_else(|d| panic!("{d}"));
    let mut system = circuitc_compile::compile_netlist(&netlist).unwrap_or_else(|d| panic!("{d}")).1;
    let n = system.len();
    let (ib, iz) = (system.state_index("C.P").expect("C.P"), system.state_index("Z.q").expect("Z.q"));
    let w_t = 2.0 * std::f64::consts::PI / 0.8;
    for t in [0.0, 0.13, 0.3, 0.61, 1.7] {
        let mut y = vec![0.0; n];
        y[ib] = 40.0;
        y[iz] = 7.0;
        let mut f = vec![0.0; n];
        system.rhs(t, &y, &mut f).unwrap();
        let r_x = 2.0 * (1.0 + 0.6 * (w_t * t).sin());
        let close = |got: f64, want: f64, what: &str| assert!((got - want).abs() <= 1e-12 * want.abs().max(1.0), "t = {t}: {what} {got} vs {want}");
        close(f[ib], (100.0 - 40.0) / (0.5 * r_x), "dP_b/dt");
        close(f[iz], 80.0 / 0.01 * (w_t * t).cos(), "dq_Z/dt");
        let mut jac = vec![0.0; n * n];
        system.jacobian(t, &y, &mut jac).unwrap();
        close(jac[ib + ib * n], -1.0 / (0.5 * r_x), "d(dP_b/dt)/dP_b");
        close(jac[iz + iz * n], 0.0, "d(dq_Z/dt)/dq_Z");
    }
}
