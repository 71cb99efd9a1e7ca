//! Smooth valve (svZeroDSolver's ValveTanh; Pfaller et al. 2019, eq. 16 and 22): a
//! resistance that moves from Rmax to Rmin through a tanh of the pressure drop.

use crate::primitive::{Primitive, PrimitiveKind, ResistiveLaw};
use crate::registry::{Constraint, ElementKind, Expansion, ParamSpec};
use circuitc_expr::Dim;
use std::sync::Arc;

/// 1 / pressure: the steepness of the switch.
const PER_PRESSURE: Dim = Dim::new(-1, 1, 2);

/// The `tanh_valve` kind: a valve without state whose resistance follows a tanh of the
/// pressure drop.
pub static KIND: ElementKind = ElementKind {
    name: "tanh_valve",
    summary: "valve without state whose resistance switches smoothly between Rmax and Rmin with the pressure drop",
    equations: "q = dP / R(dP),  R(dP) = Rmin + (Rmax - Rmin) (1 + tanh(-k dP)) / 2;  dP = P_from - P_to",
    ports: &["from", "to"],
    params: &[
        ParamSpec::new("Rmin", Dim::RESISTANCE, Constraint::Positive, "open resistance (dP >> 1/k)"),
        ParamSpec::new("Rmax", Dim::RESISTANCE, Constraint::Positive, "closed resistance (dP << -1/k)"),
        ParamSpec::new("k", PER_PRESSURE, Constraint::Positive, "steepness of the switch"),
    ],
    states: &[],
    references: &[],
    optional_ports: &[],
    expand,
    merge_parallel: Some(|v, _init, k, kind| kind.scale_params(v, &["Rmin", "Rmax"], &[], k)),
    user: None,
};

/// The tanh valve law: q = dP / R(dP), R moving from Rmax to Rmin as dP rises.
#[derive(Debug, Clone)]
pub struct TanhValve {
    /// Open resistance Rmin, mmHg s/ml (dP >> 1/k).
    pub r_min: f64,
    /// Closed resistance Rmax, mmHg s/ml (dP << -1/k).
    pub r_max: f64,
    /// Steepness k of the switch, 1/mmHg.
    pub k: f64,
}

impl ResistiveLaw for TanhValve {
    fn flow(&self, _t: f64, dp: f64) -> (f64, f64) {
        let th = (-self.k * dp).tanh();
        let half = 0.5 * (self.r_max - self.r_min);
        let r = self.r_min + half * (1.0 + th);
        // dR/ddP = -half k (1 - tanh^2).
        let dr = -half * self.k * (1.0 - th * th);
        (dp / r, 1.0 / r - dp * dr / (r * r))
    }
    fn reference_conductance(&self) -> f64 {
        1.0 / self.r_min
    }
}

fn expand(e: &Expansion) -> Vec<Primitive> {
    let law = TanhValve { r_min: e.value("Rmin"), r_max: e.value("Rmax"), k: e.value("k") };
    e.single(PrimitiveKind::NonlinearResistor { from: e.port(0), to: e.port(1), law: Arc::new(law) })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn limits_and_slope() {
        let v = TanhValve { r_min: 0.01, r_max: 100.0, k: 5.0 };
        // Far forward: R -> Rmin; far backward: R -> Rmax; at zero, the mean resistance.
        assert!((v.flow(0.0, 10.0).0 - 10.0 / 0.01).abs() < 1e-6);
        assert!((v.flow(0.0, -10.0).0 + 10.0 / 100.0).abs() < 1e-12);
        assert!((v.flow(0.0, 0.0).1 - 1.0 / 50.005).abs() < 1e-12);
        for dp in [-1.0, -0.1, 0.05, 0.3, 2.0] {
            let h = 1e-6;
            let fd = (v.flow(0.0, dp + h).0 - v.flow(0.0, dp - h).0) / (2.0 * h);
            assert!((v.flow(0.0, dp).1 - fd).abs() < 1e-6 * fd.abs().max(1.0), "dp {dp}");
        }
    }
}
