//! The circuit an import builds, written as circuitc YAML: the real circuit, or the steady
//! variant svZeroDSolver's `steady_initial` starts from.

use std::collections::HashMap;
use std::fmt::Write;

/// The unit system the file's bare numbers are in.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Units {
    /// dyn/cm^2, ml/s (svZeroDSolver's usual choice).
    Cgs,
    /// Pa, m^3/s.
    Si,
    /// mmHg, ml/s.
    Mmhg,
}

/// What a value measures, for its unit.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Dim {
    /// A pressure (internal unit mmHg).
    Pressure,
    /// A flow (internal unit ml/s).
    Flow,
    /// A volume (internal unit ml).
    Volume,
    /// Pressure per flow (internal mmHg*s/ml).
    Resistance,
    /// Volume per pressure (internal ml/mmHg).
    Compliance,
    /// Pressure per rate of change of flow (internal mmHg*s^2/ml).
    Inertance,
    /// Pressure per volume (a chamber's elastance).
    Elastance,
    /// The stenosis coefficient: pressure per flow squared.
    Quadratic,
    /// Per pressure (a tanh valve's steepness).
    PerPressure,
    /// Per volume (an exponential chamber law's stiffness).
    PerVolume,
    /// A time: seconds in every unit system.
    Time,
    /// Dimensionless: never converted.
    Plain,
}

impl Units {
    /// The system named on the command line (`cgs`, `si`, `mmhg`); `None` for another name.
    pub fn parse(s: &str) -> Option<Units> {
        match s {
            "cgs" => Some(Units::Cgs),
            "si" => Some(Units::Si),
            "mmhg" => Some(Units::Mmhg),
            _ => None,
        }
    }

    /// The unit a value of `dim` has in this system, as circuitc YAML writes it.
    pub fn unit(self, dim: Dim) -> &'static str {
        use Dim::*;
        let [p, q, v, r, c, l, k, pp, e] = match self {
            Units::Cgs => ["dyn/cm^2", "ml/s", "ml", "dyn*s/cm^5", "cm^5/dyn", "dyn*s^2/cm^5", "dyn*s^2/cm^8", "cm^2/dyn", "dyn/cm^5"],
            Units::Si => ["Pa", "m^3/s", "m^3", "Pa*s/m^3", "m^3/Pa", "Pa*s^2/m^3", "Pa*s^2/m^6", "/Pa", "Pa/m^3"],
            Units::Mmhg => ["mmHg", "ml/s", "ml", "mmHg*s/ml", "ml/mmHg", "mmHg*s^2/ml", "mmHg*s^2/ml^2", "/mmHg", "mmHg/ml"],
        };
        match dim {
            Pressure => p,
            Flow => q,
            Volume => v,
            Resistance => r,
            Compliance => c,
            Inertance => l,
            Elastance => e,
            Quadratic => k,
            PerPressure => pp,
            PerVolume => match self {
                Units::Si => "/m^3",
                _ => "/ml",
            },
            Time => "s",
            Plain => "",
        }
    }

    /// File pressure units per mmHg (circuitc's internal pressure unit).
    pub fn pressure_scale(self) -> f64 {
        match self {
            Units::Cgs => 1333.22387415,
            Units::Si => 133.322387415,
            Units::Mmhg => 1.0,
        }
    }

    /// File volume units per ml.
    pub fn volume_scale(self) -> f64 {
        match self {
            Units::Si => 1e-6,
            _ => 1.0,
        }
    }

    /// A value of dimension `dim` in the file's units, in circuitc's internal units.
    pub fn to_internal(self, dim: Dim, x: f64) -> f64 {
        let (p, v) = (self.pressure_scale(), self.volume_scale());
        match dim {
            Dim::Pressure => x / p,
            Dim::Flow | Dim::Volume => x / v,
            Dim::Compliance => x * p / v,
            Dim::Elastance => x * v / p,
            _ => x,
        }
    }

    /// A value of dimension `dim` in internal units, in the file's units.
    pub fn from_internal(self, dim: Dim, x: f64) -> f64 {
        x / self.to_internal(dim, 1.0)
    }
}

/// One value of an element, in the file's units.
#[derive(Clone, Debug)]
pub enum Val {
    Num(f64, Dim),
    /// A periodic table, linearly interpolated as svZeroDSolver does.
    Table {
        t: Vec<f64>,
        y: Vec<f64>,
        dim: Dim,
    },
    /// A dimensionless expression of the time `t` in seconds, written as is.
    Expr(String),
}

impl Val {
    fn render(&self, units: Units, steady: bool, scale_storage: bool) -> String {
        let with_unit = |x: f64, dim: Dim| {
            let u = units.unit(dim);
            if u.is_empty() {
                format!("{x:?}")
            } else {
                format!("{x:?} {u}")
            }
        };
        match self {
            // The steady variant shrinks every compliance and inertance so that the run
            // reaches the steady solution (which does not depend on them) within a cycle.
            Val::Num(x, dim) if scale_storage && matches!(dim, Dim::Compliance | Dim::Inertance) => with_unit(x * 1e-9, *dim),
            Val::Num(x, dim) => with_unit(*x, *dim),
            // svZeroDSolver's steady initial condition takes a table's plain mean.
            Val::Table { y, dim, .. } if steady => with_unit(y.iter().sum::<f64>() / y.len() as f64, *dim),
            Val::Expr(e) => e.clone(),
            Val::Table { t, y, dim } => {
                let list = |v: &[f64]| v.iter().map(|x| format!("{x:?}")).collect::<Vec<_>>().join(", ");
                let period = t[t.len() - 1] - t[0];
                format!("table([{}] s, [{}] {}, period = {period:?} s)", list(t), list(y), units.unit(*dim))
            }
        }
    }
}

/// One circuitc element.
#[derive(Clone, Debug)]
pub struct Elem {
    pub name: String,
    pub kind: &'static str,
    pub ports: Vec<(&'static str, String)>,
    pub params: Vec<(&'static str, Val)>,
    /// The kind's states and their internal units, for `init`.
    pub states: Vec<(&'static str, &'static str)>,
}

/// The circuit as built so far.
#[derive(Clone, Debug, Default)]
pub struct Circuit {
    pub name: String,
    pub notes: Vec<String>,
    pub nodes: Vec<String>,
    pub elements: Vec<Elem>,
}

/// How to write the circuit: the real one with its initial state, or the steady variant.
pub struct Render<'a> {
    pub units: Option<Units>,
    pub steady: bool,
    pub init: &'a HashMap<String, f64>,
    pub simulation: &'a [(String, String)],
}

impl Circuit {
    pub fn add(&mut self, name: &str, kind: &'static str, ports: &[(&'static str, &str)], params: Vec<(&'static str, Val)>) {
        let states: &[(&str, &str)] = match kind {
            "compliance" => &[("P", "mmHg")],
            "inertance" => &[("q", "ml/s")],
            "rcr" => &[("Pc", "mmHg")],
            "two_terminal_compliance" => &[("dP", "mmHg")],
            "chamber_cosine" | "chamber_waveform" => &[("V", "ml")],
            "inertial_valve" => &[("q", "ml/s")],
            _ => &[],
        };
        self.elements.push(Elem {
            name: name.to_string(),
            kind,
            ports: ports.iter().map(|(p, n)| (*p, n.to_string())).collect(),
            params,
            states: states.to_vec(),
        });
    }

    pub fn node(&mut self, name: &str) -> String {
        if name != "ground" && !self.nodes.iter().any(|n| n == name) {
            self.nodes.push(name.to_string());
        }
        name.to_string()
    }

    pub fn yaml(&self, r: &Render) -> String {
        let units = r.units.unwrap_or(Units::Cgs);
        let mut out = String::new();
        for n in &self.notes {
            let _ = writeln!(out, "# {n}");
        }
        let _ = writeln!(out, "name: {}", circuitc_syntax::write::yaml_scalar(&self.name));
        let _ = writeln!(out, "nodes: [{}]", self.nodes.join(", "));
        let _ = writeln!(out, "elements:");
        for e in &self.elements {
            let mut fields = vec![format!("kind: {}", e.kind)];
            fields.extend(e.ports.iter().map(|(p, n)| format!("{p}: {n}")));
            for (k, v) in &e.params {
                fields.push(format!("{k}: {}", circuitc_syntax::write::yaml_scalar(&v.render(units, r.steady, r.steady))));
            }
            let init: Vec<String> = e
                .states
                .iter()
                .filter_map(|(s, unit)| {
                    r.init
                        .get(&format!("{}.{s}", e.name))
                        .map(|v| format!("{s}: {}", circuitc_syntax::write::yaml_scalar(&format!("{v:?} {unit}"))))
                })
                .collect();
            if !init.is_empty() {
                fields.push(format!("init: {{{}}}", init.join(", ")));
            }
            let _ = writeln!(out, "  {}: {{{}}}", e.name, fields.join(", "));
        }
        let sim: Vec<String> = r.simulation.iter().map(|(k, v)| format!("{k}: {}", circuitc_syntax::write::yaml_scalar(v))).collect();
        let _ = writeln!(out, "simulation: {{{}}}", sim.join(", "));
        out
    }
}
