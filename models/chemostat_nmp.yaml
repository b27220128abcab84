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
description: "Monod + Pirt maintenance; output X is non-minimum phase at D = 0.2 1/h (zero +0.1628 1/h)"
time_unit: h

parameters:        # a bacterium on glucose, within the textbook ranges (docs/models.md)
  Ks: 0.5          # g/L, Monod saturation constant
  Y: 0.5           # g/g, true growth yield Y_X/S (biomass per substrate for growth)
  m: 0.03          # g/(g h), Pirt maintenance coefficient m_S
  Sf: 10.0         # g/L, substrate concentration of the (sterile) feed
  mu_max: 0.6      # 1/h, maximum specific growth rate
  D_s: 0.2         # 1/h, operating dilution rate (residence time 5 h)

# Relative error of mu_max: the plant has mu_max (1 + e_mu); the `uncertainty` section is
# exactly the difference to the nominal model.
uncertain:
  e_mu: {nominal: 0.0, range: [-0.1, 0.1]}

# Steady state at D = 0.2 1/h: mu(S) = D gives S = Ks D/(mu_max - D) = 0.25 g/L, and
# D (Sf - S) = (D/Y + m) X gives X = (Sf - S) D/(D/Y + m) = 4.5348837... g/L (exact).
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

input_limits: [-0.1, 0.1]    # 1/h: D in [0.1, 0.3], well below washout (mu(Sf) = 0.571 1/h)
measured: [X, S]             # X by optical density / biomass probe, S by an online analyser
region:                      # X > 0 and S > 0; L_g h_e > 0 in it (docs/models.md)
  X: [4.0, 4.6]
  S: [0.1, 0.35]

controller:
  scheme: seom_smc
  sample_time: 0.01          # h (36 s): 1/20 of the fast time constant 1/4.82 h

scenarios:
  nominal:
    title: start 0.3 g/L below the steady biomass
    horizon: 20
    initial: {X: X_op - 0.3}
  growth_rate_error:
    # mu_max +10 %: D = 0.185 1/h holds X_op. With mu_max -10 % the plant's highest steady
    # biomass is 4.520 g/L < X_op: no controller can hold X_op there (docs/models.md).
    title: true plant mu_max +10 % (physical change)
    horizon: 20
    initial: {X: X_op - 0.3}
    plant: {e_mu: 0.1}
  substrate_side_stream:
    # +0.02 g/(L h) of substrate (1 % of the feed's substrate load at D = 0.2 1/h): the
    # steady state with X = X_op then needs D = 0.153 1/h. A loss of substrate (the other
    # sign) cannot be rejected: X_op is only 0.014 g/L below the highest steady biomass.
    title: substrate side stream +0.02 g/(L h) from t = 2 h
    horizon: 20
    disturbances:
      - {state: S, value: 0.02, from: 2.0}
  setpoint_step:
    # downward: X_op is 0.014 g/L below the highest steady biomass; X_op - 0.1 g/L is
    # the steady state at D = 0.135 1/h
    title: biomass setpoint -0.1 g/L at t = 1 h
    horizon: 20
    setpoint: {value: -0.1, at: 1.0}
  measurement_noise:
    # one noise_std for every measured value (X and S are both in g/L)
    title: measurement noise sigma = 0.02 g/L on X and S
    horizon: 20
    initial: {X: X_op - 0.3}
    measurement: {noise_std: 0.02, seed: 1}
