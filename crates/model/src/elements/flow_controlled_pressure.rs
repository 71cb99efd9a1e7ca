//! Flow-controlled pressure source (SPICE's H element): a pressure drop proportional to the
//! flow of another element. The paper's published code couples the pulmonary inlet pressure
//! to the tricuspid flow this way; this element expresses that without a special case.

use crate::primitive::{Primitive, PrimitiveKind};
use crate::registry::{Constraint, ElementKind, Expansion, ParamSpec, RefSpec};
use circuitc_expr::Dim;

/// The `flow_controlled_pressure` kind: P_from - P_to = gain x another element's flow.
pub static KIND: ElementKind = ElementKind {
    name: "flow_controlled_pressure",
    summary: "pressure drop from -> to equal to gain x the flow of another element",
    equations: "P_from - P_to = gain * q_control   (the branch's own flow is whatever flow balance needs)",
    ports: &["from", "to"],
    params: &[ParamSpec {
        name: "gain",
        dim: Dim::RESISTANCE,
        default: None,
        constraint: Constraint::Any,
        time_varying: false,
        doc: "pressure drop per unit controlling flow",
    }],
    states: &[],
    references: &[RefSpec { name: "control", doc: "element whose flow controls the drop (for a composite, its first branch)" }],
    optional_ports: &[],
    expand,
    merge_parallel: None,
    user: None,
};

fn expand(e: &Expansion) -> Vec<Primitive> {
    e.single(PrimitiveKind::FlowControlledPressure { from: e.port(0), to: e.port(1), gain: e.value("gain"), control: e.refs[0].clone() })
}
