//! Heart chamber with two-Hill activation as svZeroDSolver's `two_hill` activation function
//! defines it (Kaiser et al. 2022): the double-Hill curve of the `chamber` kind normalised to
//! a peak of 1 and shifted by t_shift, periodic for all t. The pressure law is the shared one
//! of [`super::elastance`].

use super::chamber::DoubleHill;
use super::elastance::{self, Activation};
use crate::primitive::Primitive;
use crate::registry::{Constraint, ElementKind, Expansion, ParamSpec};
use circuitc_expr::Dim;

/// The `chamber_two_hill` kind: the shared activated chamber with svZeroDSolver's two-Hill
/// activation.
pub static KIND: ElementKind = crate::activated_chamber_kind! {
    name: "chamber_two_hill",
    summary: "heart chamber from a node to ground: activated elastance, two-Hill activation (svZeroDSolver's two_hill)",
    activation:
        "a(t) = H1(s) H2(s) / max_u[H1(u) H2(u)],  s = (t - t_shift) mod T\n\
         H1(s) = (s/tau1)^m1 / (1 + (s/tau1)^m1);  H2(s) = 1 / (1 + (s/tau2)^m2)",
    params: [
        ParamSpec::new("t_shift", Dim::TIME, Constraint::Any, "time of the activation's onset within the beat").or("0"),
        ParamSpec::new("tau1", Dim::TIME, Constraint::Positive, "contraction time constant"),
        ParamSpec::new("tau2", Dim::TIME, Constraint::Positive, "relaxation time constant"),
        ParamSpec::new("m1", Dim::DIMENSIONLESS, Constraint::Positive, "contraction steepness"),
        ParamSpec::new("m2", Dim::DIMENSIONLESS, Constraint::Positive, "relaxation steepness"),
        elastance::PERIOD,
    ],
    expand: expand,
};

/// svZeroDSolver normalises by the largest value on a 1e-5 s grid over [0, T); this uses the
/// curve's true peak (the `chamber` kind's search), which differs from the grid's by about
/// curvature x (1e-5 s)^2, below 1e-8 relative for cardiac curves.
#[derive(Debug, Clone)]
pub struct TwoHill {
    /// Emax = 1, Emin = 0: the normalised curve.
    curve: DoubleHill,
    shift: f64,
}

impl TwoHill {
    /// The activation for onset `t_shift`, time constants `tau1`, `tau2` (s), steepnesses `m1`,
    /// `m2` and period `period` (s).
    pub fn new(t_shift: f64, tau1: f64, tau2: f64, m1: f64, m2: f64, period: f64) -> TwoHill {
        TwoHill { curve: DoubleHill::new(1.0, 0.0, tau1, tau2, m1, m2, 0.0, period, 0.0), shift: t_shift }
    }
}

impl Activation for TwoHill {
    fn at(&self, t: f64) -> f64 {
        self.curve.elastance((t - self.shift).rem_euclid(self.curve.period))
    }
}

fn expand(e: &Expansion) -> Vec<Primitive> {
    let activation = TwoHill::new(e.value("t_shift"), e.value("tau1"), e.value("tau2"), e.value("m1"), e.value("m2"), e.value("T"));
    elastance::expand(e, activation)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn closed_form_peak_and_period() {
        // m1 = m2 = 1, tau1 = tau2 = tau: H1 H2 = (s/tau) / (1 + s/tau)^2, largest (1/4) at s = tau.
        let (tau, shift, period) = (0.2, 0.1, 1.0);
        let a = TwoHill::new(shift, tau, tau, 1.0, 1.0, period);
        for s in [0.0, 0.05, 0.2, 0.37, 0.8] {
            let x = s / tau;
            let exact = 4.0 * x / (1.0 + x).powi(2);
            assert!((a.at(shift + s) - exact).abs() < 1e-12, "s {s}: {} vs {exact}", a.at(shift + s));
        }
        assert!((a.at(shift + tau) - 1.0).abs() < 1e-14);
        // Periodic, also before the first onset: t = 0.05 is s = 0.95 of the previous beat.
        let x: f64 = 0.95 / tau;
        assert!((a.at(0.05) - 4.0 * x / (1.0 + x).powi(2)).abs() < 1e-12);
        assert!((a.at(0.33) - a.at(0.33 + 4.0 * period)).abs() < 1e-12);
    }

    #[test]
    fn normalised_like_svzerodsolver() {
        // svZeroDSolver's normalisation: the largest raw value on a 1e-5 grid of [0, T).
        let (tau1, tau2, m1, m2, period) = (0.269 * 0.8, 0.452 * 0.8, 1.32, 27.4, 0.8);
        let raw = |s: f64| {
            let (g1, g2) = ((s / tau1).powf(m1), (s / tau2).powf(m2));
            g1 / (1.0 + g1) / (1.0 + g2)
        };
        let max = (0..80_000).map(|i| raw(i as f64 * 1e-5)).fold(0.0, f64::max);
        let a = TwoHill::new(0.0, tau1, tau2, m1, m2, period);
        for s in [0.1, 0.25, 0.3, 0.5] {
            assert!((a.at(s) - raw(s) / max).abs() < 1e-8, "s {s}");
        }
    }
}
