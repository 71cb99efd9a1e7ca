//! Inertance: the inertia of blood in a vessel segment; its flow is a state.

use crate::primitive::{FlowLaw, Primitive, PrimitiveKind};
use crate::registry::{Constraint, ElementKind, Expansion, ParamSpec, StateSpec};
use circuitc_expr::Dim;
use std::sync::Arc;

/// The `inertance` kind: L dq/dt = P_from - P_to, with the flow as the state.
pub static KIND: ElementKind = ElementKind {
    name: "inertance",
    summary: "blood inertia between two nodes; its flow is a state",
    equations: "L dq/dt = P_from - P_to",
    ports: &["from", "to"],
    params: &[ParamSpec {
        name: "L",
        dim: Dim::INERTANCE,
        default: None,
        constraint: Constraint::Positive,
        time_varying: false,
        doc: "inertance",
    }],
    states: &[StateSpec { name: "q", dim: Dim::FLOW, default_init: 0.0, doc: "flow from -> to" }],
    references: &[],
    optional_ports: &[],
    expand,
    merge_parallel: Some(|v, init, k, kind| {
        kind.scale_params(v, &["L"], &[], k);
        init[0] *= k;
    }),
    user: None,
};

/// L dq/dt = dp (also a chamber's outflow inertance).
#[derive(Debug)]
pub struct Inertance {
    inv_l: f64,
}

impl Inertance {
    /// The law for inertance `l` (mmHg s^2/ml, > 0).
    pub fn new(l: f64) -> Inertance {
        Inertance { inv_l: 1.0 / l }
    }
}

impl FlowLaw for Inertance {
    fn len(&self) -> usize {
        1
    }
    fn rhs(&self, _t: f64, dp: f64, _y: &[f64], dy: &mut [f64]) {
        dy[0] = dp * self.inv_l;
    }
    fn jacobian(&self, _t: f64, _dp: f64, _y: &[f64], _d_dy: &mut [f64], d_ddp: &mut [f64]) {
        d_ddp[0] = self.inv_l;
    }
}

fn expand(e: &Expansion) -> Vec<Primitive> {
    e.single(PrimitiveKind::Flow {
        from: e.port(0),
        to: e.port(1),
        law: Arc::new(Inertance::new(e.value("L"))),
        states: vec![e.label("q")],
        init: vec![e.init("q")],
    })
}
