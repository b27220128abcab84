"""Build stage: :class:`~smcgen.ir.GeneratedCode` -> a shared library in the chosen folder.

The system C compiler is run with an argument list (never a shell), with
``-std=c99 -O2 -Wall -Wextra -Werror -pedantic``; CasADi's unused parameters
are silenced by a pragma around its file only (see the C template). Every file
is written to a temporary name and renamed, so an interrupted build leaves no
half-written file (an interrupted compiler run removes its temporary library).
Nothing is written outside ``out_dir``. :func:`build_lock` (``fcntl.flock`` on
``out_dir/.NAME.lock``) serialises builds of one model name into one folder, across
processes. The manifest records the SHA-256 of the library it describes;
:func:`cached_build` reuses a library only when its bytes still have that hash
(integrity against stale, corrupted or foreign libraries: docs/security.md).
"""
from __future__ import annotations

import contextlib
import fcntl
import hashlib
import json
import os
import shutil
import subprocess
import tempfile
from dataclasses import dataclass
from pathlib import Path

from smcgen.errors import BuildError
from smcgen.ir import GeneratedCode

__all__ = ["BuiltLibrary", "build", "build_runner", "cached_runner", "CFLAGS", "find_compiler",
           "write_sources", "cached_build", "build_lock", "file_sha256", "compile_shared",
           "atomic_write"]

#: Strict flags for the whole translation unit (docs/c-contract.md, Build).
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


#: Longest a compiler run may take (a generated controller compiles in seconds).
COMPILE_TIMEOUT_S = 300


def file_sha256(path) -> str:
    """SHA-256 (hex) of a file's bytes."""
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


@contextlib.contextmanager
def build_lock(out_dir, name: str):
    """Exclusive lock of model ``name``'s build in ``out_dir`` (blocks until free)."""
    out = Path(out_dir).resolve()
    out.mkdir(parents=True, exist_ok=True)
    path = _inside(out, f".{name}.lock")
    fd = os.open(path, os.O_RDWR | os.O_CREAT | os.O_NOFOLLOW, 0o644)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX)
        yield
    finally:
        os.close(fd)           # closing releases the lock


def _compile_shared(cc: str, sources: list, lib: Path) -> str:
    """Compile ``sources`` into the shared library ``lib`` (atomically, via a temporary);
    returns the library's SHA-256."""
    out = lib.parent
    fd, tmp = tempfile.mkstemp(dir=out, prefix=f".{lib.stem}.", suffix=".so")
    os.close(fd)
    cmd = [cc, *CFLAGS, *_SHARED, "-o", tmp, *(str(p) for p in sources), "-lm"]
    try:
        try:
            proc = subprocess.run(cmd, capture_output=True, text=True, check=False, cwd=out,
                                  timeout=COMPILE_TIMEOUT_S)
        except OSError as exc:
            raise BuildError(f"could not run the C compiler {cc}: {exc}") from None
        except subprocess.TimeoutExpired:
            raise BuildError(f"the C compiler did not finish within {COMPILE_TIMEOUT_S} s: "
                             f"{' '.join(cmd)}") from None
        if proc.returncode != 0:
            raise BuildError(f"error while executing command: {' '.join(cmd)}\n"
                             f"command output:\n{proc.stdout}{proc.stderr}")
        os.chmod(tmp, 0o755)
        digest = file_sha256(tmp)
        os.replace(tmp, lib)
        return digest
    finally:                   # also on Ctrl-C: no temporary library is left behind
        Path(tmp).unlink(missing_ok=True)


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
    try:
        if file_sha256(lib) != manifest.get("library_sha256"):
            return None        # modified, truncated or replaced since it was built: rebuild
    except OSError:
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
    digest = _compile_shared(cc, [out / f"{gen.name}.c"], lib)
    manifest = dict(gen.manifest)
    manifest["model_hash"] = gen.model_hash     # the cache key: model file, options, smcgen
    manifest["built_hash"] = gen.content_hash
    manifest["library_sha256"] = digest
    manifest["build"] = {"compiler": os.path.basename(cc), "flags": list(CFLAGS + _SHARED)}
    _atomic_write(_inside(out, f"{gen.name}.manifest.json"),
                  (json.dumps(manifest, indent=2, sort_keys=True) + "\n").encode())
    return BuiltLibrary(gen.name, lib, out, manifest, False)


def cached_runner(out, name: str, model_hash: str) -> Path | None:
    """``libNAME_sim.so`` in ``out`` when it was built for ``model_hash`` and is unchanged
    since (its stamp ``NAME_sim.hash`` records the hash and the library's SHA-256), else
    None: the check :func:`build_runner` makes, for callers that would otherwise generate
    the runner's sources first."""
    out = Path(out)
    stamp = _inside(out, f"{name}_sim.hash")
    lib = _inside(out, f"lib{name}_sim.so")
    if not (lib.is_file() and stamp.is_file()):
        return None
    try:
        return lib if stamp.read_text().split() == [model_hash, file_sha256(lib)] else None
    except OSError:
        return None


def build_runner(built: BuiltLibrary, files: dict, model_hash: str,
                 compiler: str | None = None) -> Path:
    """Build ``libNAME_sim.so`` (runner + controller) next to the controller library.

    Reuses an existing runner built for the same model hash.
    """
    out = built.directory
    name = built.name
    stamp = _inside(out, f"{name}_sim.hash")
    lib = _inside(out, f"lib{name}_sim.so")
    with build_lock(out, f"{name}_sim"):
        hit = cached_runner(out, name, model_hash)
        if hit is not None:
            return hit
        for fname in sorted(files):
            _atomic_write(_inside(out, fname), files[fname])
        digest = _compile_shared(compiler or find_compiler(),
                                 [out / f"{name}.c", out / f"{name}_sim.c"], lib)
        _atomic_write(stamp, f"{model_hash} {digest}\n".encode())
        return lib


def compile_shared(cc: str, sources: list, lib: Path) -> str:
    """Compile ``sources`` into the shared library ``lib`` with smcgen's flags (see the
    module), atomically; returns the library's SHA-256. For other packagings of the
    generated sources (:mod:`smcgen.runtime.fmu`)."""
    return _compile_shared(cc, sources, lib)


def atomic_write(path: Path, data: bytes) -> None:
    """Write ``data`` to ``path`` through a temporary file and a rename (see the module)."""
    _atomic_write(path, data)
