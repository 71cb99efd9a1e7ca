# The heart/lung circuit of the lung-resection paper as the paper's PUBLISHED CODE computes it
# (repository ShitingHuang-1/closed_circuit, scipy LSODA), not as its text draws it. Every
# difference from models/heart_lung.yaml is one listed in docs/model.md, "Differences from
# the published code":
#
#   1. In the equations of motion the pulmonary Windkessel's inlet pressure is
#      P_c,pul + Za_pul * q_TV (the TRICUSPID flow, not the pulmonary-valve flow). The pulmonary
#      RCR is therefore built from primitives: a flow-controlled pressure source pa_tv -> pc
#      (gain Za_pul, control TV), a compliance C_pul at pc, a resistor R_pul from pc to la. The
#      systemic one stays an rcr. The code's post-processing, which produced the published
#      PASP/PADP, uses q_PV: node pa is that read-out (a probe that carries no flow), so the
#      metrics PASP, PADP, mPAP are the published ones. (`resect` transforms act on an rcr, so
#      this variant's resection is the closed form on the globals Za_pul, R_pul, C_pul, all
#      three set by the one global alpha.)
#   2. Valve opening/closing rates are 1/10 of the table (Kvo, Kvc / 10).
#   3. MV leff = 1.9 cm (not 1.25). The code takes 1 mmHg = 1333 dyn/cm^2 (here 1333.22):
#      rho is scaled by 1333.22/1333 so that B = rho/(2A^2) and L = rho leff/A come out in
#      mmHg exactly as the code's CGS-to-mmHg division by 1333 gives them (0.017 %).
#   4. E(t) is read from a table at 0.01 s, nearest point (table_step).
#   5. Metrics from the cycle starting at 8.0 s (cycle 11 of 0.8 s), sampled every 0.01 s.
#
#   la -MV-> lv -AV-> ao =systemic RCR=> ra -TV-> rv -PV-> pa_tv -[Za_pul*q_TV]-> pc -R_pul-> la
#                                                                  pc -C_pul-> ground
#   read-out only (no flow):                                  pa -[Za_pul*q_PV]-> pc
#
# The resection and contractility sweeps of the published code tabulate E(t) at 0.0001 s and
# read the cycle starting at 6.4 s sampled every 0.0001 s: run them with
#   circuitc run models/heart_lung_published.yaml --set Ncycles=9 --set "Estep=0.0001 s" --set "Ostep=0.0001 s"
# (Ncycles, Estep and Ostep are globals because --set reaches parameters, not `simulation:`
# settings), and alpha = n/N of the pulmonary segments removed (the published code: n = 45 of
# N = 100) as --set alpha=0.45, which gives Za_pul/(1-alpha), R_pul/(1-alpha), C_pul*(1-alpha);
# or a contractility loss as --set "RV.Emax=0.8*(1-0.49)". models/lung_resection_published.yaml
# runs both published sweeps with these settings.
# Units: mmHg, ml, s unless written.
name: heart_lung_published
description: Closed-loop heart and lungs as the paper's published code computes them (q_TV in the pulmonary inlet pressure, valve rates / 10, MV leff 1.9 cm, tabulated E(t))

parameters:
  T: 0.8 s                            # cardiac period (75 beats per minute)
  rho: 1.06 g/cm^3 * 1333.22/1333     # blood density; x 1333.22/1333: the code's 1 mmHg = 1333 dyn/cm^2
  Estep: 0.01 s                       # E(t) table step of the published baseline run
  Ostep: 0.01 s                       # metric sampling step of the published baseline run
  Ncycles: 11                         # cycles run from the initial state (metrics from the last)
  alpha: 0                            # resected fraction n/N of the pulmonary bed (docs/model.md, study 5)
  Za_pul: 0.01995/(1 - alpha)         # pulmonary Windkessel (mmHg s/ml, mmHg s/ml, ml/mmHg):
  R_pul: 0.1237/(1 - alpha)           #   globals, so that a sweep of alpha sets all three
  C_pul: 3.6258*(1 - alpha)           #   (closed form of n of N equal parallel segments removed)

nodes: [la, lv, ao, ra, rv, pa_tv, pc, pa]

elements:
  LA: {kind: chamber, node: la, Emax: 0.17 mmHg/ml, Emin: 0.08 mmHg/ml, V0: 3 ml,
       tau1: 0.110*T, tau2: 0.180*T, m1: 1.32, m2: 13.1, Td: 0.85*T, table_step: Estep,
       init: {V: 27 ml}}
  LV: {kind: chamber, node: lv, Emax: 3 mmHg/ml, Emin: 0.08 mmHg/ml, V0: 10 ml,
       tau1: 0.269*T, tau2: 0.452*T, m1: 1.32, m2: 27.4, Td: 0, table_step: Estep,
       init: {V: 135 ml}}
  RA: {kind: chamber, node: ra, Emax: 0.15 mmHg/ml, Emin: 0.04 mmHg/ml, V0: 3 ml,
       tau1: 0.110*T, tau2: 0.180*T, m1: 1.32, m2: 13.1, Td: 0.85*T, table_step: Estep,
       init: {V: 40 ml}}
  RV: {kind: chamber, node: rv, Emax: 0.8 mmHg/ml, Emin: 0.04 mmHg/ml, V0: 10 ml,
       tau1: 0.269*T, tau2: 0.452*T, m1: 1.32, m2: 27.4, Td: 0, table_step: Estep,
       init: {V: 180 ml}}

  # Valve rates: the table's values / 10 (docs/model.md, difference 2); MV leff 1.9 cm (difference 3).
  MV: {kind: valve, from: la, to: lv, leff: 1.9 cm, Aann: 5 cm^2, Kvo: 399.9/10, Kvc: 533.3/10,
       rho: rho, init: {q: 10 ml/s, xi: 0.5}}
  AV: {kind: valve, from: lv, to: ao, leff: 2.2 cm, Aann: 5 cm^2, Kvo: 159.9/10, Kvc: 199.9/10,
       rho: rho, init: {q: 150 ml/s, xi: 0.01}}
  TV: {kind: valve, from: ra, to: rv, leff: 2 cm, Aann: 6 cm^2, Kvo: 399.9/10, Kvc: 533.3/10,
       rho: rho, init: {q: 150 ml/s, xi: 0.01}}
  PV: {kind: valve, from: rv, to: pa_tv, leff: 1.9 cm, Aann: 2.8 cm^2, Kvo: 266.6/10, Kvc: 266.6/10,
       rho: rho, init: {q: 10 ml/s, xi: 0.5}}

  systemic: {kind: rcr, from: ao, to: ra, Za: 0.0776, R: 1.1032, C: 0.8131, init: {Pc: 5 mmHg}}

  # Pulmonary Windkessel from primitives, with the published code's tricuspid-flow coupling in
  # the equations of motion: P_pa_tv - P_c,pul = Za_pul * q_TV (docs/model.md, difference 1). The
  # pulmonary valve discharges into pa_tv.
  pulmonary_Za: {kind: flow_controlled_pressure, from: pa_tv, to: pc, gain: Za_pul, control: TV}
  pulmonary_C:  {kind: compliance, node: pc, C: C_pul, init: {P: 5 mmHg}}
  pulmonary_R:  {kind: resistor, from: pc, to: la, R: R_pul}
  # The published post-processing computes the pulmonary artery pressure it reports (PASP, PADP)
  # with the pulmonary-valve flow, P_pa = P_c,pul + Za_pul * q_PV (docs/model.md, difference 1:
  # the post-processing uses q_PV). Node pa is that read-out: an ideal probe. circuitc refuses a
  # node with one element, so pa is closed by a zero flow source (an open circuit): the probe
  # branch then carries no flow and the dynamics are those of the published equations.
  PA_readout:   {kind: flow_controlled_pressure, from: pa, to: pc, gain: Za_pul, control: PV}
  PA_open:      {kind: flow_source, from: pa, to: ground, Q: 0 ml/s}

simulation:
  period: T
  cycles: Ncycles       # 11: the published code reads the cycle starting at 8.0 s = 10 T
  output_step: Ostep    # ... sampled every 0.01 s
  rtol: 1e-6
  atol: 1e-8

# The right ventricle ejects into pa_tv, but the reported pulmonary artery is the read-out
# probe pa: declared, since inference would take the node the ventricle ejects into.
roles:
  left_ventricle: LV
  right_ventricle: RV
  left_atrium: LA
  right_atrium: RA
  systemic_artery: ao
  pulmonary_artery: pa

metrics:
  pressures: [pa, ao]
  cardiac_output: LV
