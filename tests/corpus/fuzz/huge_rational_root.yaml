# A fractional power of a 303-digit exact number: SymPy factored it to find exact roots.
smcgen: 1
name: m
parameters: {k: 0.5, n: 3}
states: {x: 1.0, y: 0}
input: {u: 0}
output: x
dynamics:
  x: -(x - x_op) + u + 1e-9*(-(-((1.1641360117732425e-285--296)**((1e-320)-(y)))))
  y: -y + x - x_op
