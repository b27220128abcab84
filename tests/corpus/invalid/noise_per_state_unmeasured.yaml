# Invalid on purpose (tests/model/test_validation.py): per-state noise on a state that is not measured.
# Based on models/ch5_cstr.yaml with one change.
# Isothermal CSTR A <-> B -> C of Kravaris & Palanki (1988), thesis chapter 5 (5.52-5.59).
# Dimensionless; x1, x2, x3 are the concentrations of A, B, C; the input is the
# molar feed rate of B. Written in absolute form; the thesis's deviation form
# (5.52) follows from it. The steady state at u_d = 1 is x1 = 0.34671,
# x2 = 0.87960, x3 = Da3 x2^2 = 0.77370 (the thesis prints 0.8796 for x3, a typo).
smcgen: 1
name: ch5_cstr
title: Isothermal CSTR A<->B->C of Kravaris and Palanki (thesis ch. 5)
time_unit: dimensionless time

parameters:
  Da1: 3.0
  Da2: 0.5
  Da3: 1.0

uncertain:
  e_f: {nominal: 0.05, range: [0.04, 0.06]}   # first-order side reaction of B (5.58)
  e_g: {nominal: 0.3, range: [0.3, 0.3]}      # error in the feed rate of B (5.59)

states:
  x1: 0.3467
  x2: 0.8796
  x3: 0.7737
input:
  u: 1.0

output: x3

dynamics:
  x1: 1 - x1 - Da1*x1 + Da2*x2**2
  x2: -x2 + Da1*x1 - Da2*x2**2 - Da3*x2**2 + u
  x3: -x3 + Da3*x2**2

uncertainty:
  x2: -e_f*(x2 - x2_op) + e_g*(u - u_op)

input_limits: [-5, 5]
measured: [x3]
region:
  x1: [0.0, 1.0]
  x2: [0.2, 1.5]
  x3: [0.0, 1.5]

controller:                 # thesis §5.4
  scheme: smc_nfc
  sample_time: 0.001        # docs/decisions.md 52; psi = 0.1 chatters from T_s = 0.004
  sliding: {c: [100.0]}     # delta = 100 xi1 + xi2, c = [100, 1] (5.17)
  gamma: 50
  bounds: auto              # B, A from e_f in [0.04, 0.06], e_g = 0.3 (5.67)-(5.68)
  observer:                 # only x3 measured (5.69); Appendix D places the poles
    measured: x3
    poles: [-4, -4]
    switching_gain: 2.0
    boundary_layer: 0.01
    initial: {x1: x1_op + 0.55, x2: x2_op + 0.45, x3: x3_op + 0.5}
  nfc: {terms: 7, alpha: [1, 0.01], K3: 0.5, eta: 0.5, momentum: 0, psi: 3, width: 0.25}
  estimator: {q: 2, hidden: 5, eta: 0.3, momentum: 0.01, init: 0.01, seed: 1}

# PIDSMC baseline (Li, Wang & Gao 2001; thesis §5.4.3): initial gains and adaptation rates.
baselines:
  pidsmc: {Kp: 6, Ki: 0.2, Kd: 0.5, lambda: 2, gamma: [0.01, 0.1, 0.2]}

# Closed-loop scenarios of thesis §5.4; the thesis gives x(0) in deviations from the
# steady state, x(0) = (0.5, 0.5, 0.5), observer start (0.55, 0.45, 0.5).
scenarios:
  observer_poles_2:
    title: observer poles -2, -2
    figure: "5.3"
    horizon: 5
    initial: {x1: x1_op + 0.5, x2: x2_op + 0.5, x3: x3_op + 0.5}
    controller: {observer: {poles: [-2, -2]}}
  nominal:
    title: observer poles -4, -4
    measurement: {noise_std: {x1: 0.01}}
    figure: "5.4"
    horizon: 5
    initial: {x1: x1_op + 0.5, x2: x2_op + 0.5, x3: x3_op + 0.5}
  psi_0_1:
    title: boundary layer psi = 0.1
    figure: "5.5"
    horizon: 5
    initial: {x1: x1_op + 0.5, x2: x2_op + 0.5, x3: x3_op + 0.5}
    controller: {nfc: {psi: 0.1}}
  psi_3:
    title: boundary layer psi = 3
    figure: "5.5"
    horizon: 5
    initial: {x1: x1_op + 0.5, x2: x2_op + 0.5, x3: x3_op + 0.5}
  psi_15:
    title: boundary layer psi = 15
    figure: "5.5"
    horizon: 5
    initial: {x1: x1_op + 0.5, x2: x2_op + 0.5, x3: x3_op + 0.5}
    controller: {nfc: {psi: 15}}
  nfc_only:
    title: NFC alone
    figure: "5.5"
    horizon: 5
    initial: {x1: x1_op + 0.5, x2: x2_op + 0.5, x3: x3_op + 0.5}
    controller: {nfc: {mode: nfc_only}}
  smc_only:
    title: SMC alone (5.18), for the chattering comparison
    horizon: 5
    initial: {x1: x1_op + 0.5, x2: x2_op + 0.5, x3: x3_op + 0.5}
    controller: {nfc: {mode: smc_only}}
  pidsmc_comparison:
    title: SMC + NFC (proposed)
    figure: "5.6"
    horizon: 5
    initial: {x1: x1_op + 0.5, x2: x2_op + 0.5, x3: x3_op + 0.5}
    compare: [pidsmc]
  disturbances:
    title: SMC + NFC, unmeasured disturbances d = (0.1, 0.02, 0.05) from t = 5
    figure: "5.7"
    horizon: 10
    initial: {x1: x1_op + 0.5, x2: x2_op + 0.5, x3: x3_op + 0.5}
    compare: [pidsmc]
    disturbances:
      - {state: x1, value: 0.1, from: 5}
      - {state: x2, value: 0.02, from: 5}
      - {state: x3, value: 0.05, from: 5}
  measurement_offset_noise:
    title: measurement offset 0.1 from t = 2.5, noise sigma = 0.003
    figure: "5.8"
    horizon: 5
    initial: {x1: x1_op + 0.6533, x2: x2_op - 0.5, x3: x3_op}
    measurement: {offset: 0.1, from: 2.5, noise_std: 0.003, seed: 1}
