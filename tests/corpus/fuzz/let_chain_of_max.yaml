# max() compares its arguments when it is built, in time growing with their size.
smcgen: 1
name: m
states: {x: 2.0}
input: {u: 0}
output: x
let:
  a0: x - x_op
  a1: max(a0, x) + a0
  a2: max(a1, x) + a1
  a3: max(a2, x) + a2
  a4: max(a3, x) + a3
  a5: max(a4, x) + a4
  a6: max(a5, x) + a5
  a7: max(a6, x) + a6
  a8: max(a7, x) + a7
  a9: max(a8, x) + a8
  a10: max(a9, x) + a9
  a11: max(a10, x) + a10
  a12: max(a11, x) + a11
  a13: max(a12, x) + a12
  a14: max(a13, x) + a13
  a15: max(a14, x) + a14
  a16: max(a15, x) + a15
  a17: max(a16, x) + a16
  a18: max(a17, x) + a17
  a19: max(a18, x) + a18
  a20: max(a19, x) + a19
  a21: max(a20, x) + a20
  a22: max(a21, x) + a21
dynamics: {x: -(x - x_op) + u + 1e-9*(a22 - a22)}
