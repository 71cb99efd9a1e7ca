//! The netlist: a circuit's named nodes and typed elements, with every value still an
//! expression so that `--set`, sweeps and samples can change a global parameter and have
//! everything that depends on it follow. [`Netlist::resolve`] turns it into numbers in
//! internal units (mmHg, ml, s) and expands the elements into primitives.

use crate::primitive::{Primitive, PrimitiveKind, GROUND};
use crate::registry::{self, Constraint, ElementKind, Expansion};
use crate::roles::{self, ElementShape, Role, Roles};
use crate::transform::Transform;
use circuitc_expr::{Dim, Expr, ExprError, Quantity, TimeFn};
use circuitc_syntax::{CircuitAst, Diagnostic, Diagnostics, ElementAst, SourceFile, Span, Spanned, Tree};
use std::collections::HashMap;
use std::sync::Arc;

/// Hostile-input limit on the number of elements in one circuit.
pub const MAX_ELEMENTS: usize = 100_000;

/// A value as the netlist holds it: an expression from a file or the command line, or a
/// number set by a study (already in internal units).
#[derive(Clone, Debug)]
pub enum Value {
    /// An expression as written, evaluated against the global parameters on resolution.
    Expr(Expr),
    /// A number in the parameter's internal unit.
    Number(f64),
}

/// A value and where it was written.
#[derive(Clone, Debug)]
pub struct Setting {
    /// The value.
    pub value: Value,
    /// Where the value was written (an expression's first byte is at `span.start`).
    pub span: Span,
}

impl Setting {
    fn from_text(text: &Spanned<String>) -> Result<Setting, Diagnostic> {
        let expr = circuitc_expr::parse(&text.value).map_err(|e| expr_diagnostic(&text.span, &e))?;
        Ok(Setting { value: Value::Expr(expr), span: text.span.clone() })
    }
}

/// A global parameter (`parameters:`).
#[derive(Clone, Debug)]
pub struct Global {
    /// Its name, where it was declared.
    pub name: Spanned<String>,
    /// Its value.
    pub setting: Setting,
    /// The dimension of the value the circuit file gives it (`None`: a bare number there, or a
    /// value that does not evaluate). A bare number set later (`--set E_ao=0.7`, a sweep, a
    /// study's sample) is taken in this dimension's internal unit, as an element parameter's is.
    pub dim: Option<Dim>,
}

/// An element as the circuit file declares it, its values still expressions.
#[derive(Clone, Debug)]
pub struct Element {
    /// Its name, where it was declared.
    pub name: Spanned<String>,
    /// Its kind (built in or from `kinds:`).
    pub kind: &'static ElementKind,
    /// Where the kind was written, for errors about it.
    pub kind_span: Span,
    /// Node names by the kind's port order.
    pub ports: Vec<Spanned<String>>,
    /// One per parameter of the kind, defaults filled in.
    pub params: Vec<Setting>,
    /// Initial values, one per state of the kind.
    pub init: Vec<Setting>,
    /// Names of the elements its kind's `references` name, in that order.
    pub refs: Vec<Spanned<String>>,
    /// The whole element entry, for errors.
    pub span: Span,
}

impl Element {
    /// The setting of a parameter of its kind, if the kind has one of that name.
    pub fn param(&self, name: &str) -> Option<&Setting> {
        self.kind.param_index(name).map(|i| &self.params[i])
    }

    /// The chambers it holds, with their names (the element's own, or `ELEMENT.PORT` for
    /// coupled chambers), located at the element's name, and their nodes.
    pub fn chambers(&self) -> Vec<(Spanned<String>, &str, crate::registry::ChamberPart)> {
        self.kind
            .chambers()
            .into_iter()
            .map(|part| {
                let name =
                    if part.suffixed { format!("{}.{}", self.name.value, self.kind.ports[part.port]) } else { self.name.value.clone() };
                (Spanned::new(name, self.name.span.clone()), self.ports[part.port].value.as_str(), part)
            })
            .collect()
    }
}

/// A checked circuit: nodes, elements and settings with their values still expressions.
#[derive(Clone, Debug)]
pub struct Netlist {
    /// The source it was read from, for located errors.
    pub file: Arc<SourceFile>,
    /// The circuit's `name:` (`circuit` when absent).
    pub name: String,
    /// Global parameters in the file's order.
    pub globals: Vec<Global>,
    /// Declared nodes (`ground` is not among them).
    pub nodes: Vec<Spanned<String>>,
    /// Elements in the file's order.
    pub elements: Vec<Element>,
    /// `simulation:` settings as written (or set by `--set simulation.KEY`).
    pub simulation: Vec<(Spanned<String>, Setting)>,
    /// Node names whose pressures are reported as metrics (`PASP`, `PADP`, `mPAP` for `pa`).
    pub pressure_metrics: Vec<Spanned<String>>,
    /// Chamber whose stroke volume gives the cardiac output: `metrics: {cardiac_output: X}`,
    /// else the left ventricle.
    pub cardiac_output: Option<Spanned<String>>,
    /// Elements (or primitives, `systemic.R`) whose mean, max and min flow are metrics.
    pub flow_metrics: Vec<Spanned<String>>,
    /// Declared or inferred once from the file, so that `--set` and sweeps never rename metrics.
    pub roles: Roles,
    /// Transforms applied in order after the values are resolved (`resect`).
    pub transforms: Vec<Transform>,
    /// Merge identical parallel branches into one (on by default).
    pub merge_parallel: bool,
}

/// An element with its values computed: what transforms work on.
#[derive(Clone, Debug)]
pub struct ResolvedElement {
    /// The element's name.
    pub name: String,
    /// Its kind.
    pub kind: &'static ElementKind,
    /// Node names by the kind's port order.
    pub ports: Vec<String>,
    /// Parameter values in internal units, by the kind's `params` order.
    pub values: Vec<f64>,
    /// For each parameter, its waveform of time when it depends on `t`.
    pub waveforms: Vec<Option<TimeFn>>,
    /// Initial state values in internal units, by the kind's `states` order.
    pub init: Vec<f64>,
    /// Referenced element names, by the kind's `references` order.
    pub refs: Vec<String>,
    /// The element a transform made this one from (a lung segment's Windkessel).
    pub origin: Option<String>,
}

/// Settings in `simulation:` and what they mean, for validation and docs.
pub const SIMULATION_KEYS: &[(&str, Dim, &str)] = &[
    ("period", Dim::TIME, "cycle length for steady-state detection and metrics (default: global T)"),
    ("cycles", Dim::DIMENSIONLESS, "run exactly this many cycles and read the last (default: run to periodic steady state)"),
    ("max_cycles", Dim::DIMENSIONLESS, "give up on steady state after this many cycles (default 200)"),
    (
        "steady_tol",
        Dim::DIMENSIONLESS,
        "steady state when volumes and pressures at a cycle boundary change by less than this, relative (default 1e-5)",
    ),
    (
        "anderson",
        Dim::DIMENSIONLESS,
        "steady state: extrapolate each cycle's start from this many past cycles (Anderson acceleration; default 5, 0 = plain cycles)",
    ),
    ("rtol", Dim::DIMENSIONLESS, "CVODE relative tolerance (default 1e-6)"),
    ("atol", Dim::DIMENSIONLESS, "CVODE absolute tolerance for every state (default: per state, rtol times its element's scale: 10 ml or mmHg for volumes and pressures, 1000 ml/s for flows, 10 for a valve's opening)"),
    ("freeze_valves", Dim::DIMENSIONLESS, "1 (default): a closed Mynard valve is held at q = 0, xi = 0 until its pressure drop turns positive; 0: its leak is integrated"),
    ("small_lu", Dim::DIMENSIONLESS, "1 (default): circuits of up to 32 states solve CVODE's Newton systems with a fixed-size LU (about 9 % fewer instructions on the seed); 0: with SUNDIALS' dense solver"),
    ("output_step", Dim::TIME, "time step of the grid metrics and waveforms are read on (default period/1000)"),
    ("duration", Dim::TIME, "for a circuit without a heartbeat: integrate once to this time"),
];

impl SimulationSettings {
    /// Why the output grid is too fine to compute (every point is) and keep (with `--out`,
    /// every point of the run is kept), if it is: the message and what was expected.
    pub fn grid_too_fine(&self) -> Option<(String, String)> {
        let (span, per, limit) = match self.duration {
            Some(d) => (d, "run", MAX_POINTS_PER_RUN),
            None => (self.period, "cycle", MAX_POINTS_PER_CYCLE),
        };
        let points = span / self.output_step;
        (points > limit).then(|| {
            let of = if self.duration.is_some() { "a duration" } else { "a period" };
            (
                format!("`output_step` of {:e} s makes {points:.3e} output points per {per} ({of} of {span} s)", self.output_step),
                format!("expected at most {limit} points per {per}: an `output_step` of at least {:e} s", span / limit),
            )
        })
    }
}

/// Most output grid points in one cycle: every cycle of a run is kept with `--out`, so a
/// million-cycle-point grid would hold gigabytes (1e5 points of the seed model's 21 columns
/// are 17 MB a cycle; the default is 1000).
pub const MAX_POINTS_PER_CYCLE: f64 = 1e5;
/// Most output grid points of a one-off `duration` run, which is held once.
pub const MAX_POINTS_PER_RUN: f64 = 1e6;

/// Past cycles the steady-state search combines by default (crates/solve/src/periodic.rs):
/// chosen from the cycle counts on the seed circuit and over the paper's search box, which
/// bench/README.md records with the command that measures them.
pub const DEFAULT_ANDERSON: u32 = 5;

/// Numbers of the `simulation:` section after resolution.
#[derive(Clone, Debug, PartialEq)]
pub struct SimulationSettings {
    /// Cycle length T, s: steady state is checked and metrics are read over one.
    pub period: f64,
    /// Run exactly this many cycles and read the last (`None`: to periodic steady state).
    pub cycles: Option<u32>,
    /// Cycles after which the steady-state search gives up (a run failure).
    pub max_cycles: u32,
    /// Relative change of every volume and compliance pressure between cycle boundaries below
    /// which the run is at steady state.
    pub steady_tol: f64,
    /// Past cycles Anderson acceleration combines on the way to steady state (0: none).
    pub anderson: u32,
    /// CVODE's relative tolerance.
    pub rtol: f64,
    /// One absolute tolerance for every state, if the file gives one; otherwise each state
    /// gets rtol times a scale its element chooses (`System::state_tolerances`).
    pub atol: Option<f64>,
    /// Hold closed Mynard valves still (root finding) instead of integrating their leak.
    pub freeze_valves: bool,
    /// Factor CVODE's Newton matrix with the fixed-size LU of `circuitc-solve` (up to its size
    /// limit) rather than SUNDIALS' dense solver; the two agree to rounding.
    pub small_lu: bool,
    /// Time step of the grid metrics and waveforms are read on, s.
    pub output_step: f64,
    /// For a circuit without a heartbeat: one integration to this time, s, instead of cycles.
    pub duration: Option<f64>,
}

/// A netlist turned into numbers: what the compiler consumes.
#[derive(Clone, Debug)]
pub struct Resolved {
    /// Elements after transforms and merging, with their values.
    pub elements: Vec<ResolvedElement>,
    /// Every element's primitives, in element order.
    pub primitives: Vec<Primitive>,
    /// Global parameter values in internal units, in the file's order.
    pub globals: Vec<(String, f64)>,
    /// The `simulation:` settings as numbers.
    pub simulation: SimulationSettings,
    /// Nodes whose pressures are reported as metrics.
    pub pressure_metrics: Vec<String>,
    /// Names of the chambers (elements, or `ELEMENT.PORT` of coupled chambers), in the file's order.
    pub chambers: Vec<String>,
    /// The chamber whose stroke volume gives the cardiac output, if any.
    pub cardiac_output: Option<String>,
    /// (metric suffix: the name as written, labels of the primitives whose flows it sums: one,
    /// or one per kept segment of a resected element).
    pub flow_metrics: Vec<(String, Vec<String>)>,
    /// The circuit's roles, which name the metrics.
    pub roles: Roles,
}

/// A located error for an expression error inside `span` (its span is relative to the
/// expression's first byte).
pub fn expr_diagnostic(span: &Span, e: &ExprError) -> Diagnostic {
    let sub = span.sub(e.span.start, e.span.end.max(e.span.start + 1));
    let mut d = Diagnostic::at(&sub, e.message.clone());
    if let Some(expected) = &e.expected {
        d = d.label(format!("expected {expected}"));
    }
    d
}

impl Netlist {
    /// Parse and check YAML circuit text (for tests, examples and embedding).
    pub fn from_yaml_str(name: &str, text: &str) -> Result<Netlist, Diagnostics> {
        let file = SourceFile::new(name, text);
        let ast = circuitc_syntax::parse_circuit_yaml(&file)?;
        Netlist::from_ast(&ast)
    }

    /// Check a circuit's syntax tree against the registry and build the netlist. Every
    /// problem found is reported, not only the first.
    pub fn from_ast(ast: &CircuitAst) -> Result<Netlist, Diagnostics> {
        let mut errors = Vec::new();
        let mut globals = Vec::new();
        for (name, text) in &ast.parameters {
            if let Err(d) = check_identifier(name, "parameter") {
                errors.push(d);
                continue;
            }
            match Setting::from_text(text) {
                Ok(setting) => globals.push(Global { name: name.clone(), setting, dim: None }),
                Err(d) => errors.push(d),
            }
        }
        if ast.elements.len() > MAX_ELEMENTS {
            return Err(Diagnostic::at(&ast.elements[MAX_ELEMENTS].name.span, format!("more than {MAX_ELEMENTS} elements")).into());
        }
        for n in &ast.nodes {
            if n.value == GROUND {
                errors.push(
                    Diagnostic::at(&n.span, "`ground` is the built-in reference node and cannot be declared").label("remove this node"),
                );
            } else if let Err(d) = check_identifier(n, "node") {
                errors.push(d);
            }
        }
        let node_names: Vec<&str> = ast.nodes.iter().map(|n| n.value.as_str()).collect();
        let user_kinds = crate::user::kinds_from_ast(&ast.kinds).unwrap_or_else(|mut ds| {
            errors.append(&mut ds);
            HashMap::new()
        });
        let mut elements = Vec::new();
        for el in &ast.elements {
            if let Some(node) = ast.nodes.iter().find(|n| n.value == el.name.value) {
                let _ = node; // element and node names live in different namespaces; allowed
            }
            // An element of a user kind whose definition has errors is not checked further.
            if ast.kinds.iter().any(|(k, _)| k.value == el.kind.value) && !user_kinds.contains_key(&el.kind.value) {
                continue;
            }
            match element_from_ast(el, &node_names, &user_kinds) {
                Ok(e) => elements.push(e),
                Err(mut ds) => errors.append(&mut ds.0),
            }
        }
        // References to other elements must exist.
        for el in &elements {
            for r in &el.refs {
                if !elements.iter().any(|e| e.name.value == r.value) {
                    errors.push(
                        Diagnostic::at(&r.span, format!("element `{}` refers to an unknown element `{}`", el.name.value, r.value))
                            .label("expected the name of an element in this circuit")
                            .suggest(&r.value, elements.iter().map(|e| e.name.value.as_str())),
                    );
                }
            }
        }
        let mut simulation = Vec::new();
        for (key, text) in &ast.simulation {
            if !SIMULATION_KEYS.iter().any(|(k, _, _)| *k == key.value) {
                errors.push(
                    Diagnostic::at(&key.span, format!("unknown simulation setting `{}`", key.value))
                        .label(format!("expected one of: {}", SIMULATION_KEYS.iter().map(|k| k.0).collect::<Vec<_>>().join(", ")))
                        .suggest(&key.value, SIMULATION_KEYS.iter().map(|k| k.0)),
                );
                continue;
            }
            match Setting::from_text(text) {
                Ok(s) => simulation.push((key.clone(), s)),
                Err(d) => errors.push(d),
            }
        }
        let mut transforms = Vec::new();
        for t in &ast.transforms {
            match Transform::from_tree(t) {
                Ok(t) => transforms.push(t),
                Err(d) => errors.push(d),
            }
        }
        let (pressure_metrics, cardiac_output, flow_metrics) = match metrics_from_ast(ast, &elements) {
            Ok(m) => m,
            Err(d) => {
                errors.push(d);
                (Vec::new(), None, Vec::new())
            }
        };
        let declared_roles = if ast.roles.is_empty() {
            None
        } else {
            let chambers: Vec<String> = elements.iter().flat_map(|e| e.chambers()).map(|(name, _, _)| name.value).collect();
            let chambers: Vec<&str> = chambers.iter().map(String::as_str).collect();
            match roles::declared(&ast.roles, &chambers, &node_names) {
                Ok(r) => Some(r),
                Err(d) => {
                    errors.push(d);
                    None
                }
            }
        };
        if !errors.is_empty() {
            return Err(Diagnostics(errors));
        }
        let mut netlist = Netlist {
            file: ast.file.clone(),
            name: ast.name.as_ref().map_or_else(|| "circuit".to_string(), |n| n.value.clone()),
            globals,
            nodes: ast.nodes.clone(),
            elements,
            simulation,
            pressure_metrics,
            cardiac_output,
            flow_metrics,
            roles: Roles::default(),
            transforms,
            merge_parallel: true,
        };
        if let Ok(values) = netlist.eval_globals() {
            for g in &mut netlist.globals {
                g.dim = values[&g.name.value].dim;
            }
        }
        netlist.roles = declared_roles.unwrap_or_else(|| netlist.infer_roles());
        netlist.check_metric_names()?;
        if netlist.cardiac_output.is_none() {
            let lv = netlist.roles.holder(Role::LeftVentricle).and_then(|n| netlist.chamber(n));
            netlist.cardiac_output = lv;
        }
        Ok(netlist)
    }

    /// Roles from the structure ([`roles::infer`]), with each chamber's `Emax` as the file
    /// gives it.
    fn infer_roles(&self) -> Roles {
        let globals = self.eval_globals().ok();
        let emax = |el: &Element, param: Option<&str>| -> Option<f64> {
            let globals = globals.as_ref()?;
            let i = el.kind.param_index(param?)?;
            eval_setting(&el.params[i], &|n| globals.get(n).copied(), el.kind.params[i].dim, param?).ok()
        };
        let chambers: Vec<Vec<(Spanned<String>, &str, crate::registry::ChamberPart)>> =
            self.elements.iter().map(|el| el.chambers()).collect();
        let mut shapes: Vec<ElementShape> = Vec::new();
        for (el, parts) in self.elements.iter().zip(&chambers) {
            let port = |p: &str| el.kind.ports.iter().position(|q| *q == p).map(|i| el.ports[i].value.as_str());
            shapes.push(ElementShape {
                name: &el.name.value,
                chamber: false,
                node: None,
                branch: port("from").zip(port("to")),
                emax: None,
            });
            for (name, node, part) in parts {
                shapes.push(ElementShape { name: &name.value, chamber: true, node: Some(node), branch: None, emax: emax(el, part.emax) });
            }
        }
        roles::infer(&shapes)
    }

    /// Roles rename metrics (`LVEDV` for the left ventricle, whatever it is called): no
    /// chamber without that role may then be called the same (`LV`).
    fn check_metric_names(&self) -> Result<(), Diagnostics> {
        for (name, _, _) in self.elements.iter().flat_map(|e| e.chambers()) {
            let prefix = self.roles.chamber_prefix(&name.value);
            if let Some(role) = Role::ALL.into_iter().filter(|r| r.is_chamber()).find(|r| r.prefix() == prefix) {
                let holder = self.roles.holder(role).filter(|h| *h != name.value);
                if let Some(holder) = holder {
                    return Err(Diagnostic::at(
                        &name.span,
                        format!("chamber `{}` would report the {} metrics (`{prefix}EDV`, ...)", name.value, role.name().replace('_', " ")),
                    )
                    .label(format!("the {} is `{holder}`: give this chamber its role under `roles:` or another name", role.name()))
                    .into());
                }
            }
        }
        // A node without a role may not report as an artery's role does (`pa` beside a
        // `pulmonary_artery: p_tv`).
        let mut seen: Vec<(String, &Spanned<String>)> = Vec::new();
        for n in &self.pressure_metrics {
            let prefix = self.roles.node_prefix(&n.value);
            if let Some((_, first)) = seen.iter().find(|(p, _)| *p == prefix) {
                return Err(Diagnostic::at(
                    &n.span,
                    format!("nodes `{}` and `{}` would both report as `{prefix}SP`, ...", first.value, n.value),
                )
                .label("expected one of them under `roles:` (or a node renamed)")
                .into());
            }
            seen.push((prefix, n));
        }
        Ok(())
    }

    /// The element of this name, if any.
    pub fn element(&self, name: &str) -> Option<&Element> {
        self.elements.iter().find(|e| e.name.value == name)
    }

    /// A chamber by its name (an element's, or `ELEMENT.PORT` of coupled chambers), located.
    pub fn chamber(&self, name: &str) -> Option<Spanned<String>> {
        self.elements.iter().flat_map(|e| e.chambers()).map(|(n, _, _)| n).find(|n| n.value == name)
    }

    /// Every path `--set` accepts: global parameters (`T`) and element parameters (`RV.Emax`).
    pub fn parameter_paths(&self) -> Vec<String> {
        let mut paths: Vec<String> = self.globals.iter().map(|g| g.name.value.clone()).collect();
        for el in &self.elements {
            for p in el.kind.params {
                paths.push(format!("{}.{}", el.name.value, p.name));
            }
        }
        paths
    }

    /// The setting a path names, for reading or replacing.
    pub fn setting_mut(&mut self, path: &str) -> Option<&mut Setting> {
        if let Some(g) = self.globals.iter_mut().find(|g| g.name.value == path) {
            return Some(&mut g.setting);
        }
        let (element, param) = path.split_once('.')?;
        let el = self.elements.iter_mut().find(|e| e.name.value == element)?;
        let i = el.kind.param_index(param)?;
        Some(&mut el.params[i])
    }

    /// The setting a path names (`T`, `RV.Emax`), for reading.
    pub fn setting(&self, path: &str) -> Option<&Setting> {
        if let Some(g) = self.globals.iter().find(|g| g.name.value == path) {
            return Some(&g.setting);
        }
        let (element, param) = path.split_once('.')?;
        self.element(element)?.param(param)
    }

    /// Replace a parameter's value. `span` is where the new value came from (a `--set`
    /// argument, a study file's sweep); an unknown path is reported there.
    pub fn set(&mut self, path: &str, value: Value, span: &Span) -> Result<(), Diagnostic> {
        // `simulation.rtol` and friends: set (or add) a `simulation:` setting, unless an
        // element is itself called `simulation`.
        if let Some(key) = path.strip_prefix("simulation.").filter(|_| self.element("simulation").is_none()) {
            if !SIMULATION_KEYS.iter().any(|(k, _, _)| *k == key) {
                return Err(Diagnostic::at(span, format!("unknown simulation setting `{key}`"))
                    .label(format!("expected one of {}", SIMULATION_KEYS.iter().map(|(k, _, _)| *k).collect::<Vec<_>>().join(", ")))
                    .suggest(key, SIMULATION_KEYS.iter().map(|(k, _, _)| *k)));
            }
            let setting = Setting { value, span: span.clone() };
            match self.simulation.iter_mut().find(|(k, _)| k.value == key) {
                Some((_, s)) => *s = setting,
                None => self.simulation.push((Spanned::new(key.to_string(), span.clone()), setting)),
            }
            return Ok(());
        }
        let candidates = self.parameter_paths();
        match self.setting_mut(path) {
            Some(s) => {
                *s = Setting { value, span: span.clone() };
                Ok(())
            }
            None => Err(Diagnostic::at(span, format!("unknown parameter `{path}`"))
                .label("expected a global parameter (`T`), an element parameter (`RV.Emax`) or a simulation setting (`simulation.rtol`)")
                .suggest(path, candidates.iter().map(String::as_str))),
        }
    }

    /// Apply a `PATH=VALUE` argument from the command line.
    pub fn set_from_arg(&mut self, arg: &str) -> Result<(), Diagnostic> {
        let file = SourceFile::new("<--set>", arg.to_string());
        let Some((path, value)) = arg.split_once('=') else {
            return Err(Diagnostic::at(&Span::new(&file, 0, arg.len()), "`--set` needs PATH=VALUE")
                .label("expected e.g. `--set RV.Emax=0.4` or `--set \"T=0.9 s\"`"));
        };
        let path_span = Span::new(&file, 0, path.len());
        let value_span = Span::new(&file, path.len() + 1, arg.len());
        let expr = circuitc_expr::parse(value).map_err(|e| expr_diagnostic(&value_span, &e))?;
        let path = path.trim();
        self.set(path, Value::Expr(expr), &path_span)?;
        // Point later errors (wrong unit, negative value) at the value, not the path.
        if let Some(key) = path.strip_prefix("simulation.") {
            if let Some((_, s)) = self.simulation.iter_mut().find(|(k, _)| k.value == key) {
                s.span = value_span.clone();
            }
        }
        if let Some(s) = self.setting_mut(path) {
            s.span = value_span;
        }
        Ok(())
    }

    /// Evaluate everything and expand the elements into primitives.
    pub fn resolve(&self) -> Result<Resolved, Diagnostic> {
        let globals = self.eval_globals()?;
        let lookup_globals = |name: &str| globals.get(name).copied();
        let mut elements = Vec::with_capacity(self.elements.len());
        for el in &self.elements {
            let mut values = Vec::with_capacity(el.params.len());
            let mut waveforms = Vec::with_capacity(el.params.len());
            for (spec, setting) in el.kind.params.iter().zip(&el.params) {
                let what = format!("`{}.{}`", el.name.value, spec.name);
                if spec.time_varying {
                    let (f, v) = eval_waveform(setting, &lookup_globals, spec.dim, &what)?;
                    values.push(v);
                    waveforms.push(Some(f));
                } else {
                    let v = eval_setting(setting, &lookup_globals, spec.dim, &what)?;
                    check_constraint(setting, spec.constraint, v, &what).map_err(|d| {
                        match registry::when_zero(el.kind.name, spec.name) {
                            Some(hint) if v == 0.0 => d.help(hint),
                            _ => d,
                        }
                    })?;
                    if let Some(user) = el.kind.user {
                        user.check_param(values.len(), v).map_err(|expected| {
                            Diagnostic::at(&setting.span, format!("{what} is {v}, outside the bounds kind `{}` declares", el.kind.name))
                                .label(format!("expected {expected}"))
                        })?;
                    }
                    values.push(v);
                    waveforms.push(None);
                }
            }
            check_optional_ports(el, &values)?;
            if let Some(user) = el.kind.user {
                user.check_values(&values)
                    .map_err(|m| Diagnostic::at(&el.name.span, format!("element `{}` of kind `{}`: {m}", el.name.value, el.kind.name)))?;
            }
            let mut init = Vec::with_capacity(el.init.len());
            for (spec, setting) in el.kind.states.iter().zip(&el.init) {
                let what = format!("initial `{}` of `{}`", spec.name, el.name.value);
                init.push(eval_setting(setting, &lookup_globals, spec.dim, &what)?);
            }
            elements.push(ResolvedElement {
                name: el.name.value.clone(),
                kind: el.kind,
                ports: el.ports.iter().map(|p| p.value.clone()).collect(),
                values,
                waveforms,
                init,
                refs: el.refs.iter().map(|r| r.value.clone()).collect(),
                origin: None,
            });
        }
        for t in &self.transforms {
            t.apply(&mut elements, self.merge_parallel)?;
        }
        if self.merge_parallel {
            elements = crate::transform::merge_parallel(elements);
        }
        let mut primitives = Vec::new();
        for el in &elements {
            let expansion = Expansion {
                name: &el.name,
                kind: el.kind,
                nodes: &el.ports,
                values: &el.values,
                waveforms: &el.waveforms,
                init: &el.init,
                refs: &el.refs,
            };
            primitives.extend((el.kind.expand)(&expansion));
        }
        let simulation = self.eval_simulation(&lookup_globals)?;
        let chambers = self.elements.iter().flat_map(|e| e.chambers()).map(|(name, _, _)| name.value).collect();
        let mut flow_metrics = Vec::new();
        for f in &self.flow_metrics {
            let carries = |p: &&Primitive| {
                matches!(
                    p.kind,
                    PrimitiveKind::Resistor { .. }
                        | PrimitiveKind::Flow { .. }
                        | PrimitiveKind::FlowSource { .. }
                        | PrimitiveKind::PressureSource { .. }
                        | PrimitiveKind::FlowControlledPressure { .. }
                        | PrimitiveKind::PressureControlledPressure { .. }
                        | PrimitiveKind::NonlinearResistor { .. }
                        | PrimitiveKind::Capacitor { .. }
                )
            };
            // A primitive by its label, else an element's first flow (an RCR's inflow).
            let found = primitives
                .iter()
                .filter(carries)
                .find(|p| p.label == f.value)
                .or_else(|| primitives.iter().filter(carries).find(|p| p.element == f.value));
            // A resected element kept as parallel segments: the sum of each segment's flow.
            let segments: Vec<String> = elements
                .iter()
                .filter(|e| e.origin.as_deref() == Some(f.value.as_str()))
                .filter_map(|e| primitives.iter().filter(carries).find(|p| p.element == e.name).map(|p| p.label.clone()))
                .collect();
            match found {
                Some(p) => flow_metrics.push((f.value.clone(), vec![p.label.clone()])),
                None if !segments.is_empty() => flow_metrics.push((f.value.clone(), segments)),
                None => {
                    let labels: Vec<&str> = primitives.iter().filter(carries).map(|p| p.label.as_str()).collect();
                    return Err(Diagnostic::at(&f.span, format!("`{}` carries no flow of its own", f.value))
                        .label("expected an element with a branch flow (resistor, valve, rcr, source, ...) or a part of one (`systemic.R`)")
                        .suggest(&f.value, labels.iter().copied()));
                }
            }
        }
        Ok(Resolved {
            elements,
            primitives,
            globals: self.globals.iter().map(|g| (g.name.value.clone(), globals[&g.name.value].value)).collect(),
            simulation,
            pressure_metrics: self.pressure_metrics.iter().map(|n| n.value.clone()).collect(),
            chambers,
            cardiac_output: self.cardiac_output.as_ref().map(|c| c.value.clone()),
            flow_metrics,
            roles: self.roles.clone(),
        })
    }

    /// Each global parameter's value in internal units and that unit (`s`, `mmHg*s/ml`; empty
    /// for a bare or dimensionless number), in file order.
    pub fn global_values(&self) -> Result<Vec<(String, f64, String)>, Diagnostic> {
        let globals = self.eval_globals()?;
        Ok(self
            .globals
            .iter()
            .map(|g| {
                let q = &globals[&g.name.value];
                let unit = q.dim.filter(|d| !d.is_dimensionless()).map_or(String::new(), |d| d.to_string());
                (g.name.value.clone(), q.value, unit)
            })
            .collect())
    }

    /// Global parameters in dependency order; a cycle is an error naming the whole loop.
    fn eval_globals(&self) -> Result<HashMap<String, Quantity>, Diagnostic> {
        let index: HashMap<&str, usize> = self.globals.iter().enumerate().map(|(i, g)| (g.name.value.as_str(), i)).collect();
        let mut done: HashMap<String, Quantity> = HashMap::new();
        // Iterative depth-first evaluation so a long chain cannot overflow the stack.
        for start in 0..self.globals.len() {
            let mut stack: Vec<usize> = vec![start];
            while let Some(&i) = stack.last() {
                let g = &self.globals[i];
                if done.contains_key(&g.name.value) {
                    stack.pop();
                    continue;
                }
                let pending = match &g.setting.value {
                    Value::Expr(e) => e.names().into_iter().find(|(n, _)| index.contains_key(n.as_str()) && !done.contains_key(n)),
                    Value::Number(_) => None,
                };
                if let Some((dep, dep_span)) = pending {
                    let j = index[dep.as_str()];
                    if let Some(pos) = stack.iter().position(|&k| k == j) {
                        let chain: Vec<&str> =
                            stack[pos..].iter().map(|&k| self.globals[k].name.value.as_str()).chain([dep.as_str()]).collect();
                        return Err(Diagnostic::at(
                            &g.setting.span.sub(dep_span.start, dep_span.end),
                            format!("parameter `{dep}` depends on itself"),
                        )
                        .label(format!("cycle: {}", chain.join(" -> ")))
                        .related(&self.globals[j].name.span, "defined here"));
                    }
                    stack.push(j);
                    continue;
                }
                let what = format!("parameter `{}`", g.name.value);
                let mut q = eval_quantity(&g.setting, &|n| done.get(n).copied(), &what)?;
                // A value set later keeps the declared dimension: a bare number takes it,
                // another unit is refused (as for element parameters).
                if let Some(declared) = g.dim {
                    check_dim(&g.setting, q.dim, declared, &what)?;
                    q.dim = Some(declared);
                }
                done.insert(g.name.value.clone(), q);
                stack.pop();
            }
        }
        Ok(done)
    }

    fn eval_simulation(&self, globals: &dyn Fn(&str) -> Option<Quantity>) -> Result<SimulationSettings, Diagnostic> {
        let get = |key: &str| self.simulation.iter().find(|(k, _)| k.value == key).map(|(_, s)| s);
        let num = |key: &str, dim: Dim, constraint: Constraint| -> Result<Option<f64>, Diagnostic> {
            match get(key) {
                Some(s) => {
                    let what = format!("simulation setting `{key}`");
                    let v = eval_setting(s, globals, dim, &what)?;
                    check_constraint(s, constraint, v, &what)?;
                    Ok(Some(v))
                }
                None => Ok(None),
            }
        };
        let count = |key: &str| -> Result<Option<u32>, Diagnostic> {
            match num(key, Dim::DIMENSIONLESS, Constraint::Positive)? {
                Some(v) if v.fract() == 0.0 && v <= 1e6 => Ok(Some(v as u32)),
                Some(_) => Err(Diagnostic::at(
                    &get(key).map(|s| s.span.clone()).unwrap_or_else(|| Span::new(&self.file, 0, 0)),
                    format!("`{key}` must be a whole number of cycles"),
                )
                .label("expected a whole number such as 11")),
                None => Ok(None),
            }
        };
        let duration = num("duration", Dim::TIME, Constraint::Positive)?;
        let period = match num("period", Dim::TIME, Constraint::Positive)? {
            Some(p) => p,
            None => match globals("T") {
                Some(q) if q.dim.is_none_or(|d| d == Dim::TIME) && q.value > 0.0 => q.value,
                _ => match duration {
                    Some(d) => d,
                    None => {
                        return Err(Diagnostic::at(&Span::new(&self.file, 0, 0), "the circuit has no period")
                            .label("expected `simulation: {period: ...}`, a global parameter `T`, or `simulation: {duration: ...}`"))
                    }
                },
            },
        };
        let output_step = num("output_step", Dim::TIME, Constraint::Positive)?.unwrap_or(period / 1000.0);
        let settings = SimulationSettings {
            period,
            cycles: count("cycles")?,
            max_cycles: count("max_cycles")?.unwrap_or(200),
            steady_tol: num("steady_tol", Dim::DIMENSIONLESS, Constraint::Positive)?.unwrap_or(1e-5),
            anderson: match num("anderson", Dim::DIMENSIONLESS, Constraint::NonNegative)? {
                Some(v) if v.fract() == 0.0 && v <= 20.0 => v as u32,
                Some(_) => {
                    return Err(Diagnostic::at(
                        &get("anderson").map(|s| s.span.clone()).unwrap_or_else(|| Span::new(&self.file, 0, 0)),
                        "`anderson` must be a whole number of cycles from 0 to 20",
                    )
                    .label("expected a whole number such as 5 (0 turns the acceleration off)"))
                }
                None => DEFAULT_ANDERSON,
            },
            rtol: num("rtol", Dim::DIMENSIONLESS, Constraint::Positive)?.unwrap_or(1e-6),
            atol: num("atol", Dim::DIMENSIONLESS, Constraint::Positive)?,
            freeze_valves: match num("freeze_valves", Dim::DIMENSIONLESS, Constraint::NonNegative)? {
                None => true,
                Some(v) if v == 0.0 || v == 1.0 => v == 1.0,
                Some(_) => {
                    return Err(Diagnostic::at(
                        &get("freeze_valves").map(|s| s.span.clone()).unwrap_or_else(|| Span::new(&self.file, 0, 0)),
                        "`freeze_valves` is 1 (freeze closed valves) or 0 (integrate their leak)",
                    )
                    .label("expected 0 or 1"))
                }
            },
            small_lu: match num("small_lu", Dim::DIMENSIONLESS, Constraint::NonNegative)? {
                None => true,
                Some(v) if v == 0.0 || v == 1.0 => v == 1.0,
                Some(_) => {
                    return Err(Diagnostic::at(
                        &get("small_lu").map(|s| s.span.clone()).unwrap_or_else(|| Span::new(&self.file, 0, 0)),
                        "`small_lu` is 1 (fixed-size LU) or 0 (SUNDIALS' dense solver)",
                    )
                    .label("expected 0 or 1"))
                }
            },
            output_step,
            duration,
        };
        match settings.grid_too_fine() {
            Some((message, label)) => {
                let at = get("output_step").map(|s| s.span.clone()).unwrap_or_else(|| Span::new(&self.file, 0, 0));
                Err(Diagnostic::at(&at, message).label(label))
            }
            None => Ok(settings),
        }
    }
}

fn check_identifier(name: &Spanned<String>, what: &str) -> Result<(), Diagnostic> {
    let ok = name.value.chars().next().is_some_and(|c| c.is_ascii_alphabetic() || c == '_')
        && name.value.chars().all(|c| c.is_ascii_alphanumeric() || c == '_');
    if ok {
        Ok(())
    } else {
        Err(Diagnostic::at(&name.span, format!("`{}` is not a valid {what} name", name.value))
            .label("expected letters, digits and `_`, starting with a letter"))
    }
}

fn element_from_ast(
    el: &ElementAst,
    node_names: &[&str],
    user_kinds: &HashMap<String, &'static ElementKind>,
) -> Result<Element, Diagnostics> {
    let mut errors = Vec::new();
    if let Err(d) = check_identifier(&el.name, "element") {
        return Err(d.into());
    }
    let Some(kind) = registry::lookup(&el.kind.value).or_else(|| user_kinds.get(&el.kind.value).copied()) else {
        let mut user: Vec<&str> = user_kinds.keys().map(String::as_str).collect();
        user.sort_unstable();
        let names: Vec<&str> = registry::KINDS.iter().map(|k| k.name).chain(user).collect();
        return Err(Diagnostic::at(&el.kind.span, format!("unknown element kind `{}`", el.kind.value))
            .label(format!("expected one of: {}", names.join(", ")))
            .suggest(&el.kind.value, names.iter().copied())
            .into());
    };
    let mut ports: Vec<Option<Spanned<String>>> = vec![None; kind.ports.len()];
    let mut params: Vec<Option<Setting>> = vec![None; kind.params.len()];
    let mut init: Vec<Option<Setting>> = vec![None; kind.states.len()];
    let mut refs: Vec<Option<Spanned<String>>> = vec![None; kind.references.len()];
    let field_names: Vec<&str> = kind
        .ports
        .iter()
        .copied()
        .chain(kind.params.iter().map(|p| p.name))
        .chain(kind.references.iter().map(|r| r.name))
        .chain(["init"])
        .collect();
    for (key, value) in &el.fields {
        if let Some(i) = kind.ports.iter().position(|p| *p == key.value) {
            match circuitc_syntax::circuit::expect_scalar(value, &format!("port `{}`", key.value)) {
                Ok(node) => {
                    if node.value != GROUND && !node_names.contains(&node.value.as_str()) {
                        errors.push(
                            Diagnostic::at(&node.span, format!("element `{}` connects to undeclared node `{}`", el.name.value, node.value))
                                .label("expected a node listed under `nodes:` (or `ground`)")
                                .suggest(&node.value, node_names.iter().copied().chain([GROUND])),
                        );
                    }
                    ports[i] = Some(node);
                }
                Err(d) => errors.push(d),
            }
        } else if let Some(i) = kind.param_index(&key.value) {
            match circuitc_syntax::circuit::expect_scalar(value, &format!("parameter `{}`", key.value)).and_then(|t| Setting::from_text(&t))
            {
                Ok(s) => params[i] = Some(s),
                Err(d) => errors.push(d),
            }
        } else if let Some(i) = kind.references.iter().position(|r| r.name == key.value) {
            match circuitc_syntax::circuit::expect_scalar(value, &format!("`{}`", key.value)) {
                Ok(name) => refs[i] = Some(name),
                Err(d) => errors.push(d),
            }
        } else if key.value == "init" {
            let entries = match &value.value {
                Tree::Map(m) => m.as_slice(),
                _ => {
                    errors.push(
                        Diagnostic::at(&value.span, "`init` must be a mapping of state names to values")
                            .label(format!("expected e.g. `init: {{{}: ...}}`", kind.states.first().map_or("V", |s| s.name))),
                    );
                    continue;
                }
            };
            if let Err(d) = circuitc_syntax::circuit::check_unique_keys(entries, "initial value") {
                errors.push(d);
            }
            for (sk, sv) in entries {
                match kind.state_index(&sk.value) {
                    Some(i) => match circuitc_syntax::circuit::expect_scalar(sv, "an initial value").and_then(|t| Setting::from_text(&t)) {
                        Ok(s) => init[i] = Some(s),
                        Err(d) => errors.push(d),
                    },
                    None => {
                        let states: Vec<&str> = kind.states.iter().map(|s| s.name).collect();
                        errors.push(
                            Diagnostic::at(&sk.span, format!("a {} has no state `{}`", kind.name, sk.value))
                                .label(if states.is_empty() {
                                    "this element has no states".to_string()
                                } else {
                                    format!("expected one of: {}", states.join(", "))
                                })
                                .suggest(&sk.value, states.iter().copied()),
                        )
                    }
                }
            }
        } else {
            errors.push(
                Diagnostic::at(&key.span, format!("a {} has no field `{}`", kind.name, key.value))
                    .label(format!("expected one of: {}", field_names.join(", ")))
                    .suggest(&key.value, field_names.iter().copied()),
            );
        }
    }
    let missing = |what: &str, name: &str, extra: String| {
        Diagnostic::at(&el.name.span, format!("element `{}` ({}) is missing its {what} `{name}`", el.name.value, kind.name)).label(extra)
    };
    for (i, p) in kind.ports.iter().enumerate() {
        if ports[i].is_none() && !kind.optional_ports.iter().any(|o| o.port == *p) {
            errors.push(missing("node", p, format!("expected `{p}: <node name>`")));
        }
    }
    for (i, r) in kind.references.iter().enumerate() {
        if refs[i].is_none() {
            errors.push(missing("reference", r.name, format!("expected `{}: <element name>` ({})", r.name, r.doc)));
        }
    }
    let default_setting = |text: &str| -> Setting {
        // Defaults are written in the element files and parsed by a test; they cannot fail.
        let expr = circuitc_expr::parse(text).unwrap_or_else(|e| panic!("bad default `{text}`: {e}"));
        Setting { value: Value::Expr(expr), span: el.name.span.clone() }
    };
    let mut params_out = Vec::new();
    for (i, spec) in kind.params.iter().enumerate() {
        match (params[i].take(), spec.default) {
            (Some(s), _) => params_out.push(s),
            (None, Some(d)) => params_out.push(default_setting(d)),
            (None, None) => errors.push(missing(
                "parameter",
                spec.name,
                format!("expected `{}: <{} in {}>` ({})", spec.name, spec.dim.name().unwrap_or("value"), spec.dim, spec.doc),
            )),
        }
    }
    let init_out: Vec<Setting> = kind
        .states
        .iter()
        .enumerate()
        .map(|(i, spec)| init[i].take().unwrap_or_else(|| Setting { value: Value::Number(spec.default_init), span: el.name.span.clone() }))
        .collect();
    if !errors.is_empty() {
        return Err(Diagnostics(errors));
    }
    Ok(Element {
        name: el.name.clone(),
        kind,
        kind_span: el.kind.span.clone(),
        ports: ports.into_iter().flatten().collect(),
        params: params_out,
        init: init_out,
        refs: refs.into_iter().flatten().collect(),
        span: el.span.clone(),
    })
}

type MetricsSection = (Vec<Spanned<String>>, Option<Spanned<String>>, Vec<Spanned<String>>);

fn metrics_from_ast(ast: &CircuitAst, elements: &[Element]) -> Result<MetricsSection, Diagnostic> {
    // A chamber's own node (not the outlet behind its outflow inertance).
    let chambers: Vec<(Spanned<String>, &str, crate::registry::ChamberPart)> = elements.iter().flat_map(|e| e.chambers()).collect();
    let chamber_nodes: Vec<&str> = chambers.iter().map(|(_, node, _)| *node).collect();
    let mut pressures: Vec<Spanned<String>> = ast.nodes.iter().filter(|n| !chamber_nodes.contains(&n.value.as_str())).cloned().collect();
    let mut co = None;
    let mut flows: Vec<Spanned<String>> = Vec::new();
    for (key, value) in &ast.metrics {
        match key.value.as_str() {
            "pressures" => {
                pressures = circuitc_syntax::circuit::expect_list(value, "`pressures`")?
                    .iter()
                    .map(|n| circuitc_syntax::circuit::expect_scalar(n, "a node name"))
                    .collect::<Result<_, _>>()?;
                for p in &pressures {
                    if !ast.nodes.iter().any(|n| n.value == p.value) {
                        return Err(Diagnostic::at(&p.span, format!("unknown node `{}`", p.value))
                            .label("expected a node listed under `nodes:`")
                            .suggest(&p.value, ast.nodes.iter().map(|n| n.value.as_str())));
                    }
                }
            }
            "cardiac_output" => {
                let c = circuitc_syntax::circuit::expect_scalar(value, "`cardiac_output`")?;
                if !chambers.iter().any(|(name, _, _)| name.value == c.value) {
                    return Err(Diagnostic::at(&c.span, format!("`{}` is not a chamber of this circuit", c.value))
                        .label("expected the name of the chamber whose stroke volume is the cardiac output"));
                }
                co = Some(c);
            }
            "flows" => {
                flows = circuitc_syntax::circuit::expect_list(value, "`flows`")?
                    .iter()
                    .map(|n| circuitc_syntax::circuit::expect_scalar(n, "an element name"))
                    .collect::<Result<_, _>>()?;
                circuitc_syntax::circuit::check_unique_names(flows.iter(), "flow metric")?;
                for f in &flows {
                    // `systemic.R` names a part of `systemic`; the part is checked once expanded.
                    let element = f.value.split_once('.').map_or(f.value.as_str(), |(e, _)| e);
                    if !elements.iter().any(|e| e.name.value == element) {
                        return Err(Diagnostic::at(&f.span, format!("unknown element `{}`", f.value))
                            .label("expected the name of an element whose flow to report")
                            .suggest(&f.value, elements.iter().map(|e| e.name.value.as_str())));
                    }
                }
            }
            other => {
                return Err(Diagnostic::at(&key.span, format!("unknown metrics setting `{other}`"))
                    .label("expected `pressures`, `cardiac_output` or `flows`")
                    .suggest(other, ["pressures", "cardiac_output", "flows"]));
            }
        }
    }
    Ok((pressures, co, flows))
}

fn eval_quantity(setting: &Setting, globals: &dyn Fn(&str) -> Option<Quantity>, what: &str) -> Result<Quantity, Diagnostic> {
    match &setting.value {
        Value::Number(v) => Ok(Quantity { value: *v, dim: None }),
        Value::Expr(e) => {
            let mut lookup = |n: &str| globals(n);
            e.eval(&mut lookup).map_err(|err| {
                let d = expr_diagnostic(&setting.span, &err);
                if err.kind == circuitc_expr::ErrorKind::UnknownName {
                    d.label(format!("expected a global parameter in {what}"))
                } else {
                    d
                }
            })
        }
    }
}

fn check_dim(setting: &Setting, found: Option<Dim>, expected: Dim, what: &str) -> Result<(), Diagnostic> {
    match found {
        Some(d) if d != expected => {
            Err(Diagnostic::at(&setting.span, format!("wrong unit for {what}: this is {}, not {}", describe(d), describe(expected)))
                .label(format!("expected {} in {} (or a plain number in {})", expected.name().unwrap_or("a value"), expected, expected)))
        }
        _ => Ok(()),
    }
}

fn describe(d: Dim) -> String {
    match d.name() {
        Some(n) => format!("a {n} ({d})"),
        None => format!("`{d}`"),
    }
}

fn eval_setting(setting: &Setting, globals: &dyn Fn(&str) -> Option<Quantity>, dim: Dim, what: &str) -> Result<f64, Diagnostic> {
    let q = eval_quantity(setting, globals, what)?;
    check_dim(setting, q.dim, dim, what)?;
    Ok(q.value)
}

fn eval_waveform(setting: &Setting, globals: &dyn Fn(&str) -> Option<Quantity>, dim: Dim, what: &str) -> Result<(TimeFn, f64), Diagnostic> {
    match &setting.value {
        Value::Number(v) => Ok((TimeFn::constant(*v), *v)),
        Value::Expr(e) => {
            let mut lookup = |n: &str| globals(n);
            // `table("inflow.csv")` is read relative to the file the value was written in (a
            // `--set` argument's "file" has no directory: the working directory).
            let base_dir = std::path::Path::new(&setting.span.file.name).parent();
            let (f, d) = e.compile_time_fn_in(&mut lookup, base_dir).map_err(|err| expr_diagnostic(&setting.span, &err))?;
            check_dim(setting, d, dim, what)?;
            let v0 = f.eval(0.0);
            if !v0.is_finite() {
                return Err(Diagnostic::at(&setting.span, format!("{what} is not finite at t = 0")).label("expected a finite waveform"));
            }
            Ok((f, v0))
        }
    }
}

/// An optional port and its parameter come together: the parameter is > 0 with the port and 0
/// without it.
fn check_optional_ports(el: &Element, values: &[f64]) -> Result<(), Diagnostic> {
    for o in el.kind.optional_ports {
        let i = el.kind.param_index(o.param).expect("an optional port's parameter is declared (registry test)");
        let given = el.ports.len() > el.kind.ports.iter().position(|p| *p == o.port).expect("an optional port is a port");
        let setting = &el.params[i];
        if given && values[i] <= 0.0 {
            return Err(Diagnostic::at(
                &setting.span,
                format!("element `{}` connects its port `{}`, which needs `{}` > 0", el.name.value, o.port, o.param),
            )
            .label(format!("expected `{}: <value greater than zero>`, or no `{}`", o.param, o.port)));
        }
        if !given && values[i] != 0.0 {
            return Err(Diagnostic::at(
                &setting.span,
                format!("`{}.{}` is {}, but the port `{}` it leads to is not connected", el.name.value, o.param, values[i], o.port),
            )
            .label(format!("expected `{}: <node name>` too, or no `{}`", o.port, o.param)));
        }
    }
    Ok(())
}

fn check_constraint(setting: &Setting, constraint: Constraint, v: f64, what: &str) -> Result<(), Diagnostic> {
    constraint.check(v).map_err(|expected| {
        Diagnostic::at(&setting.span, format!("{what} is {v}, which the physics does not allow")).label(format!("expected {expected}"))
    })
}
