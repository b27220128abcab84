# Invalid on purpose (tests/model/test_validation.py): per-state noise on a transfer function, which has no states.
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
# setpoint step r = 0.5; the thesis gives none (docs/method.md, Conventions and thesis errata)
scenarios:
  nominal:
    title: nominal plant
    measurement: {noise_std: {y: 0.01}}
    figure: "2.2"
    horizon: 100
    setpoint: {value: 0.5, at: 0}
    compare: [camacho_2000]
  mismatch:
    title: plant 1.5 e^(-4s)/(2s+1)
    figure: "2.3"
    horizon: 100
    setpoint: {value: 0.5, at: 0}
    compare: [camacho_2000]
    plant: {transfer_function: {K: 1.5, tau: 2.0, theta: 4.0}}
