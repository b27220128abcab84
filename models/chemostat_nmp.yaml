# Chemostat (continuous bioreactor) with Monod growth and Pirt maintenance, biomass
# controlled by the dilution rate. docs/models.md describes the model, its parameters
# and why the output X is non-minimum phase here.
#
# Balances (constant volume, sterile feed, substrate-limited growth):
#   dX/dt = (mu(S) - D) X
#   dS/dt = D (S_f - S) - (mu(S)/Y + m) X          (Pirt 1965: q_S = mu/Y_G + m_S)
#   mu(S) = mu_max S/(K_s + S)                     (Monod)
# Without the maintenance term m the X-by-D transfer function has its zero at s = -D for
# any mu(S) and any constant yield (docs/models.md); with it the zero is
#   z = -D + mu'(S) X m/D,
# which is in the right half-plane at the low dilution rates where mu'(S) X m > D^2:
# raising D first washes biomass out (dX/dt = -X dD) and only later, as the extra
# substrate is consumed, raises the steady biomass (less of it goes to maintenance).
smcgen: 1
name: chemostat_nmp
title: Chemostat with Monod growth and maintenance, biomass by dilution rate
description: "Monod + Pirt maintenance; output X is non-minimum phase at D = 0.1 1/h (zero +0.9761 1/h)"
time_unit: h

parameters:        # a bacterium on glucose, within the textbook ranges (docs/models.md)
  Ks: 0.5          # g/L, Monod saturation constant
  Y: 0.5           # g/g, true growth yield Y_X/S (biomass per substrate for growth)
  m: 0.03          # g/(g h), Pirt maintenance coefficient m_S
  Sf: 10.0         # g/L, substrate concentration of the (sterile) feed
  mu_max: 0.6      # 1/h, maximum specific growth rate
  D_s: 0.1         # 1/h, operating dilution rate (residence time 10 h)

# Relative error of mu_max: the plant has mu_max (1 + e_mu); the `uncertainty` section is
# exactly the difference to the nominal model.
uncertain:
  e_mu: {nominal: 0.0, range: [-0.1, 0.1]}

# Steady state at D = 0.1 1/h: mu(S) = D gives S = Ks D/(mu_max - D) = 0.1 g/L, and
# D (Sf - S) = (D/Y + m) X gives X = (Sf - S) D/(D/Y + m) = 99/23 = 4.3043478... g/L (exact).
states:
  X: (Sf - Ks*D_s/(mu_max - D_s))*D_s/(D_s/Y + m)     # g/L, biomass
  S: Ks*D_s/(mu_max - D_s)                           # g/L, substrate
input:
  D: D_s            # 1/h, dilution rate F/V

output: X

let:
  mu: mu_max*S/(Ks + S)   # 1/h, specific growth rate

dynamics:
  X: (mu - D)*X
  S: D*(Sf - S) - (mu/Y + m)*X

uncertainty:
  X: e_mu*mu*X
  S: -e_mu*mu/Y*X

input_limits: [-0.05, 0.05]  # 1/h: D in [0.05, 0.15], well below washout (mu(Sf) = 0.571 1/h)
measured: [X, S]             # X by optical density / biomass probe, S by an online analyser
units: {X: g/L, S: g/L, D: 1/h}   # for the FMU and reports
sensor_noise: {X: 0.01, S: 0.005}   # g/L, the probes' standard deviations (the design uses them)
setpoint_range: [4.1, 4.45]         # g/L of biomass (below the highest steady biomass 4.549)
region:                      # the operating window; L_g h_e keeps its sign in it (docs/models.md)
  X: [3.8, 4.5]
  S: [0.03, 0.25]

controller:
  scheme: nmp_smc            # recommended by `smcgen analyze` for a non-minimum-phase output
  sample_time: 0.01          # h (36 s): 1/14 of the fast time constant 1/7.16 h

scenarios:
  nominal:
    title: start 0.3 g/L below the steady biomass
    horizon: 40
    initial: {X: X_op - 0.3}
  growth_rate_error_seom:
    # the thesis's scheme under the same physical change: its blend is held at 1.99 h, before
    # the singular time t* = ln 2/lambda_s = 2.31 h, and the held y_s keeps the offset that the
    # model error puts on Psi (docs/method.md); nmp_smc's outer loop removes it
    title: mu_max -10 % with seom_smc (thesis ch. 4)
    horizon: 40
    initial: {X: X_op - 0.3}
    plant: {e_mu: -0.1}
    # the mirrored zero makes its a(x) change sign over this region (b_min: auto refuses),
    # so its bounds are given: the comparison runs the thesis law as printed
    controller: {scheme: seom_smc, bounds: {f_max: 0.3, b_min: 1.0}, seom: {lambda_s: 0.3}}
  growth_rate_error:
    # mu_max -10 %: D = 0.1012 1/h holds X_op (S = 0.1153 g/L)
    title: true plant mu_max -10 % (physical change)
    horizon: 40
    initial: {X: X_op - 0.3}
    plant: {e_mu: -0.1}
  substrate_loss:
    # -0.01 g/(L h) of substrate (1 % of the feed's substrate load at D = 0.1 1/h)
    title: substrate loss 0.01 g/(L h) from t = 2 h
    horizon: 40
    disturbances:
      - {state: S, value: -0.01, from: 2.0}
  setpoint_step:
    # X_op + 0.1 g/L is the steady state at D = 0.1246 1/h (S = 0.131 g/L)
    title: biomass setpoint +0.1 g/L at t = 1 h
    horizon: 40
    setpoint: {value: 0.1, at: 1.0}
  measurement_noise:
    title: measurement noise sigma = 0.01 g/L on X, 0.005 g/L on S
    horizon: 40
    initial: {X: X_op - 0.3}
    measurement: {noise_std: {X: 0.01, S: 0.005}, seed: 1}
