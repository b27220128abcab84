"""Load a built controller library with ctypes -> :class:`CompiledController`.

Every symbol gets its argtypes/restype; the library's SHA-256 must equal the
manifest's ``library_sha256`` and its version string (smcgen version, model name,
model hash) the manifest's ``version_string``, or the library is refused
(:class:`StaleLibraryError`). Buffer sizes come from the library itself
(``NAME_dims``, ``NAME_state_size``), never from the manifest alone: a manifest that
disagrees with them is refused. ``step`` passes integer addresses of
preallocated buffers, the cheapest ctypes call.
"""
from __future__ import annotations

import ctypes
import hashlib
import shutil
from pathlib import Path
from types import MappingProxyType
from typing import Any

import numpy as np

from smcgen.errors import SmcgenError
from smcgen.runtime.build import BuiltLibrary
from smcgen.schemes import REGISTRY, SchemeName, Status

__all__ = ["CompiledController", "StaleLibraryError", "load", "load_shared"]

# dlopen() returns an already-loaded object for a path it has seen, so a rebuilt
# library at the same path is loaded from a copy named after its content hash.
_LOADED: dict[str, str] = {}


def load_shared(path, content: str | None = None) -> ctypes.CDLL:
    """The shared library at ``path`` loaded with ctypes (``content``: its SHA-256, read
    when not given). A library rebuilt at a path this process has already loaded comes
    from a copy named after its content, ``.STEM.HASH16.so`` beside it: dlopen() returns
    the object it has for a path it has seen, which would be the old library. Used for the
    controller (:class:`CompiledController`) and the scenario runner
    (:mod:`smcgen.sim.compiled_runner`); OSError when it cannot be read or loaded."""
    path = Path(path)
    if content is None:
        content = hashlib.sha256(path.read_bytes()).hexdigest()
    target = str(path)
    if _LOADED.get(target, content) != content:
        copy = path.parent / f".{path.stem}.{content[:16]}{path.suffix}"
        if not copy.exists():
            shutil.copyfile(path, copy)
        target = str(copy)
    lib = ctypes.CDLL(target)
    _LOADED.setdefault(str(path), content)
    return lib


class StaleLibraryError(SmcgenError):
    """The library does not belong to this model/manifest (hash or version mismatch)."""


def _multi_loop(scheme: str) -> bool:
    """Whether a scheme's NAME_set_setpoint takes a loop index (the registry's flag)."""
    try:
        return REGISTRY[SchemeName(scheme)].multi_loop
    except ValueError:
        return False


def _struct_type(name: str, fields: list) -> type:
    layout: list[tuple[str, Any]] = [(f["name"], ctypes.c_double * int(f["length"]))
                                     for f in fields]
    layout += [("head", ctypes.c_int), ("status", ctypes.c_int)]
    return type(f"{name}_state", (ctypes.Structure,), {"_fields_": layout})


class CompiledController:
    """A loaded generated controller: ``step(y) -> u``, ``reset()``, ``state``, ``status``.

    Made by :func:`smcgen.compile` (or :func:`load` of a built library): the library's
    SHA-256 and version string are checked against its manifest, then one persistent
    ``NAME_state`` is allocated and initialised (``NAME_init``). Values are in the
    model's absolute units, the measured values in the manifest's ``measured`` order
    (docs/c-contract.md, API).

    Parameters
    ----------
    built : BuiltLibrary
        The built library and its manifest (:func:`smcgen.runtime.build`).

    Attributes
    ----------
    name : str
        The model name.
    directory : pathlib.Path
        The build folder of the library.
    manifest : Mapping
        The manifest (read-only): scheme, measured names, state fields, hashes, ...
    ny, nu : int
        Numbers of measured values and of inputs.
    status : int
        The status bits of the last step (1 bad measurement, 2 saturated, 4 guard).

    Raises
    ------
    StaleLibraryError
        The library does not match its manifest (hash, version string or sizes).

    Examples
    --------
    >>> import tempfile, smcgen
    >>> ctrl = smcgen.compile("models/ch3_cstr.yaml", tempfile.mkdtemp())
    >>> ctrl.manifest["scheme"], ctrl.ny, ctrl.nu
    ('adaptive_smc', 2, 1)
    >>> round(ctrl.step([0.544, 1.686]), 4), ctrl.status
    (-6.0058, 0)
    """

    def __init__(self, built: BuiltLibrary):
        man = built.manifest
        self.name = built.name
        self.directory = built.directory
        self.manifest = MappingProxyType(dict(man))
        path = str(built.library)
        try:
            content = hashlib.sha256(Path(path).read_bytes()).hexdigest()
        except OSError as exc:
            raise StaleLibraryError(f"cannot read {path}: {exc.strerror}") from None
        expected = man.get("library_sha256")
        if expected is not None and content != expected:
            raise StaleLibraryError(f"{path} has SHA-256 {content[:16]}... but its manifest "
                                    f"records {str(expected)[:16]}...: the library was "
                                    "modified or replaced after it was built; recompile")
        try:
            lib = load_shared(path, content)
        except OSError as exc:
            raise StaleLibraryError(f"cannot load {path}: {exc}") from None
        n = self.name
        try:
            self._init = getattr(lib, f"{n}_init")
            self._step = getattr(lib, f"{n}_step")
            version = getattr(lib, f"{n}_version")
            size = getattr(lib, f"{n}_state_size")
            dims = getattr(lib, f"{n}_dims")
        except AttributeError as exc:
            raise StaleLibraryError(f"{path} is not the library of model {n}: {exc}") from None
        self._init.argtypes = [ctypes.c_void_p]
        self._init.restype = ctypes.c_int
        self._step.argtypes = [ctypes.c_void_p, ctypes.c_void_p, ctypes.c_void_p]
        self._step.restype = ctypes.c_int
        version.argtypes = []
        version.restype = ctypes.c_char_p
        size.argtypes = []
        size.restype = ctypes.c_int
        got = version().decode()
        if got != man["version_string"]:
            raise StaleLibraryError(f"{path} reports '{got}' but the manifest expects "
                                    f"'{man['version_string']}': the library is stale or from "
                                    "another model; recompile")
        self._lib = lib
        self._setpoint = getattr(lib, f"{n}_set_setpoint", None)
        self._multi = _multi_loop(man["scheme"])
        if self._setpoint is not None:
            self._setpoint.argtypes = ([ctypes.c_void_p, ctypes.c_int, ctypes.c_double]
                                       if self._multi else [ctypes.c_void_p, ctypes.c_double])
            self._setpoint.restype = ctypes.c_int
        self._struct = _struct_type(n, man["state_fields"])()
        if ctypes.sizeof(self._struct) != size():
            raise StaleLibraryError(f"state layout of {path} does not match its manifest")
        dims.argtypes = [ctypes.c_void_p, ctypes.c_void_p]
        dims.restype = ctypes.c_int
        ny, nu = ctypes.c_int(-1), ctypes.c_int(-1)
        if dims(ctypes.addressof(ny), ctypes.addressof(nu)) != 0 or ny.value < 1 \
                or nu.value < 1:
            raise StaleLibraryError(f"{path}: {n}_dims reports no valid sizes")
        sizes = man["sizes"]
        if (sizes.get("NY"), sizes.get("NU")) != (ny.value, nu.value):
            raise StaleLibraryError(f"manifest of {path} says NY={sizes.get('NY')}, "
                                    f"NU={sizes.get('NU')} but the library has NY={ny.value}, "
                                    f"NU={nu.value}: the manifest is stale or edited; "
                                    "recompile")
        self.ny, self.nu = ny.value, nu.value
        self._y = (ctypes.c_double * self.ny)()
        self._u = (ctypes.c_double * self.nu)()
        self._sp = ctypes.addressof(self._struct)
        self._yp = ctypes.addressof(self._y)
        self._up = ctypes.addressof(self._u)
        self.status = 0
        self.reset()

    @property
    def flags(self) -> Status:
        """The status bits of the last step (``status``) as :class:`~smcgen.schemes.Status`."""
        return Status(self.status)

    @property
    def library(self):
        """The ctypes library (for callers that drive the C functions directly)."""
        return self._lib

    @property
    def state_address(self) -> int:
        return self._sp

    def reset(self) -> None:
        """``NAME_init``: back to the operating point.

        Predictor, adaptive gain, integral states, observer, last command and status are
        reset as at construction; a setpoint goes back to the operating point.

        Returns
        -------
        None

        Examples
        --------
        >>> import tempfile, smcgen
        >>> ctrl = smcgen.compile("models/ch3_cstr.yaml", tempfile.mkdtemp())
        >>> u = ctrl.step([0.544, 1.686])
        >>> ctrl.reset()
        >>> abs(ctrl.step([0.144, 0.886])) < 1e-12     # at the operating point: u = u_op
        True
        """
        self._init(self._sp)
        self.status = 0

    def set_setpoint(self, r: float) -> None:
        """Output setpoint in absolute units (``NAME_set_setpoint``).

        Parameters
        ----------
        r : float or sequence of float
            The setpoint of the output; for ``decentralized_smc`` one value per output.

        Returns
        -------
        None

        Raises
        ------
        ValueError
            The setpoint is not finite or outside the accepted range (the nonlinear
            schemes accept the output's ``region``); the previous setpoint is kept.
        AttributeError
            The library has no setpoint entry point.

        Examples
        --------
        >>> import tempfile, smcgen
        >>> out = tempfile.mkdtemp()
        >>> ctrl = smcgen.compile("models/ex2_1_fopdt.yaml", out)
        >>> ctrl.step([0.0])
        0.0
        >>> ctrl.set_setpoint(0.5)
        >>> round(ctrl.step([0.0]), 4)
        0.5513
        >>> smcgen.compile("models/ch3_cstr.yaml", out).set_setpoint(float("nan"))
        Traceback (most recent call last):
        ...
        ValueError: ch3_cstr: setpoint nan refused (not finite or outside the accepted range, \
see NAME_set_setpoint in ch3_cstr.h); the previous setpoint is kept
        """
        if self._setpoint is None:
            raise AttributeError(f"{self.name}: this library has no setpoint entry point")
        if self._multi:
            for i, v in enumerate(np.atleast_1d(np.asarray(r, float))):
                self._setpoint(self._sp, i, float(v))
        else:
            rc = self._setpoint(self._sp, float(r))
            if rc < 0:
                raise ValueError(f"{self.name}: setpoint {r!r} refused (not finite or outside "
                                 f"the accepted range, see NAME_set_setpoint in {self.name}.h)"
                                 "; the previous setpoint is kept")

    def step(self, y) -> float | np.ndarray:
        """One sample: measured values (absolute units, manifest order) -> input (absolute).

        Call it once per sample time; the status bits of the step are in ``status``
        (and ``flags``). A measurement that is not finite or outside its window holds
        the last command and sets bit 1 (docs/c-contract.md, Status bits and return
        codes).

        Parameters
        ----------
        y : sequence of float
            The ``ny`` measured values, in the order of ``manifest["measured"]``.

        Returns
        -------
        float or numpy.ndarray
            The input to apply: a float for one input, an array of ``nu`` values for a
            transfer matrix.

        Raises
        ------
        ValueError
            ``y`` does not hold ``ny`` numbers.

        Examples
        --------
        >>> import tempfile, smcgen
        >>> ctrl = smcgen.compile("models/ch3_cstr.yaml", tempfile.mkdtemp())
        >>> u = ctrl.step([0.544, 1.686])
        >>> round(u, 4), ctrl.status
        (-6.0058, 0)
        >>> ctrl.step([float("nan"), 1.686]) == u, ctrl.flags.name   # held
        (True, 'BAD_MEASUREMENT')
        >>> ctrl.step([1.0])
        Traceback (most recent call last):
        ...
        ValueError: step() takes 2 measured value(s) (x1, x2); got [1.0]
        """
        try:
            self._y[:] = y               # one slice copy: the cheapest FFI path (benchmarks)
        except (TypeError, ValueError):
            raise ValueError(f"step() takes {self.ny} measured value(s) "
                             f"({', '.join(self.manifest['measured'])}); got {y!r}") from None
        self.status = self._step(self._sp, self._yp, self._up)
        return self._u[0] if self.nu == 1 else np.array(self._u[:])

    @property
    def state(self):
        """Read-only views of the persistent state arrays (they follow later steps)."""
        out = {}
        for fname, _ in self._struct._fields_:
            arr = np.ctypeslib.as_array(getattr(self._struct, fname)) if fname not in (
                "head", "status") else None
            if arr is not None:
                arr = arr.view()
                arr.flags.writeable = False
                out[fname] = arr
        out["head"] = self._struct.head
        out["status"] = self._struct.status
        return MappingProxyType(out)


def load(built: BuiltLibrary) -> CompiledController:
    """Load and check a built library."""
    return CompiledController(built)
