"""Atomic file writes: nothing is ever written half.

A file is written to a temporary name in its own folder, flushed to disk, and moved over the target with
``os.replace`` (atomic on POSIX), so a reader sees either the old file or the new one, and an interrupted write
leaves the old file as it was.
"""

import os
import tempfile
from pathlib import Path

from .errors import InputError

__all__ = ["atomic_write", "write_atomic"]


def atomic_write(path, write, mode="w"):
    """Write through ``write(handle)`` into a temporary file beside ``path``, then move it into place.

    Parameters
    ----------
    path : path-like
        The target; its folder must exist.
    write : callable
        Called with the open handle.
    mode : {"w", "wb"}
        Text (UTF-8, ``\\n`` line ends) or binary.

    Returns
    -------
    pathlib.Path
    """
    path = Path(path)
    if not path.parent.is_dir():
        raise InputError(f"Parameter `path`: folder {str(path.parent)!r} does not exist")
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, mode, **({"encoding": "utf-8", "newline": "\n"} if "b" not in mode else {})) as fh:
            write(fh)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
    return path


def write_atomic(path, data):
    """Write ``data`` (str or bytes) to ``path`` atomically, creating its folder if needed.

    Parameters
    ----------
    path : path-like
    data : str or bytes

    Returns
    -------
    pathlib.Path
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    if isinstance(data, str):
        return atomic_write(path, lambda fh: fh.write(data), "w")
    if isinstance(data, (bytes, bytearray)):
        return atomic_write(path, lambda fh: fh.write(data), "wb")
    raise InputError(f"Parameter `data`: expected str or bytes, got {type(data).__name__}")
