"""Safety limits of the synthesized controllers: measurement window, gain bound, sizes.

Every number here is documented in docs/security.md; the generated C and the Python
references read them from the :class:`~smcgen.ir.ControllerLaw` (``arrays["YLO"]``,
``arrays["YHI"]``, ``constants["KMIN"]``, ``constants["KMAX"]``), so both engines guard
identically.

- **Measurement window.** A measured value outside its window is flagged
  (``STATUS_BAD_MEASUREMENT``) and the last command is held; the adaptive gain and the
  integral states do not move on such a sample. With a declared ``region`` the window is
  the region widened by :data:`REGION_MARGIN` of its width on each side (a measurement
  there is physically implausible for the process the controller was designed for:
  a sensor fault or a spike). Without a region, a state with a non-zero operating value
  gets ±:data:`FALLBACK_RANGE` × |operating value|; a state at operating value 0 has no
  scale and is checked for finiteness only (``analyze`` says so; declare a region).
- **Adaptive gain.** k̂ (3.22) is projected onto [k_min, k_max] after every update.
  k_min = 0 (3.22 needs k̂ ≥ 0). k_max defaults to max(k̂(0), 1/T_s): with the sample time
  T_s the discrete reaching dynamics δ_{k+1} ≈ (1 − k̂ T_s) δ_k stop contracting above
  k̂ = 2/T_s, so a larger gain only amplifies noise and spikes.
- **Sizes.** The ring buffers of the predictor live in the caller's ``NAME_state`` (often
  on the stack): at most :data:`MAX_BUFFER_SAMPLES` samples of delay. The predictor's RK4
  integration unrolls its sub-steps in the emitted C: at most :data:`MAX_RK4_SUBSTEPS`
  per sample; a faster plant pole needs a smaller sample time.
"""
from __future__ import annotations

import sys

from smcgen.errors import SynthesisError

__all__ = ["NO_BOUND", "REGION_MARGIN", "FALLBACK_RANGE", "MAX_BUFFER_SAMPLES", "MAX_RK4_SUBSTEPS",
           "K_MIN", "measurement_window", "default_k_max", "check_buffer", "check_substeps"]

#: The window of a measured state is its region widened by this fraction of its width.
REGION_MARGIN = 1.0
#: Without a region: |X - X_op| <= FALLBACK_RANGE * |X_op|.
FALLBACK_RANGE = 10.0
#: Longest predictor/delay ring buffer, in samples.
MAX_BUFFER_SAMPLES = 20_000
#: Most RK4 sub-steps per sample unrolled into the emitted predictor/observer.
MAX_RK4_SUBSTEPS = 64
#: Lower bound of the adaptive gain (3.22: k^ >= 0).
K_MIN = 0.0
#: "No bound" as a finite double (printable in C; every finite measurement is inside).
#: "no bound": the largest double (a window or range that only finiteness limits).
NO_BOUND = sys.float_info.max
_NO_BOUND = NO_BOUND


def measurement_window(op: float, region: tuple | None) -> tuple[float, float]:
    """(low, high) of the deviation X - X_op accepted for a measured state.

    Examples
    --------
    >>> measurement_window(0.886, (0.0, 1.5))      # region widened by its width
    (-2.386, 2.114)
    >>> measurement_window(400.0, None)
    (-4000.0, 4000.0)
    >>> measurement_window(0.0, None)                # no scale: finiteness only
    (-1.7976931348623157e+308, 1.7976931348623157e+308)
    """
    if region is not None:
        lo, hi = float(region[0]), float(region[1])
        w = REGION_MARGIN * (hi - lo)
        return (lo - w - op, hi + w - op)
    if op != 0.0:
        r = FALLBACK_RANGE * abs(op)
        return (-r, r)
    return (-_NO_BOUND, _NO_BOUND)


def output_window(scale: float) -> tuple[float, float]:
    """(low, high) of the output deviation of a transfer-function model: ±FALLBACK_RANGE
    times ``scale``, the largest steady-state output deviation the input range can reach
    (|K| times the largest |input limit|)."""
    r = FALLBACK_RANGE * scale
    return (-r, r) if 0 < r < _NO_BOUND else (-_NO_BOUND, _NO_BOUND)


def default_k_max(k0: float, ts: float) -> float:
    """max(k̂(0), 1/T_s): see the module docstring."""
    return max(float(k0), 1.0 / float(ts))


def check_buffer(samples: int, ts: float, what: str, per_sample_doubles: int = 1) -> int:
    """``samples`` if the ring buffer fits the budget, else a SynthesisError with numbers."""
    if samples > MAX_BUFFER_SAMPLES:
        mib = samples * per_sample_doubles * 8 / 2**20
        raise SynthesisError(
            f"{what} is {samples} samples of sample_time {ts:g}: the ring buffer would hold "
            f"{samples * per_sample_doubles} doubles ({mib:.1f} MiB in NAME_state); at most "
            f"{MAX_BUFFER_SAMPLES} samples are allowed: use sample_time >= "
            f"{samples * ts / MAX_BUFFER_SAMPLES:.3g} or check the delay")
    return samples


def check_substeps(substeps: int, ts: float, pole: float) -> int:
    """``substeps`` if within :data:`MAX_RK4_SUBSTEPS`, else a SynthesisError with numbers."""
    if substeps > MAX_RK4_SUBSTEPS:
        raise SynthesisError(
            f"the fastest pole of the linearization, |λ| = {pole:.4g} per time unit, needs "
            f"{substeps} RK4 sub-steps per sample of {ts:g} in the predictor (at most "
            f"{MAX_RK4_SUBSTEPS}): use sample_time <= "
            f"{MAX_RK4_SUBSTEPS * 0.1 / pole:.3g}, or check the model's time unit and rate "
            "constants (a stiff model needs a faster controller)")
    return substeps
