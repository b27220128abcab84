# A high power of a sum of states: expanding it gives 176 851 terms, beyond
# MAX_EXPANDED_TERMS; the equilibrium scale and the analysis do without the expansion.
smcgen: 1
name: m
states: {x: 0, y: 0, z: 0}
input: {u: 0}
output: x
dynamics: {x: -x + u + 1e-9*((x + y + z + 1)**100 - 1), y: -y, z: -z}
equilibrium_tolerance: 1.0e-6
