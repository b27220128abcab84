# Example 2.3: high-order process e^{-2s}/(s + 1)^5 (2.42), controlled through a SOPDT
# model (thesis identification: a1 = 0.2291, a2 = 0.8465, b1 = 0.2291, theta = 3.3,
# from a closed-loop experiment whose data is not in the thesis; docs/method.md, Conventions
# and thesis errata).
smcgen: 1
name: ex2_3_high_order
title: High-order process (thesis Example 2.3)
time_unit: min
transfer_function:
  num: [1.0]
  den: [1.0, 5.0, 10.0, 10.0, 5.0, 1.0]     # (s + 1)^5
  theta: 2.0
identify: sopdt          # fit a SOPDT to the step response for the ch. 2 design
input_limits: [-1, 1]
controller:
  scheme: sopdt_smc
  sample_time: 0.1
  sliding: {Q: [[0.3, 0.0], [0.0, 1.2]]}    # c1 = 0.6, c2 = 1.2 (2.14)
  alpha: 0.1
  beta: 0.4
  delta: 0.25
  predictor: {}          # the identified delay, rounded to whole samples
scenarios:                   # setpoint step r = 0.5 (docs/method.md, Conventions and thesis errata)
  nominal:
    title: true plant e^(-2s)/(s+1)^5
    figure: "2.6"
    horizon: 60
    setpoint: {value: 0.5, at: 0}
    compare: [camacho_2000, roh_oh_1999]
  mismatch:
    title: plant e^(-2.5s)/(s^5+3s^4+12s^3+9s^2+6s+1)
    figure: "2.7"
    horizon: 60
    setpoint: {value: 0.5, at: 0}
    plant: {transfer_function: {num: [1.0], den: [1.0, 3.0, 12.0, 9.0, 6.0, 1.0], theta: 2.5}}
    compare: [camacho_2000, roh_oh_1999]
