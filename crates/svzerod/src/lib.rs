//! svZeroDSolver (SimVascular) input files as circuitc circuits.
//!
//! [`import`] reads an svZeroDSolver JSON file and builds the circuit as circuitc YAML (so the
//! netlist is exactly what the YAML reader makes of it), keeping names: a connection `A:B`
//! between two blocks becomes node `A__B` (a NORMAL_JUNCTION's connections are one node named
//! after the junction), a vessel `V` becomes element `V` (its resistance; `V_C`, `V_L` its
//! capacitor and inductor), a boundary condition `BC` element `BC`. Every svZeroDSolver output
//! variable (`pressure:A:B`, `flow:A:B`, `pressure_c:OUT`) is listed with the circuit quantity
//! it is, so [`run`] can write svZeroDSolver's own output layout. The files carry no units:
//! [`Units`] names the system the bare numbers are in.

mod blocks;
mod circuit;
mod export;
mod json;
mod output;

pub use blocks::{Probe, Variable};
pub use circuit::{Dim, Units};
pub use export::export;
pub use output::{run, steady_state, Output, RunError, Table};

use blocks::{Builder, Conn};
use circuit::{Circuit, Render};
use circuitc_syntax::{Diagnostic, SourceFile};
use json::{Doc, Obj};
use std::collections::HashMap;
use std::sync::Arc;

/// An imported case: the circuit, how svZeroDSolver runs and writes it, and its variables.
pub struct Case {
    pub circuit_name: String,
    pub units: Units,
    circuit: Circuit,
    pub period: f64,
    pub cycles: u32,
    pub points_per_cycle: u32,
    pub steady_initial: bool,
    pub all_cycles: bool,
    pub variable_based: bool,
    pub mean_only: bool,
    /// Every output variable, in svZeroDSolver's order (connections, then block internals).
    pub variables: Vec<Variable>,
    /// Each vessel: name and the indices of flow_in, flow_out, pressure_in, pressure_out in
    /// `variables` (the vessel-based layout).
    pub vessels: Vec<(String, [usize; 4])>,
    /// The initial state (`init:`), in internal units, by state name (`V_C.P`).
    pub init: HashMap<String, f64>,
    /// The source file, for errors about the run.
    pub file: Arc<SourceFile>,
}

const TOP_KEYS: &[&str] = &[
    "simulation_parameters",
    "boundary_conditions",
    "vessels",
    "junctions",
    "valves",
    "chambers",
    "closed_loop_blocks",
    "initial_condition",
];

const SIM_KEYS: &[&str] = &[
    "number_of_cardiac_cycles",
    "number_of_time_pts_per_cardiac_cycle",
    "output_all_cycles",
    "steady_initial",
    "cardiac_period",
    "absolute_tolerance",
    "output_variable_based",
    "output_mean_only",
    "output_derivative",
    "rho_infty",
    "maximum_nonlinear_iterations",
    "use_cycle_to_cycle_error",
    "sim_cycle_to_cycle_percent_error",
];

/// Read an svZeroDSolver file into a case (without the steady initial state: [`run`] and
/// [`Case::yaml`] compute it on demand through [`steady_state`]).
pub fn import(file: &Arc<SourceFile>, units: Units) -> Result<Case, Diagnostic> {
    let doc = Doc::parse(file)?;
    let top = Obj::new(&doc, &doc.root, "", "the file")?;
    top.allow(TOP_KEYS)?;
    for key in ["chambers", "closed_loop_blocks"] {
        if let Some(first) = top.list(key)?.first() {
            let name = ["name", "closed_loop_type", "type"].iter().find_map(|k| first.get(*k).and_then(|v| v.as_str())).unwrap_or(key);
            return Err(doc.error(name, "", format!("`{key}` (here `{name}`) are not mapped yet")).label(
                "circuitc's chamber kinds mirror these blocks (see `circuitc elements`), but this importer does not translate them yet",
            ));
        }
    }
    let stem = std::path::Path::new(&file.name).file_stem().and_then(|s| s.to_str()).unwrap_or("case");
    let name: String = stem.chars().map(|c| if c.is_ascii_alphanumeric() { c } else { '_' }).collect();
    let mut b = Builder {
        doc: &doc,
        units,
        circuit: Circuit { name: name.clone(), ..Circuit::default() },
        conns: Vec::new(),
        internal: Vec::new(),
    };
    b.circuit.notes.push(format!("Imported from the svZeroDSolver file `{}` (units: {units:?}).", file.name));
    b.circuit.notes.push("Node `A__B` is svZeroDSolver's connection `A:B`; a NORMAL_JUNCTION's connections are its node.".into());
    let vessels = connect(&mut b, &top)?;
    map_blocks(&mut b, &top, &vessels)?;
    let sim = top.obj("simulation_parameters", "`simulation_parameters`")?;
    let mut case = settings(&b, &top, sim.as_ref(), name)?;
    case.variables = variables(&b)?;
    case.vessels = vessel_outputs(&b, &case.variables, &vessels);
    case.circuit = b.circuit;
    Ok(case)
}

/// Block names of the vessels by id, checking names can be circuitc names.
fn vessel_names(b: &Builder, top: &Obj) -> Result<Vec<(i64, String)>, Diagnostic> {
    let mut out = Vec::new();
    for v in top.list("vessels")? {
        let o = Obj::new(b.doc, v, "", "a vessel")?;
        let name = o.str("vessel_name")?.to_string();
        identifier(&o, &name, "vessel_name")?;
        let id = o
            .get("vessel_id")
            .and_then(|x| x.as_i64())
            .ok_or_else(|| o.err("vessel_name", format!("vessel `{name}` has no integer `vessel_id`")))?;
        out.push((id, name));
    }
    Ok(out)
}

fn identifier(o: &Obj, name: &str, key: &str) -> Result<(), Diagnostic> {
    let ok = name.chars().next().is_some_and(|c| c.is_ascii_alphabetic() || c == '_')
        && name.chars().all(|c| c.is_ascii_alphanumeric() || c == '_');
    if ok && !name.contains("__") && name != "ground" {
        Ok(())
    } else {
        Err(o
            .err(key, format!("`{name}` cannot be a circuitc name"))
            .label("expected letters, digits and single `_`, starting with a letter"))
    }
}

/// Every connection between blocks, in svZeroDSolver's order (vessel BCs, junctions, valves);
/// a NORMAL_JUNCTION's connections share its node.
fn connect(b: &mut Builder, top: &Obj) -> Result<Vec<(i64, String)>, Diagnostic> {
    let vessels = vessel_names(b, top)?;
    let add = |b: &mut Builder, up: &str, down: &str| {
        if b.conn(up, down).is_none() {
            b.conns.push(Conn { up: up.into(), down: down.into(), node: format!("{up}__{down}"), flow: None });
        }
    };
    for (v, (_, name)) in top.list("vessels")?.iter().zip(&vessels) {
        let o = Obj::new(b.doc, v, name, &format!("vessel `{name}`"))?;
        o.allow(&["vessel_id", "vessel_name", "vessel_length", "zero_d_element_type", "zero_d_element_values", "boundary_conditions"])?;
        if let Some(bcs) = o.obj("boundary_conditions", &format!("`boundary_conditions` of `{name}`"))? {
            bcs.allow(&["inlet", "outlet"])?;
            if let Some(Some(bc)) = bcs.get("inlet").map(|x| x.as_str()) {
                add(b, bc, name);
            }
            if let Some(Some(bc)) = bcs.get("outlet").map(|x| x.as_str()) {
                add(b, name, bc);
            }
        }
    }
    for j in top.list("junctions")? {
        let o = Obj::new(b.doc, j, "", "a junction")?;
        let name = o.str("junction_name")?.to_string();
        let o = Obj::new(b.doc, j, &name, &format!("junction `{name}`"))?;
        identifier(&o, &name, "junction_name")?;
        let (ins, outs) = (junction_ends(&o, &vessels, "inlet")?, junction_ends(&o, &vessels, "outlet")?);
        for v in &ins {
            add(b, v, &name);
        }
        for v in &outs {
            add(b, &name, v);
        }
        if o.str("junction_type")? == "NORMAL_JUNCTION" {
            for c in b.conns.iter_mut().filter(|c| c.up == name || c.down == name) {
                c.node = name.clone();
            }
        }
    }
    for v in top.list("valves")? {
        let o = Obj::new(b.doc, v, "", "a valve")?;
        let name = o.str("name")?.to_string();
        let o = Obj::new(b.doc, v, &name, &format!("valve `{name}`"))?;
        identifier(&o, &name, "name")?;
        let p = o.obj("params", &format!("`params` of `{name}`"))?.ok_or_else(|| o.err("", format!("valve `{name}` has no `params`")))?;
        add(b, p.str("upstream_block")?, &name);
        add(b, &name, p.str("downstream_block")?);
    }
    for c in b.conns.clone() {
        b.circuit.node(&c.node);
    }
    Ok(vessels)
}

/// A junction's inlet or outlet block names, from `inlet_vessels` (ids) or `inlet_blocks`.
fn junction_ends(o: &Obj, vessels: &[(i64, String)], end: &str) -> Result<Vec<String>, Diagnostic> {
    let ids = format!("{end}_vessels");
    let mut out = Vec::new();
    for x in o.list(&ids)? {
        let id = x.as_i64().ok_or_else(|| o.err(&ids, format!("`{ids}` must list vessel ids")))?;
        let v =
            vessels.iter().find(|v| v.0 == id).ok_or_else(|| o.err(&ids, format!("`{ids}` names vessel id {id}, which no vessel has")))?;
        out.push(v.1.clone());
    }
    for x in o.list(&format!("{end}_blocks"))? {
        out.push(x.as_str().ok_or_else(|| o.err(&format!("{end}_blocks"), "block names must be strings"))?.to_string());
    }
    Ok(out)
}

/// Map every block, vessels first (they own the flows of their connections).
fn map_blocks(b: &mut Builder, top: &Obj, vessels: &[(i64, String)]) -> Result<(), Diagnostic> {
    for (v, (_, name)) in top.list("vessels")?.iter().zip(vessels) {
        let o = Obj::new(b.doc, v, name, &format!("vessel `{name}`"))?;
        let kind = o.str("zero_d_element_type")?;
        let values = o
            .obj("zero_d_element_values", &format!("`zero_d_element_values` of `{name}`"))?
            .ok_or_else(|| o.err("", format!("vessel `{name}` has no `zero_d_element_values`")))?;
        match kind {
            "BloodVessel" => blocks::blood_vessel(b, &values, name)?,
            "BloodVesselCRL" => blocks::blood_vessel_crl(b, &values, name)?,
            other => return Err(unknown(&o, "zero_d_element_type", other, &["BloodVessel", "BloodVesselCRL"])),
        }
    }
    for j in top.list("junctions")? {
        let name = j.get("junction_name").and_then(|x| x.as_str()).unwrap_or_default().to_string();
        let o = Obj::new(b.doc, j, &name, &format!("junction `{name}`"))?;
        match o.str("junction_type")? {
            "NORMAL_JUNCTION" => blocks::normal_junction(&o)?,
            "BloodVesselJunction" => blocks::blood_vessel_junction(b, &o, &name)?,
            other => return Err(unknown(&o, "junction_type", other, &["NORMAL_JUNCTION", "BloodVesselJunction"])),
        }
    }
    for v in top.list("valves")? {
        let name = v.get("name").and_then(|x| x.as_str()).unwrap_or_default().to_string();
        let o = Obj::new(b.doc, v, &name, &format!("valve `{name}`"))?;
        o.allow(&["name", "type", "params"])?;
        let p = o.obj("params", &format!("`params` of `{name}`"))?.ok_or_else(|| o.err("", "no params"))?;
        match o.str("type")? {
            "ValveTanh" => blocks::valve_tanh(b, &o, &p, &name)?,
            other => return Err(unknown(&o, "type", other, &["ValveTanh"])),
        }
    }
    for bc in top.list("boundary_conditions")? {
        let o = Obj::new(b.doc, bc, "", "a boundary condition")?;
        let name = o.str("bc_name")?.to_string();
        let o = Obj::new(b.doc, bc, &name, &format!("boundary condition `{name}`"))?;
        o.allow(&["bc_name", "bc_type", "bc_values"])?;
        identifier(&o, &name, "bc_name")?;
        let v =
            o.obj("bc_values", &format!("`bc_values` of `{name}`"))?.ok_or_else(|| o.err("", format!("`{name}` has no `bc_values`")))?;
        match o.str("bc_type")? {
            "FLOW" => blocks::flow_bc(b, &o, &v, &name)?,
            "PRESSURE" => blocks::pressure_bc(b, &o, &v, &name)?,
            "RESISTANCE" => blocks::resistance_bc(b, &o, &v, &name)?,
            "RCR" => blocks::rcr_bc(b, &o, &v, &name)?,
            "CORONARY" => blocks::coronary_bc(b, &o, &v, &name)?,
            other => return Err(unknown(&o, "bc_type", other, &["FLOW", "PRESSURE", "RESISTANCE", "RCR", "CORONARY"])),
        }
    }
    Ok(())
}

fn unknown(o: &Obj, key: &str, written: &str, known: &[&str]) -> Diagnostic {
    o.err(key, format!("unknown or unmapped {key} `{written}` in {}", o.what))
        .label(format!("expected one of: {}", known.join(", ")))
        .suggest(written, known.iter().copied())
}

/// The cardiac period as svZeroDSolver finds it: from the tables (their span), else
/// `cardiac_period`, else 1 s; a table and `cardiac_period` that disagree are an error.
fn period(b: &Builder, top: &Obj, sim: Option<&Obj>) -> Result<f64, Diagnostic> {
    let mut spans = Vec::new();
    for bc in top.list("boundary_conditions")? {
        if let Some(t) = bc.get("bc_values").and_then(|v| v.get("t")).and_then(|t| t.as_array()) {
            let t: Vec<f64> = t.iter().filter_map(|x| x.as_f64()).collect();
            if t.len() >= 2 {
                spans.push(t[t.len() - 1] - t[0]);
            }
        }
    }
    let declared = sim.map(|s| s.num("cardiac_period")).transpose()?.flatten();
    let table = spans.first().copied();
    if let Some(t) = table {
        if spans.iter().any(|s| (s - t).abs() > 1e-12 * t) {
            return Err(b.doc.error("t", "", "the tables of this file have different periods").label("expected one cardiac period"));
        }
        if let Some(d) = declared.filter(|d| (d - t).abs() > 1e-12 * t) {
            let s = sim.expect("declared comes from sim");
            return Err(s
                .err("cardiac_period", format!("`cardiac_period` = {d} s disagrees with the tables' period {t} s"))
                .label("expected them equal, as svZeroDSolver does"));
        }
    }
    Ok(table.or(declared).unwrap_or(1.0))
}

fn settings(b: &Builder, top: &Obj, sim: Option<&Obj>, name: String) -> Result<Case, Diagnostic> {
    if let Some(s) = sim {
        s.allow(SIM_KEYS)?;
        if s.bool_or("output_derivative", false)? {
            return Err(s
                .err("output_derivative", "`output_derivative` is not supported")
                .label("expected it false or absent: circuitc writes values, not their time derivatives"));
        }
    }
    let int =
        |key: &str, default: f64| -> Result<f64, Diagnostic> { Ok(sim.map(|s| s.num_or(key, default)).transpose()?.unwrap_or(default)) };
    let flag =
        |key: &str, default: bool| -> Result<bool, Diagnostic> { Ok(sim.map(|s| s.bool_or(key, default)).transpose()?.unwrap_or(default)) };
    let period = period(b, top, sim)?;
    let mut cycles = int("number_of_cardiac_cycles", 1.0)?;
    let points = int("number_of_time_pts_per_cardiac_cycle", 101.0)?;
    if flag("use_cycle_to_cycle_error", false)? {
        // svZeroDSolver's rule with Windkessels (Pfaller 2021, eq. 21): enough cycles for the
        // largest RC time constant to decay to the tolerance.
        let tol = int("sim_cycle_to_cycle_percent_error", 1.0)? / 100.0;
        let tau = largest_windkessel_tau(b, top)?;
        if tau > 0.0 {
            cycles = (-tau / period * tol.ln()).ceil();
        }
    }
    if top.get("initial_condition").is_some() {
        return Err(top.err("initial_condition", "`initial_condition` is not mapped yet").label("expected a file without one"));
    }
    Ok(Case {
        circuit_name: name,
        units: b.units,
        circuit: Circuit::default(),
        period,
        cycles: cycles.max(1.0) as u32,
        points_per_cycle: points.max(2.0) as u32,
        steady_initial: flag("steady_initial", true)?,
        all_cycles: flag("output_all_cycles", false)?,
        variable_based: flag("output_variable_based", false)?,
        mean_only: flag("output_mean_only", false)?,
        variables: Vec::new(),
        vessels: Vec::new(),
        init: HashMap::new(),
        file: b.doc.file.clone(),
    })
}

/// The largest Rd C of the file's RCR boundary conditions.
fn largest_windkessel_tau(b: &Builder, top: &Obj) -> Result<f64, Diagnostic> {
    let mut tau: f64 = 0.0;
    for bc in top.list("boundary_conditions")? {
        if bc.get("bc_type").and_then(|x| x.as_str()) == Some("RCR") {
            let v = Obj::new(b.doc, &bc["bc_values"], "", "RCR values")?;
            tau = tau.max(v.num_or("Rd", 0.0)? * v.num_or("C", 0.0)?);
        }
    }
    Ok(tau)
}

/// `pressure:A:B` and `flow:A:B` of every connection, then the blocks' internal variables.
fn variables(b: &Builder) -> Result<Vec<Variable>, Diagnostic> {
    let mut out = Vec::new();
    for c in &b.conns {
        let flow = c.flow.clone().ok_or_else(|| {
            b.doc
                .error(&c.up, "", format!("no block defines the flow of the connection `{}:{}`", c.up, c.down))
                .label("expected a vessel or valve at one end")
        })?;
        out.push(Variable { name: format!("flow:{}:{}", c.up, c.down), probe: flow, dim: Dim::Flow });
        out.push(Variable { name: format!("pressure:{}:{}", c.up, c.down), probe: Probe::Pressure(c.node.clone()), dim: Dim::Pressure });
    }
    out.extend(b.internal.iter().cloned());
    Ok(out)
}

fn vessel_outputs(b: &Builder, vars: &[Variable], vessels: &[(i64, String)]) -> Vec<(String, [usize; 4])> {
    let find = |n: &str| vars.iter().position(|v| v.name == n).unwrap_or(0);
    vessels
        .iter()
        .filter_map(|(_, v)| {
            let (ins, outs) = b.ends(v);
            let (a, z) = (&b.conns[*ins.first()?], &b.conns[*outs.first()?]);
            let (i, o) = (format!("{}:{}", a.up, a.down), format!("{}:{}", z.up, z.down));
            Some((
                v.clone(),
                [find(&format!("flow:{i}")), find(&format!("flow:{o}")), find(&format!("pressure:{i}")), find(&format!("pressure:{o}"))],
            ))
        })
        .collect()
}

impl Case {
    /// The circuit as circuitc YAML with the case's simulation settings and initial state.
    pub fn yaml(&self) -> String {
        let dt = self.period / f64::from(self.points_per_cycle - 1);
        let sim = vec![
            ("period".to_string(), format!("{:?} s", self.period)),
            ("cycles".to_string(), self.cycles.to_string()),
            ("output_step".to_string(), format!("{dt:?} s")),
            ("rtol".to_string(), "1e-9".to_string()),
            ("atol".to_string(), "1e-10".to_string()),
        ];
        self.circuit.yaml(&Render { units: Some(self.units), steady: false, init: &self.init, simulation: &sim })
    }

    /// The steady variant `steady_initial` starts from: tables at their plain mean, run for one
    /// period with every compliance and inertance a billion times smaller, which reaches the
    /// steady solution exactly. svZeroDSolver (Solver::setup_initial, Model::to_steady) instead
    /// takes 31 generalized-alpha steps of T/10 with the means and its Windkessel capacitors at
    /// zero, from the zero state: the same state wherever its vessels' own time constants are
    /// short against those 3.1 periods.
    pub fn steady_yaml(&self) -> String {
        let sim = vec![
            ("duration".to_string(), format!("{:?} s", self.period)),
            ("output_step".to_string(), format!("{:?} s", self.period / 10.0)),
            ("rtol".to_string(), "1e-10".to_string()),
            ("atol".to_string(), "1e-12".to_string()),
        ];
        self.circuit.yaml(&Render { units: Some(self.units), steady: true, init: &HashMap::new(), simulation: &sim })
    }

    /// The circuit read back as a netlist, the way the YAML reader reads any circuit file.
    pub fn netlist(&self, yaml: &str) -> Result<circuitc_model::Netlist, circuitc_syntax::Diagnostics> {
        let file = SourceFile::new(format!("{} (imported)", self.file.name), yaml.to_string());
        let ast = circuitc_syntax::parse_circuit_yaml(&file)?;
        circuitc_model::Netlist::from_ast(&ast)
    }
}
