//! One mapping function per svZeroDSolver block type. Each adds circuitc elements between the
//! nodes of the block's connections and says which circuit quantity every svZeroDSolver
//! variable of the block is. A block that cannot be mapped faithfully is an error naming it.

use crate::circuit::{Circuit, Dim, Units, Val};
use crate::json::{Doc, Obj};
use circuitc_syntax::Diagnostic;

/// What an svZeroDSolver variable is in the circuit.
#[derive(Clone, Debug, PartialEq)]
pub enum Probe {
    /// A node pressure.
    Pressure(String),
    /// A branch flow, less `C dP/dt` of a compliance state (a vessel's outflow behind its
    /// compliance when it has no inductance): (state, C in ml/mmHg).
    Flow {
        /// The flow's label in the compiled system (`V`, `V_L`).
        label: String,
        /// The compliance's pressure state and its C, when the flow is behind a compliance.
        minus_c: Option<(String, f64)>,
    },
    /// A state; `relative` subtracts its initial value (svZeroDSolver's volume_im).
    State {
        /// The state's name (`BC.Pc`, `LV.V`).
        name: String,
        /// Factor on the state, in internal units (a compliance's C in ml/mmHg turns its
        /// pressure into a volume).
        factor: f64,
        /// Subtract the state's value at the first output time.
        relative: bool,
    },
    /// `factor` times the time derivative of a state (a chamber's dV/dt).
    Rate {
        /// The state's name.
        state: String,
        /// Factor on the derivative, in internal units.
        factor: f64,
    },
    /// A weighted sum: the flow of a connection that no block owns, from the flow balance of
    /// the junction or chamber at one of its ends.
    Sum(Vec<(f64, Probe)>),
}

/// How an svZeroDSolver `initial_condition` sets one circuit state (values in the file's units).
#[derive(Clone, Debug)]
pub enum InitRule {
    /// The state is the variable `name` (a chamber's `Vc:X`, an inductor's outflow).
    Var { name: String, dim: Dim },
    /// A vessel's capacitor: P_in - (R + S |Q_in|) Q_in of its inlet connection (BloodVessel.h
    /// puts its capacitor behind R and the stenosis).
    Capacitor { p_in: String, q_in: String, r: f64, s: f64 },
}

/// One output variable of svZeroDSolver (`pressure:A:B`, `flow:A:B`, `pressure_c:OUT`).
#[derive(Clone, Debug)]
pub struct Variable {
    /// svZeroDSolver's name for it.
    pub name: String,
    /// The circuit quantity it is.
    pub probe: Probe,
    /// What it measures, for its unit in the output.
    pub dim: Dim,
}

/// One connection between two blocks: an svZeroDSolver node, `up:down`.
#[derive(Clone, Debug)]
pub struct Conn {
    pub up: String,
    pub down: String,
    pub node: String,
    pub flow: Option<Probe>,
}

/// The state of an import: the circuit, the connections, the block variables.
pub struct Builder<'a> {
    pub doc: &'a Doc,
    pub units: Units,
    pub circuit: Circuit,
    pub conns: Vec<Conn>,
    pub internal: Vec<Variable>,
    /// The cardiac period (s), for chamber activations.
    pub period: f64,
    /// NORMAL_JUNCTION names: their flows balance.
    pub junctions: Vec<String>,
    /// Blocks whose inlet and outlet are one node, with the state whose rate is inflow minus
    /// outflow (a chamber's volume, a capacitor without resistance), if any: (block, state, factor).
    pub through: Vec<(String, Option<(String, f64)>)>,
    /// Each state an `initial_condition` can set, and how.
    pub inits: Vec<(String, InitRule)>,
}

impl<'a> Builder<'a> {
    pub fn conn(&self, up: &str, down: &str) -> Option<usize> {
        self.conns.iter().position(|c| c.up == up && c.down == down)
    }

    /// svZeroDSolver's name of a connection, `A:B`.
    pub fn conn_name(&self, c: usize) -> String {
        format!("{}:{}", self.conns[c].up, self.conns[c].down)
    }

    fn node_of(&self, c: usize) -> String {
        self.conns[c].node.clone()
    }

    fn set_flow(&mut self, c: usize, probe: Probe) {
        if self.conns[c].flow.is_none() {
            self.conns[c].flow = Some(probe);
        }
    }

    /// The connections a block has as inlet (it is `down`) and as outlet (it is `up`).
    pub fn ends(&self, block: &str) -> (Vec<usize>, Vec<usize>) {
        let ins = (0..self.conns.len()).filter(|&i| self.conns[i].down == block).collect();
        let outs = (0..self.conns.len()).filter(|&i| self.conns[i].up == block).collect();
        (ins, outs)
    }
}

/// A value that must be positive for the element it becomes.
fn positive(o: &Obj, key: &str, block: &str) -> Result<f64, Diagnostic> {
    match o.num(key)? {
        Some(x) if x > 0.0 => Ok(x),
        Some(x) => Err(o
            .err(key, format!("`{key}` = {x} of `{block}` cannot be mapped: circuitc's element needs a value > 0"))
            .label("expected a positive number")),
        None => Err(o.err("", format!("`{block}` has no `{key}`")).label(format!("expected a `\"{key}\"` value"))),
    }
}

/// A constant, or a table over the block's `t`.
fn value(o: &Obj, key: &str, dim: Dim, t: Option<&[f64]>) -> Result<Val, Diagnostic> {
    let y = o.nums(key)?.ok_or_else(|| o.err("", format!("{} has no `{key}`", o.what)).label(format!("expected a `\"{key}\"` value")))?;
    match (y.len(), t) {
        (1, _) => Ok(Val::Num(y[0], dim)),
        (_, Some(t)) if t.len() == y.len() && t.len() >= 2 => {
            if t[0] != 0.0 || t.windows(2).any(|w| w[1] <= w[0]) {
                return Err(o
                    .err("t", format!("`t` of {} must start at 0 and increase", o.what))
                    .label("expected increasing times from 0"));
            }
            // A table that never changes is the constant (svZeroDSolver's steady cases).
            if y.iter().all(|v| *v == y[0]) {
                return Ok(Val::Num(y[0], dim));
            }
            Ok(Val::Table { t: t.to_vec(), y, dim })
        }
        _ => Err(o
            .err(key, format!("`{key}` of {} has {} values but `t` has {}", o.what, y.len(), t.map_or(0, |t| t.len())))
            .label("expected one value per time in `t`")),
    }
}

/// The R (or R + stenosis), C, L chain of a blood vessel between two connections, with the
/// capacitor between the resistance and the inductance (BloodVessel.h). Without resistance the
/// capacitor sits on the inlet node; without resistance and inductance the inlet and outlet are
/// one node (merged by the importer's `connect`).
#[allow(clippy::too_many_arguments)]
fn rcl_chain(b: &mut Builder, name: &str, o: &Obj, a: usize, z: usize, r: f64, c: f64, l: f64, s: f64) -> Result<(), Diagnostic> {
    let (n_in, n_out) = (b.node_of(a), b.node_of(z));
    if r < 0.0 || (r == 0.0 && (s > 0.0 || (l == 0.0 && n_in != n_out))) {
        return Err(o
            .err(
                "R_poiseuille",
                format!("`{name}` has no resistance: circuitc maps a vessel's R_poiseuille to a resistor, which needs R > 0"),
            )
            .label("expected R_poiseuille > 0 (or 0 with no stenosis, in a vessel between two connections)"));
    }
    let mid = if r == 0.0 {
        n_in.clone()
    } else if l > 0.0 {
        b.circuit.node(&format!("{name}_c"))
    } else {
        n_out.clone()
    };
    let rv = Val::Num(r, Dim::Resistance);
    if s > 0.0 {
        b.circuit.add(name, "stenosis", &[("from", &n_in), ("to", &mid)], vec![("R", rv), ("K", Val::Num(s, Dim::Quadratic))]);
    } else if r > 0.0 {
        b.circuit.add(name, "resistor", &[("from", &n_in), ("to", &mid)], vec![("R", rv)]);
    }
    let cap = format!("{name}_C");
    let c_internal = b.units.to_internal(Dim::Compliance, c);
    if c > 0.0 {
        b.circuit.add(&cap, "compliance", &[("node", &mid)], vec![("C", Val::Num(c, Dim::Compliance))]);
        let rule = InitRule::Capacitor { p_in: format!("pressure:{}", b.conn_name(a)), q_in: format!("flow:{}", b.conn_name(a)), r, s };
        b.inits.push((format!("{cap}.P"), rule));
    }
    let ind = format!("{name}_L");
    if l > 0.0 {
        b.circuit.add(&ind, "inertance", &[("from", &mid), ("to", &n_out)], vec![("L", Val::Num(l, Dim::Inertance))]);
        b.inits.push((format!("{ind}.q"), InitRule::Var { name: format!("flow:{}", b.conn_name(z)), dim: Dim::Flow }));
    }
    if r > 0.0 {
        b.set_flow(a, Probe::Flow { label: name.to_string(), minus_c: None });
        let out = match (l > 0.0, c > 0.0) {
            (true, _) => Probe::Flow { label: ind, minus_c: None },
            (false, true) => Probe::Flow { label: name.to_string(), minus_c: Some((format!("{cap}.P"), c_internal)) },
            (false, false) => Probe::Flow { label: name.to_string(), minus_c: None },
        };
        b.set_flow(z, out);
    } else if l > 0.0 {
        // The inflow feeds the capacitor on the inlet node and the inductor.
        let minus_c = (c > 0.0).then(|| (format!("{cap}.P"), -c_internal));
        b.set_flow(a, Probe::Flow { label: ind.clone(), minus_c });
        b.set_flow(z, Probe::Flow { label: ind, minus_c: None });
    } else {
        // No branch of its own: its flows follow from its neighbours (inflow - outflow = C dP/dt).
        b.through.push((name.to_string(), (c > 0.0).then(|| (format!("{cap}.P"), c_internal))));
    }
    Ok(())
}

fn one_each(b: &Builder, o: &Obj, name: &str) -> Result<(usize, usize), Diagnostic> {
    match b.ends(name) {
        (i, z) if i.len() == 1 && z.len() == 1 => Ok((i[0], z[0])),
        (i, z) => Err(o
            .err("", format!("`{name}` has {} inlet and {} outlet connections", i.len(), z.len()))
            .label("expected exactly one of each (a boundary condition or a junction at each end)")),
    }
}

/// `BloodVessel`: R_poiseuille, C, L, stenosis_coefficient.
pub fn blood_vessel(b: &mut Builder, o: &Obj, name: &str) -> Result<(), Diagnostic> {
    o.allow(&["R_poiseuille", "C", "L", "stenosis_coefficient"])?;
    let (a, z) = one_each(b, o, name)?;
    let (r, c, l, s) = (o.num_or("R_poiseuille", 0.0)?, o.num_or("C", 0.0)?, o.num_or("L", 0.0)?, o.num_or("stenosis_coefficient", 0.0)?);
    rcl_chain(b, name, o, a, z, r, c, l, s)
}

/// `BloodVesselCRL`: the capacitor at the inlet, then R, then L (BloodVesselCRL.h).
pub fn blood_vessel_crl(b: &mut Builder, o: &Obj, name: &str) -> Result<(), Diagnostic> {
    o.allow(&["R_poiseuille", "C", "L", "stenosis_coefficient"])?;
    let (a, z) = one_each(b, o, name)?;
    let r = positive(o, "R_poiseuille", name)?;
    let (c, l, s) = (o.num_or("C", 0.0)?, o.num_or("L", 0.0)?, o.num_or("stenosis_coefficient", 0.0)?);
    let (n_in, n_out) = (b.node_of(a), b.node_of(z));
    let mid = if l > 0.0 { b.circuit.node(&format!("{name}_c")) } else { n_out.clone() };
    let cap = format!("{name}_C");
    if c > 0.0 {
        b.circuit.add(&cap, "compliance", &[("node", &n_in)], vec![("C", Val::Num(c, Dim::Compliance))]);
    }
    // The stenosis acts on the outflow here, which is the resistor's flow.
    let rv = Val::Num(r, Dim::Resistance);
    if s > 0.0 {
        b.circuit.add(name, "stenosis", &[("from", &n_in), ("to", &mid)], vec![("R", rv), ("K", Val::Num(s, Dim::Quadratic))]);
    } else {
        b.circuit.add(name, "resistor", &[("from", &n_in), ("to", &mid)], vec![("R", rv)]);
    }
    if l > 0.0 {
        b.circuit.add(&format!("{name}_L"), "inertance", &[("from", &mid), ("to", &n_out)], vec![("L", Val::Num(l, Dim::Inertance))]);
    }
    let inflow = if c > 0.0 {
        // The inflow feeds the capacitor and the resistor: Q_in = Q_R + C dP_in/dt.
        Probe::Flow { label: name.to_string(), minus_c: Some((format!("{cap}.P"), -b.units.to_internal(Dim::Compliance, c))) }
    } else {
        Probe::Flow { label: name.to_string(), minus_c: None }
    };
    b.set_flow(a, inflow);
    b.set_flow(z, Probe::Flow { label: if l > 0.0 { format!("{name}_L") } else { name.to_string() }, minus_c: None });
    Ok(())
}

/// `NORMAL_JUNCTION`: one node (its pressures are equal, its flows sum to zero); the flows are
/// the vessels'. The connections were merged into the junction's node before mapping.
pub fn normal_junction(o: &Obj) -> Result<(), Diagnostic> {
    o.allow(&["junction_name", "junction_type", "inlet_vessels", "outlet_vessels", "inlet_blocks", "outlet_blocks"])
}

/// `BloodVesselJunction`: a blood vessel from the junction's inlet to each outlet.
pub fn blood_vessel_junction(b: &mut Builder, o: &Obj, name: &str) -> Result<(), Diagnostic> {
    o.allow(&["junction_name", "junction_type", "inlet_vessels", "outlet_vessels", "inlet_blocks", "outlet_blocks", "junction_values"])?;
    let values = o.obj("junction_values", &format!("`junction_values` of `{name}`"))?.ok_or_else(|| {
        o.err("", format!("BloodVesselJunction `{name}` has no `junction_values`"))
            .label("expected R_poiseuille, L, stenosis_coefficient lists")
    })?;
    values.allow(&["R_poiseuille", "C", "L", "stenosis_coefficient"])?;
    let (ins, outs) = b.ends(name);
    if ins.len() != 1 {
        return Err(o
            .err("inlet_vessels", format!("BloodVesselJunction `{name}` has {} inlets", ins.len()))
            .label("expected exactly one inlet"));
    }
    let list = |k: &str| -> Result<Vec<f64>, Diagnostic> { Ok(values.nums(k)?.unwrap_or_else(|| vec![0.0; outs.len()])) };
    let (r, c, l, s) = (list("R_poiseuille")?, list("C")?, list("L")?, list("stenosis_coefficient")?);
    if [&r, &c, &l, &s].iter().any(|v| v.len() != outs.len()) {
        return Err(values.err("R_poiseuille", format!("`junction_values` of `{name}` need one value per outlet ({})", outs.len())));
    }
    // The inlet connection's own node carries the junction's pressure; each outlet branch
    // is a vessel from it.
    for (k, &z) in outs.iter().enumerate() {
        let branch = format!("{name}_{}", b.conns[z].down);
        rcl_chain(b, &branch, &values, ins[0], z, r[k], c[k], l[k], s[k])?;
    }
    Ok(())
}

/// Where a boundary condition attaches: its one connection and whether it is an inlet.
fn bc_end(b: &Builder, o: &Obj, name: &str) -> Result<(usize, bool), Diagnostic> {
    match b.ends(name) {
        // Upstream of its connection, the condition feeds a vessel inlet.
        (i, z) if i.len() + z.len() == 1 => Ok(if i.is_empty() { (z[0], true) } else { (i[0], false) }),
        (i, z) => Err(o
            .err("bc_name", format!("boundary condition `{name}` is attached {} times", i.len() + z.len()))
            .label("expected it at exactly one vessel end")),
    }
}

/// A node held at a distal pressure (ground when it is zero).
fn distal(b: &mut Builder, name: &str, p: Val) -> String {
    match p {
        Val::Num(x, _) if x == 0.0 => "ground".to_string(),
        p => {
            let n = b.circuit.node(&format!("{name}_d"));
            b.circuit.add(&format!("{name}_Pd"), "pressure_source", &[("node", &n)], vec![("P", p)]);
            n
        }
    }
}

/// `FLOW`: a prescribed flow into the vessel at an inlet, out of it at an outlet.
pub fn flow_bc(b: &mut Builder, o: &Obj, v: &Obj, name: &str) -> Result<(), Diagnostic> {
    v.allow(&["Q", "t"])?;
    let (c, inlet) = bc_end(b, o, name)?;
    let t = v.nums("t")?;
    let q = value(v, "Q", Dim::Flow, t.as_deref())?;
    let n = b.node_of(c);
    let ports: [(&str, &str); 2] = if inlet { [("from", "ground"), ("to", &n)] } else { [("from", &n), ("to", "ground")] };
    b.circuit.add(name, "flow_source", &ports, vec![("Q", q)]);
    b.set_flow(c, Probe::Flow { label: name.to_string(), minus_c: None });
    Ok(())
}

/// `PRESSURE`: a prescribed pressure at the vessel end.
pub fn pressure_bc(b: &mut Builder, o: &Obj, v: &Obj, name: &str) -> Result<(), Diagnostic> {
    v.allow(&["P", "t"])?;
    let (c, _) = bc_end(b, o, name)?;
    let t = v.nums("t")?;
    let p = value(v, "P", Dim::Pressure, t.as_deref())?;
    let n = b.node_of(c);
    b.circuit.add(name, "pressure_source", &[("node", &n)], vec![("P", p)]);
    Ok(())
}

/// `RESISTANCE`: Q = (P - Pd) / R out of the vessel (into it at an inlet).
pub fn resistance_bc(b: &mut Builder, o: &Obj, v: &Obj, name: &str) -> Result<(), Diagnostic> {
    v.allow(&["R", "Pd", "t"])?;
    let (c, inlet) = bc_end(b, o, name)?;
    let r = positive(v, "R", name)?;
    let t = v.nums("t")?;
    let pd = if v.get("Pd").is_some() { value(v, "Pd", Dim::Pressure, t.as_deref())? } else { Val::Num(0.0, Dim::Pressure) };
    let (n, d) = (b.node_of(c), distal(b, name, pd));
    let ports: [(&str, &str); 2] = if inlet { [("from", &d), ("to", &n)] } else { [("from", &n), ("to", &d)] };
    b.circuit.add(name, "resistor", &ports, vec![("R", Val::Num(r, Dim::Resistance))]);
    Ok(())
}

/// `RCR`: Rp, then C to ground, then Rd to the distal pressure Pd (a vessel outlet only).
pub fn rcr_bc(b: &mut Builder, o: &Obj, v: &Obj, name: &str) -> Result<(), Diagnostic> {
    v.allow(&["Rp", "C", "Rd", "Pd"])?;
    let (c, inlet) = bc_end(b, o, name)?;
    if inlet {
        return Err(o.err("bc_name", format!("RCR `{name}` at a vessel inlet cannot be mapped")).label("expected it at a vessel outlet"));
    }
    let (rp, cc, rd) = (positive(v, "Rp", name)?, positive(v, "C", name)?, positive(v, "Rd", name)?);
    let pd = Val::Num(v.num_or("Pd", 0.0)?, Dim::Pressure);
    let (n, d) = (b.node_of(c), distal(b, name, pd));
    let params = vec![("Za", Val::Num(rp, Dim::Resistance)), ("R", Val::Num(rd, Dim::Resistance)), ("C", Val::Num(cc, Dim::Compliance))];
    b.circuit.add(name, "rcr", &[("from", &n), ("to", &d)], params);
    b.inits.push((format!("{name}.Pc"), InitRule::Var { name: format!("pressure_c:{name}"), dim: Dim::Pressure }));
    b.internal.push(Variable {
        name: format!("pressure_c:{name}"),
        probe: Probe::State { name: format!("{name}.Pc"), factor: 1.0, relative: false },
        dim: Dim::Pressure,
    });
    Ok(())
}

/// `CORONARY` (OpenLoopCoronaryBC.h): Ra, Ca to ground, Ram, the intramyocardial
/// compliance Cim against Pim(t), then Rv to P_v. Its volume V_im counts from the initial
/// state, as svZeroDSolver's does.
pub fn coronary_bc(b: &mut Builder, o: &Obj, v: &Obj, name: &str) -> Result<(), Diagnostic> {
    v.allow(&["Ra1", "Ra2", "Rv1", "Ca", "Cc", "Pim", "P_v", "t"])?;
    let (c, inlet) = bc_end(b, o, name)?;
    if inlet {
        return Err(o
            .err("bc_name", format!("CORONARY `{name}` at a vessel inlet cannot be mapped"))
            .label("expected it at a vessel outlet"));
    }
    let (ra, ram, rv) = (positive(v, "Ra1", name)?, positive(v, "Ra2", name)?, positive(v, "Rv1", name)?);
    let (ca, cim) = (positive(v, "Ca", name)?, positive(v, "Cc", name)?);
    let t = v.nums("t")?;
    let pim = value(v, "Pim", Dim::Pressure, t.as_deref())?;
    let pv = Val::Num(v.num_or("P_v", 0.0)?, Dim::Pressure);
    let n = b.node_of(c);
    let (na, ncim, nim) =
        (b.circuit.node(&format!("{name}_a")), b.circuit.node(&format!("{name}_cim")), b.circuit.node(&format!("{name}_im")));
    let nv = distal(b, name, pv);
    let res = |x: f64| vec![("R", Val::Num(x, Dim::Resistance))];
    b.circuit.add(&format!("{name}_Ra"), "resistor", &[("from", &n), ("to", &na)], res(ra));
    b.circuit.add(&format!("{name}_Ca"), "compliance", &[("node", &na)], vec![("C", Val::Num(ca, Dim::Compliance))]);
    b.circuit.add(&format!("{name}_Ram"), "resistor", &[("from", &na), ("to", &ncim)], res(ram));
    let cimv = vec![("C", Val::Num(cim, Dim::Compliance))];
    b.circuit.add(&format!("{name}_Cim"), "two_terminal_compliance", &[("from", &ncim), ("to", &nim)], cimv);
    b.circuit.add(&format!("{name}_Pim"), "pressure_source", &[("node", &nim)], vec![("P", pim)]);
    b.circuit.add(&format!("{name}_Rv"), "resistor", &[("from", &ncim), ("to", &nv)], res(rv));
    let factor = b.units.to_internal(Dim::Compliance, cim);
    let probe = Probe::State { name: format!("{name}_Cim.dP"), factor, relative: true };
    b.internal.push(Variable { name: format!("volume_im:{name}"), probe, dim: Dim::Volume });
    Ok(())
}

/// `ValveTanh` (ValveTanh.h): R switches smoothly between Rmax and Rmin with the pressure drop.
pub fn valve_tanh(b: &mut Builder, o: &Obj, p: &Obj, name: &str) -> Result<(), Diagnostic> {
    p.allow(&["Rmax", "Rmin", "Steepness", "upstream_block", "downstream_block"])?;
    let (a, z) = one_each(b, o, name)?;
    let (rmax, rmin, k) = (positive(p, "Rmax", name)?, positive(p, "Rmin", name)?, positive(p, "Steepness", name)?);
    let (n_in, n_out) = (b.node_of(a), b.node_of(z));
    let params =
        vec![("Rmin", Val::Num(rmin, Dim::Resistance)), ("Rmax", Val::Num(rmax, Dim::Resistance)), ("k", Val::Num(k, Dim::PerPressure))];
    b.circuit.add(name, "tanh_valve", &[("from", &n_in), ("to", &n_out)], params);
    b.set_flow(a, Probe::Flow { label: name.to_string(), minus_c: None });
    b.set_flow(z, Probe::Flow { label: name.to_string(), minus_c: None });
    Ok(())
}

/// `PiecewiseValve` (PiecewiseValve.h): R = Rmin when P_in > P_out, else Rmax; circuitc's
/// `piecewise_valve` is that law (integrated one piece at a time, switching at the root).
pub fn piecewise_valve(b: &mut Builder, o: &Obj, p: &Obj, name: &str) -> Result<(), Diagnostic> {
    p.allow(&["Rmax", "Rmin", "upstream_block", "downstream_block"])?;
    let (a, z) = one_each(b, o, name)?;
    let (rmax, rmin) = (positive(p, "Rmax", name)?, positive(p, "Rmin", name)?);
    let (n_in, n_out) = (b.node_of(a), b.node_of(z));
    let params = vec![("Rmin", Val::Num(rmin, Dim::Resistance)), ("Rmax", Val::Num(rmax, Dim::Resistance))];
    b.circuit.add(name, "piecewise_valve", &[("from", &n_in), ("to", &n_out)], params);
    b.set_flow(a, Probe::Flow { label: name.to_string(), minus_c: None });
    b.set_flow(z, Probe::Flow { label: name.to_string(), minus_c: None });
    Ok(())
}

/// A chamber's activation a(t): piecewise-cosine phases (`chamber_cosine`) or an expression
/// (`chamber_waveform`).
enum Activation {
    Cosine { contract_start: f64, contract_duration: f64, relax_start: f64, relax_duration: f64 },
    Expr(String),
}

/// The 25-mode Fourier series F(t) (ClosedLoopHeartPulmonary.cpp, ActivationFunction.cpp), with
/// `pi` written as given.
fn fourier_series(period: f64, pi: &str) -> String {
    let w = format!("2*{pi}*t/({period:?} s)");
    let terms: Vec<String> = CLH_ELASTANCE_MODES
        .iter()
        .enumerate()
        .map(|(i, (a, s))| if i == 0 { format!("{a:?}") } else { format!("({a:?})*cos({i}*{w}) - ({s:?})*sin({i}*{w})") })
        .collect();
    terms.join(" + ")
}

/// svZeroDSolver's activation functions (ActivationFunction.cpp) as circuitc activations.
fn activation(b: &Builder, o: &Obj, name: &str) -> Result<Activation, Diagnostic> {
    let act = o.obj("activation_function", &format!("`activation_function` of `{name}`"))?.ok_or_else(|| {
        o.err("", format!("chamber `{name}` has no `activation_function`"))
            .label("expected one of: piecewise_cosine, half_cosine, wrapping_cosine, fourier")
    })?;
    let num = |k: &str| act.num(k)?.ok_or_else(|| act.err("", format!("the activation of `{name}` has no `{k}`")));
    let t = b.period;
    Ok(match act.str("type")? {
        "piecewise_cosine" => {
            act.allow(&["type", "contract_start", "relax_start", "contract_duration", "relax_duration"])?;
            Activation::Cosine {
                contract_start: num("contract_start")?,
                contract_duration: positive(&act, "contract_duration", name)?,
                relax_start: num("relax_start")?,
                relax_duration: positive(&act, "relax_duration", name)?,
            }
        }
        "half_cosine" => {
            // A(t) = (1 - cos(2 pi (t - t_active) / t_twitch)) / 2 for t - t_active in [0, t_twitch]:
            // a contraction and a relaxation of t_twitch / 2 each.
            act.allow(&["type", "t_active", "t_twitch"])?;
            let (start, twitch) = (num("t_active")?, positive(&act, "t_twitch", name)?);
            Activation::Cosine {
                contract_start: start,
                contract_duration: twitch / 2.0,
                relax_start: start + twitch / 2.0,
                relax_duration: twitch / 2.0,
            }
        }
        "wrapping_cosine" => {
            // One bump of Tsa T ending at T / tpwave, wrapping across the beat's start.
            act.allow(&["type", "Tsa", "tpwave"])?;
            let (tsa, end) = (t * positive(&act, "Tsa", name)?, t / positive(&act, "tpwave", name)?);
            Activation::Cosine {
                contract_start: end - tsa,
                contract_duration: tsa / 2.0,
                relax_start: end - tsa / 2.0,
                relax_duration: tsa / 2.0,
            }
        }
        "fourier" => {
            // Normalised to [0, 1] by its minimum and maximum over 10000 samples of the beat, as
            // FourierActivation::calculate_normalization takes them.
            act.allow(&["type"])?;
            let raw = |x: f64| -> f64 {
                CLH_ELASTANCE_MODES
                    .iter()
                    .enumerate()
                    .map(|(i, (a, s))| {
                        let arg = 2.0 * std::f64::consts::PI * i as f64 * x / t;
                        a * arg.cos() - s * arg.sin()
                    })
                    .sum()
            };
            let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
            for k in 0..10000 {
                let v = raw(k as f64 * t / 10000.0);
                lo = lo.min(v);
                hi = hi.max(v);
            }
            let range = if hi > lo { hi - lo } else { 1.0 };
            Activation::Expr(format!("(({}) - ({lo:?})) / {range:?}", fourier_series(t, "pi")))
        }
        other => {
            let known = ["piecewise_cosine", "half_cosine", "wrapping_cosine", "fourier"];
            return Err(act
                .err("type", format!("unknown or unmapped activation `{other}` of `{name}`"))
                .label(format!("expected one of: {}", known.join(", ")))
                .suggest(other, known.iter().copied()));
        }
    })
}

/// The chambers (their sources in src/model/), each circuitc's shared elastance law
/// P = a Emax x + (1 - a) (Emin x + A (exp(B x) - 1)), x = V - V0 - a dV0, driven by the
/// chamber's activation:
///
/// - `LinearElastanceChamber` (Regazzoni et al. 2022): P = (Epass + Emax a) (Vc - Vrest) at one
///   node (P_in = P_out): Emin = Epass, Emax = Epass + Emax, V0 = Vrest.
/// - `ChamberElastanceInductor`: P_in = E (Vc - Vrest), E = Emin + (Emax - Emin) a, Vrest =
///   (1 - a)(Vrd - Vrs) + Vrs, L dQ_out/dt = P_in - P_out: V0 = Vrd, dV0 = Vrs - Vrd, L =
///   Impedance, with the port `out` at the outlet.
/// - `ChamberElastanceInductorExponential`: P_in = a Emax (Vc - Vaso) + (1 - a) Kxp (exp(Kxv
///   (Vc - Vaso)) - 1): Emin = 0, A = Kxp, B = Kxv, V0 = Vaso, L = Impedance, `out`.
pub fn chamber(b: &mut Builder, o: &Obj, v: &Obj, name: &str, kind: &str) -> Result<(), Diagnostic> {
    let need = |k: &str| v.num(k)?.ok_or_else(|| v.err("", format!("`{name}` has no `{k}`")).label(format!("expected a `\"{k}\"` value")));
    let (params, inductance): (Vec<(&'static str, Val)>, Option<f64>) = match kind {
        "LinearElastanceChamber" => {
            v.allow(&["Emax", "Epass", "Vrest"])?;
            let (emax, epass) = (positive(v, "Emax", name)?, positive(v, "Epass", name)?);
            let p = vec![
                ("Emax", Val::Num(epass + emax, Dim::Elastance)),
                ("Emin", Val::Num(epass, Dim::Elastance)),
                ("V0", Val::Num(need("Vrest")?, Dim::Volume)),
            ];
            (p, None)
        }
        "ChamberElastanceInductor" => {
            v.allow(&["Emax", "Emin", "Vrd", "Vrs", "Impedance"])?;
            let (vrd, vrs) = (need("Vrd")?, need("Vrs")?);
            let p = vec![
                ("Emax", Val::Num(positive(v, "Emax", name)?, Dim::Elastance)),
                ("Emin", Val::Num(need("Emin")?, Dim::Elastance)),
                ("V0", Val::Num(vrd, Dim::Volume)),
                ("dV0", Val::Num(vrs - vrd, Dim::Volume)),
            ];
            (p, Some(positive(v, "Impedance", name)?))
        }
        _ => {
            v.allow(&["Emax", "Impedance", "Kxp", "Kxv", "Vaso"])?;
            let p = vec![
                ("Emax", Val::Num(positive(v, "Emax", name)?, Dim::Elastance)),
                ("Emin", Val::Num(0.0, Dim::Elastance)),
                ("V0", Val::Num(need("Vaso")?, Dim::Volume)),
                ("A", Val::Num(need("Kxp")?, Dim::Pressure)),
                ("B", Val::Num(need("Kxv")?, Dim::PerVolume)),
            ];
            (p, Some(positive(v, "Impedance", name)?))
        }
    };
    let act = activation(b, o, name)?;
    let (ins, outs) = b.ends(name);
    if ins.len() != 1 || outs.len() != 1 {
        return Err(o
            .err("name", format!("chamber `{name}` has {} inlet and {} outlet connections", ins.len(), outs.len()))
            .label("expected exactly one of each (a valve or a junction at each end)"));
    }
    let node = b.node_of(ins[0]);
    let mut params = params;
    let time = |x: f64| Val::Num(x, Dim::Time);
    let element = match act {
        Activation::Cosine { contract_start, contract_duration, relax_start, relax_duration } => {
            params.extend([
                ("contract_start", time(contract_start)),
                ("contract_duration", time(contract_duration)),
                ("relax_start", time(relax_start)),
                ("relax_duration", time(relax_duration)),
                ("T", time(b.period)),
            ]);
            "chamber_cosine"
        }
        Activation::Expr(e) => {
            params.push(("a", Val::Expr(e)));
            "chamber_waveform"
        }
    };
    match inductance {
        None => b.circuit.add(name, element, &[("node", &node)], params),
        Some(l) => {
            let out = b.node_of(outs[0]);
            params.push(("L", Val::Num(l, Dim::Inertance)));
            b.circuit.add(name, element, &[("node", &node), ("out", &out)], params);
            if let Some(e) = b.circuit.elements.last_mut() {
                e.states.push(("q", "ml/s"));
            }
            b.set_flow(outs[0], Probe::State { name: format!("{name}.q"), factor: 1.0, relative: false });
            b.inits.push((format!("{name}.q"), InitRule::Var { name: format!("flow:{}", b.conn_name(outs[0])), dim: Dim::Flow }));
        }
    }
    // Inflow - outflow = dVc/dt, whether or not the two ends are one node.
    b.through.push((name.to_string(), Some((format!("{name}.V"), 1.0))));
    b.inits.push((format!("{name}.V"), InitRule::Var { name: format!("Vc:{name}"), dim: Dim::Volume }));
    let probe = Probe::State { name: format!("{name}.V"), factor: 1.0, relative: false };
    b.internal.push(Variable { name: format!("Vc:{name}"), probe, dim: Dim::Volume });
    Ok(())
}

/// `BloodVesselRC` (BloodVesselRC.h): Cp dP_in/dt + (P_in - P_out)/Rpd - Q_in = 0, Q_in = Q_out,
/// a flow-through RC that does not conserve volume ([`flow_through_rc`]).
pub fn blood_vessel_rc(b: &mut Builder, o: &Obj, name: &str) -> Result<(), Diagnostic> {
    o.allow(&["Rpd", "Cp"])?;
    let (a, z) = one_each(b, o, name)?;
    let (rpd, cp) = (positive(o, "Rpd", name)?, positive(o, "Cp", name)?);
    let (n_in, n_out) = (b.node_of(a), b.node_of(z));
    let cap = format!("{name}_C");
    flow_through_rc(b, &cap, name, &n_in, &n_out, rpd, cp);
    let flow = Probe::Flow { label: name.to_string(), minus_c: Some((format!("{cap}.dP"), -b.units.to_internal(Dim::Compliance, cp))) };
    b.set_flow(a, flow.clone());
    b.set_flow(z, flow);
    b.inits.push((format!("{cap}.dP"), InitRule::Var { name: format!("pressure:{}", b.conn_name(a)), dim: Dim::Pressure }));
    b.circuit.notes.push(format!(
        "BloodVesselRC `{name}` creates volume as svZeroDSolver's does: its outflow is its inflow while its capacitor fills ({cap} against {cap}_ref, handed on by {cap}_pass)."
    ));
    Ok(())
}

/// `ClosedLoopCoronaryLeft` / `ClosedLoopCoronaryRight` (ClosedLoopCoronaryBC.h and its Left and
/// Right variants), between a vessel outlet and the closed-loop heart's inlet: Ra, then Ca to
/// ground at node `{name}_a`, then Ram to node `{name}_im`, then Rv into the right atrium; the
/// intramyocardial compliance Cim from `{name}_im` to node `{name}_pim`, held at P_im = iml P_LV
/// (left) or imr P_RV (right) by a pressure-controlled pressure source sensing the heart's
/// ventricle (the block's equations 0-2: V_im = Cim (P_im-node - P_im), the flow through Ram
/// splits into dV_im/dt and the Rv outflow). Its volume_im is Cim times that pressure difference,
/// from zero as svZeroDSolver's starts.
pub fn closed_loop_coronary_bc(b: &mut Builder, o: &Obj, v: &Obj, name: &str, left: bool, heart: Option<&Obj>) -> Result<(), Diagnostic> {
    v.allow(&["Ra", "Ram", "Rv", "Ca", "Cim"])?;
    let kind = if left { "ClosedLoopCoronaryLeft" } else { "ClosedLoopCoronaryRight" };
    let Some(heart) = heart else {
        return Err(o
            .err("bc_type", format!("{kind} `{name}` takes its intramyocardial pressure from the closed-loop heart, and there is none"))
            .label("expected a `closed_loop_blocks` entry (ClosedLoopHeartAndPulmonary)"));
    };
    let (a, z) = match b.ends(name) {
        (i, z) if i.len() == 1 && z.len() == 1 => (i[0], z[0]),
        (i, z) => {
            return Err(o
                .err("bc_name", format!("{kind} `{name}` has {} inlet and {} outlet connections", i.len(), z.len()))
                .label("expected one vessel outlet and the closed-loop heart's inlet"))
        }
    };
    let (ra, ram, rv) = (positive(v, "Ra", name)?, positive(v, "Ram", name)?, positive(v, "Rv", name)?);
    let (ca, cim) = (positive(v, "Ca", name)?, positive(v, "Cim", name)?);
    // The ventricle's node as closed_loop_heart names it (`CLH_LV`, `CLH_RV`).
    let (gain_key, ventricle) = if left { ("iml", "CLH_LV") } else { ("imr", "CLH_RV") };
    let gain = heart.num(gain_key)?.ok_or_else(|| {
        o.err("bc_type", format!("{kind} `{name}` needs `{gain_key}`, and `ClosedLoopHeartAndPulmonary` has no `{gain_key}`"))
            .label(format!("expected a `\"{gain_key}\"` value in the closed-loop heart's `parameters`"))
    })?;
    let (n_in, n_out) = (b.node_of(a), b.node_of(z));
    let na = b.circuit.node(&format!("{name}_a"));
    let nim = b.circuit.node(&format!("{name}_im"));
    let npim = b.circuit.node(&format!("{name}_pim"));
    let sensed = b.circuit.node(ventricle);
    let res = |x: f64| vec![("R", Val::Num(x, Dim::Resistance))];
    b.circuit.add(&format!("{name}_Ra"), "resistor", &[("from", &n_in), ("to", &na)], res(ra));
    b.circuit.add(&format!("{name}_Ca"), "compliance", &[("node", &na)], vec![("C", Val::Num(ca, Dim::Compliance))]);
    b.circuit.add(&format!("{name}_Ram"), "resistor", &[("from", &na), ("to", &nim)], res(ram));
    let cimv = vec![("C", Val::Num(cim, Dim::Compliance))];
    b.circuit.add(&format!("{name}_Cim"), "two_terminal_compliance", &[("from", &nim), ("to", &npim)], cimv);
    let ports = [("from", npim.as_str()), ("to", "ground"), ("sense_from", sensed.as_str()), ("sense_to", "ground")];
    b.circuit.add(&format!("{name}_Pim"), "pressure_controlled_pressure", &ports, vec![("gain", Val::Num(gain, Dim::Plain))]);
    b.circuit.add(&format!("{name}_Rv"), "resistor", &[("from", &nim), ("to", &n_out)], res(rv));
    b.set_flow(a, Probe::Flow { label: format!("{name}_Ra"), minus_c: None });
    b.set_flow(z, Probe::Flow { label: format!("{name}_Rv"), minus_c: None });
    let factor = b.units.to_internal(Dim::Compliance, cim);
    let probe = Probe::State { name: format!("{name}_Cim.dP"), factor, relative: false };
    b.internal.push(Variable { name: format!("volume_im:{name}"), probe, dim: Dim::Volume });
    Ok(())
}

/// `ClosedLoopRCR` (ClosedLoopRCRBC.h): Rp, then C to ground, then Rd, between the block's
/// inlet and outlet connections (circuitc's `rcr`).
pub fn closed_loop_rcr_bc(b: &mut Builder, o: &Obj, v: &Obj, name: &str) -> Result<(), Diagnostic> {
    v.allow(&["Rp", "C", "Rd", "closed_loop_outlet"])?;
    let (a, z) = match b.ends(name) {
        (i, z) if i.len() == 1 && z.len() == 1 => (i[0], z[0]),
        (i, z) => {
            return Err(o
                .err("bc_name", format!("ClosedLoopRCR `{name}` has {} inlet and {} outlet connections", i.len(), z.len()))
                .label("expected one of each: a vessel outlet, and a junction or the closed-loop heart"))
        }
    };
    let (rp, cc, rd) = (positive(v, "Rp", name)?, positive(v, "C", name)?, positive(v, "Rd", name)?);
    let (n_in, n_out) = (b.node_of(a), b.node_of(z));
    let params = vec![("Za", Val::Num(rp, Dim::Resistance)), ("R", Val::Num(rd, Dim::Resistance)), ("C", Val::Num(cc, Dim::Compliance))];
    b.circuit.add(name, "rcr", &[("from", &n_in), ("to", &n_out)], params);
    b.set_flow(a, Probe::Flow { label: format!("{name}.Za"), minus_c: None });
    b.set_flow(z, Probe::Flow { label: format!("{name}.R"), minus_c: None });
    b.inits.push((format!("{name}.Pc"), InitRule::Var { name: format!("pressure_c:{name}"), dim: Dim::Pressure }));
    let probe = Probe::State { name: format!("{name}.Pc"), factor: 1.0, relative: false };
    b.internal.push(Variable { name: format!("pressure_c:{name}"), probe, dim: Dim::Pressure });
    Ok(())
}

/// ClosedLoopHeartPulmonary.cpp's elastance modes (J. Tran's tuning framework): E(t) = E_s
/// sum_i (a_i cos(2 pi i t / T) - b_i sin(2 pi i t / T)), t within the cycle.
const CLH_ELASTANCE_MODES: [(f64, f64); 25] = [
    (0.283748803, 0.000000000),
    (0.031830626, -0.374299825),
    (-0.209472400, -0.018127770),
    (0.020520047, 0.073971113),
    (0.008316883, -0.047249597),
    (-0.041677660, 0.003212163),
    (0.000867323, 0.019441411),
    (-0.001675379, -0.005565534),
    (-0.011252277, 0.003401432),
    (-0.000414677, 0.008376795),
    (0.000253749, -0.000071880),
    (-0.002584966, 0.001566861),
    (0.000584752, 0.003143555),
    (0.000028502, -0.000024787),
    (0.000022961, -0.000007476),
    (0.000018735, -0.000001281),
    (0.000015573, 0.000001781),
    (0.000013133, 0.000003494),
    (0.000011199, 0.000004507),
    (0.000009634, 0.000005117),
    (0.000008343, 0.000005481),
    (0.000007265, 0.000005687),
    (0.000006354, 0.000005789),
    (0.000005575, 0.000005821),
    (0.000004903, 0.000005805),
];

const CLH_PARAMS: &[&str] = &[
    "Tsa", "tpwave", "Erv_s", "Elv_s", "iml", "imr", "Lra_v", "Rra_v", "Lrv_a", "Rrv_a", "Lla_v", "Rla_v", "Llv_a", "Rlv_ao", "Vrv_u",
    "Vlv_u", "Rpd", "Cp", "Cpa", "Kxp_ra", "Kxv_ra", "Kxp_la", "Kxv_la", "Emax_ra", "Emax_la", "Vaso_ra", "Vaso_la",
];

/// `ClosedLoopHeartAndPulmonary` (ClosedLoopHeartPulmonary.cpp; Sankaran et al. 2012), block
/// `CLH` between its inlet (the right atrium's pressure) and outlet (the aortic capacitance
/// Cpa) connections. Atria: P = AA Emax (V - Vaso) + (1 - AA) Kxp (exp(Kxv (V - Vaso)) - 1)
/// with the wrapping cosine AA(t) (`chamber_cosine`, A = Kxp, B = Kxv, Emin = 0); ventricles:
/// P = E_s F(t) (V - V_u) with the 25-mode Fourier series F (`chamber_waveform`); each chamber's
/// outflow an `inertial_valve` (L dQ/dt = dP - R Q, held at 0 while closed); the pulmonary
/// compartment Cp dP_pul/dt = Q_RV - (P_pul - P_LA)/Rpd.
///
/// The block fills the left atrium with the right ventricle's outflow (its equation 9: dV_LA/dt
/// = Q_RV - Q_LA), not with the pulmonary venous flow (P_pul - P_LA)/Rpd: its pulmonary
/// compartment gains Q_RV - (P_pul - P_LA)/Rpd and the left atrium gains it too, so the volume
/// changes at that rate. `faithful` maps it as written: Q_RV reaches the left atrium through a
/// pressure-controlled pressure source holding P_pul - P_LA across it (so the right ventricle
/// sees P_pul), a second inertial valve of the same law from a copy of P_RV fills Cp with the
/// same flow, and Rpd drains Cp into a copy of P_LA. Otherwise the volume-conserving form: the
/// pulmonary valve into Cp, Rpd from Cp to the left atrium.
pub fn closed_loop_heart(b: &mut Builder, o: &Obj, p: &Obj, faithful: bool) -> Result<(), Diagnostic> {
    let name = "CLH";
    p.allow(CLH_PARAMS)?;
    let num = |k: &str| -> Result<f64, Diagnostic> {
        p.num(k)?
            .ok_or_else(|| p.err("", format!("`ClosedLoopHeartAndPulmonary` has no `{k}`")).label(format!("expected a `\"{k}\"` value")))
    };
    let pos = |k: &str| positive(p, k, "ClosedLoopHeartAndPulmonary");
    let (ins, outs) = b.ends(name);
    if ins.len() != 1 || outs.len() != 1 {
        return Err(o
            .err("closed_loop_type", "the closed-loop heart needs one inlet and one outlet connection")
            .label("expected `outlet_blocks`"));
    }
    let (inlet, outlet) = (b.node_of(ins[0]), b.node_of(outs[0]));
    let t = b.period;
    let node = |b: &mut Builder, n: &str| b.circuit.node(&format!("{name}_{n}"));
    let (rv, la, lv, pul) = (node(b, "RV"), node(b, "LA"), node(b, "LV"), node(b, "pul"));
    let num_v = |x: f64, d: Dim| Val::Num(x, d);
    // The wrapping cosine: one bump of Tsa T ending at T / tpwave.
    let (tsa, tpw) = (t * num("Tsa")?, t / pos("tpwave")?);
    let atrium = |b: &mut Builder, el: &str, at: &str, emax: f64, kxp: f64, kxv: f64, vaso: f64| {
        let params = vec![
            ("Emax", num_v(emax, Dim::Elastance)),
            ("Emin", num_v(0.0, Dim::Elastance)),
            ("V0", num_v(vaso, Dim::Volume)),
            ("A", num_v(kxp, Dim::Pressure)),
            ("B", num_v(kxv, Dim::PerVolume)),
            ("contract_start", num_v(tpw - tsa, Dim::Time)),
            ("contract_duration", num_v(tsa / 2.0, Dim::Time)),
            ("relax_start", num_v(tpw - tsa / 2.0, Dim::Time)),
            ("relax_duration", num_v(tsa / 2.0, Dim::Time)),
            ("T", num_v(t, Dim::Time)),
        ];
        b.circuit.add(el, "chamber_cosine", &[("node", at)], params);
    };
    // F(t) written out; the block's own PI is 3.14159265, kept so the series is its series.
    let fourier = fourier_series(t, "3.14159265");
    let ventricle = |b: &mut Builder, el: &str, at: &str, es: f64, vu: f64| {
        let params = vec![
            ("Emax", num_v(es, Dim::Elastance)),
            ("Emin", num_v(0.0, Dim::Elastance)),
            ("V0", num_v(vu, Dim::Volume)),
            ("a", Val::Expr(fourier.clone())),
        ];
        b.circuit.add(el, "chamber_waveform", &[("node", at)], params);
    };
    let valve = |b: &mut Builder, el: &str, from: &str, to: &str, l: f64, r: f64| {
        b.circuit.add(
            el,
            "inertial_valve",
            &[("from", from), ("to", to)],
            vec![("L", num_v(l, Dim::Inertance)), ("R", num_v(r, Dim::Resistance))],
        );
    };
    atrium(b, "CLH_RA", &inlet, pos("Emax_ra")?, num("Kxp_ra")?, num("Kxv_ra")?, num("Vaso_ra")?);
    ventricle(b, "CLH_RV", &rv, pos("Erv_s")?, num("Vrv_u")?);
    atrium(b, "CLH_LA", &la, pos("Emax_la")?, num("Kxp_la")?, num("Kxv_la")?, num("Vaso_la")?);
    ventricle(b, "CLH_LV", &lv, pos("Elv_s")?, num("Vlv_u")?);
    valve(b, "CLH_tricuspid", &inlet, &rv, pos("Lra_v")?, num("Rra_v")?);
    valve(b, "CLH_mitral", &la, &lv, pos("Lla_v")?, num("Rla_v")?);
    valve(b, "CLH_aortic", &lv, &outlet, pos("Llv_a")?, num("Rlv_ao")?);
    b.circuit.add("CLH_Cpa", "compliance", &[("node", &outlet)], vec![("C", num_v(pos("Cpa")?, Dim::Compliance))]);
    let (lrv, rrv, rpd) = (pos("Lrv_a")?, num("Rrv_a")?, pos("Rpd")?);
    let res = |x: f64| vec![("R", num_v(x, Dim::Resistance))];
    let mut notes = Vec::new();
    if faithful {
        valve(b, "CLH_pulmonary", &rv, &pul, lrv, rrv);
        let pcp = pos("Cp")?;
        flow_through_rc(b, "CLH_Cp", "CLH_Rpd", &pul, &la, rpd, pcp);
        b.inits.push(("CLH_Cp.dP".into(), InitRule::Var { name: "P_pul:CLH".into(), dim: Dim::Pressure }));
        notes.push(
            "ClosedLoopHeartAndPulmonary as svZeroDSolver writes it: its left atrium fills with the right ventricle's outflow Q_RV, not with the pulmonary venous flow (P_pul - P_LA)/Rpd, so the blood volume changes at Q_RV - (P_pul - P_LA)/Rpd. The pulmonary compartment is a flow-through RC (as BloodVesselRC): CLH_Cp holds Cp P_pul against CLH_Cp_ref (P = 0) and CLH_Cp_pass hands its flow on to the left atrium. `circuitc import --conserve-volume` writes the volume-conserving form instead.",
        );
    } else {
        valve(b, "CLH_pulmonary", &rv, &pul, lrv, rrv);
        b.circuit.add("CLH_Cp", "compliance", &[("node", &pul)], vec![("C", num_v(pos("Cp")?, Dim::Compliance))]);
        b.circuit.add("CLH_Rpd", "resistor", &[("from", &pul), ("to", &la)], res(rpd));
        b.inits.push(("CLH_Cp.P".into(), InitRule::Var { name: "P_pul:CLH".into(), dim: Dim::Pressure }));
        notes.push(
            "ClosedLoopHeartAndPulmonary in its volume-conserving form (--conserve-volume): the left atrium fills with the pulmonary venous flow (P_pul - P_LA)/Rpd through CLH_Rpd. svZeroDSolver's block fills it with the right ventricle's outflow instead, and its results differ.",
        );
    }
    b.circuit.notes.extend(notes.into_iter().map(String::from));
    let _ = (num("iml")?, num("imr")?); // the coronaries' intramyocardial scalings (closed_loop_coronary_bc reads them)
                                        // Its variables, in svZeroDSolver's order (setup_dofs), and what sets them initially.
    let vars: [(&str, Probe, Dim); 12] = [
        ("V_RA", Probe::State { name: "CLH_RA.V".into(), factor: 1.0, relative: false }, Dim::Volume),
        ("Q_RA", Probe::State { name: "CLH_tricuspid.q".into(), factor: 1.0, relative: false }, Dim::Flow),
        ("P_RV", Probe::Pressure(rv.clone()), Dim::Pressure),
        ("V_RV", Probe::State { name: "CLH_RV.V".into(), factor: 1.0, relative: false }, Dim::Volume),
        ("Q_RV", Probe::State { name: "CLH_pulmonary.q".into(), factor: 1.0, relative: false }, Dim::Flow),
        ("P_pul", Probe::Pressure(pul.clone()), Dim::Pressure),
        ("P_LA", Probe::Pressure(la.clone()), Dim::Pressure),
        ("V_LA", Probe::State { name: "CLH_LA.V".into(), factor: 1.0, relative: false }, Dim::Volume),
        ("Q_LA", Probe::State { name: "CLH_mitral.q".into(), factor: 1.0, relative: false }, Dim::Flow),
        ("P_LV", Probe::Pressure(lv.clone()), Dim::Pressure),
        ("V_LV", Probe::State { name: "CLH_LV.V".into(), factor: 1.0, relative: false }, Dim::Volume),
        ("Q_LV", Probe::State { name: "CLH_aortic.q".into(), factor: 1.0, relative: false }, Dim::Flow),
    ];
    for (v, probe, dim) in vars {
        if let Probe::State { name: state, .. } = &probe {
            b.inits.push((state.clone(), InitRule::Var { name: format!("{v}:CLH"), dim }));
        }
        b.internal.push(Variable { name: format!("{v}:CLH"), probe, dim });
    }
    b.inits.push(("CLH_Cpa.P".into(), InitRule::Var { name: format!("pressure:{}", b.conn_name(outs[0])), dim: Dim::Pressure }));
    Ok(())
}

/// A flow-through RC between two nodes (BloodVesselRC.h; ClosedLoopHeartAndPulmonary's pulmonary
/// compartment as written): C dP_in/dt = Q_in - (P_in - P_out)/R and Q_out = Q_in. The capacitor's
/// flow C dP_in/dt does not stay at the inlet: a two-terminal compliance `cap` carries it from the
/// inlet to node `{cap}_ref`, held at P = 0 by the pressure-controlled pressure source
/// `{cap}_pass` (P_ref - P_out = P_ground - P_out), which hands the same flow on into the outlet.
/// So the inlet stores C P_in while the outlet still receives the whole inflow: the law creates
/// volume at the rate C dP_in/dt, as svZeroDSolver's does.
fn flow_through_rc(b: &mut Builder, cap: &str, res: &str, n_in: &str, n_out: &str, r: f64, c: f64) {
    let reference = b.circuit.node(&format!("{cap}_ref"));
    b.circuit.add(res, "resistor", &[("from", n_in), ("to", n_out)], vec![("R", Val::Num(r, Dim::Resistance))]);
    b.circuit.add(cap, "two_terminal_compliance", &[("from", n_in), ("to", &reference)], vec![("C", Val::Num(c, Dim::Compliance))]);
    let ports = [("from", reference.as_str()), ("to", n_out), ("sense_from", "ground"), ("sense_to", n_out)];
    b.circuit.add(&format!("{cap}_pass"), "pressure_controlled_pressure", &ports, vec![("gain", Val::Num(1.0, Dim::Plain))]);
}
