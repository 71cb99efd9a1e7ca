//! Stenosis: a viscous resistance in series with a quadratic (Bernoulli-type) loss, as in
//! svZeroDSolver's blood vessel with a stenosis coefficient and a Fontan TCPC's K|q|q loss.

use crate::primitive::{Primitive, PrimitiveKind, ResistiveLaw};
use crate::registry::{Constraint, ElementKind, Expansion, ParamSpec};
use circuitc_expr::Dim;
use std::sync::Arc;

/// Pressure / flow^2 (mmHg s^2/ml^2).
const QUADRATIC_LOSS: Dim = Dim::new(1, -7, 0);

/// The `stenosis` kind: a pressure drop R q + K |q| q without state.
pub static KIND: ElementKind = ElementKind {
    name: "stenosis",
    summary: "nonlinear resistance without state: pressure drop R q + K |q| q",
    equations: "dP = R q + K |q| q;  solved for q: q = 2 dP / (R + sqrt(R^2 + 4 K |dP|));  dP = P_from - P_to",
    ports: &["from", "to"],
    params: &[
        ParamSpec::new("R", Dim::RESISTANCE, Constraint::Positive, "viscous (linear) resistance"),
        ParamSpec::new("K", QUADRATIC_LOSS, Constraint::NonNegative, "quadratic loss coefficient"),
    ],
    states: &[],
    references: &[],
    optional_ports: &[],
    expand,
    merge_parallel: None,
    user: None,
};

/// The stenosis law: dP = R q + K |q| q, inverted for q.
#[derive(Debug, Clone)]
pub struct Stenosis {
    /// Viscous resistance R, mmHg s/ml.
    pub r: f64,
    /// Quadratic loss coefficient K, mmHg s^2/ml^2.
    pub k: f64,
}

impl ResistiveLaw for Stenosis {
    fn flow(&self, _t: f64, dp: f64) -> (f64, f64) {
        // The root of K|q|q + R q - dP written without cancellation (K = 0 gives dP / R).
        let q = 2.0 * dp / (self.r + (self.r * self.r + 4.0 * self.k * dp.abs()).sqrt());
        (q, 1.0 / (self.r + 2.0 * self.k * q.abs()))
    }
    fn reference_conductance(&self) -> f64 {
        1.0 / self.r
    }
}

fn expand(e: &Expansion) -> Vec<Primitive> {
    let law = Stenosis { r: e.value("R"), k: e.value("K") };
    e.single(PrimitiveKind::NonlinearResistor { from: e.port(0), to: e.port(1), law: Arc::new(law) })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn inverts_the_pressure_drop() {
        let s = Stenosis { r: 0.05, k: 0.002 };
        for q in [-300.0, -1.0, 0.0, 0.5, 80.0, 450.0] {
            let dp = s.r * q + s.k * q * f64::abs(q) * 1.0;
            let (back, slope) = s.flow(0.0, dp);
            assert!((back - q).abs() < 1e-10 * q.abs().max(1.0), "q {q}: {back}");
            assert!((slope - 1.0 / (s.r + 2.0 * s.k * q.abs())).abs() < 1e-12);
        }
        assert_eq!(Stenosis { r: 2.0, k: 0.0 }.flow(0.0, 3.0).0, 1.5);
    }
}
