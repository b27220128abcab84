"""Names of the baseline controllers, for the model loader to check ``compare:`` lists
without importing the controllers (and SciPy)."""

__all__ = ["BASELINES", "MATRIX_BASELINES"]

#: Baselines of a SISO process (``compare:`` of its scenarios).
BASELINES = ("camacho_2000", "camacho_2003", "pi_blt", "roh_oh_1999", "pidsmc")
#: Multi-loop baselines of an n×n transfer matrix (diagonal pairing).
MATRIX_BASELINES = ("pi_blt", "pi_sequential", "camacho_rojas_2000")
