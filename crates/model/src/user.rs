//! User-defined element kinds: the `kinds:` section of a circuit file (the `kind` statement
//! of a `.cir` file), read into [`ElementKind`]s that elements use like built-in kinds.
//!
//! ```yaml
//! kinds:
//!   mynard:
//!     description: Mynard valve written as a user kind
//!     terminals: [from, to]
//!     parameters:
//!       leff: {unit: cm, min: 0}
//!       Aann: {unit: cm^2, above: 0}
//!       Kvo: 1/(mmHg*s)                  # a unit alone: required, any value
//!       Kvc: 1/(mmHg*s)
//!       Mst: {default: 1, above: 0, max: 1}
//!       Mrg: {default: 1e-6, above: 0, max: 1}
//!       rho: {unit: g/cm^3, default: 1.06 g/cm^3, above: 0}
//!     states:
//!       q: {unit: ml/s, doc: flow from -> to}
//!       xi: {init: 0}
//!     let:                                # local definitions, in order
//!       Amax: Mst*Aann
//!       Amin: Mrg*Aann
//!       A: max(Amin, (Amax - Amin)*xi + Amin)
//!     flow: q
//!     derivatives:
//!       q: A*dP/(rho*leff) - q*abs(q)/(2*leff*A)
//!       xi: (1 - xi)*Kvo*max(dP, 0) + xi*Kvc*(dP - max(dP, 0))
//! elements:
//!   MV: {kind: mynard, from: la, to: lv, leff: 1.25 cm, Aann: 5 cm^2, Kvo: 399.9, Kvc: 533.3}
//! ```
//!
//! - `terminals`: one node (`[node]`: a branch from it to ground) or two (`[from, to]`).
//! - `parameters`: each a unit (`cm^2`; `1` or nothing for a dimensionless one) or a mapping
//!   with `unit`, `default` (an expression over global parameters; without one the parameter
//!   is required), bounds `min`/`max` (inclusive) and `above`/`below` (exclusive), and `doc`.
//! - `states`: each a unit or a mapping with `unit`, `init` (the default initial value, 0
//!   unless given) and `doc`; elements set initial values with `init: {q: 5 ml/s}`.
//! - `let`: local definitions, each usable by later ones and by the laws.
//! - `flow`: the branch's flow from the first terminal to the second; `derivatives`: d/dt of
//!   every state. Laws see the parameters, the states, the definitions, time `t` (in s: a
//!   time-varying resistance `R0*(1 + a*sin(2*pi*t/T))`, a prescribed valve opening) and `dP`,
//!   the pressure of the first terminal minus that of the second (of ground for one terminal).
//! - `conductance` (stateless kinds only): a representative conductance dq/ddP > 0 over the
//!   parameters, which the compiler folds into the linear network (default: dq/ddP at dP = 0
//!   and t = 0).
//!
//! Every expression is dimension-checked against the declared units (a flow in ml/s, d/dt of a
//! state in its unit per second). The laws compile into a [`Function`] whose derivatives are
//! exact (dual numbers), so the compiled system's Jacobian is exact as for built-in kinds.
//!
//! What the compiler's branches support decides what a kind may be, and the rest is refused
//! with an error at the offending text rather than guessed:
//! - a kind with states must have one of them as its flow (`flow: q`): it becomes a branch
//!   whose flow is a state ([`PrimitiveKind::Flow`]), its laws functions of dP, its states and t;
//! - a kind without states must have a flow that depends on dP: a nonlinear resistor
//!   ([`PrimitiveKind::NonlinearResistor`]), whose law must be continuous and nondecreasing
//!   in dP;
//! - not yet supported: a flow that is a function of states, a prescribed flow (no dP), laws
//!   that depend on one terminal's pressure alone (`P_from`), more than two terminals,
//!   algebraic unknowns.
//!
//! Kinds are interned: the first definition of a given text (name and body, wherever it is
//! written) is leaked once as a `&'static ElementKind` and every later netlist with the same
//! definition shares it, so netlist elements keep a plain `&'static ElementKind` like
//! built-ins and resolving a netlist (thousands of times in a batch study) never allocates
//! kinds. Memory grows only with the number of distinct definitions a process reads.

use crate::netlist::expr_diagnostic;
use crate::primitive::{FlowLaw, Primitive, PrimitiveKind, ResistiveLaw};
use crate::registry::{self, Constraint, ElementKind, Expansion, ParamSpec, StateSpec};
use circuitc_expr::{Dim, Expr, Function, FunctionBuilder, MAX_VARIABLES};
use circuitc_syntax::circuit::{check_unique_keys, expect_list, expect_map, expect_scalar};
use circuitc_syntax::{Diagnostic, Spanned, Tree};
use std::collections::HashMap;
use std::sync::{Arc, Mutex, OnceLock};

/// Keys of a kind definition.
const KEYS: &[&str] = &["description", "terminals", "parameters", "states", "let", "flow", "derivatives", "conductance"];

/// What the compiler makes of a user kind, with its compiled laws.
#[derive(Debug)]
pub struct UserKind {
    shape: Shape,
    /// Whether a law reads time `t`: then `t` is the last variable (its derivative unused), so
    /// kinds without it pay nothing for it.
    time: bool,
    /// Inputs: variables `[dP, states in law order]` (and `t` last if `time`), parameters in
    /// declaration order.
    /// Outputs: for a flow branch, d/dt of the states in law order; for a resistor, the flow
    /// and then, if given, the conductance.
    function: Function,
    /// Per parameter: (lower, inclusive), (upper, inclusive), if bounded.
    bounds: Vec<Bounds>,
}

#[derive(Debug)]
enum Shape {
    /// The flow is a state; `order[i]` is the declared index of the law's i-th state (the
    /// flow state first).
    Flow { order: Vec<usize> },
    /// No states: q = flow(dP); `conductance`: whether output 1 is the reference conductance.
    Resistive { conductance: bool },
}

impl UserKind {
    /// Check a parameter value against the kind's declared bounds; the error says what was
    /// expected.
    pub fn check_param(&self, i: usize, v: f64) -> Result<(), String> {
        check_bounds(self.bounds[i], v)
    }

    /// Checks on an element's values that need the laws: a stateless kind's reference
    /// conductance must be finite and positive.
    pub fn check_values(&self, values: &[f64]) -> Result<(), String> {
        if let Shape::Resistive { .. } = self.shape {
            let g = self.reference_conductance(values);
            if !(g.is_finite() && g > 0.0) {
                return Err(format!(
                    "its reference conductance is {g}, not a positive number: give the kind a `conductance:` \
                     (a typical dq/ddP over its parameters), or check that the flow increases with dP at dP = 0"
                ));
            }
        }
        Ok(())
    }

    fn reference_conductance(&self, values: &[f64]) -> f64 {
        let Shape::Resistive { conductance } = self.shape else { return f64::NAN };
        let n = self.function.outputs();
        let v = self.function.variables();
        let (mut out, mut jac) = ([0.0; 2], [0.0; 4]);
        // At dP = 0 and, for a law of time, t = 0.
        self.function.eval_gradient(values, &[0.0, 0.0][..v], &mut out[..n], &mut jac[..n * v]);
        if conductance {
            out[1]
        } else {
            jac[0]
        }
    }
}

type Bounds = (Option<(f64, bool)>, Option<(f64, bool)>);

fn check_bounds((lo, hi): Bounds, v: f64) -> Result<(), String> {
    let ok_lo = lo.is_none_or(|(b, incl)| if incl { v >= b } else { v > b });
    let ok_hi = hi.is_none_or(|(b, incl)| if incl { v <= b } else { v < b });
    if ok_lo && ok_hi && v.is_finite() {
        return Ok(());
    }
    let mut parts = Vec::new();
    if let Some((b, incl)) = lo {
        parts.push(format!("{} {b}", if incl { ">=" } else { ">" }));
    }
    if let Some((b, incl)) = hi {
        parts.push(format!("{} {b}", if incl { "<=" } else { "<" }));
    }
    Err(if parts.is_empty() { "a finite number".to_string() } else { format!("a value {}", parts.join(" and ")) })
}

/// A flow branch's law: the kind's function with one element's parameter values.
#[derive(Debug)]
struct UserFlow {
    kind: &'static UserKind,
    params: Vec<f64>,
    len: usize,
}

impl FlowLaw for UserFlow {
    fn len(&self) -> usize {
        self.len
    }

    fn rhs(&self, t: f64, dp: f64, y: &[f64], dy: &mut [f64]) {
        let mut vars = [0.0; MAX_VARIABLES];
        vars[0] = dp;
        vars[1..=self.len].copy_from_slice(y);
        if self.kind.time {
            vars[self.len + 1] = t;
        }
        let v = self.kind.function.variables();
        self.kind.function.eval(&self.params, &vars[..v], dy);
    }

    fn jacobian(&self, t: f64, dp: f64, y: &[f64], d_dy: &mut [f64], d_ddp: &mut [f64]) {
        let n = self.len;
        let mut vars = [0.0; MAX_VARIABLES];
        vars[0] = dp;
        vars[1..=n].copy_from_slice(y);
        if self.kind.time {
            vars[n + 1] = t;
        }
        let v = self.kind.function.variables();
        let mut out = [0.0; MAX_VARIABLES];
        let mut jac = [0.0; MAX_VARIABLES * MAX_VARIABLES];
        self.kind.function.eval_gradient(&self.params, &vars[..v], &mut out[..n], &mut jac[..n * v]);
        for i in 0..n {
            let row = &jac[i * v..(i + 1) * v];
            d_ddp[i] = row[0];
            d_dy[i * n..(i + 1) * n].copy_from_slice(&row[1..=n]);
        }
    }
}

/// A stateless branch's law.
#[derive(Debug)]
struct UserResistor {
    kind: &'static UserKind,
    params: Vec<f64>,
    conductance: f64,
}

impl ResistiveLaw for UserResistor {
    fn flow(&self, t: f64, dp: f64) -> (f64, f64) {
        let n = self.kind.function.outputs();
        let v = self.kind.function.variables();
        let (mut out, mut jac) = ([0.0; 2], [0.0; 4]);
        self.kind.function.eval_gradient(&self.params, &[dp, t][..v], &mut out[..n], &mut jac[..n * v]);
        (out[0], jac[0])
    }
    fn reference_conductance(&self) -> f64 {
        self.conductance
    }
}

fn expand(e: &Expansion) -> Vec<Primitive> {
    let user = e.kind.user.expect("a user kind's expansion is only set for user kinds");
    let (from, to) = (e.port(0), if e.nodes.len() > 1 { e.port(1) } else { crate::GROUND.to_string() });
    let params = e.values.to_vec();
    match &user.shape {
        Shape::Flow { order } => {
            let states = order.iter().map(|&i| e.label(e.kind.states[i].name)).collect();
            let init = order.iter().map(|&i| e.init[i]).collect();
            let law = UserFlow { kind: user, params, len: order.len() };
            e.single(PrimitiveKind::Flow { from, to, law: Arc::new(law), states, init })
        }
        Shape::Resistive { .. } => {
            let conductance = user.reference_conductance(&params);
            let law = UserResistor { kind: user, params, conductance };
            e.single(PrimitiveKind::NonlinearResistor { from, to, law: Arc::new(law) })
        }
    }
}

/// The interned kinds, by the canonical text of their definitions.
fn interned() -> &'static Mutex<HashMap<String, &'static ElementKind>> {
    static KINDS: OnceLock<Mutex<HashMap<String, &'static ElementKind>>> = OnceLock::new();
    KINDS.get_or_init(Default::default)
}

/// The definition as text without spans: equal texts define the same kind.
fn canonical(name: &str, body: &Tree) -> String {
    fn write(t: &Tree, out: &mut String) {
        match t {
            Tree::Null => out.push('~'),
            Tree::Scalar(s) => {
                out.push_str(&format!("{}:{s}", s.len()));
            }
            Tree::List(items) => {
                out.push('[');
                for i in items {
                    write(&i.value, out);
                    out.push(',');
                }
                out.push(']');
            }
            Tree::Map(entries) => {
                out.push('{');
                for (k, v) in entries {
                    out.push_str(&format!("{}:{}=", k.value.len(), k.value));
                    write(&v.value, out);
                    out.push(',');
                }
                out.push('}');
            }
        }
    }
    let mut out = format!("{}:{name}=", name.len());
    write(body, &mut out);
    out
}

fn leak(s: &str) -> &'static str {
    Box::leak(s.to_string().into_boxed_str())
}

/// Read every `kinds:` entry; every problem found is reported.
pub fn kinds_from_ast(kinds: &[(Spanned<String>, Spanned<Tree>)]) -> Result<HashMap<String, &'static ElementKind>, Vec<Diagnostic>> {
    let mut out = HashMap::new();
    let mut errors = Vec::new();
    for (name, body) in kinds {
        match kind_from_tree(name, body) {
            Ok(k) => {
                out.insert(name.value.clone(), k);
            }
            Err(mut d) => errors.append(&mut d),
        }
    }
    if errors.is_empty() {
        Ok(out)
    } else {
        Err(errors)
    }
}

/// A parameter or state as declared.
struct Decl {
    name: Spanned<String>,
    dim: Dim,
    default: Option<Spanned<String>>,
    doc: String,
    bounds: Bounds,
    init: f64,
}

fn kind_from_tree(name: &Spanned<String>, body: &Spanned<Tree>) -> Result<&'static ElementKind, Vec<Diagnostic>> {
    let one = |d: Diagnostic| vec![d];
    check_name(name, "element kind").map_err(one)?;
    if registry::lookup(&name.value).is_some() {
        return Err(one(Diagnostic::at(&name.span, format!("`{}` is a built-in element kind", name.value))
            .label("expected a new name for a user-defined kind")));
    }
    let entries =
        expect_map(body, &format!("kind `{}`", name.value), "a mapping with `terminals`, `parameters`, `states`, `flow`").map_err(one)?;
    check_unique_keys(entries, "key").map_err(one)?;
    let get = |key: &str| entries.iter().find(|(k, _)| k.value == key).map(|(_, v)| v);
    let mut errors = Vec::new();
    for (k, _) in entries {
        if !KEYS.contains(&k.value.as_str()) {
            errors.push(
                Diagnostic::at(&k.span, format!("a kind definition has no key `{}`", k.value))
                    .label(format!("expected one of: {}", KEYS.join(", ")))
                    .suggest(&k.value, KEYS.iter().copied()),
            );
        }
    }
    let description = match get("description") {
        Some(v) => expect_scalar(v, "`description`").map(|d| d.value).map_err(one)?,
        None => format!("user-defined kind `{}`", name.value),
    };

    // Terminals.
    let Some(terminals_tree) = get("terminals") else {
        return Err(one(Diagnostic::at(&name.span, format!("kind `{}` has no `terminals`", name.value))
            .label("expected `terminals: [from, to]` (or `[node]` for a branch to ground)")));
    };
    let terminals: Vec<Spanned<String>> = expect_list(terminals_tree, "`terminals`")
        .and_then(|l| l.iter().map(|t| expect_scalar(t, "a terminal name")).collect())
        .map_err(one)?;
    if terminals.is_empty() || terminals.len() > 2 {
        return Err(one(Diagnostic::at(&terminals_tree.span, format!("kind `{}` has {} terminals", name.value, terminals.len())).label(
            "expected one terminal (a branch to ground) or two (a branch from the first to the second); more are not supported yet",
        )));
    }
    for t in &terminals {
        check_name(t, "terminal").map_err(one)?;
    }
    circuitc_syntax::circuit::check_unique_names(terminals.iter(), "terminal").map_err(one)?;

    // Parameters and states.
    let params = decls(get("parameters"), "parameter", &terminals, &mut errors);
    let states = decls(get("states"), "state", &terminals, &mut errors);
    for s in &states {
        if let Some(p) = params.iter().find(|p| p.name.value == s.name.value) {
            errors.push(
                Diagnostic::at(&s.name.span, format!("`{}` is both a parameter and a state", s.name.value))
                    .related(&p.name.span, "the parameter"),
            );
        }
    }
    let time = uses_time(entries);
    if states.len() + 1 + usize::from(time) > MAX_VARIABLES {
        errors.push(Diagnostic::at(&name.span, format!("kind `{}` has {} states", name.value, states.len())).label(format!(
            "at most {} states are supported ({} with laws of time `t`)",
            MAX_VARIABLES - 1,
            MAX_VARIABLES - 2
        )));
    }
    if !errors.is_empty() {
        return Err(errors);
    }

    let Some(flow_tree) = get("flow") else {
        return Err(one(Diagnostic::at(&name.span, format!("kind `{}` has no `flow`", name.value))
            .label("expected `flow: <expression>`: the flow from the first terminal to the second")));
    };
    let flow = expect_scalar(flow_tree, "`flow`").map_err(one)?;
    let flow_expr = parse_law(&flow, &terminals).map_err(one)?;

    // The shape: a flow that is a state, or a stateless resistor.
    let flow_state = states.iter().position(|s| flow_expr.to_string() == s.name.value);
    let order: Vec<usize> = match flow_state {
        Some(f) => std::iter::once(f).chain((0..states.len()).filter(|&i| i != f)).collect(),
        None if !states.is_empty() => {
            return Err(one(Diagnostic::at(&flow.span, format!("the flow of kind `{}` is not one of its states", name.value)).label(
                format!(
                    "expected the name of the state that is the flow (one of: {}); a flow computed from states is not supported yet",
                    states.iter().map(|s| s.name.value.as_str()).collect::<Vec<_>>().join(", ")
                ),
            )))
        }
        None => Vec::new(),
    };

    let mut b = FunctionBuilder::new();
    b.variable("dP", Some(Dim::PRESSURE)).expect("the first variable");
    for &i in &order {
        b.variable(&states[i].name.value, Some(states[i].dim)).expect("names were checked");
    }
    let t_var = time.then(|| b.variable("t", Some(Dim::TIME)).expect("`t` is reserved and the count was checked"));
    for p in &params {
        b.parameter(&p.name.value, Some(p.dim)).expect("names were checked");
    }
    let locals = match get("let") {
        Some(t) => expect_map(t, "`let`", "a mapping of names to expressions").map_err(one)?.to_vec(),
        None => Vec::new(),
    };
    for (k, v) in &locals {
        check_name(k, "definition").map_err(one)?;
        if b.is_defined(&k.value) || reserved(&k.value, &terminals) {
            return Err(one(Diagnostic::at(&k.span, format!("`{}` is already defined", k.value))
                .label("expected a name that is not a parameter, a state, `dP` or an earlier definition")));
        }
        let text = expect_scalar(v, &format!("definition `{}`", k.value)).map_err(one)?;
        let e = parse_law(&text, &terminals).map_err(one)?;
        b.define(&k.value, &e).map_err(|err| one(expr_diagnostic(&text.span, &err)))?;
    }

    let state_names: Vec<&str> = states.iter().map(|s| s.name.value.as_str()).collect();
    let conductance = match &order[..] {
        [] => {
            let d = b.output(&flow_expr).map_err(|err| one(expr_diagnostic(&flow.span, &err)))?;
            expect_dim(&flow, d, Dim::FLOW, "the flow").map_err(one)?;
            if !b.depends_on(0, 0) {
                return Err(one(Diagnostic::at(
                    &flow.span,
                    format!("the flow of kind `{}` does not depend on the pressure drop `dP`", name.value),
                )
                .label("expected a law q(dP); a prescribed flow is not supported in a user kind yet (use a flow_source)")));
            }
            if get("derivatives").is_some_and(|t| !matches!(&t.value, Tree::Map(m) if m.is_empty()) && !matches!(t.value, Tree::Null)) {
                let t = get("derivatives").expect("checked");
                return Err(one(Diagnostic::at(&t.span, "a kind without states has no derivatives").label("expected no `derivatives`")));
            }
            match get("conductance") {
                Some(t) => {
                    let text = expect_scalar(t, "`conductance`").map_err(one)?;
                    let e = parse_law(&text, &terminals).map_err(one)?;
                    let d = b.output(&e).map_err(|err| one(expr_diagnostic(&text.span, &err)))?;
                    expect_dim(&text, d, Dim::FLOW.checked_div(Dim::PRESSURE).expect("small"), "the conductance").map_err(one)?;
                    if b.depends_on(1, 0) || t_var.is_some_and(|v| b.depends_on(1, v)) {
                        return Err(one(Diagnostic::at(&text.span, "the conductance depends on `dP` or `t`")
                            .label("expected an expression over the parameters only")));
                    }
                    true
                }
                None => false,
            }
        }
        _ => {
            if let Some(t) = get("conductance") {
                return Err(one(Diagnostic::at(&t.span, "a kind whose flow is a state has no reference conductance")
                    .label("`conductance` belongs to stateless kinds; remove it")));
            }
            let Some(dt) = get("derivatives") else {
                return Err(one(Diagnostic::at(&name.span, format!("kind `{}` has states but no `derivatives`", name.value))
                    .label(format!("expected `derivatives: {{{}: ...}}`", state_names.join(": ..., ")))));
            };
            let derivs = expect_map(dt, "`derivatives`", "a mapping of state names to expressions").map_err(one)?;
            check_unique_keys(derivs, "derivative").map_err(one)?;
            for (k, _) in derivs {
                if !state_names.contains(&k.value.as_str()) {
                    errors.push(
                        Diagnostic::at(&k.span, format!("`{}` is not a state of kind `{}`", k.value, name.value))
                            .label(format!("expected one of: {}", state_names.join(", ")))
                            .suggest(&k.value, state_names.iter().copied()),
                    );
                }
            }
            for &i in &order {
                let s = &states[i];
                let Some((_, v)) = derivs.iter().find(|(k, _)| k.value == s.name.value) else {
                    errors.push(
                        Diagnostic::at(&dt.span, format!("state `{}` has no derivative", s.name.value))
                            .label(format!("expected `{}: <d{}/dt>`", s.name.value, s.name.value)),
                    );
                    continue;
                };
                let text = match expect_scalar(v, &format!("the derivative of `{}`", s.name.value)) {
                    Ok(t) => t,
                    Err(d) => {
                        errors.push(d);
                        continue;
                    }
                };
                let result = parse_law(&text, &terminals).and_then(|e| {
                    let d = b.output(&e).map_err(|err| expr_diagnostic(&text.span, &err))?;
                    expect_dim(&text, d, s.dim.checked_div(Dim::TIME).expect("small"), &format!("d{}/dt", s.name.value))
                });
                if let Err(d) = result {
                    errors.push(d);
                }
            }
            false
        }
    };
    if !errors.is_empty() {
        return Err(errors);
    }
    let function = b.finish();

    // Intern before leaking anything: an equal definition was built before.
    let key = canonical(&name.value, &body.value);
    let mut table = interned().lock().unwrap_or_else(|e| e.into_inner());
    if let Some(k) = table.get(&key) {
        return Ok(k);
    }
    let shape = if order.is_empty() { Shape::Resistive { conductance } } else { Shape::Flow { order: order.clone() } };
    let user: &'static UserKind =
        Box::leak(Box::new(UserKind { shape, time, function, bounds: params.iter().map(|p| p.bounds).collect() }));
    let mut equations =
        vec![format!("q = {flow_expr}   (dP = P_{} - P_{})", terminals[0].value, terminals.get(1).map_or("ground", |t| &t.value))];
    for (k, v) in &locals {
        if let Tree::Scalar(s) = &v.value {
            equations.insert(equations.len() - 1, format!("{} = {s}", k.value));
        }
    }
    if let Some(Tree::Map(derivs)) = get("derivatives").map(|t| &t.value) {
        for (k, v) in derivs {
            if let Tree::Scalar(s) = &v.value {
                equations.push(format!("d{}/dt = {s}", k.value));
            }
        }
    }
    let ports: Vec<&'static str> = terminals.iter().map(|t| leak(&t.value)).collect();
    let param_specs: Vec<ParamSpec> = params
        .iter()
        .map(|p| ParamSpec {
            name: leak(&p.name.value),
            dim: p.dim,
            default: p.default.as_ref().map(|d| leak(&d.value)),
            constraint: Constraint::Any,
            time_varying: false,
            doc: leak(&p.doc),
        })
        .collect();
    let state_specs: Vec<StateSpec> =
        states.iter().map(|s| StateSpec { name: leak(&s.name.value), dim: s.dim, default_init: s.init, doc: leak(&s.doc) }).collect();
    let kind: &'static ElementKind = Box::leak(Box::new(ElementKind {
        name: leak(&name.value),
        summary: leak(&description),
        equations: leak(&equations.join("\n")),
        ports: Box::leak(ports.into_boxed_slice()),
        params: Box::leak(param_specs.into_boxed_slice()),
        states: Box::leak(state_specs.into_boxed_slice()),
        references: &[],
        optional_ports: &[],
        expand,
        merge_parallel: None,
        user: Some(user),
    }));
    table.insert(key, kind);
    Ok(kind)
}

/// Names a law reads that are not variables: `dP` and the terminal pressures.
fn reserved(name: &str, terminals: &[Spanned<String>]) -> bool {
    name == "dP" || name == "t" || name == "pi" || terminals.iter().any(|t| name == format!("P_{}", t.value))
}

fn check_name(name: &Spanned<String>, what: &str) -> Result<(), Diagnostic> {
    let ok = name.value.chars().next().is_some_and(|c| c.is_ascii_alphabetic() || c == '_')
        && name.value.chars().all(|c| c.is_ascii_alphanumeric() || c == '_');
    if !ok {
        return Err(Diagnostic::at(&name.span, format!("`{}` is not a valid {what} name", name.value))
            .label("expected letters, digits and `_`, starting with a letter"));
    }
    if circuitc_expr::find_unit(&name.value).is_some() && what != "element kind" && what != "terminal" {
        return Err(Diagnostic::at(&name.span, format!("`{}` is a unit name and cannot name a {what}", name.value))
            .label("expected a name that is not a unit (units: s ms min cm mm m ml mL l L g kg dyn N Pa kPa mmHg cmH2O Hz)"));
    }
    Ok(())
}

/// Parse a law and refuse what the compiler cannot do yet, at the offending name.
fn parse_law(text: &Spanned<String>, terminals: &[Spanned<String>]) -> Result<Expr, Diagnostic> {
    let e = circuitc_expr::parse(&text.value).map_err(|err| expr_diagnostic(&text.span, &err))?;
    for (n, span) in e.names() {
        if terminals.iter().any(|t| n == format!("P_{}", t.value)) {
            return Err(Diagnostic::at(&text.span.sub(span.start, span.end), format!("`{n}` alone is not supported in a law yet"))
                .label("terminal pressures enter a law only through the drop `dP` (the compiler's branches see only the drop)"));
        }
    }
    Ok(e)
}

/// Whether any law of a definition (`let`, `flow`, `derivatives`, `conductance`) reads time
/// `t`. Texts that do not parse are reported where they are compiled.
fn uses_time(entries: &[(Spanned<String>, Spanned<Tree>)]) -> bool {
    let uses = |t: &Tree| matches!(t, Tree::Scalar(s) if circuitc_expr::parse(s).is_ok_and(|e| e.uses_time()));
    entries.iter().any(|(k, v)| match (k.value.as_str(), &v.value) {
        ("flow" | "conductance", t) => uses(t),
        ("let" | "derivatives", Tree::Map(m)) => m.iter().any(|(_, x)| uses(&x.value)),
        _ => false,
    })
}

fn expect_dim(text: &Spanned<String>, found: Option<Dim>, expected: Dim, what: &str) -> Result<(), Diagnostic> {
    match found {
        Some(d) if d != expected => Err(Diagnostic::at(&text.span, format!("{what} has the wrong unit: this is {d}, not {expected}"))
            .label(format!("expected {} in {expected}", expected.name().unwrap_or("a value")))),
        _ => Ok(()),
    }
}

/// A unit text (`cm^2`, `1/(mmHg*s)`, `1` or nothing) as a dimension.
fn unit_dim(text: &Spanned<String>) -> Result<Dim, Diagnostic> {
    let t = text.value.trim();
    if t.is_empty() || t == "1" {
        return Ok(Dim::DIMENSIONLESS);
    }
    circuitc_expr::unit_factor(t)
        .map(|(_, d)| d)
        .map_err(|e| expr_diagnostic(&text.span, &e.offset(text.value.len() - text.value.trim_start().len())))
}

/// A constant expression with the declared dimension (a bound, an initial value).
fn constant(text: &Spanned<String>, dim: Dim, what: &str) -> Result<f64, Diagnostic> {
    let e = circuitc_expr::parse(&text.value).map_err(|err| expr_diagnostic(&text.span, &err))?;
    let q = e.eval(&mut |_| None).map_err(|err| {
        let d = expr_diagnostic(&text.span, &err);
        if err.kind == circuitc_expr::ErrorKind::UnknownName {
            d.label(format!("expected a constant for {what}"))
        } else {
            d
        }
    })?;
    expect_dim(text, q.dim, dim, what)?;
    Ok(q.value)
}

/// The `parameters:` or `states:` declarations.
fn decls(tree: Option<&Spanned<Tree>>, what: &str, terminals: &[Spanned<String>], errors: &mut Vec<Diagnostic>) -> Vec<Decl> {
    let Some(tree) = tree else { return Vec::new() };
    let entries = match expect_map(tree, &format!("`{what}s`"), &format!("a mapping of {what} names to units or settings")) {
        Ok(e) => e,
        Err(d) => {
            errors.push(d);
            return Vec::new();
        }
    };
    if let Err(d) = check_unique_keys(entries, what) {
        errors.push(d);
        return Vec::new();
    }
    let keys: &[&str] =
        if what == "state" { &["unit", "init", "doc"] } else { &["unit", "default", "min", "max", "above", "below", "doc"] };
    let mut out = Vec::new();
    for (name, spec) in entries {
        let result = (|| -> Result<Decl, Diagnostic> {
            check_name(name, what)?;
            if reserved(&name.value, terminals) || terminals.iter().any(|t| t.value == name.value) || name.value == "init" {
                return Err(Diagnostic::at(&name.span, format!("`{}` cannot name a {what}", name.value))
                    .label("`dP`, `t`, `pi`, `init`, the terminals and their pressures `P_<terminal>` are reserved"));
            }
            let mut decl =
                Decl { name: name.clone(), dim: Dim::DIMENSIONLESS, default: None, doc: String::new(), bounds: (None, None), init: 0.0 };
            let fields: Vec<(Spanned<String>, Spanned<String>)> = match &spec.value {
                Tree::Scalar(_) => vec![(Spanned::new("unit".to_string(), spec.span.clone()), expect_scalar(spec, "a unit")?)],
                Tree::Null => Vec::new(),
                Tree::Map(m) => {
                    check_unique_keys(m, "setting")?;
                    m.iter()
                        .map(|(k, v)| Ok((k.clone(), expect_scalar(v, &format!("`{}`", k.value))?)))
                        .collect::<Result<_, Diagnostic>>()?
                }
                Tree::List(_) => {
                    return Err(Diagnostic::at(&spec.span, format!("{what} `{}` is a list", name.value))
                        .label(format!("expected a unit or a mapping with {}", keys.join(", "))))
                }
            };
            if let Some((_, u)) = fields.iter().find(|(k, _)| k.value == "unit") {
                decl.dim = unit_dim(u)?;
            }
            for (k, v) in &fields {
                let what_val = format!("{} of `{}`", k.value, name.value);
                match k.value.as_str() {
                    "unit" => {}
                    "doc" => decl.doc = v.value.clone(),
                    "init" if what == "state" => decl.init = constant(v, decl.dim, &what_val)?,
                    "default" if what == "parameter" => {
                        let e = circuitc_expr::parse(&v.value).map_err(|err| expr_diagnostic(&v.span, &err))?;
                        if e.names().is_empty() {
                            // A constant default is checked here; one over global parameters
                            // when an element uses it.
                            constant(v, decl.dim, &what_val)?;
                        }
                        decl.default = Some(v.clone());
                    }
                    "min" | "max" | "above" | "below" if what == "parameter" => {
                        let b = constant(v, decl.dim, &what_val)?;
                        let incl = matches!(k.value.as_str(), "min" | "max");
                        let slot = if matches!(k.value.as_str(), "min" | "above") { &mut decl.bounds.0 } else { &mut decl.bounds.1 };
                        if slot.is_some() {
                            return Err(Diagnostic::at(&k.span, format!("`{}` has two lower or two upper bounds", name.value))
                                .label("expected one of `min`/`above` and one of `max`/`below`"));
                        }
                        *slot = Some((b, incl));
                    }
                    other => {
                        return Err(Diagnostic::at(&k.span, format!("a {what} has no setting `{other}`"))
                            .label(format!("expected one of: {}", keys.join(", ")))
                            .suggest(other, keys.iter().copied()))
                    }
                }
            }
            if what == "parameter" {
                if let Some(d) = &decl.default {
                    if let Ok(v) = constant(d, decl.dim, "the default") {
                        check_bounds(decl.bounds, v).map_err(|expected| {
                            Diagnostic::at(&d.span, format!("the default of `{}` is outside its bounds", name.value))
                                .label(format!("expected {expected}"))
                        })?;
                    }
                }
            }
            Ok(decl)
        })();
        match result {
            Ok(d) => out.push(d),
            Err(d) => errors.push(d),
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use circuitc_syntax::Span;

    #[test]
    fn canonical_text_tells_definitions_apart() {
        let f = circuitc_syntax::SourceFile::new("<t>", "");
        let sp = Span::new(&f, 0, 0);
        let s = |t: &str| Spanned::new(Tree::Scalar(t.to_string()), sp.clone());
        let k = |t: &str| Spanned::new(t.to_string(), sp.clone());
        let a = Tree::Map(vec![(k("flow"), s("dP/R"))]);
        let b = Tree::Map(vec![(k("flow"), s("dP/R "))]);
        assert_ne!(canonical("x", &a), canonical("x", &b));
        assert_ne!(canonical("x", &a), canonical("y", &a));
        assert_eq!(canonical("x", &a), canonical("x", &a.clone()));
    }
}
