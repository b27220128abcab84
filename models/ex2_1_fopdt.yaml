# Example 2.1: FOPDT process e^{-8s}/(4s + 1) (2.40), fopdt_smc of thesis §2.1.4.
smcgen: 1
name: ex2_1_fopdt
title: FOPDT process (thesis Example 2.1)
time_unit: min
transfer_function: {K: 1.0, tau: 4.0, theta: 8.0}
input_limits: [-1, 1]
controller:
  scheme: fopdt_smc
  sliding: {c: [0.001, 0.1]}
  alpha: 0.1
  beta: 0.4
  delta: 0.25          # ±25 % parametric uncertainty (2.31)
  predictor: {delay: 8.0}
