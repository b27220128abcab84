# sqrt(h) at h = 0: the Jacobian is infinite at the operating point.
smcgen: 1
name: tank
parameters: {A: 1.0, k: 0.5}
states: {h: 0.0}
input: {q: 0.0}
output: h
dynamics: {h: (q - k*sqrt(h))/A}
