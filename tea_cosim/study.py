"""Run the whole study: notebooks, figures, headline numbers, benchmarks and an index page in ``results/``.

``run_study`` executes every numbered notebook with papermill, renders each to HTML, saves every figure it
shows as PNG and SVG, collects the numbers each notebook reports (:func:`tea_cosim.notebook.report`) and the
benchmarks' JSON lines into ``results/summary.json``, writes ``results/index.html`` linking it all, and
returns a short table of our numbers beside the paper's.

The whole run is written into a staging folder beside ``results/`` and swapped in only when everything has
finished, so an interrupted or failed run leaves the previous results intact (and removes its staging folder).
SIGTERM is handled like Ctrl-C, and the notebook kernels keep their temporary files (extracted FMUs, the
kernel's connection file) inside the staging folder, so nothing is left behind either way.

Only a folder that a previous study wrote (it holds the marker file :data:`STUDY_MARKER`, or, from before the
marker, a study's ``summary.json`` and ``index.html``) or an empty one is ever replaced: anything else given as
the output is refused, and no user file is deleted. A lock file beside the output (:data:`LOCK_SUFFIX`, held
with ``fcntl.flock`` for the whole run) makes a second study into the same folder refuse at once instead of
racing the first.
"""

import base64
import fcntl
import html
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from ._atomic import write_atomic
from ._signals import child_tempdir, terminate_as_interrupt
from .errors import TeaCosimError
from .notebook import REPORT_MIME

__all__ = ["notebook_paths", "run_study", "FAST_PARAMETERS", "BENCHMARKS", "summary_table", "write_atomic",
           "STUDY_MARKER", "LOCK_SUFFIX"]

#: File every study writes into its output folder; only a folder holding it is ever replaced.
STUDY_MARKER = "tea-cosim-study.json"
#: The lock file of an output folder ``results`` is ``.results`` + this, beside it.
LOCK_SUFFIX = ".lock"

#: Parameters that make each notebook quick (``make study FAST=1``).
FAST_PARAMETERS = {
    "00_plant.ipynb": {"map_points": 5},
    "01_stiffness_measurement.ipynb": {"n_branches": 12, "averaging_times": [0.2, 1.0, 3.0],
                                       "noise_scales": [0.0, 1.0, 4.0], "repeats": 6},
    "02_motion_time_fit.ipynb": {"n_bootstrap": 50},
    "03_probabilistic_combination.ipynb": {"n_bootstrap": 200, "regularizers": [1e-3, 1e-1, 10.0]},
    "05_calibration.ipynb": {"n_measure": 12, "n_mechanisms": 6, "robust_seeds": [1], "conflict_values": [1.0, 0.5],
                             "n_synthetic": 20},
    "04_plucking_experiment.ipynb": {"n_monte_carlo": 60, "n_workers": 0, "sensitivity_leaves": 6,
                                     "sensitivity_levels": {"sensor_noise": [0.0, 3.0], "grip_force": [6.0, 16.0],
                                                            "teacher_variability": [2.0], "step": [0.02]}},
    "06_claims.ipynb": {"n_teachings": 4, "n_leaves": 6, "n_low": 5, "n_high": 5, "n_heldout": 3, "n_workers": 0,
                        "cv_seeds": [0], "cv_grid": "fast", "grid_teachings": 2},
}

#: Benchmarks the study runs (quick ones; ``benchmarks/bench_experiment.py`` is run by ``make bench``).
BENCHMARKS = ("bench_plant.py", "bench_cosim.py", "bench_promp.py", "bench_robot.py")


def _repo_root():
    return Path(__file__).resolve().parents[1]


def notebook_paths(folder=None):
    """The numbered notebooks of the study, in order.

    Parameters
    ----------
    folder : path-like, optional
        Where to look for ``NN_*.ipynb`` files (two digits, an underscore); default the checkout's
        ``notebooks/`` folder.

    Returns
    -------
    list of pathlib.Path
        Sorted by name.

    Raises
    ------
    TeaCosimError
        If the folder holds no numbered notebook.
    """
    folder = Path(folder or _repo_root() / "notebooks")
    paths = sorted(folder.glob("[0-9][0-9]_*.ipynb"))
    if not paths:
        raise TeaCosimError(f"Parameter `folder`: no numbered notebooks in {folder}")
    return paths


def _execute(path, out_dir, params):
    import papermill

    fd, tmp = tempfile.mkstemp(prefix=f".{path.stem}.", suffix=".ipynb", dir=out_dir)
    os.close(fd)
    try:
        # progress: a bar of the notebook's cells, and the cells' own bars (their stderr) as they run
        papermill.execute_notebook(str(path), tmp, parameters=params, kernel_name="python3",
                                   progress_bar={"desc": path.name, "leave": False}, stderr_file=sys.stderr,
                                   cwd=str(path.parent))
    except Exception as exc:
        os.unlink(tmp)
        raise TeaCosimError(f"notebook {path.name} failed: {exc}") from exc
    target = out_dir / path.name
    os.replace(tmp, target)
    return target


def _harvest(executed, fig_dir):
    """Figures (written as PNG and SVG) and reported numbers of an executed notebook."""
    import nbformat

    nb = nbformat.read(str(executed), as_version=4)
    figures, reports = [], {}
    n = 0
    for cell in nb.cells:
        for out in cell.get("outputs", []):
            data = out.get("data", {})
            if REPORT_MIME in data:
                rep = data[REPORT_MIME]
                reports[rep["section"]] = rep["numbers"]
            if "image/png" in data:
                stem = f"{executed.stem}_fig{n:02d}"
                png = write_atomic(fig_dir / f"{stem}.png", base64.b64decode(data["image/png"]))
                svg = None
                if "image/svg+xml" in data:
                    text = data["image/svg+xml"]
                    svg = write_atomic(fig_dir / f"{stem}.svg", "".join(text) if isinstance(text, list) else text)
                figures.append((png, svg))
                n += 1
    return nb, figures, reports


def _render_html(nb, target):
    from nbconvert import HTMLExporter

    body, _ = HTMLExporter(template_name="classic").from_notebook_node(nb)
    return write_atomic(target, body)


def _run_benchmark(script, log):
    start = time.perf_counter()
    proc = subprocess.run([sys.executable, str(script)], capture_output=True, text=True)
    if proc.returncode != 0:
        raise TeaCosimError(f"benchmark {script.name} failed:\n{proc.stderr[-2000:]}")
    last = proc.stdout.strip().splitlines()[-1]
    try:
        result = json.loads(last)
    except json.JSONDecodeError as exc:
        raise TeaCosimError(f"benchmark {script.name}: last line is not JSON: {last!r}") from exc
    log(f"{script.name}: {time.perf_counter() - start:.1f} s")
    return result


def summary_table(summary):
    """Our headline numbers beside the paper's, as lines of text.

    Parameters
    ----------
    summary : dict
        A study summary as :func:`run_study` returns it (and writes to ``summary.json``); the sections it
        reads (``motion_time_law``, ``table_ii``, ``stiffness_measurement``, ``experiment``, ``benchmarks``)
        are each optional, and a missing one gives no row.

    Returns
    -------
    list of str
        A header line, then one line per quantity: name, our value, the paper's.
    """
    lines = [f"{'quantity':<50}{'ours (simulated)':<30}paper"]

    def row(name, ours, theirs):
        lines.append(f"{name:<50}{ours:<30}{theirs}")

    law = summary.get("motion_time_law")
    if law:
        row("motion time law T(k)", law["chosen_law"], law["paper_law"])
    t2 = summary.get("table_ii")
    if t2:
        for method in ("probabilistic", "non_probabilistic"):
            r, p = t2["rmse"][method], t2["paper"][method]
            row(f"Table II {method} (Y m, Z m, thX rad)",
                f"{r['Y_m']:.4f} {r['Z_m']:.4f} {r['thetaX_rad']:.3f}",
                f"{p['Y_m']:.4f} {p['Z_m']:.4f} {p['thetaX_rad']:.3f}")
    st = summary.get("stiffness_measurement")
    if st:
        row("stiffness: median |error|", f"{100 * st.get('median_abs_error', float('nan')):.1f} %", "(not reported)")
    ex = summary.get("experiment")
    if ex:
        from .paper import QUALITATIVE_FIG8

        for strategy, c in ex.get("counts_20", {}).items():
            counts = " / ".join(str(c.get(o, 0)) for o in ("success", "partial", "failure"))
            row(f"{ex.get('n_trials', '?')} trials: {strategy} (S / P / F)", counts,
                QUALITATIVE_FIG8.get(strategy, "")[:60])
        for strategy, r in ex.get("rates_mc", {}).items():
            rates = " / ".join(f"{100 * r.get(o, 0):.1f}" for o in ("success", "partial", "failure"))
            row(f"{ex.get('n_monte_carlo', '?')} leaves: {strategy} (S / P / F %)", rates, "")
    for name, b in summary.get("benchmarks", {}).items():
        key = "real_time_factor" if "real_time_factor" in b else ("ratio" if "ratio" in b else None)
        if key:
            row(f"{name}: {key}", f"{b[key]:.3g}", "")
    return lines


def _parameters_for(path, fast, overrides):
    """The fast parameters (if asked) and the overrides that this notebook declares in its parameters cell."""
    import papermill

    params = dict(FAST_PARAMETERS.get(path.name, {})) if fast else {}
    declared = papermill.inspect_notebook(str(path))
    params.update({k: v for k, v in (overrides or {}).items() if k in declared})
    return params


def run_study(out_dir=None, fast=False, notebooks=None, benchmarks=True, log=print, parameters=None):
    """Execute the study into ``out_dir``.

    Parameters
    ----------
    out_dir : path-like, optional
        Output folder (``<repo>/results`` by default).
    fast : bool
        Run the notebooks with :data:`FAST_PARAMETERS`.
    notebooks : list of path-like, optional
        A subset; all numbered notebooks by default.
    benchmarks : bool
        Also run :data:`BENCHMARKS` and record their numbers.
    log : callable
        Receives progress lines.
    parameters : dict, optional
        Notebook parameters to set (for instance ``{"seed": 3, "n_trials": 50}``), given to every notebook
        whose parameters cell declares them; they take precedence over the fast ones.

    Returns
    -------
    dict
        The summary (also written to ``summary.json``).
    """
    known = set()
    for path in [Path(p) for p in (notebooks or notebook_paths())]:
        import papermill

        known |= set(papermill.inspect_notebook(str(path)))
    unknown = sorted(set(parameters or {}) - known)
    if unknown:
        raise TeaCosimError(f"Parameter `parameters`: no notebook declares {unknown}; known: {sorted(known)}")
    final_dir = Path(out_dir or _repo_root() / "results")
    _check_replaceable(final_dir)
    final_dir.parent.mkdir(parents=True, exist_ok=True)
    with _locked(final_dir), terminate_as_interrupt():
        _check_replaceable(final_dir)  # again under the lock: another study may have just written it
        out_dir = Path(tempfile.mkdtemp(prefix=f".{final_dir.name}.partial-", dir=final_dir.parent))
        try:
            # the kernels' temporary files live in the staging folder and go with it
            with child_tempdir(parent=out_dir, prefix=".tmp-"):
                summary = _run_into(out_dir, final_dir, fast, notebooks, benchmarks, log, parameters)
            write_atomic(out_dir / STUDY_MARKER, json.dumps({"written_by": "tea_cosim.study.run_study"}) + "\n")
            _swap_in(out_dir, final_dir)
        except BaseException:
            shutil.rmtree(out_dir, ignore_errors=True)
            raise
    log(f"study written to {final_dir} in {summary['seconds']} s")
    return summary


def _check_replaceable(final_dir):
    """Refuse an output that is not a folder, or a non-empty folder that no study wrote."""
    if final_dir.is_symlink() or (final_dir.exists() and not final_dir.is_dir()):
        raise TeaCosimError(f"Parameter `out_dir`: {final_dir} exists and is not a folder; a study writes a "
                            "folder and will not replace it")
    if final_dir.is_dir() and not _written_by_study(final_dir) and any(final_dir.iterdir()):
        raise TeaCosimError(f"Parameter `out_dir`: {final_dir} holds files that no study wrote (no "
                            f"{STUDY_MARKER} marker in it); give an empty or new folder, or a previous "
                            "study's, so that nothing of yours is deleted")


def _written_by_study(folder):
    """The folder holds the marker, or is a study's output from before the marker (its summary and index)."""
    if (folder / STUDY_MARKER).is_file():
        return True
    try:
        summary = json.loads((folder / "summary.json").read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return False
    return (isinstance(summary, dict) and summary.get("simulated") is True and "notebooks" in summary
            and (folder / "index.html").is_file())


class _locked:
    """Hold ``.<name>.lock`` beside ``final_dir`` with ``flock`` (released by the kernel even on a crash)."""

    def __init__(self, final_dir):
        self.final_dir = final_dir
        self.path = final_dir.parent / f".{final_dir.name}{LOCK_SUFFIX}"
        self.fd = None

    def __enter__(self):
        fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            os.close(fd)
            raise TeaCosimError(f"Parameter `out_dir`: another study is writing into {self.final_dir} "
                                f"(it holds {self.path}); wait for it or choose another folder") from None
        # the previous holder removes the file when it finishes: a lock on its old inode would guard nothing
        if os.fstat(fd).st_ino != getattr(_stat_or_none(self.path), "st_ino", None):
            os.close(fd)
            raise TeaCosimError(f"Parameter `out_dir`: another study just finished writing beside {self.path}; "
                                "run again")
        os.ftruncate(fd, 0)
        os.write(fd, f"{os.getpid()}\n".encode())
        self.fd = fd
        return self

    def __exit__(self, *exc):
        try:
            os.unlink(self.path)
        finally:
            os.close(self.fd)


def _stat_or_none(path):
    try:
        return os.stat(path)
    except FileNotFoundError:
        return None


def _swap_in(staging, final_dir):
    """Replace ``final_dir`` by ``staging`` with two renames (the old results are removed afterwards)."""
    old = None
    if final_dir.exists():
        old = Path(tempfile.mkdtemp(prefix=f".{final_dir.name}.previous-", dir=final_dir.parent))
        os.rmdir(old)
        os.replace(final_dir, old)
    try:
        os.replace(staging, final_dir)
    except BaseException:
        if old is not None:
            os.replace(old, final_dir)  # put the previous results back
        raise
    if old is not None:
        shutil.rmtree(old, ignore_errors=True)


def _run_into(out_dir, final_dir, fast, notebooks, benchmarks, log, parameters):
    fig_dir = out_dir / "figures"
    summary = {"fast": bool(fast), "simulated": True, "notebooks": {}}
    entries = []
    start_all = time.perf_counter()
    for path in [Path(p) for p in (notebooks or notebook_paths())]:
        params = _parameters_for(path, fast, parameters)
        start = time.perf_counter()
        executed = _execute(path, out_dir, params)
        nb, figures, reports = _harvest(executed, fig_dir)
        page = _render_html(nb, out_dir / f"{path.stem}.html")
        summary.update(reports)
        rel = [(str(p.relative_to(out_dir)), str(s.relative_to(out_dir)) if s else None) for p, s in figures]
        summary["notebooks"][path.name] = {"seconds": round(time.perf_counter() - start, 2), "figures": rel,
                                           "parameters": params}
        entries.append((path.name, page.name, rel))
        log(f"{path.name}: {time.perf_counter() - start:.1f} s, {len(figures)} figures")
    if benchmarks:
        summary["benchmarks"] = {}
        for name in BENCHMARKS:
            script = _repo_root() / "benchmarks" / name
            if script.exists():
                summary["benchmarks"][name[:-3]] = _run_benchmark(script, log)
    summary["seconds"] = round(time.perf_counter() - start_all, 1)
    from .report import write_report

    write_report(out_dir, summary, entries)  # sets summary["claims"], writes index.html
    write_atomic(out_dir / "summary.json", json.dumps(summary, indent=2, sort_keys=True) + "\n")
    for line in summary_table(summary):
        log(line)
    return summary
