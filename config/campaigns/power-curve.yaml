# NREL's 5-MW reference turbine with its baseline controller across its operating envelope, on
# the Table 1 bench at the turbine's own multiple (config/scenarios/nrel-5mw.yaml): steady wind
# from cut-in to cut-out in 1 m/s steps (regions 1 1/2 to 3: the power curve, rotor speed and
# pitch against wind speed, beside OpenFAST's steady states with the same controller), and
# Kaimal class B turbulence at 6, 12 and 18 m/s (below rated, the transition, region 3).
name: power-curve
description: NREL 5-MW with the baseline controller, steady and turbulent, on the Table 1 bench
base: ../scenarios/nrel-5mw.yaml
groups:
  - name: steady
    description: steady wind, 120 s each, the last 60 s evaluated
    set:
      duration_s: 120
      metrics.settle_s: 60
      wind.type: constant
    matrix:
      wind.mean_mps: [4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 17, 18, 19, 20, 21, 22, 23,
                      24, 25]
  - name: kaimal
    description: IEC 61400-1 Kaimal, class B, 600 s each
    set:
      duration_s: 600
      wind.type: kaimal
      wind.turbulence_class: B
    matrix:
      wind.mean_mps: [6, 12, 18]
      compensation.strategy: [corrector, suppressor]
