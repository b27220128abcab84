# sign(y) at y = 0: its slope DiracDelta(0) in the Jacobian raised TypeError.
smcgen: 1
name: m
parameters: {k: 0.5, n: 3}
states: {x: 1.0, y: 0}
input: {u: 0}
output: x
dynamics:
  x: -(x - x_op) + u + 1e-9*(-(-(sign(y))-(k)*(y)))
  y: -y + x - x_op
