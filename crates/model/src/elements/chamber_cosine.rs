//! Heart chamber with piecewise-cosine activation: Regazzoni et al. 2022 (eq. for phi) and
//! svZeroDSolver's `piecewise_cosine` activation (LinearElastanceChamber). The pressure law
//! is the shared one of [`super::elastance`].

use super::elastance::{self, Activation};
use crate::primitive::Primitive;
use crate::registry::{Constraint, ElementKind, Expansion, ParamSpec};
use circuitc_expr::Dim;
use std::f64::consts::PI;

/// The `chamber_cosine` kind: the shared activated chamber with a piecewise-cosine activation.
pub static KIND: ElementKind = crate::activated_chamber_kind! {
    name: "chamber_cosine",
    summary: "heart chamber from a node to ground: activated elastance, piecewise-cosine activation (Regazzoni 2022)",
    activation:
        "a(t) = (1 - cos(pi sc / Tc)) / 2  if sc = (t - tc) mod T < Tc   (contraction)\n\
         a(t) = (1 + cos(pi sr / Tr)) / 2  else if sr = (t - tr) mod T < Tr   (relaxation)\n\
         a(t) = 0 otherwise;  tc, Tc, tr, Tr = contract_start, contract_duration, relax_start, relax_duration\n\
         svZeroDSolver's half_cosine (t_active, t_twitch): tc = t_active, Tc = Tr = t_twitch/2, tr = t_active + t_twitch/2;\n\
         its wrapping_cosine (Tsa, tpwave): tc = T/tpwave - Tsa T, Tc = Tr = Tsa T/2, tr = tc + Tsa T/2",
    params: [
        ParamSpec::new("contract_start", Dim::TIME, Constraint::Any, "onset of contraction within the beat"),
        ParamSpec::new("contract_duration", Dim::TIME, Constraint::Positive, "duration of contraction (a rises 0 -> 1)"),
        ParamSpec::new("relax_start", Dim::TIME, Constraint::Any, "onset of relaxation within the beat"),
        ParamSpec::new("relax_duration", Dim::TIME, Constraint::Positive, "duration of relaxation (a falls 1 -> 0)"),
        elastance::PERIOD,
    ],
    expand: expand,
};

/// Regazzoni's phi(t). Both phases repeat with period T for every t, also before the first
/// onset; svZeroDSolver's C `fmod` of a negative time gives 0 there instead, so the two differ
/// only before `contract_start` (`relax_start`) in the first beat, never in a periodic state.
#[derive(Debug, Clone)]
pub struct PiecewiseCosine {
    /// Onset of contraction tc within the beat, s.
    pub contract_start: f64,
    /// Duration of contraction Tc, s (a rises from 0 to 1).
    pub contract_duration: f64,
    /// Onset of relaxation tr within the beat, s.
    pub relax_start: f64,
    /// Duration of relaxation Tr, s (a falls from 1 to 0).
    pub relax_duration: f64,
    /// Cardiac period T, s; both phases repeat with it.
    pub period: f64,
}

impl Activation for PiecewiseCosine {
    fn at(&self, t: f64) -> f64 {
        // Contraction first where the phases overlap, as in svZeroDSolver.
        let s = phase(t, self.contract_start, self.period);
        if s < self.contract_duration {
            return 0.5 * (1.0 - (PI * s / self.contract_duration).cos());
        }
        let s = phase(t, self.relax_start, self.period);
        if s < self.relax_duration {
            0.5 * (1.0 + (PI * s / self.relax_duration).cos())
        } else {
            0.0
        }
    }
}

/// (t - start) mod period, in [-eps, period - eps) with eps = 1e-12 period: a time that is the
/// phase's start up to rounding (`0.64 + 0.136` against `0.776`) counts as its start, not as
/// a full period after it. Without this, a(t) dropped from 1 to 0 at the exact end of
/// contraction, which a metric read on the output grid (a diastolic pressure) could hit.
fn phase(t: f64, start: f64, period: f64) -> f64 {
    let s = (t - start).rem_euclid(period);
    if period - s <= 1e-12 * period {
        s - period
    } else {
        s
    }
}

fn expand(e: &Expansion) -> Vec<Primitive> {
    let activation = PiecewiseCosine {
        contract_start: e.value("contract_start"),
        contract_duration: e.value("contract_duration"),
        relax_start: e.value("relax_start"),
        relax_duration: e.value("relax_duration"),
        period: e.value("T"),
    };
    elastance::expand(e, activation)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// svZeroDSolver's left ventricle of piecewise_Chamber_and_Valve (T = 1 s there).
    fn lv() -> PiecewiseCosine {
        PiecewiseCosine { contract_start: 0.207, contract_duration: 0.08925, relax_start: 0.29625, relax_duration: 0.26975, period: 1.0 }
    }

    #[test]
    fn values_at_known_times_peak_and_period() {
        let a = lv();
        assert_eq!(a.at(0.1), 0.0);
        assert_eq!(a.at(0.207), 0.0);
        // Half way through contraction: (1 - cos(pi/2)) / 2 = 1/2; a quarter: (1 - cos(pi/4)) / 2.
        assert!((a.at(0.207 + 0.08925 / 2.0) - 0.5).abs() < 1e-12);
        assert!((a.at(0.207 + 0.08925 / 4.0) - (1.0 - (PI / 4.0).cos()) / 2.0).abs() < 1e-12);
        // Peak 1 at the start of relaxation (= end of contraction here), then half way down.
        assert!((a.at(0.29625) - 1.0).abs() < 1e-15);
        assert!((a.at(0.29625 + 0.26975 / 2.0) - 0.5).abs() < 1e-12);
        assert_eq!(a.at(0.29625 + 0.26975 + 1e-9), 0.0);
        let max = (0..=100_000).map(|i| a.at(i as f64 * 1e-5)).fold(0.0, f64::max);
        assert!(max <= 1.0 && max > 1.0 - 1e-8, "max {max}");
        for t in [0.05, 0.25, 0.3, 0.5] {
            assert!((a.at(t) - a.at(t + 7.0)).abs() < 1e-12, "t {t}");
        }
    }

    /// Regazzoni's atria at T = 0.8 s: contraction from 0.64 s for 0.136 s, relaxation from
    /// 0.776 s. At the junction, written as the user writes it, a is 1 on both sides (it was 0
    /// at 0.776 s itself when (0.776 - 0.776) rounded to just below a full period).
    #[test]
    fn continuous_where_contraction_hands_over_to_relaxation() {
        let t = 0.8;
        let a = PiecewiseCosine {
            contract_start: 0.80 * t,
            contract_duration: 0.17 * t,
            relax_start: 0.97 * t,
            relax_duration: 0.17 * t,
            period: t,
        };
        for k in 0..50 {
            let beat = k as f64 * t;
            for junction in [beat + 0.776, beat + 0.64 + 0.136, beat + 0.97 * t, 41.6 + 0.776] {
                for dt in [-1e-9, 0.0, 1e-9] {
                    assert!((a.at(junction + dt) - 1.0).abs() < 1e-9, "a({}) = {}", junction + dt, a.at(junction + dt));
                }
            }
        }
        // The 1552nd point of a 0.5 ms grid started at 41.6 s: the time the bug showed.
        let grid = 41.6 + 1552.0 * 0.0005;
        assert!((a.at(grid) - 1.0).abs() < 1e-9, "a = {}", a.at(grid));
    }

    #[test]
    fn half_and_wrapping_cosines_are_special_cases() {
        // svZeroDSolver's half_cosine: a = (1 - cos(2 pi tc / t_twitch)) / 2 for tc = t - t_active
        // in [0, t_twitch], 0 otherwise.
        let (t_active, t_twitch, period) = (0.2, 0.3, 0.9);
        let a = PiecewiseCosine {
            contract_start: t_active,
            contract_duration: t_twitch / 2.0,
            relax_start: t_active + t_twitch / 2.0,
            relax_duration: t_twitch / 2.0,
            period,
        };
        // svZeroDSolver's wrapping_cosine with its closedLoopHeart_singleVessel_decomposed atria.
        let (tsa, tpwave) = (0.40742 * period, period / 8.976868);
        let w = PiecewiseCosine {
            contract_start: tpwave - tsa,
            contract_duration: tsa / 2.0,
            relax_start: tpwave - tsa / 2.0,
            relax_duration: tsa / 2.0,
            period,
        };
        for i in 0..900 {
            let t = i as f64 * 1e-3 + 0.00037;
            let tc = t - t_active;
            let half = if (0.0..=t_twitch).contains(&tc) { 0.5 - 0.5 * (2.0 * PI * tc / t_twitch).cos() } else { 0.0 };
            assert!((a.at(t) - half).abs() < 1e-12, "half cosine at t {t}");
            let wrap = if t <= tpwave {
                0.5 * (1.0 - (2.0 * PI * (t - tpwave + tsa) / tsa).cos())
            } else if t >= period - tsa + tpwave {
                0.5 * (1.0 - (2.0 * PI * (t - tpwave - (period - tsa)) / tsa).cos())
            } else {
                0.0
            };
            assert!((w.at(t) - wrap).abs() < 1e-12, "wrapping cosine at t {t}: {} vs {wrap}", w.at(t));
        }
    }
}
