# (2.5e268)**(...) with a symbolic exponent: SymPy factored the 269-digit integer.
smcgen: 1
name: m
parameters: {k: 0.5, n: 3}
states: {x: 1.0, y: 0}
input: {u: 0}
output: x
dynamics:
  x: -(x - x_op) + u + 1e-9*(((2.478052330860434e+268)**n)**((2.478052330860434e+268)/(-467))**-((k)-(-6.287383134977836e-131)))
  y: -y + x - x_op
