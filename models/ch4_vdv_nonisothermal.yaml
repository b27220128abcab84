# Nonisothermal Van de Vusse reactor, thesis chapter 4 (eqs. 4.41-4.51, Table 4.1).
# Units: hours, mol/L, K, kJ. The input is the dilution rate um = F/V [1/h].
smcgen: 1
name: ch4_vdv_nonisothermal
title: Nonisothermal Van de Vusse reactor (thesis ch. 4)
time_unit: h

parameters:
  k10: 1.287e12     # 1/h
  k20: 1.287e12     # 1/h
  k30: 9.043e9      # L/(mol h)
  E1R: 9758.3       # K
  E2R: 9758.3       # K
  E3R: 8560.0       # K
  dH1: 4.2          # kJ/mol
  dH2: -11.0        # kJ/mol
  dH3: -41.85       # kJ/mol
  rho: 0.9342       # kg/L
  Cp: 3.01          # kJ/(kg K)
  # Qs < 0 is cooling and enters as +Qs/(rho Cp) (docs/method.md, Conventions and thesis errata)
  Qs: -451.509      # kJ/(L h)
  CA0: 5.0          # mol/L, feed concentration of A
  T0: 403.15        # K, feed temperature

uncertain:
  e_f: {nominal: 0.2, range: [0.1, 0.3]}   # unmodelled first-order side reaction of A (4.49)
  e_g: {nominal: 0.3, range: [0.2, 0.4]}   # error in the measured inlet flow (4.50)

states:             # operating point (thesis §4.2); an equilibrium to ~1e-5 relative
  CA: 1.25
  CB: 0.90
  T: 407.15
input:
  um: 19.5218

output: CB

let:
  k1: k10*exp(-E1R/T)
  k2: k20*exp(-E2R/T)
  k3: k30*exp(-E3R/T)

dynamics:           # (4.44)
  CA: -k1*CA - k3*CA**2 + (CA0 - CA)*um
  CB: k1*CA - k2*CB - CB*um
  T: (-dH1*k1*CA - dH2*k2*CB - dH3*k3*CA**2 + Qs)/(rho*Cp) + (T0 - T)*um

uncertainty:        # Δf = [-e_f x1, 0, 0], Δg = e_g [1, 1, 1]  (4.49)-(4.50)
  CA: -e_f*(CA - CA_op) + e_g*(um - um_op)
  CB: e_g*(um - um_op)
  T: e_g*(um - um_op)

delay: 0.01                      # h
input_limits: [-19.5218, 19.5218]  # |u| <= u_d keeps F >= 0 (docs/method.md, seom_smc)
measured: [CA, CB, T]           # all three; the observer scenarios use only CB
region:                          # operating region for the uncertainty bounds
  CA: [0.5, 2.0]
  CB: [0.6, 1.1]
  T: [400.0, 412.0]

controller:                   # thesis §4.2
  scheme: seom_smc
  sample_time: 1.0e-4         # h; 5e-4 already chatters, 1e-3 diverges (docs/method.md, seom_smc)
  sliding: {c: [1.0]}
  beta: 0.01
  # the thesis law as printed: no dead zone, leakage or integral action, |delta| weight 1
  gain: {k0: 1.0, gamma: 1.0, leakage: 0, dead_zone: 0, kappa: 1.0}
  bounds: {f_max: 7.0, b_min: 0.3}
  predictor: {delay: 0.01, form: thesis}   # (3.20)
  integral: null
  seom: {zeros: auto, shift: [0.2, 2.0], lambda_s: 0.3, samples: 200}

# Scenarios of thesis §4.2; x(0) = (-0.7, -0.2, 1.0) in deviations from the operating point.
# Horizon 2 h as in the thesis: the SEOM loses its b_min margin at ~1.4 h and becomes
# singular at 2.31 h (`smcgen analyze`); the closed loops have settled well before.
scenarios:
  open_loop_corner_hi_hi:
    title: open loop, e_f = 0.3, e_g = 0.4
    figure: "4.3"
    open_loop: true
    horizon: 0.5
    initial: {CA: CA_op - 0.7, CB: CB_op - 0.2, T: T_op + 1.0}
    plant: {e_f: 0.3, e_g: 0.4}
  open_loop_corner_lo_hi:
    title: open loop, e_f = 0.1, e_g = 0.4
    figure: "4.3"
    open_loop: true
    horizon: 0.5
    initial: {CA: CA_op - 0.7, CB: CB_op - 0.2, T: T_op + 1.0}
    plant: {e_f: 0.1, e_g: 0.4}
  open_loop_corner_hi_lo:
    title: open loop, e_f = 0.3, e_g = 0.2
    figure: "4.3"
    open_loop: true
    horizon: 0.5
    initial: {CA: CA_op - 0.7, CB: CB_op - 0.2, T: T_op + 1.0}
    plant: {e_f: 0.3, e_g: 0.2}
  open_loop_corner_lo_lo:
    title: open loop, e_f = 0.1, e_g = 0.2
    figure: "4.3"
    open_loop: true
    horizon: 0.5
    initial: {CA: CA_op - 0.7, CB: CB_op - 0.2, T: T_op + 1.0}
    plant: {e_f: 0.1, e_g: 0.2}
  open_loop_seom:
    title: open loop, y_s for lambda_s = 5, 15, 30
    figure: "4.4"
    open_loop: true
    horizon: 0.5
    initial: {CA: CA_op - 0.7, CB: CB_op - 0.2, T: T_op + 1.0}
    seom_lambdas: [5, 15, 30]
  nominal:
    title: with the nonlinear predictor
    figure: "4.5"
    horizon: 2.0
    initial: {CA: CA_op - 0.7, CB: CB_op - 0.2, T: T_op + 1.0}
  without_predictor:
    title: without the predictor
    figure: "4.5"
    horizon: 2.0
    initial: {CA: CA_op - 0.7, CB: CB_op - 0.2, T: T_op + 1.0}
    controller: {predictor: null}
  corner_hi_hi:
    title: e_f = 0.3, e_g = 0.4
    figure: "4.5 (uncertainty corners)"
    horizon: 2.0
    initial: {CA: CA_op - 0.7, CB: CB_op - 0.2, T: T_op + 1.0}
    plant: {e_f: 0.3, e_g: 0.4}
  corner_lo_hi:
    title: e_f = 0.1, e_g = 0.4
    figure: "4.5 (uncertainty corners)"
    horizon: 2.0
    initial: {CA: CA_op - 0.7, CB: CB_op - 0.2, T: T_op + 1.0}
    plant: {e_f: 0.1, e_g: 0.4}
  corner_hi_lo:
    title: e_f = 0.3, e_g = 0.2
    figure: "4.5 (uncertainty corners)"
    horizon: 2.0
    initial: {CA: CA_op - 0.7, CB: CB_op - 0.2, T: T_op + 1.0}
    plant: {e_f: 0.3, e_g: 0.2}
  corner_lo_lo:
    title: e_f = 0.1, e_g = 0.2
    figure: "4.5 (uncertainty corners)"
    horizon: 2.0
    initial: {CA: CA_op - 0.7, CB: CB_op - 0.2, T: T_op + 1.0}
    plant: {e_f: 0.1, e_g: 0.2}
  disturbances_ys:
    title: disturbances d1 = 0.5, d2 = 2, SMC on y_s
    figure: "4.6"
    horizon: 2.0
    initial: {CA: CA_op - 0.7, CB: CB_op - 0.2, T: T_op + 1.0}
    disturbances:
      - {state: CB, value: 0.5}
      - {state: T, value: 2.0}
    controller: {bounds: {f_max: 10.0}}
  disturbances_ye:
    title: disturbances d1 = 0.5, d2 = 2, SMC on y_e
    figure: "4.6"
    horizon: 2.0
    initial: {CA: CA_op - 0.7, CB: CB_op - 0.2, T: T_op + 1.0}
    disturbances:
      - {state: CB, value: 0.5}
      - {state: T, value: 2.0}
    controller: {bounds: {f_max: 10.0}, seom: {lambda_s: 0.0}}
  kinetics_minus25_held:
    title: k10, k20, k30 -25 % (operating point held)
    figure: "4.7"
    horizon: 2.0
    initial: {CA: CA_op - 0.7, CB: CB_op - 0.2, T: T_op + 1.0}
    plant: {k10: {scale: 0.75}, k20: {scale: 0.75}, k30: {scale: 0.75}}
    hold_operating_point: true
    controller: {bounds: {f_max: 10.0}}
  kinetics_plus25_held:
    title: k10, k20, k30 +25 % (operating point held)
    figure: "4.7"
    horizon: 2.0
    initial: {CA: CA_op - 0.7, CB: CB_op - 0.2, T: T_op + 1.0}
    plant: {k10: {scale: 1.25}, k20: {scale: 1.25}, k30: {scale: 1.25}}
    hold_operating_point: true
    controller: {bounds: {f_max: 10.0}}
  kinetics_minus25:
    title: k10, k20, k30 -25 % (physical change)
    figure: "4.7 (physical)"
    horizon: 2.0
    initial: {CA: CA_op - 0.7, CB: CB_op - 0.2, T: T_op + 1.0}
    plant: {k10: {scale: 0.75}, k20: {scale: 0.75}, k30: {scale: 0.75}}
    controller: {bounds: {f_max: 10.0}}
  kinetics_plus25:
    title: k10, k20, k30 +25 % (physical change)
    figure: "4.7 (physical)"
    horizon: 2.0
    initial: {CA: CA_op - 0.7, CB: CB_op - 0.2, T: T_op + 1.0}
    plant: {k10: {scale: 1.25}, k20: {scale: 1.25}, k30: {scale: 1.25}}
    controller: {bounds: {f_max: 10.0}}
  observer:
    title: sliding observer, only C_B measured, poles -4, -4
    figure: "4.9"
    horizon: 2.0
    initial: {CA: CA_op - 0.7, CB: CB_op - 0.2, T: T_op + 1.0}
    controller:
      observer: {measured: CB, poles: [-4, -4], switching_gain: 2.0, boundary_layer: 0.05,
                 initial: {CA: CA_op - 0.5, CB: CB_op - 0.2, T: T_op + 1.3}}
  delay_minus50:
    title: estimated delay -50 % (observer)
    figure: "4.10"
    horizon: 2.0
    initial: {CA: CA_op - 0.7, CB: CB_op - 0.2, T: T_op + 1.0}
    controller:
      predictor: {delay: 0.005}
      observer: {measured: CB, poles: [-4, -4], switching_gain: 2.0, boundary_layer: 0.05,
                 initial: {CA: CA_op - 0.5, CB: CB_op - 0.2, T: T_op + 1.3}}
  delay_plus50:
    title: estimated delay +50 % (observer)
    figure: "4.10"
    horizon: 2.0
    initial: {CA: CA_op - 0.7, CB: CB_op - 0.2, T: T_op + 1.0}
    controller:
      predictor: {delay: 0.015}
      observer: {measured: CB, poles: [-4, -4], switching_gain: 2.0, boundary_layer: 0.05,
                 initial: {CA: CA_op - 0.5, CB: CB_op - 0.2, T: T_op + 1.3}}
