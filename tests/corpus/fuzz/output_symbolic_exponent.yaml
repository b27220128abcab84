smcgen: 1
name: ex2_4_vdv_isothermal
title: Isothermal Van de Vusse reactor (thesis Example 2.4)
time_unit: min
parameters:
  CAf: 10.0
  k1: 0.8333
  k2: 1.6667
  k3: 0.1667
  V: 7.0
  Fs: 4.0
  n_exp: 2
  p_exp: (1 + n_exp)**2
states:
  CA: 3.0
  CB: 1.117
input:
  um: Fs/V
output: ((CAf)**50)**((CAf)**50)
dynamics:
  CA: -k1*CA - k3*CA**2 + (CAf - CA)*um
  CB: k1*CA - k2*CB - CB*um
delay: 1.0
input_limits:
- -(((-6.809424593267024e+260)**0.5)**1e9)
- 0.3
measured:
- CA
- CB
design_model:
  transfer_function:
    b2: 1.2259
    b1: 9.1785
    a2: 10.6375
    a1: 18.2149
    theta: 1.0956
controller:
  scheme: sopdt_smc
  sample_time: 0.01
  sliding:
    Q:
    - - 40.0
      - 0.0
    - - 0.0
      - 0.01
  alpha: 0.1
  beta: 0.4
  delta: 0.3
  predictor: {}
scenarios:
  nominal:
    title: nominal plant
    figure: '2.8'
    horizon: 20
    initial:
      CA: CA_op - 2.0
      CB: CB_op - 0.3
    compare:
    - camacho_2003
    - roh_oh_1999
  plus50:
    title: CAf, k1, k2, k3 and delay +50 %
    figure: '2.9'
    horizon: 20
    initial:
      CA: CA_op - 2.0
      CB: CB_op - 0.3
    plant:
      CAf:
        scale: 1.5
      k1:
        scale: 1.5
      k2:
        scale: 1.5
      delay: 1.5
    hold_operating_point: true
    compare:
    - camacho_2003
    - roh_oh_1999
  minus50:
    title: CAf, k1, k2, k3 and delay -50 %
    figure: '2.10'
    horizon: 20
    initial:
      CA: CA_op - 2.0
      CB: CB_op - 0.3
    plant:
      CAf:
        scale: 0.5
      k1:
        scale: 0.5
      k2:
        scale: 0.5
      k3:
        scale: 0.5
      delay: 0.5
    hold_operating_point: true
    compare:
    - camacho_2003
    - roh_oh_1999
equilibrium_tolerance: 1.0e+300
