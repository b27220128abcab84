# A parameter as the exponent of a constant power: 3**n with n = 1e9 used to be computed
# exactly (a 477-million-digit integer).
smcgen: 1
name: m
states: {x: 2.0}
input: {u: 0}
output: x
parameters: {n: 1000000000, m: 3**n}
dynamics: {x: -x + x_op + u}
