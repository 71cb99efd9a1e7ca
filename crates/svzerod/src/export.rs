//! A circuit built from the mappable subset, back as an svZeroDSolver file: the inverse of
//! the importer for vessels (R or stenosis, C, L), NORMAL_JUNCTIONs, tanh valves and the FLOW,
//! PRESSURE, RESISTANCE and RCR boundary conditions, named as the importer names them. Anything
//! else is an error naming the element.

use crate::circuit::{Dim, Units};
use circuitc_syntax::{CircuitAst, Diagnostic, ElementAst, Spanned, Tree};
use serde_json::{json, Map, Value};
use std::collections::HashMap;

struct Ex<'a> {
    units: Units,
    by_name: HashMap<&'a str, &'a ElementAst>,
    used: Vec<&'a str>,
}

fn scalar<'a>(el: &'a ElementAst, key: &str) -> Result<&'a Spanned<Tree>, Diagnostic> {
    el.field(key).ok_or_else(|| Diagnostic::at(&el.name.span, format!("`{}` has no `{key}`", el.name.value)))
}

fn text(v: &Spanned<Tree>) -> &str {
    match &v.value {
        Tree::Scalar(s) => s,
        _ => "",
    }
}

impl<'a> Ex<'a> {
    fn port(&self, el: &ElementAst, key: &str) -> Result<String, Diagnostic> {
        Ok(text(scalar(el, key)?).to_string())
    }

    /// A value as the importer writes it: a number in the file's unit, or a table of them.
    fn value(&self, el: &ElementAst, key: &str, dim: Dim) -> Result<Value, Diagnostic> {
        let v = scalar(el, key)?;
        let s = text(v).trim();
        let unit = self.units.unit(dim);
        let bad = || {
            Diagnostic::at(&v.span, format!("`{}.{key}` = `{s}` is not a number in {unit}", el.name.value))
                .label(format!("expected a number or a table in `{unit}` ({:?} units), as `circuitc import` writes them", self.units))
        };
        if let Some(inner) = s.strip_prefix("table([").and_then(|r| r.strip_suffix(')')) {
            let (times, rest) = inner.split_once("] s, [").ok_or_else(bad)?;
            let (values, _) = rest.split_once(&format!("] {unit}, period")).ok_or_else(bad)?;
            let list = |l: &str| l.split(',').map(|x| x.trim().parse::<f64>()).collect::<Result<Vec<f64>, _>>();
            return Ok(json!({"t": list(times).map_err(|_| bad())?, "y": list(values).map_err(|_| bad())?}));
        }
        let number = if unit.is_empty() { Some(s) } else { s.strip_suffix(unit).map(str::trim) };
        number.and_then(|n| n.parse::<f64>().ok()).map(Value::from).ok_or_else(bad)
    }

    fn take(&mut self, name: &str) -> Option<&'a ElementAst> {
        let el = self.by_name.get(name).copied()?;
        self.used.push(&el.name.value);
        Some(el)
    }

    fn kind(&self, name: &str) -> Option<&str> {
        self.by_name.get(name).map(|e| e.kind.value.as_str())
    }
}

/// Put a value into `bc_values` as svZeroDSolver has it: a number, or a list with `t`.
fn put(values: &mut Map<String, Value>, key: &str, v: Value) {
    match v {
        Value::Object(o) => {
            values.insert("t".into(), o["t"].clone());
            values.insert(key.into(), o["y"].clone());
        }
        v => {
            values.insert(key.into(), v);
        }
    }
}

/// The svZeroDSolver file of a circuit written the way `circuitc import` writes one.
pub fn export(ast: &CircuitAst, units: Units) -> Result<String, Diagnostic> {
    let by_name = ast.elements.iter().map(|e| (e.name.value.as_str(), e)).collect();
    let mut ex = Ex { units, by_name, used: Vec::new() };
    let mut vessels = Vec::new();
    let mut ends: HashMap<String, (Vec<i64>, Vec<i64>)> = HashMap::new();
    let mut vessel_bcs: Vec<Map<String, Value>> = Vec::new();
    for el in &ast.elements {
        if let Some(v) = vessel(&mut ex, el, vessels.len() as i64, &mut ends, &mut vessel_bcs)? {
            vessels.push(v);
        }
    }
    let mut bcs = Vec::new();
    for el in &ast.elements {
        if let Some(b) = boundary(&mut ex, el)? {
            bcs.push(b);
        }
    }
    let mut valves = Vec::new();
    for el in ast.elements.iter().filter(|e| e.kind.value == "tanh_valve") {
        ex.used.push(&el.name.value);
        let (from, to) = (ex.port(el, "from")?, ex.port(el, "to")?);
        let up = from.strip_suffix(&format!("__{}", el.name.value)).unwrap_or(&from).to_string();
        let down = to.strip_prefix(&format!("{}__", el.name.value)).unwrap_or(&to).to_string();
        let (rmax, rmin, k) =
            (ex.value(el, "Rmax", Dim::Resistance)?, ex.value(el, "Rmin", Dim::Resistance)?, ex.value(el, "k", Dim::PerPressure)?);
        let params = json!({"Rmax": rmax, "Rmin": rmin, "Steepness": k, "upstream_block": up, "downstream_block": down});
        valves.push(json!({"type": "ValveTanh", "name": el.name.value, "params": params}));
    }
    if let Some(el) = ast.elements.iter().find(|e| !ex.used.contains(&e.name.value.as_str())) {
        return Err(Diagnostic::at(&el.name.span, format!("element `{}` ({}) has no svZeroDSolver block", el.name.value, el.kind.value))
            .label("expected only the subset export writes: vessels, NORMAL_JUNCTION nodes, tanh valves, FLOW, PRESSURE, RESISTANCE and RCR conditions (chambers, closed-loop blocks and coronary conditions are import-only)"));
    }
    for (v, bc) in vessels.iter_mut().zip(vessel_bcs) {
        if !bc.is_empty() {
            v["boundary_conditions"] = Value::Object(bc);
        }
    }
    let junctions: Vec<Value> = ast
        .nodes
        .iter()
        .filter_map(|n| {
            ends.get(&n.value).map(
                |(i, o)| json!({"junction_name": n.value, "junction_type": "NORMAL_JUNCTION", "inlet_vessels": i, "outlet_vessels": o}),
            )
        })
        .collect();
    let mut doc = Map::new();
    doc.insert("simulation_parameters".into(), simulation(ast)?);
    doc.insert("boundary_conditions".into(), Value::Array(bcs));
    doc.insert("vessels".into(), Value::Array(vessels));
    if !junctions.is_empty() {
        doc.insert("junctions".into(), Value::Array(junctions));
    }
    if !valves.is_empty() {
        doc.insert("valves".into(), Value::Array(valves));
    }
    Ok(serde_json::to_string_pretty(&Value::Object(doc)).unwrap_or_default() + "\n")
}

/// A vessel `V`: its resistor or stenosis, with `V_C` and `V_L` when it has C and L.
fn vessel<'a>(
    ex: &mut Ex<'a>,
    el: &'a ElementAst,
    id: i64,
    ends: &mut HashMap<String, (Vec<i64>, Vec<i64>)>,
    bcs: &mut Vec<Map<String, Value>>,
) -> Result<Option<Value>, Diagnostic> {
    let name = el.name.value.as_str();
    if !matches!(el.kind.value.as_str(), "resistor" | "stenosis") || is_bc_resistor(ex, el)? {
        return Ok(None);
    }
    ex.used.push(name);
    let mut values = Map::new();
    values.insert("R_poiseuille".into(), ex.value(el, "R", Dim::Resistance)?);
    if el.kind.value == "stenosis" {
        values.insert("stenosis_coefficient".into(), ex.value(el, "K", Dim::Quadratic)?);
    }
    let (n_in, mut n_out) = (ex.port(el, "from")?, ex.port(el, "to")?);
    if let Some(c) = ex.take(&format!("{name}_C")) {
        values.insert("C".into(), ex.value(c, "C", Dim::Compliance)?);
    }
    if let Some(l) = ex.take(&format!("{name}_L")) {
        values.insert("L".into(), ex.value(l, "L", Dim::Inertance)?);
        n_out = ex.port(l, "to")?;
    }
    let mut bc = Map::new();
    // A connection node names its two blocks; any other node is a NORMAL_JUNCTION.
    let junction = |n: &str| {
        if n.contains("__") || n == "ground" {
            Err(Diagnostic::at(&el.name.span, format!("vessel `{name}` ends at `{n}`, which is neither its own connection nor a junction"))
                .label("expected the nodes `circuitc import` writes (`A__V`, `V__B`, or a junction's name)"))
        } else {
            Ok(n.to_string())
        }
    };
    let is_bc = |ex: &Ex, b: &str| ex.kind(b).is_some_and(|k| k != "tanh_valve");
    match n_in.strip_suffix(&format!("__{name}")) {
        Some(up) if is_bc(ex, up) => {
            bc.insert("inlet".into(), json!(up));
        }
        Some(_) => {}
        None => ends.entry(junction(&n_in)?).or_default().1.push(id),
    }
    match n_out.strip_prefix(&format!("{name}__")) {
        Some(down) if is_bc(ex, down) => {
            bc.insert("outlet".into(), json!(down));
        }
        Some(_) => {}
        None => ends.entry(junction(&n_out)?).or_default().0.push(id),
    }
    bcs.push(bc);
    Ok(Some(json!({"vessel_id": id, "vessel_name": name, "zero_d_element_type": "BloodVessel", "zero_d_element_values": values})))
}

/// A resistor to ground or to its own distal-pressure node is a RESISTANCE condition.
fn is_bc_resistor(ex: &Ex, el: &ElementAst) -> Result<bool, Diagnostic> {
    let d = format!("{}_d", el.name.value);
    let (from, to) = (ex.port(el, "from")?, ex.port(el, "to")?);
    Ok([from, to].iter().any(|n| n == "ground" || *n == d))
}

/// The distal pressure of condition `name`: its `name_Pd` source, else 0.
fn distal(ex: &mut Ex, name: &str) -> Result<Value, Diagnostic> {
    match ex.take(&format!("{name}_Pd")) {
        Some(p) => ex.value(p, "P", Dim::Pressure),
        None => Ok(json!(0.0)),
    }
}

fn boundary<'a>(ex: &mut Ex<'a>, el: &'a ElementAst) -> Result<Option<Value>, Diagnostic> {
    let name = el.name.value.as_str();
    if name.ends_with("_Pd") && ex.kind(&name[..name.len() - 3]).is_some() {
        return Ok(None);
    }
    let mut values = Map::new();
    let kind = match el.kind.value.as_str() {
        "flow_source" => {
            put(&mut values, "Q", ex.value(el, "Q", Dim::Flow)?);
            "FLOW"
        }
        "pressure_source" => {
            put(&mut values, "P", ex.value(el, "P", Dim::Pressure)?);
            "PRESSURE"
        }
        "resistor" if is_bc_resistor(ex, el)? => {
            values.insert("R".into(), ex.value(el, "R", Dim::Resistance)?);
            put(&mut values, "Pd", distal(ex, name)?);
            "RESISTANCE"
        }
        "rcr" => {
            values.insert("Rp".into(), ex.value(el, "Za", Dim::Resistance)?);
            values.insert("C".into(), ex.value(el, "C", Dim::Compliance)?);
            values.insert("Rd".into(), ex.value(el, "R", Dim::Resistance)?);
            values.insert("Pd".into(), distal(ex, name)?);
            "RCR"
        }
        _ => return Ok(None),
    };
    ex.used.push(name);
    Ok(Some(json!({"bc_name": name, "bc_type": kind, "bc_values": values})))
}

/// Cycles, points a cycle and the period from `simulation:`; a steady initial state when the
/// circuit starts from one (the importer writes it as `init:`).
fn simulation(ast: &CircuitAst) -> Result<Value, Diagnostic> {
    let get = |k: &str| ast.simulation.iter().find(|(key, _)| key.value == k).map(|(_, v)| v);
    let seconds = |k: &str| -> Result<f64, Diagnostic> {
        let v = get(k).ok_or_else(|| {
            Diagnostic::new(format!("the circuit has no `simulation: {k}`")).label("expected the settings `circuitc import` writes")
        })?;
        v.value
            .trim_end_matches(" s")
            .trim()
            .parse::<f64>()
            .map_err(|_| Diagnostic::at(&v.span, format!("`{k}` = `{}` is not a time in s", v.value)))
    };
    let (period, step) = (seconds("period")?, seconds("output_step")?);
    let cycles: f64 = get("cycles").and_then(|v| v.value.parse().ok()).unwrap_or(1.0);
    let steady = ast.elements.iter().any(|e| e.field("init").is_some());
    Ok(json!({
        "number_of_cardiac_cycles": cycles as u64,
        "number_of_time_pts_per_cardiac_cycle": (period / step).round() as u64 + 1,
        "cardiac_period": period,
        "steady_initial": steady,
    }))
}
