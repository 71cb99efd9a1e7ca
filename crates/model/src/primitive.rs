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
    /// Storage to ground with volume as state: P = law(t, V), dV/dt = sum of inflows.
    /// `v0` is the unstressed volume (for checks and reports; the law holds its own).
    Chamber { node: String, law: Arc<dyn ChamberLaw>, v0: f64, state: String, volume0: f64 },
    /// Storage between two nodes with the pressure difference as state (a compliance whose
    /// reference is not ground): C d(P_from - P_to)/dt = flow into `from` through it.
    Capacitor { from: String, to: String, c: f64, state: String, p0: f64 },
    /// A branch without state whose flow is a nonlinear function of its pressure drop:
    /// q = law.flow(P_from - P_to) (piecewise and tanh valves, stenoses).
    NonlinearResistor { from: String, to: String, law: Arc<dyn ResistiveLaw> },
    /// A branch whose flow is a state with its own dynamics (inertance, valve).
    Flow { from: String, to: String, law: Arc<dyn FlowLaw>, states: Vec<String>, init: Vec<f64> },
    /// q = f(t), whatever the pressures.
    FlowSource { from: String, to: String, q: TimeFn },
    /// P_node = p(t).
    PressureSource { node: String, p: TimeFn },
    /// P_from - P_to = gain * (flow of the primitive labelled `control`).
    FlowControlledPressure { from: String, to: String, gain: f64, control: String },
    /// P_from - P_to = gain * (P_ctrl_from - P_ctrl_to) (SPICE's E source).
    PressureControlledPressure { from: String, to: String, gain: f64, ctrl_from: String, ctrl_to: String },
}

impl PrimitiveKind {
    /// Nodes this primitive touches (`ground` included), for graph building.
    pub fn nodes(&self) -> Vec<&str> {
        match self {
            PrimitiveKind::Resistor { from, to, .. }
            | PrimitiveKind::Flow { from, to, .. }
            | PrimitiveKind::FlowSource { from, to, .. }
            | PrimitiveKind::FlowControlledPressure { from, to, .. }
            | PrimitiveKind::PressureControlledPressure { from, to, .. }
            | PrimitiveKind::Capacitor { from, to, .. }
            | PrimitiveKind::NonlinearResistor { from, to, .. } => vec![from, to],
            PrimitiveKind::Compliance { node, .. } | PrimitiveKind::Chamber { node, .. } | PrimitiveKind::PressureSource { node, .. } => {
                vec![node, GROUND]
            }
        }
    }
}

/// A chamber's pressure-volume law, split in two so the compiler can evaluate the dear,
/// time-only part once per time point: every CVODE Newton iteration within a step asks at the
/// same t.
pub trait ChamberLaw: Send + Sync + fmt::Debug {
    /// The time-only part at time t (an activation in [0, 1], or an elastance E(t)).
    fn activation(&self, t: f64) -> f64;
    /// Pressure P (mmHg) and dP/dV at activation `a` and volume `v` (ml).
    fn pressure(&self, a: f64, v: f64) -> (f64, f64);
}

/// The flow law of a stateless nonlinear branch: q = flow(dp) with dp = P_from - P_to.
/// Laws must be continuous and nondecreasing in dp, so the network's pressures are unique.
pub trait ResistiveLaw: Send + Sync + fmt::Debug {
    /// Flow (ml/s) and dq/d(dp) at pressure drop dp (mmHg).
    fn flow(&self, dp: f64) -> (f64, f64);
    /// Whether the law is two smooth pieces meeting at dp = 0 (an ideal-diode valve): the
    /// compiler then integrates one piece at a time and switches where dp crosses 0 (root
    /// finding), so the integrator never steps across the kink. Default: no.
    fn has_pieces(&self) -> bool {
        false
    }
    /// Flow and slope of the forward (dp > 0) or backward piece, continued past dp = 0.
    fn piece_flow(&self, _forward: bool, dp: f64) -> (f64, f64) {
        self.flow(dp)
    }
    /// A conductance (ml/(s mmHg)) representative of the law, > 0: the compiler folds it
    /// into the linear network and solves only the remainder by Newton's method.
    fn reference_conductance(&self) -> f64;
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
    /// Scale of state `i` for the integrator's absolute tolerance (rtol times this), when the
    /// circuit sets none: 1000 ml/s for the flow (state 0; a heart valve peaks near 500-900),
    /// 10 for other states.
    fn tolerance_scale(&self, i: usize) -> f64 {
        if i == 0 {
            1000.0
        } else {
            10.0
        }
    }
    /// Whether the branch has a frozen mode (a closed valve whose leak is negligible): frozen,
    /// its states hold still (derivatives 0) until dp turns positive. Default: none.
    fn freezes(&self) -> bool {
        false
    }
    /// While moving: the branch freezes where this falls through zero with dp < 0.
    fn freeze_when(&self, _y: &[f64]) -> f64 {
        1.0
    }
    /// The states a frozen branch holds (a closed valve: no flow, fully closed).
    fn frozen_states(&self, _y: &mut [f64]) {}
}
