#!/usr/bin/env python3
"""Independent reference of svZeroDSolver's closedLoopHeart_withCoronaries test case.

The exact solution of svZeroDSolver's equations for that file, written from the blocks' source
(svZeroDSolver src/model/ClosedLoopHeartPulmonary.cpp, ClosedLoopCoronaryBC.h/.cpp with its Left
and Right variants, ClosedLoopRCRBC.h, BloodVessel.h) and sharing no code with circuitc. Numbers
from tests/svzerod/cases/closedLoopHeart_withCoronaries.json (mmHg, ml, s); the heart's chamber
laws, activation and valve switching are svzerod_closed_loop_heart.py's (imported from there:
the same block). The topology written out by hand:

    heart CLH -> J_heart_outlet (aortic root, Cpa) -> four vessels (R, L each):
        branch0_seg0 -> RCR_aorta (Rp, C, Rd)       -> J_heart_inlet (right atrium)
        branch1_seg0 -> RCR_aorta_br (Rp, C, Rd)    -> J_heart_inlet
        branch2_seg0 -> LCA (ClosedLoopCoronaryLeft) -> J_heart_inlet
        branch3_seg0 -> RCA (ClosedLoopCoronaryRight) -> J_heart_inlet

    ClosedLoopCoronary (its equations 0-2, variables P_in, Q_in, P_out, Q_out, V_im):
      Ra from the inlet to node a, Ca at node a against 0:  P_a = P_in - Ra Q_in,
        Ca dP_a/dt = Q_in - Q_am   (equation 1 with equation 0 eliminating dV_im/dt)
      Ram from node a to node im:  Q_am = (P_a - P_im,node) / Ram
      Cim at node im against the intramyocardial pressure P_im:  V_im = Cim (P_im,node - P_im)
        (equation 2, with P_im,node = P_out + Rv Q_out), dV_im/dt = Q_am - Q_out
      Rv from node im to the outlet:  Q_out = (P_im,node - P_out) / Rv
      P_im = iml P_LV for the left side (heart variable 13, P_LV) and imr P_RV for the right
      (heart variable 6, P_RV): ClosedLoopCoronaryLeftBC.cpp / ClosedLoopCoronaryRightBC.cpp.
    Every closed-loop coronary drains into J_heart_inlet, as every ClosedLoopRCR with
    closed_loop_outlet does (svZeroDSolver's closed_loop_bcs): the right atrium's inflow is the
    sum of the four outflows.

States: the heart's V_RA, Q_RA, V_RV, Q_RV, P_pul, V_LA, Q_LA, V_LV, Q_LV and the aortic root's
P_ao; each vessel's flow; each RCR's Pc; each coronary's P_a and V_im. The file's initial state
(the four volumes and P_pul; everything else 0, as svZeroDSolver reads it) is consistent here
(V_im = 0 is a state, not a constraint).

Default: the file as written, svZeroDSolver's form (its left atrium fills with the right
ventricle's outflow), its one cycle from the initial state; writes
svzerod_coronary_heart_reference.csv at t = k T / 99 (k = 0..99; every 101st of the file's 10000
output times): each vessel's flow_in, flow_out, pressure_in, pressure_out as
`vessel|column`, and each coronary's volume_im.

With --conserve-volume: the volume-conserving form (the left atrium fills with the pulmonary venous
flow (P_pul - P_LA)/Rpd), the library's models/library/coronary_closed_loop, beat after beat to its
periodic state (the state at a beat's start changing by less than 1e-10 relative); writes
coronary_closed_loop_reference.csv (the final beat at t = k T / 1000) and
coronary_closed_loop_reference.json (its metrics as circuitc names them).

Accuracy: piece by piece between the activation's phase changes, every valve opening and closing
located as an event and the integration restarted there; DOP853 at rtol 1e-11, atol 1e-10.

Usage: python3 tests/reference/svzerod_coronary_heart.py [--conserve-volume] [--out DIR]   (numpy, scipy)
"""

import argparse
import json
import math
import os
import sys
import time

import numpy as np

import svzerod_closed_loop_heart as heart

HERE = os.path.dirname(os.path.abspath(__file__))
CASE = os.path.join(HERE, "..", "svzerod", "cases", "closedLoopHeart_withCoronaries.json")
with open(CASE) as f:
    FILE = json.load(f)
HB = FILE["closed_loop_blocks"][0]
H = HB["parameters"]
T = HB["cardiac_cycle_period"]
assert T == heart.T and all(H[k] == heart.H[k] for k in heart.H if k != "_comment_"), "the two files' hearts differ"
BCS = {b["bc_name"]: b for b in FILE["boundary_conditions"]}
VESSELS = FILE["vessels"]
IC = FILE["initial_condition"]
RCRS = [v["boundary_conditions"]["outlet"] for v in VESSELS if BCS[v["boundary_conditions"]["outlet"]]["bc_type"] == "ClosedLoopRCR"]
CORS = [v["boundary_conditions"]["outlet"] for v in VESSELS if BCS[v["boundary_conditions"]["outlet"]]["bc_type"].startswith("ClosedLoopCoronary")]

HEART = ["V_RA", "Q_RA", "V_RV", "Q_RV", "P_pul", "V_LA", "Q_LA", "V_LV", "Q_LV", "P_ao"]
NAMES = HEART + ["Q:" + v["vessel_name"] for v in VESSELS] + ["Pc:" + r for r in RCRS] \
    + [x + ":" + c for c in CORS for x in ("Pa", "Vim")]
IX = {n: i for i, n in enumerate(NAMES)}
VALVES = [("Q_RA", "P_RA", "P_RV", "Lra_v", "Rra_v"), ("Q_RV", "P_RV", "P_pul", "Lrv_a", "Rrv_a"),
          ("Q_LA", "P_LA", "P_LV", "Lla_v", "Rla_v"), ("Q_LV", "P_LV", "P_ao", "Llv_a", "Rlv_ao")]
FLOWS = [IX[v[0]] for v in VALVES]
CONSERVE = False


def chamber_pressures(t, y):
    """The heart's pressures: its chambers' laws (svzerod_closed_loop_heart.pressures) on this
    state vector, the pulmonary and aortic states."""
    a, f = heart.aa(t), heart.fourier(t)

    def atrium(V, side):
        psi = H["Kxp_" + side] * (math.exp((V - H["Vaso_" + side]) * H["Kxv_" + side]) - 1.0)
        return a * H["Emax_" + side] * (V - H["Vaso_" + side]) + (1.0 - a) * psi

    return {"P_RA": atrium(y[IX["V_RA"]], "ra"), "P_LA": atrium(y[IX["V_LA"]], "la"),
            "P_RV": H["Erv_s"] * f * (y[IX["V_RV"]] - H["Vrv_u"]),
            "P_LV": H["Elv_s"] * f * (y[IX["V_LV"]] - H["Vlv_u"]),
            "P_pul": y[IX["P_pul"]], "P_ao": y[IX["P_ao"]]}


def outlets(t, y, p):
    """Each outlet block's inlet pressure (the vessel's outlet), outflow into the right atrium,
    and (coronaries) the flow through Ram and the intramyocardial pressure."""
    out = {}
    for v in VESSELS:
        name, q = v["boundary_conditions"]["outlet"], y[IX["Q:" + v["vessel_name"]]]
        b = BCS[name]["bc_values"]
        if name in RCRS:
            pc = y[IX["Pc:" + name]]
            out[name] = {"p_in": pc + b["Rp"] * q, "q_out": (pc - p["P_RA"]) / b["Rd"]}
        else:
            left = BCS[name]["bc_type"] == "ClosedLoopCoronaryLeft"
            pim = H["iml"] * p["P_LV"] if left else H["imr"] * p["P_RV"]
            pa, vim = y[IX["Pa:" + name]], y[IX["Vim:" + name]]
            p_node = vim / b["Cim"] + pim
            out[name] = {"p_in": pa + b["Ra"] * q, "q_out": (p_node - p["P_RA"]) / b["Rv"],
                         "q_am": (pa - p_node) / b["Ram"], "p_im": pim}
    return out


def drops(t, y):
    p = chamber_pressures(t, y)
    return [p[up] - p[down] for _, up, down, _, _ in VALVES]


def rhs(t, y, open_):
    p = chamber_pressures(t, y)
    o = outlets(t, y, p)
    q = {v[0]: (y[IX[v[0]]] if op else 0.0) for v, op in zip(VALVES, open_)}
    dy = np.zeros(len(NAMES))
    dy[IX["V_RA"]] = sum(x["q_out"] for x in o.values()) - q["Q_RA"]
    dy[IX["V_RV"]] = q["Q_RA"] - q["Q_RV"]
    q_pv = (p["P_pul"] - p["P_LA"]) / H["Rpd"]
    dy[IX["V_LA"]] = (q_pv if CONSERVE else q["Q_RV"]) - q["Q_LA"]
    dy[IX["V_LV"]] = q["Q_LA"] - q["Q_LV"]
    dy[IX["P_pul"]] = (q["Q_RV"] - q_pv) / H["Cp"]
    dy[IX["P_ao"]] = (q["Q_LV"] - sum(y[IX["Q:" + v["vessel_name"]]] for v in VESSELS)) / H["Cpa"]
    for (name, up, down, L, R), op in zip(VALVES, open_):
        dy[IX[name]] = (p[up] - p[down] - H[R] * y[IX[name]]) / H[L] if op else 0.0
    for v in VESSELS:
        ix, val, bc = IX["Q:" + v["vessel_name"]], v["zero_d_element_values"], v["boundary_conditions"]["outlet"]
        dy[ix] = (p["P_ao"] - val["R_poiseuille"] * y[ix] - o[bc]["p_in"]) / val["L"]
        b = BCS[bc]["bc_values"]
        if bc in RCRS:
            dy[IX["Pc:" + bc]] = (y[ix] - o[bc]["q_out"]) / b["C"]
        else:
            dy[IX["Pa:" + bc]] = (y[ix] - o[bc]["q_am"]) / b["Ca"]
            dy[IX["Vim:" + bc]] = o[bc]["q_am"] - o[bc]["q_out"]
    return dy


def piece(t0, t1, y, open_, grid, out):
    return heart.integrate_piece(t0, t1, y, open_, grid, out, rhs=rhs, drops=drops, flows=FLOWS)


def initial():
    y = np.zeros(len(NAMES))
    for n in ("V_RA", "V_RV", "V_LA", "V_LV", "P_pul"):
        y[IX[n]] = IC.get(n + ":CLH", 0.0)
    return y, [d > 0.0 for d in drops(0.0, y)]


def volume(y):
    v = sum(y[IX[n]] for n in ("V_RA", "V_RV", "V_LA", "V_LV")) + H["Cp"] * y[IX["P_pul"]] + H["Cpa"] * y[IX["P_ao"]]
    v += sum(BCS[r]["bc_values"]["C"] * y[IX["Pc:" + r]] for r in RCRS)
    return v + sum(BCS[c]["bc_values"]["Ca"] * y[IX["Pa:" + c]] + y[IX["Vim:" + c]] for c in CORS)


def cycle(start, y, open_, grid, out):
    for a, b in zip(heart.breakpoints()[:-1], heart.breakpoints()[1:]):
        y = piece(start + a, start + b, y, open_, grid, out)
    return y


def svzerod_file(out_dir, started):
    """The file as written: svZeroDSolver's form, its one cycle from the initial state."""
    y, open_ = initial()
    grid = [k * T / 99 for k in range(100)]
    out = []
    y = cycle(0.0, y, open_, grid, out)
    cols, rows = [], []
    for v in VESSELS:
        cols += [v["vessel_name"] + "|" + c for c in ("flow_in", "flow_out", "pressure_in", "pressure_out")]
    cols += ["volume_im:" + c for c in CORS]
    for tg, yg, o in out:
        p = chamber_pressures(tg, yg)
        ob = outlets(tg, yg, p)
        row = []
        for v in VESSELS:
            q = yg[IX["Q:" + v["vessel_name"]]]
            row += [q, q, p["P_ao"], ob[v["boundary_conditions"]["outlet"]]["p_in"]]
        row += [yg[IX["Vim:" + c]] for c in CORS]
        rows.append([tg] + row)
    with open(os.path.join(out_dir, "svzerod_coronary_heart_reference.csv"), "w") as f:
        f.write(",".join(["time"] + cols) + "\n")
        for r in rows:
            f.write(",".join(["%.10g" % r[0]] + ["%.12g" % x for x in r[1:]]) + "\n")
    print("%d rows, volume %.6f -> %.6f ml, %.1f s" % (len(rows), volume(initial()[0]), volume(y), time.time() - started))


def library_model(out_dir, started):
    """The volume-conserving form to its periodic state, the final beat on circuitc's grid."""
    global CONSERVE
    CONSERVE = True
    y, open_ = initial()
    v0 = volume(y)
    for n in range(2000):
        y_start = y.copy()
        y = cycle(n * T, y, open_, [], None)
        if np.max(np.abs(y - y_start) / (np.abs(y_start) + 1.0)) < 1e-10:
            break
    beats = n + 1
    start = beats * T
    grid = [start + k * T / 1000 for k in range(1001)]
    out = []
    y = cycle(start, y, open_, grid, out)
    cols = ["phase", "V_RA", "V_RV", "V_LA", "V_LV", "P_RA", "P_RV", "P_LA", "P_LV", "P_pul", "P_ao",
            "Q_TV", "Q_PV", "Q_MV", "Q_AV"]
    cols += ["Q_" + v["vessel_name"] for v in VESSELS] + ["P_" + v["boundary_conditions"]["outlet"] for v in VESSELS]
    cols += ["Pc_" + r for r in RCRS] + [x + "_" + c for c in CORS for x in ("Pa", "Vim", "Pim", "Qv")]
    rows = []
    for tg, yg, o in out:
        p = chamber_pressures(tg, yg)
        ob = outlets(tg, yg, p)
        row = [tg - start] + [yg[IX[n]] for n in ("V_RA", "V_RV", "V_LA", "V_LV")]
        row += [p[n] for n in ("P_RA", "P_RV", "P_LA", "P_LV", "P_pul", "P_ao")]
        row += [yg[IX[v[0]]] if oo else 0.0 for v, oo in zip(VALVES, o)]
        row += [yg[IX["Q:" + v["vessel_name"]]] for v in VESSELS]
        row += [ob[v["boundary_conditions"]["outlet"]]["p_in"] for v in VESSELS]
        row += [yg[IX["Pc:" + r]] for r in RCRS]
        for c in CORS:
            row += [yg[IX["Pa:" + c]], yg[IX["Vim:" + c]], ob[c]["p_im"], ob[c]["q_out"]]
        rows.append(row)
    rows = np.array(rows)
    c = {name: rows[:, i] for i, name in enumerate(cols)}
    m = {}
    for ch in ("LV", "RV", "LA", "RA"):
        V, pr = c["V_" + ch], c["P_" + ch]
        m[ch + "EDV"], m[ch + "ESV"] = float(V.max()), float(V.min())
        m[ch + "SV"] = m[ch + "EDV"] - m[ch + "ESV"]
        m[ch + "EF"] = 100.0 * m[ch + "SV"] / m[ch + "EDV"]
        m[ch + "SP"], m[ch + "DP"] = float(pr.max()), float(pr.min())
    for node, key in (("AO", "P_ao"), ("PA", "P_pul")):
        m[node + "SP"], m[node + "DP"] = float(c[key].max()), float(c[key].min())
        m["m" + node + "P"] = heart.trapezoid_mean(c["phase"], c[key])
    m["CO"] = m["LVSV"] * 60.0 / T / 1000.0
    # Flows of the circuit's elements (metrics: flows): Qmean, Qmax, Qmin.
    for el, key in (("AV", "Q_AV"), ("PV", "Q_PV"), ("L_ao", "Q_branch0_seg0"), ("L_br", "Q_branch1_seg0"),
                    ("L_lca", "Q_branch2_seg0"), ("L_rca", "Q_branch3_seg0")):
        m["Qmean_" + el] = heart.trapezoid_mean(c["phase"], c[key])
        m["Qmax_" + el], m["Qmin_" + el] = float(c[key].max()), float(c[key].min())
    total = sum(m["Qmean_" + e] for e in ("L_ao", "L_br", "L_lca", "L_rca"))
    split = {e: 100.0 * m["Qmean_" + e] / total for e in ("L_ao", "L_br", "L_lca", "L_rca")}
    m["beats"] = beats
    m["volume_start_ml"], m["volume_end_ml"] = v0, volume(y)
    m["seconds"] = time.time() - started
    m["split_pct_of_aortic_root_outflow"] = split
    with open(os.path.join(out_dir, "coronary_closed_loop_reference.csv"), "w") as f:
        f.write(",".join(cols) + "\n")
        for r in rows:
            f.write(",".join("%.12g" % x for x in r) + "\n")
    with open(os.path.join(out_dir, "coronary_closed_loop_reference.json"), "w") as f:
        json.dump(m, f, indent=1, sort_keys=True)
    json.dump(m, sys.stdout, indent=1, sort_keys=True)
    print()


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--out", default=HERE)
    ap.add_argument("--conserve-volume", action="store_true",
                    help="the volume-conserving form to its periodic state (the library model)")
    args = ap.parse_args()
    started = time.time()
    if args.conserve_volume:
        return library_model(args.out, started)
    return svzerod_file(args.out, started)


if __name__ == "__main__":
    main()
