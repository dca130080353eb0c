"""What every study notebook calls: warnings as errors, figure defaults, and reporting headline numbers.

The notebooks are part of the test suite (executed with papermill), so a warning from the package, NumPy,
SciPy or matplotlib in a notebook is a failure, as in pytest. Warnings raised by the Jupyter machinery itself
(kernel, messaging) are left as warnings: they are not about the study and occur outside the cells.

:func:`report` shows a notebook's headline numbers as a JSON output tagged for the study runner
(:mod:`tea_cosim.study`), which collects them into ``results/summary.json``: notebooks write no files.
"""

import json
import math
import warnings

import numpy as np

__all__ = ["setup", "report", "REPORT_MIME", "JUPYTER_MODULES"]

#: Modules whose warnings are not turned into errors (regular expression on the warning's module).
JUPYTER_MODULES = r"(ipykernel|zmq|jupyter_client|jupyter_core|traitlets|IPython|tornado|asyncio|comm|debugpy|matplotlib_inline)"
#: MIME type of the outputs :func:`report` makes.
REPORT_MIME = "application/vnd.tea-cosim.report+json"


def setup(strict=True):
    """Turn warnings into errors (``strict``), and make figures PNG and SVG with the study's defaults."""
    import matplotlib

    if strict:
        warnings.simplefilter("error")
        warnings.filterwarnings("default", module=JUPYTER_MODULES)
    matplotlib.rcParams.update({"figure.dpi": 100, "savefig.dpi": 120, "axes.grid": True, "grid.alpha": 0.3})
    try:
        from matplotlib_inline.backend_inline import set_matplotlib_formats

        set_matplotlib_formats("png", "svg")
    except ImportError:  # pragma: no cover - outside Jupyter
        pass


def _plain(value):
    if isinstance(value, dict):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple, np.ndarray)):
        return [_plain(v) for v in np.asarray(value, dtype=object).tolist()] if isinstance(value, np.ndarray) \
            else [_plain(v) for v in value]
    if isinstance(value, (np.floating, float)):
        v = float(value)
        return v if math.isfinite(v) else None
    if isinstance(value, (np.integer,)):
        return int(value)
    if isinstance(value, (np.bool_,)):
        return bool(value)
    return value


def report(section, numbers):
    """Show ``numbers`` (a dict of plain values or arrays) as this notebook's headline numbers.

    Parameters
    ----------
    section : str
        Key under which ``results/summary.json`` stores them.
    numbers : dict

    Returns
    -------
    dict
        The numbers as JSON-ready values.
    """
    from IPython.display import display

    data = _plain(dict(numbers))
    json.dumps(data)  # fail here, in the notebook, if something is not serialisable
    display({REPORT_MIME: {"section": section, "numbers": data}, "text/plain": f"headline numbers: {section}"},
            raw=True)
    return data
