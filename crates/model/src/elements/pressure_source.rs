//! Prescribed pressure: a node held at a given pressure waveform (a reservoir, a measured trace).

use crate::primitive::{Primitive, PrimitiveKind};
use crate::registry::{Constraint, ElementKind, Expansion, ParamSpec};
use circuitc_expr::Dim;

/// The `pressure_source` kind: a node held at a prescribed pressure P(t).
pub static KIND: ElementKind = ElementKind {
    name: "pressure_source",
    summary: "holds a node at a prescribed pressure P(t), relative to ground",
    equations: "P_node = P(t)   (P may use the time t, e.g. `10*sin(2*pi*t/T) mmHg`)",
    ports: &["node"],
    params: &[ParamSpec {
        name: "P",
        dim: Dim::PRESSURE,
        default: None,
        constraint: Constraint::Any,
        time_varying: true,
        doc: "pressure waveform",
    }],
    states: &[],
    references: &[],
    optional_ports: &[],
    expand,
    merge_parallel: None,
    user: None,
};

fn expand(e: &Expansion) -> Vec<Primitive> {
    e.single(PrimitiveKind::PressureSource { node: e.port(0), p: e.waveform("P") })
}
