#!/usr/bin/env python3
"""Independent reference of svZeroDSolver's piecewise_Chamber_and_Valve test case.

The exact solution of svZeroDSolver's own block equations for that file, written from the
blocks' documented equations (svZeroDSolver src/model/*.h) and sharing no code with circuitc.
The numbers are read from tests/svzerod/cases/piecewise_Chamber_and_Valve.json (CGS: dyn/cm^2,
ml, s); the topology (two atria, two ventricles, four valves, the pulmonary and systemic RCL
vessels) is written out by hand below.

    LinearElastanceChamber  P = E(t) (Vc - Vrest),  E = Epass + Emax phi(t),  dVc/dt = Q_in - Q_out
    phi(t)                  (1 - cos(pi s / TC)) / 2  if 0 <= s = fmod(t - tC, T) < TC
                            (1 + cos(pi s / TR)) / 2  else if 0 <= s = fmod(t - tR, T) < TR
                            0 otherwise                        (C fmod: negative before onset)
    PiecewiseValve          P_in - P_out = R Q,  R = Rmin if P_out < P_in else Rmax
    BloodVessel             P_in - P_out - R Q_in - L dQ_out/dt = 0
                            Q_in - Q_out - C d(P_in - R Q_in)/dt = 0
                            so with Pc = P_in - R Q_in: C dPc/dt = Q_in - Q_out,
                            L dQ_out/dt = Pc - P_out; R = C = L = 0 is a plain connection
    NORMAL_JUNCTION         equal pressures, flows sum to zero

Sixteen states: the four chamber volumes, and Pc and Q_out of the six RCL vessels. The node
pressures follow: at J0 (behind the pulmonary valve) and at the aortic valve's outlet from the
valve's flow balance, one linear equation per valve piece; at J0a, J0b, J2 from the next
vessel's resistance (P = Pc + R Q_in with Q_in the previous vessel's inductor flow).

The initial state is the file's `initial_condition` as svZeroDSolver reads it (names it has no
variable for are ignored, missing ones are 0): a capacitor starts at P_in - R Q_in of its inlet,
an inductor at its outflow. svZeroDSolver's steady start (31 steps of T/10, chambers beating)
keeps the blood volume, which fixes the periodic state; this starts from the initial condition
directly and runs the file's 30 cycles, then reports how far the 30th cycle still is from the
periodic limit (cycle 30 against cycle 60).

Accuracy: each cycle is integrated piece by piece between the activations' phase changes, and
every valve opening or closing is located as an event and integration restarted there, so the
integrator never steps across a kink of the right-hand side. DOP853 at rtol 1e-11, atol 1e-9.

Writes svzerod_piecewise_reference.csv: the 30th cycle at the file's output times
(t = k T / 688, k = 0..688, from the cycle's start), one column per svZeroDSolver variable
(`flow:A:B`, `pressure:A:B`, `Vc:X`) in CGS; and svzerod_piecewise_reference.json with the run's
facts (cycles, total volume at the start and end, the cycle-30-to-60 change).

Usage: python3 tests/reference/svzerod_piecewise.py [--out DIR]   (numpy and scipy)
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
CASE = os.path.join(HERE, "..", "svzerod", "cases", "piecewise_Chamber_and_Valve.json")

with open(CASE) as f:
    FILE = json.load(f)
SIM = FILE["simulation_parameters"]
T = SIM["cardiac_period"]
CYCLES = SIM["number_of_cardiac_cycles"]
POINTS = SIM["number_of_time_pts_per_cardiac_cycle"]
CH = {c["name"]: dict(c["values"], **c["activation_function"]) for c in FILE["chambers"]}
VALVE = {v["name"]: v["params"] for v in FILE["valves"]}
VES = {v["vessel_name"]: v["zero_d_element_values"] for v in FILE["vessels"]}
IC = FILE["initial_condition"]

# The six RCL vessels, in state order; pul_artery (R = C = L = 0) joins the pulmonary valve to J0.
RCL = ["Rpul_artery", "Lpul_artery", "pul_vein1", "pul_vein2", "sys_artery", "sys_vein"]
assert all(VES["pul_artery"].get(k, 0.0) == 0.0 for k in ("R_poiseuille", "C", "L"))
CHAMBERS = ["right_atrium", "right_ventricle", "left_atrium", "left_ventricle"]


def R(v):
    return VES[v]["R_poiseuille"]


def phi(c, t):
    s = math.fmod(t - c["contract_start"], T)
    if 0.0 <= s < c["contract_duration"]:
        return 0.5 * (1.0 - math.cos(math.pi * s / c["contract_duration"]))
    s = math.fmod(t - c["relax_start"], T)
    if 0.0 <= s < c["relax_duration"]:
        return 0.5 * (1.0 + math.cos(math.pi * s / c["relax_duration"]))
    return 0.0


def chamber_p(name, V, t):
    c = CH[name]
    return (c["Epass"] + c["Emax"] * phi(c, t)) * (V - c["Vrest"])


def unpack(y):
    V = dict(zip(CHAMBERS, y[0:4]))
    Pc = dict(zip(RCL, y[4:10]))
    Q = dict(zip(RCL, y[10:16]))  # each vessel's outflow (its inductor's flow)
    return V, Pc, Q


def drops(t, y):
    """The four valves' switching functions: > 0 exactly when P_in > P_out."""
    V, Pc, Q = unpack(y)
    p = {n: chamber_p(n, V[n], t) for n in CHAMBERS}
    # Pulmonary valve into J0, which feeds Rpul and Lpul: P_RV > P_J0 iff P_RV > the conductance-
    # weighted mean of their capacitor pressures (both pieces give the same sign).
    g = 1.0 / R("Rpul_artery") + 1.0 / R("Lpul_artery")
    s = Pc["Rpul_artery"] / R("Rpul_artery") + Pc["Lpul_artery"] / R("Lpul_artery")
    return (p["right_atrium"] - p["right_ventricle"],     # tricuspid
            p["right_ventricle"] - s / g,                  # pulmonary
            p["left_atrium"] - p["left_ventricle"],        # mitral
            p["left_ventricle"] - Pc["sys_artery"])        # aortic: valve, then sys_artery's R


def conductance(name, open_):
    return 1.0 / (VALVE[name]["Rmin"] if open_ else VALVE[name]["Rmax"])


def algebra(t, y, modes):
    """Every pressure and flow at (t, y) with the valves in `modes` (True = open)."""
    V, Pc, Q = unpack(y)
    p = {n: chamber_p(n, V[n], t) for n in CHAMBERS}
    g_tv, g_pv, g_mv, g_av = (conductance(n, m) for n, m in
                              zip(("tricuspid", "pulmonary", "mitral", "aortic"), modes))
    q_tv = g_tv * (p["right_atrium"] - p["right_ventricle"])
    q_mv = g_mv * (p["left_atrium"] - p["left_ventricle"])
    # J0: g_pv (P_RV - P) = (P - Pc_R)/R_R + (P - Pc_L)/R_L.
    gR, gL = 1.0 / R("Rpul_artery"), 1.0 / R("Lpul_artery")
    p_j0 = (g_pv * p["right_ventricle"] + gR * Pc["Rpul_artery"] + gL * Pc["Lpul_artery"]) / (g_pv + gR + gL)
    q_pv = g_pv * (p["right_ventricle"] - p_j0)
    # Aortic valve outlet: g_av (P_LV - P) = (P - Pc_sa) / R_sa.
    gs = 1.0 / R("sys_artery")
    p_ao = (g_av * p["left_ventricle"] + gs * Pc["sys_artery"]) / (g_av + gs)
    q_av = g_av * (p["left_ventricle"] - p_ao)
    return dict(
        p=p, p_j0=p_j0, p_ao=p_ao, q_tv=q_tv, q_pv=q_pv, q_mv=q_mv, q_av=q_av,
        q_in={"Rpul_artery": gR * (p_j0 - Pc["Rpul_artery"]), "Lpul_artery": gL * (p_j0 - Pc["Lpul_artery"]),
              "pul_vein1": Q["Rpul_artery"], "pul_vein2": Q["Lpul_artery"],
              "sys_artery": q_av, "sys_vein": Q["sys_artery"]},
        # Each vessel's outlet pressure: the next block's inlet.
        p_out={"Rpul_artery": Pc["pul_vein1"] + R("pul_vein1") * Q["Rpul_artery"],
               "Lpul_artery": Pc["pul_vein2"] + R("pul_vein2") * Q["Lpul_artery"],
               "pul_vein1": p["left_atrium"], "pul_vein2": p["left_atrium"],
               "sys_artery": Pc["sys_vein"] + R("sys_vein") * Q["sys_artery"],
               "sys_vein": p["right_atrium"]},
    )


def rhs(t, y, modes):
    V, Pc, Q = unpack(y)
    a = algebra(t, y, modes)
    dV = [Q["sys_vein"] - a["q_tv"], a["q_tv"] - a["q_pv"],
          Q["pul_vein1"] + Q["pul_vein2"] - a["q_mv"], a["q_mv"] - a["q_av"]]
    dPc = [(a["q_in"][v] - Q[v]) / VES[v]["C"] for v in RCL]
    dQ = [(Pc[v] - a["p_out"][v]) / VES[v]["L"] for v in RCL]
    return dV + dPc + dQ


def initial_state():
    def ic(name):
        return IC.get(name, 0.0)
    inlet = {"Rpul_artery": "J0:Rpul_artery", "Lpul_artery": "J0:Lpul_artery",
             "pul_vein1": "J0a:pul_vein1", "pul_vein2": "J0b:pul_vein2",
             "sys_artery": "aortic:sys_artery", "sys_vein": "J2:sys_vein"}
    outlet = {"Rpul_artery": "Rpul_artery:J0a", "Lpul_artery": "Lpul_artery:J0b",
              "pul_vein1": "pul_vein1:J3", "pul_vein2": "pul_vein2:J3",
              "sys_artery": "sys_artery:J2", "sys_vein": "sys_vein:J1"}
    y = [ic("Vc:" + n) for n in CHAMBERS]
    y += [ic("pressure:" + inlet[v]) - R(v) * ic("flow:" + inlet[v]) for v in RCL]
    y += [ic("flow:" + outlet[v]) for v in RCL]
    return np.array(y, dtype=float)


def volume(y):
    V, Pc, Q = unpack(y)
    return sum(V.values()) + sum(VES[v]["C"] * Pc[v] for v in RCL)


def breakpoints():
    pts = {0.0, T}
    for c in CH.values():
        for x in (c["contract_start"], c["contract_start"] + c["contract_duration"],
                  c["relax_start"], c["relax_start"] + c["relax_duration"]):
            pts.add(math.fmod(x, T))
    return sorted(pts)


def make_events(modes):
    events = []
    for k in range(4):
        def ev(t, y, _modes, k=k):
            return drops(t, y)[k]
        ev.terminal = True
        ev.direction = -1 if modes[k] else 1
        events.append(ev)
    return events


def integrate_piece(t0, t1, y, grid, out):
    while t1 - t0 > 1e-15:
        modes = tuple(d > 0 for d in drops(t0, y))
        sol = solve_ivp(rhs, (t0, t1), y, method="DOP853", rtol=1e-11, atol=1e-9,
                        args=(modes,), events=make_events(modes), dense_output=True)
        if sol.status < 0:
            raise RuntimeError(sol.message)
        tend = sol.t[-1]
        if out is not None:
            for tg in grid:
                if t0 <= tg <= tend and (not out or tg > out[-1][0]):
                    out.append((tg, sol.sol(tg), modes))
        y = sol.y[:, -1]
        if sol.status == 1:  # an event: step just past it so the new piece is seen
            tnext = min(tend + 1e-13, t1)
            y = y + np.array(rhs(tend, y, modes)) * (tnext - tend)
            tend = tnext
        t0 = tend
    return y


def cycle(n, y, grid=None, out=None):
    bps = breakpoints()
    for a, b in zip(bps[:-1], bps[1:]):
        y = integrate_piece(n * T + a, n * T + b, y, grid, out)
    return y


def variables(t, y, modes):
    """Every variable svZeroDSolver writes for this file, by its name."""
    V, Pc, Q = unpack(y)
    # On the grid, the piece is the one the integrator was in (a sample at a switch is either).
    a = algebra(t, y, modes)
    p = a["p"]
    out = {}

    def conn(up, down, flow, pressure):
        out["flow:%s:%s" % (up, down)] = flow
        out["pressure:%s:%s" % (up, down)] = pressure

    conn("pul_artery", "J0", a["q_pv"], a["p_j0"])
    conn("pulmonary", "pul_artery", a["q_pv"], a["p_j0"])
    conn("J0", "Rpul_artery", a["q_in"]["Rpul_artery"], a["p_j0"])
    conn("J0", "Lpul_artery", a["q_in"]["Lpul_artery"], a["p_j0"])
    conn("Rpul_artery", "J0a", Q["Rpul_artery"], a["p_out"]["Rpul_artery"])
    conn("J0a", "pul_vein1", Q["Rpul_artery"], a["p_out"]["Rpul_artery"])
    conn("Lpul_artery", "J0b", Q["Lpul_artery"], a["p_out"]["Lpul_artery"])
    conn("J0b", "pul_vein2", Q["Lpul_artery"], a["p_out"]["Lpul_artery"])
    conn("sys_vein", "J1", Q["sys_vein"], p["right_atrium"])
    conn("J1", "right_atrium", Q["sys_vein"], p["right_atrium"])
    conn("sys_artery", "J2", Q["sys_artery"], a["p_out"]["sys_artery"])
    conn("J2", "sys_vein", Q["sys_artery"], a["p_out"]["sys_artery"])
    conn("pul_vein1", "J3", Q["pul_vein1"], p["left_atrium"])
    conn("pul_vein2", "J3", Q["pul_vein2"], p["left_atrium"])
    conn("J3", "left_atrium", Q["pul_vein1"] + Q["pul_vein2"], p["left_atrium"])
    conn("right_atrium", "tricuspid", a["q_tv"], p["right_atrium"])
    conn("tricuspid", "right_ventricle", a["q_tv"], p["right_ventricle"])
    conn("right_ventricle", "pulmonary", a["q_pv"], p["right_ventricle"])
    conn("left_atrium", "mitral", a["q_mv"], p["left_atrium"])
    conn("mitral", "left_ventricle", a["q_mv"], p["left_ventricle"])
    conn("left_ventricle", "aortic", a["q_av"], p["left_ventricle"])
    conn("aortic", "sys_artery", a["q_av"], a["p_ao"])
    for n in CHAMBERS:
        out["Vc:" + n] = V[n]
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--out", default=HERE)
    args = ap.parse_args()
    started = time.time()
    y = initial_state()
    v0 = volume(y)
    for n in range(CYCLES - 1):
        y = cycle(n, y)
    start = (CYCLES - 1) * T
    grid = [start + k * T / (POINTS - 1) for k in range(POINTS)]
    out = []
    y_last = cycle(CYCLES - 1, y, grid, out)
    # How far the 30th cycle is from the periodic limit: its start against the 60th's.
    z = y_last
    for n in range(CYCLES, 2 * CYCLES - 1):
        z = cycle(n, z)
    scale = np.abs(y) + 1.0
    rows = [variables(tg, yg, m) for tg, yg, m in out]
    names = sorted(rows[0])
    with open(os.path.join(args.out, "svzerod_piecewise_reference.csv"), "w") as f:
        f.write(",".join(["time"] + names) + "\n")
        for (tg, _, _), r in zip(out, rows):
            f.write(",".join(["%.10g" % (tg - start)] + ["%.12g" % r[k] for k in names]) + "\n")
    facts = {
        "cycles": CYCLES,
        "points": len(rows),
        "volume_start_ml": v0,
        "volume_end_ml": volume(y_last),
        "cycle30_vs_cycle60_state_change": float(np.max(np.abs(z - y) / scale)),
        "seconds": time.time() - started,
    }
    with open(os.path.join(args.out, "svzerod_piecewise_reference.json"), "w") as f:
        json.dump(facts, f, indent=1, sort_keys=True)
    json.dump(facts, sys.stdout, indent=1, sort_keys=True)
    print()


if __name__ == "__main__":
    main()
