//! Primitives: the few building blocks the compiler understands. Every element kind expands
//! into these; the compiler never sees element kinds.
//!
//! Nodes carry pressures, branches carry flows (from -> to). `ground` is the reference node
//! at pressure 0.

use circuitc_expr::TimeFn;
use std::fmt;
use std::sync::Arc;

/// The name of the reference node at pressure 0; every circuit has it without declaring it.
pub const GROUND: &str = "ground";

/// One building block of an expanded element, as the compiler takes it.
#[derive(Clone, Debug)]
pub struct Primitive {
    /// Name shown in the compiled system (`systemic.Za`, `MV`).
    pub label: String,
    /// The element (by name) that made it: errors and `--set` paths refer to that element.
    pub element: String,
    /// What it is, its nodes and its values.
    pub kind: PrimitiveKind,
}

/// The primitives the compiler knows. Node fields are node names (`ground` included); values
/// are in internal units (mmHg, ml, s); `state` fields name the state in the compiled system.
#[derive(Clone, Debug)]
pub enum PrimitiveKind {
    /// q = (P_from - P_to) / r.
    Resistor {
        /// Node the positive flow leaves.
        from: String,
        /// Node the positive flow enters.
        to: String,
        /// Resistance r, mmHg s/ml.
        r: f64,
    },
    /// Storage to ground with pressure as state: C dP/dt = sum of inflows.
    Compliance {
        /// The node whose pressure is the state.
        node: String,
        /// Compliance C, ml/mmHg.
        c: f64,
        /// Name of the pressure state.
        state: String,
        /// Initial pressure, mmHg.
        p0: f64,
    },
    /// Storage to ground with volume as state: P = law(t, V), dV/dt = sum of inflows.
    Chamber {
        /// The node whose pressure the law gives.
        node: String,
        /// The pressure-volume law.
        law: Arc<dyn ChamberLaw>,
        /// The unstressed volume, ml (for checks and reports; the law holds its own).
        v0: f64,
        /// Name of the volume state.
        state: String,
        /// Initial volume, ml.
        volume0: f64,
    },
    /// One of n chambers to ground whose pressures are one law of t and all n volumes
    /// (ventricles coupled through their septum and pericardium): P_node = law_index(t, V_1..V_n),
    /// dV/dt = sum of inflows. The chambers of a group hold the same `law` (one `Arc`), one
    /// primitive per index 0..n.
    CoupledChamber {
        /// The node whose pressure the law gives.
        node: String,
        /// The law of the whole group.
        law: Arc<dyn CoupledLaw>,
        /// This chamber's place among the law's volumes and pressures.
        index: usize,
        /// Name of the volume state.
        state: String,
        /// Initial volume, ml.
        volume0: f64,
    },
    /// Storage between two nodes with the pressure difference as state (a compliance whose
    /// reference is not ground): C d(P_from - P_to)/dt = flow into `from` through it.
    Capacitor {
        /// Node the stored flow enters.
        from: String,
        /// Node it leaves at, the outside of the wall.
        to: String,
        /// Compliance C, ml/mmHg.
        c: f64,
        /// Name of the state P_from - P_to.
        state: String,
        /// Initial P_from - P_to, mmHg.
        p0: f64,
    },
    /// A branch without state whose flow is a nonlinear function of its pressure drop:
    /// q = law.flow(P_from - P_to) (piecewise and tanh valves, stenoses).
    NonlinearResistor {
        /// Node the positive flow leaves.
        from: String,
        /// Node the positive flow enters.
        to: String,
        /// The flow as a function of the pressure drop.
        law: Arc<dyn ResistiveLaw>,
    },
    /// A branch whose flow is a state with its own dynamics (inertance, valve).
    Flow {
        /// Node the positive flow leaves.
        from: String,
        /// Node the positive flow enters.
        to: String,
        /// The states' dynamics.
        law: Arc<dyn FlowLaw>,
        /// Names of the law's states, the flow first.
        states: Vec<String>,
        /// Their initial values (ml/s for the flow).
        init: Vec<f64>,
    },
    /// q = f(t), whatever the pressures.
    FlowSource {
        /// Node the prescribed flow leaves.
        from: String,
        /// Node it enters.
        to: String,
        /// The flow q(t), ml/s.
        q: TimeFn,
    },
    /// P_node = p(t).
    PressureSource {
        /// The node held at the pressure.
        node: String,
        /// The pressure p(t), mmHg.
        p: TimeFn,
    },
    /// P_from - P_to = gain * (flow of the primitive labelled `control`).
    FlowControlledPressure {
        /// Node of P_from.
        from: String,
        /// Node of P_to.
        to: String,
        /// Gain, mmHg s/ml.
        gain: f64,
        /// Label of the primitive whose flow controls the difference.
        control: String,
    },
    /// P_from - P_to = gain * (P_ctrl_from - P_ctrl_to) (SPICE's E source).
    PressureControlledPressure {
        /// Node of P_from.
        from: String,
        /// Node of P_to.
        to: String,
        /// Gain, dimensionless.
        gain: f64,
        /// Node of P_ctrl_from, the sensed difference's first node.
        ctrl_from: String,
        /// Node of P_ctrl_to.
        ctrl_to: String,
    },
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
            PrimitiveKind::Compliance { node, .. }
            | PrimitiveKind::Chamber { node, .. }
            | PrimitiveKind::CoupledChamber { node, .. }
            | PrimitiveKind::PressureSource { node, .. } => vec![node, GROUND],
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
    /// Chambers with the same timing (both atria, both ventricles) share one curve c(t) and
    /// differ only in how they map it to their activation: the key naming that curve (its
    /// kind and timing parameters, bit for bit), so the compiler evaluates it once per time
    /// point for all of them. `None` (the default): this law's activation is not shared.
    fn shared_curve(&self) -> Option<Vec<u64>> {
        None
    }
    /// c(t), the curve `shared_curve` names (by default the activation itself).
    fn shared_value(&self, t: f64) -> f64 {
        self.activation(t)
    }
    /// The activation from the shared curve's value: `activation(t) == from_shared(shared_value(t))`.
    fn from_shared(&self, c: f64) -> f64 {
        c
    }
}

/// The pressure-volume law of a group of coupled chambers: n volumes in, n pressures out,
/// with the exact Jacobian (the compiler's Jacobian is built from it by the chain rule).
pub trait CoupledLaw: Send + Sync + fmt::Debug {
    /// Number of chambers n.
    fn len(&self) -> usize;
    /// Pressures `p` (mmHg) at time `t` and volumes `v` (ml), and `dp_dv[i * n + j]` =
    /// dP_i/dV_j (row-major). `false` when the law has no solution there (an internal solve
    /// failed); the integrator then retries with a smaller step.
    fn pressures(&self, t: f64, v: &[f64], p: &mut [f64], dp_dv: &mut [f64]) -> bool;
}

/// The flow law of a stateless nonlinear branch: q = flow(t, dp) with dp = P_from - P_to.
/// Laws must be continuous and nondecreasing in dp, so the network's pressures are unique;
/// they may change with time t (a user kind's resistance R(t)), the built-in ones do not.
pub trait ResistiveLaw: Send + Sync + fmt::Debug {
    /// Flow (ml/s) and dq/d(dp) at time t (s) and pressure drop dp (mmHg).
    fn flow(&self, t: f64, dp: f64) -> (f64, f64);
    /// Whether the law is two smooth pieces meeting at dp = 0 (an ideal-diode valve): the
    /// compiler then integrates one piece at a time and switches where dp crosses 0 (root
    /// finding), so the integrator never steps across the kink. Default: no.
    fn has_pieces(&self) -> bool {
        false
    }
    /// Flow and slope of the forward (dp > 0) or backward piece, continued past dp = 0.
    fn piece_flow(&self, t: f64, _forward: bool, dp: f64) -> (f64, f64) {
        self.flow(t, dp)
    }
    /// A conductance (ml/(s mmHg)) representative of the law, > 0: the compiler folds it
    /// into the linear network and solves only the remainder by Newton's method.
    fn reference_conductance(&self) -> f64;
}

/// Dynamics of a branch whose flow is a state. States are `[q, extra...]`; the law sees
/// only time t, its own states and the pressure drop dp = P_from - P_to across it.
pub trait FlowLaw: Send + Sync + fmt::Debug {
    /// Number of states (q first).
    fn len(&self) -> usize;
    /// The states' derivatives `dy` at time `t` (s), pressure drop `dp` (mmHg) and states `y`.
    fn rhs(&self, t: f64, dp: f64, y: &[f64], dy: &mut [f64]);
    /// `d_dy[i * len + j]` = d dy_i / d y_j (row-major) and `d_ddp[i]` = d dy_i / d dp.
    /// Both arrays are zeroed by the caller.
    fn jacobian(&self, t: f64, dp: f64, y: &[f64], d_dy: &mut [f64], d_ddp: &mut [f64]);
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
    /// its states hold still (derivatives 0) until dp turns positive. Default: none. The
    /// methods below generalise this to held modes numbered from 1 (0 is free motion): the
    /// compiler switches modes by root finding and calls `held_rhs` while one is held.
    fn freezes(&self) -> bool {
        false
    }
    /// While moving: the branch freezes (`hold`) where this falls through zero; it sees the
    /// states only, so the root function needs no network solve.
    fn freeze_when(&self, _y: &[f64]) -> f64 {
        1.0
    }
    /// The states a frozen branch holds (a closed valve: no flow, fully closed).
    fn frozen_states(&self, _y: &mut [f64]) {}
    /// Whether the law's held modes are part of its physics (a leaflet stopped at its bounds),
    /// kept when the simulation's `freeze_valves` is 0. Default: no (freezing is optional).
    fn bounded(&self) -> bool {
        false
    }
    /// `freeze_when` fell through zero at drop `dp`: the mode the branch goes into (0: it keeps
    /// moving), with its states set for that mode. Default: frozen (mode 1) if dp < 0.
    fn hold(&self, dp: f64, y: &mut [f64]) -> usize {
        if dp < 0.0 {
            self.frozen_states(y);
            1
        } else {
            0
        }
    }
    /// In held mode `mode`: the branch moves again where this falls through zero. Default: -dp
    /// (a frozen valve thaws when its drop turns positive).
    fn release_when(&self, _mode: usize, dp: f64, _y: &[f64]) -> f64 {
        -dp
    }
    /// The derivatives in held mode `mode`. Default: all states still.
    fn held_rhs(&self, _mode: usize, _dp: f64, _y: &[f64], dy: &mut [f64]) {
        dy.fill(0.0);
    }
    /// Their derivatives, as in `jacobian` (arrays zeroed by the caller). Default: none.
    fn held_jacobian(&self, _mode: usize, _dp: f64, _y: &[f64], _d_dy: &mut [f64], _d_ddp: &mut [f64]) {}
    /// On a restart from outside: whether states `y` at drop `dp` still belong to held mode
    /// `mode`. Default: y holds the frozen states and dp is not positive.
    fn still_held(&self, _mode: usize, dp: f64, y: &[f64]) -> bool {
        let mut held = y.to_vec();
        self.frozen_states(&mut held);
        held == y && dp <= 0.0
    }
}
