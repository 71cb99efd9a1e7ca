//! The circuit syntax tree: what a circuit file says, before any meaning is checked.
//!
//! Both front ends (YAML here, the compact text language later) produce this tree. Values
//! stay as the text the user wrote; the model crate parses them as expressions with units.

use crate::diagnostic::Diagnostic;
use crate::source::{SourceFile, Span, Spanned};
use crate::tree::{parse_yaml, Tree};
use std::sync::Arc;

/// A `key: value` pair where the value is a scalar (an expression, a name, a number).
pub type Entry = (Spanned<String>, Spanned<String>);

#[derive(Clone, Debug, PartialEq)]
pub struct CircuitAst {
    pub file: Arc<SourceFile>,
    pub name: Option<Spanned<String>>,
    pub description: Option<Spanned<String>>,
    /// Global parameters, in file order.
    pub parameters: Vec<Entry>,
    pub nodes: Vec<Spanned<String>>,
    pub elements: Vec<ElementAst>,
    pub simulation: Vec<Entry>,
    /// Which metrics to report (`pressures: [pa, ao]`, `cardiac_output: LV`).
    pub metrics: Vec<(Spanned<String>, Spanned<Tree>)>,
    /// Netlist transforms applied before compiling, in order (`- resect: {...}`).
    pub transforms: Vec<Spanned<Tree>>,
    /// What chambers and nodes are (`left_ventricle: LV`, `systemic_artery: ao`).
    pub roles: Vec<Entry>,
}

impl CircuitAst {
    /// A circuit of `file` with nothing in it yet, for a reader to fill in.
    pub(crate) fn empty(file: &Arc<SourceFile>) -> Self {
        CircuitAst {
            file: file.clone(),
            name: None,
            description: None,
            parameters: Vec::new(),
            nodes: Vec::new(),
            elements: Vec::new(),
            simulation: Vec::new(),
            metrics: Vec::new(),
            transforms: Vec::new(),
            roles: Vec::new(),
        }
    }

    /// Nothing declared at all: neither format can write such a circuit (an empty file is
    /// refused as a mistake).
    pub fn is_empty(&self) -> bool {
        self.name.is_none()
            && self.description.is_none()
            && self.parameters.is_empty()
            && self.nodes.is_empty()
            && self.elements.is_empty()
            && self.simulation.is_empty()
            && self.metrics.is_empty()
            && self.transforms.is_empty()
            && self.roles.is_empty()
    }
}

#[derive(Clone, Debug, PartialEq)]
pub struct ElementAst {
    pub name: Spanned<String>,
    pub kind: Spanned<String>,
    /// Every other field as written: ports (`node`, `from`, `to`), parameters, `init`.
    pub fields: Vec<(Spanned<String>, Spanned<Tree>)>,
    /// The whole element entry, for errors about the element as a whole.
    pub span: Span,
}

impl ElementAst {
    pub fn field(&self, key: &str) -> Option<&Spanned<Tree>> {
        self.fields.iter().find(|(k, _)| k.value == key).map(|(_, v)| v)
    }
}

/// Top-level keys of a YAML study file besides the circuit's own (an embedded circuit sits
/// next to them).
pub const STUDY_KEYS: &[&str] = &["circuit", "studies", "set"];

pub const CIRCUIT_KEYS: &[&str] =
    &["name", "description", "parameters", "nodes", "elements", "simulation", "metrics", "transforms", "roles"];

/// Read a YAML circuit file's text.
pub fn parse_circuit_yaml(file: &Arc<SourceFile>) -> Result<CircuitAst, Diagnostic> {
    let tree = parse_yaml(file)?;
    circuit_from_tree(file, &tree, &[])
}

/// Build a circuit from a spanned tree. `extra_keys` are top-level keys the caller handles
/// itself (a study file embeds a circuit next to its `studies`).
pub fn circuit_from_tree(file: &Arc<SourceFile>, tree: &Spanned<Tree>, extra_keys: &[&str]) -> Result<CircuitAst, Diagnostic> {
    let top = expect_map(tree, "the circuit file", "a mapping with `parameters`, `nodes`, `elements`, `simulation`")?;
    let mut ast = CircuitAst::empty(file);
    check_unique_keys(top, "top-level key")?;
    for (key, value) in top {
        match key.value.as_str() {
            "name" => ast.name = Some(expect_scalar(value, "`name`")?),
            "description" => ast.description = Some(expect_scalar(value, "`description`")?),
            "parameters" => ast.parameters = scalar_entries(value, "`parameters`", "parameter")?,
            "nodes" => {
                ast.nodes = expect_list(value, "`nodes`")?.iter().map(|n| expect_scalar(n, "a node name")).collect::<Result<_, _>>()?;
                check_unique_nodes(&ast.nodes)?;
            }
            "elements" => {
                let entries = expect_map(value, "`elements`", "a mapping from element names to their kind, nodes and parameters")?;
                check_unique_keys(entries, "element")?;
                for (name, body) in entries {
                    ast.elements.push(element_from_tree(name, body)?);
                }
            }
            "simulation" => ast.simulation = scalar_entries(value, "`simulation`", "simulation setting")?,
            "metrics" => {
                let entries = expect_map(value, "`metrics`", "a mapping such as `pressures: [pa, ao]`")?;
                check_unique_keys(entries, "metrics setting")?;
                ast.metrics = entries.to_vec();
            }
            "transforms" => ast.transforms = expect_list(value, "`transforms`")?.to_vec(),
            "roles" => ast.roles = scalar_entries(value, "`roles`", "role")?,
            other if extra_keys.contains(&other) => {}
            other => {
                let all: Vec<&str> = CIRCUIT_KEYS.iter().chain(extra_keys).copied().collect();
                return Err(Diagnostic::at(&key.span, format!("unknown key `{other}` in the circuit file"))
                    .label(format!("expected one of: {}", all.join(", ")))
                    .suggest(other, all.iter().copied()));
            }
        }
    }
    Ok(ast)
}

fn element_from_tree(name: &Spanned<String>, body: &Spanned<Tree>) -> Result<ElementAst, Diagnostic> {
    let fields = expect_map(body, &format!("element `{}`", name.value), "a mapping with `kind`, its nodes and its parameters")?;
    check_unique_keys(fields, "field")?;
    let kind = match fields.iter().find(|(k, _)| k.value == "kind") {
        Some((_, v)) => expect_scalar(v, "`kind`")?,
        None => {
            return Err(Diagnostic::at(&name.span, format!("element `{}` has no `kind`", name.value))
                .label("expected a `kind:` field, e.g. `kind: resistor`")
                .help("`circuitc elements` lists the element kinds"))
        }
    };
    let span = Span::new(&name.span.file, name.span.start, body.span.end.max(name.span.end));
    Ok(ElementAst { name: name.clone(), kind, fields: fields.iter().filter(|(k, _)| k.value != "kind").cloned().collect(), span })
}

/// Reject a mapping that repeats a key, pointing at both.
pub fn check_unique_keys(entries: &[(Spanned<String>, Spanned<Tree>)], what: &str) -> Result<(), Diagnostic> {
    check_unique_names(entries.iter().map(|(k, _)| k), what)
}

/// Reject a name given twice ("duplicate parameter `T`"), pointing at both; both front ends
/// use this for every kind of name.
pub fn check_unique_names<'a>(names: impl Iterator<Item = &'a Spanned<String>>, what: &str) -> Result<(), Diagnostic> {
    first_repeat(names).map_or(Ok(()), |(again, first)| {
        Err(Diagnostic::at(&again.span, format!("duplicate {what} `{}`", again.value))
            .label("defined again here")
            .related(&first.span, "first defined here"))
    })
}

/// Reject a node declared twice.
pub fn check_unique_nodes(nodes: &[Spanned<String>]) -> Result<(), Diagnostic> {
    first_repeat(nodes.iter()).map_or(Ok(()), |(again, first)| {
        Err(Diagnostic::at(&again.span, format!("node `{}` is declared twice", again.value))
            .label("second declaration")
            .related(&first.span, "first declared here"))
    })
}

/// The first name that repeats an earlier one, with that earlier one. A map from name to
/// first occurrence keeps this linear for circuits of 100k elements.
fn first_repeat<'a>(names: impl Iterator<Item = &'a Spanned<String>>) -> Option<(&'a Spanned<String>, &'a Spanned<String>)> {
    let mut first: std::collections::HashMap<&str, &Spanned<String>> = std::collections::HashMap::new();
    for n in names {
        if let Some(f) = first.get(n.value.as_str()) {
            return Some((n, f));
        }
        first.insert(&n.value, n);
    }
    None
}

pub fn expect_map<'a>(tree: &'a Spanned<Tree>, what: &str, expected: &str) -> Result<&'a [(Spanned<String>, Spanned<Tree>)], Diagnostic> {
    match &tree.value {
        Tree::Map(m) => Ok(m),
        Tree::Null => Ok(&[]),
        other => {
            Err(Diagnostic::at(&tree.span, format!("{what} is {}, not a mapping", other.kind_name())).label(format!("expected {expected}")))
        }
    }
}

pub fn expect_list<'a>(tree: &'a Spanned<Tree>, what: &str) -> Result<&'a [Spanned<Tree>], Diagnostic> {
    match &tree.value {
        Tree::List(l) => Ok(l),
        Tree::Null => Ok(&[]),
        other => {
            Err(Diagnostic::at(&tree.span, format!("{what} is {}, not a list", other.kind_name())).label("expected a list, e.g. `[a, b]`"))
        }
    }
}

pub fn expect_scalar(tree: &Spanned<Tree>, what: &str) -> Result<Spanned<String>, Diagnostic> {
    match &tree.value {
        Tree::Scalar(s) => Ok(Spanned::new(s.clone(), tree.span.clone())),
        other => Err(Diagnostic::at(&tree.span, format!("{what} is {}", other.kind_name()))
            .label("expected a single value (a number, an expression or a name)")),
    }
}

pub fn scalar_entries(tree: &Spanned<Tree>, what: &str, item: &str) -> Result<Vec<Entry>, Diagnostic> {
    let entries = expect_map(tree, what, &format!("a mapping of {item} names to values"))?;
    check_unique_keys(entries, item)?;
    entries.iter().map(|(k, v)| Ok((k.clone(), expect_scalar(v, &format!("{item} `{}`", k.value))?))).collect()
}
