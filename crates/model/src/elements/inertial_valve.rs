//! Inertial valve: an inertance and a resistance in series whose flow is held at zero while
//! the valve is closed. The valves of svZeroDSolver's ClosedLoopHeartAndPulmonary
//! (ClosedLoopHeartPulmonary.cpp, get_valve_positions; Sankaran et al. 2012): open, L dq/dt =
//! dP - R q; closed when dP <= 0 and q <= 0, with q = 0 until dP turns positive.

use crate::primitive::{FlowLaw, Primitive, PrimitiveKind};
use crate::registry::{Constraint, ElementKind, Expansion, ParamSpec, StateSpec};
use circuitc_expr::Dim;
use std::sync::Arc;

/// The `inertial_valve` kind.
pub static KIND: ElementKind = ElementKind {
    name: "inertial_valve",
    summary: "valve with inertia: L dq/dt = dP - R q while open; closed (q held at 0) from q = 0 with dP < 0 until dP > 0",
    equations: "open: L dq/dt = P_from - P_to - R q;  closes when q falls to 0 with dP < 0, reopens when dP rises through 0\n\
                (root finding, with the simulation's freeze_valves = 1, the default; with 0 the flow is integrated through closure)",
    ports: &["from", "to"],
    params: &[
        ParamSpec::new("L", Dim::INERTANCE, Constraint::Positive, "inertance of the open valve"),
        ParamSpec::new("R", Dim::RESISTANCE, Constraint::NonNegative, "resistance of the open valve").or("0"),
    ],
    states: &[StateSpec { name: "q", dim: Dim::FLOW, default_init: 0.0, doc: "flow from -> to" }],
    references: &[],
    optional_ports: &[],
    expand,
    merge_parallel: None,
    user: None,
};

/// A flow this far below zero counts as the closing one: a valve that starts at q = 0 with a
/// negative drop (svZeroDSolver's zero initial flows) closes at once instead of never seeing
/// q fall through zero. 1e-9 ml/s is far below any tolerance on a flow.
const CLOSING_FLOW: f64 = 1e-9;

/// The open valve's flow law, frozen at q = 0 while closed.
#[derive(Debug)]
pub struct InertialValve {
    /// Inertance L, mmHg s^2/ml.
    pub l: f64,
    /// Resistance R, mmHg s/ml.
    pub r: f64,
}

impl FlowLaw for InertialValve {
    fn len(&self) -> usize {
        1
    }
    fn rhs(&self, _t: f64, dp: f64, y: &[f64], dy: &mut [f64]) {
        dy[0] = (dp - self.r * y[0]) / self.l;
    }
    fn jacobian(&self, _t: f64, _dp: f64, _y: &[f64], d_dy: &mut [f64], d_ddp: &mut [f64]) {
        d_dy[0] = -self.r / self.l;
        d_ddp[0] = 1.0 / self.l;
    }
    fn freezes(&self) -> bool {
        true
    }
    fn freeze_when(&self, y: &[f64]) -> f64 {
        y[0] + CLOSING_FLOW
    }
    fn frozen_states(&self, y: &mut [f64]) {
        y[0] = 0.0;
    }
}

fn expand(e: &Expansion) -> Vec<Primitive> {
    e.single(PrimitiveKind::Flow {
        from: e.port(0),
        to: e.port(1),
        law: Arc::new(InertialValve { l: e.value("L"), r: e.value("R") }),
        states: vec![e.label("q")],
        init: vec![e.init("q")],
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn open_law_and_closing_function() {
        let v = InertialValve { l: 0.5, r: 2.0 };
        let mut dy = [0.0];
        v.rhs(0.0, 3.0, &[1.0], &mut dy);
        assert_eq!(dy[0], (3.0 - 2.0) / 0.5);
        // Closing is where q falls through (just below) zero; a closed valve holds q = 0.
        assert!(v.freeze_when(&[0.0]) > 0.0 && v.freeze_when(&[-1e-6]) < 0.0);
        let mut y = [-3e-10];
        v.frozen_states(&mut y);
        assert_eq!(y, [0.0]);
    }
}
