"""What every study notebook calls first: warnings as errors, and common figure defaults.

The notebooks are part of the test suite (executed with papermill), so a warning from the package, NumPy,
SciPy or matplotlib in a notebook is a failure, as in pytest. Warnings raised by the Jupyter machinery itself
(kernel, messaging) are left as warnings: they are not about the study and occur outside the cells.
"""

import warnings

__all__ = ["setup", "JUPYTER_MODULES"]

#: Modules whose warnings are not turned into errors (regular expression on the warning's module).
JUPYTER_MODULES = r"(ipykernel|zmq|jupyter_client|jupyter_core|traitlets|IPython|tornado|asyncio|comm|debugpy)"


def setup(strict=True):
    """Turn warnings into errors (``strict``) and set matplotlib's figure defaults for the study."""
    import matplotlib

    if strict:
        warnings.simplefilter("error")
        warnings.filterwarnings("default", module=JUPYTER_MODULES)
    matplotlib.rcParams.update({"figure.dpi": 100, "savefig.dpi": 120, "axes.grid": True, "grid.alpha": 0.3})
