smcgen: 1
name: tank
parameters: {lambda: 0.5}
states: {h: 2.0}
input: {q: 1.0}
output: h
dynamics: {h: -lambda*h + q}
