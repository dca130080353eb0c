"""SIGTERM handled like SIGINT, and a temporary folder for the child processes of one run.

A process killed by the default SIGTERM action runs neither ``finally`` blocks nor ``atexit`` handlers, so a
study's staging folder, the Jupyter kernel's connection file and each plant's extracted FMU (``tea_plant_*``)
stay behind. :func:`terminate_as_interrupt` turns SIGTERM into an exception in the main thread, so the same
cleanup as for Ctrl-C runs. :func:`child_tempdir` points the temporary folder of every child process started
inside it (notebook kernels, Dask workers) at one folder that is removed at the end, however the children end.
"""

import contextlib
import os
import shutil
import signal
import tempfile
import threading

__all__ = ["Terminated", "terminate_as_interrupt", "child_tempdir"]


class Terminated(KeyboardInterrupt):
    """SIGTERM arrived; raised in the main thread so that cleanup runs as for Ctrl-C."""


@contextlib.contextmanager
def terminate_as_interrupt():
    """Within the block, SIGTERM raises :class:`Terminated` (a KeyboardInterrupt) in the main thread.

    A second SIGTERM during the cleanup is ignored, so the cleanup is not cut short. Outside the main thread
    (where Python cannot install handlers) the block runs unchanged.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    state = {"raised": False}

    def handler(signum, frame):
        if state["raised"]:
            return
        state["raised"] = True
        raise Terminated(f"terminated by signal {signum}")

    previous = signal.signal(signal.SIGTERM, handler)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, signal.SIG_DFL if previous is None else previous)


@contextlib.contextmanager
def child_tempdir(parent=None, prefix="tea_cosim_run_"):
    """Give child processes started within the block a fresh ``TMPDIR`` (and Jupyter runtime folder).

    Parameters
    ----------
    parent : path-like, optional
        Where to make the folder; the system's temporary folder by default.
    prefix : str
        Start of the folder's name.

    Yields
    ------
    str
        The folder; it and everything the children left in it are removed when the block ends.
    """
    tempfile.gettempdir()  # pins this process's own temporary folder before TMPDIR changes for the children
    folder = tempfile.mkdtemp(prefix=prefix, dir=None if parent is None else os.fspath(parent))
    names = ("TMPDIR", "JUPYTER_RUNTIME_DIR")
    saved = {name: os.environ.get(name) for name in names}
    try:
        for name in names:
            os.environ[name] = folder
        yield folder
    finally:
        for name, value in saved.items():
            if value is None:
                os.environ.pop(name, None)
            else:
                os.environ[name] = value
        shutil.rmtree(folder, ignore_errors=True)
