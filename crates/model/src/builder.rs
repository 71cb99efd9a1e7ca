//! Build a circuit in code instead of a file.
//!
//! The builder writes the equivalent YAML and reads it back through the normal front end,
//! so a circuit built in code is checked exactly like one from a file, and its errors quote
//! the generated text (shown as `<builder:NAME>`).

use crate::netlist::Netlist;
use circuitc_syntax::Diagnostics;

/// A circuit under construction: parameters, nodes, elements and simulation settings as
/// the YAML file would hold them, checked by [`CircuitBuilder::build`].
#[derive(Clone, Debug, Default)]
pub struct CircuitBuilder {
    name: String,
    parameters: Vec<(String, String)>,
    nodes: Vec<String>,
    elements: Vec<ElementBuilder>,
    simulation: Vec<(String, String)>,
}

/// One element under construction, made by [`element`] and added by
/// [`CircuitBuilder::element`].
#[derive(Clone, Debug)]
pub struct ElementBuilder {
    name: String,
    kind: String,
    fields: Vec<(String, String)>,
    init: Vec<(String, String)>,
}

impl ElementBuilder {
    /// Set a port (`node`, `from`, `to`), a parameter or a reference, as YAML would.
    pub fn set(mut self, key: &str, value: impl ToString) -> Self {
        self.fields.push((key.to_string(), value.to_string()));
        self
    }
    /// Set a state's initial value (`init: {V: 135 ml}`), with units.
    pub fn init(mut self, state: &str, value: impl ToString) -> Self {
        self.init.push((state.to_string(), value.to_string()));
        self
    }
}

/// A new element of a kind from the registry (`circuitc elements` lists them).
pub fn element(name: &str, kind: &str) -> ElementBuilder {
    ElementBuilder { name: name.to_string(), kind: kind.to_string(), fields: Vec::new(), init: Vec::new() }
}

fn quote(v: &str) -> String {
    format!("\"{}\"", v.replace('\\', "\\\\").replace('"', "\\\""))
}

impl CircuitBuilder {
    /// An empty circuit called `name`.
    pub fn new(name: &str) -> Self {
        CircuitBuilder { name: name.to_string(), ..Default::default() }
    }
    /// Add a global parameter, an expression with units (`"0.8 s"`).
    pub fn parameter(mut self, name: &str, value: impl ToString) -> Self {
        self.parameters.push((name.to_string(), value.to_string()));
        self
    }
    /// Declare nodes (`ground` is built in).
    pub fn nodes(mut self, names: &[&str]) -> Self {
        self.nodes.extend(names.iter().map(|n| n.to_string()));
        self
    }
    /// Add an element.
    pub fn element(mut self, e: ElementBuilder) -> Self {
        self.elements.push(e);
        self
    }
    /// Add a `simulation:` setting (`"rtol"`, `1e-8`).
    pub fn simulation(mut self, key: &str, value: impl ToString) -> Self {
        self.simulation.push((key.to_string(), value.to_string()));
        self
    }

    /// The circuit as YAML text (also handy to save what was built).
    pub fn to_yaml(&self) -> String {
        let mut y = format!("name: {}\n", quote(&self.name));
        if !self.parameters.is_empty() {
            y.push_str("parameters:\n");
            for (k, v) in &self.parameters {
                y.push_str(&format!("  {k}: {}\n", quote(v)));
            }
        }
        y.push_str(&format!("nodes: [{}]\n", self.nodes.join(", ")));
        y.push_str("elements:\n");
        for e in &self.elements {
            y.push_str(&format!("  {}:\n    kind: {}\n", e.name, e.kind));
            for (k, v) in &e.fields {
                y.push_str(&format!("    {k}: {}\n", quote(v)));
            }
            if !e.init.is_empty() {
                y.push_str("    init:\n");
                for (k, v) in &e.init {
                    y.push_str(&format!("      {k}: {}\n", quote(v)));
                }
            }
        }
        if !self.simulation.is_empty() {
            y.push_str("simulation:\n");
            for (k, v) in &self.simulation {
                y.push_str(&format!("  {k}: {}\n", quote(v)));
            }
        }
        y
    }

    /// Check the circuit as the file front end checks a file: the netlist, or every error found.
    pub fn build(&self) -> Result<Netlist, Diagnostics> {
        Netlist::from_yaml_str(&format!("<builder:{}>", self.name), &self.to_yaml())
    }
}
