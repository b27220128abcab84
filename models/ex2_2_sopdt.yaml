# Example 2.2: SOPDT process e^{-5s}/(9s^2 + 2.4s + 1) (2.41): tau = 3, zeta = 0.4.
smcgen: 1
name: ex2_2_sopdt
title: SOPDT process (thesis Example 2.2)
time_unit: min
transfer_function: {K: 1.0, tau: 3.0, zeta: 0.4, theta: 5.0}
input_limits: [-1, 1]
controller:
  scheme: sopdt_smc
  sample_time: 0.1
  sliding: {Q: [[0.03, 0.0], [0.0, 2.0]]}   # optimal surface: c1 = 0.2449, c2 = 2 (2.14)
  alpha: 0.1
  beta: 0.4
  delta: 0.25
  predictor: {delay: 5.0}
scenarios:                   # setpoint step r = 0.5 (docs/method.md, Conventions and thesis errata)
  nominal:
    title: nominal plant, optimal surface
    figure: "2.4"
    horizon: 100
    setpoint: {value: 0.5, at: 0}
    compare: [camacho_2000, roh_oh_1999]
  arbitrary_c:
    title: nominal plant, arbitrary c = (0.5, 1.5)
    figure: "2.4"
    horizon: 100
    setpoint: {value: 0.5, at: 0}
    compare: [camacho_2000, roh_oh_1999]
    controller: {sliding: {c: [0.5, 1.5]}}
  mismatch:
    title: plant e^(-6s)/(11s^2+2s+1)
    figure: "2.5"
    horizon: 100
    setpoint: {value: 0.5, at: 0}
    compare: [camacho_2000, roh_oh_1999]
    plant: {transfer_function: {num: [1.0], den: [11.0, 2.0, 1.0], theta: 6.0}}
