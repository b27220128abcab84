# A term of the balance is not finite at the operating point: to_float raised ValueError.
smcgen: 1
name: ch3_cstr
title: Exothermic CSTR of Ray (thesis ch. 3)
time_unit: min
parameters:
  Da: -0.0
  phi: 0
  B: 8.0
  delta: 0.3
uncertain:
  e_f:
    nominal: 0.2
    range:
    - 0.1
    - 0.3
  e_g:
    nominal: 0.1
    range:
    - 0.1
    - 0.1
states:
  x1: 0.144
  x2: 0.886
input:
  u: 0.0
equilibrium_tolerance: 0.0005
output: x2
let:
  r: Da*(1 - x1)*exp(x2/(1 + x2/phi))
dynamics:
  x1: -x1 + r
  x2: -(1 + delta)*x2 + B*r + delta*u
uncertainty:
  x2: -e_f*(x1 - x1_op) + e_g*u
delay: 0.5
input_limits:
- -10
- 10
region:
  x1:
  - 0.0
  - 0.5
  x2:
  - 0.0
  - 1.5
controller:
  scheme: adaptive_smc
  sample_time: 0.01
  sliding:
    c:
    - 1.0
  beta: 0.05
  gain:
    k0: 1.0
    gamma: 1.0
  bounds:
    f_max: 0.5
    b_min: 0.6667
  predictor:
    delay: 0.5
scenarios:
  nominal:
    title: with the nonlinear predictor
    figure: '3.2'
    horizon: 60
    initial:
      x1: x1_op + 0.4
      x2: x2_op + 0.8
  without_predictor:
    title: without the predictor
    figure: '3.2'
    horizon: 60
    initial:
      x1: x1_op + 0.4
      x2: x2_op + 0.8
    controller:
      predictor: null
  disturbances:
    title: extra disturbances d1 = 0.05, d2 = 0.2 from t = 20
    figure: '3.3'
    horizon: 60
    initial:
      x1: x1_op + 0.4
      x2: x2_op + 0.8
    disturbances:
    - state: x1
      value: 0.05
      from: 20
    - state: x2
      value: 0.2
      from: 20
    controller:
      bounds:
        f_max: 0.7
  disturbances_x0b:
    title: extra disturbances, x(0) = (0.3, -0.3)
    figure: '3.3'
    horizon: 60
    initial:
      x1: x1_op + 0.3
      x2: x2_op - 0.3
    disturbances:
    - state: x1
      value: 0.05
      from: 20
    - state: x2
      value: 0.2
      from: 20
    controller:
      bounds:
        f_max: 0.7
  params_plus25:
    title: Da, phi, B +25 % (physical change)
    figure: '3.4'
    horizon: 60
    initial:
      x1: x1_op + 0.4
      x2: x2_op + 0.8
    plant:
      Da:
        scale: 1.25
      phi:
        scale: 1.25
      B:
        scale: 1.25
  params_minus25:
    title: Da, phi, B -25 % (physical change)
    figure: '3.4'
    horizon: 60
    initial:
      x1: x1_op + 0.4
      x2: x2_op + 0.8
    plant:
      Da:
        scale: 0.75
      phi:
        scale: 0.75
      B:
        scale: 0.75
  params_plus25_held:
    title: Da, phi, B +25 % (operating point held)
    figure: '3.4'
    horizon: 60
    initial:
      x1: x1_op + 0.4
      x2: x2_op + 0.8
    plant:
      Da:
        scale: 1.25
      phi:
        scale: 1.25
      B:
        scale: 1.25
    hold_operating_point: true
  params_minus25_held:
    title: Da, phi, B -25 % (operating point held)
    figure: '3.4'
    horizon: 60
    initial:
      x1: x1_op + 0.4
      x2: x2_op + 0.8
    plant:
      Da:
        scale: 0.75
      phi:
        scale: 0.75
      B:
        scale: 0.75
    hold_operating_point: true
  delay_minus10:
    title: estimated delay 10 % short (0.9 theta)
    figure: '3.5'
    horizon: 60
    initial:
      x1: x1_op + 0.4
      x2: x2_op + 0.8
    controller:
      predictor:
        delay: 0.45
  delay_plus10:
    title: estimated delay 10 % long (1.1 theta)
    figure: '3.5'
    horizon: 60
    initial:
      x1: x1_op + 0.4
      x2: x2_op + 0.8
    controller:
      predictor:
        delay: 0.55
  params_plus25_beta001:
    title: Da, phi, B +25 % (physical), beta = 0.01
    figure: '3.4'
    horizon: 60
    initial:
      x1: x1_op + 0.4
      x2: x2_op + 0.8
    plant:
      Da:
        scale: 1.25
      phi:
        scale: 1.25
      B:
        scale: 1.25
    controller:
      beta: 0.01
  params_minus25_beta001:
    title: Da, phi, B -25 % (physical), beta = 0.01
    figure: '3.4'
    horizon: 60
    initial:
      x1: x1_op + 0.4
      x2: x2_op + 0.8
    plant:
      Da:
        scale: 0.75
      phi:
        scale: 0.75
      B:
        scale: 0.75
    controller:
      beta: 0.01
