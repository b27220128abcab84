# Example 2.2: SOPDT process e^{-5s}/(9s^2 + 2.4s + 1) (2.41): tau = 3, zeta = 0.4.
smcgen: 1
name: ex2_2_sopdt
title: SOPDT process (thesis Example 2.2)
time_unit: min
transfer_function: {K: 1.0, tau: 3.0, zeta: 0.4, theta: 5.0}
input_limits: [-1, 1]
controller:
  scheme: sopdt_smc
  sliding: {Q: [[0.03, 0.0], [0.0, 2.0]]}   # optimal surface: c1 = 0.2449, c2 = 2 (2.14)
  alpha: 0.1
  beta: 0.4
  delta: 0.25
  predictor: {delay: 5.0}
