#!/usr/bin/env python3
"""Independent reference of svZeroDSolver's closedLoopHeart_singleVessel test case.

The exact solution of svZeroDSolver's own equations for that file, written from the blocks'
source (svZeroDSolver src/model/ClosedLoopHeartPulmonary.cpp, ClosedLoopRCRBC.h, BloodVessel.h)
and sharing no code with circuitc. Numbers from tests/svzerod/cases/closedLoopHeart_singleVessel.json
(their own unit system: mmHg, ml, s); the topology written out by hand:

    heart (block CLH) -> J_heart_outlet -> branch0_seg0 (R, L) -> RCR_aorta (Rp, C, Rd) -> J_heart_inlet -> CLH

    ClosedLoopHeartAndPulmonary, as its equations 0-13 read:
      atria      P = AA Emax (V - Vaso) + (AA - 1) ... i.e. AA Emax (V - Vaso) + (1 - AA) Kxp (exp(Kxv (V - Vaso)) - 1)
      AA(t)      (1 - cos(2 pi (t - tpw + Tsa) / Tsa)) / 2   for t <= tpw (t within the cycle)
                 (1 - cos(2 pi (t - tpw - (T - Tsa)) / Tsa)) / 2   for t >= T - Tsa + tpw;  0 otherwise
                 with Tsa = T * Tsa, tpw = T / tpwave
      ventricles P = E_s F(t) (V - V_u),  F the 25-mode Fourier series of the block
      valves     L dQ/dt = P_up - P_down - R Q while open; a valve is closed (Q = 0) while
                 P_up <= P_down and Q <= 0 (get_valve_positions; post_solve zeroes its flow)
      volumes    dV_RA = Q_in - Q_RA,  dV_RV = Q_RA - Q_RV,  dV_LA = Q_RV - Q_LA (sic: equation 9
                 fills the left atrium with the right ventricle's outflow),  dV_LV = Q_LA - Q_LV
      pulmonary  Cp dP_pul/dt = Q_RV - (P_pul - P_LA) / Rpd
      aorta      Cpa dP_out/dt = Q_LV - Q_out
    BloodVessel  P_in - P_out - R Q = L dQ/dt (C = 0: Q_in = Q_out)
    ClosedLoopRCR  P_in - Pc = Rp Q_in,  C dPc/dt = Q_in - Q_out,  Pc - P_out = Rd Q_out

Twelve states: V_RA, Q_RA, V_RV, Q_RV, P_pul, V_LA, Q_LA, V_LV, Q_LV, P_out (aortic), Q of the
vessel, Pc of the RCR. The initial state is the file's initial_condition (the four volumes and
P_pul; everything else 0, as svZeroDSolver reads it; a valve with Q = 0 and a negative drop starts
closed). The file runs 10 cycles from it (steady_initial false) and writes the 10th.

Accuracy: integrated piece by piece between the activation's phase changes, every valve opening
(its drop rising through 0) and closing (its flow falling to 0) located as an event and the
integration restarted there. DOP853 at rtol 1e-11, atol 1e-10.

Writes svzerod_closed_loop_heart_reference.csv: the 10th cycle at the file's output times
(t = k T / 99, k = 0..99, from the cycle's start): the vessel's flow_in, flow_out, pressure_in,
pressure_out as svZeroDSolver's vessel-based output names them, and the heart's twelve internal
variables (V_RA:CLH, ...); and svzerod_closed_loop_heart_reference.json: the blood volume at the
start and the end of each cycle (not conserved by these equations) and the cycle count.

The library model models/library/coronary_closed_loop (this heart with coronaries, in the
volume-conserving form) has its reference in svzerod_coronary_heart.py, which imports this file's
chamber laws, activation and event-located integration (integrate_piece).

Usage: python3 tests/reference/svzerod_closed_loop_heart.py [--out DIR]   (numpy and scipy)
"""

import argparse
import json
import math
import os
import sys
import time

import numpy as np
from scipy.integrate import solve_ivp

HERE = os.path.dirname(os.path.abspath(__file__))
CASE = os.path.join(HERE, "..", "svzerod", "cases", "closedLoopHeart_singleVessel.json")
with open(CASE) as f:
    FILE = json.load(f)
SIM = FILE["simulation_parameters"]
HEART = FILE["closed_loop_blocks"][0]
H = HEART["parameters"]
T = HEART["cardiac_cycle_period"]
CYCLES = SIM["number_of_cardiac_cycles"]
POINTS = SIM["number_of_time_pts_per_cardiac_cycle"]
VESSEL = FILE["vessels"][0]["zero_d_element_values"]
RCR = FILE["boundary_conditions"][0]["bc_values"]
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
TSA, TPW = T * H["Tsa"], T / H["tpwave"]
NAMES = ["V_RA", "Q_RA", "V_RV", "Q_RV", "P_pul", "V_LA", "Q_LA", "V_LV", "Q_LV", "P_out", "Q_v", "Pc"]
IX = {n: i for i, n in enumerate(NAMES)}
# The four valves: (flow state, upstream pressure, downstream pressure, L, R).
VALVES = [("Q_RA", "P_RA", "P_RV", "Lra_v", "Rra_v"), ("Q_RV", "P_RV", "P_pul", "Lrv_a", "Rrv_a"),
          ("Q_LA", "P_LA", "P_LV", "Lla_v", "Rla_v"), ("Q_LV", "P_LV", "P_out", "Llv_a", "Rlv_ao")]


def aa(t):
    s = math.fmod(t, T)
    if s <= TPW:
        return 0.5 * (1.0 - math.cos(2.0 * math.pi * (s - TPW + TSA) / TSA))
    if s >= T - TSA + TPW:
        return 0.5 * (1.0 - math.cos(2.0 * math.pi * (s - TPW - (T - TSA)) / TSA))
    return 0.0


def fourier(t):
    s = math.fmod(t, T)
    return sum(a * math.cos(2.0 * math.pi * i * s / T) - b * math.sin(2.0 * math.pi * i * s / T)
               for i, (a, b) in enumerate(MODES))


def pressures(t, y):
    a, f = aa(t), fourier(t)

    def atrium(V, side):
        psi = H["Kxp_" + side] * (math.exp((V - H["Vaso_" + side]) * H["Kxv_" + side]) - 1.0)
        return a * H["Emax_" + side] * (V - H["Vaso_" + side]) + (1.0 - a) * psi

    return {
        "P_RA": atrium(y[IX["V_RA"]], "ra"), "P_LA": atrium(y[IX["V_LA"]], "la"),
        "P_RV": H["Erv_s"] * f * (y[IX["V_RV"]] - H["Vrv_u"]),
        "P_LV": H["Elv_s"] * f * (y[IX["V_LV"]] - H["Vlv_u"]),
        "P_pul": y[IX["P_pul"]], "P_out": y[IX["P_out"]],
    }


def drops(t, y):
    p = pressures(t, y)
    return [p[up] - p[down] for _, up, down, _, _ in VALVES]


def rhs(t, y, open_):
    p = pressures(t, y)
    q = {v[0]: (y[IX[v[0]]] if o else 0.0) for v, o in zip(VALVES, open_)}
    # The vessel (R, L) into the RCR: its outlet pressure is Pc + Rp Q_v (RCR inflow = Q_v).
    qv, pc = y[IX["Q_v"]], y[IX["Pc"]]
    p_b = pc + RCR["Rp"] * qv
    q_ret = (pc - p["P_RA"]) / RCR["Rd"]  # into the heart (J_heart_inlet)
    dy = np.zeros(len(NAMES))
    dy[IX["V_RA"]] = q_ret - q["Q_RA"]
    dy[IX["V_RV"]] = q["Q_RA"] - q["Q_RV"]
    dy[IX["V_LA"]] = q["Q_RV"] - q["Q_LA"]  # sic, equation 9
    dy[IX["V_LV"]] = q["Q_LA"] - q["Q_LV"]
    dy[IX["P_pul"]] = (q["Q_RV"] - (p["P_pul"] - p["P_LA"]) / H["Rpd"]) / H["Cp"]
    dy[IX["P_out"]] = (q["Q_LV"] - qv) / H["Cpa"]
    for (name, up, down, L, R), o in zip(VALVES, open_):
        dy[IX[name]] = (p[up] - p[down] - H[R] * y[IX[name]]) / H[L] if o else 0.0
    dy[IX["Q_v"]] = (p["P_out"] - VESSEL["R_poiseuille"] * qv - p_b) / VESSEL["L"]
    dy[IX["Pc"]] = (qv - q_ret) / RCR["C"]
    return dy


def make_events(open_, drops=drops, flows=None):
    flows = flows or [IX[v[0]] for v in VALVES]
    events = []
    for k, o in enumerate(open_):
        if o:  # an open valve closes where its flow falls to 0
            def ev(t, y, _o, k=k):
                return y[flows[k]]
            ev.direction = -1
        else:  # a closed one opens where its drop rises through 0
            def ev(t, y, _o, k=k):
                return drops(t, y)[k]
            ev.direction = 1
        ev.terminal = True
        events.append(ev)
    return events


def integrate_piece(t0, t1, y, open_, grid, out, rhs=rhs, drops=drops, flows=None):
    """From t0 to t1 with the valves `open_` (switched in place at each located event); the
    dense solution at the grid times appended to `out`. rhs, drops and the valve flows' state
    indices default to this file's circuit (svzerod_coronary_heart.py passes its own)."""
    flows = flows or [IX[v[0]] for v in VALVES]
    while t1 - t0 > 1e-15:
        sol = solve_ivp(rhs, (t0, t1), y, method="DOP853", rtol=1e-11, atol=1e-10,
                        args=(tuple(open_),), events=make_events(open_, drops, flows), dense_output=True)
        if sol.status < 0:
            raise RuntimeError(sol.message)
        tend = sol.t[-1]
        if out is not None:
            for tg in grid:
                if t0 <= tg <= tend and (not out or tg > out[-1][0]):
                    out.append((tg, sol.sol(tg), tuple(open_)))
        y = sol.y[:, -1].copy()
        if sol.status == 1:
            for k, te in enumerate(sol.t_events):
                if len(te):
                    if open_[k]:
                        # Closes only with a non-positive drop (it then stays at Q = 0).
                        if drops(tend, y)[k] <= 0.0:
                            open_[k] = False
                            y[flows[k]] = 0.0
                    else:
                        open_[k] = True
            # Step just past the switch so the new piece's event functions start off zero.
            tnext = min(tend + 1e-12, t1)
            y = y + rhs(tend, y, tuple(open_)) * (tnext - tend)
            tend = tnext
        t0 = tend
    return y


def breakpoints():
    pts = {0.0, T, math.fmod(TPW, T), math.fmod(T - TSA + TPW, T)}
    return sorted(pts)


def volume(y):
    return (sum(y[IX[n]] for n in ("V_RA", "V_RV", "V_LA", "V_LV")) + H["Cp"] * y[IX["P_pul"]]
            + H["Cpa"] * y[IX["P_out"]] + RCR["C"] * y[IX["Pc"]])


def trapezoid_mean(t, x):
    return float(np.sum(0.5 * (x[1:] + x[:-1]) * np.diff(t)) / (t[-1] - t[0]))


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--out", default=HERE)
    args = ap.parse_args()
    started = time.time()
    y = np.zeros(len(NAMES))
    for n in ("V_RA", "V_RV", "V_LA", "V_LV", "P_pul"):
        y[IX[n]] = IC.get(n + ":CLH", 0.0)
    # Q = 0: a valve is open only where its drop is positive.
    open_ = [d > 0.0 for d in drops(0.0, y)]
    volumes = [volume(y)]
    start = (CYCLES - 1) * T
    grid = [start + k * T / (POINTS - 1) for k in range(POINTS)]
    out = []
    for n in range(CYCLES):
        for a, b in zip(breakpoints()[:-1], breakpoints()[1:]):
            y = integrate_piece(n * T + a, n * T + b, y, open_, grid if n == CYCLES - 1 else [], out)
        volumes.append(volume(y))
    cols = ["flow_in", "flow_out", "pressure_in", "pressure_out"] + [n + ":CLH" for n in
                                                                      ("V_RA", "Q_RA", "P_RV", "V_RV", "Q_RV", "P_pul", "P_LA", "V_LA", "Q_LA", "P_LV", "V_LV", "Q_LV")]
    with open(os.path.join(args.out, "svzerod_closed_loop_heart_reference.csv"), "w") as f:
        f.write(",".join(["time"] + cols) + "\n")
        for tg, yg, o in out:
            p = pressures(tg, yg)
            q = {v[0]: (yg[IX[v[0]]] if oo else 0.0) for v, oo in zip(VALVES, o)}
            qv = yg[IX["Q_v"]]
            row = [qv, qv, p["P_out"], yg[IX["Pc"]] + RCR["Rp"] * qv,
                   yg[IX["V_RA"]], q["Q_RA"], p["P_RV"], yg[IX["V_RV"]], q["Q_RV"], p["P_pul"], p["P_LA"],
                   yg[IX["V_LA"]], q["Q_LA"], p["P_LV"], yg[IX["V_LV"]], q["Q_LV"]]
            f.write(",".join(["%.10g" % (tg - start)] + ["%.12g" % x for x in row]) + "\n")
    facts = {"cycles": CYCLES, "points": len(out), "volume_at_cycle_starts_ml": volumes,
             "seconds": time.time() - started}
    with open(os.path.join(args.out, "svzerod_closed_loop_heart_reference.json"), "w") as f:
        json.dump(facts, f, indent=1, sort_keys=True)
    json.dump(facts, sys.stdout, indent=1, sort_keys=True)
    print()


if __name__ == "__main__":
    main()
