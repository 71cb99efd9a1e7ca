//! Mynard valve (Mynard et al. 2012): flow with inertia and Bernoulli loss through an
//! orifice whose area follows an opening state xi that responds to the pressure drop.

use crate::primitive::{FlowLaw, Primitive, PrimitiveKind};
use crate::registry::{Constraint, ElementKind, Expansion, ParamSpec, StateSpec};
use circuitc_expr::Dim;
use std::sync::Arc;

/// The `valve` kind: the Mynard valve, with its flow q and opening xi as states.
pub static KIND: ElementKind = ElementKind {
    name: "valve",
    summary: "Mynard heart valve: inertial Bernoulli flow through an area that opens and closes with the pressure drop",
    equations: "dq/dt = (dP - B q|q|) / L,  B = rho / (2 A^2),  L = rho leff / A,  dP = P_from - P_to\n\
                A = (Amax - Amin) xi + Amin,  Amax = Mst Aann,  Amin = Mrg Aann\n\
                dxi/dt = (1 - xi) Kvo dP  if dP >= 0;   xi Kvc dP  if dP < 0",
    ports: &["from", "to"],
    params: &[
        ParamSpec {
            name: "leff",
            dim: Dim::LENGTH,
            default: None,
            constraint: Constraint::Positive,
            time_varying: false,
            doc: "effective length",
        },
        ParamSpec {
            name: "Aann",
            dim: Dim::AREA,
            default: None,
            constraint: Constraint::Positive,
            time_varying: false,
            doc: "annulus area",
        },
        ParamSpec {
            name: "Kvo",
            dim: Dim::VALVE_RATE,
            default: None,
            constraint: Constraint::Positive,
            time_varying: false,
            doc: "opening rate coefficient",
        },
        ParamSpec {
            name: "Kvc",
            dim: Dim::VALVE_RATE,
            default: None,
            constraint: Constraint::Positive,
            time_varying: false,
            doc: "closing rate coefficient",
        },
        ParamSpec {
            name: "Mst",
            dim: Dim::DIMENSIONLESS,
            default: Some("1"),
            constraint: Constraint::PositiveFraction,
            time_varying: false,
            doc: "open-area fraction (< 1: stenosis)",
        },
        ParamSpec {
            name: "Mrg",
            dim: Dim::DIMENSIONLESS,
            default: Some("1e-6"),
            constraint: Constraint::PositiveFraction,
            time_varying: false,
            doc: "closed-area fraction (> 0: regurgitation)",
        },
        ParamSpec {
            name: "rho",
            dim: Dim::DENSITY,
            default: Some("1.06 g/cm^3"),
            constraint: Constraint::Positive,
            time_varying: false,
            doc: "blood density",
        },
    ],
    states: &[
        StateSpec { name: "q", dim: Dim::FLOW, default_init: 0.0, doc: "flow from -> to" },
        StateSpec { name: "xi", dim: Dim::DIMENSIONLESS, default_init: 0.0, doc: "opening state, 0 closed to 1 open" },
    ],
    references: &[],
    optional_ports: &[],
    expand,
    merge_parallel: None,
    user: None,
};

/// The valve law with its constants folded: dq/dt = A dP / (rho leff) - q|q| / (2 leff A).
#[derive(Debug, Clone)]
pub struct MynardValve {
    /// Open area Amax = Mst Aann, cm^2.
    pub a_max: f64,
    /// Closed (leak) area Amin = Mrg Aann, cm^2.
    pub a_min: f64,
    /// Blood density rho, mmHg s^2/cm^2 (the internal unit of g/cm^3 values).
    pub rho: f64,
    /// Effective length leff, cm.
    pub leff: f64,
    /// Opening rate coefficient Kvo, 1/(mmHg s).
    pub kvo: f64,
    /// Closing rate coefficient Kvc, 1/(mmHg s).
    pub kvc: f64,
}

impl MynardValve {
    /// Area for an opening state; xi below 0 (a BDF overshoot while closing) is held at the
    /// closed area so the area can never vanish.
    fn area(&self, xi: f64) -> (f64, f64) {
        let a = (self.a_max - self.a_min) * xi + self.a_min;
        if a > self.a_min {
            (a, self.a_max - self.a_min)
        } else {
            (self.a_min, 0.0)
        }
    }
}

/// A closing valve freezes once its opening falls below this (root finding): its remaining
/// motion towards 0 and its leak are then dropped.
pub const FREEZE_OPENING: f64 = 1e-5;

/// Valves whose closed area is at most this fraction of the open one may freeze: the leak a
/// frozen valve drops, Amin sqrt(2 dP / rho), is then below 0.03 ml/s at 100 mmHg for a
/// 5 cm^2 annulus (the default Mrg 1e-6 leaks 0.0025 ml/s). A regurgitant valve (larger Mrg)
/// never freezes, so its leak is kept.
pub const FREEZE_MAX_MRG: f64 = 1e-5;

impl FlowLaw for MynardValve {
    fn len(&self) -> usize {
        2
    }

    fn freezes(&self) -> bool {
        self.a_min <= FREEZE_MAX_MRG * self.a_max
    }

    fn freeze_when(&self, y: &[f64]) -> f64 {
        y[1] - FREEZE_OPENING
    }

    fn frozen_states(&self, y: &mut [f64]) {
        y[0] = 0.0;
        y[1] = 0.0;
    }

    fn rhs(&self, _t: f64, dp: f64, y: &[f64], dy: &mut [f64]) {
        let (q, xi) = (y[0], y[1]);
        let (a, _) = self.area(xi);
        dy[0] = a * dp / (self.rho * self.leff) - q * q.abs() / (2.0 * self.leff * a);
        dy[1] = if dp >= 0.0 { (1.0 - xi) * self.kvo * dp } else { xi * self.kvc * dp };
    }

    fn jacobian(&self, _t: f64, dp: f64, y: &[f64], d_dy: &mut [f64], d_ddp: &mut [f64]) {
        let (q, xi) = (y[0], y[1]);
        let (a, da) = self.area(xi);
        d_dy[0] = -q.abs() / (self.leff * a);
        d_dy[1] = da * (dp / (self.rho * self.leff) + q * q.abs() / (2.0 * self.leff * a * a));
        d_ddp[0] = a / (self.rho * self.leff);
        if dp >= 0.0 {
            d_dy[3] = -self.kvo * dp;
            d_ddp[1] = (1.0 - xi) * self.kvo;
        } else {
            d_dy[3] = self.kvc * dp;
            d_ddp[1] = xi * self.kvc;
        }
    }
}

fn expand(e: &Expansion) -> Vec<Primitive> {
    let aann = e.value("Aann");
    let law = MynardValve {
        a_max: e.value("Mst") * aann,
        a_min: e.value("Mrg") * aann,
        rho: e.value("rho"),
        leff: e.value("leff"),
        kvo: e.value("Kvo"),
        kvc: e.value("Kvc"),
    };
    e.single(PrimitiveKind::Flow {
        from: e.port(0),
        to: e.port(1),
        law: Arc::new(law),
        states: vec![e.label("q"), e.label("xi")],
        init: vec![e.init("q"), e.init("xi")],
    })
}
