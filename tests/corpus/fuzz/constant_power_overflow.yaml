# A constant power that overflows a double raised OverflowError.
smcgen: 1
name: m
parameters: {k: 0.5, n: 3}
states: {x: 1.0, y: 0}
input: {u: 0}
output: x
dynamics:
  x: -(x - x_op) + u + 1e-9*(-(-((((1e-320)**-1)+((1)**(1000000000.0)))**-1)))
  y: -y + x - x_op
