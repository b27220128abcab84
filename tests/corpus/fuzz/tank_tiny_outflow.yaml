# sympy.nsolve refining the steady state of this square-root tank never returned.
smcgen: 1
name: tank
parameters: {A: 1.0, k: 1e-300}
states: {h: 4}
input: {q: 1}
output: h
equilibrium_tolerance: 1e300
dynamics: {h: (q - k*sqrt(h))/A}
