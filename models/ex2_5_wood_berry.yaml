# Example 2.5: Wood & Berry (1973) distillation column (2.46), minutes.
# The thesis prints all four gains positive: the standard model with the sign of the
# steam flow u2 reversed (SPEC §3.6). y1 = top, y2 = bottom composition.
smcgen: 1
name: ex2_5_wood_berry
title: Wood-Berry distillation column (thesis Example 2.5)
time_unit: min
transfer_matrix:
  - [{K: 12.8, tau: 16.7, theta: 1.0}, {K: 18.9, tau: 21.0, theta: 3.0}]
  - [{K: 6.6, tau: 10.9, theta: 7.0}, {K: 19.4, tau: 14.4, theta: 3.0}]
controller:
  scheme: decentralized_smc
  pairing: auto
  decoupler: inverted
  sliding: {c: [0.0, 1.0]}
  alpha: 0.5
  beta: 5.0
  w_max: 1.0
