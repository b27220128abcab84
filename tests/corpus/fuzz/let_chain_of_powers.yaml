# Nested powers through let helpers: degree 50**3; expanding or evaluating it exactly hung.
smcgen: 1
name: m
states: {x: 2.0}
input: {u: 0}
output: x
let:
  a1: x - x_op
  a2: (a1 + 1)**50
  a3: (a2 - 1)**50
  a4: (a3 + 1)**50
dynamics: {x: -(x - x_op) + u + 1e-9*(a4 - 1)}
