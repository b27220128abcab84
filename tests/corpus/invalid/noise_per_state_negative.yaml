# Invalid on purpose (tests/model/test_validation.py): a negative per-state noise level.
# Based on models/ch3_cstr.yaml with one change.
# Exothermic CSTR of Ray (1981), thesis chapter 3 (eqs. 3.29-3.34).
# Dimensionless: x1 = conversion, x2 = temperature; the thesis writes the model in
# deviations from (x1d, x2d); here it is written in absolute form, which smcgen
# shifts itself, so that a parameter change in a scenario moves the equilibrium
# physically (docs/model-format.md §4).
smcgen: 1
name: ch3_cstr
title: Exothermic CSTR of Ray (thesis ch. 3)
time_unit: min

parameters:
  Da: 0.072       # Damkoehler number
  phi: 20.0       # activation energy
  B: 8.0          # heat of reaction
  delta: 0.3      # heat-transfer coefficient (also the input gain)

uncertain:
  e_f: {nominal: 0.2, range: [0.1, 0.3]}   # unmodelled first-order side reaction (3.33)
  e_g: {nominal: 0.1, range: [0.1, 0.1]}   # measuring error in the input gain (3.34)

# the operating point: the lowest of the three steady states at u = 0 (docs/method.md,
# Conventions and thesis errata)
states:
  x1: 0.144
  x2: 0.886
input:
  u: 0.0

# The thesis prints x1d = 0.144 to three digits; the exact equilibrium for
# x2d = 0.886 is 0.143975 (1.7e-4 relative): tolerate the printed rounding.
equilibrium_tolerance: 5.0e-4

output: x2

let:
  r: Da*(1 - x1)*exp(x2/(1 + x2/phi))

dynamics:
  x1: -x1 + r
  x2: -(1 + delta)*x2 + B*r + delta*u

uncertainty:
  x2: -e_f*(x1 - x1_op) + e_g*u

delay: 0.5
input_limits: [-10, 10]     # the thesis gives none; ~7 is needed (docs/method.md, adaptive_smc)
region:
  x1: [0.0, 0.5]
  x2: [0.0, 1.5]

controller:                 # thesis §3.2
  scheme: adaptive_smc
  sample_time: 0.01         # T_s <= 0.025 for the delay-error cases (docs/method.md, adaptive_smc)
  sliding: {c: [1.0]}       # rho = 1: delta = x2 (c_rho = 1)
  beta: 0.05
  gain: {k0: 1.0, gamma: 1.0}
  bounds: {f_max: 0.5, b_min: 0.6667}   # (3.43); f_max chosen by hand in the thesis
  predictor: {delay: 0.5}

# Closed-loop scenarios of thesis §3.2 (x(0) = (0.4, 0.8) in deviations from the operating point).
scenarios:
  nominal:
    title: with the nonlinear predictor
    measurement: {noise_std: {x1: 0.01, x2: -0.02}}
    figure: "3.2"
    horizon: 60
    initial: {x1: x1_op + 0.4, x2: x2_op + 0.8}
  without_predictor:
    title: without the predictor
    figure: "3.2"
    horizon: 60
    initial: {x1: x1_op + 0.4, x2: x2_op + 0.8}
    controller: {predictor: null}
  disturbances:
    title: extra disturbances d1 = 0.05, d2 = 0.2 from t = 20
    figure: "3.3"
    horizon: 60
    initial: {x1: x1_op + 0.4, x2: x2_op + 0.8}
    disturbances:
      - {state: x1, value: 0.05, from: 20}
      - {state: x2, value: 0.2, from: 20}
    controller: {bounds: {f_max: 0.7}}
  disturbances_x0b:
    title: extra disturbances, x(0) = (0.3, -0.3)
    figure: "3.3"
    horizon: 60
    initial: {x1: x1_op + 0.3, x2: x2_op - 0.3}
    disturbances:
      - {state: x1, value: 0.05, from: 20}
      - {state: x2, value: 0.2, from: 20}
    controller: {bounds: {f_max: 0.7}}
  params_plus25:
    title: Da, phi, B +25 % (physical change)
    figure: "3.4"
    horizon: 60
    initial: {x1: x1_op + 0.4, x2: x2_op + 0.8}
    plant: {Da: {scale: 1.25}, phi: {scale: 1.25}, B: {scale: 1.25}}
  params_minus25:
    title: Da, phi, B -25 % (physical change)
    figure: "3.4"
    horizon: 60
    initial: {x1: x1_op + 0.4, x2: x2_op + 0.8}
    plant: {Da: {scale: 0.75}, phi: {scale: 0.75}, B: {scale: 0.75}}
  params_plus25_held:
    title: Da, phi, B +25 % (operating point held)
    figure: "3.4"
    horizon: 60
    initial: {x1: x1_op + 0.4, x2: x2_op + 0.8}
    plant: {Da: {scale: 1.25}, phi: {scale: 1.25}, B: {scale: 1.25}}
    hold_operating_point: true
  params_minus25_held:
    title: Da, phi, B -25 % (operating point held)
    figure: "3.4"
    horizon: 60
    initial: {x1: x1_op + 0.4, x2: x2_op + 0.8}
    plant: {Da: {scale: 0.75}, phi: {scale: 0.75}, B: {scale: 0.75}}
    hold_operating_point: true
  delay_minus10:
    title: estimated delay 10 % short (0.9 theta)
    figure: "3.5"
    horizon: 60
    initial: {x1: x1_op + 0.4, x2: x2_op + 0.8}
    controller: {predictor: {delay: 0.45}}
  delay_plus10:
    title: estimated delay 10 % long (1.1 theta)
    figure: "3.5"
    horizon: 60
    initial: {x1: x1_op + 0.4, x2: x2_op + 0.8}
    controller: {predictor: {delay: 0.55}}
  # The thesis beta = 0.05 leaves an offset of ~0.02 after a physical parameter change
  # (boundary layer, no integral action); beta = 0.01 brings it under 0.01 without
  # chattering (beta = 0.005 chatters: TV(u) > 4000). See docs/decisions.md.
  params_plus25_beta001:
    title: Da, phi, B +25 % (physical), beta = 0.01
    figure: "3.4"
    horizon: 60
    initial: {x1: x1_op + 0.4, x2: x2_op + 0.8}
    plant: {Da: {scale: 1.25}, phi: {scale: 1.25}, B: {scale: 1.25}}
    controller: {beta: 0.01}
  params_minus25_beta001:
    title: Da, phi, B -25 % (physical), beta = 0.01
    figure: "3.4"
    horizon: 60
    initial: {x1: x1_op + 0.4, x2: x2_op + 0.8}
    plant: {Da: {scale: 0.75}, phi: {scale: 0.75}, B: {scale: 0.75}}
    controller: {beta: 0.01}
