//! Linear resistor (Poiseuille resistance of a vessel segment).

use crate::primitive::{Primitive, PrimitiveKind};
use crate::registry::{Constraint, ElementKind, Expansion, ParamSpec};
use circuitc_expr::Dim;

/// The `resistor` kind: q = (P_from - P_to) / R.
pub static KIND: ElementKind = ElementKind {
    name: "resistor",
    summary: "linear resistance between two nodes",
    equations: "q = (P_from - P_to) / R",
    ports: &["from", "to"],
    params: &[ParamSpec {
        name: "R",
        dim: Dim::RESISTANCE,
        default: None,
        constraint: Constraint::Positive,
        time_varying: false,
        doc: "resistance",
    }],
    states: &[],
    references: &[],
    optional_ports: &[],
    expand,
    merge_parallel: Some(|v, _init, k, kind| kind.scale_params(v, &["R"], &[], k)),
    user: None,
};

fn expand(e: &Expansion) -> Vec<Primitive> {
    e.single(PrimitiveKind::Resistor { from: e.port(0), to: e.port(1), r: e.value("R") })
}
