# fuzz-found (slow run): an uncertain input gain e_g up to 1e300; the epsilon-redesign's
# numerator polynomial overflowed at that corner and numpy raised LinAlgError. The zeros of
# c (sI - A)^-1 b depend on the scale of neither b nor c: both are normalised and the zeros
# come from the Rosenbrock pencil, so that corner's zeros are those of the direction of b
smcgen: 1
name: ch4_vdv_nonisothermal
title: Nonisothermal Van de Vusse reactor (thesis ch. 4)
time_unit: h
parameters:
  k10: 1.287e12
  k20: 1.287e12
  k30: 9.043e9
  E1R: 9758.3
  E2R: 9758.3
  E3R: 8560.0
  dH1: 4.2
  dH2: -11.0
  dH3: -41.85
  rho: 0.9342
  Cp: 3.01
  Qs: -451.509
  CA0: 5.0
  T0: 403.15
uncertain:
  e_f:
    nominal: 0.2
    range:
    - 0.1
    - 0.3
  e_g:
    nominal: 0.3
    range:
    - 0.2
    - 1.0e+300
states:
  CA: 1.25
  CB: 0.9
  T: 407.15
input:
  um: 19.5218
output: CB
let:
  k1: k10*exp(-E1R/T)
  k2: k20*exp(-E2R/T)
  k3: k30*exp(-E3R/T)
dynamics:
  CA: -k1*CA - k3*CA**2 + (CA0 - CA)*um
  CB: k1*CA - k2*CB - CB*um
  T: (-dH1*k1*CA - dH2*k2*CB - dH3*k3*CA**2 + Qs)/(rho*Cp) + (T0 - T)*um
uncertainty:
  CA: -e_f*(CA - CA_op) + e_g*(um - um_op)
  CB: e_g*(um - um_op)
  T: e_g*(um - um_op)
delay: 0.01
input_limits:
- -19.5218
- 19.5218
measured:
- CA
- CB
- T
region:
  CA:
  - 0.5
  - 2.0
  CB:
  - 0.6
  - 1.1
  T:
  - 400.0
  - 412.0
controller:
  scheme: seom_smc
  sample_time: 0.0001
  sliding:
    c:
    - 1.0
  beta: 0.01
  gain:
    k0: 1.0
    gamma: 1.0
    leakage: 0
    dead_zone: 0
    kappa: 1.0
  bounds:
    f_max: 7.0
    b_min: 0.3
  predictor:
    delay: 0.01
    form: thesis
  integral: null
  seom:
    zeros: auto
    shift:
    - 0.2
    - 2.0
    lambda_s: 0.3
    samples: 200
scenarios:
  open_loop_corner_hi_hi:
    title: open loop, e_f = 0.3, e_g = 0.4
    figure: '4.3'
    open_loop: true
    horizon: 0.5
    initial:
      CA: CA_op - 0.7
      CB: CB_op - 0.2
      T: T_op + 1.0
    plant:
      e_f: 0.3
      e_g: 0.4
  open_loop_corner_lo_hi:
    title: open loop, e_f = 0.1, e_g = 0.4
    figure: '4.3'
    open_loop: true
    horizon: 0.5
    initial:
      CA: CA_op - 0.7
      CB: CB_op - 0.2
      T: T_op + 1.0
    plant:
      e_f: 0.1
      e_g: 0.4
  open_loop_corner_hi_lo:
    title: open loop, e_f = 0.3, e_g = 0.2
    figure: '4.3'
    open_loop: true
    horizon: 0.5
    initial:
      CA: CA_op - 0.7
      CB: CB_op - 0.2
      T: T_op + 1.0
    plant:
      e_f: 0.3
      e_g: 0.2
  open_loop_corner_lo_lo:
    title: open loop, e_f = 0.1, e_g = 0.2
    figure: '4.3'
    open_loop: true
    horizon: 0.5
    initial:
      CA: CA_op - 0.7
      CB: CB_op - 0.2
      T: T_op + 1.0
    plant:
      e_f: 0.1
      e_g: 0.2
  open_loop_seom:
    title: open loop, y_s for lambda_s = 5, 15, 30
    figure: '4.4'
    open_loop: true
    horizon: 0.5
    initial:
      CA: CA_op - 0.7
      CB: CB_op - 0.2
      T: T_op + 1.0
    seom_lambdas:
    - 5
    - 15
    - 30
  nominal:
    title: with the nonlinear predictor
    figure: '4.5'
    horizon: 2.0
    initial:
      CA: CA_op - 0.7
      CB: CB_op - 0.2
      T: T_op + 1.0
  without_predictor:
    title: without the predictor
    figure: '4.5'
    horizon: 2.0
    initial:
      CA: CA_op - 0.7
      CB: CB_op - 0.2
      T: T_op + 1.0
    controller:
      predictor: null
  corner_hi_hi:
    title: e_f = 0.3, e_g = 0.4
    figure: 4.5 (uncertainty corners)
    horizon: 2.0
    initial:
      CA: CA_op - 0.7
      CB: CB_op - 0.2
      T: T_op + 1.0
    plant:
      e_f: 0.3
      e_g: 0.4
  corner_lo_hi:
    title: e_f = 0.1, e_g = 0.4
    figure: 4.5 (uncertainty corners)
    horizon: 2.0
    initial:
      CA: CA_op - 0.7
      CB: CB_op - 0.2
      T: T_op + 1.0
    plant:
      e_f: 0.1
      e_g: 0.4
  corner_hi_lo:
    title: e_f = 0.3, e_g = 0.2
    figure: 4.5 (uncertainty corners)
    horizon: 2.0
    initial:
      CA: CA_op - 0.7
      CB: CB_op - 0.2
      T: T_op + 1.0
    plant:
      e_f: 0.3
      e_g: 0.2
  corner_lo_lo:
    title: e_f = 0.1, e_g = 0.2
    figure: 4.5 (uncertainty corners)
    horizon: 2.0
    initial:
      CA: CA_op - 0.7
      CB: CB_op - 0.2
      T: T_op + 1.0
    plant:
      e_f: 0.1
      e_g: 0.2
  disturbances_ys:
    title: disturbances d1 = 0.5, d2 = 2, SMC on y_s
    figure: '4.6'
    horizon: 2.0
    initial:
      CA: CA_op - 0.7
      CB: CB_op - 0.2
      T: T_op + 1.0
    disturbances:
    - state: CB
      value: 0.5
    - state: T
      value: 2.0
    controller:
      bounds:
        f_max: 10.0
  disturbances_ye:
    title: disturbances d1 = 0.5, d2 = 2, SMC on y_e
    figure: '4.6'
    horizon: 2.0
    initial:
      CA: CA_op - 0.7
      CB: CB_op - 0.2
      T: T_op + 1.0
    disturbances:
    - state: CB
      value: 0.5
    - state: T
      value: 2.0
    controller:
      bounds:
        f_max: 10.0
      seom:
        lambda_s: 0.0
  kinetics_minus25_held:
    title: k10, k20, k30 -25 % (operating point held)
    figure: '4.7'
    horizon: 2.0
    initial:
      CA: CA_op - 0.7
      CB: CB_op - 0.2
      T: T_op + 1.0
    plant:
      k10:
        scale: 0.75
      k20:
        scale: 0.75
      k30:
        scale: 0.75
    hold_operating_point: true
    controller:
      bounds:
        f_max: 10.0
  kinetics_plus25_held:
    title: k10, k20, k30 +25 % (operating point held)
    figure: '4.7'
    horizon: 2.0
    initial:
      CA: CA_op - 0.7
      CB: CB_op - 0.2
      T: T_op + 1.0
    plant:
      k10:
        scale: 1.25
      k20:
        scale: 1.25
      k30:
        scale: 1.25
    hold_operating_point: true
    controller:
      bounds:
        f_max: 10.0
  kinetics_minus25:
    title: k10, k20, k30 -25 % (physical change)
    figure: 4.7 (physical)
    horizon: 2.0
    initial:
      CA: CA_op - 0.7
      CB: CB_op - 0.2
      T: T_op + 1.0
    plant:
      k10:
        scale: 0.75
      k20:
        scale: 0.75
      k30:
        scale: 0.75
    controller:
      bounds:
        f_max: 10.0
  kinetics_plus25:
    title: k10, k20, k30 +25 % (physical change)
    figure: 4.7 (physical)
    horizon: 2.0
    initial:
      CA: CA_op - 0.7
      CB: CB_op - 0.2
      T: T_op + 1.0
    plant:
      k10:
        scale: 1.25
      k20:
        scale: 1.25
      k30:
        scale: 1.25
    controller:
      bounds:
        f_max: 10.0
  observer:
    title: sliding observer, only C_B measured, poles -4, -4
    figure: '4.9'
    horizon: 2.0
    initial:
      CA: CA_op - 0.7
      CB: CB_op - 0.2
      T: T_op + 1.0
    controller:
      observer:
        measured: CB
        poles:
        - -4
        - -4
        switching_gain: 2.0
        boundary_layer: 0.05
        initial:
          CA: CA_op - 0.5
          CB: CB_op - 0.2
          T: T_op + 1.3
  delay_minus50:
    title: estimated delay -50 % (observer)
    figure: '4.10'
    horizon: 2.0
    initial:
      CA: CA_op - 0.7
      CB: CB_op - 0.2
      T: T_op + 1.0
    controller:
      predictor:
        delay: 0.005
      observer:
        measured: CB
        poles:
        - -4
        - -4
        switching_gain: 2.0
        boundary_layer: 0.05
        initial:
          CA: CA_op - 0.5
          CB: CB_op - 0.2
          T: T_op + 1.3
  delay_plus50:
    title: estimated delay +50 % (observer)
    figure: '4.10'
    horizon: 2.0
    initial:
      CA: CA_op - 0.7
      CB: CB_op - 0.2
      T: T_op + 1.0
    controller:
      predictor:
        delay: 0.015
      observer:
        measured: CB
        poles:
        - -4
        - -4
        switching_gain: 2.0
        boundary_layer: 0.05
        initial:
          CA: CA_op - 0.5
          CB: CB_op - 0.2
          T: T_op + 1.3
