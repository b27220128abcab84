"""Step-response data (docs/model-format.md §5): CSV -> :class:`~smcgen.ir.StepResponse`.

Header ``t,u,y`` (or ``t,u1,u2,y1,y2`` for several channels), one sample per
row, strictly increasing ``t``. Problems are located ``file:line:col`` errors:
a non-number or NaN, t not increasing, fewer than :data:`MIN_SAMPLES` rows, an
input that never moves (nothing to identify from).
"""
from __future__ import annotations

import csv
import io
import math
import re

from smcgen.errors import Location, ModelError
from smcgen.ir import StepResponse, freeze

__all__ = ["load_step_response", "MIN_SAMPLES"]

#: Fewest samples from which a 3-4 parameter model can be fitted with some margin.
MIN_SAMPLES = 10
_MAX_BYTES = 64 << 20
_COLUMN = re.compile(r"^(t|u[0-9]*|y[0-9]*)$")


def load_step_response(path) -> StepResponse:
    """Read a step-response CSV file.

    Raises
    ------
    ModelError
        ``file:line:col`` and what to change, for unusable data.
    """
    name = str(path)
    try:
        with open(path, "rb") as fh:
            raw = fh.read(_MAX_BYTES + 1)
    except OSError as exc:
        raise ModelError(f"cannot read data file: {exc.strerror}", None, name) from None
    if len(raw) > _MAX_BYTES:
        raise ModelError(f"file is larger than {_MAX_BYTES} bytes", Location(name, 1, 1))
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError:
        raise ModelError("file is not UTF-8 text; export the data as CSV",
                         Location(name, 1, 1)) from None
    rows = list(csv.reader(io.StringIO(text)))
    if not rows:
        raise ModelError("file is empty; expected a header 't,u,y'", Location(name, 1, 1))
    header = [h.strip() for h in rows[0]]
    for j, h in enumerate(header):
        if not _COLUMN.match(h):
            raise ModelError(f"unknown column '{h}'; columns are t, u (or u1, u2, ...) and "
                             "y (or y1, y2, ...)", Location(name, 1, j + 1))
        if header.index(h) != j:
            raise ModelError(f"column '{h}' appears twice", Location(name, 1, j + 1))
    if "t" not in header or not any(h.startswith("u") for h in header) \
            or not any(h.startswith("y") for h in header):
        raise ModelError("header must name a time column 't', at least one input 'u' and one "
                         "output 'y'", Location(name, 1, 1))
    cols: dict[str, list] = {h: [] for h in header}
    for i, row in enumerate(rows[1:], start=2):
        if not row or all(not c.strip() for c in row):
            continue
        if len(row) != len(header):
            raise ModelError(f"row has {len(row)} values, header has {len(header)}",
                             Location(name, i, 1))
        for j, (h, cell) in enumerate(zip(header, row)):
            try:
                v = float(cell)
            except ValueError:
                raise ModelError(f"'{cell.strip()}' is not a number", Location(name, i, j + 1)) \
                    from None
            if not math.isfinite(v):
                raise ModelError(f"{h} is {cell.strip()}; remove or fill the sample",
                                 Location(name, i, j + 1))
            if h == "t" and cols["t"] and v <= cols["t"][-1]:
                raise ModelError(f"t = {v:g} does not increase (previous {cols['t'][-1]:g}); "
                                 "sort the rows by time and remove duplicates",
                                 Location(name, i, j + 1))
            cols[h].append(v)
    n = len(cols["t"])
    if n < MIN_SAMPLES:
        raise ModelError(f"only {n} samples; a step response needs at least {MIN_SAMPLES}",
                         Location(name, 1, 1))
    for h in header:
        if h.startswith("u") and max(cols[h]) - min(cols[h]) == 0:
            raise ModelError(f"input {h} never changes: the data has no excitation to "
                             "identify from", Location(name, 1, header.index(h) + 1))
    return StepResponse(name, tuple(cols["t"]),
                        freeze({h: tuple(v) for h, v in cols.items() if h.startswith("u")}),
                        freeze({h: tuple(v) for h, v in cols.items() if h.startswith("y")}))
