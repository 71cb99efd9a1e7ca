//! Primitives: the few building blocks the compiler understands. Every element kind expands
//! into these; the compiler never sees element kinds.
//!
//! Nodes carry pressures, branches carry flows (from -> to). `ground` is the reference node
//! at pressure 0.

use circuitc_expr::TimeFn;
use std::fmt;
use std::sync::Arc;

pub const GROUND: &str = "ground";

#[derive(Clone, Debug)]
pub struct Primitive {
    /// Name shown in the compiled system (`systemic.Za`, `MV`).
    pub label: String,
    /// The element (by name) that made it: errors and `--set` paths refer to that element.
    pub element: String,
    pub kind: PrimitiveKind,
}

#[derive(Clone, Debug)]
pub enum PrimitiveKind {
    /// q = (P_from - P_to) / r.
    Resistor { from: String, to: String, r: f64 },
    /// Storage to ground with pressure as state: C dP/dt = sum of inflows.
    Compliance { node: String, c: f64, state: String, p0: f64 },
    /// Storage to ground with volume as state: P = e(t) (V - v0), dV/dt = sum of inflows.
    Chamber { node: String, elastance: Arc<dyn Elastance>, v0: f64, state: String, volume0: f64 },
    /// A branch whose flow is a state with its own dynamics (inertance, valve).
    Flow { from: String, to: String, law: Arc<dyn FlowLaw>, states: Vec<String>, init: Vec<f64> },
    /// q = f(t), whatever the pressures.
    FlowSource { from: String, to: String, q: TimeFn },
    /// P_node = p(t).
    PressureSource { node: String, p: TimeFn },
    /// P_from - P_to = gain * (flow of the primitive labelled `control`).
    FlowControlledPressure { from: String, to: String, gain: f64, control: String },
}

impl PrimitiveKind {
    /// Nodes this primitive touches (`ground` included), for graph building.
    pub fn nodes(&self) -> Vec<&str> {
        match self {
            PrimitiveKind::Resistor { from, to, .. }
            | PrimitiveKind::Flow { from, to, .. }
            | PrimitiveKind::FlowSource { from, to, .. }
            | PrimitiveKind::FlowControlledPressure { from, to, .. } => vec![from, to],
            PrimitiveKind::Compliance { node, .. } | PrimitiveKind::Chamber { node, .. } | PrimitiveKind::PressureSource { node, .. } => {
                vec![node, GROUND]
            }
        }
    }
}

/// Time-varying elastance E(t) of a chamber (mmHg/ml).
pub trait Elastance: Send + Sync + fmt::Debug {
    fn elastance(&self, t: f64) -> f64;
}

/// Dynamics of a branch whose flow is a state. States are `[q, extra...]`; the law sees
/// only its own states and the pressure drop dp = P_from - P_to across it.
pub trait FlowLaw: Send + Sync + fmt::Debug {
    /// Number of states (q first).
    fn len(&self) -> usize;
    fn rhs(&self, dp: f64, y: &[f64], dy: &mut [f64]);
    /// `d_dy[i * len + j]` = d dy_i / d y_j (row-major) and `d_ddp[i]` = d dy_i / d dp.
    /// Both arrays are zeroed by the caller.
    fn jacobian(&self, dp: f64, y: &[f64], d_dy: &mut [f64], d_ddp: &mut [f64]);
}
