"""Build stage: :class:`~smcgen.ir.GeneratedCode` -> a shared library in the chosen folder.

The system C compiler is run with an argument list (never a shell), with
``-std=c99 -O2 -Wall -Wextra -Werror -pedantic``; CasADi's unused parameters
are silenced by a pragma around its file only (see the C template). Every file
is written to a temporary name and renamed, so an interrupted build leaves no
half-written file. Nothing is written outside ``out_dir``.
"""
from __future__ import annotations

import json
import os
import shutil
import subprocess
import tempfile
from dataclasses import dataclass
from pathlib import Path

from smcgen.errors import BuildError
from smcgen.ir import GeneratedCode

__all__ = ["BuiltLibrary", "build", "build_runner", "CFLAGS", "find_compiler", "write_sources",
           "cached_build"]

#: Strict flags for the whole translation unit (SPEC, embedding contract).
CFLAGS = ("-std=c99", "-O2", "-Wall", "-Wextra", "-Werror", "-pedantic")
_SHARED = ("-fPIC", "-shared", "-fvisibility=hidden")


@dataclass(frozen=True)
class BuiltLibrary:
    name: str
    library: Path
    directory: Path
    manifest: dict
    cached: bool


def find_compiler() -> str:
    """The system C compiler (``cc``, else ``gcc``, else ``clang``)."""
    for cand in ("cc", "gcc", "clang"):
        path = shutil.which(cand)
        if path:
            return path
    raise BuildError("no C compiler found (cc, gcc or clang); install one (e.g. apt-get install "
                     "gcc)")


def _inside(out_dir: Path, name: str) -> Path:
    p = (out_dir / name).resolve()
    if p.parent != out_dir:
        raise BuildError(f"refusing to write {name!r} outside {out_dir}")
    return p


def _atomic_write(path: Path, data: bytes) -> None:
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
        os.chmod(tmp, 0o644)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def _compile_shared(cc: str, sources: list, lib: Path) -> None:
    """Compile ``sources`` into the shared library ``lib`` (atomically, via a temporary)."""
    out = lib.parent
    fd, tmp = tempfile.mkstemp(dir=out, prefix=f".{lib.stem}.", suffix=".so")
    os.close(fd)
    cmd = [cc, *CFLAGS, *_SHARED, "-o", tmp, *(str(p) for p in sources), "-lm"]
    try:
        proc = subprocess.run(cmd, capture_output=True, text=True, check=False, cwd=out)
    except OSError as exc:
        Path(tmp).unlink(missing_ok=True)
        raise BuildError(f"could not run the C compiler {cc}: {exc}") from None
    if proc.returncode != 0:
        Path(tmp).unlink(missing_ok=True)
        raise BuildError(f"error while executing command: {' '.join(cmd)}\n"
                         f"command output:\n{proc.stdout}{proc.stderr}")
    os.chmod(tmp, 0o755)
    os.replace(tmp, lib)


def write_sources(gen: GeneratedCode, out_dir) -> Path:
    """Write the generated files (sources, header, manifest) into ``out_dir``."""
    out = Path(out_dir).resolve()
    out.mkdir(parents=True, exist_ok=True)
    for fname in sorted(gen.files):
        _atomic_write(_inside(out, fname), gen.files[fname])
    return out


def cached_build(out_dir, name: str, model_hash: str) -> BuiltLibrary | None:
    """The library already in ``out_dir`` for this model hash, or None."""
    out = Path(out_dir).resolve()
    man = out / f"{name}.manifest.json"
    lib = out / f"lib{name}.so"
    if not (man.is_file() and lib.is_file()):
        return None
    try:
        manifest = json.loads(man.read_text("utf-8"))
    except (OSError, ValueError):
        return None
    if manifest.get("model_hash") != model_hash or manifest.get("built_hash") != \
            manifest.get("content_hash"):
        return None
    return BuiltLibrary(name, lib, out, manifest, True)


def build(gen: GeneratedCode, out_dir, compiler: str | None = None) -> BuiltLibrary:
    """Write the sources and compile ``libNAME.so`` in ``out_dir``.

    Raises
    ------
    BuildError
        With the command and the compiler's output.
    """
    out = write_sources(gen, out_dir)
    cc = compiler or find_compiler()
    lib = _inside(out, f"lib{gen.name}.so")
    _compile_shared(cc, [out / f"{gen.name}.c"], lib)
    manifest = dict(gen.manifest)
    manifest["built_hash"] = gen.content_hash
    manifest["build"] = {"compiler": os.path.basename(cc), "flags": list(CFLAGS + _SHARED)}
    _atomic_write(_inside(out, f"{gen.name}.manifest.json"),
                  (json.dumps(manifest, indent=2, sort_keys=True) + "\n").encode())
    return BuiltLibrary(gen.name, lib, out, manifest, False)


def build_runner(built: BuiltLibrary, files: dict, model_hash: str,
                 compiler: str | None = None) -> Path:
    """Build ``libNAME_sim.so`` (runner + controller) next to the controller library.

    Reuses an existing runner built for the same model hash.
    """
    out = built.directory
    name = built.name
    stamp = _inside(out, f"{name}_sim.hash")
    lib = _inside(out, f"lib{name}_sim.so")
    if lib.is_file() and stamp.is_file() and stamp.read_text().strip() == model_hash:
        return lib
    for fname in sorted(files):
        _atomic_write(_inside(out, fname), files[fname])
    _compile_shared(compiler or find_compiler(), [out / f"{name}.c", out / f"{name}_sim.c"],
                    lib)
    _atomic_write(stamp, (model_hash + "\n").encode())
    return lib
