# The closed-loop heart with coronary circulation of svZeroDSolver's test case
# closedLoopHeart_withCoronaries (SimVascular/svZeroDSolver, tests/cases/closedLoopHeart_withCoronaries.json;
# blocks ClosedLoopHeartAndPulmonary, src/model/ClosedLoopHeartPulmonary.cpp, and
# ClosedLoopCoronaryLeft / Right, src/model/ClosedLoopCoronaryBC.h; after Sankaran et al. 2012,
# Ann Biomed Eng 40:2228, and Menon et al. 2023): four chambers with inertial valves, a pulmonary
# RC compartment, an aortic root capacitance feeding four vessels (R, L): the aorta and an aortic
# branch into systemic RCRs, and the left and right coronary arteries into coronary trees whose
# intramyocardial compliance is squeezed by the ventricles. All four return to the right atrium.
#
#   ra -TV-> rv -PV-> pul =Rpd=> la -MV-> lv -AV-> ao
#   ao =R,L=> sys -RCR-> ra      ao =R,L=> br -RCR-> ra
#   ao =R,L=> lca -Ra-> lca_a (Ca) -Ram-> lca_im (Cim against iml P_LV) -Rv-> ra
#   ao =R,L=> rca -Ra-> rca_a (Ca) -Ram-> rca_im (Cim against imr P_RV) -Rv-> ra
#
# Atria: P = AA Emax (V - Vaso) + (1 - AA) Kxp (exp(Kxv (V - Vaso)) - 1), AA the wrapping cosine
# (one bump of Tsa T ending at T / tpwave). Ventricles: P = E_s F(t) (V - V_u), F the block's
# 25-mode Fourier series (written out in both ventricles' `a`). Valves: L dQ/dt = P_up - P_down - R Q while open, Q held at 0 while
# closed. Coronaries: Ca dP_a/dt = Q_in - (P_a - P_im,node)/Ram; Cim d(P_im,node - P_im)/dt =
# (P_a - P_im,node)/Ram - (P_im,node - P_RA)/Rv; P_im = iml P_LV (left), imr P_RV (right).
# This is the volume-conserving form: the left atrium fills with the pulmonary venous
# flow (svZeroDSolver's block fills it with the right ventricle's outflow; README.md).
# Units: mmHg, ml, s. Parameters: README.md in this directory.
name: coronary_closed_loop
description: svZeroDSolver's closed-loop heart with left and right coronary trees (closedLoopHeart_withCoronaries; Sankaran 2012), volume-conserving form

parameters:
  T: 1.0169 s
  Tsa: 0.40742          # atrial systole, fraction of the beat
  tpwave: 8.976868      # the atrial bump ends at T / tpwave
  w: 2*pi/T            # the Fourier series' base frequency
  iml: 0.509365         # left intramyocardial pressure / P_LV
  imr: 0.806369         # right intramyocardial pressure / P_RV


nodes: [ra, rv, pul, la, lv, ao, ao_mid, sys, br_mid, br, lca_mid, lca, lca_a, lca_im, lca_pim, rca_mid, rca, rca_a, rca_im, rca_pim]

elements:
  RA: {kind: chamber_cosine, node: ra, Emax: 0.208858 mmHg/ml, Emin: 0, V0: 4.848742 ml, A: 9.22244 mmHg, B: 0.004837 /ml,
       contract_start: T/tpwave - Tsa*T, contract_duration: Tsa*T/2, relax_start: T/tpwave - Tsa*T/2, relax_duration: Tsa*T/2,
       init: {V: 38.43 ml}}
  RV:
    kind: chamber_waveform
    node: rv
    Emax: 2.125279 mmHg/ml     # Erv_s
    Emin: 0
    V0: 9.424629 ml            # Vrv_u
    init: {V: 96.07 ml}
    a: >-
      0.283748803 + 0.031830626*cos(w*t) + 0.374299825*sin(w*t) - 0.209472400*cos(2*w*t)
      + 0.018127770*sin(2*w*t) + 0.020520047*cos(3*w*t) - 0.073971113*sin(3*w*t)
      + 0.008316883*cos(4*w*t) + 0.047249597*sin(4*w*t) - 0.041677660*cos(5*w*t)
      - 0.003212163*sin(5*w*t) + 0.000867323*cos(6*w*t) - 0.019441411*sin(6*w*t)
      - 0.001675379*cos(7*w*t) + 0.005565534*sin(7*w*t) - 0.011252277*cos(8*w*t)
      - 0.003401432*sin(8*w*t) - 0.000414677*cos(9*w*t) - 0.008376795*sin(9*w*t)
      + 0.000253749*cos(10*w*t) + 0.000071880*sin(10*w*t) - 0.002584966*cos(11*w*t)
      - 0.001566861*sin(11*w*t) + 0.000584752*cos(12*w*t) - 0.003143555*sin(12*w*t)
      + 0.000028502*cos(13*w*t) + 0.000024787*sin(13*w*t) + 0.000022961*cos(14*w*t)
      + 0.000007476*sin(14*w*t) + 0.000018735*cos(15*w*t) + 0.000001281*sin(15*w*t)
      + 0.000015573*cos(16*w*t) - 0.000001781*sin(16*w*t) + 0.000013133*cos(17*w*t)
      - 0.000003494*sin(17*w*t) + 0.000011199*cos(18*w*t) - 0.000004507*sin(18*w*t)
      + 0.000009634*cos(19*w*t) - 0.000005117*sin(19*w*t) + 0.000008343*cos(20*w*t)
      - 0.000005481*sin(20*w*t) + 0.000007265*cos(21*w*t) - 0.000005687*sin(21*w*t)
      + 0.000006354*cos(22*w*t) - 0.000005789*sin(22*w*t) + 0.000005575*cos(23*w*t)
      - 0.000005821*sin(23*w*t) + 0.000004903*cos(24*w*t) - 0.000005805*sin(24*w*t)
  LA: {kind: chamber_cosine, node: la, Emax: 0.303119 mmHg/ml, Emin: 0, V0: 9.355754 ml, A: 9.194992 mmHg, B: 0.008067 /ml,
       contract_start: T/tpwave - Tsa*T, contract_duration: Tsa*T/2, relax_start: T/tpwave - Tsa*T/2, relax_duration: Tsa*T/2,
       init: {V: 38.43 ml}}
  LV:
    kind: chamber_waveform
    node: lv
    Emax: 3.125202 mmHg/ml     # Elv_s
    Emin: 0
    V0: 5.606007 ml            # Vlv_u
    init: {V: 96.07 ml}
    a: >-
      0.283748803 + 0.031830626*cos(w*t) + 0.374299825*sin(w*t) - 0.209472400*cos(2*w*t)
      + 0.018127770*sin(2*w*t) + 0.020520047*cos(3*w*t) - 0.073971113*sin(3*w*t)
      + 0.008316883*cos(4*w*t) + 0.047249597*sin(4*w*t) - 0.041677660*cos(5*w*t)
      - 0.003212163*sin(5*w*t) + 0.000867323*cos(6*w*t) - 0.019441411*sin(6*w*t)
      - 0.001675379*cos(7*w*t) + 0.005565534*sin(7*w*t) - 0.011252277*cos(8*w*t)
      - 0.003401432*sin(8*w*t) - 0.000414677*cos(9*w*t) - 0.008376795*sin(9*w*t)
      + 0.000253749*cos(10*w*t) + 0.000071880*sin(10*w*t) - 0.002584966*cos(11*w*t)
      - 0.001566861*sin(11*w*t) + 0.000584752*cos(12*w*t) - 0.003143555*sin(12*w*t)
      + 0.000028502*cos(13*w*t) + 0.000024787*sin(13*w*t) + 0.000022961*cos(14*w*t)
      + 0.000007476*sin(14*w*t) + 0.000018735*cos(15*w*t) + 0.000001281*sin(15*w*t)
      + 0.000015573*cos(16*w*t) - 0.000001781*sin(16*w*t) + 0.000013133*cos(17*w*t)
      - 0.000003494*sin(17*w*t) + 0.000011199*cos(18*w*t) - 0.000004507*sin(18*w*t)
      + 0.000009634*cos(19*w*t) - 0.000005117*sin(19*w*t) + 0.000008343*cos(20*w*t)
      - 0.000005481*sin(20*w*t) + 0.000007265*cos(21*w*t) - 0.000005687*sin(21*w*t)
      + 0.000006354*cos(22*w*t) - 0.000005789*sin(22*w*t) + 0.000005575*cos(23*w*t)
      - 0.000005821*sin(23*w*t) + 0.000004903*cos(24*w*t) - 0.000005805*sin(24*w*t)

  TV: {kind: inertial_valve, from: ra, to: rv, L: 0.000217032 mmHg*s^2/ml, R: 0.007887459 mmHg*s/ml}
  PV: {kind: inertial_valve, from: rv, to: pul, L: 0.000186865 mmHg*s^2/ml, R: 0.035061704 mmHg*s/ml}
  MV: {kind: inertial_valve, from: la, to: lv, L: 0.000351787 mmHg*s^2/ml, R: 0.005310825 mmHg*s/ml}
  AV: {kind: inertial_valve, from: lv, to: ao, L: 0.000110776 mmHg*s^2/ml, R: 0.034320234 mmHg*s/ml}

  C_pul: {kind: compliance, node: pul, C: 1.090989 ml/mmHg, init: {P: 8 mmHg}}
  R_pul: {kind: resistor, from: pul, to: la, R: 0.098865401 mmHg*s/ml}
  C_ao: {kind: compliance, node: ao, C: 0.556854 ml/mmHg}
  R_ao: {kind: resistor, from: ao, to: ao_mid, R: 0.003348073 mmHg*s/ml}
  L_ao: {kind: inertance, from: ao_mid, to: sys, L: 0.00393748 mmHg*s^2/ml}
  systemic: {kind: rcr, from: sys, to: ra, Za: 0.134156617 mmHg*s/ml, R: 1.356472458 mmHg*s/ml, C: 0.238401833 ml/mmHg}

  # The aortic branch (branch1_seg0) and its RCR (RCR_aorta_br).
  R_br: {kind: resistor, from: ao, to: br_mid, R: 0.083363604 mmHg*s/ml}
  L_br: {kind: inertance, from: br_mid, to: br, L: 0.00393748 mmHg*s^2/ml}
  systemic_br: {kind: rcr, from: br, to: ra, Za: 0.591224815 mmHg*s/ml, R: 5.977939798 mmHg*s/ml, C: 0.054096527 ml/mmHg}

  # The left coronary artery (branch2_seg0) and its tree (LCA, ClosedLoopCoronaryLeft).
  R_lca: {kind: resistor, from: ao, to: lca_mid, R: 4.391852671 mmHg*s/ml}
  L_lca: {kind: inertance, from: lca_mid, to: lca, L: 0.007499963 mmHg*s^2/ml}
  LCA_Ra: {kind: resistor, from: lca, to: lca_a, R: 9.307638231 mmHg*s/ml}
  LCA_Ca: {kind: compliance, node: lca_a, C: 0.000552427 ml/mmHg}
  LCA_Ram: {kind: resistor, from: lca_a, to: lca_im, R: 15.124912126 mmHg*s/ml}
  LCA_Cim: {kind: two_terminal_compliance, from: lca_im, to: lca_pim, C: 0.003737025 ml/mmHg}
  LCA_Pim: {kind: pressure_controlled_pressure, from: lca_pim, to: ground, sense_from: lv, sense_to: ground, gain: iml}
  LCA_Rv: {kind: resistor, from: lca_im, to: ra, R: 33.270958757 mmHg*s/ml}

  # The right coronary artery (branch3_seg0) and its tree (RCA, ClosedLoopCoronaryRight).
  R_rca: {kind: resistor, from: ao, to: rca_mid, R: 2.260479672 mmHg*s/ml}
  L_rca: {kind: inertance, from: rca_mid, to: rca, L: 0.007499963 mmHg*s^2/ml}
  RCA_Ra: {kind: resistor, from: rca, to: rca_a, R: 5.757416349 mmHg*s/ml}
  RCA_Ca: {kind: compliance, node: rca_a, C: 0.001055957 ml/mmHg}
  RCA_Ram: {kind: resistor, from: rca_a, to: rca_im, R: 9.355801566 mmHg*s/ml}
  RCA_Cim: {kind: two_terminal_compliance, from: rca_im, to: rca_pim, C: 0.003463134 ml/mmHg}
  RCA_Pim: {kind: pressure_controlled_pressure, from: rca_pim, to: ground, sense_from: rv, sense_to: ground, gain: imr}
  RCA_Rv: {kind: resistor, from: rca_im, to: ra, R: 20.580381989 mmHg*s/ml}

simulation: {period: T, rtol: 1e-9, atol: 1e-10, steady_tol: 1e-9}
metrics: {pressures: [ao, pul], cardiac_output: LV, flows: [AV, PV, L_ao, L_br, L_lca, L_rca]}
roles: {left_ventricle: LV, right_ventricle: RV, left_atrium: LA, right_atrium: RA, systemic_artery: ao, pulmonary_artery: pul}
