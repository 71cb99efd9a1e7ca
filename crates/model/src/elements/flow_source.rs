//! Prescribed flow: a branch that carries a given flow waveform whatever the pressures.

use crate::primitive::{Primitive, PrimitiveKind};
use crate::registry::{Constraint, ElementKind, Expansion, ParamSpec};
use circuitc_expr::Dim;

/// The `flow_source` kind: a prescribed flow Q(t) from one node to another.
pub static KIND: ElementKind = ElementKind {
    name: "flow_source",
    summary: "drives a prescribed flow Q(t) from one node to another (either may be `ground`)",
    equations: "q = Q(t)   (Q may use the time t)",
    ports: &["from", "to"],
    params: &[ParamSpec {
        name: "Q",
        dim: Dim::FLOW,
        default: None,
        constraint: Constraint::Any,
        time_varying: true,
        doc: "flow waveform",
    }],
    states: &[],
    references: &[],
    optional_ports: &[],
    expand,
    merge_parallel: None,
    user: None,
};

fn expand(e: &Expansion) -> Vec<Primitive> {
    e.single(PrimitiveKind::FlowSource { from: e.port(0), to: e.port(1), q: e.waveform("Q") })
}
