#!/usr/bin/env python3
"""Independent reference of svZeroDSolver's closedLoopHeart_singleVessel_decomposed test case.

The exact solution of svZeroDSolver's own block equations for that file, written from the blocks'
source (svZeroDSolver src/model/: ChamberElastanceInductor, ChamberElastanceInductorExponential,
ActivationFunction.cpp's wrapping_cosine and fourier, ValveTanh.h, BloodVesselRC.h, BloodVessel.h)
and sharing no code with circuitc. Numbers from tests/svzerod/cases/closedLoopHeart_singleVessel_decomposed.json
(mmHg, ml, s); the topology, as the file's description draws it, written out by hand:

    RA -> TV -> RV -> PV -> pul_vessel -> LA -> MV -> LV -> AV -> aortic_cap -> branch0_seg0 -> sys_Rp -> sys_Rd -> RA

    chambers   P_in = E(t) (V - Vrest), E = Emin + (Emax - Emin) a, Vrest = (1 - a)(Vrd - Vrs) + Vrs (RV, LV)
               P_in = a Emax (V - Vaso) + (1 - a) Kxp (exp(Kxv (V - Vaso)) - 1)           (RA, LA)
               dV/dt = Q_in - Q_out,  Impedance dQ_out/dt = P_in - P_out
    a(t)       atria: wrapping cosine, one bump (1 - cos(2 pi s / Tsa))/2 of length Tsa T ending at
               T / tpwave; ventricles: the 25-mode Fourier series normalised by its min and max over
               10000 samples of the beat
    ValveTanh  P_in - P_out = Q (Rmin + (Rmax - Rmin) (1 + tanh(k (P_out - P_in))) / 2)
    BloodVesselRC  Cp dP_in/dt = Q_in - (P_in - P_out) / Rpd,  Q_out = Q_in (creates volume)
    BloodVessel    R = 0 with C: C dP/dt = Q_in - Q_out at one pressure; R + L: P_in - P_out = R Q + L dQ/dt;
                   R + C: the capacitor behind R; R alone

Twelve states: V and Q_out of the four chambers, P_in of pul_vessel, the aortic_cap pressure, the
aorta's flow, sys_Rp's capacitor pressure. Each valve's inlet pressure follows from its flow (the
chamber's inductor flow) by solving the tanh law for the drop (brentq). The initial state is the
file's: the four volumes, everything else 0. One cycle, written at its 1000 output times.

Accuracy: Radau at rtol 1e-10, atol 1e-10 (the valves' steepness, 1e4 per mmHg, makes the system
stiff), each phase of the atrial activation integrated separately.

Writes svzerod_decomposed_heart_reference.csv: at t = k T / 999, the vessels' flow_in, flow_out,
pressure_in, pressure_out as svZeroDSolver's vessel-based output names them (`aortic_cap|flow_in`)
and the four chamber volumes (`Vc:RA`).

Usage: python3 tests/reference/svzerod_decomposed_heart.py [--out DIR]   (numpy and scipy)
"""

import argparse
import json
import math
import os
import time

import numpy as np
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

HERE = os.path.dirname(os.path.abspath(__file__))
CASE = os.path.join(HERE, "..", "svzerod", "cases", "closedLoopHeart_singleVessel_decomposed.json")
with open(CASE) as f:
    FILE = json.load(f)
SIM = FILE["simulation_parameters"]
T = SIM["cardiac_period"]
POINTS = SIM["number_of_time_pts_per_cardiac_cycle"]
CH = {c["name"]: c for c in FILE["chambers"]}
VALVE = {v["name"]: v["params"] for v in FILE["valves"]}
VES = {v["vessel_name"]: v["zero_d_element_values"] for v in FILE["vessels"]}
IC = FILE["initial_condition"]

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


def fourier_raw(s):
    return sum(a * math.cos(2.0 * math.pi * i * s / T) - b * math.sin(2.0 * math.pi * i * s / T)
               for i, (a, b) in enumerate(MODES))


_samples = [fourier_raw(k * T / 10000) for k in range(10000)]
F_MIN, F_RANGE = min(_samples), max(_samples) - min(_samples)


def act(name, t):
    a = CH[name]["activation_function"]
    s = math.fmod(t, T)
    if a["type"] == "fourier":
        return (fourier_raw(s) - F_MIN) / F_RANGE
    tsa, tpw = T * a["Tsa"], T / a["tpwave"]
    if s <= tpw:
        return 0.5 * (1.0 - math.cos(2.0 * math.pi * (s - tpw + tsa) / tsa))
    if s >= T - tsa + tpw:
        return 0.5 * (1.0 - math.cos(2.0 * math.pi * (s - tpw - (T - tsa)) / tsa))
    return 0.0


def chamber_p(name, V, t):
    c, v, a = CH[name], CH[name]["values"], act(name, t)
    if c["type"] == "ChamberElastanceInductorExponential":
        x = V - v["Vaso"]
        return a * v["Emax"] * x + (1.0 - a) * v["Kxp"] * (math.exp(v["Kxv"] * x) - 1.0)
    E = v["Emin"] + (v["Emax"] - v["Emin"]) * a
    return E * (V - ((1.0 - a) * (v["Vrd"] - v["Vrs"]) + v["Vrs"]))


def valve_drop(name, q):
    """The drop P_in - P_out at which the tanh valve carries flow q."""
    p = VALVE[name]

    def f(dp):
        return dp - q * (p["Rmin"] + (p["Rmax"] - p["Rmin"]) * 0.5 * (1.0 + math.tanh(p["Steepness"] * (-dp))))

    lo, hi = sorted((q * p["Rmin"], q * p["Rmax"]))
    return brentq(f, lo - 1e-9, hi + 1e-9, xtol=1e-15, rtol=1e-15, maxiter=500)


NAMES = ["V_RA", "Q_RA", "V_RV", "Q_RV", "P_pul", "V_LA", "Q_LA", "V_LV", "Q_LV", "P_cap", "Q_ao", "P_sys"]
IX = {n: i for i, n in enumerate(NAMES)}


def algebra(t, y):
    g = {n: y[IX[n]] for n in NAMES}
    p = {n: chamber_p(n, g["V_" + n], t) for n in ("RA", "RV", "LA", "LV")}
    # Each chamber's inductor outlet is its valve's inlet: P_out = P_next + drop(Q).
    out = {"RA": p["RV"] + valve_drop("TV", g["Q_RA"]), "RV": g["P_pul"] + valve_drop("PV", g["Q_RV"]),
           "LA": p["LV"] + valve_drop("MV", g["Q_LA"]), "LV": g["P_cap"] + valve_drop("AV", g["Q_LV"])}
    return g, p, out


def rhs(t, y):
    g, p, out = algebra(t, y)
    rd, rp, r_ao = VES["sys_Rd"]["R_poiseuille"], VES["sys_Rp"]["R_poiseuille"], VES["branch0_seg0"]["R_poiseuille"]
    q_ret = (g["P_sys"] - p["RA"]) / rd  # sys_Rd into RA
    q_pul_r = (g["P_pul"] - p["LA"]) / VES["pul_vessel"]["Rpd"]
    dy = np.zeros(len(NAMES))
    dy[IX["V_RA"]] = q_ret - g["Q_RA"]
    dy[IX["V_RV"]] = g["Q_RA"] - g["Q_RV"]
    dy[IX["V_LA"]] = g["Q_RV"] - g["Q_LA"]  # BloodVesselRC: outflow = inflow
    dy[IX["V_LV"]] = g["Q_LA"] - g["Q_LV"]
    for n in ("RA", "RV", "LA", "LV"):
        dy[IX["Q_" + n]] = (p[n] - out[n]) / CH[n]["values"]["Impedance"]
    dy[IX["P_pul"]] = (g["Q_RV"] - q_pul_r) / VES["pul_vessel"]["Cp"]
    dy[IX["P_cap"]] = (g["Q_LV"] - g["Q_ao"]) / VES["aortic_cap"]["C"]
    # Aorta (R, L) into sys_Rp (R, then C): P_J_sys1 = P_sys + Rp Q_ao.
    dy[IX["Q_ao"]] = (g["P_cap"] - r_ao * g["Q_ao"] - (g["P_sys"] + rp * g["Q_ao"])) / VES["branch0_seg0"]["L"]
    dy[IX["P_sys"]] = (g["Q_ao"] - q_ret) / VES["sys_Rp"]["C"]
    return dy


def outputs(t, y):
    g, p, out = algebra(t, y)
    rp = VES["sys_Rp"]["R_poiseuille"]
    q_ret = (g["P_sys"] - p["RA"]) / VES["sys_Rd"]["R_poiseuille"]
    p_j1 = g["P_sys"] + rp * g["Q_ao"]
    row = {
        "aortic_cap|flow_in": g["Q_LV"], "aortic_cap|flow_out": g["Q_ao"],
        "aortic_cap|pressure_in": g["P_cap"], "aortic_cap|pressure_out": g["P_cap"],
        "branch0_seg0|flow_in": g["Q_ao"], "branch0_seg0|flow_out": g["Q_ao"],
        "branch0_seg0|pressure_in": g["P_cap"], "branch0_seg0|pressure_out": p_j1,
        "sys_Rp|flow_in": g["Q_ao"], "sys_Rp|flow_out": g["Q_ao"] - VES["sys_Rp"]["C"] * rhs(t, y)[IX["P_sys"]],
        "sys_Rp|pressure_in": p_j1, "sys_Rp|pressure_out": g["P_sys"],
        "sys_Rd|flow_in": q_ret, "sys_Rd|flow_out": q_ret, "sys_Rd|pressure_in": g["P_sys"], "sys_Rd|pressure_out": p["RA"],
    }
    for n in ("RA", "RV", "LA", "LV"):
        row["Vc:" + n] = g["V_" + n]
    return row


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--out", default=HERE)
    args = ap.parse_args()
    started = time.time()
    y = np.zeros(len(NAMES))
    for n in ("RA", "RV", "LA", "LV"):
        y[IX["V_" + n]] = IC["Vc:" + n]
    grid = [k * T / (POINTS - 1) for k in range(POINTS)]
    # The atrial bump's ends are kinks of a(t): integrate between them.
    a = CH["RA"]["activation_function"]
    tsa, tpw = T * a["Tsa"], T / a["tpwave"]
    cuts = sorted({0.0, tpw, T - tsa + tpw, T})
    rows = []
    for t0, t1 in zip(cuts[:-1], cuts[1:]):
        sol = solve_ivp(rhs, (t0, t1), y, method="Radau", rtol=1e-10, atol=1e-10, dense_output=True)
        if sol.status < 0:
            raise RuntimeError(sol.message)
        for tg in grid:
            if t0 <= tg <= t1 and (not rows or tg > rows[-1][0]):
                rows.append((tg, outputs(tg, sol.sol(tg))))
        y = sol.y[:, -1]
    names = sorted(rows[0][1])
    with open(os.path.join(args.out, "svzerod_decomposed_heart_reference.csv"), "w") as f:
        f.write(",".join(["time"] + names) + "\n")
        for tg, r in rows:
            f.write(",".join(["%.10g" % tg] + ["%.12g" % r[k] for k in names]) + "\n")
    print("%d rows, %.1f s" % (len(rows), time.time() - started))


if __name__ == "__main__":
    main()
