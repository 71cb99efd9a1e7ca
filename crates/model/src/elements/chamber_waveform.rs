//! Heart chamber whose activation is any expression of t: a Fourier series written out, a
//! measured curve through `table(...)`, Smith 2004's Gaussian. The pressure law is the shared
//! one of [`super::elastance`].

use super::elastance::{self, Activation};
use crate::primitive::Primitive;
use crate::registry::{Constraint, ElementKind, Expansion, ParamSpec};
use circuitc_expr::{Dim, TimeFn};

/// The `chamber_waveform` kind: the shared activated chamber with the activation a(t) given as
/// an expression of t.
pub static KIND: ElementKind = crate::activated_chamber_kind! {
    name: "chamber_waveform",
    summary: "heart chamber from a node to ground: activated elastance, activation a(t) given as an expression (Fourier series, table)",
    activation:
        "a(t) = the expression `a` (0 at rest, 1 at full activation);  e.g. a Fourier series\n\
         `0.28 + 0.03*cos(2*pi*t/T) + 0.37*sin(2*pi*t/T) + ...` or `table(\"act.csv\", period = T, interp = spline)`;\n\
         a tabulated elastance E(t) itself: Emin = 0, Emax = 1 mmHg/ml, a = E(t) in mmHg/ml as plain numbers",
    params: [
        ParamSpec {
            name: "a",
            dim: Dim::DIMENSIONLESS,
            default: None,
            constraint: Constraint::Any,
            time_varying: true,
            doc: "activation a(t), an expression of the time t",
        },
    ],
    expand: expand,
};

/// An activation a(t) given as a compiled expression of time.
#[derive(Debug, Clone)]
pub struct Waveform(pub TimeFn);

impl Activation for Waveform {
    fn at(&self, t: f64) -> f64 {
        self.0.eval(t)
    }
}

fn expand(e: &Expansion) -> Vec<Primitive> {
    elastance::expand(e, Waveform(e.waveform("a")))
}

#[cfg(test)]
mod tests {
    use super::*;
    use circuitc_expr::Quantity;

    #[test]
    fn fourier_series_activation() {
        // a(t) = (1 - cos(2 pi t / T)) / 2: 0 at t = 0, 1 at T/2, 1/2 at T/4.
        let (f, _) = circuitc_expr::parse("0.5 - 0.5*cos(2*pi*t/T)")
            .unwrap()
            .compile_time_fn(&mut |n| (n == "T").then(|| Quantity::with_dim(0.8, Dim::TIME)))
            .unwrap();
        let a = Waveform(f);
        assert!(a.at(0.0).abs() < 1e-15);
        assert!((a.at(0.4) - 1.0).abs() < 1e-15);
        assert!((a.at(0.2) - 0.5).abs() < 1e-15);
        assert!((a.at(0.13) - a.at(0.13 + 3.0 * 0.8)).abs() < 1e-12);
    }
}
