#!/usr/bin/env python3
"""svZeroDSolver's own time stepping of closedLoopHeart_withCoronaries, to tell what its stored
result is.

The case file asks for one cycle of 10000 points from its initial state; the stored result
(tests/svzerod/results/result_closedLoopHeart_withCoronaries.json) has 100 points per vessel at
T/99, starting at an aortic pressure of 43.4 mmHg where the file starts at 0. This script steps
the file's equations as svZeroDSolver does (svzerod_generalized_alpha.py's generalized-alpha step,
rho_infty 0.5, Newton to 1e-8, the valves' states from each iterate) over all 44 of its variables
(each connection's pressure and flow, the RCRs' Pc, the coronaries' V_im, the heart's twelve), at
T/99 from the file's initial state, cycle after cycle, and prints how far each cycle is from the
stored result: if the stored result is this scheme at T/99 after some number of cycles, one cycle
matches it to the Newton tolerance.

    ClosedLoopCoronary (ClosedLoopCoronaryBC.h, variables P_in, Q_in, P_out, Q_out, V_im):
      -Ram Ca dP_in/dt + Ram Ra Ca dQ_in/dt - P_in + (Ra + Ram) Q_in + P_out + Rv Q_out = 0
      -Ca dP_in/dt + Ra Ca dQ_in/dt - dV_im/dt + Q_in - Q_out = 0
      Cim P_out + Cim Rv Q_out - V_im - Cim P_im = 0,  P_im = iml P_LV (Left), imr P_RV (Right)
    Junctions J_heart_outlet (the heart's outlet into the four vessels) and J_heart_inlet (the
    four outlets into the heart): equal pressures, flows balanced.

Usage: python3 tests/reference/svzerod_coronary_generalized_alpha.py [CYCLES]   (numpy; default 60)
"""

import json
import os
import sys

import numpy as np

import svzerod_generalized_alpha as ga

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.join(HERE, "..", "svzerod")
with open(os.path.join(ROOT, "cases", "closedLoopHeart_withCoronaries.json")) as f:
    FILE = json.load(f)
with open(os.path.join(ROOT, "results", "result_closedLoopHeart_withCoronaries.json")) as f:
    STORED = json.load(f)
H = FILE["closed_loop_blocks"][0]["parameters"]
T = FILE["closed_loop_blocks"][0]["cardiac_cycle_period"]
assert T == ga.T and all(H[k] == ga.H[k] for k in ga.H if k != "_comment_"), "the two files' hearts differ"
BCS = {b["bc_name"]: b for b in FILE["boundary_conditions"]}
VESSELS = [(v["vessel_name"], v["zero_d_element_values"], v["boundary_conditions"]["outlet"]) for v in FILE["vessels"]]

# Connections: CLH -> J_heart_outlet (o), J_heart_outlet -> vessel i (a_i), vessel i -> its
# outlet block (b_i), the block -> J_heart_inlet (r_i), J_heart_inlet -> CLH (in).
NAMES = ["Po", "Qo", "Pin", "Qin"]
for i in range(len(VESSELS)):
    NAMES += ["Pa%d" % i, "Qa%d" % i, "Pb%d" % i, "Qb%d" % i, "Pr%d" % i, "Qr%d" % i]
NAMES += ["X%d" % i for i in range(len(VESSELS))]  # an RCR's Pc or a coronary's V_im
NAMES += ["V_RA", "Q_RA", "P_RV", "V_RV", "Q_RV", "P_pul", "P_LA", "V_LA", "Q_LA", "P_LV", "V_LV", "Q_LV"]
I = {n: k for k, n in enumerate(NAMES)}
N = len(NAMES)


def system(y, t):
    aa, el = ga.activations(t)
    v = ga.valves(y, I, "Pin", "Po")
    E, F, c, dc, eq, row = ga.rows_builder(N, I)
    n = len(VESSELS)
    for i in range(n):  # J_heart_outlet and J_heart_inlet: one pressure
        eq([("Po", 1), ("Pa%d" % i, -1)])
        eq([("Pr%d" % i, 1), ("Pin", -1)])
    eq([("Qo", 1)] + [("Qa%d" % i, -1) for i in range(n)])
    eq([("Qr%d" % i, 1) for i in range(n)] + [("Qin", -1)])
    for i, (_, val, bc) in enumerate(VESSELS):
        a, b, r, x = ("%s%d" % (k, i) for k in ("a", "b", "r", "X"))
        # BloodVessel, C = 0: P_in - P_out - R Q_in - L dQ_out/dt = 0, Q_in = Q_out.
        eq([("P" + a, 1), ("P" + b, -1), ("Q" + a, -val["R_poiseuille"])], [("Q" + b, -val["L"])])
        eq([("Q" + a, 1), ("Q" + b, -1)])
        p = BCS[bc]["bc_values"]
        if BCS[bc]["bc_type"] == "ClosedLoopRCR":
            eq([("Q" + r, 1), ("Q" + b, -1)], [(x, p["C"])])
            eq([("P" + b, 1), (x, -1), ("Q" + b, -p["Rp"])])
            eq([(x, 1), ("P" + r, -1), ("Q" + r, -p["Rd"])])
        else:
            ra, ram, rv, ca, cim = p["Ra"], p["Ram"], p["Rv"], p["Ca"], p["Cim"]
            left = BCS[bc]["bc_type"] == "ClosedLoopCoronaryLeft"
            gain, ventricle = (H["iml"], "P_LV") if left else (H["imr"], "P_RV")
            eq([("P" + b, -1), ("Q" + b, ra + ram), ("P" + r, 1), ("Q" + r, rv)],
               [("P" + b, -ram * ca), ("Q" + b, ram * ra * ca)])
            eq([("Q" + b, 1), ("Q" + r, -1)], [("P" + b, -ca), ("Q" + b, ca * ra), (x, -1)])
            eq([("P" + r, cim), ("Q" + r, cim * rv), (x, -1)], const=-cim * gain * y[I[ventricle]],
               d=[(ventricle, -cim * gain)])
    ga.heart_equations(eq, y, I, aa, el, v, "Pin", "Qin", "Po", "Qo")
    assert row[0] == N
    return E, F, c, dc, v


def main():
    cycles = int(sys.argv[1]) if len(sys.argv) > 1 else 60
    order = sorted(STORED["name"], key=int)
    stored = {}
    for i, (name, _, _) in enumerate(VESSELS):
        ks = [k for k in order if STORED["name"][k] == name]
        for col, var in (("flow_in", "Qa"), ("flow_out", "Qb"), ("pressure_in", "Pa"), ("pressure_out", "Pb")):
            stored[var + str(i)] = np.array([STORED[col][k] for k in ks])
    pts = len(stored["Qa0"])
    y, yd = np.zeros(N), np.zeros(N)
    for k, x in FILE["initial_condition"].items():
        y[I[k.split(":")[0]]] = x
    dt = T / (pts - 1)
    cycle = [y.copy()]
    best = (np.inf, 0)
    for i in range(1, (pts - 1) * cycles + 1):
        y, yd = ga.step(y, yd, dt * (i - 1), dt, system=system, index=I)
        cycle.append(y.copy())
        if i % (pts - 1) == 0:
            rows = np.array(cycle)
            worst = max(np.max(np.abs(rows[:, I[v]] - s)) / np.max(np.abs(s)) for v, s in stored.items())
            print("cycle %3d: worst |this - stored| / peak %.2e" % (i // (pts - 1), worst))
            best = min(best, (worst, i // (pts - 1)))
            cycle = [y.copy()]
    print("closest: cycle %d, %.2e of peak" % (best[1], best[0]))


if __name__ == "__main__":
    main()
