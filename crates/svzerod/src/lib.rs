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

#![warn(missing_docs)]

mod blocks;
mod circuit;
mod export;
mod json;
mod output;

pub use blocks::{Probe, Variable};
pub use circuit::{Dim, Units};
pub use export::export;
pub use output::{run, steady_state, Output, RunError, Table};

use blocks::{Builder, Conn, InitRule};
use circuit::{Circuit, Render};
use circuitc_syntax::{Diagnostic, SourceFile};
use json::{Doc, Obj};
use std::collections::HashMap;
use std::sync::Arc;

/// An imported case: the circuit, how svZeroDSolver runs and writes it, and its variables.
pub struct Case {
    /// The circuit's name: the file's stem, with `_` for anything but ASCII letters and digits.
    pub circuit_name: String,
    /// The unit system the file's numbers are in.
    pub units: Units,
    circuit: Circuit,
    /// The cardiac period, s: the span of the boundary conditions' tables, `cardiac_period` or
    /// the closed-loop heart's (which must agree), else 1.
    pub period: f64,
    /// Cycles to run (`number_of_cardiac_cycles`, or as `use_cycle_to_cycle_error` computes).
    pub cycles: u32,
    /// Output times per cycle, both ends included (`number_of_time_pts_per_cardiac_cycle`).
    pub points_per_cycle: u32,
    /// Start from the steady solution with the tables at their means (`steady_initial`).
    pub steady_initial: bool,
    /// Write every cycle, not only the last (`output_all_cycles`).
    pub all_cycles: bool,
    /// Write one row per variable and time instead of per vessel (`output_variable_based`).
    pub variable_based: bool,
    /// Write each variable's mean over the output times only (`output_mean_only`).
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

/// How to map what svZeroDSolver's equations leave open to a choice.
#[derive(Clone, Copy, Debug, Default)]
pub struct Options {
    /// Map ClosedLoopHeartAndPulmonary's pulmonary compartment in the volume-conserving form
    /// instead of as svZeroDSolver writes it (which fills the left atrium with the right
    /// ventricle's outflow).
    pub conserve_volume: bool,
}

/// Read an svZeroDSolver file into a case (without the steady initial state: [`run`] and
/// [`Case::yaml`] compute it on demand through [`steady_state`]).
pub fn import(file: &Arc<SourceFile>, units: Units) -> Result<Case, Diagnostic> {
    import_with(file, units, Options::default())
}

/// [`import`] with the choices of [`Options`].
pub fn import_with(file: &Arc<SourceFile>, units: Units, options: Options) -> Result<Case, Diagnostic> {
    let doc = Doc::parse(file)?;
    let top = Obj::new(&doc, &doc.root, "", "the file")?;
    top.allow(TOP_KEYS)?;
    let stem = std::path::Path::new(&file.name).file_stem().and_then(|s| s.to_str()).unwrap_or("case");
    let name: String = stem.chars().map(|c| if c.is_ascii_alphanumeric() { c } else { '_' }).collect();
    let mut b = Builder {
        doc: &doc,
        units,
        circuit: Circuit { name: name.clone(), ..Circuit::default() },
        conns: Vec::new(),
        internal: Vec::new(),
        period: 1.0,
        junctions: Vec::new(),
        through: Vec::new(),
        inits: Vec::new(),
    };
    b.circuit.notes.push(format!("Imported from the svZeroDSolver file `{}` (units: {units:?}).", file.name));
    b.circuit.notes.push("Node `A__B` is svZeroDSolver's connection `A:B`; a NORMAL_JUNCTION's connections are its node.".into());
    let sim = top.obj("simulation_parameters", "`simulation_parameters`")?;
    b.period = period(&b, &top, sim.as_ref())?;
    let vessels = connect(&mut b, &top)?;
    map_blocks(&mut b, &top, &vessels, options)?;
    resolve_flows(&mut b);
    let mut case = settings(&b, &top, sim.as_ref(), name)?;
    case.init = initial_condition(&mut b, &top)?;
    let beats = !top.list("chambers")?.is_empty() || !top.list("closed_loop_blocks")?.is_empty();
    if beats && case.steady_initial {
        // svZeroDSolver's steady start (31 steps of T/10 with tables at their means) still beats
        // the chambers, whose activation is no table; in a closed loop it only moves blood around
        // and keeps its volume, which is all the periodic state depends on.
        case.steady_initial = false;
        b.circuit.notes.push(
            "steady_initial: the chambers keep beating in svZeroDSolver's steady start; this circuit starts from the initial condition (same blood volume) instead.".into(),
        );
    }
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
    // The closed-loop heart (SimulationParameters.cpp, create_closed_loop): block `CLH` between
    // the junctions J_heart_inlet (fed by every ClosedLoopRCR with closed_loop_outlet) and
    // J_heart_outlet (feeding its outlet_blocks).
    let closed = top.list("closed_loop_blocks")?;
    if closed.len() > 1 {
        return Err(Obj::new(b.doc, &closed[1], "", "a closed-loop block")?
            .err("closed_loop_type", "only one closed-loop block can be included")
            .label("expected one ClosedLoopHeartAndPulmonary, as svZeroDSolver allows"));
    }
    for c in closed {
        let o = Obj::new(b.doc, c, "", "a closed-loop block")?;
        o.allow(&["closed_loop_type", "outlet_blocks", "cardiac_cycle_period", "parameters"])?;
        let kind = o.str("closed_loop_type")?;
        if kind != "ClosedLoopHeartAndPulmonary" {
            return Err(unknown(&o, "closed_loop_type", kind, &["ClosedLoopHeartAndPulmonary"]));
        }
        add(b, "J_heart_inlet", "CLH");
        for bc in top.list("boundary_conditions")? {
            let v = bc.get("bc_values");
            let outlet = v.and_then(|v| v.get("closed_loop_outlet")).and_then(|x| x.as_bool()) == Some(true);
            // ClosedLoopRCR with closed_loop_outlet, and every closed-loop coronary, drain into the heart.
            let kind = bc.get("bc_type").and_then(|x| x.as_str());
            let coronary = matches!(kind, Some("ClosedLoopCoronaryLeft" | "ClosedLoopCoronaryRight"));
            if (kind == Some("ClosedLoopRCR") && outlet) || coronary {
                if let Some(name) = bc.get("bc_name").and_then(|x| x.as_str()) {
                    add(b, name, "J_heart_inlet");
                }
            }
        }
        add(b, "CLH", "J_heart_outlet");
        for x in o.list("outlet_blocks")? {
            add(b, "J_heart_outlet", x.as_str().ok_or_else(|| o.err("outlet_blocks", "block names must be strings"))?);
        }
        for j in ["J_heart_inlet", "J_heart_outlet"] {
            for c in b.conns.iter_mut().filter(|c| c.up == j || c.down == j) {
                c.node = j.to_string();
            }
            b.junctions.push(j.to_string());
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
    // A chamber without outflow inductance, or a vessel with neither resistance nor inductance,
    // holds one pressure at its inlet and outlet: both connections are one node (the chamber's name, else the junction's).
    for ch in top.list("chambers")? {
        let one_node = ch.get("type").and_then(|x| x.as_str()) == Some("LinearElastanceChamber");
        if let (true, Some(name)) = (one_node, ch.get("name").and_then(|x| x.as_str())) {
            merge_ends(b, name, Some(name));
        }
    }
    for (v, (_, name)) in top.list("vessels")?.iter().zip(&vessels) {
        let values = v.get("zero_d_element_values");
        let zero = |k: &str| values.and_then(|x| x.get(k)).and_then(|x| x.as_f64()).unwrap_or(0.0) == 0.0;
        let plain = v.get("zero_d_element_type").and_then(|x| x.as_str()) == Some("BloodVessel");
        if plain && zero("R_poiseuille") && zero("L") && zero("stenosis_coefficient") {
            merge_ends(b, name, None);
        }
    }
    for c in b.conns.clone() {
        b.circuit.node(&c.node);
    }
    Ok(vessels)
}

/// Make a block's inlet and outlet connections one node, named `name` or (without one) the
/// outlet's node unless only the inlet's is a junction. A block without exactly one of each
/// is left alone: its mapping reports it.
fn merge_ends(b: &mut Builder, block: &str, name: Option<&str>) {
    let (ins, outs) = b.ends(block);
    if ins.len() != 1 || outs.len() != 1 {
        return;
    }
    let (a, z) = (b.conns[ins[0]].node.clone(), b.conns[outs[0]].node.clone());
    let keep = match name {
        Some(n) => n.to_string(),
        None if a.contains("__") || z.contains("__") => {
            if z.contains("__") {
                a.clone()
            } else {
                z.clone()
            }
        }
        None => z.clone(),
    };
    for c in b.conns.iter_mut().filter(|c| c.node == a || c.node == z) {
        c.node = keep.clone();
    }
}

/// The flows of connections no block owns (a chamber's, a junction's towards one), from the
/// balance at a NORMAL_JUNCTION or a one-node block at one end, until nothing changes.
fn resolve_flows(b: &mut Builder) {
    loop {
        let mut changed = false;
        for k in 0..b.conns.len() {
            if b.conns[k].flow.is_some() {
                continue;
            }
            let probe = junction_balance(b, k, &b.conns[k].up, true)
                .or_else(|| junction_balance(b, k, &b.conns[k].down, false))
                .or_else(|| through_balance(b, &b.conns[k].up, true))
                .or_else(|| through_balance(b, &b.conns[k].down, false));
            if let Some(p) = probe {
                b.conns[k].flow = Some(p);
                changed = true;
            }
        }
        if !changed {
            return;
        }
    }
}

/// Connection `k` leaves (`outlet`) or enters junction `j`: its flow is what the others bring
/// in less what they take out, once all of those are known.
fn junction_balance(b: &Builder, k: usize, j: &str, outlet: bool) -> Option<Probe> {
    if !b.junctions.iter().any(|n| n == j) {
        return None;
    }
    let (ins, outs) = b.ends(j);
    let mut terms = Vec::new();
    for (list, sign) in [(&ins, 1.0), (&outs, -1.0)] {
        for &c in list.iter().filter(|&&c| c != k) {
            terms.push((if outlet { sign } else { -sign }, b.conns[c].flow.clone()?));
        }
    }
    Some(Probe::Sum(terms))
}

/// Connection `k` is the outlet (`outlet`) or inlet of a one-node block: inflow - outflow is
/// the rate of the block's state.
fn through_balance(b: &Builder, block: &str, outlet: bool) -> Option<Probe> {
    let (_, rate) = b.through.iter().find(|(n, _)| n == block)?;
    let (ins, outs) = b.ends(block);
    let other = if outlet { *ins.first()? } else { *outs.first()? };
    let mut terms = vec![(1.0, b.conns[other].flow.clone()?)];
    if let Some((state, factor)) = rate {
        terms.push((if outlet { -1.0 } else { 1.0 }, Probe::Rate { state: state.clone(), factor: *factor }));
    }
    Some(Probe::Sum(terms))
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
fn map_blocks(b: &mut Builder, top: &Obj, vessels: &[(i64, String)], options: Options) -> Result<(), Diagnostic> {
    for (v, (_, name)) in top.list("vessels")?.iter().zip(vessels) {
        let o = Obj::new(b.doc, v, name, &format!("vessel `{name}`"))?;
        let kind = o.str("zero_d_element_type")?;
        let values = o
            .obj("zero_d_element_values", &format!("`zero_d_element_values` of `{name}`"))?
            .ok_or_else(|| o.err("", format!("vessel `{name}` has no `zero_d_element_values`")))?;
        match kind {
            "BloodVessel" => blocks::blood_vessel(b, &values, name)?,
            "BloodVesselCRL" => blocks::blood_vessel_crl(b, &values, name)?,
            "BloodVesselRC" => blocks::blood_vessel_rc(b, &values, name)?,
            other => return Err(unknown(&o, "zero_d_element_type", other, &["BloodVessel", "BloodVesselCRL", "BloodVesselRC"])),
        }
    }
    for j in top.list("junctions")? {
        let name = j.get("junction_name").and_then(|x| x.as_str()).unwrap_or_default().to_string();
        let o = Obj::new(b.doc, j, &name, &format!("junction `{name}`"))?;
        match o.str("junction_type")? {
            "NORMAL_JUNCTION" => {
                blocks::normal_junction(&o)?;
                b.junctions.push(name.clone());
            }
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
            "PiecewiseValve" => blocks::piecewise_valve(b, &o, &p, &name)?,
            other => return Err(unknown(&o, "type", other, &["ValveTanh", "PiecewiseValve"])),
        }
    }
    for ch in top.list("chambers")? {
        let o = Obj::new(b.doc, ch, "", "a chamber")?;
        let name = o.str("name")?.to_string();
        let o = Obj::new(b.doc, ch, &name, &format!("chamber `{name}`"))?;
        o.allow(&["name", "type", "values", "activation_function"])?;
        identifier(&o, &name, "name")?;
        let v = o.obj("values", &format!("`values` of `{name}`"))?.ok_or_else(|| o.err("", format!("chamber `{name}` has no `values`")))?;
        match o.str("type")? {
            kind @ ("LinearElastanceChamber" | "ChamberElastanceInductor" | "ChamberElastanceInductorExponential") => {
                blocks::chamber(b, &o, &v, &name, kind)?
            }
            other => {
                return Err(unknown(
                    &o,
                    "type",
                    other,
                    &["LinearElastanceChamber", "ChamberElastanceInductor", "ChamberElastanceInductorExponential"],
                ))
            }
        }
    }
    // The closed-loop heart's parameters: the closed-loop coronaries read iml and imr there.
    let heart = match top.list("closed_loop_blocks")?.first() {
        Some(c) => Obj::new(b.doc, c, "", "the closed-loop heart")?.obj("parameters", "`parameters` of the closed-loop heart")?,
        None => None,
    };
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
            "ClosedLoopRCR" => blocks::closed_loop_rcr_bc(b, &o, &v, &name)?,
            kind @ ("ClosedLoopCoronaryLeft" | "ClosedLoopCoronaryRight") => {
                blocks::closed_loop_coronary_bc(b, &o, &v, &name, kind == "ClosedLoopCoronaryLeft", heart.as_ref())?
            }
            other => {
                let known = [
                    "FLOW",
                    "PRESSURE",
                    "RESISTANCE",
                    "RCR",
                    "CORONARY",
                    "ClosedLoopRCR",
                    "ClosedLoopCoronaryLeft",
                    "ClosedLoopCoronaryRight",
                ];
                return Err(unknown(&o, "bc_type", other, &known));
            }
        }
    }
    for c in top.list("closed_loop_blocks")? {
        let o = Obj::new(b.doc, c, "", "the closed-loop heart")?;
        let p = o
            .obj("parameters", "`parameters` of the closed-loop heart")?
            .ok_or_else(|| o.err("closed_loop_type", "the closed-loop heart has no `parameters`"))?;
        blocks::closed_loop_heart(b, &o, &p, !options.conserve_volume)?;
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
    let mut declared = sim.map(|s| s.num("cardiac_period")).transpose()?.flatten();
    // The closed-loop heart's own period (svZeroDSolver requires the two equal).
    if let Some(c) = top.list("closed_loop_blocks")?.first() {
        let o = Obj::new(b.doc, c, "", "the closed-loop heart")?;
        if let Some(t) = o.num("cardiac_cycle_period")? {
            if declared.is_some_and(|d| d != t) {
                return Err(o
                    .err("cardiac_cycle_period", format!("`cardiac_cycle_period` = {t} s disagrees with `cardiac_period`"))
                    .label("expected them equal, as svZeroDSolver does"));
            }
            declared = Some(t);
        }
    }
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

/// The initial state `initial_condition` gives, in internal units: each state an svZeroDSolver
/// variable sets, the unnamed ones at `pressure_all` / `flow_all` or 0 (Solver's
/// load_initial_condition). svZeroDSolver ignores names that are no variable of the model, and
/// so does this (listed in the circuit's notes); algebraic variables (a node's pressure without
/// a capacitor) are not states here and enter only through the capacitors they set.
fn initial_condition(b: &mut Builder, top: &Obj) -> Result<HashMap<String, f64>, Diagnostic> {
    let Some(ic) = top.obj("initial_condition", "`initial_condition`")? else { return Ok(HashMap::new()) };
    let mut known: Vec<String> =
        b.conns.iter().flat_map(|c| [format!("flow:{}:{}", c.up, c.down), format!("pressure:{}:{}", c.up, c.down)]).collect();
    known.extend(b.internal.iter().map(|v| v.name.clone()));
    let (p_all, q_all) = (ic.num("pressure_all")?, ic.num("flow_all")?);
    let mut ignored = Vec::new();
    for k in ic.map.keys() {
        if k == "pressure_all" || k == "flow_all" || k.starts_with('_') {
            continue;
        }
        ic.num(k)?;
        if !known.iter().any(|n| n == k) {
            ignored.push(k.clone());
        }
    }
    let value = |name: &str| -> Result<f64, Diagnostic> {
        if let Some(x) = ic.num(name)? {
            return Ok(x);
        }
        Ok(if name.starts_with("pressure:") {
            p_all
        } else if name.starts_with("flow:") {
            q_all
        } else {
            None
        }
        .unwrap_or(0.0))
    };
    let mut init = HashMap::new();
    for (state, rule) in &b.inits {
        let x = match rule {
            InitRule::Var { name, dim } => b.units.to_internal(*dim, value(name)?),
            InitRule::Capacitor { p_in, q_in, r, s } => {
                let q = value(q_in)?;
                b.units.to_internal(Dim::Pressure, value(p_in)? - (r + s * q.abs()) * q)
            }
        };
        init.insert(state.clone(), x);
    }
    if !ignored.is_empty() {
        b.circuit.notes.push(format!(
            "initial_condition names {}, which are no variables of this model: svZeroDSolver ignores them, and so does this import.",
            ignored.join(", ")
        ));
    }
    Ok(init)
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
