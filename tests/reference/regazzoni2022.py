#!/usr/bin/env python3
"""Independent reference of the Regazzoni et al. 2022 closed-loop circulation (0D part).

Written from the model's equations, sharing no code with circuitc:

    chambers  p = (EB + EA e(t)) (V - V0),   dV/dt = Q_in - Q_out
    e(t)      = (1 - cos(pi s / TC)) / 2   for s = (t - tC) mod THB < TC      (contraction)
              = (1 + cos(pi s / TR)) / 2   for s = (t - tC - TC) mod THB < TR (relaxation)
              = 0                          otherwise
    valves    Q = (p_up - p_down) / R,  R = Rmin if p_up > p_down else Rmax (ideal diode)
    vessels   C dp/dt = Q_in - Q_out,    L dQ/dt = p_up - p_down - R Q

Twelve states: V_LA, V_LV, V_RA, V_RV, p_AR_SYS, p_VEN_SYS, p_AR_PUL, p_VEN_PUL,
Q_AR_SYS, Q_VEN_SYS, Q_AR_PUL, Q_VEN_PUL. Units mmHg, ml, s.

Accuracy: each beat is integrated piece by piece between the activation's phase changes, and
every valve opening or closing (dp = 0) is located as an event and integration restarted there,
so the integrator never steps across a kink of the right-hand side. DOP853 at rtol 1e-12,
atol 1e-12. Beats are repeated until the state at the beat's start changes by less than 1e-11
(relative to the state's scale) from one beat to the next.

Writes regazzoni2022_reference.csv: the final beat on the grid t = k * 0.5 ms from the beat's
start (phase 0 = the LV's contraction onset), with chamber volumes and pressures, vessel
pressures and flows, valve flows; and regazzoni2022_reference.json with the metrics
(XEDV = max V, XESV = min V, XSP = max p, XDP = min p, SP/DP/mean of the vessel pressures with the
trapezoidal rule, CO = LV SV * 60 / THB / 1000 l/min) taken on that grid.

Usage: python3 tests/reference/regazzoni2022.py [--out DIR]   (numpy and scipy)
"""

import argparse
import json
import math
import os
import sys
import time

import numpy as np
from scipy.integrate import solve_ivp

THB = 0.8  # s, 75 beats per minute

# Chamber parameters: EA, EB (mmHg/ml), V0 (ml), onset tC, contraction TC, relaxation TR
# as fractions of the beat.
CHAMBERS = {
    "LA": dict(EA=0.07, EB=0.09, V0=4.0, tC=0.80, TC=0.17, TR=0.17),
    "LV": dict(EA=2.75, EB=0.08, V0=5.0, tC=0.00, TC=0.34, TR=0.17),
    "RA": dict(EA=0.06, EB=0.07, V0=4.0, tC=0.80, TC=0.17, TR=0.17),
    "RV": dict(EA=0.55, EB=0.05, V0=10.0, tC=0.00, TC=0.34, TR=0.17),
}
RMIN, RMAX = 0.0075, 75006.2
VESSELS = {  # R (mmHg s/ml), C (ml/mmHg), L (mmHg s^2/ml)
    "AR_SYS": dict(R=0.8, C=1.2, L=5e-3),
    "VEN_SYS": dict(R=0.26, C=60.0, L=5e-4),
    "AR_PUL": dict(R=0.1625, C=10.0, L=5e-4),
    "VEN_PUL": dict(R=0.1625, C=16.0, L=5e-4),
}
Y0 = [65.0, 120.0, 65.0, 145.0, 80.0, 30.0, 35.0, 24.0, 0.0, 0.0, 0.0, 0.0]
NAMES = ["V_LA", "V_LV", "V_RA", "V_RV", "p_AR_SYS", "p_VEN_SYS", "p_AR_PUL", "p_VEN_PUL",
         "Q_AR_SYS", "Q_VEN_SYS", "Q_AR_PUL", "Q_VEN_PUL"]


def activation(ch, t):
    tc, Tc, Tr = ch["tC"] * THB, ch["TC"] * THB, ch["TR"] * THB
    s = math.fmod(t - tc, THB)
    if s < 0:
        s += THB
    if s < Tc:
        return 0.5 * (1.0 - math.cos(math.pi * s / Tc))
    s = math.fmod(t - tc - Tc, THB)
    if s < 0:
        s += THB
    if s < Tr:
        return 0.5 * (1.0 + math.cos(math.pi * s / Tr))
    return 0.0


def chamber_pressure(name, V, t):
    ch = CHAMBERS[name]
    return (ch["EB"] + ch["EA"] * activation(ch, t)) * (V - ch["V0"])


def valve_flow(dp, mode):
    """Flow through a valve in a given mode (True = open), so that a mode is kept between events."""
    return dp / (RMIN if mode else RMAX)


def pressures(t, y):
    return (chamber_pressure("LA", y[0], t), chamber_pressure("LV", y[1], t),
            chamber_pressure("RA", y[2], t), chamber_pressure("RV", y[3], t))


def valve_drops(t, y):
    pLA, pLV, pRA, pRV = pressures(t, y)
    return (pLA - pLV, pLV - y[4], pRA - pRV, pRV - y[6])  # MV, AV, TV, PV


def rhs(t, y, modes):
    pLA, pLV, pRA, pRV = pressures(t, y)
    dMV, dAV, dTV, dPV = pLA - pLV, pLV - y[4], pRA - pRV, pRV - y[6]
    qMV, qAV, qTV, qPV = (valve_flow(d, m) for d, m in zip((dMV, dAV, dTV, dPV), modes))
    pARs, pVENs, pARp, pVENp, qARs, qVENs, qARp, qVENp = y[4:12]
    v = VESSELS
    return [
        qVENp - qMV,
        qMV - qAV,
        qVENs - qTV,
        qTV - qPV,
        (qAV - qARs) / v["AR_SYS"]["C"],
        (qARs - qVENs) / v["VEN_SYS"]["C"],
        (qPV - qARp) / v["AR_PUL"]["C"],
        (qARp - qVENp) / v["VEN_PUL"]["C"],
        (pARs - pVENs - v["AR_SYS"]["R"] * qARs) / v["AR_SYS"]["L"],
        (pVENs - pRA - v["VEN_SYS"]["R"] * qVENs) / v["VEN_SYS"]["L"],
        (pARp - pVENp - v["AR_PUL"]["R"] * qARp) / v["AR_PUL"]["L"],
        (pVENp - pLA - v["VEN_PUL"]["R"] * qVENp) / v["VEN_PUL"]["L"],
    ]


def breakpoints():
    """Phase times within a beat where some activation changes its formula."""
    pts = {0.0, THB}
    for ch in CHAMBERS.values():
        for f in (ch["tC"], ch["tC"] + ch["TC"], ch["tC"] + ch["TC"] + ch["TR"]):
            pts.add(math.fmod(f * THB, THB))
    return sorted(pts)


def modes_at(t, y):
    return tuple(d > 0 for d in valve_drops(t, y))


def make_events(modes):
    events = []
    for k in range(4):
        def ev(t, y, _modes, k=k):
            return valve_drops(t, y)[k]
        ev.terminal = True
        # Leave the current mode only: an open valve closes when dp falls through 0,
        # a closed one opens when it rises through 0.
        ev.direction = -1 if modes[k] else 1
        events.append(ev)
    return events


def integrate_piece(t0, t1, y, grid, out):
    """Integrate from t0 to t1 restarting at every valve switch; append dense samples."""
    while t1 - t0 > 1e-15:
        modes = modes_at(t0, y)
        sol = solve_ivp(rhs, (t0, t1), y, method="DOP853", rtol=1e-12, atol=1e-12,
                        args=(modes,), events=make_events(modes), dense_output=True)
        if sol.status < 0:
            raise RuntimeError(sol.message)
        tend = sol.t[-1]
        if out is not None:
            for tg in grid:
                if t0 <= tg <= tend and (not out or tg > out[-1][0]):
                    out.append((tg, sol.sol(tg)))
        y = sol.y[:, -1]
        if sol.status == 1:  # an event: nudge past it so the new mode is seen
            tend_next = min(tend + 1e-13, t1)
            y = y + np.array(rhs(tend, y, modes)) * (tend_next - tend)
            tend = tend_next
        t0 = tend
    return y


def beat(start, y, grid=None, out=None):
    bps = breakpoints()
    for a, b in zip(bps[:-1], bps[1:]):
        y = integrate_piece(start + a, start + b, y, grid, out)
    return y


def periodic_state(max_beats=2000, tol=1e-11):
    y = np.array(Y0, dtype=float)
    scale = np.abs(y) + 1.0
    for n in range(max_beats):
        y_next = beat(n * THB, y)
        change = np.max(np.abs(y_next - y) / (np.abs(y) + 1.0))
        y = y_next
        if change < tol:
            return n + 1, y
    raise RuntimeError("no periodic state after %d beats (change %g)" % (max_beats, change))


def final_beat(n, y, step=0.0005):
    start = n * THB
    k = int(round(THB / step))
    grid = [start + j * step for j in range(k + 1)]
    out = []
    beat(start, y, grid, out)
    rows = []
    for tg, yg in out:
        pLA, pLV, pRA, pRV = pressures(tg, yg)
        modes = tuple(d > 0 for d in valve_drops(tg, yg))
        drops = valve_drops(tg, yg)
        q = [valve_flow(d, m) for d, m in zip(drops, modes)]
        rows.append([tg - start, *yg, pLA, pLV, pRA, pRV, *q])
    return np.array(rows)


COLUMNS = ["phase"] + NAMES + ["p_LA", "p_LV", "p_RA", "p_RV", "Q_MV", "Q_AV", "Q_TV", "Q_PV"]


def trapezoid_mean(t, x):
    return float(np.sum(0.5 * (x[1:] + x[:-1]) * np.diff(t)) / (t[-1] - t[0]))


def metrics(rows):
    c = {name: rows[:, i] for i, name in enumerate(COLUMNS)}
    m = {}
    for ch in ("LV", "RV", "LA", "RA"):
        V, p = c["V_" + ch], c["p_" + ch]
        m[ch + "EDV"], m[ch + "ESV"] = float(V.max()), float(V.min())
        m[ch + "SV"] = m[ch + "EDV"] - m[ch + "ESV"]
        m[ch + "EF"] = 100.0 * m[ch + "SV"] / m[ch + "EDV"]
        m[ch + "SP"], m[ch + "DP"] = float(p.max()), float(p.min())
    for node, key in (("AO", "p_AR_SYS"), ("PA", "p_AR_PUL"), ("VEN_SYS", "p_VEN_SYS"),
                      ("VEN_PUL", "p_VEN_PUL")):
        p = c[key]
        m[node + "SP"], m[node + "DP"] = float(p.max()), float(p.min())
        m["m" + node + "P"] = trapezoid_mean(c["phase"], p)
    m["CO"] = m["LVSV"] * 60.0 / THB / 1000.0
    v = VESSELS
    m["total_volume"] = float(sum(rows[0, 1:5]) + v["AR_SYS"]["C"] * rows[0, 5]
                              + v["VEN_SYS"]["C"] * rows[0, 6] + v["AR_PUL"]["C"] * rows[0, 7]
                              + v["VEN_PUL"]["C"] * rows[0, 8])
    return m


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--out", default=os.path.dirname(os.path.abspath(__file__)))
    args = ap.parse_args()
    t0 = time.time()
    n, y = periodic_state()
    rows = final_beat(n, y)
    m = metrics(rows)
    m["beats"] = n
    m["seconds"] = time.time() - t0
    with open(os.path.join(args.out, "regazzoni2022_reference.csv"), "w") as f:
        f.write(",".join(COLUMNS) + "\n")
        for r in rows:
            f.write(",".join("%.12g" % x for x in r) + "\n")
    with open(os.path.join(args.out, "regazzoni2022_reference.json"), "w") as f:
        json.dump(m, f, indent=1, sort_keys=True)
    json.dump(m, sys.stdout, indent=1, sort_keys=True)
    print()


if __name__ == "__main__":
    main()
