"""Package a generated controller as an FMI 2.0 co-simulation FMU (``smcgen fmu``).

In: the controller's :class:`~smcgen.ir.GeneratedCode` and the FMU files of
:func:`smcgen.codegen.fmi.emit_fmu_files`. Out: ``NAME.fmu`` in the chosen folder, a zip
archive (FMI 2.0 standard §2.3) holding

- ``modelDescription.xml``;
- ``sources/``: ``NAME.c``, ``NAME.h``, ``NAME_casadi.inc`` (nonlinear schemes) and
  ``fmi2_NAME.c`` — a tool that builds FMUs from sources compiles ``NAME.c`` and
  ``fmi2_NAME.c``;
- ``binaries/linux64/NAME.so``, both compiled together with smcgen's strict flags
  (docs/c-contract.md, Build): only the ``fmi2*`` functions and ``NAME_*`` are exported.

The archive is deterministic (sorted entries, fixed time stamps) and written through a
temporary file and a rename; the compiler runs in a temporary folder that is removed.
"""
from __future__ import annotations

import io
import platform
import sys
import tempfile
import zipfile
from pathlib import Path

from smcgen.errors import BuildError
from smcgen.ir import GeneratedCode
from smcgen.runtime.build import atomic_write, compile_shared, find_compiler

__all__ = ["build_fmu", "fmi_platform"]

_EPOCH = (1980, 1, 1, 0, 0, 0)       # the zip format's earliest time: a reproducible archive


def fmi_platform() -> str:
    """The FMI 2.0 platform folder of this machine's binaries (``linux64``, ...)."""
    bits = "64" if sys.maxsize > 2 ** 32 else "32"
    system = {"Linux": "linux", "Darwin": "darwin", "Windows": "win"}.get(platform.system())
    if system is None:
        raise BuildError(f"FMI 2.0 names no binary folder for {platform.system()}")
    return system + bits


def _entry(zf: zipfile.ZipFile, name: str, data: bytes, executable: bool = False) -> None:
    info = zipfile.ZipInfo(name, _EPOCH)
    info.compress_type = zipfile.ZIP_DEFLATED
    info.external_attr = (0o755 if executable else 0o644) << 16
    zf.writestr(info, data)


def build_fmu(gen: GeneratedCode, fmu_files: dict, out_dir, compiler: str | None = None) -> Path:
    """Compile the controller with its FMI wrapper and write ``out_dir/NAME.fmu``.

    Raises
    ------
    BuildError
        The C compiler failed or is missing, or the platform has no FMI binary folder.
    """
    name = gen.name
    out = Path(out_dir).resolve()
    if out.exists() and not out.is_dir():
        raise BuildError(f"the FMU's output folder {out} is a file; give a folder")
    out.mkdir(parents=True, exist_ok=True)
    target = out / f"{name}.fmu"
    if target.parent != out:
        raise BuildError(f"refusing to write {target.name!r} outside {out}")
    plat = fmi_platform()
    ext = {"linux": "so", "darwin": "dylib", "win": "dll"}[plat.rstrip("0123456789")]
    sources = {f: data for f, data in gen.files.items() if not f.endswith(".json")}
    sources[f"fmi2_{name}.c"] = fmu_files[f"fmi2_{name}.c"]
    with tempfile.TemporaryDirectory(prefix=f"smcgen-fmu-{name}-") as tmp:
        work = Path(tmp)
        for f, data in sources.items():
            (work / f).write_bytes(data)
        lib = work / f"{name}.{ext}"
        compile_shared(compiler or find_compiler(), [work / f"{name}.c",
                                                     work / f"fmi2_{name}.c"], lib)
        binary = lib.read_bytes()
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w") as zf:
        _entry(zf, "modelDescription.xml", fmu_files["modelDescription.xml"])
        _entry(zf, f"binaries/{plat}/{name}.{ext}", binary, executable=True)
        for f in sorted(sources):
            _entry(zf, f"sources/{f}", sources[f])
    atomic_write(target, buf.getvalue())
    return target
