# Invalid on purpose (tests/test_validation.py): a scheme switch keeps only the model's settings the
# new scheme has (settings.controller_section); a key of the override itself that the new scheme
# does not know is an error at the override.
# Based on models/ex2_1_fopdt.yaml with one change.
# Example 2.1: FOPDT process e^{-8s}/(4s + 1) (2.40), fopdt_smc of thesis §2.1.4.
smcgen: 1
name: ex2_1_fopdt
title: FOPDT process (thesis Example 2.1)
time_unit: min
transfer_function: {K: 1.0, tau: 4.0, theta: 8.0}
input_limits: [-1, 1]
controller:
  scheme: fopdt_smc
  sample_time: 0.1
  sliding: {c: [0.001, 0.1]}
  alpha: 0.1
  beta: 0.4
  delta: 0.25          # ±25 % parametric uncertainty (2.31)
  predictor: {delay: 8.0}
scenarios:                   # setpoint step r = 0.5 (docs/method.md: the thesis gives none)
  nominal:
    title: nominal plant
    figure: "2.2"
    horizon: 100
    setpoint: {value: 0.5, at: 0}
    compare: [camacho_2000]
    controller: {scheme: adaptive_smc, alpha: 0.2}
  mismatch:
    title: plant 1.5 e^(-4s)/(2s+1)
    figure: "2.3"
    horizon: 100
    setpoint: {value: 0.5, at: 0}
    compare: [camacho_2000]
    plant: {transfer_function: {K: 1.5, tau: 2.0, theta: 4.0}}
