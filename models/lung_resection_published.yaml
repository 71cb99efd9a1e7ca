# The lung-resection sweeps of the paper as its PUBLISHED CODE runs them (repository
# ShitingHuang-1/closed_circuit), on the published-code variant of the circuit,
# models/heart_lung_published.yaml (read its header for how it differs from the drawn
# models/heart_lung.yaml).
#
#   circuitc run models/lung_resection_published.yaml --cycles 9   # --cycles 9: see below
#
# Protocol of the published sweeps (docs/model.md, "Differences from the published code",
# 4-6), set below for every study and for the baseline the percent changes are taken against:
#   - E(t) tabulated every 0.0001 s, read at the nearest point   (Estep)
#   - 9 cycles of 0.8 s from the initial state, metrics from the one starting at 6.4 s
#     (Ncycles; the circuit's own default is 11, the cycle at 8.0 s of the baseline run)
#   - that cycle sampled every 0.0001 s                           (Ostep)
# and the published sweep points:
#   - afterload: alpha = n/N with N = 100 equal pulmonary segments, n = 0, 5, ..., 45
#     (the paper's "50 %" is alpha = 0.45); alpha is the circuit's global, which sets
#     Za_pul/(1 - alpha), R_pul/(1 - alpha), C_pul (1 - alpha)
#   - contractility: RV.Emax x (1 - i/100), i = 0..49 (the paper's "50 %" is 49 %)
#
# The baseline of this file is therefore the 0.0001 s, 9-cycle run, not the circuit's own
# 0.01 s, 11-cycle baseline; both match the paper's baseline Table within 1 %.
#
# Every point must run 9 cycles from the circuit's initial state, as the published code does.
# `circuitc run` currently warm-starts sweep points from the baseline's final state unless
# `--cycles N` is given on the command line (the circuit's own `cycles:` does not stop it),
# so run this file as
#   circuitc run models/lung_resection_published.yaml --cycles 9
# Without --cycles the afterload points start from the baseline's pulmonary pressure in a
# smaller compliance, i.e. with less blood, and run 18 cycles: at alpha = 0.45 RVSV then
# changes by -7.0 % instead of the published -4.1 %, RVEDV by +6.1 % instead of +9.15 %.
name: lung_resection_published
circuit: heart_lung_published.yaml

set:
  Estep: 0.0001 s
  Ostep: 0.0001 s
  Ncycles: 9

studies:
  afterload:
    description: Afterload increase by resection of n of N = 100 pulmonary segments, alpha = n/N = 0 to 0.45 (published sweep)
    sweep: {alpha: {from: 0, to: 0.45, step: 0.05}}

  contractility:
    description: RV contractility loss, Emax_RV x (1 - i/100) for i = 0..49 (published sweep)
    sweep: {RV.Emax: {from: 100 %, to: 51 %, step: -1 %, relative: true}}
