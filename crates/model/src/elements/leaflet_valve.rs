//! Leaflet valve of Korakianitis and Shi 2006 (J Biomech 39:1964): the leaflets' opening
//! angle theta obeys a second-order equation driven by the pressure drop, the flow (drag and
//! the vortex behind the leaflets) and friction, between two stops; the flow through the
//! valve is set by the opening area ratio AR(theta) and the pressure drop.
//!
//! The paper's flow is algebraic, q = CQ AR sqrt|dP| sign(dP). Here the flow carries a small
//! inertance L, L dq/dt = dP - q|q| / (CQ AR)^2, whose steady state is that law: the flow is a
//! state, so the kind is a `FlowLaw` like the Mynard valve and needs nothing new in the
//! compiler. As L -> 0 it tends to the paper's valve (the library model's README measures
//! the difference).
//!
//! The stops are held modes found by root finding: reaching theta_min or theta_max the leaflet
//! stops (omega = 0) and stays there while the moment on it pushes against the stop; it is
//! released where that moment changes sign.

use crate::primitive::{FlowLaw, Primitive, PrimitiveKind};
use crate::registry::{Constraint, ElementKind, Expansion, ParamSpec, StateSpec};
use circuitc_expr::Dim;
use std::sync::Arc;

/// 1/(s^2 mmHg): the pressure coefficient Kp (rad/(s^2 mmHg)).
const PER_PRESSURE_TIME2: Dim = Dim::new(-1, 1, 0);
/// 1/(s ml): the flow coefficients Kb and Kv (rad/(s ml)).
const PER_VOLUME_TIME: Dim = Dim::new(0, -3, -1);

/// The `leaflet_valve` kind.
pub static KIND: ElementKind = ElementKind {
    name: "leaflet_valve",
    summary: "Korakianitis-Shi heart valve: leaflet angle with pressure, drag, vortex and friction moments between two stops; orifice flow through the opening area",
    equations: "L dq/dt = dP - q|q| / (CQ AR)^2,  AR = (1 - cos theta)^2 / (1 - cos theta_max)^2,  dP = P_from - P_to\n\
                (steady: q = CQ AR sqrt|dP| sign(dP), the paper's orifice law; AR uses max(theta, theta_min))\n\
                dtheta/dt = omega,  domega/dt = F = Kp dP cos theta - Kf omega + Kb q cos theta - Kv max(q, 0) sin(2 theta)\n\
                stops: at theta_min or theta_max omega is set to 0 and theta held while F pushes against the stop\n\
                (root finding; released where F changes sign). Angles in radians (write 75*pi/180)",
    ports: &["from", "to"],
    params: &[
        ParamSpec::new("CQ", Dim::DIMENSIONLESS, Constraint::Positive, "flow coefficient, ml/(s mmHg^0.5) as a plain number"),
        ParamSpec::new("Kp", PER_PRESSURE_TIME2, Constraint::NonNegative, "pressure moment coefficient, rad/(s^2 mmHg)"),
        ParamSpec::new("Kf", Dim::RATE, Constraint::NonNegative, "friction coefficient, 1/s"),
        ParamSpec::new("Kb", PER_VOLUME_TIME, Constraint::NonNegative, "drag (flow) moment coefficient, rad/(s ml)"),
        ParamSpec::new("Kv", PER_VOLUME_TIME, Constraint::NonNegative, "vortex moment coefficient, rad/(s ml)"),
        ParamSpec::new("theta_min", Dim::DIMENSIONLESS, Constraint::Positive, "closed angle, rad (> 0: the closed valve's leak)"),
        ParamSpec::new("theta_max", Dim::DIMENSIONLESS, Constraint::Positive, "fully open angle, rad (> theta_min, < pi)"),
        ParamSpec::new("L", Dim::INERTANCE, Constraint::Positive, "inertance of the flow (the paper's law as L -> 0)"),
    ],
    states: &[
        StateSpec { name: "q", dim: Dim::FLOW, default_init: 0.0, doc: "flow from -> to" },
        StateSpec {
            name: "theta",
            dim: Dim::DIMENSIONLESS,
            default_init: 0.0,
            doc: "opening angle, rad (held within [theta_min, theta_max]; 0: closed)",
        },
        StateSpec { name: "omega", dim: Dim::DIMENSIONLESS, default_init: 0.0, doc: "angular velocity dtheta/dt, rad/s" },
    ],
    references: &[],
    optional_ports: &[],
    expand,
    merge_parallel: None,
    user: None,
};

/// How far (rad^2 in the switching function; about 1e-12 rad in the angle) a leaflet may pass
/// a stop before it is put back on it.
const STOP_MARGIN: f64 = 1e-12;

/// Held modes: the leaflet at its closed or at its open stop.
const AT_MIN: usize = 1;
const AT_MAX: usize = 2;

/// The valve law (internal units: mmHg, ml, s, rad).
#[derive(Debug, Clone)]
pub struct LeafletValve {
    /// Flow coefficient CQ, ml/(s mmHg^0.5).
    pub cq: f64,
    /// Pressure moment coefficient Kp, rad/(s^2 mmHg).
    pub kp: f64,
    /// Friction coefficient Kf, 1/s.
    pub kf: f64,
    /// Drag moment coefficient Kb, rad/(s ml).
    pub kb: f64,
    /// Vortex moment coefficient Kv, rad/(s ml).
    pub kv: f64,
    /// Closed angle, rad.
    pub theta_min: f64,
    /// Open angle, rad.
    pub theta_max: f64,
    /// Inertance of the flow, mmHg s^2/ml.
    pub l: f64,
}

impl LeafletValve {
    /// B = 1 / (CQ AR)^2 and dB/dtheta. Below theta_min (a step's overshoot before the stop is
    /// found) the area is held at its closed value, so it never vanishes.
    fn loss(&self, theta: f64) -> (f64, f64) {
        let (th, inside) = if theta > self.theta_min { (theta, 1.0) } else { (self.theta_min, 0.0) };
        let c = 1.0 - th.cos();
        let cmax = 1.0 - self.theta_max.cos();
        // CQ AR = CQ c^2 / cmax^2, so B = cmax^4 / (CQ^2 c^4).
        let b = cmax.powi(4) / (self.cq * self.cq * c.powi(4));
        (b, inside * (-4.0 * b * th.sin() / c))
    }

    /// The moment F on the leaflets and its derivatives d/d(dP, q, theta, omega).
    fn moment(&self, dp: f64, q: f64, theta: f64, omega: f64) -> (f64, [f64; 4]) {
        let (s, c) = theta.sin_cos();
        let (s2, c2) = (2.0 * theta).sin_cos();
        let qf = q.max(0.0);
        let f = self.kp * dp * c - self.kf * omega + self.kb * q * c - self.kv * qf * s2;
        let dq = self.kb * c - if q > 0.0 { self.kv * s2 } else { 0.0 };
        let dtheta = -self.kp * dp * s - self.kb * q * s - 2.0 * self.kv * qf * c2;
        (f, [self.kp * c, dq, dtheta, -self.kf])
    }

    /// dq/dt and its derivatives d/d(q, theta, dP).
    fn flow_rate(&self, dp: f64, q: f64, theta: f64) -> (f64, [f64; 3]) {
        let (b, db) = self.loss(theta);
        ((dp - b * q * q.abs()) / self.l, [-2.0 * b * q.abs() / self.l, -db * q * q.abs() / self.l, 1.0 / self.l])
    }
}

impl FlowLaw for LeafletValve {
    fn len(&self) -> usize {
        3
    }

    fn rhs(&self, _t: f64, dp: f64, y: &[f64], dy: &mut [f64]) {
        dy[0] = self.flow_rate(dp, y[0], y[1]).0;
        dy[1] = y[2];
        dy[2] = self.moment(dp, y[0], y[1], y[2]).0;
    }

    fn jacobian(&self, _t: f64, dp: f64, y: &[f64], d_dy: &mut [f64], d_ddp: &mut [f64]) {
        let (_, [dq_q, dq_theta, dq_dp]) = self.flow_rate(dp, y[0], y[1]);
        let (_, [df_dp, df_q, df_theta, df_omega]) = self.moment(dp, y[0], y[1], y[2]);
        d_dy[0] = dq_q;
        d_dy[1] = dq_theta;
        d_ddp[0] = dq_dp;
        d_dy[5] = 1.0;
        d_dy[6] = df_q;
        d_dy[7] = df_theta;
        d_dy[8] = df_omega;
        d_ddp[2] = df_dp;
    }

    /// Angles are of order 1 rad, angular velocities of order 100 rad/s.
    fn tolerance_scale(&self, i: usize) -> f64 {
        [1000.0, 1.0, 100.0][i]
    }

    fn bounded(&self) -> bool {
        true
    }

    /// Positive between the stops, zero just past either: the margin keeps it off zero on a
    /// stop (after a release), where CVODE would otherwise switch the root function off.
    fn freeze_when(&self, y: &[f64]) -> f64 {
        (self.theta_max - y[1]) * (y[1] - self.theta_min) + STOP_MARGIN
    }

    /// At a stop: omega = 0 (the leaflet stops), theta on the stop; held if the moment pushes
    /// against it, else it moves off at once.
    fn hold(&self, dp: f64, y: &mut [f64]) -> usize {
        let (bound, mode) =
            if y[1] > 0.5 * (self.theta_min + self.theta_max) { (self.theta_max, AT_MAX) } else { (self.theta_min, AT_MIN) };
        y[1] = bound;
        y[2] = 0.0;
        if self.release_when(mode, dp, y) > 0.0 {
            mode
        } else {
            0
        }
    }

    /// The moment at rest on the stop, signed to fall through zero where it turns away from it.
    fn release_when(&self, mode: usize, dp: f64, y: &[f64]) -> f64 {
        let f = self.moment(dp, y[0], y[1], 0.0).0;
        if mode == AT_MAX {
            f
        } else {
            -f
        }
    }

    fn held_rhs(&self, _mode: usize, dp: f64, y: &[f64], dy: &mut [f64]) {
        dy[0] = self.flow_rate(dp, y[0], y[1]).0;
        dy[1] = 0.0;
        dy[2] = 0.0;
    }

    fn held_jacobian(&self, _mode: usize, dp: f64, y: &[f64], d_dy: &mut [f64], d_ddp: &mut [f64]) {
        let (_, [dq_q, dq_theta, dq_dp]) = self.flow_rate(dp, y[0], y[1]);
        d_dy[0] = dq_q;
        d_dy[1] = dq_theta;
        d_ddp[0] = dq_dp;
    }

    fn still_held(&self, mode: usize, dp: f64, y: &[f64]) -> bool {
        let bound = if mode == AT_MAX { self.theta_max } else { self.theta_min };
        y[1] == bound && y[2] == 0.0 && self.release_when(mode, dp, y) > 0.0
    }
}

fn expand(e: &Expansion) -> Vec<Primitive> {
    let (lo, hi) = (e.value("theta_min"), e.value("theta_max"));
    let law = LeafletValve {
        cq: e.value("CQ"),
        kp: e.value("Kp"),
        kf: e.value("Kf"),
        kb: e.value("Kb"),
        kv: e.value("Kv"),
        theta_min: lo,
        theta_max: hi,
        l: e.value("L"),
    };
    e.single(PrimitiveKind::Flow {
        from: e.port(0),
        to: e.port(1),
        law: Arc::new(law),
        states: vec![e.label("q"), e.label("theta"), e.label("omega")],
        // A start outside the stops (the default theta = 0) starts on the nearer one.
        init: vec![e.init("q"), e.init("theta").clamp(lo, hi.max(lo)), e.init("omega")],
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn valve() -> LeafletValve {
        let deg = std::f64::consts::PI / 180.0;
        LeafletValve { cq: 350.0, kp: 5500.0, kf: 50.0, kb: 2.0, kv: 7.0, theta_min: 5.0 * deg, theta_max: 75.0 * deg, l: 1e-4 }
    }

    #[test]
    fn steady_flow_is_the_orifice_law() {
        // dq/dt = 0 where q = CQ AR sqrt(dP): fully open, AR = 1.
        let v = valve();
        let q = 350.0 * 4.0f64.sqrt();
        let mut dy = [0.0; 3];
        v.rhs(0.0, 4.0, &[q, v.theta_max, 0.0], &mut dy);
        assert!(dy[0].abs() < 1e-9, "{}", dy[0]);
        v.rhs(0.0, -4.0, &[-q, v.theta_max, 0.0], &mut dy);
        assert!(dy[0].abs() < 1e-9, "{}", dy[0]);
    }

    #[test]
    fn jacobian_matches_finite_differences() {
        let v = valve();
        for (dp, y) in [(3.0, [200.0, 0.6, 40.0]), (-20.0, [-5.0, 0.2, -100.0]), (1.0, [400.0, 1.2, 0.0])] {
            let (mut jy, mut jp) = ([0.0; 9], [0.0; 3]);
            v.jacobian(0.0, dp, &y, &mut jy, &mut jp);
            let f = |dp: f64, y: [f64; 3]| {
                let mut d = [0.0; 3];
                v.rhs(0.0, dp, &y, &mut d);
                d
            };
            for j in 0..4 {
                let h = 1e-6 * if j < 3 { y[j].abs().max(1.0) } else { dp.abs().max(1.0) };
                let (mut yp, mut ym, mut pp, mut pm) = (y, y, dp, dp);
                if j < 3 {
                    yp[j] += h;
                    ym[j] -= h;
                } else {
                    pp += h;
                    pm -= h;
                }
                let (a, b) = (f(pp, yp), f(pm, ym));
                for i in 0..3 {
                    let fd = (a[i] - b[i]) / (2.0 * h);
                    let exact = if j < 3 { jy[i * 3 + j] } else { jp[i] };
                    assert!((fd - exact).abs() <= 1e-5 * fd.abs().max(exact.abs()).max(1.0), "d{i}/d{j}: {exact} vs {fd}");
                }
            }
        }
    }

    #[test]
    fn stops_hold_while_the_moment_pushes_against_them() {
        let v = valve();
        // Closing onto theta_min with a negative drop: held there, omega 0.
        let mut y = [0.0, v.theta_min - 1e-4, -30.0];
        assert_eq!(v.hold(-10.0, &mut y), AT_MIN);
        assert_eq!((y[1], y[2]), (v.theta_min, 0.0));
        assert!(v.still_held(AT_MIN, -10.0, &y) && !v.still_held(AT_MIN, 10.0, &y));
        // Released where the drop (and with it the moment) turns positive.
        assert!(v.release_when(AT_MIN, -1.0, &y) > 0.0 && v.release_when(AT_MIN, 1.0, &y) < 0.0);
        // Opening onto theta_max with forward flow and drop: held open.
        let mut y = [300.0, v.theta_max + 1e-4, 50.0];
        assert_eq!(v.hold(5.0, &mut y), AT_MAX);
        // A decelerating flow's vortex moment pulls it off the stop: not held.
        let mut y = [300.0, v.theta_max, 10.0];
        assert_eq!(v.hold(-5.0, &mut y), 0);
        assert_eq!(y[2], 0.0);
        let mut dy = [1.0; 3];
        v.held_rhs(AT_MAX, 5.0, &[300.0, v.theta_max, 0.0], &mut dy);
        assert_eq!((dy[1], dy[2]), (0.0, 0.0));
    }
}
