"""The notebooks are narrative and calls: at most 100 lines of code each, no definitions, the study's first cell."""

import ast
import json
from pathlib import Path

import pytest

NOTEBOOKS = Path(__file__).resolve().parents[1] / "notebooks"
MAX_CODE_LINES = 100


def notebooks():
    return sorted(p.name for p in NOTEBOOKS.glob("[0-9][0-9]_*.ipynb"))


def code_cells(name):
    nb = json.loads((NOTEBOOKS / name).read_text())
    return ["".join(c["source"]) for c in nb["cells"] if c["cell_type"] == "code"]


def code_lines(source):
    """Lines that are neither blank nor comments."""
    return [line for line in source.splitlines() if line.strip() and not line.strip().startswith("#")]


def test_code_lines_are_counted_as_documented():
    src = "import numpy as np\n\n# a comment\n   # an indented comment\nx = 1  # trailing comment counts\n"
    assert code_lines(src) == ["import numpy as np", "x = 1  # trailing comment counts"]


@pytest.mark.parametrize("name", notebooks())
def test_at_most_100_lines_of_code(name):
    n = sum(len(code_lines(src)) for src in code_cells(name))
    assert n <= MAX_CODE_LINES, f"{name} has {n} lines of code (at most {MAX_CODE_LINES}): move code into the package"


@pytest.mark.parametrize("name", notebooks())
def test_no_functions_or_classes_are_defined(name):
    for src in code_cells(name):
        tree = ast.parse(src)  # also fails on a cell that is not valid Python
        defined = [node for node in ast.walk(tree)
                   if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef))]
        assert not defined, f"{name} defines {[d.name for d in defined]}: put it in the package"


@pytest.mark.parametrize("name", notebooks())
def test_first_code_cell_sets_up_the_notebook(name):
    body = ast.parse(code_cells(name)[0]).body
    assert len(body) == 2, "the first code cell should do the set-up only"
    imp, call = body
    assert isinstance(imp, ast.ImportFrom) and imp.module == "tea_cosim.notebook" and \
        [a.name for a in imp.names] == ["setup"]
    assert isinstance(call, ast.Expr) and ast.unparse(call) == "setup()"


@pytest.mark.parametrize("name", notebooks())
def test_a_cell_is_tagged_parameters(name):
    nb = json.loads((NOTEBOOKS / name).read_text())
    tagged = [c for c in nb["cells"] if "parameters" in c.get("metadata", {}).get("tags", [])]
    assert len(tagged) == 1 and tagged[0]["cell_type"] == "code"
