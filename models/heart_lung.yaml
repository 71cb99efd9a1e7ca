# The heart/lung circuit of the lung-resection paper (see docs/model.md), drawn as the paper's
# text describes it: four elastance chambers, four Mynard valves, two RCR Windkessels.
#
#   la -MV-> lv -AV-> ao =systemic RCR=> ra -TV-> rv -PV-> pa =pulmonary RCR=> la
#
# Units: mmHg, ml, s unless written. Parameters from the paper's tables.
name: heart_lung
description: Closed-loop heart and lungs, paper text parameters (Mynard 2012 chambers and valves)

parameters:
  T: 0.8 s            # cardiac period (75 beats per minute)
  rho: 1.06 g/cm^3    # blood density

nodes: [la, lv, ao, ra, rv, pa]

elements:
  LA: {kind: chamber, node: la, Emax: 0.17 mmHg/ml, Emin: 0.08 mmHg/ml, V0: 3 ml,
       tau1: 0.110*T, tau2: 0.180*T, m1: 1.32, m2: 13.1, Td: 0.85*T, init: {V: 27 ml}}
  LV: {kind: chamber, node: lv, Emax: 3 mmHg/ml, Emin: 0.08 mmHg/ml, V0: 10 ml,
       tau1: 0.269*T, tau2: 0.452*T, m1: 1.32, m2: 27.4, Td: 0, init: {V: 135 ml}}
  RA: {kind: chamber, node: ra, Emax: 0.15 mmHg/ml, Emin: 0.04 mmHg/ml, V0: 3 ml,
       tau1: 0.110*T, tau2: 0.180*T, m1: 1.32, m2: 13.1, Td: 0.85*T, init: {V: 40 ml}}
  RV: {kind: chamber, node: rv, Emax: 0.8 mmHg/ml, Emin: 0.04 mmHg/ml, V0: 10 ml,
       tau1: 0.269*T, tau2: 0.452*T, m1: 1.32, m2: 27.4, Td: 0, init: {V: 180 ml}}

  MV: {kind: valve, from: la, to: lv, leff: 1.25 cm, Aann: 5 cm^2, Kvo: 399.9, Kvc: 533.3,
       rho: rho, init: {q: 10 ml/s, xi: 0.5}}
  AV: {kind: valve, from: lv, to: ao, leff: 2.2 cm, Aann: 5 cm^2, Kvo: 159.9, Kvc: 199.9,
       rho: rho, init: {q: 150 ml/s, xi: 0.01}}
  TV: {kind: valve, from: ra, to: rv, leff: 2 cm, Aann: 6 cm^2, Kvo: 399.9, Kvc: 533.3,
       rho: rho, init: {q: 150 ml/s, xi: 0.01}}
  PV: {kind: valve, from: rv, to: pa, leff: 1.9 cm, Aann: 2.8 cm^2, Kvo: 266.6, Kvc: 266.6,
       rho: rho, init: {q: 10 ml/s, xi: 0.5}}

  systemic:  {kind: rcr, from: ao, to: ra, Za: 0.0776, R: 1.1032, C: 0.8131, init: {Pc: 5 mmHg}}
  pulmonary: {kind: rcr, from: pa, to: la, Za: 0.01995, R: 0.1237, C: 3.6258, init: {Pc: 5 mmHg}}

simulation:
  period: T
  rtol: 1e-6         # no atol: each state gets rtol times its element's scale (docs/model.md)
  steady_tol: 1e-5
  max_cycles: 200
  output_step: 0.0005 s

metrics:
  pressures: [pa, ao]
  cardiac_output: LV
