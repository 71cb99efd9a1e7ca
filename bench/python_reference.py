#!/usr/bin/env python3
"""Independent Python reference of the circuitc seed model (heart_lung, paper *text* version).

The model is the drawn circuit of docs/model.md with the text's parameters:

    LA -MV-> LV -AV-> systemic RCR -> RA -TV-> RV -PV-> pulmonary RCR -> LA

4 double-Hill elastance chambers, 4 Mynard valves (state q, xi), 2 RCR Windkessels;
14 states. Units: mmHg, ml, ml/s, s.  rho = 1.06 g/cm^3, 1 mmHg = 1333.22 dyn/cm^2.
PA pressure = P_c,pul + Za_pul q_pv (the drawn circuit, *not* the published code's q_tv);
AO pressure = P_c,sys + Za_sys q_av.

It is written the way the paper's own code runs (scipy, a Python right-hand side called
once per evaluation, `solve_ivp(method="LSODA", rtol=1e-3)` with scipy's default
atol = 1e-6, 11 cycles of T = 0.8 s from the listed initial state, metrics from the last
cycle 8.0..8.8 s on a 1e-4 s grid), so that its wall time is a fair stand-in for the
paper's ~1.3 s per simulation.  It shares no code with circuitc.

Usage:
    python3 python_reference.py                       # one LSODA rtol 1e-3 run, JSON
    python3 python_reference.py --repeat 7            # median of 7 timed runs
    python3 python_reference.py --solver odeint       # scipy.integrate.odeint (ODEPACK LSODA)
    python3 python_reference.py --tight               # rtol 1e-10, atol 1e-12, Radau
    python3 python_reference.py --tight --method LSODA
    python3 python_reference.py --rtol 1e-6 --atol 1e-8 --method BDF

Only numpy and scipy are needed.
"""

import argparse
import json
import math
import statistics
import sys
import time

import numpy as np
from scipy.integrate import odeint, solve_ivp
from scipy.optimize import minimize_scalar

MMHG = 1333.22  # dyn/cm^2 per mmHg
RHO = 1.06      # g/cm^3
T = 0.8         # s

# ---------------------------------------------------------------- parameters (docs/model.md)
# chamber: tau1, tau2, Emax, Emin, m1, m2, V0, Td
CHAMBERS = {
    "LA": dict(tau1=0.110 * T, tau2=0.180 * T, Emax=0.17, Emin=0.08, m1=1.32, m2=13.1, V0=3.0, Td=0.85 * T),
    "RA": dict(tau1=0.110 * T, tau2=0.180 * T, Emax=0.15, Emin=0.04, m1=1.32, m2=13.1, V0=3.0, Td=0.85 * T),
    "LV": dict(tau1=0.269 * T, tau2=0.452 * T, Emax=3.0, Emin=0.08, m1=1.32, m2=27.4, V0=10.0, Td=0.0),
    "RV": dict(tau1=0.269 * T, tau2=0.452 * T, Emax=0.8, Emin=0.04, m1=1.32, m2=27.4, V0=10.0, Td=0.0),
}
# valve: leff (cm), Aann (cm^2), Kvo, Kvc (1/(mmHg s)); healthy Mst = 1, Mrg = 1e-6
VALVES = {
    "TV": dict(leff=2.0, Aann=6.0, Kvo=399.9, Kvc=533.3, Mst=1.0, Mrg=1e-6),
    "MV": dict(leff=1.25, Aann=5.0, Kvo=399.9, Kvc=533.3, Mst=1.0, Mrg=1e-6),
    "AV": dict(leff=2.2, Aann=5.0, Kvo=159.9, Kvc=199.9, Mst=1.0, Mrg=1e-6),
    "PV": dict(leff=1.9, Aann=2.8, Kvo=266.6, Kvc=266.6, Mst=1.0, Mrg=1e-6),
}
# Windkessel: Za (mmHg s/ml), R (mmHg s/ml), C (ml/mmHg)
WINDKESSELS = {
    "sys": dict(Za=0.0776, R=1.1032, C=0.8131),
    "pul": dict(Za=0.01995, R=0.1237, C=3.6258),
}

STATES = ["V_la", "V_lv", "V_ra", "V_rv", "q_mv", "q_av", "q_tv", "q_pv",
          "xi_mv", "xi_av", "xi_tv", "xi_pv", "Pc_sys", "Pc_pul"]
Y0 = [27.0, 135.0, 40.0, 180.0, 10.0, 150.0, 150.0, 10.0,
      0.5, 0.01, 0.01, 0.5, 5.0, 5.0]

METRIC_ORDER = ["LVEDV", "LVESV", "LVSV", "LVEF", "LVSP", "LVDP",
                "RVEDV", "RVESV", "RVSV", "RVEF", "RVSP", "RVDP",
                "PASP", "PADP", "mPAP", "AOSP", "AODP", "CO"]


# ---------------------------------------------------------------- elements
def hill_product(s, tau1, tau2, m1, m2):
    """H1(s) H2(s) of the double-Hill activation."""
    g1 = (s / tau1) ** m1
    g2 = (s / tau2) ** m2
    return g1 / (1.0 + g1) / (1.0 + g2)


def hill_max(tau1, tau2, m1, m2, period):
    """max over s in [0, period) of H1 H2, computed accurately (grid, then bounded refine)."""
    s = np.linspace(0.0, period, 20001)
    h = hill_product(s, tau1, tau2, m1, m2)
    k = int(np.argmax(h))
    lo, hi = s[max(k - 1, 0)], s[min(k + 1, len(s) - 1)]
    res = minimize_scalar(lambda x: -hill_product(x, tau1, tau2, m1, m2),
                          bounds=(lo, hi), method="bounded", options={"xatol": 1e-14})
    return max(-res.fun, float(h[k]))


class Model:
    """Everything that is fixed for one parameter set (derived once, like the paper's objects)."""

    def __init__(self, chambers=CHAMBERS, valves=VALVES, wk=WINDKESSELS, period=T, mmhg=MMHG):
        self.T = period
        self.ch = {}
        for name, c in chambers.items():
            hmax = hill_max(c["tau1"], c["tau2"], c["m1"], c["m2"], period)
            self.ch[name] = (c["tau1"], c["tau2"], c["m1"], c["m2"],
                             (c["Emax"] - c["Emin"]) / hmax, c["Emin"], c["V0"], c["Td"])
        self.va = {}
        for name, v in valves.items():
            amax = v["Mst"] * v["Aann"]
            amin = v["Mrg"] * v["Aann"]
            # B = rho / (2 A^2) and L = rho leff / A in CGS, divided by 1333.22 -> mmHg units
            self.va[name] = (amax, amin, RHO / (2.0 * mmhg), RHO * v["leff"] / mmhg, v["Kvo"], v["Kvc"])
        self.wk = {name: (w["Za"], w["R"], w["C"]) for name, w in wk.items()}

    # E(t) of one chamber
    def elastance(self, name, t):
        tau1, tau2, m1, m2, k, emin, _v0, td = self.ch[name]
        tb = (t - td) % self.T if t >= td else 0.0
        g1 = (tb / tau1) ** m1
        g2 = (tb / tau2) ** m2
        return k * g1 / (1.0 + g1) / (1.0 + g2) + emin

    def rhs(self, t, y):
        (v_la, v_lv, v_ra, v_rv, q_mv, q_av, q_tv, q_pv,
         xi_mv, xi_av, xi_tv, xi_pv, pc_sys, pc_pul) = y
        E = self.elastance
        p_la = E("LA", t) * (v_la - self.ch["LA"][6])
        p_lv = E("LV", t) * (v_lv - self.ch["LV"][6])
        p_ra = E("RA", t) * (v_ra - self.ch["RA"][6])
        p_rv = E("RV", t) * (v_rv - self.ch["RV"][6])

        za_s, r_s, c_s = self.wk["sys"]
        za_p, r_p, c_p = self.wk["pul"]
        p_ao = pc_sys + za_s * q_av          # systemic RCR inlet
        p_pa = pc_pul + za_p * q_pv          # pulmonary RCR inlet (drawn circuit: q_pv)
        q_sys = (pc_sys - p_ra) / r_s        # systemic RCR outflow into RA
        q_pul = (pc_pul - p_la) / r_p        # pulmonary RCR outflow into LA

        dq_mv, dxi_mv = self.valve("MV", p_la - p_lv, q_mv, xi_mv)
        dq_av, dxi_av = self.valve("AV", p_lv - p_ao, q_av, xi_av)
        dq_tv, dxi_tv = self.valve("TV", p_ra - p_rv, q_tv, xi_tv)
        dq_pv, dxi_pv = self.valve("PV", p_rv - p_pa, q_pv, xi_pv)

        return [q_pul - q_mv, q_mv - q_av, q_sys - q_tv, q_tv - q_pv,
                dq_mv, dq_av, dq_tv, dq_pv,
                dxi_mv, dxi_av, dxi_tv, dxi_pv,
                (q_av - q_sys) / c_s, (q_pv - q_pul) / c_p]

    def valve(self, name, dp, q, xi):
        amax, amin, b_coef, l_coef, kvo, kvc = self.va[name]
        a = (amax - amin) * xi + amin
        if a < amin:  # guard: only reachable if an integrator overshoots xi below 0
            a = amin
        b = b_coef / (a * a)       # mmHg / (ml/s)^2
        ell = l_coef / a           # mmHg / (ml/s^2)
        dq = (dp - b * q * abs(q)) / ell
        dxi = (1.0 - xi) * kvo * dp if dp >= 0.0 else xi * kvc * dp
        return dq, dxi

    def pressures(self, t, Y):
        """Chamber and RCR-inlet pressures along a trajectory Y (shape 14 x n)."""
        out = {}
        for name, idx in (("LA", 0), ("LV", 1), ("RA", 2), ("RV", 3)):
            e = np.array([self.elastance(name, ti) for ti in t])
            out[name] = e * (Y[idx] - self.ch[name][6])
        out["AO"] = Y[12] + self.wk["sys"][0] * Y[5]
        out["PA"] = Y[13] + self.wk["pul"][0] * Y[7]
        return out

    def metrics(self, t, Y):
        p = self.pressures(t, Y)
        m = {}
        for ch, iv in (("LV", 1), ("RV", 3)):
            edv, esv = float(np.max(Y[iv])), float(np.min(Y[iv]))
            m[ch + "EDV"] = edv
            m[ch + "ESV"] = esv
            m[ch + "SV"] = edv - esv
            m[ch + "EF"] = 100.0 * (edv - esv) / edv
            m[ch + "SP"] = float(np.max(p[ch]))
            m[ch + "DP"] = float(np.min(p[ch]))
        m["PASP"] = float(np.max(p["PA"]))
        m["PADP"] = float(np.min(p["PA"]))
        m["mPAP"] = float(np.trapezoid(p["PA"], t) / (t[-1] - t[0])) if hasattr(np, "trapezoid") \
            else float(np.trapz(p["PA"], t) / (t[-1] - t[0]))
        m["AOSP"] = float(np.max(p["AO"]))
        m["AODP"] = float(np.min(p["AO"]))
        m["CO"] = m["LVSV"] * 60.0 / self.T / 1000.0
        return {k: m[k] for k in METRIC_ORDER}


# ---------------------------------------------------------------- one simulation
def simulate(solver="solve_ivp", method="LSODA", rtol=1e-3, atol=1e-6, cycles=11, dt=1e-4, mmhg=MMHG):
    """Build the model, integrate `cycles` periods from Y0, return (metrics, info)."""
    model = Model(mmhg=mmhg)
    t_end = cycles * model.T
    t0_last = (cycles - 1) * model.T
    n = int(round(model.T / dt))
    t_eval = t0_last + dt * np.arange(n + 1)   # last cycle, both ends included
    t_eval[-1] = t_end
    info = {"solver": solver, "method": method if solver == "solve_ivp" else "LSODA (odeint)",
            "rtol": rtol, "atol": atol, "cycles": cycles, "dt": dt, "mmHg_dyn_cm2": mmhg}
    if solver == "solve_ivp":
        sol = solve_ivp(model.rhs, (0.0, t_end), Y0, method=method, t_eval=t_eval,
                        rtol=rtol, atol=atol)
        if not sol.success:
            raise RuntimeError(sol.message)
        t, Y = sol.t, sol.y
        info.update(nfev=int(sol.nfev), njev=int(sol.njev), nlu=int(sol.nlu))
    elif solver == "odeint":
        tt = np.concatenate(([0.0], t_eval))
        Y, out = odeint(model.rhs, Y0, tt, rtol=rtol, atol=atol, tfirst=True,
                        full_output=True, mxstep=1000000)
        if out["message"] != "Integration successful.":
            raise RuntimeError(out["message"])
        t, Y = t_eval, Y[1:].T
        info.update(nfev=int(out["nfe"][-1]), njev=int(out["nje"][-1]), nsteps=int(out["nst"][-1]))
    else:
        raise ValueError(solver)
    return model.metrics(t, Y), info


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--repeat", type=int, default=1, help="timed runs; prints the median (default 1)")
    ap.add_argument("--solver", choices=["solve_ivp", "odeint"], default="solve_ivp")
    ap.add_argument("--method", default=None, help="solve_ivp method (default LSODA; Radau with --tight)")
    ap.add_argument("--rtol", type=float, default=None, help="default 1e-3 (1e-10 with --tight)")
    ap.add_argument("--atol", type=float, default=None, help="default 1e-6, scipy's default (1e-12 with --tight)")
    ap.add_argument("--tight", action="store_true", help="reference run: rtol 1e-10, atol 1e-12, Radau")
    ap.add_argument("--cycles", type=int, default=11)
    ap.add_argument("--dt", type=float, default=1e-4, help="metric sampling step on the last cycle")
    ap.add_argument("--mmhg", type=float, default=MMHG,
                    help="dyn/cm^2 per mmHg (default 1333.22; circuitc uses the exact 1333.22387415)")
    a = ap.parse_args(argv)

    method = a.method or ("Radau" if a.tight else "LSODA")
    rtol = a.rtol if a.rtol is not None else (1e-10 if a.tight else 1e-3)
    atol = a.atol if a.atol is not None else (1e-12 if a.tight else 1e-6)

    times, cpu = [], []
    for _ in range(max(a.repeat, 1)):
        t0, c0 = time.perf_counter(), time.process_time()
        metrics, info = simulate(a.solver, method, rtol, atol, a.cycles, a.dt, a.mmhg)
        times.append(time.perf_counter() - t0)
        cpu.append(time.process_time() - c0)
    info["times_s"] = [round(x, 4) for x in times]
    info["median_s"] = round(statistics.median(times), 4)          # wall time, the headline
    info["cpu_median_s"] = round(statistics.median(cpu), 4)        # process CPU time
    info["python"] = sys.version.split()[0]
    info["numpy"] = np.__version__
    import scipy
    info["scipy"] = scipy.__version__
    json.dump({"info": info, "metrics": metrics}, sys.stdout, indent=2)
    sys.stdout.write("\n")
    print(f"median wall time per simulation: {info['median_s']:.4f} s over {len(times)} run(s)",
          file=sys.stderr)


if __name__ == "__main__":
    main()
