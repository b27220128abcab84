# Invalid on purpose (tests/test_validation.py): used to be a ZeroDivisionError.
# Based on models/ex2_5_wood_berry.yaml with one change.
# Example 2.5: Wood & Berry (1973) distillation column (2.46), minutes.
# The thesis prints all four gains positive: the standard model with the sign of the
# steam flow u2 reversed (docs/method.md). y1 = top, y2 = bottom composition.
smcgen: 1
name: ex2_5_wood_berry
title: Wood-Berry distillation column (thesis Example 2.5)
time_unit: min
transfer_matrix:
  - [{K: 12.8, tau: 16.7, theta: 1.0}, {K: 18.9, tau: 21.0, theta: 3.0}]
  - [{K: 6.6, tau: 10.9, theta: 7.0}, {K: 19.4, tau: 14.4, theta: 3.0}]
controller:
  scheme: decentralized_smc
  sample_time: 0.1
  pairing: auto
  decoupler: inverted
  sliding: {c: [0.0, 1.0]}
  alpha: 0.5
  beta: 5.0
  w_max: 1.0
  predictor: {}          # each loop's delay theta_ii
baselines:                   # Sequential PI settings of the thesis (ki = Kc/tau_I)
  pi_sequential: {kc: [0.61, 0.09], ki: [0.065, 0]}
  camacho_rojas_2000: {lambda1: [1.0599, 0.4028], lambda0: [0.1, 0.02]}
# Fig. 2.12 shows the decoupler forms; the comparison with the existing decentralized
# controllers (Fig. 2.13) is drawn in the same plot, from the decoupled scenario's baselines.
scenarios:                   # a unit setpoint step in the top composition y1
  decoupled:
    title: decentralized SMC, inverted decouplers
    figure: "2.12"
    horizon: 100
    setpoint: {value: [1.0, 0.0], at: 0}
    compare: [pi_blt, pi_sequential, camacho_rojas_2000]
  undecoupled:
    title: decentralized SMC without decouplers
    figure: "2.12"
    horizon: 100
    setpoint: {value: [1.0, 0.0], at: 0}
    controller: {decoupler: none}
  forward_decoupler:
    title: decentralized SMC, forward decouplers u = D v
    figure: "2.12"
    horizon: 100
    setpoint: {value: [1.0, 0.0], at: 0}
    controller: {decoupler: forward}
  variation_decoupled:
    title: plant K +25 %, tau -25 %, theta +50 %
    figure: "2.14"
    horizon: 100
    setpoint: {value: [1.0, 0.0], at: 0}
    plant: {transfer_matrix_scale: {K: 1.25, tau: 0.75, theta: 1.5}}
    compare: [pi_blt, pi_sequential]
  feed_disturbance:
    title: unit feed disturbance at t = 50
    figure: "2.15"
    horizon: 150
    disturbances:
      - transfer_functions: [{K: 3.8, tau: 14.9, theta: 8.1}, {K: 4.9, tau: 13.2, theta: 3.4}]
        value: 1.0
        from: 50
    controller: {w_max: 1.2, beta: 0.02}
    compare: [pi_blt]
