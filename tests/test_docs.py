"""Meta-tests: every module declares __all__, and every public argument is documented."""

import enum
import importlib
import inspect
import pkgutil
import re

import pytest

import tea_cosim

MODULES = sorted(
    m.name for m in pkgutil.walk_packages(tea_cosim.__path__, "tea_cosim.")
    if not m.name.split(".")[-1].startswith("_")
)
# arguments every reader understands without a word
SELF_EVIDENT = {"self", "cls", "args", "kwargs"}


def public_callables():
    for name in MODULES:
        module = importlib.import_module(name)
        for attr in getattr(module, "__all__", []):
            obj = getattr(module, attr)
            if getattr(obj, "__module__", None) != name:
                continue  # re-exported: checked where it is defined
            if inspect.isclass(obj):
                yield f"{name}.{attr}", obj, obj.__doc__ or ""
                for meth_name, meth in vars(obj).items():
                    if meth_name.startswith("_") or not callable(meth):
                        continue
                    func = meth.__func__ if isinstance(meth, (classmethod, staticmethod)) else meth
                    if inspect.isfunction(func):
                        yield f"{name}.{attr}.{meth_name}", func, func.__doc__ or ""
            elif inspect.isfunction(obj):
                yield f"{name}.{attr}", obj, obj.__doc__ or ""


@pytest.mark.parametrize("name", MODULES)
def test_module_declares_all(name):
    module = importlib.import_module(name)
    assert hasattr(module, "__all__"), f"{name} has no __all__"
    for attr in module.__all__:
        assert hasattr(module, attr), f"{name}.__all__ names missing {attr}"


def test_every_public_argument_is_documented():
    missing = []
    for qualname, obj, doc in public_callables():
        try:
            target = obj.__init__ if inspect.isclass(obj) else obj
            params = inspect.signature(target).parameters
        except (TypeError, ValueError):
            continue
        if inspect.isclass(obj) and target is object.__init__:
            continue
        # enum classes (e.g. tea_cosim.outcome.Outcome) inherit enum.Enum.__init__(self, *args, **kwds):
        # enum machinery, not arguments a user passes
        if inspect.isclass(obj) and target is enum.Enum.__init__:
            continue
        for p in params:
            if p in SELF_EVIDENT or p.startswith("_"):
                continue
            if not re.search(rf"\b{re.escape(p)}\b", doc):
                missing.append(f"{qualname}({p})")
    assert not missing, "undocumented arguments:\n" + "\n".join(missing)
