"""Write files so that an interrupted or failed run never leaves half a file.

Output goes to a temporary file in the destination's folder and is renamed
into place only once it is complete; on any error the temporary file is
removed and the previous file, if any, is left untouched. The file gets the
permissions ``open()`` would give it: an existing file keeps its mode, a new
one gets 0666 less the umask (the temporary file's private 0600 is not kept).
"""

from __future__ import annotations

import contextlib
import os
import stat
import tempfile
from pathlib import Path

__all__ = ["atomic_output", "atomic_write_text", "atomic_write_bytes", "remove_pending"]

_PENDING: set[str] = set()
"""Temporary files of the atomic writes in progress (a hard stop on a second Ctrl-C removes them)."""


def remove_pending() -> None:
    """Remove the temporary files of every atomic write still in progress (the command is being stopped)."""
    for tmp in list(_PENDING):
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        _PENDING.discard(tmp)


def _mode_like_open(path: Path) -> int:
    """The permission bits ``open(path, "w")`` leaves: the existing file's, else 0666 without the umask."""
    try:
        return stat.S_IMODE(os.stat(path).st_mode)
    except FileNotFoundError:
        umask = os.umask(0o022)  # reading the umask means setting it; put it straight back
        os.umask(umask)
        return 0o666 & ~umask


@contextlib.contextmanager
def atomic_output(path, mode: str = "w", encoding: str | None = "utf-8"):
    """Context manager yielding a file object whose content replaces ``path`` on success.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> target = pathlib.Path(tempfile.mkdtemp()) / "out.txt"
    >>> with atomic_output(target) as fh:
    ...     _ = fh.write("done")
    >>> target.read_text()
    'done'
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    _PENDING.add(tmp)
    binary = "b" in mode
    try:
        with os.fdopen(fd, mode, encoding=None if binary else encoding) as fh:
            yield fh
            fh.flush()
            os.fchmod(fh.fileno(), _mode_like_open(path))
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise
    finally:
        _PENDING.discard(tmp)


def atomic_write_text(path, text: str) -> None:
    """Replace ``path`` with ``text`` (UTF-8) atomically."""
    with atomic_output(path, "w") as fh:
        fh.write(text)


def atomic_write_bytes(path, data: bytes) -> None:
    """Replace ``path`` with ``data`` atomically."""
    with atomic_output(path, "wb", encoding=None) as fh:
        fh.write(data)
