//! The compiled system: state vector, right-hand side and exact Jacobian.
//!
//! Known quantities at any instant form a vector u = [storage pressures, state flows,
//! source flows, source pressures]. Everything else (pressures of nodes without storage,
//! flows through pressure sources) is a linear function of u given by flow balance, so it is
//! solved once per parameter set as a matrix M (x = M u) and never per step. The only
//! nonlinear parts are the elastance E(t) of chambers and the branch laws (valves).

use crate::graph::{CircuitGraph, NodeRole, GROUND_INDEX};
use circuitc_expr::TimeFn;
use circuitc_model::{Elastance, FlowLaw, Netlist, PrimitiveKind, Resolved};
use circuitc_syntax::{Diagnostic, Diagnostics, Span};
use nalgebra::DMatrix;
use std::sync::Arc;

#[derive(Clone, Debug)]
enum StorageLaw {
    /// State is the pressure; dP/dt = inflow / C.
    Compliance { c: f64 },
    /// State is the volume; P = E(t) (V - V0).
    Chamber { elastance: Arc<dyn Elastance>, v0: f64 },
}

#[derive(Clone, Debug)]
struct Storage {
    state: usize,
    law: StorageLaw,
}

#[derive(Clone, Debug)]
struct Branch {
    state: usize,
    law: Arc<dyn FlowLaw>,
}

/// A compiled circuit, ready for CVODE.
#[derive(Clone, Debug)]
pub struct System {
    pub state_names: Vec<String>,
    /// Every node except ground, declared and internal, in graph order.
    pub node_names: Vec<String>,
    /// Labels of the primitives that carry a flow, with `flow_matrix` rows in this order.
    pub flow_labels: Vec<String>,
    pub y0: Vec<f64>,
    /// No branch or source reaches ground: the blood volume in storage is conserved, so it
    /// (set by the initial state) selects which periodic orbit the circuit settles on.
    pub closed: bool,
    storages: Vec<Storage>,
    branches: Vec<Branch>,
    flow_sources: Vec<TimeFn>,
    pressure_sources: Vec<TimeFn>,
    /// Which state each entry of u follows (None for sources).
    u_state: Vec<Option<usize>>,
    nu: usize,
    /// Row-major (nodes x nu): P_node = node_p[node] . u.
    node_p: Vec<f64>,
    /// Row-major (storages x nu): net inflow into each storage node.
    storage_in: Vec<f64>,
    /// Row-major (branches x nu): P_from - P_to across each state-flow branch.
    branch_dp: Vec<f64>,
    /// Row-major (flows x nu): flow through each flow-carrying primitive.
    flow_matrix: Vec<f64>,
    u: Vec<f64>,
    scratch_dy: Vec<f64>,
    scratch_dp: Vec<f64>,
    /// E(t) of each storage (1 for a compliance) at time `elastance_t`: CVODE's Newton
    /// iterations and Jacobian evaluations within one step all ask at the same t, and the
    /// elastance curves' powers are the dearest part of the right-hand side.
    elastance_now: Vec<f64>,
    elastance_t: f64,
    /// d u_k / d y_{u_state[k]} for the Jacobian.
    du: Vec<f64>,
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
}

fn dot(row: &[f64], u: &[f64]) -> f64 {
    row.iter().zip(u).map(|(a, b)| a * b).sum()
}

impl System {
    /// Compile a resolved netlist. Structural errors name the nodes and elements involved.
    pub fn compile(netlist: &Netlist, resolved: &Resolved) -> Result<System, Diagnostics> {
        let prims = &resolved.primitives;
        let graph = CircuitGraph::build(netlist, prims)?;
        let nn = graph.names.len();
        let node = |name: &str| graph.index[name];

        // States in primitive order: chamber volumes and compliance pressures, branch flows.
        let mut state_names = Vec::new();
        let mut y0 = Vec::new();
        let mut storages = Vec::new();
        let mut storage_of_node = vec![usize::MAX; nn];
        let mut branches = Vec::new();
        let mut branch_nodes = Vec::new();
        let mut flow_sources = Vec::new();
        let mut pressure_sources = Vec::new();
        for p in prims {
            match &p.kind {
                PrimitiveKind::Compliance { node: n, c, state, p0 } => {
                    storage_of_node[node(n)] = storages.len();
                    storages.push(Storage { state: state_names.len(), law: StorageLaw::Compliance { c: *c } });
                    state_names.push(state.clone());
                    y0.push(*p0);
                }
                PrimitiveKind::Chamber { node: n, elastance, v0, state, volume0 } => {
                    storage_of_node[node(n)] = storages.len();
                    storages.push(Storage { state: state_names.len(), law: StorageLaw::Chamber { elastance: elastance.clone(), v0: *v0 } });
                    state_names.push(state.clone());
                    y0.push(*volume0);
                }
                PrimitiveKind::Flow { from, to, law, states, init } => {
                    branch_nodes.push((node(from), node(to)));
                    branches.push(Branch { state: state_names.len(), law: law.clone() });
                    state_names.extend(states.iter().cloned());
                    y0.extend(init.iter().copied());
                }
                PrimitiveKind::FlowSource { q, .. } => flow_sources.push(q.clone()),
                PrimitiveKind::PressureSource { p, .. } => pressure_sources.push(p.clone()),
                _ => {}
            }
        }
        let (ns, nb, nfs, nps) = (storages.len(), branches.len(), flow_sources.len(), pressure_sources.len());
        let nu = ns + nb + nfs + nps;
        let mut u_state = vec![None; nu];
        for (i, s) in storages.iter().enumerate() {
            u_state[i] = Some(s.state);
        }
        for (i, b) in branches.iter().enumerate() {
            u_state[ns + i] = Some(b.state);
        }

        // Unknowns: algebraic node pressures, then currents through pressure-type sources.
        let mut x_of_node = vec![usize::MAX; nn];
        let mut nx = 0;
        for i in 0..nn {
            if graph.roles[i] == NodeRole::Algebraic {
                x_of_node[i] = nx;
                nx += 1;
            }
        }
        let n_alg = nx;
        let pressure_var = |i: usize| match graph.roles[i] {
            NodeRole::Ground => Var::Zero,
            NodeRole::Storage(_) => Var::U(storage_of_node[i]),
            NodeRole::Algebraic => Var::X(x_of_node[i]),
        };
        let p_lin = |i: usize| Lin::var(pressure_var(i));

        // Flow of each flow-carrying primitive as a linear form, with its end nodes.
        let mut flows: Vec<(usize, usize, Lin)> = Vec::new();
        let mut flow_labels = Vec::new();
        let mut flow_of_prim = vec![usize::MAX; prims.len()];
        let (mut bi, mut fsi, mut psi) = (0, 0, 0);
        let mut constraints: Vec<(usize, usize, usize)> = Vec::new(); // (prim, from, to) of pressure-type sources
        for (k, p) in prims.iter().enumerate() {
            let entry = match &p.kind {
                PrimitiveKind::Resistor { from, to, r } => {
                    let (a, b) = (node(from), node(to));
                    Some((a, b, p_lin(a).add(&p_lin(b), -1.0).0.into_iter().map(|(v, c)| (v, c / r)).collect::<Vec<_>>()))
                }
                PrimitiveKind::Flow { from, to, .. } => {
                    bi += 1;
                    Some((node(from), node(to), vec![(Var::U(ns + bi - 1), 1.0)]))
                }
                PrimitiveKind::FlowSource { from, to, .. } => {
                    fsi += 1;
                    Some((node(from), node(to), vec![(Var::U(ns + nb + fsi - 1), 1.0)]))
                }
                PrimitiveKind::PressureSource { node: n, .. } => {
                    let (a, b) = (node(n), GROUND_INDEX);
                    constraints.push((k, a, b));
                    nx += 1;
                    // Current flows ground -> node through the source.
                    Some((b, a, vec![(Var::X(nx - 1), 1.0)]))
                }
                PrimitiveKind::FlowControlledPressure { from, to, .. } => {
                    let (a, b) = (node(from), node(to));
                    constraints.push((k, a, b));
                    nx += 1;
                    Some((a, b, vec![(Var::X(nx - 1), 1.0)]))
                }
                _ => None,
            };
            if let Some((a, b, lin)) = entry {
                flow_of_prim[k] = flows.len();
                flows.push((a, b, Lin(lin)));
                flow_labels.push(p.label.clone());
            }
        }

        // Flow balance at algebraic nodes, and one equation per pressure-type source.
        let mut rows: Vec<Lin> = vec![Lin::default(); nx];
        for (a, b, lin) in &flows {
            if graph.roles[*b] == NodeRole::Algebraic {
                rows[x_of_node[*b]] = std::mem::take(&mut rows[x_of_node[*b]]).add(lin, 1.0);
            }
            if graph.roles[*a] == NodeRole::Algebraic {
                rows[x_of_node[*a]] = std::mem::take(&mut rows[x_of_node[*a]]).add(lin, -1.0);
            }
        }
        for (j, &(k, a, b)) in constraints.iter().enumerate() {
            let mut lin = p_lin(a).add(&p_lin(b), -1.0);
            match &prims[k].kind {
                PrimitiveKind::PressureSource { .. } => {
                    psi += 1;
                    lin = lin.add(&Lin::var(Var::U(ns + nb + nfs + psi - 1)), -1.0);
                }
                PrimitiveKind::FlowControlledPressure { gain, control, .. } => {
                    let Some(ck) = (0..prims.len()).find(|&q| &prims[q].element == control && flow_of_prim[q] != usize::MAX) else {
                        return Err(Diagnostic::at(
                            &span_of(netlist, &prims[k].element),
                            format!("`{control}` carries no flow that could control `{}`", prims[k].element),
                        )
                        .label("expected an element with a flow: a valve, inertance, resistor or source")
                        .into());
                    };
                    lin = lin.add(&flows[flow_of_prim[ck]].2, -gain);
                }
                _ => unreachable!("only pressure-type sources have constraints"),
            }
            rows[n_alg + j] = lin;
        }

        // A x + G u = 0  =>  x = M u with M = -A^-1 G.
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
        let m = if nx == 0 {
            DMatrix::<f64>::zeros(0, nu)
        } else {
            let lu = a.clone().lu();
            let scale = a.amax().max(f64::MIN_POSITIVE);
            let singular = lu.u().diagonal().iter().any(|d| d.abs() <= 1e-13 * scale);
            match (singular, lu.solve(&(-&g))) {
                (false, Some(m)) => m,
                _ => {
                    return Err(Diagnostic::at(
                        &Span::new(&netlist.file, 0, 0),
                        "the flow-balance equations of this circuit have no unique solution",
                    )
                    .label("a loop of pressure sources, or pressure sources that fight each other")
                    .into())
                }
            }
        };
        // Any linear form as a row over u.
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
        let node_p: Vec<f64> = (1..nn).flat_map(|i| to_u(&p_lin(i))).collect();
        let flow_rows: Vec<Vec<f64>> = flows.iter().map(|(_, _, lin)| to_u(lin)).collect();
        let mut storage_in = vec![0.0; ns * nu];
        for ((a, b, _), row) in flows.iter().zip(&flow_rows) {
            for (end, sign) in [(*b, 1.0), (*a, -1.0)] {
                if let NodeRole::Storage(_) = graph.roles[end] {
                    let s = storage_of_node[end];
                    for (k, v) in row.iter().enumerate() {
                        storage_in[s * nu + k] += sign * v;
                    }
                }
            }
        }
        let branch_dp: Vec<f64> = branch_nodes.iter().flat_map(|&(a, b)| to_u(&p_lin(a).add(&p_lin(b), -1.0))).collect();
        let n = state_names.len();
        let closed = prims.iter().all(|p| match &p.kind {
            PrimitiveKind::Compliance { .. } | PrimitiveKind::Chamber { .. } => true,
            PrimitiveKind::FlowSource { .. } | PrimitiveKind::PressureSource { .. } => false,
            other => !other.nodes().contains(&circuitc_model::GROUND),
        });
        Ok(System {
            closed,
            state_names,
            node_names: graph.names[1..].to_vec(),
            flow_labels,
            y0,
            storages,
            branches,
            flow_sources,
            pressure_sources,
            u_state,
            nu,
            node_p,
            storage_in,
            branch_dp,
            flow_matrix: flow_rows.concat(),
            u: vec![0.0; nu],
            scratch_dy: vec![0.0; n * n],
            scratch_dp: vec![0.0; n],
            elastance_now: vec![1.0; ns],
            elastance_t: f64::NAN,
            du: vec![1.0; nu],
        })
    }

    pub fn len(&self) -> usize {
        self.state_names.len()
    }

    pub fn is_empty(&self) -> bool {
        self.state_names.is_empty()
    }

    /// Fill u from the state and time; returns nothing, u is kept in self.
    fn knowns(&mut self, t: f64, y: &[f64]) {
        // NaN never equals itself, so a fresh system always computes.
        if t != self.elastance_t {
            for (e, s) in self.elastance_now.iter_mut().zip(&self.storages) {
                if let StorageLaw::Chamber { elastance, .. } = &s.law {
                    *e = elastance.elastance(t);
                }
            }
            self.elastance_t = t;
        }
        let ns = self.storages.len();
        for (i, s) in self.storages.iter().enumerate() {
            self.u[i] = match &s.law {
                StorageLaw::Compliance { .. } => y[s.state],
                StorageLaw::Chamber { v0, .. } => self.elastance_now[i] * (y[s.state] - v0),
            };
        }
        for (i, b) in self.branches.iter().enumerate() {
            self.u[ns + i] = y[b.state];
        }
        let off = ns + self.branches.len();
        for (i, f) in self.flow_sources.iter().enumerate() {
            self.u[off + i] = f.eval(t);
        }
        let off = off + self.flow_sources.len();
        for (i, p) in self.pressure_sources.iter().enumerate() {
            self.u[off + i] = p.eval(t);
        }
    }

    /// dy/dt = f(t, y).
    pub fn rhs(&mut self, t: f64, y: &[f64], dy: &mut [f64]) {
        self.knowns(t, y);
        let nu = self.nu;
        for (i, s) in self.storages.iter().enumerate() {
            let inflow = dot(&self.storage_in[i * nu..(i + 1) * nu], &self.u);
            dy[s.state] = match &s.law {
                StorageLaw::Compliance { c } => inflow / c,
                StorageLaw::Chamber { .. } => inflow,
            };
        }
        for (i, b) in self.branches.iter().enumerate() {
            let dp = dot(&self.branch_dp[i * nu..(i + 1) * nu], &self.u);
            let k = b.law.len();
            b.law.rhs(dp, &y[b.state..b.state + k], &mut dy[b.state..b.state + k]);
        }
    }

    /// Exact Jacobian, column-major: jac[i + j n] = d f_i / d y_j. `jac` must be zeroed.
    pub fn jacobian(&mut self, t: f64, y: &[f64], jac: &mut [f64]) {
        let n = self.len();
        self.knowns(t, y);
        let nu = self.nu;
        // d u_k / d y_{u_state[k]}: 1, or E(t) for a chamber pressure (storages come first in u).
        self.du[..self.storages.len()].copy_from_slice(&self.elastance_now);
        let du = &self.du;
        for (i, s) in self.storages.iter().enumerate() {
            let row = &self.storage_in[i * nu..(i + 1) * nu];
            let scale = match &s.law {
                StorageLaw::Compliance { c } => 1.0 / c,
                StorageLaw::Chamber { .. } => 1.0,
            };
            for k in 0..nu {
                if let Some(j) = self.u_state[k] {
                    jac[s.state + j * n] += scale * row[k] * du[k];
                }
            }
        }
        for (i, b) in self.branches.iter().enumerate() {
            let row = &self.branch_dp[i * nu..(i + 1) * nu];
            let dp = dot(row, &self.u);
            let k = b.law.len();
            let (d_dy, d_ddp) = (&mut self.scratch_dy[..k * k], &mut self.scratch_dp[..k]);
            d_dy.fill(0.0);
            d_ddp.fill(0.0);
            b.law.jacobian(dp, &y[b.state..b.state + k], d_dy, d_ddp);
            for r in 0..k {
                for c in 0..k {
                    jac[(b.state + r) + (b.state + c) * n] += d_dy[r * k + c];
                }
                for m in 0..nu {
                    if let Some(j) = self.u_state[m] {
                        jac[(b.state + r) + j * n] += d_ddp[r] * row[m] * du[m];
                    }
                }
            }
        }
    }

    /// Pressures of all nodes (in `node_names` order) at (t, y).
    pub fn node_pressures(&mut self, t: f64, y: &[f64], out: &mut [f64]) {
        self.knowns(t, y);
        let nu = self.nu;
        for (i, o) in out.iter_mut().enumerate() {
            *o = dot(&self.node_p[i * nu..(i + 1) * nu], &self.u);
        }
    }

    /// Flows of every flow-carrying primitive (in `flow_labels` order) at (t, y).
    pub fn flows(&mut self, t: f64, y: &[f64], out: &mut [f64]) {
        self.knowns(t, y);
        let nu = self.nu;
        for (i, o) in out.iter_mut().enumerate() {
            *o = dot(&self.flow_matrix[i * nu..(i + 1) * nu], &self.u);
        }
    }

    /// Blood volume held in storage elements: chamber volumes plus C P of each compliance.
    pub fn stored_volume(&self, y: &[f64]) -> f64 {
        self.storages
            .iter()
            .map(|s| match &s.law {
                StorageLaw::Compliance { c } => c * y[s.state],
                StorageLaw::Chamber { .. } => y[s.state],
            })
            .sum()
    }

    /// Scale a state's storage states so it holds `volume` in storage (chamber volumes and
    /// C P of compliances scale together).
    pub fn with_stored_volume(&self, y: &[f64], volume: f64) -> Vec<f64> {
        let k = volume / self.stored_volume(y);
        let mut out = y.to_vec();
        if k.is_finite() && k > 0.0 {
            for s in &self.storages {
                out[s.state] *= k;
            }
        }
        out
    }

    /// Indices of the storage states (volumes and compliance pressures): the slow states
    /// that carry a circuit's memory from one cycle to the next.
    pub fn storage_states(&self) -> Vec<usize> {
        self.storages.iter().map(|s| s.state).collect()
    }

    pub fn state_index(&self, name: &str) -> Option<usize> {
        self.state_names.iter().position(|s| s == name)
    }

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
        System::rhs(self, t, y, ydot);
        Ok(())
    }
    fn jacobian(&mut self, t: f64, y: &[f64], jac: &mut [f64]) -> Result<(), ()> {
        System::jacobian(self, t, y, jac);
        Ok(())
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
