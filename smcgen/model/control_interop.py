"""A transfer-function process from a python-control object: ``model_from_control``.

In: a ``control.TransferFunction`` (or a ``control.StateSpace``, turned into its transfer
function by python-control), SISO or square MIMO, continuous time, with the input delay
given apart (python-control's objects carry none). Out: the
:class:`~smcgen.ir.ProcessModel` the same process would give as a model file (§2 of
docs/model-format.md; a transfer matrix for an n×n system), each element in the named form
it has (FOPDT, SOPDT, SOPDT with zero) or else rational ``{num, den, theta}`` — the object
is written as that document and loaded by
:func:`~smcgen.model.loader.load_model_text`, so it meets every rule and check a model file
meets, and :func:`model_document_from_control` gives the document itself to save.

python-control is the optional extra ``smcgen[control]``; without it these functions raise a
:class:`~smcgen.errors.ModelError` saying what to install.
"""
from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

import numpy as np

from smcgen.errors import ModelError

__all__ = ["model_from_control", "model_document_from_control"]

_WHERE = "<python-control object>"


def _control():
    try:
        import control
    except ImportError:
        raise ModelError("python-control is not installed: `pip install smcgen[control]`",
                         None, _WHERE) from None
    return control


def _coefficients(values, what: str) -> list[float]:
    arr = np.atleast_1d(np.asarray(values, dtype=float))
    if arr.ndim != 1 or not np.all(np.isfinite(arr)):
        raise ModelError(f"{what}: the coefficients must be finite numbers", None, _WHERE)
    trimmed = np.trim_zeros(arr, "f")
    return [float(v) for v in (trimmed if trimmed.size else np.zeros(1))]


def _delays(delay, n: int) -> list[list[float]]:
    """θ for every element: one number, or an n×n nested sequence (per element)."""
    if isinstance(delay, (int, float, np.floating, np.integer)):
        rows = [[float(delay)] * n for _ in range(n)]
    else:
        rows = [[float(v) for v in row] for row in delay]
        if len(rows) != n or any(len(r) != n for r in rows):
            raise ModelError(f"delay: give one number or a {n}×{n} list, one per element",
                             None, _WHERE)
    for row in rows:
        for v in row:
            if not (math.isfinite(v) and v >= 0):
                raise ModelError(f"delay: {v} is not a finite number >= 0", None, _WHERE)
    return rows


def _element(num: list[float], den: list[float], theta: float) -> dict:
    """The named form of §2 a low-order element has — FOPDT ``{K, tau}``, SOPDT
    ``{K, tau, zeta}``, SOPDT with zero ``{b2, b1, a2, a1}`` (2.20) — which the chapter 2
    schemes design on directly; any other element stays rational ``{num, den}``."""
    if den[-1] != 0 and len(num) == 1:
        k = num[0] / den[-1]
        if len(den) == 2 and den[0] / den[-1] > 0:
            return {"K": k, "tau": den[0] / den[-1], "theta": theta}
        if len(den) == 3 and den[0] / den[-1] > 0 and den[1] / den[-1] > 0:
            tau = math.sqrt(den[0] / den[-1])
            return {"K": k, "tau": tau, "zeta": den[1] / den[-1] / (2 * tau), "theta": theta}
    if len(num) == 2 and len(den) == 3 and den[1] / den[0] > 0 and den[2] / den[0] > 0:
        return {"b2": -num[0] / den[0], "b1": num[1] / den[0], "a2": den[1] / den[0],
                "a1": den[2] / den[0], "theta": theta}
    return {"num": num, "den": den, "theta": theta}


def model_document_from_control(sys, *, name: str, delay=0.0, time_unit: str = "s",
                                title: str | None = None,
                                input_limits: Sequence[float] | None = None,
                                controller: Mapping | None = None,
                                scenarios: Mapping | None = None,
                                identify: str | None = None) -> dict:
    """The model document (docs/model-format.md §1-§2) of a python-control system.

    Parameters
    ----------
    sys : control.TransferFunction or control.StateSpace
        Continuous time (``dt`` 0 or None), SISO or n×n, in deviation units.
    name : str
        The model's name (``\\A[a-z][a-z0-9_]*\\Z``, checked by the loader).
    delay : float or n×n nested sequence, default 0
        The input delay θ in ``time_unit``: one value for every element, or one per element.
    time_unit, title, input_limits, controller, scenarios, identify
        The model file's keys of the same names (§1, §3, §4); None leaves a key out.

    Returns
    -------
    dict
        The document; ``yaml.safe_dump`` of it is a model file.

    Raises
    ------
    ModelError
        Not a python-control system, discrete time, not square, or coefficients or delays
        that are not finite; python-control not installed.
    """
    ct = _control()
    if isinstance(sys, ct.StateSpace):
        sys = ct.tf(sys)
    if not isinstance(sys, ct.TransferFunction):
        raise ModelError(f"expected a control.TransferFunction or control.StateSpace, got "
                         f"{type(sys).__name__}", None, _WHERE)
    if sys.dt not in (0, None):
        raise ModelError(f"the system is discrete time (dt = {sys.dt}); smcgen needs the "
                         "continuous-time process (its own controller is sampled)",
                         None, _WHERE)
    n = sys.noutputs
    if sys.ninputs != n:
        raise ModelError(f"the system has {sys.noutputs} outputs and {sys.ninputs} inputs; "
                         "smcgen controls square processes (SISO or n×n)", None, _WHERE)
    thetas = _delays(delay, n)
    elements = [[_element(_coefficients(sys.num[i][j], f"num[{i}][{j}]"),
                          _coefficients(sys.den[i][j], f"den[{i}][{j}]"), thetas[i][j])
                 for j in range(n)] for i in range(n)]
    doc: dict = {"smcgen": 1, "name": name}
    if title is not None:
        doc["title"] = title
    doc["time_unit"] = time_unit
    if n == 1:
        doc["transfer_function"] = elements[0][0]
    else:
        doc["transfer_matrix"] = elements
    for key, value in (("identify", identify), ("controller", controller),
                       ("scenarios", scenarios)):
        if value is not None:
            doc[key] = value
    if input_limits is not None:
        doc["input_limits"] = [float(v) for v in input_limits]
    return doc


def model_from_control(sys, *, name: str, delay=0.0, time_unit: str = "s", **keys):
    """A :class:`~smcgen.ir.ProcessModel` of a python-control system (see the module).

    Keyword arguments are those of :func:`model_document_from_control`.

    Examples
    --------
    >>> import control, smcgen
    >>> m = smcgen.model_from_control(control.tf([2.0], [5.0, 1.0]), name="heater",
    ...                               delay=1.5, time_unit="min")
    >>> g = m.transfer[0][0]
    >>> (m.kind.name, g.form.name, g.params["K"], g.params["tau"], g.theta)
    ('TRANSFER_FUNCTION', 'FOPDT', 2.0, 5.0, 1.5)
    """
    import yaml

    from smcgen.model.loader import load_model_text
    doc = model_document_from_control(sys, name=name, delay=delay, time_unit=time_unit,
                                      **keys)
    return load_model_text(yaml.safe_dump(doc, sort_keys=False), f"<python-control {name}>")
