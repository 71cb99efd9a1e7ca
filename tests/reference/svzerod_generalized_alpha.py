#!/usr/bin/env python3
"""svZeroDSolver's own time stepping of closedLoopHeart_singleVessel, to tell its step error from
a misreading of its equations.

tests/reference/svzerod_closed_loop_heart.py is the exact solution of the block equations; the
stored result differs from it by 23 % of peak. This script integrates the same equations the way
svZeroDSolver does (src/algebra/Integrator.cpp, Integrator::step; src/solve/Solver.cpp,
Solver::run): the DAE E(y) ydot + F(y) y + c(y, t) = 0 over all of its variables (each
connection's pressure and flow, the RCR's Pc, the heart's twelve), generalized-alpha with
rho_infty = 0.5 at the file's step T/99, Newton's method to a residual below absolute_tolerance
(1e-8) with the valves' states taken from the iterate (ClosedLoopHeartPulmonary.cpp,
get_valve_positions; a closed valve's flow zeroed after each solve, post_solve). If the stored
result is this scheme's solution of these equations, the two agree to the Newton tolerance, and
the 23 % is svZeroDSolver's step error alone.

Usage: python3 tests/reference/svzerod_generalized_alpha.py   (numpy; prints the worst
difference from the stored result, tests/svzerod/results/result_closedLoopHeart_singleVessel.json)
"""

import json
import math
import os

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.join(HERE, "..", "svzerod")
with open(os.path.join(ROOT, "cases", "closedLoopHeart_singleVessel.json")) as f:
    FILE = json.load(f)
with open(os.path.join(ROOT, "results", "result_closedLoopHeart_singleVessel.json")) as f:
    STORED = json.load(f)
H = FILE["closed_loop_blocks"][0]["parameters"]
T = FILE["closed_loop_blocks"][0]["cardiac_cycle_period"]
SIM = FILE["simulation_parameters"]
VES = FILE["vessels"][0]["zero_d_element_values"]
RCR = FILE["boundary_conditions"][0]["bc_values"]
MODES = [
    (0.283748803, 0.000000000), (0.031830626, -0.374299825), (-0.209472400, -0.018127770),
    (0.020520047, 0.073971113), (0.008316883, -0.047249597), (-0.041677660, 0.003212163),
    (0.000867323, 0.019441411), (-0.001675379, -0.005565534), (-0.011252277, 0.003401432),
    (-0.000414677, 0.008376795), (0.000253749, -0.000071880), (-0.002584966, 0.001566861),
    (0.000584752, 0.003143555), (0.000028502, -0.000024787), (0.000022961, -0.000007476),
    (0.000018735, -0.000001281), (0.000015573, 0.000001781), (0.000013133, 0.000003494),
    (0.000011199, 0.000004507), (0.000009634, 0.000005117), (0.000008343, 0.000005481),
    (0.000007265, 0.000005687), (0.000006354, 0.000005789), (0.000005575, 0.000005821),
    (0.000004903, 0.000005805),
]

# Variables: the connections branch0_seg0:RCR_aorta (1), RCR_aorta:J_heart_inlet (2),
# J_heart_inlet:CLH (3), CLH:J_heart_outlet (4), J_heart_outlet:branch0_seg0 (5), then Pc, then
# the heart's V_RA, Q_RA, P_RV, V_RV, Q_RV, P_pul, P_LA, V_LA, Q_LA, P_LV, V_LV, Q_LV.
NAMES = ["P1", "Q1", "P2", "Q2", "P3", "Q3", "P4", "Q4", "P5", "Q5", "Pc",
         "V_RA", "Q_RA", "P_RV", "V_RV", "Q_RV", "P_pul", "P_LA", "V_LA", "Q_LA", "P_LV", "V_LV", "Q_LV"]
I = {n: k for k, n in enumerate(NAMES)}
N = len(NAMES)


def activations(t):
    tsa, tpw = T * H["Tsa"], T / H["tpwave"]
    s = math.fmod(t, T)
    if s <= tpw:
        aa = 0.5 * (1.0 - math.cos(2.0 * math.pi * (s - tpw + tsa) / tsa))
    elif s >= T - tsa + tpw and s < T:
        aa = 0.5 * (1.0 - math.cos(2.0 * math.pi * (s - tpw - (T - tsa)) / tsa))
    else:
        aa = 0.0
    e = sum(a * math.cos(2.0 * math.pi * i * s / T) - b * math.sin(2.0 * math.pi * i * s / T)
            for i, (a, b) in enumerate(MODES))
    return aa, e


def valves(y, ix=I, p_in="P3", p_out="P4"):
    """The four valves' states (1 open, 0 closed) from the iterate, as get_valve_positions."""
    v = {}
    for q, up, down in (("Q_RA", p_in, "P_RV"), ("Q_RV", "P_RV", "P_pul"), ("Q_LA", "P_LA", "P_LV"), ("Q_LV", "P_LV", p_out)):
        v[q] = 0.0 if (y[ix[up]] <= y[ix[down]] and y[ix[q]] <= 0.0) else 1.0
    return v


def heart_equations(eq, y, ix, aa, el, v, p_in="P3", q_in="Q3", p_out="P4", q_out="Q4"):
    """ClosedLoopHeartAndPulmonary's equations 0-13 between its inlet (p_in, q_in) and outlet
    (p_out, q_out) connections, through `eq(f, e, const, d)` (one row each)."""
    for side, p, vol in (("ra", p_in, "V_RA"), ("la", "P_LA", "V_LA")):
        ex = math.exp((y[ix[vol]] - H["Vaso_" + side]) * H["Kxv_" + side])
        psi, dpsi = H["Kxp_" + side] * (ex - 1.0), H["Kxp_" + side] * ex * H["Kxv_" + side]
        const = aa * H["Emax_" + side] * H["Vaso_" + side] + psi * (aa - 1.0)
        rows = [(p, 1), (vol, -aa * H["Emax_" + side])]
        if side == "ra":
            eq(rows, const=const, d=[(vol, dpsi * (aa - 1.0))])
            eq([("Q_LV", -v["Q_LV"]), (q_out, 1)], [(p_out, H["Cpa"])])
            eq([("Q_RA", v["Q_RA"]), (q_in, -1)], [("V_RA", 1)])
            eq([("Q_RA", H["Rra_v"] * v["Q_RA"]), (p_in, -1), ("P_RV", 1)], [("Q_RA", H["Lra_v"])])
            erv = el * H["Erv_s"]
            eq([("P_RV", 1), ("V_RV", -erv)], const=erv * H["Vrv_u"])
            eq([("Q_RA", -v["Q_RA"]), ("Q_RV", v["Q_RV"])], [("V_RV", 1)])
            eq([("P_RV", -1), ("P_pul", 1), ("Q_RV", H["Rrv_a"] * v["Q_RV"])], [("Q_RV", H["Lrv_a"])])
            eq([("Q_RV", -v["Q_RV"]), ("P_pul", 1 / H["Rpd"]), ("P_LA", -1 / H["Rpd"])], [("P_pul", H["Cp"])])
        else:
            eq(rows, const=const, d=[(vol, dpsi * (aa - 1.0))])
            eq([("Q_RV", -v["Q_RV"]), ("Q_LA", v["Q_LA"])], [("V_LA", 1)])
            eq([("P_LA", -1), ("P_LV", 1), ("Q_LA", H["Rla_v"] * v["Q_LA"])], [("Q_LA", H["Lla_v"])])
            elv = el * H["Elv_s"]
            eq([("P_LV", 1), ("V_LV", -elv)], const=elv * H["Vlv_u"])
            eq([("Q_LA", -v["Q_LA"]), ("Q_LV", v["Q_LV"])], [("V_LV", 1)])
            eq([(p_out, 1), ("P_LV", -1), ("Q_LV", H["Rlv_ao"] * v["Q_LV"])], [("Q_LV", H["Llv_a"])])


def rows_builder(n, ix):
    """Empty E, F, c, dc of n rows and the `eq` that fills them one row at a time."""
    E, F, c, dc = np.zeros((n, n)), np.zeros((n, n)), np.zeros(n), np.zeros((n, n))
    row = [0]

    def eq(f=(), e=(), const=0.0, d=()):
        r = row[0]
        for name, x in f:
            F[r, ix[name]] += x
        for name, x in e:
            E[r, ix[name]] += x
        c[r] = const
        for name, x in d:
            dc[r, ix[name]] += x
        row[0] += 1

    return E, F, c, dc, eq, row


def system(y, t):
    """E, F, c and dc/dy at (y, t): residual E ydot + F y + c."""
    aa, el = activations(t)
    v = valves(y)
    E, F, c, dc, eq, row = rows_builder(N, I)
    # Junctions J_heart_inlet (2 -> 3) and J_heart_outlet (4 -> 5).
    eq([("P2", 1), ("P3", -1)]); eq([("Q2", 1), ("Q3", -1)])
    eq([("P4", 1), ("P5", -1)]); eq([("Q4", 1), ("Q5", -1)])
    # BloodVessel branch0_seg0 (5 -> 1), C = 0.
    eq([("P5", 1), ("P1", -1), ("Q5", -VES["R_poiseuille"])], [("Q1", -VES["L"])])
    eq([("Q5", 1), ("Q1", -1)])
    # ClosedLoopRCR (1 -> 2).
    eq([("Q2", 1), ("Q1", -1)], [("Pc", RCR["C"])])
    eq([("P1", 1), ("Pc", -1), ("Q1", -RCR["Rp"])])
    eq([("Pc", 1), ("P2", -1), ("Q2", -RCR["Rd"])])
    # ClosedLoopHeartAndPulmonary (3 -> 4), equations 0-13.
    heart_equations(eq, y, I, aa, el, v)
    assert row[0] == N
    return E, F, c, dc, v


def step(y0, yd0, t, dt, rho=0.5, atol=1e-8, max_iter=30, system=system, index=I):
    """One generalized-alpha step of E ydot + F y + c = 0 from (y0, yd0) at t; `system` and the
    variables' `index` default to this file's circuit (svzerod_coronary_generalized_alpha.py
    passes its own)."""
    am, af = 0.5 * (3.0 - rho) / (1.0 + rho), 1.0 / (1.0 + rho)
    g = 0.5 + am - af
    y, yd = y0.copy(), yd0 * (1.0 - 1.0 / g)
    tn = t + af * dt
    for _ in range(max_iter):
        yd_am, y_af = yd0 + (yd - yd0) * am, y0 + (y - y0) * af
        E, F, c, dc, v = system(y_af, tn)
        res = E @ yd_am + F @ y_af + c
        if np.max(np.abs(res)) < atol:
            break
        J = am * E + af * g * dt * (F + dc)
        d = np.linalg.solve(J, -res)
        for q, open_ in v.items():  # post_solve: a closed valve's flow is zeroed
            if open_ < 0.5:
                y[index[q]] = 0.0
        yd += d
        y += d * g * dt
    else:
        raise RuntimeError("no convergence at t = %g" % t)
    return y, yd


def main():
    y, yd = np.zeros(N), np.zeros(N)
    for n, x in FILE["initial_condition"].items():
        y[I[n.split(":")[0]]] = x
    pts, cycles = SIM["number_of_time_pts_per_cardiac_cycle"], SIM["number_of_cardiac_cycles"]
    dt, steps = T / (pts - 1), (pts - 1) * cycles + 1
    start = steps - pts
    out = []
    for i in range(1, steps):
        y, yd = step(y, yd, dt * (i - 1), dt)
        if i >= start:
            out.append(y.copy())
    order = sorted(STORED["name"], key=int)
    worst = 0.0
    for col, var in (("flow_in", "Q5"), ("flow_out", "Q1"), ("pressure_in", "P5"), ("pressure_out", "P1")):
        stored = np.array([STORED[col][k] for k in order])
        ours = np.array([r[I[var]] for r in out])
        e = np.max(np.abs(ours - stored)) / np.max(np.abs(stored))
        worst = max(worst, e)
        print("%-13s worst |this - stored| / peak %.2e" % (col, e))
    print("worst %.2e over %d stored times" % (worst, len(out)))


if __name__ == "__main__":
    main()
