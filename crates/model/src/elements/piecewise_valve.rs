//! Ideal-diode valve with two resistances (svZeroDSolver's PiecewiseValve; the valves of
//! Regazzoni et al. 2022): open resistance when the pressure drop is forward, closed otherwise.

use crate::primitive::{Primitive, PrimitiveKind, ResistiveLaw};
use crate::registry::{Constraint, ElementKind, Expansion, ParamSpec};
use circuitc_expr::Dim;
use std::sync::Arc;

/// The `piecewise_valve` kind: an ideal-diode valve with open and closed resistances.
pub static KIND: ElementKind = ElementKind {
    name: "piecewise_valve",
    summary: "diode-like valve without state: resistance Rmin when open (P_from > P_to), Rmax when closed",
    equations: "q = dP / R,  R = Rmin if dP > 0, else Rmax;  dP = P_from - P_to",
    ports: &["from", "to"],
    params: &[
        ParamSpec::new("Rmin", Dim::RESISTANCE, Constraint::Positive, "open (forward) resistance"),
        ParamSpec::new("Rmax", Dim::RESISTANCE, Constraint::Positive, "closed (backward) resistance"),
    ],
    states: &[],
    references: &[],
    optional_ports: &[],
    expand,
    merge_parallel: Some(|v, _init, k, kind| kind.scale_params(v, &["Rmin", "Rmax"], &[], k)),
    user: None,
};

/// q = dP / Rmin forward, dP / Rmax backward: continuous, with a kink at dP = 0.
#[derive(Debug, Clone)]
pub struct PiecewiseValve {
    /// Open (forward) resistance Rmin, mmHg s/ml.
    pub r_min: f64,
    /// Closed (backward) resistance Rmax, mmHg s/ml.
    pub r_max: f64,
}

impl ResistiveLaw for PiecewiseValve {
    fn flow(&self, t: f64, dp: f64) -> (f64, f64) {
        self.piece_flow(t, dp > 0.0, dp)
    }
    fn reference_conductance(&self) -> f64 {
        1.0 / self.r_min
    }
    fn has_pieces(&self) -> bool {
        true
    }
    fn piece_flow(&self, _t: f64, forward: bool, dp: f64) -> (f64, f64) {
        let g = if forward { 1.0 / self.r_min } else { 1.0 / self.r_max };
        (g * dp, g)
    }
}

fn expand(e: &Expansion) -> Vec<Primitive> {
    let law = PiecewiseValve { r_min: e.value("Rmin"), r_max: e.value("Rmax") };
    e.single(PrimitiveKind::NonlinearResistor { from: e.port(0), to: e.port(1), law: Arc::new(law) })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn open_and_closed_resistances() {
        let v = PiecewiseValve { r_min: 0.01, r_max: 100.0 };
        assert_eq!(v.flow(0.0, 2.0), (200.0, 100.0));
        assert_eq!(v.flow(0.0, -2.0), (-0.02, 0.01));
        assert_eq!(v.flow(0.0, 0.0).0, 0.0);
    }
}
