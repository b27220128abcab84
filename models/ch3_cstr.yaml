# Exothermic CSTR of Ray (1981), thesis chapter 3 (eqs. 3.29-3.34).
# Dimensionless: x1 = conversion, x2 = temperature; the thesis writes the model in
# deviations from (x1d, x2d); here it is written in absolute form, which smcgen
# shifts itself, so that a parameter change in a scenario moves the equilibrium
# physically (model-format.md §4).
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

states:           # the lowest of the three steady states at u = 0 (SPEC, Conventions)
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
input_limits: [-10, 10]     # the thesis gives none; about 7 is needed (SPEC, Conventions)
region:
  x1: [0.0, 0.5]
  x2: [0.0, 1.5]
