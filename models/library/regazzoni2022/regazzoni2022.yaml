# Regazzoni et al. 2022 (J Comput Phys 457:111083), the 0D closed-loop circulation on its own:
# four chambers with piecewise-cosine activated linear elastance, four ideal-diode valves
# (Rmin open, Rmax closed), and RLC systemic and pulmonary arteries and veins.
#
#   la -MV-> lv -AV-> ar_sys =R,L=> ven_sys =R,L=> ra -TV-> rv -PV-> ar_pul =R,L=> ven_pul =R,L=> la
#
# Each compartment is a compliance C at its node (its pressure is a state) and a series R, L to the
# next one (its flow is a state): L dQ/dt = P_up - P_down - R Q. Chambers: P = (EB + EA a(t)) (V - V0),
# here Emin = EB and Emax = EA + EB. Activation times are fractions of the beat (T = 0.8 s, 75 bpm).
# Units: mmHg, ml, s. Parameters and initial state: see README.md in this directory.
name: regazzoni2022
description: Regazzoni 2022 closed-loop circulation (cosine-activated chambers, piecewise valves, RLC arteries and veins)

parameters:
  T: 0.8 s
  Rmin: 0.0075 mmHg*s/ml      # open valve
  Rmax: 75006.2 mmHg*s/ml     # closed valve

nodes: [la, lv, ra, rv, ar_sys, sys_mid, ven_sys, ven_sys_mid, ar_pul, pul_mid, ven_pul, ven_pul_mid]

elements:
  LA: {kind: chamber_cosine, node: la, Emax: 0.07 + 0.09, Emin: 0.09, V0: 4 ml,
       contract_start: 0.80*T, contract_duration: 0.17*T, relax_start: 0.97*T, relax_duration: 0.17*T,
       init: {V: 65 ml}}
  LV: {kind: chamber_cosine, node: lv, Emax: 2.75 + 0.08, Emin: 0.08, V0: 5 ml,
       contract_start: 0, contract_duration: 0.34*T, relax_start: 0.34*T, relax_duration: 0.17*T,
       init: {V: 120 ml}}
  RA: {kind: chamber_cosine, node: ra, Emax: 0.06 + 0.07, Emin: 0.07, V0: 4 ml,
       contract_start: 0.80*T, contract_duration: 0.17*T, relax_start: 0.97*T, relax_duration: 0.17*T,
       init: {V: 65 ml}}
  RV: {kind: chamber_cosine, node: rv, Emax: 0.55 + 0.05, Emin: 0.05, V0: 10 ml,
       contract_start: 0, contract_duration: 0.34*T, relax_start: 0.34*T, relax_duration: 0.17*T,
       init: {V: 145 ml}}

  MV: {kind: piecewise_valve, from: la, to: lv, Rmin: Rmin, Rmax: Rmax}
  AV: {kind: piecewise_valve, from: lv, to: ar_sys, Rmin: Rmin, Rmax: Rmax}
  TV: {kind: piecewise_valve, from: ra, to: rv, Rmin: Rmin, Rmax: Rmax}
  PV: {kind: piecewise_valve, from: rv, to: ar_pul, Rmin: Rmin, Rmax: Rmax}

  C_AR_SYS: {kind: compliance, node: ar_sys, C: 1.2, init: {P: 80 mmHg}}
  R_AR_SYS: {kind: resistor, from: ar_sys, to: sys_mid, R: 0.8}
  L_AR_SYS: {kind: inertance, from: sys_mid, to: ven_sys, L: 5e-3}
  C_VEN_SYS: {kind: compliance, node: ven_sys, C: 60, init: {P: 30 mmHg}}
  R_VEN_SYS: {kind: resistor, from: ven_sys, to: ven_sys_mid, R: 0.26}
  L_VEN_SYS: {kind: inertance, from: ven_sys_mid, to: ra, L: 5e-4}

  C_AR_PUL: {kind: compliance, node: ar_pul, C: 10, init: {P: 35 mmHg}}
  R_AR_PUL: {kind: resistor, from: ar_pul, to: pul_mid, R: 0.1625}
  L_AR_PUL: {kind: inertance, from: pul_mid, to: ven_pul, L: 5e-4}
  C_VEN_PUL: {kind: compliance, node: ven_pul, C: 16, init: {P: 24 mmHg}}
  R_VEN_PUL: {kind: resistor, from: ven_pul, to: ven_pul_mid, R: 0.1625}
  L_VEN_PUL: {kind: inertance, from: ven_pul_mid, to: la, L: 5e-4}

simulation:
  period: T
  rtol: 1e-8
  atol: 1e-8
  steady_tol: 1e-7
  max_cycles: 400
  output_step: 0.5 ms

roles:
  left_ventricle: LV
  right_ventricle: RV
  left_atrium: LA
  right_atrium: RA
  systemic_artery: ar_sys
  pulmonary_artery: ar_pul

metrics:
  pressures: [ar_sys, ven_sys, ar_pul, ven_pul]
  cardiac_output: LV
  flows: [MV, AV, TV, PV, L_AR_SYS, L_VEN_SYS, L_AR_PUL, L_VEN_PUL]
