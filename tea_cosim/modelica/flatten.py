"""Parse and flatten a Modelica package with pymoca into CasADi expressions.

pymoca 0.12 needs two adjustments, made here rather than in a fork:

* its CasADi generator maps ``/`` to ``MX.__div__``, which CasADi 3.8 no longer has;
* it cannot translate ``assert``; the asserts are lifted out of the flat tree into Boolean-valued
  variables ``_assert<i>`` whose descriptions carry the messages, so that the build can check them in C.
"""

import fnmatch
import os
from dataclasses import dataclass, field

__all__ = ["FlatVariable", "FlatModel", "flatten_model", "ASSERT_PREFIX"]

ASSERT_PREFIX = "_assert"


@dataclass
class FlatVariable:
    """One scalar variable of the flat model, with the metadata the FMU needs.

    Parameters
    ----------
    name : str
        Flat (dotted) name, for instance ``"petiole.length"``; lifted asserts are named ``_assert<i>``.
    kind : str
        ``"state"``, ``"algebraic"``, ``"input"`` or ``"parameter"``.
    description : str
        The declaration's comment (for a lifted assert, its message).
    unit : str or None
        Modelica ``unit`` attribute, None when not given.
    quantity : str or None
        Modelica ``quantity`` attribute, None when not given.
    start, min, max : float or None
        The ``start``, ``min`` and ``max`` attributes, in ``unit``; None when absent or not a number.
    is_boolean : bool
        Whether the variable is declared ``Boolean`` (lifted asserts are).
    is_output : bool
        Whether the declaration has the ``output`` prefix.
    is_protected : bool
        Whether it is declared in a ``protected`` section (lifted asserts are).
    value : float or casadi.MX or None
        For a parameter, its binding: a number, or a CasADi expression of other parameters (a calculated
        parameter); None for the other kinds.
    """

    name: str
    kind: str  # "state", "algebraic", "input", "parameter"
    description: str = ""
    unit: str | None = None
    quantity: str | None = None
    start: float | None = None
    min: float | None = None
    max: float | None = None
    is_boolean: bool = False
    is_output: bool = False
    is_protected: bool = False
    value: object = None  # a float, or a CasADi expression of other parameters


@dataclass
class FlatModel:
    """The flat DAE ``0 = residual(der(x), x, alg, u, p)`` and its variables.

    Parameters
    ----------
    name : str
        Full name of the flattened model, for instance ``"TeaPlucking.LeafOnBranch"``.
    states : list of FlatVariable
        The differentiated variables ``x``.
    algebraics : list of FlatVariable
        The algebraic variables ``alg``, lifted asserts included.
    inputs : list of FlatVariable
        The inputs ``u`` (top-level ``input`` declarations included).
    parameters : list of FlatVariable
        The parameters ``p``, free and calculated (see :attr:`FlatVariable.value`).
    symbols : dict of str to casadi.MX
        The CasADi symbol of every variable, by name.
    der_symbols : dict of str to casadi.MX
        The symbol of ``der(x)``, by state name.
    equations : list of casadi.MX
        The residuals, each equal to 0.
    asserts : list of (str, str)
        The lifted asserts: the Boolean variable's name and the assert's message.
    """

    name: str
    states: list  # list[FlatVariable]
    algebraics: list
    inputs: list
    parameters: list
    symbols: dict  # name -> casadi.MX symbol
    der_symbols: dict  # state name -> casadi.MX symbol of its derivative
    equations: list  # list[casadi.MX], each = 0
    asserts: list = field(default_factory=list)  # list[(variable name, message)]


def _patch_pymoca():
    from pymoca.backends.casadi import generator

    generator.OP_MAP["/"] = "__truediv__"


def _parse_folder(folder):
    from pymoca import parser

    tree = None
    paths = []
    for root, _dirs, files in os.walk(folder):
        for item in sorted(fnmatch.filter(files, "*.mo")):
            paths.append(os.path.join(root, item))
    if not paths:
        raise FileNotFoundError(f"Parameter `source_dir`: no .mo files under {folder!r}")
    for path in sorted(paths):
        with open(path, encoding="utf-8") as f:
            parsed = parser.parse(f.read())
        if parsed is None:
            raise ValueError(f"pymoca could not parse {path}")
        if tree is None:
            tree = parsed
        else:
            tree.extend(parsed)
    return tree


def _lift_asserts(flat_class):
    """Replace each ``assert(cond, msg)`` by a Boolean variable defined as ``cond``; return (name, msg) pairs."""
    from pymoca import ast

    asserts = []
    kept = []
    for eq in flat_class.equations:
        if isinstance(eq, ast.Function) and eq.name == "assert":
            cond, message = eq.arguments[0], eq.arguments[1]
            text = getattr(message, "value", str(message))
            name = f"{ASSERT_PREFIX}{len(asserts)}"
            flat_class.symbols[name] = ast.Symbol(
                name=name, type=ast.ComponentRef(name="Boolean"), comment=str(text)
            )
            kept.append(ast.Equation(left=ast.ComponentRef(name=name), right=cond))
            asserts.append((name, str(text)))
        else:
            kept.append(eq)
    flat_class.equations = kept
    return asserts


def _ref_parts(ref):
    parts = []
    while ref is not None and getattr(ref, "name", None):
        parts.append(ref.name)
        ref = ref.child[0] if ref.child else None
    return parts


def _find_class(tree, parts):
    node = tree
    for part in parts:
        classes = getattr(node, "classes", {})
        if part not in classes:
            return None
        node = classes[part]
    return node


def _collect_metadata(tree, class_parts, prefix="", out=None):
    """Descriptions and prefixes of every scalar, from the unflattened tree.

    pymoca's flattening drops the comment and the input/output prefix of a variable declared with a
    user-defined type (``input SI.Position y "..."``), so they are read here from the declarations.
    """
    out = {} if out is None else out
    cls = _find_class(tree, class_parts)
    if cls is None:
        return out
    for name, sym in cls.symbols.items():
        full = prefix + name
        type_parts = _ref_parts(sym.type)
        sub = _find_class(tree, type_parts)
        # a component of a model or connector class: recurse; a variable of a type: record
        if sub is not None and sub.type in ("model", "connector", "block", "record", "class"):
            _collect_metadata(tree, type_parts, full + ".", out)
            continue
        out[full] = {
            "description": sym.comment or "",
            "boolean": type_parts[-1:] == ["Boolean"],
            "protected": str(getattr(sym, "visibility", "")).lower().endswith("protected"),
            "prefixes": list(sym.prefixes),
        }
    return out


def _as_float(value):
    try:
        return float(value)
    except (TypeError, ValueError):
        return None


def flatten_model(source_dir, model_name):
    """Parse every ``.mo`` file under ``source_dir`` and flatten ``model_name``.

    Parameters
    ----------
    source_dir : str or os.PathLike
        Folder holding the Modelica package (searched recursively).
    model_name : str
        Full name of the model, for instance ``"TeaPlucking.LeafOnBranch"``.

    Returns
    -------
    FlatModel
    """
    _patch_pymoca()
    from pymoca import ast
    from pymoca.backends.casadi.generator import Generator, GeneratorWalker, _merge_default_options
    from pymoca.backends.casadi.model import Model  # noqa: F401  (imported for its side effects on pymoca)
    from pymoca.tree import flatten

    tree = _parse_folder(os.fspath(source_dir))
    import copy

    flat_tree = flatten(copy.deepcopy(tree), ast.ComponentRef.from_string(model_name))
    flat_class = flat_tree.classes[model_name]
    asserts = _lift_asserts(flat_class)
    meta = _collect_metadata(tree, model_name.split("."))
    for name, msg in asserts:
        meta[name] = {"description": msg, "boolean": True, "protected": True, "prefixes": []}

    gen = Generator(flat_tree, model_name, _merge_default_options({}))
    GeneratorWalker().walk(gen, flat_tree)
    model = gen.model

    symbols = {}

    def var(v, kind):
        name = v.symbol.name()
        symbols[name] = v.symbol
        info = meta.get(name, {})
        unit = getattr(v, "unit", None)
        unit = unit if isinstance(unit, str) and unit else None
        quantity = v.quantity if isinstance(getattr(v, "quantity", None), str) and v.quantity else None
        return FlatVariable(
            name=name,
            kind=kind,
            description=info.get("description", ""),
            unit=unit,
            quantity=quantity,
            start=_as_float(v.start),
            min=_as_float(v.min),
            max=_as_float(v.max),
            is_boolean=info.get("boolean", False) or v.python_type is bool,
            is_output="output" in info.get("prefixes", []),
            is_protected=info.get("protected", False),
            value=v.value if kind == "parameter" else None,
        )

    states = [var(v, "state") for v in model.states]
    # top-level inputs come out of pymoca as algebraic variables (see _collect_metadata)
    is_top_input = [("input" in meta.get(v.symbol.name(), {}).get("prefixes", [])) and "." not in v.symbol.name()
                    for v in model.alg_states]
    algebraics = [var(v, "algebraic") for v, top in zip(model.alg_states, is_top_input) if not top]
    inputs = [var(v, "input") for v in model.inputs]
    inputs += [var(v, "input") for v, top in zip(model.alg_states, is_top_input) if top]
    parameters = [var(v, "parameter") for v in model.parameters]
    der_symbols = {s.name: d.symbol for s, d in zip(states, model.der_states)}
    return FlatModel(
        name=model_name,
        states=states,
        algebraics=algebraics,
        inputs=inputs,
        parameters=parameters,
        symbols=symbols,
        der_symbols=der_symbols,
        equations=list(model.equations),
        asserts=asserts,
    )
