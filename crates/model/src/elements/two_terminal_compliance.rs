//! Compliance between two nodes: a vessel wall whose outside pressure is another node's
//! (intramyocardial, pericardial or thoracic pressure) instead of zero.

use crate::primitive::{Primitive, PrimitiveKind};
use crate::registry::{Constraint, ElementKind, Expansion, ParamSpec, StateSpec};
use circuitc_expr::Dim;

/// The `two_terminal_compliance` kind: C between two nodes, with P_from - P_to as the state.
pub static KIND: ElementKind = ElementKind {
    name: "two_terminal_compliance",
    summary: "compliance between two nodes; the transmural pressure P_from - P_to is a state",
    equations: "C d(P_from - P_to)/dt = q,  q = flow entering at `from` and leaving at `to`;  stored volume = C (P_from - P_to)",
    ports: &["from", "to"],
    params: &[ParamSpec::new("C", Dim::COMPLIANCE, Constraint::Positive, "compliance")],
    states: &[StateSpec { name: "dP", dim: Dim::PRESSURE, default_init: 0.0, doc: "transmural pressure P_from - P_to" }],
    references: &[],
    optional_ports: &[],
    expand,
    merge_parallel: Some(|v, _init, k, kind| kind.scale_params(v, &[], &["C"], k)),
    user: None,
};

fn expand(e: &Expansion) -> Vec<Primitive> {
    e.single(PrimitiveKind::Capacitor { from: e.port(0), to: e.port(1), c: e.value("C"), state: e.label("dP"), p0: e.init("dP") })
}
