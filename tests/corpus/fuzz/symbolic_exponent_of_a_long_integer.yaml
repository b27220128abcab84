# (-4.39e16**u)**100 at rational test points: SymPy factored 4.39e16 to find exact roots.
smcgen: 1
name: m
parameters: {k: 0.5, n: 3}
states: {x: 1.0, y: 0}
input: {u: 0}
output: x
dynamics:
  x: -(x - x_op) + u + 1e-9*(-(-(-((-4.3930804490985256e+16**u)**100))))
  y: -y + x - x_op
