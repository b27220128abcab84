# Isothermal CSTR A <-> B -> C of Kravaris & Palanki (1988), thesis chapter 5 (5.52-5.59).
# Dimensionless; x1, x2, x3 are the concentrations of A, B, C; the input is the
# molar feed rate of B. Written in absolute form; the thesis's deviation form
# (5.52) follows from it. The steady state at u_d = 1 is x1 = 0.34671,
# x2 = 0.87960, x3 = Da3 x2^2 = 0.77370 (the thesis prints 0.8796 for x3, a typo).
smcgen: 1
name: ch5_cstr
title: Isothermal CSTR A<->B->C of Kravaris and Palanki (thesis ch. 5)
time_unit: dimensionless time

parameters:
  Da1: 3.0
  Da2: 0.5
  Da3: 1.0

uncertain:
  e_f: {nominal: 0.05, range: [0.04, 0.06]}   # first-order side reaction of B (5.58)
  e_g: {nominal: 0.3, range: [0.3, 0.3]}      # error in the feed rate of B (5.59)

states:
  x1: 0.3467
  x2: 0.8796
  x3: 0.7737
input:
  u: 1.0

output: x3

dynamics:
  x1: 1 - x1 - Da1*x1 + Da2*x2**2
  x2: -x2 + Da1*x1 - Da2*x2**2 - Da3*x2**2 + u
  x3: -x3 + Da3*x2**2

uncertainty:
  x2: -e_f*(x2 - x2_op) + e_g*(u - u_op)

input_limits: [-5, 5]
measured: [x3]
region:
  x1: [0.0, 1.0]
  x2: [0.2, 1.5]
  x3: [0.0, 1.5]
