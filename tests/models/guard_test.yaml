# A small process whose input gain a(x) = 1 + x1 vanishes at x1 = -1: used to test the
# division guard of the generated step (docs/c-contract.md), and measured faults.
smcgen: 1
name: guard_test
title: Test process with a state-dependent input gain
time_unit: s
states: {x1: 0.0, x2: 0.0}
input: {u: 0.0}
output: x1
dynamics:
  x1: -x1 + (1 + x1)*u
  x2: -2*x2 + x1
uncertainty:
  x1: 0.1*x1
delay: 0.05
input_limits: [-3, 3]
controller:
  scheme: adaptive_smc
  sample_time: 0.01
  beta: 0.1
  bounds: {f_max: 0.5, b_min: 0.5}
  predictor: {delay: 0.05}
