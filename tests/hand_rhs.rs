//! The compiler's right-hand side for heart_lung.yaml against one written by hand, here,
//! straight from the equations in docs/model.md, at 1,000 random states (1e-12 relative).

mod common;
use common::*;

const MMHG: f64 = 1333.22387415; // dyn/cm^2
const T: f64 = 0.8;

struct Chamber {
    emax: f64,
    emin: f64,
    v0: f64,
    tau1: f64,
    tau2: f64,
    m1: f64,
    m2: f64,
    td: f64,
}

impl Chamber {
    fn h1h2(&self, s: f64) -> f64 {
        let a = (s / self.tau1).powf(self.m1);
        let b = (s / self.tau2).powf(self.m2);
        a / (1.0 + a) / (1.0 + b)
    }
    /// The peak of H1 H2, where d ln(H1 H2)/ds = 0, i.e. m1 / (1 + a) = m2 b / (1 + b),
    /// found by bisection on that condition (a different method from the compiler's search).
    fn peak(&self) -> f64 {
        let g = |s: f64| {
            let a = (s / self.tau1).powf(self.m1);
            let b = (s / self.tau2).powf(self.m2);
            self.m1 / (1.0 + a) - self.m2 * b / (1.0 + b)
        };
        let (mut lo, mut hi) = (1e-9, T);
        for _ in 0..200 {
            let mid = 0.5 * (lo + hi);
            if g(mid) > 0.0 {
                lo = mid
            } else {
                hi = mid
            }
        }
        self.h1h2(0.5 * (lo + hi))
    }
    fn e(&self, t: f64) -> f64 {
        let tb = if t >= self.td { (t - self.td) % T } else { 0.0 };
        (self.emax - self.emin) / self.peak() * self.h1h2(tb) + self.emin
    }
}

struct Valve {
    leff: f64,
    aann: f64,
    kvo: f64,
    kvc: f64,
}

impl Valve {
    /// (dq/dt, dxi/dt) in mmHg units, with B and L computed in CGS and converted.
    fn rhs(&self, dp: f64, q: f64, xi: f64) -> (f64, f64) {
        let rho = 1.06; // g/cm^3
        let (amax, amin) = (self.aann, 1e-6 * self.aann);
        let a = (amax - amin) * xi + amin;
        let b = rho / (2.0 * a * a) / MMHG;
        let l = rho * self.leff / a / MMHG;
        let dq = (dp - b * q * q.abs()) / l;
        let dxi = if dp >= 0.0 { (1.0 - xi) * self.kvo * dp } else { xi * self.kvc * dp };
        (dq, dxi)
    }
}

fn hand_rhs(t: f64, s: &dyn Fn(&str) -> f64) -> Vec<(&'static str, f64)> {
    let atrium = |emax, emin| Chamber { emax, emin, v0: 3.0, tau1: 0.110 * T, tau2: 0.180 * T, m1: 1.32, m2: 13.1, td: 0.85 * T };
    let ventricle = |emax, emin| Chamber { emax, emin, v0: 10.0, tau1: 0.269 * T, tau2: 0.452 * T, m1: 1.32, m2: 27.4, td: 0.0 };
    let (la, ra, lv, rv) = (atrium(0.17, 0.08), atrium(0.15, 0.04), ventricle(3.0, 0.08), ventricle(0.8, 0.04));
    let tv = Valve { leff: 2.0, aann: 6.0, kvo: 399.9, kvc: 533.3 };
    let mv = Valve { leff: 1.25, aann: 5.0, kvo: 399.9, kvc: 533.3 };
    let av = Valve { leff: 2.2, aann: 5.0, kvo: 159.9, kvc: 199.9 };
    let pv = Valve { leff: 1.9, aann: 2.8, kvo: 266.6, kvc: 266.6 };
    let (za_s, r_s, c_s) = (0.0776, 1.1032, 0.8131);
    let (za_p, r_p, c_p) = (0.01995, 0.1237, 3.6258);

    let p_la = la.e(t) * (s("LA.V") - la.v0);
    let p_lv = lv.e(t) * (s("LV.V") - lv.v0);
    let p_ra = ra.e(t) * (s("RA.V") - ra.v0);
    let p_rv = rv.e(t) * (s("RV.V") - rv.v0);
    let (q_mv, q_av, q_tv, q_pv) = (s("MV.q"), s("AV.q"), s("TV.q"), s("PV.q"));
    let (pc_s, pc_p) = (s("systemic.Pc"), s("pulmonary.Pc"));
    // Windkessels: P_in = P_c + Za q_in, q_out = (P_c - P_out) / R.
    let p_ao = pc_s + za_s * q_av;
    let p_pa = pc_p + za_p * q_pv;
    let qout_s = (pc_s - p_ra) / r_s;
    let qout_p = (pc_p - p_la) / r_p;
    let (dq_mv, dxi_mv) = mv.rhs(p_la - p_lv, q_mv, s("MV.xi"));
    let (dq_av, dxi_av) = av.rhs(p_lv - p_ao, q_av, s("AV.xi"));
    let (dq_tv, dxi_tv) = tv.rhs(p_ra - p_rv, q_tv, s("TV.xi"));
    let (dq_pv, dxi_pv) = pv.rhs(p_rv - p_pa, q_pv, s("PV.xi"));
    vec![
        ("LA.V", qout_p - q_mv),
        ("LV.V", q_mv - q_av),
        ("RA.V", qout_s - q_tv),
        ("RV.V", q_tv - q_pv),
        ("MV.q", dq_mv),
        ("MV.xi", dxi_mv),
        ("AV.q", dq_av),
        ("AV.xi", dxi_av),
        ("TV.q", dq_tv),
        ("TV.xi", dxi_tv),
        ("PV.q", dq_pv),
        ("PV.xi", dxi_pv),
        ("systemic.Pc", (q_av - qout_s) / c_s),
        ("pulmonary.Pc", (q_pv - qout_p) / c_p),
    ]
}

#[test]
fn compiled_rhs_equals_the_hand_written_one() {
    let netlist = load("models/heart_lung.yaml");
    let mut system = compile(&netlist);
    assert_eq!(system.len(), 14, "the seed model has 14 states: {:?}", system.state_names);
    let mut rng = Rng(0x5eed);
    let mut dy = vec![0.0; system.len()];
    let mut worst: f64 = 0.0;
    for _ in 0..1000 {
        let y = random_seed_state(&system, &mut rng);
        let t = rng.range(0.0, 10.0 * T);
        system.rhs(t, &y, &mut dy).unwrap();
        let names = system.state_names.clone();
        let state = |n: &str| y[names.iter().position(|m| m == n).unwrap_or_else(|| panic!("no state {n}"))];
        let expected = hand_rhs(t, &state);
        assert_eq!(expected.len(), system.len());
        for (name, want) in expected {
            let got = dy[system.state_index(name).unwrap()];
            let rel = (got - want).abs() / want.abs().max(1.0);
            worst = worst.max(rel);
            assert!(rel <= 1e-12, "{name} at t = {t}: compiled {got}, by hand {want} (rel {rel:e})");
        }
    }
    eprintln!("worst relative difference: {worst:e}");
}
