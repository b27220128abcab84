# (2.2e-302)**100: a 30 000-digit constant; printing it in a message raised ValueError.
smcgen: 1
name: m
parameters: {k: 0.5, n: 3}
states: {x: 1.0, y: 0}
input: {u: 0}
output: x
dynamics:
  x: -(x - x_op) + u + 1e-9*((-(-(-((2.1989307207432652e-302)**100))))*(-(-(abs(u)))))
  y: -y + x - x_op
