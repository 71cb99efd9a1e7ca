//! Compliance (capacitor to ground): a vessel that stores volume in proportion to pressure.

use crate::primitive::{Primitive, PrimitiveKind};
use crate::registry::{Constraint, ElementKind, Expansion, ParamSpec, StateSpec};
use circuitc_expr::Dim;

/// The `compliance` kind: C to ground, with the node's pressure as the state.
pub static KIND: ElementKind = ElementKind {
    name: "compliance",
    summary: "compliance from a node to ground; its pressure is a state",
    equations: "C dP/dt = sum of flows into the node;  stored volume = C P",
    ports: &["node"],
    params: &[ParamSpec {
        name: "C",
        dim: Dim::COMPLIANCE,
        default: None,
        constraint: Constraint::Positive,
        time_varying: false,
        doc: "compliance",
    }],
    states: &[StateSpec { name: "P", dim: Dim::PRESSURE, default_init: 0.0, doc: "node pressure" }],
    references: &[],
    optional_ports: &[],
    expand,
    merge_parallel: Some(|v, _init, k, kind| kind.scale_params(v, &[], &["C"], k)),
    user: None,
};

fn expand(e: &Expansion) -> Vec<Primitive> {
    e.single(PrimitiveKind::Compliance { node: e.port(0), c: e.value("C"), state: e.label("P"), p0: e.init("P") })
}
