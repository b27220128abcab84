# ((5e-324)**50)**100: exact, a constant with 1.6 million digits.
smcgen: 1
name: m
parameters: {k: 0.5, n: 3}
states: {x: 1.0, y: 0}
input: {u: 0}
output: x
dynamics:
  x: -(x - x_op) + u + 1e-9*(-(((5e-324)**50)**100))
  y: -y + x - x_op
