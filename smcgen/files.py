"""Files smcgen writes outside the C build: atomic replacement, whole reports, safe names.

In: file contents rendered in memory (bytes or text, a matplotlib figure as PNG).
Out: files in their destination folders, each written to a temporary file in that
folder and renamed over its target with :func:`os.replace`. A rename replaces a
symbolic link at the destination instead of writing through it, so a link
``reports/NAME/fig.png -> /etc/x`` is replaced by the report's file and ``/etc/x`` is
untouched. A report of several files is a :class:`Staged` set: everything is rendered
first, then written to temporaries, then renamed together, so a failure leaves the
previous report (or none) and Ctrl-C the previous or the complete new one, never half of
one. See docs/files.md.

Examples
--------
>>> import pathlib, tempfile
>>> d = pathlib.Path(tempfile.mkdtemp())
>>> st = Staged()
>>> _ = st.add(d / "a.txt", "one\\n")
>>> _ = st.add(d / "b.txt", b"two\\n")
>>> [p.name for p in st.commit()]
['a.txt', 'b.txt']
>>> sorted(p.name for p in d.iterdir())       # no temporary file left
['a.txt', 'b.txt']
>>> safe_filename("Fig 3.2: nominal $x$", ".png")
'fig_3_2_nominal_x.png'
>>> len(safe_filename("x" * 300, ".png"))
100
>>> literal("cost in $ and $x$")
'cost in \\\\$ and \\\\$x\\\\$'
"""
from __future__ import annotations

import contextlib
import errno
import hashlib
import io
import os
import re
import signal
import tempfile
import threading
from pathlib import Path

__all__ = ["Staged", "atomic_write_bytes", "atomic_write_text", "figure_png", "literal",
           "safe_filename", "unique_filenames", "NAME_LIMIT", "TEMP_SUFFIX"]

NAME_LIMIT = 100          # bytes of a file name smcgen derives from user text
TEMP_SUFFIX = ".tmp"      # temporaries are ".<target>.<random>.tmp" next to the target
_MODE = 0o644             # as the C build's files (runtime/build.py)


def literal(text) -> str:
    """User text to show as written in a plot: ``$`` escaped. Matplotlib reads text
    between two ``$`` as mathtext: a formula it cannot parse raises ParseException when
    the figure is saved, one it can is typeset instead of shown as typed."""
    return str(text).replace("$", r"\$")


def figure_png(fig, dpi: int = 110) -> bytes:
    """Render a matplotlib figure to PNG bytes in memory (nothing on disk yet)."""
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi)
    return buf.getvalue()


def _digest(text: str) -> str:
    return hashlib.sha256(text.encode("utf-8", "surrogatepass")).hexdigest()[:10]


def safe_filename(text, suffix: str = "", limit: int = NAME_LIMIT, *,
                  tag: str | None = None) -> str:
    """A file name from user text: ``[a-z0-9_-]`` only, at most ``limit`` bytes.

    Runs of other characters become one ``_``. A name too long for ``limit`` keeps its
    start and ends in ``-`` plus ten hex digits of the SHA-256 of the whole text, so two
    long names that share their start stay distinct; with ``tag`` every name ends so,
    with the digest of ``tag`` instead (:func:`unique_filenames`).
    """
    text = str(text)
    stem = re.sub(r"[^a-z0-9_-]+", "_", text.lower()).strip("_-") or "unnamed"
    room = limit - len(suffix.encode())
    if tag is not None or len(stem) > room:
        stem = stem[:room - 11].rstrip("_-") + "-" + _digest(text if tag is None else tag)
    return stem + suffix


def unique_filenames(texts: dict, suffix: str = "", limit: int = NAME_LIMIT) -> dict:
    """``{key: file name}`` for ``{key: text}``, distinct for distinct keys.

    Texts that sanitise to the same name (``"A b"`` and ``"a_b"``) all end in a digest
    of their key (its ``repr``), so keep keys stable: tuples of strings, say.

    >>> unique_filenames({"a": "A b", "b": "a_b", "c": "c"}, ".png")["c"]
    'c.png'
    """
    names = {k: safe_filename(t, suffix, limit) for k, t in texts.items()}
    taken: dict = {}
    for n in names.values():
        taken[n] = taken.get(n, 0) + 1
    return {k: n if taken[n] == 1 else safe_filename(texts[k], suffix, limit, tag=repr(k))
            for k, n in names.items()}


def _temp_beside(target: Path, data: bytes) -> Path:
    """Write ``data`` to a new temporary file in ``target``'s folder (created with
    O_EXCL, so never through an existing link) and return its path."""
    try:
        fd, tmp = tempfile.mkstemp(dir=target.parent, prefix=f".{target.name[:60]}.",
                                   suffix=TEMP_SUFFIX)
    except OSError as exc:        # name the file the user asked for, not the temporary
        raise type(exc)(exc.errno, exc.strerror, str(target)) from None
    try:
        os.fchmod(fd, _MODE)
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return Path(tmp)


def _make_folder(folder: Path, made: list) -> None:
    """``mkdir -p folder``, appending each folder it creates to ``made``."""
    missing = []
    while not folder.exists() and not folder.is_symlink() and folder != folder.parent:
        missing.append(folder)
        folder = folder.parent
    for p in reversed(missing):
        try:
            p.mkdir()
        except FileExistsError:   # made meanwhile by someone else: not ours to remove
            continue
        made.append(p)


@contextlib.contextmanager
def _sigint_deferred():
    """Hold Ctrl-C while a report is written, then deliver it: an interrupt lands before
    the first file is written or after the last rename, never between two."""
    handler = signal.getsignal(signal.SIGINT) \
        if threading.current_thread() is threading.main_thread() else None
    if not callable(handler):    # another thread, SIG_IGN / SIG_DFL, or set outside Python
        yield
        return
    got = []
    signal.signal(signal.SIGINT, lambda signum, frame: got.append(frame))
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, handler)
    if got:                      # Python's default handler raises KeyboardInterrupt
        handler(signal.SIGINT, got[0])


class Staged:
    """Files rendered in memory and written together by :meth:`commit`.

    Nothing touches the disk before :meth:`commit`; it writes every file to a
    temporary beside its target, then renames all of them. A failure while writing the
    temporaries removes them and leaves every target as it was.
    """

    def __init__(self) -> None:
        self._files: dict[Path, bytes] = {}

    def add(self, path, data) -> Path:
        """Stage ``data`` (bytes, or text written as UTF-8) for ``path``; returns the path."""
        path = Path(path)
        if path in self._files:
            raise ValueError(f"{path} is staged twice")
        self._files[path] = data.encode("utf-8") if isinstance(data, str) else bytes(data)
        return path

    def __len__(self) -> int:
        return len(self._files)

    def commit(self, *, make_folders: bool = True) -> list:
        """Write every staged file; returns their paths in the order they were added.

        ``make_folders`` creates missing destination folders (a report folder); without
        it a missing folder is an error, as for a single ``--out`` file. Ctrl-C is held
        for the commit, which only copies rendered bytes: it then ends with the report
        complete, never between two renames or with a temporary left behind.
        """
        made: list = []
        with _sigint_deferred():
            try:
                for path in self._files:
                    if make_folders:
                        _make_folder(path.parent, made)
                    elif not path.parent.is_dir():
                        raise FileNotFoundError(errno.ENOENT, "no such folder",
                                                str(path.parent))
                    if path.is_dir() and not path.is_symlink():
                        # rename(2) cannot replace a folder: fail before the first rename
                        raise IsADirectoryError(errno.EISDIR, "a folder is in the way",
                                                str(path))
                self._write()
            except BaseException:
                for folder in reversed(made):     # only the empty folders made here
                    with contextlib.suppress(OSError):
                        folder.rmdir()
                raise
        return list(self._files)

    def _write(self) -> None:
        temps = []
        try:
            for path, data in self._files.items():
                temps.append((_temp_beside(path, data), path))
            for tmp, path in temps:
                os.replace(tmp, path)
        finally:
            for tmp, _ in temps:
                tmp.unlink(missing_ok=True)


def atomic_write_bytes(path, data: bytes, *, make_folders: bool = False) -> Path:
    """Replace ``path`` with ``data`` atomically (a link at ``path`` is replaced, not
    followed); returns the path."""
    st = Staged()
    st.add(path, data)
    return st.commit(make_folders=make_folders)[0]


def atomic_write_text(path, text: str, *, make_folders: bool = False) -> Path:
    """:func:`atomic_write_bytes` of ``text`` in UTF-8."""
    return atomic_write_bytes(path, text.encode("utf-8"), make_folders=make_folders)
