# The lung-resection study of the paper, run on the drawn heart/lung circuit.
#
#   circuitc run models/lung_resection.yaml            # tables on stdout
#   circuitc run models/lung_resection.yaml --json     # one JSON document
#   circuitc run models/lung_resection.yaml --out out  # results.json, one CSV per study, waveforms
#
# The batch studies (search, local, sobol: docs/model.md, studies 2-4) run only when selected:
#
#   circuitc run models/lung_resection.yaml --study local                 # 6 simulations
#   circuitc run models/lung_resection.yaml --study sobol --samples 64    # quick: 64 x 7 runs
#   circuitc run models/lung_resection.yaml --study sobol --out out       # the paper's 3,670,016 runs
#   circuitc run models/lung_resection.yaml --study sobol --shard 3/16 --out shard-3   # a cluster slice
#   circuitc merge out/sobol shard-*/sobol && circuitc run ... --study sobol --out out --resume
#
# Their results go to OUT/<study>/: every sample in chunks/*.parquet (pandas:
# pd.read_parquet("out/sobol/chunks")), summaries in CSV and JSON.
#
# Two mechanisms of right-heart dysfunction after resection (docs/model.md, studies 5 and 6):
# afterload increase (part of the pulmonary vascular bed removed) and RV contractility loss,
# alone and together, and which combination explains what clinical cohorts observed.
name: lung_resection
circuit: heart_lung.yaml

studies:
  afterload:
    description: Afterload increase by resection of a fraction alpha of 20 equal pulmonary segments
    transforms: [{resect: pulmonary, segments: 20}]
    sweep: {pulmonary.alpha: {from: 0, to: 0.5, step: 0.05}}

  anatomical:
    description: Anatomical resections over the 19 bronchopulmonary segments (right 3+2+5, left 5+4)
    transforms: [{resect: pulmonary}]
    scenarios:
      right_upper_lobectomy: {pulmonary.resection: right_upper_lobectomy}
      right_middle_lobectomy: {pulmonary.resection: right_middle_lobectomy}
      right_lower_lobectomy: {pulmonary.resection: right_lower_lobectomy}
      left_upper_lobectomy: {pulmonary.resection: left_upper_lobectomy}
      left_lower_lobectomy: {pulmonary.resection: left_lower_lobectomy}
      right_lower_bilobectomy: {pulmonary.resection: right_lower_bilobectomy}
      left_pneumonectomy: {pulmonary.resection: left_pneumonectomy}
      right_pneumonectomy: {pulmonary.resection: right_pneumonectomy}

  contractility:
    description: RV contractility loss, Emax_RV from 100 % to 50 % of 0.8 mmHg/ml in 1 % steps
    sweep: {RV.Emax: {from: 100 %, to: 50 %, step: -1 %, relative: true}}

  combined:
    description: Both mechanisms together
    transforms: [{resect: pulmonary, segments: 20}]
    grid:
      pulmonary.alpha: {from: 0, to: 0.5, step: 0.05}
      RV.Emax: {from: 100 %, to: 50 %, step: -5 %, relative: true}

  attribution:
    description: >-
      Which resected fraction and RV contractility best explain each cohort's observed
      post-operative percent changes (the paper's Tables of clinical studies). Indexed
      volumes (RVEDVI, ...) change by the same percentage as the volumes. The tables give
      no spreads, so every observation gets sd = 5 percentage points (an assumption).
    attribution:
      grid: combined
      default_sd: 5
      cohorts:
        reed_1992_lobectomy:   {description: "Reed 1992, 15 lobectomies", RVEDV: 12.7, RVEF: -8.9, mPAP: 10.0, PASP: 9.7, PADP: 23.1}
        reed_1993_mixed:       {description: "Reed 1993, 10 lobectomies and pneumonectomies", RVESV: 37.3, RVSV: 15.8, RVEF: -7.1, mPAP: 15.8, PASP: 6.9}
        kowalewski_1999_lobectomy: {description: "Kowalewski 1999, 9 lobectomies", RVEDV: 3.4, RVESV: 5.5, RVSV: 1.0, RVEF: -4.3}
        kowalewski_1999_pneumonectomy: {description: "Kowalewski 1999, 22 pneumonectomies", RVEDV: 20.8, RVESV: 42.7, RVSV: -2.2, RVEF: -18.8}
        mccall_2019_mixed:     {description: "McCall 2019, 26-22 lobectomies and pneumonectomies", RVEDV: 5.7, RVESV: 14.7, RVSV: -3.4, RVEF: -11.1}
        elrakhawy_2018_lobectomy: {description: "Elrakhawy 2018, 142 lobectomies", RVEDV: 18.7, RVEF: -15.5, mPAP: 51.5}
        elrakhawy_2018_pneumonectomy: {description: "Elrakhawy 2018, 36 pneumonectomies", RVEDV: 37.7, RVEF: -21.6, mPAP: 98.4}
        okada_1994_mixed:      {description: "Okada 1994, 20 lobectomies and pneumonectomies", mPAP: -6.3, PASP: -3.9}
        nishimura_1993_lobectomy: {description: "Nishimura 1993, 9 lobectomies", mPAP: 13.7}

  # --- Batch studies (run only with --study NAME) -------------------------------------
  # Parameter ranges are the paper's tables, in mmHg, ml, s; all on a linear scale as in
  # the paper (`[lower, upper, log]` samples a range uniformly in its logarithm). Every
  # sample starts from the circuit's initial state, as the paper's runs do (`start: baseline`
  # starts from the baseline's steady state instead; on the Sobol design that saves no cycles).
  #
  # The search and the Sobol study run at looser tolerances than the circuit (rtol 1e-6,
  # per-state atol, steady_tol 1e-5): a convergence study against rtol 1e-9 showed the metrics and
  # indices move far less than the indices' confidence intervals and the gaps between the best
  # samples' objectives. bench/README.md records it with the commands that repeat it; steady_tol
  # must not be much below rtol, or the cycle-to-cycle change never drops below the
  # integration error.

  search:
    description: >-
      The paper's exhaustive search over the six Windkessel parameters (Table "parameter
      ranges used for the exhaustive search"): every row of a Saltelli design with
      N = 65536 base samples, N (6 + 2) = 524,288 simulations, as SALib's
      sample.sobol(problem, 65536, calc_second_order=False); scored by the published code's
      sum of squared relative errors against physiological targets. The best sample is
      the baseline.
    search:
      samples: 65536           # base N of the Saltelli design: N (D + 2) = 524,288 runs
      sampler: saltelli
      parameters:
        pulmonary.C: [1.33, 53.33]
        pulmonary.Za: [0.00225, 0.075]
        pulmonary.R: [0.0225, 0.675]
        systemic.C: [0.2667, 7.99]
        systemic.Za: [0.015, 0.45]
        systemic.R: [0.225, 4.5]
      targets: {RVSV: 71.7, LVSV: 73, LVEF: 54, RVEF: 61, LVSP: 120, RVSP: 30, AODP: 80}
      objective: relative
      top: 10
      solver: {rtol: 1e-4, atol: 1e-6, steady_tol: 1e-4}

  local:
    description: >-
      Local sensitivity, +1 % on each parameter one at a time, sigma = (dy/y)/(dx/x);
      the paper ranks the top 10 by |sigma|.
    local:
      parameters: [pulmonary.C, pulmonary.Za, pulmonary.R, RV.Emax, RV.Emin]
      step: 1 %
      metrics: [LVSP, LVEDV, LVESV, LVSV, LVEF, RVSP, PASP, PADP, RVEDV, RVESV, RVSV, RVEF]
      top: 10                  # at the circuit's tolerances (accuracy: bench/README.md)

  sobol:
    description: >-
      Global sensitivity (Sobol, Saltelli 2010 / Jansen estimators as SALib) of the same
      five parameters over the ranges of the paper's Table "parameter ranges used for the
      global sensitivity analysis": N = 2^19 base samples, N (5 + 2) = 3,670,016 runs.
    sobol:
      samples: 524288          # base N: N (D + 2) runs
      parameters:
        pulmonary.C: [0.667, 13.333]
        pulmonary.Za: [7.5e-4, 4.5e-2]
        pulmonary.R: [0.0375, 0.375]
        RV.Emax: [0.2, 2]
        RV.Emin: [0.01, 0.16]
      metrics: [LVSP, LVEDV, LVESV, LVSV, LVEF, RVSP, PASP, PADP, RVEDV, RVESV, RVSV, RVEF]
      solver: {rtol: 1e-4, atol: 1e-6, steady_tol: 1e-4}

  fit_preop:
    description: >-
      Calibration of the systemic afterload (R, C) and RV contractility to the pre-operative
      physiological targets of the paper's search (LVSP 120 mmHg, AODP 80 mmHg, LVSV 73 ml,
      RVSP 30 mmHg, RVEF 61 %) with Levenberg-Marquardt from the best points of a 32-point
      Sobol screen. The paper gives no spreads: every sd here (about 5 % of the value) is an
      assumption.
    fit:
      parameters:
        systemic.R: [0.3, 4, log]
        systemic.C: [0.27, 8, log]
        RV.Emax: [0.2, 2, log]
      targets:
        LVSP: {value: 120, sd: 6}
        AODP: {value: 80, sd: 4}
        LVSV: {value: 73, sd: 4}
        RVSP: {value: 30, sd: 1.5}
        RVEF: {value: 61, sd: 3}
      screen: 32
      starts: 2
