# Example 2.4: isothermal Van de Vusse reactor (2.44), in minutes (docs/method.md, Conventions
# and thesis errata).
# A -> B -> C, 2A -> D; the input is the dilution rate um = F/V [1/min], u_s = 4/7.
# The output C_B shows inverse response (non-minimum phase). The ch. 2 controller is
# designed on the identified SOPDT-with-zero model (thesis §2.1.5), replaced by the
# equivalent SOPDT 9.1785 e^{-1.2292 s}/(s^2 + 10.6375 s + 18.2149) (2.45).
smcgen: 1
name: ex2_4_vdv_isothermal
title: Isothermal Van de Vusse reactor (thesis Example 2.4)
time_unit: min

parameters:
  CAf: 10.0       # mol/L
  k1: 0.8333      # 1/min
  k2: 1.6667      # 1/min
  k3: 0.1667      # L/(mol min)
  V: 7.0          # L
  Fs: 4.0         # L/min

states:
  CA: 3.0         # mol/L
  CB: 1.117       # mol/L
input:
  um: Fs/V        # 4/7 1/min

output: CB

dynamics:
  CA: -k1*CA - k3*CA**2 + (CAf - CA)*um
  CB: k1*CA - k2*CB - CB*um

delay: 1.0
input_limits: [-0.3, 0.3]
measured: [CA, CB]

design_model:     # identified non-minimum-phase SOPDT with zero (2.20)
  transfer_function: {b2: 1.2259, b1: 9.1785, a2: 10.6375, a1: 18.2149, theta: 1.0956}

controller:
  scheme: sopdt_smc
  sample_time: 0.01
  sliding: {Q: [[40.0, 0.0], [0.0, 0.01]]}
  alpha: 0.1
  beta: 0.4
  delta: 0.3
  predictor: {}          # the equivalent delay 1.2292, rounded to whole samples
scenarios:                   # regulation from x(0) = (-2.0, -0.3) in deviations (thesis)
  nominal:
    title: nominal plant
    figure: "2.8"
    horizon: 20
    initial: {CA: CA_op - 2.0, CB: CB_op - 0.3}
    compare: [camacho_2003, roh_oh_1999]
  plus50:
    title: CAf, k1, k2, k3 and delay +50 %
    figure: "2.9"
    horizon: 20
    initial: {CA: CA_op - 2.0, CB: CB_op - 0.3}
    plant: {CAf: {scale: 1.5}, k1: {scale: 1.5}, k2: {scale: 1.5}, k3: {scale: 1.5},
            delay: 1.5}
    hold_operating_point: true
    compare: [camacho_2003, roh_oh_1999]
  minus50:
    title: CAf, k1, k2, k3 and delay -50 %
    figure: "2.10"
    horizon: 20
    initial: {CA: CA_op - 2.0, CB: CB_op - 0.3}
    plant: {CAf: {scale: 0.5}, k1: {scale: 0.5}, k2: {scale: 0.5}, k3: {scale: 0.5},
            delay: 0.5}
    hold_operating_point: true
    compare: [camacho_2003, roh_oh_1999]
