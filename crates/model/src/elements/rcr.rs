//! Three-element Windkessel (RCR): characteristic impedance Za, then a compliance C to
//! ground, then the peripheral resistance R. Defined as an expansion into primitives.

use crate::primitive::{Primitive, PrimitiveKind};
use crate::registry::{Constraint, ElementKind, Expansion, ParamSpec, StateSpec};
use circuitc_expr::Dim;

/// The `rcr` kind: a three-element Windkessel (Za, then C to ground, then R).
pub static KIND: ElementKind = ElementKind {
    name: "rcr",
    summary: "three-element Windkessel: Za, then C to ground, then R",
    equations: "P_from = P_c + Za q_in;  C dP_c/dt = q_in - q_out;  q_out = (P_c - P_to) / R",
    ports: &["from", "to"],
    params: &[
        ParamSpec {
            name: "Za",
            dim: Dim::RESISTANCE,
            default: None,
            constraint: Constraint::Positive,
            time_varying: false,
            doc: "characteristic (proximal) resistance",
        },
        ParamSpec {
            name: "R",
            dim: Dim::RESISTANCE,
            default: None,
            constraint: Constraint::Positive,
            time_varying: false,
            doc: "peripheral (distal) resistance",
        },
        ParamSpec {
            name: "C",
            dim: Dim::COMPLIANCE,
            default: None,
            constraint: Constraint::Positive,
            time_varying: false,
            doc: "compliance",
        },
    ],
    states: &[StateSpec { name: "Pc", dim: Dim::PRESSURE, default_init: 0.0, doc: "pressure of the compliance" }],
    references: &[],
    optional_ports: &[],
    expand,
    merge_parallel: Some(|v, _init, k, kind| kind.scale_params(v, &["Za", "R"], &["C"], k)),
    user: None,
};

fn expand(e: &Expansion) -> Vec<Primitive> {
    let c = e.internal_node("c");
    let make = |suffix: &str, kind| Primitive { label: e.label(suffix), element: e.name.to_string(), kind };
    vec![
        make("Za", PrimitiveKind::Resistor { from: e.port(0), to: c.clone(), r: e.value("Za") }),
        make("C", PrimitiveKind::Compliance { node: c.clone(), c: e.value("C"), state: e.label("Pc"), p0: e.init("Pc") }),
        make("R", PrimitiveKind::Resistor { from: c, to: e.port(1), r: e.value("R") }),
    ]
}
