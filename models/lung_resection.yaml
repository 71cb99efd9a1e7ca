# The lung-resection study of the paper, run on the drawn heart/lung circuit.
#
#   circuitc run models/lung_resection.yaml            # tables on stdout
#   circuitc run models/lung_resection.yaml --json     # one JSON document
#   circuitc run models/lung_resection.yaml --out out  # results.json, one CSV per study, waveforms
#
# Two mechanisms of right-heart dysfunction after resection (MODEL.md, studies 5 and 6):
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
