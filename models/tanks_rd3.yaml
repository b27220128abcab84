# Three gravity-drained tanks in series, the pump feeding tank 1, the level of tank 3
# controlled: relative degree 3, no zeros (minimum phase). Tank and outlet sizes are
# those of the laboratory quadruple-tank process of Johansson (2000), IEEE Trans.
# Control Syst. Technol. 8(3), 456-465 (A = 28 / 32 cm^2, outlets a = 0.071 / 0.057 cm^2,
# g = 981 cm/s^2), arranged here as a cascade; docs/models.md describes it.
#
# Balances (Torricelli outflow q_i = a_i sqrt(2 g h_i)):
#   A1 dh1/dt = q - a1 sqrt(2 g h1)
#   A2 dh2/dt = a1 sqrt(2 g h1) - a2 sqrt(2 g h2)
#   A3 dh3/dt = a2 sqrt(2 g h2) - a3 sqrt(2 g h3)
# At the steady state every outflow equals the pump flow q_s, so h_i = (q_s/a_i)^2/(2 g)
# exactly; the linear time constants are T_i = 2 A_i h_i/q_s = 45.3, 80.3, 45.3 s.
smcgen: 1
name: tanks_rd3
title: Three gravity-drained tanks in series, level of tank 3 by the inflow pump
description: Torricelli outflows, Johansson (2000) tank and outlet sizes; relative degree 3
time_unit: s

parameters:
  g: 981.0          # cm/s^2
  A1: 28.0          # cm^2, cross-section of tank 1
  A2: 32.0          # cm^2
  A3: 28.0          # cm^2
  a1: 0.071         # cm^2, outlet hole of tank 1 (effective area, discharge coefficient included)
  a2: 0.057         # cm^2
  a3: 0.071         # cm^2
  q_s: 8.0          # cm^3/s, operating pump flow

# Relative errors of the effective outlet areas (discharge coefficients are rarely known
# better than +-10 %): the plant has a_i (1 + e_ai); the `uncertainty` section is exactly
# the difference to the nominal model.
uncertain:
  e_a1: {nominal: 0.0, range: [-0.1, 0.1]}
  e_a2: {nominal: 0.0, range: [-0.1, 0.1]}
  e_a3: {nominal: 0.0, range: [-0.1, 0.1]}

states:             # exact steady levels at q = q_s: 6.471, 10.040, 6.471 cm
  h1: (q_s/a1)**2/(2*g)     # cm
  h2: (q_s/a2)**2/(2*g)     # cm
  h3: (q_s/a3)**2/(2*g)     # cm
input:
  q: q_s            # cm^3/s, pump flow into tank 1

output: h3

let:
  q1: a1*sqrt(2*g*h1)       # cm^3/s, outflow of tank 1 into tank 2
  q2: a2*sqrt(2*g*h2)       # cm^3/s, outflow of tank 2 into tank 3
  q3: a3*sqrt(2*g*h3)       # cm^3/s, outflow of tank 3 (to the sump)

dynamics:
  h1: (q - q1)/A1
  h2: (q1 - q2)/A2
  h3: (q2 - q3)/A3

uncertainty:
  h1: -e_a1*q1/A1
  h2: (e_a1*q1 - e_a2*q2)/A2
  h3: (e_a2*q2 - e_a3*q3)/A3

input_limits: [-8, 8]       # cm^3/s: pump flow in [0, 16] cm^3/s
measured: [h1, h2, h3]      # a level sensor on every tank
units: {h1: cm, h2: cm, h3: cm, q: cm^3/s}   # for the FMU and reports
sensor_noise: 0.1            # cm, each level sensor's standard deviation
setpoint_range: [5.0, 8.0]          # cm of level in tank 3
region:                     # levels well inside the 20 cm tanks (and > 0: the square roots)
  h1: [2.0, 14.0]
  h2: [4.0, 18.0]
  h3: [2.0, 14.0]

controller:
  scheme: adaptive_smc
  sample_time: 1.0          # s: 1/45 of the fastest time constant (45.3 s)

scenarios:
  nominal:
    title: start with tank 3 2 cm low
    horizon: 1500
    initial: {h3: h3_op - 2.0}
  outlet_errors:
    title: true outlets a1 +10 %, a2 -10 %, a3 +10 % (physical change)
    horizon: 1500
    initial: {h3: h3_op - 2.0}
    plant: {e_a1: 0.1, e_a2: -0.1, e_a3: 0.1}
  inflow_to_tank2:
    title: extra inflow 1 cm^3/s into tank 2 from t = 100 s (dh2/dt += 1/A2)
    horizon: 1500
    disturbances:
      - {state: h2, value: 0.03125, from: 100}
  setpoint_step:
    title: level setpoint of tank 3 +1 cm at t = 50 s
    horizon: 1500
    setpoint: {value: 1.0, at: 50}
  measurement_noise:
    title: level noise sigma = 0.1 cm on every tank
    horizon: 1500
    initial: {h3: h3_op - 2.0}
    measurement: {noise_std: 0.1, seed: 1}
