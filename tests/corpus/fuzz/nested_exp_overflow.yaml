# exp(exp(exp(x))) at x = 10: exact evaluation of a number with 10**9565 digits.
smcgen: 1
name: m
states: {x: 10.0}
input: {u: 0}
output: x
dynamics: {x: -(x - x_op) + u + 1e-300*exp(exp(exp(x)))}
