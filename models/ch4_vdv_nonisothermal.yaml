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
  Qs: -451.509      # kJ/(L h); < 0 is cooling, enters as +Qs/(rho Cp) (SPEC, Conventions)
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
input_limits: [-19.5218, 19.5218]  # |u| <= u_d keeps F >= 0 (SPEC, Conventions)
measured: [CB]
region:                          # operating region for the uncertainty bounds
  CA: [0.5, 2.0]
  CB: [0.6, 1.1]
  T: [400.0, 412.0]
