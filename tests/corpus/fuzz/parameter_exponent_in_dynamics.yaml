# A parameter as the exponent of a state: the nominal value is substituted before the check.
smcgen: 1
name: m
states: {x: 2.0}
input: {u: 0}
output: x
parameters: {n: 1000000000}
dynamics: {x: -(x - x_op) + u + 1e-9*(x + 1)**n}
