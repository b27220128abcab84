# Exothermic first-order CSTR A -> B with a cooling jacket, at its MIDDLE (open-loop
# unstable) steady state. Parameter set of the classic textbook CSTR of Seborg, Edgar &
# Mellichamp, Process Dynamics and Control (the exothermic CSTR example also used by
# Bequette and by many MPC benchmarks); docs/models.md describes the model and its
# operating point.
#
# Balances (V constant, rho and Cp constant, jacket temperature T_c manipulated):
#   dC_A/dt = q/V (C_Af - C_A) - k(T) C_A
#   dT/dt   = q/V (T_f - T) + (-dH)/(rho Cp) k(T) C_A + UA/(V rho Cp) (T_c - T)
#   k(T)    = k0 exp(-E/(R T))
# At T_c = 300 K the heat balance has three steady states: T = 324.475 K (stable),
# 350.0055 K (the middle one, a saddle: poles -0.454 and +2.834 1/min) and 369.705 K
# (unstable focus). This model sits on the middle one.
smcgen: 1
name: cstr_unstable
title: Exothermic CSTR at its open-loop unstable middle steady state
description: Seborg/Bequette exothermic CSTR, jacket temperature manipulated, T measured and controlled
time_unit: min

parameters:
  q: 100.0          # L/min, feed (= outlet) flow
  V: 100.0          # L, reactor volume
  CAf: 1.0          # mol/L, feed concentration of A
  Tf: 350.0         # K, feed temperature
  rho: 1000.0       # g/L, density of the reacting mixture
  Cp: 0.239         # J/(g K), heat capacity
  dH: -5.0e4        # J/mol, heat of reaction (exothermic)
  ER: 8750.0        # K, activation energy over the gas constant E/R
  k0: 7.2e10        # 1/min, pre-exponential factor
  UA: 5.0e4         # J/(min K), jacket heat-transfer coefficient times area

# Relative errors of the two least certain numbers: the plant has UA (1 + e_UA) and
# k0 (1 + e_k0). The design model is the nominal one (e = 0); the `uncertainty` section
# below is exactly the difference, so the plant of a scenario is the physical model with
# the changed UA and k0.
uncertain:
  e_UA: {nominal: 0.0, range: [-0.2, 0.2]}    # fouling / coolant-flow changes: UA +-20 %
  e_k0: {nominal: 0.0, range: [-0.1, 0.1]}    # catalyst activity / kinetics: k0 +-10 %

# The middle steady state at T_c = 300 K, to 10 significant digits (an equilibrium to
# ~1e-10 of the largest term of each balance).
states:
  CA: 0.4999182860   # mol/L
  T: 350.0055287     # K
input:
  Tc: 300.0          # K, jacket (coolant) temperature

output: T

let:
  k: k0*exp(-ER/T)   # 1/min, rate constant

dynamics:
  CA: q/V*(CAf - CA) - k*CA
  T: q/V*(Tf - T) + (-dH)/(rho*Cp)*k*CA + UA/(V*rho*Cp)*(Tc - T)

uncertainty:
  CA: -e_k0*k*CA
  T: e_k0*(-dH)/(rho*Cp)*k*CA + e_UA*UA/(V*rho*Cp)*(Tc - T)

delay: 0.1                   # min: jacket/coolant-loop transport lag and sensor lag
input_limits: [-30, 30]      # K: T_c in [270, 330] K, a chilled-glycol jacket (docs/models.md)
measured: [CA, T]            # T by a thermocouple, C_A by an online analyser
units: {CA: mol/L, T: K, Tc: K}   # for the FMU and reports
sensor_noise: {CA: 0.002, T: 0.2}   # mol/L, K: the sensors' standard deviations
setpoint_range: [345.0, 355.0]      # K: the reactor temperatures operators may ask for
region:                      # between the lower (324.5 K) and upper (369.7 K) steady states
  CA: [0.3, 0.7]
  T: [340.0, 360.0]

controller:
  scheme: adaptive_smc
  sample_time: 0.01          # min (0.6 s): 1/35 of the unstable time constant 1/2.83 min

scenarios:
  nominal:
    title: start 2 K above the middle steady state
    horizon: 10
    initial: {T: T_op + 2.0}
  fouling_and_kinetics:
    # a physical change inside the design box: the plant drifts +15.7 K/min at the operating
    # point. At the box's worst corner (UA -20 %, k0 +10 %: +31.4 K/min) full cooling from
    # t = theta only just holds T, so a feedback controller is too late (docs/models.md).
    title: true plant UA -10 % (jacket fouling), k0 +5 % (physical change)
    horizon: 10
    plant: {e_UA: -0.1, e_k0: 0.05}
  feed_temperature:
    title: feed temperature +5 K from t = 2 min (dT/dt += q/V * 5 K)
    horizon: 10
    disturbances:
      - {state: T, value: 5.0, from: 2.0}
  setpoint_step:
    title: reactor temperature setpoint +2 K at t = 1 min
    horizon: 10
    setpoint: {value: 2.0, at: 1.0}
  measurement_noise:
    # the sensors' declared noise (sensor_noise above)
    title: measurement noise sigma = 0.2 K on T, 0.002 mol/L on C_A
    horizon: 10
    initial: {T: T_op + 2.0}
    measurement: {noise_std: {CA: 0.002, T: 0.2}, seed: 1}
