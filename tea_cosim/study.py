"""Run the whole study: execute every notebook with papermill into ``results/``.

Notebooks are executed from ``notebooks/`` in name order. Each executed copy is written to a temporary file in
``results/`` and moved into place only when the notebook finished, so an interrupted run leaves the previous
results intact.
"""

import os
import tempfile
import time
from pathlib import Path

from .errors import TeaCosimError

__all__ = ["notebook_paths", "run_study", "FAST_PARAMETERS"]

#: Parameters that make each notebook quick (``make study FAST=1``).
FAST_PARAMETERS = {
    "00_plant.ipynb": {"map_points": 5},
    "02_motion_time_fit.ipynb": {"n_bootstrap": 50},
    "03_probabilistic_combination.ipynb": {"n_bootstrap": 200, "regularizers": [1e-3, 1e-1, 10.0]},
}


def _repo_root():
    return Path(__file__).resolve().parents[1]


def notebook_paths(folder=None):
    """The numbered notebooks of the study, in order."""
    folder = Path(folder or _repo_root() / "notebooks")
    paths = sorted(folder.glob("[0-9][0-9]_*.ipynb"))
    if not paths:
        raise TeaCosimError(f"Parameter `folder`: no numbered notebooks in {folder}")
    return paths


def run_study(out_dir=None, fast=False, notebooks=None, log=print):
    """Execute the study's notebooks into ``out_dir``.

    Parameters
    ----------
    out_dir : path-like, optional
        Where executed notebooks go (``<repo>/results`` by default).
    fast : bool
        Use :data:`FAST_PARAMETERS`.
    notebooks : list of path-like, optional
        A subset to run; all numbered notebooks by default.
    log : callable
        Receives one line per notebook.

    Returns
    -------
    list of pathlib.Path
        The executed notebooks.
    """
    import papermill

    out_dir = Path(out_dir or _repo_root() / "results")
    out_dir.mkdir(parents=True, exist_ok=True)
    done = []
    for path in [Path(p) for p in (notebooks or notebook_paths())]:
        params = FAST_PARAMETERS.get(path.name, {}) if fast else {}
        fd, tmp = tempfile.mkstemp(prefix=f".{path.stem}.", suffix=".ipynb", dir=out_dir)
        os.close(fd)
        start = time.perf_counter()
        try:
            papermill.execute_notebook(str(path), tmp, parameters=params, kernel_name="python3",
                                       progress_bar=False, cwd=str(path.parent))
        except Exception as exc:
            os.unlink(tmp)
            raise TeaCosimError(f"notebook {path.name} failed: {exc}") from exc
        target = out_dir / path.name
        os.replace(tmp, target)
        done.append(target)
        log(f"{path.name}: {time.perf_counter() - start:.1f} s -> {target}")
    return done
