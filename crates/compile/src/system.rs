//! The compiled system: state vector, right-hand side and exact Jacobian.
//!
//! Known quantities at any instant form a vector u = [storage pressures, state flows,
//! capacitor pressure differences, source flows, source pressures, nonlinear corrections].
//! Everything else (pressures of nodes without storage, flows through pressure-type sources
//! and capacitors) is a linear function of u given by flow balance, solved once per parameter
//! set as a matrix M (x = M u) and never per step.
//!
//! Nonlinear stateless branches (piecewise and tanh valves, stenoses) enter the linear solve as
//! a conductance G0 in parallel with a correction flow h = g(dp) - G0 dp, which is one more
//! entry of u. Only the corrections are solved per right-hand side, by Newton's method on
//! h = g(D u) - G0 D u (D u: the drops across the branches, linear in u through M); where no
//! drop depends on a correction (each branch between nodes of known pressure) one evaluation
//! is exact. Derivatives through the corrections follow from the implicit function theorem,
//! so the Jacobian stays exact. A linear circuit has no corrections and pays nothing.
//!
//! Coupled chambers (ventricles sharing a septum) are storages whose pressures are one law of
//! all the group's volumes: the law gives the pressures and dP_i/dV_j each time, and the
//! Jacobian adds the off-diagonal terms through the group (`System::add_row`). A circuit
//! without them keeps the one-state-per-known path.

use crate::graph::{CircuitGraph, NodeRole, GROUND_INDEX};
use circuitc_expr::TimeFn;
use circuitc_model::{ChamberLaw, CoupledLaw, FlowLaw, Netlist, PrimitiveKind, ResistiveLaw, Resolved};
use circuitc_syntax::{Diagnostic, Diagnostics, Span};
use nalgebra::DMatrix;
use std::collections::HashMap;
use std::sync::Arc;

#[derive(Clone, Debug)]
enum StorageLaw {
    /// State is the pressure; dP/dt = inflow / C.
    Compliance { c: f64 },
    /// State is the volume; P = law(t, V).
    Chamber { law: Arc<dyn ChamberLaw> },
    /// State is the volume; P is one of a coupled group's pressures (`System::groups`).
    Coupled,
}

#[derive(Clone, Debug)]
struct Storage {
    state: usize,
    law: StorageLaw,
}

/// Coupled chambers: n volumes, n pressures from one law, with its Jacobian at the last
/// `knowns`.
#[derive(Clone, Debug)]
struct Group {
    law: Arc<dyn CoupledLaw>,
    /// Storage index (= u entry) of each of the law's chambers.
    storages: Vec<usize>,
    /// State index of each chamber's volume.
    states: Vec<usize>,
    /// Scratch for the law: volumes, pressures, dP_i/dV_j (row-major).
    v: Vec<f64>,
    p: Vec<f64>,
    dp_dv: Vec<f64>,
}

#[derive(Clone, Debug)]
struct Branch {
    state: usize,
    law: Arc<dyn FlowLaw>,
}

/// A two-terminal compliance: state dP = P_from - P_to, C d(dP)/dt = its current.
#[derive(Clone, Debug)]
struct Capacitor {
    state: usize,
    c: f64,
}

#[derive(Clone, Debug)]
struct Nonlinear {
    law: Arc<dyn ResistiveLaw>,
    g0: f64,
}

/// Where each group of knowns starts in u.
#[derive(Clone, Copy, Debug, Default)]
struct Layout {
    ns: usize,
    nb: usize,
    nc: usize,
    nfs: usize,
    nps: usize,
    nh: usize,
}

impl Layout {
    fn branch(&self, i: usize) -> usize {
        self.ns + i
    }
    fn capacitor(&self, i: usize) -> usize {
        self.ns + self.nb + i
    }
    fn flow_source(&self, i: usize) -> usize {
        self.ns + self.nb + self.nc + i
    }
    fn pressure_source(&self, i: usize) -> usize {
        self.ns + self.nb + self.nc + self.nfs + i
    }
    fn correction(&self, i: usize) -> usize {
        self.ns + self.nb + self.nc + self.nfs + self.nps + i
    }
    fn nu(&self) -> usize {
        self.correction(self.nh)
    }
}

/// A compiled circuit, ready for CVODE.
#[derive(Clone, Debug)]
pub struct System {
    /// The state vector's names (`LV.V`, `MV.q`, `systemic.Pc`), in state order.
    pub state_names: Vec<String>,
    /// Every node except ground, declared and internal, in graph order.
    pub node_names: Vec<String>,
    /// Labels of the primitives that carry a flow, with `flow_matrix` rows in this order.
    pub flow_labels: Vec<String>,
    /// Initial state from the circuit's `init:` values (and the kinds' defaults), internal units.
    pub y0: Vec<f64>,
    /// The pieces of the circuit joined only through ground (or the whole circuit, if it is
    /// one) whose stored blood volume is conserved: no branch or source of the piece reaches
    /// ground. Each piece's volume (set by the initial state) selects which periodic orbit it
    /// settles on; a piece fed by a flow source or draining to ground is not among them.
    pub closed_pieces: Vec<ClosedPiece>,
    storages: Vec<Storage>,
    /// Groups of coupled chambers (empty for most circuits: they pay nothing).
    groups: Vec<Group>,
    branches: Vec<Branch>,
    capacitors: Vec<Capacitor>,
    flow_sources: Vec<TimeFn>,
    pressure_sources: Vec<TimeFn>,
    nonlinear: Vec<Nonlinear>,
    layout: Layout,
    /// Which state each entry of u follows (None for sources and corrections).
    u_state: Vec<Option<usize>>,
    nu: usize,
    /// Row-major (nodes x nu): P_node = node_p[node] . u.
    node_p: Vec<f64>,
    /// Row-major (storages x nu): net inflow into each storage node.
    storage_in: Vec<f64>,
    /// Row-major (capacitors x nu): current through each capacitor, from -> to.
    capacitor_in: Vec<f64>,
    /// Row-major (branches x nu): P_from - P_to across each state-flow branch.
    branch_dp: Vec<f64>,
    /// Row-major (nonlinear x nu): P_from - P_to across each nonlinear branch.
    nonlinear_dp: Vec<f64>,
    /// Whether some nonlinear drop depends on a correction (Newton needed).
    coupled: bool,
    /// Row-major (flows x nu): flow through each flow-carrying primitive.
    flow_matrix: Vec<f64>,
    u: Vec<f64>,
    scratch_dy: Vec<f64>,
    scratch_dp: Vec<f64>,
    /// The time-only part of each chamber law (1 for a compliance) at time `activation_t`:
    /// CVODE's Newton iterations and Jacobian evaluations within one step all ask at the
    /// same t, and the activation curves' powers are the dearest part of the right-hand side.
    activation_now: Vec<f64>,
    activation_t: f64,
    /// For each storage, the first storage whose chamber law shares its curve
    /// (`ChamberLaw::shared_curve`; itself if none): that curve is evaluated once per time.
    curve_source: Vec<usize>,
    /// The shared curves' values at `activation_t`, at their source storage's index.
    curve_now: Vec<f64>,
    /// d u_k / d y_{u_state[k]} for the Jacobian.
    du: Vec<f64>,
    /// dg/d(dp) - G0 of each nonlinear branch at the last solve.
    slope: Vec<f64>,
    /// Residuals of the corrections (nh), reused by every solve.
    residual: Vec<f64>,
    /// (nh x nu) d h / d u over the non-correction entries, for the Jacobian.
    dh_du: Vec<f64>,
    /// One effective row (nu) for the Jacobian.
    row_eff: Vec<f64>,
    /// Branches with held modes (closed Mynard valves, leaflets at their stops), as indices
    /// into `branches`; only the bounded ones when freezing is off (`with_freezing`).
    freezing: Vec<usize>,
    /// Per branch: its held mode now (0: moving; frozen, derivatives 0, for a closed valve).
    frozen: Vec<usize>,
    /// Nonlinear branches made of two pieces (ideal-diode valves), as indices into `nonlinear`.
    pieces: Vec<usize>,
    /// Per nonlinear branch: the piece in use (Some(forward)), or None for the whole law
    /// (before the first restart sets the pieces from the state).
    piece_forward: Vec<Option<bool>>,
    /// Evaluate whole laws, not pieces: for pressures and flows read out at any time, which
    /// may be after the integrator has switched pieces (a cycle's samples are read at its end).
    whole_laws: bool,
}

/// A variable of the flow-balance problem: an unknown (x) or a known (u).
#[derive(Clone, Copy)]
enum Var {
    X(usize),
    U(usize),
    Zero,
}

/// A linear combination of variables.
#[derive(Clone, Default)]
struct Lin(Vec<(Var, f64)>);

impl Lin {
    fn var(v: Var) -> Lin {
        Lin(vec![(v, 1.0)])
    }
    fn add(mut self, other: &Lin, scale: f64) -> Lin {
        self.0.extend(other.0.iter().map(|&(v, c)| (v, c * scale)));
        self
    }
    fn scaled(mut self, k: f64) -> Lin {
        for (_, c) in &mut self.0 {
            *c *= k;
        }
        self
    }
}

fn dot(row: &[f64], u: &[f64]) -> f64 {
    row.iter().zip(u).map(|(a, b)| a * b).sum()
}

/// The states and knowns of a circuit, in primitive order.
#[derive(Default)]
struct States {
    names: Vec<String>,
    y0: Vec<f64>,
    storages: Vec<Storage>,
    groups: Vec<Group>,
    storage_of_node: Vec<usize>,
    branches: Vec<Branch>,
    branch_nodes: Vec<(usize, usize)>,
    capacitors: Vec<Capacitor>,
    flow_sources: Vec<TimeFn>,
    pressure_sources: Vec<TimeFn>,
    nonlinear: Vec<Nonlinear>,
}

impl States {
    fn collect(resolved: &Resolved, graph: &CircuitGraph) -> States {
        let node = |name: &str| graph.index[name];
        let mut s = States { storage_of_node: vec![usize::MAX; graph.names.len()], ..States::default() };
        for p in &resolved.primitives {
            match &p.kind {
                PrimitiveKind::Compliance { node: n, c, state, p0 } => {
                    s.storage_of_node[node(n)] = s.storages.len();
                    s.storages.push(Storage { state: s.names.len(), law: StorageLaw::Compliance { c: *c } });
                    s.push_state(state, *p0);
                }
                PrimitiveKind::Chamber { node: n, law, state, volume0, .. } => {
                    s.storage_of_node[node(n)] = s.storages.len();
                    s.storages.push(Storage { state: s.names.len(), law: StorageLaw::Chamber { law: law.clone() } });
                    s.push_state(state, *volume0);
                }
                PrimitiveKind::CoupledChamber { node: n, law, index, state, volume0 } => {
                    let g = match s.groups.iter().position(|g| std::ptr::addr_eq(Arc::as_ptr(&g.law), Arc::as_ptr(law))) {
                        Some(g) => g,
                        None => {
                            let n = law.len();
                            s.groups.push(Group {
                                law: law.clone(),
                                storages: vec![usize::MAX; n],
                                states: vec![usize::MAX; n],
                                v: vec![0.0; n],
                                p: vec![0.0; n],
                                dp_dv: vec![0.0; n * n],
                            });
                            s.groups.len() - 1
                        }
                    };
                    s.storage_of_node[node(n)] = s.storages.len();
                    s.groups[g].storages[*index] = s.storages.len();
                    s.groups[g].states[*index] = s.names.len();
                    s.storages.push(Storage { state: s.names.len(), law: StorageLaw::Coupled });
                    s.push_state(state, *volume0);
                }
                PrimitiveKind::Flow { from, to, law, states, init } => {
                    s.branch_nodes.push((node(from), node(to)));
                    s.branches.push(Branch { state: s.names.len(), law: law.clone() });
                    s.names.extend(states.iter().cloned());
                    s.y0.extend(init.iter().copied());
                }
                PrimitiveKind::Capacitor { c, state, p0, .. } => {
                    s.capacitors.push(Capacitor { state: s.names.len(), c: *c });
                    s.push_state(state, *p0);
                }
                PrimitiveKind::FlowSource { q, .. } => s.flow_sources.push(q.clone()),
                PrimitiveKind::PressureSource { p, .. } => s.pressure_sources.push(p.clone()),
                PrimitiveKind::NonlinearResistor { law, .. } => {
                    s.nonlinear.push(Nonlinear { law: law.clone(), g0: law.reference_conductance() })
                }
                PrimitiveKind::Resistor { .. }
                | PrimitiveKind::FlowControlledPressure { .. }
                | PrimitiveKind::PressureControlledPressure { .. } => {}
            }
        }
        // A kind of coupled chambers expands into one primitive per index of its law.
        assert!(s.groups.iter().all(|g| !g.states.contains(&usize::MAX)), "a coupled law has a chamber no primitive holds");
        s
    }

    fn push_state(&mut self, name: &str, init: f64) {
        self.names.push(name.to_string());
        self.y0.push(init);
    }

    fn layout(&self) -> Layout {
        Layout {
            ns: self.storages.len(),
            nb: self.branches.len(),
            nc: self.capacitors.len(),
            nfs: self.flow_sources.len(),
            nps: self.pressure_sources.len(),
            nh: self.nonlinear.len(),
        }
    }

    /// Which state each entry of u follows.
    fn u_state(&self, layout: &Layout) -> Vec<Option<usize>> {
        let mut u_state = vec![None; layout.nu()];
        for (i, s) in self.storages.iter().enumerate() {
            u_state[i] = Some(s.state);
        }
        for (i, b) in self.branches.iter().enumerate() {
            u_state[layout.branch(i)] = Some(b.state);
        }
        for (i, c) in self.capacitors.iter().enumerate() {
            u_state[layout.capacitor(i)] = Some(c.state);
        }
        u_state
    }
}

/// How node pressures appear in the linear forms: ground is zero, a storage node's pressure
/// is a known, every other node's pressure is an unknown x.
struct Pressures<'a> {
    roles: &'a [NodeRole],
    storage_of_node: &'a [usize],
    x_of_node: Vec<usize>,
    n_alg: usize,
}

impl<'a> Pressures<'a> {
    fn new(graph: &'a CircuitGraph, storage_of_node: &'a [usize]) -> Pressures<'a> {
        let mut x_of_node = vec![usize::MAX; graph.names.len()];
        let mut n_alg = 0;
        for (i, role) in graph.roles.iter().enumerate() {
            if *role == NodeRole::Algebraic {
                x_of_node[i] = n_alg;
                n_alg += 1;
            }
        }
        Pressures { roles: &graph.roles, storage_of_node, x_of_node, n_alg }
    }
    fn of(&self, i: usize) -> Lin {
        Lin::var(match self.roles[i] {
            NodeRole::Ground => Var::Zero,
            NodeRole::Storage(_) => Var::U(self.storage_of_node[i]),
            NodeRole::Algebraic => Var::X(self.x_of_node[i]),
        })
    }
    /// P_a - P_b.
    fn drop(&self, a: usize, b: usize) -> Lin {
        self.of(a).add(&self.of(b), -1.0)
    }
}

/// A pressure-type primitive: an equation on P_from - P_to whose current is an unknown.
struct Constraint {
    prim: usize,
    from: usize,
    to: usize,
    current: usize,
}

/// The flow of every flow-carrying primitive as a linear form over unknowns and knowns.
struct Flows {
    /// (from, to, flow) in primitive order.
    list: Vec<(usize, usize, Lin)>,
    labels: Vec<String>,
    /// Index into `list` of each primitive's flow (usize::MAX for storages).
    of_prim: Vec<usize>,
    constraints: Vec<Constraint>,
    /// (from, to) of each nonlinear branch.
    nonlinear_nodes: Vec<(usize, usize)>,
    /// Number of unknowns: algebraic pressures, then one current per constraint.
    nx: usize,
}

impl Flows {
    fn assemble(resolved: &Resolved, graph: &CircuitGraph, states: &States, layout: &Layout, p: &Pressures) -> Flows {
        let node = |name: &str| graph.index[name];
        let mut f = Flows {
            list: vec![],
            labels: vec![],
            of_prim: vec![usize::MAX; resolved.primitives.len()],
            constraints: vec![],
            nonlinear_nodes: vec![],
            nx: p.n_alg,
        };
        let (mut branch, mut source, mut correction) = (0, 0, 0);
        for (k, prim) in resolved.primitives.iter().enumerate() {
            let next = |counter: &mut usize| {
                *counter += 1;
                *counter - 1
            };
            let entry = match &prim.kind {
                PrimitiveKind::Resistor { from, to, r } => {
                    let (a, b) = (node(from), node(to));
                    Some((a, b, p.drop(a, b).scaled(1.0 / r)))
                }
                PrimitiveKind::NonlinearResistor { from, to, .. } => {
                    let (a, b) = (node(from), node(to));
                    let i = next(&mut correction);
                    f.nonlinear_nodes.push((a, b));
                    Some((a, b, p.drop(a, b).scaled(states.nonlinear[i].g0).add(&Lin::var(Var::U(layout.correction(i))), 1.0)))
                }
                PrimitiveKind::Flow { from, to, .. } => Some((node(from), node(to), Lin::var(Var::U(layout.branch(next(&mut branch)))))),
                PrimitiveKind::FlowSource { from, to, .. } => {
                    Some((node(from), node(to), Lin::var(Var::U(layout.flow_source(next(&mut source))))))
                }
                // The source's current flows ground -> node.
                PrimitiveKind::PressureSource { node: n, .. } => Some((GROUND_INDEX, node(n), f.constraint(k, node(n), GROUND_INDEX))),
                PrimitiveKind::FlowControlledPressure { from, to, .. }
                | PrimitiveKind::PressureControlledPressure { from, to, .. }
                | PrimitiveKind::Capacitor { from, to, .. } => Some((node(from), node(to), f.constraint(k, node(from), node(to)))),
                PrimitiveKind::Compliance { .. } | PrimitiveKind::Chamber { .. } | PrimitiveKind::CoupledChamber { .. } => None,
            };
            if let Some(flow) = entry {
                f.of_prim[k] = f.list.len();
                f.list.push(flow);
                f.labels.push(prim.label.clone());
            }
        }
        f
    }

    fn constraint(&mut self, prim: usize, from: usize, to: usize) -> Lin {
        self.constraints.push(Constraint { prim, from, to, current: self.nx });
        self.nx += 1;
        Lin::var(Var::X(self.nx - 1))
    }

    /// Flow balance at each algebraic node, then one equation per constraint: A x + G u = 0.
    fn equations(
        &self,
        netlist: &Netlist,
        resolved: &Resolved,
        graph: &CircuitGraph,
        layout: &Layout,
        p: &Pressures,
    ) -> Result<Vec<Lin>, Diagnostics> {
        let prims = &resolved.primitives;
        let mut rows: Vec<Lin> = vec![Lin::default(); self.nx];
        for (a, b, lin) in &self.list {
            for (end, sign) in [(*b, 1.0), (*a, -1.0)] {
                if graph.roles[end] == NodeRole::Algebraic {
                    let r = p.x_of_node[end];
                    rows[r] = std::mem::take(&mut rows[r]).add(lin, sign);
                }
            }
        }
        let (mut pressure_source, mut capacitor) = (0, 0);
        for c in &self.constraints {
            let prim = &prims[c.prim];
            let imposed = match &prim.kind {
                PrimitiveKind::PressureSource { .. } => {
                    pressure_source += 1;
                    Lin::var(Var::U(layout.pressure_source(pressure_source - 1)))
                }
                PrimitiveKind::Capacitor { .. } => {
                    capacitor += 1;
                    Lin::var(Var::U(layout.capacitor(capacitor - 1)))
                }
                PrimitiveKind::FlowControlledPressure { gain, control, .. } => {
                    let Some(ck) = (0..prims.len()).find(|&q| &prims[q].element == control && self.of_prim[q] != usize::MAX) else {
                        return Err(Diagnostic::at(
                            &span_of(netlist, &prim.element),
                            format!("`{control}` carries no flow that could control `{}`", prim.element),
                        )
                        .label("expected an element with a flow: a valve, inertance, resistor or source")
                        .into());
                    };
                    self.list[self.of_prim[ck]].2.clone().scaled(*gain)
                }
                PrimitiveKind::PressureControlledPressure { gain, ctrl_from, ctrl_to, .. } => {
                    let (Some(&a), Some(&b)) = (graph.index.get(ctrl_from.as_str()), graph.index.get(ctrl_to.as_str())) else {
                        return Err(Diagnostic::at(
                            &span_of(netlist, &prim.element),
                            format!("`{}` senses the pressure of a node no element connects", prim.element),
                        )
                        .label("expected nodes of the circuit")
                        .into());
                    };
                    p.drop(a, b).scaled(*gain)
                }
                _ => unreachable!("only pressure-type primitives have constraints"),
            };
            rows[c.current] = p.drop(c.from, c.to).add(&imposed, -1.0);
        }
        Ok(rows)
    }
}

/// Solve A x + G u = 0 for x = M u. Rows and columns are equilibrated first, so the
/// singularity test compares pivots with 1 whatever the circuit's units and scales.
fn solve_network(netlist: &Netlist, resolved: &Resolved, flows: &Flows, rows: &[Lin], nu: usize) -> Result<DMatrix<f64>, Diagnostics> {
    let nx = flows.nx;
    if nx == 0 {
        return Ok(DMatrix::zeros(0, nu));
    }
    let mut a = DMatrix::<f64>::zeros(nx, nx);
    let mut g = DMatrix::<f64>::zeros(nx, nu);
    for (r, lin) in rows.iter().enumerate() {
        for &(v, c) in &lin.0 {
            match v {
                Var::X(j) => a[(r, j)] += c,
                Var::U(j) => g[(r, j)] += c,
                Var::Zero => {}
            }
        }
    }
    let row_scale: Vec<f64> = (0..nx).map(|r| 1.0 / a.row(r).amax().max(f64::MIN_POSITIVE)).collect();
    for r in 0..nx {
        a.row_mut(r).scale_mut(row_scale[r]);
        g.row_mut(r).scale_mut(row_scale[r]);
    }
    let col_scale: Vec<f64> = (0..nx).map(|c| 1.0 / a.column(c).amax().max(f64::MIN_POSITIVE)).collect();
    for c in 0..nx {
        a.column_mut(c).scale_mut(col_scale[c]);
    }
    let lu = a.full_piv_lu();
    let singular = lu.u().diagonal().iter().any(|d| d.abs() <= 1e-12 * nx as f64);
    match (singular, lu.solve(&(-g))) {
        (false, Some(mut m)) => {
            // Undo the column scaling: x = D_c z.
            for c in 0..nx {
                m.row_mut(c).scale_mut(col_scale[c]);
            }
            Ok(m)
        }
        _ => Err(singular_network(netlist, resolved, flows).into()),
    }
}

/// The error for a flow balance without a unique solution: it can only come from the
/// pressure-type elements (sources, controlled sources, two-terminal compliances) fighting
/// each other or forming a loop, so name them.
fn singular_network(netlist: &Netlist, resolved: &Resolved, flows: &Flows) -> Diagnostic {
    let names: Vec<String> = flows
        .constraints
        .iter()
        .map(|c| resolved.primitives[c.prim].element.clone())
        .collect::<std::collections::BTreeSet<_>>()
        .into_iter()
        .collect();
    let span = names.first().map_or_else(|| Span::new(&netlist.file, 0, 0), |n| span_of(netlist, n));
    let list = names.iter().map(|n| format!("`{n}`")).collect::<Vec<_>>().join(", ");
    Diagnostic::at(&span, "the flow-balance equations of this circuit have no unique solution")
        .label(format!("the pressure-type elements ({list}) form a loop or fix the same pressure difference twice"))
        .help("put a resistor in series with one of them, or remove one")
}

/// Rows over u of everything the right-hand side and the outputs read.
struct Rows {
    node_p: Vec<f64>,
    flow_matrix: Vec<f64>,
    storage_in: Vec<f64>,
    capacitor_in: Vec<f64>,
    branch_dp: Vec<f64>,
    nonlinear_dp: Vec<f64>,
}

impl Rows {
    fn build(
        resolved: &Resolved,
        graph: &CircuitGraph,
        states: &States,
        flows: &Flows,
        p: &Pressures,
        m: &DMatrix<f64>,
        nu: usize,
    ) -> Rows {
        let to_u = |lin: &Lin| -> Vec<f64> {
            let mut row = vec![0.0; nu];
            for &(v, c) in &lin.0 {
                match v {
                    Var::X(j) => {
                        for (k, r) in row.iter_mut().enumerate() {
                            *r += c * m[(j, k)];
                        }
                    }
                    Var::U(j) => row[j] += c,
                    Var::Zero => {}
                }
            }
            row
        };
        let flow_rows: Vec<Vec<f64>> = flows.list.iter().map(|(_, _, lin)| to_u(lin)).collect();
        let mut storage_in = vec![0.0; states.storages.len() * nu];
        for ((a, b, _), row) in flows.list.iter().zip(&flow_rows) {
            for (end, sign) in [(*b, 1.0), (*a, -1.0)] {
                if let NodeRole::Storage(_) = graph.roles[end] {
                    let s = states.storage_of_node[end];
                    for (k, v) in row.iter().enumerate() {
                        storage_in[s * nu + k] += sign * v;
                    }
                }
            }
        }
        let capacitor_in = (0..resolved.primitives.len())
            .filter(|&k| matches!(resolved.primitives[k].kind, PrimitiveKind::Capacitor { .. }))
            .flat_map(|k| flow_rows[flows.of_prim[k]].clone())
            .collect();
        Rows {
            node_p: (1..graph.names.len()).flat_map(|i| to_u(&p.of(i))).collect(),
            storage_in,
            capacitor_in,
            branch_dp: states.branch_nodes.iter().flat_map(|&(a, b)| to_u(&p.drop(a, b))).collect(),
            nonlinear_dp: flows.nonlinear_nodes.iter().flat_map(|&(a, b)| to_u(&p.drop(a, b))).collect(),
            flow_matrix: flow_rows.concat(),
        }
    }
}

/// For each storage, the first one whose chamber law names the same shared curve (itself for
/// compliances, unshared laws and the first of each curve).
fn curve_sources(storages: &[Storage]) -> Vec<usize> {
    let keys: Vec<Option<Vec<u64>>> = storages
        .iter()
        .map(|s| match &s.law {
            StorageLaw::Chamber { law } => law.shared_curve(),
            StorageLaw::Compliance { .. } | StorageLaw::Coupled => None,
        })
        .collect();
    (0..storages.len()).map(|i| keys[i].as_ref().and_then(|k| keys.iter().position(|o| o.as_ref() == Some(k))).unwrap_or(i)).collect()
}

/// A piece of the circuit whose stored blood volume is conserved: its storage states, each
/// with the volume per unit of state (1 for a chamber's volume, C for a compliance pressure).
#[derive(Clone, Debug, PartialEq)]
pub struct ClosedPiece {
    /// (state index, ml per unit of the state).
    pub storage: Vec<(usize, f64)>,
}

impl ClosedPiece {
    /// The blood volume the piece holds in state `y`, ml.
    pub fn volume(&self, y: &[f64]) -> f64 {
        self.storage.iter().map(|&(i, w)| w * y[i]).sum()
    }
}

/// The pieces joined only through ground whose stored volume is conserved: no primitive of
/// the piece moves blood to or from ground. A pressure source that only sets the outside
/// pressure of two-terminal compliances (a thoracic pressure: every other element at its node
/// is a compliance's `to` end) moves no blood out of storage, so it keeps a piece closed.
/// Pieces without storage are left out.
fn closed_pieces(resolved: &Resolved, state_names: &[String]) -> Vec<ClosedPiece> {
    let prims = &resolved.primitives;
    let only_outside_of_compliances = |node: &str| {
        prims.iter().all(|q| match &q.kind {
            PrimitiveKind::PressureSource { node: n, .. } => n.as_str() == node,
            PrimitiveKind::Capacitor { to, .. } => !q.kind.nodes().contains(&node) || to.as_str() == node,
            other => !other.nodes().contains(&node),
        })
    };
    let keeps_volume = |p: &PrimitiveKind| match p {
        PrimitiveKind::Compliance { .. }
        | PrimitiveKind::Chamber { .. }
        | PrimitiveKind::CoupledChamber { .. }
        | PrimitiveKind::Capacitor { .. } => true,
        PrimitiveKind::PressureSource { node, .. } => only_outside_of_compliances(node),
        PrimitiveKind::FlowSource { .. } => false,
        other => !other.nodes().contains(&circuitc_model::GROUND),
    };
    // Pieces: the nodes other than ground, joined by every primitive (union-find).
    let mut index: HashMap<&str, usize> = HashMap::new();
    for p in prims {
        for n in p.kind.nodes() {
            if n != circuitc_model::GROUND {
                let k = index.len();
                index.entry(n).or_insert(k);
            }
        }
    }
    let mut parent: Vec<usize> = (0..index.len()).collect();
    fn root(parent: &mut [usize], mut i: usize) -> usize {
        while parent[i] != i {
            parent[i] = parent[parent[i]];
            i = parent[i];
        }
        i
    }
    for p in prims {
        let nodes: Vec<usize> = p.kind.nodes().into_iter().filter_map(|n| index.get(n).copied()).collect();
        for w in nodes.windows(2) {
            let (a, b) = (root(&mut parent, w[0]), root(&mut parent, w[1]));
            parent[a] = b;
        }
    }
    let piece_of =
        |p: &PrimitiveKind, parent: &mut [usize]| p.nodes().into_iter().find_map(|n| index.get(n).copied()).map(|i| root(parent, i));
    let mut open = vec![false; index.len()];
    let mut storage: Vec<Vec<(usize, f64)>> = vec![Vec::new(); index.len()];
    for p in prims {
        let Some(piece) = piece_of(&p.kind, &mut parent) else { continue };
        open[piece] |= !keeps_volume(&p.kind);
        let (state, weight) = match &p.kind {
            PrimitiveKind::Compliance { state, c, .. } | PrimitiveKind::Capacitor { state, c, .. } => (state, *c),
            PrimitiveKind::Chamber { state, .. } | PrimitiveKind::CoupledChamber { state, .. } => (state, 1.0),
            _ => continue,
        };
        if let Some(i) = state_names.iter().position(|n| n == state) {
            storage[piece].push((i, weight));
        }
    }
    storage.into_iter().zip(open).filter(|(s, open)| !open && !s.is_empty()).map(|(storage, _)| ClosedPiece { storage }).collect()
}

/// Newton iterations allowed for the nonlinear corrections at one (t, y).
const NEWTON_MAX: usize = 50;

/// Failure of the nonlinear branch solve at one (t, y); CVODE retries with a smaller step.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct NonlinearSolveFailed;

impl System {
    /// Compile a resolved netlist. Structural errors name the nodes and elements involved.
    pub fn compile(netlist: &Netlist, resolved: &Resolved) -> Result<System, Diagnostics> {
        let graph = CircuitGraph::build(netlist, &resolved.primitives)?;
        let states = States::collect(resolved, &graph);
        let layout = states.layout();
        let nu = layout.nu();
        let pressures = Pressures::new(&graph, &states.storage_of_node);
        let flows = Flows::assemble(resolved, &graph, &states, &layout, &pressures);
        let equations = flows.equations(netlist, resolved, &graph, &layout, &pressures)?;
        let m = solve_network(netlist, resolved, &flows, &equations, nu)?;
        let rows = Rows::build(resolved, &graph, &states, &flows, &pressures, &m, nu);
        let coupled = (0..layout.nh).any(|i| (0..layout.nh).any(|j| rows.nonlinear_dp[i * nu + layout.correction(j)] != 0.0));
        let n = states.names.len();
        let pieces: Vec<usize> = (0..states.nonlinear.len()).filter(|&i| states.nonlinear[i].law.has_pieces()).collect();
        let states_nonlinear = states.nonlinear.len();
        Ok(System {
            closed_pieces: closed_pieces(resolved, &states.names),
            u_state: states.u_state(&layout),
            state_names: states.names,
            node_names: graph.names[1..].to_vec(),
            flow_labels: flows.labels,
            y0: states.y0,
            activation_now: vec![1.0; layout.ns],
            curve_source: curve_sources(&states.storages),
            curve_now: vec![1.0; layout.ns],
            storages: states.storages,
            groups: states.groups,
            branches: states.branches,
            capacitors: states.capacitors,
            flow_sources: states.flow_sources,
            pressure_sources: states.pressure_sources,
            nonlinear: states.nonlinear,
            layout,
            nu,
            node_p: rows.node_p,
            storage_in: rows.storage_in,
            capacitor_in: rows.capacitor_in,
            branch_dp: rows.branch_dp,
            nonlinear_dp: rows.nonlinear_dp,
            coupled,
            flow_matrix: rows.flow_matrix,
            u: vec![0.0; nu],
            scratch_dy: vec![0.0; n * n],
            scratch_dp: vec![0.0; n],
            activation_t: f64::NAN,
            du: vec![1.0; nu],
            slope: vec![0.0; layout.nh],
            residual: vec![0.0; layout.nh],
            dh_du: vec![0.0; layout.nh * nu],
            row_eff: vec![0.0; nu],
            freezing: Vec::new(),
            frozen: Vec::new(),
            piece_forward: vec![None; states_nonlinear],
            whole_laws: false,
            pieces,
        }
        .with_freezing(true))
    }

    /// Freeze closed valves (the default) or integrate them through closure. Freezing holds
    /// a valve whose opening fell below 1e-5 while closing at q = 0, xi = 0 until its pressure
    /// drop turns positive, found by CVODE's root finding: the closed valve's leak dynamics,
    /// stiff and tiny, no longer set the step size. Must be chosen before an integrator is
    /// created (it counts the switches once).
    pub fn with_freezing(mut self, on: bool) -> System {
        self.frozen = vec![0; self.branches.len()];
        self.freezing =
            (0..self.branches.len()).filter(|&i| (on && self.branches[i].law.freezes()) || self.branches[i].law.bounded()).collect();
        self
    }

    /// Absolute tolerance of each state for the integrator: rtol times a scale its element
    /// chooses, 10 ml for a chamber volume, 10 mmHg for a compliance pressure or a two-terminal
    /// compliance's drop, and what a state-flow law asks for its states (1000 ml/s for a flow,
    /// 10 for a valve's opening). At rtol 1e-6 that is 1e-5 ml, 1e-3 ml/s: a uniform 1e-8, as
    /// before, made CVODE resolve flows of hundreds of ml/s to 1e-8 ml/s, twice the steps for no
    /// metric change above 2e-5 (bench/README.md).
    pub fn state_tolerances(&self, rtol: f64) -> Vec<f64> {
        let mut atol = vec![10.0 * rtol; self.len()];
        for b in &self.branches {
            for k in 0..b.law.len() {
                atol[b.state + k] = b.law.tolerance_scale(k) * rtol;
            }
        }
        atol
    }

    /// Number of switching functions this system gives the integrator: one per freezable
    /// valve, then one per two-piece nonlinear branch.
    pub fn switch_count(&self) -> usize {
        self.freezing.len() + self.pieces.len()
    }

    /// Pressure drop across nonlinear branch `i` at the last `knowns`.
    fn nonlinear_drop(&self, i: usize) -> f64 {
        dot(&self.nonlinear_dp[i * self.nu..(i + 1) * self.nu], &self.u)
    }

    /// Pressure drop across state-flow branch `i` at the last `knowns`.
    fn branch_drop(&self, i: usize) -> f64 {
        dot(&self.branch_dp[i * self.nu..(i + 1) * self.nu], &self.u)
    }

    /// Switching functions, falling through zero at a switch. A branch with held modes: moving,
    /// the law's `freeze_when`; held, its `release_when` (-dp for a frozen valve). A two-piece branch:
    /// dp on its forward piece, -dp on its backward one.
    fn switch_values(&mut self, t: f64, y: &[f64], g: &mut [f64]) -> Result<(), NonlinearSolveFailed> {
        if !self.pieces.is_empty() || self.freezing.iter().any(|&i| self.frozen[i] > 0) {
            self.knowns(t, y)?;
        }
        for (k, &i) in self.freezing.iter().enumerate() {
            let b = &self.branches[i];
            let states = &y[b.state..b.state + b.law.len()];
            g[k] = match self.frozen[i] {
                0 => b.law.freeze_when(states),
                mode => b.law.release_when(mode, self.branch_drop(i), states),
            };
        }
        let f = self.freezing.len();
        for (k, &i) in self.pieces.iter().enumerate() {
            g[f + k] = match self.piece_forward[i] {
                Some(true) => self.nonlinear_drop(i),
                Some(false) => -self.nonlinear_drop(i),
                None => 1.0,
            };
        }
        Ok(())
    }

    /// A switch fired: a held branch moves again; a moving one goes into the mode its law's
    /// `hold` picks (a Mynard valve freezes if it is closing, dp < 0).
    fn on_switch(&mut self, t: f64, y: &mut [f64], fired: &[i32]) {
        if self.knowns(t, y).is_err() {
            return;
        }
        for (k, &i) in self.freezing.iter().enumerate() {
            if fired[k] == 0 {
                continue;
            }
            if self.frozen[i] > 0 {
                self.frozen[i] = 0;
            } else {
                let b = &self.branches[i];
                self.frozen[i] = b.law.hold(self.branch_drop(i), &mut y[b.state..b.state + b.law.len()]);
            }
        }
        let f = self.freezing.len();
        for (k, &i) in self.pieces.iter().enumerate() {
            if fired[f + k] != 0 {
                self.piece_forward[i] = self.piece_forward[i].map(|forward| !forward);
            }
        }
    }

    /// A restart from outside: a branch stays held only if its law says y and the drop still
    /// belong to the mode (a frozen valve: y holds its frozen states and dp is not positive; a
    /// new run from the initial state thaws all).
    fn on_restart(&mut self, t: f64, y: &mut [f64]) {
        let bounded = self.freezing.iter().any(|&i| self.branches[i].law.bounded());
        if self.pieces.is_empty() && !bounded && !self.frozen.iter().any(|&f| f > 0) {
            return;
        }
        let known = self.whole_law_knowns(t, y).is_ok();
        // Each two-piece branch takes the piece its drop is on, found with the whole laws.
        for &i in &self.pieces {
            self.piece_forward[i] = if known { Some(self.nonlinear_drop(i) > 0.0) } else { None };
        }
        for &i in &self.freezing {
            let mode = self.frozen[i];
            if mode == 0 {
                continue;
            }
            let b = &self.branches[i];
            let now = &y[b.state..b.state + b.law.len()];
            self.frozen[i] = if known && b.law.still_held(mode, self.branch_drop(i), now) { mode } else { 0 };
        }
        // A bounded law's switch falls through zero at its bounds; started at or past one, the
        // switch would never fire, so the branch is put into the mode its law picks there.
        for &i in &self.freezing {
            let b = &self.branches[i];
            let states = &mut y[b.state..b.state + b.law.len()];
            if known && b.law.bounded() && self.frozen[i] == 0 && b.law.freeze_when(states) <= 0.0 {
                self.frozen[i] = b.law.hold(self.branch_drop(i), states);
            }
        }
    }

    /// Number of states.
    pub fn len(&self) -> usize {
        self.state_names.len()
    }

    /// Whether the circuit has no states.
    pub fn is_empty(&self) -> bool {
        self.state_names.is_empty()
    }

    /// Fill u (kept in self) from the state and time, solving the nonlinear corrections.
    fn knowns(&mut self, t: f64, y: &[f64]) -> Result<(), NonlinearSolveFailed> {
        // NaN never equals itself, so a fresh system always computes.
        if t != self.activation_t {
            for (i, s) in self.storages.iter().enumerate() {
                if let StorageLaw::Chamber { law } = &s.law {
                    // The source comes first, so its curve is already evaluated at t.
                    let source = self.curve_source[i];
                    if source == i {
                        self.curve_now[i] = law.shared_value(t);
                    }
                    self.activation_now[i] = law.from_shared(self.curve_now[source]);
                }
            }
            self.activation_t = t;
        }
        for (i, s) in self.storages.iter().enumerate() {
            (self.u[i], self.du[i]) = match &s.law {
                StorageLaw::Compliance { .. } => (y[s.state], 1.0),
                StorageLaw::Chamber { law } => law.pressure(self.activation_now[i], y[s.state]),
                StorageLaw::Coupled => continue,
            };
        }
        for g in &mut self.groups {
            let n = g.states.len();
            for (v, &s) in g.v.iter_mut().zip(&g.states) {
                *v = y[s];
            }
            if !g.law.pressures(t, &g.v, &mut g.p, &mut g.dp_dv) {
                return Err(NonlinearSolveFailed);
            }
            for (i, &k) in g.storages.iter().enumerate() {
                (self.u[k], self.du[k]) = (g.p[i], g.dp_dv[i * n + i]);
            }
        }
        let l = self.layout;
        for (i, b) in self.branches.iter().enumerate() {
            self.u[l.branch(i)] = y[b.state];
        }
        for (i, c) in self.capacitors.iter().enumerate() {
            self.u[l.capacitor(i)] = y[c.state];
        }
        for (i, f) in self.flow_sources.iter().enumerate() {
            self.u[l.flow_source(i)] = f.eval(t);
        }
        for (i, p) in self.pressure_sources.iter().enumerate() {
            self.u[l.pressure_source(i)] = p.eval(t);
        }
        if l.nh > 0 {
            self.solve_corrections(t)?;
        }
        Ok(())
    }

    /// Residual h_i - (g_i(d_i) - G0_i d_i) of each correction at the current u, with the
    /// slopes g_i' - G0_i; returns the largest residual relative to the branch's flow.
    fn correction_residual(&mut self, t: f64, r: &mut [f64]) -> f64 {
        let (nu, l) = (self.nu, self.layout);
        let mut worst: f64 = 0.0;
        for (i, nl) in self.nonlinear.iter().enumerate() {
            let d = dot(&self.nonlinear_dp[i * nu..(i + 1) * nu], &self.u);
            let piece = if self.whole_laws { None } else { self.piece_forward[i] };
            let (q, dq) = match piece {
                Some(forward) => nl.law.piece_flow(t, forward, d),
                None => nl.law.flow(t, d),
            };
            let h = self.u[l.correction(i)];
            r[i] = h - (q - nl.g0 * d);
            self.slope[i] = dq - nl.g0;
            // Relative to the branch's flow, floored at 1e-3 ml/s: at a switch (where root finding
            // looks) the drop d is zero up to the rounding of the pressures it is the difference
            // of, and a residual relative to a flow of 1e-15 ml/s would never pass.
            worst = worst.max(r[i].abs() / (q.abs() + (nl.g0 * d).abs() + 1e-3));
        }
        worst
    }

    /// Solve h = g(D u) - G0 D u for the corrections by Newton's method, starting from the
    /// last solution (a neighbouring time point). Where no drop depends on a correction one
    /// evaluation is exact.
    fn solve_corrections(&mut self, t: f64) -> Result<(), NonlinearSolveFailed> {
        let mut r = std::mem::take(&mut self.residual);
        let result = self.newton_corrections(t, &mut r);
        self.residual = r;
        result
    }

    fn newton_corrections(&mut self, t: f64, r: &mut [f64]) -> Result<(), NonlinearSolveFailed> {
        let (l, nh) = (self.layout, self.layout.nh);
        if !self.coupled {
            self.correction_residual(t, r);
            for i in 0..nh {
                self.u[l.correction(i)] -= r[i];
            }
            return Ok(());
        }
        for _ in 0..NEWTON_MAX {
            let worst = self.correction_residual(t, r);
            if worst <= 1e-13 {
                return Ok(());
            }
            let step = self.correction_jacobian().lu().solve(&nalgebra::DVector::from_column_slice(r)).ok_or(NonlinearSolveFailed)?;
            // Backtrack while the full step does not reduce the residual: a steep law (a tanh
            // valve of steepness 1e4/mmHg behind an inertance) sends plain Newton far past the
            // root, where its slope is flat.
            let norm = |r: &[f64]| r.iter().map(|x| x * x).sum::<f64>();
            let (base, start): (f64, Vec<f64>) = (norm(r), (0..nh).map(|i| self.u[l.correction(i)]).collect());
            let mut lambda = 1.0;
            loop {
                for i in 0..nh {
                    self.u[l.correction(i)] = start[i] - lambda * step[i];
                }
                if lambda < 1e-8 {
                    break;
                }
                self.correction_residual(t, r);
                if norm(r) < base {
                    break;
                }
                lambda *= 0.5;
            }
        }
        let worst = self.correction_residual(t, r);
        if worst <= 1e-9 {
            Ok(())
        } else {
            Err(NonlinearSolveFailed)
        }
    }

    /// dy/dt = f(t, y).
    pub fn rhs(&mut self, t: f64, y: &[f64], dy: &mut [f64]) -> Result<(), NonlinearSolveFailed> {
        self.knowns(t, y)?;
        let nu = self.nu;
        for (i, s) in self.storages.iter().enumerate() {
            let inflow = dot(&self.storage_in[i * nu..(i + 1) * nu], &self.u);
            dy[s.state] = match &s.law {
                StorageLaw::Compliance { c } => inflow / c,
                StorageLaw::Chamber { .. } | StorageLaw::Coupled => inflow,
            };
        }
        for (i, c) in self.capacitors.iter().enumerate() {
            dy[c.state] = dot(&self.capacitor_in[i * nu..(i + 1) * nu], &self.u) / c.c;
        }
        for (i, b) in self.branches.iter().enumerate() {
            let k = b.law.len();
            let dp = dot(&self.branch_dp[i * nu..(i + 1) * nu], &self.u);
            match self.frozen[i] {
                0 => b.law.rhs(t, dp, &y[b.state..b.state + k], &mut dy[b.state..b.state + k]),
                mode => b.law.held_rhs(mode, dp, &y[b.state..b.state + k], &mut dy[b.state..b.state + k]),
            }
        }
        Ok(())
    }

    /// J = I - diag(slope) Dh with Dh[i][j] = d d_i / d h_j: the corrections' Newton matrix,
    /// also the left side of their sensitivity.
    fn correction_jacobian(&self) -> DMatrix<f64> {
        let (nu, l, nh) = (self.nu, self.layout, self.layout.nh);
        DMatrix::from_fn(nh, nh, |i, j| f64::from(u8::from(i == j)) - self.slope[i] * self.nonlinear_dp[i * nu + l.correction(j)])
    }

    /// d h / d u over the non-correction entries of u, by the implicit function theorem:
    /// (I - S Dh) dh = S Ds du with S = diag(g' - G0).
    fn correction_sensitivity(&mut self) {
        let (nu, l, nh) = (self.nu, self.layout, self.layout.nh);
        let first = l.correction(0);
        let mut rhs = DMatrix::<f64>::from_fn(nh, first, |i, k| self.slope[i] * self.nonlinear_dp[i * nu + k]);
        if self.coupled {
            if let Some(x) = self.correction_jacobian().lu().solve(&rhs) {
                rhs = x;
            }
        }
        for i in 0..nh {
            for k in 0..nu {
                self.dh_du[i * nu + k] = if k < first { rhs[(i, k)] } else { 0.0 };
            }
        }
    }

    /// A row over u with the corrections' dependence on the other knowns folded in.
    fn effective_row(row: &[f64], dh_du: &[f64], l: &Layout, out: &mut [f64]) {
        let nu = out.len();
        out.copy_from_slice(row);
        for i in 0..l.nh {
            let c = row[l.correction(i)];
            if c != 0.0 {
                for k in 0..nu {
                    out[k] += c * dh_du[i * nu + k];
                }
            }
        }
    }

    /// Exact Jacobian, column-major: jac[i + j n] = d f_i / d y_j. `jac` must be zeroed.
    pub fn jacobian(&mut self, t: f64, y: &[f64], jac: &mut [f64]) -> Result<(), NonlinearSolveFailed> {
        let n = self.len();
        self.knowns(t, y)?;
        if self.layout.nh > 0 {
            self.correction_sensitivity();
        }
        let (nu, l) = (self.nu, self.layout);
        let mut row = std::mem::take(&mut self.row_eff);
        for (i, s) in self.storages.iter().enumerate() {
            Self::effective_row(&self.storage_in[i * nu..(i + 1) * nu], &self.dh_du, &l, &mut row);
            let scale = match &s.law {
                StorageLaw::Compliance { c } => 1.0 / c,
                StorageLaw::Chamber { .. } | StorageLaw::Coupled => 1.0,
            };
            self.add_row(jac, s.state, &row, scale);
        }
        for (i, c) in self.capacitors.iter().enumerate() {
            Self::effective_row(&self.capacitor_in[i * nu..(i + 1) * nu], &self.dh_du, &l, &mut row);
            self.add_row(jac, c.state, &row, 1.0 / c.c);
        }
        let (mut d_dy, mut d_ddp) = (std::mem::take(&mut self.scratch_dy), std::mem::take(&mut self.scratch_dp));
        for (i, b) in self.branches.iter().enumerate() {
            Self::effective_row(&self.branch_dp[i * nu..(i + 1) * nu], &self.dh_du, &l, &mut row);
            let dp = dot(&self.branch_dp[i * nu..(i + 1) * nu], &self.u);
            let k = b.law.len();
            let (d_dy, d_ddp) = (&mut d_dy[..k * k], &mut d_ddp[..k]);
            d_dy.fill(0.0);
            d_ddp.fill(0.0);
            match self.frozen[i] {
                0 => b.law.jacobian(t, dp, &y[b.state..b.state + k], d_dy, d_ddp),
                mode => b.law.held_jacobian(mode, dp, &y[b.state..b.state + k], d_dy, d_ddp),
            }
            for r in 0..k {
                for c in 0..k {
                    jac[(b.state + r) + (b.state + c) * n] += d_dy[r * k + c];
                }
                self.add_row(jac, b.state + r, &row, d_ddp[r]);
            }
        }
        (self.scratch_dy, self.scratch_dp) = (d_dy, d_ddp);
        self.row_eff = row;
        Ok(())
    }

    /// Adds `scale` times d(row . u)/dy to the Jacobian's row `target` (column-major, n
    /// states): each known through its own state, and the pressures of coupled chambers
    /// also through the other volumes of their group.
    fn add_row(&self, jac: &mut [f64], target: usize, row: &[f64], scale: f64) {
        let n = self.len();
        for (k, (&r, state)) in row.iter().zip(&self.u_state).enumerate() {
            if let Some(j) = state {
                jac[target + j * n] += scale * r * self.du[k];
            }
        }
        for g in &self.groups {
            let m = g.states.len();
            for (i, &k) in g.storages.iter().enumerate() {
                let c = scale * row[k];
                if c != 0.0 {
                    for (j, &s) in g.states.iter().enumerate().filter(|&(j, _)| j != i) {
                        jac[target + s * n] += c * g.dp_dv[i * m + j];
                    }
                }
            }
        }
    }

    /// `knowns` with every nonlinear branch's whole law, not the piece the integrator is on:
    /// read-outs may come after it switched (a cycle's samples are read at its end).
    fn whole_law_knowns(&mut self, t: f64, y: &[f64]) -> Result<(), NonlinearSolveFailed> {
        self.whole_laws = true;
        let known = self.knowns(t, y);
        self.whole_laws = false;
        known
    }

    /// Pressures of all nodes (in `node_names` order) at (t, y).
    pub fn node_pressures(&mut self, t: f64, y: &[f64], out: &mut [f64]) -> Result<(), NonlinearSolveFailed> {
        self.whole_law_knowns(t, y)?;
        let nu = self.nu;
        for (i, o) in out.iter_mut().enumerate() {
            *o = dot(&self.node_p[i * nu..(i + 1) * nu], &self.u);
        }
        Ok(())
    }

    /// Flows of every flow-carrying primitive (in `flow_labels` order) at (t, y).
    pub fn flows(&mut self, t: f64, y: &[f64], out: &mut [f64]) -> Result<(), NonlinearSolveFailed> {
        self.whole_law_knowns(t, y)?;
        let nu = self.nu;
        for (i, o) in out.iter_mut().enumerate() {
            *o = dot(&self.flow_matrix[i * nu..(i + 1) * nu], &self.u);
        }
        Ok(())
    }

    /// Blood volume held in storage elements: chamber volumes plus C dP of each compliance
    /// and two-terminal compliance.
    pub fn stored_volume(&self, y: &[f64]) -> f64 {
        let storages: f64 = self
            .storages
            .iter()
            .map(|s| match &s.law {
                StorageLaw::Compliance { c } => c * y[s.state],
                StorageLaw::Chamber { .. } | StorageLaw::Coupled => y[s.state],
            })
            .sum();
        storages + self.capacitors.iter().map(|c| c.c * y[c.state]).sum::<f64>()
    }

    /// Whether the whole circuit conserves its stored blood volume: every storage state is in
    /// a closed piece.
    pub fn closed(&self) -> bool {
        let closed: usize = self.closed_pieces.iter().map(|p| p.storage.len()).sum();
        closed == self.storage_states().len()
    }

    /// State `y` with each closed piece's storage states scaled so that the piece holds the
    /// volume it holds in `reference` (chamber volumes and C P of compliances scale
    /// together); the states of open pieces, flows and openings are kept.
    pub fn with_piece_volumes(&self, y: &[f64], reference: &[f64]) -> Vec<f64> {
        let mut out = y.to_vec();
        for piece in &self.closed_pieces {
            let k = piece.volume(reference) / piece.volume(y);
            if k.is_finite() && k > 0.0 {
                for &(s, _) in &piece.storage {
                    out[s] *= k;
                }
            }
        }
        out
    }

    /// Indices of the storage states (volumes and compliance pressures): the slow states
    /// that carry a circuit's memory from one cycle to the next.
    pub fn storage_states(&self) -> Vec<usize> {
        self.storages.iter().map(|s| s.state).chain(self.capacitors.iter().map(|c| c.state)).collect()
    }

    /// Position of a state by its name.
    pub fn state_index(&self, name: &str) -> Option<usize> {
        self.state_names.iter().position(|s| s == name)
    }

    /// Position of a node in `node_names` (`None` for ground and unknown names).
    pub fn node_index(&self, name: &str) -> Option<usize> {
        self.node_names.iter().position(|s| s == name)
    }
}

fn span_of(netlist: &Netlist, element: &str) -> Span {
    netlist.element(element).map_or_else(|| Span::new(&netlist.file, 0, 0), |e| e.name.span.clone())
}

impl circuitc_ode::OdeSystem for System {
    fn len(&self) -> usize {
        self.state_names.len()
    }
    fn rhs(&mut self, t: f64, y: &[f64], ydot: &mut [f64]) -> Result<(), ()> {
        System::rhs(self, t, y, ydot).map_err(|_| ())
    }
    fn jacobian(&mut self, t: f64, y: &[f64], jac: &mut [f64]) -> Result<(), ()> {
        System::jacobian(self, t, y, jac).map_err(|_| ())
    }
    fn switches(&self) -> usize {
        self.switch_count()
    }
    fn switch_values(&mut self, t: f64, y: &[f64], g: &mut [f64]) -> Result<(), ()> {
        System::switch_values(self, t, y, g).map_err(|_| ())
    }
    fn on_switch(&mut self, t: f64, y: &mut [f64], fired: &[i32]) {
        System::on_switch(self, t, y, fired)
    }
    fn on_restart(&mut self, t: f64, y: &mut [f64]) {
        System::on_restart(self, t, y)
    }
}

/// Parse, check, resolve and compile a circuit in one call (for tests and examples).
pub fn compile_netlist(netlist: &Netlist) -> Result<(Resolved, System), Diagnostics> {
    let resolved = netlist.resolve()?;
    let system = System::compile(netlist, &resolved)?;
    Ok((resolved, system))
}

#[allow(dead_code)]
fn _assert_send() {
    fn is_send<T: Send>() {}
    is_send::<System>();
}
